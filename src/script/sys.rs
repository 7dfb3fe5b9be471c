//! Rhai functions beyond the model: plain files, JSON, parallel runs of `ballast` itself
//! (Monte-Carlo seeds) and an x–y line chart. The flowback study (`stdlib/flowback.rhai`,
//! `scripts/asgian1995/`, `scripts/canon2003/`) is written with them on the public API.
//!
//! Scripting is sandboxed by default: a function that changes the file system needs
//! `--allow-files` ([`SessionOptions::allow_files`](super::SessionOptions)), one that starts
//! processes `--allow-jobs`; refused, it raises an error naming the flag. Reading
//! (`read_text`, `file_exists`) is always allowed, as the commands read files too
//! (`script call`, `model restore`); so is `plot_xy`, a picture as `plot` writes.
//!
//! Functions (all raise a Rhai error, never panic):
//! - `write_text(path, text)`: write a file atomically (parent folders created);
//!   `append_text(path, text)`; `make_dir(path)`; `copy_file(from, to)` (`--allow-files`);
//!   `read_text(path)`; `file_exists(path)`.
//! - `parse_json(text)`: a JSON object to a map (`map.to_json()` is Rhai's own inverse).
//! - `cpu_count()`: logical CPUs available to this process.
//! - `temp_dir()`: the system's folder for temporary files (where reduced `quick=true` runs
//!   write, so a test run leaves nothing in the source tree).
//! - `run_jobs(jobs, parallel)` (`--allow-jobs`): run `ballast` (this very executable) once
//!   per job, at most `parallel` at a time; a job is
//!   `#{args: ["run", "case.rhai", "--set", "seed=2"], log: "x.log"}` (stdout and stderr go to
//!   `log`). Returns one map per job, in order: `#{rc, seconds, log}` (`rc` -1 when the
//!   process could not start). The session's stop flag (Ctrl-C) kills the running jobs.
//! - `plot_xy(file, #{title, xlabel, xunit, ylabel, yunit, series: [#{name, x, y, lo, hi}], ...})`:
//!   a line chart with markers (PNG or SVG by extension); `lo`/`hi` (optional) draw a band of
//!   error bars per point; `ymin` (optional) fixes the bottom of the y axis; `width`,
//!   `height` in px.

use crate::plot::chart::{XyChart, XySeries};
use rhai::{Array, Dynamic, Engine, EvalAltResult, Map, INT};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

type R<T> = Result<T, Box<EvalAltResult>>;

/// What a session's scripts may do beyond the model and the files its commands write.
#[derive(Clone, Copy, Debug, Default)]
pub struct Allowed {
    /// Change the file system (`write_text`, `append_text`, `make_dir`, `copy_file`).
    pub files: bool,
    /// Start processes (`run_jobs`).
    pub jobs: bool,
}

/// The error of a function the session does not allow.
fn refuse<T>(function: &str, what: &str, flag: &str) -> R<T> {
    Err(format!(
        "{function}: {what} from a script is off; allow it with `{flag}` \
         (`ballast run {flag} FILE...`, or `ballast {flag}` for the REPL)"
    )
    .into())
}

fn need_files(allowed: Allowed, function: &str) -> R<()> {
    if allowed.files {
        Ok(())
    } else {
        refuse(function, "changing files", "--allow-files")
    }
}

fn ensure_parent(path: &Path) -> R<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() && !dir.exists() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
        }
    }
    Ok(())
}

/// Write `text` to `path` atomically (a temporary file renamed over it).
fn write_text(path: &str, text: &str) -> R<()> {
    let p = Path::new(path);
    ensure_parent(p)?;
    crate::io::write_atomic(p, text.as_bytes()).map_err(|e| format!("write_text: {e}").into())
}

fn append_text(path: &str, text: &str) -> R<()> {
    use std::io::Write;
    let p = Path::new(path);
    ensure_parent(p)?;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(p)
        .map_err(|e| format!("append_text: {path}: {e}"))?;
    f.write_all(text.as_bytes())
        .map_err(|e| format!("append_text: {path}: {e}").into())
}

fn read_text(path: &str) -> R<String> {
    std::fs::read_to_string(path).map_err(|e| format!("read_text: {path}: {e}").into())
}

fn parse_json(text: &str) -> R<Map> {
    let engine = Engine::new_raw();
    engine
        .parse_json(text, true)
        .map_err(|e| format!("parse_json: {e}").into())
}

fn job_of(d: &Dynamic, k: usize) -> R<(Vec<String>, String)> {
    let m = d
        .clone()
        .try_cast::<Map>()
        .ok_or_else(|| format!("run_jobs: job {k} must be a map #{{args, log}}"))?;
    let args = m
        .get("args")
        .and_then(|a| a.clone().try_cast::<Array>())
        .ok_or_else(|| format!("run_jobs: job {k} needs `args`, an array of strings"))?;
    let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    let log = m
        .get("log")
        .map(|l| l.to_string())
        .unwrap_or_else(|| format!("job{k}.log"));
    Ok((args, log))
}

fn start(exe: &Path, args: &[String], log: &str) -> std::io::Result<Child> {
    let p = Path::new(log);
    if let Some(dir) = p.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)?;
        }
    }
    let out = std::fs::File::create(p)?;
    let errf = out.try_clone()?;
    Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(errf)
        .spawn()
}

/// Runs the jobs; a set `stop` (the session's stop flag) kills the running ones.
fn run_jobs(jobs: Array, parallel: INT, stop: &AtomicBool) -> R<Array> {
    let exe = std::env::current_exe()
        .map_err(|e| format!("run_jobs: cannot find the ballast executable: {e}"))?;
    let parallel = parallel.max(1) as usize;
    let specs: Vec<(Vec<String>, String)> = jobs
        .iter()
        .enumerate()
        .map(|(k, j)| job_of(j, k))
        .collect::<R<_>>()?;
    let mut results: Vec<Option<Map>> = vec![None; specs.len()];
    let mut running: Vec<(usize, Child, Instant)> = Vec::new();
    let mut next = 0;
    while next < specs.len() || !running.is_empty() {
        while running.len() < parallel && next < specs.len() {
            let (args, log) = &specs[next];
            match start(&exe, args, log) {
                Ok(c) => running.push((next, c, Instant::now())),
                Err(e) => {
                    let mut m = Map::new();
                    m.insert("rc".into(), Dynamic::from(-1 as INT));
                    m.insert("seconds".into(), Dynamic::from_float(0.0));
                    m.insert("log".into(), log.clone().into());
                    m.insert("error".into(), e.to_string().into());
                    results[next] = Some(m);
                }
            }
            next += 1;
        }
        let mut k = 0;
        while k < running.len() {
            let done = running[k]
                .1
                .try_wait()
                .map_err(|e| format!("run_jobs: {e}"))?;
            if let Some(status) = done {
                let (i, _, t0) = running.swap_remove(k);
                let mut m = Map::new();
                m.insert(
                    "rc".into(),
                    Dynamic::from(status.code().unwrap_or(-1) as INT),
                );
                m.insert(
                    "seconds".into(),
                    Dynamic::from_float(t0.elapsed().as_secs_f64()),
                );
                m.insert("log".into(), specs[i].1.clone().into());
                results[i] = Some(m);
            } else {
                k += 1;
            }
        }
        if stop.load(Ordering::Relaxed) {
            for (_, c, _) in running.iter_mut() {
                let _ = c.kill();
                let _ = c.wait();
            }
            return Err("run_jobs: interrupted; the running jobs were stopped".into());
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    Ok(results
        .into_iter()
        .map(|m| Dynamic::from_map(m.unwrap_or_default()))
        .collect())
}

fn floats(d: Option<&Dynamic>, what: &str) -> R<Vec<f64>> {
    let Some(d) = d else { return Ok(Vec::new()) };
    let a = d
        .clone()
        .try_cast::<Array>()
        .ok_or_else(|| format!("plot_xy: `{what}` must be an array of numbers"))?;
    a.iter()
        .map(|v| {
            v.as_float()
                .or_else(|_| v.as_int().map(|i| i as f64))
                .map_err(|_| {
                    format!(
                        "plot_xy: `{what}` holds a {} where a number was expected",
                        v.type_name()
                    )
                    .into()
                })
        })
        .collect()
}

fn text(m: &Map, k: &str, def: &str) -> String {
    m.get(k)
        .map(|v| v.to_string())
        .unwrap_or_else(|| def.to_string())
}

/// A picture size from the map (px), clamped into `lo..=hi`.
fn size(m: &Map, k: &str, def: INT, lo: INT, hi: INT) -> u32 {
    m.get(k)
        .and_then(|v| v.as_int().ok())
        .unwrap_or(def)
        .clamp(lo, hi) as u32
}

/// `plot_xy(file, map)`: the map read into an [`XyChart`].
fn plot_xy(file: &str, m: Map) -> R<()> {
    let list = m
        .get("series")
        .and_then(|s| s.clone().try_cast::<Array>())
        .ok_or("plot_xy: `series` must be an array of #{name, x, y}")?;
    let mut series = Vec::new();
    for (k, d) in list.iter().enumerate() {
        let sm = d
            .clone()
            .try_cast::<Map>()
            .ok_or_else(|| format!("plot_xy: series {k} must be a map"))?;
        series.push(XySeries {
            name: text(&sm, "name", &format!("series {k}")),
            x: floats(sm.get("x"), "x")?,
            y: floats(sm.get("y"), "y")?,
            lo: floats(sm.get("lo"), "lo")?,
            hi: floats(sm.get("hi"), "hi")?,
        });
    }
    let d = XyChart::default();
    let chart = XyChart {
        title: text(&m, "title", &d.title),
        xlabel: text(&m, "xlabel", &d.xlabel),
        xunit: text(&m, "xunit", &d.xunit),
        ylabel: text(&m, "ylabel", &d.ylabel),
        yunit: text(&m, "yunit", &d.yunit),
        ymin: m.get("ymin").and_then(|v| {
            v.as_float()
                .ok()
                .or_else(|| v.as_int().ok().map(|i| i as f64))
        }),
        width: size(&m, "width", d.width as INT, 200, 8000),
        height: size(&m, "height", d.height as INT, 150, 8000),
        series,
    };
    crate::plot::chart::plot_xy(&chart, Path::new(file)).map_err(|e| format!("plot_xy: {e}").into())
}

/// Names, signatures and docs, for `help rhai` and completion.
pub const SYS_FUNCTIONS: &[(&str, &str, &str)] = &[
    (
        "write_text",
        "write_text(path, text)",
        "write a text file atomically (folders created; needs --allow-files)",
    ),
    (
        "append_text",
        "append_text(path, text)",
        "append to a text file (needs --allow-files)",
    ),
    ("read_text", "read_text(path) -> string", "read a text file"),
    (
        "file_exists",
        "file_exists(path) -> bool",
        "whether a file or folder exists",
    ),
    (
        "make_dir",
        "make_dir(path)",
        "create a folder and its parents (needs --allow-files)",
    ),
    (
        "copy_file",
        "copy_file(from, to)",
        "copy a file (folders created; needs --allow-files)",
    ),
    (
        "parse_json",
        "parse_json(text) -> map",
        "a JSON object as a map (the inverse of map.to_json())",
    ),
    ("cpu_count", "cpu_count() -> int", "logical CPUs available"),
    (
        "temp_dir",
        "temp_dir() -> string",
        "the system's folder for temporary files",
    ),
    (
        "run_jobs",
        "run_jobs([#{args, log}], parallel) -> [#{rc, seconds, log}]",
        "run ballast once per job, `parallel` at a time (needs --allow-jobs)",
    ),
    (
        "plot_xy",
        "plot_xy(file, #{title, xlabel, xunit, ylabel, yunit, series: [#{name, x, y, lo, hi}]})",
        "x-y line chart, PNG or SVG",
    ),
];

/// Registers the functions on a session's engine: `allowed` says which may change files or
/// start processes, `stop` is the session's stop flag.
pub fn register(engine: &mut Engine, allowed: Allowed, stop: Arc<AtomicBool>) {
    engine.register_fn("write_text", move |p: &str, t: &str| {
        need_files(allowed, "write_text")?;
        write_text(p, t)
    });
    engine.register_fn("append_text", move |p: &str, t: &str| {
        need_files(allowed, "append_text")?;
        append_text(p, t)
    });
    engine.register_fn("read_text", |p: &str| read_text(p));
    engine.register_fn("file_exists", |p: &str| Path::new(p).exists());
    engine.register_fn("make_dir", move |p: &str| -> R<()> {
        need_files(allowed, "make_dir")?;
        std::fs::create_dir_all(p).map_err(|e| format!("make_dir: {p}: {e}").into())
    });
    engine.register_fn("copy_file", move |from: &str, to: &str| -> R<()> {
        need_files(allowed, "copy_file")?;
        ensure_parent(Path::new(to))?;
        std::fs::copy(from, to)
            .map(|_| ())
            .map_err(|e| format!("copy_file: {from} -> {to}: {e}").into())
    });
    engine.register_fn("parse_json", |t: &str| parse_json(t));
    engine.register_fn("cpu_count", || -> INT {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1) as INT
    });
    engine.register_fn("temp_dir", || -> String {
        std::env::temp_dir().to_string_lossy().into_owned()
    });
    engine.register_fn("run_jobs", move |jobs: Array, parallel: INT| {
        if !allowed.jobs {
            return refuse("run_jobs", "starting processes", "--allow-jobs");
        }
        run_jobs(jobs, parallel, &stop)
    });
    engine.register_fn("plot_xy", |f: &str, m: Map| plot_xy(f, m));
}
