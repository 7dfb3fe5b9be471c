//! Fluid coupling (docs/physics.md §8): the fluid acts on every ball as a
//! body force, computed at the start of a step from the current state and added in the force
//! pass like an applied force (so local damping sees it).
//!
//! Two modes:
//!
//! - **pressure-gradient drag** (eq. 3.26, Asgian et al. 1995): a steady, uniform pressure
//!   gradient ∇p; each ball gets f_i = −∇p / (1 − n) · V_i, V_i = (π/6) d_i³, with n a given
//!   porosity or the porosity of the fluid cells the ball overlaps (a ball split across cells
//!   takes Σ_c −∇p V_ic / (1 − n_c), V_ic its volume in cell c; then the drag on the balls of a
//!   cell sums to −∇p times the cell volume exactly).
//! - **coarse-grid fluid** (eq. 3.20–3.32, Tsuji et al.): a fixed grid of cells; porosity per
//!   cell from the ball volume inside it (eq. 3.21, exact sphere–box volumes); pressure and
//!   fluid velocity per cell from the volume-averaged steady equations (see [`flow`]); drag on
//!   each ball from eq. 3.32, f_i = Σ_c −(β_c / (1 − n_c) (v̄_c − u_c) + ∇p_c) V_ic, whose
//!   reaction β (v̄ − u) is in the fluid's momentum balance (two-way coupling). Updated every
//!   `interval` steps; between updates the forces are held.
//!
//! The per-ball force array exists only while a fluid is on (it is part of the saved state, so
//! a restored model continues bit for bit).

pub mod drag;
pub mod flow;
pub mod grid;
pub mod overlap;

pub use flow::SolveReport;
pub use grid::Grid;

use super::balls::Balls;
use super::detect::CHUNK;
use super::error::{CoreError, CoreResult};
use super::math::{finite, Real, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Smallest porosity the grid scheme's equations use (cells packed denser than this, with
/// overlapping balls, are treated as at this porosity).
pub const POROSITY_MIN: Real = 0.05;

/// A face of the fluid grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Face {
    /// The face at the lowest x.
    XLow,
    /// The face at the highest x.
    XHigh,
    /// The face at the lowest y.
    YLow,
    /// The face at the highest y.
    YHigh,
    /// The face at the lowest z.
    ZLow,
    /// The face at the highest z.
    ZHigh,
}

impl Face {
    /// All faces, in index order.
    pub const ALL: [Face; 6] = [
        Face::XLow,
        Face::XHigh,
        Face::YLow,
        Face::YHigh,
        Face::ZLow,
        Face::ZHigh,
    ];

    /// Face index: 2 × axis + (1 for the high face).
    pub fn index(self) -> usize {
        self as usize
    }

    /// Axis 0, 1, 2.
    pub fn axis(self) -> usize {
        self.index() / 2
    }

    /// The name users type: `x-low`, `x-high`, ..., `z-high`.
    pub fn name(self) -> &'static str {
        ["x-low", "x-high", "y-low", "y-high", "z-low", "z-high"][self.index()]
    }

    /// Parse a face name, case-insensitive: `x-low` / `xlow` / `xmin`, `x-high` / `xhigh` /
    /// `xmax`, and so on.
    pub fn parse(s: &str) -> Option<Face> {
        let t: String = s
            .to_ascii_lowercase()
            .chars()
            .filter(|c| !matches!(c, '-' | '_' | ' '))
            .collect();
        Some(match t.as_str() {
            "xlow" | "xmin" => Face::XLow,
            "xhigh" | "xmax" => Face::XHigh,
            "ylow" | "ymin" => Face::YLow,
            "yhigh" | "ymax" => Face::YHigh,
            "zlow" | "zmin" => Face::ZLow,
            "zhigh" | "zmax" => Face::ZHigh,
            _ => return None,
        })
    }
}

/// Porosity in the pressure-gradient drag.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Porosity {
    /// A given porosity n, 0 < n < 1.
    Fixed(Real),
    /// The porosity of the fluid cells each ball overlaps.
    Local,
}

/// Settings of the pressure-gradient drag (`fluid gradient`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GradientSettings {
    /// Pressure gradient ∇p, Pa/m (the drag pushes balls down the gradient).
    pub gradient: Vec3,
    /// Porosity in the drag law.
    pub porosity: Porosity,
    /// Cells of the porosity grid for `Local` (default: cells of about four mean diameters).
    pub cells: Option<[usize; 3]>,
    /// Box of the porosity grid, m (default: the domain, or the balls' bounding box).
    pub region: Option<(Vec3, Vec3)>,
    /// Steps between porosity updates for `Local` (default 1).
    pub interval: u64,
}

impl GradientSettings {
    /// Drag from `gradient` with the default local porosity.
    pub fn new(gradient: Vec3) -> Self {
        GradientSettings {
            gradient,
            porosity: Porosity::Local,
            cells: None,
            region: None,
            interval: 1,
        }
    }
}

/// Settings of the coarse-grid scheme (`fluid grid`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSettings {
    /// Cells along x, y, z.
    pub cells: [usize; 3],
    /// Dynamic viscosity μ_f, Pa·s.
    pub viscosity: Real,
    /// Density ρ_f, kg/m³.
    pub density: Real,
    /// Fixed pressure on one face (Pa).
    pub inlet: Option<(Face, Real)>,
    /// Fixed pressure on another face (Pa).
    pub outlet: Option<(Face, Real)>,
    /// Steps between fluid updates (default 1).
    pub interval: u64,
    /// Box of the grid, m (default: the domain).
    pub region: Option<(Vec3, Vec3)>,
    /// Picard iterations per update at most (default 50).
    pub max_iterations: usize,
    /// Relative change of the fluid velocity that ends the Picard loop (default 1e-6).
    pub tolerance: Real,
}

impl GridSettings {
    /// A grid of `cells` with the given fluid and defaults for the rest.
    pub fn new(cells: [usize; 3], viscosity: Real, density: Real) -> Self {
        GridSettings {
            cells,
            viscosity,
            density,
            inlet: None,
            outlet: None,
            interval: 1,
            region: None,
            max_iterations: 50,
            tolerance: 1e-6,
        }
    }
}

/// Which scheme is on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Mode {
    /// Pressure-gradient drag.
    Gradient(GradientSettings),
    /// Coarse-grid fluid.
    Grid(GridSettings),
}

/// Per-cell fields (empty vectors when the mode has no grid).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cells {
    /// Ball volume inside the cell, m³.
    pub solid: Vec<Real>,
    /// Porosity n = 1 − solid / cell volume (eq. 3.21), dimensionless.
    pub porosity: Vec<Real>,
    /// Mean ball diameter (Sauter: Σ V / Σ (V/d)), m; 0 without solid.
    pub diameter: Vec<Real>,
    /// Volume-weighted mean ball velocity v̄, m/s.
    pub vbar: Vec<Vec3>,
    /// Fluid pressure at the centre, Pa (gradient mode: ∇p·(x − grid corner)).
    pub pressure: Vec<Real>,
    /// Pressure gradient, Pa/m.
    pub gradient: Vec<Vec3>,
    /// Interstitial fluid velocity u, m/s (superficial velocity: n u).
    pub velocity: Vec<Vec3>,
    /// Fluid–particle friction coefficient β (eq. 3.28/3.29), kg/(m³·s).
    pub beta: Vec<Real>,
}

impl Cells {
    pub(crate) fn sized(n: usize, flow: bool) -> Cells {
        let m = if flow { n } else { 0 };
        Cells {
            solid: vec![0.0; n],
            porosity: vec![1.0; n],
            diameter: vec![0.0; n],
            vbar: vec![Vec3::zeros(); n],
            pressure: vec![0.0; n],
            gradient: vec![Vec3::zeros(); n],
            velocity: vec![Vec3::zeros(); m],
            beta: vec![0.0; m],
        }
    }

    fn heap_bytes(&self) -> usize {
        (self.solid.capacity()
            + self.porosity.capacity()
            + self.diameter.capacity()
            + self.pressure.capacity()
            + self.beta.capacity())
            * 8
            + (self.vbar.capacity() + self.gradient.capacity() + self.velocity.capacity()) * 24
    }
}

/// One part of a ball inside one cell (scratch of an update).
#[derive(Clone, Copy, Debug)]
struct Piece {
    ball: u32,
    cell: u32,
    vol: Real,
}

/// What a reader of one cell sees.
#[derive(Clone, Debug, PartialEq)]
pub struct CellInfo {
    /// Cell index.
    pub index: usize,
    /// `(i, j, k)`.
    pub ijk: [usize; 3],
    /// Centre, m.
    pub centre: Vec3,
    /// Porosity.
    pub porosity: Real,
    /// Pressure, Pa.
    pub pressure: Real,
    /// Pressure gradient, Pa/m.
    pub gradient: Vec3,
    /// Interstitial fluid velocity, m/s (zero in gradient mode).
    pub velocity: Vec3,
    /// Mean ball velocity, m/s.
    pub ball_velocity: Vec3,
    /// β, kg/(m³·s) (zero in gradient mode).
    pub beta: Real,
}

/// The fluid state of a model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Fluid {
    /// Scheme and its settings.
    pub mode: Mode,
    /// The cell grid (pressure-gradient drag with a fixed porosity has none).
    pub grid: Option<Grid>,
    /// Per-cell fields.
    pub cells: Cells,
    /// Fluid force on each ball (dense index), N; held between updates.
    pub force: Vec<Vec3>,
    /// Step at which the forces were last computed.
    pub last_update: Option<u64>,
    /// Updates so far.
    pub updates: u64,
    /// The last grid solve.
    pub report: SolveReport,
    /// Seconds spent in fluid updates since the fluid was switched on (not saved).
    #[serde(skip)]
    pub seconds: f64,
    #[serde(skip)]
    scratch: Vec<Vec<Piece>>,
}

impl Fluid {
    /// A fluid of `mode` on `grid` (none for a gradient without cells), not yet computed.
    pub(crate) fn new(mode: Mode, grid: Option<Grid>, cells: Cells) -> Fluid {
        Fluid {
            mode,
            grid,
            cells,
            force: Vec::new(),
            last_update: None,
            updates: 0,
            report: SolveReport::default(),
            seconds: 0.0,
            scratch: Vec::new(),
        }
    }

    /// Steps between updates.
    pub fn interval(&self) -> u64 {
        match &self.mode {
            Mode::Gradient(g) => match g.porosity {
                Porosity::Fixed(_) => 1,
                Porosity::Local => g.interval,
            },
            Mode::Grid(g) => g.interval,
        }
    }

    /// Fluid force on each ball, N.
    pub fn forces(&self) -> &[Vec3] {
        &self.force
    }

    /// Keep the forces of the balls whose `keep` is true (balls deleted between updates).
    pub fn retain(&mut self, keep: &[bool]) {
        if self.force.len() != keep.len() {
            self.force.clear();
            return;
        }
        let mut j = 0;
        for (i, &k) in keep.iter().enumerate() {
            if k {
                self.force[j] = self.force[i];
                j += 1;
            }
        }
        self.force.truncate(j);
    }

    /// Bytes held (capacity), for the memory benchmark.
    pub fn heap_bytes(&self) -> usize {
        self.force.capacity() * 24
            + self.cells.heap_bytes()
            + self
                .scratch
                .iter()
                .map(|v| v.capacity() * std::mem::size_of::<Piece>())
                .sum::<usize>()
    }

    /// One cell's fields.
    pub fn cell(&self, c: usize) -> Option<CellInfo> {
        let g = self.grid.as_ref()?;
        if c >= g.len() {
            return None;
        }
        let cl = &self.cells;
        Some(CellInfo {
            index: c,
            ijk: g.coords(c),
            centre: g.centre(c),
            porosity: cl.porosity[c],
            pressure: cl.pressure[c],
            gradient: cl.gradient[c],
            velocity: cl.velocity.get(c).copied().unwrap_or_else(Vec3::zeros),
            ball_velocity: cl.vbar[c],
            beta: cl.beta.get(c).copied().unwrap_or(0.0),
        })
    }

    /// Bring the forces up to date for `step` (called at the start of every step): recomputed
    /// when `interval` steps have passed since the last update, when balls were added or
    /// deleted, or when `now`. Returns whether it recomputed.
    pub fn prepare(
        &mut self,
        balls: &Balls,
        gravity: Vec3,
        step: u64,
        now: bool,
    ) -> CoreResult<bool> {
        let due = now
            || self.force.len() != balls.len()
            || match self.last_update {
                None => true,
                Some(s) => step < s || step >= s + self.interval(),
            };
        if !due {
            return Ok(false);
        }
        let t0 = std::time::Instant::now();
        match self.mode.clone() {
            Mode::Gradient(g) => self.update_gradient(balls, &g),
            Mode::Grid(g) => self.update_grid(balls, &g, gravity)?,
        }
        if let Some(i) = self.force.iter().position(|f| !finite(f)) {
            return Err(CoreError::Unstable {
                step: step + 1,
                ball_id: balls.id[i],
                message:
                    "the fluid force is not finite (check the fluid settings and the porosity)"
                        .into(),
            });
        }
        self.last_update = Some(step);
        self.updates += 1;
        self.seconds += t0.elapsed().as_secs_f64();
        Ok(true)
    }

    /// Split every ball among the cells (scratch) and sum solid volume, Σ V/d and Σ V v.
    fn split(&mut self, balls: &Balls) {
        let Some(grid) = self.grid.as_ref() else {
            return;
        };
        let n = balls.len();
        let nch = n.div_ceil(CHUNK);
        self.scratch.resize_with(nch, Vec::new);
        self.scratch.truncate(nch);
        self.scratch
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, list)| {
                list.clear();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    grid.pieces(&balls.pos[i], balls.radius[i], |cell, vol| {
                        list.push(Piece {
                            ball: i as u32,
                            cell: cell as u32,
                            vol,
                        })
                    });
                }
            });
        let cl = &mut self.cells;
        let nc = grid.len();
        let mut inv_d = vec![0.0; nc];
        let mut mom = vec![Vec3::zeros(); nc];
        cl.solid.iter_mut().for_each(|x| *x = 0.0);
        for list in &self.scratch {
            for p in list {
                let (c, i) = (p.cell as usize, p.ball as usize);
                cl.solid[c] += p.vol;
                inv_d[c] += p.vol / (2.0 * balls.radius[i]);
                mom[c] += balls.vel[i] * p.vol;
            }
        }
        let vc = grid.cell_volume();
        for c in 0..nc {
            let s = cl.solid[c];
            cl.porosity[c] = 1.0 - s / vc;
            if s > 0.0 {
                cl.diameter[c] = s / inv_d[c];
                cl.vbar[c] = mom[c] / s;
            } else {
                cl.diameter[c] = 0.0;
                cl.vbar[c] = Vec3::zeros();
            }
        }
    }

    /// Forces from a per-cell coefficient (force per unit ball volume, N/m³).
    fn apply_coefficients(&mut self, n: usize, coef: &[Vec3]) {
        self.force.resize(n, Vec3::zeros());
        let scratch = &self.scratch;
        self.force
            .par_chunks_mut(CHUNK)
            .zip(scratch.par_iter())
            .enumerate()
            .for_each(|(c, (fc, list))| {
                fc.iter_mut().for_each(|f| *f = Vec3::zeros());
                let base = c * CHUNK;
                for p in list {
                    fc[p.ball as usize - base] += coef[p.cell as usize] * p.vol;
                }
            });
    }

    fn update_gradient(&mut self, balls: &Balls, g: &GradientSettings) {
        let n = balls.len();
        match g.porosity {
            Porosity::Fixed(por) => {
                let k = -g.gradient / (1.0 - por);
                self.force.resize(n, Vec3::zeros());
                let r = &balls.radius;
                self.force
                    .par_chunks_mut(CHUNK)
                    .enumerate()
                    .for_each(|(c, fc)| {
                        for (l, f) in fc.iter_mut().enumerate() {
                            *f = k * super::balls::volume(r[c * CHUNK + l]);
                        }
                    });
            }
            Porosity::Local => {
                self.split(balls);
                let grid = self.grid.as_ref().expect("local porosity has a grid");
                let vc = grid.cell_volume();
                let cl = &mut self.cells;
                let coef: Vec<Vec3> = cl
                    .solid
                    .iter()
                    .map(|&s| {
                        if s > 0.0 {
                            -g.gradient * (vc / s)
                        } else {
                            Vec3::zeros()
                        }
                    })
                    .collect();
                for c in 0..grid.len() {
                    cl.gradient[c] = g.gradient;
                    cl.pressure[c] = g.gradient.dot(&(grid.centre(c) - grid.lo));
                }
                self.apply_coefficients(n, &coef);
            }
        }
    }

    fn update_grid(&mut self, balls: &Balls, s: &GridSettings, gravity: Vec3) -> CoreResult<()> {
        self.split(balls);
        let grid = self.grid.clone().expect("grid mode has a grid");
        let nc = grid.len();
        let vc = grid.cell_volume();
        let cl = &mut self.cells;
        let mut por = vec![1.0; nc];
        let mut phi = vec![0.0; nc];
        let mut has = vec![false; nc];
        for c in 0..nc {
            let f = cl.solid[c] / vc;
            has[c] = cl.solid[c] > 0.0;
            if 1.0 - f < POROSITY_MIN {
                por[c] = POROSITY_MIN;
                phi[c] = 1.0 - POROSITY_MIN;
            } else {
                por[c] = 1.0 - f;
                phi[c] = f;
            }
        }
        let mut dirichlet = Vec::new();
        for (f, p) in [s.inlet, s.outlet].into_iter().flatten() {
            dirichlet.push((f.index(), p));
        }
        let inp = flow::CellInput {
            porosity: &por,
            phi: &phi,
            diameter: &cl.diameter,
            vbar: &cl.vbar,
            has_solid: &has,
        };
        let prm = flow::FlowParams {
            mu: s.viscosity,
            rho: s.density,
            gravity,
            dirichlet,
            max_picard: s.max_iterations,
            tolerance: s.tolerance,
        };
        let mut out = flow::CellOutput {
            pressure: &mut cl.pressure,
            gradient: &mut cl.gradient,
            velocity: &mut cl.velocity,
            beta: &mut cl.beta,
        };
        self.report = flow::solve(&grid, &inp, &prm, &mut out);
        // Eq. 3.32 per unit ball volume: −(β/(1−n)(v̄ − u) + ∇p).
        let coef: Vec<Vec3> = (0..nc)
            .map(|c| {
                if has[c] {
                    -((cl.vbar[c] - cl.velocity[c]) * (cl.beta[c] / phi[c]) + cl.gradient[c])
                } else {
                    Vec3::zeros()
                }
            })
            .collect();
        if coef.iter().any(|v| !finite(v)) {
            return Err(CoreError::State(
                "the fluid solve produced non-finite values".into(),
            ));
        }
        self.apply_coefficients(balls.len(), &coef);
        Ok(())
    }

    /// A few lines for `fluid list`.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        match &self.mode {
            Mode::Gradient(g) => {
                let p = match g.porosity {
                    Porosity::Fixed(n) => format!("porosity {n}"),
                    Porosity::Local => {
                        format!("local porosity, updated every {} steps", g.interval)
                    }
                };
                s += &format!(
                    "fluid gradient ({:.6e}, {:.6e}, {:.6e}) Pa/m, {p}\n",
                    g.gradient.x, g.gradient.y, g.gradient.z
                );
            }
            Mode::Grid(g) => {
                s += &format!(
                    "fluid grid: viscosity {} Pa s, density {} kg/m^3, updated every {} steps\n",
                    g.viscosity, g.density, g.interval
                );
                for (what, b) in [("inlet", g.inlet), ("outlet", g.outlet)] {
                    if let Some((f, p)) = b {
                        s += &format!("  {what} {} at {p} Pa\n", f.name());
                    }
                }
                let r = &self.report;
                s += &format!(
                    "  last solve: {} Picard iterations, {} CG iterations, residual {:.2e}, change {:.2e}{}\n",
                    r.picard,
                    r.cg,
                    r.residual,
                    r.change,
                    if r.converged || self.updates == 0 { "" } else { " (not converged)" }
                );
            }
        }
        if let Some(g) = &self.grid {
            s += &format!(
                "  cells {} x {} x {} over ({:.4e}, {:.4e}, {:.4e}) - ({:.4e}, {:.4e}, {:.4e}) m, cell {:.4e} x {:.4e} x {:.4e} m\n",
                g.n[0], g.n[1], g.n[2], g.lo.x, g.lo.y, g.lo.z, g.hi.x, g.hi.y, g.hi.z, g.h.x, g.h.y, g.h.z
            );
            let cl = &self.cells;
            let stats = |v: &[Real]| {
                let (mut lo, mut hi, mut sum) = (Real::INFINITY, Real::NEG_INFINITY, 0.0);
                for &x in v {
                    lo = lo.min(x);
                    hi = hi.max(x);
                    sum += x;
                }
                (lo, sum / v.len().max(1) as Real, hi)
            };
            let (a, b, c) = stats(&cl.porosity);
            s += &format!("  porosity min {a:.4} mean {b:.4} max {c:.4}\n");
            let (a, _, c) = stats(&cl.pressure);
            s += &format!("  pressure min {a:.6e} max {c:.6e} Pa\n");
            if !cl.velocity.is_empty() {
                let vmax = cl.velocity.iter().map(|v| v.norm()).fold(0.0, Real::max);
                s += &format!("  fluid speed max {vmax:.6e} m/s\n");
            }
        }
        let fsum: Vec3 = self.force.iter().sum();
        s += &format!(
            "  {} updates, last at step {}; total fluid force on balls ({:.6e}, {:.6e}, {:.6e}) N",
            self.updates,
            self.last_update.map_or("-".to_string(), |x| x.to_string()),
            fsum.x,
            fsum.y,
            fsum.z
        );
        s
    }
}

/// Largest and mean ball diameter, m (0 without balls).
pub(crate) fn diameters(balls: &Balls) -> (Real, Real) {
    let n = balls.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let dmax = balls.radius.iter().fold(0.0, |a: Real, &r| a.max(2.0 * r));
    let dmean = 2.0 * balls.radius.iter().sum::<Real>() / n as Real;
    (dmax, dmean)
}

pub(crate) const AXES: [&str; 3] = ["x", "y", "z"];
