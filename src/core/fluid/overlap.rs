//! Exact volume of a sphere inside an axis-aligned box (closed form, no sampling).
//!
//! Building block: the volume of the unit ball in the "corner" region x ≥ a, y ≥ b, z ≥ c.
//! When the corner (a, b, c) lies inside the ball, the region's boundary is one spherical
//! triangle and three flat faces, so by the divergence theorem
//!
//! ```text
//! V = (S − a·A_x − b·A_y − c·A_z) / 3
//! ```
//!
//! with A_x the area of the flat face on x = a (a quarter-disc cut, closed form) and S the area of
//! the spherical triangle, from Gauss–Bonnet: S = Σ α_v − π − (a φ_x + b φ_y + c φ_z), where α_v
//! are the triangle's interior angles, cos α = a b / √((1−a²)(1−b²)) at the vertex on x = a,
//! y = b, and φ_x is the angle that the arc on the small circle x = a subtends (the small circle
//! x = a has geodesic curvature a / √(1−a²)). Corners outside the ball reduce to fewer
//! constraints by reflection (vol{x ≥ a} = vol(rest) − vol{x ≥ −a} for a < 0).
//!
//! A box is then an inclusion–exclusion over its corners, with reflections for one-sided axes so
//! that small pieces are never differences of large ones.

use crate::core::math::{Real, PI};

/// Marker for "no constraint" on an axis, in units of the radius.
const FREE: Real = -2.0;

/// Unit ball: volume of {z ≥ c}.
#[inline]
pub fn cap(c: Real) -> Real {
    if c <= -1.0 {
        4.0 / 3.0 * PI
    } else if c >= 1.0 {
        0.0
    } else {
        PI * (1.0 - c) * (1.0 - c) * (2.0 + c) / 3.0
    }
}

/// Unit ball: volume of {y ≥ b, z ≥ c}.
pub fn wedge(b: Real, c: Real) -> Real {
    if b >= 1.0 || c >= 1.0 {
        return 0.0;
    }
    if b <= -1.0 {
        return cap(c);
    }
    if c <= -1.0 {
        return cap(b);
    }
    if b * b + c * c >= 1.0 {
        // The edge y = b, z = c misses the ball.
        return if b < 0.0 {
            cap(c) - wedge(-b, c)
        } else if c < 0.0 {
            cap(b) - wedge(b, -c)
        } else {
            0.0
        };
    }
    let (sb, sc) = ((1.0 - b * b).sqrt(), (1.0 - c * c).sqrt());
    // Interior angle at both vertices (±√(1−b²−c²), b, c).
    let alpha = (b * c / (sb * sc)).clamp(-1.0, 1.0).acos();
    // Half the arc on y = b (circle of radius sb in the xz-plane) where z ≥ c, and on z = c where
    // y ≥ b; the same angles give the flat faces' circular segments (`segment`, inlined).
    let half_y = (c / sb).clamp(-1.0, 1.0).acos();
    let half_z = (b / sc).clamp(-1.0, 1.0).acos();
    let chord = (1.0 - b * b - c * c).max(0.0).sqrt();
    let s = 2.0 * alpha - 2.0 * (b * half_y + c * half_z);
    let a_y = sb * sb * half_y - c * chord;
    let a_z = sc * sc * half_z - b * chord;
    ((s - b * a_y - c * a_z) / 3.0).max(0.0)
}

/// Arc angle of the circle of radius `s` (centre 0) inside {y ≥ b, z ≥ c}, b² + c² < s².
#[inline]
fn quarter_arc(s: Real, b: Real, c: Real) -> Real {
    let t2 = (s * s - b * b).max(0.0).sqrt().atan2(b);
    let t1 = c.atan2((s * s - c * c).max(0.0).sqrt());
    t2 - t1
}

/// Area of the disc of radius `s` inside {y ≥ b, z ≥ c}, b² + c² < s² (2D divergence theorem).
#[inline]
fn quarter_area(s: Real, b: Real, c: Real, phi: Real) -> Real {
    0.5 * (s * s * phi
        - b * ((s * s - b * b).max(0.0).sqrt() - c)
        - c * ((s * s - c * c).max(0.0).sqrt() - b))
}

/// Unit ball: volume of {x ≥ a, y ≥ b, z ≥ c}. Arguments ≤ −1 mean "no constraint".
pub fn corner(a: Real, b: Real, c: Real) -> Real {
    if a >= 1.0 || b >= 1.0 || c >= 1.0 {
        return 0.0;
    }
    if a <= -1.0 {
        return wedge(b, c);
    }
    if b <= -1.0 {
        return wedge(a, c);
    }
    if c <= -1.0 {
        return wedge(a, b);
    }
    if a * a + b * b + c * c >= 1.0 {
        return if a < 0.0 {
            wedge(b, c) - corner(-a, b, c)
        } else if b < 0.0 {
            wedge(a, c) - corner(a, -b, c)
        } else if c < 0.0 {
            wedge(a, b) - corner(a, b, -c)
        } else {
            0.0
        };
    }
    let (sa, sb, sc) = (
        (1.0 - a * a).sqrt(),
        (1.0 - b * b).sqrt(),
        (1.0 - c * c).sqrt(),
    );
    let ang = |p: Real, q: Real, sp: Real, sq: Real| (p * q / (sp * sq)).clamp(-1.0, 1.0).acos();
    let (phi_x, phi_y, phi_z) = (
        quarter_arc(sa, b, c),
        quarter_arc(sb, a, c),
        quarter_arc(sc, a, b),
    );
    let s = ang(a, b, sa, sb) + ang(b, c, sb, sc) + ang(a, c, sa, sc)
        - PI
        - (a * phi_x + b * phi_y + c * phi_z);
    let a_x = quarter_area(sa, b, c, phi_x);
    let a_y = quarter_area(sb, a, c, phi_y);
    let a_z = quarter_area(sc, a, b, phi_z);
    ((s - a * a_x - b * a_y - c * a_z) / 3.0).max(0.0)
}

/// One axis of a box relative to the ball centre, in radii: the signed corner arguments and
/// their weights (one term for a one-sided interval, two for a closed one, none if empty).
#[inline]
fn axis_terms(lo: Real, hi: Real) -> ([(Real, Real); 2], usize) {
    if hi <= lo || lo >= 1.0 || hi <= -1.0 {
        return ([(0.0, 0.0); 2], 0);
    }
    match (lo > -1.0, hi < 1.0) {
        (false, false) => ([(FREE, 1.0), (0.0, 0.0)], 1),
        (true, false) => ([(lo, 1.0), (0.0, 0.0)], 1),
        // {x ≤ hi} is {x' ≥ −hi} reflected: exact, no difference of large numbers.
        (false, true) => ([(-hi, 1.0), (0.0, 0.0)], 1),
        (true, true) => {
            // Two-sided: pick the reflection that keeps the subtracted term smaller.
            if lo + hi >= 0.0 {
                ([(lo, 1.0), (hi, -1.0)], 2)
            } else {
                ([(-hi, 1.0), (-lo, -1.0)], 2)
            }
        }
    }
}

/// Volume of the unit ball inside the box `[lo, hi]` (coordinates relative to the centre, in
/// radii; infinite bounds allowed).
pub fn unit_ball_in_box(lo: [Real; 3], hi: [Real; 3]) -> Real {
    let (tx, nx) = axis_terms(lo[0], hi[0]);
    let (ty, ny) = axis_terms(lo[1], hi[1]);
    let (tz, nz) = axis_terms(lo[2], hi[2]);
    let mut v = 0.0;
    for &(a, wa) in &tx[..nx] {
        for &(b, wb) in &ty[..ny] {
            for &(c, wc) in &tz[..nz] {
                v += wa * wb * wc * corner(a, b, c);
            }
        }
    }
    v.max(0.0)
}

/// The pieces of the unit ball cut by one plane on each of `u.len()` (≤ 3) distinct axes, each
/// plane at distance `u_k ∈ [0, 1)` from the centre. Entry `B` (a bit mask over the planes) is the
/// volume on the far side of the planes in `B` and on the centre's side of the others.
///
/// With G(A) = vol{x_k ≥ u_k for k ∈ A} (one corner, wedge or cap each), inclusion–exclusion
/// gives V_B = Σ_{A ⊇ B} (−1)^{|A∖B|} G(A): 2^m closed forms instead of one box each, and every
/// difference subtracts a far-side piece from one at least as large, so small pieces keep their
/// precision.
pub fn plane_pieces(u: &[Real]) -> [Real; 8] {
    let m = u.len();
    debug_assert!(m <= 3);
    let mut g = [0.0; 8];
    for (mask, gm) in g.iter_mut().enumerate().take(1 << m) {
        let mut arg = [FREE; 3];
        for (k, &uk) in u.iter().enumerate() {
            if mask & (1 << k) != 0 {
                arg[k] = uk;
            }
        }
        *gm = corner(arg[0], arg[1], arg[2]);
    }
    let mut v = [0.0; 8];
    for (b, vb) in v.iter_mut().enumerate().take(1 << m) {
        let mut s = 0.0;
        for (a, &ga) in g.iter().enumerate().take(1 << m) {
            if a & b == b {
                s += if (a ^ b).count_ones() % 2 == 0 {
                    ga
                } else {
                    -ga
                };
            }
        }
        *vb = s.max(0.0);
    }
    v
}

/// Volume of the sphere (centre `p`, radius `r`) inside the box `[lo, hi]`, m³.
pub fn sphere_box_volume(p: [Real; 3], r: Real, lo: [Real; 3], hi: [Real; 3]) -> Real {
    let inv = 1.0 / r;
    let l = [
        (lo[0] - p[0]) * inv,
        (lo[1] - p[1]) * inv,
        (lo[2] - p[2]) * inv,
    ];
    let h = [
        (hi[0] - p[0]) * inv,
        (hi[1] - p[1]) * inv,
        (hi[2] - p[2]) * inv,
    ];
    unit_ball_in_box(l, h) * r * r * r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint-rule volume of the unit ball in a box, integrating the exact chord length in z.
    fn numeric(lo: [Real; 3], hi: [Real; 3], n: usize) -> Real {
        let mut v = 0.0;
        let (x0, x1) = (lo[0].max(-1.0), hi[0].min(1.0));
        let (y0, y1) = (lo[1].max(-1.0), hi[1].min(1.0));
        if x1 <= x0 || y1 <= y0 {
            return 0.0;
        }
        let (dx, dy) = ((x1 - x0) / n as Real, (y1 - y0) / n as Real);
        for i in 0..n {
            let x = x0 + (i as Real + 0.5) * dx;
            for j in 0..n {
                let y = y0 + (j as Real + 0.5) * dy;
                let r2 = 1.0 - x * x - y * y;
                if r2 <= 0.0 {
                    continue;
                }
                let h = r2.sqrt();
                let (z0, z1) = (lo[2].max(-h), hi[2].min(h));
                if z1 > z0 {
                    v += (z1 - z0) * dx * dy;
                }
            }
        }
        v
    }

    #[test]
    fn symmetric_pieces() {
        let ball = 4.0 / 3.0 * PI;
        assert!((corner(0.0, 0.0, 0.0) - ball / 8.0).abs() < 1e-14);
        assert!((wedge(0.0, 0.0) - ball / 4.0).abs() < 1e-14);
        assert!((corner(-2.0, 0.0, 0.0) - ball / 4.0).abs() < 1e-14);
        assert!((cap(0.0) - ball / 2.0).abs() < 1e-14);
        // Octants around an off-centre point sum to the ball.
        for &(a, b, c) in &[
            (0.3, -0.2, 0.5),
            (0.7, 0.6, -0.1),
            (-0.9, 0.05, 0.3),
            (0.55, 0.55, 0.55),
        ] {
            let mut s = 0.0;
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        s += corner(sx * a, sy * b, sz * c);
                    }
                }
            }
            assert!(
                (s / ball - 1.0).abs() < 1e-13,
                "octants of ({a},{b},{c}) sum to {s}"
            );
        }
    }

    #[test]
    fn plane_pieces_match_boxes() {
        // Planes at x = 0.3, y = −0.55 (far side below), z = 0.8: each piece against its box.
        let (t, far_up) = ([0.3, -0.55, 0.8], [true, false, true]);
        let u: Vec<Real> = t.iter().map(|x: &Real| x.abs()).collect();
        let v = plane_pieces(&u);
        let mut total = 0.0;
        for (b, &piece) in v.iter().enumerate() {
            let (mut lo, mut hi) = ([-5.0; 3], [5.0; 3]);
            for k in 0..3 {
                let far = b & (1 << k) != 0;
                if far == far_up[k] {
                    lo[k] = t[k];
                } else {
                    hi[k] = t[k];
                }
            }
            let exact = unit_ball_in_box(lo, hi);
            assert!(
                (piece - exact).abs() < 1e-14,
                "piece {b}: {piece} vs box {exact}"
            );
            total += piece;
        }
        assert!((total / (4.0 / 3.0 * PI) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn against_quadrature() {
        let cases = [
            ([0.2, -0.3, 0.1], [5.0, 5.0, 5.0]),
            ([-5.0, 0.4, -0.5], [0.6, 5.0, 0.7]),
            ([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]),
            ([0.6, 0.5, 0.4], [5.0, 5.0, 5.0]),
            ([-0.2, -0.9, 0.3], [0.1, 0.95, 0.8]),
            ([0.1, 0.1, -5.0], [0.2, 0.3, 5.0]),
        ];
        for (lo, hi) in cases {
            let exact = unit_ball_in_box(lo, hi);
            let num = numeric(lo, hi, 1200);
            assert!(
                (exact - num).abs() < 2e-5,
                "box {lo:?} {hi:?}: exact {exact} numeric {num}"
            );
        }
    }
}
