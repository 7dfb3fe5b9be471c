//! Bonds between balls: the cohesion of the brittle law, PFC contact bonds and PFC parallel
//! bonds (docs/physics.md §3.6, docs/bonds.md).
//!
//! # Storage
//! Bonds are sparse: one [`Bond`] record per bonded pair, in one vector sorted by the pair's
//! dense ball indices (a, b), a < b, so a is the pair's owner in the force pass (the owner is
//! the ball of lower index) and the bonds of one chunk of owners are contiguous. A model
//! without bonds holds an empty vector and pays nothing: the force pass consults the bonds only
//! in chunks that have some. Bonded pairs are always contact candidates (the detection keeps
//! them whatever their distance), so a bond acts across any gap until it breaks.
//!
//! # The force pass
//! The owner evaluates a bonded pair in full (contact law, bond, breakage), writes the bond's
//! next state into `work.next` and the pair's result (force on a, torque on b, stiffnesses)
//! into `work.out`; the other ball receives exactly that reaction, so both sides agree to the
//! bit. The
//! next state becomes current only after the step is accepted ([`BondSet::commit`]), like the
//! tangential history: a refused step leaves the bonds as they were.
//!
//! # Laws
//! - Cohesion and contact bond (force only, at the contact point): the linear contact without
//!   the no-tension cut and without slip; breaks when the tensile force reaches the normal
//!   strength (N), or the shear force the shear strength (N). See
//!   [`crate::core::contact::evaluate_cohesive`].
//! - Parallel bond (Potyondy & Cundall 2004, Int. J. Rock Mech. Min. Sci. 41; PFC "linear
//!   parallel bond"): a cement disc of radius R̄ = λ min(R_a, R_b), area A = π R̄², moment of
//!   inertia I = π R̄⁴/4, polar J = π R̄⁴/2, at the contact point, in parallel with the contact
//!   law. Its force and moment are incremental: ΔF̄_n = −k̄_n A Δδ_n, ΔF̄_s = −k̄_s A Δδ_s,
//!   ΔM̄_t = −k̄_s J Δθ_t, ΔM̄_b = −k̄_n I Δθ_b (δ relative displacement of the contact point,
//!   θ relative rotation, t: twist about the normal, b: bending). Beam theory gives the largest
//!   stresses on the disc's rim, σ = −F̄_n/A + |M̄_b| R̄/I (tension positive) and
//!   τ = |F̄_s|/A + |M̄_t| R̄/J; the bond breaks in tension when σ ≥ σ_c, else in shear when
//!   τ ≥ τ_c, and its force and moment vanish at once.

use super::balls::Balls;
use super::error::{non_negative, positive, CoreResult};
use super::math::{Real, Vec3, PI};
use serde::{Deserialize, Serialize};

/// What kind of bond a record is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BondKind {
    /// The brittle law's cohesion (force only).
    Cohesion,
    /// A PFC contact bond (force only).
    Contact,
    /// A PFC parallel bond (force and moment).
    Parallel,
}

impl BondKind {
    /// The name users see.
    pub fn name(self) -> &'static str {
        match self {
            BondKind::Cohesion => "cohesion",
            BondKind::Contact => "contact",
            BondKind::Parallel => "parallel",
        }
    }
    fn slot(self) -> usize {
        match self {
            BondKind::Cohesion => 0,
            BondKind::Contact => 1,
            BondKind::Parallel => 2,
        }
    }
}

/// How a bond broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BreakMode {
    /// Tensile (normal) strength exceeded.
    Tension,
    /// Shear strength exceeded.
    Shear,
}

impl BreakMode {
    /// The name users see.
    pub fn name(self) -> &'static str {
        match self {
            BreakMode::Tension => "tension",
            BreakMode::Shear => "shear",
        }
    }
}

/// Properties of the bonds made by one install (a command).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondParams {
    /// Kind of the bonds.
    pub kind: BondKind,
    /// Tensile strength: N for cohesion and contact bonds, Pa for parallel bonds.
    pub normal_strength: Real,
    /// Shear strength: N for cohesion and contact bonds, Pa for parallel bonds (0 for
    /// cohesion: no shear breakage).
    pub shear_strength: Real,
    /// Parallel bond normal stiffness per unit area, Pa/m.
    pub kn: Real,
    /// Parallel bond shear stiffness per unit area, Pa/m.
    pub ks: Real,
    /// Parallel bond radius as a multiple of the smaller ball radius, dimensionless.
    pub radius_multiplier: Real,
}

impl BondParams {
    /// A cohesion or contact bond with strengths in N.
    pub fn contact(kind: BondKind, normal_strength: Real, shear_strength: Real) -> BondParams {
        BondParams {
            kind,
            normal_strength,
            shear_strength,
            kn: 0.0,
            ks: 0.0,
            radius_multiplier: 1.0,
        }
    }

    /// A parallel bond: stiffnesses per area (Pa/m), strengths (Pa), radius multiplier.
    pub fn parallel(
        kn: Real,
        ks: Real,
        normal_strength: Real,
        shear_strength: Real,
        radius_multiplier: Real,
    ) -> BondParams {
        BondParams {
            kind: BondKind::Parallel,
            normal_strength,
            shear_strength,
            kn,
            ks,
            radius_multiplier,
        }
    }

    /// Check every field against its valid range.
    pub fn validate(&self) -> CoreResult<()> {
        positive("normal-strength", self.normal_strength)?;
        match self.kind {
            BondKind::Cohesion => {
                non_negative("cohesion", self.shear_strength)?;
            }
            BondKind::Contact => {
                positive("shear-strength", self.shear_strength)?;
            }
            BondKind::Parallel => {
                positive("shear-strength", self.shear_strength)?;
                positive("kn", self.kn)?;
                non_negative("ks", self.ks)?;
                positive("radius-multiplier", self.radius_multiplier)?;
            }
        }
        Ok(())
    }
}

/// One bonded pair (intact or broken).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// Dense index of the owner ball (the lower index), renumbered when balls are deleted.
    pub a: u32,
    /// Dense index of the other ball.
    pub b: u32,
    /// Index of the bond's [`BondParams`] in [`BondSet::params`].
    pub param: u16,
    /// Kind (copied from the params).
    pub kind: BondKind,
    /// `None` while intact; how it broke otherwise.
    pub broken: Option<BreakMode>,
    /// Step at which it broke (0 while intact).
    pub broken_step: u64,
    /// Cohesion / contact bond: overlap u_n when it was made, if negative (a pair bonded across
    /// a gap starts unloaded), m.
    pub rest: Real,
    /// Parallel bond: normal force, compression positive, N.
    pub force_n: Real,
    /// Parallel bond: shear force on ball a, N.
    pub force_s: Vec3,
    /// Parallel bond: twisting moment on ball a about the normal, N·m.
    pub moment_t: Real,
    /// Parallel bond: bending moment on ball a, N·m.
    pub moment_b: Vec3,
}

impl Bond {
    pub(crate) fn new(a: u32, b: u32, param: u16, kind: BondKind, rest: Real) -> Bond {
        Bond {
            a,
            b,
            param,
            kind,
            broken: None,
            broken_step: 0,
            rest,
            force_n: 0.0,
            force_s: Vec3::zeros(),
            moment_t: 0.0,
            moment_b: Vec3::zeros(),
        }
    }

    /// True while the bond holds.
    #[inline]
    pub fn intact(&self) -> bool {
        self.broken.is_none()
    }
}

/// The result of a bonded pair in one force pass, written by the owner in pass A.
#[derive(Clone, Copy, Debug, Default)]
pub struct BondOut {
    /// Total force on ball a (contact law plus bond), N.
    pub force: Vec3,
    /// Total torque on ball b, N·m.
    pub torque_b: Vec3,
    /// Normal stiffness added to each ball (timestep), N/m.
    pub kn: Real,
    /// Tangential (and rotational, as k_rot / R_b²) stiffness added to ball b, N/m.
    pub kt_b: Real,
    /// Written in this pass.
    pub valid: bool,
}

/// A breakage, as histories, callbacks and listings see it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BreakEvent {
    /// Step at which the bond broke.
    pub step: u64,
    /// Model time at the end of that step, s.
    pub time: Real,
    /// Stable id of the first ball.
    pub ball1: u32,
    /// Stable id of the second ball.
    pub ball2: u32,
    /// Bond kind.
    pub kind: BondKind,
    /// How it broke.
    pub mode: BreakMode,
    /// Midpoint of the two centres when it broke, m.
    pub point: Vec3,
}

/// Scratch of the force pass (never saved).
#[derive(Clone, Debug, Default)]
pub struct BondWork {
    /// Next state of every bond (same order as the list).
    pub next: Vec<Bond>,
    /// Results of the last pass.
    pub out: Vec<BondOut>,
    /// Bonds of owner chunk c: `chunk_off[c]..chunk_off[c+1]`.
    pub chunk_off: Vec<u32>,
}

/// Every bond of the model.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BondSet {
    /// Bond records sorted by (a, b); broken ones stay (for listings and pictures).
    pub list: Vec<Bond>,
    /// Properties of each install.
    pub params: Vec<BondParams>,
    /// Every breakage so far, in order.
    pub events: Vec<BreakEvent>,
    /// Breakages counted by kind (cohesion, contact, parallel) and mode (tension, shear).
    pub broken_count: [[u64; 2]; 3],
    /// Scratch.
    #[serde(skip)]
    pub work: BondWork,
}

/// The bonds of one owner chunk, as pass A sees them.
pub struct BondChunk<'a> {
    /// Current state.
    pub cur: &'a [Bond],
    /// Next state (written).
    pub next: &'a mut [Bond],
    /// Results (written).
    pub out: &'a mut [BondOut],
    /// Parameters of every install.
    pub params: &'a [BondParams],
    cursor: usize,
    /// Bonds broken in this pass.
    pub breaks: u64,
}

impl BondChunk<'_> {
    /// Get ready for a pass: next = current, no result yet.
    pub fn start(&mut self) {
        self.next.copy_from_slice(self.cur);
        self.out.iter_mut().for_each(|o| o.valid = false);
        self.cursor = 0;
    }

    /// The index in this chunk of the intact bond of pair (a, b). Pairs must be asked in
    /// increasing (a, b) order within the pass (the owner's loop order).
    #[inline]
    pub fn find(&mut self, a: u32, b: u32) -> Option<usize> {
        let cur = self.cur;
        while self.cursor < cur.len() && (cur[self.cursor].a, cur[self.cursor].b) < (a, b) {
            self.cursor += 1;
        }
        match cur.get(self.cursor) {
            Some(bd) if bd.a == a && bd.b == b && bd.intact() => Some(self.cursor),
            _ => None,
        }
    }
}

/// What the parallel bond adds to a pair in one step.
pub struct ParallelOut {
    /// Bond force on ball a, N.
    pub force: Vec3,
    /// Bond moment on ball a (the opposite acts on b), N·m.
    pub moment: Vec3,
    /// Normal stiffness k̄_n A, N/m.
    pub kn: Real,
    /// Shear stiffness k̄_s A, N/m.
    pub ks: Real,
    /// Largest rotational stiffness max(k̄_n I, k̄_s J), N·m/rad.
    pub k_rot: Real,
    /// Set when it broke in this step (force and moment are then zero).
    pub broke: Option<BreakMode>,
}

/// Geometry of a parallel bond of radius multiplier `lambda` between balls of radii ra, rb:
/// (R̄, A, I, J).
#[inline]
pub fn parallel_section(lambda: Real, ra: Real, rb: Real) -> (Real, Real, Real, Real) {
    let r = lambda * ra.min(rb);
    let r2 = r * r;
    (r, PI * r2, 0.25 * PI * r2 * r2, 0.5 * PI * r2 * r2)
}

/// Largest tensile and shear stresses of a parallel bond (beam theory), Pa.
#[inline]
pub fn parallel_stresses(bd: &Bond, bp: &BondParams, ra: Real, rb: Real) -> (Real, Real) {
    let (r, a, i, j) = parallel_section(bp.radius_multiplier, ra, rb);
    let sigma = -bd.force_n / a + bd.moment_b.norm() * r / i;
    let tau = bd.force_s.norm() / a + bd.moment_t.abs() * r / j;
    (sigma, tau)
}

/// Keep `v` in the plane normal to `n`, preserving its magnitude.
#[inline(always)]
fn to_plane(v: &mut Vec3, n: &Vec3) {
    let m2 = v.norm_squared();
    if m2 > 0.0 {
        let t = *v - n * n.dot(v);
        let t2 = t.norm_squared();
        *v = if t2 > 0.0 {
            t * (m2 / t2).sqrt()
        } else {
            Vec3::zeros()
        };
    }
}

/// One step of a parallel bond (see the module docs): `n` unit normal b → a, `vrel` velocity
/// of a relative to b at the contact point, `vn = vrel·n` measured at the centres, `wrel`
/// relative angular velocity ω_a − ω_b. Updates the bond's force and moment and tests its
/// strength.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn parallel_step(
    bd: &mut Bond,
    bp: &BondParams,
    n: &Vec3,
    vrel: &Vec3,
    vn: Real,
    wrel: &Vec3,
    ra: Real,
    rb: Real,
    dt: Real,
) -> ParallelOut {
    let (r, area, inertia, polar) = parallel_section(bp.radius_multiplier, ra, rb);
    let (kn, ks) = (bp.kn * area, bp.ks * area);
    to_plane(&mut bd.force_s, n);
    to_plane(&mut bd.moment_b, n);
    let vt = vrel - n * vn;
    let wn = wrel.dot(n);
    let wb = wrel - n * wn;
    bd.force_n -= kn * vn * dt;
    bd.force_s -= vt * (ks * dt);
    bd.moment_t -= bp.ks * polar * wn * dt;
    bd.moment_b -= wb * (bp.kn * inertia * dt);
    let sigma = -bd.force_n / area + bd.moment_b.norm() * r / inertia;
    let tau = bd.force_s.norm() / area + bd.moment_t.abs() * r / polar;
    let k_rot = (bp.kn * inertia).max(bp.ks * polar);
    let broke = if sigma >= bp.normal_strength {
        Some(BreakMode::Tension)
    } else if tau >= bp.shear_strength {
        Some(BreakMode::Shear)
    } else {
        None
    };
    if broke.is_some() {
        bd.force_n = 0.0;
        bd.force_s = Vec3::zeros();
        bd.moment_t = 0.0;
        bd.moment_b = Vec3::zeros();
        return ParallelOut {
            force: Vec3::zeros(),
            moment: Vec3::zeros(),
            kn,
            ks,
            k_rot,
            broke,
        };
    }
    ParallelOut {
        force: n * bd.force_n + bd.force_s,
        moment: n * bd.moment_t + bd.moment_b,
        kn,
        ks,
        k_rot,
        broke,
    }
}

impl BondSet {
    /// True when there is no bond record at all.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Intact bonds.
    pub fn intact_count(&self) -> usize {
        self.list.iter().filter(|b| b.intact()).count()
    }

    /// Broken bonds still listed.
    pub fn broken_total(&self) -> u64 {
        self.broken_count.iter().flatten().sum()
    }

    /// Bytes held (capacity).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.list.capacity() + self.work.next.capacity()) * size_of::<Bond>()
            + self.work.out.capacity() * size_of::<BondOut>()
            + self.work.chunk_off.capacity() * 4
            + self.events.capacity() * size_of::<BreakEvent>()
    }

    /// Intact bonded pairs (a, b), sorted: the detection keeps them as candidates.
    pub fn forced_pairs(&self) -> Vec<(u32, u32)> {
        self.list
            .iter()
            .filter(|b| b.intact())
            .map(|b| (b.a, b.b))
            .collect()
    }

    /// The index of the record of pair (a, b), a < b.
    pub fn find(&self, a: usize, b: usize) -> Option<usize> {
        let key = (a.min(b) as u32, a.max(b) as u32);
        self.list.binary_search_by(|bd| (bd.a, bd.b).cmp(&key)).ok()
    }

    /// The intact bond of pair (a, b), if any.
    pub fn intact_bond(&self, a: usize, b: usize) -> Option<&Bond> {
        if self.list.is_empty() {
            return None;
        }
        self.find(a, b)
            .map(|k| &self.list[k])
            .filter(|bd| bd.intact())
    }

    /// Size the scratch to the list and compute the offsets of chunks of `size` balls for `n`
    /// balls.
    pub fn prepare(&mut self, n: usize, size: usize) {
        let nb = self.list.len();
        if self.work.next.len() != nb {
            self.work.next = self.list.clone();
            self.work.out = vec![BondOut::default(); nb];
        }
        let nchunks = n.div_ceil(size);
        self.work.chunk_off.clear();
        self.work.chunk_off.push(0);
        let mut k = 0usize;
        for c in 0..nchunks {
            let end = ((c + 1) * size) as u32;
            while k < nb && self.list[k].a < end {
                k += 1;
            }
            self.work.chunk_off.push(k as u32);
        }
    }

    /// Per-chunk views for pass A (`None` for a chunk without bonds). Call [`BondSet::prepare`]
    /// first.
    pub fn chunks(&mut self, nchunks: usize) -> Vec<Option<BondChunk<'_>>> {
        let mut out = Vec::with_capacity(nchunks);
        let (mut next, mut res) = (&mut self.work.next[..], &mut self.work.out[..]);
        let off = &self.work.chunk_off;
        for c in 0..nchunks {
            let len = (off[c + 1] - off[c]) as usize;
            let (n_c, n_rest) = std::mem::take(&mut next).split_at_mut(len);
            let (o_c, o_rest) = std::mem::take(&mut res).split_at_mut(len);
            next = n_rest;
            res = o_rest;
            if len == 0 {
                out.push(None);
            } else {
                let lo = off[c] as usize;
                out.push(Some(BondChunk {
                    cur: &self.list[lo..lo + len],
                    next: n_c,
                    out: o_c,
                    params: &self.params,
                    cursor: 0,
                    breaks: 0,
                }));
            }
        }
        out
    }

    /// After an accepted step: the next state becomes current; new breakages are logged.
    pub fn commit(&mut self, balls: &Balls, step: u64, time: Real, breaks: u64) {
        if self.list.is_empty() {
            return;
        }
        std::mem::swap(&mut self.list, &mut self.work.next);
        if breaks == 0 {
            return;
        }
        for (k, bd) in self.list.iter_mut().enumerate() {
            let before = &self.work.next[k];
            if let (Some(mode), None) = (bd.broken, before.broken) {
                bd.broken_step = step;
                self.broken_count[bd.kind.slot()]
                    [if mode == BreakMode::Tension { 0 } else { 1 }] += 1;
                let (a, b) = (bd.a as usize, bd.b as usize);
                self.events.push(BreakEvent {
                    step,
                    time,
                    ball1: balls.id[a],
                    ball2: balls.id[b],
                    kind: bd.kind,
                    mode,
                    point: (balls.pos[a] + balls.pos[b]) * 0.5,
                });
            }
        }
        // Keep the scratch equal to the new state's shape (the next pass copies anyway).
        self.work.next.copy_from_slice(&self.list);
    }

    /// Renumber after balls were deleted (`map`: old index → new, `u32::MAX` deleted); bonds
    /// of deleted balls go.
    pub fn remap(&mut self, map: &[u32]) {
        if self.list.is_empty() {
            return;
        }
        self.list.retain_mut(|bd| {
            let (a, b) = (map[bd.a as usize], map[bd.b as usize]);
            if a == u32::MAX || b == u32::MAX {
                return false;
            }
            bd.a = a;
            bd.b = b;
            true
        });
        // Deletion keeps the order of the survivors: the list stays sorted.
        self.work = BondWork::default();
    }

    /// Remove every record of `kind`.
    pub fn remove_kind(&mut self, kind: BondKind) -> usize {
        let before = self.list.len();
        self.list.retain(|b| b.kind != kind);
        self.work = BondWork::default();
        before - self.list.len()
    }

    /// Every bond record as a segment between the two centres (the other ball's periodic image
    /// across a periodic boundary), for VTK export and pictures, which draw broken bonds
    /// differently from intact ones.
    pub fn segments(&self, balls: &Balls, domain: &super::domain::Domain) -> Vec<BondSegment> {
        let periodic = domain.periodic_lengths();
        self.list
            .iter()
            .map(|bd| {
                let (a, b) = (bd.a as usize, bd.b as usize);
                let d = domain.separation(&balls.pos[a], &balls.pos[b], &periodic);
                BondSegment {
                    from: balls.pos[a],
                    to: balls.pos[a] - d,
                    ball1: balls.id[a],
                    ball2: balls.id[b],
                    kind: bd.kind,
                    broken: bd.broken,
                    broken_step: bd.broken_step,
                }
            })
            .collect()
    }

    /// Break-event count since event index `since` (for callbacks polling between steps).
    pub fn events_since(&self, since: usize) -> &[BreakEvent] {
        &self.events[since.min(self.events.len())..]
    }
}

/// A bond as drawn: see [`BondSet::segments`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondSegment {
    /// Centre of the first ball, m.
    pub from: Vec3,
    /// Centre of the second ball (its periodic image nearest the first), m.
    pub to: Vec3,
    /// Stable id of the first ball.
    pub ball1: u32,
    /// Stable id of the second ball.
    pub ball2: u32,
    /// Bond kind.
    pub kind: BondKind,
    /// `None` while intact; how it broke otherwise.
    pub broken: Option<BreakMode>,
    /// Step at which it broke (0 while intact).
    pub broken_step: u64,
}

/// Which pairs an install bonds.
#[derive(Clone, Debug, Default)]
pub struct BondTarget {
    /// Only pairs whose two balls are in this group (`None`: every pair).
    pub group: Option<u16>,
    /// Also bond pairs whose surfaces are closer than this gap, m (0: touching pairs only).
    pub gap: Real,
}

/// Relative tolerance on "touching" at installation: pairs with u_n ≥ −1e-9 (R_a + R_b) count
/// (balls placed exactly tangent, as in a lattice).
pub(crate) const TOUCH_TOL: Real = 1e-9;
