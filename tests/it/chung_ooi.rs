//! Chung & Ooi (2011) benchmark tests against the core API.
use crate::common::{elastic, impact, rigid_floor};
use ballast::core::*;

/// Glass: E = 48 GPa, ν = 0.2, no friction.
fn glass() -> Material {
    elastic(4.8e10, 0.2, 0.0)
}

#[test]
fn test1_glass_head_on() {
    let mut w = World::new();
    let r = 0.010;
    w.set_contact_model(LawKind::Hertz, glass(), None).unwrap();
    let a = w.add_ball(vec3(-r - 1e-6, 0.0, 0.0), r, 2800.0, 0).unwrap();
    let b = w.add_ball(vec3(r + 1e-6, 0.0, 0.0), r, 2800.0, 0).unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    w.balls_mut().vel_mut()[ia] = vec3(10.0, 0.0, 0.0);
    w.balls_mut().vel_mut()[ib] = vec3(-10.0, 0.0, 0.0);
    let dt = 40.34e-6 / 2000.0;
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    let hit = impact(&mut w, ia, 20000, dt, |w| {
        2.0 * r - (w.balls().pos[ib] - w.balls().pos[ia]).norm()
    });
    let (fmax, dmax, tc) = (hit.fmax, hit.dmax, hit.tc);
    println!("Fmax {fmax} dmax {dmax} tc {tc} v {:?}", w.balls().vel[ia]);
    assert!((fmax / 10.697e3 - 1.0).abs() < 0.005, "Fmax {fmax}");
    assert!((dmax / 274.11e-6 - 1.0).abs() < 0.005, "dmax {dmax}");
    assert!((tc / 40.34e-6 - 1.0).abs() < 0.005, "tc {tc}");
    assert!(
        (w.balls().vel[ia].x + 10.0).abs() < 0.01,
        "rebound {:?}",
        w.balls().vel[ia]
    );
}

/// Test 2: Al alloy sphere, normal impact on a rigid plane (Hertz, E* = E/(1−ν²), R* = R).
#[test]
fn test2_al_sphere_on_rigid_plane() {
    let (r, rho, v0) = (0.10, 2699.0, 0.2);
    let mut w = World::new();
    w.set_contact_model(LawKind::Hertz, elastic(7.0e10, 0.30, 0.0), None)
        .unwrap();
    rigid_floor(&mut w);
    let a = w.add_ball(vec3(0.0, 0.0, r + 1e-7), r, rho, 0).unwrap();
    let i = w.balls().index(a).unwrap();
    w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, -v0);
    let dt = 731.7e-6 / 4000.0;
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    let hit = impact(&mut w, i, 6000, dt, |w| r - w.balls().pos[i].z);
    let (fmax, dmax, tc) = (hit.fmax, hit.dmax, hit.tc);
    let e = w.balls().vel[i].z / v0;
    println!("test2: Fmax {fmax:.6e} dmax {dmax:.6e} tc {tc:.6e} e {e}");
    assert!((fmax / 11.370e3 - 1.0).abs() < 0.005, "Fmax {fmax}");
    assert!((dmax / 49.72e-6 - 1.0).abs() < 0.005, "dmax {dmax}");
    assert!((tc / 731.7e-6 - 1.0).abs() < 0.005, "tc {tc}");
    assert!((e - 1.0).abs() < 0.005, "rebound {e}");
}

/// Normal restitution of one impact under the linear law with a dashpot giving `e`.
fn linear_restitution(e: f64, against_wall: bool) -> f64 {
    let beta = contact::damping_ratio_for_restitution(LawKind::Linear, e).unwrap();
    let mat = Material {
        kn: 1e6,
        ks: 1e6,
        friction: 0.0,
        damp_normal: beta,
        ..Material::default()
    };
    let (r, rho, v0) = (0.01, 2650.0, 1.0);
    let mut w = World::new();
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let m_eff = if against_wall { m } else { 0.5 * m };
    let period = std::f64::consts::PI * (m_eff / 1e6).sqrt();
    w.set_timestep(Timestep::Fixed(period / 2000.0)).unwrap();
    let rel = if against_wall {
        rigid_floor(&mut w);
        let a = w.add_ball(vec3(0.0, 0.0, r + 1e-6), r, rho, 0).unwrap();
        let i = w.balls().index(a).unwrap();
        w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, -v0);
        w.cycle(6000, |_| false).unwrap();
        w.balls().vel[i].z
    } else {
        let a = w.add_ball(vec3(0.0, 0.0, -r - 1e-6), r, rho, 0).unwrap();
        let b = w.add_ball(vec3(0.0, 0.0, r + 1e-6), r, rho, 0).unwrap();
        let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
        w.balls_mut().vel_mut()[ia] = vec3(0.0, 0.0, 0.5 * v0);
        w.balls_mut().vel_mut()[ib] = vec3(0.0, 0.0, -0.5 * v0);
        w.cycle(6000, |_| false).unwrap();
        w.balls().vel[ib].z - w.balls().vel[ia].z
    };
    assert_eq!(w.stats().contacts, 0, "still in contact");
    rel / v0
}

/// Test 3: a normal dashpot reproduces the requested restitution (ball–ball and ball–wall).
#[test]
fn test3_restitution_linear_dashpot() {
    for e in [0.2, 0.5, 0.8] {
        for wall in [false, true] {
            let got = linear_restitution(e, wall);
            println!("test3: e {e} wall {wall}: measured {got:.5}");
            assert!((got - e).abs() < 0.01, "e {e} wall {wall}: measured {got}");
        }
    }
}

/// Test 4: oblique impact of an alumina sphere on a rigid plane, gross sliding (Hertz–Mindlin).
#[test]
fn test4_oblique_impact_gross_sliding() {
    let (r, rho, speed, mu) = (2.5e-3, 4000.0, 3.9, 0.092);
    let beta = contact::damping_ratio_for_restitution(LawKind::Hertz, 0.98).unwrap();
    for theta_deg in [45.0f64, 60.0, 80.0] {
        let theta = theta_deg.to_radians();
        let mut w = World::new();
        let mat = Material {
            damp_normal: beta,
            ..elastic(3.8e11, 0.23, mu)
        };
        w.set_contact_model(LawKind::Hertz, mat, None).unwrap();
        rigid_floor(&mut w);
        let a = w.add_ball(vec3(0.0, 0.0, r + 1e-9), r, rho, 0).unwrap();
        let i = w.balls().index(a).unwrap();
        let (vt, vn) = (speed * theta.sin(), speed * theta.cos());
        w.balls_mut().vel_mut()[i] = vec3(vt, 0.0, -vn);
        // Contact lasts about 2.87 (m²/(R E*² v_n))^(1/5): resolve it with ~4000 steps.
        let m = w.balls().mass[i];
        let e_star = 3.8e11 / (1.0 - 0.23 * 0.23);
        let tc = 2.87 * (m * m / (r * e_star * e_star * vn)).powf(0.2);
        w.set_timestep(Timestep::Fixed(tc / 4000.0)).unwrap();
        let mut touched = false;
        for _ in 0..40000 {
            w.step().unwrap();
            touched |= w.stats().contacts > 0;
            if touched && w.stats().contacts == 0 {
                break;
            }
        }
        assert!(touched && w.stats().contacts == 0);
        let v = w.balls().vel[i];
        let en = v.z / vn;
        let et = v.x / vt;
        let spin = w.balls().spin[i];
        let et_theory = 1.0 - mu * (1.0 + en) / theta.tan();
        let spin_theory = 2.5 * mu * (1.0 + en) * vn / r;
        println!(
            "test4: {theta_deg} deg: e_n {en:.5} e_t {et:.5} (theory {et_theory:.5}) spin {:.4} (theory {spin_theory:.4})",
            spin.y
        );
        assert!((en - 0.98).abs() < 0.005, "{theta_deg}: e_n {en}");
        assert!(
            (et - et_theory).abs() < 0.005,
            "{theta_deg}: e_t {et} vs {et_theory}"
        );
        // Friction on the underside of a ball moving +x spins it about +y.
        assert!(
            (spin.y / spin_theory - 1.0).abs() < 0.01,
            "{theta_deg}: spin {spin:?} vs {spin_theory}"
        );
        assert!(spin.x.abs() < 1e-9 * spin_theory && spin.z.abs() < 1e-9 * spin_theory);
    }
}

/// Test 7: two identical spheres head-on, spinning so the surfaces at the contact point move
/// together: no tangential force, so no tangential velocity and no change of spin.
#[test]
fn test7_head_on_with_matched_spins() {
    let r = 0.010;
    let mut w = World::new();
    w.set_contact_model(
        LawKind::Hertz,
        Material {
            friction: 0.35,
            ..glass()
        },
        None,
    )
    .unwrap();
    let a = w.add_ball(vec3(-r - 1e-6, 0.0, 0.0), r, 2800.0, 0).unwrap();
    let b = w.add_ball(vec3(r + 1e-6, 0.0, 0.0), r, 2800.0, 0).unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    let (v0, omega) = (0.2, 10.0);
    w.balls_mut().vel_mut()[ia] = vec3(v0, 0.0, 0.0);
    w.balls_mut().vel_mut()[ib] = vec3(-v0, 0.0, 0.0);
    // a's point facing b moves at ω_a × (R x̂); b's facing point at ω_b × (−R x̂): equal when
    // ω_b = −ω_a.
    w.balls_mut().spin_mut()[ia] = vec3(0.0, 0.0, omega);
    w.balls_mut().spin_mut()[ib] = vec3(0.0, 0.0, -omega);
    w.set_timestep(Timestep::Fixed(1e-7)).unwrap();
    let mut touched = false;
    for _ in 0..20000 {
        w.step().unwrap();
        touched |= w.stats().contacts > 0;
        for (i, s) in [(ia, omega), (ib, -omega)] {
            let v = w.balls().vel[i];
            assert!(
                v.y.abs() <= 1e-9 * v0 && v.z.abs() <= 1e-9 * v0,
                "tangential velocity {v:?}"
            );
            let spin = w.balls().spin[i];
            assert!(
                (spin - vec3(0.0, 0.0, s)).norm() <= 1e-9 * omega,
                "spin {spin:?}"
            );
        }
    }
    assert!(
        touched && w.stats().contacts == 0,
        "the impact must happen and end"
    );
    assert!(
        (w.balls().vel[ia].x + v0).abs() < 1e-3 * v0,
        "rebound {:?}",
        w.balls().vel[ia]
    );
}

/// The cube root of the Hertz–Mindlin tangential stiffness is within one ulp of the platform's
/// (both are within an ulp of the exact root) over the law's range [0, 1] and the whole range
/// of doubles, and exact for zeros, infinities, NaN and signs.
#[test]
fn hertz_cube_root_within_one_ulp() {
    use ballast::core::math::cbrt;
    let ulps = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
    let mut rng = rng::Rng::new(7);
    let mut worst = 0;
    for k in 0..200_000 {
        let x = if k % 2 == 0 {
            rng.range(0.0, 1.0)
        } else {
            10f64.powf(rng.range(-307.0, 307.0)) * if k % 4 == 1 { -1.0 } else { 1.0 }
        };
        worst = worst.max(ulps(cbrt(x), x.cbrt()));
    }
    assert!(worst <= 1, "{worst} ulps from f64::cbrt");
    for x in [1e-310, 5e-324, -2.5e-320, 8.0, -27.0, 1.0, 0.125] {
        assert!(ulps(cbrt(x), x.cbrt()) <= 1, "cbrt({x:e})");
    }
    assert_eq!(cbrt(0.0).to_bits(), 0.0f64.to_bits());
    assert_eq!(cbrt(-0.0).to_bits(), (-0.0f64).to_bits());
    assert_eq!(cbrt(f64::INFINITY), f64::INFINITY);
    assert_eq!(cbrt(f64::NEG_INFINITY), f64::NEG_INFINITY);
    assert!(cbrt(f64::NAN).is_nan());
}
