//! Rolling resistance against closed forms (PFC's `rrlinear` verification cases are the
//! anchor), its save and restore, and its determinism.
//!
//! Notation: a sphere of mass m, radius R, inertia I = 2/5 m R² on a plane under gravity g;
//! μ_r the rolling friction, so the rolling moment is capped at M_max = μ_r R* |F_n| with R* = R
//! on a wall (the moment spring winds up in microseconds here, so a rolling sphere is at the cap).
//!
//! **Flat plane.** Rolling without slip in x (v = R ω), the friction force F at the contact and
//! the rolling moment −μ_r R m g (F_n = m g) act: m dv/dt = F, I dω/dt = −R F − μ_r R m g.
//! With dv/dt = R dω/dt: dv/dt = −μ_r g m R² / (I + m R²) = −(5/7) μ_r g, a constant
//! deceleration (independent of the stiffnesses and of the sliding friction, which only has to
//! carry |F| = (5/7) μ_r m g).
//!
//! **Incline** at angle θ (here gravity tilted by θ over a level plane). At rest, F = m g sin θ
//! and the moment needed about the centre is R F = R m g sin θ, which the cap μ_r R m g cos θ
//! can hold while tan θ ≤ μ_r. Beyond, the sphere rolls with
//! dv/dt = (5/7) g (sin θ − μ_r cos θ).
//!
//! **Ramp.** Two balls pressed together with a fixed normal force, spun against each other at a
//! constant relative rate ω_r in the contact plane (and without slip at the contact point, so
//! the shear force stays zero): the moment grows as k_r ω_r t, k_r = k_s R*² (EPSD2) or
//! 2.25 k_n μ_r² R*² (type C), until it saturates at μ_r R* F_n.

use ballast::core::balls::fix;
use ballast::core::contact::{Rolling, RollingModel};
use ballast::core::rng::Rng;
use ballast::core::world::Other;
use ballast::core::*;
use ballast::io::save::{self, SessionState};
use std::path::Path;

const R: f64 = 0.005;
const RHO: f64 = 2650.0;
const G: f64 = 9.81;
const K: f64 = 1e5;

fn material(mu_r: f64, model: RollingModel, eta_r: f64) -> Material {
    Material {
        kn: K,
        ks: K,
        friction: 0.5,
        damp_normal: 0.5,
        damp_shear: 0.5,
        rolling: Rolling {
            friction: mu_r,
            model,
            damping: eta_r,
        },
        ..Material::default()
    }
}

/// One ball resting on a level plane at z = 0 (at its static overlap), gravity `g`, moving at
/// `v0` in x while rolling without slip.
fn ball_on_plane(mat: Material, g: Vec3, v0: f64) -> (World, usize) {
    let mut w = World::new();
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(g).unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    let id = w
        .add_ball(vec3(0.0, 0.0, R + g.z * m / K), R, RHO, 0)
        .unwrap();
    let i = w.balls().index(id).unwrap();
    w.balls_mut().vel_mut()[i] = vec3(v0, 0.0, 0.0);
    w.balls_mut().spin_mut()[i] = vec3(0.0, v0 / R, 0.0);
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    (w, i)
}

fn run_for(w: &mut World, seconds: f64) {
    let n = (seconds / 1e-5).round() as usize;
    for _ in 0..n {
        w.step().unwrap();
    }
}

/// x velocity gained per second between t1 and t2 (s), from the ball's velocity.
fn acceleration(w: &mut World, i: usize, t1: f64, t2: f64) -> f64 {
    run_for(w, t1);
    let v1 = w.balls().vel[i].x;
    run_for(w, t2 - t1);
    (w.balls().vel[i].x - v1) / (t2 - t1)
}

/// A sphere rolling on a flat wall decelerates at (5/7) μ_r g, to 1 %, for both models; without
/// rolling resistance it keeps its speed.
#[test]
fn rolling_on_a_flat_wall_decelerates_at_five_sevenths_mu_r_g() {
    for (mu_r, model, eta) in [
        (0.2, RollingModel::Epsd2, 0.0),
        (0.1, RollingModel::Epsd2, 0.0),
        (0.2, RollingModel::TypeC, 0.3),
    ] {
        let (mut w, i) = ball_on_plane(material(mu_r, model, eta), vec3(0.0, 0.0, -G), 0.5);
        let a = acceleration(&mut w, i, 0.01, 0.1);
        let expect = -5.0 / 7.0 * mu_r * G;
        assert!(
            ((a - expect) / expect).abs() < 0.01,
            "mu_r {mu_r} {model:?}: a = {a:.5} m/s^2, closed form {expect:.5}"
        );
        // Still rolling without slip.
        let b = w.balls();
        assert!((b.vel[i].x - R * b.spin[i].y).abs() < 1e-3 * b.vel[i].x);
    }
    let (mut w, i) = ball_on_plane(
        material(0.0, RollingModel::Epsd2, 0.0),
        vec3(0.0, 0.0, -G),
        0.5,
    );
    let a = acceleration(&mut w, i, 0.01, 0.1);
    assert!(a.abs() < 1e-3, "no rolling resistance: a = {a}");
}

/// On an incline the sphere stays put while tan θ < μ_r and rolls beyond, at
/// (5/7) g (sin θ − μ_r cos θ) (2 %).
#[test]
fn on_an_incline_the_sphere_rolls_only_beyond_tan_theta_mu_r() {
    let mu_r = 0.2; // critical angle atan(0.2) = 11.31°
    let tilt = |deg: f64| {
        let t = deg.to_radians();
        vec3(G * t.sin(), 0.0, -G * t.cos())
    };
    for deg in [8.0, 10.0, 11.0] {
        let (mut w, i) = ball_on_plane(material(mu_r, RollingModel::Epsd2, 0.0), tilt(deg), 0.0);
        run_for(&mut w, 0.1);
        let x = w.balls().pos[i].x;
        assert!(
            x.abs() < 1e-6 && w.balls().vel[i].x.abs() < 1e-4,
            "{deg}°: moved {x:e} m, v {:e}",
            w.balls().vel[i].x
        );
    }
    for deg in [12.0, 15.0] {
        let (mut w, i) = ball_on_plane(material(mu_r, RollingModel::Epsd2, 0.0), tilt(deg), 0.0);
        let a = acceleration(&mut w, i, 0.01, 0.1);
        let t = deg.to_radians();
        let expect = 5.0 / 7.0 * G * (t.sin() - mu_r * t.cos());
        assert!(
            ((a - expect) / expect).abs() < 0.02,
            "{deg}°: a = {a:.5}, closed form {expect:.5}"
        );
    }
    // Without rolling resistance it rolls at any angle: (5/7) g sin θ.
    let (mut w, i) = ball_on_plane(material(0.0, RollingModel::Epsd2, 0.0), tilt(8.0), 0.0);
    let a = acceleration(&mut w, i, 0.01, 0.1);
    let expect = 5.0 / 7.0 * G * 8f64.to_radians().sin();
    assert!(((a - expect) / expect).abs() < 0.01, "a = {a}, {expect}");
}

/// Two fixed balls (radii R and 2R) pressed to F_n = 1 N, counter-spun so that the contact
/// point does not slip: the rolling moment winds as k_r ω_r t, then saturates at μ_r R* F_n,
/// for both models; the balls feel it as opposite torques.
#[test]
fn moment_saturates_at_mu_r_r_star_fn_under_a_ramped_rotation() {
    let (ra, rb) = (R, 2.0 * R);
    let r_star = ra * rb / (ra + rb);
    let mu_r = 0.3;
    let un = 1e-5; // F_n = K un = 1 N
    let dt = 1e-6;
    for (model, eta, kr) in [
        (RollingModel::Epsd2, 0.0, K * r_star * r_star),
        (
            RollingModel::TypeC,
            0.0,
            2.25 * K * mu_r * mu_r * r_star * r_star,
        ),
    ] {
        let mut w = World::new();
        let mat = Material {
            damp_normal: 0.0,
            damp_shear: 0.0,
            ..material(mu_r, model, eta)
        };
        w.set_contact_model(LawKind::Linear, mat, None).unwrap();
        w.set_gravity(vec3(0.0, 0.0, 0.0)).unwrap();
        let a = w.add_ball(vec3(0.0, 0.0, 0.0), ra, RHO, 0).unwrap();
        let b = w
            .add_ball(vec3(ra + rb - un, 0.0, 0.0), rb, RHO, 0)
            .unwrap();
        let (a, b) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
        // No slip at the contact: ω_a l_a = −ω_b l_b, with the lever arms l = r − un/2.
        let (la, lb) = (ra - 0.5 * un, rb - 0.5 * un);
        let wa = 2.0;
        let wb = -wa * la / lb;
        let w_rel = wa - wb;
        w.balls_mut().spin_mut()[a] = vec3(0.0, 0.0, wa);
        w.balls_mut().spin_mut()[b] = vec3(0.0, 0.0, wb);
        for i in [a, b] {
            w.set_fixity(i, fix::VEL | fix::SPIN);
        }
        w.set_timestep(Timestep::Fixed(dt)).unwrap();
        let cap = mu_r * r_star * K * un;
        let t_cap = cap / (kr * w_rel);
        let steps = (3.0 * t_cap / dt) as usize;
        let mut saturated = 0;
        for s in 1..=steps {
            w.step().unwrap();
            let c = w.contacts();
            assert_eq!(c.len(), 1);
            assert_eq!(c[0].other, Other::Ball(b));
            let m = c[0].rolling_moment;
            let wound = kr * w_rel * dt * s as f64;
            let expect = wound.min(cap);
            // The moment opposes ω_a − ω_b, which is along +z.
            assert!(
                (m.z + expect).abs() <= 1e-9 * cap && m.x == 0.0 && m.y == 0.0,
                "{model:?} step {s}: M {m:?}, expected {}",
                -expect
            );
            if wound > cap {
                saturated += 1;
                assert!(((m.norm() - cap) / cap).abs() < 1e-12);
            }
            // The moment is what turns the balls (no shear force, the normal force has no arm).
            let (ta, tb) = (w.balls().torque[a], w.balls().torque[b]);
            assert!((ta - m).norm() <= 1e-12 * cap && (tb + m).norm() <= 1e-12 * cap);
        }
        assert!(
            saturated > steps / 2,
            "{model:?}: only {saturated} saturated steps"
        );
    }
}

/// A pile of balls poured on a floor: the angle of repose grows with μ_r. The angle is read
/// from the pile's moments: a solid cone of height H and base radius B has mean height H/4 and
/// mean distance from its axis B/2, so tan α = 2 z̄ / r̄ (z̄ over the bottom layer's centres).
/// The angle must grow by more than 2° from each μ_r to the next (the tolerance: a pile of a
/// few hundred balls is a coarse cone; measured: −0.1°, 3.5° and 13.0° for μ_r 0, 0.1, 0.4,
/// without rolling resistance the spheres spread to a single layer).
#[test]
fn a_poured_pile_keeps_a_steeper_angle_as_mu_r_grows() {
    let angles: Vec<f64> = [0.0, 0.1, 0.4]
        .iter()
        .map(|&mu_r| pile_angle(mu_r))
        .collect();
    for k in 1..angles.len() {
        assert!(
            angles[k] > angles[k - 1] + 2.0,
            "angles of repose {angles:?} (degrees) for mu_r 0, 0.1, 0.4"
        );
    }
}

/// Angle of repose (degrees) of 343 balls (R = 1 cm) dropped as a column onto a floor.
fn pile_angle(mu_r: f64) -> f64 {
    let r = 0.01;
    let k = 1e4;
    let mut w = World::new();
    let mat = Material {
        kn: k,
        ks: k,
        friction: 0.5,
        damp_normal: 0.3,
        damp_shear: 0.3,
        rolling: Rolling {
            friction: mu_r,
            ..Rolling::default()
        },
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -G)).unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    let mut rng = Rng::new(7);
    let pitch = 2.05 * r;
    for iz in 0..7 {
        for iy in 0..7 {
            for ix in 0..7 {
                let p = vec3(
                    (ix as f64 - 3.0) * pitch + rng.range(-0.1, 0.1) * r,
                    (iy as f64 - 3.0) * pitch + rng.range(-0.1, 0.1) * r,
                    1.5 * r + iz as f64 * pitch,
                );
                w.add_ball(p, r * rng.range(0.95, 1.0), RHO, 0).unwrap();
            }
        }
    }
    w.set_timestep(Timestep::Fixed(1e-4)).unwrap();
    for _ in 0..12_000 {
        w.step().unwrap();
    }
    let b = w.balls();
    let n = b.len() as f64;
    let cx = b.pos.iter().map(|p| p.x).sum::<f64>() / n;
    let cy = b.pos.iter().map(|p| p.y).sum::<f64>() / n;
    let z_mean = b.pos.iter().map(|p| p.z - r).sum::<f64>() / n;
    let r_mean = b
        .pos
        .iter()
        .map(|p| ((p.x - cx).powi(2) + (p.y - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    (2.0 * z_mean / r_mean).atan().to_degrees()
}

/// A few hundred balls with rolling resistance raining into a box, over several chunks of the
/// pair lists, with a ball deleted on the way: bit-identical at 1, 2 and 4 threads.
fn rain(threads: usize, steps: usize) -> World {
    let mut w = World::new();
    w.set_threads(threads).unwrap();
    let mat = Material {
        kn: 5e3,
        ks: 2.5e3,
        friction: 0.5,
        damp_normal: 0.1,
        rolling: Rolling {
            friction: 0.3,
            model: RollingModel::TypeC,
            damping: 0.3,
        },
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -G)).unwrap();
    let side = 0.16;
    for (name, p, n) in [
        ("floor", vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
        ("x0", vec3(0.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
        ("x1", vec3(side, 0.0, 0.0), vec3(-1.0, 0.0, 0.0)),
        ("y0", vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)),
        ("y1", vec3(0.0, side, 0.0), vec3(0.0, -1.0, 0.0)),
    ] {
        w.add_wall(Wall::new(name, WallShape::Plane, p, n)).unwrap();
    }
    let mut rng = Rng::new(42);
    let pitch = side / 12.0;
    for k in 0..16 {
        for j in 0..12 {
            for i in 0..12 {
                let r = (0.004 + 0.0004 * rng.normal()).clamp(0.003, 0.005);
                let p = vec3(
                    (i as f64 + 0.5) * pitch,
                    (j as f64 + 0.5) * pitch,
                    0.006 + k as f64 * pitch * 0.9,
                );
                let id = w.add_ball(p, r, RHO, 0).unwrap();
                let b = w.balls().index(id).unwrap();
                w.balls_mut().vel_mut()[b] = vec3(
                    rng.range(-0.2, 0.2),
                    rng.range(-0.2, 0.2),
                    rng.range(-1.0, -0.3),
                );
                w.balls_mut().spin_mut()[b] =
                    vec3(rng.range(-50.0, 50.0), rng.range(-50.0, 50.0), 0.0);
            }
        }
    }
    w.set_timestep(Timestep::Fixed(2e-5)).unwrap();
    for s in 0..steps {
        if s == steps / 2 {
            w.delete_balls(&[700]);
        }
        w.step().unwrap();
    }
    w
}

/// Positions, velocities, spins, torques and every rolling moment, as bits.
fn bits(w: &World) -> Vec<u64> {
    let b = w.balls();
    let mut out = Vec::new();
    for arr in [&b.pos, &b.vel, &b.spin, &b.torque] {
        for v in arr.iter() {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    for c in w.contacts() {
        let m = c.rolling_moment;
        out.extend([m.x.to_bits(), m.y.to_bits(), m.z.to_bits()]);
    }
    out
}

#[test]
fn rolling_is_bit_identical_at_1_2_4_threads_and_survives_save_restore() {
    let steps = 1500;
    let one = rain(1, steps);
    assert!(one.balls().len() > 2 * 1024, "needs several chunks");
    let moments = one
        .contacts()
        .iter()
        .filter(|c| c.rolling_moment.norm() > 0.0)
        .count();
    assert!(
        moments > 50,
        "only {moments} contacts carry a rolling moment"
    );
    let reference = bits(&one);
    for threads in [2, 4] {
        assert!(
            bits(&rain(threads, steps)) == reference,
            "{threads} threads differ from 1"
        );
    }
    // Save, restore, step on: the same as stepping on without the round trip.
    let mut direct = one.clone();
    let bytes = save::encode(&one, &SessionState::default()).unwrap();
    let mut restored = save::decode(&bytes, Path::new("r.sav")).unwrap().world;
    assert!(bits(&restored) == reference, "restored model differs");
    for _ in 0..200 {
        direct.step().unwrap();
        restored.step().unwrap();
    }
    assert!(
        bits(&restored) == bits(&direct),
        "stepping after restore differs"
    );
}

/// A version 2 save (written before rolling resistance existed, by `tests/save_data/v2.dem`)
/// loads with no rolling resistance and zero moments, steps on, and takes rolling resistance
/// when a contact model asks for it.
#[test]
fn a_version_2_save_loads_with_zero_moments() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/save_data/v2.sav");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 2);
    let mut w = save::decode(&bytes, &path).unwrap().world;
    assert_eq!(w.balls().len(), 3);
    assert!(w
        .materials()
        .iter()
        .all(|m| m.rolling == Rolling::default()));
    let contacts = w.contacts();
    assert!(contacts.len() >= 3, "{} contacts", contacts.len());
    assert!(contacts.iter().all(|c| c.rolling_moment == Vec3::zeros()));
    for _ in 0..100 {
        w.step().unwrap();
    }
    let mat = Material {
        rolling: Rolling {
            friction: 0.2,
            ..Rolling::default()
        },
        ..w.materials()[0].clone()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.balls_mut().spin_mut()[0] = vec3(0.0, 30.0, 0.0);
    w.step().unwrap();
    assert!(w.contacts().iter().any(|c| c.rolling_moment.norm() > 0.0));
    // Written again, it is a version 3 file that keeps the moments.
    let again = save::encode(&w, &SessionState::default()).unwrap();
    assert_eq!(u32::from_le_bytes(again[8..12].try_into().unwrap()), 3);
    let back = save::decode(&again, Path::new("v3.sav")).unwrap().world;
    assert!(bits(&back) == bits(&w));
    assert_eq!(back.materials()[0].rolling.friction, 0.2);
}

/// A save whose rolling section holds a non-finite moment (checksums recomputed, as a crafted
/// file would have them) is refused with a message that says what, and nothing is loaded.
#[test]
fn a_non_finite_restored_moment_is_refused() {
    let (mut w, i) = ball_on_plane(
        material(0.2, RollingModel::Epsd2, 0.0),
        vec3(0.0, 0.0, -G),
        0.5,
    );
    run_for(&mut w, 0.001);
    assert!(w.ball_contacts(i)[0].rolling_moment.norm() > 0.0);
    let mut bytes = save::encode(&w, &SessionState::default()).unwrap();
    // The section ends with the last pair's moment: three f64, little-endian.
    let n = bytes.len();
    bytes[n - 8..].copy_from_slice(&f64::NAN.to_le_bytes());
    let crc = crc32fast::hash(&bytes[save::HEADER_LEN..]);
    bytes[24..28].copy_from_slice(&crc.to_le_bytes());
    let head = crc32fast::hash(&bytes[..28]);
    bytes[28..32].copy_from_slice(&head.to_le_bytes());
    let msg = save::decode(&bytes, Path::new("bad.sav"))
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        "bad.sav: damaged save: contact lists, chunk 0: rolling moment not finite"
    );
}
