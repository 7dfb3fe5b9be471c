//! Love–Weber average stress and per-ball stress on a simple cubic lattice of linear contacts
//! loaded by a servo-controlled wall; coordination number; contact-force statistics.
use ballast::core::measure::{mean_stress, ContactFilter, Region};
use ballast::core::*;

const R: f64 = 1e-3;
const A: f64 = 2e-3;
const NX: usize = 4;
const NZ: usize = 6;
const KN: f64 = 1e6;
/// Lateral spacing: a hair wider than a diameter, so lateral neighbours do not touch.
const AL: f64 = A * (1.0 + 1e-6);

/// A simple cubic stack NX × NX × NZ, periodic in x and y, between a floor and a top wall.
fn sc_stack() -> World {
    let mut w = World::new();
    let l = NX as f64 * AL;
    w.set_domain(
        vec3(0.0, 0.0, -A),
        vec3(l, l, (NZ + 1) as f64 * A),
        [Condition::Periodic, Condition::Periodic, Condition::Open],
    )
    .unwrap();
    let mat = Material {
        kn: KN,
        ks: 0.5 * KN,
        friction: 0.5,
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
    w.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, NZ as f64 * A),
        vec3(0.0, 0.0, -1.0),
    ))
    .unwrap();
    for k in 0..NZ {
        for j in 0..NX {
            for i in 0..NX {
                let p = vec3(
                    (i as f64 + 0.5) * AL,
                    (j as f64 + 0.5) * AL,
                    R + k as f64 * A,
                );
                let id = w.add_ball(p, R, 2650.0, 0).unwrap();
                w.set_local_damping(w.balls().index(id).unwrap(), 0.7)
                    .unwrap();
            }
        }
    }
    w
}

#[test]
fn love_weber_stress_equals_the_wall_load() {
    let mut w = sc_stack();
    let target = 1e5; // Pa: 0.4 N per column, overlap 4e-7 m
    let top = w.wall_required("top").unwrap();
    w.set_servo(top, ServoTarget::Stress(target), 0.5, 0.01)
        .unwrap();
    let rep = w
        .solve(
            &SolveCriteria {
                ratio: Some(1e-7),
                servo: Some(1e-5),
                cycles: Some(200_000),
                time: None,
            },
            |_| false,
        )
        .unwrap();
    println!("{}", rep.message());
    assert_eq!(rep.stop, SolveStop::Converged);
    let wall = w.wall_stress(top).unwrap();
    assert!((wall / target - 1.0).abs() < 1e-5);
    // A box of whole cells from the centres of the bottom layer to those of the top layer:
    // NZ − 1 layers of vertical contacts, none with the walls.
    let l = NX as f64 * AL;
    let region = Region::cuboid(vec3(0.0, 0.0, R), vec3(l, l, R + (NZ - 1) as f64 * A)).unwrap();
    let m = w.measure_region(&region).unwrap();
    let s = m.stress;
    println!(
        "Love-Weber stress (Pa): {:?}; applied {target}; wall {wall}",
        s
    );
    assert!((s[2][2] / target - 1.0).abs() < 0.005, "szz {}", s[2][2]);
    assert!(s[2][2] > 0.0, "compression is positive");
    for (i, j) in [
        (0, 0),
        (1, 1),
        (0, 1),
        (0, 2),
        (1, 2),
        (2, 0),
        (2, 1),
        (1, 0),
    ] {
        assert!(s[i][j].abs() < 1e-6 * target, "s[{i}][{j}] = {}", s[i][j]);
    }
    assert_eq!(m.contacts, NX * NX * (NZ - 1));
    // The same numbers one at a time, as histories and scripts ask for them.
    w.add_measure("cells", region.clone()).unwrap();
    let q = |w: &World, what: &str| w.measure_quantity("cells", what).unwrap();
    assert_eq!(q(&w, "stress-zz"), s[2][2]);
    assert_eq!(q(&w, "stress-mean"), mean_stress(&s));
    assert_eq!(q(&w, "porosity"), m.porosity);
    assert_eq!(q(&w, "coordination"), m.coordination);
    assert_eq!(
        (q(&w, "balls"), q(&w, "contacts")),
        (m.balls as f64, m.contacts as f64)
    );
    assert!(w
        .measure_quantity("cells", "stress-zw")
        .unwrap_err()
        .to_string()
        .contains("unknown measurement"));
    assert!(w.measure_quantity("nope", "porosity").is_err());
    // Per-ball stress of an interior ball: 2 F (R − δ/2) / V_b along z, compression positive.
    let stresses = w.ball_stresses().unwrap();
    let f = target * AL * AL;
    let vb = 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let expect = 2.0 * f * R / vb;
    let mid = (0..w.balls().len())
        .find(|&i| (w.balls().pos[i].z - (R + 2.0 * A)).abs() < 0.1 * R)
        .unwrap();
    println!(
        "ball stress zz {:.6e}, expected {expect:.6e}; mean {:.6e}",
        stresses[mid][2][2],
        mean_stress(&stresses[mid])
    );
    assert!((stresses[mid][2][2] / expect - 1.0).abs() < 0.005);
    assert!((mean_stress(&stresses[mid]) - stresses[mid][2][2] / 3.0).abs() < 1e-9 * expect);
    // Coordination: every ball touches 2 (a ball or a wall above and below).
    assert!((m.coordination - 2.0).abs() < 1e-12, "{}", m.coordination);
    // Force statistics: every loaded contact carries F (walls included).
    let st = w
        .contact_force_stats(&ContactFilter::default(), 10)
        .unwrap();
    println!("force stats: {st:?}");
    assert_eq!(st.count, NX * NX * (NZ + 1));
    assert!((st.mean / f - 1.0).abs() < 1e-4 && (st.max / f - 1.0).abs() < 1e-4);
    assert!(st.std < 1e-4 * f);
    let balls_only = w
        .contact_force_stats(
            &ContactFilter {
                balls_only: true,
                ..Default::default()
            },
            4,
        )
        .unwrap();
    assert_eq!(balls_only.count, NX * NX * (NZ - 1));
    assert_eq!(
        balls_only.histogram.iter().sum::<u64>(),
        balls_only.count as u64
    );
}

#[test]
fn a_slab_of_a_random_pack_agrees_with_the_wall() {
    // The same check on a disordered pack is statistical: the vertical stress averaged over a
    // slab of the pack matches the wall's stress to a few per cent.
    use ballast::core::generate::{DistributeSpec, RadiusLaw, RelaxSpec};
    let r = 0.5e-3;
    let l = 10.0 * r * 2.0;
    let h = 12.0 * r * 2.0;
    let mut w = World::new();
    w.set_seed(2);
    w.set_domain(
        vec3(0.0, 0.0, -r),
        vec3(l, l, h + r),
        [Condition::Periodic, Condition::Periodic, Condition::Open],
    )
    .unwrap();
    // Genesis without friction (ks = 0), loading with friction 0.5.
    let mat = Material {
        kn: 1e5,
        ks: 0.0,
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
    w.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, h),
        vec3(0.0, 0.0, -1.0),
    ))
    .unwrap();
    let spec = DistributeSpec {
        porosity: 0.42,
        radius: RadiusLaw::gauss(0.9 * r, 1.1 * r, Some((0.75, 1.25))).unwrap(),
        bounds: Some((vec3(0.0, 0.0, 0.0), vec3(l, l, h))),
        group: None,
        density: 2650.0,
        seed: None,
        relax: Some(RelaxSpec::default()),
    };
    let rep = w.distribute(&spec).unwrap();
    assert!(rep.relax.unwrap().converged);
    let mat = Material {
        kn: 1e5,
        ks: 0.5e5,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    let top = w.wall_required("top").unwrap();
    let target = 2e4;
    w.set_servo(top, ServoTarget::Stress(target), 0.5, 0.05)
        .unwrap();
    let rep = w
        .solve(
            &SolveCriteria {
                ratio: Some(1e-5),
                servo: Some(1e-3),
                cycles: Some(100_000),
                time: None,
            },
            |_| false,
        )
        .unwrap();
    println!("{}", rep.message());
    assert_eq!(rep.stop, SolveStop::Converged);
    let ztop = w.walls()[top].point.z;
    let region = Region::cuboid(vec3(0.0, 0.0, 0.25 * ztop), vec3(l, l, 0.75 * ztop)).unwrap();
    let m = w.measure_region(&region).unwrap();
    println!(
        "random pack: szz {:.4e} (wall {:.4e}), porosity {:.4}, coordination {:.2}",
        m.stress[2][2], target, m.porosity, m.coordination
    );
    assert!(
        (m.stress[2][2] / target - 1.0).abs() < 0.05,
        "{}",
        m.stress[2][2]
    );
}
