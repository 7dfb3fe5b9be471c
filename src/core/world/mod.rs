//! The model: balls, walls, domain, contact laws and time. Everything here is the state a save
//! holds; scratch (the contact grid, parameter tables, the thread pool) lives beside it.

mod bond;
mod clump;
mod fluid;
mod generate;
mod measure;
mod rigid;

pub use super::balls::{DEFAULT_DENSITY, DEFAULT_LOCAL_DAMPING};
/// The most worker threads a model may use ([`World::set_threads`]).
pub const MAX_THREADS: usize = 1024;

pub use measure::{average_stress, ball_stresses, coordination, force_stats, porosity};

use super::balls::{BallSpec, Balls, BallsMut};
use super::bond::{BondKind, BondParams, BondSet, BondTarget};
use super::clump::Clumps;
use super::contact::{
    evaluate, with_law, ContactLaw, ContactOut, LawKind, Material, PairParams, RollingPair,
};
use super::detect::{BallView, Neighbors, WALL_BIT};
use super::domain::{Condition, Domain};
use super::error::{finite_value, non_negative, positive, CoreError, CoreResult};
use super::fluid::Fluid;
use super::math::{finite, Real, Shown, Vec3};
use super::rigid::RigidGroup;
use super::rng::Rng;
use super::step::{force_pass, integrate, ForceCtx, Kinematics, PassSums, ReactionBuffers};
use super::walls::{check_servo, ServoTarget, Wall, WallShape};
use serde::{Deserialize, Serialize};

/// How the timestep is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Timestep {
    /// Critical timestep (eq. 3.19) times `safety`, re-evaluated every `interval` steps from the
    /// smallest critical timestep of those steps, and at once when the step in use exceeds the
    /// current critical one.
    Auto {
        /// Safety factor, dimensionless (default 0.8).
        safety: Real,
        /// Steps between re-evaluations (default 1: every step). A timestep that follows the
        /// contact state step by step pumps energy into an undamped Hertz pack (the integrator
        /// is then not symplectic); 100 keeps it bounded, see README "Known problems".
        #[serde(default = "one_step")]
        interval: u64,
    },
    /// A fixed timestep, s.
    Fixed(Real),
}

fn one_step() -> u64 {
    1
}

/// Mass (kg) of a ball of radius `radius` (m) and density `density` (kg/m³), refusing a
/// radius or density that is not finite and positive, or a product that overflows to infinity
/// or underflows to zero (the step divides by the mass).
fn ball_mass(radius: Real, density: Real) -> CoreResult<Real> {
    positive("radius", radius)?;
    positive("density", density)?;
    let mass = density * super::balls::volume(radius);
    if mass.is_finite() && mass > 0.0 {
        Ok(mass)
    } else {
        Err(CoreError::invalid(
            "radius",
            format!("radius {radius} m with density {density} kg/m^3 gives a mass of {mass} kg; expected a finite mass > 0"),
        ))
    }
}

/// Statistics of the last force pass.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct StepStats {
    /// Number of touching contacts (ball–ball and ball–wall).
    pub contacts: u64,
    /// Mean contact force magnitude, N.
    pub mean_contact_force: Real,
    /// Largest contact force magnitude, N.
    pub max_contact_force: Real,
    /// Mean unbalanced force over free balls, N.
    pub mean_unbalanced_force: Real,
    /// Critical timestep of the last pass (without the safety factor), s.
    pub dt_critical: Real,
}

/// Scratch that is never saved.
#[derive(Default)]
struct Runtime {
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    tables_dirty: bool,
    pair_table: Vec<PairParams>,
    wall_table: Vec<PairParams>,
    k_ref: Vec<Real>,
    /// Some material has rolling resistance: the force pass keeps a moment per pair.
    rolling: bool,
    /// Pass A's cross-chunk reaction lists, reused from step to step.
    reactions: ReactionBuffers,
    /// Seconds spent in neighbour rebuilds, force passes and integration.
    stage_seconds: [f64; 3],
    /// Rigid group of each ball plus one, for the force pass (see [`World::rigid_map`]).
    rigid_of: Vec<u32>,
}

impl Clone for Runtime {
    fn clone(&self) -> Self {
        Runtime {
            tables_dirty: true,
            ..Default::default()
        }
    }
}

impl std::fmt::Debug for Runtime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Runtime(threads={})", self.threads)
    }
}

/// The force each pair applied to its owner in the last force pass, so that the contacts
/// reported are the forces applied. Saved with the model: a restored model reports what the
/// saved one did.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct AppliedForces {
    /// Per chunk of the pair lists, per pair, N ([`super::step::NO_CONTACT`] where the pair did
    /// not act).
    forces: Vec<Vec<Vec3>>,
    /// (step count, neighbour rebuilds) for which `forces` holds: the lists it was written for
    /// are current then. `None` after a refused step or a change of the lists.
    at: Option<(u64, u64)>,
}

/// The model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct World {
    /// All balls (read with [`World::balls`], write through [`World::balls_mut`]).
    pub(in crate::core) balls: Balls,
    /// All walls, in creation order.
    pub(in crate::core) walls: Vec<Wall>,
    /// The domain.
    pub(in crate::core) domain: Domain,
    /// The contact law of every contact.
    pub(in crate::core) law: LawKind,
    /// Group names; a ball's group is an index here. Group 0 is "default". One material per
    /// group: set through [`World::group_id`] and the contact-model setters only.
    pub(in crate::core) groups: Vec<String>,
    /// Contact material of each group.
    pub(in crate::core) materials: Vec<Material>,
    /// Gravity, m/s².
    pub(in crate::core) gravity: Vec3,
    /// Timestep rule.
    pub(in crate::core) timestep: Timestep,
    /// Timestep of the next step, s.
    pub(in crate::core) dt: Real,
    /// Timestep of the last step taken, s (0 before the first).
    #[serde(default)]
    pub(in crate::core) dt_last: Real,
    /// Smallest critical timestep since the automatic timestep was last re-evaluated, s.
    #[serde(default)]
    pub(in crate::core) dt_window_min: Real,
    /// Steps since the automatic timestep was last re-evaluated.
    #[serde(default)]
    pub(in crate::core) dt_window_steps: u64,
    /// Model time, s.
    pub(in crate::core) time: Real,
    /// Steps taken.
    pub(in crate::core) step: u64,
    /// Global viscous damping coefficient c (force −c m v), 1/s.
    pub(in crate::core) viscous_damping: Real,
    /// Verlet skin as a fraction of the mean ball diameter, dimensionless.
    pub(in crate::core) skin_fraction: Real,
    /// Random generator.
    pub(in crate::core) rng: Rng,
    /// Seed the generator was last set from.
    pub(in crate::core) seed: u64,
    /// Contact lists and their tangential history. The force pass indexes through them
    /// without bounds checks: only the core builds them (read them with [`World::neighbors`]).
    pub(in crate::core) neighbors: Neighbors,
    /// Statistics of the last force pass.
    pub(in crate::core) stats: StepStats,
    /// Fluid coupling, when on (see [`super::fluid`]).
    #[serde(default)]
    pub(in crate::core) fluid: Option<Fluid>,
    /// Named measurement regions (`measure create`).
    #[serde(default)]
    pub(in crate::core) measures: Vec<super::measure::MeasureRegion>,
    /// Bonds: brittle cohesion, contact and parallel bonds (see [`super::bond`]).
    #[serde(default)]
    pub(in crate::core) bonds: BondSet,
    /// Clumps and clump templates (see [`super::clump`]).
    #[serde(default)]
    pub(in crate::core) clumps: Clumps,
    /// The forces the contacts applied in the last step (what [`World::contacts`] reports).
    #[serde(default)]
    applied: AppliedForces,
    /// Rigid groups of balls under a servo (see [`super::rigid`]). Saved after the rest of the
    /// model (the save format's trailer), so a save without any still reads.
    #[serde(skip)]
    pub(in crate::core) rigid: Vec<RigidGroup>,
    #[serde(skip)]
    runtime: Runtime,
}

impl Default for World {
    fn default() -> Self {
        World::new()
    }
}

impl World {
    /// An empty model: no gravity, linear law with default material, automatic timestep.
    pub fn new() -> Self {
        World {
            balls: Balls::default(),
            walls: Vec::new(),
            domain: Domain::default(),
            law: LawKind::Linear,
            groups: vec!["default".to_string()],
            materials: vec![Material::default()],
            gravity: Vec3::zeros(),
            timestep: Timestep::Auto {
                safety: 0.8,
                interval: 1,
            },
            dt: 0.0,
            dt_last: 0.0,
            dt_window_min: 0.0,
            dt_window_steps: 0,
            time: 0.0,
            step: 0,
            viscous_damping: 0.0,
            skin_fraction: 0.1,
            rng: Rng::new(0),
            seed: 0,
            neighbors: Neighbors {
                dirty: true,
                ..Default::default()
            },
            stats: StepStats::default(),
            fluid: None,
            measures: Vec::new(),
            bonds: BondSet::default(),
            clumps: Clumps::default(),
            applied: AppliedForces::default(),
            rigid: Vec::new(),
            runtime: Runtime {
                tables_dirty: true,
                ..Default::default()
            },
        }
    }

    // ----- configuration -------------------------------------------------------------------

    /// Worker threads for the parallel passes (0: rayon's default, one per core), at most
    /// [`MAX_THREADS`]. Results do not depend on it.
    pub fn set_threads(&mut self, n: usize) -> CoreResult<()> {
        if n > MAX_THREADS {
            return Err(CoreError::invalid(
                "threads",
                format!("expected 0 (all cores) to {MAX_THREADS}, got {n}"),
            ));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| CoreError::State(format!("cannot start {n} threads: {e}")))?;
        self.runtime.pool = Some(pool);
        self.runtime.threads = n;
        Ok(())
    }

    /// Cumulative seconds spent in neighbour rebuilds, force passes and integration.
    pub fn stage_seconds(&self) -> [f64; 3] {
        self.runtime.stage_seconds
    }

    /// Threads in use (0: rayon's default).
    pub fn threads(&self) -> usize {
        self.runtime.threads
    }

    /// The contact law of every contact (set with [`World::set_contact_model`]).
    pub fn law(&self) -> LawKind {
        self.law
    }

    /// Gravity, m/s² (set with [`World::set_gravity`]).
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }

    /// The timestep rule (set with [`World::set_timestep`]).
    pub fn timestep(&self) -> Timestep {
        self.timestep
    }

    /// Timestep of the next step, s (0 before the automatic timestep is first evaluated).
    pub fn dt(&self) -> Real {
        self.dt
    }

    /// Timestep of the last step taken, s (0 before the first).
    pub fn dt_last(&self) -> Real {
        self.dt_last
    }

    /// Global viscous damping coefficient c (force −c m v), 1/s.
    pub fn viscous_damping(&self) -> Real {
        self.viscous_damping
    }

    /// Verlet skin as a fraction of the mean ball diameter, dimensionless.
    pub fn skin_fraction(&self) -> Real {
        self.skin_fraction
    }

    /// Set the Verlet skin as a fraction of the mean ball diameter (finite, ≥ 0); the contact
    /// lists are rebuilt with it before the next step.
    pub fn set_skin_fraction(&mut self, f: Real) -> CoreResult<()> {
        self.skin_fraction = non_negative("skin", f)?;
        self.neighbors.dirty = true;
        Ok(())
    }

    /// All balls, by dense index.
    pub fn balls(&self) -> &Balls {
        &self.balls
    }

    /// Write access to the balls' velocities, spins and applied forces: a view that cannot
    /// resize or replace the arrays (see [`BallsMut`] for why a view and not `&mut Balls`).
    /// Balls are added and deleted through [`World::add_ball`], [`World::delete_balls`] and
    /// the generators; their radius, density, damping, position, fixity and group through the
    /// checked setters.
    pub fn balls_mut(&mut self) -> BallsMut<'_> {
        BallsMut::new(&mut self.balls)
    }

    /// Make room for `additional` more balls without over-allocating (see
    /// [`Balls::reserve_exact`]).
    pub fn reserve_balls(&mut self, additional: usize) {
        self.balls.reserve_exact(additional);
    }

    /// The domain (set with [`World::set_domain`]).
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// Model time, s. It moves forward only through [`World::step`] (or a restore).
    pub fn time(&self) -> Real {
        self.time
    }

    /// Steps taken. It moves forward only through [`World::step`] (or a restore).
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Seed the random stream was last set from (with [`World::set_seed`]).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The random stream, as it stands (to compare or report; draw with
    /// [`World::random_range`]).
    pub fn rng(&self) -> &Rng {
        &self.rng
    }

    /// A uniform draw in [lo, hi) from the model's random stream, which it advances.
    pub fn random_range(&mut self, lo: Real, hi: Real) -> Real {
        self.rng.range(lo, hi)
    }

    /// Take over another model's seed and random stream where it stands (a fresh model that
    /// continues the stream of the one it replaces).
    pub fn continue_random_of(&mut self, other: &World) {
        self.seed = other.seed;
        self.rng = other.rng.clone();
    }

    /// Statistics of the last force pass.
    pub fn stats(&self) -> &StepStats {
        &self.stats
    }

    /// The fluid coupling, when on (set with [`World::fluid_gradient`], [`World::fluid_grid`]).
    pub fn fluid(&self) -> Option<&Fluid> {
        self.fluid.as_ref()
    }

    /// Named measurement regions, in creation order (see [`World::add_measure`]).
    pub fn measures(&self) -> &[super::measure::MeasureRegion] {
        &self.measures
    }

    /// Bonds and their break events (installed with [`World::install_bonds`]; they hold ball
    /// indices, so only the core changes them, with the balls).
    pub fn bonds(&self) -> &BondSet {
        &self.bonds
    }

    /// Clumps and clump templates (they hold ball ids: changed through the clump methods).
    pub fn clumps(&self) -> &Clumps {
        &self.clumps
    }

    /// Rigid groups of balls under a servo (see [`World::set_rigid_servo`]).
    pub fn rigid(&self) -> &[RigidGroup] {
        &self.rigid
    }

    /// All walls, in creation order. Walls are added and removed through [`World::add_wall`]
    /// and [`World::delete_wall`] (names unique, contact lists sized to them); their motion
    /// changes through [`World::set_wall_velocity`], [`World::set_wall_spin`] and
    /// [`World::set_wall_position`].
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Set the random seed.
    pub fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
        self.rng = Rng::new(seed);
    }

    /// Set gravity, m/s².
    pub fn set_gravity(&mut self, g: Vec3) -> CoreResult<()> {
        if !finite(&g) {
            return Err(CoreError::invalid("gravity", "components must be finite"));
        }
        self.gravity = g;
        Ok(())
    }

    /// Set the timestep rule.
    pub fn set_timestep(&mut self, t: Timestep) -> CoreResult<()> {
        World::check_timestep(t)?;
        self.timestep = t;
        self.dt_window_steps = 0;
        if let Timestep::Fixed(dt) = t {
            self.dt = dt;
        }
        Ok(())
    }

    /// The rules [`World::set_timestep`] applies.
    pub(crate) fn check_timestep(t: Timestep) -> CoreResult<()> {
        match t {
            Timestep::Auto { safety, interval } => {
                if !(safety > 0.0 && safety <= 1.0) {
                    return Err(CoreError::invalid(
                        "safety",
                        format!("expected 0 < s <= 1, got {safety}"),
                    ));
                }
                if interval == 0 {
                    return Err(CoreError::invalid("interval", "expected at least 1 step"));
                }
            }
            Timestep::Fixed(dt) => {
                positive("timestep", dt)?;
            }
        }
        Ok(())
    }

    /// Set the domain box and per-axis conditions.
    pub fn set_domain(&mut self, lo: Vec3, hi: Vec3, condition: [Condition; 3]) -> CoreResult<()> {
        World::check_extent(lo, hi)?;
        self.domain.lo = lo;
        self.domain.hi = hi;
        self.domain.condition = condition;
        self.domain.bounded = true;
        self.neighbors.dirty = true;
        Ok(())
    }

    /// The rules [`World::set_domain`] applies to an extent.
    pub(crate) fn check_extent(lo: Vec3, hi: Vec3) -> CoreResult<()> {
        for k in 0..3 {
            finite_value("domain extent", lo[k])?;
            finite_value("domain extent", hi[k])?;
            if hi[k] <= lo[k] {
                return Err(CoreError::invalid(
                    "domain extent",
                    format!(
                        "upper bound {} must exceed lower bound {} on axis {}",
                        hi[k],
                        lo[k],
                        ["x", "y", "z"][k]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Set the global viscous damping coefficient, 1/s.
    pub fn set_viscous_damping(&mut self, c: Real) -> CoreResult<()> {
        self.viscous_damping = non_negative("viscous damping", c)?;
        Ok(())
    }

    /// Index of a group, created if new.
    pub fn group_id(&mut self, name: &str) -> CoreResult<u16> {
        if let Some(i) = self
            .groups
            .iter()
            .position(|g| g.eq_ignore_ascii_case(name))
        {
            return Ok(i as u16);
        }
        if self.groups.len() >= u16::MAX as usize {
            return Err(CoreError::State("too many groups".into()));
        }
        self.groups.push(name.to_string());
        let base = self.materials[0].clone();
        self.materials.push(base);
        self.runtime.tables_dirty = true;
        Ok((self.groups.len() - 1) as u16)
    }

    /// Group names, by index; group 0 is "default".
    pub fn groups(&self) -> &[String] {
        &self.groups
    }

    /// Contact material of each group, by index.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The contact lists (read-only; the core rebuilds them).
    pub fn neighbors(&self) -> &Neighbors {
        &self.neighbors
    }

    /// Run `op` with the index of the group named `group` (`None`: the default group; a new
    /// name is created) and, with `seed`, the random stream restarted from that seed. When
    /// `op` fails, a group created here is dropped again (unless balls joined it) and the old
    /// seed and stream are put back, so that an operation which changes nothing on failure
    /// leaves no group or seed behind either. Every operation that adds balls to a named group
    /// goes through here.
    pub fn in_group<T>(
        &mut self,
        group: Option<&str>,
        seed: Option<u64>,
        op: impl FnOnce(&mut World, u16) -> CoreResult<T>,
    ) -> CoreResult<T> {
        let (g, created) = match group {
            None => (0, false),
            Some(name) => {
                let created = self.find_group(name).is_none();
                (self.group_id(name)?, created)
            }
        };
        let saved = seed.map(|s| {
            let old = (self.seed, self.rng.clone());
            self.set_seed(s);
            old
        });
        let r = op(self, g);
        if r.is_err() {
            if created {
                self.drop_last_group();
            }
            if let Some((s, rng)) = saved {
                (self.seed, self.rng) = (s, rng);
            }
        }
        r
    }

    /// Remove the last group, created by [`World::group_id`] for an operation that then
    /// failed. Refused (false) for group 0 or a group a ball belongs to.
    pub fn drop_last_group(&mut self) -> bool {
        let g = self.groups.len() - 1;
        if g == 0 || self.balls.group.iter().any(|&b| b as usize == g) {
            return false;
        }
        self.groups.pop();
        self.materials.pop();
        self.runtime.tables_dirty = true;
        true
    }

    /// Rebuild what a save does not hold (derived contact-list arrays, parameter tables) after
    /// [`World::check_restored`] passed, so that stepping continues exactly as the saved model
    /// would have. `neighbors_dirty`: whether the lists were stale when saved.
    pub fn prepare_restored(&mut self, neighbors_dirty: bool) {
        self.neighbors.rebuild_derived();
        self.neighbors.dirty = neighbors_dirty || self.neighbors.built_for != self.balls.len();
        self.invalidate_tables();
    }

    /// Index of an existing group.
    pub fn find_group(&self, name: &str) -> Option<u16> {
        self.groups
            .iter()
            .position(|g| g.eq_ignore_ascii_case(name))
            .map(|i| i as u16)
    }

    /// Install a contact law with the given material for one group (or all, `None`).
    /// Changing the law kind applies to every group.
    ///
    /// The brittle law bonds every ball–ball pair touching now (in the group, when one is
    /// given) with cohesion of the material's `tension` and `cohesion` strengths; leaving the
    /// brittle law removes the cohesion. Contact bonds need the linear or brittle law.
    pub fn set_contact_model(
        &mut self,
        law: LawKind,
        material: Material,
        group: Option<u16>,
    ) -> CoreResult<()> {
        material.validate()?;
        if law != self.law && group.is_some() && self.groups.len() > 1 {
            return Err(CoreError::State(format!(
                "the model uses the {:?} law; a group cannot use another (install it without a range first)",
                self.law
            )));
        }
        if !matches!(law, LawKind::Linear | LawKind::Brittle)
            && self
                .bonds
                .list
                .iter()
                .any(|b| b.kind == BondKind::Contact && b.intact())
        {
            return Err(CoreError::State(format!(
                "the model has contact bonds, which need the linear (or brittle) law; the {} law cannot carry them",
                law.name()
            )));
        }
        if law == LawKind::Brittle {
            // Validate the install before changing anything.
            BondParams::contact(BondKind::Cohesion, material.tension, material.cohesion)
                .validate()?;
        }
        if self.law == LawKind::Brittle && law != LawKind::Brittle {
            self.bonds.remove_kind(BondKind::Cohesion);
            self.neighbors.dirty = true;
        }
        let was = self.law;
        self.law = law;
        if law == LawKind::Brittle {
            let params =
                BondParams::contact(BondKind::Cohesion, material.tension, material.cohesion);
            if let Err(e) = self.install_bonds(params, &BondTarget { group, gap: 0.0 }) {
                self.law = was;
                return Err(e);
            }
        }
        match group {
            Some(g) => {
                *self
                    .materials
                    .get_mut(g as usize)
                    .ok_or_else(|| CoreError::NotFound {
                        kind: "group",
                        name: g.to_string(),
                    })? = material
            }
            None => self
                .materials
                .iter_mut()
                .for_each(|m| *m = material.clone()),
        }
        self.runtime.tables_dirty = true;
        Ok(())
    }

    /// Change the friction of a group's (or every group's) material; live contacts follow.
    pub fn set_friction(&mut self, mu: Real, group: Option<u16>) -> CoreResult<()> {
        non_negative("friction", mu)?;
        for (g, m) in self.materials.iter_mut().enumerate() {
            if group.is_none_or(|x| x as usize == g) {
                m.friction = mu;
            }
        }
        self.runtime.tables_dirty = true;
        Ok(())
    }

    /// Run `f` on the model; when it fails, put the model back exactly as it was before (the
    /// thread pool kept), so that a failing operation of several steps changes nothing. Costs
    /// one copy of the model.
    pub fn all_or_nothing<T>(
        &mut self,
        f: impl FnOnce(&mut World) -> CoreResult<T>,
    ) -> CoreResult<T> {
        let saved = self.clone();
        let r = f(self);
        if r.is_err() {
            let runtime = std::mem::take(&mut self.runtime);
            *self = saved;
            self.runtime = runtime;
            self.runtime.tables_dirty = true;
        }
        r
    }

    /// Mark derived tables stale (after editing `materials` or wall materials directly).
    pub fn invalidate_tables(&mut self) {
        self.runtime.tables_dirty = true;
    }

    // ----- balls ---------------------------------------------------------------------------

    /// Add a ball; returns its stable id.
    pub fn add_ball(
        &mut self,
        pos: Vec3,
        radius: Real,
        density: Real,
        group: u16,
    ) -> CoreResult<u32> {
        if !finite(&pos) {
            return Err(CoreError::invalid("position", "components must be finite"));
        }
        ball_mass(radius, density)?;
        if group as usize >= self.groups.len() {
            return Err(CoreError::NotFound {
                kind: "group",
                name: group.to_string(),
            });
        }
        if self.domain.bounded {
            let (lo, hi) = (self.domain.lo, self.domain.hi);
            if (0..3).any(|k| !(pos[k] >= lo[k] && pos[k] <= hi[k])) {
                return Err(CoreError::invalid(
                    "position",
                    format!(
                        "({}, {}, {}) m is outside the domain [{}, {}] x [{}, {}] x [{}, {}] m",
                        Shown(pos.x),
                        Shown(pos.y),
                        Shown(pos.z),
                        Shown(lo.x),
                        Shown(hi.x),
                        Shown(lo.y),
                        Shown(hi.y),
                        Shown(lo.z),
                        Shown(hi.z)
                    ),
                ));
            }
        }
        self.neighbors.dirty = true;
        Ok(self.balls.push(&BallSpec {
            pos,
            radius,
            density,
            group,
            damp: DEFAULT_LOCAL_DAMPING,
        }))
    }

    /// Delete the balls with the given dense indices (between steps). History of the other
    /// contacts is kept.
    pub fn delete_balls(&mut self, indices: &[usize]) {
        if indices.is_empty() {
            return;
        }
        let mut keep = vec![true; self.balls.len()];
        for &i in indices {
            if i < keep.len() {
                keep[i] = false;
            }
        }
        let gone: Vec<u32> = if self.clumps.is_empty() {
            Vec::new()
        } else {
            (0..keep.len())
                .filter(|&i| !keep[i])
                .map(|i| self.balls.id[i])
                .collect()
        };
        let map = self.balls.retain(&keep);
        // The pair lists are renumbered below: the applied forces no longer line up with them.
        self.applied.at = None;
        if let Some(f) = self.fluid.as_mut() {
            f.retain(&keep);
        }
        self.neighbors.remap(Some(&map), None);
        self.bonds.remap(&map);
        self.clumps_after_delete(&gone);
    }

    /// Set a ball's radius (index), m; keeps its density.
    pub fn set_radius(&mut self, i: usize, r: Real) -> CoreResult<()> {
        self.check_index(i)?;
        let mass = ball_mass(r, self.balls.density(i))?;
        self.balls.radius[i] = r;
        self.balls.mass[i] = mass;
        self.neighbors.dirty = true;
        Ok(())
    }

    /// Set a ball's density (index), kg/m³.
    pub fn set_density(&mut self, i: usize, rho: Real) -> CoreResult<()> {
        self.check_index(i)?;
        self.balls.mass[i] = ball_mass(self.balls.radius[i], rho)?;
        Ok(())
    }

    /// Set a ball's local damping coefficient α ∈ [0, 1).
    pub fn set_local_damping(&mut self, i: usize, alpha: Real) -> CoreResult<()> {
        self.check_index(i)?;
        if !(alpha.is_finite() && (0.0..1.0).contains(&alpha)) {
            return Err(CoreError::invalid(
                "damp",
                format!("expected 0 <= alpha < 1, got {alpha}"),
            ));
        }
        self.balls.damp[i] = alpha;
        Ok(())
    }

    /// Move a ball (index) to `pos`, m.
    pub fn set_position(&mut self, i: usize, pos: Vec3) -> CoreResult<()> {
        self.check_index(i)?;
        if !finite(&pos) {
            return Err(CoreError::invalid("position", "components must be finite"));
        }
        self.balls.pos[i] = pos;
        self.neighbors.dirty = true;
        Ok(())
    }

    /// Set a ball's fixity bits (see [`super::balls::fix`]). Fixity does not change which pairs
    /// exist, so the contact lists stay as they are.
    pub fn set_fixity(&mut self, i: usize, bits: u8) {
        self.balls.fixity[i] = bits;
    }

    /// Put ball `i` (index) in group `g` (an index of [`World::groups`]); the parameter
    /// tables are rebuilt before the next step.
    pub fn set_group(&mut self, i: usize, g: u16) -> CoreResult<()> {
        self.check_index(i)?;
        if g as usize >= self.groups.len() {
            return Err(CoreError::NotFound {
                kind: "group",
                name: g.to_string(),
            });
        }
        self.balls.group[i] = g;
        self.runtime.tables_dirty = true;
        Ok(())
    }

    /// An error unless `i` is the dense index of a ball.
    pub fn check_index(&self, i: usize) -> CoreResult<()> {
        if i < self.balls.len() {
            Ok(())
        } else {
            Err(CoreError::NotFound {
                kind: "ball index",
                name: i.to_string(),
            })
        }
    }

    /// Check a vector from user input.
    pub fn check_vec(name: &str, v: Vec3) -> CoreResult<Vec3> {
        if finite(&v) {
            Ok(v)
        } else {
            Err(CoreError::invalid(name, "components must be finite"))
        }
    }

    // ----- walls ---------------------------------------------------------------------------

    /// Add a wall; names are unique (case-insensitive). Returns its index.
    pub fn add_wall(&mut self, wall: Wall) -> CoreResult<usize> {
        if wall.name.is_empty() {
            return Err(CoreError::invalid("name", "a wall needs a name"));
        }
        if self.wall_index(&wall.name).is_some() {
            return Err(CoreError::State(format!(
                "a wall named '{}' exists already",
                wall.name
            )));
        }
        World::check_wall(&wall)?;
        self.walls.push(wall);
        self.neighbors.dirty = true;
        self.runtime.tables_dirty = true;
        Ok(self.walls.len() - 1)
    }

    /// The rules [`World::add_wall`] applies to a wall's geometry and material.
    pub(crate) fn check_wall(wall: &Wall) -> CoreResult<()> {
        if !finite(&wall.point) || !finite(&wall.normal) || (wall.normal.norm() - 1.0).abs() > 1e-3
        {
            return Err(CoreError::invalid(
                "wall",
                "position and normal must be finite, normal non-zero",
            ));
        }
        if let WallShape::Rect { half_u, half_v, .. } = wall.shape {
            positive("extent", half_u)?;
            positive("extent", half_v)?;
        }
        if let Some(m) = &wall.material {
            m.validate()?;
        }
        if let Some(mu) = wall.friction {
            non_negative("friction", mu)?;
        }
        Ok(())
    }

    /// Index of the wall called `name` (case-insensitive).
    pub fn wall_index(&self, name: &str) -> Option<usize> {
        self.walls
            .iter()
            .position(|w| w.name.eq_ignore_ascii_case(name))
    }

    /// Index of a wall or a NotFound error.
    pub fn wall_required(&self, name: &str) -> CoreResult<usize> {
        self.wall_index(name).ok_or_else(|| CoreError::NotFound {
            kind: "wall",
            name: name.to_string(),
        })
    }

    /// Delete a wall by name.
    pub fn delete_wall(&mut self, name: &str) -> CoreResult<()> {
        let w = self.wall_required(name)?;
        self.walls.remove(w);
        let map: Vec<u32> = (0..=self.walls.len())
            .map(|k| match k.cmp(&w) {
                std::cmp::Ordering::Less => k as u32,
                std::cmp::Ordering::Equal => u32::MAX,
                std::cmp::Ordering::Greater => k as u32 - 1,
            })
            .collect();
        self.neighbors.remap(None, Some(&map));
        self.runtime.tables_dirty = true;
        Ok(())
    }

    /// Loaded area of a wall for stress, m²: the given one, a rectangle's own, or for an
    /// axis-aligned plane the domain's cross-section across its normal.
    pub fn wall_area(&self, w: usize) -> Option<Real> {
        let wall = &self.walls[w];
        if let Some(a) = wall.area {
            return Some(a);
        }
        match wall.shape {
            WallShape::Rect { half_u, half_v, .. } => Some(4.0 * half_u * half_v),
            WallShape::Plane => {
                if !self.domain.bounded {
                    return None;
                }
                let n = wall.normal;
                let k = (0..3).find(|&k| n[k].abs() > 1.0 - 1e-9)?;
                let (a, b) = ((k + 1) % 3, (k + 2) % 3);
                Some(self.domain.length(a) * self.domain.length(b))
            }
        }
    }

    /// Normal stress the balls exert on a wall (compression positive), Pa.
    pub fn wall_stress(&self, w: usize) -> Option<Real> {
        self.wall_area(w).map(|a| self.walls[w].normal_force() / a)
    }

    /// Set the loaded area of wall `w` used for its stress and servo, m².
    pub fn set_wall_area(&mut self, w: usize, area: Real) -> CoreResult<()> {
        positive("area", area)?;
        self.wall_at(w)?.area = Some(area);
        Ok(())
    }

    /// Wall `w` by index, for a setter: `NotFound` when there is none.
    fn wall_at(&mut self, w: usize) -> CoreResult<&mut Wall> {
        self.walls.get_mut(w).ok_or_else(|| CoreError::NotFound {
            kind: "wall",
            name: w.to_string(),
        })
    }

    /// Set the translational velocity of wall `w`, m/s (finite).
    pub fn set_wall_velocity(&mut self, w: usize, v: Vec3) -> CoreResult<()> {
        let v = World::check_vec("velocity", v)?;
        self.wall_at(w)?.vel = v;
        Ok(())
    }

    /// Set the angular velocity of wall `w` about its point, rad/s (finite).
    pub fn set_wall_spin(&mut self, w: usize, spin: Vec3) -> CoreResult<()> {
        let spin = World::check_vec("spin", spin)?;
        self.wall_at(w)?.spin = spin;
        Ok(())
    }

    /// Move wall `w` so that its point is at `p`, m (finite); the contact lists are rebuilt
    /// before the next step.
    pub fn set_wall_position(&mut self, w: usize, p: Vec3) -> CoreResult<()> {
        let p = World::check_vec("position", p)?;
        self.wall_at(w)?.point = p;
        self.neighbors.dirty = true;
        Ok(())
    }

    /// [`World::set_servo`] with the loaded area of the wall (m²) set first where `area` is
    /// given (a stress target needs one); on error neither changes.
    pub fn set_servo_with_area(
        &mut self,
        w: usize,
        target: ServoTarget,
        gain: Real,
        velocity_max: Real,
        area: Option<Real>,
    ) -> CoreResult<()> {
        let old_area = self.wall_at(w)?.area;
        if let Some(a) = area {
            self.set_wall_area(w, a)?;
        }
        let r = self.set_servo(w, target, gain, velocity_max);
        if r.is_err() {
            self.walls[w].area = old_area;
        }
        r
    }

    /// Start (or replace) a servo on a wall: `gain` is α of G = α A / (k_n,total Δt) (0.5 is
    /// PFC's classic value; above 1 the control overshoots), `velocity_max` caps the wall speed
    /// (m/s). See [`super::walls::Servo`] for the sign convention.
    pub fn set_servo(
        &mut self,
        w: usize,
        target: ServoTarget,
        gain: Real,
        velocity_max: Real,
    ) -> CoreResult<()> {
        if w >= self.walls.len() {
            return Err(CoreError::NotFound {
                kind: "wall",
                name: w.to_string(),
            });
        }
        check_servo(target, gain, velocity_max)?;
        if let ServoTarget::Stress(_) = target {
            {
                if self.wall_area(w).is_none() {
                    return Err(CoreError::State(format!(
                        "wall '{}' has no loaded area: give the domain extent or an area",
                        self.walls[w].name
                    )));
                }
            }
        }
        self.walls[w].servo = Some(super::walls::Servo {
            target,
            gain,
            velocity_max,
        });
        Ok(())
    }

    // ----- stepping ------------------------------------------------------------------------

    fn rebuild_tables(&mut self) {
        let g = self.groups.len();
        let nw = self.walls.len();
        let mut pair = Vec::with_capacity(g * g);
        for a in 0..g {
            for b in 0..g {
                pair.push(PairParams::mix(
                    &self.materials[a],
                    Some(&self.materials[b]),
                ));
            }
        }
        let mut wall = Vec::with_capacity(g * nw);
        for a in 0..g {
            for w in &self.walls {
                let mut p = PairParams::mix(&self.materials[a], w.material.as_ref());
                p.rolling = RollingPair::mix(&self.materials[a].rolling, None);
                if let Some(mu) = w.friction {
                    let mu = if mu > 0.0 { mu } else { Real::INFINITY };
                    p.friction = p.friction.min(mu);
                }
                wall.push(p);
            }
        }
        // Stiffness of a ball with no contact, for the automatic timestep, per group (from its
        // smallest ball present, for a law whose stiffness depends on the radius).
        let mut r_min = vec![Real::INFINITY; g];
        for (i, &gr) in self.balls.group.iter().enumerate() {
            r_min[gr as usize] = r_min[gr as usize].min(self.balls.radius[i]);
        }
        let k_ref = (0..g)
            .map(|a| with_law!(self.law, L => L::k_ref(&pair[a * g + a], r_min[a])))
            .collect();
        self.runtime.pair_table = pair;
        self.runtime.wall_table = wall;
        self.runtime.k_ref = k_ref;
        self.runtime.rolling = self.materials.iter().any(|m| m.rolling.friction > 0.0);
        if !self.runtime.rolling {
            self.neighbors.clear_rolling();
        }
        self.runtime.tables_dirty = false;
    }

    /// Rebuild contact lists now if they are stale.
    pub fn ensure_neighbors(&mut self) -> CoreResult<()> {
        self.ensure_neighbors_reach(0.0)
    }

    /// [`World::ensure_neighbors`], with candidates out to at least `gap` (m) beyond touching
    /// (bond installs across a gap). The law's own range (the nonlinear law's d_T) is always
    /// included.
    pub(crate) fn ensure_neighbors_reach(&mut self, gap: Real) -> CoreResult<()> {
        let law_range = with_law!(self.law, L => L::range_of(&self.materials));
        let extra = law_range.max(gap);
        if !self.neighbors.dirty
            && self.neighbors.built_for == self.balls.len()
            && self.neighbors.drift < 0.5 * self.neighbors.skin
            && self.neighbors.extra >= extra
        {
            return Ok(());
        }
        let n = self.balls.len();
        let mean_r = if n > 0 {
            self.balls.radius.iter().sum::<Real>() / n as Real
        } else {
            0.0
        };
        let skin = self.skin_fraction * 2.0 * mean_r;
        // Law range (a gap law), bonded pairs kept, clump-internal pairs dropped.
        self.neighbors.extra = extra;
        self.neighbors.forced = if self.bonds.is_empty() {
            Vec::new()
        } else {
            self.bonds.forced_pairs()
        };
        self.neighbors.excluded = if self.clumps.is_empty() {
            Vec::new()
        } else {
            self.clumps.member_pairs(&self.balls)
        };
        let view = BallView {
            pos: &self.balls.pos,
            radius: &self.balls.radius,
        };
        let (nb, walls, domain) = (&mut self.neighbors, &self.walls, &self.domain);
        match self.runtime.pool.as_ref() {
            Some(pool) => pool.install(|| nb.rebuild(&view, walls, domain, skin)),
            None => nb.rebuild(&view, walls, domain, skin),
        }
    }

    /// Take one step. On error the model is as it was before the step (positions, velocities,
    /// spins, contact history, walls, time); only the derived forces reflect the refused pass.
    pub fn step(&mut self) -> CoreResult<()> {
        if self.runtime.tables_dirty {
            self.rebuild_tables();
        }
        let t0 = std::time::Instant::now();
        self.ensure_neighbors()?;
        self.runtime.stage_seconds[0] += t0.elapsed().as_secs_f64();
        if self.dt <= 0.0 {
            self.dt = match self.timestep {
                Timestep::Fixed(dt) => dt,
                Timestep::Auto { safety, .. } => safety * self.estimate_critical_dt(),
            };
        }
        // A rigid group's servo needs its contacts' stiffness, summed with the timestep's.
        let want_dt = matches!(self.timestep, Timestep::Auto { .. }) || !self.rigid.is_empty();
        let mut rigid_of = std::mem::take(&mut self.runtime.rigid_of);
        self.rigid_map(&mut rigid_of);
        self.runtime.rigid_of = rigid_of;
        let pool = self.runtime.pool.take();
        let result = match pool.as_ref() {
            Some(p) => p.install(|| self.step_inner(want_dt)),
            None => self.step_inner(want_dt),
        };
        self.runtime.pool = pool;
        result
    }

    /// One force pass with timestep `dt` (s); `want_dt`: also the critical timestep.
    fn run_force_pass(&mut self, dt: Real, want_dt: bool) -> PassSums {
        let ctx = ForceCtx {
            pos: &self.balls.pos,
            vel: &self.balls.vel,
            spin: &self.balls.spin,
            radius: &self.balls.radius,
            mass: &self.balls.mass,
            damp: &self.balls.damp,
            applied: &self.balls.force_applied,
            fluid: self.fluid.as_ref().map(|f| f.forces()),
            fixity: &self.balls.fixity,
            group: &self.balls.group,
            walls: &self.walls,
            pair_table: &self.runtime.pair_table,
            wall_table: &self.runtime.wall_table,
            groups: self.groups.len(),
            periodic: self.domain.periodic_lengths(),
            domain: &self.domain,
            gravity: self.gravity,
            viscous: self.viscous_damping,
            dt,
            k_ref: &self.runtime.k_ref,
            want_dt,
            rigid: &self.runtime.rigid_of,
            rigid_groups: self.rigid.len(),
        };
        let (f, t) = (&mut self.balls.force, &mut self.balls.torque);
        let (nb, bonds) = (&mut self.neighbors, &mut self.bonds);
        let (rx, ap) = (&mut self.runtime.reactions, &mut self.applied.forces);
        let roll = self.runtime.rolling;
        with_law!(self.law, L => if roll {
            force_pass::<L, true>(&ctx, nb, f, t, bonds, rx, ap)
        } else {
            force_pass::<L, false>(&ctx, nb, f, t, bonds, rx, ap)
        })
    }

    /// The stages of a step, in order: prepare the fluid, forces, commit, servo, integrate,
    /// destroy, retime. Only the first two may fail, and they change nothing the model keeps.
    fn step_inner(&mut self, want_dt: bool) -> CoreResult<()> {
        let dt = self.dt;
        self.prepare_fluid()?;
        let t0 = std::time::Instant::now();
        let sums = self.forces(dt, want_dt)?;
        self.commit(&sums, dt);
        self.servo(&sums);
        let t1 = std::time::Instant::now();
        self.runtime.stage_seconds[1] += (t1 - t0).as_secs_f64();
        let destroyed = self.integrate(dt);
        self.runtime.stage_seconds[2] += t1.elapsed().as_secs_f64();
        self.destroy(&destroyed);
        self.retime(&sums);
        Ok(())
    }

    /// Stage 1: the fluid's drag on each ball, for this step.
    fn prepare_fluid(&mut self) -> CoreResult<()> {
        if let Some(fl) = self.fluid.as_mut() {
            fl.prepare(&self.balls, self.gravity, self.step, false)?;
        }
        Ok(())
    }

    /// Stage 2: the force pass with timestep `dt` (s), refused (an error, nothing committed)
    /// where a ball would turn non-finite or jump more than its radius.
    fn forces(&mut self, dt: Real, want_dt: bool) -> CoreResult<PassSums> {
        self.applied.at = None;
        let mut sums = self.run_force_pass(dt, want_dt);
        if let Some((i, why)) = sums.bad.take() {
            let mut dt_crit = sums.dt_crit;
            if !want_dt {
                // A fixed timestep skips the stiffness sums; the message needs the critical
                // timestep, so run the (uncommitted) pass again with them.
                dt_crit = self.run_force_pass(dt, true).dt_crit;
            }
            return Err(CoreError::Unstable {
                step: self.step + 1,
                ball_id: self.balls.id[i],
                message: format!(
                    "{why}; the timestep {dt:.3e} s is likely too large for the contact stiffness \
                     (critical {dt_crit:.3e} s) or the overlap too big; the step was not taken"
                ),
            });
        }
        Ok(sums)
    }

    /// Stage 3: the pass's new contact histories and bond states become current; the walls
    /// and statistics take the pass's sums.
    fn commit(&mut self, sums: &PassSums, dt: Real) {
        for (chunk, next) in self
            .neighbors
            .chunks
            .iter_mut()
            .zip(self.neighbors.hist_next.iter_mut())
        {
            std::mem::swap(&mut chunk.hist, next);
        }
        if self.runtime.rolling {
            let nb = &mut self.neighbors;
            for (chunk, next) in nb.chunks.iter_mut().zip(nb.roll_next.iter_mut()) {
                std::mem::swap(&mut chunk.roll, next);
            }
        }
        self.bonds
            .commit(&self.balls, self.step + 1, self.time + dt, sums.bond_breaks);
        self.record(sums);
    }

    /// Stage 4: servoed walls and rigid groups set their velocities from what they measured.
    fn servo(&mut self, sums: &PassSums) {
        self.servo_control();
        if !self.rigid.is_empty() {
            self.rigid_servo_control(&sums.rigid_force, &sums.rigid_k);
        }
    }

    /// Stage 5: balls, clumps and walls move over `dt` (s); time and step advance. Returns the
    /// balls that left through a destroy face (index, face).
    fn integrate(&mut self, dt: Real) -> Vec<(usize, usize)> {
        // Velocities live at half steps: with a timestep that changes from one step to the next,
        // the kick between the half steps t − Δt_last/2 and t + Δt/2 spans their mean.
        let kick = if self.dt_last > 0.0 {
            0.5 * (self.dt_last + dt)
        } else {
            dt
        };
        let out = integrate(Kinematics::of(&mut self.balls), &self.domain, kick, dt);
        let clump_speed = self.integrate_clumps(kick, dt);
        self.dt_last = dt;
        let mut wall_speed: Real = 0.0;
        for w in self.walls.iter_mut() {
            w.advance(dt);
            wall_speed = wall_speed.max(w.vel.norm() + w.spin.norm() * 1.0);
        }
        self.neighbors.drift += (out.max_speed.max(clump_speed) + wall_speed) * dt;
        self.time += dt;
        self.step += 1;
        self.applied.at = Some((self.step, self.neighbors.rebuilds));
        out.destroyed
    }

    /// Stage 6: the balls past a destroy face are deleted (a clump with all its spheres) and
    /// counted per face.
    fn destroy(&mut self, destroyed: &[(usize, usize)]) {
        if destroyed.is_empty() {
            return;
        }
        let mut idx = Vec::with_capacity(destroyed.len());
        for &(i, face) in destroyed {
            self.domain.produced[face] += 1;
            idx.push(i);
        }
        if !self.clumps.is_empty() {
            // A clump leaves whole: its other spheres go with the first that crosses.
            let mut extra = Vec::new();
            for &i in &idx {
                if let Some(k) = self.clumps.clump_of_ball(self.balls.id[i]) {
                    extra.extend(
                        self.clumps.list[k]
                            .members
                            .iter()
                            .filter_map(|&id| self.balls.index(id)),
                    );
                }
            }
            idx.extend(extra);
            idx.sort_unstable();
            idx.dedup();
        }
        self.delete_balls(&idx);
    }

    /// Stage 7: the automatic timestep of the next step, from the smallest critical timestep
    /// of the steps since it was last set.
    fn retime(&mut self, sums: &PassSums) {
        if let Timestep::Auto { safety, interval } = self.timestep {
            if sums.dt_crit.is_finite() {
                self.dt_window_min = if self.dt_window_steps == 0 {
                    sums.dt_crit
                } else {
                    self.dt_window_min.min(sums.dt_crit)
                };
                self.dt_window_steps += 1;
                if self.dt_window_steps >= interval || self.dt > sums.dt_crit {
                    self.dt = safety * self.dt_window_min;
                    self.dt_window_steps = 0;
                }
            }
        }
    }

    fn record(&mut self, s: &PassSums) {
        for (w, wall) in self.walls.iter_mut().enumerate() {
            wall.force = s.wall_force[w];
            wall.stiffness_sum = s.wall_k[w];
            wall.contact_count = s.wall_count[w];
        }
        self.stats = StepStats {
            contacts: s.contacts,
            mean_contact_force: if s.contacts > 0 {
                s.contact_force_sum / s.contacts as Real
            } else {
                0.0
            },
            max_contact_force: s.contact_force_max,
            mean_unbalanced_force: if s.free_balls > 0 {
                s.unbalanced_sum / s.free_balls as Real
            } else {
                0.0
            },
            dt_critical: s.dt_crit,
        };
    }

    /// Servo (docs/physics.md §7.2): v = G (σ_target − σ_measured) along the wall's normal (which points into
    /// the pack), G = α A / (k_n,total Δt), |v| ≤ v_max; with no contacts, v = v_max: the wall
    /// advances while the pack pushes back less than the target and retreats when it pushes more.
    fn servo_control(&mut self) {
        let dt = self.dt;
        for w in 0..self.walls.len() {
            let Some(servo) = self.walls[w].servo.clone() else {
                continue;
            };
            let (measured, _, area) = self.servo_reading(w, &servo.target);
            let wall = &self.walls[w];
            let speed = servo.speed(measured, area, wall.stiffness_sum, dt);
            // Only the normal component is servoed; a tangential velocity set by the user stays.
            let n = wall.normal;
            let v = wall.vel;
            self.walls[w].vel = v - n * n.dot(&v) + n * speed;
        }
    }

    /// (measured, target, area) of a servo on wall `w`: stresses in Pa with the loaded area, or
    /// forces in N with area 1.
    fn servo_reading(&self, w: usize, target: &ServoTarget) -> (Real, Real, Real) {
        let wall = &self.walls[w];
        match *target {
            ServoTarget::Stress(s) => {
                let a = self.wall_area(w).unwrap_or(1.0);
                (wall.normal_force() / a, s, a)
            }
            ServoTarget::Force(f) => (wall.normal_force(), f, 1.0),
        }
    }

    /// Stop the servo of wall `w`; the normal component of its velocity (the servo's) is
    /// zeroed, a tangential one set by the user is kept.
    pub fn clear_servo(&mut self, w: usize) -> CoreResult<()> {
        let wall = self.walls.get_mut(w).ok_or_else(|| CoreError::NotFound {
            kind: "wall",
            name: w.to_string(),
        })?;
        if wall.servo.take().is_some() {
            let n = wall.normal;
            wall.vel -= n * n.dot(&wall.vel);
        }
        Ok(())
    }

    /// Largest relative servo error |measured − target| / target over the active servos
    /// (`None` without an active servo). A zero target counts the absolute error in Pa or N.
    pub fn servo_error(&self) -> Option<Real> {
        let mut worst: Option<Real> = None;
        for (w, wall) in self.walls.iter().enumerate() {
            let Some(servo) = &wall.servo else { continue };
            let (m, t, _) = self.servo_reading(w, &servo.target);
            let e = if t > 0.0 { (m - t).abs() / t } else { m.abs() };
            worst = Some(worst.map_or(e, |x: Real| x.max(e)));
        }
        for g in &self.rigid {
            let e = g.servo_error();
            worst = Some(worst.map_or(e, |x: Real| x.max(e)));
        }
        worst
    }

    /// Critical timestep estimate before any force pass (no contacts known): from the
    /// reference stiffness of each ball's group, s.
    pub fn estimate_critical_dt(&mut self) -> Real {
        if self.runtime.tables_dirty {
            self.rebuild_tables();
        }
        let mut dt = Real::INFINITY;
        for i in 0..self.balls.len() {
            let k = self.runtime.k_ref[self.balls.group[i] as usize];
            // A ball in a dense pack has ~6–12 contacts: take 12 reference springs.
            dt = dt.min((self.balls.mass[i] / (12.0 * k)).sqrt());
        }
        if dt.is_finite() {
            dt
        } else {
            1e-6
        }
    }

    /// Run `f` on this world's worker threads: the steps it takes skip the hand-off to the
    /// pool that each lone [`World::step`] makes (two thread switches per step).
    fn in_pool<R: Send>(&mut self, f: impl FnOnce(&mut World) -> R + Send) -> R {
        match self.runtime.pool.take() {
            Some(pool) => {
                let r = pool.install(|| f(self));
                self.runtime.pool = Some(pool);
                r
            }
            None => f(self),
        }
    }

    /// Take `n` steps, stopping early (returning `Ok(false)`) when `interrupted` says so.
    pub fn cycle(
        &mut self,
        n: u64,
        mut interrupted: impl FnMut(&World) -> bool + Send,
    ) -> CoreResult<bool> {
        self.in_pool(|w| {
            for _ in 0..n {
                if interrupted(w) {
                    return Ok(false);
                }
                w.step()?;
            }
            Ok(true)
        })
    }

    /// `model solve`: cycle until every given criterion holds — mean unbalanced-force ratio
    /// below `ratio`, every active servo within `servo` (relative) of its target — or a limit
    /// (`cycles` steps, `time` seconds of model time, both counted from the start of the solve)
    /// is reached. With neither criterion, `ratio` is 1e-5; without `cycles`, at most
    /// 1,000,000 steps. Criteria are checked after each step (at least one step is taken).
    /// `interrupted` is asked before each step (Ctrl-C).
    pub fn solve(
        &mut self,
        c: &SolveCriteria,
        interrupted: impl FnMut(&World) -> bool + Send,
    ) -> CoreResult<SolveReport> {
        self.in_pool(|w| w.solve_here(c, interrupted))
    }

    fn solve_here(
        &mut self,
        c: &SolveCriteria,
        mut interrupted: impl FnMut(&World) -> bool,
    ) -> CoreResult<SolveReport> {
        if let Some(r) = c.ratio {
            positive("ratio", r)?;
        }
        if let Some(t) = c.servo {
            positive("servo tolerance", t)?;
            if self.walls.iter().all(|w| w.servo.is_none()) && self.rigid.is_empty() {
                return Err(CoreError::State(
                    "`solve servo`: no wall or rigid group has an active servo".into(),
                ));
            }
        }
        if let Some(t) = c.time {
            positive("time", t)?;
        }
        if c.cycles == Some(0) {
            return Err(CoreError::invalid("cycles", "expected at least 1"));
        }
        let max_steps = c.cycles.unwrap_or(1_000_000);
        let t0 = self.time;
        let mut steps = 0u64;
        let stop = loop {
            if interrupted(self) {
                break SolveStop::Interrupted;
            }
            self.step()?;
            steps += 1;
            if c.met(self) {
                break SolveStop::Converged;
            }
            if steps >= max_steps {
                break SolveStop::Cycles;
            }
            if c.time.is_some_and(|t| self.time - t0 >= t) {
                break SolveStop::Time;
            }
        };
        Ok(SolveReport {
            steps,
            stop,
            ratio: self.unbalanced_ratio(),
            servo_error: self.servo_error(),
        })
    }

    // ----- measurements --------------------------------------------------------------------

    /// Mean unbalanced force over mean contact force (PFC's mechanical ratio); infinite with
    /// no contacts.
    pub fn unbalanced_ratio(&self) -> Real {
        if self.stats.mean_contact_force > 0.0 {
            self.stats.mean_unbalanced_force / self.stats.mean_contact_force
        } else {
            Real::INFINITY
        }
    }

    /// Kinetic energy (translation and rotation), J.
    pub fn kinetic_energy(&self) -> Real {
        let b = &self.balls;
        (0..b.len())
            .map(|i| {
                0.5 * b.mass[i] * b.vel[i].norm_squared()
                    + 0.5 * b.inertia(i) * b.spin[i].norm_squared()
            })
            .sum()
    }

    /// Balls deleted at destroy faces.
    pub fn produced(&self) -> u64 {
        self.domain.produced_total()
    }

    /// The contacts with the forces the balls feel. After a step: the pairs that acted in
    /// that step's force pass, each with the force it applied (dashpots and the dashpot mode's
    /// cut included), so that a ball's contact forces sum to what moved it; the geometry
    /// (normal, point, overlap) is the current one. Before any step, or once the pair lists
    /// changed (balls deleted, lists rebuilt), the touching pairs (and, for the nonlinear law,
    /// pairs within its range; for bonds, every intact bonded pair) with the force the law
    /// gives at the current positions and velocities from the stored history.
    pub fn contacts(&self) -> Vec<ContactInfo> {
        with_law!(self.law, L => self.contacts_of::<L>())
    }

    /// [`World::contacts`] under law `L` (the model's).
    fn contacts_of<L: ContactLaw>(&self) -> Vec<ContactInfo> {
        let mut out = Vec::new();
        let periodic = self.domain.periodic_lengths();
        let applied = self.applied_forces();
        let size = self.neighbors.chunk();
        for (c, chunk) in self.neighbors.chunks.iter().enumerate() {
            for l in 0..chunk.off.len().saturating_sub(1) {
                let a = c * size + l;
                if a >= self.balls.len() {
                    continue;
                }
                for k in chunk.range(l) {
                    let f = applied.map(|ap| ap[c][k]);
                    self.push_pair_contact::<L>(a, chunk, k, f, &periodic, &mut out);
                }
            }
        }
        out
    }

    /// True when [`World::contacts`] reports the forces of the last step (they belong to the
    /// current pair lists).
    pub fn has_applied_forces(&self) -> bool {
        self.applied_forces().is_some()
    }

    /// The per-pair forces of the last force pass, when they belong to the current lists.
    fn applied_forces(&self) -> Option<&[Vec<Vec3>]> {
        let ap = &self.applied.forces;
        let current = self.applied.at == Some((self.step, self.neighbors.rebuilds))
            && ap.len() == self.neighbors.chunks.len()
            && ap
                .iter()
                .zip(&self.neighbors.chunks)
                .all(|(a, c)| a.len() == c.other.len());
        current.then_some(&ap[..])
    }

    /// The contacts of ball `i` (dense index) alone, as [`World::contacts`] lists them (ball1
    /// is the pair's owner, so `i` may be either side); cost proportional to its pairs.
    pub fn ball_contacts(&self, i: usize) -> Vec<ContactInfo> {
        with_law!(self.law, L => self.ball_contacts_of::<L>(i))
    }

    /// [`World::ball_contacts`] under law `L` (the model's).
    fn ball_contacts_of<L: ContactLaw>(&self, i: usize) -> Vec<ContactInfo> {
        let mut out = Vec::new();
        if i >= self.balls.len() || self.neighbors.built_for != self.balls.len() {
            return out;
        }
        let periodic = self.domain.periodic_lengths();
        let applied = self.applied_forces();
        let size = self.neighbors.chunk();
        let (c, l) = (i / size, i % size);
        if let Some(chunk) = self.neighbors.chunks.get(c) {
            if l + 1 < chunk.off.len() {
                for k in chunk.range(l) {
                    let f = applied.map(|ap| ap[c][k]);
                    self.push_pair_contact::<L>(i, chunk, k, f, &periodic, &mut out);
                }
            }
        }
        // Pairs where i is the other ball: owners have lower indices (a scan of their lists).
        for (c, chunk) in self.neighbors.chunks.iter().enumerate() {
            if c * size >= i {
                break;
            }
            for (k, &o) in chunk.other.iter().enumerate() {
                if o as usize == i {
                    let l = chunk.off.partition_point(|&x| x as usize <= k) - 1;
                    let f = applied.map(|ap| ap[c][k]);
                    self.push_pair_contact::<L>(c * size + l, chunk, k, f, &periodic, &mut out);
                }
            }
        }
        out
    }

    /// The contact of owner `a` with its pair `k` of `chunk` (the other side a ball index or
    /// `WALL_BIT | wall`, with the stored history and rolling moment), appended to `out` when
    /// the pair interacts. `applied`: the force the pair applied to `a` in the last pass
    /// (`Some(NO_CONTACT)`: it did not act), or `None` to evaluate law `L` now.
    fn push_pair_contact<L: ContactLaw>(
        &self,
        a: usize,
        chunk: &super::detect::PairChunk,
        k: usize,
        applied: Option<Vec3>,
        periodic: &[Option<Real>; 3],
        out: &mut Vec<ContactInfo>,
    ) {
        if applied.is_some_and(|f| f.x.is_nan()) {
            return;
        }
        let (o, h) = (chunk.other[k], chunk.hist[k]);
        let roll = chunk.roll.get(k).copied().unwrap_or_default();
        let b = &self.balls;
        let range = |p: &PairParams| if L::GAP { L::range(p) } else { 0.0 };
        let mat_a = &self.materials[b.group[a] as usize];
        if o & WALL_BIT != 0 {
            let w = (o & !WALL_BIT) as usize;
            let Some(wall) = self.walls.get(w) else {
                return;
            };
            // A pair that acted is listed whatever its distance now.
            let reach = match applied {
                Some(_) => Real::INFINITY,
                None => b.radius[a] + range(&PairParams::mix(mat_a, wall.material.as_ref())),
            };
            if let Some((_, n, dist)) = wall.closest(&b.pos[a], reach) {
                let un = b.radius[a] - dist;
                let point = b.pos[a] - n * (b.radius[a] - 0.5 * un);
                let mut c = self.contact_info::<L>(a, Other::Wall(w), n, un, point, h, applied);
                c.rolling_moment = roll;
                out.push(c);
            }
            return;
        }
        let j = o as usize;
        if j >= b.len() {
            return;
        }
        let d = self.domain.separation(&b.pos[a], &b.pos[j], periodic);
        let dist = d.norm();
        let un = b.radius[a] + b.radius[j] - dist;
        let acts = applied.is_some()
            || self.bonds.intact_bond(a, j).is_some()
            || un
                > -range(&PairParams::mix(
                    mat_a,
                    Some(&self.materials[b.group[j] as usize]),
                ));
        if acts && dist > 0.0 {
            let n = d / dist;
            let point = b.pos[a] - n * (b.radius[a] - 0.5 * un);
            let mut c = self.contact_info::<L>(a, Other::Ball(j), n, un, point, h, applied);
            c.rolling_moment = roll;
            out.push(c);
        }
    }

    /// The contact of owner `a` with `other` at normal `n`, overlap `un` (m) and `point`, with
    /// stored history `h` (N): the force it `applied` in the last pass, or law `L`'s now.
    #[allow(clippy::too_many_arguments)]
    fn contact_info<L: ContactLaw>(
        &self,
        a: usize,
        other: Other,
        n: Vec3,
        un: Real,
        point: Vec3,
        h: Vec3,
        applied: Option<Vec3>,
    ) -> ContactInfo {
        let bond = match other {
            Other::Ball(j) => self.bonds.intact_bond(a, j),
            Other::Wall(_) => None,
        };
        if let Some(f) = applied {
            let f_n = f.dot(&n);
            let (force_normal, force_shear) = (f_n, f - n * f_n);
            return ContactInfo {
                ball1: a,
                other,
                point,
                normal: n,
                overlap: un,
                force_normal,
                force_shear,
                rolling_moment: Vec3::zeros(),
                bond: bond.map(|b| b.kind),
            };
        }
        let b = &self.balls;
        let mat_a = &self.materials[b.group[a] as usize];
        let (ra, ma) = (b.radius[a], b.mass[a]);
        let (p, r_eff, m_eff, vrel, vn) = match other {
            Other::Ball(j) => {
                let (rj, mj) = (b.radius[j], b.mass[j]);
                let (la, lj) = (ra - 0.5 * un, rj - 0.5 * un);
                let dv = b.vel[a] - b.vel[j];
                let vrel = dv - b.spin[a].cross(&n) * la - b.spin[j].cross(&n) * lj;
                let p = PairParams::mix(mat_a, Some(&self.materials[b.group[j] as usize]));
                (
                    p,
                    ra * rj / (ra + rj),
                    ma * mj / (ma + mj),
                    vrel,
                    dv.dot(&n),
                )
            }
            Other::Wall(w) => {
                let wall = &self.walls[w];
                let lever = ra - 0.5 * un;
                let dv = b.vel[a] - wall.velocity_at(&point);
                let vrel = dv - b.spin[a].cross(&n) * lever;
                (
                    PairParams::mix(mat_a, wall.material.as_ref()),
                    ra,
                    ma,
                    vrel,
                    dv.dot(&n),
                )
            }
        };
        let (mut force_normal, mut force_shear) = if un > 0.0 || L::GAP {
            // The force pass's kernel with no time increment: the stored history is not advanced.
            let mut h = h;
            let out: ContactOut = evaluate::<L>(&p, un, r_eff, m_eff, &n, &vrel, vn, &mut h, 0.0);
            (out.normal_force, out.force - n * out.normal_force)
        } else {
            (0.0, Vec3::zeros())
        };
        if let Some(bd) = bond {
            match bd.kind {
                BondKind::Cohesion | BondKind::Contact => {
                    // The law's elastic force from the overlap at bonding (no slip, no cut).
                    force_normal = L::normal(&p, un - bd.rest, r_eff).0;
                    force_shear = h;
                }
                BondKind::Parallel => {
                    force_normal += bd.force_n;
                    force_shear += bd.force_s;
                }
            }
        }
        ContactInfo {
            ball1: a,
            other,
            point,
            normal: n,
            overlap: un,
            force_normal,
            force_shear,
            rolling_moment: Vec3::zeros(),
            bond: bond.map(|b| b.kind),
        }
    }

    /// Bytes held by the model's arrays (capacity), for the memory benchmark.
    pub fn heap_bytes(&self) -> usize {
        self.balls.heap_bytes()
            + self.neighbors.heap_bytes()
            + self.fluid.as_ref().map_or(0, |f| f.heap_bytes())
            + self.bonds.heap_bytes()
            + self.clumps.heap_bytes()
            + self
                .applied
                .forces
                .iter()
                .map(|f| f.capacity() * std::mem::size_of::<Vec3>())
                .sum::<usize>()
    }
}

/// Criteria of [`World::solve`] (`model solve`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveCriteria {
    /// Mean unbalanced-force ratio to reach, dimensionless.
    pub ratio: Option<Real>,
    /// Relative tolerance every active servo must reach, dimensionless.
    pub servo: Option<Real>,
    /// Most steps.
    pub cycles: Option<u64>,
    /// Most model time, s.
    pub time: Option<Real>,
}

impl SolveCriteria {
    /// True when the convergence criteria hold for `w` now: the unbalanced ratio below `ratio`
    /// (1e-5 when neither `ratio` nor `servo` is given) and every active servo within `servo`.
    pub fn met(&self, w: &World) -> bool {
        let ratio = match (self.ratio, self.servo) {
            (None, None) => Some(1e-5),
            (r, _) => r,
        };
        ratio.is_none_or(|r| w.unbalanced_ratio() < r)
            && self
                .servo
                .is_none_or(|tol| w.servo_error().is_some_and(|e| e <= tol))
    }
}

/// Why a solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStop {
    /// Every criterion holds.
    Converged,
    /// The step limit was reached first.
    Cycles,
    /// The time limit was reached first.
    Time,
    /// Interrupted (Ctrl-C).
    Interrupted,
}

/// What a solve did.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveReport {
    /// Steps taken.
    pub steps: u64,
    /// Why it stopped.
    pub stop: SolveStop,
    /// Unbalanced-force ratio at the end.
    pub ratio: Real,
    /// Largest relative servo error at the end (`None` without servos).
    pub servo_error: Option<Real>,
}

impl SolveReport {
    /// One line for the user.
    pub fn message(&self) -> String {
        let why = match self.stop {
            SolveStop::Converged => "criteria met",
            SolveStop::Cycles => "step limit reached before the criteria",
            SolveStop::Time => "time limit reached before the criteria",
            SolveStop::Interrupted => "interrupted",
        };
        let servo = self
            .servo_error
            .map(|e| format!(", servo error {:.3e}", e))
            .unwrap_or_default();
        format!(
            "solve: {} steps, {why}; unbalanced ratio {:.3e}{servo}",
            self.steps, self.ratio
        )
    }
}

/// The other side of a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Other {
    /// A ball (dense index).
    Ball(usize),
    /// A wall (index).
    Wall(usize),
}

/// A touching contact, as users and scripts see it.
#[derive(Clone, Debug)]
pub struct ContactInfo {
    /// Dense index of the first ball.
    pub ball1: usize,
    /// The other entity.
    pub other: Other,
    /// Contact point, m.
    pub point: Vec3,
    /// Unit normal, from the other entity towards ball1.
    pub normal: Vec3,
    /// Overlap, m.
    pub overlap: Real,
    /// Normal force on ball1, dashpot included (compression positive; negative for a bond in
    /// tension or a full-mode dashpot pulling; includes a parallel bond's normal force), N.
    pub force_normal: Real,
    /// Tangential force on ball1 (elastic history and shear dashpot, capped by friction, plus
    /// a parallel bond's shear force), N.
    pub force_shear: Vec3,
    /// Rolling-resistance moment on ball1 (the other side gets its opposite), N·m: the stored
    /// spring moment, capped at μ_r R* |F_n| (a type C damper's part is not included); zero
    /// without rolling resistance and for a bonded pair.
    pub rolling_moment: Vec3,
    /// The intact bond of the pair, if any.
    pub bond: Option<BondKind>,
}

impl ContactInfo {
    /// Total force on ball1, N.
    pub fn force(&self) -> Vec3 {
        self.normal * self.force_normal + self.force_shear
    }
}

#[cfg(test)]
mod layering {
    use std::collections::{BTreeMap, BTreeSet};
    use std::path::Path;

    /// The core modules a source file names in its paths (`super::X`, `crate::core::X`).
    fn named_modules(src: &str, own_parent_is_core: bool) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        let code: String = src
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        let mut prefixes = vec!["crate::core::"];
        prefixes.push(if own_parent_is_core {
            "super::"
        } else {
            "super::super::"
        });
        for prefix in prefixes {
            for (at, _) in code.match_indices(prefix) {
                let rest = &code[at + prefix.len()..];
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.insert(name);
                }
            }
        }
        out
    }

    /// The `pub` fields (`pub`, `pub(crate)`, `pub(super)`; not `pub(in crate::core)`) that
    /// the `World` struct of `src` declares.
    fn public_world_fields(src: &str) -> Vec<String> {
        let start = src
            .find("pub struct World {")
            .expect("World in world/mod.rs");
        let body = &src[start..];
        let end = body.find("\n}").expect("end of World");
        body[..end]
            .lines()
            .skip(1)
            .map(str::trim)
            .filter(|l| l.starts_with("pub") && !l.starts_with("pub(in crate::core)"))
            .map(String::from)
            .collect()
    }

    /// `World` declares no public field: the force pass indexes the balls, the contact lists
    /// and the tables without bounds checks, so outer layers read through accessors and change
    /// the model only through the methods that keep it consistent (docs/architecture.md).
    #[test]
    fn world_declares_no_public_field() {
        let public = public_world_fields(include_str!("mod.rs"));
        assert!(public.is_empty(), "public fields of World: {public:?}");
        let made_public = "pub struct World {\n    /// x.\n    pub balls: Balls,\n    \
            pub(in crate::core) law: LawKind,\n    pub(crate) step: u64,\n}\n";
        assert_eq!(
            public_world_fields(made_public),
            ["pub balls: Balls,", "pub(crate) step: u64,"]
        );
    }

    /// No import loop in the core: a module that `World` (src/core/world/) uses does not use
    /// `World` back (the modules above it, such as `restore`, may).
    #[test]
    fn modules_world_uses_do_not_use_world() {
        let core = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/core");
        let mut deps: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        let mut world = BTreeSet::new();
        for entry in std::fs::read_dir(&core).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            let files: Vec<_> = if path.is_dir() {
                std::fs::read_dir(&path)
                    .unwrap()
                    .map(|e| e.unwrap().path())
                    .filter(|p| p.extension().is_some_and(|x| x == "rs"))
                    .collect()
            } else {
                vec![path.clone()]
            };
            for file in files {
                let src = std::fs::read_to_string(&file).unwrap();
                // In a directory module only its mod.rs has the core as parent.
                let top = !path.is_dir() || file.file_name().unwrap() == "mod.rs";
                let used = named_modules(&src, top);
                if name == "world" {
                    world.extend(used);
                } else {
                    deps.entry(name.clone()).or_default().extend(used);
                }
            }
        }
        assert!(
            world.contains("balls") && world.contains("step"),
            "{world:?}"
        );
        for m in &world {
            if let Some(d) = deps.get(m) {
                assert!(
                    !d.contains("world"),
                    "core::{m} is used by World and uses world"
                );
            }
        }
    }
}
