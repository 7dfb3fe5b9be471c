//! What a session's engine has registered, read from Rhai's own function table: the source
//! that the documentation tables ([`super::RHAI_FUNCTIONS`], [`super::SYS_FUNCTIONS`], the
//! property lists) are checked against, in both directions, so `help rhai` and completion
//! cannot miss a function or list one that does not exist.

use super::api::{BallRef, ContactV, Vec3R, WallRef};
use super::bonds::ClumpRef;
use rhai::Engine;
use std::any::TypeId;

/// One name the engine offers beyond Rhai's standard packages.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Registered {
    /// A function `name(...)`; `receiver` is the Rhai type of its first parameter when that is
    /// one of ballast's types (so it may be called as a method: `b.fix()`, `v.to_array()`).
    Function {
        /// Function name.
        name: String,
        /// Rhai type name of the first parameter (`Ball`, `vec3`, ...), if one of ballast's.
        receiver: Option<&'static str>,
    },
    /// A property `x.name` of the Rhai type `of`, readable and (when `settable`) assignable.
    Property {
        /// Rhai type name (`Ball`, `Wall`, `Contact`, `Clump`, `vec3`).
        of: &'static str,
        /// Property name.
        name: String,
        /// Whether the engine has a setter for it.
        settable: bool,
    },
}

/// The Rhai name of one of ballast's types.
fn rhai_type(t: TypeId) -> Option<&'static str> {
    [
        (TypeId::of::<BallRef>(), "Ball"),
        (TypeId::of::<WallRef>(), "Wall"),
        (TypeId::of::<ContactV>(), "Contact"),
        (TypeId::of::<ClumpRef>(), "Clump"),
        (TypeId::of::<Vec3R>(), "vec3"),
    ]
    .into_iter()
    .find(|(id, _)| *id == t)
    .map(|(_, n)| n)
}

/// Every function and property `engine` has registered outside Rhai's standard packages,
/// sorted, each once. Operators (`+`, `==`, ...), indexers (`v[0]`) and the display
/// functions every type has (`to_string`, `to_debug`) are left out: the help describes them
/// once for all types.
pub fn registered(engine: &Engine) -> Vec<Registered> {
    let raw: Vec<(String, Option<&'static str>)> = engine.collect_fn_metadata(
        None,
        |f| {
            let receiver = f.metadata.param_types.first().and_then(|t| rhai_type(*t));
            Some((f.metadata.name.to_string(), receiver))
        },
        false,
    );
    let mut out: Vec<Registered> = Vec::new();
    let mut props: Vec<(&'static str, String, bool)> = Vec::new();
    for (name, receiver) in raw {
        if let Some(p) = name.strip_prefix("get$") {
            if let Some(of) = receiver {
                props.push((of, p.to_string(), false));
            }
        } else if let Some(p) = name.strip_prefix("set$") {
            if let Some(of) = receiver {
                props.push((of, p.to_string(), true));
            }
        } else if name.starts_with("index$")
            || name == "to_string"
            || name == "to_debug"
            || !name.starts_with(|c: char| c.is_alphabetic() || c == '_')
        {
            continue;
        } else {
            out.push(Registered::Function { name, receiver });
        }
    }
    props.sort();
    for (of, name, set) in props {
        match out.iter_mut().find(
            |r| matches!(r, Registered::Property { of: o, name: n, .. } if *o == of && *n == name),
        ) {
            Some(Registered::Property { settable, .. }) => *settable |= set,
            _ => out.push(Registered::Property {
                of,
                name,
                settable: set,
            }),
        }
    }
    out.sort();
    out.dedup();
    out
}

/// The names of the functions `engine` has registered (each once, sorted), for completion.
pub fn function_names(engine: &Engine) -> Vec<String> {
    let mut v: Vec<String> = registered(engine)
        .into_iter()
        .filter_map(|r| match r {
            Registered::Function { name, .. } => Some(name),
            Registered::Property { .. } => None,
        })
        .collect();
    v.dedup();
    v
}
