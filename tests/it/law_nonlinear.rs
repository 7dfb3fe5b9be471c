//! The Fuente–Felippa nonlinear elastic gap law (docs/physics.md §3.5): f = p0/2 at d = d0, p0 at
//! contact, zero beyond d_T; pairs are found across gaps wider than the Verlet skin; the
//! tangential force is linear with the Coulomb limit.
use ballast::core::balls::fix;
use ballast::core::contact::{ContactLaw, Nonlinear, PairParams};
use ballast::core::*;

const P0: f64 = 2.0;
const D0: f64 = 1e-4;

fn material(d_t: f64) -> Material {
    Material {
        p0: P0,
        d0: D0,
        d_t,
        ks: 1e5,
        friction: 0.4,
        ..Material::default()
    }
}

#[test]
fn kernel_values() {
    let p = PairParams::mix(&material(1e-3), None);
    let f = |d: f64| Nonlinear::normal(&p, -d, 1e-3).0;
    assert_eq!(f(0.0), P0, "p0 at contact");
    assert!(
        (f(D0) / (P0 / 2.0) - 1.0).abs() < 1e-12,
        "p0/2 at d0: {}",
        f(D0)
    );
    assert_eq!(f(-1e-5), P0, "p0 when overlapping");
    assert_eq!(f(1.01e-3), 0.0, "zero beyond d_T");
    let x: f64 = 3.0;
    assert!((f(3.0 * D0) - P0 / (1.0 + x * x)).abs() < 1e-15);
    // The stiffness used for the timestep bounds the curve's slope.
    let k = Nonlinear::max_stiffness(&p);
    let mut slope_max: f64 = 0.0;
    for i in 1..10000 {
        let d = i as f64 * 1e-7;
        slope_max = slope_max.max((f(d) - f(d + 1e-9)) / 1e-9);
    }
    assert!(
        slope_max <= k * (1.0 + 1e-4) && slope_max > 0.999 * k,
        "{slope_max} vs {k}"
    );
}

/// Two balls of radius r held with their surfaces `gap` apart: the normal force of one pass.
fn pair_force(gap: f64, d_t: f64) -> (f64, u64) {
    let r = 1e-3;
    let mut w = World::new();
    w.set_contact_model(LawKind::Nonlinear, material(d_t), None)
        .unwrap();
    w.set_timestep(Timestep::Fixed(1e-7)).unwrap();
    let a = w.add_ball(vec3(0.0, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let b = w
        .add_ball(vec3(2.0 * r + gap, 0.0, 0.0), r, 2650.0, 0)
        .unwrap();
    for id in [a, b] {
        let i = w.balls().index(id).unwrap();
        w.set_fixity(i, fix::VEL | fix::SPIN);
    }
    w.step().unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    // Equal and opposite, repulsive.
    assert_eq!(w.balls().force[ia], -w.balls().force[ib]);
    (-w.balls().force[ia].x, w.stats().contacts)
}

#[test]
fn half_force_at_d0_and_peak_at_contact() {
    let (f_d0, n) = pair_force(D0, 1e-3);
    println!("f(d0) = {f_d0} (p0/2 = {})", P0 / 2.0);
    assert_eq!(n, 1);
    assert!((f_d0 / (P0 / 2.0) - 1.0).abs() < 1e-9, "f(d0) = {f_d0}");
    let (f0, _) = pair_force(0.0, 1e-3);
    assert!((f0 / P0 - 1.0).abs() < 1e-9, "f(0) = {f0}");
    let (f_far, n_far) = pair_force(1.2e-3, 1e-3);
    assert_eq!((f_far, n_far), (0.0, 0), "beyond d_T");
}

#[test]
fn gap_wider_than_the_skin_is_detected() {
    // Skin: 0.1 × mean diameter = 2e-4 m; the gap 1.5e-3 m is far beyond it but within d_T.
    let (f, n) = pair_force(1.5e-3, 2e-3);
    let x: f64 = 1.5e-3 / D0;
    println!("f(1.5 mm) = {f:.6e}, expected {:.6e}", P0 / (1.0 + x * x));
    assert_eq!(n, 1);
    assert!((f / (P0 / (1.0 + x * x)) - 1.0).abs() < 1e-9);
}

#[test]
fn tangential_is_linear_then_slides_at_coulomb() {
    let r = 1e-3;
    let mat = material(1e-3);
    let mut w = World::new();
    w.set_contact_model(LawKind::Nonlinear, mat.clone(), None)
        .unwrap();
    let dt = 1e-7;
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    let a = w.add_ball(vec3(0.0, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let b = w
        .add_ball(vec3(2.0 * r + D0, 0.0, 0.0), r, 2650.0, 0)
        .unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    w.set_fixity(ia, fix::VEL | fix::SPIN);
    w.set_fixity(ib, fix::VEL | fix::SPIN);
    // k_s v dt = 5e-4 N per step: the cap mu p0/2 = 0.4 N is reached after 800 steps, when b
    // has moved 4e-6 m and the gap grown by 4e-9 m (f_n lower by 4e-5, relative).
    let v = 0.05;
    w.balls_mut().vel_mut()[ib] = vec3(0.0, v, 0.0);
    let mut shear = Vec::new();
    for _ in 0..1200 {
        // The tangential part of the force on a: the normal turns as b moves (n_y ~ 1e-7
        // per step here, which matters against the 1e-3 tolerance below).
        let n = (w.balls().pos[ia] - w.balls().pos[ib]).normalize();
        w.step().unwrap();
        let f = w.balls().force[ia];
        shear.push((f - n * n.dot(&f)).y);
    }
    // Linear at first: the force on a follows b (+y), k_s v dt per step.
    let k1 = shear[9] / (10.0 * v * dt);
    assert!((k1 / mat.ks - 1.0).abs() < 1e-3, "shear stiffness {k1}");
    // Then capped at mu f_n with f_n ≈ p0/2 (the gap barely changes).
    let fmax = shear.iter().cloned().fold(0.0, f64::max);
    let limit = mat.friction * P0 / 2.0;
    println!("shear cap {fmax:.6e}, mu p0/2 = {limit:.6e}");
    assert!((fmax / limit - 1.0).abs() < 1e-3);
}
