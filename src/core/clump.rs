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

use super::error::{positive, CoreError, CoreResult};
use super::math::{finite, Mat3, Quat, Real, Vec3};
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
    pub(crate) fn omega(&self, q: &Quat, l: &Vec3) -> Vec3 {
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

/// Wrap `x` into the domain on periodic axes.
#[inline]
pub(crate) fn wrap(
    mut x: Vec3,
    domain: &super::domain::Domain,
    periodic: &[Option<Real>; 3],
) -> Vec3 {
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
pub(crate) fn sign(x: Real) -> Real {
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
    use crate::core::math::PI;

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
