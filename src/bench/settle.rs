//! `ballast bench settle`: the settle-N workload, and a LAMMPS data-file writer so the same
//! settled bed can be stepped by LAMMPS side by side.

use crate::cli::CliError;
use crate::core::contact::damping_ratio_for_restitution;
use crate::core::{vec3, LawKind, Material, Real, Timestep, Wall, WallShape, World};
use std::io::Write;
use std::time::Instant;

/// Options of `ballast bench settle`.
#[derive(Clone, Debug)]
pub struct SettleOptions {
    /// Number of spheres.
    pub n: usize,
    /// Settling steps before the timed phase.
    pub settle_steps: u64,
    /// Timed steps on the settled bed.
    pub steps: u64,
    /// Thread counts to time the settled bed with (the settling uses the first).
    pub threads: Vec<usize>,
    /// Seed of the lattice jitter and initial velocities.
    pub seed: u64,
    /// Write the settled bed as a LAMMPS data file here.
    pub lammps_data: Option<String>,
    /// Start from this LAMMPS data file (a settled bed) instead of settling.
    pub bed: Option<String>,
    /// Verlet skin as a fraction of the mean diameter (`None`: the model default).
    pub skin: Option<Real>,
    /// Replicate the settled bed K × K side by side before timing (N → K² N, L → K L): how
    /// large settled beds are made without settling 1e6 spheres.
    pub tile: usize,
    /// Rolling friction μ_r of the spheres (`None`: no rolling resistance), EPSD2 model.
    pub rolling_friction: Option<Real>,
    /// The contact law: linear (kn = [`KN`]) or Hertz–Mindlin ([`HERTZ_G`], [`HERTZ_NU`]).
    pub law: LawKind,
    /// Store the balls in Morton order of a grid of one diameter before timing (see
    /// [`morton_order`]) instead of the bed's own order.
    pub morton: bool,
}

impl Default for SettleOptions {
    fn default() -> Self {
        SettleOptions {
            n: 10_000,
            settle_steps: 100_000,
            steps: 2_000,
            threads: vec![1],
            seed: 1,
            lammps_data: None,
            bed: None,
            skin: None,
            tile: 1,
            rolling_friction: None,
            law: LawKind::Linear,
            morton: false,
        }
    }
}

/// Diameter of the settle workload's spheres, m.
pub const D: Real = 1e-3;
/// Density, kg/m³.
pub const RHO: Real = 2650.0;
/// Linear normal stiffness, N/m.
pub const KN: Real = 1e4;
/// Fixed timestep, s (0.1 √(m/kn)).
pub const DT: Real = 1.178e-6;
/// Shear modulus of the Hertz variant's spheres, Pa (E = 5 GPa with ν = 0.3): chosen so that the
/// tangent normal stiffness 2 E* √(R* u) at the settled bed's overlaps (~1e-8 m) is about
/// [`KN`], so the same [`DT`] holds.
pub const HERTZ_G: Real = 5e9 / 2.6;
/// Poisson's ratio of the Hertz variant.
pub const HERTZ_NU: Real = 0.3;

/// The settle workload's material for `law`: friction 0.5, normal dashpot for restitution 0.5.
pub fn settle_material(law: LawKind) -> Result<Material, CliError> {
    let beta = damping_ratio_for_restitution(law, 0.5).map_err(|e| e.to_string())?;
    let elastic = match law {
        LawKind::Linear => Material {
            kn: KN,
            ks: 2.0 / 7.0 * KN,
            ..Material::default()
        },
        LawKind::Hertz => Material {
            shear_modulus: HERTZ_G,
            poisson: HERTZ_NU,
            ..Material::default()
        },
        other => {
            return Err(CliError::Failed(format!(
                "--law: the settle workload has linear and hertz, not {}",
                other.name()
            )))
        }
    };
    Ok(Material {
        friction: 0.5,
        damp_normal: beta,
        ..elastic
    })
}

/// Side of the square box for `n` spheres, m: 20 d √(n / 10,000).
pub fn box_side(n: usize) -> Real {
    20.0 * D * (n as Real / 10_000.0).sqrt()
}

/// Build the settle-N model: lattice of spacing 1.1 d, jitter ±0.045 d, small velocities.
pub fn settle_world(n: usize, seed: u64) -> World {
    let mut w = World::new();
    w.set_seed(seed);
    let l = box_side(n);
    w.reserve_balls(n);
    let mat = settle_material(LawKind::Linear).expect("valid material");
    w.set_contact_model(LawKind::Linear, mat, None)
        .expect("valid material");
    w.set_gravity(vec3(0.0, 0.0, -9.81)).expect("finite");
    w.set_timestep(Timestep::Fixed(DT)).expect("positive");
    for (name, p, nrm) in [
        ("xmin", vec3(0.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
        ("xmax", vec3(l, 0.0, 0.0), vec3(-1.0, 0.0, 0.0)),
        ("ymin", vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)),
        ("ymax", vec3(0.0, l, 0.0), vec3(0.0, -1.0, 0.0)),
        ("floor", vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
    ] {
        w.add_wall(Wall::new(name, WallShape::Plane, p, nrm))
            .expect("unique wall");
    }
    let a = 1.1 * D;
    let per_row = ((l - D) / a).floor() as usize + 1;
    let mut placed = 0;
    'fill: for kz in 0.. {
        for ky in 0..per_row {
            for kx in 0..per_row {
                if placed == n {
                    break 'fill;
                }
                let mut j = || w.random_range(-0.045, 0.045) * D;
                let x = 0.5 * D + 0.05 * D + kx as Real * a + j();
                let y = 0.5 * D + 0.05 * D + ky as Real * a + j();
                let z = 0.5 * D + 0.05 * D + kz as Real * a + j();
                let id = w
                    .add_ball(vec3(x, y, z), 0.5 * D, RHO, 0)
                    .expect("valid ball");
                let i = w.balls().index(id).expect("just added");
                let v = vec3(
                    w.random_range(-1.0, 1.0),
                    w.random_range(-1.0, 1.0),
                    w.random_range(-1.0, 1.0),
                ) * 0.01;
                w.balls_mut().vel_mut()[i] = v;
                placed += 1;
            }
        }
    }
    w
}

/// Write the balls as a LAMMPS `atom_style sphere` data file (SI units).
pub fn write_lammps_data(w: &World, path: &str) -> std::io::Result<()> {
    let l = box_side(w.balls().len());
    let zmax = w.balls().pos.iter().map(|p| p.z).fold(0.0, Real::max) + 10.0 * D;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "ballast settled bed, {} spheres\n", w.balls().len())?;
    writeln!(f, "{} atoms\n1 atom types\n", w.balls().len())?;
    writeln!(
        f,
        "0 {l:.17e} xlo xhi\n0 {l:.17e} ylo yhi\n0 {zmax:.17e} zlo zhi\n"
    )?;
    writeln!(f, "Atoms # sphere\n")?;
    for i in 0..w.balls().len() {
        let p = w.balls().pos[i];
        let d = 2.0 * w.balls().radius[i];
        writeln!(
            f,
            "{} 1 {d:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            w.balls().density(i),
            p.x,
            p.y,
            p.z
        )?;
    }
    writeln!(f, "\nVelocities\n")?;
    for i in 0..w.balls().len() {
        let (v, s) = (w.balls().vel[i], w.balls().spin[i]);
        writeln!(
            f,
            "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            v.x,
            v.y,
            v.z,
            s.x,
            s.y,
            s.z
        )?;
    }
    Ok(())
}

/// Replace the balls of a settle world by those of a LAMMPS `atom_style sphere` data file
/// (positions, diameters, densities, velocities, spins), as written by [`write_lammps_data`].
pub fn read_lammps_data(path: &str) -> Result<World, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| CliError::Io(format!("{path}: {e}")))?;
    let mut atoms: Vec<(usize, [f64; 5])> = Vec::new();
    let mut vels: std::collections::HashMap<usize, [f64; 6]> = Default::default();
    let mut section = "";
    for (ln, line) in text.lines().enumerate() {
        let t = line.split('#').next().unwrap_or("").trim();
        if t.is_empty() {
            continue;
        }
        if t == "Atoms" || t == "Velocities" {
            section = if t == "Atoms" { "atoms" } else { "vel" };
            continue;
        }
        let nums: Result<Vec<f64>, _> = t.split_whitespace().map(str::parse::<f64>).collect();
        let Ok(nums) = nums else {
            if section.is_empty() {
                continue;
            }
            return Err(CliError::Failed(format!(
                "{path}:{}: expected numbers",
                ln + 1
            )));
        };
        match section {
            "atoms" if nums.len() >= 7 => atoms.push((
                nums[0] as usize,
                [nums[2], nums[3], nums[4], nums[5], nums[6]],
            )),
            "vel" if nums.len() >= 7 => {
                vels.insert(
                    nums[0] as usize,
                    [nums[1], nums[2], nums[3], nums[4], nums[5], nums[6]],
                );
            }
            "" => {}
            _ => return Err(CliError::Failed(format!("{path}:{}: short line", ln + 1))),
        }
    }
    atoms.sort_by_key(|a| a.0);
    drop(text);
    let mut w = settle_world(0, 1);
    w.reserve_balls(atoms.len());
    for (id, [d, rho, x, y, z]) in &atoms {
        let bid = w
            .add_ball(vec3(*x, *y, *z), 0.5 * d, *rho, 0)
            .map_err(|e| e.to_string())?;
        let i = w.balls().index(bid).expect("just added");
        if let Some(v) = vels.get(id) {
            w.balls_mut().vel_mut()[i] = vec3(v[0], v[1], v[2]);
            w.balls_mut().spin_mut()[i] = vec3(v[3], v[4], v[5]);
        }
    }
    // The walls of settle_world(0) sit at x, y = 0 and 0; move the far ones to the bed's side.
    let l = box_side(atoms.len());
    for name in ["xmax", "ymax"] {
        let k = w.wall_index(name).expect("settle walls");
        let p = if name == "xmax" {
            vec3(l, 0.0, 0.0)
        } else {
            vec3(0.0, l, 0.0)
        };
        w.set_wall_position(k, p).expect("finite");
    }
    Ok(w)
}

/// Replicate a settle bed `k × k` times in x and y, moving the far walls to the new sides.
pub fn tile_bed(w: &mut World, k: usize) -> Result<(), crate::core::CoreError> {
    let n0 = w.balls().len();
    let l0 = box_side(n0);
    w.reserve_balls(n0 * (k * k - 1));
    for tx in 0..k {
        for ty in 0..k {
            if tx == 0 && ty == 0 {
                continue;
            }
            let shift = vec3(tx as Real * l0, ty as Real * l0, 0.0);
            for i in 0..n0 {
                let id = w.add_ball(
                    w.balls().pos[i] + shift,
                    w.balls().radius[i],
                    w.balls().density(i),
                    0,
                )?;
                let j = w.balls().index(id).expect("just added");
                w.balls_mut().vel_mut()[j] = w.balls().vel[i];
                w.balls_mut().spin_mut()[j] = w.balls().spin[i];
            }
        }
    }
    let l = k as Real * l0;
    for (name, p) in [("xmax", vec3(l, 0.0, 0.0)), ("ymax", vec3(0.0, l, 0.0))] {
        let i = w.wall_index(name).expect("settle walls");
        w.set_wall_position(i, p)?;
    }
    Ok(())
}

/// Store the bed's balls in Morton (Z) order of a grid of cells one largest diameter wide:
/// neighbours then sit close together in memory and most pairs fall inside one chunk of the
/// pair lists. The balls are deleted and added again in that order (new ids, no contact
/// history: the next step starts the contacts afresh), with their velocities and spins.
pub fn morton_order(w: &mut World) -> Result<(), crate::core::CoreError> {
    let n = w.balls().len();
    if n == 0 {
        return Ok(());
    }
    let cell = 2.0 * w.balls().radius.iter().copied().fold(0.0, Real::max);
    let lo = w
        .balls()
        .pos
        .iter()
        .fold(vec3(Real::MAX, Real::MAX, Real::MAX), |m, p| m.inf(p));
    // Spread the low 21 bits of x to every third bit.
    fn spread(x: u64) -> u64 {
        let mut x = x & 0x1f_ffff;
        x = (x | x << 32) & 0x001f_0000_0000_ffff;
        x = (x | x << 16) & 0x001f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        (x | x << 2) & 0x1249_2492_4924_9249
    }
    let key = |i: usize| {
        let c = (w.balls().pos[i] - lo) / cell;
        spread(c.x as u64) | spread(c.y as u64) << 1 | spread(c.z as u64) << 2
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| (key(i), i));
    let balls: Vec<_> = order
        .iter()
        .map(|&i| {
            let b = &w.balls();
            (b.pos[i], b.radius[i], b.density(i), b.vel[i], b.spin[i])
        })
        .collect();
    w.delete_balls(&(0..n).collect::<Vec<_>>());
    for (pos, r, rho, vel, spin) in balls {
        let id = w.add_ball(pos, r, rho, 0)?;
        let j = w.balls().index(id).expect("just added");
        w.balls_mut().vel_mut()[j] = vel;
        w.balls_mut().spin_mut()[j] = spin;
    }
    Ok(())
}

/// Measured figures of one timed run.
#[derive(Clone, Debug)]
pub struct Timing {
    /// Threads used.
    pub threads: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Particle-steps per second.
    pub rate: f64,
    /// Seconds in neighbour rebuilds, force pass, integration.
    pub stages: [f64; 3],
    /// Neighbour rebuilds during the run.
    pub rebuilds: u64,
}

/// Step `w` for `steps` steps and time it.
pub fn time_steps(w: &mut World, steps: u64) -> Result<Timing, crate::core::CoreError> {
    let before = w.stage_seconds();
    let rebuilds = w.neighbors().rebuilds;
    let t0 = Instant::now();
    w.cycle(steps, |_| false)?;
    let seconds = t0.elapsed().as_secs_f64();
    let after = w.stage_seconds();
    Ok(Timing {
        threads: w.threads(),
        seconds,
        rate: (w.balls().len() as f64 * steps as f64) / seconds,
        stages: [
            after[0] - before[0],
            after[1] - before[1],
            after[2] - before[2],
        ],
        rebuilds: w.neighbors().rebuilds - rebuilds,
    })
}

/// Run `ballast bench settle`; prints its report. `peak_bytes` reads the process's peak heap.
pub fn run_settle(opts: &SettleOptions, peak_bytes: &dyn Fn() -> usize) -> Result<(), CliError> {
    // Count from before the model exists, so the live heap includes all of it.
    super::memory::start_counting();
    let mut w = match &opts.bed {
        Some(path) => read_lammps_data(path)?,
        None => settle_world(opts.n, opts.seed),
    };
    if let Some(skin) = opts.skin {
        w.set_skin_fraction(skin)
            .map_err(|e| format!("--skin: {e}"))?;
    }
    if opts.rolling_friction.is_some() || opts.law != LawKind::Linear {
        let mut mat = settle_material(opts.law)?;
        if let Some(mu_r) = opts.rolling_friction {
            mat.rolling.friction = mu_r;
        }
        w.set_contact_model(opts.law, mat, None)
            .map_err(|e| format!("--law/--rolling-friction: {e}"))?;
    }
    // Peak memory of the model's own run: reading a bed's text is not the model.
    super::memory::reset_peak();
    let n = w.balls().len();
    println!(
        "settle-{n}: box {:.4} m square, d = {D} m, {} law, dt = {DT} s",
        box_side(n),
        match opts.law {
            LawKind::Hertz => format!("hertz (G = {HERTZ_G:.4e} Pa, nu = {HERTZ_NU})"),
            _ => format!("linear (kn = {KN} N/m)"),
        }
    );
    w.set_threads(opts.threads[0]).map_err(|e| e.to_string())?;
    let settle_steps = if opts.bed.is_some() {
        0
    } else {
        opts.settle_steps
    };
    let t = time_steps(&mut w, settle_steps.max(1)).map_err(|e| e.to_string())?;
    let zmax = w
        .balls()
        .pos
        .iter()
        .map(|p| p.z + 0.5 * D)
        .fold(0.0, Real::max);
    println!(
        "settling: {} steps in {:.2} s ({:.3e} particle-steps/s, {} threads, {} rebuilds); \
         bed top {:.1} d, unbalanced ratio {:.2e}, contacts/ball {:.2}",
        settle_steps.max(1),
        t.seconds,
        t.rate,
        t.threads,
        t.rebuilds,
        zmax / D,
        w.unbalanced_ratio(),
        2.0 * w.stats().contacts as f64 / n as f64
    );
    if opts.tile > 1 {
        tile_bed(&mut w, opts.tile).map_err(|e| e.to_string())?;
        let n = w.balls().len();
        println!(
            "tiled {k} x {k}: {n} spheres, box {:.4} m square",
            box_side(n),
            k = opts.tile
        );
    }
    if opts.morton {
        morton_order(&mut w).map_err(|e| e.to_string())?;
        println!("balls stored in Morton order of a grid of one diameter");
    }
    let n = w.balls().len();
    if opts.tile > 1 || opts.morton {
        // The tiled or reordered model is the one measured; building it is not.
        super::memory::reset_peak();
    }
    if let Some(path) = &opts.lammps_data {
        write_lammps_data(&w, path).map_err(|e| format!("{path}: {e}"))?;
        println!("wrote {path}");
    }
    // The thread counts run one after another on the same bed (a clone would inflate the
    // peak memory figure).
    for &threads in &opts.threads {
        w.set_threads(threads).map_err(|e| e.to_string())?;
        let t = time_steps(&mut w, opts.steps).map_err(|e| e.to_string())?;
        let total: f64 = t.stages.iter().sum();
        println!(
            "ballast particle_steps_per_s={:.4e} n={n} steps={} threads={threads} seconds={:.3} \
             rebuild={:.0}% force={:.0}% integrate={:.0}% rebuilds={} us_per_particle_step={:.4}",
            t.rate,
            opts.steps,
            t.seconds,
            100.0 * t.stages[0] / total,
            100.0 * t.stages[1] / total,
            100.0 * t.stages[2] / total,
            t.rebuilds,
            1e6 / t.rate
        );
    }
    let peak = peak_bytes();
    println!(
        "memory: model arrays {:.0} B/particle; peak heap while stepping {:.0} B/particle ({:.1} MB)",
        w.heap_bytes() as f64 / n as f64,
        peak as f64 / n as f64,
        peak as f64 / 1e6
    );
    if let Some(hwm) = vm_hwm() {
        println!(
            "memory: peak resident set {:.0} B/particle ({:.1} MB, includes the binary)",
            hwm as f64 / n as f64,
            hwm as f64 / 1e6
        );
    }
    Ok(())
}

/// Peak resident set size of this process, bytes (Linux).
pub fn vm_hwm() -> Option<usize> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Parse `ballast bench settle` arguments.
pub fn parse_settle_args(args: &[String]) -> Result<SettleOptions, crate::cli::CliError> {
    let a = super::Args::parse(
        args,
        &[
            "--n",
            "--steps",
            "--settle",
            "--threads",
            "--seed",
            "--lammps-data",
            "--bed",
            "--skin",
            "--tile",
            "--rolling-friction",
            "--law",
            "--order",
        ],
    )?;
    let mut o = SettleOptions::default();
    a.set("--n", &mut o.n)?;
    a.set("--steps", &mut o.steps)?;
    let settle_given = a.set("--settle", &mut o.settle_steps)?;
    a.set("--seed", &mut o.seed)?;
    a.threads(&mut o.threads)?;
    o.lammps_data = a.get("--lammps-data")?;
    o.bed = a.get("--bed")?;
    a.set("--tile", &mut o.tile)?;
    o.skin = a.get("--skin")?;
    o.rolling_friction = a.get("--rolling-friction")?;
    if let Some(law) = a.get::<String>("--law")? {
        o.law = match law.as_str() {
            "linear" => LawKind::Linear,
            "hertz" => LawKind::Hertz,
            _ => {
                return Err(crate::cli::CliError::Usage(format!(
                    "--law: expected linear or hertz, got '{law}'"
                )))
            }
        };
    }
    if let Some(order) = a.get::<String>("--order")? {
        o.morton = match order.as_str() {
            "bed" => false,
            "morton" => true,
            _ => {
                return Err(crate::cli::CliError::Usage(format!(
                    "--order: expected bed or morton, got '{order}'"
                )))
            }
        };
    }
    if o.n == 0 || o.tile == 0 {
        return Err(crate::cli::CliError::Usage(
            "--n and --tile must be >= 1".into(),
        ));
    }
    if !settle_given {
        // About 1e5 steps settle the bed at any N (it is ~22 d deep); fewer for quick looks.
        o.settle_steps = 100_000;
    }
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn law_option_picks_hertz_and_refuses_others() {
        assert_eq!(parse_settle_args(&args(&[])).unwrap().law, LawKind::Linear);
        let o = parse_settle_args(&args(&["--law", "hertz"])).unwrap();
        assert_eq!(o.law, LawKind::Hertz);
        let e = parse_settle_args(&args(&["--law", "brittle"])).unwrap_err();
        assert!(matches!(e, crate::cli::CliError::Usage(_)), "{e}");
        assert!(
            e.to_string().contains("--law: expected linear or hertz"),
            "{e}"
        );
        // The Hertz material: G and nu as documented, the dashpot for e = 0.5.
        let m = settle_material(LawKind::Hertz).unwrap();
        assert_eq!(
            (m.shear_modulus, m.poisson, m.friction),
            (HERTZ_G, HERTZ_NU, 0.5)
        );
        let beta = damping_ratio_for_restitution(LawKind::Hertz, 0.5).unwrap();
        // bench/lammps/settled.in uses 0.2330 for its dashpot: keep the two within 1e-3.
        assert!((beta - 0.2330).abs() < 1e-3, "{beta}");
    }

    /// `--order morton` stores the balls in Z order of one-diameter cells: the same balls
    /// (positions, velocities), each cell's balls together, cells in Morton order.
    #[test]
    fn morton_order_keeps_the_balls_and_sorts_the_cells() {
        assert!(!parse_settle_args(&args(&[])).unwrap().morton);
        assert!(
            parse_settle_args(&args(&["--order", "morton"]))
                .unwrap()
                .morton
        );
        let e = parse_settle_args(&args(&["--order", "hilbert"])).unwrap_err();
        assert!(
            e.to_string()
                .contains("--order: expected bed or morton, got 'hilbert'"),
            "{e}"
        );
        let mut w = settle_world(200, 3);
        for i in 0..w.balls().len() {
            w.balls_mut().vel_mut()[i] = vec3(i as Real, 0.0, 0.0);
        }
        let before: Vec<(Vec3Key, Real)> = (0..w.balls().len())
            .map(|i| (key_of(w.balls().pos[i]), w.balls().vel[i].x))
            .collect();
        morton_order(&mut w).unwrap();
        let mut after: Vec<(Vec3Key, Real)> = (0..w.balls().len())
            .map(|i| (key_of(w.balls().pos[i]), w.balls().vel[i].x))
            .collect();
        assert_eq!(after.len(), before.len());
        // Ball 0 is in the lowest cell; the cell index (x, y, z) of each ball, read in storage
        // order, never goes back in Z order: compare the interleaved bits by hand.
        let cell = D;
        let lo = (0..w.balls().len()).fold([Real::MAX; 3], |m, i| {
            let p = w.balls().pos[i];
            [m[0].min(p.x), m[1].min(p.y), m[2].min(p.z)]
        });
        let z = |i: usize| {
            let p = w.balls().pos[i];
            let c = [p.x - lo[0], p.y - lo[1], p.z - lo[2]].map(|v| (v / cell) as u64);
            (0..21).fold(0u64, |k, b| {
                k | ((c[0] >> b) & 1) << (3 * b)
                    | ((c[1] >> b) & 1) << (3 * b + 1)
                    | ((c[2] >> b) & 1) << (3 * b + 2)
            })
        };
        for i in 1..w.balls().len() {
            assert!(z(i - 1) <= z(i), "ball {i} before its predecessor's cell");
        }
        assert!(
            z(0) < z(w.balls().len() - 1),
            "one cell only: the test shows nothing"
        );
        let mut before = before;
        before.sort_by(|a, b| a.partial_cmp(b).unwrap());
        after.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(before, after);
    }

    type Vec3Key = (u64, u64, u64);
    fn key_of(p: crate::core::Vec3) -> Vec3Key {
        (p.x.to_bits(), p.y.to_bits(), p.z.to_bits())
    }
}
