//! Faults: a refused step leaves the model exactly as it was; bad parameters are errors, never
//! panics, and change nothing.
use ballast::core::*;

/// Bits of every state array the step is allowed to change, plus time, step and history.
fn state(w: &World) -> Vec<u64> {
    let b = w.balls();
    let mut out = Vec::new();
    for arr in [&b.pos, &b.vel, &b.spin] {
        for v in arr.iter() {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    for c in &w.neighbors().chunks {
        out.extend(c.other.iter().map(|&o| o as u64));
        for h in &c.hist {
            out.extend([h.x.to_bits(), h.y.to_bits(), h.z.to_bits()]);
        }
    }
    for wall in w.walls() {
        out.extend([
            wall.point.x.to_bits(),
            wall.point.y.to_bits(),
            wall.point.z.to_bits(),
        ]);
    }
    out.extend([
        w.time().to_bits(),
        w.step_count(),
        b.len() as u64,
        w.produced(),
    ]);
    out
}

/// A small frictional model in motion: a few balls pressed together on a floor.
fn model() -> (World, Vec<u32>) {
    let mut w = World::new();
    let mat = Material {
        kn: 1e5,
        ks: 5e4,
        friction: 0.5,
        damp_normal: 0.1,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    let mut ids = Vec::new();
    for k in 0..4 {
        let id = w
            .add_ball(
                vec3(0.019 * k as f64, 0.001 * k as f64, 0.0099),
                0.01,
                2650.0,
                0,
            )
            .unwrap();
        let i = w.balls().index(id).unwrap();
        w.balls_mut().vel_mut()[i] = vec3(0.1, -0.05 * k as f64, 0.0);
        w.balls_mut().spin_mut()[i] = vec3(0.0, 3.0, 1.0);
        ids.push(id);
    }
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    w.cycle(200, |_| false).unwrap();
    (w, ids)
}

#[test]
fn huge_timestep_is_refused_and_changes_nothing() {
    let (mut w, ids) = model();
    let (mut reference, _) = model();
    let before = state(&w);
    let step_before = w.step_count();
    w.set_timestep(Timestep::Fixed(1.0)).unwrap();
    let err = w.step().unwrap_err();
    println!("refused: {err}");
    match &err {
        CoreError::Unstable {
            step,
            ball_id,
            message,
        } => {
            assert_eq!(*step, step_before + 1, "names the refused step");
            assert!(
                ids.contains(ball_id),
                "names a ball of the model: {ball_id}"
            );
            assert!(!message.is_empty());
            let text = err.to_string();
            assert!(
                text.contains(&format!("step {}", step_before + 1))
                    && text.contains(&format!("ball {ball_id}"))
            );
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
    assert!(state(&w) == before, "the refused step changed the model");
    // Refused again, identically.
    assert_eq!(w.step().unwrap_err(), err);
    assert!(state(&w) == before);
    // Back to a sane timestep: continues exactly as a run that never tried.
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    w.cycle(300, |_| false).unwrap();
    reference.cycle(300, |_| false).unwrap();
    assert!(
        state(&w) == state(&reference),
        "the failed attempt left a trace"
    );
    assert!(w.balls().force == reference.balls().force);
}

#[test]
fn non_finite_force_is_refused() {
    let (mut w, ids) = model();
    let before = state(&w);
    let i = w.balls().index(ids[2]).unwrap();
    w.balls_mut().set_applied(i, vec3(f64::NAN, 0.0, 0.0));
    match w.step() {
        Err(CoreError::Unstable { ball_id, step, .. }) => {
            assert_eq!(ball_id, ids[2]);
            assert_eq!(step, w.step_count() + 1);
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
    assert!(state(&w) == before);
    w.balls_mut().set_applied(i, Vec3::zeros());
    w.step().unwrap();
}

fn is_invalid<T: std::fmt::Debug>(r: CoreResult<T>, what: &str) {
    match r {
        Err(CoreError::InvalidParameter { .. }) => {}
        other => panic!("{what}: expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn invalid_parameters_are_errors() {
    let (mut w, ids) = model();
    let before = state(&w);
    let i = w.balls().index(ids[0]).unwrap();
    let nan = f64::NAN;
    // Balls.
    is_invalid(
        w.add_ball(vec3(0.0, 0.0, 1.0), -0.01, 2650.0, 0),
        "negative radius",
    );
    is_invalid(
        w.add_ball(vec3(0.0, 0.0, 1.0), 0.0, 2650.0, 0),
        "zero radius",
    );
    is_invalid(
        w.add_ball(vec3(0.0, 0.0, 1.0), 0.01, 0.0, 0),
        "zero density",
    );
    is_invalid(
        w.add_ball(vec3(0.0, 0.0, 1.0), 0.01, -5.0, 0),
        "negative density",
    );
    is_invalid(
        w.add_ball(vec3(nan, 0.0, 1.0), 0.01, 2650.0, 0),
        "NaN position",
    );
    is_invalid(
        w.add_ball(vec3(0.0, f64::INFINITY, 1.0), 0.01, 2650.0, 0),
        "infinite position",
    );
    is_invalid(
        w.add_ball(vec3(0.0, 0.0, 1.0), nan, 2650.0, 0),
        "NaN radius",
    );
    assert!(matches!(
        w.add_ball(vec3(0.0, 0.0, 1.0), 0.01, 2650.0, 99),
        Err(CoreError::NotFound { .. })
    ));
    is_invalid(w.set_radius(i, -1.0), "set_radius");
    is_invalid(w.set_density(i, 0.0), "set_density");
    is_invalid(w.set_position(i, vec3(nan, 0.0, 0.0)), "set_position");
    is_invalid(w.set_local_damping(i, 1.0), "damping 1");
    is_invalid(w.set_local_damping(i, -0.1), "damping < 0");
    // Contact model.
    let good = Material::default();
    for (what, m) in [
        (
            "friction < 0",
            Material {
                friction: -0.1,
                ..good.clone()
            },
        ),
        (
            "friction NaN",
            Material {
                friction: nan,
                ..good.clone()
            },
        ),
        (
            "kn 0",
            Material {
                kn: 0.0,
                ..good.clone()
            },
        ),
        (
            "ks < 0",
            Material {
                ks: -1.0,
                ..good.clone()
            },
        ),
        (
            "shear modulus 0",
            Material {
                shear_modulus: 0.0,
                ..good.clone()
            },
        ),
        (
            "poisson 0.5",
            Material {
                poisson: 0.5,
                ..good.clone()
            },
        ),
        (
            "damp-normal 1",
            Material {
                damp_normal: 1.0,
                ..good.clone()
            },
        ),
        (
            "damp-shear < 0",
            Material {
                damp_shear: -0.2,
                ..good.clone()
            },
        ),
    ] {
        is_invalid(w.set_contact_model(LawKind::Linear, m.clone(), None), what);
        is_invalid(w.set_contact_model(LawKind::Hertz, m, Some(0)), what);
    }
    is_invalid(w.set_friction(-0.3, None), "set_friction < 0");
    is_invalid(
        contact::damping_ratio_for_restitution(LawKind::Linear, 0.0),
        "restitution 0",
    );
    is_invalid(
        contact::damping_ratio_for_restitution(LawKind::Hertz, 1.5),
        "restitution 1.5",
    );
    is_invalid(
        contact::damping_ratio_for_restitution(LawKind::Linear, nan),
        "restitution NaN",
    );
    // Walls.
    let mut wall = Wall::new(
        "bad",
        WallShape::Plane,
        vec3(0.0, 0.0, 1.0),
        vec3(0.0, 0.0, -1.0),
    );
    wall.friction = Some(-0.5);
    is_invalid(w.add_wall(wall), "wall friction < 0");
    let mut wall = Wall::new(
        "bad",
        WallShape::Plane,
        vec3(0.0, 0.0, 1.0),
        vec3(0.0, 0.0, -1.0),
    );
    wall.material = Some(Material {
        friction: -1.0,
        ..good.clone()
    });
    is_invalid(w.add_wall(wall), "wall material friction < 0");
    is_invalid(
        w.add_wall(Wall::new(
            "bad",
            WallShape::Plane,
            vec3(nan, 0.0, 1.0),
            vec3(0.0, 0.0, 1.0),
        )),
        "NaN wall",
    );
    is_invalid(
        w.add_wall(Wall::new(
            "bad",
            WallShape::Plane,
            vec3(0.0, 0.0, 1.0),
            Vec3::zeros(),
        )),
        "zero normal",
    );
    let rect = WallShape::Rect {
        u: Vec3::x(),
        v: Vec3::y(),
        half_u: 0.0,
        half_v: 0.1,
    };
    is_invalid(
        w.add_wall(Wall::new("bad", rect, vec3(0.0, 0.0, 1.0), Vec3::z())),
        "zero extent",
    );
    assert!(matches!(
        w.add_wall(Wall::new(
            "FLOOR",
            WallShape::Plane,
            vec3(0.0, 0.0, 1.0),
            Vec3::z()
        )),
        Err(CoreError::State(_))
    ));
    // Model settings.
    is_invalid(w.set_timestep(Timestep::Fixed(-1e-5)), "negative dt");
    is_invalid(w.set_timestep(Timestep::Fixed(nan)), "NaN dt");
    is_invalid(
        w.set_timestep(Timestep::Auto {
            safety: 1.5,
            interval: 1,
        }),
        "safety > 1",
    );
    is_invalid(
        w.set_timestep(Timestep::Auto {
            safety: 0.0,
            interval: 1,
        }),
        "safety 0",
    );
    is_invalid(w.set_gravity(vec3(0.0, nan, 0.0)), "NaN gravity");
    is_invalid(w.set_viscous_damping(-1.0), "negative viscous damping");
    is_invalid(
        w.set_domain(
            vec3(0.0, 0.0, 0.0),
            vec3(1.0, -1.0, 1.0),
            [Condition::Open; 3],
        ),
        "inverted domain",
    );
    is_invalid(
        w.set_domain(
            vec3(0.0, 0.0, 0.0),
            vec3(1.0, nan, 1.0),
            [Condition::Open; 3],
        ),
        "NaN domain",
    );
    // Nothing changed: the model still steps exactly like an untouched one.
    assert!(state(&w) == before, "a refused call changed the model");
    assert_eq!(w.walls().len(), 1);
    let (mut reference, _) = model();
    w.cycle(100, |_| false).unwrap();
    reference.cycle(100, |_| false).unwrap();
    assert!(state(&w) == state(&reference));
}
