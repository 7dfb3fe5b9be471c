//! The model domain: an axis-aligned box with a boundary condition per axis.

use super::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// What happens to a ball at a domain face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Condition {
    /// Nothing: the box only bounds the contact grid.
    Open,
    /// Balls whose centre leaves the box along this axis are deleted and counted as produced.
    Destroy,
    /// Positions wrap and contacts act across the boundary (minimum image).
    Periodic,
    /// A ball reaching the face stops there: position clamped, that velocity component zeroed.
    Stop,
}

/// The domain box. `None` extent means unbounded (the contact grid follows the balls).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Domain {
    /// Lower corner, m.
    pub lo: Vec3,
    /// Upper corner, m.
    pub hi: Vec3,
    /// Condition per axis (x, y, z).
    pub condition: [Condition; 3],
    /// Balls produced (deleted at a destroy face), per face: [x-, x+, y-, y+, z-, z+]. A ball
    /// that leaves through an edge or corner counts once, at the face its centre overshoots
    /// most (ties: the first face in this order).
    pub produced: [u64; 6],
    /// Whether an extent was set at all.
    pub bounded: bool,
}

impl Default for Domain {
    fn default() -> Self {
        Domain {
            lo: Vec3::repeat(-1e30),
            hi: Vec3::repeat(1e30),
            condition: [Condition::Open; 3],
            produced: [0; 6],
            bounded: false,
        }
    }
}

impl Domain {
    /// Side length along `axis`, m.
    pub fn length(&self, axis: usize) -> Real {
        self.hi[axis] - self.lo[axis]
    }

    /// True when the axis is periodic.
    #[inline]
    pub fn periodic(&self, axis: usize) -> bool {
        self.condition[axis] == Condition::Periodic
    }

    /// Minimum-image separation `a − b` on periodic axes.
    #[inline]
    pub fn separation(&self, a: &Vec3, b: &Vec3, periodic: &[Option<Real>; 3]) -> Vec3 {
        let mut d = a - b;
        for k in 0..3 {
            if let Some(len) = periodic[k] {
                // round(q) is 0 below one half: skip the libm call for the near pairs (the
                // force pass's), with the same result.
                let q = d[k] / len;
                if q.abs() >= 0.5 {
                    d[k] -= len * q.round();
                }
            }
        }
        d
    }

    /// Periodic lengths per axis (`None` for non-periodic axes).
    pub fn periodic_lengths(&self) -> [Option<Real>; 3] {
        let mut p = [None; 3];
        for (k, slot) in p.iter_mut().enumerate() {
            if self.periodic(k) {
                *slot = Some(self.length(k));
            }
        }
        p
    }

    /// Total balls produced at destroy faces.
    pub fn produced_total(&self) -> u64 {
        self.produced.iter().sum()
    }
}
