//! Rhai functions of bonds and clumps (docs/bonds.md): `bond_count()`, `bond_breaks()`,
//! `bond_events([since])`, the `on_bond_break(e)` hook, `clumps()`, `clump(id)` and the `Clump`
//! handle (`c.id`, `c.pos`, `c.vel`, `c.spin`, `c.mass`, `c.inertia`, `c.force`, `c.torque`,
//! `c.damp`, `c.balls`; setters `pos`, `vel`, `spin`, `damp`). The docs of these functions are
//! listed in [`super::api::RHAI_FUNCTIONS`].

use super::api::{with_cx, BallRef};
use super::convert::{balls, check_keys, finite_vec3, num, text, v3r};
use super::Shared;
use crate::core::bond::BreakEvent;
use crate::core::World;
use crate::exec::{self, call_at, BallSelection, BondSpec};
use rhai::{Array, Dynamic, Engine, FnPtr, Map, NativeCallContext, AST, INT};
use std::rc::Rc;

use super::api::{read, write, R};

/// The user function called once per bond broken in a step: `fn on_bond_break(e) { ... }`.
pub const ON_BOND_BREAK: &str = "on_bond_break";

/// A handle to a clump, by stable id (type name `Clump`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClumpRef {
    /// Stable id.
    pub id: u32,
}

fn clump_index(w: &World, id: u32) -> R<usize> {
    w.clumps().index(id).ok_or_else(|| {
        if id < w.clumps().next_id {
            format!("clump {id} no longer exists (it was deleted)").into()
        } else {
            format!("no clump has id {id}").into()
        }
    })
}

/// A breakage as a Rhai map: `#{step, time, ball1, ball2, kind, mode, point}` (balls as handles).
fn event_map(e: &BreakEvent) -> Dynamic {
    let mut m = Map::new();
    m.insert("step".into(), Dynamic::from(e.step as INT));
    m.insert("time".into(), Dynamic::from(e.time));
    m.insert("ball1".into(), Dynamic::from(BallRef { id: e.ball1 }));
    m.insert("ball2".into(), Dynamic::from(BallRef { id: e.ball2 }));
    m.insert("kind".into(), Dynamic::from(e.kind.name().to_string()));
    m.insert("mode".into(), Dynamic::from(e.mode.name().to_string()));
    m.insert("point".into(), Dynamic::from(v3r(&e.point)));
    Dynamic::from_map(m)
}

/// True when the script defines `on_bond_break(e)`, a function of one argument.
pub fn has_break_handler(lib: &AST) -> bool {
    lib.iter_functions()
        .any(|f| f.name == ON_BOND_BREAK && f.params.len() == 1)
}

/// The `on_bond_break(e)` calls due after step `step`: one per bond broken in it, in order,
/// each a function pointer with the event curried. Empty (and cheap) when nothing broke or no
/// such function of one argument is defined.
pub fn break_calls(sh: &Shared, lib: &AST, step: u64) -> Vec<(String, FnPtr)> {
    let Ok(m) = sh.model.try_borrow() else {
        return Vec::new();
    };
    let events = &m.world.bonds().events;
    if !matches!(events.last(), Some(e) if e.step == step) {
        return Vec::new();
    }
    if !has_break_handler(lib) {
        return Vec::new();
    }
    let first = events
        .iter()
        .rposition(|e| e.step != step)
        .map_or(0, |k| k + 1);
    let Ok(f) = FnPtr::new(ON_BOND_BREAK) else {
        return Vec::new();
    };
    events[first..]
        .iter()
        .map(|e| {
            let mut f = f.clone();
            f.add_curry(event_map(e));
            (ON_BOND_BREAK.to_string(), f)
        })
        .collect()
}

macro_rules! clump_get {
    ($engine:expr, $sh:expr, $name:expr, |$c:ident| $body:expr) => {{
        let s = $sh.clone();
        $engine.register_get($name, move |h: &mut ClumpRef| -> R<_> {
            read(&s, |w| {
                let $c = &w.clumps().list[clump_index(w, h.id)?];
                Ok($body)
            })
        });
    }};
}

/// The spec of `bond(#{...})` / `parallel_bond(#{...})`: the keywords of `contact bond` /
/// `contact parallel-bond` with `_` for `-`, and the range as `group` (a group name) or
/// `balls`.
fn bond_spec(o: &Map, parallel: bool) -> R<BondSpec> {
    let what = if parallel { "parallel_bond" } else { "bond" };
    let keys: &[&str] = if parallel {
        &[
            "normal_strength",
            "shear_strength",
            "kn",
            "ks",
            "radius_multiplier",
            "gap",
            "group",
            "balls",
        ]
    } else {
        &["normal_strength", "shear_strength", "gap", "group", "balls"]
    };
    check_keys(o, keys, what)?;
    let real = |k: &str| o.get(k).map(|v| num(v, k)).transpose();
    Ok(BondSpec {
        parallel,
        normal_strength: real("normal_strength")?,
        shear_strength: real("shear_strength")?,
        kn: real("kn")?,
        ks: real("ks")?,
        radius_multiplier: real("radius_multiplier")?,
        gap: real("gap")?,
        balls: match (o.get("group"), o.get("balls")) {
            (Some(g), _) => BallSelection::Group(text(g, "group")?),
            (None, Some(b)) => balls(b, "balls")?,
            (None, None) => BallSelection::All,
        },
    })
}

/// Registers the functions and the `Clump` type.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    for (name, parallel) in [("bond", false), ("parallel_bond", true)] {
        let s = sh.clone();
        engine.register_fn(name, move |ctx: NativeCallContext, o: Map| -> R<()> {
            let spec = bond_spec(&o, parallel)?;
            with_cx(&ctx, &s, name, |cx| exec::bond_run(cx, &spec, &call_at))
        });
    }
    let s = sh.clone();
    engine.register_fn("bond_count", move || -> R<INT> {
        read(&s, |w| Ok(w.bonds().intact_count() as INT))
    });
    let s = sh.clone();
    engine.register_fn("bond_breaks", move || -> R<INT> {
        read(&s, |w| Ok(w.bond_breaks() as INT))
    });
    let s = sh.clone();
    engine.register_fn("bond_events", move || -> R<Array> {
        read(&s, |w| Ok(w.bonds().events.iter().map(event_map).collect()))
    });
    let s = sh.clone();
    engine.register_fn("bond_events", move |since: INT| -> R<Array> {
        read(&s, |w| {
            Ok(w.bonds()
                .events_since(since.max(0) as usize)
                .iter()
                .map(event_map)
                .collect())
        })
    });

    engine.register_type_with_name::<ClumpRef>("Clump");
    let s = sh.clone();
    engine.register_fn("clumps", move || -> R<Array> {
        read(&s, |w| {
            Ok(w.clumps()
                .list
                .iter()
                .map(|c| Dynamic::from(ClumpRef { id: c.id }))
                .collect())
        })
    });
    let s = sh.clone();
    engine.register_fn("clump", move |id: INT| -> R<ClumpRef> {
        read(&s, |w| {
            let id = u32::try_from(id).map_err(|_| format!("no clump has id {id}"))?;
            clump_index(w, id).map(|_| ClumpRef { id })
        })
    });
    engine.register_get("id", |c: &mut ClumpRef| c.id as INT);
    clump_get!(engine, sh, "pos", |c| v3r(&c.pos));
    clump_get!(engine, sh, "vel", |c| v3r(&c.vel));
    clump_get!(engine, sh, "spin", |c| v3r(&c.spin));
    clump_get!(engine, sh, "mass", |c| c.mass);
    clump_get!(engine, sh, "volume", |c| c.volume);
    clump_get!(engine, sh, "density", |c| c.density);
    clump_get!(engine, sh, "damp", |c| c.damp);
    clump_get!(engine, sh, "force", |c| v3r(&c.force));
    clump_get!(engine, sh, "torque", |c| v3r(&c.torque));
    clump_get!(engine, sh, "inertia", |c| {
        // World-frame inertia tensor, kg m^2, as rows.
        let t = c.inertia_world();
        (0..3)
            .map(|r| Dynamic::from((0..3).map(|k| Dynamic::from(t[(r, k)])).collect::<Array>()))
            .collect::<Array>()
    });
    clump_get!(engine, sh, "balls", |c| c
        .members
        .iter()
        .map(|&id| Dynamic::from(BallRef { id }))
        .collect::<Array>());
    for name in ["pos", "vel", "spin", "damp"] {
        let s = sh.clone();
        engine.register_set(name, move |h: &mut ClumpRef, v: Dynamic| -> R<()> {
            write(&s, |w| {
                let k = clump_index(w, h.id)?;
                let r = match name {
                    "pos" => w.set_clump_position(k, finite_vec3(&v, name)?),
                    "vel" => w.set_clump_motion(k, Some(finite_vec3(&v, name)?), None),
                    "spin" => w.set_clump_motion(k, None, Some(finite_vec3(&v, name)?)),
                    _ => w.set_clump_damping(k, num(&v, name)?),
                };
                r.map_err(|e| e.to_string().into())
            })
        });
    }
    engine.register_fn("exists", {
        let s = sh.clone();
        move |c: &mut ClumpRef| -> R<bool> { read(&s, |w| Ok(w.clumps().index(c.id).is_some())) }
    });
    engine.register_fn("==", |a: ClumpRef, b: ClumpRef| a == b);
    engine.register_fn("!=", |a: ClumpRef, b: ClumpRef| a != b);
    let show = |c: &mut ClumpRef| format!("Clump({})", c.id);
    engine.register_fn("to_string", show);
    engine.register_fn("to_debug", show);
}
