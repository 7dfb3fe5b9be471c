//! One step: forces (parallel, one writer per slot), then servo, then integration.
//!
//! Determinism: each ball's force is summed in a fixed order (its own chunk's part, then the
//! reactions from earlier chunks; see [`force_pass`]), every pair's history is written only by
//! its owner, and the reductions over balls (wall forces, statistics) are per fixed-size chunk,
//! folded in chunk order. Nothing depends on the number of threads.

use super::balls::{fix, Balls};
use super::bond::{parallel_step, BondChunk, BondKind, BondOut, BondSet, BreakMode};
use super::contact::rolling::{contact_inertia, rolling_moment};
use super::contact::{evaluate, evaluate_cohesive, ContactLaw, ContactOut, PairParams};
use super::detect::{chunk_len, Neighbors, PairChunk, CHUNK, WALL_BIT};
use super::domain::Domain;
use super::math::{finite, Real, Vec3};
use super::walls::Wall;
use rayon::prelude::*;

/// Read-only view of everything the force pass needs.
pub struct ForceCtx<'a> {
    /// Centres, m.
    pub pos: &'a [Vec3],
    /// Velocities, m/s.
    pub vel: &'a [Vec3],
    /// Spins, rad/s.
    pub spin: &'a [Vec3],
    /// Radii, m.
    pub radius: &'a [Real],
    /// Masses, kg.
    pub mass: &'a [Real],
    /// Local damping coefficients.
    pub damp: &'a [Real],
    /// Applied forces, N (empty: none).
    pub applied: &'a [Vec3],
    /// Fluid body force per ball, N (while a fluid is on; added like `applied`).
    pub fluid: Option<&'a [Vec3]>,
    /// Fixity bits.
    pub fixity: &'a [u8],
    /// Group of each ball.
    pub group: &'a [u16],
    /// Walls.
    pub walls: &'a [Wall],
    /// Ball–ball parameters, `groups × groups`.
    pub pair_table: &'a [PairParams],
    /// Ball–wall parameters, `groups × walls`.
    pub wall_table: &'a [PairParams],
    /// Number of groups (row length of the tables).
    pub groups: usize,
    /// Periodic lengths.
    pub periodic: [Option<Real>; 3],
    /// Domain (for minimum image).
    pub domain: &'a Domain,
    /// Gravity, m/s².
    pub gravity: Vec3,
    /// Global viscous damping, 1/s (force −c m v).
    pub viscous: Real,
    /// Timestep, s.
    pub dt: Real,
    /// Reference stiffness of a ball with no contact, per group (for the automatic timestep).
    pub k_ref: &'a [Real],
    /// Sum each ball's contact stiffness, for the automatic timestep.
    pub want_dt: bool,
    /// Rigid group of each ball plus one (0: none); empty when the model has no rigid group.
    pub rigid: &'a [u32],
    /// Number of rigid groups.
    pub rigid_groups: usize,
}

/// A chunk's own sums of force, moment and (with the automatic timestep) stiffness.
type OwnSums<'a> = Option<(
    &'a mut [Vec3],
    &'a mut [Vec3],
    Option<&'a mut [(Real, Real)]>,
)>;

impl ForceCtx<'_> {
    /// Check once per pass what the unchecked accessors below rely on: every per-ball array
    /// has one entry per ball. Pair indices come from lists built for this ball count.
    fn check_lengths(&self, n: usize) {
        assert!(
            self.pos.len() == n
                && self.vel.len() == n
                && self.spin.len() == n
                && self.radius.len() == n
                && self.mass.len() == n
                && self.group.len() == n,
            "per-ball arrays out of step with the ball count"
        );
    }
}

macro_rules! unchecked_accessors {
    ($($name:ident: $field:ident -> $t:ty),* $(,)?) => {
        impl ForceCtx<'_> {
            $(
                #[doc = concat!("`", stringify!($field), "[i]` without a bounds check (see `check_lengths`).")]
                #[inline(always)]
                fn $name(&self, i: usize) -> $t {
                    debug_assert!(i < self.$field.len());
                    // SAFETY: `check_lengths` ran at the start of the pass, and every index
                    // comes from neighbour lists built for this ball count.
                    unsafe { *self.$field.get_unchecked(i) }
                }
            )*
        }
    };
}

unchecked_accessors!(
    pos_at: pos -> Vec3,
    vel_at: vel -> Vec3,
    spin_at: spin -> Vec3,
    radius_at: radius -> Real,
    mass_at: mass -> Real,
    group_at: group -> u16,
);

/// Per-chunk sums, folded in chunk order.
#[derive(Clone, Debug, Default)]
pub struct PassSums {
    /// Force of the balls on each wall, N.
    pub wall_force: Vec<Vec3>,
    /// Summed normal stiffness of each wall's contacts, N/m.
    pub wall_k: Vec<Real>,
    /// Contacts per wall.
    pub wall_count: Vec<u32>,
    /// Σ |contact force| over contacts (each counted once), N.
    pub contact_force_sum: Real,
    /// Largest contact force, N.
    pub contact_force_max: Real,
    /// Number of contacts (touching pairs).
    pub contacts: u64,
    /// Σ |unbalanced force| over free balls, N.
    pub unbalanced_sum: Real,
    /// Number of balls counted in `unbalanced_sum`.
    pub free_balls: u64,
    /// Smallest critical timestep, s.
    pub dt_crit: Real,
    /// First ball (index) whose step would be non-finite or runaway, with the reason.
    pub bad: Option<(usize, String)>,
    /// Bonds broken in this pass.
    pub bond_breaks: u64,
    /// Resultant contact force on each rigid group's balls, N.
    pub rigid_force: Vec<Vec3>,
    /// Summed normal stiffness of each rigid group's contacts, N/m (with the stiffness sums).
    pub rigid_k: Vec<Real>,
}

impl PassSums {
    fn new(nwalls: usize) -> Self {
        PassSums {
            wall_force: vec![Vec3::zeros(); nwalls],
            wall_k: vec![0.0; nwalls],
            wall_count: vec![0; nwalls],
            dt_crit: Real::INFINITY,
            ..Default::default()
        }
    }
    /// Add a ball's contact force to rigid group `g`'s resultant.
    #[inline(never)]
    fn add_rigid(&mut self, ctx: &ForceCtx, g: usize, f: Vec3) {
        if self.rigid_force.len() < ctx.rigid_groups {
            self.rigid_force.resize(ctx.rigid_groups, Vec3::zeros());
            self.rigid_k.resize(ctx.rigid_groups, 0.0);
        }
        self.rigid_force[g] += f;
    }
    /// Count one touching contact in the force statistics.
    #[inline(always)]
    fn add_contact(&mut self, out: &ContactOut) {
        let mag = out.force.norm();
        self.contact_force_sum += mag;
        self.contact_force_max = self.contact_force_max.max(mag);
        self.contacts += 1;
    }
    fn fold(mut self, o: PassSums) -> Self {
        for w in 0..self.wall_force.len() {
            self.wall_force[w] += o.wall_force[w];
            self.wall_k[w] += o.wall_k[w];
            self.wall_count[w] += o.wall_count[w];
        }
        self.contact_force_sum += o.contact_force_sum;
        self.contact_force_max = self.contact_force_max.max(o.contact_force_max);
        self.contacts += o.contacts;
        self.unbalanced_sum += o.unbalanced_sum;
        self.free_balls += o.free_balls;
        self.dt_crit = self.dt_crit.min(o.dt_crit);
        if self.bad.is_none() {
            self.bad = o.bad;
        }
        self.bond_breaks += o.bond_breaks;
        self
    }
}

/// Body forces on ball `i`: gravity, the applied force and the fluid's force, N.
#[inline(always)]
fn body_force(ctx: &ForceCtx, i: usize) -> Vec3 {
    let mut f = ctx.gravity * ctx.mass_at(i);
    if let Some(applied) = ctx.applied.get(i) {
        f += applied;
    }
    if let Some(fl) = ctx.fluid {
        f += fl[i];
    }
    f
}

#[inline(always)]
fn separation(ctx: &ForceCtx, a: usize, b: usize) -> Vec3 {
    if ctx.periodic.iter().any(|p| p.is_some()) {
        ctx.domain
            .separation(&ctx.pos_at(a), &ctx.pos_at(b), &ctx.periodic)
    } else {
        ctx.pos_at(a) - ctx.pos_at(b)
    }
}

/// Unit normal (b → a), overlap and lever arms of touching balls with separation `d`.
#[inline(always)]
fn geometry(d: Vec3, dist2: Real, ra: Real, rb: Real) -> (Vec3, Real, Real, Real) {
    let sum = ra + rb;
    let dist = dist2.sqrt();
    // Coincident centres: any fixed direction keeps the step finite and deterministic.
    let n = if dist > 1e-12 * sum {
        d * (1.0 / dist)
    } else {
        Vec3::z()
    };
    let un = sum - dist;
    (n, un, ra - 0.5 * un, rb - 0.5 * un)
}

/// Mixed parameters, effective radius (m) and effective mass (kg) of the pair (a, b).
#[inline(always)]
fn pair_params<'a>(ctx: &'a ForceCtx, a: usize, b: usize) -> (&'a PairParams, Real, Real) {
    let (ra, rb) = (ctx.radius_at(a), ctx.radius_at(b));
    let (ma, mb) = (ctx.mass_at(a), ctx.mass_at(b));
    let p = if ctx.groups == 1 {
        &ctx.pair_table[0]
    } else {
        &ctx.pair_table[ctx.group_at(a) as usize * ctx.groups + ctx.group_at(b) as usize]
    };
    (p, ra * rb / (ra + rb), ma * mb / (ma + mb))
}

/// Separation (m), its square (m²) and the reach (m) of the pair (a, b): the pair acts while
/// `dist2 < reach²`. A gap law acts out to its range; every other law only while touching.
#[inline(always)]
fn reach_test<L: ContactLaw>(ctx: &ForceCtx, a: usize, b: usize) -> (Vec3, Real, Real) {
    let d = separation(ctx, a, b);
    let sum = ctx.radius_at(a) + ctx.radius_at(b);
    let reach = if L::GAP {
        sum + L::range(pair_params(ctx, a, b).0)
    } else {
        sum
    };
    (d, d.norm_squared(), reach)
}

/// Pass A scratch of one chunk: the candidates worth evaluating, and each ball's sums of what
/// its own chunk computes (body forces, then the chunk's contacts in pair order). Pass B of the
/// parallel path reuses the sums for the reactions from earlier chunks.
#[derive(Default)]
struct ChunkScratch {
    /// Chunk-local owner of each pair (and one past the last).
    owner: Vec<u16>,
    /// Chunk-local indices of the pairs to evaluate, in pair order.
    live: Vec<u32>,
    /// Force on each ball, N.
    force: Vec<Vec3>,
    /// Moment on each ball, N·m.
    torque: Vec<Vec3>,
    /// Normal and tangential stiffness of each ball's contacts, N/m.
    stiff: Vec<(Real, Real)>,
}

impl ChunkScratch {
    /// Zeroed sums for `balls` balls.
    fn zero_sums(&mut self, balls: usize) {
        for v in [&mut self.force, &mut self.torque] {
            v.clear();
            v.resize(balls, Vec3::zeros());
        }
        self.stiff.clear();
        self.stiff.resize(balls, (0.0, 0.0));
    }

    /// Find each pair's owner and select the pairs to evaluate: the ball–ball candidates that
    /// act (the same test as `ball_pair`; all of them where `keep_all`, a chunk with bonds) and
    /// every wall candidate; zero the next history of the rest. One flat, branch-free loop over
    /// the chunk's pairs: about half the candidates of a settled bed do not touch, and both
    /// that test and a per-ball inner loop would mispredict about once per pair or ball.
    fn select<L: ContactLaw>(
        &mut self,
        ctx: &ForceCtx,
        chunk: &PairChunk,
        base: usize,
        next: &mut [Vec3],
        applied: &mut [Vec3],
        keep_all: bool,
    ) {
        // Ball l's pairs end at off[l + 1], so pair k's owner is the number of balls whose
        // pairs end at or before k: a scatter and a running sum, no branch.
        self.owner.clear();
        self.owner.resize(chunk.other.len() + 1, 0);
        for &end in &chunk.off[1..] {
            self.owner[end as usize] += 1;
        }
        let mut ended = 0;
        for o in self.owner.iter_mut() {
            ended += *o;
            *o = ended;
        }
        self.live.clear();
        self.live.resize(chunk.other.len(), 0);
        let mut n = 0;
        for (k, (&o, &l)) in chunk.other.iter().zip(&self.owner).enumerate() {
            let keep = keep_all || o & WALL_BIT != 0 || {
                let (_, dist2, reach) = reach_test::<L>(ctx, base + l as usize, o as usize);
                dist2 < reach * reach
            };
            self.live[n] = k as u32;
            n += keep as usize;
            next[k] = Vec3::zeros();
            applied[k] = NO_CONTACT;
        }
        self.live.truncate(n);
    }
}

/// The entry of [`force_pass`]'s per-pair applied forces for a pair that did not act.
pub const NO_CONTACT: Vec3 = Vec3::new(Real::NAN, Real::NAN, Real::NAN);

/// Geometry and force of a ball–ball pair in canonical order (a = owner, lower index).
/// Returns the force on a and the torques on a and b; updates `h` and, with `ROLL` (the model
/// has rolling resistance), the rolling moment `m`. `None`: not touching.
#[inline(always)]
fn ball_pair<L: ContactLaw, const ROLL: bool>(
    ctx: &ForceCtx,
    a: usize,
    b: usize,
    h: &mut Vec3,
    m: &mut Vec3,
) -> Option<(ContactOut, Vec3, Vec3)> {
    let (d, dist2, reach) = reach_test::<L>(ctx, a, b);
    if dist2 >= reach * reach {
        *h = Vec3::zeros();
        *m = Vec3::zeros();
        return None;
    }
    let (ra, rb) = (ctx.radius_at(a), ctx.radius_at(b));
    let (n, un, la, lb) = geometry(d, dist2, ra, rb);
    let dv = ctx.vel_at(a) - ctx.vel_at(b);
    let vrel = dv - ctx.spin_at(a).cross(&n) * la - ctx.spin_at(b).cross(&n) * lb;
    let (p, r_eff, m_eff) = pair_params(ctx, a, b);
    let mut out = evaluate::<L>(p, un, r_eff, m_eff, &n, &vrel, dv.dot(&n), h, ctx.dt);
    let nxf = n.cross(&out.force);
    let (mut ta, mut tb) = (nxf * (-la), nxf * (-lb));
    if ROLL {
        let w_rel = ctx.spin_at(a) - ctx.spin_at(b);
        let i_r = || {
            let ia = contact_inertia(ctx.mass_at(a), ra);
            let ib = contact_inertia(ctx.mass_at(b), rb);
            ia * ib / (ia + ib)
        };
        let fn_ = out.normal_force;
        let (mr, kr) = rolling_moment(
            &p.rolling, r_eff, out.kn, out.kt, fn_, &n, &w_rel, i_r, m, ctx.dt,
        );
        ta += mr;
        tb -= mr;
        // For the timestep: k_r as a tangential stiffness at the smaller lever (conservative
        // for the larger ball, which shares this entry).
        let r = ra.min(rb);
        out.kt += kr / (r * r);
    }
    Some((out, ta, tb))
}

/// Ball–wall contact: force and torque on the ball; updates `h` and, with `ROLL`, the rolling
/// moment `m`.
#[inline(always)]
fn wall_pair<L: ContactLaw, const ROLL: bool>(
    ctx: &ForceCtx,
    i: usize,
    w: usize,
    h: &mut Vec3,
    m: &mut Vec3,
) -> Option<(ContactOut, Vec3)> {
    let wall = &ctx.walls[w];
    let r = ctx.radius_at(i);
    let x = ctx.pos_at(i);
    let p = &ctx.wall_table[ctx.group_at(i) as usize * ctx.walls.len() + w];
    let reach = if L::GAP { r + L::range(p) } else { r };
    let Some((_q, n, dist)) = wall.closest(&x, reach) else {
        *h = Vec3::zeros();
        *m = Vec3::zeros();
        return None;
    };
    let un = r - dist;
    let lever = r - 0.5 * un;
    let c = x - n * lever;
    let dv = ctx.vel_at(i) - wall.velocity_at(&c);
    let vrel = dv - ctx.spin_at(i).cross(&n) * lever;
    let mut out = evaluate::<L>(p, un, r, ctx.mass_at(i), &n, &vrel, dv.dot(&n), h, ctx.dt);
    let mut t = n.cross(&out.force) * (-lever);
    if ROLL {
        let w_rel = ctx.spin_at(i) - wall.spin;
        let i_r = || contact_inertia(ctx.mass_at(i), r);
        let fn_ = out.normal_force;
        let (mr, kr) = rolling_moment(
            &p.rolling, r, out.kn, out.kt, fn_, &n, &w_rel, i_r, m, ctx.dt,
        );
        t += mr;
        out.kt += kr / (r * r);
    }
    Some((out, t))
}

/// A bonded ball–ball pair (a = owner) evaluated in full by the owner: the contact law (a
/// cohesive contact for cohesion and contact bonds; the model's law plus the parallel bond
/// otherwise), at any distance. Writes the bond's next state; returns the force on a, the
/// torque on a, the pair's result for the other ball, and whether it broke.
#[inline(never)]
fn bonded_pair<L: ContactLaw>(
    ctx: &ForceCtx,
    a: usize,
    b: usize,
    h: &mut Vec3,
    bc: &mut BondChunk,
    k: usize,
) -> (ContactOut, Vec3, BondOut, Option<BreakMode>) {
    let d = separation(ctx, a, b);
    let (ra, rb) = (ctx.radius_at(a), ctx.radius_at(b));
    let sum = ra + rb;
    let dist2 = d.norm_squared();
    let (n, un, la, lb) = geometry(d, dist2, ra, rb);
    let (wa, wb) = (ctx.spin_at(a), ctx.spin_at(b));
    let dv = ctx.vel_at(a) - ctx.vel_at(b);
    let vrel = dv - wa.cross(&n) * la - wb.cross(&n) * lb;
    let (p, r_eff, m_eff) = pair_params(ctx, a, b);
    let vn = dv.dot(&n);
    let bd = &mut bc.next[k];
    let bp = &bc.params[bd.param as usize];
    match bd.kind {
        BondKind::Cohesion | BondKind::Contact => {
            let (out, broke) = evaluate_cohesive::<L>(
                p,
                un,
                bd.rest,
                r_eff,
                m_eff,
                &n,
                &vrel,
                vn,
                h,
                ctx.dt,
                bp.normal_strength,
                bp.shear_strength,
            );
            if let Some(mode) = broke {
                bd.broken = Some(mode);
            }
            let nxf = n.cross(&out.force);
            let res = BondOut {
                force: out.force,
                torque_b: nxf * (-lb),
                kn: out.kn,
                kt_b: out.kt,
                valid: true,
            };
            (out, nxf * (-la), res, broke)
        }
        BondKind::Parallel => {
            let reach = if L::GAP { sum + L::range(p) } else { sum };
            let base = if dist2 < reach * reach {
                evaluate::<L>(p, un, r_eff, m_eff, &n, &vrel, vn, h, ctx.dt)
            } else {
                *h = Vec3::zeros();
                ContactOut {
                    force: Vec3::zeros(),
                    normal_force: 0.0,
                    kn: 0.0,
                    kt: 0.0,
                }
            };
            let pb = parallel_step(bd, bp, &n, &vrel, vn, &(wa - wb), ra, rb, ctx.dt);
            if let Some(mode) = pb.broke {
                bd.broken = Some(mode);
            }
            let force = base.force + pb.force;
            let nxf = n.cross(&force);
            let out = ContactOut {
                force,
                normal_force: base.normal_force + n.dot(&pb.force),
                kn: base.kn + pb.kn,
                kt: base.kt + pb.ks + pb.k_rot / (ra * ra),
            };
            let res = BondOut {
                force,
                torque_b: nxf * (-lb) - pb.moment,
                kn: out.kn,
                kt_b: base.kt + pb.ks + pb.k_rot / (rb * rb),
                valid: true,
            };
            (out, nxf * (-la) + pb.moment, res, pb.broke)
        }
    }
}

/// The reactions one chunk sends to one other, in pair order. A reaction's ball and force are
/// those of the sending chunk's pair (its `other` entry and the negated force it applied to
/// its owner, which the pass keeps anyway), so a record is the pair's index and the moment:
/// 28 bytes instead of 56 with the ball and force copied.
#[derive(Default)]
struct ReactionList {
    /// The receiving chunk.
    target: usize,
    /// Index of each reaction's pair in the sending chunk's lists.
    pair: Vec<u32>,
    /// Moment on the receiving ball, N·m.
    torque: Vec<Vec3>,
    /// Normal and tangential stiffness of each contact, N/m: only for the automatic timestep,
    /// else empty.
    stiff: Vec<(Real, Real)>,
}

/// One chunk's recorded reactions, one list per receiving chunk. A chunk sends to few others
/// (the next one or two, plus periodic images), so a short search finds the list, and nothing
/// needs sorting.
#[derive(Default)]
struct Outgoing {
    /// The first `used` are this step's; the rest keep their capacity for later steps.
    lists: Vec<ReactionList>,
    /// Lists in use this step.
    used: usize,
}

impl Outgoing {
    fn clear(&mut self) {
        for list in &mut self.lists[..self.used] {
            list.pair.clear();
            list.torque.clear();
            list.stiff.clear();
        }
        self.used = 0;
    }

    /// Record the reaction of pair `k` on ball `ball` (moment `torque`, stiffnesses `k`) for
    /// the chunk of `size` balls that holds the ball.
    #[inline(always)]
    fn push(&mut self, k: u32, ball: u32, torque: Vec3, stiff: Option<(Real, Real)>, size: usize) {
        let target = ball as usize / size;
        let found = self.lists[..self.used]
            .iter()
            .rposition(|list| list.target == target);
        let at = found.unwrap_or_else(|| {
            if self.used == self.lists.len() {
                self.lists.push(ReactionList::default());
            }
            self.lists[self.used].target = target;
            self.used += 1;
            self.used - 1
        });
        let list = &mut self.lists[at];
        list.pair.push(k);
        list.torque.push(torque);
        if let Some(s) = stiff {
            list.stiff.push(s);
        }
    }

    /// The reactions for chunk `target`: pair indices, moments and stiffnesses (empty without
    /// the automatic timestep).
    fn for_chunk(&self, target: usize) -> (&[u32], &[Vec3], &[(Real, Real)]) {
        self.lists[..self.used]
            .iter()
            .find(|list| list.target == target)
            .map_or((&[], &[], &[]), |list| {
                (&list.pair[..], &list.torque[..], &list.stiff[..])
            })
    }
}

/// Per-chunk reaction lists kept between steps, so pass A neither allocates nor regrows them.
#[derive(Default)]
pub struct ReactionBuffers(Vec<Outgoing>);

// Chunk-local ball indices are u16 (a chunk has at most `CHUNK` balls).
const _: () = assert!(CHUNK <= u16::MAX as usize);

thread_local! {
    /// Pass A scratch, one per worker thread (a thread works on one chunk at a time), kept
    /// between steps: its size is a chunk's, whatever the model's.
    static SCRATCH: std::cell::Cell<ChunkScratch> = std::cell::Cell::new(ChunkScratch::default());
}

/// Where pass A sends the reactions on balls of later chunks. Either way each such ball sums
/// them from zero in the same order (recording chunk, then pair order).
enum Sink<'s> {
    /// One thread: straight into the balls' force, moment and stiffness arrays, which hold
    /// nothing else until the balls' own chunk is done.
    Direct {
        force: &'s mut [Vec3],
        torque: &'s mut [Vec3],
        stiff: Option<&'s mut [(Real, Real)]>,
    },
    /// Several threads: recorded for pass B of the receiving chunk (with the stiffnesses when
    /// the flag, the automatic timestep, is set; chunks of the given number of balls).
    Record(&'s mut Outgoing, bool, usize),
}

impl Sink<'_> {
    /// The reaction of pair `pair` on `ball`: `force` (the negated force the pair applied to
    /// its owner), `torque` and the stiffnesses `k`.
    #[inline(always)]
    fn send(&mut self, pair: u32, ball: u32, force: Vec3, torque: Vec3, k: (Real, Real)) {
        match self {
            Sink::Direct {
                force: f,
                torque: t,
                stiff,
            } => {
                let j = ball as usize;
                f[j] += force;
                t[j] += torque;
                if let Some(s) = stiff.as_deref_mut() {
                    s[j].0 += k.0;
                    s[j].1 += k.1;
                }
            }
            Sink::Record(out, want_k, size) => {
                out.push(pair, ball, torque, want_k.then_some(k), *size)
            }
        }
    }
}

/// What every chunk of one force pass shares: the context, the pair lists and the chunking.
/// Pass A and the finish of a chunk are its methods, so that [`force_pass`] reads as the
/// outline of the two orders (one thread, several threads).
#[derive(Clone, Copy)]
struct ChunkPass<'p> {
    ctx: &'p ForceCtx<'p>,
    chunks: &'p [PairChunk],
    /// Balls per chunk.
    size: usize,
    /// Balls in the model.
    n: usize,
}

/// One chunk's per-pair outputs of pass A: next tangential history (N), next rolling moment
/// (N·m; empty without rolling resistance) and the force applied to the owner (N).
struct ChunkSlots<'s> {
    next: &'s mut [Vec3],
    roll_next: &'s mut [Vec3],
    applied: &'s mut [Vec3],
}

impl ChunkPass<'_> {
    /// Pass A of chunk c: its own part of its balls' sums, left in `own` (force, moment, and
    /// stiffness with the automatic timestep) or, where `None`, in the scratch's sums.
    /// Reactions on balls of later chunks go to `sink`.
    fn pass_a<L: ContactLaw, const ROLL: bool>(
        &self,
        c: usize,
        slots: ChunkSlots,
        mut bond_c: Option<BondChunk>,
        scratch: &mut ChunkScratch,
        own: OwnSums,
        sink: &mut Sink,
    ) -> PassSums {
        let ChunkPass {
            ctx,
            chunks,
            size,
            n,
        } = *self;
        let (nwalls, want_dt) = (ctx.walls.len(), ctx.want_dt);
        let ChunkSlots {
            next,
            roll_next,
            applied,
        } = slots;

        let mut sums = PassSums::new(nwalls);
        if let Some(bc) = bond_c.as_mut() {
            bc.start();
        }
        let chunk = &chunks[c];
        let base = c * size;
        let end = (base + size).min(n);
        // A pair's owner, computed from `off` in `select`, is below the chunk's ball count.
        assert!(
            chunk.off.len() == end - base + 1
                && chunk.off[end - base] as usize == chunk.other.len(),
            "contact list offsets out of step with the chunk"
        );
        scratch.select::<L>(ctx, chunk, base, next, applied, bond_c.is_some());
        if ROLL {
            assert!(chunk.roll.len() == chunk.other.len() && roll_next.len() == chunk.other.len());
            roll_next.fill(Vec3::zeros());
        }
        if own.is_none() {
            scratch.zero_sums(end - base);
        }
        let ChunkScratch {
            owner,
            live,
            force,
            torque,
            stiff,
        } = scratch;
        let (own_f, own_t, own_k): (&mut [Vec3], &mut [Vec3], &mut [(Real, Real)]) = match own {
            Some((f, t, k)) => {
                t.fill(Vec3::zeros());
                let k = match k {
                    Some(k) => {
                        k.fill((0.0, 0.0));
                        k
                    }
                    // Without the automatic timestep the scratch's stiffnesses stand in: never
                    // read then, the loop only needs their length.
                    None => {
                        stiff.resize(end - base, (0.0, 0.0));
                        &mut stiff[..]
                    }
                };
                (f, t, k)
            }
            None => (&mut force[..], &mut torque[..], &mut stiff[..]),
        };
        for (l, f) in own_f.iter_mut().enumerate() {
            *f = body_force(ctx, base + l);
        }
        let balls = end - base;
        assert!(
            own_f.len() == balls
                && own_t.len() == balls
                && own_k.len() == balls
                && owner.len() > chunk.other.len()
                && chunk.hist.len() == chunk.other.len()
                && next.len() == chunk.other.len()
                && applied.len() == chunk.other.len()
        );
        // Unchecked indexing in this loop (it is most of the pass's work): `live` holds pair
        // indices k < other.len(), a pair's owner l = owner[k] < balls (off[balls] = other.len()),
        // and a ball j of this chunk has j - base < balls.
        macro_rules! at {
            ($v:expr, $i:expr) => {
                *unsafe { $v.get_unchecked_mut($i) }
            };
        }
        macro_rules! get {
            ($v:expr, $i:expr) => {
                *unsafe { $v.get_unchecked($i) }
            };
        }
        for &k in live.iter() {
            let k = k as usize;
            debug_assert!(k < chunk.other.len());
            let l = get!(owner, k) as usize;
            debug_assert!(l < balls);
            let i = base + l;
            let o = get!(chunk.other, k);
            let mut h = get!(chunk.hist, k);
            // Checked above: `roll` is as long as `other` with rolling resistance.
            let mut m = if ROLL {
                get!(chunk.roll, k)
            } else {
                Vec3::zeros()
            };
            let out = if o & WALL_BIT != 0 {
                let w = (o & !WALL_BIT) as usize;
                wall_pair::<L, ROLL>(ctx, i, w, &mut h, &mut m).map(|(out, ti)| {
                    sums.wall_force[w] -= out.force;
                    sums.wall_k[w] += out.kn;
                    sums.wall_count[w] += 1;
                    at!(own_t, l) += ti;
                    out
                })
            } else {
                let j = o as usize;
                // (result, torque on i, reaction on j: force, torque, stiffnesses)
                let pair = match bond_c
                    .as_mut()
                    .and_then(|bc| bc.find(i as u32, o).map(|bk| (bc, bk)))
                {
                    Some((bc, bk)) => {
                        // A bonded pair carries no rolling moment (a parallel bond has its own).
                        m = Vec3::zeros();
                        let (out, ta, res, broke) = bonded_pair::<L>(ctx, i, j, &mut h, bc, bk);
                        bc.out[bk] = res;
                        if broke.is_some() {
                            bc.breaks += 1;
                        }
                        Some((out, ta, -res.force, res.torque_b, (res.kn, res.kt_b)))
                    }
                    None => ball_pair::<L, ROLL>(ctx, i, j, &mut h, &mut m)
                        .map(|(out, ta, tb)| (out, ta, -out.force, tb, (out.kn, out.kt))),
                };
                pair.map(|(out, ta, fb, tb, kb)| {
                    at!(own_t, l) += ta;
                    let lj = j.wrapping_sub(base);
                    if lj < balls {
                        // A later ball of this chunk: its own pairs come after this one.
                        at!(own_f, lj) += fb;
                        at!(own_t, lj) += tb;
                        if want_dt {
                            at!(own_k, lj).0 += kb.0;
                            at!(own_k, lj).1 += kb.1;
                        }
                    } else {
                        sink.send(k as u32, o, fb, tb, kb);
                    }
                    out
                })
            };
            if let Some(out) = out {
                at!(own_f, l) += out.force;
                if want_dt {
                    at!(own_k, l).0 += out.kn;
                    at!(own_k, l).1 += out.kt;
                }
                sums.add_contact(&out);
                at!(applied, k) = out.force;
            }
            at!(next, k) = h;
            if ROLL {
                at!(roll_next, k) = m;
            }
        }
        if let Some(bc) = bond_c.as_ref() {
            sums.bond_breaks += bc.breaks;
        }
        sums
    }

    /// Damping and the step check of chunk c's balls, given their summed force, moment and
    /// stiffness (`None` without the automatic timestep).
    fn finish(
        &self,
        c: usize,
        fc: &mut [Vec3],
        tc: &mut [Vec3],
        k_sum: Option<&[(Real, Real)]>,
    ) -> PassSums {
        let (ctx, size) = (self.ctx, self.size);
        let mut sums = PassSums::new(0);
        let base = c * size;
        for l in 0..fc.len() {
            let i = base + l;
            let m = ctx.mass_at(i);
            let mut f = fc[l];
            let mut t = tc[l];
            let fixity = ctx.fixity[i];
            let v = ctx.vel_at(i);
            let w = ctx.spin_at(i);
            if fixity & fix::VEL != fix::VEL {
                sums.unbalanced_sum += f.norm();
                sums.free_balls += 1;
            }
            // A rigid group's resultant: its balls' contact forces (the group has no
            // internal pairs: its balls are all fixed), before damping.
            if let Some(&g) = ctx.rigid.get(i) {
                if g > 0 {
                    sums.add_rigid(ctx, g as usize - 1, f - body_force(ctx, i));
                    if let Some(k) = k_sum {
                        sums.rigid_k[g as usize - 1] += k[l].0;
                    }
                }
            }
            // Global viscous damping (mass proportional), then PFC local damping:
            // each component reduced by α |F_k| sign(v_k).
            if ctx.viscous > 0.0 {
                f -= v * (ctx.viscous * m);
            }
            let alpha = ctx.damp[i];
            if alpha > 0.0 {
                // Only free components: a fixed one does not move, and its force is what
                // the model reports as the reaction (a grip's load, a wall-like ball).
                for k in 0..3 {
                    if fixity & (fix::VX << k) == 0 {
                        f[k] -= alpha * f[k].abs() * sign(v[k]);
                    }
                    if fixity & (fix::WX << k) == 0 {
                        t[k] -= alpha * t[k].abs() * sign(w[k]);
                    }
                }
            }
            // Refuse a step that would make this ball non-finite or jump its radius.
            if sums.bad.is_none() {
                let v_new = v + f * (ctx.dt / m);
                let r = ctx.radius_at(i);
                if !finite(&f) || !finite(&t) {
                    sums.bad = Some((i, "non-finite force or moment".into()));
                } else if v_new.norm_squared() * (ctx.dt * ctx.dt) > r * r {
                    sums.bad = Some((
                        i,
                        format!(
                            "would move {:.3e} m in one step, more than its radius {:.3e} m",
                            v_new.norm() * ctx.dt,
                            r
                        ),
                    ));
                }
            }
            if let Some(k_sum) = k_sum {
                let (k_n, k_t) = k_sum[l];
                let k_ref = ctx.k_ref[ctx.group_at(i) as usize];
                let kt = k_n.max(k_ref);
                let r = ctx.radius_at(i);
                let inertia = 0.4 * m * r * r;
                let mut dt = (m / kt).sqrt();
                if k_t > 0.0 {
                    dt = dt.min((inertia / (k_t * r * r)).sqrt());
                }
                sums.dt_crit = sums.dt_crit.min(dt);
            }
            fc[l] = f;
            tc[l] = t;
        }
        sums
    }
}

/// The force pass over all balls. Writes `force`, `torque`, the next history and, in
/// `applied` (reshaped to the pair lists), the force each acting pair applied to its owner (N;
/// [`NO_CONTACT`] for a pair that did not act); returns sums.
///
/// Each ball's force (and moment, and stiffness) is the sum of two parts, each in a fixed
/// order: what its own chunk computes — body forces, then the chunk's contacts in pair order —
/// and the reactions from contacts owned by balls of earlier chunks, summed from zero in
/// chunk order, then pair order. The contact law runs once per contact, in its owner's chunk,
/// which also writes the pair's new history.
///
/// On one thread, chunk by chunk: pass A sends reactions on later chunks straight into their
/// balls' arrays (zeroed first); then the chunk adds its own part and finishes its balls
/// (damping and the step check), as every reaction to them has arrived. On several threads,
/// pass A (parallel over chunks) records those reactions; pass B (parallel over chunks) sums
/// the ones for its chunk, then finishes. Either way the sums are the same, so the result does
/// not depend on the thread count.
///
/// `ROLL`: the model has rolling resistance (each pair's moment in `roll`, see
/// [`super::contact::rolling`]); without it the pass has no trace of it.
pub fn force_pass<L: ContactLaw, const ROLL: bool>(
    ctx: &ForceCtx,
    nb: &mut Neighbors,
    force: &mut [Vec3],
    torque: &mut [Vec3],
    bonds: &mut BondSet,
    reactions: &mut ReactionBuffers,
    applied: &mut Vec<Vec<Vec3>>,
) -> PassSums {
    ctx.check_lengths(force.len());
    let want_dt = ctx.want_dt;
    let n = force.len();
    // One rolling scratch per chunk for the zips below (empty without rolling resistance).
    if ROLL {
        nb.prepare_rolling();
    }
    nb.roll_next.resize_with(nb.chunks.len(), Vec::new);
    let nwalls = ctx.walls.len();
    let chunks = &nb.chunks;
    applied.resize_with(chunks.len(), Vec::new);
    for (a, chunk) in applied.iter_mut().zip(chunks) {
        a.resize(chunk.other.len(), NO_CONTACT);
    }
    // Per-ball stiffness sums (only for the automatic timestep).
    let mut stiff: Vec<(Real, Real)> = if want_dt {
        vec![(0.0, 0.0); n]
    } else {
        Vec::new()
    };
    // Balls per chunk: a function of the ball count alone (see `chunk_len`).
    let size = nb.chunk();
    let nchunks = n.div_ceil(size);
    // The pair loops below index without bounds checks through lists built for `n` balls.
    assert!(
        nb.built_for == n && chunks.len() == nchunks,
        "contact lists out of step with the ball count"
    );
    // Bonds, per owner chunk (`None` where a chunk has none: the pair loop never looks).
    let bond_chunks: Vec<Option<BondChunk>> = if !bonds.is_empty() {
        bonds.prepare(n, size);
        bonds.chunks(nchunks)
    } else {
        (0..nchunks).map(|_| None).collect()
    };
    let pass = ChunkPass {
        ctx,
        chunks,
        size,
        n,
    };
    let (sums_a, sums_b): (Vec<PassSums>, Vec<PassSums>) = if rayon::current_num_threads() == 1 {
        let mut scratch = SCRATCH.take();
        force.fill(Vec3::zeros());
        torque.fill(Vec3::zeros());
        let mut stiff_all = want_dt.then_some(&mut stiff[..]);
        let (mut sums_a, mut sums_b) = (Vec::with_capacity(nchunks), Vec::with_capacity(nchunks));
        for (c, (((next, roll_next), applied), bond_c)) in nb
            .hist_next
            .iter_mut()
            .zip(nb.roll_next.iter_mut())
            .zip(applied.iter_mut())
            .zip(bond_chunks)
            .enumerate()
        {
            let sink = &mut Sink::Direct {
                force,
                torque,
                stiff: stiff_all.as_deref_mut(),
            };
            let slots = ChunkSlots {
                next,
                roll_next,
                applied,
            };
            sums_a.push(pass.pass_a::<L, ROLL>(c, slots, bond_c, &mut scratch, None, sink));
            let range = c * size..((c + 1) * size).min(n);
            let (fc, tc) = (&mut force[range.clone()], &mut torque[range.clone()]);
            for l in 0..fc.len() {
                fc[l] = scratch.force[l] + fc[l];
                tc[l] = scratch.torque[l] + tc[l];
            }
            let k_sum = stiff_all.as_deref_mut().map(|s| {
                let kc = &mut s[range];
                for (k, own) in kc.iter_mut().zip(&scratch.stiff) {
                    *k = (own.0 + k.0, own.1 + k.1);
                }
                &*kc
            });
            sums_b.push(pass.finish(c, fc, tc, k_sum));
        }
        SCRATCH.set(scratch);
        (sums_a, sums_b)
    } else {
        reactions.0.resize_with(nchunks, Outgoing::default);
        let stiff_slices: Vec<Option<&mut [(Real, Real)]>> = if want_dt {
            stiff.chunks_mut(size).map(Some).collect()
        } else {
            (0..nchunks).map(|_| None).collect()
        };
        let sums_a: Vec<PassSums> = force
            .par_chunks_mut(size)
            .zip(torque.par_chunks_mut(size))
            .zip(
                (nb.hist_next.par_iter_mut().zip(nb.roll_next.par_iter_mut()))
                    .zip(applied.par_iter_mut()),
            )
            .zip(stiff_slices.into_par_iter())
            .zip(bond_chunks.into_par_iter())
            .zip(reactions.0.par_iter_mut())
            .enumerate()
            .map(
                |(c, (((((fc, tc), ((next, roll_next), applied)), stiff_c), bond_c), outgoing))| {
                    let mut scratch = SCRATCH.take();
                    outgoing.clear();
                    let own = Some((fc, tc, stiff_c));
                    let slots = ChunkSlots {
                        next,
                        roll_next,
                        applied,
                    };
                    let sink = &mut Sink::Record(outgoing, want_dt, size);
                    let sums = pass.pass_a::<L, ROLL>(c, slots, bond_c, &mut scratch, own, sink);
                    SCRATCH.set(scratch);
                    sums
                },
            )
            .collect();
        let stiff_chunks: Vec<Option<&[(Real, Real)]>> = if want_dt {
            stiff.chunks(size).map(Some).collect()
        } else {
            (0..nchunks).map(|_| None).collect()
        };
        let sources = &reactions.0;
        let applied = &applied[..];
        let sums_b = force
            .par_chunks_mut(size)
            .zip(torque.par_chunks_mut(size))
            .zip(stiff_chunks.into_par_iter())
            .enumerate()
            .map(|(c, ((fc, tc), stiff_c))| {
                // The scratch sums now collect the reactions from earlier chunks.
                let mut ext = SCRATCH.take();
                ext.zero_sums(fc.len());
                let base = c * size;
                for (s, source) in sources[..c].iter().enumerate() {
                    let (pairs, torques, stiff) = source.for_chunk(c);
                    let (other, applied_s) = (&chunks[s].other, &applied[s]);
                    for (&k, t) in pairs.iter().zip(torques) {
                        let k = k as usize;
                        let l = other[k] as usize - base;
                        // The reaction is minus the applied force: x − f is x + (−f) bit for bit.
                        ext.force[l] -= applied_s[k];
                        ext.torque[l] += t;
                    }
                    for (&k, st) in pairs.iter().zip(stiff) {
                        let l = other[k as usize] as usize - base;
                        ext.stiff[l].0 += st.0;
                        ext.stiff[l].1 += st.1;
                    }
                }
                for l in 0..fc.len() {
                    fc[l] += ext.force[l];
                    tc[l] += ext.torque[l];
                }
                let k_sum = stiff_c.map(|own| {
                    for (k, own) in ext.stiff.iter_mut().zip(own) {
                        *k = (own.0 + k.0, own.1 + k.1);
                    }
                    &ext.stiff[..]
                });
                let sums = pass.finish(c, fc, tc, k_sum);
                SCRATCH.set(ext);
                sums
            })
            .collect();
        (sums_a, sums_b)
    };
    let mut total = PassSums::new(nwalls);
    for a in sums_a {
        total = total.fold(a);
    }
    for b in sums_b {
        total.unbalanced_sum += b.unbalanced_sum;
        total.free_balls += b.free_balls;
        total.dt_crit = total.dt_crit.min(b.dt_crit);
        if total.bad.is_none() {
            total.bad = b.bad;
        }
        if total.rigid_force.len() < b.rigid_force.len() {
            total.rigid_force.resize(b.rigid_force.len(), Vec3::zeros());
            total.rigid_k.resize(b.rigid_force.len(), 0.0);
        }
        for (g, (f, k)) in b.rigid_force.iter().zip(&b.rigid_k).enumerate() {
            total.rigid_force[g] += f;
            total.rigid_k[g] += k;
        }
    }
    total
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

/// What integration reports.
#[derive(Default)]
pub struct IntegrateSums {
    /// Largest ball speed after the step, m/s.
    pub max_speed: Real,
    /// Balls that left through a destroy face: (index, face 0..6), each ball once.
    pub destroyed: Vec<(usize, usize)>,
}

/// The per-ball arrays integration reads and writes, all of one length (the ball count).
pub struct Kinematics<'a> {
    /// Centres, m.
    pub pos: &'a mut [Vec3],
    /// Velocities, m/s.
    pub vel: &'a mut [Vec3],
    /// Spins, rad/s.
    pub spin: &'a mut [Vec3],
    /// Resultant forces, N.
    pub force: &'a [Vec3],
    /// Resultant moments, N·m.
    pub torque: &'a [Vec3],
    /// Masses, kg.
    pub mass: &'a [Real],
    /// Radii, m.
    pub radius: &'a [Real],
    /// Fixity bits.
    pub fixity: &'a [u8],
}

impl<'a> Kinematics<'a> {
    /// The view of every ball.
    pub fn of(b: &'a mut Balls) -> Self {
        Kinematics {
            pos: &mut b.pos,
            vel: &mut b.vel,
            spin: &mut b.spin,
            force: &b.force,
            torque: &b.torque,
            mass: &b.mass,
            radius: &b.radius,
            fixity: &b.fixity,
        }
    }
}

/// Central-difference update of velocities and spins (over `kick`, s: the time between the
/// half steps) and positions (over `dt`, s); domain conditions.
pub fn integrate(balls: Kinematics, domain: &Domain, kick: Real, dt: Real) -> IntegrateSums {
    let Kinematics {
        pos,
        vel,
        spin,
        force,
        torque,
        mass,
        radius,
        fixity,
    } = balls;
    use super::domain::Condition;
    // Most models have no boundary condition on any axis: skip the per-axis checks then.
    let bounded: Vec<usize> = (0..3)
        .filter(|&k| domain.condition[k] != Condition::Open)
        .collect();
    // Any block size gives the same result (a maximum and the destroyed balls in index order):
    // the force pass's, so small models use every thread here too.
    let size = chunk_len(pos.len());
    pos.par_chunks_mut(size)
        .zip(vel.par_chunks_mut(size))
        .zip(spin.par_chunks_mut(size))
        .enumerate()
        .map(|(c, ((pc, vc), wc))| {
            let mut out = IntegrateSums::default();
            let mut max_speed2: Real = 0.0;
            let range = c * size..c * size + pc.len();
            let ball = pc
                .iter_mut()
                .zip(vc.iter_mut())
                .zip(wc.iter_mut())
                .zip(&force[range.clone()])
                .zip(&torque[range.clone()])
                .zip(&mass[range.clone()])
                .zip(&radius[range.clone()])
                .zip(&fixity[range]);
            for (l, (((((((p, v), w), f), t), &m), &r), &fx)) in ball.enumerate() {
                if fx == fix::ALL && *v == Vec3::zeros() {
                    // Fixed and at rest (a fixed face): nothing moves.
                    continue;
                }
                let dt_m = kick / m;
                let dt_i = kick / (0.4 * m * r * r);
                if fx == 0 {
                    *v += f * dt_m;
                    *w += t * dt_i;
                } else {
                    for k in 0..3 {
                        if fx & (fix::VX << k) == 0 {
                            v[k] += f[k] * dt_m;
                        }
                        if fx & (fix::WX << k) == 0 {
                            w[k] += t[k] * dt_i;
                        }
                    }
                }
                *p += *v * dt;
                // A ball leaving through an edge or corner of destroy faces is one produced
                // ball, credited to the face it overshoots most (ties: the first in face order).
                let mut exit: Option<(usize, Real)> = None;
                for &k in &bounded {
                    let (lo, hi) = (domain.lo[k], domain.hi[k]);
                    let x = p[k];
                    if x >= lo && x < hi {
                        continue;
                    }
                    match domain.condition[k] {
                        Condition::Open => {}
                        Condition::Periodic => {
                            let len = hi - lo;
                            let mut y = lo + (x - lo).rem_euclid(len);
                            if y >= hi {
                                y = lo;
                            }
                            p[k] = y;
                        }
                        Condition::Destroy => {
                            let face = if x < lo {
                                Some((2 * k, lo - x))
                            } else if x > hi {
                                Some((2 * k + 1, x - hi))
                            } else {
                                None
                            };
                            if let Some((f, over)) = face {
                                if exit.is_none_or(|(_, best)| over > best) {
                                    exit = Some((f, over));
                                }
                            }
                        }
                        Condition::Stop => {
                            p[k] = x.clamp(lo, hi);
                            v[k] = 0.0;
                        }
                    }
                }
                if let Some((face, _)) = exit {
                    out.destroyed.push((c * size + l, face));
                }
                let speed2 = v.norm_squared();
                if speed2 > max_speed2 {
                    max_speed2 = speed2;
                }
            }
            out.max_speed = max_speed2.sqrt();
            out
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold(IntegrateSums::default(), |mut a, b| {
            a.max_speed = a.max_speed.max(b.max_speed);
            a.destroyed.extend(b.destroyed);
            a
        })
}
