//! The fixed Eulerian grid of fluid cells and the split of each ball's volume among the cells
//! it overlaps (exact sphere–box volumes, eq. 3.21 with balls split by volume, not by centre).

use super::overlap::unit_ball_in_box;
use crate::core::error::{CoreError, CoreResult};
use crate::core::math::{Real, Vec3, PI};
use serde::{Deserialize, Serialize};

/// A regular grid of `n[0] × n[1] × n[2]` box cells over `[lo, hi]`. Cell `(i, j, k)` has index
/// `i + n[0] (j + n[1] k)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Lower corner, m.
    pub lo: Vec3,
    /// Upper corner, m.
    pub hi: Vec3,
    /// Cells along x, y, z.
    pub n: [usize; 3],
    /// Cell edge along x, y, z, m.
    pub h: Vec3,
    /// Axes on which the grid wraps (periodic domain axes).
    pub periodic: [bool; 3],
}

impl Grid {
    /// A grid of `n` cells over `[lo, hi]`.
    pub fn new(lo: Vec3, hi: Vec3, n: [usize; 3], periodic: [bool; 3]) -> CoreResult<Grid> {
        for k in 0..3 {
            if n[k] == 0 {
                return Err(CoreError::invalid("cells", "at least one cell per axis"));
            }
            if !(lo[k].is_finite() && hi[k].is_finite() && hi[k] > lo[k]) {
                return Err(CoreError::invalid(
                    "box",
                    format!("empty or unbounded extent on axis {}", ["x", "y", "z"][k]),
                ));
            }
        }
        if n.iter().product::<usize>() > 50_000_000 {
            return Err(CoreError::invalid("cells", "more than 5e7 cells"));
        }
        let h = Vec3::new(
            (hi.x - lo.x) / n[0] as Real,
            (hi.y - lo.y) / n[1] as Real,
            (hi.z - lo.z) / n[2] as Real,
        );
        Ok(Grid {
            lo,
            hi,
            n,
            h,
            periodic,
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// True for a grid without cells (never, once built).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of cell `(i, j, k)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }

    /// `(i, j, k)` of a cell index.
    #[inline]
    pub fn coords(&self, c: usize) -> [usize; 3] {
        [
            c % self.n[0],
            (c / self.n[0]) % self.n[1],
            c / (self.n[0] * self.n[1]),
        ]
    }

    /// Centre of a cell, m.
    pub fn centre(&self, c: usize) -> Vec3 {
        let [i, j, k] = self.coords(c);
        Vec3::new(
            self.lo.x + (i as Real + 0.5) * self.h.x,
            self.lo.y + (j as Real + 0.5) * self.h.y,
            self.lo.z + (k as Real + 0.5) * self.h.z,
        )
    }

    /// Volume of one cell, m³.
    #[inline]
    pub fn cell_volume(&self) -> Real {
        self.h.x * self.h.y * self.h.z
    }

    /// The cell containing point `p`, if inside the grid (periodic axes wrap).
    pub fn cell_of(&self, p: &Vec3) -> Option<usize> {
        let mut ijk = [0usize; 3];
        for k in 0..3 {
            let mut t = ((p[k] - self.lo[k]) / self.h[k]).floor();
            if self.periodic[k] {
                t = t.rem_euclid(self.n[k] as Real);
            }
            if !(t >= 0.0 && t < self.n[k] as Real) {
                return None;
            }
            ijk[k] = t as usize;
        }
        Some(self.index(ijk[0], ijk[1], ijk[2]))
    }

    /// Neighbour of cell coordinate `i` on `axis` in direction `+1` / `−1`, wrapping on
    /// periodic axes; `None` at a boundary (and on a periodic axis of a single cell).
    #[inline]
    pub fn step(&self, i: usize, axis: usize, up: bool) -> Option<usize> {
        let n = self.n[axis];
        if up {
            if i + 1 < n {
                Some(i + 1)
            } else if self.periodic[axis] && n > 1 {
                Some(0)
            } else {
                None
            }
        } else if i > 0 {
            Some(i - 1)
        } else if self.periodic[axis] && n > 1 {
            Some(n - 1)
        } else {
            None
        }
    }

    /// Call `f(cell, volume)` for every part of the sphere (centre `p`, radius `r`) inside a
    /// cell; parts outside the grid are left out. Exact volumes (see [`super::overlap`]).
    pub fn pieces(&self, p: &Vec3, r: Real, mut f: impl FnMut(usize, Real)) {
        // Per axis: the range of cell coordinates the sphere spans (unwrapped).
        let mut range = [(0i64, 0i64); 3];
        let mut rel = [0.0; 3];
        // Whether the sphere lies inside the grid and crosses at most one plane per axis.
        let mut simple = true;
        for k in 0..3 {
            let x = p[k] - self.lo[k];
            let (h, n) = (self.h[k], self.n[k] as i64);
            let mut a = floor_int((x - r) / h);
            let mut b = floor_int((x + r) / h);
            // Saturating: a ball far outside the grid gives coordinates near the i64 limits.
            simple &= b.saturating_sub(a) <= 1 && (self.periodic[k] && n > 1 || (a >= 0 && b < n));
            if !self.periodic[k] {
                a = a.max(0);
                b = b.min(n - 1);
                if a > b {
                    return;
                }
            } else if b.saturating_sub(a).saturating_add(1) > n {
                // A ball longer than a periodic grid: count each image once per cell span.
                b = a.saturating_add(n - 1);
            }
            range[k] = (a, b);
            rel[k] = x;
        }
        let vol_full = 4.0 / 3.0 * PI * r * r * r;
        // Cell coordinates outside [0, n) (periodic axes only) are nearly always within one
        // grid length of it: compares first, `rem_euclid` (an integer division) only beyond.
        let wrap = |i: i64, k: usize| -> usize {
            let n = self.n[k] as i64;
            (if (0..n).contains(&i) {
                i
            } else if (-n..0).contains(&i) {
                i + n
            } else if (n..2 * n).contains(&i) {
                i - n
            } else {
                i.rem_euclid(n)
            }) as usize
        };
        if range.iter().all(|&(a, b)| a == b) {
            // One cell on every axis: whole ball unless it sticks out of the grid.
            let inside = (0..3).all(|k| {
                let (a, h) = (range[k].0 as Real, self.h[k]);
                rel[k] - r >= a * h && rel[k] + r <= (a + 1.0) * h
            });
            let c = self.index(
                wrap(range[0].0, 0),
                wrap(range[1].0, 1),
                wrap(range[2].0, 2),
            );
            if inside {
                f(c, vol_full);
                return;
            }
        }
        let inv = 1.0 / r;
        let r3 = r * r * r;
        if simple {
            // Per cut axis: the plane's distance from the centre (radii), and the cells on the
            // centre's side and the far side.
            let (mut u, mut near, mut far, mut axis) =
                ([0.0; 3], [0i64; 3], [0i64; 3], [0usize; 3]);
            let mut m = 0;
            for k in 0..3 {
                let (a, b) = range[k];
                if b > a {
                    let t = (b as Real * self.h[k] - rel[k]) * inv;
                    (u[m], near[m], far[m]) = if t >= 0.0 { (t, a, b) } else { (-t, b, a) };
                    axis[m] = k;
                    m += 1;
                }
            }
            let v = super::overlap::plane_pieces(&u[..m]);
            for (mask, &vm) in v.iter().enumerate().take(1 << m) {
                let mut ijk = [range[0].0, range[1].0, range[2].0];
                for j in 0..m {
                    ijk[axis[j]] = if mask & (1 << j) != 0 {
                        far[j]
                    } else {
                        near[j]
                    };
                }
                if vm > 0.0 {
                    f(
                        self.index(wrap(ijk[0], 0), wrap(ijk[1], 1), wrap(ijk[2], 2)),
                        vm * r3,
                    );
                }
            }
            return;
        }
        let bounds = |i: i64, k: usize| -> (Real, Real) {
            let h = self.h[k];
            (
                (i as Real * h - rel[k]) * inv,
                ((i as Real + 1.0) * h - rel[k]) * inv,
            )
        };
        for iz in range[2].0..=range[2].1 {
            let (z0, z1) = bounds(iz, 2);
            for iy in range[1].0..=range[1].1 {
                let (y0, y1) = bounds(iy, 1);
                for ix in range[0].0..=range[0].1 {
                    let (x0, x1) = bounds(ix, 0);
                    let v = unit_ball_in_box([x0, y0, z0], [x1, y1, z1]) * r3;
                    if v > 0.0 {
                        f(self.index(wrap(ix, 0), wrap(iy, 1), wrap(iz, 2)), v);
                    }
                }
            }
        }
    }
}

/// ⌊x⌋ as an integer, inline (without SSE4.1 `f64::floor` is a libm call, and the porosity
/// pass takes six per ball). Saturates like `as` for values beyond `i64`.
#[inline]
fn floor_int(x: Real) -> i64 {
    let t = x as i64;
    if (t as Real) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}
