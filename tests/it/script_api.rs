//! Rhai as FISH: globals, persistent functions and imports, handles, bulk functions,
#![allow(unused_must_use)]
//! `command()`, callbacks, errors with file positions.

use ballast::exec::ErrorKind;
use ballast::script::{Session, SessionOptions};
use rhai::Dynamic;

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn cmds(s: &mut Session, text: &str) -> String {
    if let Err(e) = s.run_commands("t.dem", text) {
        panic!("{text}\n{e}");
    }
    s.take_output()
}

fn rhai(s: &mut Session, text: &str) -> Dynamic {
    match s.run_rhai("t.rhai", text) {
        Ok(v) => v,
        Err(e) => panic!("{text}\n{e}"),
    }
}

fn int(s: &Session, name: &str) -> i64 {
    s.global(name)
        .unwrap_or_else(|| panic!("no global {name}"))
        .as_int()
        .unwrap()
}

fn float(v: Dynamic) -> f64 {
    v.as_float().unwrap_or_else(|_| v.as_int().unwrap() as f64)
}

#[test]
fn fish_globals_are_visible_and_assignable_everywhere() {
    let mut s = session();
    // Defined and used by a function in the same block.
    cmds(
        &mut s,
        "define\n  let count = 0;\n  fn bump() { count += 1; }\n  bump();\n  bump();\nend",
    );
    assert_eq!(int(&s, "count"), 2);
    // A later block sees and assigns it; a function defined later too.
    cmds(
        &mut s,
        "define\n  count = count * 10;\n  fn reset() { count = 0; }\nend",
    );
    assert_eq!(int(&s, "count"), 20);
    // A REPL-style Rhai input and a callback.
    rhai(&mut s, "bump();");
    assert_eq!(int(&s, "count"), 21);
    cmds(&mut s, "ball create position (0,0,0) radius 0.1\nmodel timestep fix 1e-3\ncallback add bump every 5\nmodel cycle 20");
    assert_eq!(int(&s, "count"), 25);
    // @name and [expr] see it.
    cmds(
        &mut s,
        "callback remove bump\nmodel cycle @count\nball attribute radius [count / 100.0]",
    );
    assert_eq!(s.model().world.step_count(), 45);
    assert_eq!(s.model().world.balls().radius[0], 0.25);
    // Functions that call functions, nested loops, closures.
    cmds(&mut s, "define\n  fn twice() { bump(); bump(); }\n  for i in 0..3 { twice(); }\n  let f = || count += 100;\n  f.call();\nend");
    assert_eq!(int(&s, "count"), 131);
    rhai(&mut s, "reset();");
    assert_eq!(int(&s, "count"), 0);
    // A local of the same name shadows the global.
    rhai(
        &mut s,
        "fn local() { let count = 99; count += 1; count }\nlet seen = local();",
    );
    assert_eq!(int(&s, "count"), 0);
    assert_eq!(int(&s, "seen"), 100);
    // Arrays and maps as globals, mutated in place from functions.
    rhai(
        &mut s,
        "let log = [];\nlet m = #{n: 0};\nfn note(x) { log.push(x); m.n += 1; }\nnote(1); note(2);",
    );
    assert_eq!(s.global("log").unwrap().into_array().unwrap().len(), 2);
    assert_eq!(rhai(&mut s, "m.n").as_int().unwrap(), 2);
    // Constants are read-only globals.
    rhai(&mut s, "const LIMIT = 7;\nfn lim() { LIMIT * 2 }");
    assert_eq!(rhai(&mut s, "lim()").as_int().unwrap(), 14);
    let e = s
        .run_rhai("t.rhai", "fn bad() { LIMIT = 1; }\nbad();")
        .unwrap_err();
    assert!(e.error.message.to_lowercase().contains("constant"), "{e}");
    // Redefining a global variable at the top level replaces it for functions too.
    rhai(&mut s, "let count = \"text\";");
    assert_eq!(
        rhai(&mut s, "fn get() { count }\nget()")
            .into_string()
            .unwrap(),
        "text"
    );
}

#[test]
fn functions_and_imports_persist() {
    let mut s = session();
    cmds(
        &mut s,
        "define\n  import \"units\" as u;\n  fn sq(x) { x * x }\n  let p = u::psi(1.0);\nend",
    );
    assert!((float(s.global("p").unwrap()) - 6894.757293168361).abs() < 1e-9);
    // A later block, a substitution and a function called as a callback all use `u`.
    cmds(
        &mut s,
        "define\n  let q = sq(u::inch(1.0));\n  fn in_cb() { q = u::ft(1.0); }\nend",
    );
    assert!((float(s.global("q").unwrap()) - 0.0254 * 0.0254).abs() < 1e-15);
    cmds(&mut s, "ball create position (0,0,0) radius [u::inch(1)]");
    assert!((s.model().world.balls().radius[0] - 0.0254).abs() < 1e-15);
    cmds(
        &mut s,
        "model timestep fix 1e-4\ncallback add in_cb\nmodel cycle 1",
    );
    assert!((float(s.global("q").unwrap()) - 0.3048).abs() < 1e-15);
    // Redefinition replaces.
    rhai(&mut s, "fn sq(x) { x * x * x }");
    assert_eq!(rhai(&mut s, "sq(2)").as_int().unwrap(), 8);
    assert!(s.function_names().contains(&"sq".to_string()));
}

#[test]
fn model_functions_and_handles() {
    let mut s = session();
    cmds(
        &mut s,
        "model domain extent -1 1 -1 1 -1 1\ncontact model linear kn 1e5 friction 0.3\n\
         wall create plane name floor position (0,0,0) normal (0,0,1)\n\
         ball create position (0,0,0.0099) radius 0.01 group sand\n\
         ball create position (0.5,0,0.5) radius 0.02\nmodel gravity 0 0 -9.81\nmodel timestep fix 1e-5",
    );
    assert_eq!(rhai(&mut s, "ball_count()").as_int().unwrap(), 2);
    assert_eq!(rhai(&mut s, "cycle(10)").as_int().unwrap(), 10);
    assert_eq!(rhai(&mut s, "step()").as_int().unwrap(), 10);
    assert!((float(rhai(&mut s, "time()")) - 1e-4).abs() < 1e-12);
    assert_eq!(float(rhai(&mut s, "timestep()")), 1e-5);
    assert_eq!(rhai(&mut s, "produced()").as_int().unwrap(), 0);
    assert!(float(rhai(&mut s, "unbalanced()")) >= 0.0);
    // Ball handles: every property, setters, fix/free.
    let v = rhai(
        &mut s,
        "let b = ball(0);\n\
         let ok = true; let checks = []; ok = b.id == 0 && b.radius == 0.01 && b.group == \"sand\" && b.mass > 0.0 && b.density == 2650.0;\n\
         checks.push(type_of(b.pos) == \"vec3\" && type_of(b.vel) == \"vec3\" && type_of(b.spin) == \"vec3\"); ok = ok && type_of(b.pos) == \"vec3\" && type_of(b.vel) == \"vec3\" && type_of(b.spin) == \"vec3\";\n\
         checks.push(type_of(b.force) == \"vec3\" && b.stress > 0.0 && b.contacts.len() == 1 && b.damp == 0.0); ok = ok && type_of(b.force) == \"vec3\" && b.stress > 0.0 && b.contacts.len() == 1 && b.damp == 0.0;\n\
         b.vel = vec3(1, 2, 3); b.spin = [0, 0, 1]; b.radius = 0.012; b.force_applied = vec3(0, 0, 1);\n\
         b.group = \"other\"; b.density = 1000; b.damp = 0.5;\n\
         checks.push(b.vel.y == 2.0 && b.spin.z == 1.0 && b.radius == 0.012 && b.force_applied.z == 1.0); ok = ok && b.vel.y == 2.0 && b.spin.z == 1.0 && b.radius == 0.012 && b.force_applied.z == 1.0;\n\
         checks.push(b.group == \"other\" && (b.density - 1000.0).abs() < 1e-9 && b.damp == 0.5); ok = ok && b.group == \"other\" && (b.density - 1000.0).abs() < 1e-9 && b.damp == 0.5;\n\
         b.fix(); checks.push(b.fixity == 63); ok = ok && b.fixity == 63; b.free(\"spin\"); checks.push(b.fixity == 7); ok = ok && b.fixity == 7; b.free();\n\
         b.pos = vec3(0, 0, 0.5); checks.push(b.pos.z == 0.5); ok = ok && b.pos.z == 0.5;\n\
         if !ok { print(checks); } ok",
    );
    assert!(v.as_bool().unwrap(), "{}", s.take_output());
    // Bad values are errors, not panics, and change nothing.
    for (src, msg) in [
        ("b.radius = -1;", "radius"),
        ("b.vel = [1, 2];", "vec3 or an array of 3"),
        ("b.vel = vec3(1, 0, 1.0/0.0);", "finite"),
        ("ball(0).fix(\"sideways\");", "unknown fixity"),
        ("ball(99);", "no ball has id 99"),
        ("wall(\"roof\");", "no wall is named 'roof' (walls: floor)"),
        ("balls_in(#{cube: 1});", "balls_in needs"),
        ("solve(#{ratoi: 1e-3});", "unknown option `ratoi`"),
        ("set_velocities([vec3(0,0,0)]);", "1 values for 2 balls"),
    ] {
        let e = s.run_rhai("t.rhai", src).unwrap_err();
        assert!(e.error.message.contains(msg), "{src}: {e}");
        assert_eq!(
            (e.error.file.as_str(), e.error.line),
            ("t.rhai", 1),
            "{src}: {e}"
        );
    }
    assert_eq!(s.model().world.balls().radius[0], 0.012);
    // A handle to a deleted ball is an error.
    let e = s
        .run_rhai(
            "t.rhai",
            "let h = ball(1);\ncommand(\"ball delete range id 1\");\nh.pos",
        )
        .unwrap_err();
    assert_eq!(e.error.line, 3, "{e}");
    assert!(e.error.message.contains("ball 1 no longer exists"), "{e}");
    assert!(!rhai(&mut s, "h.exists()").as_bool().unwrap());
    // Walls, contacts, vec3.
    let v = rhai(
        &mut s,
        "let w = wall(\"floor\");\nw.vel = vec3(0, 0, 0.001);\n\
         let ok = w.name == \"floor\" && w.normal.z == 1.0 && w.vel.z == 0.001 && walls().len() == 1; let checks = [ok];\n\
         checks.push(type_of(w.force) == \"vec3\" && type_of(w.stress) == \"f64\" && type_of(w.contact_count) == \"i64\"); ok = ok && type_of(w.force) == \"vec3\" && type_of(w.stress) == \"f64\" && type_of(w.contact_count) == \"i64\";\n\
         w.vel = vec3(0, 0, 0);\n\
         let b0 = ball(0); b0.pos = vec3(0, 0, 0.0099); cycle(1);\n\
         let cs = contacts(); checks.push(cs.len() == 1); ok = ok && cs.len() == 1;\n\
         let c = cs[0]; checks.push(c.ball1 == ball(0) && type_of(c.ball2) == \"Wall\" && c.overlap > 0.0); ok = ok && c.ball1 == ball(0) && type_of(c.ball2) == \"Wall\" && c.overlap > 0.0;\n\
         checks.push(c.force_normal > 0.0 && type_of(c.point) == \"vec3\" && c.normal.z == 1.0 && !c.bonded); ok = ok && c.force_normal > 0.0 && type_of(c.point) == \"vec3\" && c.normal.z == 1.0 && !c.bonded;\n\
         checks.push(type_of(c.force_shear) == \"vec3\" && type_of(c.force) == \"vec3\"); ok = ok && type_of(c.force_shear) == \"vec3\" && type_of(c.force) == \"vec3\";\n\
         let a = vec3(1, 2, 3); let bb = vec3(0, 1, 0);\n\
         checks.push((a + bb).y == 3.0 && (a - bb).y == 1.0 && (a * 2).z == 6.0 && (2.0 * a).x == 2.0 && (a / 2).x == 0.5); ok = ok && (a + bb).y == 3.0 && (a - bb).y == 1.0 && (a * 2).z == 6.0 && (2.0 * a).x == 2.0 && (a / 2).x == 0.5;\n\
         checks.push(dot(a, bb) == 2.0 && cross(bb, a).x == 3.0 && norm(vec3(3, 4, 0)) == 5.0 && a[2] == 3.0 && -a == vec3(-1,-2,-3)); ok = ok && dot(a, bb) == 2.0 && cross(bb, a).x == 3.0 && norm(vec3(3, 4, 0)) == 5.0 && a[2] == 3.0 && -a == vec3(-1,-2,-3);\n\
         checks.push(normalize(vec3(0, 0, 2)) == vec3(0, 0, 1) && `${a}` == \"vec3(1, 2, 3)\"); ok = ok && normalize(vec3(0, 0, 2)) == vec3(0, 0, 1) && `${a}` == \"vec3(1, 2, 3)\";\n\
         if !ok { print(checks); } ok",
    );
    assert!(v.as_bool().unwrap(), "{}", s.take_output());
    // Bulk functions.
    cmds(&mut s, "ball create position (0.3,0,0.3) radius 0.01");
    let v = rhai(
        &mut s,
        "let p = positions(); let ok = true; let checks = []; ok = p.len() == 2 && p[1].x == 0.3;\n\
         let f = positions_flat(); checks.push(f.len() == 6 && f[3] == 0.3); ok = ok && f.len() == 6 && f[3] == 0.3;\n\
         checks.push(ids() == [0, 2] && radii()[1] == 0.01 && masses().len() == 2 && velocities().len() == 2); ok = ok && ids() == [0, 2] && radii()[1] == 0.01 && masses().len() == 2 && velocities().len() == 2;\n\
         set_velocities([vec3(0,0,1), [0,0,2]]); checks.push(ball(2).vel.z == 2.0); ok = ok && ball(2).vel.z == 2.0;\n\
         scale_velocities(0.5); checks.push(ball(2).vel.z == 1.0); ok = ok && ball(2).vel.z == 1.0;\n\
         set_forces_applied([vec3(0,0,0), vec3(1,0,0)]); checks.push(ball(2).force_applied.x == 1.0); ok = ok && ball(2).force_applied.x == 1.0;\n\
         set_positions([vec3(0,0,0.0099), vec3(0.3,0.1,0.3)]); checks.push(ball(2).pos.y == 0.1); ok = ok && ball(2).pos.y == 0.1;\n\
         checks.push(balls_in(#{box: [0.2, 0.4, 0, 0.2, 0.2, 0.4]}).len() == 1 && balls_in(#{sphere: [0,0,0,0.1]})[0].id == 0); ok = ok && balls_in(#{box: [0.2, 0.4, 0, 0.2, 0.2, 0.4]}).len() == 1 && balls_in(#{sphere: [0,0,0,0.1]})[0].id == 0;\n\
         checks.push(balls().len() == 2 && gravity().z == -9.81 && kinetic_energy() > 0.0); ok = ok && balls().len() == 2 && gravity().z == -9.81 && kinetic_energy() > 0.0;\n\
         if !ok { print(checks); } ok",
    );
    assert!(v.as_bool().unwrap(), "{}", s.take_output());
    // solve() and servo().
    cmds(
        &mut s,
        "ball delete range id 2\nball attribute velocity (0,0,0) force-applied (0,0,0) damp 0.7",
    );
    let v = rhai(&mut s, "let r = solve(#{ratio: 1e-2, cycles: 200000}); r.converged && r.steps > 0 && r.ratio < 1e-2");
    assert!(v.as_bool().unwrap());
    rhai(&mut s, "servo(\"floor\", 1e3, #{gain: 0.3, vmax: 0.01});");
    assert!(s.model().world.walls()[0].servo.is_some());
}

#[test]
fn command_from_rhai_and_error_kinds() {
    let mut s = session();
    rhai(
        &mut s,
        "let r = 0.1;\nfor i in 0..3 { command(`ball create position (${i}, 0, 0) radius @r`); }",
    );
    assert_eq!(s.model().world.balls().len(), 3);
    rhai(
        &mut s,
        "command(\"model gravity 0 0 -1\\nmodel timestep fix 1e-3\");",
    );
    assert_eq!(s.model().world.gravity().z, -1.0);
    // A command's model error inside Rhai: positioned at the call, kind Model (exit code 1).
    let e = s
        .run_rhai(
            "t.rhai",
            "let x = 1;\n  command(\"ball create position (0,0,0) radius -1\");",
        )
        .unwrap_err();
    assert_eq!((e.error.line, e.error.col), (2, 3), "{e}");
    assert!(
        e.error.message.contains("the radius must be > 0, got -1"),
        "{e}"
    );
    assert!(e.error.message.contains("column 37"), "{e}");
    assert_eq!(e.kind, ErrorKind::Model);
    assert_eq!(e.exit_code(), 1);
    // A parse error inside command(): exit code 2.
    let e = s
        .run_rhai("t.rhai", "command(\"ball creat\");")
        .unwrap_err();
    assert_eq!(e.exit_code(), 2, "{e}");
    // Plain Rhai errors: exit code 2, with the script position, also in define blocks.
    let e = s
        .run_commands(
            "f.dem",
            "model new\ndefine\n  let a = 1;\n  let b = a + nosuch;\nend",
        )
        .unwrap_err();
    assert_eq!(
        (e.error.file.as_str(), e.error.line, e.error.col),
        ("f.dem", 4, 15),
        "{e}"
    );
    assert_eq!(e.error.len, 6, "caret under the whole name: {e}");
    assert_eq!(e.kind, ErrorKind::Script);
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("4 |   let b = a + nosuch;"), "{e}");
    // An error inside a function defined in another block is placed in that block, with the
    // call as a note.
    cmds(
        &mut s,
        "model new\n\n\ndefine\n  fn deep(x) {\n    x.no_such_method()\n  }\nend",
    );
    let e = s
        .run_commands("g.dem", "define\n  deep(1);\nend")
        .unwrap_err();
    assert_eq!(
        (e.error.file.as_str(), e.error.line, e.error.col),
        ("t.dem", 6, 7),
        "{e}"
    );
    assert!(
        e.notes
            .iter()
            .any(|n| n.contains("in function `deep` called at g.dem:2:3")),
        "{e}"
    );
    // Syntax errors in a block.
    let e = s
        .run_commands("h.dem", "define\n  let = 3;\nend")
        .unwrap_err();
    assert_eq!((e.error.line, e.error.col), (2, 7), "{e}");
    assert!(e.error.message.starts_with("syntax error"), "{e}");
    // A callback error stops the cycle at a step boundary.
    cmds(&mut s, "ball create position (0,0,0) radius 0.1\nmodel timestep fix 1e-3\ndefine\n  fn boom() { if step() == 5 { throw \"boom\"; } }\nend\ncallback add boom");
    let e = s.run_commands("t.dem", "model cycle 100").unwrap_err();
    assert_eq!(s.model().world.step_count(), 5);
    assert!(
        e.to_string().contains("boom") && e.to_string().contains("in callback `boom` after step 5"),
        "{e}"
    );
    // print() goes to the session output.
    rhai(&mut s, "print(\"hello\");");
    assert!(s.take_output().contains("hello"));
    // Callbacks from Rhai with a function pointer and a closure.
    cmds(&mut s, "callback remove boom");
    rhai(&mut s, "let k = 0;\nfn tick() { k += 1; }\ncallback(tick, 2);\ncallback(|| k += 100, 5);\ncycle(10);");
    assert_eq!(int(&s, "k"), 5 + 200);
    rhai(&mut s, "remove_callback(\"tick\");\ncycle(2);");
    assert_eq!(int(&s, "k"), 205);
    assert_eq!(s.callbacks().len(), 1);
}

#[test]
fn runaway_loops_stop_at_the_time_limit() {
    let mut s = session();
    cmds(
        &mut s,
        "ball create position (0,0,0) radius 0.1\nmodel timestep fix 1e-3",
    );
    s.set_max_seconds(Some(0.3));
    let t = std::time::Instant::now();
    let e = s
        .run_rhai("t.rhai", "let n = 0;\nloop { n += 1; }")
        .unwrap_err();
    assert!(t.elapsed().as_secs_f64() < 5.0);
    assert_eq!(e.kind, ErrorKind::Interrupted, "{e}");
    assert!(e.error.message.contains("--max-seconds"), "{e}");
    assert_eq!(e.error.line, 2);
    // A long cycle stops at a step boundary with the model intact.
    s.set_max_seconds(Some(0.3));
    let e = s
        .run_commands("t.dem", "model cycle 1000000000")
        .unwrap_err();
    assert_eq!(e.kind, ErrorKind::Interrupted, "{e}");
    let w = &s.model().world;
    assert!(w.step_count() > 0 && w.step_count() < 1_000_000_000);
    assert!((w.time() - w.step_count() as f64 * 1e-3).abs() < 1e-6 * w.time().max(1.0));
}

#[test]
fn substitution_values() {
    let mut s = session();
    s.set_global("n", Dynamic::from(3_i64));
    s.set_global("name", Dynamic::from("lid".to_string()));
    cmds(
        &mut s,
        "model timestep fix 1e-3\nball create position (0,0,0) radius 0.1\nmodel cycle @n",
    );
    assert_eq!(s.model().world.step_count(), 3);
    assert_eq!(s.eval("n * 2").unwrap().as_int().unwrap(), 6);
    let e = s.eval("nosuch").unwrap_err();
    assert!(e.to_string().contains("nosuch"), "{e}");
    assert!(
        matches!(e, ballast::exec::HostError::Script(_)),
        "an unknown variable is a script error: {e:?}"
    );
    cmds(
        &mut s,
        "wall create name @name position (0,0,1) normal (0,0,-1)",
    );
    assert_eq!(s.model().world.walls()[0].name, "lid");
    let e = s
        .run_commands("t.dem", "model cycle [#{a: 1}]")
        .unwrap_err();
    assert!(
        e.error.message.contains("cannot stand for a command value"),
        "{e}"
    );
}

/// A small falling pack, then `model cycle` with what the session must do between steps.
fn falling_pack(hooks: &str) -> Session {
    let mut s = session();
    cmds(
        &mut s,
        "model seed 3\ncontact model linear kn 1e4 friction 0.5 damp-normal 0.2\n\
         wall create plane name floor position (0,0,0) normal (0,0,1)\n\
         ball generate number 300 radius 0.0005 0.0005 box 0 0.01 0 0.01 0 0.01\n\
         ball attribute density 2650\nmodel gravity 0 0 -9.81\nmodel timestep fix 1e-6",
    );
    cmds(&mut s, hooks);
    cmds(&mut s, "model cycle 1000");
    s
}

#[test]
fn quiet_steps_run_as_a_batch_with_the_same_results_and_hooks_on_time() {
    // `model cycle` takes the steps between hooks as one batch on the world's threads; the
    // callbacks, histories and calm still come exactly at their steps.
    let hooks = "define\n  let seen = [];\n  fn tick() { seen.push(step()); }\nend\n\
                 callback add tick every 13\nhistory add name ke kinetic-energy every 37\nmodel cycle 0";
    let batched = falling_pack(hooks);
    let seen: Vec<i64> = batched
        .global("seen")
        .unwrap()
        .into_array()
        .unwrap()
        .iter()
        .map(|v| v.as_int().unwrap())
        .collect();
    assert_eq!(seen, (1..=1000 / 13).map(|k| 13 * k).collect::<Vec<i64>>());
    let h = &batched.model().output.histories.list[0];
    assert_eq!(
        h.steps,
        (0..=1000 / 37).map(|k| 37 * k).collect::<Vec<u64>>()
    );
    // The same physics, every step a hook (no batch): the same bits.
    let per_step =
        falling_pack("define\n  fn every_step() { }\nend\ncallback add every_step every 1");
    assert_eq!(
        batched.model().world.balls().pos,
        per_step.model().world.balls().pos
    );
    assert_eq!(
        batched.model().world.balls().vel,
        per_step.model().world.balls().vel
    );
    assert_eq!(batched.model().world.step_count(), 1000);
}
