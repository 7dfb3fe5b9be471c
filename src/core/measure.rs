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
use super::generate::CellGrid;
use super::math::{finite, Real, Vec3, PI};
use super::world::{ContactInfo, Other, World};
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
fn near_interval(x: Real, a: Real, b: Real, m: Real, len: Option<Real>) -> bool {
    let inside = |y: Real| y >= a - m && y <= b + m;
    match len {
        None => inside(x),
        Some(l) => inside(x) || inside(x + l) || inside(x - l),
    }
}

/// Dense indices of the balls whose centre is within `margin` of the region's bounding box.
fn balls_near(w: &World, region: &Region, margin: Real) -> Vec<usize> {
    let (lo, hi) = region.bounds();
    let per = w.domain.periodic_lengths();
    (0..w.balls.len())
        .filter(|&i| {
            let p = wrap_point(&w.domain, &w.balls.pos[i]);
            (0..3).all(|k| near_interval(p[k], lo[k], hi[k], margin, per[k]))
        })
        .collect()
}

/// Porosity of `region` (exact ball volumes, overlap lenses subtracted); 1 with no balls. The
/// region is not checked against the domain (see [`World::porosity`]).
pub fn porosity(w: &World, region: &Region) -> Real {
    let b = &w.balls;
    if b.is_empty() {
        return 1.0;
    }
    let r_max = b.radius.iter().cloned().fold(0.0, Real::max);
    let near = balls_near(w, region, r_max);
    let mut solid = 0.0;
    for &i in &near {
        solid += ball_region_volume(&w.domain, region, &b.pos[i], b.radius[i]);
    }
    // Overlap lenses, each pair once: query the grid before inserting.
    let (lo, hi) = region.bounds();
    let margin = Vec3::repeat(r_max);
    let mut grid = CellGrid::new(w, lo - margin, hi + margin, 2.0 * r_max, near.len());
    let per = w.domain.periodic_lengths();
    let any_per = per.iter().any(|p| p.is_some());
    let pts: Vec<Vec3> = near
        .iter()
        .map(|&i| wrap_point(&w.domain, &b.pos[i]))
        .collect();
    for (a, &i) in near.iter().enumerate() {
        let (pi, ri) = (pts[a], b.radius[i]);
        grid.for_each_near(&pi, |e| {
            let j = near[e];
            let d = if any_per {
                w.domain.separation(&pi, &pts[e], &per)
            } else {
                pi - pts[e]
            };
            let rj = b.radius[j];
            let dist = d.norm();
            if dist < ri + rj {
                let un = ri + rj - dist;
                let n = if dist > 0.0 { d / dist } else { Vec3::z() };
                let point = wrap_point(&w.domain, &(pi - n * (ri - 0.5 * un)));
                if region.contains(&point) {
                    solid -= lens_volume(ri, rj, dist);
                }
            }
            true
        });
        grid.insert(a, &pi);
    }
    1.0 - solid / region.volume()
}

/// Coordination number in the region (see the module docs), from a contact list.
pub fn coordination(w: &World, region: &Region, contacts: &[ContactInfo]) -> (Real, usize) {
    let inside: Vec<bool> = w
        .balls
        .pos
        .iter()
        .map(|p| region.contains(&wrap_point(&w.domain, p)))
        .collect();
    let nb = inside.iter().filter(|&&x| x).count();
    let mut n = 0usize;
    for c in contacts {
        if inside[c.ball1] {
            n += 1;
        }
        if let Other::Ball(j) = c.other {
            if inside[j] {
                n += 1;
            }
        }
    }
    (if nb > 0 { n as Real / nb as Real } else { 0.0 }, nb)
}

/// Branch vector of a contact (from the other body to ball 1; for a wall, from the contact
/// point to the centre of ball 1), m.
fn branch(w: &World, c: &ContactInfo) -> Vec3 {
    let r1 = w.balls.radius[c.ball1];
    match c.other {
        Other::Ball(j) => c.normal * (r1 + w.balls.radius[j] - c.overlap),
        Other::Wall(_) => c.normal * (r1 - 0.5 * c.overlap),
    }
}

fn outer(f: &Vec3, l: &Vec3) -> Tensor {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in t.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = f[i] * l[j];
        }
    }
    t
}

fn add(t: &mut Tensor, u: &Tensor, s: Real) {
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] += s * u[i][j];
        }
    }
}

/// Love–Weber average stress over the contacts with their point in the region (compression
/// positive), Pa, and the number of those contacts.
pub fn average_stress(w: &World, region: &Region, contacts: &[ContactInfo]) -> (Tensor, usize) {
    let mut t = [[0.0; 3]; 3];
    let mut n = 0;
    for c in contacts {
        if !region.contains(&wrap_point(&w.domain, &c.point)) {
            continue;
        }
        add(&mut t, &outer(&c.force(), &branch(w, c)), 1.0);
        n += 1;
    }
    let v = region.volume();
    for row in t.iter_mut() {
        for x in row.iter_mut() {
            *x /= v;
        }
    }
    (t, n)
}

/// Stress tensor of every ball (dense index), compression positive, Pa.
pub fn ball_stresses(w: &World, contacts: &[ContactInfo]) -> Vec<Tensor> {
    let b = &w.balls;
    let mut out = vec![[[0.0; 3]; 3]; b.len()];
    for c in contacts {
        let f = c.force();
        let r1 = b.radius[c.ball1];
        add(
            &mut out[c.ball1],
            &outer(&f, &(c.normal * (r1 - 0.5 * c.overlap))),
            1.0,
        );
        if let Other::Ball(j) = c.other {
            add(
                &mut out[j],
                &outer(&f, &(c.normal * (b.radius[j] - 0.5 * c.overlap))),
                1.0,
            );
        }
    }
    for (i, t) in out.iter_mut().enumerate() {
        let v = sphere_volume(b.radius[i]);
        for row in t.iter_mut() {
            for x in row.iter_mut() {
                *x /= v;
            }
        }
    }
    out
}

/// Statistics of contact force magnitudes over the contacts the filter keeps; `bins` histogram
/// bins over [0, max] (at least 1).
pub fn force_stats(
    w: &World,
    contacts: &[ContactInfo],
    filter: &ContactFilter,
    bins: usize,
) -> ForceStats {
    let keep = |c: &ContactInfo| -> bool {
        let is_wall = matches!(c.other, Other::Wall(_));
        if (filter.balls_only && is_wall) || (filter.walls_only && !is_wall) {
            return false;
        }
        if let Some(g) = filter.group {
            let g1 = w.balls.group[c.ball1] == g;
            let g2 = matches!(c.other, Other::Ball(j) if w.balls.group[j] == g);
            if !(g1 || g2) {
                return false;
            }
        }
        match &filter.region {
            Some(r) => r.contains(&wrap_point(&w.domain, &c.point)),
            None => true,
        }
    };
    let mags: Vec<(Real, Real)> = contacts
        .iter()
        .filter(|c| keep(c))
        .map(|c| (c.force().norm(), c.force_normal))
        .collect();
    let count = mags.len();
    let bins = bins.max(1);
    if count == 0 {
        return ForceStats {
            count,
            mean: 0.0,
            max: 0.0,
            min: 0.0,
            std: 0.0,
            mean_normal: 0.0,
            histogram: vec![0; bins],
            bin_width: 0.0,
        };
    }
    let mean = mags.iter().map(|m| m.0).sum::<Real>() / count as Real;
    let mean_normal = mags.iter().map(|m| m.1).sum::<Real>() / count as Real;
    let max = mags.iter().map(|m| m.0).fold(0.0, Real::max);
    let min = mags.iter().map(|m| m.0).fold(Real::INFINITY, Real::min);
    let var = mags.iter().map(|m| (m.0 - mean).powi(2)).sum::<Real>() / count as Real;
    let bin_width = if max > 0.0 { max / bins as Real } else { 1.0 };
    let mut histogram = vec![0u64; bins];
    for m in &mags {
        let k = ((m.0 / bin_width) as usize).min(bins - 1);
        histogram[k] += 1;
    }
    ForceStats {
        count,
        mean,
        max,
        min,
        std: var.sqrt(),
        mean_normal,
        histogram,
        bin_width,
    }
}

impl World {
    /// Touching contacts after bringing the contact lists up to date (a measurement right
    /// after generation or a radius change sees the new contacts).
    pub fn contacts_now(&mut self) -> CoreResult<Vec<ContactInfo>> {
        // Right after a step the lists hold every pair that acted in it, with its force; a
        // rebuild for the drift alone would only trade those forces for re-evaluated ones.
        if self.neighbors.dirty || !self.has_applied_forces() {
            self.ensure_neighbors()?;
        }
        Ok(self.contacts())
    }

    /// Porosity of a region (checked against the periodic domain).
    pub fn porosity(&self, region: &Region) -> CoreResult<Real> {
        region.check_in(&self.domain)?;
        Ok(porosity(self, region))
    }

    /// Porosity, coordination number and average stress of a region.
    pub fn measure_region(&mut self, region: &Region) -> CoreResult<Measurement> {
        region.check_in(&self.domain)?;
        let contacts = self.contacts_now()?;
        let (coord, nb) = coordination(self, region, &contacts);
        let (stress, nc) = average_stress(self, region, &contacts);
        Ok(Measurement {
            porosity: porosity(self, region),
            coordination: coord,
            stress,
            balls: nb,
            contacts: nc,
            volume: region.volume(),
        })
    }

    /// Index of the measurement region called `name` (case-insensitive).
    pub fn measure_index(&self, name: &str) -> Option<usize> {
        self.measures
            .iter()
            .position(|m| m.name.eq_ignore_ascii_case(name))
    }

    /// Add a named measurement region (`measure create`); names are unique.
    pub fn add_measure(&mut self, name: &str, region: Region) -> CoreResult<usize> {
        if name.is_empty() {
            return Err(CoreError::invalid(
                "name",
                "a measurement region needs a name",
            ));
        }
        if self.measure_index(name).is_some() {
            return Err(CoreError::State(format!(
                "a measurement region named '{name}' exists already"
            )));
        }
        match &region {
            Region::Sphere { center, radius } => {
                Region::sphere(*center, *radius)?;
            }
            Region::Box { lo, hi } => {
                Region::cuboid(*lo, *hi)?;
            }
        }
        region.check_in(&self.domain)?;
        self.measures.push(MeasureRegion {
            name: name.to_string(),
            region,
        });
        Ok(self.measures.len() - 1)
    }

    /// Delete a measurement region.
    pub fn delete_measure(&mut self, name: &str) -> CoreResult<()> {
        let i = self
            .measure_index(name)
            .ok_or_else(|| CoreError::NotFound {
                kind: "measurement region",
                name: name.to_string(),
            })?;
        self.measures.remove(i);
        Ok(())
    }

    /// Measure the named region.
    pub fn measure(&mut self, name: &str) -> CoreResult<Measurement> {
        let i = self
            .measure_index(name)
            .ok_or_else(|| CoreError::NotFound {
                kind: "measurement region",
                name: name.to_string(),
            })?;
        let region = self.measures[i].region.clone();
        self.measure_region(&region)
    }

    /// Stress tensor of every ball (dense index), compression positive, Pa.
    pub fn ball_stresses(&mut self) -> CoreResult<Vec<Tensor>> {
        let contacts = self.contacts_now()?;
        Ok(ball_stresses(self, &contacts))
    }

    /// Stress tensor of ball `i` (dense index) alone, compression positive, Pa; cost
    /// proportional to the ball's contacts (for `b.stress` in scripts).
    pub fn ball_stress(&self, i: usize) -> Tensor {
        let contacts = self.ball_contacts(i);
        let mut t = [[0.0; 3]; 3];
        if i >= self.balls.len() {
            return t;
        }
        // Whichever side of the contact the ball is, the term is f ⊗ n (R_i − u_n/2) with f the
        // force on ball 1 and n pointing to ball 1 (see `ball_stresses`).
        for c in &contacts {
            let arm = self.balls.radius[i] - 0.5 * c.overlap;
            add(&mut t, &outer(&c.force(), &(c.normal * arm)), 1.0);
        }
        let v = sphere_volume(self.balls.radius[i]);
        for row in t.iter_mut() {
            for x in row.iter_mut() {
                *x /= v;
            }
        }
        t
    }

    /// One number of a measurement region, for histories and scripts: `porosity`,
    /// `coordination`, `stress-xx|yy|zz|xy|xz|yz|yx|zx|zy`, `stress-mean` (or `pressure`; Pa,
    /// compression positive), `balls`, `contacts`. Reads the contact lists as they are (current
    /// during and after cycling; [`World::measure`] brings them up to date first), computing
    /// only what is asked.
    pub fn measure_quantity(&self, name: &str, what: &str) -> CoreResult<Real> {
        let w = what.to_ascii_lowercase();
        let comp = w.strip_prefix("stress-").and_then(|c| {
            let ax = |ch: char| "xyz".find(ch);
            let cs: Vec<char> = c.chars().collect();
            if cs.len() == 2 {
                Some((ax(cs[0])?, ax(cs[1])?))
            } else {
                None
            }
        });
        let known = [
            "porosity",
            "coordination",
            "stress-mean",
            "pressure",
            "balls",
            "contacts",
        ];
        if !known.contains(&w.as_str()) && comp.is_none() {
            return Err(CoreError::invalid(
                "quantity",
                format!("unknown measurement '{what}' (porosity, coordination, stress-xx ... stress-zz, stress-mean, balls, contacts)"),
            ));
        }
        let i = self
            .measure_index(name)
            .ok_or_else(|| CoreError::NotFound {
                kind: "measurement region",
                name: name.to_string(),
            })?;
        let region = &self.measures[i].region;
        if w == "porosity" {
            return Ok(porosity(self, region));
        }
        let contacts = self.contacts();
        Ok(match (w.as_str(), comp) {
            (_, Some((i, j))) => average_stress(self, region, &contacts).0[i][j],
            ("stress-mean" | "pressure", _) => {
                mean_stress(&average_stress(self, region, &contacts).0)
            }
            ("coordination", _) => coordination(self, region, &contacts).0,
            ("balls", _) => coordination(self, region, &contacts).1 as Real,
            _ => average_stress(self, region, &contacts).1 as Real,
        })
    }

    /// Contact-force statistics over the contacts `filter` keeps.
    pub fn contact_force_stats(
        &mut self,
        filter: &ContactFilter,
        bins: usize,
    ) -> CoreResult<ForceStats> {
        if let Some(r) = &filter.region {
            r.check_in(&self.domain)?;
        }
        let contacts = self.contacts_now()?;
        Ok(force_stats(self, &contacts, filter, bins))
    }

    /// Balls produced (deleted) at each destroy face: [x-, x+, y-, y+, z-, z+].
    pub fn produced_per_face(&self) -> [u64; 6] {
        self.domain.produced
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
