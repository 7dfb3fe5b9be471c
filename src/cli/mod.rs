//! The command line: `ballast` (the REPL), `ballast run FILE...`, `ballast check FILE...`,
//! `ballast help [TOPIC]`, `ballast bench ...`, `ballast --version`.
//!
//! Exit codes: 0 success; 1 a model or runtime error (a bad value: a number the command cannot
//! take, negative, fractional or non-finite; a missing wall, a refused step, a `model solve` whose criteria were not met, an interrupt);
//! 2 a usage, parse or script error (a misspelt word, a missing value, a word where a number
//! belongs).

mod error;
pub mod repl;

pub use error::CliError;

use crate::exec::{ErrorKind, ExecError};
use crate::lang::{lex, Item};
use crate::script::{parse_set_value, Session, SessionOptions};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, Once, Weak};

/// Usage text.
pub const USAGE: &str = "\
usage:
  ballast [--journal FILE] [--lib DIR] [--threads N] [--allow-files] [--allow-jobs]
                                                          the interactive REPL
  ballast run FILE... [--threads N] [--set NAME=VALUE]... [--lib DIR]... [--max-seconds S] [--view [PORT]]
              [--allow-files] [--allow-jobs]
                                                          run command files (.dem) and Rhai files (.rhai), in order, in one model
                                                          (--view: watch it in a browser at http://127.0.0.1:PORT/, default 8080;
                                                          --allow-files: scripts may change files, write_text, copy_file, ...;
                                                          --allow-jobs: scripts may start processes, run_jobs;
                                                          --threads: 0 for one per core, at most 1024)
  ballast check FILE... [--lib DIR]...                    parse, compile and resolve imports without running
  ballast help [TOPIC]                                    help on commands (`help ball generate`), `help rhai`, `help globals`
  ballast bench settle|flowback|script|fluid|pack [OPTIONS]    benchmark workloads
  ballast sweep list|run|slurm|task|status|merge FILE [OPTIONS]
                                                          parameter sweeps, here or as a Slurm job array
  ballast --version";

/// Options shared by `run` and the REPL.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Files to run.
    pub files: Vec<PathBuf>,
    /// Worker threads.
    pub threads: Option<usize>,
    /// `--set NAME=VALUE` globals.
    pub sets: Vec<(String, String)>,
    /// `--lib DIR`s, then the directories of `BALLAST_LIB`.
    pub lib_dirs: Vec<PathBuf>,
    /// Wall-clock limit, s.
    pub max_seconds: Option<f64>,
    /// REPL journal file.
    pub journal: Option<PathBuf>,
    /// `--view [PORT]`: serve the live view on 127.0.0.1:PORT.
    pub view: Option<u16>,
    /// `--allow-files`: scripts may change files (`write_text`, `copy_file`, ...).
    pub allow_files: bool,
    /// `--allow-jobs`: scripts may start processes (`run_jobs`).
    pub allow_jobs: bool,
}

/// Parses the options after `run` (or of the REPL).
pub fn parse_run_args(args: &[String]) -> Result<RunOptions, CliError> {
    let usage = |m: String| CliError::Usage(m);
    let mut o = RunOptions::default();
    let mut i = 0;
    let value = |i: &mut usize, name: &str| -> Result<String, CliError> {
        *i += 1;
        args.get(*i)
            .cloned()
            .ok_or_else(|| usage(format!("{name} needs a value")))
    };
    while i < args.len() {
        let a = &args[i];
        let (flag, inline) = match a.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f.to_string(), Some(v.to_string())),
            _ => (a.clone(), None),
        };
        let take = |i: &mut usize, name: &str| -> Result<String, CliError> {
            match &inline {
                Some(v) => Ok(v.clone()),
                None => value(i, name),
            }
        };
        match flag.as_str() {
            "--threads" => {
                let v = take(&mut i, "--threads")?;
                o.threads = Some(v.parse().map_err(|_| {
                    usage(format!(
                        "--threads: expected a number of threads, got '{v}'"
                    ))
                })?);
            }
            "--set" => {
                let v = take(&mut i, "--set")?;
                let (n, val) = v
                    .split_once('=')
                    .ok_or_else(|| usage(format!("--set: expected NAME=VALUE, got '{v}'")))?;
                let n = n.trim();
                if n.is_empty()
                    || !n.chars().all(|c| c.is_alphanumeric() || c == '_')
                    || n.chars().next().is_some_and(|c| c.is_ascii_digit())
                {
                    return Err(usage(format!("--set: '{n}' is not a variable name")));
                }
                o.sets.push((n.to_string(), val.to_string()));
            }
            "--lib" => o.lib_dirs.push(PathBuf::from(take(&mut i, "--lib")?)),
            "--max-seconds" => {
                let v = take(&mut i, "--max-seconds")?;
                let s: f64 = v
                    .parse()
                    .map_err(|_| usage(format!("--max-seconds: expected seconds, got '{v}'")))?;
                if !(s.is_finite() && s >= 0.0) {
                    return Err(usage(format!(
                        "--max-seconds: expected seconds >= 0, got '{v}'"
                    )));
                }
                o.max_seconds = Some(s);
            }
            "--journal" => o.journal = Some(PathBuf::from(take(&mut i, "--journal")?)),
            "--allow-files" | "--allow-jobs" if inline.is_some() => {
                return Err(usage(format!("{flag} takes no value")))
            }
            "--allow-files" => o.allow_files = true,
            "--allow-jobs" => o.allow_jobs = true,
            "--view" => {
                // The port is optional: a following word of digits is it (and must be a
                // port), anything else is a file.
                let next = inline.clone().or_else(|| {
                    args.get(i + 1)
                        .filter(|v| !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit()))
                        .cloned()
                });
                if next.is_some() && inline.is_none() {
                    i += 1;
                }
                let v = next.unwrap_or_else(|| "8080".into());
                o.view = Some(v.parse().map_err(|_| {
                    usage(format!(
                        "--view: expected a TCP port, 0 to 65535, got '{v}'"
                    ))
                })?);
            }
            f if f.starts_with("--") => return Err(usage(format!("unknown option '{f}'"))),
            _ => o.files.push(PathBuf::from(a)),
        }
        i += 1;
    }
    o.lib_dirs.extend(env_lib_dirs());
    Ok(o)
}

/// The library directories of `BALLAST_LIB` (`:`-separated), searched after each `--lib DIR`.
/// The CLI reads the variable and passes the list on, so a library [`Session`] sees only the
/// directories it is given.
pub fn env_lib_dirs() -> Vec<PathBuf> {
    std::env::var("BALLAST_LIB")
        .map(|v| {
            v.split(':')
                .filter(|s| !s.is_empty())
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default()
}

/// Has Ctrl-C set `flag` (a session's or a sweep's stop flag), so that what runs stops at
/// the next step boundary. The process's one handler (installed on the first call) sets
/// every flag registered and still alive.
pub fn stop_on_ctrl_c(flag: &Arc<AtomicBool>) {
    static FLAGS: Mutex<Vec<Weak<AtomicBool>>> = Mutex::new(Vec::new());
    static ONCE: Once = Once::new();
    let mut flags = FLAGS.lock().unwrap_or_else(|e| e.into_inner());
    flags.retain(|f| f.strong_count() > 0);
    flags.push(Arc::downgrade(flag));
    drop(flags);
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            let flags = FLAGS.lock().unwrap_or_else(|e| e.into_inner());
            for f in flags.iter().filter_map(Weak::upgrade) {
                f.store(true, Ordering::SeqCst);
            }
        });
    });
}

/// A session set up from the options (threads, `--set`, libraries, time limit).
pub fn session_from(o: &RunOptions) -> Result<Session, CliError> {
    let s = Session::new(SessionOptions {
        lib_dirs: o.lib_dirs.clone(),
        capture: false,
        allow_files: o.allow_files,
        allow_jobs: o.allow_jobs,
    });
    if let Some(n) = o.threads {
        s.model_mut()
            .world
            .set_threads(n)
            .map_err(|e| CliError::Usage(format!("--threads: {e}")))?;
    }
    for (n, v) in &o.sets {
        s.set_global(n, parse_set_value(v));
    }
    s.set_max_seconds(o.max_seconds);
    Ok(s)
}

/// Prints `e` (a usage error with the usage text after it) and returns its exit code.
pub fn report(e: &CliError) -> i32 {
    match e {
        CliError::Usage(_) => eprintln!("{}\n{USAGE}", e.report()),
        _ => eprintln!("{}", e.report()),
    }
    e.exit_code()
}

/// `ballast run`: returns the exit code.
pub fn run(args: &[String]) -> i32 {
    match run_files(args) {
        Ok(()) => 0,
        Err(e) => report(&e),
    }
}

fn run_files(args: &[String]) -> Result<(), CliError> {
    let o = parse_run_args(args)?;
    if o.files.is_empty() {
        return Err(CliError::Usage(
            "`ballast run` needs at least one file".into(),
        ));
    }
    let mut s = session_from(&o)?;
    stop_on_ctrl_c(&s.interrupt_flag());
    if let Some(port) = o.view {
        // The same command as the REPL's `view start`.
        s.run_commands("<--view>", &format!("view start port {port}"))?;
    }
    for f in &o.files {
        s.run_file(f)?;
    }
    if o.view.is_some() && !s.interrupt_pending() {
        // The page stays up on the final state until Ctrl-C or its stop button.
        println!("view: the run is over; the page shows its last state until Ctrl-C (or its stop button)");
        while !s.interrupt_pending() {
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    }
    Ok(())
}

/// Checks one file without running it: the commands are parsed (substitutions stand for any
/// value), the Rhai of `define` blocks and `.rhai` files is compiled and its `import`s are
/// resolved (`lib_dirs`, then the stdlib). A file that does not check fails with a
/// [`CliError::Run`] of kind [`ErrorKind::Parse`], positioned.
pub fn check_file(path: &std::path::Path, lib_dirs: &[PathBuf]) -> Result<(), CliError> {
    let name = path.to_string_lossy().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Io(format!("cannot read '{name}': {e}")))?;
    let parse = |e: crate::lang::LangError| CliError::Run(ExecError::new(ErrorKind::Parse, e));
    // A session's engine knows every ballast function, which a module's top level may call.
    let session = Session::new(SessionOptions {
        lib_dirs: lib_dirs.to_vec(),
        capture: true,
        ..Default::default()
    });
    let lines: Vec<&str> = text.split('\n').map(|l| l.trim_end_matches('\r')).collect();
    let compile = |source: &str, first_line: usize| -> Result<(), CliError> {
        let e = match session
            .engine()
            .compile_into_self_contained(&rhai::Scope::new(), source)
        {
            Ok(_) => return Ok(()),
            Err(e) => e,
        };
        let pos = e.position();
        let (mut line, mut col) = (
            first_line + pos.line().unwrap_or(1) - 1,
            pos.position().unwrap_or(1),
        );
        let message = crate::script::rhai_message_nopos(&e);
        // Resolving the imports gives errors without a position: point at the `import` whose
        // module the message names.
        if pos.is_none() {
            let hit = source.split('\n').enumerate().find_map(|(i, l)| {
                let at = l.find("import")?;
                let q = at + l[at..].find('"')?;
                let len = l[q + 1..].find('"')?;
                let m = &l[q + 1..q + 1 + len];
                (message.contains(&format!("\"{m}\"")) || message.contains(&format!("{m}.rhai")))
                    .then(|| (i, l[..q].chars().count() + 1))
            });
            if let Some((i, c)) = hit {
                (line, col) = (first_line + i, c);
            }
        }
        let src = lines.get(line - 1).copied().unwrap_or("");
        Err(parse(crate::lang::LangError::new(
            &name,
            crate::lang::Span::new(line, col, 1),
            src,
            message,
        )))
    };
    if crate::exec::is_rhai_file(path) {
        return compile(&text, 1);
    }
    let script = lex(&name, &text).map_err(parse)?;
    crate::lang::check_script(&script).map_err(parse)?;
    for item in &script.items {
        if let Item::Define(b) = item {
            compile(&b.source, b.first_line)?;
        }
    }
    Ok(())
}

/// `ballast check FILE... [--lib DIR]...`.
pub fn check(args: &[String]) -> i32 {
    let o = match parse_run_args(args) {
        Ok(o) if !o.files.is_empty() => o,
        Ok(_) => return report(&CliError::Usage("`ballast check` needs a file".into())),
        Err(e) => return report(&e),
    };
    let mut code = 0;
    for f in &o.files {
        match check_file(f, &o.lib_dirs) {
            Ok(()) => println!("{}: ok", f.display()),
            Err(e) => code = code.max(report(&e)),
        }
    }
    code
}

/// `ballast help [TOPIC]`.
pub fn help(args: &[String]) -> i32 {
    let topic = if args.is_empty() {
        None
    } else {
        Some(args.join(" "))
    };
    let s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    let text = crate::exec::Host::help(&s.host(), topic.as_deref())
        .map(Ok)
        .unwrap_or_else(|| crate::lang::help_text(topic.as_deref()));
    match text {
        Ok(t) => {
            println!("{t}");
            if topic.is_none() {
                println!("\n{USAGE}");
            }
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// The whole command line; `peak` reads the allocator's peak for the memory benchmarks.
/// Runs on a thread with a 256 MiB stack (reserved, not committed), so deeply nested Rhai and
/// `program call`s end in a clear error, never in a stack overflow.
pub fn main(args: &[String], peak: &(dyn Fn() -> usize + Sync)) -> i32 {
    std::thread::scope(|sc| {
        std::thread::Builder::new()
            .name("ballast".into())
            .stack_size(256 << 20)
            .spawn_scoped(sc, || main_inner(args, peak))
            .map(|h| h.join().unwrap_or(101))
            .unwrap_or_else(|_| main_inner(args, peak))
    })
}

fn main_inner(args: &[String], peak: &dyn Fn() -> usize) -> i32 {
    match args.first().map(String::as_str) {
        None => repl::run(&[]),
        Some("run") => run(&args[1..]),
        Some("check") => check(&args[1..]),
        Some("help") | Some("--help") | Some("-h") => help(&args[1..]),
        Some("--version") | Some("-V") | Some("version") => {
            println!("ballast {}", env!("CARGO_PKG_VERSION"));
            0
        }
        Some("bench") => crate::bench::main(&args[1..], peak),
        Some("sweep") => crate::sweep::main(&args[1..]),
        Some(a) if a.starts_with("--") => repl::run(args),
        Some(a) => {
            let hint = if std::path::Path::new(a).exists() {
                format!(" (to run it: ballast run {a})")
            } else {
                String::new()
            };
            eprintln!("error: unknown command '{a}'{hint}\n{USAGE}");
            2
        }
    }
}
