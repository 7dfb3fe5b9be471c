//! PFC parallel bonds: a bonded cantilever of balls deflects as Euler–Bernoulli predicts for
//! its bond stiffnesses; a bond breaks in tension at σ_c from beam theory; bonded models are
//! bit-identical for any thread count.
use ballast::core::balls::fix;
use ballast::core::bond::{parallel_section, BondKind, BondParams, BondTarget, BreakMode};
use ballast::core::*;

const R: f64 = 1e-3;

/// A row of n+1 balls along x, surfaces `gap` apart, parallel-bonded (no contact: the base
/// law never touches), ball 0 clamped.
fn beam(n: usize, kn: f64, ks: f64, strength: f64) -> World {
    let mut w = World::new();
    let gap = 1e-4 * R;
    for k in 0..=n {
        let id = w
            .add_ball(vec3(k as f64 * (2.0 * R + gap), 0.0, 0.0), R, 2650.0, 0)
            .unwrap();
        let i = w.balls().index(id).unwrap();
        w.set_local_damping(i, 0.7).unwrap();
    }
    w.set_fixity(0, fix::VEL | fix::SPIN);
    let mat = Material {
        kn: 1e5,
        ks: 1e5,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let made = w
        .install_bonds(
            BondParams::parallel(kn, ks, strength, strength, 1.0),
            &BondTarget {
                group: None,
                gap: 2.0 * gap,
            },
        )
        .unwrap();
    assert_eq!(made, n);
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w
}

#[test]
fn cantilever_deflects_as_euler_bernoulli() {
    let n = 10;
    let (kn, ks) = (1e13, 1e13);
    let mut w = beam(n, kn, ks, 1e12);
    let p = 0.01;
    w.balls_mut().set_applied(n, vec3(0.0, 0.0, -p));
    let mut last = 0.0;
    for round in 0..40 {
        w.cycle(5000, |_| false).unwrap();
        let d = -w.balls().pos[n].z;
        if round > 4 && (d - last).abs() < 1e-6 * d {
            break;
        }
        last = d;
    }
    let delta = -w.balls().pos[n].z;
    let s = w.balls().pos[1].x - w.balls().pos[0].x;
    let (_, _, inertia, _) = parallel_section(1.0, R, R);
    // EI = k̄_n I s (a rotational spring k̄_n I per bond, s apart); L = n s.
    let ei = kn * inertia * s;
    let l = n as f64 * s;
    let eb = p * l * l * l / (3.0 * ei);
    println!(
        "tip deflection {delta:.6e} m, Euler-Bernoulli {eb:.6e} m, ratio {:.5}",
        delta / eb
    );
    assert!((delta / eb - 1.0).abs() < 0.05);
    assert!(w.bonds().events.is_empty());
    // Equilibrium: the beam pulls the clamped ball down with the load P and twists it with
    // the moment P L (the clamp's reaction is the opposite).
    let (f0, t0) = (w.balls().force[0], w.balls().torque[0]);
    println!(
        "clamp force {:?}, moment {:?} (P L = {:.4e})",
        f0,
        t0,
        p * l
    );
    assert!((-f0.z / p - 1.0).abs() < 1e-3);
    assert!((t0.y.abs() / (p * l) - 1.0).abs() < 1e-2);
}

#[test]
fn breaks_in_tension_at_the_tensile_strength() {
    let sigma_c = 2e6;
    let mut w = beam(1, 1e13, 1e13, sigma_c);
    w.set_timestep(Timestep::Fixed(1e-7)).unwrap();
    w.set_fixity(1, fix::VEL | fix::SPIN);
    let (_, area, _, _) = parallel_section(1.0, R, R);
    // k̄_n A v dt = 3.1e-3 N per step against a strength σ_c A = 6.3 N.
    w.balls_mut().vel_mut()[1] = vec3(1e-2, 0.0, 0.0);
    let mut peak: f64 = 0.0;
    for _ in 0..4000 {
        w.step().unwrap();
        peak = peak.max(w.balls().force[0].x);
    }
    println!(
        "peak tension {peak:.5} N, sigma_c A = {:.5} N",
        sigma_c * area
    );
    assert!((peak / (sigma_c * area) - 1.0).abs() < 0.01);
    assert_eq!(w.bonds().events.len(), 1);
    assert_eq!(
        (w.bonds().events[0].kind, w.bonds().events[0].mode),
        (BondKind::Parallel, BreakMode::Tension)
    );
}

#[test]
fn bending_moment_breaks_at_beam_theory_stress() {
    // Tip load on a 1-bond beam held still: σ = M R̄ / I at the clamp bond.
    let sigma_c = 5e6;
    let mut w = beam(1, 1e13, 1e13, sigma_c);
    let (r, _, inertia, _) = parallel_section(1.0, R, R);
    // Load grows slowly: M = P (s/2) at the bond; break when P (s/2) R̄ / I ≈ σ_c (plus the
    // small shear stress P / A counted in τ, not σ).
    let s = w.balls().pos[1].x - w.balls().pos[0].x;
    let p_break = sigma_c * inertia / (r * 0.5 * s);
    let steps = 200_000;
    let mut p_at_break = None;
    for k in 0..steps {
        let p = p_break * 1.5 * k as f64 / steps as f64;
        w.balls_mut().set_applied(1, vec3(0.0, 0.0, -p));
        w.step().unwrap();
        if !w.bonds().events.is_empty() {
            p_at_break = Some(p);
            break;
        }
    }
    let p = p_at_break.expect("the bond broke");
    println!("broke at P = {p:.5} N, beam theory {p_break:.5} N");
    assert_eq!(w.bonds().events[0].mode, BreakMode::Tension);
    assert!((p / p_break - 1.0).abs() < 0.05);
}

/// A parallel-bonded block of > 1 chunk (balls touching, so the bonds start unloaded),
/// shaken hard enough to break some bonds: identical for 1 and 3 threads.
fn shaken_block(threads: usize) -> World {
    let mut w = World::new();
    w.set_threads(threads).unwrap();
    let n = 11;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let id = w
                    .add_ball(vec3(i as f64, j as f64, k as f64) * (2.0 * R), R, 2650.0, 0)
                    .unwrap();
                let b = w.balls().index(id).unwrap();
                w.balls_mut().vel_mut()[b] = vec3(rnd(), rnd(), rnd()) * 0.09;
                w.balls_mut().spin_mut()[b] = vec3(rnd(), rnd(), rnd()) * 20.0;
            }
        }
    }
    assert!(w.balls().len() > 2 * detect::chunk_len(w.balls().len()));
    let mat = Material {
        kn: 1e5,
        ks: 5e4,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.install_bonds(
        BondParams::parallel(1e11, 5e10, 3e4, 3e4, 0.8),
        &BondTarget::default(),
    )
    .unwrap();
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(300, |_| false).unwrap();
    w
}

#[test]
fn bonded_model_is_deterministic_across_threads() {
    let a = shaken_block(1);
    let b = shaken_block(3);
    println!(
        "bonds {} intact, {} broken",
        a.bonds().intact_count(),
        a.bonds().events.len()
    );
    // About a quarter of the bonds break (811 of 3630): both paths are exercised.
    assert!(
        a.bonds().events.len() > 100,
        "many bonds should break in this test"
    );
    assert!(a.bonds().intact_count() > 100, "many bonds should hold");
    assert_eq!(a.balls().pos, b.balls().pos);
    assert_eq!(a.balls().vel, b.balls().vel);
    assert_eq!(a.balls().spin, b.balls().spin);
    assert_eq!(a.bonds().list, b.bonds().list);
    assert_eq!(a.bonds().events, b.bonds().events);
}
