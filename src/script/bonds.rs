//! Rhai functions of bonds and clumps (docs/bonds.md): `bond_count()`, `bond_breaks()`,
//! `bond_events([since])`, the `on_bond_break(e)` hook, `clumps()`, `clump(id)` and the `Clump`
//! handle (`c.id`, `c.pos`, `c.vel`, `c.spin`, `c.mass`, `c.inertia`, `c.force`, `c.torque`,
//! `c.damp`, `c.balls`; setters `pos`, `vel`, `spin`, `damp`). The docs of these functions are
//! listed in [`super::api::RHAI_FUNCTIONS`].

use super::api::{with_cx, BallRef};
use super::convert::{balls, box_of, check_keys, finite_vec3, int, num, reals, text, to_vec3, v3r};
use super::Shared;
use crate::core::bond::BreakEvent;
use crate::core::World;
use crate::exec::{
    self, call_at, BallSelection, BondSpec, ClumpCreateSpec, ClumpGenerateRunSpec, ClumpShape,
    ClumpTemplateSpec,
};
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

/// The spec of `clump_create(#{...})`: the keywords of `clump create` (`template` or
/// `spheres`, an array X Y Z R ...).
fn clump_create_spec(o: &Map) -> R<ClumpCreateSpec> {
    let what = "clump_create";
    check_keys(
        o,
        &[
            "template", "spheres", "position", "rotation", "scale", "density", "velocity", "spin",
            "damp", "group",
        ],
        what,
    )?;
    let real = |k: &str| o.get(k).map(|v| num(v, k)).transpose();
    let vector = |k: &str| o.get(k).map(|v| to_vec3(v, k)).transpose();
    let shape = match (o.get("template"), o.get("spheres")) {
        (Some(t), None) => ClumpShape::Template(text(t, "template")?),
        (None, Some(s)) => ClumpShape::Spheres(reals(s, "spheres")?),
        _ => return Err(format!("{what}: give exactly one of `template` and `spheres`").into()),
    };
    Ok(ClumpCreateSpec {
        shape,
        position: vector("position")?.ok_or_else(|| format!("{what}: `position` is required"))?,
        rotation: vector("rotation")?,
        scale: real("scale")?,
        density: real("density")?,
        velocity: vector("velocity")?,
        spin: vector("spin")?,
        damp: real("damp")?,
        group: o.get("group").map(|g| text(g, "group")).transpose()?,
    })
}

/// The spec of `clump_generate(#{...})`: the keywords of `clump generate` (`scale` a number or
/// [lo, hi], `box` [xl, xu, yl, yu, zl, zu]).
fn clump_generate_spec(o: &Map) -> R<ClumpGenerateRunSpec> {
    let what = "clump_generate";
    check_keys(
        o,
        &[
            "template", "number", "box", "scale", "tries", "density", "group",
        ],
        what,
    )?;
    let need = |k: &str| o.get(k).ok_or_else(|| format!("{what}: `{k}` is required"));
    let scale = match o.get("scale").map(|d| reals(d, "scale")).transpose()? {
        None => None,
        Some(v) if (1..=2).contains(&v.len()) => Some((v[0], *v.get(1).unwrap_or(&v[0]))),
        Some(v) => {
            return Err(format!("{what}: `scale` takes one or two numbers, got {}", v.len()).into())
        }
    };
    Ok(ClumpGenerateRunSpec {
        template: text(need("template")?, "template")?,
        number: int(need("number")?, "number")?,
        bounds: o.get("box").map(|b| box_of(b, "box")).transpose()?,
        scale,
        tries: o.get("tries").map(|t| int(t, "tries")).transpose()?,
        density: o.get("density").map(|d| num(d, "density")).transpose()?,
        group: o.get("group").map(|g| text(g, "group")).transpose()?,
    })
}

/// Registers the functions and the `Clump` type.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn(
        "clump_template",
        move |ctx: NativeCallContext, name: &str, spheres: Array| -> R<()> {
            let spec = ClumpTemplateSpec {
                name: name.to_string(),
                spheres: reals(&Dynamic::from_array(spheres), "spheres")?,
            };
            with_cx(&ctx, &s, "clump_template", |cx| {
                exec::clump_template_run(cx, &spec, &call_at)
            })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "clump_create",
        move |ctx: NativeCallContext, o: Map| -> R<ClumpRef> {
            let spec = clump_create_spec(&o)?;
            let id = with_cx(&ctx, &s, "clump_create", |cx| {
                exec::clump_create_run(cx, &spec, &call_at)
            })?;
            Ok(ClumpRef { id })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "clump_generate",
        move |ctx: NativeCallContext, o: Map| -> R<INT> {
            let spec = clump_generate_spec(&o)?;
            with_cx(&ctx, &s, "clump_generate", |cx| {
                exec::clump_generate_run(cx, &spec, &call_at)
            })
            .map(|n| n as INT)
        },
    );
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
