//! Single-ball dynamics against closed forms: incline (rolling / sliding), local damping,
//! free fall (leapfrog exact), energy of an undamped bouncing ball.
use ballast::core::balls::fix;
use ballast::core::*;

const G: f64 = 9.81;

/// Least-squares fit s(t) = c0 + c1 t + c2 t²; returns the acceleration 2 c2.
fn fit_acceleration(t: &[f64], s: &[f64]) -> f64 {
    let n = t.len() as f64;
    let t0 = t.iter().sum::<f64>() / n;
    // Centre t for conditioning; solve the 3×3 normal equations.
    let mut m = [[0.0f64; 4]; 3];
    for (&ti, &si) in t.iter().zip(s) {
        let x = ti - t0;
        let basis = [1.0, x, x * x];
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += basis[r] * basis[c];
            }
            m[r][3] += basis[r] * si;
        }
    }
    for col in 0..3 {
        let piv = (col..3)
            .max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))
            .unwrap();
        m.swap(col, piv);
        for r in 0..3 {
            if r != col {
                let f = m[r][col] / m[col][col];
                let pivot_row = m[col];
                for (x, p) in m[r].iter_mut().zip(pivot_row) {
                    *x -= f * p;
                }
            }
        }
    }
    2.0 * m[2][3] / m[2][2]
}

/// A sphere on a rigid plane tilted by `theta_deg` (normal (sin θ, 0, cos θ)), gravity −z,
/// linear law with friction `mu`: settle it on the plane under the normal component of gravity,
/// then release it under full gravity and fit its acceleration down the slope.
fn incline_acceleration(theta_deg: f64, mu: f64) -> (f64, f64) {
    let th = theta_deg.to_radians();
    let n = vec3(th.sin(), 0.0, th.cos());
    let down = vec3(th.cos(), 0.0, -th.sin());
    let (r, rho, kn) = (0.01, 2650.0, 1e5);
    let mut w = World::new();
    let mat = Material {
        kn,
        ks: kn,
        friction: mu,
        damp_normal: 0.5,
        damp_shear: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.add_wall(Wall::new("slope", WallShape::Plane, vec3(0.0, 0.0, 0.0), n))
        .unwrap();
    let id = w.add_ball(n * r, r, rho, 0).unwrap();
    let i = w.balls().index(id).unwrap();
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    // Settle: gravity along −n only, until the ball rests on the plane.
    w.set_gravity(n * (-G * th.cos())).unwrap();
    w.cycle(5000, |_| false).unwrap();
    let overlap = r - (w.balls().pos[i] - w.walls()[0].point).dot(&n);
    let m = w.balls().mass[i];
    assert!(
        (overlap / (m * G * th.cos() / kn) - 1.0).abs() < 1e-6,
        "settled overlap {overlap}"
    );
    assert!(
        w.balls().vel[i].norm() < 1e-9,
        "not at rest: {:?}",
        w.balls().vel[i]
    );
    // Release under full gravity; skip the transient of the tangential spring, then measure.
    w.set_gravity(vec3(0.0, 0.0, -G)).unwrap();
    w.cycle(2000, |_| false).unwrap();
    let (mut ts, mut ss) = (Vec::new(), Vec::new());
    for _ in 0..30000 {
        w.step().unwrap();
        ts.push(w.time());
        ss.push(w.balls().pos[i].dot(&down));
    }
    assert_eq!(w.stats().contacts, 1, "the ball left the slope");
    let a = fit_acceleration(&ts, &ss);
    // Slip velocity at the contact point (relative to the wall), at the end.
    let slip = (w.balls().vel[i] - w.balls().spin[i].cross(&n) * r).dot(&down);
    (a, slip)
}

#[test]
fn incline_rolls_with_high_friction() {
    let (a, slip) = incline_acceleration(30.0, 0.3);
    let theory = 5.0 / 7.0 * G * 0.5;
    println!("incline mu 0.3: a {a:.5} (theory {theory:.5}), slip {slip:.3e}");
    assert!((theory - 3.5036).abs() < 1e-4);
    assert!((a / theory - 1.0).abs() < 0.005, "a {a} vs {theory}");
    assert!(slip.abs() < 1e-3, "rolling ball slips at {slip}");
}

#[test]
fn incline_slides_with_low_friction() {
    let (a, slip) = incline_acceleration(30.0, 0.1);
    let th = 30f64.to_radians();
    let theory = G * (th.sin() - 0.1 * th.cos());
    println!("incline mu 0.1: a {a:.5} (theory {theory:.5}), slip {slip:.3e}");
    assert!((theory - 4.0554).abs() < 1e-4);
    assert!((a / theory - 1.0).abs() < 0.005, "a {a} vs {theory}");
    assert!(slip > 0.1, "sliding ball does not slip: {slip}");
}

/// Local damping α on an elastic linear impact: stiffness k(1+α) in loading, k(1−α) in
/// unloading, so e = √((1−α)/(1+α)).
#[test]
fn local_damping_restitution() {
    for alpha in [0.3f64, 0.7] {
        let (r, rho, v0) = (0.01, 2650.0, 0.5);
        let mut w = World::new();
        let mat = Material {
            kn: 1e6,
            ks: 1e6,
            friction: 0.0,
            ..Material::default()
        };
        w.set_contact_model(LawKind::Linear, mat, None).unwrap();
        w.add_wall(Wall::new(
            "floor",
            WallShape::Plane,
            vec3(0.0, 0.0, 0.0),
            vec3(0.0, 0.0, 1.0),
        ))
        .unwrap();
        let id = w.add_ball(vec3(0.0, 0.0, r + 1e-6), r, rho, 0).unwrap();
        let i = w.balls().index(id).unwrap();
        w.set_local_damping(i, alpha).unwrap();
        w.balls_mut().vel_mut()[i] = vec3(0.0, 0.0, -v0);
        let period = std::f64::consts::PI * (w.balls().mass[i] / 1e6).sqrt();
        w.set_timestep(Timestep::Fixed(period / 2000.0)).unwrap();
        w.cycle(8000, |_| false).unwrap();
        assert_eq!(w.stats().contacts, 0);
        let e = w.balls().vel[i].z / v0;
        let theory = ((1.0 - alpha) / (1.0 + alpha)).sqrt();
        println!("local damping {alpha}: e {e:.5} (theory {theory:.5})");
        if alpha == 0.3 {
            assert!((theory - 0.7338).abs() < 1e-4);
        }
        assert!(
            (e / theory - 1.0).abs() < 0.01,
            "alpha {alpha}: e {e} vs {theory}"
        );
    }
}

/// Free fall under the leapfrog scheme (velocities at half steps): after n steps from x₀ with
/// stored velocity v₀ (= v_{−1/2}), v_n = v₀ + n g Δt and x_n = x₀ + n v₀ Δt + g Δt² n(n+1)/2,
/// exactly; the code must agree to round-off.
#[test]
fn free_fall_matches_leapfrog_closed_form() {
    let mut w = World::new();
    let g = vec3(0.3, -1.2, -9.81);
    w.set_gravity(g).unwrap();
    let x0 = vec3(0.0, 0.0, 0.0);
    let v0 = vec3(1.5, 0.25, 2.0);
    let id = w.add_ball(x0, 0.1, 2650.0, 0).unwrap();
    let i = w.balls().index(id).unwrap();
    w.balls_mut().vel_mut()[i] = v0;
    let dt = 1e-3;
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    let mut worst: f64 = 0.0;
    for n in 1..=2000u64 {
        w.step().unwrap();
        let nf = n as f64;
        let x = x0 + v0 * (nf * dt) + g * (dt * dt * nf * (nf + 1.0) / 2.0);
        let v = v0 + g * (nf * dt);
        let ex = (w.balls().pos[i] - x).norm() / (x - x0).norm();
        let ev = (w.balls().vel[i] - v).norm() / v.norm();
        worst = worst.max(ex).max(ev);
        assert!(
            ex < 1e-12 && ev < 1e-12,
            "step {n}: x {:?} vs {x:?}, v {:?} vs {v:?}",
            w.balls().pos[i],
            w.balls().vel[i]
        );
    }
    assert!((w.time() / (2000.0 * dt) - 1.0).abs() < 1e-12);
    assert_eq!(w.step_count(), 2000);
    println!("free fall: worst relative error {worst:.3e}");
}

/// An undamped ball bouncing on a linear elastic floor under gravity keeps its energy.
#[test]
fn bouncing_ball_energy_bounded() {
    let (r, rho, kn) = (0.01, 2650.0, 1e5);
    let mut w = World::new();
    let mat = Material {
        kn,
        ks: kn,
        friction: 0.0,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat.clone(), None)
        .unwrap();
    let mut floor = Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    );
    floor.material = Some(mat);
    w.add_wall(floor).unwrap();
    let g = -G;
    w.set_gravity(vec3(0.0, 0.0, g)).unwrap();
    let id = w.add_ball(vec3(0.0, 0.0, r + 0.01), r, rho, 0).unwrap();
    let i = w.balls().index(id).unwrap();
    let m = w.balls().mass[i];
    let dt = 2e-5; // ~50 steps per contact (π √(m/k) ≈ 1.05 ms)
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    // Flight energy with the synchronised velocity v_{n+1} = v_{n+1/2} + g Δt/2 (exact in flight).
    let energy = |w: &World| {
        let v = w.balls().vel[i] + vec3(0.0, 0.0, 0.5 * g * dt);
        0.5 * m * v.norm_squared() - m * g * w.balls().pos[i].z
    };
    let e0 = energy(&w);
    let (mut bounces, mut in_contact, mut worst) = (0, false, 0.0f64);
    for _ in 0..100_000 {
        w.step().unwrap();
        let touching = w.balls().pos[i].z < r;
        if in_contact && !touching {
            bounces += 1;
        }
        in_contact = touching;
        if !touching && w.stats().contacts == 0 {
            worst = worst.max((energy(&w) / e0 - 1.0).abs());
        }
    }
    println!("bouncing ball: {bounces} bounces, worst energy drift {worst:.3e}");
    assert!(bounces >= 15, "only {bounces} bounces");
    assert!(worst < 0.01, "energy drift {worst}");
}

/// Local damping acts on free components only: a fixed ball moving at a prescribed velocity
/// reports the contact force itself (k_n u_n), not a damped one, whatever its damping.
#[test]
fn fixed_ball_reports_the_undamped_contact_force() {
    let (r, kn, un) = (0.01, 1e5, 1e-4);
    let mut w = World::new();
    let mat = Material {
        kn,
        ks: kn,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_timestep(Timestep::Fixed(1e-7)).unwrap();
    let a = w.add_ball(vec3(0.0, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let b = w
        .add_ball(vec3(0.0, 0.0, 2.0 * r - un), r, 2650.0, 0)
        .unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    for i in [ia, ib] {
        w.set_fixity(i, fix::VEL | fix::SPIN);
        w.set_local_damping(i, 0.7).unwrap();
    }
    w.balls_mut().vel_mut()[ia] = vec3(0.0, 0.0, 0.01);
    w.step().unwrap();
    // The force of the step was computed at the overlap before it.
    let f = w.balls().force[ia];
    assert!(
        (f.z / (-kn * un) - 1.0).abs() < 1e-9,
        "force on the fixed ball {f:?}, expected {}",
        -kn * un
    );
    assert!(
        (w.balls().force[ib].z / (kn * un) - 1.0).abs() < 1e-9,
        "{:?}",
        w.balls().force[ib]
    );
}
