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

use super::error::{positive, CoreError, CoreResult};
use super::math::{Real, Vec3, PI};
use super::rng::Rng;
use super::world::World;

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
            density: super::world::DEFAULT_DENSITY,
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
    pub(crate) fn new(world: &World, lo: Vec3, hi: Vec3, reach: Real, n: usize) -> CellGrid {
        let d = &world.domain;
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
struct Placement {
    lo: Vec3,
    hi: Vec3,
    /// Axis is periodic and the box spans the domain on it: positions anywhere, no margin.
    wrap: [bool; 3],
}

fn resolve_box(world: &World, bounds: Option<(Vec3, Vec3)>) -> CoreResult<(Vec3, Vec3)> {
    let (lo, hi) = match bounds {
        Some(b) => b,
        None => {
            if !world.domain.bounded {
                return Err(CoreError::State(
                    "no box given and no model domain set: give `box xl xu yl yu zl zu`".into(),
                ));
            }
            (world.domain.lo, world.domain.hi)
        }
    };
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
    Ok((lo, hi))
}

fn placement(world: &World, lo: Vec3, hi: Vec3) -> Placement {
    let d = &world.domain;
    let mut wrap = [false; 3];
    for (k, w) in wrap.iter_mut().enumerate() {
        let tol = 1e-9 * d.length(k).abs().max(1e-300);
        *w = d.periodic(k) && (lo[k] - d.lo[k]).abs() <= tol && (hi[k] - d.hi[k]).abs() <= tol;
    }
    Placement { lo, hi, wrap }
}

fn check_fits(pl: &Placement, r: Real) -> CoreResult<()> {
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

fn draw_position(rng: &mut Rng, pl: &Placement, r: Real) -> Vec3 {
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

fn check_group_density(world: &World, group: u16, density: Real) -> CoreResult<()> {
    positive("density", density)?;
    if group as usize >= world.groups.len() {
        return Err(CoreError::NotFound {
            kind: "group",
            name: group.to_string(),
        });
    }
    Ok(())
}

impl World {
    /// `ball generate`: up to `number` random non-overlapping balls fully inside the box (on a
    /// periodic axis that the box spans, anywhere, with overlaps tested across the boundary),
    /// not overlapping existing balls either. Each ball's radius is drawn first (all radii, in
    /// order); then positions are drawn for it until it fits, at most `tries` attempts in all.
    /// The overlap test uses a cell grid, so the cost is O(N). Fewer balls than asked is not an
    /// error: see [`GenerateReport::short`]. On an error nothing has changed.
    pub fn generate(&mut self, spec: &GenerateSpec) -> CoreResult<GenerateReport> {
        self.generate_observed(spec, &mut |_| {})
    }

    /// [`World::generate`], calling `placed(count)` after each ball is placed (for a progress
    /// display; the callback sees nothing of the model).
    pub fn generate_observed(
        &mut self,
        spec: &GenerateSpec,
        placed_so_far: &mut dyn FnMut(usize),
    ) -> CoreResult<GenerateReport> {
        self.in_group(spec.group.as_deref(), spec.seed, |w, group| {
            w.generate_in(spec, group, placed_so_far)
        })
    }

    fn generate_in(
        &mut self,
        spec: &GenerateSpec,
        group: u16,
        placed_so_far: &mut dyn FnMut(usize),
    ) -> CoreResult<GenerateReport> {
        if spec.number == 0 {
            return Err(CoreError::invalid("number", "expected at least 1 ball"));
        }
        if spec.number > 50_000_000 {
            return Err(CoreError::invalid(
                "number",
                format!(
                    "{} balls is more than ballast supports (50,000,000)",
                    spec.number
                ),
            ));
        }
        spec.radius.validate()?;
        check_group_density(self, group, spec.density)?;
        let (lo, hi) = resolve_box(self, spec.bounds)?;
        let pl = placement(self, lo, hi);
        check_fits(&pl, spec.radius.min_radius())?;
        let tries = match spec.tries {
            Some(0) => return Err(CoreError::invalid("tries", "expected at least 1")),
            Some(t) => t,
            None => default_tries(spec.number),
        };

        // Refused before anything changes (the generator's state included) when the balls
        // cannot fit in memory; the big arrays are reserved fallibly.
        let what = format!("generating {} balls", spec.number);
        super::budget::check_balls(&what, spec.number as u64)?;
        let n_old = self.balls.len();
        let oom = |e| super::budget::reserve_error(&what, e);
        let mut radii: Vec<Real> = Vec::new();
        let mut pos: Vec<Vec3> = Vec::new();
        let mut rad: Vec<Real> = Vec::new();
        radii.try_reserve_exact(spec.number).map_err(oom)?;
        pos.try_reserve_exact(n_old + spec.number).map_err(oom)?;
        rad.try_reserve_exact(n_old + spec.number).map_err(oom)?;
        radii.extend((0..spec.number).map(|_| spec.radius.sample(&mut self.rng)));
        let r_new = radii.iter().cloned().fold(0.0, Real::max);
        let r_old = self.balls.radius.iter().cloned().fold(0.0, Real::max);
        let reach = r_new + r_new.max(r_old);
        let mut grid = CellGrid::new(self, lo, hi, reach, n_old + spec.number);
        for i in 0..n_old {
            grid.insert(i, &self.balls.pos[i]);
            pos.push(self.balls.pos[i]);
            rad.push(self.balls.radius[i]);
        }
        let periodic = self.domain.periodic_lengths();
        let any_periodic = periodic.iter().any(|p| p.is_some());
        let mut attempts = 0u64;
        let mut placed = 0usize;
        'balls: for &r in &radii {
            if check_fits(&pl, r).is_err() {
                continue;
            }
            // Old balls bigger than the new ones are caught: the grid reach covers r + r_old.
            while attempts < tries {
                attempts += 1;
                let p = draw_position(&mut self.rng, &pl, r);
                let mut free = true;
                grid.for_each_near(&p, |j| {
                    let d = if any_periodic {
                        self.domain.separation(&p, &pos[j], &periodic)
                    } else {
                        p - pos[j]
                    };
                    let s = r + rad[j];
                    if d.norm_squared() < s * s {
                        free = false;
                    }
                    free
                });
                if free {
                    grid.insert(pos.len(), &p);
                    pos.push(p);
                    rad.push(r);
                    placed += 1;
                    placed_so_far(placed);
                    continue 'balls;
                }
            }
            break;
        }
        let first = self.balls.next_id();
        self.balls.try_reserve_exact(placed).map_err(oom)?;
        for i in n_old..pos.len() {
            self.add_ball(pos[i], rad[i], spec.density, group)?;
        }
        let porosity = super::measure::porosity(self, &super::measure::Region::Box { lo, hi });
        Ok(GenerateReport {
            requested: spec.number,
            placed,
            attempts,
            tries,
            ids: first..self.balls.next_id(),
            porosity,
        })
    }

    /// `ball distribute`: balls at uniform random positions, overlaps allowed, until the
    /// porosity counted without overlaps (1 − Σ V_ball / V_box) reaches the target (the last
    /// ball is kept when that brings the count closer), then [`World::relax`].
    /// A failed distribute drops the group it created only when no ball joined it (a
    /// refused relaxation step keeps the balls placed so far).
    pub fn distribute(&mut self, spec: &DistributeSpec) -> CoreResult<DistributeReport> {
        self.in_group(spec.group.as_deref(), spec.seed, |w, group| {
            w.distribute_in(spec, group)
        })
    }

    fn distribute_in(&mut self, spec: &DistributeSpec, group: u16) -> CoreResult<DistributeReport> {
        check_porosity(spec.porosity)?;
        spec.radius.validate()?;
        check_group_density(self, group, spec.density)?;
        let (lo, hi) = resolve_box(self, spec.bounds)?;
        let pl = placement(self, lo, hi);
        check_fits(&pl, spec.radius.min_radius())?;
        if let Some(r) = &spec.relax {
            check_relax(r)?;
        }
        let v_box = (hi - lo).product();
        let target = (1.0 - spec.porosity) * v_box;
        let mean_v = 4.0 / 3.0 * PI * spec.radius.mean().powi(3);
        if target / mean_v > 50_000_000.0 {
            return Err(CoreError::invalid(
                "porosity",
                "the box would need more than 50,000,000 balls",
            ));
        }
        // At most this many balls (E[r^3] >= mean^3): refused up front when they cannot fit.
        let most = (target / mean_v).ceil() as usize;
        let what = format!("distributing up to {most} balls");
        super::budget::check_balls(&what, most as u64)?;
        let oom = |e| super::budget::reserve_error(&what, e);
        let mut radii = Vec::new();
        radii.try_reserve_exact(most).map_err(oom)?;
        let mut solid = 0.0;
        while solid < target {
            let r = spec.radius.sample(&mut self.rng);
            if check_fits(&pl, r).is_err() {
                continue;
            }
            let v = 4.0 / 3.0 * PI * r * r * r;
            if solid + v > target && (solid + v - target) > (target - solid) {
                break;
            }
            solid += v;
            radii.push(r);
        }
        let first = self.balls.next_id();
        self.balls.try_reserve_exact(radii.len()).map_err(oom)?;
        let positions: Vec<Vec3> = radii
            .iter()
            .map(|&r| draw_position(&mut self.rng, &pl, r))
            .collect();
        for (p, &r) in positions.iter().zip(&radii) {
            self.add_ball(*p, r, spec.density, group)?;
        }
        let ids = first..self.balls.next_id();
        let relax = match &spec.relax {
            Some(r) => Some(self.relax(r)?),
            None => None,
        };
        let porosity = super::measure::porosity(self, &super::measure::Region::Box { lo, hi });
        Ok(DistributeReport {
            placed: radii.len(),
            ids,
            nominal_porosity: 1.0 - solid / v_box,
            porosity,
            relax,
        })
    }

    /// Relax the model: steps with local damping at least `spec.damp` (each ball's own damping
    /// is restored afterwards) and FIRE mixing or velocities zeroed every `spec.calm` steps,
    /// until the mean relative overlap of ball–ball contacts is below `spec.overlap` or
    /// `spec.max_steps`. Velocities are zeroed at the end.
    pub fn relax(&mut self, spec: &RelaxSpec) -> CoreResult<RelaxReport> {
        check_relax(spec)?;
        // Saved by id: balls may be deleted at destroy faces while relaxing.
        let saved: Vec<(u32, Real)> = self
            .balls
            .id
            .iter()
            .copied()
            .zip(self.balls.damp.iter().copied())
            .collect();
        for d in self.balls.damp.iter_mut() {
            *d = d.max(spec.damp);
        }
        let result = self.relax_inner(spec);
        self.calm();
        for (id, d) in saved {
            if let Some(i) = self.balls.index(id) {
                self.balls.damp[i] = d;
            }
        }
        result
    }

    fn relax_inner(&mut self, spec: &RelaxSpec) -> CoreResult<RelaxReport> {
        let check_every = 50u64;
        let mut steps = 0u64;
        let mut fire = Fire::new();
        let (mut mean, mut max) = overlap_stats(self)?;
        if mean <= spec.overlap {
            return Ok(RelaxReport {
                steps,
                overlap: mean,
                max_overlap: max,
                converged: true,
            });
        }
        while steps < spec.max_steps {
            self.step()?;
            steps += 1;
            if spec.fire {
                fire.mix(self);
            } else if spec.calm > 0 && steps.is_multiple_of(spec.calm) {
                self.calm();
            }
            if steps.is_multiple_of(check_every) || steps == spec.max_steps {
                (mean, max) = overlap_stats(self)?;
                if mean <= spec.overlap {
                    return Ok(RelaxReport {
                        steps,
                        overlap: mean,
                        max_overlap: max,
                        converged: true,
                    });
                }
            }
        }
        Ok(RelaxReport {
            steps,
            overlap: mean,
            max_overlap: max,
            converged: false,
        })
    }

    /// Zero every ball's velocity and spin (PFC's `calm`).
    pub fn calm(&mut self) {
        for v in self.balls.vel.iter_mut() {
            *v = Vec3::zeros();
        }
        for w in self.balls.spin.iter_mut() {
            *w = Vec3::zeros();
        }
    }

    /// `ball expand`: scale the radii of the balls whose centre is in the box by
    /// m = ((1 − P)/(1 − n))^(1/3) (n the porosity measured in the box, overlaps subtracted),
    /// at most `max_growth` per increment, relaxing after each, until |n − P| ≤ tolerance / 2
    /// (or `max_rounds`). Radii change at constant density. On an error nothing has changed.
    pub fn expand(&mut self, spec: &ExpandSpec) -> CoreResult<ExpandReport> {
        self.expand_observed(spec, &mut |_, _, _| {})
    }

    /// [`World::expand`], calling `round(rounds, relaxation steps, porosity)` after each
    /// increment (for a progress display).
    pub fn expand_observed(
        &mut self,
        spec: &ExpandSpec,
        round: &mut dyn FnMut(usize, u64, Real),
    ) -> CoreResult<ExpandReport> {
        // Rounds of growth and relaxation: a failure in a later one must not keep the earlier.
        self.all_or_nothing(|w| w.expand_rounds(spec, round))
    }

    fn expand_rounds(
        &mut self,
        spec: &ExpandSpec,
        round: &mut dyn FnMut(usize, u64, Real),
    ) -> CoreResult<ExpandReport> {
        check_porosity(spec.porosity)?;
        positive("tolerance", spec.tolerance)?;
        positive("growth", spec.max_growth)?;
        let (lo, hi) = resolve_box(self, spec.bounds)?;
        let region = super::measure::Region::Box { lo, hi };
        let members: Vec<usize> = (0..self.balls.len())
            .filter(|&i| {
                region.contains(&super::measure::wrap_point(
                    &self.domain,
                    &self.balls.pos[i],
                ))
            })
            .collect();
        if members.is_empty() {
            return Err(CoreError::State(
                "no ball has its centre in the box: nothing to expand".into(),
            ));
        }
        let relax = RelaxSpec {
            max_steps: spec.relax_steps,
            overlap: 0.0,
            calm: spec.calm,
            damp: 0.7,
            fire: false,
        };
        let n0 = super::measure::porosity(self, &region);
        let mut n = n0;
        let mut factor = 1.0;
        let mut rounds = 0;
        let mut steps = 0;
        let target = spec.porosity;
        while rounds < spec.max_rounds {
            if (n - target).abs() <= 0.5 * spec.tolerance {
                break;
            }
            let g = spec.max_growth;
            let m = ((1.0 - target) / (1.0 - n))
                .cbrt()
                .clamp(1.0 / (1.0 + g), 1.0 + g);
            for &i in &members {
                let r = self.balls.radius[i] * m;
                self.set_radius(i, r)?;
            }
            self.invalidate_tables();
            factor *= m;
            rounds += 1;
            if spec.relax_steps > 0 {
                steps += self.relax(&relax)?.steps;
            }
            n = super::measure::porosity(self, &region);
            round(rounds as usize, steps, n);
        }
        Ok(ExpandReport {
            porosity_start: n0,
            porosity: n,
            factor,
            rounds,
            steps,
            converged: (n - target).abs() <= spec.tolerance,
        })
    }
}

fn check_porosity(p: Real) -> CoreResult<()> {
    if p.is_finite() && p > 0.0 && p < 1.0 {
        Ok(())
    } else {
        Err(CoreError::invalid(
            "porosity",
            format!("expected 0 < P < 1, got {p}"),
        ))
    }
}

fn check_relax(r: &RelaxSpec) -> CoreResult<()> {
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

/// FIRE velocity mixing (Bitzek et al. 2006, Phys. Rev. Lett. 97, 170201) on top of the
/// model's own steps (the timestep is left alone): while the power P = Σ f·v is positive the
/// velocities are steered towards the forces, v ← (1−a) v + a |v| f/|f|, with `a` decaying
/// after 5 good steps; when P ≤ 0 all velocities are zeroed and `a` is reset.
struct Fire {
    a: Real,
    good: u32,
}

impl Fire {
    fn new() -> Fire {
        Fire { a: 0.1, good: 0 }
    }

    fn mix(&mut self, w: &mut World) {
        use super::balls::fix;
        let b = &mut w.balls;
        let (mut p, mut f2, mut v2) = (0.0, 0.0, 0.0);
        for i in 0..b.len() {
            if b.fixity[i] & fix::VEL != 0 {
                continue;
            }
            p += b.force[i].dot(&b.vel[i]);
            f2 += b.force[i].norm_squared();
            v2 += b.vel[i].norm_squared();
        }
        if p > 0.0 && f2 > 0.0 {
            let scale = self.a * (v2 / f2).sqrt();
            for i in 0..b.len() {
                if b.fixity[i] & fix::VEL != 0 {
                    continue;
                }
                b.vel[i] = b.vel[i] * (1.0 - self.a) + b.force[i] * scale;
            }
            self.good += 1;
            if self.good > 5 {
                self.a *= 0.99;
            }
        } else {
            for i in 0..b.len() {
                if b.fixity[i] & fix::VEL == 0 {
                    b.vel[i] = Vec3::zeros();
                }
                if b.fixity[i] & fix::SPIN == 0 {
                    b.spin[i] = Vec3::zeros();
                }
            }
            self.a = 0.1;
            self.good = 0;
        }
    }
}

/// Mean and largest ball–ball overlap relative to the smaller radius of the pair.
fn overlap_stats(w: &mut World) -> CoreResult<(Real, Real)> {
    w.ensure_neighbors()?;
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for c in w.contacts() {
        if let super::world::Other::Ball(j) = c.other {
            let rel = c.overlap / w.balls.radius[c.ball1].min(w.balls.radius[j]);
            sum += rel;
            max = max.max(rel);
            n += 1;
        }
    }
    Ok((if n > 0 { sum / n as Real } else { 0.0 }, max))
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
