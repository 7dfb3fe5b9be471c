//! `ball generate` / `ball distribute`: radius laws, reproducibility, cell-grid overlap test,
//! bad input.
use ballast::core::generate::{DistributeSpec, GenerateSpec, RadiusLaw, RelaxSpec};
use ballast::core::measure::Region;
use ballast::core::*;

fn moments(r: &[f64]) -> (f64, f64) {
    let n = r.len() as f64;
    let mean = r.iter().sum::<f64>() / n;
    let var = r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Standard deviation of a normal law truncated to mean ± k σ, in units of σ.
fn truncated_std(k: f64) -> f64 {
    let phi = (-0.5 * k * k).exp() / (2.0 * std::f64::consts::PI).sqrt();
    // P(|Z| < k) by numerical integration (Simpson), precise enough here.
    let m = 2000;
    let h = k / m as f64;
    let mut s = 0.0;
    for i in 0..=m {
        let x = i as f64 * h;
        let w = if i == 0 || i == m {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += w * (-0.5 * x * x).exp();
    }
    let p = 2.0 * s * h / 3.0 / (2.0 * std::f64::consts::PI).sqrt();
    (1.0 - 2.0 * k * phi / p).sqrt()
}

fn gauss_pack(seed: u64, mean: f64, std: f64, cutoff: (f64, f64)) -> World {
    let mut w = World::new();
    w.set_seed(seed);
    let side = 60.0 * mean; // solid fraction about 0.19 for 10,000 balls
    let law = RadiusLaw::gauss(mean - std, mean + std, Some(cutoff)).unwrap();
    let spec = GenerateSpec::new(10_000, law, vec3(0.0, 0.0, 0.0), vec3(side, side, side));
    let rep = w.generate(&spec).unwrap();
    assert_eq!(rep.placed, 10_000, "{}", rep.message());
    assert!(!rep.short());
    w
}

#[test]
fn gaussian_radii_match_the_request_and_the_cutoff() {
    let mean = 1e-3;
    // std 5 % of the mean, cut-off 0.75–1.25 (5 σ): the truncation is negligible, so the
    // sample must match the requested mean and standard deviation.
    let std = 0.05 * mean;
    let w = gauss_pack(11, mean, std, (0.75, 1.25));
    let (m, s) = moments(&w.balls().radius);
    println!("requested mean {mean:.4e} std {std:.4e}; got mean {m:.4e} std {s:.4e}");
    assert!((m / mean - 1.0).abs() < 0.02, "mean {m}");
    assert!((s / std - 1.0).abs() < 0.02, "std {s}");
    assert!(w
        .balls()
        .radius
        .iter()
        .all(|&r| r >= 0.75 * mean && r <= 1.25 * mean));

    // std 10 % with Canon et al.'s 0.75–1.25 cut-off (±2.5 σ): radii are redrawn, not clamped,
    // so they follow the truncated normal law, whose std is 0.9546 σ.
    let std = 0.1 * mean;
    let w = gauss_pack(12, mean, std, (0.75, 1.25));
    let (m, s) = moments(&w.balls().radius);
    let expect = truncated_std(2.5) * std;
    println!("std 10 %: got mean {m:.4e} std {s:.4e}, truncated-normal std {expect:.4e}");
    assert!((m / mean - 1.0).abs() < 0.02, "mean {m}");
    assert!((s / expect - 1.0).abs() < 0.02, "std {s} vs {expect}");
    let inside = w
        .balls()
        .radius
        .iter()
        .all(|&r| r >= 0.75 * mean && r <= 1.25 * mean);
    assert!(inside);
    // No pile-up at the bounds (clamping would put ~1.2 % of the radii exactly there).
    let at_bounds = w
        .balls()
        .radius
        .iter()
        .filter(|&&r| r == 0.75 * mean || r == 1.25 * mean)
        .count();
    assert_eq!(at_bounds, 0);
}

#[test]
fn same_seed_same_pack_bit_for_bit_other_seed_independent() {
    let mean = 1e-3;
    let a = gauss_pack(42, mean, 0.1 * mean, (0.75, 1.25));
    let b = gauss_pack(42, mean, 0.1 * mean, (0.75, 1.25));
    assert_eq!(a.balls().len(), b.balls().len());
    for i in 0..a.balls().len() {
        assert_eq!(a.balls().radius[i].to_bits(), b.balls().radius[i].to_bits());
        for k in 0..3 {
            assert_eq!(a.balls().pos[i][k].to_bits(), b.balls().pos[i][k].to_bits());
        }
    }
    // Another seed: a different realisation, with no correlation between the radius sequences.
    let c = gauss_pack(43, mean, 0.1 * mean, (0.75, 1.25));
    let same = (0..a.balls().len())
        .filter(|&i| a.balls().radius[i] == c.balls().radius[i])
        .count();
    assert_eq!(same, 0);
    let (ra, rc) = (&a.balls().radius, &c.balls().radius);
    let (ma, _) = moments(ra);
    let (mc, _) = moments(rc);
    let cov: f64 = ra
        .iter()
        .zip(rc)
        .map(|(x, y)| (x - ma) * (y - mc))
        .sum::<f64>();
    let corr = cov
        / (ra.iter().map(|x| (x - ma).powi(2)).sum::<f64>()
            * rc.iter().map(|y| (y - mc).powi(2)).sum::<f64>())
        .sqrt();
    println!("correlation of radii between seeds 42 and 43: {corr:.4}");
    assert!(corr.abs() < 0.05, "{corr}");
    // The generator state is part of the model: the next draw continues the stream.
    assert_eq!(a.rng(), b.rng());
}

#[test]
fn no_overlaps_and_inside_the_box() {
    let mean = 1e-3;
    let w = gauss_pack(5, mean, 0.1 * mean, (0.75, 1.25));
    let side = 60.0 * mean;
    let b = w.balls();
    for i in 0..b.len() {
        for k in 0..3 {
            assert!(b.pos[i][k] - b.radius[i] >= 0.0 && b.pos[i][k] + b.radius[i] <= side);
        }
    }
    // Brute force over all pairs (50 M pair checks: fast enough optimised).
    let mut min_gap = f64::INFINITY;
    for i in 0..b.len() {
        for j in i + 1..b.len() {
            let gap = (b.pos[i] - b.pos[j]).norm() - b.radius[i] - b.radius[j];
            min_gap = min_gap.min(gap);
        }
    }
    assert!(min_gap >= 0.0, "overlap {min_gap}");
}

#[test]
fn periodic_box_overlaps_tested_across_the_boundary() {
    let r = 1e-3;
    let mut w = World::new();
    let l = 20.0 * r;
    w.set_domain(vec3(0.0, 0.0, 0.0), vec3(l, l, l), [Condition::Periodic; 3])
        .unwrap();
    w.set_seed(1);
    let spec = GenerateSpec {
        bounds: None,
        ..GenerateSpec::new(
            450,
            RadiusLaw::uniform(r, r).unwrap(),
            Vec3::zeros(),
            Vec3::zeros(),
        )
    };
    let rep = w.generate(&spec).unwrap();
    assert_eq!(rep.placed, 450, "{}", rep.message());
    let b = w.balls();
    let per = w.domain().periodic_lengths();
    let mut crossing = 0;
    for i in 0..b.len() {
        if (0..3).any(|k| b.pos[i][k] < r || b.pos[i][k] > l - r) {
            crossing += 1;
        }
        for j in i + 1..b.len() {
            let d = w.domain().separation(&b.pos[i], &b.pos[j], &per);
            assert!(
                d.norm() >= 2.0 * r,
                "balls {i} and {j} overlap across the boundary"
            );
        }
    }
    // Balls straddle the periodic faces (no margin on a periodic axis the box spans).
    assert!(crossing > 50, "{crossing}");
    let n = w
        .porosity(&Region::Box {
            lo: w.domain().lo,
            hi: w.domain().hi,
        })
        .unwrap();
    let expect = 1.0 - 450.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / l.powi(3);
    assert!((n - expect).abs() < 1e-12, "{n} vs {expect}");
}

#[test]
fn fewer_than_asked_is_reported() {
    let r = 1e-3;
    let mut w = World::new();
    let side = 6.0 * r;
    let mut spec = GenerateSpec::new(
        200,
        RadiusLaw::uniform(r, r).unwrap(),
        Vec3::zeros(),
        vec3(side, side, side),
    );
    spec.tries = Some(5_000);
    let rep = w.generate(&spec).unwrap();
    println!("{}", rep.message());
    assert!(rep.short());
    assert!(rep.placed < 60 && rep.placed > 5, "{}", rep.placed);
    assert_eq!(rep.attempts, 5_000);
    assert!(rep.message().starts_with("warning: placed"));
    assert_eq!(w.balls().len(), rep.placed);
}

#[test]
fn existing_balls_are_avoided() {
    let r = 1e-3;
    let mut w = World::new();
    w.add_ball(vec3(8.0 * r, 8.0 * r, 8.0 * r), 4.0 * r, 2650.0, 0)
        .unwrap();
    let spec = GenerateSpec::new(
        300,
        RadiusLaw::uniform(0.5 * r, r).unwrap(),
        Vec3::zeros(),
        vec3(16.0 * r, 16.0 * r, 16.0 * r),
    );
    let rep = w.generate(&spec).unwrap();
    assert_eq!(rep.placed, 300, "{}", rep.message());
    for i in 1..w.balls().len() {
        let gap = (w.balls().pos[i] - w.balls().pos[0]).norm() - w.balls().radius[i] - 4.0 * r;
        assert!(gap >= 0.0);
    }
}

#[test]
fn bad_input_is_a_clear_error_and_changes_nothing() {
    let r = 1e-3;
    let mut w = World::new();
    w.set_seed(9);
    w.add_ball(vec3(0.0, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let rng0 = w.rng().clone();
    let law = RadiusLaw::uniform(r, r).unwrap();
    // A box smaller than a ball.
    let e = w
        .generate(&GenerateSpec::new(
            10,
            law.clone(),
            Vec3::zeros(),
            vec3(1.5 * r, 10.0 * r, 10.0 * r),
        ))
        .unwrap_err();
    println!("{e}");
    assert!(e.to_string().contains("smaller than a ball"), "{e}");
    // Inverted box, zero balls, bad radii.
    assert!(w
        .generate(&GenerateSpec::new(
            10,
            law.clone(),
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 1.0, 1.0)
        ))
        .is_err());
    assert!(w
        .generate(&GenerateSpec::new(
            0,
            law.clone(),
            Vec3::zeros(),
            vec3(1.0, 1.0, 1.0)
        ))
        .is_err());
    assert!(RadiusLaw::uniform(-r, r).is_err());
    assert!(RadiusLaw::gauss(2.0 * r, r, None).is_err());
    // No box and no domain.
    let mut spec = GenerateSpec::new(10, law.clone(), Vec3::zeros(), Vec3::zeros());
    spec.bounds = None;
    assert!(w
        .generate(&spec)
        .unwrap_err()
        .to_string()
        .contains("domain"));
    // Porosity outside (0, 1).
    for p in [0.0, 1.0, -0.2, 1.5, f64::NAN] {
        let d = DistributeSpec {
            porosity: p,
            radius: law.clone(),
            bounds: Some((Vec3::zeros(), vec3(0.01, 0.01, 0.01))),
            group: None,
            density: 2650.0,
            seed: None,
            relax: None,
        };
        let e = w.distribute(&d).unwrap_err();
        assert!(e.to_string().contains("porosity"), "{e}");
        let e = w
            .expand(&ballast::core::generate::ExpandSpec::new(p))
            .unwrap_err();
        assert!(e.to_string().contains("porosity"), "{e}");
    }
    assert_eq!(w.balls().len(), 1);
    assert_eq!(w.rng(), &rng0);
}

#[test]
fn distribute_reaches_the_nominal_porosity_then_relaxes() {
    let r = 1e-3;
    let mut w = World::new();
    let l = 14.0 * r;
    w.set_domain(vec3(0.0, 0.0, 0.0), vec3(l, l, l), [Condition::Periodic; 3])
        .unwrap();
    w.set_seed(3);
    // Frictionless (ks = 0; friction 0 alone would mean no slip limit).
    let mat = Material {
        kn: 1e4,
        ks: 0.0,
        friction: 0.0,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let spec = DistributeSpec {
        porosity: 0.40,
        radius: RadiusLaw::gauss(0.9 * r, 1.1 * r, Some((0.75, 1.25))).unwrap(),
        bounds: None,
        group: None,
        density: 2650.0,
        seed: None,
        relax: Some(RelaxSpec {
            max_steps: 20_000,
            overlap: 0.002,
            ..RelaxSpec::default()
        }),
    };
    let rep = w.distribute(&spec).unwrap();
    let relax = rep.relax.clone().unwrap();
    println!(
        "distribute: {} balls, nominal porosity {:.4}, measured {:.4} after {} relaxation steps (mean overlap {:.2e}, max {:.2e})",
        rep.placed, rep.nominal_porosity, rep.porosity, relax.steps, relax.overlap, relax.max_overlap
    );
    assert!((rep.nominal_porosity - 0.40).abs() < 0.002);
    assert!(relax.converged);
    // Relaxed: overlaps small, so the measured porosity is close to the nominal one.
    assert!((rep.porosity - rep.nominal_porosity).abs() < 0.005);
    // Damping restored.
    assert!(w.balls().damp.iter().all(|&d| d == 0.0));
}

/// A generate whose memory estimate exceeds what the process may allocate (here an address
/// space capped at 3 GB with `ulimit -v`) is refused up front with the estimate, and changes
/// nothing: the balls made before are all there, the random sequence is untouched, and the
/// run goes on. Nothing near the estimate is allocated.
#[cfg(target_os = "linux")]
#[test]
fn generate_beyond_memory_is_refused_with_the_estimate() {
    let d = std::env::temp_dir().join(format!("ballast-gen-mem-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    // One more ball, from the random sequence as the refused generate left it.
    let next = "ball generate number 1 radius 0.001 box 0 0.1 0 0.1 0 0.1\ndefine\n  print(`balls ${ball_count()} ${positions()[100]}`);\nend\n";
    std::fs::write(
        d.join("big.dem"),
        "model seed 3\nball generate number 100 radius 0.001 box 0 0.1 0 0.1 0 0.1\n\
         define\n  try { command(\"ball generate number 20000000 radius 0.001 box 0 1 0 1 0 1\"); }\n\
           catch (e) { print(`refused: ${e}`); }\nend\n{NEXT}"
            .replace("{NEXT}", next),
    )
    .unwrap();
    std::fs::write(
        d.join("small.dem"),
        "model seed 3\nball generate number 100 radius 0.001 box 0 0.1 0 0.1 0 0.1\n{NEXT}"
            .replace("{NEXT}", next),
    )
    .unwrap();
    let run = |file: &str| {
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v 3000000 && exec \"{}\" run {file}",
                env!("CARGO_BIN_EXE_ballast")
            ))
            .current_dir(&d)
            .env("BALLAST_PROGRESS", "off")
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{file}: {out}\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        out
    };
    let out = run("big.dem");
    let refused = out
        .lines()
        .find(|l| l.starts_with("refused: "))
        .unwrap_or_else(|| panic!("{out}"));
    // 20e6 balls at 564 bytes each.
    assert!(
        refused.contains("generating 20000000 balls needs about 11.3 GB of memory, but only"),
        "{refused}"
    );
    assert!(
        refused.contains("(the address-space limit (ulimit -v))"),
        "{refused}"
    );
    let last = |o: &str| o.lines().last().unwrap_or_default().to_string();
    assert_eq!(
        last(&out),
        last(&run("small.dem")),
        "the refused generate changed the model"
    );
    assert!(last(&out).starts_with("balls 101 "), "{out}");
}
