//! Spheres as structure-of-arrays: dense indices for the hot loop, stable ids for users.

use super::math::{Real, Vec3, PI};
use serde::{Deserialize, Serialize};

/// Per-component fixity bits: a fixed component keeps its velocity (or spin) as set.
pub mod fix {
    /// x velocity fixed.
    pub const VX: u8 = 1;
    /// y velocity fixed.
    pub const VY: u8 = 2;
    /// z velocity fixed.
    pub const VZ: u8 = 4;
    /// All velocity components.
    pub const VEL: u8 = VX | VY | VZ;
    /// x spin fixed.
    pub const WX: u8 = 8;
    /// y spin fixed.
    pub const WY: u8 = 16;
    /// z spin fixed.
    pub const WZ: u8 = 32;
    /// All spin components.
    pub const SPIN: u8 = WX | WY | WZ;
    /// Every velocity and spin component: the ball moves only as its velocity is set and
    /// costs no integration at rest. It still pairs with every ball it touches, another such
    /// ball included (a rigid group's internal contacts, which cancel in its resultant).
    pub const ALL: u8 = VEL | SPIN;
}

/// Default density of new balls, kg/m³ (quartz sand).
pub const DEFAULT_DENSITY: Real = 2650.0;
/// Default local damping of new balls, dimensionless: 0, as in PFC 5 and later, so impacts and
/// dynamic tests are undamped unless asked for; quasi-static workflows set 0.7 (PFC's
/// recommended value) explicitly.
pub const DEFAULT_LOCAL_DAMPING: Real = 0.0;

/// One per-ball array of [`Balls`]: read and written element by element like a slice
/// (`balls.pos[i] = p`, `balls.vel.iter()`), but its length changes only through `Balls`' own
/// methods, so every array keeps the ball count the force pass's unchecked indexing relies on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Column<T>(Vec<T>);

impl<T> std::ops::Deref for Column<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T> std::ops::DerefMut for Column<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.0
    }
}

impl<'a, T> IntoIterator for &'a Column<T> {
    type Item = &'a T;
    type IntoIter = std::slice::Iter<'a, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl<'a, T> IntoIterator for &'a mut Column<T> {
    type Item = &'a mut T;
    type IntoIter = std::slice::IterMut<'a, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter_mut()
    }
}

impl<T> Column<T> {
    /// The capacity, for the memory report.
    pub fn capacity(&self) -> usize {
        self.0.capacity()
    }
}

/// Sentinel in the id → index table for a deleted ball.
const NO_INDEX: u32 = u32::MAX;

/// All balls of the model. Index `i` (dense, changes when balls are deleted) addresses every
/// array; `id` is stable for the ball's life and is what users and scripts hold.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Balls {
    /// Stable id of each ball.
    pub id: Column<u32>,
    /// Centre position, m.
    pub pos: Column<Vec3>,
    /// Translational velocity, m/s (at the half step of the leapfrog scheme).
    pub vel: Column<Vec3>,
    /// Angular velocity, rad/s.
    pub spin: Column<Vec3>,
    /// Resultant force from the last force pass (contacts, body forces, damping), N.
    pub force: Column<Vec3>,
    /// Resultant moment from the last force pass, N·m.
    pub torque: Column<Vec3>,
    /// Radius, m.
    pub radius: Column<Real>,
    /// Mass, kg (density × volume; kept rather than density so the hot loop divides once).
    pub mass: Column<Real>,
    /// Local non-viscous damping coefficient α, dimensionless in [0, 1).
    pub damp: Column<Real>,
    /// Externally applied force (user loads), N. Empty until a ball gets one (memory:
    /// most models never apply any); read it with [`Balls::applied`].
    pub force_applied: Column<Vec3>,
    /// Fixity bits, see [`fix`].
    pub fixity: Column<u8>,
    /// Group index into the world's group names.
    pub group: Column<u16>,
    /// id → index table (`u32::MAX` for deleted ids).
    index_of_id: Vec<u32>,
}

/// Write access to the balls from outside the core ([`World::balls_mut`]): it reads as
/// [`Balls`] (it dereferences to them) and writes the free state, velocities and spins
/// element by element ([`BallsMut::vel_mut`], [`BallsMut::spin_mut`] give slices) and applied
/// forces ([`BallsMut::set_applied`]). It hands out no `&mut Balls` and no array whose length
/// can change, so the balls cannot be resized, replaced or swapped with another model's
/// through it: every array keeps the ball count the force pass's unchecked indexing relies on.
/// Radius, density, damping, position, fixity and group change through `World`'s checked
/// setters.
///
/// [`World::balls_mut`]: crate::core::World::balls_mut
pub struct BallsMut<'a>(&'a mut Balls);

impl std::ops::Deref for BallsMut<'_> {
    type Target = Balls;
    fn deref(&self) -> &Balls {
        self.0
    }
}

impl<'a> BallsMut<'a> {
    /// The view of `balls` (the core's own).
    pub(in crate::core) fn new(balls: &'a mut Balls) -> Self {
        BallsMut(balls)
    }

    /// Translational velocities, m/s, by index.
    pub fn vel_mut(&mut self) -> &mut [Vec3] {
        &mut self.0.vel
    }

    /// Angular velocities, rad/s, by index.
    pub fn spin_mut(&mut self) -> &mut [Vec3] {
        &mut self.0.spin
    }

    /// Set the externally applied force on ball `i`, N (see [`Balls::set_applied`]).
    pub fn set_applied(&mut self, i: usize, f: Vec3) {
        self.0.set_applied(i, f)
    }
}

/// What a new ball is made of.
#[derive(Clone, Debug)]
pub struct BallSpec {
    /// Centre, m.
    pub pos: Vec3,
    /// Radius, m.
    pub radius: Real,
    /// Density, kg/m³.
    pub density: Real,
    /// Group index.
    pub group: u16,
    /// Local damping coefficient α.
    pub damp: Real,
}

impl Balls {
    /// Number of balls.
    #[inline]
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no balls.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Make room for `additional` more balls without over-allocating (memory is a benchmarked
    /// figure; doubling growth would leave up to half of each array unused). Panics when the
    /// memory is not there: [`Balls::try_reserve_exact`] reports it instead.
    pub fn reserve_exact(&mut self, additional: usize) {
        self.try_reserve_exact(additional)
            .expect("memory for the ball arrays");
    }

    /// [`Balls::reserve_exact`], with an allocation failure returned as an error (some arrays
    /// may then have grown; no ball has changed).
    pub fn try_reserve_exact(
        &mut self,
        additional: usize,
    ) -> Result<(), std::collections::TryReserveError> {
        self.id.0.try_reserve_exact(additional)?;
        self.pos.0.try_reserve_exact(additional)?;
        self.vel.0.try_reserve_exact(additional)?;
        self.spin.0.try_reserve_exact(additional)?;
        self.force.0.try_reserve_exact(additional)?;
        self.torque.0.try_reserve_exact(additional)?;
        self.radius.0.try_reserve_exact(additional)?;
        self.mass.0.try_reserve_exact(additional)?;
        self.damp.0.try_reserve_exact(additional)?;
        self.fixity.0.try_reserve_exact(additional)?;
        self.group.0.try_reserve_exact(additional)?;
        self.index_of_id.try_reserve_exact(additional)?;
        if !self.force_applied.is_empty() {
            self.force_applied.0.try_reserve_exact(additional)?;
        }
        Ok(())
    }

    /// Append a ball; returns its stable id.
    pub(in crate::core) fn push(&mut self, spec: &BallSpec) -> u32 {
        let id = self.index_of_id.len() as u32;
        self.index_of_id.push(self.id.len() as u32);
        self.id.0.push(id);
        self.pos.0.push(spec.pos);
        self.vel.0.push(Vec3::zeros());
        self.spin.0.push(Vec3::zeros());
        self.force.0.push(Vec3::zeros());
        self.torque.0.push(Vec3::zeros());
        self.radius.0.push(spec.radius);
        self.mass.0.push(spec.density * volume(spec.radius));
        self.damp.0.push(spec.damp);
        if !self.force_applied.is_empty() {
            self.force_applied.0.push(Vec3::zeros());
        }
        self.fixity.0.push(0);
        self.group.0.push(spec.group);
        id
    }

    /// Check restored arrays: one entry per ball in each (the applied forces: none or one
    /// per ball), ids unique and matching the id → index table, finite state, radii and masses
    /// finite and > 0, damping in [0, 1), groups below `groups`. `Err` says what is wrong.
    pub fn check(&self, groups: usize) -> Result<(), String> {
        let n = self.len();
        let lens = [
            self.pos.len(),
            self.vel.len(),
            self.spin.len(),
            self.force.len(),
            self.torque.len(),
            self.radius.len(),
            self.mass.len(),
            self.damp.len(),
            self.fixity.len(),
            self.group.len(),
        ];
        if lens.iter().any(|&l| l != n)
            || !(self.force_applied.is_empty() || self.force_applied.len() == n)
        {
            return Err(format!("ball arrays of different lengths ({n} ids)"));
        }
        if self.index_of_id.len() > u32::MAX as usize {
            return Err("too many ball ids".into());
        }
        let mut live = 0usize;
        for (id, &i) in self.index_of_id.iter().enumerate() {
            if i != NO_INDEX {
                live += 1;
                if i as usize >= n || self.id[i as usize] as usize != id {
                    return Err(format!("ball id {id} indexes no ball of that id"));
                }
            }
        }
        if live != n {
            return Err(format!("{n} balls but {live} live ids (an id used twice)"));
        }
        let vec_ok = |v: &[Vec3]| v.iter().position(|x| !x.iter().all(|c| c.is_finite()));
        for (name, v) in [
            ("position", &self.pos),
            ("velocity", &self.vel),
            ("spin", &self.spin),
            ("force", &self.force),
            ("moment", &self.torque),
            ("applied force", &self.force_applied),
        ] {
            if let Some(i) = vec_ok(v) {
                return Err(format!("ball {}: {name} not finite", self.id[i]));
            }
        }
        for i in 0..n {
            let (r, m, d) = (self.radius[i], self.mass[i], self.damp[i]);
            let why = if !(r.is_finite() && r > 0.0) {
                format!("radius {r} m")
            } else if !(m.is_finite() && m > 0.0) {
                format!("mass {m} kg")
            } else if !(d.is_finite() && (0.0..1.0).contains(&d)) {
                format!("local damping {d}")
            } else if self.group[i] as usize >= groups {
                format!("group {} of {groups}", self.group[i])
            } else if self.fixity[i] & !(fix::VEL | fix::SPIN) != 0 {
                format!("fixity bits {:#x}", self.fixity[i])
            } else {
                continue;
            };
            return Err(format!("ball {}: {why}", self.id[i]));
        }
        Ok(())
    }

    /// Dense index of a ball id, if it exists.
    #[inline]
    pub fn index(&self, id: u32) -> Option<usize> {
        match self.index_of_id.get(id as usize) {
            Some(&i) if i != NO_INDEX => Some(i as usize),
            _ => None,
        }
    }

    /// The next id `push` will hand out.
    pub fn next_id(&self) -> u32 {
        self.index_of_id.len() as u32
    }

    /// Applied force on ball `i`, N.
    #[inline]
    pub fn applied(&self, i: usize) -> Vec3 {
        self.force_applied
            .get(i)
            .copied()
            .unwrap_or_else(Vec3::zeros)
    }

    /// Set the applied force on ball `i`, N.
    pub fn set_applied(&mut self, i: usize, f: Vec3) {
        if self.force_applied.is_empty() {
            if f == Vec3::zeros() {
                return;
            }
            self.force_applied = Column(vec![Vec3::zeros(); self.len()]);
        }
        self.force_applied[i] = f;
    }

    /// Moment of inertia of ball `i` about its centre, kg·m² (solid sphere, 2/5 m R²).
    #[inline]
    pub fn inertia(&self, i: usize) -> Real {
        0.4 * self.mass[i] * self.radius[i] * self.radius[i]
    }

    /// Density of ball `i`, kg/m³.
    pub fn density(&self, i: usize) -> Real {
        self.mass[i] / volume(self.radius[i])
    }

    /// Delete the balls whose `keep[i]` is false, keeping the order of the others.
    /// Returns the old-index → new-index map (`u32::MAX` for deleted).
    pub(in crate::core) fn retain(&mut self, keep: &[bool]) -> Vec<u32> {
        let mut map = vec![NO_INDEX; self.len()];
        let mut next = 0u32;
        for (i, &k) in keep.iter().enumerate() {
            if k {
                map[i] = next;
                next += 1;
            }
        }
        fn compact<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut j = 0;
            for i in 0..v.len() {
                if keep[i] {
                    v[j] = v[i];
                    j += 1;
                }
            }
            v.truncate(j);
        }
        for &id in self.id.iter() {
            let old = self.index_of_id[id as usize] as usize;
            self.index_of_id[id as usize] = map[old];
        }
        compact(&mut self.id.0, keep);
        compact(&mut self.pos.0, keep);
        compact(&mut self.vel.0, keep);
        compact(&mut self.spin.0, keep);
        compact(&mut self.force.0, keep);
        compact(&mut self.torque.0, keep);
        compact(&mut self.radius.0, keep);
        compact(&mut self.mass.0, keep);
        compact(&mut self.damp.0, keep);
        if !self.force_applied.is_empty() {
            compact(&mut self.force_applied.0, keep);
        }
        compact(&mut self.fixity.0, keep);
        compact(&mut self.group.0, keep);
        map
    }

    /// Bytes held by the ball arrays (capacity, not length).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.id.capacity() * 4
            + (self.pos.capacity()
                + self.vel.capacity()
                + self.spin.capacity()
                + self.force.capacity()
                + self.torque.capacity()
                + self.force_applied.capacity())
                * size_of::<Vec3>()
            + (self.radius.capacity() + self.mass.capacity() + self.damp.capacity()) * 8
            + self.fixity.capacity()
            + self.group.capacity() * 2
            + self.index_of_id.capacity() * 4
    }
}

/// Volume of a sphere of radius `r`, m³.
#[inline]
pub fn volume(r: Real) -> Real {
    4.0 / 3.0 * PI * r * r * r
}

#[cfg(test)]
mod column_tests {
    use super::*;

    fn two() -> Balls {
        let mut b = Balls::default();
        for x in [0.0, 1.0] {
            b.push(&BallSpec {
                pos: Vec3::new(x, 0.0, 0.0),
                radius: 0.1,
                density: DEFAULT_DENSITY,
                group: 0,
                damp: 0.0,
            });
        }
        b
    }

    /// Outside the core the arrays are slices (no push or pop): only the core's own methods
    /// change the ball count, so a restored file is the one way to unequal lengths, and
    /// `check` refuses it.
    #[test]
    fn unequal_arrays_are_refused_by_check() {
        let mut b = two();
        assert!(b.check(1).is_ok());
        b.pos[1] = Vec3::new(2.0, 0.0, 0.0); // element writes stay allowed
        assert_eq!(b.pos.len(), 2);
        b.pos.0.pop();
        let e = b.check(1).unwrap_err();
        assert!(e.contains("ball arrays of different lengths"), "{e}");
    }
}
