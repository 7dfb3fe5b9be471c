//! What the core reports: the refused step's critical timestep, masses and positions refused at
//! creation, the contact count of `model list`, and numbers printed without a −0 sign.

use ballast::core::math::Shown;
use ballast::core::*;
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

/// A fixed timestep far above the critical one is refused with the critical timestep of the
/// stiff contact, not `inf` (the fixed-step pass does not sum stiffnesses).
#[test]
fn refused_step_names_a_finite_critical_timestep() {
    let mut w = World::new();
    let m = Material {
        kn: 1e8,
        ks: 1e8,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, m, None).unwrap();
    w.add_ball(vec3(0.0, 0.0, 0.0), 0.001, 2650.0, 0).unwrap();
    w.add_ball(vec3(0.0019, 0.0, 0.0), 0.001, 2650.0, 0)
        .unwrap();
    w.set_timestep(Timestep::Fixed(1e-3)).unwrap();
    let msg = w.step().unwrap_err().to_string();
    // The ball's critical timestep: the rotational one, √(I / (k_s R²)) = √(0.4 m / k_s), is
    // below √(m / k_n); m = 2650 · 4/3 π (1 mm)³.
    let mass = 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
    let expect = format!("critical {:.3e} s", (0.4 * mass / 1e8_f64).sqrt());
    assert!(msg.contains(&expect), "{msg}\nexpected `{expect}`");
    assert!(!msg.contains("inf"), "{msg}");
    assert_eq!(w.step_count(), 0, "the step was not taken");
}

/// A radius or density whose mass overflows or underflows is refused at creation, naming the
/// mass; so is a ball outside a bounded domain (the message gives the extent). Nothing is added.
#[test]
fn creation_refuses_bad_mass_and_outside_domain() {
    let mut w = World::new();
    let e = w
        .add_ball(vec3(0.0, 0.0, 0.0), 1e300, 2650.0, 0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mass of inf kg") && e.contains("finite mass > 0"),
        "{e}"
    );
    let e = w
        .add_ball(vec3(0.0, 0.0, 0.0), 1e-120, 2650.0, 0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("mass of 0 kg"), "{e}");
    let id = w.add_ball(vec3(0.0, 0.0, 0.0), 0.01, 2650.0, 0).unwrap();
    let i = w.balls().index(id).unwrap();
    assert!(w.set_radius(i, 1e300).is_err() && w.set_density(i, 1e-320).is_err());
    assert_eq!(w.balls().radius[i], 0.01);
    w.set_domain(
        vec3(-0.1, -0.1, -0.1),
        vec3(0.1, 0.1, 0.1),
        [Condition::Destroy; 3],
    )
    .unwrap();
    let e = w
        .add_ball(vec3(0.0, 0.0, 0.2), 0.01, 2650.0, 0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("(0, 0, 0.2) m is outside the domain [-0.1, 0.1] x [-0.1, 0.1] x [-0.1, 0.1] m"),
        "{e}"
    );
    assert_eq!(w.balls().len(), 1);

    let mut s = session();
    let e = fails(&mut s, "ball create position (0,0,0) radius 1e300");
    assert!(
        e.contains("t.dem:1:") && e.contains("mass of inf kg"),
        "{e}"
    );
    ok(&mut s, "model domain extent -1 1 -1 1 -1 1");
    let e = fails(&mut s, "ball create position (0,0,2) radius 0.1");
    assert!(
        e.contains("t.dem:1:") && e.contains("outside the domain [-1, 1] x [-1, 1] x [-1, 1] m"),
        "{e}"
    );
    assert_eq!(s.model().world.balls().len(), 0);
}

/// `model list` counts the contacts `contacts()` lists, which are those the last step's force
/// pass saw, in a pack that is gaining and losing contacts.
#[test]
fn model_list_counts_the_listed_contacts() {
    let mut s = session();
    ok(&mut s, "contact model linear kn 1e5 damp-normal 0.3\nmodel gravity 0 0 -9.81\nwall create name floor position (0,0,0) normal (0,0,1)");
    for k in 0..12 {
        let (x, z) = (0.0015 * (k % 3) as f64, 0.006 + 0.0025 * k as f64);
        ok(
            &mut s,
            &format!(
                "ball create position ({x},{},{z}) radius 0.001",
                0.0007 * (k % 2) as f64
            ),
        );
    }
    ok(
        &mut s,
        "ball attribute velocity (0,0,-0.5)\nmodel timestep fix 2e-6",
    );
    let mut changed = 0;
    let mut last = 0;
    for _ in 0..60 {
        ok(&mut s, "model cycle 100");
        let listed = s.model().world.contacts().len();
        // The force pass of the last step saw as many.
        assert_eq!(listed as u64, s.model().world.stats().contacts);
        let out = ok(&mut s, "model list");
        let line = out
            .lines()
            .find(|l| l.starts_with("contacts"))
            .unwrap()
            .to_string();
        assert_eq!(
            line.split_whitespace()
                .nth(1)
                .unwrap()
                .parse::<usize>()
                .unwrap(),
            listed,
            "{line}"
        );
        changed += (listed != last) as u32;
        last = listed;
    }
    assert!(changed > 2, "the contact count never changed");
}

/// −0 prints as 0 in listings, CSV and Rhai vectors.
#[test]
fn negative_zero_prints_as_zero() {
    assert_eq!(
        format!(
            "{} {:e} {:.3e} {:>5}",
            Shown(-0.0),
            Shown(-0.0),
            Shown(-0.0),
            Shown(-0.0)
        ),
        "0 0e0 0.000e0     0"
    );
    assert_eq!(format!("{} {:e}", Shown(-1.5), Shown(f64::NAN)), "-1.5 NaN");
    assert_eq!(
        ballast::exec::fmt_vec(&vec3(-0.0, 1.0, -0.0)),
        "(0.000000e0, 1.000000e0, 0.000000e0)"
    );
    let mut s = session();
    // A ball held at a velocity of −0 along z, under a gravity of −0.
    ok(&mut s, "model gravity 0 0 -0.0\nball create position (-0.0,0,0) radius 0.1\nball attribute velocity (0,0,-0.0)\nball fix velocity");
    assert!(s.model().world.balls().vel[0].z.is_sign_negative());
    let out = ok(&mut s, "model list\nball list");
    assert!(
        !out.contains("-0 ") && !out.contains("-0.000000e0") && !out.contains("-0e0"),
        "{out}"
    );
    let out = ok(
        &mut s,
        "define\n  let v = vec3(-0.0, 0.0, -0.0);\n  print(`${v}`);\nend",
    );
    assert!(out.contains("vec3(0, 0, 0)"), "{out}");
    let dir = std::env::temp_dir().join(format!("ballast-negzero-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("h.csv");
    ok(&mut s, &format!("history add name vz every 1 ball.vel.z id 0\nmodel timestep fix 1e-4\nmodel cycle 2\nhistory export \"{}\"", csv.display()));
    assert!(
        s.model().world.balls().vel[0].z.is_sign_negative(),
        "the fixed velocity kept its sign"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(!text.contains("-0e0"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}
