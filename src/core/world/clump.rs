//! Clumps in the model: creating, generating, moving and deleting them (see [`crate::core::clump`]).

use super::World;
use crate::core::balls::fix;
use crate::core::clump::*;
use crate::core::error::{non_negative, positive, CoreError, CoreResult};
use crate::core::generate::CellGrid;
use crate::core::math::{finite, Quat, Real, Vec3, PI};

impl World {
    /// Create a clump: its spheres become balls (damping 0, their own sphere masses at the
    /// clump's density), the body gets the union's mass properties. Returns its id.
    pub fn add_clump(&mut self, spec: &ClumpSpec) -> CoreResult<u32> {
        positive("scale", spec.scale)?;
        positive("density", spec.density)?;
        if !finite(&spec.position) || !finite(&spec.rotation) {
            return Err(CoreError::invalid("position", "components must be finite"));
        }
        if spec.spheres.is_empty() {
            return Err(CoreError::invalid(
                "spheres",
                "a clump needs at least one sphere",
            ));
        }
        for (c, r) in &spec.spheres {
            if !finite(c) {
                return Err(CoreError::invalid(
                    "spheres",
                    "sphere centres must be finite",
                ));
            }
            positive("sphere radius", *r)?;
        }
        if spec.group as usize >= self.groups.len() {
            return Err(CoreError::NotFound {
                kind: "group",
                name: spec.group.to_string(),
            });
        }
        let props = match &spec.props {
            Some(p) => p.clone(),
            None => mass_properties(&spec.spheres, DEFAULT_RAYS),
        };
        let s = spec.scale;
        let (moments, axes) = principal_axes(&props.inertia);
        let rot = Quat::from_scaled_axis(spec.rotation);
        let body = Quat::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(axes));
        let orient = rot * body;
        let offsets: Vec<Vec3> = spec
            .spheres
            .iter()
            .map(|(c, _)| body.inverse_transform_vector(&((c - props.centroid) * s)))
            .collect();
        let id = self.clumps.next_id;
        let mut members = Vec::with_capacity(offsets.len());
        let (mut ball_mass, mut ball_moment) = (0.0, Vec3::zeros());
        for (k, (_, r)) in spec.spheres.iter().enumerate() {
            let x = spec.position + orient.transform_vector(&offsets[k]);
            let bid = self.add_ball(x, r * s, spec.density, spec.group)?;
            let i = self.balls.index(bid).expect("just added");
            self.balls.damp[i] = 0.0;
            ball_mass += self.balls.mass[i];
            ball_moment += offsets[k] * self.balls.mass[i];
            members.push(bid);
        }
        let s5 = s * s * s * s * s;
        let clump = Clump {
            id,
            members,
            offsets,
            density: spec.density,
            volume: props.volume * s * s * s,
            mass: spec.density * props.volume * s * s * s,
            inertia: moments * (spec.density * s5),
            pos: spec.position,
            orient,
            vel: Vec3::zeros(),
            ang_mom: Vec3::zeros(),
            spin: Vec3::zeros(),
            damp: super::DEFAULT_LOCAL_DAMPING,
            ball_mass,
            ball_moment,
            force: Vec3::zeros(),
            torque: Vec3::zeros(),
            fixity: 0,
        };
        self.clumps.list.push(clump);
        self.clumps.next_id += 1;
        self.neighbors.dirty = true;
        Ok(id)
    }

    /// Add (or replace) a named template.
    pub fn add_clump_template(
        &mut self,
        name: &str,
        spheres: Vec<(Vec3, Real)>,
    ) -> CoreResult<usize> {
        if name.is_empty() {
            return Err(CoreError::invalid("name", "a template needs a name"));
        }
        let t = ClumpTemplate::new(name, spheres)?;
        match self.clumps.template(name) {
            Some(k) => {
                self.clumps.templates[k] = t;
                Ok(k)
            }
            None => {
                self.clumps.templates.push(t);
                Ok(self.clumps.templates.len() - 1)
            }
        }
    }

    /// Clump `k` (an index into the clump list), or `NotFound`.
    fn clump_mut(&mut self, k: usize) -> CoreResult<&mut Clump> {
        self.clumps
            .list
            .get_mut(k)
            .ok_or_else(|| CoreError::NotFound {
                kind: "clump",
                name: k.to_string(),
            })
    }

    /// Set a clump's velocity (m/s) and/or spin (rad/s, world frame); its spheres follow now.
    pub fn set_clump_motion(
        &mut self,
        k: usize,
        vel: Option<Vec3>,
        spin: Option<Vec3>,
    ) -> CoreResult<()> {
        let c = self.clump_mut(k)?;
        if let Some(v) = vel {
            if !finite(&v) {
                return Err(CoreError::invalid("velocity", "components must be finite"));
            }
            c.vel = v;
        }
        if let Some(w) = spin {
            if !finite(&w) {
                return Err(CoreError::invalid("spin", "components must be finite"));
            }
            c.set_spin(w);
        }
        self.sync_clump(k);
        Ok(())
    }

    /// Set a clump's local damping α ∈ [0, 1).
    pub fn set_clump_damping(&mut self, k: usize, alpha: Real) -> CoreResult<()> {
        if !(alpha.is_finite() && (0.0..1.0).contains(&alpha)) {
            return Err(CoreError::invalid(
                "damp",
                format!("expected 0 <= alpha < 1, got {alpha}"),
            ));
        }
        let c = self.clump_mut(k)?;
        c.damp = alpha;
        Ok(())
    }

    /// Move a clump's centre of mass to `pos` (m); its spheres follow.
    pub fn set_clump_position(&mut self, k: usize, pos: Vec3) -> CoreResult<()> {
        if !finite(&pos) {
            return Err(CoreError::invalid("position", "components must be finite"));
        }
        let c = self.clump_mut(k)?;
        c.pos = pos;
        self.sync_clump(k);
        self.neighbors.dirty = true;
        Ok(())
    }

    /// Fix or free a clump's velocity (`vel`) and/or spin (`spin`).
    pub fn set_clump_fixity(
        &mut self,
        k: usize,
        vel: Option<bool>,
        spin: Option<bool>,
    ) -> CoreResult<()> {
        let c = self.clump_mut(k)?;
        if let Some(f) = vel {
            c.fixity = if f {
                c.fixity | fix::VEL
            } else {
                c.fixity & !fix::VEL
            };
        }
        if let Some(f) = spin {
            c.fixity = if f {
                c.fixity | fix::SPIN
            } else {
                c.fixity & !fix::SPIN
            };
        }
        Ok(())
    }

    /// Delete clumps (indices) with their spheres.
    pub fn delete_clumps(&mut self, ks: &[usize]) {
        let mut idx = Vec::new();
        for &k in ks {
            if let Some(c) = self.clumps.list.get(k) {
                idx.extend(c.members.iter().filter_map(|&id| self.balls.index(id)));
            }
        }
        let mut ks = ks.to_vec();
        ks.sort_unstable();
        ks.dedup();
        for &k in ks.iter().rev() {
            if k < self.clumps.list.len() {
                self.clumps.list.remove(k);
            }
        }
        self.delete_balls(&idx);
    }

    /// Place clump k's spheres from the body's state.
    pub(crate) fn sync_clump(&mut self, k: usize) {
        let periodic = self.domain.periodic_lengths();
        let c = &self.clumps.list[k];
        for (m, &id) in c.members.iter().enumerate() {
            let Some(i) = self.balls.index(id) else {
                continue;
            };
            let r = c.orient.transform_vector(&c.offsets[m]);
            self.balls.pos[i] = wrap(c.pos + r, &self.domain, &periodic);
            self.balls.vel[i] = c.vel + c.spin.cross(&r);
            self.balls.spin[i] = c.spin;
        }
    }

    /// Called after balls were deleted: drop the deleted spheres from their clumps (ids in
    /// `gone`), recompute the mass properties of clumps that lost some, remove empty clumps.
    pub(crate) fn clumps_after_delete(&mut self, gone: &[u32]) {
        if self.clumps.list.is_empty() || gone.is_empty() {
            return;
        }
        let mut gone = gone.to_vec();
        gone.sort_unstable();
        let mut changed = Vec::new();
        for c in self.clumps.list.iter_mut() {
            let before = c.members.len();
            let mut m = 0;
            while m < c.members.len() {
                if gone.binary_search(&c.members[m]).is_ok() {
                    c.members.remove(m);
                    c.offsets.remove(m);
                } else {
                    m += 1;
                }
            }
            if c.members.len() != before && !c.members.is_empty() {
                changed.push(c.id);
            }
        }
        self.clumps.list.retain(|c| !c.members.is_empty());
        for id in changed {
            if let Some(k) = self.clumps.index(id) {
                self.recompute_clump(k);
            }
        }
    }

    /// Recompute clump k's mass properties from its current spheres, keeping its momentum and
    /// angular momentum.
    fn recompute_clump(&mut self, k: usize) {
        let c = &self.clumps.list[k];
        let mut spheres = Vec::with_capacity(c.members.len());
        let mut idx = Vec::with_capacity(c.members.len());
        for (m, &id) in c.members.iter().enumerate() {
            if let Some(i) = self.balls.index(id) {
                spheres.push((c.offsets[m], self.balls.radius[i]));
                idx.push(i);
            }
        }
        let props = mass_properties(&spheres, DEFAULT_RAYS);
        let vol_new = props.volume;
        let c = &mut self.clumps.list[k];
        let (moments, axes) = principal_axes(&props.inertia);
        let body = Quat::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(axes));
        let shift = c.orient.transform_vector(&props.centroid);
        c.pos += shift;
        c.orient *= body;
        let mut ball_mass = 0.0;
        let mut ball_moment = Vec3::zeros();
        for (m, (o, _)) in spheres.iter().enumerate() {
            c.offsets[m] = body.inverse_transform_vector(&(o - props.centroid));
            let mi = self.balls.mass[idx[m]];
            ball_mass += mi;
            ball_moment += c.offsets[m] * mi;
        }
        c.volume = vol_new;
        c.mass = c.density * vol_new;
        c.inertia = moments * c.density;
        c.ball_mass = ball_mass;
        c.ball_moment = ball_moment;
        c.spin = c.omega(&c.orient.clone(), &c.ang_mom.clone());
    }

    /// The rigid-body stage (after the balls' integration): sum, integrate, place the spheres.
    /// Returns the largest sphere speed, m/s.
    pub(crate) fn integrate_clumps(&mut self, kick: Real, dt: Real) -> Real {
        if self.clumps.list.is_empty() {
            return 0.0;
        }
        let periodic = self.domain.periodic_lengths();
        let g = self.gravity;
        let b = &mut self.balls;
        let mut max_speed: Real = 0.0;
        for c in self.clumps.list.iter_mut() {
            // Resultant about the centre of mass (the arms are the body offsets, exactly).
            let mut f = Vec3::zeros();
            let mut t = Vec3::zeros();
            for (m, &id) in c.members.iter().enumerate() {
                let r = c.orient.transform_vector(&c.offsets[m]);
                if let Some(i) = b.index(id) {
                    f += b.force[i];
                    t += r.cross(&b.force[i]) + b.torque[i];
                }
            }
            // Gravity: M g at the centre instead of each sphere's m_i g at its centre.
            f += g * (c.mass - c.ball_mass);
            t -= c.orient.transform_vector(&c.ball_moment).cross(&g);
            let (v, w) = (c.vel, c.spin);
            if c.damp > 0.0 {
                for k in 0..3 {
                    f[k] -= c.damp * f[k].abs() * sign(v[k]);
                    t[k] -= c.damp * t[k].abs() * sign(w[k]);
                }
            }
            c.force = f;
            c.torque = t;
            // Kicks over `kick` (between half steps), drifts over `dt`, as for balls.
            if c.fixity & fix::VEL == 0 {
                c.vel += f * (kick / c.mass);
            }
            if c.fixity & fix::SPIN == 0 {
                c.ang_mom += t * kick;
                let w0 = c.omega(&c.orient, &c.ang_mom);
                let q_half = Quat::from_scaled_axis(w0 * (0.5 * dt)) * c.orient;
                c.spin = c.omega(&q_half, &c.ang_mom);
            } else {
                // A fixed spin keeps ω; L follows it.
                c.ang_mom = c.inertia_world() * c.spin;
            }
            let mut q = Quat::from_scaled_axis(c.spin * dt) * c.orient;
            q.renormalize();
            c.orient = q;
            c.pos += c.vel * dt;
            // Periodic axes: keep the centre inside the domain.
            c.pos = wrap(c.pos, &self.domain, &periodic);
            for (m, &id) in c.members.iter().enumerate() {
                let Some(i) = b.index(id) else { continue };
                let r = c.orient.transform_vector(&c.offsets[m]);
                b.pos[i] = wrap(c.pos + r, &self.domain, &periodic);
                let vi = c.vel + c.spin.cross(&r);
                b.vel[i] = vi;
                b.spin[i] = c.spin;
                max_speed = max_speed.max(vi.norm());
            }
        }
        max_speed
    }

    /// `clump generate`: up to `number` clumps of a template at random positions (centre of
    /// mass), random orientations and scales, none of whose spheres overlaps an existing ball
    /// or another new sphere, every sphere inside the box.
    pub fn generate_clumps(&mut self, spec: &ClumpGenerateSpec) -> CoreResult<ClumpGenerateReport> {
        self.in_group(spec.group.as_deref(), None, |w, group| {
            w.generate_clumps_in(spec, group)
        })
    }

    fn generate_clumps_in(
        &mut self,
        spec: &ClumpGenerateSpec,
        group: u16,
    ) -> CoreResult<ClumpGenerateReport> {
        let t = self
            .clumps
            .templates
            .get(spec.template)
            .cloned()
            .ok_or_else(|| CoreError::NotFound {
                kind: "clump template",
                name: spec.template.to_string(),
            })?;
        if spec.number == 0 {
            return Err(CoreError::invalid("number", "expected at least 1 clump"));
        }
        positive("scale", spec.scale.0)?;
        positive("scale", spec.scale.1)?;
        if spec.scale.1 < spec.scale.0 {
            return Err(CoreError::invalid(
                "scale",
                "upper scale below the lower one",
            ));
        }
        positive("density", spec.density)?;
        non_negative("tries", spec.tries as Real)?;
        for k in 0..3 {
            if !(spec.lo[k].is_finite() && spec.hi[k].is_finite() && spec.hi[k] > spec.lo[k]) {
                return Err(CoreError::invalid(
                    "box",
                    "bounds must be finite, upper above lower",
                ));
            }
        }
        // Extent of the template about its centroid.
        let reach_t = t
            .spheres
            .iter()
            .map(|(c, r)| (c - t.props.centroid).norm() + r)
            .fold(0.0, Real::max);
        let r_max_t = t.spheres.iter().map(|s| s.1).fold(0.0, Real::max) * spec.scale.1;
        let r_old = self.balls.radius.iter().cloned().fold(0.0, Real::max);
        let reach = r_max_t + r_max_t.max(r_old);
        let n_old = self.balls.len();
        let what = format!(
            "generating {} clumps of {} spheres",
            spec.number,
            t.spheres.len()
        );
        let n_new = spec
            .number
            .checked_mul(t.spheres.len())
            .ok_or_else(|| CoreError::invalid("number", format!("{what}: too many")))?;
        // Refused before anything changes when the spheres cannot fit in memory.
        crate::core::budget::check_balls(&what, n_new as u64)?;
        let oom = |e| crate::core::budget::reserve_error(&what, e);
        let mut pos: Vec<Vec3> = Vec::new();
        let mut rad: Vec<Real> = Vec::new();
        pos.try_reserve_exact(n_old + n_new).map_err(oom)?;
        rad.try_reserve_exact(n_old + n_new).map_err(oom)?;
        let mut grid = CellGrid::new(&self.domain, spec.lo, spec.hi, reach, n_old + n_new);
        for i in 0..n_old {
            grid.insert(i, &self.balls.pos[i]);
            pos.push(self.balls.pos[i]);
            rad.push(self.balls.radius[i]);
        }
        let periodic = self.domain.periodic_lengths();
        let mut placements: Vec<(Vec3, Vec3, Real)> = Vec::new();
        let mut attempts = 0u64;
        'clumps: for _ in 0..spec.number {
            while attempts < spec.tries {
                attempts += 1;
                let s = self.rng.range(spec.scale.0, spec.scale.1);
                let ext = reach_t * s;
                let mut p = Vec3::zeros();
                for k in 0..3 {
                    if spec.hi[k] - spec.lo[k] <= 2.0 * ext {
                        continue 'clumps;
                    }
                    p[k] = self.rng.range(spec.lo[k] + ext, spec.hi[k] - ext);
                }
                // Uniform random rotation (Shoemake 1992).
                let (u1, u2, u3) = (self.rng.uniform(), self.rng.uniform(), self.rng.uniform());
                let q = Quat::from_quaternion(nalgebra::Quaternion::new(
                    (u1).sqrt() * (2.0 * PI * u3).cos(),
                    (1.0 - u1).sqrt() * (2.0 * PI * u2).sin(),
                    (1.0 - u1).sqrt() * (2.0 * PI * u2).cos(),
                    (u1).sqrt() * (2.0 * PI * u3).sin(),
                ));
                let spheres: Vec<(Vec3, Real)> = t
                    .spheres
                    .iter()
                    .map(|(c, r)| (p + q.transform_vector(&((c - t.props.centroid) * s)), r * s))
                    .collect();
                let mut free = true;
                for (x, r) in &spheres {
                    grid.for_each_near(x, |j| {
                        let d = self.domain.separation(x, &pos[j], &periodic);
                        let sum = r + rad[j];
                        if d.norm_squared() < sum * sum {
                            free = false;
                        }
                        free
                    });
                    if !free {
                        break;
                    }
                }
                if free {
                    for (x, r) in spheres {
                        grid.insert(pos.len(), &x);
                        pos.push(x);
                        rad.push(r);
                    }
                    placements.push((p, q.scaled_axis(), s));
                    continue 'clumps;
                }
            }
            break;
        }
        self.balls
            .try_reserve_exact(placements.len() * t.spheres.len())
            .map_err(oom)?;
        let mut ids = Vec::with_capacity(placements.len());
        for (p, rot, s) in placements {
            let cs = ClumpSpec {
                spheres: t.spheres.clone(),
                props: Some(t.props.clone()),
                position: p,
                rotation: rot,
                scale: s,
                density: spec.density,
                group,
            };
            ids.push(self.add_clump(&cs)?);
        }
        Ok(ClumpGenerateReport {
            requested: spec.number,
            placed: ids.len(),
            attempts,
            ids,
        })
    }
}
