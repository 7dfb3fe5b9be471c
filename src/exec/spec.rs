//! What the two front ends share on their one road to the model: an operation is a typed
//! spec (in the core for model operations, in this layer for output), checked once by the
//! spec, and run by one function of this layer. The command handler fills the spec from a
//! parsed [`Command`]; the Rhai function fills it from a map (`script/convert.rs`). A refused
//! option is an [`OptionError`] naming its keyword, reported by the command at that keyword's
//! value and by Rhai at the call, with the same message.

use super::{Cx, ExecError};
use crate::core::CoreError;
use crate::lang::{Command, Span};
use std::fmt;

/// A refused option: the command keyword it belongs to and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct OptionError {
    /// The keyword (`size`, `every`, ...), as the command spells it.
    pub key: &'static str,
    /// What was wrong and what is expected.
    pub message: String,
}

impl OptionError {
    /// A refusal of option `key`.
    pub fn new(key: &'static str, message: impl Into<String>) -> Self {
        OptionError {
            key,
            message: message.into(),
        }
    }
}

impl fmt::Display for OptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Where a spec run reports an error about keyword `key` (the command: that keyword's value;
/// Rhai: the call).
pub type At<'a> = &'a dyn Fn(&str) -> Span;

/// The [`At`] of a command: the value of the keyword, or of a sub-keyword of that name
/// (`cutoff` of `gauss`), else the whole command.
pub fn command_at(cmd: &Command) -> impl Fn(&str) -> Span + '_ {
    move |key| {
        cmd.get(key)
            .or_else(|| cmd.args.iter().find_map(|a| a.get(key)))
            .map(|a| a.value_span)
            .unwrap_or(cmd.span)
    }
}

/// The [`At`] of a Rhai call: every error is reported at the call, which Rhai positions.
pub fn call_at(_key: &str) -> Span {
    Span::new(1, 1, 1)
}

/// `v` as a count of at least `min`: `` `key` must be >= min, got v ``.
pub fn at_least(key: &'static str, v: i64, min: i64) -> Result<u64, OptionError> {
    if v < min {
        return Err(OptionError::new(
            key,
            format!("`{key}` must be >= {min}, got {v}"),
        ));
    }
    Ok(v as u64)
}

impl Cx<'_> {
    /// The error of a refused option, at the place `at` gives for its keyword.
    pub fn refused(&self, at: At, e: OptionError) -> ExecError {
        self.err(at(e.key), e.message)
    }

    /// The error of a core refusal, at the keyword its parameter names (else the whole
    /// operation).
    pub fn core_at(&self, at: At, e: CoreError) -> ExecError {
        let key = match &e {
            CoreError::InvalidParameter { name, .. } => match name.as_str() {
                "mean radius" | "standard deviation" => "radius",
                n => n,
            },
            _ => "",
        };
        self.core(at(key), e)
    }
}
