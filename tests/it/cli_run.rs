//! The binary: `ballast run/check/help/--version`, exit codes, error format, `--set`,
//! `--max-seconds`, the verification scripts, every script under `scripts/`, and replaying
//! a REPL journal.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ballast(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(args)
        .current_dir(dir)
        .env("BALLAST_HISTORY", dir.join("history"))
        .output()
        .expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `BALLAST_LIB` (`:`-separated) is searched after `--lib`, before the stdlib.
#[test]
fn ballast_lib_directories_follow_lib_and_precede_the_stdlib() {
    let d = tmp("ballast-lib");
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    for x in [&a, &b, &c] {
        std::fs::create_dir_all(x).unwrap();
    }
    std::fs::write(a.join("pick.rhai"), "fn who() { \"lib\" }").unwrap();
    std::fs::write(b.join("pick.rhai"), "fn who() { \"env\" }").unwrap();
    std::fs::write(c.join("only_env.rhai"), "fn who() { \"env2\" }").unwrap();
    // A user `units` in BALLAST_LIB shadows the stdlib's.
    std::fs::write(c.join("units.rhai"), "fn psi(x) { 42.0 }").unwrap();
    std::fs::write(
        d.join("t.rhai"),
        "import \"pick\" as p; import \"only_env\" as o; import \"units\" as u;\n\
         print(`${p::who()} ${o::who()} ${u::psi(1.0)}`);\n",
    )
    .unwrap();
    let env = format!("{}::{}", b.display(), c.display());
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_ballast"))
            .args(args)
            .current_dir(&d)
            .env("BALLAST_LIB", &env)
            .output()
            .unwrap()
    };
    let lib = a.display().to_string();
    let (out, err) = text(&run(&["run", "--lib", &lib, "t.rhai"]));
    assert_eq!(out, "lib env2 42.0\n", "{err}");
    let (out, err) = text(&run(&["run", "t.rhai"]));
    assert_eq!(out, "env env2 42.0\n", "{err}");
    let o = run(&["check", "t.rhai"]);
    assert!(o.status.success(), "{:?}", text(&o));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn exit_codes_and_error_format() {
    let d = tmp("codes");
    std::fs::write(d.join("ok.dem"), "model new\nball create position (0,0,0) radius 0.1\ndefine\n  print(`n=${ball_count()}`);\nend\n").unwrap();
    std::fs::write(
        d.join("parse.dem"),
        "model new\nball create position (0,0,0) radus 0.1\n",
    )
    .unwrap();
    std::fs::write(d.join("model.dem"), "model new\nwall delete name top\n").unwrap();
    std::fs::write(
        d.join("script.dem"),
        "define\n  let x = 1;\n  x.nope();\nend\n",
    )
    .unwrap();
    std::fs::write(d.join("s.rhai"), "let y = 2;\nprint(y * 21);\n").unwrap();
    let o = ballast(&["run", "ok.dem", "s.rhai"], &d);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert_eq!(text(&o).0, "n=1\n42\n");
    let o = ballast(&["run", "parse.dem"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        text(&o).1,
        "parse.dem:2:30: error: unknown keyword `radus` for `ball create`; did you mean `radius`?\n  |\n2 | ball create position (0,0,0) radus 0.1\n  |                              ^^^^^\n"
    );
    let o = ballast(&["run", "model.dem"], &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o)
            .1
            .starts_with("model.dem:2:18: error: no wall is named 'top'"),
        "{:?}",
        text(&o)
    );
    let o = ballast(&["run", "script.dem"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o)
            .1
            .starts_with("script.dem:3:5: error: function not found: nope"),
        "{:?}",
        text(&o)
    );
    assert!(
        text(&o).1.contains("3 |   x.nope();\n  |     ^^^^"),
        "{:?}",
        text(&o)
    );
    // Usage errors.
    for args in [
        vec!["run"],
        vec!["run", "ok.dem", "--threads"],
        vec!["run", "ok.dem", "--bogus"],
        vec!["frobnicate"],
        vec!["check"],
    ] {
        let o = ballast(&args, &d);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(text(&o).1.contains("usage"), "{args:?}: {:?}", text(&o));
    }
    let o = ballast(&["run", "missing.dem"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("cannot read 'missing.dem'"));
    let o = ballast(&["--version"], &d);
    assert_eq!(
        text(&o).0,
        format!("ballast {}\n", env!("CARGO_PKG_VERSION"))
    );
}

#[test]
fn check_parses_without_running() {
    let d = tmp("check");
    std::fs::write(d.join("good.dem"), "model new\nball create position @p radius [r*2]\ndefine\n  let x = 1;\nend\nmodel cycle 1000000000\n").unwrap();
    std::fs::write(d.join("bad.dem"), "model new\nmodel cycle ten\n").unwrap();
    std::fs::write(
        d.join("badrhai.dem"),
        "model new\n\ndefine\n  let = 1;\nend\n",
    )
    .unwrap();
    std::fs::write(d.join("bad.rhai"), "let a = ;\n").unwrap();
    let o = ballast(&["check", "good.dem"], &d);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    let o = ballast(&["check", "bad.dem"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).1.starts_with("bad.dem:2:13: error:"),
        "{:?}",
        text(&o)
    );
    let o = ballast(&["check", "badrhai.dem"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o)
            .1
            .starts_with("badrhai.dem:4:7: error: syntax error"),
        "{:?}",
        text(&o)
    );
    let o = ballast(&["check", "bad.rhai"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).1.starts_with("bad.rhai:1:9: error: syntax error"),
        "{:?}",
        text(&o)
    );
    // Imports are resolved: the stdlib from anywhere, --lib directories, a missing module.
    std::fs::create_dir_all(d.join("lib")).unwrap();
    std::fs::write(d.join("lib/mine.rhai"), "fn hello() { \"hi\" }").unwrap();
    std::fs::write(
        d.join("imp.dem"),
        "model new\ndefine\n  import \"units\" as u;\n  import \"mine\" as m;\nend\n",
    )
    .unwrap();
    let o = ballast(&["check", "imp.dem"], &d);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    assert!(
        text(&o).1.starts_with("imp.dem:4:10: error: ") && text(&o).1.contains("mine"),
        "{:?}",
        text(&o)
    );
    let o = ballast(&["check", "imp.dem", "--lib", "lib"], &d);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
}

#[test]
fn help_topics() {
    let d = tmp("help");
    let o = ballast(&["help"], &d);
    assert_eq!(o.status.code(), Some(0));
    assert!(text(&o).0.contains("ballast run FILE"));
    for (topic, want) in [
        ("ball", "ball create"),
        ("wall servo", "velocity-max"),
        ("rhai", "callback("),
        ("globals", "FISH"),
        ("stdlib", "units"),
        ("repl", "journal"),
    ] {
        let args: Vec<&str> = std::iter::once("help").chain(topic.split(' ')).collect();
        let o = ballast(&args, &d);
        assert_eq!(o.status.code(), Some(0), "{topic}");
        assert!(text(&o).0.contains(want), "{topic}: {}", text(&o).0);
    }
    let o = ballast(&["help", "bal", "gnerate"], &d);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn set_threads_lib_and_time_limit() {
    let d = tmp("set");
    std::fs::write(
        d.join("p.dem"),
        "define\n  print(`${n * 2} ${name} ${flag} ${x}`);\nend\nmodel threads 1\n",
    )
    .unwrap();
    let o = ballast(
        &[
            "run",
            "p.dem",
            "--set",
            "n=21",
            "--set",
            "name=abc",
            "--set=flag=true",
            "--set",
            "x=0.5",
            "--threads",
            "2",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert_eq!(text(&o).0, "42 abc true 0.5\n");
    std::fs::create_dir_all(d.join("lib")).unwrap();
    std::fs::write(d.join("lib/mine.rhai"), "fn hello() { \"hi\" }").unwrap();
    std::fs::write(
        d.join("l.rhai"),
        "import \"mine\" as m;\nprint(m::hello());\n",
    )
    .unwrap();
    let o = ballast(&["run", "l.rhai", "--lib", "lib"], &d);
    assert_eq!(text(&o).0, "hi\n", "{:?}", text(&o));
    std::fs::write(d.join("loop.rhai"), "let i = 0;\nwhile true { i += 1; }\n").unwrap();
    let t = std::time::Instant::now();
    let o = ballast(&["run", "loop.rhai", "--max-seconds", "0.5"], &d);
    assert!(t.elapsed().as_secs_f64() < 20.0);
    assert_eq!(o.status.code(), Some(1), "{:?}", text(&o));
    assert!(
        text(&o).1.contains("--max-seconds limit (0.5 s)"),
        "{:?}",
        text(&o)
    );
    std::fs::write(d.join("cyc.dem"), "ball create position (0,0,0) radius 0.1\nmodel timestep fix 1e-3\nmodel cycle 2000000000\n").unwrap();
    let o = ballast(&["run", "cyc.dem", "--max-seconds", "0.5"], &d);
    assert_eq!(o.status.code(), Some(1), "{:?}", text(&o));
    assert!(text(&o).1.contains("the model is intact"), "{:?}", text(&o));
    // A runaway callback is stopped too (after its grace period), naming the callback.
    std::fs::write(
        d.join("cb.dem"),
        "define\n  fn spin() { loop { } }\nend\nball create position (0,0,0) radius 0.1\nmodel timestep fix 1e-3\ncallback add spin\nmodel cycle 10\n",
    )
    .unwrap();
    let t = std::time::Instant::now();
    let o = ballast(&["run", "cb.dem", "--max-seconds", "0.5"], &d);
    assert!(t.elapsed().as_secs_f64() < 20.0);
    assert_eq!(o.status.code(), Some(1), "{:?}", text(&o));
    assert!(
        text(&o).1.contains("--max-seconds limit (0.5 s)")
            && text(&o).1.contains("in callback `spin` after step 1"),
        "{:?}",
        text(&o)
    );
}

#[test]
fn verification_scripts_agree_with_the_core() {
    let v = root().join("scripts/verification");
    let o = ballast(&["run", "chung_ooi_test1.dem"], &v);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert!(
        text(&o).0.contains("maximum contact force (N): 10696."),
        "{}",
        text(&o).0
    );
    let o = ballast(&["run", "incline_30.dem"], &v);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert!(text(&o).0.contains("(rolling)"), "{}", text(&o).0);
    let o = ballast(&["run", "incline_30.dem", "--set", "mu=0.1"], &v);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert!(text(&o).0.contains("(sliding)"), "{}", text(&o).0);
}

fn scripts_in(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            scripts_in(&p, out);
        } else if p.extension().is_some_and(|e| e == "dem" || e == "rhai") {
            out.push(p);
        }
    }
}

/// Files under `dir` (recursively) with their modification times, to see what a run wrote.
fn snapshot(dir: &Path, out: &mut std::collections::BTreeMap<PathBuf, std::time::SystemTime>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            snapshot(&p, out);
        } else if let Ok(t) = e.metadata().and_then(|m| m.modified()) {
            out.insert(p, t);
        }
    }
}

/// Every script under `scripts/` runs and exits 0. The contract for a shipped script:
/// - it is run as `ballast run NAME --allow-files --set quick=true --max-seconds 600` from its
///   own directory
///   (so it finds what it needs relative to itself or by walking up to the repository);
/// - `quick=true` selects a short version (CI-sized: seconds to a minute);
/// - a quick run creates no file under `scripts/` or `docs/` and rewrites no output there
///   (pictures, data); its outputs go to a temporary folder.
///
/// Files under a `lib/` folder are libraries, not scripts.
#[test]
fn every_shipped_script_runs() {
    let mut all = Vec::new();
    scripts_in(&root().join("scripts"), &mut all);
    assert!(all.len() >= 2, "{all:?}");
    let mut before = std::collections::BTreeMap::new();
    snapshot(&root().join("scripts"), &mut before);
    snapshot(&root().join("docs"), &mut before);
    for p in all {
        if p.components()
            .any(|c| c.as_os_str() == "lib" || c.as_os_str() == "out")
        {
            continue;
        }
        let dir = p.parent().unwrap();
        let name = p.file_name().unwrap().to_str().unwrap();
        let t = std::time::Instant::now();
        let o = ballast(
            &[
                "run",
                name,
                "--allow-files",
                "--set",
                "quick=true",
                "--max-seconds",
                "600",
            ],
            dir,
        );
        eprintln!("{}: {:.1} s", p.display(), t.elapsed().as_secs_f64());
        assert_eq!(o.status.code(), Some(0), "{}: {:?}", p.display(), text(&o));
    }
    let mut after = std::collections::BTreeMap::new();
    snapshot(&root().join("scripts"), &mut after);
    snapshot(&root().join("docs"), &mut after);
    // New files, and rewritten outputs (sources and text may be edited meanwhile by a person).
    let source = |p: &Path| {
        p.extension()
            .is_some_and(|e| ["md", "rhai", "dem", "in", "rs"].iter().any(|s| e == *s))
    };
    let written: Vec<&PathBuf> = after
        .iter()
        .filter(|(p, t)| match before.get(*p) {
            None => true,
            Some(b) => b != *t && !source(p),
        })
        .map(|(p, _)| p)
        .collect();
    assert!(
        written.is_empty(),
        "quick runs wrote into the tree: {written:?}"
    );
}

#[test]
fn a_repl_journal_replays() {
    use ballast::cli::repl::{Outcome, Repl};
    use ballast::script::{Session, SessionOptions};
    let d = tmp("journal");
    let j = d.join("j.dem");
    let s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    let mut r = Repl::new(s, Some(j.clone()));
    assert_eq!(r.handle("model timestep fix 1e-3"), Outcome::Ok(None));
    assert_eq!(
        r.handle("ball create position (0,0,0) radius 0.1"),
        Outcome::Ok(None)
    );
    assert!(matches!(
        r.handle("ball create position (0,0,0) radius -1"),
        Outcome::Error(_)
    ));
    assert!(matches!(
        r.handle("let k = 0;\nfn tick() { k += 1; }"),
        Outcome::Ok(None)
    ));
    assert_eq!(r.handle("callback add tick every 2"), Outcome::Ok(None));
    assert_eq!(r.handle("model cycle 10"), Outcome::Ok(None));
    assert_eq!(r.handle("k"), Outcome::Ok(Some("5".into())));
    assert!(matches!(r.handle("k.nosuch()"), Outcome::Error(_)));
    assert_eq!(
        r.handle("print(`k=${k} n=${ball_count()} step=${step()}`);"),
        Outcome::Ok(None)
    );
    assert_eq!(r.handle("quit"), Outcome::Quit);
    let o = ballast(&["run", "j.dem"], &d);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{:?}\n{}",
        text(&o),
        std::fs::read_to_string(&j).unwrap()
    );
    // The replay rebuilds the model and globals; values the REPL showed are comments.
    assert_eq!(text(&o).0, "k=5 n=1 step=10\n");
    let journal = std::fs::read_to_string(&j).unwrap();
    assert!(journal.contains("define\nk\nend\n; => 5\n"), "{journal}");
    assert!(
        journal.contains("; error: ")
            && journal.contains("; ball create position (0,0,0) radius -1\n"),
        "{journal}"
    );
}

/// Output into a pipe whose reader has gone (`ballast help | head -1`) ends the program quietly,
/// without a panic message.
#[cfg(unix)]
#[test]
fn closed_pipe_ends_quietly() {
    use std::process::Stdio;
    for _ in 0..3 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ballast"))
            .arg("help")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end before (most likely) the first line is written.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    }
}

/// A callback that steps the model (`cycle()` from a command file's `define`, `solve()` from
/// a Rhai file) ends the run with a positioned error naming the callback and exit code 1, not
/// a stack overflow; so does a solve whose criteria are not met.
#[test]
fn stepping_inside_a_callback_and_unmet_solve_exit_cleanly() {
    let d = tmp("reentrant");
    std::fs::write(
        d.join("cb.dem"),
        "model new\nball create position (0,0,0) radius 0.1\ndefine\n  fn cb() { cycle(5); }\nend\ncallback add cb every 2\nmodel cycle 10\n",
    )
    .unwrap();
    std::fs::write(
        d.join("cb.rhai"),
        "command(\"ball create position (0,0,0) radius 0.1\");\nfn again() { solve(#{cycles: 10}); }\ncallback(Fn(\"again\"), 3);\ncycle(10);\n",
    )
    .unwrap();
    std::fs::write(
        d.join("solve.dem"),
        "model new\nball create position (0,0,0) radius 0.1\nmodel solve cycles 50\n",
    )
    .unwrap();
    for (file, what, line) in [
        ("cb.dem", "`cycle` inside callback `cb`", "cb.dem:4:"),
        ("cb.rhai", "`solve` inside callback `again`", "cb.rhai:2:"),
    ] {
        let o = ballast(&["run", file], &d);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{file}: {out}\n{err}");
        assert!(
            err.contains(what) && err.contains("cannot step the model"),
            "{file}: {err}"
        );
        assert!(
            err.contains(line),
            "{file}: the error is positioned in the callback: {err}"
        );
        assert!(
            !err.contains("overflow") && !err.contains("panicked"),
            "{file}: {err}"
        );
    }
    let o = ballast(&["run", "solve.dem"], &d);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(
        out.contains("warning: solve: no contact carries a force"),
        "{out}"
    );
    assert!(
        err.contains(
            "solve.dem:3:1: error: solve: stopped at a limit after 50 steps, criteria not met"
        ),
        "{err}"
    );
}
