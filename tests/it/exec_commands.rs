//! Every wired command and keyword, parsed and executed through a session: abbreviations,
//! aliases, substitutions, ranges, continuation, errors with exact positions, and the
//! "nothing lost" rule (a failing command changes nothing).

use ballast::core::{Condition, LawKind, ServoTarget, Timestep, WallShape};
use ballast::exec::{ErrorKind, Host, HostError};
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

fn fails(s: &mut Session, text: &str) -> ballast::exec::ExecError {
    match s.run_commands("t.dem", text) {
        Ok(()) => panic!("expected an error from:\n{text}"),
        Err(e) => e,
    }
}

/// A world fingerprint for "nothing changed" checks.
fn fingerprint(s: &Session) -> String {
    let m = s.model();
    let w = &m.world;
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        w.balls().pos,
        w.balls().vel,
        w.balls().radius,
        w.balls().mass,
        w.balls().fixity,
        w.walls()
            .iter()
            .map(|w| (&w.name, w.point, w.vel, &w.servo, w.area))
            .collect::<Vec<_>>(),
        w.materials(),
        w.gravity(),
        w.timestep(),
        (w.step_count(), w.time(), w.seed())
    )
}

#[test]
fn model_commands() {
    let mut s = session();
    ok(
        &mut s,
        "model domain extent -1 1 -2 2 -3 3 condition destroy periodic stop",
    );
    {
        let w = &s.model().world;
        assert_eq!(
            w.domain().condition,
            [Condition::Destroy, Condition::Periodic, Condition::Stop]
        );
        assert_eq!(w.domain().hi.y, 2.0);
    }
    ok(&mut s, "model dom ext -1 1 -1 1 -1 1 cond per");
    assert_eq!(s.model().world.domain().condition, [Condition::Periodic; 3]);
    let e = fails(
        &mut s,
        "model domain extent -1 1 -1 1 -1 1 condition stop stop",
    );
    assert_eq!((e.error.line, e.error.col), (1, 46), "{e}");
    assert!(
        e.error.message.contains("one value (all axes) or three"),
        "{e}"
    );
    let e = fails(&mut s, "model domain extent 1 -1 -1 1 -1 1");
    assert!(e.error.message.contains("upper bound"), "{e}");

    ok(&mut s, "model seed 42");
    assert_eq!(s.model().world.seed(), 42);
    ok(&mut s, "model random 7"); // alias
    assert_eq!(s.model().world.seed(), 7);
    ok(&mut s, "model gravity (0,0,-9.81)");
    assert_eq!(s.model().world.gravity().z, -9.81);
    ok(&mut s, "model grav 1 2 3");
    assert_eq!(s.model().world.gravity().x, 1.0);
    ok(&mut s, "model timestep fix 1e-6");
    assert_eq!(s.model().world.timestep(), Timestep::Fixed(1e-6));
    ok(&mut s, "model timestep auto safety 0.5");
    assert_eq!(
        s.model().world.timestep(),
        Timestep::Auto {
            safety: 0.5,
            interval: 1
        }
    );
    ok(&mut s, "model ti au");
    assert_eq!(
        s.model().world.timestep(),
        Timestep::Auto {
            safety: 0.8,
            interval: 1
        }
    );
    let e = fails(&mut s, "model timestep auto safety 2");
    assert_eq!(e.kind, ErrorKind::Model);
    let e = fails(&mut s, "model timestep fix 1e-6 auto");
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");

    ok(&mut s, "ball create position (0,0,0) radius 0.1");
    ok(&mut s, "model damping local 0.7 viscous 0.5");
    assert_eq!(s.model().world.balls().damp[0], 0.7);
    assert_eq!(s.model().world.viscous_damping(), 0.5);
    let e = fails(&mut s, "model damping local 1.5");
    assert!(e.error.message.contains("0 <= alpha < 1"), "{e}");

    ok(
        &mut s,
        "model gravity 0 0 -9.81\nmodel timestep fix 1e-4\nmodel cycle 10",
    );
    assert_eq!(s.model().world.step_count(), 10);
    ok(&mut s, "model step 5"); // alias
    assert_eq!(s.model().world.step_count(), 15);
    ok(&mut s, "model cycle 4 calm 2");
    assert_eq!(
        s.model().world.balls().vel[0].norm(),
        0.0,
        "calm zeroes velocities every 2 steps"
    );
    let e = fails(&mut s, "model cycle -3");
    assert_eq!((e.error.line, e.error.col), (1, 13), "{e}");

    // A solve stopped by a limit before its criteria hold is an error (exit code 1) that keeps
    // its steps; a lone ball has no contact, so the ratio criterion is hopeless and said so.
    let e = fails(&mut s, "model solve cycles 20 ratio 1e-3");
    assert_eq!(e.kind, ErrorKind::Model);
    assert!(
        e.to_string()
            .contains("stopped at a limit after 20 steps, criteria not met"),
        "{e}"
    );
    assert!(e.to_string().contains("the 20 steps taken are kept"), "{e}");
    let out = s.take_output();
    assert!(
        out.contains("warning: solve: no contact carries a force (unbalanced ratio inf)"),
        "{out}"
    );
    assert_eq!(s.model().world.step_count(), 39);
    let e = fails(&mut s, "model solve time 1e-3");
    assert!(e.to_string().contains("after 10 steps"), "{e}");
    s.take_output();
    let e = fails(&mut s, "model solve servo 0.01");
    assert!(
        e.error.message.contains("no wall is servo-controlled"),
        "{e}"
    );

    ok(&mut s, "model threads 2");
    assert_eq!(s.model().world.threads(), 2);
    let out = ok(&mut s, "model list");
    for k in [
        "balls      1",
        "step       ",
        "timestep",
        "kinetic",
        "unbalanced",
        "threads    2",
    ] {
        assert!(out.contains(k), "{k} in {out}");
    }
    ok(&mut s, "model new");
    assert_eq!(s.model().world.balls().len(), 0);
    assert_eq!(s.model().world.seed(), 7, "model new keeps the seed");
}

#[test]
fn ball_commands_and_ranges() {
    let mut s = session();
    ok(
        &mut s,
        "ball create position (0,0,0) radius 0.1\n\
         ball cre pos 1 0 0 rad 0.2 group big\n\
         ball create position=(2,0,0), radius=0.3, group='big'\n\
         ball create position (3,0,0) radius 0.1 group small",
    );
    assert_eq!(s.model().world.balls().len(), 4);
    assert_eq!(s.model().world.groups(), ["default", "big", "small"]);
    ok(
        &mut s,
        "ball attribute density 1000 damp 0.3 velocity (1,2,3) spin (0,0,1) force-applied (0,0,-1)",
    );
    {
        let w = &s.model().world;
        assert!((w.balls().density(3) - 1000.0).abs() < 1e-9);
        assert_eq!(w.balls().damp[2], 0.3);
        assert_eq!(w.balls().vel[1].y, 2.0);
        assert_eq!(w.balls().spin[0].z, 1.0);
        assert_eq!(w.balls().force_applied[0].z, -1.0);
    }
    ok(&mut s, "ball attr rad mult 2 range group big");
    {
        let w = &s.model().world;
        assert_eq!(w.balls().radius[..], [0.1, 0.4, 0.6, 0.1]);
        assert!((w.balls().density(1) - 1000.0).abs() < 1e-6, "density kept");
    }
    ok(&mut s, "ball initialize radius 0.5 range id 0"); // alias
    assert_eq!(s.model().world.balls().radius[0], 0.5);
    ok(
        &mut s,
        "ball attribute velocity (9,9,9) range position-x 0.5 2.5 group big",
    );
    assert_eq!(s.model().world.balls().vel[1].x, 9.0);
    assert_eq!(s.model().world.balls().vel[2].x, 9.0);
    assert_eq!(s.model().world.balls().vel[3].x, 1.0);
    ok(&mut s, "ball fix velocity-x spin range id 1 2");
    assert_eq!(s.model().world.balls().fixity[1], 1 | 8 | 16 | 32);
    ok(&mut s, "ball free vel-x range id 1");
    assert_eq!(s.model().world.balls().fixity[1], 8 | 16 | 32);
    ok(&mut s, "ball fix velocity");
    assert_eq!(s.model().world.balls().fixity[0], 7);
    let out = ok(&mut s, "ball list range group big");
    assert!(out.starts_with("2 ball(s)"), "{out}");
    let out = ok(&mut s, "ball list range position-x -1 0.5");
    assert!(out.starts_with("1 ball(s)"), "{out}");
    let e = fails(&mut s, "ball list range group nosuch");
    assert_eq!((e.error.line, e.error.col), (1, 17), "{e}");
    let e = fails(&mut s, "ball delete range name top");
    assert!(e.error.message.contains("selects walls"), "{e}");
    let out = ok(&mut s, "ball delete range id 0 1");
    assert!(out.contains("2 ball(s) deleted"), "{out}");
    assert_eq!(*s.model().world.balls().id, [2, 3]);
    ok(&mut s, "ball delete");
    assert_eq!(s.model().world.balls().len(), 0);
}

#[test]
fn bad_ball_values_change_nothing() {
    let mut s = session();
    ok(
        &mut s,
        "ball create position (0,0,0) radius 0.1\nball create position (1,0,0) radius 0.1",
    );
    let before = fingerprint(&s);
    for (text, col) in [
        ("ball create position (0,0,0) radius -1", 37),
        ("ball attribute density 2000 damp 1.5", 34),
        ("ball attribute density -5 velocity (1,0,0)", 24),
        ("ball attribute radius 0", 23),
        ("ball attribute radius multiply -2", 32),
        ("ball attribute velocity (1,0,0) range group nope", 39),
    ] {
        let e = fails(&mut s, text);
        assert_eq!((e.error.line, e.error.col), (1, col), "{text}: {e}");
        assert_eq!(e.kind, ErrorKind::Model, "{text}");
        assert_eq!(fingerprint(&s), before, "{text} changed the model");
    }
    // Parse errors too.
    for text in [
        "ball create position (0,0) radius 1",
        "ball creat position (0,0,0) radius 1 extra",
        "ball attribute",
    ] {
        let e = fails(&mut s, text);
        assert_eq!(e.kind, ErrorKind::Parse, "{text}: {e}");
        assert_eq!(fingerprint(&s), before, "{text} changed the model");
    }
    // A group is not created by a failing command.
    assert_eq!(s.model().world.groups().len(), 1);
}

#[test]
fn wall_commands() {
    let mut s = session();
    ok(&mut s, "model domain extent 0 1 0 1 0 1");
    ok(
        &mut s,
        "wall create plane name floor position (0,0,0) normal (0,0,2) kn 1e6 ks 5e5 friction 0.2",
    );
    {
        let m = s.model();
        let w = &m.world.walls()[0];
        assert_eq!(w.normal.z, 1.0, "normalised");
        let m = w.material.as_ref().unwrap();
        assert_eq!((m.kn, m.ks, m.friction), (1e6, 5e5, 0.2));
        assert_eq!(w.friction, Some(0.2));
    }
    ok(&mut s, "wall create name lid pos (0.5,0.5,1) norm (0,0,-1) shear 1e9 poisson 0.3 extent 0 1 0 0.5 0 1");
    {
        let m = s.model();
        let w = &m.world.walls()[1];
        assert!(
            matches!(w.shape, WallShape::Rect { half_u, half_v, .. } if half_u == 0.5 && half_v == 0.25),
            "{:?}",
            w.shape
        );
        assert_eq!(w.point.y, 0.25, "the rectangle is centred in the extent");
        assert_eq!(w.point.z, 1.0);
        let m = w.material.as_ref().unwrap();
        assert_eq!((m.shear_modulus, m.poisson), (1e9, 0.3));
    }
    let before = fingerprint(&s);
    let e = fails(
        &mut s,
        "wall create plane name floor position (0,0,0) normal (0,0,1)",
    );
    assert!(e.error.message.contains("exists already"), "{e}");
    let e = fails(
        &mut s,
        "wall create name w2 position (0,0,0) normal (0,0,0)",
    );
    assert_eq!((e.error.line, e.error.col), (1, 46), "{e}");
    let e = fails(
        &mut s,
        "wall create name w2 position (0,0,0) normal (1,1,0) extent 0 1 0 1 0 1",
    );
    assert!(e.error.message.contains("normal along x, y or z"), "{e}");
    let e = fails(
        &mut s,
        "wall create name w2 position (0,0,0) normal (0,0,1) kn 1e6 shear 1e9",
    );
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");
    let e = fails(
        &mut s,
        "wall create name w2 position (0,0,0) normal (0,0,1) kn -1",
    );
    assert_eq!(e.kind, ErrorKind::Model, "{e}");
    assert_eq!(fingerprint(&s), before);

    ok(&mut s, "wall attribute velocity (0,0,-0.1) name lid");
    assert_eq!(s.model().world.walls()[1].vel.z, -0.1);
    assert_eq!(s.model().world.walls()[0].vel.z, 0.0);
    ok(&mut s, "wall attr spin (0,0,1)");
    assert!(s.model().world.walls().iter().all(|w| w.spin.z == 1.0));
    let e = fails(&mut s, "wall attribute velocity (0,0,1) name nosuch");
    assert_eq!((e.error.line, e.error.col), (1, 38), "{e}");
    assert!(e.error.message.contains("walls: floor, lid"), "{e}");

    ok(
        &mut s,
        "wall servo name lid stress 1e5 gain 0.3 velocity-max 0.05",
    );
    {
        let sv = s.model().world.walls()[1].servo.clone().unwrap();
        assert_eq!(
            (sv.target, sv.gain, sv.velocity_max),
            (ServoTarget::Stress(1e5), 0.3, 0.05)
        );
    }
    ok(&mut s, "wall servo name floor force 10 area 2");
    assert_eq!(
        s.model().world.walls()[0].servo.as_ref().unwrap().target,
        ServoTarget::Force(10.0)
    );
    assert_eq!(s.model().world.walls()[0].area, Some(2.0));
    ok(&mut s, "wall servo name floor off");
    assert!(s.model().world.walls()[0].servo.is_none());
    let e = fails(&mut s, "wall servo name lid stress -5");
    assert_eq!(e.kind, ErrorKind::Model, "{e}");
    let e = fails(&mut s, "wall servo name lid stress 5 force 3");
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");
    let out = ok(&mut s, "wall list");
    assert!(
        out.contains("lid: rectangle") && out.contains("servo stress 1.0000e5 Pa"),
        "{out}"
    );

    ok(&mut s, "wall delete name floor");
    assert_eq!(s.model().world.walls().len(), 1);
    let e = fails(&mut s, "wall delete name floor");
    assert_eq!((e.error.line, e.error.col), (1, 18), "{e}");

    ok(&mut s, "wall generate box 0 1 0 2 0 3 name 'box' kn 1e6");
    {
        let w = &s.model().world;
        let names: Vec<&str> = w.walls().iter().map(|w| w.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "lid",
                "box-x-low",
                "box-x-high",
                "box-y-low",
                "box-y-high",
                "box-z-low",
                "box-z-high"
            ]
        );
        let top = &w.walls()[6];
        assert_eq!(
            (top.point.z, top.normal.z, top.area),
            (3.0, -1.0, Some(2.0))
        );
        assert_eq!(w.walls()[1].normal.x, 1.0, "normals point inward");
    }
    let before = fingerprint(&s);
    let e = fails(&mut s, "wall generate box 0 1 0 2 0 3 name 'box'");
    assert!(e.error.message.contains("exists already"), "{e}");
    let e = fails(&mut s, "wall gen box 0 1 0 2 3 0");
    assert!(e.error.message.contains("axis z"), "{e}");
    assert_eq!(fingerprint(&s), before);
    ok(&mut s, "wall generate box 0 1 0 1 0 1");
    assert!(s.model().world.wall_index("z-high").is_some());
}

#[test]
fn contact_commands() {
    let mut s = session();
    ok(
        &mut s,
        "contact model linear kn 1e6 ks 2e5 friction 0.4 damp-normal 0.1 damp-shear 0.2",
    );
    {
        let w = &s.model().world;
        assert_eq!(w.law(), LawKind::Linear);
        let m = &w.materials()[0];
        assert_eq!(
            (m.kn, m.ks, m.friction, m.damp_normal, m.damp_shear),
            (1e6, 2e5, 0.4, 0.1, 0.2)
        );
    }
    ok(&mut s, "contact model linear kn 1e6 restitution 0.5");
    let beta = ballast::core::contact::damping_ratio_for_restitution(LawKind::Linear, 0.5).unwrap();
    assert_eq!(s.model().world.materials()[0].damp_normal, beta);
    assert_eq!(s.model().world.materials()[0].ks, 1e6, "ks defaults to kn");
    ok(
        &mut s,
        "contact mod hertz shear 2e10 poisson 0.25 friction 0.5 rest 0.8",
    );
    {
        let w = &s.model().world;
        assert_eq!(w.law(), LawKind::Hertz);
        let beta =
            ballast::core::contact::damping_ratio_for_restitution(LawKind::Hertz, 0.8).unwrap();
        let m = &w.materials()[0];
        assert_eq!(
            (m.shear_modulus, m.poisson, m.friction, m.damp_normal),
            (2e10, 0.25, 0.5, beta)
        );
    }
    ok(&mut s, "ball create position (0,0,0) radius 1 group sand");
    ok(&mut s, "contact model hertz shear 1e9 range group sand");
    assert_eq!(s.model().world.materials()[1].shear_modulus, 1e9);
    assert_eq!(s.model().world.materials()[0].shear_modulus, 2e10);
    let before = fingerprint(&s);
    let e = fails(&mut s, "contact model hertz shear 1e9 poisson 0.7");
    assert!(e.error.message.contains("poisson"), "{e}");
    let e = fails(&mut s, "contact model linear kn 1e6 restitution 0");
    assert!(e.error.message.contains("restitution"), "{e}");
    let e = fails(
        &mut s,
        "contact model linear kn 1e6 restitution 0.5 damp-normal 0.1",
    );
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");
    let e = fails(&mut s, "contact model linear kn 1e6 range id 1 3");
    assert!(e.error.message.contains("only `range group G`"), "{e}");
    let e = fails(&mut s, "contact model brittle kn 1 tension -1");
    assert!(e.error.message.contains("tension"), "{e}");
    assert_eq!(fingerprint(&s), before);
    ok(&mut s, "contact property friction 0.1 range group sand");
    assert_eq!(s.model().world.materials()[1].friction, 0.1);
    assert_eq!(s.model().world.materials()[0].friction, 0.5);
    ok(&mut s, "contact prop fric 0.2");
    assert!(s
        .model()
        .world
        .materials()
        .iter()
        .all(|m| m.friction == 0.2));
    let e = fails(&mut s, "contact property friction -1");
    assert_eq!((e.error.line, e.error.col), (1, 27), "{e}");
}

#[test]
fn substitution_continuation_comments() {
    let mut s = session();
    ok(
        &mut s,
        "define\n  let r = 0.25;\n  let p = vec3(1, 2, 3);\n  let arr = [4, 5, 6];\n  let name = \"top\";\nend\n\
         ball create position @p radius @r   ; a comment\n\
         ball create position @arr &\n   radius [r * 2] ; continued\n\
         ball create position ([r], 0, [1+1]) radius [0.5*r]\n\
         wall create plane name @name position (0,0,0) normal (0,0,-1)",
    );
    {
        let w = &s.model().world;
        assert_eq!(w.balls().pos[0].y, 2.0);
        assert_eq!(w.balls().radius[..], [0.25, 0.5, 0.125]);
        assert_eq!(w.balls().pos[1].z, 6.0);
        assert_eq!(w.balls().pos[2].x, 0.25);
        assert_eq!(w.balls().pos[2].z, 2.0);
        assert_eq!(w.walls()[0].name, "top");
    }
    let e = fails(&mut s, "ball create position (0,0,0) radius @rr");
    assert_eq!((e.error.line, e.error.col), (1, 37), "{e}");
    assert!(e.error.message.contains("did you mean `r`"), "{e}");
    let e = fails(&mut s, "ball create position (0,0,0) radius [nosuch + 1]");
    assert!(e.error.message.contains("nosuch"), "{e}");
    let e = fails(&mut s, "ball create position (0,0,0) radius [\"text\"]");
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");
    let e = fails(
        &mut s,
        "model cycle\nball create position (0,0,0) radius 1 &\n  bogus 3",
    );
    assert_eq!((e.error.line, e.error.col), (1, 7), "{e}");
}

#[test]
fn files_callbacks_help_and_unwired_commands() {
    let dir = std::env::temp_dir().join(format!("ballast-exec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rhai = dir.join("lib.rhai");
    std::fs::write(&rhai, "let from_script = 5;\nfn add_ball() { command(\"ball create position (0,0,0) radius 0.1\"); }\n").unwrap();
    let dem = dir.join("setup.dem");
    std::fs::write(
        &dem,
        "ball create position (0,0,1) radius 0.2\nmodel gravity 0 0 -1\n",
    )
    .unwrap();
    let bad = dir.join("bad.dem");
    std::fs::write(&bad, "model new\nball create position (0,0,0) radius -2\n").unwrap();
    let mut s = session();
    ok(
        &mut s,
        &format!(
            "script call '{}'\nprogram call \"{}\"",
            rhai.display(),
            dem.display()
        ),
    );
    assert_eq!(s.model().world.balls().len(), 1);
    assert_eq!(s.global("from_script").unwrap().as_int().unwrap(), 5);
    ok(&mut s, "define\n  add_ball();\nend");
    assert_eq!(s.model().world.balls().len(), 2);
    let e = fails(&mut s, &format!("program call '{}'", bad.display()));
    assert_eq!(e.error.line, 2, "{e}");
    assert!(e.error.file.ends_with("bad.dem"), "{e}");
    assert!(
        e.notes[0].contains("in the file called at t.dem:1:1"),
        "{e}"
    );
    let e = fails(&mut s, "program call nosuchfile.dem");
    assert!(e.error.message.contains("cannot read"), "{e}");
    // A file that calls itself stops at the depth limit instead of overflowing the stack.
    let rec = dir.join("rec.dem");
    std::fs::write(&rec, format!("program call '{}'\n", rec.display())).unwrap();
    let e = fails(&mut s, &format!("program call '{}'", rec.display()));
    assert!(e.to_string().contains("levels deep"), "{e}");

    ok(&mut s, "define\n  let calls = 0;\n  fn tick() { calls += 1; }\nend\nmodel timestep fix 1e-3\ncallback add tick every 3\nmodel cycle 10");
    assert_eq!(s.global("calls").unwrap().as_int().unwrap(), 3);
    ok(&mut s, "callback remove tick\nmodel cycle 10");
    assert_eq!(s.global("calls").unwrap().as_int().unwrap(), 3);
    let e = fails(&mut s, "callback add tik");
    assert!(e.error.message.contains("did you mean `tick`"), "{e}");
    let e = fails(&mut s, "callback remove tick");
    assert_eq!((e.kind, e.exit_code()), (ErrorKind::Model, 1), "{e}");
    assert!(
        matches!(
            s.host().callback_remove("tick"),
            Err(HostError::NotFound(_))
        ),
        "removing a callback that is not one"
    );
    let e = fails(&mut s, "callback add tick every 0");
    assert_eq!((e.error.line, e.error.col), (1, 25), "{e}");

    let out = ok(&mut s, "help");
    assert!(out.contains("ball") && out.contains("help rhai"), "{out}");
    let out = ok(&mut s, "help ball gen");
    assert!(out.contains("ball generate"), "{out}");
    let out = ok(&mut s, "help rhai");
    assert!(
        out.contains("balls_in") && out.contains("positions()"),
        "{out}"
    );
    let out = ok(&mut s, "help globals");
    assert!(out.contains("FISH"), "{out}");
    let e = fails(&mut s, "help nosuchtopic");
    assert_eq!(e.kind, ErrorKind::Parse);

    // Commands of later issues: each is either wired (and then runs or fails like any other
    // command: positioned, model unchanged) or says it is not available yet.
    let save = dir.join("x.bin");
    for (text, name) in [
        (format!("model save '{}'", save.display()), "model save"),
        (
            format!("model restore '{}'", save.display()),
            "model restore",
        ),
        ("model restore 'no/such/file.bin'".into(), "model restore"),
        (
            "ball generate number 5 radius 0.1 box 0 1 0 1 0 1".into(),
            "ball generate",
        ),
        (
            "ball distribute porosity 0.4 radius 0.1".into(),
            "ball distribute",
        ),
        ("ball expand porosity 0.4".into(), "ball expand"),
        (
            "contact bond normal-strength 1 shear-strength 1".into(),
            "contact bond",
        ),
        (
            "contact parallel-bond kn 1 normal-strength 1 shear-strength 1".into(),
            "contact parallel-bond",
        ),
        ("measure list".into(), "measure list"),
        ("history list".into(), "history list"),
        (
            format!("plot balls file '{}'", dir.join("a.png").display()),
            "plot balls",
        ),
        (
            format!("export vtk '{}'", dir.join("out").display()),
            "export vtk",
        ),
    ] {
        let before = fingerprint(&s);
        if let Err(e) = s.run_commands("t.dem", &text) {
            assert_eq!(
                (e.error.file.as_str(), e.error.line),
                ("t.dem", 1),
                "{text}: {e}"
            );
            assert!(e.to_string().contains("t.dem:1:"), "{text}: {e}");
            assert!(
                matches!(e.kind, ErrorKind::Parse | ErrorKind::Model),
                "{text}: {e}"
            );
            if e.error.message.contains("is not available yet") {
                assert!(e.error.message.contains(name), "{text}: {e}");
            }
            assert_eq!(
                fingerprint(&s),
                before,
                "{text} failed but changed the model: {e}"
            );
        }
        s.take_output();
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_refused_step_leaves_the_model_as_before_it() {
    let mut s = session();
    ok(
        &mut s,
        "contact model linear kn 1e9\nball create position (0,0,0) radius 0.01\nball create position (0.019,0,0) radius 0.01\n\
         ball attribute density 1\nmodel timestep fix 1",
    );
    let before = fingerprint(&s);
    let e = fails(&mut s, "model cycle 10");
    assert_eq!(e.kind, ErrorKind::Model, "{e}");
    assert_eq!(e.exit_code(), 1);
    assert!(e.error.message.contains("step 1"), "{e}");
    assert_eq!(fingerprint(&s), before);
}

/// A solve whose criteria hold ends normally, with no warning when a contact carries force
/// from the first step (a ball resting on a floor).
#[test]
fn solve_met_prints_and_succeeds() {
    let mut s = session();
    ok(
        &mut s,
        "model gravity 0 0 -9.81\nwall create plane name floor position (0,0,0) normal (0,0,1)\n\
         ball create position (0,0,0.0999) radius 0.1\nmodel damping local 0.7",
    );
    let out = ok(&mut s, "model solve ratio 1e-3 cycles 100000");
    assert!(out.starts_with("solve: criteria met after"), "{out}");
    assert!(!out.contains("warning"), "{out}");
}

/// `ball expand` that fails in a later round (the balls outgrow the periodic cell) leaves the
/// model as it was: radii, positions, contacts, time and step.
#[test]
fn failed_expand_changes_nothing() {
    let mut s = session();
    ok(
        &mut s,
        "model domain extent 0 0.01 0 0.01 0 0.01 condition periodic\n\
         ball create position (0.0025,0.005,0.005) radius 0.0022\n\
         ball create position (0.0075,0.005,0.005) radius 0.0022\nmodel cycle 3",
    );
    let before = fingerprint(&s);
    let contacts = s.model().world.contacts().len();
    let e = fails(&mut s, "ball expand porosity 0.2");
    assert!(e.to_string().contains("periodic axis"), "{e}");
    assert_eq!(fingerprint(&s), before, "a failed expand changed the model");
    assert_eq!(s.model().world.contacts().len(), contacts);
    // The model still steps as before.
    ok(&mut s, "model cycle 2");
    assert_eq!(s.model().world.step_count(), 5);
}

/// `model new` removes the callbacks (functions and globals stay): the old model's callback
/// never fires in the new model.
#[test]
fn model_new_clears_callbacks() {
    let mut s = session();
    ok(
        &mut s,
        "define\n  let hits = 0;\n  fn count() { hits += 1; }\nend\ncallback add count every 1\n\
         ball create position (0,0,0) radius 0.1\nmodel cycle 4",
    );
    assert_eq!(s.eval("hits").unwrap().as_int().unwrap(), 4);
    ok(
        &mut s,
        "model new\nball create position (0,0,0) radius 0.1\nmodel cycle 3",
    );
    assert_eq!(
        s.eval("hits").unwrap().as_int().unwrap(),
        4,
        "the old callback fired in the new model"
    );
    let e = fails(&mut s, "callback remove count");
    assert_eq!(e.kind, ErrorKind::Model, "{e}");
    match s.host().callback_remove("count") {
        Err(HostError::NotFound(m)) => assert!(m.contains("there are none"), "{m}"),
        other => panic!("expected NotFound, got {other:?}"),
    }
    // The function is kept and can be added again.
    ok(&mut s, "callback add count\nmodel cycle 2");
    assert_eq!(s.eval("hits").unwrap().as_int().unwrap(), 6);
}

/// A callback cannot step the model: Rhai's `cycle()` and `solve()` and a `model cycle`
/// command inside a callback stop the cycle with an error naming the callback, after the
/// steps before it; nothing recurses.
#[test]
fn callback_cannot_step_the_model() {
    for (body, what) in [
        ("cycle(5);", "`cycle`"),
        ("solve();", "`solve`"),
        ("command(\"model cycle 3\");", "`cycle`"),
    ] {
        let mut s = session();
        ok(
            &mut s,
            &format!("define\n  fn cb() {{ {body} }}\nend\ncallback add cb every 2\nball create position (0,0,0) radius 0.1"),
        );
        let e = fails(&mut s, "model cycle 10");
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("{what} inside callback `cb`")),
            "{body}: {msg}"
        );
        assert!(msg.contains("cannot step the model"), "{body}: {msg}");
        assert_eq!(
            s.model().world.step_count(),
            2,
            "{body}: the cycle stops after the step the callback followed"
        );
        // Stepping from the top level works again afterwards.
        ok(&mut s, "callback remove cb\nmodel cycle 1");
        assert_eq!(s.model().world.step_count(), 3);
    }
}
