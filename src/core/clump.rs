//! Clumps (PFC super-particles): rigid groups of overlapping spheres moving as one body
//! (docs/physics.md §7.3; docs/bonds.md).
//!
//! # Model
//! A clump's spheres stay ordinary balls, so detection and contacts are unchanged; contacts
//! between spheres of one clump are excluded from the candidate lists. After each force pass
//! the rigid-body stage sums the member forces and moments to the clump (about its centre of
//! mass), integrates the body, and places the members: x_i = X + R r_i, v_i = V + ω × R r_i,
//! ω_i = ω.
//!
//! # Mass properties
//! Mass, centre of mass and the full inertia tensor are those of the *union* of the spheres
//! (overlaps counted once) at the clump's density, by ray integration ([`mass_properties`]):
//! a grid of rays parallel to x over the spheres' silhouette; along each ray the union of the
//! spheres' chords is exact (merged intervals), and the moments ∫1, ∫x, ∫x² along the ray are
//! integrated in closed form; the (y, z) plane is integrated by the midpoint rule. With the
//! default 256 × 256 rays the volume and inertia of a sphere are within 2e-4 (relative), and
//! the error falls as (rays)^-1.5 (see the unit tests).
//!
//! # Integration
//! Leapfrog like the balls: V_{n+½} = V_{n−½} + F/M Δt, X_{n+1} = X_n + V_{n+½} Δt. Rotation
//! keeps the world-frame angular momentum L as the state, L_{n+½} = L_{n−½} + T Δt (so a free
//! body conserves L exactly), and advances the orientation by the implicit-midpoint rule:
//! ω' = R_n I⁻¹ R_nᵀ L, q_{½} = exp(ω' Δt/2) q_n, ω = R_½ I⁻¹ R_½ᵀ L, q_{n+1} = exp(ω Δt) q_n.
//!
//! Gravity acts at the centre of mass with the clump's mass (the force pass applies it to each
//! member with the member's own sphere mass; the stage replaces that by M g at X). Local
//! damping is the clump's own (`damp`), applied to its resultant force and moment; members
//! carry none. Global viscous damping acts on the members as on balls.

use super::balls::fix;
use super::error::{non_negative, positive, CoreError, CoreResult};
use super::generate::CellGrid;
use super::math::{finite, Mat3, Quat, Real, Vec3, PI};
use super::world::World;
use serde::{Deserialize, Serialize};

/// Rays per axis of the default mass-property integration.
pub const DEFAULT_RAYS: usize = 256;

/// Mass properties per unit density of a union of spheres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MassProps {
    /// Volume of the union, m³.
    pub volume: Real,
    /// Centre of the union's volume, m (same frame as the spheres).
    pub centroid: Vec3,
    /// Inertia tensor about the centroid per unit density, m⁵ (times density: kg·m²).
    pub inertia: Mat3,
}

/// Volume, centroid and inertia tensor (per unit density) of the union of `spheres`
/// (centre, radius), by ray integration with `rays × rays` rays (see the module docs).
pub fn mass_properties(spheres: &[(Vec3, Real)], rays: usize) -> MassProps {
    let rays = rays.max(8);
    let (mut lo, mut hi) = (
        Vec3::repeat(Real::INFINITY),
        Vec3::repeat(Real::NEG_INFINITY),
    );
    for (c, r) in spheres {
        lo = lo.inf(&(c - Vec3::repeat(*r)));
        hi = hi.sup(&(c + Vec3::repeat(*r)));
    }
    let (hy, hz) = ((hi.y - lo.y) / rays as Real, (hi.z - lo.z) / rays as Real);
    let da = hy * hz;
    // Moments: 1, x, y, z, xx, yy, zz, xy, xz, yz.
    let mut m = [0.0; 10];
    let mut iv: Vec<(Real, Real)> = Vec::with_capacity(spheres.len());
    for jz in 0..rays {
        let z = lo.z + (jz as Real + 0.5) * hz;
        for jy in 0..rays {
            let y = lo.y + (jy as Real + 0.5) * hy;
            iv.clear();
            for (c, r) in spheres {
                let rho2 = (y - c.y) * (y - c.y) + (z - c.z) * (z - c.z);
                if rho2 < r * r {
                    let s = (r * r - rho2).sqrt();
                    iv.push((c.x - s, c.x + s));
                }
            }
            if iv.is_empty() {
                continue;
            }
            iv.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (mut l0, mut l1, mut l2) = (0.0, 0.0, 0.0);
            let mut cur = iv[0];
            let mut add = |(a, b): (Real, Real)| {
                l0 += b - a;
                l1 += 0.5 * (b * b - a * a);
                l2 += (b * b * b - a * a * a) / 3.0;
            };
            for &(a, b) in &iv[1..] {
                if a <= cur.1 {
                    cur.1 = cur.1.max(b);
                } else {
                    add(cur);
                    cur = (a, b);
                }
            }
            add(cur);
            m[0] += l0;
            m[1] += l1;
            m[2] += y * l0;
            m[3] += z * l0;
            m[4] += l2;
            m[5] += y * y * l0;
            m[6] += z * z * l0;
            m[7] += y * l1;
            m[8] += z * l1;
            m[9] += y * z * l0;
        }
    }
    for v in m.iter_mut() {
        *v *= da;
    }
    let vol = m[0];
    let c = Vec3::new(m[1], m[2], m[3]) / vol;
    // Second moments about the centroid.
    let sxx = m[4] - vol * c.x * c.x;
    let syy = m[5] - vol * c.y * c.y;
    let szz = m[6] - vol * c.z * c.z;
    let sxy = m[7] - vol * c.x * c.y;
    let sxz = m[8] - vol * c.x * c.z;
    let syz = m[9] - vol * c.y * c.z;
    let inertia = Mat3::new(
        syy + szz,
        -sxy,
        -sxz,
        -sxy,
        sxx + szz,
        -syz,
        -sxz,
        -syz,
        sxx + syy,
    );
    MassProps {
        volume: vol,
        centroid: c,
        inertia,
    }
}

/// Principal moments (ascending) and the rotation whose columns are the principal axes.
pub fn principal_axes(inertia: &Mat3) -> (Vec3, Mat3) {
    let eig = inertia.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut axes = Mat3::zeros();
    let mut moments = Vec3::zeros();
    for (k, &i) in idx.iter().enumerate() {
        moments[k] = eig.eigenvalues[i];
        let mut v: Vec3 = eig.eigenvectors.column(i).into_owned();
        // A deterministic sign: the largest component positive.
        let big = (0..3)
            .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
            .unwrap_or(0);
        if v[big] < 0.0 {
            v = -v;
        }
        axes.set_column(k, &v);
    }
    if axes.determinant() < 0.0 {
        let c2: Vec3 = -axes.column(2).into_owned();
        axes.set_column(2, &c2);
    }
    (moments, axes)
}

/// A named shape: spheres (centre, radius) in the template's own frame, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClumpTemplate {
    /// Unique name (case-insensitive).
    pub name: String,
    /// Spheres: centre (m) and radius (m).
    pub spheres: Vec<(Vec3, Real)>,
    /// Mass properties per unit density of the union.
    pub props: MassProps,
}

impl ClumpTemplate {
    /// A template from spheres; computes its mass properties.
    pub fn new(name: &str, spheres: Vec<(Vec3, Real)>) -> CoreResult<ClumpTemplate> {
        if spheres.is_empty() {
            return Err(CoreError::invalid(
                "spheres",
                "a clump needs at least one sphere",
            ));
        }
        for (c, r) in &spheres {
            if !finite(c) {
                return Err(CoreError::invalid(
                    "spheres",
                    "sphere centres must be finite",
                ));
            }
            positive("sphere radius", *r)?;
        }
        let props = mass_properties(&spheres, DEFAULT_RAYS);
        Ok(ClumpTemplate {
            name: name.to_string(),
            spheres,
            props,
        })
    }
}

/// One rigid clump.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clump {
    /// Stable id.
    pub id: u32,
    /// Stable ids of its spheres (balls).
    pub members: Vec<u32>,
    /// Member centres in the body (principal) frame, relative to the centre of mass, m.
    pub offsets: Vec<Vec3>,
    /// Density, kg/m³.
    pub density: Real,
    /// Volume of the union of the spheres, m³.
    pub volume: Real,
    /// Mass, kg.
    pub mass: Real,
    /// Principal moments of inertia, kg·m².
    pub inertia: Vec3,
    /// Centre of mass, m.
    pub pos: Vec3,
    /// Orientation: body (principal) frame → world frame.
    pub orient: Quat,
    /// Velocity of the centre of mass, m/s (half step).
    pub vel: Vec3,
    /// Angular momentum about the centre of mass, world frame, kg·m²/s (half step).
    pub ang_mom: Vec3,
    /// Angular velocity, world frame, rad/s (half step).
    pub spin: Vec3,
    /// Local damping coefficient α of the clump, dimensionless in [0, 1).
    pub damp: Real,
    /// Σ of the member balls' own masses (their spheres'), kg.
    pub ball_mass: Real,
    /// Σ m_i r_i of the member balls in the body frame, kg·m.
    pub ball_moment: Vec3,
    /// Resultant force of the last step (contacts, body forces, damping), N.
    pub force: Vec3,
    /// Resultant moment about the centre of mass of the last step, N·m.
    pub torque: Vec3,
    /// Velocity fixed (the clump keeps its velocity) / spin fixed.
    pub fixity: u8,
}

impl Clump {
    /// World-frame inverse inertia applied to `l` at orientation `q`.
    #[inline]
    fn omega(&self, q: &Quat, l: &Vec3) -> Vec3 {
        let lb = q.inverse_transform_vector(l);
        let inv = |i: Real| if i > 0.0 { 1.0 / i } else { 0.0 };
        q.transform_vector(&Vec3::new(
            lb.x * inv(self.inertia.x),
            lb.y * inv(self.inertia.y),
            lb.z * inv(self.inertia.z),
        ))
    }

    /// World-frame inertia tensor, kg·m².
    pub fn inertia_world(&self) -> Mat3 {
        let r = self.orient.to_rotation_matrix().into_inner();
        r * Mat3::from_diagonal(&self.inertia) * r.transpose()
    }

    /// Set the angular velocity (world frame), rad/s: L = I ω.
    pub fn set_spin(&mut self, w: Vec3) {
        self.ang_mom = self.inertia_world() * w;
        self.spin = w;
    }

    /// Kinetic energy, J.
    pub fn kinetic_energy(&self) -> Real {
        0.5 * self.mass * self.vel.norm_squared() + 0.5 * self.spin.dot(&self.ang_mom)
    }

    /// World position of member k, m (before periodic wrapping).
    pub fn member_position(&self, k: usize) -> Vec3 {
        self.pos + self.orient.transform_vector(&self.offsets[k])
    }
}

/// Every clump and template of the model.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Clumps {
    /// Clumps in creation order.
    pub list: Vec<Clump>,
    /// Templates (`clump template`).
    pub templates: Vec<ClumpTemplate>,
    /// Next clump id.
    pub next_id: u32,
}

/// A clump to create.
#[derive(Clone, Debug)]
pub struct ClumpSpec {
    /// Shape: spheres in the template frame.
    pub spheres: Vec<(Vec3, Real)>,
    /// Mass properties per unit density (from the template), if known.
    pub props: Option<MassProps>,
    /// Where the centre of mass goes, m.
    pub position: Vec3,
    /// Rotation applied to the template (axis × angle, rad).
    pub rotation: Vec3,
    /// Scale factor on sizes, dimensionless.
    pub scale: Real,
    /// Density, kg/m³.
    pub density: Real,
    /// Group of the spheres.
    pub group: u16,
}

impl Clumps {
    /// True when there is no clump.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Index of the clump with stable id `id`.
    pub fn index(&self, id: u32) -> Option<usize> {
        self.list.binary_search_by(|c| c.id.cmp(&id)).ok()
    }

    /// Index of a template by name (case-insensitive).
    pub fn template(&self, name: &str) -> Option<usize> {
        self.templates
            .iter()
            .position(|t| t.name.eq_ignore_ascii_case(name))
    }

    /// Sorted dense-index pairs (a < b) of spheres of the same clump: never contact candidates.
    pub fn member_pairs(&self, balls: &super::balls::Balls) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for c in &self.list {
            let idx: Vec<u32> = c
                .members
                .iter()
                .filter_map(|&id| balls.index(id))
                .map(|i| i as u32)
                .collect();
            for (x, &a) in idx.iter().enumerate() {
                for &b in &idx[x + 1..] {
                    out.push((a.min(b), a.max(b)));
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// The clump (index) a ball id belongs to.
    pub fn clump_of_ball(&self, id: u32) -> Option<usize> {
        self.list.iter().position(|c| c.members.contains(&id))
    }

    /// Bytes held (capacity).
    pub fn heap_bytes(&self) -> usize {
        self.list.capacity() * std::mem::size_of::<Clump>()
            + self
                .list
                .iter()
                .map(|c| c.members.capacity() * 4 + c.offsets.capacity() * 24)
                .sum::<usize>()
    }
}

/// What `clump generate` does.
#[derive(Clone, Debug)]
pub struct ClumpGenerateSpec {
    /// Template index.
    pub template: usize,
    /// Clumps asked for.
    pub number: usize,
    /// Box (lower, upper corner), m.
    pub lo: Vec3,
    /// Upper corner, m.
    pub hi: Vec3,
    /// Scale drawn uniformly in [lo, hi].
    pub scale: (Real, Real),
    /// Most placement attempts in all.
    pub tries: u64,
    /// Density, kg/m³.
    pub density: Real,
    /// Group of the spheres by name (`None`: the default group); a new name is created, and
    /// dropped again when the operation fails.
    pub group: Option<String>,
}

/// What `clump generate` did.
#[derive(Clone, Debug, PartialEq)]
pub struct ClumpGenerateReport {
    /// Clumps asked for.
    pub requested: usize,
    /// Clumps placed.
    pub placed: usize,
    /// Attempts used.
    pub attempts: u64,
    /// Ids of the new clumps.
    pub ids: Vec<u32>,
}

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
            damp: super::world::DEFAULT_LOCAL_DAMPING,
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

    /// Set a clump's velocity (m/s) and/or spin (rad/s, world frame); its spheres follow now.
    pub fn set_clump_motion(
        &mut self,
        k: usize,
        vel: Option<Vec3>,
        spin: Option<Vec3>,
    ) -> CoreResult<()> {
        let c = self
            .clumps
            .list
            .get_mut(k)
            .ok_or_else(|| CoreError::NotFound {
                kind: "clump",
                name: k.to_string(),
            })?;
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
        let c = self
            .clumps
            .list
            .get_mut(k)
            .ok_or_else(|| CoreError::NotFound {
                kind: "clump",
                name: k.to_string(),
            })?;
        c.damp = alpha;
        Ok(())
    }

    /// Move a clump's centre of mass to `pos` (m); its spheres follow.
    pub fn set_clump_position(&mut self, k: usize, pos: Vec3) -> CoreResult<()> {
        if !finite(&pos) {
            return Err(CoreError::invalid("position", "components must be finite"));
        }
        let c = self
            .clumps
            .list
            .get_mut(k)
            .ok_or_else(|| CoreError::NotFound {
                kind: "clump",
                name: k.to_string(),
            })?;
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
        let c = self
            .clumps
            .list
            .get_mut(k)
            .ok_or_else(|| CoreError::NotFound {
                kind: "clump",
                name: k.to_string(),
            })?;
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
        super::budget::check_balls(&what, n_new as u64)?;
        let oom = |e| super::budget::reserve_error(&what, e);
        let mut pos: Vec<Vec3> = Vec::new();
        let mut rad: Vec<Real> = Vec::new();
        pos.try_reserve_exact(n_old + n_new).map_err(oom)?;
        rad.try_reserve_exact(n_old + n_new).map_err(oom)?;
        let mut grid = CellGrid::new(self, spec.lo, spec.hi, reach, n_old + n_new);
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

/// Wrap `x` into the domain on periodic axes.
#[inline]
fn wrap(mut x: Vec3, domain: &super::domain::Domain, periodic: &[Option<Real>; 3]) -> Vec3 {
    for k in 0..3 {
        if let Some(len) = periodic[k] {
            let lo = domain.lo[k];
            let mut y = lo + (x[k] - lo).rem_euclid(len);
            if y >= domain.hi[k] {
                y = lo;
            }
            x[k] = y;
        }
    }
    x
}

#[inline(always)]
fn sign(x: Real) -> Real {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_mass_properties() {
        let r = 0.3;
        let p = mass_properties(&[(Vec3::new(1.0, -2.0, 0.5), r)], DEFAULT_RAYS);
        let v = 4.0 / 3.0 * PI * r * r * r;
        assert!((p.volume / v - 1.0).abs() < 2e-4, "{}", p.volume / v - 1.0);
        assert!((p.centroid - Vec3::new(1.0, -2.0, 0.5)).norm() < 1e-9);
        let i = 0.4 * v * r * r;
        for k in 0..3 {
            assert!(
                (p.inertia[(k, k)] / i - 1.0).abs() < 2e-4,
                "{}",
                p.inertia[(k, k)] / i - 1.0
            );
        }
        assert!(p.inertia[(0, 1)].abs() < 1e-9 * i);
    }

    #[test]
    fn principal_axes_are_a_rotation() {
        let p = mass_properties(&[(Vec3::zeros(), 1.0), (Vec3::new(0.8, 0.6, 0.0), 0.7)], 64);
        let (m, r) = principal_axes(&p.inertia);
        assert!(m.x <= m.y && m.y <= m.z);
        assert!((r.determinant() - 1.0).abs() < 1e-9);
        let back = r * Mat3::from_diagonal(&m) * r.transpose();
        assert!((back - p.inertia).norm() < 1e-9 * p.inertia.norm());
    }
}
