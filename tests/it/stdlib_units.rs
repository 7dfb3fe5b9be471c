//! stdlib/units.rhai: known values, round trips, integer arguments, and the library search
//! order (`--lib` directories, `BALLAST_LIB`, then the embedded stdlib).

use ballast::script::{Session, SessionOptions};

fn eval(s: &mut Session, src: &str) -> f64 {
    let v = s
        .run_rhai("t.rhai", src)
        .unwrap_or_else(|e| panic!("{src}\n{e}"));
    v.as_float().unwrap_or_else(|_| v.as_int().unwrap() as f64)
}

fn session(dirs: Vec<std::path::PathBuf>) -> Session {
    Session::new(SessionOptions {
        capture: true,
        lib_dirs: dirs,
        ..Default::default()
    })
}

#[test]
fn known_values() {
    let mut s = session(vec![]);
    let _ = s.run_rhai("t.rhai", "import \"units\" as u;").unwrap();
    let lbf = 0.45359237 * 9.80665;
    for (expr, want) in [
        ("u::inch(1.0)", 0.0254),
        ("u::inch(1)", 0.0254),
        ("u::ft(1.0)", 0.3048),
        ("u::lb(1.0)", 0.45359237),
        ("u::lbf(1.0)", lbf),
        ("u::psi(1.0)", lbf / 0.0254 / 0.0254),
        ("u::psi(940.0)", 940.0 * 6894.757293168361),
        ("u::kpsi(1)", 6894757.293168361),
        ("u::psi_per_ft(1.0)", 6894.757293168361 / 0.3048),
        ("u::bar(1)", 1e5),
        ("u::mpa(2)", 2e6),
        ("u::gpa(1)", 1e9),
        ("u::cp(1)", 1e-3),
        ("u::md(1)", 9.869233e-16),
        ("u::darcy(1)", 9.869233e-13),
        ("u::gallon(1)", 3.785411784e-3),
        ("u::bbl(1)", 0.158987294928),
        ("u::g_per_cc(2.65)", 2650.0),
        ("u::ppg(1)", 119.82642731689663),
        ("u::deg(180)", std::f64::consts::PI),
        ("u::mm(1)", 1e-3),
        ("u::micron(1)", 1e-6),
        ("u::mesh(20)", 0.841e-3),
    ] {
        let got = eval(&mut s, expr);
        assert!(
            (got / want - 1.0).abs() < 1e-12,
            "{expr} = {got}, want {want}"
        );
    }
    // The asgian-3c example's values.
    assert!((eval(&mut s, "u::psi_per_ft(75.0)") - 1_696_545.2).abs() < 1.0);
}

#[test]
fn round_trips() {
    let mut s = session(vec![]);
    let _ = s.run_rhai("t.rhai", "import \"units\" as u;").unwrap();
    for name in [
        "inch",
        "ft",
        "mm",
        "micron",
        "lb",
        "lbf",
        "psi",
        "kpsi",
        "bar",
        "mpa",
        "gpa",
        "psi_per_ft",
        "g_per_cc",
        "ppg",
        "lb_per_ft3",
        "cp",
        "md",
        "darcy",
        "gallon",
        "bbl",
        "bbl_per_min",
        "deg",
    ] {
        let v = eval(&mut s, &format!("u::to_{name}(u::{name}(3.7))"));
        assert!((v / 3.7 - 1.0).abs() < 1e-13, "{name}: {v}");
    }
    let e = s.run_rhai("t.rhai", "u::mesh(13)").unwrap_err();
    assert!(e.to_string().contains("known sieves"), "{e}");
}

#[test]
fn user_library_first_then_env_then_stdlib() {
    // The directories as the CLI passes them: each `--lib DIR`, then those of `BALLAST_LIB`
    // (read by the CLI: tests/it/cli_run.rs checks the variable).
    let base = std::env::temp_dir().join(format!("ballast-lib-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    // A user `units` shadows the stdlib one.
    std::fs::write(a.join("units.rhai"), "fn psi(x) { 42.0 }").unwrap();
    std::fs::write(b.join("envmod_ballast_test.rhai"), "fn answer() { 7 }").unwrap();
    let mut s = session(vec![a.clone(), b.clone()]);
    assert_eq!(eval(&mut s, "import \"units\" as u; u::psi(1.0)"), 42.0);
    assert_eq!(
        eval(&mut s, "import \"envmod_ballast_test\" as m; m::answer()"),
        7.0
    );
    // Without the directory: the embedded stdlib, from any working directory.
    let mut s2 = session(vec![]);
    assert!((eval(&mut s2, "import \"units\" as u; u::psi(1.0)") - 6894.757293168361).abs() < 1e-9);
    let e = s2
        .run_rhai("t.rhai", "import \"nosuch\" as n;")
        .unwrap_err();
    assert!(e.error.message.contains("no module \"nosuch\""), "{e}");
    assert!(
        e.error.message.contains("units"),
        "lists the built-in modules: {e}"
    );
    // A module with a syntax error is reported with its name.
    std::fs::write(a.join("broken.rhai"), "fn f( {").unwrap();
    let e = s.run_rhai("t.rhai", "import \"broken\" as b;").unwrap_err();
    assert!(e.to_string().contains("broken.rhai"), "{e}");
    std::fs::remove_dir_all(&base).ok();
}
