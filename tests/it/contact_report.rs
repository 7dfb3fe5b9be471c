//! Reported contact forces are the forces applied: the dashpot and its mode (full or no
//! tension) are in what `contacts()` gives, so a ball's contact forces sum to what moved it;
//! the closed forms of a linear spring-dashpot impact on a wall in both modes.

use ballast::core::contact::{restitution_linear, DashpotMode};
use ballast::core::world::Other;
use ballast::core::*;
use std::f64::consts::PI;

const KN: f64 = 1e5;
const R: f64 = 0.005;
const RHO: f64 = 2650.0;

fn material(beta: f64, mode: DashpotMode) -> Material {
    Material {
        kn: KN,
        ks: KN,
        friction: 0.5,
        damp_normal: beta,
        dashpot_mode: mode,
        ..Material::default()
    }
}

/// A ball moving at `v0` (m/s, along −z) onto a plane wall at z = 0, no gravity.
fn impact(beta: f64, mode: DashpotMode, v0: f64, dt: f64) -> World {
    let mut w = World::new();
    w.set_contact_model(LawKind::Linear, material(beta, mode), None)
        .unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    let id = w.add_ball(vec3(0.0, 0.0, R + 1e-9), R, RHO, 0).unwrap();
    let i = w.balls().index(id).unwrap();
    w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, -v0);
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    w
}

/// Σ of the reported contact forces on each ball (dense index order), N.
fn summed_contact_forces(w: &World) -> Vec<Vec3> {
    let mut sum = vec![Vec3::zeros(); w.balls().len()];
    for c in w.contacts() {
        sum[c.ball1] += c.force();
        if let Other::Ball(j) = c.other {
            sum[j] -= c.force();
        }
    }
    sum
}

/// A damped column of balls bouncing on a floor and on each other under gravity: after every
/// step each ball's reported contact forces sum to its contact force (its resultant less its
/// weight; no local damping), also in the steps where the no-tension cut holds a contact's
/// force at zero while the spring alone would still push.
#[test]
fn reported_forces_sum_to_each_balls_contact_force() {
    for threads in [1, 2] {
        let mut w = World::new();
        w.set_threads(threads).unwrap();
        w.set_contact_model(LawKind::Linear, material(0.3, DashpotMode::NoTension), None)
            .unwrap();
        w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
        w.add_wall(Wall::new(
            "floor",
            WallShape::Plane,
            vec3(0.0, 0.0, 0.0),
            vec3(0.0, 0.0, 1.0),
        ))
        .unwrap();
        for k in 0..6 {
            let x = 0.0004 * (k % 2) as f64;
            w.add_ball(
                vec3(x, 0.0001 * k as f64, R + 1e-4 + k as f64 * 2.2 * R),
                R,
                RHO,
                0,
            )
            .unwrap();
        }
        for i in 0..w.balls().len() {
            w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, -0.3 - 0.05 * i as f64);
        }
        w.set_timestep(Timestep::Fixed(5e-6)).unwrap();
        let (mut clamped, mut checked) = (0, 0);
        for step in 0..6000 {
            w.step().unwrap();
            let sums = summed_contact_forces(&w);
            let contacts = w.contacts();
            let scale = contacts
                .iter()
                .map(|c| c.force().norm())
                .fold(1e-3, f64::max);
            for (i, s) in sums.iter().enumerate() {
                let contact_force = w.balls().force[i] - w.gravity() * w.balls().mass[i];
                assert!(
                    (s - contact_force).norm() <= 1e-12 * scale,
                    "{threads} threads, step {step}, ball {i}: reported {s:?}, applied {contact_force:?}"
                );
                checked += 1;
            }
            for c in &contacts {
                assert!(
                    c.force_normal >= 0.0,
                    "step {step}: tensile {} N in no-tension mode",
                    c.force_normal
                );
                // The cut is active: the spring would push, the pass applied nothing.
                if c.force_normal == 0.0 && c.overlap > 0.0 {
                    clamped += 1;
                }
            }
            assert_eq!(
                contacts.len() as u64,
                w.stats().contacts,
                "step {step}: listed vs counted contacts"
            );
        }
        assert!(
            clamped > 0,
            "the configuration never hit the no-tension cut"
        );
        assert!(checked > 0);
    }
}

/// Full mode: the textbook linear spring-dashpot impact. With ω_n = √(k/m), the contact lasts
/// t_c = π/(ω_n√(1−β²)) and the restitution is e = exp(−βπ/√(1−β²)); near the end the
/// reported force is tensile (the dashpot pulls).
#[test]
fn full_mode_impact_matches_closed_form() {
    let beta: f64 = 0.3;
    let m = RHO * 4.0 / 3.0 * PI * R.powi(3);
    let omega = (KN / m).sqrt();
    let t_c = PI / (omega * (1.0 - beta * beta).sqrt());
    let e = (-beta * PI / (1.0 - beta * beta).sqrt()).exp();
    let dt = t_c / 4000.0;
    let v0 = 0.5;
    let mut w = impact(beta, DashpotMode::Full, v0, dt);
    let (mut steps_in_contact, mut min_fn) = (0u64, f64::INFINITY);
    for _ in 0..20000 {
        w.step().unwrap();
        let c = w.contacts();
        if let Some(c) = c.first() {
            steps_in_contact += 1;
            min_fn = min_fn.min(c.force_normal);
            assert!(
                (c.force() - w.balls().force[0]).norm() <= 1e-12 * KN * R,
                "reported = applied"
            );
        } else if steps_in_contact > 0 {
            break;
        }
    }
    let duration = steps_in_contact as f64 * dt;
    let restitution = w.balls().vel[0].z / v0;
    println!("full: t_c {duration:.6e} s (closed form {t_c:.6e}), e {restitution:.6} ({e:.6}), min f_n {min_fn:.3e} N");
    assert!(
        (duration / t_c - 1.0).abs() < 1e-3,
        "contact duration {duration} s, closed form {t_c} s"
    );
    assert!(
        (restitution / e - 1.0).abs() < 2e-3,
        "restitution {restitution}, closed form {e}"
    );
    assert!(
        min_fn < -0.05 * m * v0 * omega,
        "the dashpot pulls at the end: min f_n {min_fn} N"
    );
}

/// No-tension mode: the reported force is never tensile; once the dashpot would pull, the
/// force is zero and the ball leaves at constant velocity although it still overlaps; the
/// restitution is the no-tension closed form and lies above the full mode's.
#[test]
fn no_tension_impact_leaves_without_attraction() {
    let beta: f64 = 0.3;
    let m = RHO * 4.0 / 3.0 * PI * R.powi(3);
    let omega = (KN / m).sqrt();
    let dt = PI / omega / 4000.0;
    let v0 = 0.5;
    let mut w = impact(beta, DashpotMode::NoTension, v0, dt);
    let (mut steps_in_contact, mut free_steps) = (0u64, 0u64);
    let mut v_prev = w.balls().vel[0].z;
    for _ in 0..20000 {
        w.step().unwrap();
        let v = w.balls().vel[0].z;
        let c = w.contacts();
        if let Some(c) = c.first() {
            steps_in_contact += 1;
            assert!(
                c.force_normal >= 0.0,
                "tensile force {} N reported",
                c.force_normal
            );
            assert!(
                (c.force() - w.balls().force[0]).norm() <= 1e-12 * KN * R,
                "reported = applied"
            );
            if c.force_normal == 0.0 {
                // No force acts: the velocity did not change in this step.
                assert_eq!(v, v_prev, "a step with zero force changed the velocity");
                free_steps += 1;
            }
        } else if steps_in_contact > 0 {
            break;
        }
        v_prev = v;
    }
    let restitution = w.balls().vel[0].z / v0;
    let e_nt = restitution_linear(beta);
    let e_full = (-beta * PI / (1.0 - beta * beta).sqrt()).exp();
    println!("no-tension: e {restitution:.6} (closed form {e_nt:.6}; full {e_full:.6}), {free_steps} force-free steps in contact");
    assert!(
        free_steps > 10,
        "the ball never coasted inside the overlap ({free_steps} steps)"
    );
    assert!(
        (restitution / e_nt - 1.0).abs() < 2e-3,
        "restitution {restitution}, closed form {e_nt}"
    );
    assert!(restitution > e_full);
}

/// `restitution` on `contact model` in full mode sets β from e = exp(−βπ/√(1−β²)).
#[test]
fn restitution_keyword_follows_the_dashpot_mode() {
    use ballast::core::contact::{damping_ratio_for_restitution_in, restitution_hertz_in};
    let b = damping_ratio_for_restitution_in(LawKind::Linear, DashpotMode::Full, 0.5).unwrap();
    let e = (-b * PI / (1.0 - b * b).sqrt()).exp();
    assert!((e - 0.5).abs() < 1e-12, "β {b} gives e {e}");
    let nt =
        damping_ratio_for_restitution_in(LawKind::Linear, DashpotMode::NoTension, 0.5).unwrap();
    assert!((restitution_linear(nt) - 0.5).abs() < 1e-9);
    assert!(
        nt > b,
        "cutting the pull keeps energy: the same e needs more damping"
    );
    let bh = damping_ratio_for_restitution_in(LawKind::Hertz, DashpotMode::Full, 0.7).unwrap();
    assert!((restitution_hertz_in(bh, true) - 0.7).abs() < 1e-9);
}

/// `contact model ... dashpot-mode` sets the mode (no-tension when left out), and a full-mode
/// `restitution` gives the β of the closed form; a bad word is refused with its position.
#[test]
fn dashpot_mode_keyword() {
    use ballast::script::{Session, SessionOptions};
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands("t.dem", "contact model linear kn 1e5 damp-normal 0.3")
        .unwrap();
    assert_eq!(
        s.model().world.materials()[0].dashpot_mode,
        DashpotMode::NoTension
    );
    s.run_commands(
        "t.dem",
        "contact model linear kn 1e5 restitution 0.5 dashpot-mode full",
    )
    .unwrap();
    let m = s.model().world.materials()[0].clone();
    assert_eq!(m.dashpot_mode, DashpotMode::Full);
    let e = (-m.damp_normal * PI / (1.0 - m.damp_normal * m.damp_normal).sqrt()).exp();
    assert!((e - 0.5).abs() < 1e-12, "β {} gives e {e}", m.damp_normal);
    let err = s
        .run_commands("t.dem", "contact model linear kn 1e5 dashpot-mode half")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("t.dem:1:") && err.contains("full") && err.contains("no-tension"),
        "{err}"
    );
    assert_eq!(
        s.model().world.materials()[0].dashpot_mode,
        DashpotMode::Full,
        "the failed command changed nothing"
    );
}
