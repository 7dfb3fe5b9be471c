//! PFC contact bonds: a two-ball bond pulled apart breaks at its normal strength, sheared it
//! breaks at its shear strength (within 1 %); breakages are logged; no re-bonding.
use ballast::core::balls::fix;
use ballast::core::bond::{BondKind, BondParams, BondTarget, BreakMode};
use ballast::core::*;

const R: f64 = 1e-3;
const KN: f64 = 1e6;
const SN: f64 = 10.0;
const SS: f64 = 6.0;

fn bonded_pair() -> (World, usize, usize) {
    let mut w = World::new();
    let a = w.add_ball(vec3(0.0, 0.0, 0.0), R, 2650.0, 0).unwrap();
    let b = w.add_ball(vec3(2.0 * R, 0.0, 0.0), R, 2650.0, 0).unwrap();
    let mat = Material {
        kn: KN,
        ks: KN,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let made = w
        .install_bonds(
            BondParams::contact(BondKind::Contact, SN, SS),
            &BondTarget::default(),
        )
        .unwrap();
    assert_eq!(made, 1);
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    w.set_fixity(ia, fix::VEL | fix::SPIN);
    w.set_fixity(ib, fix::VEL | fix::SPIN);
    (w, ia, ib)
}

#[test]
fn breaks_in_tension_at_the_normal_strength() {
    let (mut w, ia, ib) = bonded_pair();
    // k_n v dt = 0.01 N per step: 0.1 % of the strength.
    w.balls_mut().vel_mut()[ib] = vec3(1e-2, 0.0, 0.0);
    let mut peak: f64 = 0.0;
    let mut broke_at = None;
    for s in 0..3000 {
        w.step().unwrap();
        // Tension pulls ball a towards b (+x).
        peak = peak.max(w.balls().force[ia].x);
        if broke_at.is_none() && !w.bonds().events.is_empty() {
            broke_at = Some(s);
        }
    }
    println!("tension: peak {peak:.5} N, strength {SN} N, broke at step {broke_at:?}");
    assert!((peak / SN - 1.0).abs() < 0.01, "peak {peak}");
    assert_eq!(w.bonds().events.len(), 1);
    let e = &w.bonds().events[0];
    assert_eq!((e.kind, e.mode), (BondKind::Contact, BreakMode::Tension));
    assert_eq!(w.bonds().broken_count[1], [1, 0]);
    assert_eq!(w.bond_breaks(), 1);
    // Apart and unbonded: no force.
    assert_eq!(w.balls().force[ia], Vec3::zeros());
    assert_eq!(w.bonds().intact_count(), 0);
    // Back into contact: compression only, no bond.
    w.balls_mut().vel_mut()[ib] = vec3(-1e-2, 0.0, 0.0);
    for _ in 0..6000 {
        w.step().unwrap();
    }
    assert!(
        w.balls().force[ia].x < 0.0,
        "in compression: {:?}",
        w.balls().force[ia]
    );
    assert_eq!(w.bonds().intact_count(), 0);
}

#[test]
fn breaks_in_shear_at_the_shear_strength() {
    let (mut w, ia, ib) = bonded_pair();
    w.balls_mut().vel_mut()[ib] = vec3(0.0, 1e-2, 0.0);
    let mut peak: f64 = 0.0;
    for _ in 0..3000 {
        w.step().unwrap();
        peak = peak.max(w.balls().force[ia].y);
    }
    println!("shear: peak {peak:.5} N, strength {SS} N");
    assert!((peak / SS - 1.0).abs() < 0.01, "peak {peak}");
    assert_eq!(w.bonds().events.len(), 1);
    assert_eq!(w.bonds().events[0].mode, BreakMode::Shear);
    assert_eq!(w.balls().force[ia].norm(), 0.0);
}

#[test]
fn refused_step_leaves_bonds_unchanged() {
    let (mut w, _ia, ib) = bonded_pair();
    w.balls_mut().vel_mut()[ib] = vec3(1e-2, 0.0, 0.0);
    for _ in 0..500 {
        w.step().unwrap();
    }
    let before = w.bonds().list.clone();
    // A huge timestep makes the step check refuse the step.
    w.set_fixity(ib, 0);
    w.set_timestep(Timestep::Fixed(1.0)).unwrap();
    assert!(w.step().is_err());
    assert_eq!(w.bonds().list, before);
}

#[test]
fn bond_survives_save_and_restore() {
    let (mut w, _ia, ib) = bonded_pair();
    w.balls_mut().vel_mut()[ib] = vec3(1e-2, 0.0, 0.0);
    for _ in 0..400 {
        w.step().unwrap();
    }
    let bytes = postcard_roundtrip(&w);
    let mut w2 = bytes;
    for _ in 0..1500 {
        w.step().unwrap();
        w2.step().unwrap();
    }
    assert_eq!(w.bonds().list, w2.bonds().list);
    assert_eq!(w.bonds().events, w2.bonds().events);
    assert_eq!(w.balls().force, w2.balls().force);
}

fn postcard_roundtrip(w: &World) -> World {
    let path = std::env::temp_dir().join(format!("ballast_bond_{}.sav", std::process::id()));
    ballast::io::save::save(&path, w, &Default::default()).unwrap();
    let w2 = ballast::io::save::load(&path).unwrap().world;
    let _ = std::fs::remove_file(&path);
    w2
}
