//! Packing: random non-overlapping placement (`ball generate`), overlapping placement to a
//! porosity (`ball distribute`), radius expansion to a target porosity (`ball expand`) and the
//! relaxation the last two rely on.
//!
//! Every random number comes from [`World::rng`], drawn in a fixed order (all radii first, then
//! positions ball by ball), so the same seed gives the same pack bit for bit and different seeds
//! give independent realisations.
//!
//! Radius laws ([`RadiusLaw`]):
//! - uniform in [RLO, RHI];
//! - Gaussian (`gauss`): mean (RLO+RHI)/2 and standard deviation (RHI−RLO)/2 (PFC's convention),
//!   optionally cut off to [LO, HI] × mean (Canon et al. 2003 use 0.75–1.25). A radius outside
//!   the cut-off is *redrawn*, not clamped, so the radii follow the truncated normal law (no
//!   pile-up at the bounds). Without a cut-off a radius is redrawn only when it is not positive.

use super::domain::Domain;
use super::error::{positive, CoreError, CoreResult};
use super::math::{Real, Vec3};
use super::rng::Rng;

/// Default number of placement attempts of `ball generate`: 20,000 in all (PFC's default), or
/// 20 per requested ball when that is more.
pub fn default_tries(number: usize) -> u64 {
    (20 * number as u64).max(20_000)
}

/// How radii are drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum RadiusLaw {
    /// Uniform in [lo, hi], m.
    Uniform {
        /// Smallest radius, m.
        lo: Real,
        /// Largest radius, m.
        hi: Real,
    },
    /// Normal law with `mean` and `std` (m), redrawn until inside `cutoff` × mean (or positive).
    Gauss {
        /// Mean radius, m.
        mean: Real,
        /// Standard deviation, m.
        std: Real,
        /// Keep radii in [lo, hi] × mean (dimensionless factors).
        cutoff: Option<(Real, Real)>,
    },
}

impl RadiusLaw {
    /// Uniform radii in [lo, hi] (hi = lo gives one size).
    pub fn uniform(lo: Real, hi: Real) -> CoreResult<RadiusLaw> {
        let law = RadiusLaw::Uniform { lo, hi };
        law.validate()?;
        Ok(law)
    }

    /// PFC's `radius RLO RHI gauss [cutoff LO HI]`: mean (RLO+RHI)/2, std (RHI−RLO)/2.
    pub fn gauss(rlo: Real, rhi: Real, cutoff: Option<(Real, Real)>) -> CoreResult<RadiusLaw> {
        positive("radius", rlo)?;
        positive("radius", rhi)?;
        if rhi < rlo {
            return Err(CoreError::invalid(
                "radius",
                format!("upper radius {rhi} is below the lower radius {rlo}"),
            ));
        }
        Self::gauss_mean_std(0.5 * (rlo + rhi), 0.5 * (rhi - rlo), cutoff)
    }

    /// A normal law given by its mean and standard deviation (m).
    pub fn gauss_mean_std(
        mean: Real,
        std: Real,
        cutoff: Option<(Real, Real)>,
    ) -> CoreResult<RadiusLaw> {
        let law = RadiusLaw::Gauss { mean, std, cutoff };
        law.validate()?;
        Ok(law)
    }

    /// Check the parameters; a cut-off must keep a usable part of the law.
    pub fn validate(&self) -> CoreResult<()> {
        match *self {
            RadiusLaw::Uniform { lo, hi } => {
                positive("radius", lo)?;
                positive("radius", hi)?;
                if hi < lo {
                    return Err(CoreError::invalid(
                        "radius",
                        format!("upper radius {hi} is below the lower radius {lo}"),
                    ));
                }
            }
            RadiusLaw::Gauss { mean, std, cutoff } => {
                positive("mean radius", mean)?;
                if !(std.is_finite() && std >= 0.0) {
                    return Err(CoreError::invalid(
                        "standard deviation",
                        format!("expected a finite value >= 0, got {std}"),
                    ));
                }
                let (a, b) = match cutoff {
                    Some((lo, hi)) => {
                        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo) {
                            return Err(CoreError::invalid(
                                "cutoff",
                                format!("expected 0 <= LO < HI (factors of the mean radius), got {lo} {hi}"),
                            ));
                        }
                        (lo * mean, hi * mean)
                    }
                    None => (0.0, Real::INFINITY),
                };
                let p = if std == 0.0 {
                    if mean > a && mean <= b {
                        1.0
                    } else {
                        0.0
                    }
                } else {
                    normal_cdf((b - mean) / std) - normal_cdf((a - mean) / std)
                };
                if p < 1e-6 {
                    return Err(CoreError::invalid(
                        "cutoff",
                        format!("the cut-off [{a:.4e}, {b:.4e}] m keeps almost nothing of the normal law (mean {mean:.4e}, std {std:.4e})"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Smallest radius the law can give, m (for a Gaussian without cut-off: mean − 3 std, at
    /// least 1 % of the mean).
    pub fn min_radius(&self) -> Real {
        match *self {
            RadiusLaw::Uniform { lo, .. } => lo,
            RadiusLaw::Gauss {
                mean,
                std,
                cutoff: Some((lo, _)),
            } => (lo * mean).max(if std == 0.0 { mean } else { 0.0 }),
            RadiusLaw::Gauss {
                mean,
                std,
                cutoff: None,
            } => (mean - 3.0 * std).max(0.01 * mean),
        }
    }

    /// Nominal mean radius, m.
    pub fn mean(&self) -> Real {
        match *self {
            RadiusLaw::Uniform { lo, hi } => 0.5 * (lo + hi),
            RadiusLaw::Gauss { mean, .. } => mean,
        }
    }

    /// Draw one radius, m.
    pub fn sample(&self, rng: &mut Rng) -> Real {
        match *self {
            RadiusLaw::Uniform { lo, hi } => {
                let u = rng.uniform();
                if hi > lo {
                    lo + (hi - lo) * u
                } else {
                    lo
                }
            }
            RadiusLaw::Gauss { mean, std, cutoff } => {
                if std == 0.0 {
                    return mean;
                }
                let (a, b) = match cutoff {
                    Some((lo, hi)) => (lo * mean, hi * mean),
                    None => (0.0, Real::INFINITY),
                };
                // `validate` guarantees an acceptance probability of at least 1e-6; the cap only
                // keeps a pathological stream from looping for ever.
                for _ in 0..100_000_000u64 {
                    let r = mean + std * rng.normal();
                    if r > 0.0 && r >= a && r <= b {
                        return r;
                    }
                }
                mean
            }
        }
    }
}

/// Standard normal cumulative distribution (Abramowitz & Stegun 7.1.26 erf, |error| < 1.5e-7).
fn normal_cdf(x: Real) -> Real {
    if x == Real::INFINITY {
        return 1.0;
    }
    if x == Real::NEG_INFINITY {
        return 0.0;
    }
    let z = x / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    0.5 * (1.0 + if z >= 0.0 { erf } else { -erf })
}

/// What `ball generate` does.
#[derive(Clone, Debug)]
pub struct GenerateSpec {
    /// Balls asked for.
    pub number: usize,
    /// Radius law.
    pub radius: RadiusLaw,
    /// Box to fill (lower, upper corner, m); `None`: the model domain.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Most placement attempts in all; `None`: [`default_tries`].
    pub tries: Option<u64>,
    /// Group of the new balls by name (`None`: the default group); a new name is created,
    /// and dropped again when the operation fails.
    pub group: Option<String>,
    /// Density of the new balls, kg/m³.
    pub density: Real,
    /// Restart the random stream from this seed first (`None`: continue the stream); a
    /// failed operation puts the old seed and stream back.
    pub seed: Option<u64>,
}

impl GenerateSpec {
    /// `number` balls with radii from `radius` in the box `lo`–`hi`, default group and density.
    pub fn new(number: usize, radius: RadiusLaw, lo: Vec3, hi: Vec3) -> GenerateSpec {
        GenerateSpec {
            number,
            radius,
            bounds: Some((lo, hi)),
            tries: None,
            group: None,
            density: super::balls::DEFAULT_DENSITY,
            seed: None,
        }
    }
}

/// What `ball generate` did.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateReport {
    /// Balls asked for.
    pub requested: usize,
    /// Balls placed.
    pub placed: usize,
    /// Placement attempts used.
    pub attempts: u64,
    /// Attempts allowed.
    pub tries: u64,
    /// Stable ids of the new balls (consecutive).
    pub ids: std::ops::Range<u32>,
    /// Porosity of the box right after placement (no overlaps by construction).
    pub porosity: Real,
}

impl GenerateReport {
    /// True when fewer balls than asked were placed.
    pub fn short(&self) -> bool {
        self.placed < self.requested
    }

    /// One line for the user, with a warning when the box could not take every ball.
    pub fn message(&self) -> String {
        if self.short() {
            format!(
                "warning: placed {} of {} balls ({} attempts, the limit `tries` {} reached); porosity of the box {:.4}",
                self.placed, self.requested, self.attempts, self.tries, self.porosity
            )
        } else {
            format!(
                "placed {} balls ({} attempts); porosity of the box {:.4}",
                self.placed, self.attempts, self.porosity
            )
        }
    }
}

/// What `ball distribute` does.
#[derive(Clone, Debug)]
pub struct DistributeSpec {
    /// Target porosity in (0, 1), counted without overlaps.
    pub porosity: Real,
    /// Radius law.
    pub radius: RadiusLaw,
    /// Box to fill; `None`: the model domain.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Group of the new balls by name (`None`: the default group), as [`GenerateSpec::group`].
    pub group: Option<String>,
    /// Density, kg/m³.
    pub density: Real,
    /// Seed of the random stream, as [`GenerateSpec::seed`].
    pub seed: Option<u64>,
    /// Relaxation after placement (`None`: none).
    pub relax: Option<RelaxSpec>,
}

/// What `ball distribute` did.
#[derive(Clone, Debug)]
pub struct DistributeReport {
    /// Balls placed.
    pub placed: usize,
    /// Stable ids of the new balls.
    pub ids: std::ops::Range<u32>,
    /// Porosity counted without overlaps (Σ ball volumes / box volume).
    pub nominal_porosity: Real,
    /// Porosity measured after relaxation (overlaps subtracted).
    pub porosity: Real,
    /// The relaxation.
    pub relax: Option<RelaxReport>,
}

/// Relaxation: steps with local damping at least `damp`, and either FIRE velocity mixing
/// (`fire`, the default: fastest to remove overlaps in dense packs) or velocities zeroed every
/// `calm` steps, until the mean overlap of ball–ball contacts is below `overlap` × the smaller
/// radius. Note that a contact law with friction 0 means *no slip limit* (pure Hooke): a pack
/// meant to relax without friction needs `ks = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct RelaxSpec {
    /// Most steps.
    pub max_steps: u64,
    /// Mean relative overlap to reach (overlap / smaller radius), dimensionless.
    pub overlap: Real,
    /// Zero all velocities every `calm` steps (0: never).
    pub calm: u64,
    /// Local damping used while relaxing (a ball keeps its own when larger).
    pub damp: Real,
    /// Use FIRE velocity mixing instead of `calm` (see [`World::relax`]).
    pub fire: bool,
}

impl Default for RelaxSpec {
    fn default() -> Self {
        RelaxSpec {
            max_steps: 20_000,
            overlap: 0.005,
            calm: 10,
            damp: 0.3,
            fire: true,
        }
    }
}

/// What a relaxation did.
#[derive(Clone, Debug, PartialEq)]
pub struct RelaxReport {
    /// Steps taken.
    pub steps: u64,
    /// Mean relative overlap at the end.
    pub overlap: Real,
    /// Largest relative overlap at the end.
    pub max_overlap: Real,
    /// Whether the overlap criterion was met.
    pub converged: bool,
}

/// What `ball expand` does.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpandSpec {
    /// Target porosity in (0, 1), measured exactly (overlaps subtracted) in the box.
    pub porosity: Real,
    /// Box in which porosity is measured and whose balls (centres) grow; `None`: the domain.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Accepted |n − P| at the end.
    pub tolerance: Real,
    /// Largest relative radius change per increment (0.02: 2 %).
    pub max_growth: Real,
    /// Relaxation steps after each increment.
    pub relax_steps: u64,
    /// Zero velocities every `calm` steps during relaxation.
    pub calm: u64,
    /// Most increments.
    pub max_rounds: u32,
}

impl ExpandSpec {
    /// Expand to `porosity` in the domain with the default schedule.
    pub fn new(porosity: Real) -> ExpandSpec {
        ExpandSpec {
            porosity,
            bounds: None,
            tolerance: 0.005,
            max_growth: 0.02,
            relax_steps: 200,
            calm: 10,
            max_rounds: 400,
        }
    }
}

/// What `ball expand` did.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpandReport {
    /// Porosity before.
    pub porosity_start: Real,
    /// Porosity at the end.
    pub porosity: Real,
    /// Product of the radius factors applied.
    pub factor: Real,
    /// Increments.
    pub rounds: u32,
    /// Relaxation steps in all.
    pub steps: u64,
    /// |n − P| within the tolerance.
    pub converged: bool,
}

impl ExpandReport {
    /// One line for the user.
    pub fn message(&self) -> String {
        format!(
            "{}expanded radii by {:.5}: porosity {:.4} -> {:.4} ({} increments, {} steps)",
            if self.converged {
                ""
            } else {
                "warning: target not reached: "
            },
            self.factor,
            self.porosity_start,
            self.porosity,
            self.rounds,
            self.steps
        )
    }
}

/// A uniform grid of cells with linked lists, for incremental neighbour queries (generation)
/// and one-shot ones (measurements). Periodic axes of the domain are tiled exactly and wrap;
/// other axes cover `lo`–`hi`, and points outside are clamped into the edge cells (which keeps
/// every pair closer than a cell in neighbouring cells).
pub(crate) struct CellGrid {
    lo: Vec3,
    cell: Vec3,
    dims: [usize; 3],
    periodic: [Option<Real>; 3],
    head: Vec<u32>,
    next: Vec<u32>,
}

const NIL: u32 = u32::MAX;

impl CellGrid {
    /// A grid over `lo`–`hi` (replaced by the domain on periodic axes) whose cells are at least
    /// `reach` wide, for about `n` entries.
    pub(crate) fn new(d: &Domain, lo: Vec3, hi: Vec3, reach: Real, n: usize) -> CellGrid {
        let periodic = d.periodic_lengths();
        let (mut lo, mut hi) = (lo, hi);
        for k in 0..3 {
            if periodic[k].is_some() {
                lo[k] = d.lo[k];
                hi[k] = d.hi[k];
            }
        }
        let reach = if reach > 0.0 && reach.is_finite() {
            reach
        } else {
            1.0
        };
        let max_cells = (8 * n + 64) as Real;
        let mut cell = reach;
        let count = |c: Real| -> Real {
            (0..3)
                .map(|k| ((hi[k] - lo[k]) / c).floor().clamp(1.0, 1e7))
                .product::<Real>()
        };
        while count(cell) > max_cells {
            cell *= 1.26;
        }
        let mut dims = [1usize; 3];
        let mut size = Vec3::zeros();
        for k in 0..3 {
            let len = (hi[k] - lo[k]).max(0.0);
            dims[k] = ((len / cell).floor() as usize).clamp(1, 10_000_000);
            size[k] = if len > 0.0 {
                len / dims[k] as Real
            } else {
                cell
            };
            if size[k] < reach {
                size[k] = reach;
            }
        }
        let cells = dims[0] * dims[1] * dims[2];
        CellGrid {
            lo,
            cell: size,
            dims,
            periodic,
            head: vec![NIL; cells],
            next: Vec::with_capacity(n),
        }
    }

    fn coord(&self, x: Real, k: usize) -> usize {
        let c = ((x - self.lo[k]) / self.cell[k]).floor();
        if self.periodic[k].is_some() {
            (c as i64).rem_euclid(self.dims[k] as i64) as usize
        } else {
            c.clamp(0.0, (self.dims[k] - 1) as Real) as usize
        }
    }

    /// Add entry `idx` (entries must be added as 0, 1, 2, ...) at `p`.
    pub(crate) fn insert(&mut self, idx: usize, p: &Vec3) {
        debug_assert_eq!(idx, self.next.len());
        let c = (self.coord(p.z, 2) * self.dims[1] + self.coord(p.y, 1)) * self.dims[0]
            + self.coord(p.x, 0);
        self.next.push(self.head[c]);
        self.head[c] = idx as u32;
    }

    /// Call `f` with every entry in the cells around `p` (each entry once).
    pub(crate) fn for_each_near(&self, p: &Vec3, mut f: impl FnMut(usize) -> bool) {
        let mut axes: [[usize; 3]; 3] = [[0; 3]; 3];
        let mut lens = [0usize; 3];
        for k in 0..3 {
            let c = self.coord(p[k], k);
            let d = self.dims[k];
            let mut m = 0;
            if self.periodic[k].is_some() {
                if d < 3 {
                    for q in 0..d {
                        axes[k][m] = q;
                        m += 1;
                    }
                } else {
                    for q in [c + d - 1, c, c + 1] {
                        axes[k][m] = q % d;
                        m += 1;
                    }
                }
            } else {
                let a = c.saturating_sub(1);
                let b = (c + 1).min(d - 1);
                for q in a..=b {
                    axes[k][m] = q;
                    m += 1;
                }
            }
            lens[k] = m;
        }
        for &z in &axes[2][..lens[2]] {
            for &y in &axes[1][..lens[1]] {
                for &x in &axes[0][..lens[0]] {
                    let mut e = self.head[(z * self.dims[1] + y) * self.dims[0] + x];
                    while e != NIL {
                        if !f(e as usize) {
                            return;
                        }
                        e = self.next[e as usize];
                    }
                }
            }
        }
    }
}

/// Placement rules of a box in the model domain.
pub(crate) struct Placement {
    pub(crate) lo: Vec3,
    pub(crate) hi: Vec3,
    /// Axis is periodic and the box spans the domain on it: positions anywhere, no margin.
    pub(crate) wrap: [bool; 3],
}

pub(crate) fn check_fits(pl: &Placement, r: Real) -> CoreResult<()> {
    for k in 0..3 {
        if !pl.wrap[k] && pl.hi[k] - pl.lo[k] < 2.0 * r {
            return Err(CoreError::invalid(
                "box",
                format!(
                    "the box is {:.4e} m wide along {}, smaller than a ball of radius {:.4e} m",
                    pl.hi[k] - pl.lo[k],
                    ["x", "y", "z"][k],
                    r
                ),
            ));
        }
    }
    Ok(())
}

pub(crate) fn draw_position(rng: &mut Rng, pl: &Placement, r: Real) -> Vec3 {
    let mut p = Vec3::zeros();
    for k in 0..3 {
        p[k] = if pl.wrap[k] {
            rng.range(pl.lo[k], pl.hi[k])
        } else {
            rng.range(pl.lo[k] + r, pl.hi[k] - r)
        };
    }
    p
}

pub(crate) fn check_porosity(p: Real) -> CoreResult<()> {
    if p.is_finite() && p > 0.0 && p < 1.0 {
        Ok(())
    } else {
        Err(CoreError::invalid(
            "porosity",
            format!("expected 0 < P < 1, got {p}"),
        ))
    }
}

pub(crate) fn check_relax(r: &RelaxSpec) -> CoreResult<()> {
    if !(r.damp.is_finite() && (0.0..1.0).contains(&r.damp)) {
        return Err(CoreError::invalid(
            "damp",
            format!("expected 0 <= alpha < 1, got {}", r.damp),
        ));
    }
    if !(r.overlap.is_finite() && r.overlap >= 0.0) {
        return Err(CoreError::invalid(
            "overlap",
            format!("expected a finite value >= 0, got {}", r.overlap),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_cdf_values() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_cdf(1.0) - 0.841_344_746).abs() < 2e-7);
        assert!((normal_cdf(-2.5) - 0.006_209_665).abs() < 2e-7);
    }

    #[test]
    fn cutoff_is_respected_and_bad_laws_rejected() {
        let law = RadiusLaw::gauss(0.9, 1.1, Some((0.8, 1.2))).unwrap();
        let mut rng = Rng::new(3);
        for _ in 0..10_000 {
            let r = law.sample(&mut rng);
            assert!((0.8..=1.2).contains(&r));
        }
        assert!(RadiusLaw::gauss(1.0, 1.0001, Some((3.0, 4.0))).is_err());
        assert!(RadiusLaw::gauss(1.1, 0.9, None).is_err());
        assert!(RadiusLaw::uniform(-1.0, 1.0).is_err());
        assert!(RadiusLaw::gauss(1.0, 1.0, Some((0.9, 1.1))).is_ok());
        assert!(RadiusLaw::gauss(1.0, 1.0, Some((1.1, 1.2))).is_err());
    }
}
