//! What the two front ends share on their one road to the model: an operation is a typed
//! spec (in the core for model operations, in this layer for output), checked once by the
//! spec, and run by one function of this layer. The command handler fills the spec from a
//! parsed [`Command`]; the Rhai function fills it from a map (`script/convert.rs`). A refused
//! option is an [`OptionError`] naming its keyword, reported by the command at that keyword's
//! value and by Rhai at the call, with the same message.

use super::{Cx, ExecError, ExecResult};
use crate::core::{CoreError, World};
use crate::lang::{Command, RangeElement, Span};
use std::fmt;

/// The balls an operation takes, as either front gives them: a command's `range` phrase, or
/// Rhai's group name or ball ids (`balls`, `group`).
#[derive(Clone, Debug, Default, PartialEq)]
pub enum BallSelection {
    /// No selection given: every ball (or, for an operation on a named set, the set as it is).
    #[default]
    All,
    /// The elements of a `range` phrase; they intersect.
    Range(Vec<RangeElement>),
    /// The balls of the ball group of this name.
    Group(String),
    /// Balls by id.
    Ids(Vec<u32>),
}

/// Why no ball has id `id`: deleted, or never made.
pub fn missing_ball(world: &World, id: u32) -> String {
    if id < world.balls().next_id() {
        format!("ball {id} no longer exists (it was deleted)")
    } else {
        format!("no ball has id {id}")
    }
}

impl BallSelection {
    /// The selection of a command's `range` phrase (`All` without one).
    pub fn of(cmd: &Command) -> Self {
        if cmd.range.is_empty() {
            BallSelection::All
        } else {
            BallSelection::Range(cmd.range.clone())
        }
    }

    /// The ball group a selection names, for operations that act per group (`contact bond`,
    /// named `what` in messages): `None` for every ball; a range of anything but one group,
    /// or ball ids, is refused.
    pub fn group(&self, world: &World, what: &str, cx: &Cx, at: At) -> ExecResult<Option<u16>> {
        match self {
            BallSelection::All => Ok(None),
            BallSelection::Range(r) => super::group_of_range(world, r, what, cx),
            BallSelection::Group(g) => match world.find_group(g) {
                Some(gid) => Ok(Some(gid)),
                None => Err(cx.err(at("balls"), format!("no ball group is named '{g}'"))),
            },
            BallSelection::Ids(_) => Err(cx.err(
                at("balls"),
                format!("`{what}` takes only a ball group (its properties are set per group)"),
            )),
        }
    }

    /// The dense indices of the selected balls, in index order. A range's element is refused
    /// at its own span, an unknown group or id at `at("balls")`.
    pub fn indices(&self, world: &World, cx: &Cx, at: At) -> ExecResult<Vec<usize>> {
        let b = &world.balls();
        match self {
            BallSelection::All => Ok((0..b.len()).collect()),
            BallSelection::Range(r) => super::select_range(world, r, cx),
            BallSelection::Group(g) => {
                let Some(gid) = world.find_group(g) else {
                    return Err(cx.err(at("balls"), format!("no ball group is named '{g}'")));
                };
                Ok((0..b.len()).filter(|&i| b.group[i] == gid).collect())
            }
            BallSelection::Ids(ids) => ids
                .iter()
                .map(|&id| {
                    b.index(id)
                        .ok_or_else(|| cx.err(at("balls"), missing_ball(world, id)))
                })
                .collect(),
        }
    }
}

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
