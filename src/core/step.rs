//! One step: forces (parallel, one writer per slot), then servo, then integration.
//!
//! Determinism: each ball's force is summed by one thread in a fixed order (its owned pairs,
//! then its foreign pairs), every pair's history is written only by its owner, and the
//! reductions over balls (wall forces, statistics) are per fixed-size chunk, folded in chunk
//! order. Nothing depends on the number of threads.

use super::balls::fix;
use super::contact::{evaluate, ContactLaw, ContactOut, PairParams};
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
    /// Applied forces, N.
    pub applied: &'a [Vec3],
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

/// Geometry and force of a ball–ball pair in canonical order (a = owner, lower index).
/// Returns the force on a and the torques on a and b; updates `h`. `None`: not touching.
#[inline(always)]
fn ball_pair<L: ContactLaw>(
    ctx: &ForceCtx,
    a: usize,
    b: usize,
    h: &mut Vec3,
) -> Option<(ContactOut, Vec3, Vec3)> {
    let d = if ctx.periodic.iter().any(|p| p.is_some()) {
        ctx.domain.separation(&ctx.pos[a], &ctx.pos[b], &ctx.periodic)
    } else {
        ctx.pos[a] - ctx.pos[b]
    };
    let (ra, rb) = (ctx.radius[a], ctx.radius[b]);
    let sum = ra + rb;
    let dist2 = d.norm_squared();
    if dist2 >= sum * sum {
        *h = Vec3::zeros();
        return None;
    }
    let dist = dist2.sqrt();
    // Coincident centres: any fixed direction keeps the step finite and deterministic.
    let n = if dist > 1e-12 * sum { d / dist } else { Vec3::z() };
    let un = sum - dist;
    let (la, lb) = (ra - 0.5 * un, rb - 0.5 * un);
    let vrel = (ctx.vel[a] - ctx.spin[a].cross(&n) * la) - (ctx.vel[b] + ctx.spin[b].cross(&n) * lb);
    let r_eff = ra * rb / sum;
    let (ma, mb) = (ctx.mass[a], ctx.mass[b]);
    let m_eff = ma * mb / (ma + mb);
    let p = &ctx.pair_table[ctx.group[a] as usize * ctx.groups + ctx.group[b] as usize];
    let out = evaluate::<L>(p, un, r_eff, m_eff, &n, &vrel, h, ctx.dt);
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
    let r = ctx.radius[i];
    let x = ctx.pos[i];
    let Some((_q, n, dist)) = wall.closest(&x, r) else {
        *h = Vec3::zeros();
        return None;
    };
    let un = r - dist;
    let lever = r - 0.5 * un;
    let c = x - n * lever;
    let vrel = (ctx.vel[i] - ctx.spin[i].cross(&n) * lever) - wall.velocity_at(&c);
    let p = &ctx.wall_table[ctx.group[i] as usize * ctx.walls.len() + w];
    let out = evaluate::<L>(p, un, r, ctx.mass[i], &n, &vrel, h, ctx.dt);
    Some((out, n.cross(&out.force) * (-lever)))
}

/// The force pass over all balls. Writes `force`, `torque` and the next history; returns sums.
pub fn force_pass<L: ContactLaw>(
    ctx: &ForceCtx,
    nb: &mut Neighbors,
    force: &mut [Vec3],
    torque: &mut [Vec3],
    want_dt: bool,
) -> PassSums {
    let nwalls = ctx.walls.len();
    let chunks = &nb.chunks;
    let foreign_off = &nb.foreign_off;
    let foreign = &nb.foreign;
    force
        .par_chunks_mut(CHUNK)
        .zip(torque.par_chunks_mut(CHUNK))
        .zip(nb.hist_next.par_iter_mut())
        .enumerate()
        .map(|(c, ((fc, tc), next))| {
            let mut sums = PassSums::new(nwalls);
            let chunk = &chunks[c];
            for l in 0..fc.len() {
                let i = c * CHUNK + l;
                let m = ctx.mass[i];
                let mut f = ctx.gravity * m + ctx.applied[i];
                let mut t = Vec3::zeros();
                let (mut k_n, mut k_t) = (0.0, 0.0);
                for k in chunk.range(l) {
                    let o = chunk.other[k];
                    let mut h = chunk.hist[k];
                    if o & WALL_BIT != 0 {
                        let w = (o & !WALL_BIT) as usize;
                        if let Some((out, ti)) = wall_pair::<L>(ctx, i, w, &mut h) {
                            f += out.force;
                            t += ti;
                            k_n += out.kn;
                            k_t += out.kt;
                            sums.wall_force[w] -= out.force;
                            sums.wall_k[w] += out.kn;
                            sums.wall_count[w] += 1;
                            let mag = out.force.norm();
                            sums.contact_force_sum += mag;
                            sums.contact_force_max = sums.contact_force_max.max(mag);
                            sums.contacts += 1;
                        }
                    } else if let Some((out, ta, _)) = ball_pair::<L>(ctx, i, o as usize, &mut h) {
                        f += out.force;
                        t += ta;
                        k_n += out.kn;
                        k_t += out.kt;
                        let mag = out.force.norm();
                        sums.contact_force_sum += mag;
                        sums.contact_force_max = sums.contact_force_max.max(mag);
                        sums.contacts += 1;
                    }
                    next[k] = h;
                }
                let fr = foreign_off[i] as usize..foreign_off[i + 1] as usize;
                for &(owner, k) in &foreign[fr] {
                    let a = owner as usize;
                    let mut h = chunks[a / CHUNK].hist[k as usize];
                    if let Some((out, _, tb)) = ball_pair::<L>(ctx, a, i, &mut h) {
                        f -= out.force;
                        t += tb;
                        k_n += out.kn;
                        k_t += out.kt;
                    }
                }
                let fixity = ctx.fixity[i];
                let v = ctx.vel[i];
                let w = ctx.spin[i];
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
                    if !finite(&f) || !finite(&t) {
                        sums.bad = Some((i, "non-finite force or moment".into()));
                    } else if v_new.norm() * ctx.dt > ctx.radius[i] {
                        sums.bad = Some((
                            i,
                            format!(
                                "would move {:.3e} m in one step, more than its radius {:.3e} m",
                                v_new.norm() * ctx.dt,
                                ctx.radius[i]
                            ),
                        ));
                    }
                }
                if want_dt {
                    let k_ref = ctx.k_ref[ctx.group[i] as usize];
                    let kt = k_n.max(k_ref);
                    let inertia = 0.4 * m * ctx.radius[i] * ctx.radius[i];
                    let mut dt = (m / kt).sqrt();
                    if k_t > 0.0 {
                        dt = dt.min((inertia / (k_t * ctx.radius[i] * ctx.radius[i])).sqrt());
                    }
                    sums.dt_crit = sums.dt_crit.min(dt);
                }
                fc[l] = f;
                tc[l] = t;
            }
            sums
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold(PassSums::new(nwalls), PassSums::fold)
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
