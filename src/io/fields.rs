//! Per-ball fields derived for output: mean stress, speed, coordination, displacement.
//!
//! The mean stress is the trace of the measurement module's per-ball stress tensor
//! ([`crate::core::measure::ball_stresses`]), so pictures, VTK, HDF5 and Rhai's `b.stress`
//! agree.

use crate::core::measure::mean_stress as trace_mean;
use crate::core::world::ball_stresses;
use crate::core::world::ContactInfo;
use crate::core::{Real, Vec3, World};

/// Mean stress of each ball (dense index order), Pa, compression positive:
///
/// σ̄ = tr σ_b / 3,  σ_b,ij = −(1/V) Σ_c (x_c − x_b)_i F_c,j
///
/// with V = 4/3 π R³ the ball's volume, x_c the contact points and F_c the contact forces on
/// the ball; for normal forces F_n at distance l from the centre it is Σ l F_n / (3V).
pub fn mean_stress(world: &World) -> Vec<Real> {
    ball_stress_with(world, &world.contacts())
}

/// [`mean_stress`] from contacts already listed by [`World::contacts`], Pa.
pub fn ball_stress_with(world: &World, contacts: &[ContactInfo]) -> Vec<Real> {
    ball_stresses(world, contacts)
        .iter()
        .map(trace_mean)
        .collect()
}

/// Speed of each ball, m/s.
pub fn speed(world: &World) -> Vec<Real> {
    world.balls().vel.iter().map(|v| v.norm()).collect()
}

/// Coordination number of each ball: its touching contacts, with balls and walls.
pub fn coordination(world: &World) -> Vec<u32> {
    let mut n = vec![0u32; world.balls().len()];
    for c in world.contacts() {
        n[c.ball1] += 1;
        if let crate::core::world::Other::Ball(j) = c.other {
            n[j] += 1;
        }
    }
    n
}

/// Displacement magnitude of each ball from a reference (ball id, position); balls absent
/// from the reference get 0. m.
///
/// Positions wrap at periodic faces, so along a periodic axis the displacement is the minimum
/// image of the position change (the one the contacts use): a ball that crossed the boundary
/// by a few µm shows those µm, not the box length. It needs no per-ball state; the cost is
/// that a displacement of more than half the period along that axis is folded back.
pub fn displacement(world: &World, reference: &[(u32, [f64; 3])]) -> Vec<Real> {
    let b = world.balls();
    let periodic = world.domain().periodic_lengths();
    let mut out = vec![0.0; b.len()];
    for &(id, p) in reference {
        if let Some(i) = b.index(id) {
            out[i] = world
                .domain()
                .separation(&b.pos[i], &Vec3::new(p[0], p[1], p[2]), &periodic)
                .norm();
        }
    }
    out
}

/// The current positions as a reference for [`displacement`].
pub fn reference_positions(world: &World) -> Vec<(u32, [f64; 3])> {
    let b = world.balls();
    (0..b.len())
        .map(|i| (b.id[i], [b.pos[i].x, b.pos[i].y, b.pos[i].z]))
        .collect()
}

/// The box walls are drawn in: the domain when bounded, else the balls' bounding box grown by
/// the largest radius (and by 10 %), m. `None` when there is nothing to bound.
pub fn scene_box(world: &World) -> Option<(Vec3, Vec3)> {
    if world.domain().bounded {
        return Some((world.domain().lo, world.domain().hi));
    }
    let b = world.balls();
    if b.is_empty() {
        return None;
    }
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    let mut rmax: Real = 0.0;
    for i in 0..b.len() {
        lo = lo.inf(&b.pos[i]);
        hi = hi.sup(&b.pos[i]);
        rmax = rmax.max(b.radius[i]);
    }
    let pad = Vec3::repeat(rmax) + (hi - lo) * 0.05;
    Some((lo - pad, hi + pad))
}

/// The outline of wall `w` as a closed polygon (corners in order), m: a rectangle's corners,
/// or an infinite plane clipped to [`scene_box`] (a 1 m square about its point when the plane
/// misses the box or there is no box).
pub fn wall_outline(world: &World, w: usize) -> Vec<Vec3> {
    use crate::core::WallShape;
    let wall = &world.walls()[w];
    let n = wall.normal;
    match &wall.shape {
        WallShape::Rect {
            u,
            v,
            half_u,
            half_v,
        } => {
            let (a, b) = (u * *half_u, v * *half_v);
            vec![
                wall.point - a - b,
                wall.point + a - b,
                wall.point + a + b,
                wall.point - a + b,
            ]
        }
        WallShape::Plane => {
            let (eu, ev) = plane_basis(&n);
            let square = |half: Real| {
                let (a, b) = (eu * half, ev * half);
                vec![
                    wall.point - a - b,
                    wall.point + a - b,
                    wall.point + a + b,
                    wall.point - a + b,
                ]
            };
            let Some((lo, hi)) = scene_box(world) else {
                return square(0.5);
            };
            // Intersections of the plane with the 12 box edges.
            let corner = |k: usize| {
                Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            };
            let mut pts: Vec<Vec3> = Vec::new();
            for a in 0..8usize {
                for bit in [1usize, 2, 4] {
                    if a & bit != 0 {
                        continue;
                    }
                    let (p, q) = (corner(a), corner(a | bit));
                    let (dp, dq) = ((p - wall.point).dot(&n), (q - wall.point).dot(&n));
                    if (dp <= 0.0 && dq >= 0.0) || (dp >= 0.0 && dq <= 0.0) {
                        let t = if (dq - dp).abs() > 0.0 {
                            dp / (dp - dq)
                        } else {
                            0.0
                        };
                        let x = p + (q - p) * t;
                        if !pts
                            .iter()
                            .any(|y| (y - x).norm() <= 1e-12 * (hi - lo).norm())
                        {
                            pts.push(x);
                        }
                    }
                }
            }
            if pts.len() < 3 {
                return square(0.5 * (hi - lo).norm());
            }
            let c = pts.iter().fold(Vec3::zeros(), |s, p| s + p) / pts.len() as Real;
            pts.sort_by(|p, q| {
                let ap = (p - c).dot(&ev).atan2((p - c).dot(&eu));
                let aq = (q - c).dot(&ev).atan2((q - c).dot(&eu));
                ap.total_cmp(&aq)
            });
            pts
        }
    }
}

/// Two unit vectors completing `n` to a right-handed orthonormal basis.
pub fn plane_basis(n: &Vec3) -> (Vec3, Vec3) {
    let a = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let u = n.cross(&a).normalize();
    let v = n.cross(&u);
    (u, v)
}
