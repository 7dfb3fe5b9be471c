//! Measurements: porosity, coordination number and average stress in a region (sphere or box),
//! per-ball stress, contact-force statistics.
//!
//! Conventions
//! - **Porosity** n = 1 − V_solid / V_region with V_solid = Σ_balls V(ball ∩ region) −
//!   Σ_overlapping pairs V(lens). Ball–region volumes are exact (sphere–sphere lens formula;
//!   sphere–box: spherical caps when the cut faces do not meet inside the ball, otherwise an
//!   integral over slices of exact disc–rectangle areas, accurate to ~1e-12 relative). A
//!   ball–ball overlap lens is subtracted whole when its contact point lies in the region
//!   (PFC's rule; exact for lenses away from the region's surface). On periodic axes the balls'
//!   images count; the region must lie inside the domain there.
//! - **Coordination number** C_n = Σ n_c / N_b over the balls whose centre is in the region,
//!   n_c counting every touching contact of the ball (ball–ball and ball–wall, as PFC).
//! - **Average stress** (Love–Weber) σ_ij = (1/V) Σ_c f_i^c l_j^c over the contacts whose point
//!   lies in the region: f the force on ball 1, l the branch vector from the centre of ball 2 to
//!   that of ball 1 (for a wall contact, from the contact point to the ball centre).
//!   **Compression is positive** (a ball pushed away from its neighbour has f·l > 0), the
//!   soil-mechanics sign, as for wall stress; PFC reports the same tensor with compression
//!   negative.
//! - **Per-ball stress** σ^b_ij = −(1/V_b) Σ_c f_i^c (x^c − x^b)_j (compression positive);
//!   summed over the balls of a region and multiplied by V_b/V it gives the Love–Weber tensor.
//!   Mean stress p = tr σ / 3.

use super::domain::Domain;
use super::error::{positive, CoreError, CoreResult};
use super::math::{finite, Real, Vec3, PI};
use serde::{Deserialize, Serialize};

/// A 3×3 tensor, row-major: `t[i][j]`.
pub type Tensor = [[Real; 3]; 3];

/// Mean of the diagonal (compression positive: mean pressure), Pa.
pub fn mean_stress(t: &Tensor) -> Real {
    (t[0][0] + t[1][1] + t[2][2]) / 3.0
}

/// A measurement region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Region {
    /// A sphere.
    Sphere {
        /// Centre, m.
        center: Vec3,
        /// Radius, m.
        radius: Real,
    },
    /// An axis-aligned box.
    Box {
        /// Lower corner, m.
        lo: Vec3,
        /// Upper corner, m.
        hi: Vec3,
    },
}

impl Region {
    /// A checked sphere.
    pub fn sphere(center: Vec3, radius: Real) -> CoreResult<Region> {
        if !finite(&center) {
            return Err(CoreError::invalid("position", "components must be finite"));
        }
        positive("radius", radius)?;
        Ok(Region::Sphere { center, radius })
    }

    /// A checked box.
    pub fn cuboid(lo: Vec3, hi: Vec3) -> CoreResult<Region> {
        for k in 0..3 {
            if !(lo[k].is_finite() && hi[k].is_finite()) {
                return Err(CoreError::invalid("box", "bounds must be finite"));
            }
            if hi[k] <= lo[k] {
                return Err(CoreError::invalid(
                    "box",
                    format!(
                        "upper bound {} must exceed lower bound {} on axis {}",
                        hi[k],
                        lo[k],
                        ["x", "y", "z"][k]
                    ),
                ));
            }
        }
        Ok(Region::Box { lo, hi })
    }

    /// Volume, m³.
    pub fn volume(&self) -> Real {
        match self {
            Region::Sphere { radius, .. } => sphere_volume(*radius),
            Region::Box { lo, hi } => (hi - lo).product(),
        }
    }

    /// Bounding box.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Region::Sphere { center, radius } => (
                center - Vec3::repeat(*radius),
                center + Vec3::repeat(*radius),
            ),
            Region::Box { lo, hi } => (*lo, *hi),
        }
    }

    /// Whether `p` is inside (boundary included).
    pub fn contains(&self, p: &Vec3) -> bool {
        match self {
            Region::Sphere { center, radius } => (p - center).norm_squared() <= radius * radius,
            Region::Box { lo, hi } => (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]),
        }
    }

    /// Exact volume of the ball (centre `c`, radius `r`) inside the region, m³.
    pub fn ball_volume(&self, c: &Vec3, r: Real) -> Real {
        match self {
            Region::Sphere { center, radius } => lens_volume(r, *radius, (c - center).norm()),
            Region::Box { lo, hi } => sphere_box_volume(c, r, lo, hi),
        }
    }

    /// Error unless the region lies inside the domain on every periodic axis.
    pub fn check_in(&self, d: &Domain) -> CoreResult<()> {
        let (lo, hi) = self.bounds();
        for k in 0..3 {
            if d.periodic(k) {
                let tol = 1e-9 * d.length(k);
                if lo[k] < d.lo[k] - tol || hi[k] > d.hi[k] + tol {
                    return Err(CoreError::invalid(
                        "region",
                        format!(
                            "on the periodic axis {} a region must lie inside the domain",
                            ["x", "y", "z"][k]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A named measurement region of the model (`measure create`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeasureRegion {
    /// Unique name.
    pub name: String,
    /// The region.
    pub region: Region,
}

/// What a measurement region reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// Porosity (overlaps subtracted), dimensionless.
    pub porosity: Real,
    /// Mean number of contacts of the balls with centre in the region.
    pub coordination: Real,
    /// Love–Weber average stress, compression positive, Pa.
    pub stress: Tensor,
    /// Balls with centre in the region.
    pub balls: usize,
    /// Contacts with their point in the region.
    pub contacts: usize,
    /// Region volume, m³.
    pub volume: Real,
}

/// Which contacts a statistic covers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactFilter {
    /// Only contacts whose point lies in this region.
    pub region: Option<Region>,
    /// Leave out ball–wall contacts.
    pub balls_only: bool,
    /// Leave out ball–ball contacts.
    pub walls_only: bool,
    /// Only contacts with at least one ball of this group.
    pub group: Option<u16>,
}

/// Statistics of contact force magnitudes |f| (normal and shear together), N.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceStats {
    /// Contacts counted.
    pub count: usize,
    /// Mean |f|, N.
    pub mean: Real,
    /// Largest |f|, N.
    pub max: Real,
    /// Smallest |f|, N.
    pub min: Real,
    /// Standard deviation of |f| (population), N.
    pub std: Real,
    /// Mean normal force, N.
    pub mean_normal: Real,
    /// Counts in `bins` equal bins over [0, max].
    pub histogram: Vec<u64>,
    /// Width of a histogram bin, N.
    pub bin_width: Real,
}

/// Volume of a sphere, m³.
pub fn sphere_volume(r: Real) -> Real {
    4.0 / 3.0 * PI * r * r * r
}

/// Volume of a spherical cap of height `h` (clamped to [0, 2r]) on a sphere of radius `r`, m³.
pub fn cap_volume(r: Real, h: Real) -> Real {
    let h = h.clamp(0.0, 2.0 * r);
    PI * h * h * (3.0 * r - h) / 3.0
}

/// Volume common to two spheres of radii `r1`, `r2` whose centres are `d` apart, m³.
pub fn lens_volume(r1: Real, r2: Real, d: Real) -> Real {
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        return sphere_volume(r1.min(r2));
    }
    let s = r1 + r2 - d;
    PI * s * s * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2) * (r1 - r2)) / (12.0 * d)
}

/// ∫_a^b √(ρ² − x²) dx for −ρ ≤ a ≤ b ≤ ρ.
fn int_s(a: Real, b: Real, rho: Real) -> Real {
    let f = |x: Real| {
        let x = x.clamp(-rho, rho);
        0.5 * (x * (rho * rho - x * x).max(0.0).sqrt()
            + rho * rho * (x / rho).clamp(-1.0, 1.0).asin())
    };
    f(b) - f(a)
}

/// Area of the disc of radius `rho` centred at the origin inside the quadrant {x < X, y < Y}.
fn disc_quadrant(x_max: Real, y_max: Real, rho: Real) -> Real {
    if rho <= 0.0 {
        return 0.0;
    }
    let xe = x_max.min(rho);
    if xe <= -rho || y_max <= -rho {
        return 0.0;
    }
    if y_max >= rho {
        return 2.0 * int_s(-rho, xe, rho);
    }
    let xs = (rho * rho - y_max * y_max).max(0.0).sqrt();
    // Integrand on [a, b] ∩ [−ρ, xe]: `full` → 2s, otherwise Y + s.
    let piece = |a: Real, b: Real, full: bool| -> Real {
        let (a, b) = (a.max(-rho), b.min(xe));
        if b <= a {
            return 0.0;
        }
        if full {
            2.0 * int_s(a, b, rho)
        } else {
            y_max * (b - a) + int_s(a, b, rho)
        }
    };
    if y_max >= 0.0 {
        piece(-rho, -xs, true) + piece(-xs, xs, false) + piece(xs, rho, true)
    } else {
        piece(-xs, xs, false)
    }
}

/// Area of the disc of radius `rho` (centre at the origin) inside [x0, x1] × [y0, y1].
fn disc_rect(rho: Real, x0: Real, x1: Real, y0: Real, y1: Real) -> Real {
    (disc_quadrant(x1, y1, rho) - disc_quadrant(x0, y1, rho) - disc_quadrant(x1, y0, rho)
        + disc_quadrant(x0, y0, rho))
    .max(0.0)
}

/// Gauss–Legendre nodes and weights on [−1, 1].
fn gauss_legendre() -> &'static [(Real, Real)] {
    static GL: std::sync::OnceLock<Vec<(Real, Real)>> = std::sync::OnceLock::new();
    GL.get_or_init(|| {
        let n = 16;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut x = (PI * (i as Real + 0.75) / (n as Real + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as Real * x * p1 - (k - 1) as Real * p0) / k as Real;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as Real * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
        }
        out
    })
}

/// Exact volume of the ball (centre `c`, radius `r`) inside the box `lo`–`hi`, m³.
pub fn sphere_box_volume(c: &Vec3, r: Real, lo: &Vec3, hi: &Vec3) -> Real {
    for k in 0..3 {
        if c[k] + r <= lo[k] || c[k] - r >= hi[k] {
            return 0.0;
        }
    }
    // Faces that cut the ball: (axis, inward distance from the centre to the face).
    let mut cuts: [(usize, Real); 6] = [(0, 0.0); 6];
    let mut nc = 0;
    for k in 0..3 {
        for d in [c[k] - lo[k], hi[k] - c[k]] {
            if d < r {
                cuts[nc] = (k, d);
                nc += 1;
            }
        }
    }
    let full = sphere_volume(r);
    if nc == 0 {
        return full;
    }
    // The caps cut off by faces of different axes are disjoint unless their edge passes
    // through the ball; faces of one axis never meet inside it.
    let mut disjoint = true;
    for a in 0..nc {
        for b in a + 1..nc {
            let ((ka, da), (kb, db)) = (cuts[a], cuts[b]);
            if ka != kb && da.max(0.0).powi(2) + db.max(0.0).powi(2) < r * r {
                disjoint = false;
            }
        }
    }
    if disjoint {
        let caps: Real = cuts[..nc].iter().map(|&(_, d)| cap_volume(r, r - d)).sum();
        return (full - caps).max(0.0);
    }
    // Slices across z: exact disc–rectangle areas, integrated piecewise between the heights
    // where the slice circle meets a side line or a corner of the rectangle.
    let (x0, x1, y0, y1) = (lo.x - c.x, hi.x - c.x, lo.y - c.y, hi.y - c.y);
    let (za, zb) = ((lo.z - c.z).max(-r), (hi.z - c.z).min(r));
    if zb <= za {
        return 0.0;
    }
    let mut brk: Vec<Real> = vec![za, zb];
    let mut dists = vec![x0.abs(), x1.abs(), y0.abs(), y1.abs()];
    for x in [x0, x1] {
        for y in [y0, y1] {
            dists.push((x * x + y * y).sqrt());
        }
    }
    for t in dists {
        if t < r {
            let z = (r * r - t * t).sqrt();
            for zz in [-z, z] {
                if zz > za && zz < zb {
                    brk.push(zz);
                }
            }
        }
    }
    brk.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let gl = gauss_legendre();
    let mut vol = 0.0;
    for w in brk.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a <= 0.0 {
            continue;
        }
        let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
        // z = m + h (3t − t³)/2: nodes cluster at both ends, where the area has a (z − z_b)^{3/2}
        // behaviour, which the map makes smooth.
        let mut s = 0.0;
        for &(t, wt) in gl {
            let z = m + h * (3.0 * t - t * t * t) * 0.5;
            let jac = h * 1.5 * (1.0 - t * t);
            let rho = (r * r - z * z).max(0.0).sqrt();
            s += wt * jac * disc_rect(rho, x0, x1, y0, y1);
        }
        vol += s;
    }
    vol.clamp(0.0, full)
}

/// `p` wrapped into the domain on periodic axes.
pub fn wrap_point(d: &Domain, p: &Vec3) -> Vec3 {
    let mut q = *p;
    for k in 0..3 {
        if d.periodic(k) {
            let (lo, len) = (d.lo[k], d.length(k));
            q[k] = lo + (q[k] - lo).rem_euclid(len);
        }
    }
    q
}

/// Volume of ball `c`, `r` (and its periodic images) inside `region`, m³.
pub fn ball_region_volume(d: &Domain, region: &Region, c: &Vec3, r: Real) -> Real {
    let c = wrap_point(d, c);
    let mut shifts: [[Real; 3]; 3] = [[0.0; 3]; 3];
    let mut counts = [1usize; 3];
    for k in 0..3 {
        if d.periodic(k) {
            let len = d.length(k);
            if c[k] - r < d.lo[k] {
                shifts[k][counts[k]] = len;
                counts[k] += 1;
            }
            if c[k] + r > d.hi[k] {
                shifts[k][counts[k]] = -len;
                counts[k] += 1;
            }
        }
    }
    let (blo, bhi) = region.bounds();
    let mut v = 0.0;
    for &sz in &shifts[2][..counts[2]] {
        for &sy in &shifts[1][..counts[1]] {
            for &sx in &shifts[0][..counts[0]] {
                let p = c + Vec3::new(sx, sy, sz);
                if (0..3).all(|k| p[k] + r > blo[k] && p[k] - r < bhi[k]) {
                    v += region.ball_volume(&p, r);
                }
            }
        }
    }
    v
}

/// Whether coordinate `x` is within `m` of [a, b] (on a periodic axis of length `len`, for
/// some image).
pub(crate) fn near_interval(x: Real, a: Real, b: Real, m: Real, len: Option<Real>) -> bool {
    let inside = |y: Real| y >= a - m && y <= b + m;
    match len {
        None => inside(x),
        Some(l) => inside(x) || inside(x + l) || inside(x - l),
    }
}

pub(crate) fn outer(f: &Vec3, l: &Vec3) -> Tensor {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in t.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = f[i] * l[j];
        }
    }
    t
}

pub(crate) fn add(t: &mut Tensor, u: &Tensor, s: Real) {
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] += s * u[i][j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::math::vec3;

    #[test]
    fn sphere_box_special_cases() {
        let r = 1.3;
        let full = sphere_volume(r);
        let big = 10.0;
        let c = vec3(0.0, 0.0, 0.0);
        // Centre on a face, an edge, a corner of a big box.
        let face = sphere_box_volume(&c, r, &vec3(-big, -big, 0.0), &vec3(big, big, big));
        let edge = sphere_box_volume(&c, r, &vec3(-big, 0.0, 0.0), &vec3(big, big, big));
        let corner = sphere_box_volume(&c, r, &vec3(0.0, 0.0, 0.0), &vec3(big, big, big));
        assert!((face / full - 0.5).abs() < 1e-12, "{}", face / full);
        assert!((edge / full - 0.25).abs() < 1e-10, "{}", edge / full);
        assert!((corner / full - 0.125).abs() < 1e-10, "{}", corner / full);
        // Box inside the ball (corner at 0.71 < r): its own volume, 1.0 x 0.8 x 0.6.
        let inner = sphere_box_volume(&c, r, &vec3(-0.5, -0.4, -0.3), &vec3(0.5, 0.4, 0.3));
        assert!((inner - 0.48).abs() < 1e-10, "{inner}");
        // Thin slab through the centre: cylinder-like, compare with the cap formula.
        let slab = sphere_box_volume(&c, r, &vec3(-big, -big, -0.2), &vec3(big, big, 0.2));
        let expect = full - 2.0 * cap_volume(r, r - 0.2);
        assert!((slab - expect).abs() < 1e-12);
    }

    #[test]
    fn sphere_box_against_monte_carlo_free_partition() {
        // Eight octant boxes around an off-centre point partition the ball.
        let c = vec3(0.1, -0.2, 0.05);
        let r = 1.0;
        let big = 5.0;
        let mut total = 0.0;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let a = vec3(0.3, 0.1, -0.4);
                    let lo = vec3(
                        if sx < 0.0 { -big } else { a.x },
                        if sy < 0.0 { -big } else { a.y },
                        if sz < 0.0 { -big } else { a.z },
                    );
                    let hi = vec3(
                        if sx < 0.0 { a.x } else { big },
                        if sy < 0.0 { a.y } else { big },
                        if sz < 0.0 { a.z } else { big },
                    );
                    total += sphere_box_volume(&c, r, &lo, &hi);
                }
            }
        }
        assert!(
            (total / sphere_volume(r) - 1.0).abs() < 1e-10,
            "{}",
            total / sphere_volume(r)
        );
    }

    #[test]
    fn lens_limits() {
        assert_eq!(lens_volume(1.0, 1.0, 2.0), 0.0);
        assert!((lens_volume(1.0, 0.5, 0.2) - sphere_volume(0.5)).abs() < 1e-15);
        // Two unit spheres at d = 1: 5π/12.
        assert!((lens_volume(1.0, 1.0, 1.0) - 5.0 * PI / 12.0).abs() < 1e-12);
        // Continuity at internal tangency.
        assert!((lens_volume(1.0, 0.5, 0.5 + 1e-12) - sphere_volume(0.5)).abs() < 1e-9);
    }
}
