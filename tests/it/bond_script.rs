//! Bonds and clumps from Rhai and histories: `on_bond_break(e)` is called once per breakage,
//! `bond_events()`, `bond_breaks()`, `bond_count()`, the `bond-breaks` / `bond-count` history
//! quantities, `c.bonded` / `c.bond` of contacts, and `Clump` handles.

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

fn float(v: Dynamic) -> f64 {
    v.as_float().unwrap_or_else(|_| v.as_int().unwrap() as f64)
}

#[test]
fn breakage_reaches_callbacks_histories_and_contacts() {
    let mut s = session();
    // Two touching balls with a contact bond of normal strength 10 N, pulled apart at
    // k_n v dt = 0.01 N per step: it breaks after about 1000 steps.
    cmds(
        &mut s,
        "contact model linear kn 1e6\n\
         ball create position (0,0,0) radius 1e-3\n\
         ball create position (2e-3,0,0) radius 1e-3\n\
         contact bond normal-strength 10 shear-strength 6\n\
         model timestep fix 1e-6\n\
         history add name nb every 1 bond-breaks\n\
         history add name nt every 1 bond-breaks-tension\n\
         history add name nbonds every 1 bond-count\n\
         define\n\
           let seen = [];\n\
           let broken_at = -1;\n\
           fn on_bond_break(e) { seen.push(e); broken_at = step(); }\n\
           for b in balls() { b.fix(); }\n\
           let moving = balls()[1];\n\
           moving.vel = vec3(0.01, 0.0, 0.0);\n\
         end",
    );
    let v = rhai(
        &mut s,
        "let c = contacts(); [c.len(), c[0].bonded, c[0].bond, bond_count()]",
    );
    let v = v.into_array().unwrap();
    assert_eq!(v[0].as_int().unwrap(), 1);
    assert!(v[1].as_bool().unwrap());
    assert_eq!(v[2].clone().into_string().unwrap(), "contact");
    assert_eq!(v[3].as_int().unwrap(), 1);
    cmds(&mut s, "model cycle 1500");
    let v = rhai(
        &mut s,
        "[seen.len(), seen[0].kind, seen[0].mode, seen[0].step, broken_at, bond_breaks(), bond_count(), \
          bond_events().len(), bond_events(1).len(), contacts().len()]",
    )
    .into_array()
    .unwrap();
    assert_eq!(v[0].as_int().unwrap(), 1, "one call for one breakage");
    assert_eq!(v[1].clone().into_string().unwrap(), "contact");
    assert_eq!(v[2].clone().into_string().unwrap(), "tension");
    let step = v[3].as_int().unwrap();
    println!("bond broke at step {step} (strength / (k_n v dt) = 1000)");
    assert!((995..=1005).contains(&step), "{step}");
    assert_eq!(
        v[4].as_int().unwrap(),
        step,
        "called after the step in which it broke"
    );
    assert_eq!((v[5].as_int().unwrap(), v[6].as_int().unwrap()), (1, 0));
    assert_eq!(
        (
            v[7].as_int().unwrap(),
            v[8].as_int().unwrap(),
            v[9].as_int().unwrap()
        ),
        (1, 0, 0)
    );
    // The histories step from 0 to 1 (and 1 to 0) at that step.
    let h = rhai(
        &mut s,
        "[history_values(\"nb\"), history_values(\"nt\"), history_values(\"nbonds\")]",
    )
    .into_array()
    .unwrap();
    let series: Vec<Vec<f64>> = h
        .into_iter()
        .map(|a| a.into_array().unwrap().into_iter().map(float).collect())
        .collect();
    let first_one = series[0]
        .iter()
        .position(|&x| x == 1.0)
        .expect("recorded the break");
    assert_eq!(series[0][first_one - 1], 0.0);
    assert_eq!(series[0][..], series[1][..]);
    assert!(series[2].iter().zip(&series[0]).all(|(b, n)| b + n == 1.0));
    assert_eq!(*series[0].last().unwrap(), 1.0);
}

#[test]
fn clump_handles() {
    let mut s = session();
    cmds(
        &mut s,
        "clump template name pair spheres -0.5e-3 0 0 1e-3 0.5e-3 0 0 1e-3\n\
         clump create template pair position (0,0,0) density 1000\n\
         model timestep fix 1e-5",
    );
    let v = rhai(
        &mut s,
        "let c = clumps()[0]; c.vel = vec3(2.0, 0.0, 0.0); c.spin = vec3(0.0, 0.0, 3.0);\n\
         [c.id, c.mass, c.volume * c.density, c.inertia[2][2] * c.spin.z, c.balls.len(), c == clump(0), c.damp]",
    )
    .into_array()
    .unwrap();
    assert_eq!(v[0].as_int().unwrap(), 0);
    assert_eq!(float(v[1].clone()), float(v[2].clone()));
    assert!(float(v[3].clone()) > 0.0);
    assert_eq!(v[4].as_int().unwrap(), 2);
    assert!(v[5].as_bool().unwrap());
    cmds(&mut s, "model cycle 10");
    let v = rhai(
        &mut s,
        "let c = clump(0); [c.pos.x, c.spin.z, c.balls[0].vel.x]",
    )
    .into_array()
    .unwrap();
    // Free flight without gravity: x = v t after 10 steps of 1e-5 s; the spin stays.
    assert!((float(v[0].clone()) - 2.0 * 1e-4).abs() < 1e-15, "{v:?}");
    assert!((float(v[1].clone()) - 3.0).abs() < 1e-12, "{v:?}");
    for bad in [
        "clump(7)",
        "clump(-1)",
        "clump(0).damp = 1.5",
        "clump(0).vel = 3",
    ] {
        assert!(s.run_rhai("t.rhai", bad).is_err(), "{bad}");
    }
}
