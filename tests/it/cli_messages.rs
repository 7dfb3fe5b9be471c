//! Messages and exit codes of the front ends: bad values, huge tokens, deep recursion, the
//! time limit, `script call`/`program call` by extension, histories of API functions, the
//! REPL's reading of a misspelt command and of `//` comments, and the Rhai pitfalls the
//! scripting page documents.

use ballast::cli::repl::{Outcome, Repl};
use ballast::script::{Session, SessionOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-msg-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(dir: &Path, file: &str, text: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    std::fs::write(dir.join(file), text).unwrap();
    let o: Output = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .arg("run")
        .arg(file)
        .args(extra)
        .current_dir(dir)
        .env("BALLAST_PROGRESS", "off")
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_values_exit_1_syntax_errors_exit_2() {
    let d = tmp("codes");
    for (text, code, msg) in [
        ("model cycle -5\n", 1, "a.dem:1:13: error: the number of steps must be >= 0, got -5"),
        ("model cycle 1.5\n", 1, "a.dem:1:13: error: `model cycle` expects an integer, found number `1.5`"),
        ("model gravity 0 0 nan\n", 1, "a.dem:1:19: error: `model gravity` expects a vector (x,y,z) in m/s^2: `nan` is not a number"),
        ("model gravity (0,-inf,0)\n", 1, "a.dem:1:18: error: `model gravity` expects a vector (x,y,z) in m/s^2: `-inf` is not a number"),
        ("model cycle ten\n", 2, "a.dem:1:13: error: unknown keyword `ten` for `model cycle`"),
        ("modle cycle 5\n", 2, "a.dem:1:1: error: unknown command `modle`; did you mean `model`?"),
    ] {
        let (c, _, err) = run(&d, "a.dem", text, &[]);
        assert_eq!(c, Some(code), "{text}: {err}");
        assert!(err.starts_with(msg), "{text}: {err}");
    }
}

#[test]
fn a_huge_token_and_a_deep_recursion_print_a_few_lines() {
    let d = tmp("huge");
    let word = "x".repeat(10 << 20);
    let (c, _, err) = run(
        &d,
        "h.dem",
        &format!("ball create position (0,0,0) radius 0.1 {word}\n"),
        &[],
    );
    assert_eq!(c, Some(2));
    assert!(err.len() < 1000, "{} bytes of stderr", err.len());
    assert!(
        err.contains(&format!(
            "`{}... ({} characters)",
            "x".repeat(39),
            word.len() + 2
        )),
        "{err}"
    );
    // Each level of `command("define ...")` used to repeat the place and the call.
    let (c, _, err) = run(
        &d,
        "r.dem",
        "define\n fn f() { command(\"define\\n f();\\nend\"); }\n f();\nend\n",
        &[],
    );
    assert_eq!(c, Some(2), "{err}");
    assert!(
        err.starts_with(
            "r.dem:2:11: error: Rhai and commands call each other more than 32 levels deep"
        ),
        "{err}"
    );
    assert_eq!(err.matches("r.dem:2:11").count(), 1, "{err}");
    assert_eq!(err.matches("called at <command>:2:2").count(), 1, "{err}");
    assert!(
        err.contains("(... 15 more levels at this place)") && err.contains("(... 14 more)"),
        "{err}"
    );
}

#[test]
fn the_time_limit_is_named() {
    let d = tmp("limit");
    let (c, _, err) = run(
        &d,
        "c.dem",
        "ball create position (0,0,0) radius 0.1\nmodel timestep fix 1e-3\nmodel cycle 2000000000\n",
        &["--max-seconds", "0.3"],
    );
    assert_eq!(c, Some(1), "{err}");
    assert!(
        err.contains("error: stopped by the --max-seconds limit (0.3 s) at step "),
        "{err}"
    );
    assert!(!err.contains("interrupted"), "{err}");
}

#[test]
fn script_call_and_program_call_go_by_extension() {
    let d = tmp("calls");
    std::fs::write(
        d.join("inner.dem"),
        "ball create position (0,0,0) radius 0.1\n",
    )
    .unwrap();
    std::fs::write(d.join("inner.rhai"), "print(`balls ${ball_count()}`);\n").unwrap();
    let (c, out, err) = run(&d, "outer.dem", "script call inner.dem\nprogram call inner.rhai\nprogram call inner.dem\nscript call inner.rhai\n", &[]);
    assert_eq!(c, Some(0), "{err}");
    assert_eq!(out, "balls 1\nballs 2\n");
    // An error in a called Rhai file names that file.
    std::fs::write(d.join("bad.rhai"), "let x = 1;\nx.nope();\n").unwrap();
    let (c, _, err) = run(&d, "o2.dem", "program call bad.rhai\n", &[]);
    assert_eq!(c, Some(2));
    assert!(
        err.starts_with("bad.rhai:2:3: error: function not found: nope"),
        "{err}"
    );
}

#[test]
fn a_history_of_an_api_function() {
    let d = tmp("hist");
    let (c, out, err) = run(
        &d,
        "h.dem",
        "model gravity 0 0 -9.81\nmodel timestep fix 1e-3\nball create position (0,0,0) radius 0.1\nball attribute density 1000\n\
         history add name ke kinetic_energy every 1\nhistory add name n ball_count every 1\nmodel cycle 3\nhistory export 'h.csv'\n\
         define\n  print(kinetic_energy());\nend\n",
        &[],
    );
    assert_eq!(c, Some(0), "{err}");
    let ke: f64 = out
        .lines()
        .last()
        .unwrap()
        .trim()
        .parse()
        .unwrap_or_else(|_| panic!("{out}"));
    // A free fall for 3 steps of 1 ms: v = 3 g dt, KE = m v^2 / 2 with m = 1000 * 4/3 pi 0.1^3.
    let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-3;
    let v = 3.0 * 9.81e-3;
    assert!((ke - 0.5 * m * v * v).abs() <= 1e-9 * ke, "{ke}");
    let csv = std::fs::read_to_string(d.join("h.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    let cols: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let vals: Vec<&str> = last.split(',').collect();
    let at = |name: &str| {
        vals[cols
            .iter()
            .position(|c| c.trim() == name)
            .unwrap_or_else(|| panic!("{csv}"))]
        .trim()
        .parse::<f64>()
        .unwrap()
    };
    assert_eq!(at("ke"), ke, "{csv}");
    assert_eq!(at("n"), 1.0);
}

#[test]
fn the_repl_reads_a_misspelt_command_and_slash_slash_comments() {
    let s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    let mut r = Repl::new(s, None);
    match r.handle("blal create position (0,0,0) radius 0.1") {
        Outcome::Error(e) => assert!(
            e.starts_with("<repl>:1:1: error: unknown command `blal`; did you mean `ball`?"),
            "{e}"
        ),
        o => panic!("{o:?}"),
    }
    assert_eq!(
        r.handle("ball create position (0,0,0) radius 0.1 // the first ball"),
        Outcome::Ok(None)
    );
    assert_eq!(
        r.handle("model timestep fix 1e-3 // small"),
        Outcome::Ok(None)
    );
    assert_eq!(r.handle("model cycle 2 // two steps"), Outcome::Ok(None));
    assert_eq!(
        r.handle("step() // in Rhai too"),
        Outcome::Ok(Some("2".into()))
    );
}

/// What docs/scripting.md says of Rhai: a property of a call's result cannot be assigned
/// (bind it first), and `\n` in a backtick string is two characters.
#[test]
fn the_documented_rhai_pitfalls_hold() {
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands("p.dem", "ball create position (0,0,0) radius 0.1")
        .unwrap();
    assert!(s
        .run_rhai("p.rhai", "balls()[0].vel = vec3(0.0, 0.0, 1.0);")
        .is_err());
    let _ = s
        .run_rhai(
            "p.rhai",
            "let b = balls()[0];\nb.vel = vec3(0.0, 0.0, 1.0);",
        )
        .unwrap();
    assert_eq!(s.model().world.balls().vel[0].z, 1.0);
    let n = s.run_rhai("p.rhai", "`a\\nb`.len()").unwrap();
    assert_eq!(n.as_int().unwrap(), 4);
    let n = s.run_rhai("p.rhai", "\"a\\nb\".len()").unwrap();
    assert_eq!(n.as_int().unwrap(), 3);
}

/// Out-of-range thread counts and ports are refused before anything runs (a port of more
/// than five digits is not taken for a file name, and a huge thread count does not try to
/// start that many threads).
#[test]
fn out_of_range_threads_and_ports_are_refused() {
    let d = tmp("ranges");
    for (extra, msg) in [
        (
            &["--threads", "100000"][..],
            "--threads: invalid threads: expected 0 (all cores) to 1024, got 100000",
        ),
        (
            &["--view", "99999"][..],
            "--view: expected a TCP port, 0 to 65535, got '99999'",
        ),
        (
            &["--view=70000"][..],
            "--view: expected a TCP port, 0 to 65535, got '70000'",
        ),
    ] {
        let (c, out, err) = run(&d, "a.dem", "model cycle 1\n", extra);
        assert_eq!(c, Some(2), "{extra:?}: {err}");
        assert!(err.contains(msg), "{extra:?}: {err}");
        assert!(!out.contains("cycle"), "{extra:?} ran the file: {out}");
    }
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    for (text, msg) in [
        (
            "model threads 2000\n",
            "t.dem:1:15: error: invalid threads: expected 0 (all cores) to 1024, got 2000",
        ),
        (
            "model threads -1\n",
            "t.dem:1:15: error: invalid threads: expected 0 (all cores) to 1024, got -1",
        ),
    ] {
        let e = s.run_commands("t.dem", text).unwrap_err().to_string();
        assert!(e.starts_with(msg), "{text}: {e}");
    }
}

/// An error inside an imported module's function is placed in the module's file, with that
/// file's source line, and each call of the chain names the file its line is in.
#[test]
fn an_error_in_a_module_names_the_module_file() {
    let d = tmp("module");
    std::fs::create_dir_all(d.join("lib")).unwrap();
    std::fs::write(
        d.join("lib/mymod.rhai"),
        "// a helper module\nfn inner(x) {\n    let y = x + 1;\n    throw \"inner failed at \" + y;\n}\nfn outer(x) {\n    inner(x)\n}\n",
    )
    .unwrap();
    let main = "import \"mymod\" as m;\nlet a = 1;\nm::outer(a);\n";
    let (c, _, err) = run(&d, "main.rhai", main, &["--lib", "lib"]);
    assert_eq!(c, Some(2), "{err}");
    assert_eq!(
        err,
        "lib/mymod.rhai:4:5: error: inner failed at 2\n  |\n4 |     throw \"inner failed at \" + y;\n  |     ^^^^^\n\
         note: in function `inner` called at lib/mymod.rhai:7:5\n\
         note: in function `outer` called at main.rhai:3:4\n"
    );

    // A syntax error in the module: its own file and line, and where it was imported.
    std::fs::write(d.join("lib/broken.rhai"), "fn bad(x) {\n  let = 3;\n}\n").unwrap();
    let (c, _, err) = run(
        &d,
        "m2.rhai",
        "import \"broken\" as b;\n",
        &["--lib", "lib"],
    );
    assert_eq!(c, Some(2), "{err}");
    assert_eq!(
        err,
        "lib/broken.rhai:2:7: error: syntax error: Expecting name of a variable\n  |\n2 |   let = 3;\n  |       ^\n\
         note: in module 'lib/broken.rhai' imported at m2.rhai:1:8\n"
    );

    // The embedded stdlib is named `stdlib/NAME.rhai`, with its line shown.
    let line = include_str!("../../stdlib/flowback.rhai")
        .lines()
        .position(|l| l.starts_with("fn load(file)"))
        .unwrap()
        + 1;
    let (c, _, err) = run(
        &d,
        "m3.rhai",
        "import \"flowback\" as fb;\nlet r = fb::load(\"missing.json\");\n",
        &[],
    );
    assert_eq!(c, Some(2), "{err}");
    let head = format!("stdlib/flowback.rhai:{line}:28: error: read_text: missing.json: ");
    assert!(err.starts_with(&head), "{err}");
    assert!(
        err.contains(&format!(
            "{line} | fn load(file) {{ parse_json(read_text(file)) }}\n"
        )),
        "{err}"
    );
    assert!(
        err.ends_with("note: in function `load` called at m3.rhai:2:13\n"),
        "{err}"
    );
}
