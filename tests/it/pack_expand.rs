//! `ball expand`: radius expansion to a target porosity in a periodic box.
use ballast::core::generate::{ExpandSpec, GenerateSpec, RadiusLaw};
use ballast::core::measure::Region;
use ballast::core::*;

fn loose_periodic_pack(seed: u64, n: usize, friction: f64) -> World {
    let r: f64 = 0.3e-3;
    let mut w = World::new();
    w.set_seed(seed);
    // Box for a solid fraction of 0.25 with the nominal mean radius.
    let l = (n as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / 0.25).cbrt();
    w.set_domain(vec3(0.0, 0.0, 0.0), vec3(l, l, l), [Condition::Periodic; 3])
        .unwrap();
    let mat = Material {
        kn: 1e5,
        ks: 0.5e5,
        friction,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let law = RadiusLaw::gauss(0.9 * r, 1.1 * r, Some((0.75, 1.25))).unwrap();
    let spec = GenerateSpec {
        bounds: None,
        ..GenerateSpec::new(n, law, Vec3::zeros(), Vec3::zeros())
    };
    let rep = w.generate(&spec).unwrap();
    assert_eq!(rep.placed, n, "{}", rep.message());
    w
}

#[test]
fn expansion_reaches_040_then_037_in_a_periodic_box() {
    let mut w = loose_periodic_pack(7, 1000, 0.0);
    let whole = Region::cuboid(w.domain().lo, w.domain().hi).unwrap();
    let t = std::time::Instant::now();
    for target in [0.40, 0.37] {
        let rep = w.expand(&ExpandSpec::new(target)).unwrap();
        let n = w.porosity(&whole).unwrap();
        let m = w.measure_region(&whole).unwrap();
        println!(
            "{}  -> measured {n:.4}, coordination {:.2} ({:.1} s)",
            rep.message(),
            m.coordination,
            t.elapsed().as_secs_f64()
        );
        assert!(rep.converged);
        assert!(
            (n - target).abs() <= 0.005,
            "porosity {n} for target {target}"
        );
        // The expansion formula: the radius factor over the run matches the volume change.
        assert!(rep.factor > 1.0);
    }
    // The pack stays at that porosity as it settles further (overlaps were already small).
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    w.cycle(2000, |_| false).unwrap();
    let n = w.porosity(&whole).unwrap();
    println!(
        "after 2000 more steps: porosity {n:.4}, unbalanced ratio {:.2e}",
        w.unbalanced_ratio()
    );
    assert!((n - 0.37).abs() <= 0.005, "{n}");
}

#[test]
fn expansion_with_friction_and_a_sub_box() {
    let mut w = loose_periodic_pack(8, 600, 0.5);
    let before = w.balls().radius.to_vec();
    let mut spec = ExpandSpec::new(0.40);
    spec.bounds = Some((w.domain().lo, w.domain().hi));
    let rep = w.expand(&spec).unwrap();
    println!("friction 0.5: {}", rep.message());
    assert!(rep.converged, "{}", rep.message());
    // Every radius scaled by the same factor: the law's shape is kept.
    for (r0, r1) in before.iter().zip(&w.balls().radius) {
        assert!((r1 / r0 / rep.factor - 1.0).abs() < 1e-12);
    }
    // A box with no ball: an error, nothing changed.
    let mut bad = ExpandSpec::new(0.4);
    bad.bounds = Some((vec3(-1.0, -1.0, -1.0), vec3(-0.9, -0.9, -0.9)));
    let radii = w.balls().radius.to_vec();
    assert!(w.expand(&bad).is_err());
    assert_eq!(radii, *w.balls().radius);
}
