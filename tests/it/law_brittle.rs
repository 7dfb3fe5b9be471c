//! The brittle (cohesive) law (Oñate & Rojek 2004): a bonded block in uniaxial tension fails
//! at the strength of the bonds across a section, and broken contacts never re-bond.
use ballast::core::balls::fix;
use ballast::core::*;

const R: f64 = 1e-3;
const KN: f64 = 1e6;
const T: f64 = 5.0;

/// A simple-cubic block nx × ny × nz of touching balls; returns (world, bottom ids, top ids).
fn block(nx: usize, ny: usize, nz: usize) -> (World, Vec<usize>, Vec<usize>) {
    let mut w = World::new();
    let mut bottom = Vec::new();
    let mut top = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = vec3(i as f64, j as f64, k as f64) * (2.0 * R);
                let id = w.add_ball(p, R, 2650.0, 0).unwrap();
                let ix = w.balls().index(id).unwrap();
                w.set_local_damping(ix, 0.7).unwrap();
                if k == 0 {
                    bottom.push(ix);
                }
                if k == nz - 1 {
                    top.push(ix);
                }
            }
        }
    }
    let mat = Material {
        kn: KN,
        ks: KN,
        friction: 0.5,
        tension: T,
        cohesion: 0.0,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Brittle, mat, None).unwrap();
    w.set_timestep(Timestep::Fixed(5e-7)).unwrap();
    for &i in bottom.iter().chain(&top) {
        w.set_fixity(i, fix::VEL | fix::SPIN);
        // Local damping would scale the force reported on the moving grips by 1 + alpha.
        w.set_local_damping(i, 0.0).unwrap();
    }
    (w, bottom, top)
}

fn top_force(w: &World, top: &[usize]) -> f64 {
    // Force of the block on the top layer, +z pulling it back down: tension positive.
    -top.iter().map(|&i| w.balls().force[i].z).sum::<f64>()
}

#[test]
fn block_fails_at_bond_strength_and_never_rebonds() {
    let (nx, ny, nz) = (3, 3, 6);
    let (mut w, _bottom, top) = block(nx, ny, nz);
    let bonds_made = w.bonds().intact_count();
    // Every touching neighbour pair of the lattice is bonded.
    let expected = (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1);
    assert_eq!(bonds_made, expected);
    let v = 2e-3; // k_n v dt = 1e-3 N per step, 0.02 % of T
    for &i in &top {
        w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, v);
    }
    let mut peak: f64 = 0.0;
    let mut after_break = 0;
    for steps in 0.. {
        w.step().unwrap();
        peak = peak.max(top_force(&w, &top));
        if !w.bonds().events.is_empty() {
            after_break += 1;
            if after_break > 5000 {
                break;
            }
        }
        assert!(steps < 200_000, "no failure");
    }
    let strength = (nx * ny) as f64 * T;
    println!(
        "peak {peak:.5} N, section strength {strength} N, {} bonds broken",
        w.bonds().events.len()
    );
    assert!(
        (peak / strength - 1.0).abs() < 0.03,
        "peak {peak} vs {strength}"
    );
    assert!(w
        .bonds()
        .events
        .iter()
        .all(|e| e.mode == bond::BreakMode::Tension));
    let intact_after = w.bonds().intact_count();
    assert!(intact_after < bonds_made);
    let broken_pairs: Vec<(u32, u32)> = w
        .bonds()
        .events
        .iter()
        .map(|e| (e.ball1, e.ball2))
        .collect();
    // Push the pieces back together (compression across the broken section), then pull again.
    for &i in &top {
        w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, -v);
    }
    let mut compressed = false;
    for _ in 0..60_000 {
        w.step().unwrap();
        if top_force(&w, &top) < -1.0 {
            compressed = true;
            break;
        }
    }
    assert!(compressed, "the broken section did not close");
    assert_eq!(
        w.bonds().intact_count(),
        intact_after,
        "no new bonds on re-contact"
    );
    for (a, b) in &broken_pairs {
        let (ia, ib) = (w.balls().index(*a).unwrap(), w.balls().index(*b).unwrap());
        assert!(
            w.bonds().intact_bond(ia, ib).is_none(),
            "pair {a}-{b} re-bonded"
        );
    }
    for &i in &top {
        w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, v);
    }
    let mut peak2: f64 = 0.0;
    for _ in 0..20_000 {
        w.step().unwrap();
        peak2 = peak2.max(top_force(&w, &top));
    }
    println!("second pull: peak tension {peak2:.3e} N");
    assert!(
        peak2 < 0.01 * strength,
        "tension carried across a broken section: {peak2}"
    );
}

#[test]
fn cohesion_breaks_in_shear_when_given() {
    let mut w = World::new();
    let a = w.add_ball(vec3(0.0, 0.0, 0.0), R, 2650.0, 0).unwrap();
    let b = w.add_ball(vec3(2.0 * R, 0.0, 0.0), R, 2650.0, 0).unwrap();
    let c = 2.0;
    let mat = Material {
        kn: KN,
        ks: KN,
        friction: 0.5,
        tension: T,
        cohesion: c,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Brittle, mat, None).unwrap();
    assert_eq!(w.bonds().intact_count(), 1);
    let dt = 1e-6;
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    w.set_fixity(ia, fix::VEL | fix::SPIN);
    w.set_fixity(ib, fix::VEL | fix::SPIN);
    w.balls_mut().vel_mut()[ib] = vec3(0.0, 1e-3, 0.0);
    let mut peak: f64 = 0.0;
    for _ in 0..4000 {
        w.step().unwrap();
        peak = peak.max(w.balls().force[ia].y.abs());
    }
    println!("shear peak {peak:.5} N (cohesion {c} N)");
    assert_eq!(w.bonds().events.len(), 1);
    assert_eq!(w.bonds().events[0].mode, bond::BreakMode::Shear);
    assert!((peak / c - 1.0).abs() < 0.01);
    // Broken, no normal force: Hooke–Coulomb carries nothing in shear.
    assert!(w.balls().force[ia].norm() < 1e-3 * c);
}
