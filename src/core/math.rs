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
