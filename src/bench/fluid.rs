//! `ballast bench fluid`: the extra cost per step of each fluid mode on a pack (targets:
//! gradient mode under 5 % of a step; grid mode, 20³ cells updated every 10 steps, under 25 %).
//!
//! The pack is a settled bed read from a LAMMPS data file (`--bed`, as written by
//! `ballast bench settle --lammps-data FILE`, optionally tiled `--tile K` times K in x and y), or
//! else a simple-cubic column of touching spheres (six contacts each, held in place, no gravity;
//! the settle-N material and timestep). Each mode runs the same number of steps on the same, continuing model,
//! after one untimed update interval (a mode's first update starts from rest); the cost of a mode
//! is the wall-clock time per step minus that of the plain steps (timed before and after,
//! averaged), and also the fluid's own update time per step.

use super::settle::{box_side, read_lammps_data, settle_world, tile_bed, time_steps, D, RHO};
use crate::cli::CliError;
use crate::core::fluid::{Face, GradientSettings, GridSettings, Porosity};
use crate::core::{vec3, Real, Vec3, World};

/// Options of `ballast bench fluid`.
#[derive(Clone, Debug)]
pub struct FluidBenchOptions {
    /// Spheres of the generated pack (ignored with `bed`).
    pub n: usize,
    /// Timed steps per mode.
    pub steps: u64,
    /// Thread counts to time with.
    pub threads: Vec<usize>,
    /// Cells per axis of the grid mode.
    pub cells: usize,
    /// Update interval of the grid mode.
    pub interval: u64,
    /// A settled bed (LAMMPS data file).
    pub bed: Option<String>,
    /// Tile the bed K × K.
    pub tile: usize,
    /// Steps before timing (settling of the generated pack, warm-up of a read bed).
    pub warmup: u64,
}

impl Default for FluidBenchOptions {
    fn default() -> Self {
        FluidBenchOptions {
            n: 100_000,
            steps: 100,
            threads: vec![1],
            cells: 20,
            interval: 10,
            bed: None,
            tile: 1,
            warmup: 200,
        }
    }
}

/// Parse the options after `ballast bench fluid`.
pub fn parse_fluid_args(args: &[String]) -> Result<FluidBenchOptions, crate::cli::CliError> {
    let a = super::Args::parse(
        args,
        &[
            "--n",
            "--steps",
            "--threads",
            "--cells",
            "--interval",
            "--warmup",
            "--bed",
            "--tile",
        ],
    )?;
    let mut o = FluidBenchOptions::default();
    a.set("--n", &mut o.n)?;
    a.set("--steps", &mut o.steps)?;
    a.set("--cells", &mut o.cells)?;
    a.set("--interval", &mut o.interval)?;
    a.set("--warmup", &mut o.warmup)?;
    o.bed = a.get("--bed")?;
    a.set("--tile", &mut o.tile)?;
    a.threads(&mut o.threads)?;
    if o.n == 0 || o.steps == 0 || o.cells == 0 || o.interval == 0 || o.tile == 0 {
        return Err(crate::cli::CliError::Usage(
            "--n, --steps, --cells, --interval and --tile must be >= 1".into(),
        ));
    }
    Ok(o)
}

/// A simple-cubic column of `n` touching spheres (spacing 0.999 d, six contacts each) in the
/// settle-N box, without gravity.
fn lattice_pack(n: usize) -> World {
    let mut w = settle_world(0, 1);
    let l = box_side(n);
    let a = 0.999 * D;
    let per_row = ((l - D) / a).floor() as usize + 1;
    w.reserve_balls(n);
    let mut placed = 0;
    'fill: for kz in 0.. {
        for ky in 0..per_row {
            for kx in 0..per_row {
                if placed == n {
                    break 'fill;
                }
                let p = vec3(
                    0.5 * D + kx as Real * a,
                    0.5 * D + ky as Real * a,
                    0.4995 * D + kz as Real * a,
                );
                w.add_ball(p, 0.5 * D, RHO, 0).expect("valid ball");
                placed += 1;
            }
        }
    }
    for name in ["xmax", "ymax"] {
        let k = w.wall_index(name).expect("settle walls");
        let p = if name == "xmax" {
            vec3(l, 0.0, 0.0)
        } else {
            vec3(0.0, l, 0.0)
        };
        w.set_wall_position(k, p).expect("finite");
    }
    // The overlaps would push a free lattice apart (it loses most of its contacts within a few
    // hundred steps and the fluid sees grains flying at ~1 m/s): the balls are held (velocity
    // and spin fixed, forces still computed), so every mode steps the same packed bed.
    w.set_gravity(Vec3::zeros()).expect("finite");
    for i in 0..w.balls().len() {
        w.set_fixity(
            i,
            crate::core::balls::fix::VEL | crate::core::balls::fix::SPIN,
        );
    }
    w
}

/// The balls' bounding box, m.
fn bounds(w: &World) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for (p, r) in w.balls().pos.iter().zip(&w.balls().radius) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k] - r);
            hi[k] = hi[k].max(p[k] + r);
        }
    }
    (lo, hi)
}

struct Row {
    name: String,
    ms_per_step: f64,
    fluid_ms_per_step: f64,
    updates: u64,
}

/// Run `ballast bench fluid`; prints its report.
pub fn run_fluid(opts: &FluidBenchOptions) -> Result<(), CliError> {
    let mut w = match &opts.bed {
        Some(path) => {
            let mut w = read_lammps_data(path)?;
            if opts.tile > 1 {
                tile_bed(&mut w, opts.tile).map_err(|e| e.to_string())?;
            }
            w
        }
        None => lattice_pack(opts.n),
    };
    let n = w.balls().len();
    w.set_threads(opts.threads[0]).map_err(|e| e.to_string())?;
    time_steps(&mut w, opts.warmup.max(1)).map_err(|e| e.to_string())?;
    let (lo, hi) = bounds(&w);
    let dmax = w
        .balls()
        .radius
        .iter()
        .fold(0.0, |a: Real, &r| a.max(2.0 * r));
    println!(
        "fluid bench: {n} spheres, pack {:.4} x {:.4} x {:.4} m, {} contacts/ball, {} steps per mode{}",
        hi.x - lo.x,
        hi.y - lo.y,
        hi.z - lo.z,
        format_args!("{:.2}", 2.0 * w.stats().contacts as f64 / n as f64),
        opts.steps,
        match &opts.bed {
            Some(b) => format!(", bed {b} tiled {}x{}", opts.tile, opts.tile),
            None => ", simple-cubic column of touching spheres, held".into(),
        }
    );
    let region = Some((lo, hi));
    let mut cells = [opts.cells; 3];
    for k in 0..3 {
        let most = ((hi[k] - lo[k]) / dmax).floor().max(1.0) as usize;
        cells[k] = cells[k].min(most);
    }
    for &threads in &opts.threads {
        w.set_threads(threads).map_err(|e| e.to_string())?;
        let mut rows: Vec<Row> = Vec::new();
        // Each mode first runs one grid interval untimed: the first update of a mode starts
        // from rest (the grid solve from zero velocity), a one-off cost that a long run does
        // not pay per step; it is reported apart.
        let mut timed = |w: &mut World, name: String| -> Result<f64, String> {
            time_steps(w, opts.interval).map_err(|e| e.to_string())?;
            let fluid_state = |w: &World| {
                w.fluid()
                    .as_ref()
                    .map_or((0.0, 0), |f| (f.seconds, f.updates))
            };
            let (fs0, up0) = fluid_state(w);
            let t = time_steps(w, opts.steps).map_err(|e| e.to_string())?;
            let (fs, updates) = fluid_state(w);
            rows.push(Row {
                name,
                ms_per_step: 1e3 * t.seconds / opts.steps as f64,
                fluid_ms_per_step: 1e3 * (fs - fs0) / opts.steps as f64,
                updates: updates - up0,
            });
            Ok(1e3 * fs0)
        };
        w.fluid_off();
        timed(&mut w, "no fluid".into())?;
        let mut g = GradientSettings::new(vec3(1.0e3, 0.0, 0.0));
        g.porosity = Porosity::Fixed(0.4);
        w.fluid_gradient(g).map_err(|e| e.to_string())?;
        timed(&mut w, "fluid gradient porosity 0.4".into())?;
        let mut g = GradientSettings::new(vec3(1.0e3, 0.0, 0.0));
        g.region = region;
        w.fluid_gradient(g.clone()).map_err(|e| e.to_string())?;
        let gcells = w
            .fluid()
            .as_ref()
            .and_then(|f| f.grid.as_ref())
            .map(|g| g.n)
            .unwrap_or([0; 3]);
        timed(
            &mut w,
            format!(
                "fluid gradient porosity local ({}x{}x{} cells, every step)",
                gcells[0], gcells[1], gcells[2]
            ),
        )?;
        g.interval = 10;
        w.fluid_gradient(g).map_err(|e| e.to_string())?;
        timed(
            &mut w,
            format!(
                "fluid gradient porosity local ({}x{}x{} cells, interval 10)",
                gcells[0], gcells[1], gcells[2]
            ),
        )?;
        let mut s = GridSettings::new(cells, 1.002e-3, 998.2);
        s.region = region;
        s.interval = opts.interval;
        s.inlet = Some((Face::XLow, 100.0));
        s.outlet = Some((Face::XHigh, 0.0));
        w.fluid_grid(s).map_err(|e| e.to_string())?;
        let fluid_bytes = w.fluid().map_or(0, |f| f.heap_bytes());
        let grid_first_ms = timed(
            &mut w,
            format!(
                "fluid grid {}x{}x{} interval {}",
                cells[0], cells[1], cells[2], opts.interval
            ),
        )?;
        let report = w
            .fluid()
            .as_ref()
            .map(|f| f.report.clone())
            .unwrap_or_default();
        w.fluid_off();
        timed(&mut w, "no fluid (again)".into())?;
        let base = 0.5 * (rows[0].ms_per_step + rows[rows.len() - 1].ms_per_step);
        println!(
            "threads={threads}: plain step {base:.3} ms (before {:.3}, after {:.3})",
            rows[0].ms_per_step,
            rows[rows.len() - 1].ms_per_step
        );
        println!(
            "  {:<58} {:>10} {:>10} {:>12} {:>10} {:>8}",
            "mode", "ms/step", "extra %", "fluid ms/st", "fluid %", "updates"
        );
        for r in &rows[1..rows.len() - 1] {
            println!(
                "  {:<58} {:>10.3} {:>9.1}% {:>12.3} {:>9.1}% {:>8}",
                r.name,
                r.ms_per_step,
                100.0 * (r.ms_per_step - base) / base,
                r.fluid_ms_per_step,
                100.0 * r.fluid_ms_per_step / base,
                r.updates
            );
        }
        println!(
            "  grid solve at the last update: {} Picard iterations, {} CG iterations; first update (from rest, untimed) {:.1} ms; fluid arrays {:.1} B/ball",
            report.picard,
            report.cg,
            grid_first_ms,
            fluid_bytes as f64 / n as f64
        );
        println!(
            "ballast-fluid threads={threads} n={n} base_ms={base:.3} gradient_pct={:.2} local_pct={:.2} local10_pct={:.2} grid_pct={:.2}",
            100.0 * rows[1].fluid_ms_per_step / base,
            100.0 * rows[2].fluid_ms_per_step / base,
            100.0 * rows[3].fluid_ms_per_step / base,
            100.0 * rows[4].fluid_ms_per_step / base
        );
    }
    Ok(())
}
