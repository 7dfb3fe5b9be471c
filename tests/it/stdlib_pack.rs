//! The stdlib modules `packing`, `servo` and `measure`: a Gaussian slot pack at a target
//! porosity, consolidation to 6.48 MPa by the built-in servo and by the Rhai servo, normalized
//! contact forces and a porosity profile.
use ballast::script::{Session, SessionOptions};
use rhai::Dynamic;

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn rhai(s: &mut Session, text: &str) -> Dynamic {
    match s.run_rhai("t.rhai", text) {
        Ok(v) => v,
        Err(e) => panic!("{text}\n{e}"),
    }
}

fn f(d: &Dynamic, key: &str) -> f64 {
    let m = d.clone().cast::<rhai::Map>();
    let v = m.get(key).unwrap_or_else(|| panic!("no key {key}"));
    v.as_float().unwrap_or_else(|_| v.as_int().unwrap() as f64)
}

const CLOSURE: f64 = 940.0 * 6894.757;

/// A slot 8 d long, 5 d deep, 5.5 d wide (Asgian et al.'s stable width), mean d = 0.584 mm.
const SLOT: &str = r#"
    import "packing" as pk;
    command("contact model linear kn 2e5 ks 0 friction 0");
    let d = 0.584e-3;
    let r = pk::slot(#{ length: 8.0 * d, depth: 5.0 * d, width: 5.5 * d, mean: 0.5 * d, cv: 0.1,
                        porosity: 0.40, seed: 7 });
    r
"#;

const HERTZ: &str =
    "contact model hertz shear 10.04e9 poisson 0.2 friction 0.7\nmodel damping local 0.7";

#[test]
fn packing_slot_reaches_the_porosity_with_the_law() {
    let mut s = session();
    let r = rhai(&mut s, SLOT);
    let s2 = s.take_output();
    println!("{s2}\nslot pack: {r:?}");
    assert!((f(&r, "porosity") - 0.40).abs() <= 0.005, "{r:?}");
    assert!(
        (f(&r, "mean_radius") / 0.292e-3 - 1.0).abs() < 0.02,
        "{r:?}"
    );
    // std 10 % cut off at 2.5 std: 0.9546 x 10 % for the truncated law.
    assert!(
        (f(&r, "std_radius") / (0.09546 * 0.292e-3) - 1.0).abs() < 0.15,
        "{r:?}"
    );
    assert!(r.clone().cast::<rhai::Map>()["converged"]
        .as_bool()
        .unwrap());
    // The profile across the slot averages to the whole-slot porosity (slabs partition it).
    let prof = rhai(
        &mut s,
        "import \"measure\" as ms; let w = 5.5 * 0.584e-3; let p = ms::porosity_profile(\"z\", 0.0, w, 11); \
         let s = 0.0; for x in p { s += x.porosity; } [s / 11.0, p[0].porosity, p[5].porosity]",
    );
    let a = prof.cast::<rhai::Array>();
    let (mean, wall, mid) = (
        a[0].as_float().unwrap(),
        a[1].as_float().unwrap(),
        a[2].as_float().unwrap(),
    );
    println!("porosity profile: mean {mean:.4}, at the wall {wall:.4}, mid-slot {mid:.4}");
    assert!((mean - f(&r, "porosity")).abs() < 1e-9);
    assert!(wall > mid, "the wall layer is looser");
}

#[test]
fn consolidate_with_the_builtin_servo_and_normalized_forces() {
    let mut s = session();
    let _ = rhai(&mut s, SLOT);
    s.run_commands("t.dem", HERTZ).unwrap();
    let r = rhai(
        &mut s,
        &format!(
            "import \"servo\" as sv; sv::consolidate(\"top\", \"bottom\", {CLOSURE:e}, 0.005)"
        ),
    );
    println!("{}\nconsolidate: {r:?}", s.take_output());
    assert!(r.clone().cast::<rhai::Map>()["converged"]
        .as_bool()
        .unwrap());
    for k in ["top", "bottom"] {
        assert!((f(&r, k) / CLOSURE - 1.0).abs() < 0.01, "{k}: {r:?}");
    }
    let n = rhai(
        &mut s,
        &format!(
            "import \"measure\" as ms; ms::normalized_forces({CLOSURE:e}, #{{balls_only: true}})"
        ),
    );
    println!("normalized forces: {n:?}");
    let st = rhai(&mut s, "contact_force_stats(#{balls_only: true})");
    let d = f(&n, "d_mean");
    assert!((f(&n, "mean") - f(&st, "mean") / (CLOSURE * d * d)).abs() < 1e-12);
    assert!((d / 0.584e-3 - 1.0).abs() < 0.02);
    // Mean contact force of order sigma_c d^2 (Asgian et al.: 2.13 N at 6.48 MPa, d 0.584 mm,
    // i.e. 0.96), the maximum a few times the mean.
    assert!(f(&n, "mean") > 0.3 && f(&n, "mean") < 3.0, "{n:?}");
    assert!(f(&n, "max") > 2.0 * f(&n, "mean"));
    let p = rhai(
        &mut s,
        "import \"measure\" as ms; ms::produced_report().total",
    );
    assert_eq!(p.as_int().unwrap(), 0);
}

#[test]
fn the_rhai_servo_reaches_closure_within_two_percent() {
    let mut s = session();
    let _ = rhai(&mut s, SLOT);
    s.run_commands("t.dem", HERTZ).unwrap();
    let t = std::time::Instant::now();
    let r = rhai(
        &mut s,
        &format!(
            "import \"servo\" as sv; sv::hold(\"top\", {CLOSURE:e}, #{{gain: 0.5, vmax: 0.5, tol: 0.002, ratio: 1e-4, cycles: 30000}})"
        ),
    );
    println!("Rhai servo: {r:?} ({:.1} s)", t.elapsed().as_secs_f64());
    assert!(
        r.clone().cast::<rhai::Map>()["converged"]
            .as_bool()
            .unwrap(),
        "{r:?}"
    );
    let top = f(&r, "stress");
    assert!((top / CLOSURE - 1.0).abs() < 0.02, "{top}");
    // The bottom wall (fixed) carries the same load.
    let bottom = rhai(&mut s, "wall(\"bottom\").stress").as_float().unwrap();
    assert!((bottom / CLOSURE - 1.0).abs() < 0.02, "{bottom}");
}

#[test]
fn bad_stdlib_input_is_a_clear_error_and_changes_nothing() {
    let mut s = session();
    let fp = |s: &Session| {
        let m = s.model();
        let w = &m.world;
        format!(
            "{:?}|{:?}|{}|{:?}|{:?}",
            w.balls().pos,
            w.walls()
                .iter()
                .map(|w| (&w.name, w.point, &w.servo))
                .collect::<Vec<_>>(),
            w.domain().bounded,
            w.rng(),
            w.step_count()
        )
    };
    let before = fp(&s);
    let slot = |extra: &str| {
        format!(
            "import \"packing\" as pk; let o = #{{ length: 4.0e-3, depth: 3.0e-3, width: 3.2e-3, mean: 0.292e-3, cv: 0.1, porosity: 0.4 }}; o.{extra}; pk::slot(o)"
        )
    };
    for (text, expect) in [
        (slot("porosity = 1.2"), "porosity must be in (0, 1)"),
        (slot("porosity = 0.0"), "porosity must be in (0, 1)"),
        (slot("width = 0.5e-3"), "smaller than a ball"),
        (slot("mean = -1.0"), "mean must be > 0"),
        (
            "import \"servo\" as sv; sv::consolidate(\"top\", \"\", -1e6, 0.01)".to_string(),
            "closure stress must be > 0",
        ),
        ("servo(\"nope\", 1e6, #{})".to_string(), "nope"),
        (
            "import \"measure\" as ms; ms::normalized_forces(0.0)".to_string(),
            "closure stress must be > 0",
        ),
    ] {
        let e = s.run_rhai("t.rhai", &text).expect_err(&text).to_string();
        println!("{text}\n  -> {e}");
        assert!(e.contains(expect), "{text}: {e}");
        assert_eq!(fp(&s), before, "{text}");
    }
    // A servo on an existing wall with a negative stress.
    s.run_commands(
        "t.dem",
        "model domain extent 0 1 0 1 0 1\nwall create name top position (0,0,1) normal (0,0,-1)",
    )
    .unwrap();
    let before = fp(&s);
    let e = s
        .run_rhai("t.rhai", "servo(\"top\", -5.0, #{})")
        .unwrap_err()
        .to_string();
    assert!(e.contains("stress"), "{e}");
    assert_eq!(fp(&s), before);
}
