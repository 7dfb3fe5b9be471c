//! The two front ends take one road to the model: the same operation written as a command and
//! as a Rhai call gives the same model (bit-identical positions and forces) or the same file
//! bytes, a refused option gives the same message from both (the command at the keyword's
//! file:line:col, Rhai at the call) and changes nothing, and no Rhai function builds command
//! text.

use ballast::exec::ExecError;
use ballast::script::{Session, SessionOptions};
use std::path::PathBuf;

fn session() -> Session {
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands(
        "setup.dem",
        "model domain extent 0 0.02 0 0.02 0 0.02\n\
         contact model linear kn 1e4 ks 1e4 friction 0.5\n\
         wall create plane name floor position (0,0,0) normal (0,0,1)\n\
         model gravity 0 0 -9.81\n",
    )
    .unwrap();
    s
}

fn cmd(s: &mut Session, text: &str) {
    if let Err(e) = s.run_commands("t.dem", text) {
        panic!("{text}\n{e}");
    }
}

fn rhai(s: &mut Session, text: &str) {
    if let Err(e) = s.run_rhai("t.rhai", text) {
        panic!("{text}\n{e}");
    }
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-front-ends-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Positions, radii, velocities and forces as bits, the group names and the seed.
fn state(s: &Session) -> (Vec<u64>, Vec<String>, u64) {
    let m = s.model();
    let b = m.world.balls();
    let mut bits = Vec::new();
    for i in 0..b.len() {
        for v in [b.pos[i], b.vel[i], b.force[i]] {
            bits.extend(v.iter().map(|x| x.to_bits()));
        }
        bits.push(b.radius[i].to_bits());
        bits.push(b.mass[i].to_bits());
        bits.push(b.group[i] as u64);
    }
    (bits, m.world.groups().to_vec(), m.world.seed())
}

/// The command's and Rhai's errors: the same message; the command's at `line:col` of t.dem,
/// Rhai's at line 1 of t.rhai.
fn same_error(c: ExecError, r: ExecError, col: usize) -> String {
    assert_eq!(c.error.message, r.error.message, "{c}\n{r}");
    assert_eq!(
        (c.error.file.as_str(), c.error.line, c.error.col),
        ("t.dem", 1, col),
        "{c}"
    );
    assert_eq!((r.error.file.as_str(), r.error.line), ("t.rhai", 1), "{r}");
    c.error.message.clone()
}

#[test]
fn generate_gives_the_same_balls_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    cmd(
        &mut a,
        "ball generate number 60 radius 0.001 0.0015 box 0 0.02 0 0.02 0 0.02 group sand \
         density 2500 seed 7 tries 50000",
    );
    rhai(
        &mut b,
        "generate(#{number: 60, radius: [0.001, 0.0015], box: [0, 0.02, 0, 0.02, 0, 0.02], \
         group: \"sand\", density: 2500, seed: 7, tries: 50000});",
    );
    assert_eq!(a.take_output(), b.take_output());
    let sa = state(&a);
    assert_eq!(sa.1, ["default", "sand"]);
    assert_eq!(sa.2, 7);
    assert_eq!(a.model().world.balls().len(), 60);
    assert!((a.model().world.balls().density(0) / 2500.0 - 1.0).abs() < 1e-12);
    assert_eq!(sa, state(&b));
    // The same dynamics afterwards, bit for bit.
    for s in [&mut a, &mut b] {
        cmd(s, "model cycle 40");
    }
    assert_eq!(state(&a), state(&b));
}

#[test]
fn distribute_and_expand_give_the_same_balls_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    cmd(
        &mut a,
        "ball distribute porosity 0.6 radius 0.001 box 0 0.01 0 0.01 0 0.01 density 2000 seed 3\n\
         ball expand porosity 0.55 box 0 0.01 0 0.01 0 0.01 tolerance 0.01 growth 0.05 relax 50",
    );
    rhai(
        &mut b,
        "distribute(#{porosity: 0.6, radius: 0.001, box: [0, 0.01, 0, 0.01, 0, 0.01], \
         density: 2000, seed: 3});\n\
         expand(#{porosity: 0.55, box: [0, 0.01, 0, 0.01, 0, 0.01], tolerance: 0.01, \
         growth: 0.05, relax: 50});",
    );
    assert!(a.model().world.balls().len() > 10);
    assert!((a.model().world.balls().density(0) / 2000.0 - 1.0).abs() < 1e-12);
    assert_eq!(state(&a), state(&b));
    assert_eq!(a.take_output(), b.take_output());
}

#[test]
fn a_failed_generate_leaves_no_group_and_no_seed_from_either_front() {
    let (mut a, mut b) = (session(), session());
    cmd(&mut a, "model seed 11");
    cmd(&mut b, "model seed 11");
    let before = state(&a);
    // The density is refused by the core after the group was made: the core drops it again.
    let c = a
        .run_commands(
            "t.dem",
            "ball generate number 5 radius 0.001 group fresh seed 4 density -1",
        )
        .unwrap_err();
    let r = b
        .run_rhai(
            "t.rhai",
            "generate(#{number: 5, radius: 0.001, group: \"fresh\", seed: 4, density: -1});",
        )
        .unwrap_err();
    let msg = same_error(c, r, 64);
    assert!(msg.contains("density"), "{msg}");
    for s in [&a, &b] {
        assert_eq!(state(s), before);
        assert_eq!(s.model().world.groups(), ["default"]);
        assert_eq!(s.model().world.materials().len(), 1);
    }
    // A refused count: the same message, and nothing made.
    let c = a
        .run_commands("t.dem", "ball generate number 0 radius 0.001")
        .unwrap_err();
    let r = b
        .run_rhai("t.rhai", "generate(#{number: 0, radius: 0.001});")
        .unwrap_err();
    assert_eq!(same_error(c, r, 22), "`number` must be >= 1, got 0");
    let c = a
        .run_commands("t.dem", "ball generate number 3 radius 0.001 seed -2")
        .unwrap_err();
    let r = b
        .run_rhai("t.rhai", "generate(#{number: 3, radius: 0.001, seed: -2});")
        .unwrap_err();
    assert_eq!(same_error(c, r, 42), "`seed` must be >= 0, got -2");
    for s in [&a, &b] {
        assert_eq!(state(s), before);
    }
}

#[test]
fn outputs_are_the_same_files_from_both_fronts() {
    let d = dir("outputs");
    let f = |n: &str| d.join(n).display().to_string();
    let (mut a, mut b) = (session(), session());
    for s in [&mut a, &mut b] {
        cmd(
            s,
            "ball generate number 40 radius 0.001 box 0 0.02 0 0.02 0 0.01 seed 2\nplot reference",
        );
    }
    cmd(
        &mut a,
        &format!(
            "history add name uz ball.pos.z id 3 every 5\n\
             history add name wall wall.force-z name floor every 5\n\
             model cycle 30\n\
             plot balls color-by displacement forces velocity view xy slice 0.002 0.018 \
             limits 0 1e-3 size 400 300 title \"pack\" file \"{}\"\n\
             plot history uz wall size 300 step title \"h\" file \"{}\"\n\
             model save \"{}\"\n\
             export vtk \"{}\" ascii",
            f("a.png"),
            f("ha.png"),
            f("a.sav"),
            f("va")
        ),
    );
    rhai(
        &mut b,
        &format!(
            "history(\"uz\", \"ball.pos.z id 3\", 5);\n\
             history(\"wall\", \"wall.force-z name floor\", 5);\n\
             cycle(30);\n\
             plot_balls(\"{}\", #{{color_by: \"displacement\", forces: true, velocity: true, \
             view: \"xy\", slice: [0.002, 0.018], limits: [0, 1e-3], size: [400, 300], \
             title: \"pack\"}});\n\
             plot_history(\"{}\", [\"uz\", \"wall\"], #{{size: 300, step: true, title: \"h\"}});\n\
             save(\"{}\");\n\
             export_vtk(\"{}\", #{{ascii: true}});",
            f("b.png"),
            f("hb.png"),
            f("b.sav"),
            f("vb")
        ),
    );
    let bytes = |n: &str| std::fs::read(d.join(n)).unwrap();
    assert_eq!(bytes("a.png"), bytes("b.png"), "plot balls");
    assert_eq!(bytes("ha.png"), bytes("hb.png"), "plot history");
    assert_eq!(
        bytes("va_balls_000000030.vtp"),
        bytes("vb_balls_000000030.vtp"),
        "export vtk"
    );
    assert_eq!(bytes("a.sav"), bytes("b.sav"), "model save");
    {
        let (ma, mb) = (a.model(), b.model());
        let (ha, hb) = (&ma.output.histories, &mb.output.histories);
        for n in ["uz", "wall"] {
            let bits = |h: &ballast::io::history::Histories| {
                h.get(n)
                    .unwrap()
                    .values
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert!(bits(ha).len() >= 6, "{n}");
            assert_eq!(bits(ha), bits(hb), "{n}");
        }
    }
    // Restore through each front gives the saved model back.
    let saved = state(&a);
    for s in [&mut a, &mut b] {
        cmd(s, "model cycle 5");
    }
    cmd(&mut a, &format!("model restore \"{}\"", f("b.sav")));
    rhai(&mut b, &format!("restore(\"{}\");", f("a.sav")));
    assert_eq!(state(&a), saved);
    assert_eq!(state(&b), saved);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_refused_output_option_gives_the_same_message_and_writes_nothing() {
    let d = dir("refused");
    let png = d.join("x.png").display().to_string();
    let (mut a, mut b) = (session(), session());
    for (c, r, col, msg) in [
        (
            format!("plot balls size 100 file \"{png}\""),
            format!("plot_balls(\"{png}\", #{{size: 100}});"),
            17,
            "`size` takes the width [and height] in pixels, 200 to 20000",
        ),
        (
            format!("plot balls slice 0.2 0.1 file \"{png}\""),
            format!("plot_balls(\"{png}\", #{{slice: [0.2, 0.1]}});"),
            18,
            "`slice` takes LO HI with LO < HI (m, along the axis normal to the view)",
        ),
        (
            format!("export vtk \"{}\" every -1", d.join("v").display()),
            format!("export_vtk(\"{}\", -1);", d.join("v").display()),
            0,
            "`every` must be >= 0, got -1",
        ),
        (
            "history add name t time every 0".to_string(),
            "history(\"t\", \"time\", 0);".to_string(),
            31,
            "`every` must be >= 1, got 0",
        ),
        (
            "model solve ratio -1".to_string(),
            "solve(#{ratio: -1});".to_string(),
            19,
            "`ratio` must be > 0, got -1",
        ),
        (
            "model solve servo 0.01".to_string(),
            "solve(#{servo: 0.01});".to_string(),
            19,
            "`servo` was given but no wall is servo-controlled and no rigid group exists (see `wall servo`, `ball servo`)",
        ),
        (
            "wall servo name floor stress 1e3 gain -1".to_string(),
            "servo(\"floor\", 1e3, #{gain: -1});".to_string(),
            39,
            "`gain` must be > 0, got -1",
        ),
        (
            "ball servo name p stress 1e3 area 1e-4 direction (0,0,-1) velocity-max -1".to_string(),
            "ball_servo(\"p\", 1e3, #{area: 1e-4, direction: vec3(0,0,-1), vmax: -1});"
                .to_string(),
            0,
            "`velocity-max` must be > 0, got -1",
        ),
        (
            "ball servo name p stress 1e3 area 1e-4 direction (0,0,-1)".to_string(),
            "ball_servo(\"p\", 1e3, #{area: 1e-4, direction: vec3(0,0,-1)});".to_string(),
            1,
            "`ball servo`: 'p' is a new rigid group: give its balls with `range` (a group, ids \
             or a box; `balls` of `ball_servo`)",
        ),
        (
            "contact parallel-bond kn -1 normal-strength 1e6 shear-strength 1e6".to_string(),
            "parallel_bond(#{kn: -1, normal_strength: 1e6, shear_strength: 1e6});".to_string(),
            0,
            "invalid kn: expected a finite value > 0, got -1",
        ),
        (
            format!("export html \"{}\" range group nope", d.join("x.html").display()),
            format!("export_html(\"{}\", #{{group: \"nope\"}});", d.join("x.html").display()),
            0,
            "no ball group is named 'nope'",
        ),
    ] {
        let ce = a.run_commands("t.dem", &c).unwrap_err();
        let re = b.run_rhai("t.rhai", &r).unwrap_err();
        let col = match col {
            0 if c.contains("range") => c.rfind("group").unwrap() + 1,
            0 => c.rfind("-1").unwrap() + 1,
            _ => col,
        };
        assert_eq!(same_error(ce, re, col), msg, "{c}");
    }
    assert!(!d.join("x.png").exists());
    assert!(std::fs::read_dir(&d).unwrap().next().is_none());
    for s in [&a, &b] {
        let m = s.model();
        assert!(m.output.histories.list.is_empty());
        assert!(m.output.vtk.is_empty());
        assert!(m.world.walls()[0].servo.is_none());
        assert!(m.world.rigid().is_empty());
        assert!(m.html.is_empty());
        assert_eq!(m.world.step_count(), 0);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Two packs of balls: `sand` (40) below and `top` (9) above.
const PACKS: &str = "ball generate number 40 radius 0.001 box 0 0.02 0 0.02 0 0.01 seed 2 group sand\n\
                     ball generate number 9 radius 0.001 box 0 0.02 0 0.02 0.012 0.02 seed 3 group top\n";

#[test]
fn ball_servo_is_the_same_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    for s in [&mut a, &mut b] {
        cmd(s, PACKS);
        let _ = s.take_output();
    }
    let rigid = |s: &Session| format!("{:?}", s.model().world.rigid());
    cmd(
        &mut a,
        "ball servo name platen stress 500 area 4e-4 direction (0,0,-1) gain 0.3 \
         velocity-max 0.05 range group top\nmodel cycle 20",
    );
    rhai(
        &mut b,
        "ball_servo(\"platen\", 500, #{balls: \"top\", direction: vec3(0,0,-1), area: 4e-4, \
         gain: 0.3, vmax: 0.05});\ncycle(20);",
    );
    assert!(rigid(&a).contains("0.3"), "{}", rigid(&a));
    assert_eq!(rigid(&a), rigid(&b));
    assert_eq!(state(&a), state(&b));
    let printed = a.take_output();
    assert!(
        printed.contains("rigid group platen: 9 ball(s)"),
        "{printed}"
    );
    assert_eq!(printed, b.take_output());
    // Changed to a force target, then the first three sand balls joined by id.
    let ids: Vec<u32> = a.model().world.balls().id[..3].to_vec();
    cmd(
        &mut a,
        &format!(
            "ball servo name platen force 0.2 range id {} {}\nmodel cycle 10",
            ids[0], ids[2]
        ),
    );
    rhai(
        &mut b,
        &format!("ball_servo(\"platen\", (), #{{force: 0.2, balls: {ids:?}}});\ncycle(10);"),
    );
    assert!(rigid(&a).contains("Force(0.2)"), "{}", rigid(&a));
    assert_eq!(rigid(&a), rigid(&b));
    assert_eq!(state(&a), state(&b));
    cmd(&mut a, "ball servo name platen off");
    rhai(&mut b, "ball_servo_off(\"platen\");");
    assert!(a.model().world.rigid().is_empty());
    assert_eq!(rigid(&a), rigid(&b));
    assert_eq!(state(&a), state(&b));
}

#[test]
fn plot_reference_and_export_html_are_the_same_from_both_fronts() {
    let d = dir("html");
    let f = |n: &str| d.join(n).display().to_string();
    let (mut a, mut b) = (session(), session());
    for s in [&mut a, &mut b] {
        cmd(s, PACKS);
        cmd(s, "model cycle 10");
    }
    cmd(
        &mut a,
        &format!(
            "plot reference\nmodel cycle 20\n\
             export html \"{}\" color-by displacement range group sand\n\
             export html \"{}\" range id 2 6",
            f("a.html"),
            f("c.html")
        ),
    );
    rhai(
        &mut b,
        &format!(
            "plot_reference();\ncycle(20);\n\
             export_html(\"{}\", #{{color_by: \"displacement\", group: \"sand\"}});\n\
             export_html(\"{}\", #{{balls: [2, 3, 4, 5, 6]}});",
            f("b.html"),
            f("d.html")
        ),
    );
    let page = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
    assert_eq!(
        a.model().output.reference,
        b.model().output.reference,
        "plot reference"
    );
    assert!(a.model().output.reference.is_some());
    assert!(page("a.html").contains("displacement"));
    assert_eq!(
        page("a.html").replace("a.html", "b.html"),
        page("b.html"),
        "export html of a group"
    );
    assert_eq!(
        page("c.html").replace("c.html", "d.html"),
        page("d.html"),
        "export html of ids"
    );
    assert_ne!(page("a.html").len(), page("c.html").len());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn wall_servo_is_the_same_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    cmd(
        &mut a,
        "wall servo name floor stress 2e3 gain 0.3 velocity-max 0.05 area 4e-4",
    );
    rhai(
        &mut b,
        "servo(\"floor\", 2e3, #{gain: 0.3, vmax: 0.05, area: 4e-4});",
    );
    let show = |s: &Session| {
        let m = s.model();
        format!(
            "{:?} {:?}",
            m.world.walls()[0].servo,
            m.world.walls()[0].area
        )
    };
    assert!(show(&a).contains("0.3"), "{}", show(&a));
    assert_eq!(show(&a), show(&b));
    cmd(&mut a, "wall servo name floor off");
    rhai(&mut b, "servo_off(\"floor\");");
    assert!(a.model().world.walls()[0].servo.is_none());
    assert_eq!(show(&a), show(&b));
}

/// No Rhai function builds command text for the command parser: the only texts that reach
/// `run_source` in src/script are the user's own (`command(text)`, a command file).
#[test]
fn no_rhai_function_builds_command_text() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src/script");
    let mut calls = 0;
    for e in std::fs::read_dir(&root).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|x| x.to_str()) != Some("rs") {
            continue;
        }
        let src = std::fs::read_to_string(&p).unwrap();
        for (k, _) in src.match_indices("run_source(") {
            calls += 1;
            let args = &src[k..src[k..].find(')').map_or(src.len(), |e| k + e)];
            assert!(
                !args.contains("format!") && !args.contains("&c"),
                "{}: run_source fed built text: {args}",
                p.display()
            );
        }
        for phrase in [
            "\"plot balls",
            "\"plot history",
            "\"model save",
            "\"model restore",
            "\"export vtk",
            "\"export hdf5",
            "\"history add",
            "\"ball generate",
            "\"wall servo",
            "\" file {}",
        ] {
            assert!(
                !src.contains(phrase),
                "{}: builds command text ({phrase})",
                p.display()
            );
        }
    }
    // `command(text)` in api.rs and `Session::run_commands` in mod.rs.
    assert_eq!(calls, 2);
}

#[test]
fn fluid_coupling_is_the_same_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    for s in [&mut a, &mut b] {
        cmd(
            s,
            "ball generate number 30 radius 0.001 box 0 0.02 0 0.02 0 0.02 seed 5",
        );
    }
    cmd(
        &mut a,
        "fluid grid cells 2 2 2 viscosity 1e-3 density 1000 inlet z-low 1e3 outlet z-high 0 \
         tolerance 1e-5 iterations 20 interval 2\nmodel cycle 10",
    );
    rhai(
        &mut b,
        "fluid_grid(#{cells: [2, 2, 2], viscosity: 1e-3, density: 1000, inlet: [\"z-low\", 1e3], \
         outlet: [\"z-high\", 0], tolerance: 1e-5, iterations: 20, interval: 2}); cycle(10);",
    );
    assert!(a.model().world.fluid().is_some());
    assert_eq!(state(&a), state(&b));
    cmd(
        &mut a,
        "fluid gradient (0,0,-1e4) porosity 0.4\nmodel cycle 5",
    );
    rhai(
        &mut b,
        "pressure_gradient(vec3(0, 0, -1e4), 0.4); cycle(5);",
    );
    assert_eq!(state(&a), state(&b));
    let before = state(&a);
    for (c, r, col, msg) in [
        (
            "fluid grid cells 2 2 0 viscosity 1e-3 density 1000",
            "fluid_grid(#{cells: [2, 2, 0], viscosity: 1e-3, density: 1000});",
            18,
            "`cells` takes three integers >= 1, got [2, 2, 0]",
        ),
        (
            "fluid grid cells 2 2 2 viscosity -1 density 1000",
            "fluid_grid(#{cells: [2, 2, 2], viscosity: -1, density: 1000});",
            34,
            "the viscosity must be > 0 Pa s, got -1",
        ),
        (
            "fluid gradient (0,0,1) porosity 1.5",
            "pressure_gradient(vec3(0, 0, 1), 1.5);",
            33,
            "the porosity must satisfy 0 < n < 1, got 1.5",
        ),
    ] {
        let ce = a.run_commands("t.dem", c).unwrap_err();
        let re = b.run_rhai("t.rhai", r).unwrap_err();
        assert_eq!(same_error(ce, re, col), msg, "{c}");
    }
    assert_eq!(state(&a), before);
    assert_eq!(state(&b), before);
}

#[test]
fn bonds_are_the_same_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    for s in [&mut a, &mut b] {
        cmd(s, PACKS);
        cmd(s, "model cycle 200");
    }
    let bonds = |s: &Session| format!("{:?}", s.model().world.bonds());
    cmd(
        &mut a,
        "contact bond normal-strength 5 shear-strength 4 gap 3e-3 range group sand\n\
         contact parallel-bond kn 1e9 normal-strength 1e6 shear-strength 2e6 \
         radius-multiplier 0.8 gap 3e-3 range group top\nmodel cycle 20",
    );
    rhai(
        &mut b,
        "bond(#{normal_strength: 5, shear_strength: 4, gap: 3e-3, group: \"sand\"});\n\
         parallel_bond(#{kn: 1e9, normal_strength: 1e6, shear_strength: 2e6, \
         radius_multiplier: 0.8, gap: 3e-3, group: \"top\"});\ncycle(20);",
    );
    assert!(
        a.model().world.bonds().intact_count() > 0,
        "{}",
        a.take_output()
    );
    assert_eq!(bonds(&a), bonds(&b));
    assert_eq!(state(&a), state(&b));
    assert_eq!(a.take_output(), b.take_output());
    // The same refusal of a group that is not there, and of a missing strength in Rhai.
    let ce = a
        .run_commands(
            "t.dem",
            "contact bond normal-strength 5 shear-strength 4 range group nope",
        )
        .unwrap_err();
    let re = b
        .run_rhai(
            "t.rhai",
            "bond(#{normal_strength: 5, shear_strength: 4, group: \"nope\"});",
        )
        .unwrap_err();
    assert_eq!(same_error(ce, re, 55), "no ball group is named 'nope'");
    let e = b
        .run_rhai("t.rhai", "parallel_bond(#{kn: 1e9, normal_strength: 1e6});")
        .unwrap_err();
    assert!(
        e.error
            .message
            .contains("`contact parallel-bond` needs `shear-strength`"),
        "{e}"
    );
    assert_eq!(bonds(&a), bonds(&b));
}

#[test]
fn clumps_are_the_same_from_both_fronts() {
    let (mut a, mut b) = (session(), session());
    cmd(
        &mut a,
        "clump template name dimer spheres 0 0 0 0.001 0.0012 0 0 0.001\n\
         clump create template dimer position (0.01,0.01,0.01) rotation (0,0,0.5) scale 1.2 \
         density 2000 velocity (0.01,0,0) spin (0,0,1) damp 0.2 group one\n\
         clump create spheres 0 0 0 0.001 0 0.001 0 0.0008 position (0.005,0.005,0.004)\n\
         clump generate template dimer number 5 box 0 0.02 0 0.02 0.012 0.02 scale 0.9 1.1 \
         tries 500 density 2500 group many\nmodel cycle 50",
    );
    rhai(
        &mut b,
        "clump_template(\"dimer\", [0, 0, 0, 0.001, 0.0012, 0, 0, 0.001]);\n\
         let c = clump_create(#{template: \"dimer\", position: vec3(0.01, 0.01, 0.01), \
         rotation: vec3(0, 0, 0.5), scale: 1.2, density: 2000, velocity: vec3(0.01, 0, 0), \
         spin: vec3(0, 0, 1), damp: 0.2, group: \"one\"});\n\
         if c.id != 0 { throw \"first clump id\"; }\n\
         clump_create(#{spheres: [0, 0, 0, 0.001, 0, 0.001, 0, 0.0008], position: vec3(0.005, 0.005, 0.004)});\n\
         let n = clump_generate(#{template: \"dimer\", number: 5, box: [0, 0.02, 0, 0.02, 0.012, 0.02], \
         scale: [0.9, 1.1], tries: 500, density: 2500, group: \"many\"});\n\
         if n != 5 { throw `placed ${n}`; }\ncycle(50);",
    );
    assert_eq!(a.model().world.clumps().list.len(), 7);
    assert_eq!(state(&a), state(&b));
    assert_eq!(
        format!("{:?}", a.model().world.clumps()),
        format!("{:?}", b.model().world.clumps())
    );
    assert_eq!(a.take_output(), b.take_output());
    // The same refusals, at the keyword from the command and at the call from Rhai; the
    // model is unchanged.
    let before = state(&a);
    // Each command's error is at the value named (its last occurrence in the line).
    for (c, r, value, msg) in [
        (
            "clump template name bad spheres 0 0 0 0.001 0.5",
            "clump_template(\"bad\", [0, 0, 0, 0.001, 0.5]);",
            "0 0 0 0.001",
            "`spheres` takes X Y Z R for each sphere; 5 values is not a multiple of 4",
        ),
        (
            "clump create template dimer position (0.01,0.01,0.015) damp 1.5",
            "clump_create(#{template: \"dimer\", position: vec3(0.01, 0.01, 0.015), damp: 1.5});",
            "1.5",
            "`damp` must be in [0, 1), got 1.5",
        ),
        (
            "clump create template trimer position (0.01,0.01,0.015)",
            "clump_create(#{template: \"trimer\", position: vec3(0.01, 0.01, 0.015)});",
            "trimer",
            "no clump template is named 'trimer' (define it with `clump template`)",
        ),
        (
            "clump generate template dimer number 0",
            "clump_generate(#{template: \"dimer\", number: 0});",
            "0",
            "`number` must be >= 1, got 0",
        ),
    ] {
        let ce = a.run_commands("t.dem", c).unwrap_err();
        let re = b.run_rhai("t.rhai", r).unwrap_err();
        let col = c.rfind(value).unwrap() + 1;
        assert_eq!(same_error(ce, re, col), msg);
    }
    assert_eq!(state(&a), before);
    assert_eq!(state(&b), before);
}
