//! `ball generate|distribute|expand`, `measure create|list`, `wall servo`, and their Rhai
//! functions, through a session: reports, warnings, reproducibility, bad input that changes
//! nothing.
use ballast::script::{Session, SessionOptions};

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn ok(s: &mut Session, text: &str) -> String {
    if let Err(e) = s.run_commands("t.dem", text) {
        panic!("{text}\n{e}");
    }
    s.take_output()
}

fn fails(s: &mut Session, text: &str) -> String {
    match s.run_commands("t.dem", text) {
        Ok(()) => panic!("expected an error from:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn fingerprint(s: &Session) -> String {
    let m = s.model();
    let w = &m.world;
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        w.balls().pos,
        w.balls().radius,
        w.walls()
            .iter()
            .map(|w| (&w.name, w.point, w.vel, &w.servo, w.area))
            .collect::<Vec<_>>(),
        w.groups(),
        w.measures(),
        w.rng(),
        (w.step_count(), w.time(), w.seed())
    )
}

#[test]
fn generate_reports_and_reproduces() {
    let mut a = session();
    let out = ok(&mut a, "model seed 5\nball generate number 500 radius 0.9e-3 1.1e-3 gauss cutoff 0.75 1.25 box 0 0.03 0 0.03 0 0.03");
    assert!(out.contains("placed 500 balls"), "{out}");
    let mut b = session();
    // Abbreviations, same seed: the same pack bit for bit.
    ok(&mut b, "model seed 5\nball gen num 500 rad 0.9e-3 1.1e-3 gau cut 0.75 1.25 box 0 0.03 0 0.03 0 0.03");
    assert_eq!(a.model().world.balls().pos, b.model().world.balls().pos);
    assert_eq!(
        a.model().world.balls().radius,
        b.model().world.balls().radius
    );
    // A full box: a warning, not an error.
    let mut c = session();
    let out = ok(
        &mut c,
        "ball generate number 300 radius 1e-3 box 0 6e-3 0 6e-3 0 6e-3 tries 3000",
    );
    assert!(out.starts_with("warning: placed"), "{out}");
    // A group is created for the new balls.
    ok(
        &mut c,
        "ball generate number 2 radius 1e-4 box 0.1 0.2 0.1 0.2 0.1 0.2 group grains",
    );
    let m = c.model();
    assert_eq!(m.world.groups().last().map(String::as_str), Some("grains"));
}

#[test]
fn bad_generation_input_changes_nothing() {
    let mut s = session();
    ok(
        &mut s,
        "model seed 3\nball generate number 20 radius 1e-3 box 0 0.02 0 0.02 0 0.02",
    );
    let before = fingerprint(&s);
    let e = fails(
        &mut s,
        "ball generate number 10 radius 1e-3 box 0 1.5e-3 0 1 0 1 group newgroup",
    );
    assert!(e.contains("smaller than a ball"), "{e}");
    assert!(e.contains("t.dem:1:"), "{e}");
    for bad in [
        "ball generate number 10 radius -1e-3 box 0 1 0 1 0 1",
        "ball generate number 10 radius 2e-3 1e-3 box 0 1 0 1 0 1",
        "ball generate number 0 radius 1e-3 box 0 1 0 1 0 1",
        "ball generate number 10 radius 1e-3 gauss cutoff 3 4 box 0 1 0 1 0 1",
        "ball generate number 10 radius 1e-3 box 1 0 0 1 0 1",
        "ball distribute porosity 1.5 radius 1e-3 box 0 0.01 0 0.01 0 0.01",
        "ball distribute porosity 0 radius 1e-3 box 0 0.01 0 0.01 0 0.01",
        "ball distribute porosity -0.1 radius 1e-3 box 0 0.01 0 0.01 0 0.01",
        "ball expand porosity 1",
        "ball expand porosity 0.4 box 5 6 5 6 5 6",
    ] {
        let e = fails(&mut s, bad);
        println!("{bad}\n  -> {e}");
        assert_eq!(fingerprint(&s), before, "{bad}");
    }
    let e = fails(
        &mut s,
        "ball distribute porosity 1.5 radius 1e-3 box 0 0.01 0 0.01 0 0.01",
    );
    assert!(e.contains("porosity") && e.contains("0 < P < 1"), "{e}");
}

#[test]
fn servo_commands_and_bad_input() {
    let mut s = session();
    ok(&mut s, "model domain extent 0 0.01 0 0.01 0 0.01\nwall create name top position (0,0,0.01) normal (0,0,-1)");
    let before = fingerprint(&s);
    let e = fails(&mut s, "wall servo name nope stress 1e6");
    assert!(e.contains("nope"), "{e}");
    let e = fails(&mut s, "wall servo name top stress -1e6");
    assert!(e.contains("stress"), "{e}");
    fails(&mut s, "wall servo name top stress 1e6 gain -1");
    assert_eq!(fingerprint(&s), before);
    ok(&mut s, "wall servo name top stress 1e6 velocity-max 0.2");
    ok(&mut s, "ball create position (0.005,0.005,0.001) radius 0.001\nmodel timestep fix 1e-5\nmodel cycle 3");
    {
        let m = s.model();
        assert!(
            (m.world.walls()[0].vel.z + 0.2).abs() < 1e-12,
            "approaches at the cap"
        );
    }
    ok(&mut s, "wall servo name top off");
    let m = s.model();
    assert!(m.world.walls()[0].servo.is_none());
    assert_eq!(m.world.walls()[0].vel.z, 0.0, "off stops the wall");
}

#[test]
fn measure_commands_and_rhai_functions() {
    let mut s = session();
    ok(
        &mut s,
        "model seed 1\nmodel domain extent 0 0.02 0 0.02 0 0.02 condition periodic\n\
                contact model linear kn 1e4 ks 0 friction 0\n\
                ball distribute porosity 0.45 radius 1e-3 box 0 0.02 0 0.02 0 0.02",
    );
    let out = ok(
        &mut s,
        "measure create name all box 0 0.02 0 0.02 0 0.02\nmeasure create name core position (0.01,0.01,0.01) radius 0.005\nmeasure list",
    );
    assert!(
        out.contains("measure all") && out.contains("porosity") && out.contains("coordination"),
        "{out}"
    );
    let before = fingerprint(&s);
    let e = fails(&mut s, "measure create name all box 0 1 0 1 0 1");
    assert!(e.contains("exists"), "{e}");
    fails(&mut s, "measure create name s position (0,0,0) radius -1");
    fails(&mut s, "measure create name s box 0 0.03 0 0.02 0 0.02");
    assert_eq!(fingerprint(&s), before);
    let n = s
        .run_rhai(
            "t.rhai",
            "porosity(#{box: [0.0, 0.02, 0.0, 0.02, 0.0, 0.02]})",
        )
        .unwrap()
        .as_float()
        .unwrap();
    let m = s
        .run_rhai("t.rhai", "measure(\"all\").porosity")
        .unwrap()
        .as_float()
        .unwrap();
    let d = s
        .run_rhai("t.rhai", "porosity()")
        .unwrap()
        .as_float()
        .unwrap();
    assert_eq!(n, m);
    assert_eq!(n, d);
    assert!((n - 0.45).abs() < 0.01, "{n}");
    let c = s
        .run_rhai(
            "t.rhai",
            "let st = contact_force_stats(#{bins: 5}); st.histogram.len()",
        )
        .unwrap()
        .as_int()
        .unwrap();
    assert_eq!(c, 5);
    let faces = s
        .run_rhai("t.rhai", "produced_faces()[\"z-low\"]")
        .unwrap()
        .as_int()
        .unwrap();
    assert_eq!(faces, 0);
    let sz = s
        .run_rhai(
            "t.rhai",
            "measure(#{sphere: [0.01, 0.01, 0.01, 0.005]}).stress.len()",
        )
        .unwrap()
        .as_int()
        .unwrap();
    assert_eq!(sz, 3);
    // generate() with a seed is reproducible; bad options are Rhai errors that change nothing.
    let mut a = session();
    let mut b = session();
    for x in [&mut a, &mut b] {
        let placed = x
            .run_rhai("t.rhai", "generate(#{number: 200, radius: [0.9e-3, 1.1e-3], gauss: true, cutoff: [0.75, 1.25], box: [0, 0.02, 0, 0.02, 0, 0.02], seed: 9}).placed")
            .unwrap()
            .as_int()
            .unwrap();
        assert_eq!(placed, 200);
    }
    assert_eq!(a.model().world.balls().pos, b.model().world.balls().pos);
    let before = fingerprint(&a);
    assert!(a
        .run_rhai(
            "t.rhai",
            "generate(#{number: 10, radius: 1e-3, box: [0, 1e-3, 0, 1, 0, 1], seed: 4})"
        )
        .is_err());
    assert!(a
        .run_rhai("t.rhai", "generate(#{number: 10, radius: 1e-3, colour: 3})")
        .is_err());
    assert!(a.run_rhai("t.rhai", "expand(1.2)").is_err());
    assert_eq!(fingerprint(&a), before);
}

/// A Gaussian pack between two walls made with commands, then `model solve servo TOL`.
const SERVO_SLOT: &str = "model seed 3
model domain extent 0 6e-3 0 6e-3 -1e-3 9e-3 condition periodic periodic stop
wall create name bottom position (0,0,0) normal (0,0,1)
wall create name top position (0,0,8e-3) normal (0,0,-1)
contact model linear kn 1e5 ks 0 friction 0
ball generate number 137 radius 0.45e-3 0.55e-3 gauss cutoff 0.75 1.25 box 0 6e-3 0 6e-3 0 8e-3
ball expand porosity 0.40 box 0 6e-3 0 6e-3 0 8e-3
contact model linear kn 1e5 ks 5e4 friction 0.5
model damping local 0.7
wall servo name top stress 2e4 velocity-max 0.05";

#[test]
fn solve_servo_command_and_per_ball_stress() {
    let mut s = session();
    let out = ok(&mut s, SERVO_SLOT);
    println!("{out}");
    assert!(
        out.contains("placed 137 balls") && out.contains("expanded radii"),
        "{out}"
    );
    let out = ok(&mut s, "model solve servo 0.005 ratio 1e-4 cycles 100000");
    println!("{out}");
    assert!(out.contains("criteria met"), "{out}");
    let (top, bottom, gap, area) = {
        let m = s.model();
        let w = &m.world;
        let (t, b) = (
            w.wall_index("top").unwrap(),
            w.wall_index("bottom").unwrap(),
        );
        (
            w.wall_stress(t).unwrap(),
            w.wall_stress(b).unwrap(),
            w.walls()[t].point.z - w.walls()[b].point.z,
            w.wall_area(t).unwrap(),
        )
    };
    println!("top {top:.1} Pa, bottom {bottom:.1} Pa, gap {gap:.4e} m, area {area:.4e} m2");
    assert!((top / 2e4 - 1.0).abs() <= 0.005, "{top}");
    // No gravity: the fixed floor carries the same load.
    assert!((bottom / 2e4 - 1.0).abs() <= 0.01, "{bottom}");
    assert!(
        (area - 36e-6).abs() < 1e-12,
        "area of the plane inside the periodic domain"
    );
    // b.stress is the mean of b.stress_tensor and agrees with the bulk ball_stresses(); the sum
    // of V_b sigma_b over the balls is the Love-Weber sum over every contact, which for a pack
    // in equilibrium between the walls is sigma_wall x A x gap.
    let r = s
        .run_rhai(
            "t.rhai",
            "let ids = ids(); let bulk = ball_stresses(); let worst = 0.0; let vzz = 0.0; let scale = 0.0;
             for k in 0..ids.len() {
                 let b = ball(ids[k]);
                 let t = b.stress_tensor;
                 let m = (t[0][0] + t[1][1] + t[2][2]) / 3.0;
                 let d = (b.stress - bulk[k]).abs() + (m - b.stress).abs();
                 if d > worst { worst = d; }
                 if b.stress.abs() > scale { scale = b.stress.abs(); }
                 vzz += 4.0 / 3.0 * PI() * b.radius ** 3 * t[2][2];
             }
             [worst / scale, vzz]",
        )
        .unwrap()
        .cast::<rhai::Array>();
    let (rel, vzz) = (r[0].as_float().unwrap(), r[1].as_float().unwrap());
    let expect = top * area * gap;
    println!("b.stress vs ball_stresses: {rel:.2e} relative; sum V_b s_zz {vzz:.5e} vs s A h {expect:.5e}");
    assert!(rel < 1e-12, "{rel}");
    assert!((vzz / expect - 1.0).abs() < 0.02, "{vzz} vs {expect}");

    // Measurements as history quantities: the last sample is the measurement now.
    ok(
        &mut s,
        "measure create name core box 0 6e-3 0 6e-3 1e-3 5e-3
         history add name n measure.porosity name core every 10
         history add name szz measure.stress-zz name core every 10
         history add name c measure.coordination name core every 10
         model cycle 20",
    );
    let r = s
        .run_rhai(
            "t.rhai",
            r#"let m = measure("core"); [history_values("n")[-1], m.porosity, history_values("szz")[-1], m.stress[2][2],
              history_values("c")[-1], m.coordination, history_values("n").len()]"#,
        )
        .unwrap()
        .cast::<rhai::Array>();
    let v: Vec<f64> = r
        .iter()
        .map(|x| x.as_float().unwrap_or_else(|_| x.as_int().unwrap() as f64))
        .collect();
    println!(
        "history vs measure now: porosity {} / {}, szz {} / {}, coordination {} / {}",
        v[0], v[1], v[2], v[3], v[4], v[5]
    );
    assert!(v[6] >= 2.0, "{} samples", v[6]);
    // Samples are taken at multiples of `every`, up to 9 steps before now: nearly the same state.
    assert!((v[0] - v[1]).abs() < 1e-5 && (v[0] - 0.40).abs() < 0.05);
    assert!(
        (v[2] / v[3] - 1.0).abs() < 1e-3 && (v[3] / 2e4 - 1.0).abs() < 0.1,
        "{} {}",
        v[2],
        v[3]
    );
    assert!((v[4] - v[5]).abs() < 0.05 && v[5] > 3.0);
}

#[test]
fn produced_counts_per_face() {
    let mut s = session();
    ok(
        &mut s,
        "model domain extent 0 0.1 0 0.1 0 0.1 condition destroy periodic destroy\n\
         ball create position (0.09,0.05,0.05) radius 0.004\n\
         ball create position (0.05,0.05,0.012) radius 0.004\n\
         ball create position (0.05,0.05,0.05) radius 0.004\n\
         model timestep fix 1e-4",
    );
    let r = s
        .run_rhai(
            "t.rhai",
            "let ids = ids(); let a = ball(ids[0]); a.vel = vec3(0.5, 0.0, 0.0); let b = ball(ids[1]); b.vel = vec3(0.0, 0.0, -0.5);
             let c = ball(ids[2]); c.vel = vec3(0.0, 0.5, 0.0);
             cycle(400);
             import \"measure\" as ms; let p = ms::produced_report();
             [p[\"x-low\"], p[\"x-high\"], p[\"y-low\"], p[\"y-high\"], p[\"z-low\"], p[\"z-high\"], p.total, ball_count()]",
        )
        .unwrap()
        .cast::<rhai::Array>();
    let v: Vec<i64> = r.iter().map(|x| x.as_int().unwrap()).collect();
    println!("produced per face x-,x+,y-,y+,z-,z+, total, left: {v:?}");
    // 0.02 m at 0.5 m/s in 0.04 s: the first two cross a destroy face, the third wraps in y.
    assert_eq!(v, vec![0, 1, 0, 0, 1, 0, 2, 1]);
    assert_eq!(s.model().world.domain().produced, [0, 1, 0, 0, 1, 0]);
}
