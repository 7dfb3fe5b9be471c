//! `ball generate|distribute|expand`, `measure create|list`, `wall servo`, and their Rhai
//! functions, through a session: reports, warnings, reproducibility, bad input that changes
//! nothing.
use ballast::script::{Session, SessionOptions};

fn session() -> Session {
    Session::new(SessionOptions { capture: true, ..Default::default() })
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
        w.balls.pos,
        w.balls.radius,
        w.walls.iter().map(|w| (&w.name, w.point, w.vel, &w.servo, w.area)).collect::<Vec<_>>(),
        w.groups,
        w.measures,
        w.rng,
        (w.step, w.time, w.seed)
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
    assert_eq!(a.model().world.balls.pos, b.model().world.balls.pos);
    assert_eq!(a.model().world.balls.radius, b.model().world.balls.radius);
    // A full box: a warning, not an error.
    let mut c = session();
    let out = ok(&mut c, "ball generate number 300 radius 1e-3 box 0 6e-3 0 6e-3 0 6e-3 tries 3000");
    assert!(out.starts_with("warning: placed"), "{out}");
    // A group is created for the new balls.
    ok(&mut c, "ball generate number 2 radius 1e-4 box 0.1 0.2 0.1 0.2 0.1 0.2 group grains");
    let m = c.model();
    assert_eq!(m.world.groups.last().map(String::as_str), Some("grains"));
}

#[test]
fn bad_generation_input_changes_nothing() {
    let mut s = session();
    ok(&mut s, "model seed 3\nball generate number 20 radius 1e-3 box 0 0.02 0 0.02 0 0.02");
    let before = fingerprint(&s);
    let e = fails(&mut s, "ball generate number 10 radius 1e-3 box 0 1.5e-3 0 1 0 1 group newgroup");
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
    let e = fails(&mut s, "ball distribute porosity 1.5 radius 1e-3 box 0 0.01 0 0.01 0 0.01");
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
        assert!((m.world.walls[0].vel.z + 0.2).abs() < 1e-12, "approaches at the cap");
    }
    ok(&mut s, "wall servo name top off");
    let m = s.model();
    assert!(m.world.walls[0].servo.is_none());
    assert_eq!(m.world.walls[0].vel.z, 0.0, "off stops the wall");
}

#[test]
fn measure_commands_and_rhai_functions() {
    let mut s = session();
    ok(&mut s, "model seed 1\nmodel domain extent 0 0.02 0 0.02 0 0.02 condition periodic\n\
                contact model linear kn 1e4 ks 0 friction 0\n\
                ball distribute porosity 0.45 radius 1e-3 box 0 0.02 0 0.02 0 0.02");
    let out = ok(&mut s, "measure create name all box 0 0.02 0 0.02 0 0.02\nmeasure create name core position (0.01,0.01,0.01) radius 0.005\nmeasure list");
    assert!(out.contains("measure all") && out.contains("porosity") && out.contains("coordination"), "{out}");
    let before = fingerprint(&s);
    let e = fails(&mut s, "measure create name all box 0 1 0 1 0 1");
    assert!(e.contains("exists"), "{e}");
    fails(&mut s, "measure create name s position (0,0,0) radius -1");
    fails(&mut s, "measure create name s box 0 0.03 0 0.02 0 0.02");
    assert_eq!(fingerprint(&s), before);
    let n = s.run_rhai("t.rhai", "porosity(#{box: [0.0, 0.02, 0.0, 0.02, 0.0, 0.02]})").unwrap().as_float().unwrap();
    let m = s.run_rhai("t.rhai", "measure(\"all\").porosity").unwrap().as_float().unwrap();
    let d = s.run_rhai("t.rhai", "porosity()").unwrap().as_float().unwrap();
    assert_eq!(n, m);
    assert_eq!(n, d);
    assert!((n - 0.45).abs() < 0.01, "{n}");
    let c = s.run_rhai("t.rhai", "let st = contact_force_stats(#{bins: 5}); st.histogram.len()").unwrap().as_int().unwrap();
    assert_eq!(c, 5);
    let faces = s.run_rhai("t.rhai", "produced_faces()[\"z-low\"]").unwrap().as_int().unwrap();
    assert_eq!(faces, 0);
    let sz = s.run_rhai("t.rhai", "measure(#{sphere: [0.01, 0.01, 0.01, 0.005]}).stress.len()").unwrap().as_int().unwrap();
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
    assert_eq!(a.model().world.balls.pos, b.model().world.balls.pos);
    let before = fingerprint(&a);
    assert!(a.run_rhai("t.rhai", "generate(#{number: 10, radius: 1e-3, box: [0, 1e-3, 0, 1, 0, 1], seed: 4})").is_err());
    assert!(a.run_rhai("t.rhai", "generate(#{number: 10, radius: 1e-3, colour: 3})").is_err());
    assert!(a.run_rhai("t.rhai", "expand(1.2)").is_err());
    assert_eq!(fingerprint(&a), before);
}
