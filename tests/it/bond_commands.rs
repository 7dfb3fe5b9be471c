//! The commands of docs/bonds.md through a session: `contact model brittle|nonlinear`,
//! `contact bond`, `contact parallel-bond`, `clump template|create|generate|list`. Values reach
//! the core unchanged; bad input is an error at its position and changes nothing.

use ballast::core::bond::BondKind;
use ballast::core::LawKind;
use ballast::exec::ErrorKind;
use ballast::script::{Session, SessionOptions};
use std::f64::consts::PI;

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

/// Bonds, clumps, law and balls, for "nothing changed" checks.
fn fingerprint(s: &Session) -> String {
    let w = &s.model().world;
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        w.bonds().list,
        w.bonds().params,
        w.clumps().list,
        w.law(),
        w.materials(),
        w.balls().pos
    )
}

/// Two balls of radius 1 mm, touching.
const PAIR: &str =
    "ball create position (0,0,0) radius 1e-3\nball create position (2e-3,0,0) radius 1e-3";

#[test]
fn laws_and_bonds_from_commands() {
    let mut s = session();
    ok(&mut s, PAIR);
    ok(
        &mut s,
        "contact model nonlinear p0 2 d0 1e-4 dt 1e-3 ks 1e5 friction 0.4",
    );
    {
        let w = &s.model().world;
        assert_eq!(w.law(), LawKind::Nonlinear);
        let m = &w.materials()[0];
        assert_eq!(
            (m.p0, m.d0, m.d_t, m.ks, m.friction),
            (2.0, 1e-4, 1e-3, 1e5, 0.4)
        );
    }
    let before = fingerprint(&s);
    let e = fails(&mut s, "contact model nonlinear p0 2 d0 -1e-4 dt 1e-3");
    assert_eq!(
        (e.error.line, e.error.col, e.kind),
        (1, 33, ErrorKind::Model),
        "{e}"
    );
    assert!(e.error.message.contains("d0"), "{e}");
    assert_eq!(fingerprint(&s), before);

    // The brittle law bonds the touching pair, with the given strengths.
    ok(
        &mut s,
        "contact model brittle kn 1e6 tension 5 cohesion 2 friction 0.3",
    );
    {
        let w = &s.model().world;
        assert_eq!(w.law(), LawKind::Brittle);
        assert_eq!(
            (
                w.materials()[0].kn,
                w.materials()[0].ks,
                w.materials()[0].tension,
                w.materials()[0].cohesion
            ),
            (1e6, 1e6, 5.0, 2.0)
        );
        assert_eq!(w.bonds().intact_count(), 1);
        let bd = &w.bonds().list[0];
        let p = &w.bonds().params[bd.param as usize];
        assert_eq!(
            (bd.kind, p.normal_strength, p.shear_strength),
            (BondKind::Cohesion, 5.0, 2.0)
        );
    }
    // Back to linear: the cohesion goes; contact bonds go on.
    ok(&mut s, "contact model linear kn 1e6");
    assert_eq!(s.model().world.bonds().intact_count(), 0);
    let out = ok(&mut s, "contact bond normal-strength 3 shear-strength 4");
    assert!(out.contains("bonded 1 pairs"), "{out}");
    {
        let w = &s.model().world;
        let bd = &w.bonds().list[0];
        let p = &w.bonds().params[bd.param as usize];
        assert_eq!(
            (bd.kind, p.normal_strength, p.shear_strength),
            (BondKind::Contact, 3.0, 4.0)
        );
    }
    let out = ok(&mut s, "contact parallel-bond kn 1e12 normal-strength 1e6 shear-strength 2e6 radius-multiplier 0.5");
    assert!(out.contains("bonded 1 pairs (1 intact"), "{out}");
    {
        let w = &s.model().world;
        let bd = &w.bonds().list[0];
        let p = &w.bonds().params[bd.param as usize];
        assert_eq!(bd.kind, BondKind::Parallel);
        assert_eq!(
            (
                p.kn,
                p.ks,
                p.normal_strength,
                p.shear_strength,
                p.radius_multiplier
            ),
            (1e12, 1e12, 1e6, 2e6, 0.5)
        );
    }
    // A gap wider than the pair's: nothing; `gap` reaches it.
    ok(&mut s, "ball create position (0,0,2.5e-3) radius 1e-3");
    let out = ok(&mut s, "contact bond normal-strength 1 shear-strength 1");
    assert!(out.contains("bonded 1 pairs"), "{out}");
    let out = ok(
        &mut s,
        "contact bond normal-strength 1 shear-strength 1 gap 6e-4",
    );
    assert!(out.contains("bonded 2 pairs"), "{out}");

    let before = fingerprint(&s);
    let e = fails(
        &mut s,
        "contact parallel-bond kn 1e12 normal-strength 1e6 shear-strength 2e6 radius-multiplier -1",
    );
    assert_eq!((e.error.line, e.error.col), (1, 88), "{e}");
    assert!(e.error.message.contains("radius-multiplier"), "{e}");
    let e = fails(&mut s, "contact bond normal-strength 0 shear-strength 1");
    assert!(e.error.message.contains("normal-strength"), "{e}");
    let e = fails(
        &mut s,
        "contact bond normal-strength 1 shear-strength 1 range group nosuch",
    );
    assert!(e.error.message.contains("nosuch"), "{e}");
    // The Hertz law cannot carry contact bonds: neither switch to it nor bond under it.
    let e = fails(&mut s, "contact model hertz shear 1e9");
    assert!(e.error.message.contains("contact bonds"), "{e}");
    assert_eq!(fingerprint(&s), before);
    let mut s = session();
    ok(&mut s, PAIR);
    ok(&mut s, "contact model hertz shear 1e9");
    let before = fingerprint(&s);
    let e = fails(&mut s, "contact bond normal-strength 1 shear-strength 1");
    assert!(e.error.message.contains("linear"), "{e}");
    assert_eq!(fingerprint(&s), before);
}

#[test]
fn clumps_from_commands() {
    let mut s = session();
    let r: f64 = 1e-3;
    let out = ok(
        &mut s,
        "clump template name pair spheres -0.5e-3 0 0 1e-3 0.5e-3 0 0 1e-3",
    );
    assert!(out.contains("2 spheres"), "{out}");
    let out = ok(
        &mut s,
        "clump create template pair position (0,0,0.01) density 2000 spin (0,0,5) damp 0.1",
    );
    assert!(out.contains("clump 0: 2 spheres"), "{out}");
    {
        let w = &s.model().world;
        assert_eq!((w.clumps().list.len(), w.balls().len()), (1, 2));
        let c = &w.clumps().list[0];
        // Two spheres minus the lens of centre distance d = r: V = 8/3 pi r^3 - pi (4r + d)(2r - d)^2 / 12.
        let v = 8.0 / 3.0 * PI * r.powi(3) - PI * (4.0 * r + r) * (r * r) / 12.0;
        println!(
            "clump mass {:.6e} kg, analytic union {:.6e} kg",
            c.mass,
            2000.0 * v
        );
        assert!((c.mass / (2000.0 * v) - 1.0).abs() < 1e-3);
        assert!((c.spin - ballast::core::vec3(0.0, 0.0, 5.0)).norm() < 1e-12);
        assert_eq!((c.pos, c.damp), (ballast::core::vec3(0.0, 0.0, 0.01), 0.1));
    }
    let before = fingerprint(&s);
    let e = fails(
        &mut s,
        "clump create spheres 0 0 0 1e-3 0 0 1e-3 position (0,0,0)",
    );
    assert_eq!((e.error.line, e.error.col), (1, 22), "{e}");
    assert!(e.error.message.contains("multiple of 4"), "{e}");
    let e = fails(&mut s, "clump create template nosuch position (0,0,0)");
    assert_eq!((e.error.line, e.error.col), (1, 23), "{e}");
    let e = fails(
        &mut s,
        "clump create template pair position (0,0,0) density -1",
    );
    assert!(e.error.message.contains("density"), "{e}");
    let e = fails(&mut s, "clump create template pair position (0,0,0) damp 1");
    assert!(e.error.message.contains("damp"), "{e}");
    let e = fails(
        &mut s,
        "clump create template pair spheres 0 0 0 1e-3 position (0,0,0)",
    );
    assert_eq!(e.kind, ErrorKind::Parse, "{e}");
    let e = fails(&mut s, "clump template name bad spheres 0 0 0 -1e-3");
    assert!(e.error.message.contains("radius"), "{e}");
    assert_eq!(fingerprint(&s), before);

    let out = ok(&mut s, "clump generate template pair number 10 box 0 0.02 0 0.02 0 0.02 scale 0.8 1.2 group grains");
    assert!(out.contains("placed 10 of 10 clumps"), "{out}");
    {
        let w = &s.model().world;
        assert_eq!((w.clumps().list.len(), w.balls().len()), (11, 22));
        let g = w.find_group("grains").unwrap();
        assert_eq!(w.balls().group.iter().filter(|&&x| x == g).count(), 20);
    }
    let e = fails(&mut s, "clump generate template pair number 3");
    assert!(e.error.message.contains("box"), "{e}");
    let out = ok(&mut s, "clump list");
    assert!(
        out.starts_with("11 clumps") && out.contains("clump 10: 2 spheres"),
        "{out}"
    );
    let out = ok(&mut s, "help clump");
    assert!(
        out.contains("template") && out.contains("generate"),
        "{out}"
    );
    let out = ok(&mut s, "help contact parallel-bond");
    assert!(out.contains("radius-multiplier"), "{out}");
}
