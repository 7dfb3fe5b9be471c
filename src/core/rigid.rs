//! Rigid groups of balls under a servo: a set of balls (a rough platen made of grains) that
//! moves as one body without rotating, its velocity along a direction set each step by the
//! same servo law as a wall's ([`Servo::speed`]) from the group's resultant contact force.
//!
//! The balls of a group are fixed in every component ([`fix::ALL`]): they are not integrated,
//! every one gets the group's velocity, so their relative positions never change. Contacts
//! between two of its balls are internal: equal and opposite, they cancel in the group's
//! resultant, which is the force of the rest of the model on it.

use super::error::{CoreError, CoreResult};
use super::math::{finite, Real, Vec3};
use super::walls::{Servo, ServoTarget};
use serde::{Deserialize, Serialize};

/// A rigid group of balls under a servo. Sign convention as a wall's ([`Servo`]): `direction`
/// points into the model; the group advances along it while the model pushes back less than
/// the target and retreats when it pushes more.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RigidGroup {
    /// Unique name.
    pub name: String,
    /// Ids of its balls, ascending.
    pub members: Vec<u32>,
    /// Unit direction the servo moves the group along (into the model).
    pub direction: Vec3,
    /// Loaded area for the stress, m² (`None`: none given; a stress target needs one).
    pub area: Option<Real>,
    /// The servo law and its target.
    pub servo: Servo,
    /// Velocity of the group (of each of its balls), m/s.
    pub vel: Vec3,
    /// Resultant contact force of the rest of the model on the group in the last force pass, N.
    pub force: Vec3,
    /// Summed normal stiffness of the group's contacts in the last force pass, N/m.
    pub stiffness_sum: Real,
}

impl RigidGroup {
    /// Normal force the model presses the group with, against `direction` (compression
    /// positive), N.
    pub fn normal_force(&self) -> Real {
        -self.force.dot(&self.direction)
    }

    /// Normal stress on the group (normal force / area), Pa; `None` without an area.
    pub fn stress(&self) -> Option<Real> {
        self.area.map(|a| self.normal_force() / a)
    }

    /// (measured, area) of the servo: Pa and m² for a stress target, N and 1 for a force.
    pub(crate) fn reading(&self) -> (Real, Real) {
        match self.servo.target {
            ServoTarget::Stress(_) => {
                let a = self.area.unwrap_or(1.0);
                (self.normal_force() / a, a)
            }
            ServoTarget::Force(_) => (self.normal_force(), 1.0),
        }
    }

    /// Relative servo error |measured − target| / target (absolute for a zero target).
    pub fn servo_error(&self) -> Real {
        let (m, _) = self.reading();
        let t = self.servo.target_value();
        if t > 0.0 {
            (m - t).abs() / t
        } else {
            m.abs()
        }
    }

    /// Check the values a command could set (also run on restored groups).
    pub(crate) fn check(&self) -> CoreResult<()> {
        crate::core::walls::check_servo(
            self.servo.target,
            self.servo.gain,
            self.servo.velocity_max,
        )?;
        if !(finite(&self.direction) && (self.direction.norm() - 1.0).abs() < 1e-9) {
            return Err(CoreError::invalid(
                "direction",
                "expected a non-zero, finite vector",
            ));
        }
        match self.area {
            Some(a) if !(a.is_finite() && a > 0.0) => {
                return Err(CoreError::invalid("area", format!("must be > 0, got {a}")))
            }
            None if matches!(self.servo.target, ServoTarget::Stress(_)) => {
                return Err(CoreError::invalid(
                    "area",
                    "a stress target needs the loaded area (m^2)",
                ))
            }
            _ => {}
        }
        if self.members.is_empty() {
            return Err(CoreError::State(format!(
                "rigid group '{}' has no ball",
                self.name
            )));
        }
        Ok(())
    }
}

/// What [`World::set_rigid_servo`] sets; `None` keeps an existing group's value.
#[derive(Clone, Debug, Default)]
pub struct RigidServoSpec {
    /// Balls (dense indices) of a new group, or the new balls of an existing one.
    pub balls: Option<Vec<usize>>,
    /// Direction the group advances along (normalised here).
    pub direction: Option<Vec3>,
    /// Loaded area, m².
    pub area: Option<Real>,
    /// Target stress (Pa) or force (N).
    pub target: Option<ServoTarget>,
    /// Gain α (0.5 for a new group).
    pub gain: Option<Real>,
    /// Speed cap, m/s (0.1 for a new group).
    pub velocity_max: Option<Real>,
}
