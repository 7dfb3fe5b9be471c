//! The one place that names the vector crate: the rest of ballast says `Real` and `Vec3`.

/// Floating-point type of every physical quantity.
pub type Real = f64;
/// A 3-vector (position in m, velocity in m/s, force in N, ...).
pub type Vec3 = nalgebra::Vector3<Real>;

/// π.
pub const PI: Real = std::f64::consts::PI;

/// `Vec3::new` without naming nalgebra.
#[inline]
pub fn vec3(x: Real, y: Real, z: Real) -> Vec3 {
    Vec3::new(x, y, z)
}

/// True when every component is finite.
#[inline]
pub fn finite(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// Cube root, within 1 ulp of the exact value (FreeBSD's and musl's `cbrt`: a 5-bit first
/// guess from the exponent, a polynomial to 23 bits, one Newton step). Pure arithmetic, so as
/// deterministic as `f64::cbrt`, at a fraction of the cost of the correctly rounded libm
/// routine, which the Hertz–Mindlin tangential stiffness would call once per contact.
#[inline]
pub fn cbrt(x: Real) -> Real {
    // (1023 - 1023/3 - 0.03306235651) 2^20, and the same less 54/3 for subnormals.
    const B1: u32 = 715_094_163;
    const B2: u32 = 696_219_795;
    // |1/cbrt(x) - p(x)| < 2^-23.5.
    const P0: Real = 1.875_951_824_271_77;
    const P1: Real = -1.884_979_795_433_771_7;
    const P2: Real = 1.621_429_720_105_354_5;
    const P3: Real = -0.758_397_934_778_766;
    const P4: Real = 0.145_996_192_886_612_45;
    let mut bits = x.to_bits();
    let mut hx = (bits >> 32) as u32 & 0x7fff_ffff;
    if hx >= 0x7ff0_0000 {
        return x + x; // NaN, infinity
    }
    if hx < 0x0010_0000 {
        // Zero or subnormal: scale by 2^54 first.
        bits = (x * f64::from_bits(0x4350_0000_0000_0000)).to_bits();
        hx = (bits >> 32) as u32 & 0x7fff_ffff;
        if hx == 0 {
            return x;
        }
        hx = hx / 3 + B2;
    } else {
        hx = hx / 3 + B1;
    }
    bits &= 1 << 63;
    bits |= (hx as u64) << 32;
    let mut t = f64::from_bits(bits);
    let r = (t * t) * (t / x);
    t *= (P0 + r * (P1 + r * P2)) + ((r * r) * r) * (P3 + r * P4);
    // Round t to 23 bits, away from zero, so that t * t is exact.
    t = f64::from_bits((t.to_bits() + 0x8000_0000) & 0xffff_ffff_c000_0000);
    let s = t * t;
    let r = x / s;
    let w = t + t;
    let r = (r - t) / (w + r);
    t + t * r
}

/// Rotate `v` by the rotation vector `theta` (axis times angle, rad), Rodrigues' formula.
pub fn rotate(v: &Vec3, theta: &Vec3) -> Vec3 {
    let angle = theta.norm();
    if angle < 1e-300 {
        return *v;
    }
    let k = theta / angle;
    let (s, c) = angle.sin_cos();
    v * c + k.cross(v) * s + k * (k.dot(v) * (1.0 - c))
}

/// A unit quaternion (orientation of a rigid body, body frame → world frame).
pub type Quat = nalgebra::UnitQuaternion<Real>;
/// A 3×3 matrix (inertia tensors, kg·m²).
pub type Mat3 = nalgebra::Matrix3<Real>;

/// A number as users read it: formats like the `Real` inside (`{}`, `{:e}`, with width and
/// precision) except that −0 prints as 0, so a listing, a CSV cell or a vector never shows a
/// sign that carries no information.
#[derive(Clone, Copy, Debug)]
pub struct Shown(pub Real);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // x + 0 is +0 for x = −0 and x itself otherwise (NaN and infinities included).
        std::fmt::Display::fmt(&(self.0 + 0.0), f)
    }
}

impl std::fmt::LowerExp for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::LowerExp::fmt(&(self.0 + 0.0), f)
    }
}
