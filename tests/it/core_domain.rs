//! Domain conditions: periodic contacts and wrapping, destroy faces and the production count.
use ballast::core::*;

fn material() -> Material {
    Material {
        kn: 2e3,
        ks: 1e3,
        friction: 0.4,
        damp_normal: 0.2,
        damp_shear: 0.1,
        ..Material::default()
    }
}

/// Two touching balls with velocities and spins, their centres at `pa` and `pb`.
fn pair_world(pa: Vec3, pb: Vec3, periodic: bool) -> (World, usize, usize) {
    let mut w = World::new();
    w.set_contact_model(LawKind::Linear, material(), None)
        .unwrap();
    if periodic {
        w.set_domain(
            vec3(0.0, 0.0, 0.0),
            vec3(0.1, 0.1, 0.1),
            [Condition::Periodic, Condition::Periodic, Condition::Open],
        )
        .unwrap();
    }
    let a = w.add_ball(pa, 0.01, 2650.0, 0).unwrap();
    let b = w.add_ball(pb, 0.01, 2650.0, 0).unwrap();
    let (ia, ib) = (w.balls().index(a).unwrap(), w.balls().index(b).unwrap());
    // Approaching (b is at −x, −y, −z of a across the corner) and sliding.
    w.balls_mut().vel_mut()[ia] = vec3(-0.03, -0.01, 0.01);
    w.balls_mut().vel_mut()[ib] = vec3(0.02, 0.03, -0.02);
    w.balls_mut().spin_mut()[ia] = vec3(1.0, 2.0, -3.0);
    w.balls_mut().spin_mut()[ib] = vec3(-2.0, 0.5, 1.5);
    w.set_timestep(Timestep::Fixed(2e-5)).unwrap();
    (w, ia, ib)
}

fn close(a: Vec3, b: Vec3, scale: f64) -> bool {
    (a - b).norm() <= 1e-12 * scale
}

/// A pair touching across the corner of two periodic axes feels the same forces as the same
/// geometry unwrapped, step after step (the contact lasts, slides, and keeps its history).
#[test]
fn periodic_contact_equals_unwrapped() {
    // b sits just inside the upper x and y faces, a just inside the lower ones: across the
    // corner the centres are (0.013, 0.014, 0.005) apart, overlap ≈ 0.25 mm.
    let pa = vec3(0.004, 0.005, 0.05);
    let pb_wrapped = vec3(0.1 - 0.009, 0.1 - 0.009, 0.045);
    let pb_unwrapped = pb_wrapped - vec3(0.1, 0.1, 0.0);
    let (mut wp, pa_i, pb_i) = pair_world(pa, pb_wrapped, true);
    let (mut wu, ua_i, ub_i) = pair_world(pa, pb_unwrapped, false);
    let mut touching_steps = 0;
    // Relative to the peak force and moment of the contact: near its end the force tends to 0
    // while the round-off of the minimum-image separation (~1e-17 m) stays.
    let (mut scale, mut tscale) = (0.0f64, 0.0f64);
    for step in 0..400 {
        wp.step().unwrap();
        wu.step().unwrap();
        scale = scale.max(wu.balls().force[ua_i].norm());
        tscale = tscale.max(wu.balls().torque[ua_i].norm());
        assert!(
            close(wp.balls().force[pa_i], wu.balls().force[ua_i], scale),
            "step {step}: force a {:?} vs {:?}, contacts {} {}",
            wp.balls().force[pa_i],
            wu.balls().force[ua_i],
            wp.stats().contacts,
            wu.stats().contacts
        );
        assert!(
            close(wp.balls().force[pb_i], wu.balls().force[ub_i], scale),
            "step {step}: force b"
        );
        assert!(
            close(wp.balls().torque[pa_i], wu.balls().torque[ua_i], tscale),
            "step {step}: torque a"
        );
        assert!(
            close(wp.balls().torque[pb_i], wu.balls().torque[ub_i], tscale),
            "step {step}: torque b"
        );
        touching_steps += (wp.stats().contacts > 0) as u32;
        assert_eq!(wp.stats().contacts, wu.stats().contacts);
    }
    println!(
        "periodic pair: touching for {touching_steps} of 400 steps; a at {:?}",
        wp.balls().pos[pa_i]
    );
    assert!(
        touching_steps > 100,
        "the balls must touch for a while ({touching_steps} steps)"
    );
    assert!(
        scale > 0.0 && tscale > 0.0,
        "no force or no moment: {scale} {tscale}"
    );
}

/// A ball leaving through a periodic face comes back through the opposite one with its
/// velocity, and a pair on either side of the face still interacts.
#[test]
fn periodic_wrap_reenters() {
    let mut w = World::new();
    w.set_contact_model(LawKind::Linear, material(), None)
        .unwrap();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.1, 0.1, 0.1),
        [Condition::Periodic; 3],
    )
    .unwrap();
    let id = w
        .add_ball(vec3(0.095, 0.05, 0.002), 0.005, 2650.0, 0)
        .unwrap();
    let i = w.balls().index(id).unwrap();
    let v = vec3(1.0, 0.0, -0.5);
    w.balls_mut().vel_mut()[i] = v;
    w.set_timestep(Timestep::Fixed(1e-3)).unwrap();
    let mut wrapped_x = false;
    let mut wrapped_z = false;
    for _ in 0..20 {
        let before = w.balls().pos[i];
        w.step().unwrap();
        let p = w.balls().pos[i];
        for k in 0..3 {
            assert!(p[k] >= 0.0 && p[k] < 0.1, "left the domain: {p:?}");
        }
        // Displacement modulo the period is v dt.
        let mut d = p - before;
        for k in 0..3 {
            d[k] -= 0.1 * (d[k] / 0.1).round();
        }
        assert!((d - v * 1e-3).norm() < 1e-15, "jump {d:?}");
        wrapped_x |= p.x < before.x;
        wrapped_z |= p.z > before.z;
        assert_eq!(w.balls().vel[i], v);
    }
    assert!(
        wrapped_x && wrapped_z,
        "the ball must cross the x+ and z- faces"
    );
    assert_eq!(w.balls().len(), 1);
    assert_eq!(w.produced(), 0);
}

/// Balls leaving through destroy faces are deleted and counted per face; periodic and open
/// axes never destroy.
#[test]
fn destroy_face_deletes_and_counts() {
    let mut w = World::new();
    w.set_contact_model(LawKind::Linear, material(), None)
        .unwrap();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.1, 0.1, 0.1),
        [Condition::Destroy, Condition::Periodic, Condition::Destroy],
    )
    .unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    let r = 0.004;
    let faller = w.add_ball(vec3(0.05, 0.05, 0.02), r, 2650.0, 0).unwrap();
    let runner = w.add_ball(vec3(0.09, 0.02, 0.08), r, 2650.0, 0).unwrap();
    let stayer = w.add_ball(vec3(0.02, 0.09, 0.09), r, 2650.0, 0).unwrap();
    let i = w.balls().index(runner).unwrap();
    w.balls_mut().vel_mut()[i] = vec3(0.5, 0.0, 0.0);
    let i = w.balls().index(stayer).unwrap();
    w.balls_mut().vel_mut()[i] = vec3(0.0, 0.8, 0.3); // crosses y (periodic), stays inside in z while we run
    w.set_timestep(Timestep::Fixed(1e-4)).unwrap();
    let mut produced_at = Vec::new();
    for _ in 0..800 {
        let before = w.produced();
        w.step().unwrap();
        if w.produced() > before {
            produced_at.push(w.step_count());
        }
    }
    // Faller: z from 0.02 to below 0 under gravity takes √(2·0.02/9.81) ≈ 0.0639 s; runner:
    // x from 0.09 past 0.1 at 0.5 m/s takes 0.02 s.
    println!(
        "destroy: produced {:?} at steps {produced_at:?}",
        w.domain().produced
    );
    assert_eq!(w.domain().produced, [0, 1, 0, 0, 1, 0]);
    assert_eq!(w.produced(), 2);
    assert_eq!(produced_at.len(), 2);
    assert!(
        (produced_at[0] as i64 - 201).abs() <= 1,
        "runner left at step {}",
        produced_at[0]
    );
    assert!(
        (produced_at[1] as i64 - 639).abs() <= 2,
        "faller left at step {}",
        produced_at[1]
    );
    assert_eq!(w.balls().len(), 1);
    assert!(w.balls().index(faller).is_none() && w.balls().index(runner).is_none());
    let s = w.balls().index(stayer).unwrap();
    assert_eq!(s, 0);
    assert!(w.balls().pos[s].y < 0.09, "the stayer wraps in y");
}

/// A ball reaching a stop face is held there with that velocity component zeroed.
#[test]
fn stop_face_holds_the_ball() {
    let mut w = World::new();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.1, 0.1, 0.1),
        [Condition::Stop; 3],
    )
    .unwrap();
    let id = w
        .add_ball(vec3(0.05, 0.05, 0.05), 0.004, 2650.0, 0)
        .unwrap();
    let i = w.balls().index(id).unwrap();
    w.balls_mut().vel_mut()[i] = vec3(0.0, 0.3, 1.0);
    w.set_timestep(Timestep::Fixed(1e-4)).unwrap();
    w.cycle(1000, |_| false).unwrap();
    let p = w.balls().pos[i];
    assert_eq!(p.z, 0.1);
    assert_eq!(w.balls().vel[i].z, 0.0);
    assert_eq!(w.balls().vel[i].y, 0.3);
    assert!((p.y - 0.08).abs() < 1e-12, "y {}", p.y);
}

/// A ball leaving through an edge (two destroy faces at once) or a corner (three) is one
/// produced ball, credited to the face its centre overshoots most; an exact tie goes to the
/// first face in the order x-, x+, y-, y+, z-, z+.
#[test]
fn destroy_edge_and_corner_count_once() {
    // One step of 1e-3 s takes each ball from just inside to outside its faces.
    let leave = |start: Vec3, vel: Vec3| -> [u64; 6] {
        let mut w = World::new();
        w.set_domain(
            vec3(0.0, 0.0, 0.0),
            vec3(0.1, 0.1, 0.1),
            [Condition::Destroy; 3],
        )
        .unwrap();
        // A radius above the 6 mm a ball moves in the step (the step check refuses more).
        let id = w.add_ball(start, 0.008, 2650.0, 0).unwrap();
        let i = w.balls().index(id).unwrap();
        w.balls_mut().vel_mut()[i] = vel;
        w.set_timestep(Timestep::Fixed(1e-3)).unwrap();
        w.step().unwrap();
        assert_eq!(w.balls().len(), 0, "the ball is deleted");
        assert_eq!(
            w.produced(),
            1,
            "one ball, one produced: {:?}",
            w.domain().produced
        );
        w.domain().produced
    };
    // Edge x+/z-: overshoots 0.002 m in x, 0.003 m in z → z-.
    assert_eq!(
        leave(vec3(0.099, 0.05, 0.001), vec3(3.0, 0.0, -4.0)),
        [0, 0, 0, 0, 1, 0]
    );
    // Corner x-/y+/z+: overshoots 0.001, 0.004, 0.002 m → y+.
    assert_eq!(
        leave(vec3(0.001, 0.099, 0.099), vec3(-2.0, 5.0, 3.0)),
        [0, 0, 0, 1, 0, 0]
    );
    // Corner with equal overshoots in x and y (0.25 m/s·1e-3 s past 0.0995): tie → x+.
    assert_eq!(
        leave(vec3(0.0995, 0.0995, 0.05), vec3(1.0, 1.0, 0.0)),
        [0, 1, 0, 0, 0, 0]
    );
}

/// The displacement field (`plot balls color-by displacement`) of a ball that crossed a
/// periodic face is the distance it moved (minimum image), not the box length less that.
#[test]
fn displacement_across_periodic_face_is_the_move() {
    use ballast::io::fields::{displacement, reference_positions};
    let mut w = World::new();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.01, 0.01, 0.01),
        [Condition::Periodic, Condition::Open, Condition::Periodic],
    )
    .unwrap();
    let id = w
        .add_ball(vec3(0.01 - 5e-6, 0.005, 5e-6), 0.001, 2650.0, 0)
        .unwrap();
    let reference = reference_positions(&w);
    let i = w.balls().index(id).unwrap();
    // 20 µm in +x (across x+) and 12 µm in -z (across z-), one step of 1e-3 s.
    w.balls_mut().vel_mut()[i] = vec3(0.02, 0.0, -0.012);
    w.set_timestep(Timestep::Fixed(1e-3)).unwrap();
    w.step().unwrap();
    let p = w.balls().pos[i];
    assert!(
        p.x < 1e-4 && p.z > 0.0099,
        "the ball wrapped on both axes: {p:?}"
    );
    let d = displacement(&w, &reference)[i];
    let truth = (20e-6f64.powi(2) + 12e-6f64.powi(2)).sqrt();
    assert!(
        (d - truth).abs() < 1e-12,
        "displacement {d} m, moved {truth} m"
    );
}
