//! Finite rectangle walls: edge and corner contacts act along the normal from the nearest point
//! of the rectangle; a ball passing beside the rectangle is not touched.
use ballast::core::*;

const R: f64 = 0.01;

/// A rigid 0.1 m × 0.06 m rectangle in the z = 0 plane, centred at the origin, and one ball.
/// `friction` 0: frictionless (no shear spring).
fn world_with_rect(pos: Vec3, vel: Vec3, friction: f64) -> (World, usize) {
    let mut w = World::new();
    // friction 0 means no slip limit: give such a ball no shear spring either (frictionless).
    let ks = if friction > 0.0 { 5e4 } else { 0.0 };
    let mat = Material {
        kn: 1e5,
        ks,
        friction,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let shape = WallShape::Rect {
        u: Vec3::x(),
        v: Vec3::y(),
        half_u: 0.05,
        half_v: 0.03,
    };
    w.add_wall(Wall::new("plate", shape, Vec3::zeros(), Vec3::z()))
        .unwrap();
    let id = w.add_ball(pos, R, 2650.0, 0).unwrap();
    let i = w.balls().index(id).unwrap();
    w.balls_mut().vel_mut()[i] = vel;
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    (w, i)
}

/// Run until the impact is over; check every contact force is along `dir` (unit), pushing the
/// ball away, and return the final velocity and the number of steps in contact.
fn impact(pos: Vec3, vel: Vec3, dir: Vec3) -> (Vec3, u32) {
    let (mut w, i) = world_with_rect(pos, vel, 0.0);
    let (mut touching, mut peak) = (0, 0.0f64);
    for _ in 0..4000 {
        w.step().unwrap();
        let f = w.balls().force[i];
        if f.norm() > 0.0 {
            touching += 1;
            peak = peak.max(f.norm());
            let along = f.dot(&dir);
            assert!(along > 0.0, "force {f:?} does not push along {dir:?}");
            // Off-axis part relative to the peak force: at first touch the overlap is round-off.
            assert!(
                (f - dir * along).norm() <= 1e-9 * peak,
                "force {f:?} not along {dir:?}"
            );
            assert_eq!(w.walls()[0].contact_count, 1);
        }
    }
    assert_eq!(w.stats().contacts, 0, "impact not over");
    (w.balls().vel[i], touching)
}

#[test]
fn edge_contact_acts_along_the_edge_normal() {
    // Edge x = +0.05 (along y); approach it in the xz plane at 45° from outside and above.
    let dir = vec3(1.0, 0.0, 1.0).normalize();
    let edge_point = vec3(0.05, 0.01, 0.0);
    let speed = 0.5;
    let (v, touching) = impact(edge_point + dir * (R + 1e-4), -dir * speed, dir);
    println!("edge: {touching} steps in contact, rebound {v:?}");
    assert!(touching > 50);
    // Frictionless and elastic: the ball comes straight back.
    assert!((v - dir * speed).norm() < 1e-3 * speed, "rebound {v:?}");
    // A ball moving along −z onto the edge line still gets pushed along the edge normal,
    // which changes as it moves: it is deflected outwards (+x) and upwards.
    let (mut w, i) = world_with_rect(
        vec3(0.05 + 0.5 * R, 0.0, R + 1e-4),
        vec3(0.0, 0.0, -0.3),
        0.0,
    );
    let (mut seen, mut peak) = (false, 0.0f64);
    for _ in 0..4000 {
        w.step().unwrap();
        let f = w.balls().force[i];
        if f.norm() > 0.0 {
            seen = true;
            peak = peak.max(f.norm());
            let q = vec3(0.05, w.balls().pos[i].y, 0.0);
            // The force acted at the start of the step, before the ball moved: rebuild the
            // normal from the position then, x_n = x_{n+1} − v_{n+1/2} dt.
            let x = w.balls().pos[i] - w.balls().vel[i] * 1e-5;
            let n = (x - vec3(q.x, x.y, q.z)).normalize();
            assert!(
                (f - n * f.dot(&n)).norm() < 1e-9 * peak,
                "force {f:?} vs edge normal {n:?}"
            );
            assert!(f.dot(&n) > 0.0);
        }
    }
    let v = w.balls().vel[i];
    assert!(seen && v.x > 0.0 && v.z > 0.0, "deflection {v:?}");
}

#[test]
fn corner_contact_acts_along_the_corner_normal() {
    let dir = vec3(1.0, -1.0, 1.0).normalize();
    let corner = vec3(0.05, -0.03, 0.0);
    let (v, touching) = impact(corner + dir * (R + 1e-4), -dir * 0.4, dir);
    println!("corner: {touching} steps in contact, rebound {v:?}");
    assert!(touching > 50);
    assert!((v - dir * 0.4).norm() < 1e-3 * 0.4);
}

#[test]
fn face_contact_from_either_side() {
    for side in [1.0, -1.0] {
        let n = vec3(0.0, 0.0, side);
        let (v, touching) = impact(vec3(0.01, 0.01, side * (R + 1e-4)), -n * 0.3, n);
        assert!(touching > 50);
        assert!(
            (v - n * 0.3).norm() < 1e-3 * 0.3,
            "side {side}: rebound {v:?}"
        );
    }
}

#[test]
fn ball_beside_the_rectangle_passes_untouched() {
    // Outside the extent along u by 1 mm more than a radius, and beyond a corner diagonally.
    for (x, y) in [
        (0.05 + R + 1e-3, 0.0),
        (0.0, -0.03 - R - 1e-3),
        (0.05 + 0.75 * R, 0.03 + 0.75 * R),
    ] {
        let v0 = vec3(0.0, 0.0, -1.0);
        let (mut w, i) = world_with_rect(vec3(x, y, 0.05), v0, 0.5);
        for _ in 0..10_000 {
            w.step().unwrap();
            assert_eq!(
                w.balls().force[i],
                Vec3::zeros(),
                "touched at {:?}",
                w.balls().pos[i]
            );
            assert_eq!(w.stats().contacts, 0);
        }
        assert_eq!(w.balls().vel[i], v0);
        assert!(
            w.balls().pos[i].z < -0.04,
            "the ball must pass the plate's plane"
        );
    }
}
