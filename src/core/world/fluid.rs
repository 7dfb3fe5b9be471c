//! Fluid coupling of the model: switching it on and off, its grid and its solve (see [`crate::core::fluid`]).

use super::World;
use crate::core::domain::Condition;
use crate::core::error::{CoreError, CoreResult};
use crate::core::fluid::*;
use crate::core::math::{finite, Real, Vec3};
use grid::Grid;

impl World {
    /// The box and periodicity of a fluid grid: `region`, or the domain, or (when `fallback`)
    /// the balls' bounding box.
    fn fluid_box(
        &self,
        region: Option<(Vec3, Vec3)>,
        fallback: bool,
    ) -> CoreResult<(Vec3, Vec3, [bool; 3])> {
        let d = &self.domain;
        let (lo, hi) = match region {
            Some((lo, hi)) => {
                for k in 0..3 {
                    if !(lo[k].is_finite() && hi[k].is_finite() && hi[k] > lo[k]) {
                        return Err(CoreError::invalid(
                            "box",
                            format!("upper bound must exceed lower bound on axis {}", AXES[k]),
                        ));
                    }
                }
                (lo, hi)
            }
            None if d.bounded => (d.lo, d.hi),
            None if fallback && !self.balls.is_empty() => {
                let mut lo = Vec3::repeat(Real::INFINITY);
                let mut hi = Vec3::repeat(Real::NEG_INFINITY);
                for (p, r) in self.balls.pos.iter().zip(&self.balls.radius) {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k] - r);
                        hi[k] = hi[k].max(p[k] + r);
                    }
                }
                (lo, hi)
            }
            None => {
                return Err(CoreError::State(
                    "the fluid grid needs a box: set the domain (model domain extent ...) or give `box xl xu yl yu zl zu`"
                        .into(),
                ))
            }
        };
        let mut periodic = [false; 3];
        for k in 0..3 {
            if d.bounded && d.condition[k] == Condition::Periodic {
                let same = (lo[k] - d.lo[k]).abs() <= 1e-12 * d.length(k)
                    && (hi[k] - d.hi[k]).abs() <= 1e-12 * d.length(k);
                if !same {
                    return Err(CoreError::invalid(
                        "box",
                        format!(
                            "axis {} is periodic: the fluid grid must span the domain on it",
                            AXES[k]
                        ),
                    ));
                }
                periodic[k] = true;
            }
        }
        Ok((lo, hi, periodic))
    }

    /// Refuse cells smaller than the largest ball (on axes with more than one cell).
    fn check_cells(&self, grid: &Grid) -> CoreResult<()> {
        let (dmax, _) = diameters(&self.balls);
        for (k, axis) in AXES.iter().enumerate() {
            if grid.n[k] > 1 && grid.h[k] < dmax {
                let most = ((grid.hi[k] - grid.lo[k]) / dmax).floor().max(1.0);
                return Err(CoreError::invalid(
                    "cells",
                    format!(
                        "the grid is finer than a ball: cells are {:.4e} m along {}, the largest ball is {:.4e} m across \
                         (use at most {most} cells on that axis)",
                        grid.h[k], axis, dmax
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Switch on the pressure-gradient drag (eq. 3.26). Replaces any fluid that was on.
    pub fn fluid_gradient(&mut self, s: GradientSettings) -> CoreResult<()> {
        if !finite(&s.gradient) {
            return Err(CoreError::invalid("gradient", "components must be finite"));
        }
        if s.interval == 0 {
            return Err(CoreError::invalid("interval", "at least 1 step"));
        }
        let (grid, cells) = match s.porosity {
            Porosity::Fixed(n) => {
                if !(n.is_finite() && n > 0.0 && n < 1.0) {
                    return Err(CoreError::invalid(
                        "porosity",
                        format!("expected 0 < n < 1, got {n}"),
                    ));
                }
                (None, Cells::default())
            }
            Porosity::Local => {
                let (lo, hi, periodic) = self.fluid_box(s.region, true)?;
                let cells = match s.cells {
                    Some(c) => c,
                    None => {
                        let (dmax, dmean) = diameters(&self.balls);
                        let mut c = [1usize; 3];
                        for k in 0..3 {
                            let len = hi[k] - lo[k];
                            if dmean > 0.0 {
                                let by_mean = (len / (4.0 * dmean)).floor();
                                let by_max = (len / dmax).floor();
                                c[k] = by_mean.min(by_max).clamp(1.0, 1000.0) as usize;
                            }
                        }
                        c
                    }
                };
                let grid = Grid::new(lo, hi, cells, periodic)?;
                self.check_cells(&grid)?;
                let n = grid.len();
                (Some(grid), Cells::sized(n, false))
            }
        };
        self.fluid = Some(Fluid::new(Mode::Gradient(s), grid, cells));
        Ok(())
    }

    /// Switch on the coarse-grid fluid scheme (eq. 3.20–3.32). Replaces any fluid that was on.
    pub fn fluid_grid(&mut self, s: GridSettings) -> CoreResult<()> {
        if !(s.viscosity.is_finite() && s.viscosity > 0.0) {
            return Err(CoreError::invalid(
                "viscosity",
                format!("expected a finite value > 0 Pa s, got {}", s.viscosity),
            ));
        }
        if !(s.density.is_finite() && s.density > 0.0) {
            return Err(CoreError::invalid(
                "density",
                format!("expected a finite value > 0 kg/m^3, got {}", s.density),
            ));
        }
        if s.interval == 0 {
            return Err(CoreError::invalid("interval", "at least 1 step"));
        }
        if s.max_iterations == 0 || !(s.tolerance.is_finite() && s.tolerance > 0.0) {
            return Err(CoreError::invalid(
                "tolerance",
                "iterations >= 1 and tolerance > 0",
            ));
        }
        let (lo, hi, periodic) = self.fluid_box(s.region, false)?;
        let grid = Grid::new(lo, hi, s.cells, periodic)?;
        self.check_cells(&grid)?;
        for (what, b) in [("inlet", s.inlet), ("outlet", s.outlet)] {
            if let Some((f, p)) = b {
                if !p.is_finite() {
                    return Err(CoreError::invalid(
                        what,
                        format!("pressure must be finite, got {p}"),
                    ));
                }
                if periodic[f.axis()] {
                    return Err(CoreError::invalid(
                        what,
                        format!("face {} is on the periodic axis {}: a pressure boundary needs a non-periodic axis", f.name(), AXES[f.axis()]),
                    ));
                }
            }
        }
        if let (Some((a, _)), Some((b, _))) = (s.inlet, s.outlet) {
            if a == b {
                return Err(CoreError::invalid(
                    "outlet",
                    format!("inlet and outlet are both on {}", a.name()),
                ));
            }
        }
        let n = grid.len();
        self.fluid = Some(Fluid::new(Mode::Grid(s), Some(grid), Cells::sized(n, true)));
        Ok(())
    }

    /// Switch the fluid off (frees its arrays).
    pub fn fluid_off(&mut self) {
        self.fluid = None;
    }

    /// Recompute the fluid now (porosity, pressure, velocity, forces) from the current state,
    /// without taking a step. Does nothing when no fluid is on.
    pub fn update_fluid(&mut self) -> CoreResult<()> {
        let (balls, gravity, step) = (&self.balls, self.gravity, self.step);
        match self.fluid.as_mut() {
            Some(f) => f.prepare(balls, gravity, step, true).map(|_| ()),
            None => Ok(()),
        }
    }

    /// Fluid force on ball `i` (dense index) as last computed, N (zero without fluid).
    pub fn fluid_force(&self, i: usize) -> Vec3 {
        self.fluid
            .as_ref()
            .and_then(|f| f.force.get(i).copied())
            .unwrap_or_else(Vec3::zeros)
    }
}
