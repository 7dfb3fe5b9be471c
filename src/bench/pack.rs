//! `ballast bench pack`: generate a Gaussian pack (mean diameter 0.584 mm, std 10 %, cut-off
//! 0.75–1.25 of the mean), expand it to porosity 0.38 in a slot between two walls (periodic
//! along x and y), then servo both walls to 6.48 MPa (940 psi) with Hertz-Mindlin contacts of
//! the Asgian et al. (1995) grains (E = 24.1 GPa, ν = 0.2, φ = 35°), timing each stage.

use crate::cli::CliError;
use crate::core::generate::{ExpandSpec, GenerateSpec, RadiusLaw};
use crate::core::measure::Region;
use crate::core::{
    vec3, Condition, LawKind, Material, Real, ServoTarget, SolveCriteria, Wall, WallShape, World,
};
use std::time::Instant;

/// Options of `ballast bench pack`.
#[derive(Clone, Debug)]
pub struct PackOptions {
    /// Number of balls.
    pub n: usize,
    /// Target porosity of the expansion.
    pub porosity: Real,
    /// Closure stress of the servo stage, Pa (0: skip the stage).
    pub stress: Real,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Model seed.
    pub seed: u64,
    /// Most steps of the servo stage.
    pub servo_cycles: u64,
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions {
            n: 100_000,
            porosity: 0.38,
            stress: 940.0 * 6894.757,
            threads: 0,
            seed: 1,
            servo_cycles: 200_000,
        }
    }
}

/// Parse `--n N --porosity P --stress S --threads T --seed S --servo-cycles N`.
pub fn parse_pack_args(args: &[String]) -> Result<PackOptions, crate::cli::CliError> {
    let a = super::Args::parse(
        args,
        &[
            "--n",
            "--porosity",
            "--stress",
            "--threads",
            "--seed",
            "--servo-cycles",
        ],
    )?;
    let mut o = PackOptions::default();
    a.set("--n", &mut o.n)?;
    a.set("--porosity", &mut o.porosity)?;
    a.set("--stress", &mut o.stress)?;
    a.set("--threads", &mut o.threads)?;
    a.set("--seed", &mut o.seed)?;
    a.set("--servo-cycles", &mut o.servo_cycles)?;
    if o.n == 0
        || !(o.porosity > 0.0 && o.porosity < 1.0)
        || o.stress.is_nan()
        || o.stress < 0.0
        || o.servo_cycles == 0
    {
        return Err(crate::cli::CliError::Usage(
            "--n and --servo-cycles must be >= 1, --porosity in (0, 1), --stress >= 0".into(),
        ));
    }
    Ok(o)
}

/// What the benchmark measured.
#[derive(Clone, Debug)]
pub struct PackResult {
    /// Balls placed.
    pub balls: usize,
    /// Seconds to generate.
    pub generate_s: f64,
    /// Seconds to expand, and the steps.
    pub expand_s: f64,
    /// Relaxation steps of the expansion.
    pub expand_steps: u64,
    /// Porosity after expansion.
    pub porosity: Real,
    /// Seconds of the servo stage.
    pub servo_s: f64,
    /// Steps of the servo stage.
    pub servo_steps: u64,
    /// Top and bottom wall stress at the end, Pa.
    pub stress: (Real, Real),
}

/// Run the workload, printing one line per stage.
pub fn run_pack(o: &PackOptions) -> Result<PackResult, CliError> {
    let r = 0.292e-3;
    let cv = 0.1;
    let p = o.porosity;
    // A slot 2:2:1 (x:y:z) holding n balls at the target porosity.
    let v1 = 4.0 / 3.0 * std::f64::consts::PI * r * r * r * (1.0 + 3.0 * cv * cv);
    let vol = o.n as Real * v1 / (1.0 - p);
    let h = (vol / 4.0).cbrt();
    let l = 2.0 * h;
    let mut w = World::new();
    w.set_threads(o.threads).map_err(|e| e.to_string())?;
    w.set_seed(o.seed);
    w.set_domain(
        vec3(0.0, 0.0, -2.0 * r),
        vec3(l, l, h + 2.0 * r),
        [Condition::Periodic, Condition::Periodic, Condition::Stop],
    )
    .map_err(|e| e.to_string())?;
    w.add_wall(Wall::new(
        "bottom",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .map_err(|e| e.to_string())?;
    w.add_wall(Wall::new(
        "top",
        WallShape::Plane,
        vec3(0.0, 0.0, h),
        vec3(0.0, 0.0, -1.0),
    ))
    .map_err(|e| e.to_string())?;
    // Genesis: frictionless linear contacts (ks = 0) of about the stiffness of the Hertz
    // contacts at closure.
    let genesis = Material {
        kn: 5e5,
        ks: 0.0,
        friction: 0.0,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, genesis, None)
        .map_err(|e| e.to_string())?;
    println!(
        "bench pack: {} balls, mean diameter {:.3} mm (std 10 %, cut-off 0.75-1.25), slot {:.2} x {:.2} x {:.2} mm, threads {}",
        o.n,
        2e3 * r,
        l * 1e3,
        l * 1e3,
        h * 1e3,
        if o.threads == 0 { "all".to_string() } else { o.threads.to_string() }
    );

    // Generate at a loose solid fraction of 0.25 (radii scaled down), then expand; as in the
    // stdlib `packing` module, well below the random-sequential limit so that every ball is
    // placed (a missing ball would be made up by larger radii).
    let s = (0.25 / (1.0 - p)).cbrt();
    let law = RadiusLaw::gauss(s * r * (1.0 - cv), s * r * (1.0 + cv), Some((0.75, 1.25)))
        .map_err(|e| e.to_string())?;
    let t = Instant::now();
    let mut gen = GenerateSpec::new(o.n, law, vec3(0.0, 0.0, 0.0), vec3(l, l, h));
    gen.tries = Some(1000 * o.n as u64 + 20_000);
    let rep = w.generate(&gen).map_err(|e| e.to_string())?;
    let generate_s = t.elapsed().as_secs_f64();
    println!("generate: {} ({generate_s:.2} s)", rep.message());

    let mut spec = ExpandSpec::new(p);
    spec.bounds = Some((vec3(0.0, 0.0, 0.0), vec3(l, l, h)));
    let t = Instant::now();
    let e = w.expand(&spec).map_err(|e| e.to_string())?;
    let expand_s = t.elapsed().as_secs_f64();
    let porosity = w
        .porosity(&Region::Box {
            lo: vec3(0.0, 0.0, 0.0),
            hi: vec3(l, l, h),
        })
        .map_err(|e| e.to_string())?;
    let mean_r = w.balls().radius.iter().sum::<Real>() / w.balls().len() as Real;
    println!(
        "expand: {} ({expand_s:.2} s, {:.1} ms/step); mean radius {:.4} mm",
        e.message(),
        1e3 * expand_s / e.steps.max(1) as f64,
        mean_r * 1e3
    );

    let (mut servo_s, mut servo_steps, mut stress) = (0.0, 0, (0.0, 0.0));
    if o.stress > 0.0 {
        let (e_mod, nu) = (24.1e9, 0.2);
        let hertz = Material {
            shear_modulus: e_mod / (2.0 * (1.0 + nu)),
            poisson: nu,
            friction: 35f64.to_radians().tan(),
            ..Material::default()
        };
        w.set_contact_model(LawKind::Hertz, hertz, None)
            .map_err(|e| e.to_string())?;
        for i in 0..w.balls().len() {
            w.set_local_damping(i, 0.7).map_err(|e| e.to_string())?;
        }
        let (top, bottom) = (1, 0);
        for k in [top, bottom] {
            w.set_servo(k, ServoTarget::Stress(o.stress), 0.5, 0.5)
                .map_err(|e| e.to_string())?;
        }
        let t = Instant::now();
        let rep = w
            .solve(
                &SolveCriteria {
                    ratio: Some(1e-3),
                    servo: Some(0.01),
                    cycles: Some(o.servo_cycles),
                    time: None,
                },
                |_| false,
            )
            .map_err(|e| e.to_string())?;
        servo_s = t.elapsed().as_secs_f64();
        servo_steps = rep.steps;
        stress = (
            w.wall_stress(top).unwrap_or(0.0),
            w.wall_stress(bottom).unwrap_or(0.0),
        );
        println!(
            "servo: {} ({servo_s:.2} s, {:.1} ms/step); top {:.4} MPa, bottom {:.4} MPa, gap {:.3} mm",
            rep.message(),
            1e3 * servo_s / rep.steps.max(1) as f64,
            stress.0 / 1e6,
            stress.1 / 1e6,
            (w.walls()[top].point.z - w.walls()[bottom].point.z) * 1e3
        );
    }
    Ok(PackResult {
        balls: rep.placed,
        generate_s,
        expand_s,
        expand_steps: e.steps,
        porosity,
        servo_s,
        servo_steps,
        stress,
    })
}
