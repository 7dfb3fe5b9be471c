//! One step: forces (parallel, one writer per slot), then servo, then integration.
//!
//! Determinism: each ball's force is summed by one thread in a fixed order (its owned pairs,
//! then its foreign pairs), every pair's history is written only by its owner, and the
//! reductions over balls (wall forces, statistics) are per fixed-size chunk, folded in chunk
//! order. Nothing depends on the number of threads.

use super::balls::fix;
use super::contact::{evaluate, normal_force, ContactLaw, ContactOut, PairParams};
use super::detect::{Neighbors, CHUNK, WALL_BIT};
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
}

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
        self
    }
}

#[inline(always)]
fn separation(ctx: &ForceCtx, a: usize, b: usize) -> Vec3 {
    if ctx.periodic.iter().any(|p| p.is_some()) {
        ctx.domain.separation(&ctx.pos_at(a), &ctx.pos_at(b), &ctx.periodic)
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
    let n = if dist > 1e-12 * sum { d / dist } else { Vec3::z() };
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

/// Geometry and force of a ball–ball pair in canonical order (a = owner, lower index).
/// Returns the force on a and the torques on a and b; updates `h`. `None`: not touching.
#[inline(always)]
fn ball_pair<L: ContactLaw>(
    ctx: &ForceCtx,
    a: usize,
    b: usize,
    h: &mut Vec3,
) -> Option<(ContactOut, Vec3, Vec3)> {
    let d = separation(ctx, a, b);
    let (ra, rb) = (ctx.radius_at(a), ctx.radius_at(b));
    let sum = ra + rb;
    let dist2 = d.norm_squared();
    if dist2 >= sum * sum {
        *h = Vec3::zeros();
        return None;
    }
    let (n, un, la, lb) = geometry(d, dist2, ra, rb);
    let dv = ctx.vel_at(a) - ctx.vel_at(b);
    let vrel = dv - ctx.spin_at(a).cross(&n) * la - ctx.spin_at(b).cross(&n) * lb;
    let (p, r_eff, m_eff) = pair_params(ctx, a, b);
    let out = evaluate::<L>(p, un, r_eff, m_eff, &n, &vrel, dv.dot(&n), h, ctx.dt);
    let nxf = n.cross(&out.force);
    Some((out, nxf * (-la), nxf * (-lb)))
}

/// Ball–wall contact: force and torque on the ball; updates `h`.
#[inline(always)]
fn wall_pair<L: ContactLaw>(
    ctx: &ForceCtx,
    i: usize,
    w: usize,
    h: &mut Vec3,
) -> Option<(ContactOut, Vec3)> {
    let wall = &ctx.walls[w];
    let r = ctx.radius_at(i);
    let x = ctx.pos_at(i);
    let Some((_q, n, dist)) = wall.closest(&x, r) else {
        *h = Vec3::zeros();
        return None;
    };
    let un = r - dist;
    let lever = r - 0.5 * un;
    let c = x - n * lever;
    let dv = ctx.vel_at(i) - wall.velocity_at(&c);
    let vrel = dv - ctx.spin_at(i).cross(&n) * lever;
    let p = &ctx.wall_table[ctx.group_at(i) as usize * ctx.walls.len() + w];
    let out = evaluate::<L>(p, un, r, ctx.mass_at(i), &n, &vrel, dv.dot(&n), h, ctx.dt);
    Some((out, n.cross(&out.force) * (-lever)))
}

/// The force pass over all balls. Writes `force`, `torque` and the next history; returns sums.
///
/// Pass A: each ball evaluates the contacts it owns (the contact law runs once per contact),
/// writing the pair's new history and normal force. Pass B: each ball adds the reactions of
/// the pairs it belongs to as the non-owner, from what pass A wrote (only the geometry is
/// recomputed, with exactly the owner's operations, so the two sides are equal and opposite
/// to the bit), then damping and the step check. With a shear dashpot the tangential force
/// differs from the stored history, and pass B evaluates the law again instead.
pub fn force_pass<L: ContactLaw>(
    ctx: &ForceCtx,
    nb: &mut Neighbors,
    force: &mut [Vec3],
    torque: &mut [Vec3],
    want_dt: bool,
) -> PassSums {
    ctx.check_lengths(force.len());
    let nwalls = ctx.walls.len();
    let shear_dashpot = ctx.pair_table.iter().any(|p| p.beta_s > 0.0);
    let chunks = &nb.chunks;
    // Per-ball stiffness sums of pass A, kept for pass B's timestep estimate.
    let mut stiff: Vec<(Real, Real)> = if want_dt { vec![(0.0, 0.0); force.len()] } else { Vec::new() };
    let nchunks = force.len().div_ceil(CHUNK);
    let stiff_slices: Vec<Option<&mut [(Real, Real)]>> = if want_dt {
        stiff.chunks_mut(CHUNK).map(Some).collect()
    } else {
        (0..nchunks).map(|_| None).collect()
    };
    let sums_a = force
        .par_chunks_mut(CHUNK)
        .zip(torque.par_chunks_mut(CHUNK))
        .zip(nb.hist_next.par_iter_mut())
        .zip(nb.touching.par_iter_mut())
        .zip(stiff_slices.into_par_iter())
        .enumerate()
        .map(|(c, ((((fc, tc), next), touch), mut stiff_c))| {
            touch.iter_mut().for_each(|w| *w = 0);
            let mut sums = PassSums::new(nwalls);
            let chunk = &chunks[c];
            for l in 0..fc.len() {
                let i = c * CHUNK + l;
                let m = ctx.mass_at(i);
                let mut f = ctx.gravity * m;
                if let Some(applied) = ctx.applied.get(i) {
                    f += applied;
                }
                if let Some(fl) = ctx.fluid {
                    f += fl[i];
                }
                let mut t = Vec3::zeros();
                let (mut k_n, mut k_t) = (0.0, 0.0);
                for k in chunk.range(l) {
                    let o = chunk.other[k];
                    let mut h = chunk.hist[k];
                    let out = if o & WALL_BIT != 0 {
                        let w = (o & !WALL_BIT) as usize;
                        wall_pair::<L>(ctx, i, w, &mut h).map(|(out, ti)| {
                            sums.wall_force[w] -= out.force;
                            sums.wall_k[w] += out.kn;
                            sums.wall_count[w] += 1;
                            t += ti;
                            out
                        })
                    } else {
                        ball_pair::<L>(ctx, i, o as usize, &mut h).map(|(out, ta, _)| {
                            t += ta;
                            out
                        })
                    };
                    if let Some(out) = out {
                        touch[k / 64] |= 1 << (k % 64);
                        f += out.force;
                        k_n += out.kn;
                        k_t += out.kt;
                        let mag = out.force.norm();
                        sums.contact_force_sum += mag;
                        sums.contact_force_max = sums.contact_force_max.max(mag);
                        sums.contacts += 1;
                    }
                    next[k] = h;
                }
                if let Some(sc) = stiff_c.as_deref_mut() {
                    sc[l] = (k_n, k_t);
                }
                fc[l] = f;
                tc[l] = t;
            }
            sums
        })
        .collect::<Vec<_>>();
    let (next_all, touching) = (&nb.hist_next, &nb.touching);
    let (foreign_off, foreign) = (&nb.foreign_off, &nb.foreign);
    let stiff = &stiff;
    let sums_b = force
        .par_chunks_mut(CHUNK)
        .zip(torque.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (fc, tc))| {
            let mut sums = PassSums::new(0);
            for l in 0..fc.len() {
                let i = c * CHUNK + l;
                let m = ctx.mass_at(i);
                let mut f = fc[l];
                let mut t = tc[l];
                let (mut k_n, mut k_t) = if want_dt { stiff[i] } else { (0.0, 0.0) };
                let fr = foreign_off[i] as usize..foreign_off[i + 1] as usize;
                for &(owner, k) in &foreign[fr] {
                    let a = owner as usize;
                    let (ca, k) = (a / CHUNK, k as usize);
                    if shear_dashpot {
                        let mut h = chunks[ca].hist[k];
                        if let Some((out, _, tb)) = ball_pair::<L>(ctx, a, i, &mut h) {
                            f -= out.force;
                            t += tb;
                            k_n += out.kn;
                            k_t += out.kt;
                        }
                        continue;
                    }
                    // The owner's new history is this pair's tangential force (no shear
                    // dashpot); the normal force is recomputed with the owner's operations.
                    if touching[ca][k / 64] & (1 << (k % 64)) == 0 {
                        continue;
                    }
                    let ft = next_all[ca][k];
                    let d = separation(ctx, a, i);
                    let (n, un, _la, lb) = geometry(d, d.norm_squared(), ctx.radius_at(a), ctx.radius_at(i));
                    let (p, r_eff, m_eff) = pair_params(ctx, a, i);
                    let vn = (ctx.vel_at(a) - ctx.vel_at(i)).dot(&n);
                    let (fn_total, kn) = normal_force::<L>(p, un, r_eff, m_eff, vn);
                    let fa = n * fn_total + ft;
                    f -= fa;
                    t += n.cross(&fa) * (-lb);
                    if want_dt {
                        k_n += kn;
                        k_t += L::shear_stiffness(p, un, r_eff, fn_total, ft.norm());
                    }
                }
                let fixity = ctx.fixity[i];
                let v = ctx.vel_at(i);
                let w = ctx.spin_at(i);
                if fixity & fix::VEL != fix::VEL {
                    sums.unbalanced_sum += f.norm();
                    sums.free_balls += 1;
                }
                // Global viscous damping (mass proportional), then PFC local damping:
                // each component reduced by α |F_k| sign(v_k).
                if ctx.viscous > 0.0 {
                    f -= v * (ctx.viscous * m);
                }
                let alpha = ctx.damp[i];
                if alpha > 0.0 {
                    for k in 0..3 {
                        f[k] -= alpha * f[k].abs() * sign(v[k]);
                        t[k] -= alpha * t[k].abs() * sign(w[k]);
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
                                ctx.radius_at(i)
                            ),
                        ));
                    }
                }
                if want_dt {
                    let k_ref = ctx.k_ref[ctx.group_at(i) as usize];
                    let kt = k_n.max(k_ref);
                    let inertia = 0.4 * m * ctx.radius_at(i) * ctx.radius_at(i);
                    let mut dt = (m / kt).sqrt();
                    if k_t > 0.0 {
                        dt = dt.min((inertia / (k_t * ctx.radius_at(i) * ctx.radius_at(i))).sqrt());
                    }
                    sums.dt_crit = sums.dt_crit.min(dt);
                }
                fc[l] = f;
                tc[l] = t;
            }
            sums
        })
        .collect::<Vec<_>>();
    let mut total = sums_a.into_iter().fold(PassSums::new(nwalls), PassSums::fold);
    for b in sums_b {
        total.unbalanced_sum += b.unbalanced_sum;
        total.free_balls += b.free_balls;
        total.dt_crit = total.dt_crit.min(b.dt_crit);
        if total.bad.is_none() {
            total.bad = b.bad;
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
    /// Balls that left through a destroy face: (index, face 0..6).
    pub destroyed: Vec<(usize, usize)>,
}

/// Central-difference update of velocities, spins and positions; domain conditions.
#[allow(clippy::too_many_arguments)]
pub fn integrate(
    pos: &mut [Vec3],
    vel: &mut [Vec3],
    spin: &mut [Vec3],
    force: &[Vec3],
    torque: &[Vec3],
    mass: &[Real],
    radius: &[Real],
    fixity: &[u8],
    domain: &Domain,
    dt: Real,
) -> IntegrateSums {
    use super::domain::Condition;
    // Most models have no boundary condition on any axis: skip the per-axis checks then.
    let bounded: Vec<usize> = (0..3).filter(|&k| domain.condition[k] != Condition::Open).collect();
    pos.par_chunks_mut(CHUNK)
        .zip(vel.par_chunks_mut(CHUNK))
        .zip(spin.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, ((pc, vc), wc))| {
            let mut out = IntegrateSums::default();
            let mut max_speed2: Real = 0.0;
            for l in 0..pc.len() {
                let i = c * CHUNK + l;
                let fx = fixity[i];
                let m = mass[i];
                let r = radius[i];
                let dt_m = dt / m;
                let dt_i = dt / (0.4 * m * r * r);
                if fx == 0 {
                    vc[l] += force[i] * dt_m;
                    wc[l] += torque[i] * dt_i;
                } else {
                    for k in 0..3 {
                        if fx & (fix::VX << k) == 0 {
                            vc[l][k] += force[i][k] * dt_m;
                        }
                        if fx & (fix::WX << k) == 0 {
                            wc[l][k] += torque[i][k] * dt_i;
                        }
                    }
                }
                pc[l] += vc[l] * dt;
                for &k in &bounded {
                    let (lo, hi) = (domain.lo[k], domain.hi[k]);
                    let x = pc[l][k];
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
                            pc[l][k] = y;
                        }
                        Condition::Destroy => {
                            if x < lo {
                                out.destroyed.push((i, 2 * k));
                            } else if x > hi {
                                out.destroyed.push((i, 2 * k + 1));
                            }
                        }
                        Condition::Stop => {
                            pc[l][k] = x.clamp(lo, hi);
                            vc[l][k] = 0.0;
                        }
                    }
                }
                max_speed2 = max_speed2.max(vc[l].norm_squared());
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
