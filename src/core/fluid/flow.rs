//! Steady, slow-flow solution of the volume-averaged equations on the grid (Tsuji et al.;
//! PHYSICS.md §8), for an incompressible fluid in a saturated, confined, rectangular domain.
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
pub fn solve(grid: &Grid, inp: &CellInput, prm: &FlowParams, out: &mut CellOutput) -> SolveReport {
    let nc = grid.len();
    let h = grid.h;
    let area = [h.y * h.z, h.x * h.z, h.x * h.y];
    let hmin = h.x.min(h.y).min(h.z);
    let beta_w = 12.0 * prm.mu / (hmin * hmin);
    let g = prm.gravity;
    // Solve for p − p_ref (p_ref: the first fixed pressure) so that the residual tolerance is
    // relative to the pressure differences, not to the absolute level.
    let p_ref = prm.dirichlet.first().map_or(0.0, |d| d.1);
    let mut dir: [Option<Real>; 6] = [None; 6];
    for &(f, p) in &prm.dirichlet {
        dir[f] = Some(p - p_ref);
    }
    out.pressure.iter_mut().for_each(|p| *p -= p_ref);
    let nb = Neighbours::new(grid);
    let mut k_cell = vec![0.0; nc];
    let mut w_cell = vec![Vec3::zeros(); nc];
    // Face transmissibility and mobility to the +axis neighbour (0: no face), per axis.
    let mut t_face = [vec![0.0; nc], vec![0.0; nc], vec![0.0; nc]];
    let mut k_face = [vec![0.0; nc], vec![0.0; nc], vec![0.0; nc]];
    let mut d_bc = vec![0.0; nc];
    let mut rhs = vec![0.0; nc];
    let mut report = SolveReport::default();
    let mut cg = Cg::new(nc);
    let rg = g * prm.rho;
    // Inexact Picard: the pressure solve of an iteration needs only to be as accurate as the
    // iterate it feeds (relative residual 1e-2 × the last change of u, between 1e-12 and 1e-6);
    // once u has converged one more iteration solves to 1e-12, so the answer is as exact as a
    // loop of tight solves, at a fraction of the conjugate-gradient iterations.
    let mut cg_tol: Real = 1e-6;
    for it in 0..prm.max_picard.max(1) {
        // β, mobility and advective coefficient from the current u.
        for c in 0..nc {
            let n = inp.porosity[c];
            let b = if inp.has_solid[c] {
                let wrel = (inp.vbar[c] - out.velocity[c]).norm();
                let (d, phi) = (inp.diameter[c], inp.phi[c]);
                let b = drag::beta_phi(n, phi, d, wrel, prm.mu, prm.rho).0;
                let old = out.beta[c];
                if it > 0 && old > 0.0 && b > 0.0 && old >= beta_w && b >= beta_w {
                    // Fixed point β = β(w(β)), cell by cell: relaxation in log β with weight
                    // θ = 1/(1+s), s = d ln β/d ln w, which cancels the first-order error where
                    // the flow is pressure-driven (w ∝ 1/β): a purely quadratic drag (s = 1,
                    // where plain Picard oscillates) converges like a linear one. In a nearly
                    // empty cell (β below the clear-fluid β_w) u hardly depends on β, so β(w) is
                    // taken as it is: relaxing there would leave β lagging behind a u that has
                    // already converged (the loop stops on u).
                    let s = drag::beta_elasticity(n, phi, d, wrel, prm.mu, prm.rho);
                    old * (b / old).powf(1.0 / (1.0 + s))
                } else {
                    b
                }
            } else {
                0.0
            };
            out.beta[c] = b;
            let bt = b.max(beta_w);
            k_cell[c] = n * n / bt;
            let a = n * b / bt + inp.phi[c];
            w_cell[c] = inp.vbar[c] * a;
        }
        // Assemble Σ T (p_c − p_nb) + T_b p_c = rhs.
        d_bc.iter_mut().for_each(|x| *x = 0.0);
        rhs.iter_mut().for_each(|x| *x = 0.0);
        for ax in 0..3 {
            let (ar, hh) = (area[ax], h[ax]);
            for c in 0..nc {
                let kc = k_cell[c];
                let e = nb.up[ax][c];
                if e != NONE {
                    let e = e as usize;
                    let ke = k_cell[e];
                    let kf = if kc + ke > 0.0 { 2.0 * kc * ke / (kc + ke) } else { 0.0 };
                    k_face[ax][c] = kf;
                    t_face[ax][c] = kf * ar / hh;
                    let wf = 0.5 * (w_cell[c][ax] + w_cell[e][ax]);
                    let src = ar * (wf + kf * rg[ax]);
                    rhs[c] -= src;
                    rhs[e] += src;
                } else {
                    k_face[ax][c] = 0.0;
                    t_face[ax][c] = 0.0;
                    if let Some(p) = dir[2 * ax + 1] {
                        let tb = kc * ar / (0.5 * hh);
                        d_bc[c] += tb;
                        rhs[c] += tb * p - ar * (w_cell[c][ax] + kc * rg[ax]);
                    }
                }
                if nb.dn[ax][c] == NONE {
                    if let Some(p) = dir[2 * ax] {
                        let tb = kc * ar / (0.5 * hh);
                        d_bc[c] += tb;
                        rhs[c] += tb * p + ar * (w_cell[c][ax] + kc * rg[ax]);
                    }
                }
            }
        }
        let (iters, res) = cg.solve(&nb, &t_face, &d_bc, &rhs, out.pressure, cg_tol);
        report.cg += iters;
        report.residual = res;
        if dir.iter().all(|d| d.is_none()) {
            // Pressure defined up to a constant: zero mean.
            let mean = out.pressure.iter().sum::<Real>() / nc as Real;
            out.pressure.iter_mut().for_each(|p| *p -= mean);
        }
        // Face fluxes → cell flux → gradient (cell momentum) → u.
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
                    0.5 * (w_cell[c][ax] + w_cell[e][ax]) - k_face[ax][c] * ((out.pressure[e] - pc) / hh - rg[ax])
                } else {
                    match dir[2 * ax + 1] {
                        Some(p) => w_cell[c][ax] - kc * ((p - pc) / (0.5 * hh) - rg[ax]),
                        None => 0.0,
                    }
                };
                let d = nb.dn[ax][c];
                let flux_dn = if d != NONE {
                    let d = d as usize;
                    0.5 * (w_cell[c][ax] + w_cell[d][ax]) - k_face[ax][d] * ((pc - out.pressure[d]) / hh - rg[ax])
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
        report.picard = it + 1;
        report.change = if scale > 0.0 { change / scale } else { 0.0 };
        if report.change <= prm.tolerance {
            if cg_tol <= TIGHT_CG {
                report.converged = true;
                break;
            }
            cg_tol = TIGHT_CG;
        } else {
            cg_tol = (1e-2 * report.change).clamp(TIGHT_CG, 1e-6);
        }
    }
    out.pressure.iter_mut().for_each(|p| *p += p_ref);
    report
}

/// Relative residual of the final pressure solve.
const TIGHT_CG: Real = 1e-12;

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

/// Conjugate gradients with a Jacobi preconditioner, work arrays kept between Picard steps.
struct Cg {
    r: Vec<Real>,
    z: Vec<Real>,
    p: Vec<Real>,
    q: Vec<Real>,
    inv_diag: Vec<Real>,
}

impl Cg {
    fn new(n: usize) -> Self {
        Cg { r: vec![0.0; n], z: vec![0.0; n], p: vec![0.0; n], q: vec![0.0; n], inv_diag: vec![0.0; n] }
    }

    /// y = A x for A = Σ_faces T (e_c − e_nb)(e_c − e_nb)ᵀ + diag(d_bc).
    fn apply(nb: &Neighbours, t: &[Vec<Real>; 3], d_bc: &[Real], x: &[Real], y: &mut [Real]) {
        for c in 0..x.len() {
            let mut v = d_bc[c] * x[c];
            for ax in 0..3 {
                let e = nb.up[ax][c];
                if e != NONE {
                    v += t[ax][c] * (x[c] - x[e as usize]);
                }
                let d = nb.dn[ax][c];
                if d != NONE {
                    v += t[ax][d as usize] * (x[c] - x[d as usize]);
                }
            }
            y[c] = v;
        }
    }

    /// Solve A x = b from the initial guess in `x` to a relative residual `rel_tol`; returns
    /// iterations and relative residual.
    fn solve(&mut self, nb: &Neighbours, t: &[Vec<Real>; 3], d_bc: &[Real], b: &[Real], x: &mut [Real], rel_tol: Real) -> (usize, Real) {
        let n = b.len();
        for c in 0..n {
            let mut d = d_bc[c];
            for ax in 0..3 {
                if nb.up[ax][c] != NONE {
                    d += t[ax][c];
                }
                let dn = nb.dn[ax][c];
                if dn != NONE {
                    d += t[ax][dn as usize];
                }
            }
            self.inv_diag[c] = if d > 0.0 { 1.0 / d } else { 0.0 };
        }
        let bnorm = b.iter().map(|v| v * v).sum::<Real>().sqrt();
        Self::apply(nb, t, d_bc, x, &mut self.q);
        for c in 0..n {
            self.r[c] = b[c] - self.q[c];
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
        for c in 0..n {
            self.z[c] = self.r[c] * self.inv_diag[c];
            self.p[c] = self.z[c];
        }
        let mut rz: Real = (0..n).map(|c| self.r[c] * self.z[c]).sum();
        let max_it = (4 * n + 200).min(20_000);
        let mut it = 0;
        while it < max_it {
            it += 1;
            Self::apply(nb, t, d_bc, &self.p, &mut self.q);
            let pq: Real = (0..n).map(|c| self.p[c] * self.q[c]).sum();
            if pq <= 0.0 {
                break;
            }
            let alpha = rz / pq;
            let mut rr = 0.0;
            for c in 0..n {
                x[c] += alpha * self.p[c];
                self.r[c] -= alpha * self.q[c];
                rr += self.r[c] * self.r[c];
            }
            rnorm = rr.sqrt();
            if rnorm <= tol {
                break;
            }
            let mut rz_new = 0.0;
            for c in 0..n {
                self.z[c] = self.r[c] * self.inv_diag[c];
                rz_new += self.r[c] * self.z[c];
            }
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                self.p[c] = self.z[c] + beta * self.p[c];
            }
        }
        (it, rnorm / ref_norm)
    }
}
