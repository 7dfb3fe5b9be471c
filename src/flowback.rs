//! Rhai helpers the flowback study needs beyond the model API: plain files, JSON
//! results, parallel runs of `ballast` itself (Monte-Carlo seeds), and an x–y line chart (the
//! Canon et al. 2003 force-versus-width plot). The study itself is Rhai on the public API:
//! `stdlib/flowback.rhai`, `scripts/asgian1995/`, `scripts/canon2003/`.
//!
//! Functions (all raise a Rhai error, never panic):
//! - `write_text(path, text)`: write a file atomically (parent folders created);
//!   `append_text(path, text)`; `read_text(path)`; `file_exists(path)`; `make_dir(path)`;
//!   `copy_file(from, to)`.
//! - `parse_json(text)`: a JSON object to a map (`map.to_json()` is Rhai's own inverse).
//! - `cpu_count()`: logical CPUs available to this process.
//! - `temp_dir()`: the system's folder for temporary files (where reduced `quick=true` runs
//!   write, so a test run leaves nothing in the source tree).
//! - `run_jobs(jobs, parallel)`: run `ballast` (this very executable) once per job, at most
//!   `parallel` at a time; a job is `#{args: ["run", "case.rhai", "--set", "seed=2"], log: "x.log"}`
//!   (stdout and stderr go to `log`). Returns one map per job, in order:
//!   `#{rc, seconds, log}` (`rc` -1 when the process could not start).
//! - `plot_xy(file, #{title, xlabel, xunit, ylabel, yunit, series: [#{name, x, y, lo, hi}], ...})`:
//!   a line chart with markers (PNG or SVG by extension); `lo`/`hi` (optional) draw a band of
//!   error bars per point; `ymin` (optional) fixes the bottom of the y axis.

use crate::plot::axes::{draw_axes, draw_legend, Axis, Sizes, INK};
use crate::plot::canvas::{Align, Canvas, Raster, Rect, Svg};
use crate::plot::colormap::{Colormap, Rgba, WHITE};
use crate::plot::Format;
use rhai::{Array, Dynamic, Engine, EvalAltResult, Map, INT};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

type R<T> = Result<T, Box<EvalAltResult>>;

fn err<T>(msg: String) -> R<T> {
    Err(msg.into())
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
pub fn write_text(path: &str, text: &str) -> R<()> {
    let p = Path::new(path);
    ensure_parent(p)?;
    crate::io::save::write_atomic(p, text.as_bytes()).map_err(|e| format!("write_text: {e}").into())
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
            }
            return err("run_jobs: interrupted; the running jobs were stopped".into());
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

struct Series {
    name: String,
    x: Vec<f64>,
    y: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

fn text(m: &Map, k: &str, def: &str) -> String {
    m.get(k)
        .map(|v| v.to_string())
        .unwrap_or_else(|| def.to_string())
}

fn draw_xy(c: &mut dyn Canvas, m: &Map, series: &[Series], width: u32, height: u32) {
    let s = Sizes::for_width(width);
    let (left, right, top, bottom) = (7.5 * s.label, 2.0 * s.label, 3.2 * s.title, 4.6 * s.label);
    let plot = Rect {
        x: left,
        y: top,
        w: width as f32 - left - right,
        h: height as f32 - top - bottom,
    };
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for se in series {
        for (k, (&x, &y)) in se.x.iter().zip(&se.y).enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(se.lo.get(k).copied().unwrap_or(y).min(y));
            y1 = y1.max(se.hi.get(k).copied().unwrap_or(y).max(y));
        }
    }
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        (x0, x1) = if x0.is_finite() {
            (x0 - 0.5, x0 + 0.5)
        } else {
            (0.0, 1.0)
        };
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        (y0, y1) = if y0.is_finite() {
            (
                y0 - 0.5 * y0.abs().max(1e-30),
                y1 + 0.5 * y1.abs().max(1e-30),
            )
        } else {
            (0.0, 1.0)
        };
    }
    let (px, py) = (0.04 * (x1 - x0), 0.06 * (y1 - y0));
    let mut ylo = y0 - py;
    if let Some(v) = m.get("ymin").and_then(|v| {
        v.as_float()
            .ok()
            .or_else(|| v.as_int().ok().map(|i| i as f64))
    }) {
        ylo = v;
    }
    let xa = Axis {
        lo: x0 - px,
        hi: x1 + px,
        p0: plot.x,
        p1: plot.x + plot.w,
    };
    let ya = Axis {
        lo: ylo,
        hi: y1 + py,
        p0: plot.y + plot.h,
        p1: plot.y,
    };
    c.rect(plot, Some(WHITE), None);
    c.text(
        (left, 1.3 * s.title),
        s.title,
        Align::Start,
        false,
        &text(m, "title", ""),
        INK,
    );
    c.clip(Some(plot));
    let mut items = Vec::new();
    for (k, se) in series.iter().enumerate() {
        let col = Colormap::category(k);
        let pts: Vec<(f32, f32)> =
            se.x.iter()
                .zip(&se.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| (xa.px(x), ya.px(y)))
                .collect();
        for (j, (&x, _)) in se.x.iter().zip(&se.y).enumerate() {
            if let (Some(&l), Some(&h)) = (se.lo.get(j), se.hi.get(j)) {
                if l.is_finite() && h.is_finite() {
                    let p = xa.px(x);
                    c.line(p, ya.px(l), p, ya.px(h), 1.6 * s.line, col);
                    c.line(
                        p - 0.3 * s.label,
                        ya.px(l),
                        p + 0.3 * s.label,
                        ya.px(l),
                        1.6 * s.line,
                        col,
                    );
                    c.line(
                        p - 0.3 * s.label,
                        ya.px(h),
                        p + 0.3 * s.label,
                        ya.px(h),
                        1.6 * s.line,
                        col,
                    );
                }
            }
        }
        c.polyline(&pts, 2.2 * s.line, col);
        for &(a, b) in &pts {
            c.disc(a, b, 0.32 * s.label, col, Some((INK, 1.0)));
        }
        items.push((se.name.clone(), col));
    }
    c.clip(None);
    draw_axes(
        c,
        plot,
        &xa,
        &ya,
        (&text(m, "xlabel", "x"), &text(m, "xunit", "-")),
        (&text(m, "ylabel", "y"), &text(m, "yunit", "-")),
        &s,
        true,
    );
    let lw = items
        .iter()
        .map(|(n, _)| crate::plot::canvas::text_width(n, s.label))
        .fold(0.0, f32::max)
        + 3.6 * s.label;
    draw_legend(
        c,
        plot.x + plot.w - lw - 0.5 * s.label,
        plot.y + 0.5 * s.label,
        &items,
        true,
        &s,
    );
}

fn plot_xy(file: &str, m: Map) -> R<()> {
    let path = Path::new(file);
    let format = Format::from_path(path).map_err(|e| format!("plot_xy: {e}"))?;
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
        let se = Series {
            name: text(&sm, "name", &format!("series {k}")),
            x: floats(sm.get("x"), "x")?,
            y: floats(sm.get("y"), "y")?,
            lo: floats(sm.get("lo"), "lo")?,
            hi: floats(sm.get("hi"), "hi")?,
        };
        if se.x.len() != se.y.len() {
            return err(format!(
                "plot_xy: series '{}' has {} x and {} y values",
                se.name,
                se.x.len(),
                se.y.len()
            ));
        }
        series.push(se);
    }
    let width = m
        .get("width")
        .and_then(|v| v.as_int().ok())
        .unwrap_or(1600)
        .clamp(200, 8000) as u32;
    let height = m
        .get("height")
        .and_then(|v| v.as_int().ok())
        .unwrap_or(1000)
        .clamp(150, 8000) as u32;
    let bytes = match format {
        Format::Png => {
            let mut c = Raster::new(width, height, Rgba(250, 250, 250, 255))
                .ok_or("plot_xy: picture too large")?;
            draw_xy(&mut c, &m, &series, width, height);
            c.png().map_err(|e| format!("plot_xy: {e}"))?
        }
        Format::Svg => {
            let mut c = Svg::new(width, height, Rgba(250, 250, 250, 255));
            draw_xy(&mut c, &m, &series, width, height);
            c.finish().into_bytes()
        }
    };
    ensure_parent(path)?;
    crate::io::save::write_atomic(path, &bytes).map_err(|e| format!("plot_xy: {e}").into())
}

/// Names, signatures and docs, for `help rhai`.
pub const FLOWBACK_FUNCTIONS: &[(&str, &str, &str)] = &[
    (
        "write_text",
        "write_text(path, text)",
        "write a text file atomically (folders created)",
    ),
    (
        "append_text",
        "append_text(path, text)",
        "append to a text file",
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
        "create a folder and its parents",
    ),
    (
        "copy_file",
        "copy_file(from, to)",
        "copy a file (folders created)",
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
        "run ballast once per job, `parallel` at a time",
    ),
    (
        "plot_xy",
        "plot_xy(file, #{title, xlabel, xunit, ylabel, yunit, series: [#{name, x, y, lo, hi}]})",
        "x-y line chart, PNG or SVG",
    ),
];

/// Registers the functions on a session's engine; `stop` is the session's stop flag.
pub fn register(engine: &mut Engine, stop: Arc<AtomicBool>) {
    engine.register_fn("write_text", |p: &str, t: &str| write_text(p, t));
    engine.register_fn("append_text", |p: &str, t: &str| append_text(p, t));
    engine.register_fn("read_text", |p: &str| read_text(p));
    engine.register_fn("file_exists", |p: &str| Path::new(p).exists());
    engine.register_fn("make_dir", |p: &str| -> R<()> {
        std::fs::create_dir_all(p).map_err(|e| format!("make_dir: {p}: {e}").into())
    });
    engine.register_fn("copy_file", |from: &str, to: &str| -> R<()> {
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
        run_jobs(jobs, parallel, &stop)
    });
    engine.register_fn("plot_xy", |f: &str, m: Map| plot_xy(f, m));
}
