//! `sweep merge`: every done task's results.json into one table per task (merged.csv), one per
//! parameter combination (merged-summary.csv, merged-summary.md: count, mean, spread; for a text field the
//! fraction of each value), and merged.json (every task's whole results, for a report script).
//! All are written in task order and sorted, so they are the same wherever the tasks ran.

use super::{state, State, Sweep, SweepError, Value, RESULTS};
use rhai::{Dynamic, Engine, Map};
use std::collections::BTreeMap;
use std::fmt::Write;

/// A results.json text as a map (an error when it is not a JSON object).
pub(crate) fn parse_object(text: &str) -> Result<Map, String> {
    Engine::new_raw()
        .parse_json(text, true)
        .map_err(|e| e.to_string())
}

/// A top-level field of a results map: a number, or a value counted by its text.
#[derive(Clone, Debug)]
enum Field {
    Num(f64),
    Text(String),
}

fn field(d: &Dynamic) -> Option<Field> {
    if let Ok(i) = d.as_int() {
        Some(Field::Num(i as f64))
    } else if let Ok(x) = d.as_float() {
        Some(Field::Num(x))
    } else if let Ok(b) = d.as_bool() {
        Some(Field::Text(b.to_string()))
    } else if d.is_string() {
        Some(Field::Text(d.to_string()))
    } else {
        None
    }
}

/// A CSV cell (quoted when it holds a comma, a quote or a line break).
fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number for a CSV cell: every digit needed to read back the same float.
fn num(x: f64) -> String {
    format!("{x:?}")
}

/// `x` to `n` significant digits, for the Markdown table.
fn sig(x: f64, n: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        format!("{:.*}", (n as i32 - 1 - e).max(0) as usize, x)
    } else {
        format!("{:.*e}", n - 1, x)
    }
}

/// Count, mean, sample standard deviation, min and max of `xs` (summed in task order).
fn stats(xs: &[f64]) -> (usize, f64, f64, f64, f64) {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = if n > 1 {
        xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    (n, mean, var.sqrt(), lo, hi)
}

/// `sweep merge`. Returns the exit code: 0 when every task was merged (and the report, if
/// any, succeeded); 1 when some task is missing or failed (what is there is still merged).
pub fn merge(s: &Sweep) -> Result<i32, SweepError> {
    merge_results(s).map_err(SweepError::Results)
}

/// [`merge`], its failure as text.
fn merge_results(s: &Sweep) -> Result<i32, String> {
    // The done tasks' results, in task order.
    let mut rows: Vec<(usize, Map)> = Vec::new();
    let (mut missing, mut failed) = (Vec::new(), Vec::new());
    for t in &s.tasks {
        match state(t) {
            State::Done => {
                let p = t.dir.join(RESULTS);
                let text =
                    std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
                rows.push((
                    t.index,
                    parse_object(&text)
                        .map_err(|e| format!("{}: not a JSON object: {e}", p.display()))?,
                ));
            }
            State::Failed => failed.push(t.index),
            State::Missing => missing.push(t.index),
        }
    }
    if rows.is_empty() {
        return Err(format!(
            "sweep {}: no task is done yet, nothing to merge (`ballast sweep status {}`)",
            s.name,
            s.file.display()
        ));
    }
    // The fields: every top-level number, string or bool of any task, sorted by name; a field
    // named like a parameter is shown as `results.NAME` beside it.
    let mut kinds: BTreeMap<String, bool> = BTreeMap::new(); // name -> numeric everywhere
    for (_, m) in &rows {
        for (k, v) in m.iter() {
            if let Some(f) = field(v) {
                let numeric = matches!(f, Field::Num(_));
                let e = kinds.entry(k.to_string()).or_insert(numeric);
                *e = *e && numeric;
            }
        }
    }
    let label = |k: &str| {
        if s.names.iter().any(|n| n == k) {
            format!("results.{k}")
        } else {
            k.to_string()
        }
    };
    let get = |m: &Map, k: &str| m.get(k).and_then(field);

    // merged.csv: one row per task.
    let mut csv = String::from("task");
    for n in &s.names {
        csv += &format!(",{}", cell(n));
    }
    for k in kinds.keys() {
        csv += &format!(",{}", cell(&label(k)));
    }
    csv.push('\n');
    for (i, m) in &rows {
        csv += &i.to_string();
        for (_, v) in &s.tasks[*i].values {
            csv += &format!(",{}", cell(&v.to_string()));
        }
        for k in kinds.keys() {
            csv.push(',');
            match get(m, k) {
                Some(Field::Num(x)) => csv += &num(x),
                Some(Field::Text(t)) => csv += &cell(&t),
                None => {}
            }
        }
        csv.push('\n');
    }

    // Combinations: the parameters other than the replicates, in order of first appearance.
    let combo_names: Vec<&String> = s
        .names
        .iter()
        .filter(|n| !s.replicate.contains(n))
        .collect();
    let combo_of = |i: usize| -> Vec<Value> {
        s.tasks[i]
            .values
            .iter()
            .filter(|(n, _)| !s.replicate.contains(n))
            .map(|(_, v)| v.clone())
            .collect()
    };
    let mut groups: Vec<(Vec<Value>, Vec<usize>)> = Vec::new();
    for (r, (i, _)) in rows.iter().enumerate() {
        let c = combo_of(*i);
        match groups.iter_mut().find(|g| g.0 == c) {
            Some(g) => g.1.push(r),
            None => groups.push((c, vec![r])),
        }
    }
    // The values each text field takes, sorted.
    let mut texts: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for (k, numeric) in &kinds {
        if !numeric {
            let mut vals: Vec<String> = rows
                .iter()
                .filter_map(|(_, m)| get(m, k))
                .map(|f| match f {
                    Field::Num(x) => num(x),
                    Field::Text(t) => t,
                })
                .collect();
            vals.sort();
            vals.dedup();
            texts.insert(k, vals);
        }
    }
    // The summary's fields: `fields` of the definition (those present), else all.
    let shown: Vec<(String, bool)> = match &s.fields {
        Some(f) => f
            .iter()
            .filter_map(|k| kinds.get(k).map(|n| (k.clone(), *n)))
            .collect(),
        None => kinds.iter().map(|(k, n)| (k.clone(), *n)).collect(),
    };
    if let Some(f) = &s.fields {
        for k in f.iter().filter(|k| !kinds.contains_key(*k)) {
            eprintln!(
                "sweep {}: warning: `fields` names '{k}', which no task's results have",
                s.name
            );
        }
    }
    let mut sum_csv = String::new();
    let mut md = String::from("|");
    for n in &combo_names {
        sum_csv += &format!("{},", cell(n));
        md += &format!(" {n} |");
    }
    sum_csv += "runs";
    md += " runs |";
    for (k, numeric) in &shown {
        let l = label(k);
        if *numeric {
            sum_csv += &format!(",{0}.mean,{0}.std,{0}.min,{0}.max", cell(&l));
            md += &format!(" {l} (mean ± sd) |");
        } else {
            for v in &texts[k.as_str()] {
                sum_csv += &format!(",{}", cell(&format!("{l}={v}")));
            }
            md += &format!(" {l} |");
        }
    }
    sum_csv.push('\n');
    md += "\n|";
    for _ in 0..combo_names.len() + 1 + shown.len() {
        md += "---|";
    }
    md.push('\n');
    for (combo, members) in &groups {
        md.push('|');
        for v in combo {
            sum_csv += &format!("{},", cell(&v.to_string()));
            md += &format!(" {v} |");
        }
        sum_csv += &members.len().to_string();
        md += &format!(" {} |", members.len());
        for (k, numeric) in &shown {
            let fs: Vec<Field> = members.iter().filter_map(|&r| get(&rows[r].1, k)).collect();
            if *numeric {
                let xs: Vec<f64> = fs
                    .iter()
                    .filter_map(|f| {
                        if let Field::Num(x) = f {
                            Some(*x)
                        } else {
                            None
                        }
                    })
                    .collect();
                if xs.is_empty() {
                    sum_csv += ",,,,";
                    md += " - |";
                    continue;
                }
                let (n, mean, sd, lo, hi) = stats(&xs);
                let _ = write!(
                    sum_csv,
                    ",{},{},{},{}",
                    num(mean),
                    num(sd),
                    num(lo),
                    num(hi)
                );
                md += &if n > 1 {
                    format!(" {} ± {} |", sig(mean, 4), sig(sd, 2))
                } else {
                    format!(" {} |", sig(mean, 4))
                };
            } else {
                let vals: Vec<String> = fs
                    .iter()
                    .map(|f| match f {
                        Field::Num(x) => num(*x),
                        Field::Text(t) => t.clone(),
                    })
                    .collect();
                let mut parts = Vec::new();
                for v in &texts[k.as_str()] {
                    let c = vals.iter().filter(|x| *x == v).count();
                    let _ = write!(sum_csv, ",{}", num(c as f64 / members.len() as f64));
                    if c > 0 {
                        parts.push(format!("{v} {c}/{}", members.len()));
                    }
                }
                md += &format!(" {} |", parts.join(", "));
            }
        }
        sum_csv.push('\n');
        md.push('\n');
    }

    // merged.json: every task's whole results (arrays and maps too), for a report script.
    let mut js = format!("{{\"sweep\":{},\"tasks\":[", super::json_str(&s.name));
    for (r, (i, m)) in rows.iter().enumerate() {
        let t = &s.tasks[*i];
        let params: Vec<String> = t
            .values
            .iter()
            .map(|(n, v)| {
                let v = match v {
                    Value::Str(x) => super::json_str(x),
                    v => v.to_string(),
                };
                format!("{}:{v}", super::json_str(n))
            })
            .collect();
        let _ = write!(
            js,
            "{}{{\"index\":{i},\"folder\":{},\"params\":{{{}}},\"results\":{}}}",
            if r > 0 { "," } else { "" },
            super::json_str(&t.dir.to_string_lossy()),
            params.join(","),
            rhai::format_map_as_json(m)
        );
    }
    let list = |v: &[usize]| {
        v.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let _ = writeln!(
        js,
        "],\"missing\":[{}],\"failed\":[{}]}}",
        list(&missing),
        list(&failed)
    );

    std::fs::create_dir_all(&s.out).map_err(|e| format!("{}: {e}", s.out.display()))?;
    for (name, text) in [
        ("merged.csv", &csv),
        ("merged-summary.csv", &sum_csv),
        ("merged-summary.md", &md),
        ("merged.json", &js),
    ] {
        let p = s.out.join(name);
        crate::io::write_atomic(&p, text.as_bytes())
            .map_err(|e| format!("{}: {e}", p.display()))?;
    }
    println!(
        "sweep {}: merged {} of {} tasks into {}/ (merged.csv, merged-summary.csv, merged-summary.md, merged.json)",
        s.name,
        rows.len(),
        s.tasks.len(),
        s.out.display()
    );
    let mut code = 0;
    if !missing.is_empty() || !failed.is_empty() {
        println!(
            "  not merged: {} missing, {} failed (`ballast sweep status {}`)",
            missing.len(),
            failed.len(),
            s.file.display()
        );
        code = 1;
    }
    if let Some(r) = &s.report {
        let exe = std::env::current_exe()
            .map_err(|e| format!("cannot find the ballast executable: {e}"))?;
        // A report writes its tables and figures from Rhai: it may change files.
        let mut args = vec![
            "run".to_string(),
            "--allow-files".to_string(),
            r.to_string_lossy().into_owned(),
        ];
        for (n, v) in s.sets.iter().map(|(n, v)| (n.clone(), v.clone())).chain([
            (
                "merged".to_string(),
                s.out.join("merged.json").to_string_lossy().into_owned(),
            ),
            (
                "sweep_out".to_string(),
                s.out.to_string_lossy().into_owned(),
            ),
        ]) {
            args.extend(["--set".to_string(), format!("{n}={v}")]);
        }
        println!("sweep {}: report: ballast {}", s.name, args.join(" "));
        let st = std::process::Command::new(exe)
            .args(&args)
            .status()
            .map_err(|e| format!("cannot run the report: {e}"))?;
        if !st.success() {
            eprintln!("sweep {}: the report {} failed ({st})", s.name, r.display());
            code = 1;
        }
    }
    Ok(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_and_formats() {
        let (n, mean, sd, lo, hi) = stats(&[1.0, 2.0, 3.0, 6.0]);
        assert_eq!((n, mean, lo, hi), (4, 3.0, 1.0, 6.0));
        // Sample variance: (4 + 1 + 0 + 9) / 3.
        assert!((sd - (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(stats(&[2.5]).2, 0.0);
        assert_eq!(sig(0.0012345, 3), "0.00123");
        assert_eq!(sig(12345.6, 4), "12346");
        assert_eq!(sig(1.5e-7, 2), "1.5e-7");
        assert_eq!(num(3.0), "3.0");
        assert_eq!(cell("a,b"), "\"a,b\"");
        assert_eq!(
            parse_object("{\"a\": 1.5, \"v\": \"x\", \"n\": null}")
                .unwrap()
                .len(),
            3
        );
        assert!(parse_object("[1]").is_err());
    }
}
