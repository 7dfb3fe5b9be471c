//! Steady, slow-flow solution of the volume-averaged equations on the grid (Tsuji et al.;
//! docs/physics.md §8.1), for an incompressible fluid in a saturated, confined, rectangular domain.
//!
//! Per cell, with porosity n, mean particle velocity v̄, interstitial fluid velocity u and
//! G = ∇p − ρ_f g:
//!
//! - fluid momentum (inertia and fluid shear stress neglected; the particles' reaction
//!   f_int = β (v̄ − u), eq. 3.27, acts on the fluid):   n G = β (v̄ − u) − (β_w − β)⁺ u
//! - mixture continuity (fluid plus grains, both incompressible):  ∇·(n u + (1−n) v̄) = 0
//!
//! β_w = 12 μ / h² (h: the smallest cell edge) is a clear-fluid resistance: the permeability of
//! a slot as wide as a cell, h²/12. It only acts where the grains resist less than that (cells
//! with no or very few grains), so that such cells keep a finite permeability; in a packed cell
//! (β > β_w) the balance is exactly the Ergun / Wen–Yu one.
//!
//! Eliminating u gives a Darcy-type law for the total volume flux J = n u + (1−n) v̄:
//! J = a v̄ − K G with K = n² / β̂ and a = n β / β̂ + 1 − n, β̂ = max(β, β_w), and the pressure
//! equation ∇·(K ∇p) = ∇·(a v̄ + K ρ_f g), solved by finite volumes (two-point fluxes,
//! harmonic-mean face mobility) and preconditioned conjugate gradients. β depends on |v̄ − u|
//! (eq. 3.28–3.31), so the solve is repeated (Picard, with β relaxed geometrically) until u
//! stops changing.
//!
//! Boundaries: a face with a fixed pressure P (Dirichlet, half a cell from the centre), every
//! other face no-flow (J·n = 0), periodic axes wrap.

use super::drag;
use super::grid::Grid;
use crate::core::math::{Real, Vec3};

/// Cell quantities the solver reads.
pub struct CellInput<'a> {
    /// Porosity used by the physics (clamped), per cell.
    pub porosity: &'a [Real],
    /// Solid fraction 1 − n, per cell (kept apart for precision in nearly empty cells).
    pub phi: &'a [Real],
    /// Mean particle diameter, m (0 where there is no solid).
    pub diameter: &'a [Real],
    /// Volume-weighted mean particle velocity, m/s.
    pub vbar: &'a [Vec3],
    /// True where the cell holds some solid.
    pub has_solid: &'a [bool],
}

/// Fluid properties and boundaries.
pub struct FlowParams {
    /// Dynamic viscosity, Pa·s.
    pub mu: Real,
    /// Density, kg/m³.
    pub rho: Real,
    /// Gravity, m/s².
    pub gravity: Vec3,
    /// Fixed pressures: (face 0..6 as x-low, x-high, y-low, ..., pressure in Pa).
    pub dirichlet: Vec<(usize, Real)>,
    /// Picard iterations at most.
    pub max_picard: usize,
    /// Relative change of u that ends the Picard loop.
    pub tolerance: Real,
}

/// Fields the solver writes (and starts from: warm start).
pub struct CellOutput<'a> {
    /// Pressure at the cell centre, Pa.
    pub pressure: &'a mut [Real],
    /// Pressure gradient, Pa/m.
    pub gradient: &'a mut [Vec3],
    /// Interstitial fluid velocity, m/s.
    pub velocity: &'a mut [Vec3],
    /// β, kg/(m³·s).
    pub beta: &'a mut [Real],
}

/// What a solve did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveReport {
    /// Picard iterations taken.
    pub picard: usize,
    /// Conjugate-gradient iterations, summed over the Picard iterations.
    pub cg: usize,
    /// Relative residual of the last linear solve.
    pub residual: Real,
    /// Last relative change of u.
    pub change: Real,
    /// Whether the Picard loop met its tolerance.
    pub converged: bool,
}

/// Solve for pressure, gradient and velocity.
///
/// Each Picard iteration: β from the current u, relaxed and mixed ([`Picard::relax_beta`],
/// [`Anderson`]); the cell mobilities ([`Picard::mobilities`]); the pressure system
/// ([`Picard::assemble`]) solved by conjugate gradients; the gradient and u from the face fluxes
/// ([`Picard::velocities`]); the next solve's tolerance ([`next_cg_tolerance`]).
pub fn solve(grid: &Grid, inp: &CellInput, prm: &FlowParams, out: &mut CellOutput) -> SolveReport {
    let nc = grid.len();
    // Solve for p − p_ref (p_ref: the first fixed pressure) so that the residual tolerance is
    // relative to the pressure differences, not to the absolute level.
    let p_ref = prm.dirichlet.first().map_or(0.0, |d| d.1);
    out.pressure.iter_mut().for_each(|p| *p -= p_ref);
    let mut pc = Picard::new(grid, prm, p_ref);
    let mut report = SolveReport::default();
    let mut cg = Cg::new(nc, grid.n[0]);
    let mut anderson = Anderson::new(ANDERSON_DEPTH);
    // Inexact Picard: the pressure solve of an iteration needs only to be as accurate as the
    // iterate it feeds (relative residual 1e-2 × the last change of u, between 1e-10 and 1e-6);
    // once u has converged one more iteration solves to 1e-10, so the answer is as exact as a
    // loop of tight solves, at a fraction of the conjugate-gradient iterations.
    let mut cg_tol: Real = 1e-6;
    for it in 0..prm.max_picard.max(1) {
        // β from the current u (relaxed, see below), then mixed with the earlier iterates; in
        // ln β, which keeps β positive and makes the relaxation linear.
        pc.relax_beta(it, inp, prm, out);
        if it > 0 {
            anderson.step(&pc.log_old, &mut pc.log_new);
        }
        pc.mobilities(inp, out);
        pc.assemble();
        let (iters, res) = cg.solve(&pc.nb, &pc.t_face, &pc.d_bc, &pc.rhs, out.pressure, cg_tol);
        report.cg += iters;
        report.residual = res;
        if pc.dir.iter().all(|d| d.is_none()) {
            // Pressure defined up to a constant: zero mean.
            let mean = out.pressure.iter().sum::<Real>() / nc as Real;
            out.pressure.iter_mut().for_each(|p| *p -= mean);
        }
        let (change, scale) = pc.velocities(inp, out);
        report.picard = it + 1;
        let last_change = report.change;
        report.change = if scale > 0.0 { change / scale } else { 0.0 };
        match next_cg_tolerance(&report, last_change, it, prm.tolerance, cg_tol) {
            Some(t) => cg_tol = t,
            None => {
                report.converged = true;
                break;
            }
        }
    }
    out.pressure.iter_mut().for_each(|p| *p += p_ref);
    report
}

/// The relative residual of the next pressure solve, or `None` when the Picard loop has
/// converged: u changed by at most `tolerance` after a tight solve (at most [`TIGHT_CG`]).
/// `last_change` is the relative change of u of the iteration before iteration `it`.
fn next_cg_tolerance(
    report: &SolveReport,
    last_change: Real,
    it: usize,
    tolerance: Real,
    cg_tol: Real,
) -> Option<Real> {
    if report.change <= tolerance {
        return (cg_tol > TIGHT_CG).then_some(TIGHT_CG);
    }
    // When the change shrinks so fast that the next iteration should meet the tolerance, that
    // iteration solves tightly at once (saving the extra final one).
    let rate = if it > 0 && last_change > 0.0 {
        (report.change / last_change).min(1.0)
    } else {
        1.0
    };
    Some(if report.change * rate <= 0.5 * tolerance {
        TIGHT_CG
    } else {
        (1e-2 * report.change).clamp(TIGHT_CG, 1e-6)
    })
}

/// The constants and per-cell working arrays of one [`solve`]'s Picard loop.
struct Picard {
    /// Cell edges, m.
    h: Vec3,
    /// Face areas normal to x, y, z, m².
    area: [Real; 3],
    /// Clear-fluid resistance 12 μ / h², kg/(m³·s).
    beta_w: Real,
    /// ρ_f g, Pa/m.
    rg: Vec3,
    /// Fixed pressure of each face (x-low, x-high, ...) less p_ref, Pa.
    dir: [Option<Real>; 6],
    nb: Neighbours,
    /// Cell mobility K = n² / β̂, m³·s/kg.
    k_cell: Vec<Real>,
    /// Cell advective flux a v̄, m/s.
    w_cell: Vec<Vec3>,
    /// Face transmissibility to the +axis neighbour (0: no face), per axis, m⁴·s/kg.
    t_face: [Vec<Real>; 3],
    /// Face mobility to the +axis neighbour (0: no face), per axis, m³·s/kg.
    k_face: [Vec<Real>; 3],
    /// Diagonal boundary terms of the pressure matrix, m⁴·s/kg.
    d_bc: Vec<Real>,
    /// Right-hand side of the pressure system, m³/s.
    rhs: Vec<Real>,
    /// ln β of the previous and the next iterate, where relaxed (0 elsewhere).
    log_old: Vec<Real>,
    log_new: Vec<Real>,
    /// Cells whose β this iterate (and the last) relaxed.
    mixed: Vec<bool>,
    was_mixed: Vec<bool>,
}

impl Picard {
    fn new(grid: &Grid, prm: &FlowParams, p_ref: Real) -> Picard {
        let nc = grid.len();
        let h = grid.h;
        let hmin = h.x.min(h.y).min(h.z);
        let mut dir: [Option<Real>; 6] = [None; 6];
        for &(f, p) in &prm.dirichlet {
            dir[f] = Some(p - p_ref);
        }
        Picard {
            h,
            area: [h.y * h.z, h.x * h.z, h.x * h.y],
            beta_w: 12.0 * prm.mu / (hmin * hmin),
            rg: prm.gravity * prm.rho,
            dir,
            nb: Neighbours::new(grid),
            k_cell: vec![0.0; nc],
            w_cell: vec![Vec3::zeros(); nc],
            t_face: [vec![0.0; nc], vec![0.0; nc], vec![0.0; nc]],
            k_face: [vec![0.0; nc], vec![0.0; nc], vec![0.0; nc]],
            d_bc: vec![0.0; nc],
            rhs: vec![0.0; nc],
            log_old: vec![0.0; nc],
            log_new: vec![0.0; nc],
            mixed: vec![false; nc],
            was_mixed: vec![false; nc],
        }
    }

    /// β of every cell from the current u into `out.beta`; from the second iteration on, the
    /// relaxed ln β of the cells where both the old and new β are positive into `log_new`
    /// (for the Anderson mixing; those cells are `mixed`).
    fn relax_beta(&mut self, it: usize, inp: &CellInput, prm: &FlowParams, out: &mut CellOutput) {
        let (beta_w, nc) = (self.beta_w, self.k_cell.len());
        // The working arrays as slices of the cell count, so that their indexing needs no check.
        let (mixed, was_mixed) = (&mut self.mixed[..nc], &self.was_mixed[..nc]);
        let (log_old, log_new) = (&mut self.log_old[..nc], &mut self.log_new[..nc]);
        for c in 0..nc {
            let n = inp.porosity[c];
            let old = out.beta[c];
            mixed[c] = false;
            out.beta[c] = if inp.has_solid[c] {
                let wrel = (inp.vbar[c] - out.velocity[c]).norm();
                let (d, phi) = (inp.diameter[c], inp.phi[c]);
                let b = drag::beta_phi(n, phi, d, wrel, prm.mu, prm.rho).0;
                if it > 0 && old > 0.0 && b > 0.0 {
                    mixed[c] = true;
                    // ln β of the previous iterate: the mixed value kept from then, or (if that
                    // iterate was not mixed) its logarithm.
                    if !was_mixed[c] {
                        log_old[c] = old.ln();
                    }
                    let lb = b.ln();
                    log_new[c] = if old >= beta_w && b >= beta_w {
                        // Fixed point β = β(w(β)), cell by cell: relaxation in log β with weight
                        // θ = 1/(1+s), s = d ln β/d ln w, which cancels the first-order error
                        // where the flow is pressure-driven (w ∝ 1/β): a purely quadratic drag
                        // (s = 1, where plain Picard oscillates) converges like a linear one. In a
                        // nearly empty cell (β below the clear-fluid β_w) u hardly depends on β,
                        // so β(w) is taken as it is: relaxing there would leave β lagging behind a
                        // u that has already converged (the loop stops on u).
                        let s = drag::beta_elasticity(n, phi, d, wrel, prm.mu, prm.rho);
                        log_old[c] + (lb - log_old[c]) / (1.0 + s)
                    } else {
                        lb
                    };
                }
                b
            } else {
                0.0
            };
            if !mixed[c] {
                (log_old[c], log_new[c]) = (0.0, 0.0);
            }
        }
    }

    /// The mixed β of the relaxed cells into `out.beta`, then each cell's mobility K and
    /// advective flux a v̄.
    fn mobilities(&mut self, inp: &CellInput, out: &mut CellOutput) {
        let (beta_w, nc) = (self.beta_w, self.k_cell.len());
        let (mixed, was_mixed) = (&self.mixed[..nc], &mut self.was_mixed[..nc]);
        let (log_old, log_new) = (&mut self.log_old[..nc], &self.log_new[..nc]);
        let (k_cell, w_cell) = (&mut self.k_cell[..], &mut self.w_cell[..nc]);
        for c in 0..nc {
            let n = inp.porosity[c];
            if mixed[c] {
                out.beta[c] = log_new[c].exp();
                log_old[c] = log_new[c];
            }
            was_mixed[c] = mixed[c];
            let b = out.beta[c];
            let bt = b.max(beta_w);
            k_cell[c] = n * n / bt;
            let a = n * b / bt + inp.phi[c];
            w_cell[c] = inp.vbar[c] * a;
        }
    }

    /// Assemble Σ T (p_c − p_nb) + T_b p_c = rhs: face transmissibilities (harmonic-mean
    /// mobility), boundary terms and the sources of the advective and gravity fluxes.
    fn assemble(&mut self) {
        let (nc, dir, rg) = (self.k_cell.len(), &self.dir, self.rg);
        let (k_cell, w_cell) = (&self.k_cell[..], &self.w_cell[..nc]);
        let (d_bc, rhs) = (&mut self.d_bc[..nc], &mut self.rhs[..nc]);
        d_bc.iter_mut().for_each(|x| *x = 0.0);
        rhs.iter_mut().for_each(|x| *x = 0.0);
        for ax in 0..3 {
            let (ar, hh) = (self.area[ax], self.h[ax]);
            let (up, dn) = (&self.nb.up[ax][..nc], &self.nb.dn[ax][..nc]);
            let (k_face, t_face) = (&mut self.k_face[ax][..nc], &mut self.t_face[ax][..nc]);
            for c in 0..nc {
                let kc = k_cell[c];
                let e = up[c];
                if e != NONE {
                    let e = e as usize;
                    let ke = k_cell[e];
                    let kf = if kc + ke > 0.0 {
                        2.0 * kc * ke / (kc + ke)
                    } else {
                        0.0
                    };
                    k_face[c] = kf;
                    t_face[c] = kf * ar / hh;
                    let wf = 0.5 * (w_cell[c][ax] + w_cell[e][ax]);
                    let src = ar * (wf + kf * rg[ax]);
                    rhs[c] -= src;
                    rhs[e] += src;
                } else {
                    k_face[c] = 0.0;
                    t_face[c] = 0.0;
                    if let Some(p) = dir[2 * ax + 1] {
                        let tb = kc * ar / (0.5 * hh);
                        d_bc[c] += tb;
                        rhs[c] += tb * p - ar * (w_cell[c][ax] + kc * rg[ax]);
                    }
                }
                if dn[c] == NONE {
                    if let Some(p) = dir[2 * ax] {
                        let tb = kc * ar / (0.5 * hh);
                        d_bc[c] += tb;
                        rhs[c] += tb * p + ar * (w_cell[c][ax] + kc * rg[ax]);
                    }
                }
            }
        }
    }

    /// From the solved pressure: face fluxes → cell flux → gradient (cell momentum) → u, into
    /// `out`. Returns the largest change of u and the largest |u| or |v̄|, m/s.
    fn velocities(&self, inp: &CellInput, out: &mut CellOutput) -> (Real, Real) {
        let (h, rg, dir, nb, beta_w) = (self.h, self.rg, &self.dir, &self.nb, self.beta_w);
        let nc = self.k_cell.len();
        let (k_cell, w_cell) = (&self.k_cell[..], &self.w_cell[..nc]);
        let k_face = [
            &self.k_face[0][..nc],
            &self.k_face[1][..nc],
            &self.k_face[2][..nc],
        ];
        let mut change: Real = 0.0;
        let mut scale: Real = 0.0;
        for c in 0..nc {
            let kc = k_cell[c];
            let pc = out.pressure[c];
            let mut grad = Vec3::zeros();
            for ax in 0..3 {
                let hh = h[ax];
                let e = nb.up[ax][c];
                let flux_up = if e != NONE {
                    let e = e as usize;
                    0.5 * (w_cell[c][ax] + w_cell[e][ax])
                        - k_face[ax][c] * ((out.pressure[e] - pc) / hh - rg[ax])
                } else {
                    match dir[2 * ax + 1] {
                        Some(p) => w_cell[c][ax] - kc * ((p - pc) / (0.5 * hh) - rg[ax]),
                        None => 0.0,
                    }
                };
                let d = nb.dn[ax][c];
                let flux_dn = if d != NONE {
                    let d = d as usize;
                    0.5 * (w_cell[c][ax] + w_cell[d][ax])
                        - k_face[ax][d] * ((pc - out.pressure[d]) / hh - rg[ax])
                } else {
                    match dir[2 * ax] {
                        Some(p) => w_cell[c][ax] - kc * ((pc - p) / (0.5 * hh) - rg[ax]),
                        None => 0.0,
                    }
                };
                let jc = 0.5 * (flux_up + flux_dn);
                grad[ax] = rg[ax] + (w_cell[c][ax] - jc) / kc;
            }
            out.gradient[c] = grad;
            let n = inp.porosity[c];
            let b = out.beta[c];
            let u = (inp.vbar[c] * b - (grad - rg) * n) / b.max(beta_w);
            change = change.max((u - out.velocity[c]).norm());
            scale = scale.max(u.norm()).max(inp.vbar[c].norm());
            out.velocity[c] = u;
        }
        (change, scale)
    }
}

/// Iterates kept by the Anderson mixing of the Picard loop.
const ANDERSON_DEPTH: usize = 3;

/// Anderson acceleration (type II; Walker & Ni, SIAM J. Numer. Anal. 49, 2011) of the fixed point
/// x = Φ(x), x = ln β per cell: the next iterate is the combination of the last few Φ(x) whose
/// residuals Φ(x) − x cancel best in the least-squares sense. The per-cell relaxation makes Φ
/// locally exact; the mixing takes care of the coupling between cells through the pressure
/// field, which leaves plain Picard converging linearly (a factor ≈ 0.3 per iteration).
struct Anderson {
    depth: usize,
    /// Earlier iterates x and residuals f = Φ(x) − x, oldest first.
    xs: std::collections::VecDeque<Vec<Real>>,
    fs: std::collections::VecDeque<Vec<Real>>,
}

impl Anderson {
    fn new(depth: usize) -> Self {
        Anderson {
            depth,
            xs: Default::default(),
            fs: Default::default(),
        }
    }

    /// Given the iterate `x` and `g` = Φ(x), overwrite `g` with the mixed next iterate.
    fn step(&mut self, x: &[Real], g: &mut [Real]) {
        // Reuse the oldest pair's buffers once the history is full.
        let (mut xv, mut fv) = if self.xs.len() > self.depth {
            (
                self.xs.pop_front().unwrap_or_default(),
                self.fs.pop_front().unwrap_or_default(),
            )
        } else {
            (Vec::new(), Vec::new())
        };
        xv.clear();
        xv.extend_from_slice(x);
        fv.clear();
        fv.extend(g.iter().zip(x).map(|(g, x)| g - x));
        self.xs.push_back(xv);
        self.fs.push_back(fv);
        let m = self.xs.len() - 1;
        if m == 0 {
            return;
        }
        // ΔF_j = f_{j+1} − f_j, ΔX_j likewise; minimise |f − ΔF γ| (normal equations, lightly
        // regularised so that nearly dependent differences do not blow γ up).
        let n = x.len();
        let last = &self.fs[m];
        let df = |j: usize, c: usize| self.fs[j + 1][c] - self.fs[j][c];
        let mut a = nalgebra::DMatrix::<Real>::zeros(m, m);
        let mut rhs = nalgebra::DVector::<Real>::zeros(m);
        for (c, &last_c) in last.iter().enumerate().take(n) {
            for i in 0..m {
                let di = df(i, c);
                rhs[i] += di * last_c;
                for j in 0..=i {
                    a[(i, j)] += di * df(j, c);
                }
            }
        }
        for i in 0..m {
            for j in 0..i {
                a[(j, i)] = a[(i, j)];
            }
        }
        let trace: Real = (0..m).map(|i| a[(i, i)]).sum();
        if trace.is_nan() || trace <= 0.0 {
            return;
        }
        for i in 0..m {
            a[(i, i)] += 1e-12 * trace;
        }
        let Some(chol) = a.cholesky() else { return };
        let gamma = chol.solve(&rhs);
        if gamma.iter().any(|v| !v.is_finite()) {
            return;
        }
        for (c, gc) in g.iter_mut().enumerate().take(n) {
            let mut v = *gc;
            for j in 0..m {
                let dx = self.xs[j + 1][c] - self.xs[j][c];
                v -= gamma[j] * (dx + df(j, c));
            }
            *gc = v;
        }
    }
}

/// Relative residual of the final pressure solve (far below what the Picard tolerance leaves
/// in u; 1e-12 cost half again as many iterations for no difference in the drag).
const TIGHT_CG: Real = 1e-10;

/// "No neighbour" in [`Neighbours`].
const NONE: u32 = u32::MAX;

/// Index of the +axis and −axis neighbour of every cell (periodic axes wrap), [`NONE`] at a
/// boundary.
struct Neighbours {
    up: [Vec<u32>; 3],
    dn: [Vec<u32>; 3],
}

impl Neighbours {
    fn new(grid: &Grid) -> Self {
        let nc = grid.len();
        let mut up = [vec![NONE; nc], vec![NONE; nc], vec![NONE; nc]];
        let mut dn = [vec![NONE; nc], vec![NONE; nc], vec![NONE; nc]];
        for c in 0..nc {
            let ijk = grid.coords(c);
            for ax in 0..3 {
                for (upwards, table) in [(true, &mut up), (false, &mut dn)] {
                    if let Some(j) = grid.step(ijk[ax], ax, upwards) {
                        let mut e = ijk;
                        e[ax] = j;
                        table[ax][c] = grid.index(e[0], e[1], e[2]) as u32;
                    }
                }
            }
        }
        Neighbours { up, dn }
    }
}

/// The pressure matrix A = Σ_faces T (e_c − e_nb)(e_c − e_nb)ᵀ + diag(d_bc) as a 7-point stencil,
/// split into the entries left (lower) and right (upper) of the diagonal. A cell has at most three
/// of each except next to a periodic wrap, whose surplus goes to the short `extra` lists; unused
/// slots point at the cell itself with coefficient 0, so the sweeps need no branch per entry.
struct Stencil {
    diag: Vec<Real>,
    lo_idx: Vec<[u32; 3]>,
    /// Lower entries A_{c,j}, j < c (≤ 0).
    lo_val: Vec<[Real; 3]>,
    hi_idx: Vec<[u32; 3]>,
    /// Upper entries A_{c,j}, j > c (≤ 0).
    hi_val: Vec<[Real; 3]>,
    /// Lower and upper entries beyond three: (row, column, value), by row.
    extra_lo: Vec<(u32, u32, Real)>,
    extra_hi: Vec<(u32, u32, Real)>,
}

impl Stencil {
    fn new(n: usize) -> Self {
        Stencil {
            diag: vec![0.0; n],
            lo_idx: vec![[0; 3]; n],
            lo_val: vec![[0.0; 3]; n],
            hi_idx: vec![[0; 3]; n],
            hi_val: vec![[0.0; 3]; n],
            extra_lo: Vec::new(),
            extra_hi: Vec::new(),
        }
    }

    /// Fill from the face transmissibilities (to the +axis neighbour) and the boundary terms.
    /// A periodic axis of two cells gives two faces between the same pair: they are merged, so
    /// that each entry is one matrix element.
    fn assemble(&mut self, nb: &Neighbours, t: &[Vec<Real>; 3], d_bc: &[Real]) {
        self.extra_lo.clear();
        self.extra_hi.clear();
        for (c, &d_c) in d_bc.iter().enumerate() {
            let mut diag = d_c;
            let mut idx = [0u32; 6];
            let mut off = [0.0; 6];
            let mut used = 0;
            for (ax, t_ax) in t.iter().enumerate() {
                // The face's transmissibility is stored at its −axis cell.
                let faces = [(nb.up[ax][c], c), (nb.dn[ax][c], nb.dn[ax][c] as usize)];
                for (e, owner) in faces {
                    if e == NONE || e as usize == c {
                        continue;
                    }
                    let tf = t_ax[owner];
                    diag += tf;
                    match idx[..used].iter().position(|&j| j == e) {
                        Some(k) => off[k] -= tf,
                        None => {
                            idx[used] = e;
                            off[used] = -tf;
                            used += 1;
                        }
                    }
                }
            }
            self.diag[c] = diag;
            let (mut lo_idx, mut lo_val, mut hi_idx, mut hi_val) =
                ([c as u32; 3], [0.0; 3], [c as u32; 3], [0.0; 3]);
            let (mut nl, mut nh) = (0, 0);
            for k in 0..used {
                let (j, v) = (idx[k], off[k]);
                if (j as usize) < c {
                    if nl < 3 {
                        (lo_idx[nl], lo_val[nl]) = (j, v);
                        nl += 1;
                    } else {
                        self.extra_lo.push((c as u32, j, v));
                    }
                } else if nh < 3 {
                    (hi_idx[nh], hi_val[nh]) = (j, v);
                    nh += 1;
                } else {
                    self.extra_hi.push((c as u32, j, v));
                }
            }
            (
                self.lo_idx[c],
                self.lo_val[c],
                self.hi_idx[c],
                self.hi_val[c],
            ) = (lo_idx, lo_val, hi_idx, hi_val);
        }
    }

    /// The extra entries of row `c` in a list sorted by row.
    fn extras_of(list: &[(u32, u32, Real)], c: usize) -> &[(u32, u32, Real)] {
        let start = list.partition_point(|e| (e.0 as usize) < c);
        let len = list[start..].partition_point(|e| e.0 as usize == c);
        &list[start..start + len]
    }

    /// The lower entries of row `c`: (column, value).
    fn lower(&self, c: usize) -> impl Iterator<Item = (usize, Real)> + '_ {
        let slots = (0..3).map(move |k| (self.lo_idx[c][k] as usize, self.lo_val[c][k]));
        let extra = Self::extras_of(&self.extra_lo, c)
            .iter()
            .map(|e| (e.1 as usize, e.2));
        slots.filter(move |&(j, _)| j != c).chain(extra)
    }

    /// Sum of the upper entries of row `c`.
    fn upper_sum(&self, c: usize) -> Real {
        self.hi_val[c].iter().sum::<Real>()
            + Self::extras_of(&self.extra_hi, c)
                .iter()
                .map(|e| e.2)
                .sum::<Real>()
    }

    /// y = A x.
    fn apply(&self, x: &[Real], y: &mut [Real]) {
        for (c, yc) in y.iter_mut().enumerate() {
            let (li, lv, hi, hv) = (
                &self.lo_idx[c],
                &self.lo_val[c],
                &self.hi_idx[c],
                &self.hi_val[c],
            );
            *yc = self.diag[c] * x[c]
                + lv[0] * x[li[0] as usize]
                + lv[1] * x[li[1] as usize]
                + lv[2] * x[li[2] as usize]
                + hv[0] * x[hi[0] as usize]
                + hv[1] * x[hi[1] as usize]
                + hv[2] * x[hi[2] as usize];
        }
        for &(c, j, v) in self.extra_lo.iter().chain(&self.extra_hi) {
            y[c as usize] += v * x[j as usize];
        }
    }
}

/// Conjugate gradients preconditioned by a modified incomplete Cholesky factorisation, MIC(0)
/// (M = (D + L) D⁻¹ (D + L)ᵀ, L the strict lower part of A in the grid's natural order; D such
/// that the row sums of M match A's up to a factor τ; Bridson, "Fluid Simulation for Computer
/// Graphics", §5.3). On the 20³ benchmark grid it needs a fourth to a sixth of the iterations of
/// a Jacobi preconditioner (11–20 instead of 60–80 per solve); work arrays are kept between
/// Picard steps.
struct Cg {
    a: Stencil,
    /// D of the factorisation.
    d: Vec<Real>,
    /// 1 / D (0 where D is 0).
    inv_d: Vec<Real>,
    /// Cells per row (along x).
    nx: usize,
    r: Vec<Real>,
    z: Vec<Real>,
    p: Vec<Real>,
    q: Vec<Real>,
}

/// Rows swept together by the preconditioner.
const SWEPT_ROWS: usize = 4;

/// Visit `(s, i)`, row `s` of [`SWEPT_ROWS`] and cell `i` of `nx`, each row one cell behind the
/// row before it.
#[inline(always)]
fn skewed(nx: usize, mut visit: impl FnMut(usize, usize)) {
    for t in 0..nx + SWEPT_ROWS - 1 {
        for s in 0..SWEPT_ROWS.min(t + 1) {
            if t - s < nx {
                visit(s, t - s);
            }
        }
    }
}

/// The MIC(0) blending factor τ (0: plain IC(0), 1: fully modified).
const MIC_TAU: Real = 0.97;
/// Where the modified pivot falls below this fraction of A's diagonal, A's diagonal is used.
const MIC_SAFETY: Real = 0.25;

impl Cg {
    fn new(n: usize, nx: usize) -> Self {
        Cg {
            a: Stencil::new(n),
            d: vec![0.0; n],
            inv_d: vec![0.0; n],
            nx,
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
        }
    }

    /// D of MIC(0): d_i = a_ii − Σ_{k<i} a_ik (a_ik + τ (U_k − a_ik)) / d_k, U_k the sum of row
    /// k's entries right of the diagonal.
    fn factor(&mut self) {
        let a = &self.a;
        let n = a.diag.len();
        let upper_sum: Vec<Real> = (0..n).map(|k| a.upper_sum(k)).collect();
        for i in 0..n {
            let mut d = a.diag[i];
            for (k, aik) in a.lower(i) {
                if self.d[k] > 0.0 {
                    d -= aik * (aik + MIC_TAU * (upper_sum[k] - aik)) / self.d[k];
                }
            }
            self.d[i] = if d >= MIC_SAFETY * a.diag[i] {
                d
            } else {
                a.diag[i]
            };
            self.inv_d[i] = if self.d[i] > 0.0 {
                1.0 / self.d[i]
            } else {
                0.0
            };
        }
    }

    /// z = M⁻¹ r: forward (D + L) w = r, then backward (D + Lᵀ) z = D w.
    ///
    /// A cell's lower entries are its own row (x-neighbours) and earlier rows at the same x, so
    /// [`SWEPT_ROWS`] rows are swept together, each one cell behind the row before: independent
    /// chains, which hide the latency of the recurrence (1.5× faster), and every cell sees the
    /// same operands in the same order as in a plain sweep. Grids with extra entries (periodic
    /// wraps with more than three neighbours on one side) are swept plainly.
    fn precondition(a: &Stencil, inv_d: &[Real], nx: usize, r: &[Real], z: &mut [Real]) {
        if a.extra_lo.is_empty() && a.extra_hi.is_empty() {
            Self::sweep_rows(a, inv_d, nx, r, z)
        } else {
            Self::sweep_plain(a, inv_d, r, z)
        }
    }

    /// Lower-slot row of the forward sweep (extras not included).
    #[inline(always)]
    fn forward_cell(a: &Stencil, inv_d: &[Real], r: &[Real], c: usize, z: &mut [Real]) {
        let (li, lv) = (&a.lo_idx[c], &a.lo_val[c]);
        z[c] = (r[c]
            - lv[0] * z[li[0] as usize]
            - lv[1] * z[li[1] as usize]
            - lv[2] * z[li[2] as usize])
            * inv_d[c];
    }

    /// Upper-slot row of the backward sweep (extras not included).
    #[inline(always)]
    fn backward_cell(a: &Stencil, inv_d: &[Real], c: usize, z: &mut [Real]) {
        let (hi, hv) = (&a.hi_idx[c], &a.hi_val[c]);
        let v = hv[0] * z[hi[0] as usize] + hv[1] * z[hi[1] as usize] + hv[2] * z[hi[2] as usize];
        z[c] -= v * inv_d[c];
    }

    /// The sweeps in cell order, extra entries (by row) after the slots.
    fn sweep_plain(a: &Stencil, inv_d: &[Real], r: &[Real], z: &mut [Real]) {
        let n = r.len();
        let mut e = 0;
        for c in 0..n {
            Self::forward_cell(a, inv_d, r, c, z);
            while let Some(&(row, j, val)) = a.extra_lo.get(e) {
                if row as usize != c {
                    break;
                }
                z[c] -= val * z[j as usize] * inv_d[c];
                e += 1;
            }
        }
        let mut e = a.extra_hi.len();
        for c in (0..n).rev() {
            Self::backward_cell(a, inv_d, c, z);
            while e > 0 && a.extra_hi[e - 1].0 as usize == c {
                let (_, j, val) = a.extra_hi[e - 1];
                z[c] -= val * z[j as usize] * inv_d[c];
                e -= 1;
            }
        }
    }

    /// The sweeps [`SWEPT_ROWS`] rows at a time, skewed (no extra entries).
    fn sweep_rows(a: &Stencil, inv_d: &[Real], nx: usize, r: &[Real], z: &mut [Real]) {
        let n = r.len();
        let blocks = n / nx / SWEPT_ROWS;
        let rest = blocks * SWEPT_ROWS * nx;
        for block in 0..blocks {
            let base = block * SWEPT_ROWS * nx;
            skewed(nx, |s, i| {
                Self::forward_cell(a, inv_d, r, base + s * nx + i, z)
            });
        }
        (rest..n).for_each(|c| Self::forward_cell(a, inv_d, r, c, z));
        // Backward: the rows left over at the top first, then the blocks from the top down.
        (rest..n)
            .rev()
            .for_each(|c| Self::backward_cell(a, inv_d, c, z));
        for block in (0..blocks).rev() {
            let top = (block + 1) * SWEPT_ROWS * nx - 1;
            skewed(nx, |s, i| {
                Self::backward_cell(a, inv_d, top - s * nx - i, z)
            });
        }
    }

    /// Solve A x = b from the initial guess in `x` to a relative residual `rel_tol`; returns
    /// iterations and relative residual.
    fn solve(
        &mut self,
        nb: &Neighbours,
        t: &[Vec<Real>; 3],
        d_bc: &[Real],
        b: &[Real],
        x: &mut [Real],
        rel_tol: Real,
    ) -> (usize, Real) {
        let n = b.len();
        self.a.assemble(nb, t, d_bc);
        self.factor();
        let bnorm = b.iter().map(|v| v * v).sum::<Real>().sqrt();
        self.a.apply(x, &mut self.q);
        for ((r, &b), &q) in self.r.iter_mut().zip(b).zip(&self.q) {
            *r = b - q;
        }
        // Scale for an all-zero right-hand side: the size of A x.
        let ref_norm = if bnorm > 0.0 {
            bnorm
        } else {
            let s = self.q.iter().map(|v| v * v).sum::<Real>().sqrt();
            if s > 0.0 {
                s
            } else {
                return (0, 0.0);
            }
        };
        let tol = rel_tol * ref_norm;
        let mut rnorm = self.r.iter().map(|v| v * v).sum::<Real>().sqrt();
        if rnorm <= tol {
            return (0, rnorm / ref_norm);
        }
        Self::precondition(&self.a, &self.inv_d, self.nx, &self.r, &mut self.z);
        self.p.copy_from_slice(&self.z);
        let mut rz: Real = (0..n).map(|c| self.r[c] * self.z[c]).sum();
        let max_it = (4 * n + 200).min(20_000);
        let mut it = 0;
        while it < max_it {
            it += 1;
            self.a.apply(&self.p, &mut self.q);
            let pq: Real = (0..n).map(|c| self.p[c] * self.q[c]).sum();
            if pq <= 0.0 {
                break;
            }
            let alpha = rz / pq;
            let mut rr = 0.0;
            for (c, xc) in x.iter_mut().enumerate().take(n) {
                *xc += alpha * self.p[c];
                self.r[c] -= alpha * self.q[c];
                rr += self.r[c] * self.r[c];
            }
            rnorm = rr.sqrt();
            if rnorm <= tol {
                break;
            }
            Self::precondition(&self.a, &self.inv_d, self.nx, &self.r, &mut self.z);
            let rz_new: Real = (0..n).map(|c| self.r[c] * self.z[c]).sum();
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                self.p[c] = self.z[c] + beta * self.p[c];
            }
        }
        (it, rnorm / ref_norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::math::vec3;

    /// A reproducible pseudo-random number in [0, 1).
    fn rnd(state: &mut u64) -> Real {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as Real / (1u64 << 53) as Real
    }

    /// A grid's face transmissibilities in [0.5, 2) and boundary terms on a few cells.
    fn system(
        n: [usize; 3],
        periodic: [bool; 3],
        seed: u64,
    ) -> (Neighbours, [Vec<Real>; 3], Vec<Real>) {
        let grid = Grid::new(vec3(0.0, 0.0, 0.0), vec3(1.0, 1.0, 1.0), n, periodic).unwrap();
        let nb = Neighbours::new(&grid);
        let nc = grid.len();
        let mut state = seed;
        let mut t = [vec![0.0; nc], vec![0.0; nc], vec![0.0; nc]];
        for (t_ax, up) in t.iter_mut().zip(&nb.up) {
            for (t_c, &e) in t_ax.iter_mut().zip(up).take(nc) {
                if e != NONE {
                    *t_c = 0.5 + 1.5 * rnd(&mut state);
                }
            }
        }
        let d_bc = (0..nc)
            .map(|c| {
                if c % 7 == 0 {
                    1.0 + rnd(&mut state)
                } else {
                    0.0
                }
            })
            .collect();
        (nb, t, d_bc)
    }

    /// A x straight from the faces, independent of the stencil's storage.
    fn faces_apply(nb: &Neighbours, t: &[Vec<Real>; 3], d_bc: &[Real], x: &[Real]) -> Vec<Real> {
        let mut y: Vec<Real> = d_bc.iter().zip(x).map(|(d, x)| d * x).collect();
        for (t_ax, up) in t.iter().zip(&nb.up) {
            for c in 0..x.len() {
                let e = up[c];
                if e != NONE && e as usize != c {
                    let f = t_ax[c] * (x[c] - x[e as usize]);
                    y[c] += f;
                    y[e as usize] -= f;
                }
            }
        }
        y
    }

    #[test]
    fn stencil_matches_faces_and_cg_solves() {
        let cases = [
            ([5, 4, 3], [false; 3]),
            ([6, 5, 9], [true, false, false]),
            ([2, 3, 4], [true, true, true]),
            ([4, 2, 5], [false, true, true]),
        ];
        for (k, (n, periodic)) in cases.into_iter().enumerate() {
            let (nb, t, d_bc) = system(n, periodic, 17 + k as u64);
            let nc = d_bc.len();
            let mut state = 99 + k as u64;
            let x_true: Vec<Real> = (0..nc).map(|_| rnd(&mut state) - 0.5).collect();
            let b = faces_apply(&nb, &t, &d_bc, &x_true);
            let mut cg = Cg::new(nc, n[0]);
            cg.a.assemble(&nb, &t, &d_bc);
            let mut y = vec![0.0; nc];
            cg.a.apply(&x_true, &mut y);
            for c in 0..nc {
                assert!(
                    (y[c] - b[c]).abs() < 1e-13,
                    "{n:?} {periodic:?}: A x differs at cell {c}"
                );
            }
            let mut x = vec![0.0; nc];
            let (its, res) = cg.solve(&nb, &t, &d_bc, &b, &mut x, 1e-12);
            assert!(
                res <= 1e-12,
                "{n:?} {periodic:?}: residual {res} after {its} iterations"
            );
            let err = x
                .iter()
                .zip(&x_true)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, Real::max);
            assert!(err < 1e-9, "{n:?} {periodic:?}: |x − x_true| = {err}");
            // MIC(0) must need far fewer iterations than unpreconditioned CG would (≈ n^(1/3)
            // times the grid size for these systems); a broken factorisation shows here.
            assert!(its <= 40, "{n:?} {periodic:?}: {its} iterations");
        }
    }

    #[test]
    fn skewed_sweeps_equal_plain_ones() {
        for (n, periodic) in [([7, 6, 5], [false; 3]), ([5, 9, 2], [false, false, true])] {
            let (nb, t, d_bc) = system(n, periodic, 5);
            let nc = d_bc.len();
            let mut cg = Cg::new(nc, n[0]);
            cg.a.assemble(&nb, &t, &d_bc);
            cg.factor();
            assert!(
                cg.a.extra_lo.is_empty(),
                "these grids need no extra entries"
            );
            let mut state = 3;
            let r: Vec<Real> = (0..nc).map(|_| rnd(&mut state) - 0.5).collect();
            let (mut z1, mut z2) = (vec![0.0; nc], vec![0.0; nc]);
            Cg::sweep_plain(&cg.a, &cg.inv_d, &r, &mut z1);
            Cg::sweep_rows(&cg.a, &cg.inv_d, n[0], &r, &mut z2);
            assert_eq!(z1, z2, "{n:?} {periodic:?}");
        }
    }
}
