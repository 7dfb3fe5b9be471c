//! Restart through the command language: a model with a servo, friction, histories (built-in
//! and a Rhai function), a callback and Rhai globals runs 2,000 steps in one process, or 1,000,
//! `model save`, then `model restore` in a new `ballast` process and 1,000 more: the two final
//! saves agree bit for bit (world, contact history, histories, globals, callbacks). A corrupt
//! or foreign file is refused and changes nothing.
use crate::restart_run::{dir, restart, state_bits, SETUP};
use ballast::io::save::{self, SaveFile};
use ballast::script::{Session, SessionOptions};

#[test]
fn restart_in_a_new_process_is_bit_identical() {
    restart("sav");
}

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

#[test]
fn restore_brings_back_globals_functions_callbacks_and_a_bad_file_changes_nothing() {
    let d = dir("inproc");
    let p = |f: &str| d.join(f).to_string_lossy().into_owned();
    let mut s = session();
    s.run_commands("setup.dem", SETUP).unwrap();
    s.run_commands("t.dem", &format!("model save \"{}\"", p("good.sav")))
        .unwrap();
    let good_step = s.model().world.step_count();
    // Change everything, then restore.
    s.run_commands("t.dem", "model cycle 50\ndefine\n  count = -5;\n  let extra = 1;\n  fn tick() { count += 100; }\nend\n").unwrap();
    s.run_commands("t.dem", &format!("model restore \"{}\"", p("good.sav")))
        .unwrap();
    assert_eq!(s.model().world.step_count(), good_step);
    assert_eq!(s.eval("count").unwrap().as_int().unwrap(), 1000 / 7);
    assert!(
        s.global("extra").is_none(),
        "a global defined after the save survived the restore"
    );
    s.run_commands("t.dem", "model cycle 7").unwrap();
    assert_eq!(
        s.eval("count").unwrap().as_int().unwrap(),
        1000 / 7 + 1,
        "the restored tick() must run"
    );
    assert_eq!(s.eval("label").unwrap().into_string().unwrap(), "run one");
    assert!(
        s.run_commands("t.dem", "define\n  label = \"x\";\nend")
            .is_err(),
        "a restored constant must stay constant"
    );
    let things = s.eval("things").unwrap();
    assert_eq!(things.into_array().unwrap().len(), 5);
    assert!(s.eval("lidz()").unwrap().as_float().is_ok());

    // Bad files: nothing changes.
    let before = (
        s.model().world.step_count(),
        format!("{:?}", s.model().world.balls().pos),
        s.eval("count").unwrap().as_int().unwrap(),
    );
    let hist_before = s.model().output.histories.clone();
    std::fs::write(d.join("junk.sav"), b"not a save").unwrap();
    let mut bytes = std::fs::read(d.join("good.sav")).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 4;
    std::fs::write(d.join("flip.sav"), &bytes).unwrap();
    std::fs::write(d.join("cut.sav"), &bytes[..k]).unwrap();
    for (f, msg) in [
        ("junk.sav", "not a ballast save file"),
        ("flip.sav", "checksum mismatch"),
        ("cut.sav", "truncated"),
        ("missing.sav", "No such file"),
    ] {
        let e = s
            .run_commands("t.dem", &format!("model restore \"{}\"", p(f)))
            .unwrap_err()
            .to_string();
        assert!(e.contains(msg), "{f}: {e}");
        let now = (
            s.model().world.step_count(),
            format!("{:?}", s.model().world.balls().pos),
            s.eval("count").unwrap().as_int().unwrap(),
        );
        assert_eq!(now, before, "{f} changed the model");
        assert_eq!(s.model().output.histories, hist_before);
    }
    // Rhai save/restore.
    s.run_commands(
        "t.dem",
        &format!(
            "define\n  save(\"{}\");\n  count = 0;\n  restore(\"{}\");\nend",
            p("r.sav"),
            p("r.sav")
        ),
    )
    .unwrap();
    assert_eq!(s.eval("count").unwrap().as_int().unwrap(), 1000 / 7 + 1);
    let _ = std::fs::remove_dir_all(&d);
}

/// Bonds (parallel, with their force and moment history), a clump, a fluid grid and a servo:
/// 100 + 300 steps equal 100, save, (300 steps), restore, 300 steps — the whole saved world
/// agrees byte for byte.
#[test]
fn bonds_clumps_fluid_and_servo_restore_exactly() {
    let d = dir("modules");
    let p = |f: &str| d.join(f).to_string_lossy().into_owned();
    let mut s = session();
    s.run_commands(
        "m.dem",
        &format!(
            r#"
model new
model seed 5
model domain extent 0 0.04 0 0.04 0 0.08 condition stop stop stop
contact model linear kn 1e4 ks 5e3 friction 0.5 damp-normal 0.2
model gravity 0 0 -9.81
wall create plane name floor position (0,0,0) normal (0,0,1)
wall create plane name lid position (0,0,0.075) normal (0,0,-1)
ball generate number 150 radius 0.002 0.0025 box 0 0.04 0 0.04 0 0.04
ball attribute density 2650
ball attribute damp 0.3
model cycle 500
contact parallel-bond kn 1e8 normal-strength 1e5 shear-strength 1e5 gap 0.001
clump template name pair spheres 0 0 0 0.002 0.002 0 0 0.002
clump create template pair position (0.02,0.02,0.06)
fluid grid cells 4 4 8 viscosity 1e-3 density 1000 inlet z-low 500 outlet z-high 0
wall servo name lid stress 50 velocity-max 0.05
model cycle 100
model save "{mid}"
model cycle 300
model save "{a}"
model restore "{mid}"
model cycle 300
model save "{b}"
"#,
            mid = p("mid.sav"),
            a = p("a.sav"),
            b = p("b.sav")
        ),
    )
    .unwrap();
    let (a, b) = (
        save::load(&d.join("a.sav")).unwrap(),
        save::load(&d.join("b.sav")).unwrap(),
    );
    assert_eq!(a.world.step_count(), 900);
    assert!(
        a.world.bonds().list.len() > 50,
        "{} bonds",
        a.world.bonds().list.len()
    );
    assert!(!a.world.clumps().is_empty(), "no clump");
    assert!(a.world.fluid().is_some() && a.world.walls()[1].servo.is_some());
    assert_eq!(state_bits(&a), state_bits(&b));
    let bytes = |f: &SaveFile| save::encode(&f.world, &Default::default()).unwrap();
    assert!(bytes(&a) == bytes(&b), "the restored run's world differs");
    let _ = std::fs::remove_dir_all(&d);
}
