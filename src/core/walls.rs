//! Planar walls: infinite half-space planes and finite rectangles, named, moved kinematically.

use super::contact::Material;
use super::error::{non_negative, positive, CoreResult};
use super::math::{rotate, Real, Vec3};
use serde::{Deserialize, Serialize};

/// The shape of a wall.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub enum WallShape {
    /// An infinite plane through `point` with unit `normal`. It acts as a half-space boundary:
    /// balls on the normal side whose centre is closer than their radius are pushed along the
    /// normal; balls whose centre lies more than one radius behind it are not touched.
    Plane,
    /// A finite rectangle centred at `point`, unit `normal`, in-plane unit axes `u`, `v` and
    /// half-extents (m). Two-sided: a ball touches it from either side and at its edges.
    Rect {
        /// First in-plane unit axis.
        u: Vec3,
        /// Second in-plane unit axis (normal × u).
        v: Vec3,
        /// Half-length along `u`, m.
        half_u: Real,
        /// Half-length along `v`, m.
        half_v: Real,
    },
}

/// A wall. Its contacts mix the ball's material with the wall's own `material`; when that is
/// `None` the wall is rigid and the ball's material alone sets the elastic properties.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Wall {
    /// Unique name.
    pub name: String,
    /// Shape.
    pub shape: WallShape,
    /// A point of the plane (the centre, for a rectangle), m.
    pub point: Vec3,
    /// Unit normal.
    pub normal: Vec3,
    /// Translational velocity, m/s.
    pub vel: Vec3,
    /// Angular velocity about `point`, rad/s.
    pub spin: Vec3,
    /// Elastic properties, or `None` for a rigid wall.
    pub material: Option<Material>,
    /// Friction coefficient of the wall surface (`None`: the ball's).
    pub friction: Option<Real>,
    /// Force exerted by the balls on the wall in the last force pass, N.
    pub force: Vec3,
    /// Sum of the normal stiffnesses of the wall's contacts in the last pass, N/m.
    pub stiffness_sum: Real,
    /// Number of ball contacts in the last pass.
    pub contact_count: u32,
    /// Loaded area used for stress, m² (`None`: computed from the domain or the rectangle).
    pub area: Option<Real>,
    /// Servo control, if active.
    pub servo: Option<Servo>,
}

/// Servo control of a wall (docs/physics.md §7.2). Each step, after the force pass, the wall's velocity
/// component along its normal n (which points into the pack) is set to
/// v_n = G (σ_target − σ_measured), G = α A / (k_n,total Δt), |v_n| ≤ `velocity_max`:
/// v_n > 0 advances the wall into the pack while the pack pushes back less than the target,
/// v_n < 0 retreats. σ_measured = (normal force of the balls on the wall) / A, compression
/// positive; k_n,total the summed normal stiffness of the wall's contacts in that pass. With no
/// contact the wall approaches at `velocity_max`. A force target works the same with A = 1.
/// A tangential wall velocity set by the user is kept.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Servo {
    /// Target: stress (Pa) or force (N).
    pub target: ServoTarget,
    /// Relaxation factor α (0.5 by default), dimensionless.
    pub gain: Real,
    /// Speed cap, m/s.
    pub velocity_max: Real,
}

impl Servo {
    /// The target, Pa or N.
    pub fn target_value(&self) -> Real {
        match self.target {
            ServoTarget::Stress(s) => s,
            ServoTarget::Force(f) => f,
        }
    }

    /// The servo law shared by walls and rigid groups of balls: the speed (m/s) along the
    /// controlled direction, v = G (target − measured), G = α A / (k_n,total Δt), capped at
    /// `velocity_max`; with no contact stiffness, the cap towards the target (zero when met).
    /// `measured` is in the target's unit (Pa or N), `area` the loaded area (m², 1 for a
    /// force target), `stiffness_sum` the summed normal stiffness of the contacts (N/m).
    pub fn speed(&self, measured: Real, area: Real, stiffness_sum: Real, dt: Real) -> Real {
        let target = self.target_value();
        if stiffness_sum > 0.0 && dt > 0.0 {
            let gain = self.gain * area / (stiffness_sum * dt);
            (gain * (target - measured)).clamp(-self.velocity_max, self.velocity_max)
        } else if target > measured {
            // No contact: approach at the cap (a zero target with no load stays put).
            self.velocity_max
        } else if target < measured {
            -self.velocity_max
        } else {
            0.0
        }
    }
}

/// What a servo holds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub enum ServoTarget {
    /// Normal stress on the wall, Pa (compression positive).
    Stress(Real),
    /// Normal force on the wall, N (compression positive).
    Force(Real),
}

impl Wall {
    /// A wall at rest with no contacts.
    pub fn new(name: &str, shape: WallShape, point: Vec3, normal: Vec3) -> Self {
        Wall {
            name: name.to_string(),
            shape,
            point,
            normal: normal.normalize(),
            vel: Vec3::zeros(),
            spin: Vec3::zeros(),
            material: None,
            friction: None,
            force: Vec3::zeros(),
            stiffness_sum: 0.0,
            contact_count: 0,
            area: None,
            servo: None,
        }
    }

    /// Closest point of the wall to `x` and the unit normal pointing from that point towards
    /// `x`, with the distance; `None` when the wall cannot touch a ball of radius `reach` at `x`.
    #[inline]
    pub fn closest(&self, x: &Vec3, reach: Real) -> Option<(Vec3, Vec3, Real)> {
        let rel = x - self.point;
        let h = rel.dot(&self.normal);
        match &self.shape {
            WallShape::Plane => {
                if h < reach && h > -reach {
                    Some((x - self.normal * h, self.normal, h))
                } else {
                    None
                }
            }
            WallShape::Rect {
                u,
                v,
                half_u,
                half_v,
            } => {
                let a = rel.dot(u).clamp(-half_u, *half_u);
                let b = rel.dot(v).clamp(-half_v, *half_v);
                let q = self.point + u * a + v * b;
                let d = x - q;
                let dist = d.norm();
                if dist >= reach {
                    return None;
                }
                let n = if dist > 1e-12 * reach {
                    d * (1.0 / dist)
                } else if h >= 0.0 {
                    self.normal
                } else {
                    -self.normal
                };
                Some((q, n, dist))
            }
        }
    }

    /// Velocity of the wall's material point at `c`, m/s.
    #[inline]
    pub fn velocity_at(&self, c: &Vec3) -> Vec3 {
        self.vel + self.spin.cross(&(c - self.point))
    }

    /// Move the wall by one step of `dt` seconds.
    pub fn advance(&mut self, dt: Real) {
        self.point += self.vel * dt;
        let theta = self.spin * dt;
        if theta.norm_squared() > 0.0 {
            self.normal = rotate(&self.normal, &theta).normalize();
            if let WallShape::Rect { u, v, .. } = &mut self.shape {
                *u = rotate(u, &theta).normalize();
                *v = self.normal.cross(u);
            }
        }
    }

    /// Normal force the balls press on the wall with (compression positive), N.
    pub fn normal_force(&self) -> Real {
        // Balls push against the normal (the normal points into the pack).
        -self.force.dot(&self.normal)
    }
}

/// The rules a servo's values must meet: a target ≥ 0 (Pa or N), a gain > 0, a speed cap
/// > 0 (m/s).
pub(crate) fn check_servo(target: ServoTarget, gain: Real, velocity_max: Real) -> CoreResult<()> {
    match target {
        ServoTarget::Stress(s) => non_negative("stress", s)?,
        ServoTarget::Force(f) => non_negative("force", f)?,
    };
    positive("gain", gain)?;
    positive("velocity-max", velocity_max)?;
    Ok(())
}
