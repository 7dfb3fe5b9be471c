//! Typed errors of the core. Every user-facing failure is one of these, never a panic.

use thiserror::Error;

/// An error from the core: bad parameters, or a step that would break the physics.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A parameter outside its valid range (negative radius, zero density, NaN, ...).
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// Which parameter.
        name: String,
        /// What was wrong and what is expected.
        message: String,
    },
    /// A name or id that does not exist.
    #[error("{kind} '{name}' not found")]
    NotFound {
        /// "ball", "wall", "group", ...
        kind: &'static str,
        /// The name or id asked for.
        name: String,
    },
    /// A step was refused because it would produce non-finite or runaway values; the model is
    /// as it was before that step.
    #[error("step {step}: ball {ball_id}: {message}")]
    Unstable {
        /// The step that was refused.
        step: u64,
        /// Stable id of the offending ball.
        ball_id: u32,
        /// What happened and the likely cause.
        message: String,
    },
    /// An operation that cannot be done in the current state.
    #[error("{0}")]
    State(String),
}

impl CoreError {
    /// Shorthand for [`CoreError::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, message: impl Into<String>) -> Self {
        CoreError::InvalidParameter {
            name: name.into(),
            message: message.into(),
        }
    }
}

/// Result of core operations.
pub type CoreResult<T> = Result<T, CoreError>;

/// Check that `value` is finite and strictly positive.
pub fn positive(name: &str, value: f64) -> CoreResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(CoreError::invalid(
            name,
            format!("expected a finite value > 0, got {value}"),
        ))
    }
}

/// Check that `value` is finite and >= 0.
pub fn non_negative(name: &str, value: f64) -> CoreResult<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(CoreError::invalid(
            name,
            format!("expected a finite value >= 0, got {value}"),
        ))
    }
}

/// Check that `value` is finite.
pub fn finite_value(name: &str, value: f64) -> CoreResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CoreError::invalid(
            name,
            format!("expected a finite number, got {value}"),
        ))
    }
}
