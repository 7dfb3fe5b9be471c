//! Servo-controlled wall on a Gaussian pack between two walls: 6.48 MPa (940 psi, Asgian et
//! al. 1995 closure stress) reached within 1 % and held while the pack creeps.
use ballast::core::generate::{DistributeSpec, RadiusLaw, RelaxSpec};
use ballast::core::*;

pub const CLOSURE: f64 = 940.0 * 6894.757; // Pa, 6.481 MPa

/// Gaussian pack (mean diameter 0.584 mm, std 10 %, cut-off 0.75–1.25), periodic in x and y,
/// between a floor and a top wall, relaxed without friction at porosity 0.40; then Hertz with
/// the Asgian et al. grain properties (E = 24.1 GPa, ν = 0.2, φ = 35°) and local damping 0.7.
pub fn slot_pack(seed: u64) -> World {
    let r = 0.292e-3;
    let d = 2.0 * r;
    let (l, h) = (6.0 * d, 10.0 * d);
    let mut w = World::new();
    w.set_seed(seed);
    w.set_domain(
        vec3(0.0, 0.0, -d),
        vec3(l, l, h + d),
        [Condition::Periodic, Condition::Periodic, Condition::Open],
    )
    .unwrap();
    w.add_wall(Wall::new(
        "bottom",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    w.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, h),
        vec3(0.0, 0.0, -1.0),
    ))
    .unwrap();
    let genesis = Material {
        kn: 2e5,
        ks: 0.0,
        friction: 0.0,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, genesis, None).unwrap();
    let spec = DistributeSpec {
        porosity: 0.40,
        radius: RadiusLaw::gauss(0.9 * r, 1.1 * r, Some((0.75, 1.25))).unwrap(),
        bounds: Some((vec3(0.0, 0.0, 0.0), vec3(l, l, h))),
        group: None,
        density: 2650.0,
        seed: None,
        relax: Some(RelaxSpec::default()),
    };
    let rep = w.distribute(&spec).unwrap();
    assert!(rep.relax.unwrap().converged);
    let hertz = crate::common::elastic(24.1e9, 0.2, 35f64.to_radians().tan());
    w.set_contact_model(LawKind::Hertz, hertz, None).unwrap();
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    w
}

#[test]
fn servo_reaches_and_holds_closure_stress() {
    let mut w = slot_pack(1);
    let n = w.balls().len();
    let top = w.wall_required("top").unwrap();
    w.set_servo(top, ServoTarget::Stress(CLOSURE), 0.5, 0.5)
        .unwrap();
    let t = std::time::Instant::now();
    let rep = w
        .solve(
            &SolveCriteria {
                ratio: Some(1e-4),
                servo: Some(1e-3),
                cycles: Some(100_000),
                time: None,
            },
            |_| false,
        )
        .unwrap();
    let s = w.wall_stress(top).unwrap();
    println!(
        "{n} balls: {}; top wall {:.4} MPa ({:.1} s)",
        rep.message(),
        s / 1e6,
        t.elapsed().as_secs_f64()
    );
    assert_eq!(rep.stop, SolveStop::Converged);
    assert!((s / CLOSURE - 1.0).abs() < 0.01, "{s}");
    // The floor carries the same load (no gravity).
    let floor = w.wall_stress(w.wall_required("bottom").unwrap()).unwrap();
    assert!((floor / CLOSURE - 1.0).abs() < 0.01, "floor {floor}");

    // Creep: friction weakens slowly from 0.70 to 0.30 over 20,000 steps; the pack compacts
    // under the constant closure stress and the servo follows it down.
    let mu0 = 35f64.to_radians().tan();
    let z0 = w.walls()[top].point.z;
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    let mut sum = 0.0;
    let samples = 200;
    for k in 0..samples {
        w.set_friction(mu0 + (0.3 - mu0) * (k + 1) as f64 / samples as f64, None)
            .unwrap();
        // The stress averaged over each window of 100 steps (slip events make it flicker).
        let mut acc = 0.0;
        for _ in 0..100 {
            w.step().unwrap();
            let e = w.wall_stress(top).unwrap() / CLOSURE - 1.0;
            peak = peak.max(e.abs());
            acc += e;
        }
        let e = acc / 100.0;
        worst = worst.max(e.abs());
        sum += e;
    }
    let z1 = w.walls()[top].point.z;
    println!(
        "creep: top wall moved {:.3e} m ({:.2} % of the height); stress error: mean {:.3e}, worst 100-step mean {:.3e}, worst step {:.3e}; ratio {:.2e}",
        z0 - z1,
        100.0 * (z0 - z1) / z0,
        sum / samples as f64,
        worst,
        peak,
        w.unbalanced_ratio()
    );
    assert!(z0 - z1 > 1e-6, "the pack did not creep");
    assert!(
        (sum / samples as f64).abs() < 0.01,
        "mean stress error while creeping"
    );
    assert!(worst < 0.01, "worst stress error while creeping {worst}");
    let rep = w
        .solve(
            &SolveCriteria {
                ratio: Some(1e-4),
                servo: Some(1e-3),
                cycles: Some(100_000),
                time: None,
            },
            |_| false,
        )
        .unwrap();
    let s = w.wall_stress(top).unwrap();
    println!("after creep: {}; {:.4} MPa", rep.message(), s / 1e6);
    assert!((s / CLOSURE - 1.0).abs() < 0.01);
}

#[test]
fn two_servos_at_once_and_force_target() {
    let mut w = slot_pack(2);
    let (top, bottom) = (
        w.wall_required("top").unwrap(),
        w.wall_required("bottom").unwrap(),
    );
    w.set_servo(top, ServoTarget::Stress(CLOSURE), 0.5, 0.5)
        .unwrap();
    let a = w.wall_area(bottom).unwrap();
    w.set_servo(bottom, ServoTarget::Force(CLOSURE * a), 0.5, 0.5)
        .unwrap();
    let rep = w
        .solve(
            &SolveCriteria {
                ratio: Some(1e-4),
                servo: Some(1e-3),
                cycles: Some(100_000),
                time: None,
            },
            |_| false,
        )
        .unwrap();
    println!("{}", rep.message());
    assert_eq!(rep.stop, SolveStop::Converged);
    for wall in [top, bottom] {
        let s = w.wall_stress(wall).unwrap();
        assert!((s / CLOSURE - 1.0).abs() < 0.01, "{s}");
    }
    // Both walls moved towards each other.
    assert!(w.walls()[bottom].point.z > 0.0);
    // `off` stops the servo and the servo's (normal) velocity.
    w.clear_servo(top).unwrap();
    assert!(w.walls()[top].servo.is_none());
    assert_eq!(w.walls()[top].vel, Vec3::zeros());
}

#[test]
fn servo_without_contacts_approaches_at_the_cap() {
    let mut w = World::new();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(1.0, 1.0, 1.0),
        [Condition::Stop; 3],
    )
    .unwrap();
    w.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, 1.0),
        vec3(0.0, 0.0, -1.0),
    ))
    .unwrap();
    w.add_ball(vec3(0.5, 0.5, 0.1), 0.05, 2650.0, 0).unwrap();
    w.set_timestep(Timestep::Fixed(1e-4)).unwrap();
    w.set_servo(0, ServoTarget::Stress(1e3), 0.5, 0.2).unwrap();
    w.cycle(10, |_| false).unwrap();
    // The wall advances (along its normal, −z) at 0.2 m/s.
    assert!((w.walls()[0].vel.z + 0.2).abs() < 1e-12);
    assert!((w.walls()[0].point.z - (1.0 - 10.0 * 1e-4 * 0.2)).abs() < 1e-12);
    // A zero target with no load stays put.
    w.set_servo(0, ServoTarget::Stress(0.0), 0.5, 0.2).unwrap();
    w.cycle(1, |_| false).unwrap();
    assert_eq!(w.walls()[0].vel.z, 0.0);
    // A tangential velocity set by the user is kept.
    w.set_wall_velocity(0, vec3(0.01, 0.0, 0.0)).unwrap();
    w.set_servo(0, ServoTarget::Stress(1e3), 0.5, 0.2).unwrap();
    w.cycle(1, |_| false).unwrap();
    assert!((w.walls()[0].vel - vec3(0.01, 0.0, -0.2)).norm() < 1e-12);
}

#[test]
fn bad_servo_input_is_refused_and_changes_nothing() {
    let mut w = World::new();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(1.0, 1.0, 1.0),
        [Condition::Stop; 3],
    )
    .unwrap();
    w.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, 1.0),
        vec3(0.0, 0.0, -1.0),
    ))
    .unwrap();
    let e = w.wall_required("nope").unwrap_err();
    assert_eq!(e.to_string(), "wall 'nope' not found");
    assert!(w.set_servo(5, ServoTarget::Stress(1e3), 0.5, 0.1).is_err());
    let e = w
        .set_servo(0, ServoTarget::Stress(-1e3), 0.5, 0.1)
        .unwrap_err();
    assert!(e.to_string().contains("stress"), "{e}");
    assert!(w.set_servo(0, ServoTarget::Force(-1.0), 0.5, 0.1).is_err());
    assert!(w.set_servo(0, ServoTarget::Stress(1e3), 0.0, 0.1).is_err());
    assert!(w.set_servo(0, ServoTarget::Stress(1e3), 0.5, -0.1).is_err());
    assert!(w
        .set_servo(0, ServoTarget::Stress(f64::NAN), 0.5, 0.1)
        .is_err());
    assert!(w.walls()[0].servo.is_none());
    // A solve on servos with none active is an error, and takes no step.
    let e = w
        .solve(
            &SolveCriteria {
                servo: Some(0.01),
                ..Default::default()
            },
            |_| false,
        )
        .unwrap_err();
    assert!(e.to_string().contains("servo"), "{e}");
    assert_eq!(w.step_count(), 0);
    assert!(w
        .solve(
            &SolveCriteria {
                ratio: Some(-1.0),
                ..Default::default()
            },
            |_| false
        )
        .is_err());
    // A plane wall in an unbounded model has no loaded area: a stress servo needs one.
    let mut u = World::new();
    u.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, 1.0),
        vec3(0.0, 0.0, -1.0),
    ))
    .unwrap();
    assert!(u
        .set_servo(0, ServoTarget::Stress(1e3), 0.5, 0.1)
        .unwrap_err()
        .to_string()
        .contains("area"));
    u.set_wall_area(0, 2.0).unwrap();
    u.set_servo(0, ServoTarget::Stress(1e3), 0.5, 0.1).unwrap();
    assert!(u.set_wall_area(0, -2.0).is_err());
}
