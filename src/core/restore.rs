//! Checks of a model read back from a save file. A file can pass its checksums and still hold
//! a state no command could make (a damaged disk block with recomputed checksums, a crafted
//! file); the force pass indexes its arrays without bounds checks, so every invariant it and
//! the rest of the core rely on is checked here, with the same rules the setters apply.

use super::bond::BondSet;
use super::clump::Clumps;
use super::contact::Rolling;
use super::fluid::{Fluid, Mode, Porosity};
use super::math::{finite, Real, Vec3};
use super::measure::Region;
use super::walls::WallShape;
use super::world::World;

/// `Err(what)` unless every component is finite.
fn finite_vec(what: &str, v: &Vec3) -> Result<(), String> {
    if finite(v) {
        Ok(())
    } else {
        Err(format!("{what} not finite"))
    }
}

/// `Err(what)` unless `x` is finite and at least `min`.
fn at_least(what: &str, x: Real, min: Real) -> Result<(), String> {
    if x.is_finite() && x >= min {
        Ok(())
    } else {
        Err(format!("{what} {x} (expected a finite value >= {min})"))
    }
}

impl World {
    /// [`World::check_restored`] with the rigid groups of a save's trailer put in place first
    /// (they are saved after the rest of the model); on error the model is left with none.
    pub fn check_restored_with_rigid(
        &mut self,
        rigid: Vec<super::rigid::RigidGroup>,
    ) -> Result<(), String> {
        self.rigid = rigid;
        let r = self.check_restored();
        if r.is_err() {
            self.rigid.clear();
        }
        r
    }

    /// Check a restored model against every invariant the core relies on (see the module
    /// documentation). `Err` says what is wrong, for a "damaged save" message.
    pub fn check_restored(&self) -> Result<(), String> {
        let groups = self.groups.len();
        if groups == 0 || groups != self.materials.len() || groups > u16::MAX as usize {
            return Err(format!(
                "{groups} groups with {} materials",
                self.materials.len()
            ));
        }
        for (g, m) in self.materials.iter().enumerate() {
            m.validate()
                .map_err(|e| format!("material of group {g}: {e}"))?;
        }
        self.balls.check(groups)?;
        let n = self.balls.len();
        for (k, w) in self.walls.iter().enumerate() {
            let dup = self.walls[..k]
                .iter()
                .any(|o| o.name.eq_ignore_ascii_case(&w.name));
            if dup {
                return Err(format!("two walls named '{}'", w.name));
            }
            let at = |e: String| format!("wall '{}': {e}", w.name);
            World::check_wall(w).map_err(|e| at(e.to_string()))?;
            finite_vec("velocity", &w.vel).map_err(at)?;
            finite_vec("spin", &w.spin).map_err(at)?;
            finite_vec("force", &w.force).map_err(at)?;
            at_least("stiffness sum", w.stiffness_sum, 0.0).map_err(at)?;
            if let WallShape::Rect { u, v, .. } = &w.shape {
                if !(finite(u)
                    && finite(v)
                    && (u.norm() - 1.0).abs() < 1e-6
                    && (v.norm() - 1.0).abs() < 1e-6)
                {
                    return Err(at("rectangle axes not unit vectors".into()));
                }
            }
            if let Some(a) = w.area {
                at_least("area", a, Real::MIN_POSITIVE).map_err(at)?;
            }
            if let Some(s) = &w.servo {
                crate::core::walls::check_servo(s.target, s.gain, s.velocity_max)
                    .map_err(|e| at(e.to_string()))?;
            }
        }
        let d = &self.domain;
        World::check_extent(d.lo, d.hi).map_err(|e| format!("domain: {e}"))?;
        if !d.bounded
            && d.condition
                .iter()
                .any(|c| *c != super::domain::Condition::Open)
        {
            return Err("domain: boundary conditions without an extent".into());
        }
        finite_vec("gravity", &self.gravity)?;
        World::check_timestep(self.timestep).map_err(|e| format!("timestep rule: {e}"))?;
        for (what, x) in [
            ("timestep", self.dt),
            ("last timestep", self.dt_last),
            ("viscous damping", self.viscous_damping),
            ("skin", self.skin_fraction),
        ] {
            at_least(what, x, 0.0)?;
        }
        if self.dt_window_min.is_nan() || self.dt_window_min < 0.0 {
            return Err(format!("critical timestep window {}", self.dt_window_min));
        }
        if !self.time.is_finite() {
            return Err(format!("model time {}", self.time));
        }
        self.neighbors.check(n, self.walls.len())?;
        self.bonds.check(n)?;
        self.clumps.check(self)?;
        self.check_rigid()?;
        for (k, m) in self.measures.iter().enumerate() {
            if m.name.is_empty()
                || self.measures[..k]
                    .iter()
                    .any(|o| o.name.eq_ignore_ascii_case(&m.name))
            {
                return Err(format!(
                    "measurement region '{}' unnamed or named twice",
                    m.name
                ));
            }
            let ok = match &m.region {
                Region::Sphere { center, radius } => Region::sphere(*center, *radius).is_ok(),
                Region::Box { lo, hi } => Region::cuboid(*lo, *hi).is_ok(),
            };
            if !ok {
                return Err(format!("measurement region '{}': bad shape", m.name));
            }
        }
        if let Some(f) = &self.fluid {
            f.check(n).map_err(|e| format!("fluid: {e}"))?;
        }
        Ok(())
    }
}

impl BondSet {
    /// Check restored bonds: pairs of existing balls (dense indices a < b < `balls`), sorted,
    /// each naming valid parameters of its kind, with finite loads.
    fn check(&self, balls: usize) -> Result<(), String> {
        for (k, p) in self.params.iter().enumerate() {
            p.validate()
                .map_err(|e| format!("bond parameters {k}: {e}"))?;
        }
        if self.params.len() > u16::MAX as usize + 1 {
            return Err("too many bond parameter sets".into());
        }
        let mut prev: Option<(u32, u32)> = None;
        for b in &self.list {
            let at = |what: &str| Err(format!("bond ({}, {}): {what}", b.a, b.b));
            if !(b.a < b.b && (b.b as usize) < balls) {
                return at("names no pair of balls");
            }
            if prev.is_some_and(|p| p >= (b.a, b.b)) {
                return at("out of order or twice");
            }
            prev = Some((b.a, b.b));
            match self.params.get(b.param as usize) {
                Some(p) if p.kind == b.kind => {}
                _ => return at("parameters missing or of another kind"),
            }
            if !(b.rest.is_finite()
                && b.force_n.is_finite()
                && b.moment_t.is_finite()
                && finite(&b.force_s)
                && finite(&b.moment_b))
            {
                return at("load not finite");
            }
        }
        Ok(())
    }
}

impl Clumps {
    /// Check restored clumps: ids increasing and below `next_id`, members existing balls of
    /// one clump only, finite rigid-body state, positive mass.
    fn check(&self, w: &World) -> Result<(), String> {
        let mut owner = vec![false; w.balls.len()];
        let mut prev: Option<u32> = None;
        for c in &self.list {
            let at = |what: &str| Err(format!("clump {}: {what}", c.id));
            if prev.is_some_and(|p| p >= c.id) || c.id >= self.next_id {
                return at("id out of order");
            }
            prev = Some(c.id);
            if c.members.is_empty() || c.members.len() != c.offsets.len() {
                return at("members and offsets differ");
            }
            for &id in &c.members {
                match w.balls.index(id) {
                    Some(i) if !owner[i] => owner[i] = true,
                    _ => return at("a member is no ball, or in two clumps"),
                }
            }
            let vecs = [
                c.inertia,
                c.pos,
                c.vel,
                c.ang_mom,
                c.spin,
                c.ball_moment,
                c.force,
                c.torque,
            ];
            let q = c.orient.quaternion();
            if !(vecs.iter().all(finite)
                && c.offsets.iter().all(finite)
                && q.coords.iter().all(|x| x.is_finite()))
            {
                return at("state not finite");
            }
            if (q.norm() - 1.0).abs() > 1e-6 || c.inertia.iter().any(|&x| x < 0.0) {
                return at("orientation or inertia invalid");
            }
            let scalars_ok = [c.density, c.volume, c.mass]
                .iter()
                .all(|x| x.is_finite() && *x > 0.0)
                && c.ball_mass.is_finite()
                && c.damp.is_finite()
                && (0.0..1.0).contains(&c.damp);
            if !scalars_ok {
                return at("mass, volume, density or damping invalid");
            }
        }
        for t in &self.templates {
            let ok = !t.spheres.is_empty()
                && t.spheres
                    .iter()
                    .all(|(p, r)| finite(p) && r.is_finite() && *r > 0.0);
            if !ok {
                return Err(format!("clump template '{}': bad spheres", t.name));
            }
        }
        Ok(())
    }
}

impl Fluid {
    /// Check a restored fluid: settings as the commands accept them, a grid whose cells match
    /// its settings and whose per-cell arrays have one entry per cell, finite fields.
    fn check(&self, balls: usize) -> Result<(), String> {
        let flow = matches!(self.mode, Mode::Grid(_));
        let (interval, cells) = match &self.mode {
            Mode::Gradient(g) => {
                finite_vec("gradient", &g.gradient)?;
                if let Porosity::Fixed(p) = g.porosity {
                    if !(p > 0.0 && p < 1.0) {
                        return Err(format!("porosity {p}"));
                    }
                    if self.grid.is_some() {
                        return Err("a grid with a fixed porosity".into());
                    }
                }
                (g.interval, None)
            }
            Mode::Grid(g) => {
                let ok = g.viscosity.is_finite()
                    && g.viscosity > 0.0
                    && g.density.is_finite()
                    && g.density > 0.0
                    && g.max_iterations > 0
                    && g.tolerance.is_finite()
                    && g.tolerance > 0.0
                    && [g.inlet, g.outlet]
                        .iter()
                        .flatten()
                        .all(|(_, p)| p.is_finite());
                if !ok {
                    return Err("grid settings out of range".into());
                }
                (g.interval, Some(g.cells))
            }
        };
        if interval == 0 {
            return Err("update interval 0".into());
        }
        let ncell = match &self.grid {
            Some(g) => {
                let fresh = super::fluid::grid::Grid::new(g.lo, g.hi, g.n, g.periodic)
                    .map_err(|e| e.to_string())?;
                if fresh.h != g.h || cells.is_some_and(|c| c != g.n) {
                    return Err("grid cells out of step with its settings".into());
                }
                g.len()
            }
            None if flow
                || matches!(&self.mode, Mode::Gradient(g) if g.porosity == Porosity::Local) =>
            {
                return Err("no grid".into())
            }
            None => 0,
        };
        let cl = &self.cells;
        let m = if flow { ncell } else { 0 };
        let lens_ok = [
            cl.solid.len(),
            cl.porosity.len(),
            cl.diameter.len(),
            cl.vbar.len(),
            cl.pressure.len(),
            cl.gradient.len(),
        ]
        .iter()
        .all(|&l| l == ncell)
            && cl.velocity.len() == m
            && cl.beta.len() == m;
        if !lens_ok {
            return Err(format!("per-cell arrays do not match the {ncell} cells"));
        }
        let reals = cl
            .solid
            .iter()
            .chain(&cl.porosity)
            .chain(&cl.diameter)
            .chain(&cl.pressure)
            .chain(&cl.beta);
        let vecs = cl
            .vbar
            .iter()
            .chain(&cl.gradient)
            .chain(&cl.velocity)
            .chain(&self.force);
        if !(reals.into_iter().all(|x| x.is_finite()) && vecs.into_iter().all(finite)) {
            return Err("fields not finite".into());
        }
        if !(self.force.is_empty() || self.force.len() == balls) {
            return Err(format!(
                "{} fluid forces for {balls} balls",
                self.force.len()
            ));
        }
        Ok(())
    }
}

/// Rolling resistance as a save holds it, in a section of its own after the model's main
/// encoding (files written before rolling resistance existed have no such section and load
/// with none).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RollingState {
    /// Rolling properties of each group's material, in group order.
    pub materials: Vec<Rolling>,
    /// Rolling moment of every pair, N·m, per chunk of the contact lists (empty: none).
    pub moments: Vec<Vec<Vec3>>,
}

impl World {
    /// The model's rolling resistance, for a save.
    pub fn rolling_state(&self) -> RollingState {
        RollingState {
            materials: self.materials.iter().map(|m| m.rolling).collect(),
            moments: self.neighbors.rolling_moments(),
        }
    }

    /// Put back the rolling resistance of a save, after [`World::check_restored`] passed: one
    /// valid set of properties per group, and no moments or one finite moment per pair. `Err`
    /// says what is wrong; nothing changes then.
    pub fn restore_rolling(&mut self, state: RollingState) -> Result<(), String> {
        if state.materials.len() != self.materials.len() {
            return Err(format!(
                "rolling properties for {} groups, the model has {}",
                state.materials.len(),
                self.materials.len()
            ));
        }
        for (g, r) in state.materials.iter().enumerate() {
            r.validate()
                .map_err(|e| format!("rolling properties of group {g}: {e}"))?;
        }
        self.neighbors.restore_rolling(state.moments)?;
        for (m, r) in self.materials.iter_mut().zip(state.materials) {
            m.rolling = r;
        }
        self.invalidate_tables();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::world::Timestep;

    /// A restored timestep rule that `World::set_timestep` would refuse is refused, as is
    /// a restored negative timestep (the fields are the core's own: only a save reaches them).
    #[test]
    fn restored_timestep_state_is_checked() {
        let mut w = World::new();
        assert!(w.check_restored().is_ok());
        w.timestep = Timestep::Auto {
            safety: 0.8,
            interval: 0,
        };
        let e = w.check_restored().unwrap_err();
        assert!(e.starts_with("timestep rule: "), "{e}");
        let mut w = World::new();
        w.dt = -1.0;
        let e = w.check_restored().unwrap_err();
        assert!(e.contains("timestep"), "{e}");
    }

    /// Ball and wall state that no setter accepts (outer layers cannot write it) is refused
    /// in a restored model with the ball or wall and what is wrong.
    #[test]
    fn restored_ball_and_wall_state_is_checked() {
        let mut w = World::new();
        w.add_wall(crate::core::walls::Wall::new(
            "floor",
            WallShape::Plane,
            Vec3::zeros(),
            crate::core::vec3(0.0, 0.0, 1.0),
        ))
        .unwrap();
        for k in 0..5 {
            w.add_ball(
                crate::core::vec3(0.01 * k as f64, 0.0, 0.005),
                0.005,
                2650.0,
                0,
            )
            .unwrap();
        }
        w.check_restored().unwrap();
        type Damage = fn(&mut World);
        let cases: [(Damage, &str); 4] = [
            (|d| d.balls.radius[2] = -1.0, "ball 2: radius -1 m"),
            (|d| d.balls.mass[4] = Real::INFINITY, "ball 4: mass inf kg"),
            (|d| d.balls.group[1] = 7, "ball 1: group 7 of 1"),
            (|d| d.walls[0].normal = Vec3::zeros(), "wall 'floor': "),
        ];
        for (damage, what) in cases {
            let mut d = w.clone();
            damage(&mut d);
            let e = d.check_restored().unwrap_err();
            assert!(e.contains(what), "{what}: {e}");
        }
    }

    /// A save's rigid groups are checked with the rest of the model; a damaged one is refused
    /// with its name and leaves the model with none.
    #[test]
    fn restored_rigid_groups_are_checked() {
        use crate::core::rigid::RigidServoSpec;
        use crate::core::walls::ServoTarget;
        let mut w = World::new();
        for k in 0..2 {
            w.add_ball(
                crate::core::vec3(0.01 * k as f64, 0.0, 0.0),
                0.005,
                2650.0,
                0,
            )
            .unwrap();
        }
        let spec = RigidServoSpec {
            balls: Some(vec![0, 1]),
            direction: Some(crate::core::vec3(0.0, 0.0, -1.0)),
            area: Some(1e-4),
            target: Some(ServoTarget::Stress(1e3)),
            gain: Some(0.5),
            velocity_max: Some(0.1),
        };
        w.set_rigid_servo("platen", spec).unwrap();
        let groups = std::mem::take(&mut w.rigid);
        let mut ok = w.clone();
        ok.check_restored_with_rigid(groups.clone()).unwrap();
        assert_eq!(ok.rigid, groups);
        type Damage = fn(&mut crate::core::rigid::RigidGroup);
        let cases: [(Damage, &str); 2] = [
            (|g| g.direction = Vec3::zeros(), "rigid group 'platen': "),
            (|g| g.area = None, "area"),
        ];
        for (damage, what) in cases {
            let mut bad = groups.clone();
            damage(&mut bad[0]);
            let mut d = w.clone();
            let e = d.check_restored_with_rigid(bad).unwrap_err();
            assert!(e.contains(what), "{what}: {e}");
            assert!(d.rigid.is_empty());
        }
    }

    /// Restored contact lists the force pass could not index safely are refused with what is
    /// wrong: a pair naming a ball beyond the lists' ball count, offsets out of order, an
    /// offset table of the wrong length.
    #[test]
    fn restored_contact_lists_are_checked() {
        let mut w = World::new();
        for k in 0..4 {
            w.add_ball(
                crate::core::vec3(0.0, 0.0, 1.9e-3 * k as f64),
                1e-3,
                2650.0,
                0,
            )
            .unwrap();
        }
        w.ensure_neighbors().unwrap();
        assert!(w.neighbors.chunks[0].other.len() >= 3);
        w.check_restored().unwrap();
        let damaged = |f: fn(&mut World)| {
            let mut d = w.clone();
            f(&mut d);
            d.check_restored().unwrap_err()
        };
        let e = damaged(|d| *d.neighbors.chunks[0].other.last_mut().unwrap() = 4);
        assert!(e.contains("names no valid ball"), "{e}");
        let e = damaged(|d| d.neighbors.chunks[0].off.swap(1, 2));
        assert!(e.contains("out of order"), "{e}");
        let e = damaged(|d| {
            d.neighbors.chunks[0].off.pop();
        });
        assert!(e.contains("offsets for 4 balls"), "{e}");
    }
}
