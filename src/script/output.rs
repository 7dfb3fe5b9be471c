//! The scripting side of save files and the output Rhai functions.
//!
//! - [`save_state`] / [`restore_state`]: the Rhai globals (as plain [`Value`]s), the sources of
//!   the persistent functions (re-compiled on restore: their functions and top-level imports
//!   come back, their statements are not run again), and the callbacks.
//! - Rhai functions `plot_balls`, `plot_history`, `plot_fluid`, `history`, `save`, `restore`,
//!   `export_vtk`, `export_hdf5`, `export_html`: each fills the typed spec of its command
//!   ([`exec::PlotBallsSpec`], ...) from its arguments and runs it with the executor function
//!   the command runs, so both share one implementation and one set of checks.

use super::api::{with_cx, BallRef, Vec3R, WallRef};
use super::convert::{balls, check_keys, flag, int, reals, text, unknown_key};
use super::{Callback, Globals, SessionHost, Shared};
use crate::exec::{
    self, at_least, call_at, BallSelection, Hdf5Spec, HistorySpec, HostError, PlotBallsSpec,
    PlotFluidSpec, PlotHistorySpec, VtkSpec,
};
use crate::io::save::{CallbackSpec, GlobalVar, HostState, Value};
use rhai::{
    Array, Blob, Dynamic, Engine, EvalAltResult, FnPtr, ImmutableString, Map, NativeCallContext,
    Stmt, AST, INT,
};
use std::collections::HashMap;
use std::rc::Rc;

type R<T> = Result<T, Box<EvalAltResult>>;

/// Why a Rhai value and a save file's value do not convert into each other.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SavedValueError {
    /// A value of this Rhai type cannot be kept in a save file (a contact snapshot, a
    /// closure); the type's name.
    #[error("{0}")]
    Unsaveable(String),
    /// A saved handle that names no valid ball id, function name or handle type.
    #[error("{0}")]
    BadHandle(String),
}

/// A Rhai value as plain data; `Err` names the type that cannot be saved.
pub fn to_saved(v: &Dynamic) -> Result<Value, SavedValueError> {
    let v = v.flatten_clone();
    if v.is_unit() {
        return Ok(Value::Unit);
    }
    if let Ok(b) = v.as_bool() {
        return Ok(Value::Bool(b));
    }
    if let Ok(i) = v.as_int() {
        return Ok(Value::Int(i));
    }
    if let Ok(f) = v.as_float() {
        return Ok(Value::Float(f));
    }
    if let Ok(c) = v.as_char() {
        return Ok(Value::Char(c));
    }
    if v.is_string() {
        return Ok(Value::Str(v.into_string().unwrap_or_default()));
    }
    if v.is_array() {
        let a = v.into_array().unwrap_or_default();
        return a
            .iter()
            .map(to_saved)
            .collect::<Result<Vec<_>, _>>()
            .map(Value::Array);
    }
    if v.is_blob() {
        return Ok(Value::Blob(v.into_blob().unwrap_or_default()));
    }
    if v.is_map() {
        let m = v.cast::<Map>();
        let mut out = Vec::with_capacity(m.len());
        for (k, x) in m.iter() {
            out.push((k.to_string(), to_saved(x)?));
        }
        return Ok(Value::Map(out));
    }
    if let Some(p) = v.clone().try_cast::<Vec3R>() {
        return Ok(Value::Vec3([p.x, p.y, p.z]));
    }
    if let Some(b) = v.clone().try_cast::<BallRef>() {
        return Ok(Value::Handle("Ball".into(), b.id.to_string()));
    }
    if let Some(w) = v.clone().try_cast::<WallRef>() {
        return Ok(Value::Handle("Wall".into(), w.name.to_string()));
    }
    if let Some(f) = v.clone().try_cast::<FnPtr>() {
        if !f.is_curried() {
            return Ok(Value::Handle("Fn".into(), f.fn_name().to_string()));
        }
    }
    Err(SavedValueError::Unsaveable(v.type_name().to_string()))
}

/// A saved value back as a Rhai value.
pub fn from_saved(v: &Value) -> Result<Dynamic, SavedValueError> {
    Ok(match v {
        Value::Unit => Dynamic::UNIT,
        Value::Bool(b) => Dynamic::from(*b),
        Value::Int(i) => Dynamic::from(*i as INT),
        Value::Float(f) => Dynamic::from(*f),
        Value::Char(c) => Dynamic::from(*c),
        Value::Str(s) => Dynamic::from(ImmutableString::from(s.as_str())),
        Value::Array(a) => Dynamic::from(a.iter().map(from_saved).collect::<Result<Array, _>>()?),
        Value::Map(m) => {
            let mut out = Map::new();
            for (k, x) in m {
                out.insert(k.as_str().into(), from_saved(x)?);
            }
            Dynamic::from(out)
        }
        Value::Vec3([x, y, z]) => Dynamic::from(Vec3R {
            x: *x,
            y: *y,
            z: *z,
        }),
        Value::Blob(b) => Dynamic::from(b.clone() as Blob),
        Value::Handle(t, key) => match t.as_str() {
            "Ball" => Dynamic::from(BallRef {
                id: key
                    .parse()
                    .map_err(|_| SavedValueError::BadHandle(format!("bad ball id '{key}'")))?,
            }),
            "Wall" => Dynamic::from(WallRef {
                name: key.as_str().into(),
            }),
            "Fn" => Dynamic::from(
                FnPtr::new(key.as_str()).map_err(|e| SavedValueError::BadHandle(e.to_string()))?,
            ),
            other => {
                return Err(SavedValueError::BadHandle(format!(
                    "unknown saved handle type '{other}'"
                )))
            }
        },
    })
}

/// The host's part of a save file; globals holding values that cannot be saved (contact
/// snapshots, closures) are left out with a note.
pub(super) fn save_state(h: &SessionHost) -> Result<(HostState, Vec<String>), HostError> {
    let mut notes = Vec::new();
    let mut globals = Vec::new();
    {
        let g = h.sh.globals.borrow();
        for n in &g.names {
            let v = &g.values[n];
            match to_saved(v) {
                Ok(value) => globals.push(GlobalVar {
                    name: n.clone(),
                    value,
                    constant: v.is_read_only(),
                }),
                Err(ty) => notes.push(format!(
                    "global `{n}` holds a {ty}, which a save file cannot hold: it was not saved"
                )),
            }
        }
    }
    let st = h.sh.st.borrow();
    let callbacks = st
        .callbacks
        .iter()
        .map(|c| CallbackSpec {
            function: c.name.clone(),
            every: c.every,
        })
        .collect();
    Ok((
        HostState {
            callbacks,
            globals,
            function_sources: st.fn_sources.clone(),
        },
        notes,
    ))
}

/// Replace globals, functions, imports and callbacks by the saved ones. Everything is
/// compiled and converted first; on error nothing changed.
pub(super) fn restore_state(h: &SessionHost, s: &HostState) -> Result<(), HostError> {
    // Functions and imports.
    let mut lib = AST::empty();
    let mut imports: Vec<Stmt> = Vec::new();
    let mut fn_names: Vec<(String, usize)> = Vec::new();
    for (k, src) in s.function_sources.iter().enumerate() {
        let ast = h.engine.compile(src).map_err(|e| {
            HostError::BadArgument(format!("saved Rhai source {} does not compile: {e}", k + 1))
        })?;
        imports.extend(
            ast.statements()
                .iter()
                .filter(|st| matches!(st, Stmt::Import(..)))
                .cloned(),
        );
        for f in ast.iter_functions() {
            fn_names.push((f.name.to_string(), k));
        }
        let mut fns = ast.clone();
        fns.clear_statements();
        lib = lib.merge(&fns);
    }
    // Globals.
    let mut globals = Globals::default();
    for g in &s.globals {
        let v = from_saved(&g.value)
            .map_err(|e| HostError::BadArgument(format!("global `{}`: {e}", g.name)))?;
        let v = if g.constant {
            v.into_read_only()
        } else {
            v.into_shared()
        };
        globals.set(&g.name, v);
    }
    // Callbacks: their functions must exist.
    let mut callbacks = Vec::new();
    for c in &s.callbacks {
        if !lib
            .iter_functions()
            .any(|f| f.name == c.function && f.params.is_empty())
        {
            return Err(HostError::BadArgument(format!(
                "callback `{}` names no saved function of no argument",
                c.function
            )));
        }
        let f =
            FnPtr::new(c.function.as_str()).map_err(|e| HostError::BadArgument(e.to_string()))?;
        callbacks.push(Callback {
            name: c.function.clone(),
            f,
            every: c.every.max(1),
        });
    }
    // Commit.
    let origins: Vec<usize> = s
        .function_sources
        .iter()
        .map(|src| {
            h.add_origin(
                "<restored>",
                1,
                0,
                Rc::new(src.lines().map(str::to_string).collect()),
            )
        })
        .collect();
    let mut st = h.sh.st.borrow_mut();
    st.lib = lib;
    st.imports = imports;
    st.callbacks = callbacks;
    st.fn_sources = s.function_sources.clone();
    st.fn_origin = fn_names
        .into_iter()
        .map(|(n, k)| (n, origins[k]))
        .collect::<HashMap<_, _>>();
    st.call_ast = None;
    st.version += 1;
    drop(st);
    *h.sh.globals.borrow_mut() = globals;
    Ok(())
}

/// The spec of `plot_balls(file, #{...})`: the keywords of `plot balls` as map keys
/// (`color_by` for `color-by`; `arrows` and `range`, `width` are older names of `velocity`,
/// `limits` and `size`).
fn plot_balls_spec(file: &str, o: &Map) -> R<PlotBallsSpec> {
    let mut spec = PlotBallsSpec {
        file: file.to_string(),
        ..Default::default()
    };
    for (k, v) in o.iter() {
        match k.as_str().replace('_', "-").as_str() {
            "color-by" | "color" | "colour-by" => spec.color_by = Some(text(v, "color_by")?),
            "view" => spec.view = Some(text(v, "view")?),
            "forces" => spec.forces = flag(v, "forces")?,
            "bonds" => spec.bonds = flag(v, "bonds")?,
            "velocity" | "arrows" => spec.velocity = flag(v, "velocity")?,
            "slice" => spec.slice = Some(reals(v, "slice")?),
            "limits" | "range" => spec.limits = Some(reals(v, "limits")?),
            "size" | "width" => spec.size = Some(reals(v, "size")?),
            "title" => spec.title = Some(v.to_string()),
            _ => {
                return Err(unknown_key(
                    k,
                    &[
                        "color_by", "forces", "bonds", "velocity", "view", "slice", "limits",
                        "size", "title",
                    ],
                    "plot_balls",
                ))
            }
        }
    }
    Ok(spec)
}

/// The spec of `plot_history(file, names, #{size, title, step})`.
fn plot_history_spec(file: &str, names: Array, o: &Map) -> R<PlotHistorySpec> {
    check_keys(o, &["size", "title", "step"], "plot_history")?;
    Ok(PlotHistorySpec {
        file: file.to_string(),
        names: names
            .iter()
            .map(|n| text(n, "names"))
            .collect::<R<Vec<_>>>()?,
        size: o.get("size").map(|v| reals(v, "size")).transpose()?,
        title: o.get("title").map(|v| v.to_string()),
        step: o
            .get("step")
            .map(|v| flag(v, "step"))
            .transpose()?
            .unwrap_or(false),
    })
}

/// The spec of `plot_fluid(file, #{field, view, size})`.
fn plot_fluid_spec(file: &str, o: &Map) -> R<PlotFluidSpec> {
    check_keys(o, &["field", "view", "size"], "plot_fluid")?;
    Ok(PlotFluidSpec {
        file: file.to_string(),
        field: o.get("field").map(|v| text(v, "field")).transpose()?,
        view: o.get("view").map(|v| text(v, "view")).transpose()?,
        size: o.get("size").map(|v| reals(v, "size")).transpose()?,
    })
}

/// The spec of `export_vtk(prefix, #{every, ascii})`.
fn vtk_spec(prefix: &str, o: &Map) -> R<VtkSpec> {
    check_keys(o, &["every", "ascii"], "export_vtk")?;
    Ok(VtkSpec {
        prefix: prefix.to_string(),
        every: o
            .get("every")
            .map(|v| int(v, "every"))
            .transpose()?
            .unwrap_or(0),
        ascii: o
            .get("ascii")
            .map(|v| flag(v, "ascii"))
            .transpose()?
            .unwrap_or(false),
    })
}

/// The spec of `export_hdf5(file, #{append, every})`.
fn hdf5_spec(file: &str, o: &Map) -> R<Hdf5Spec> {
    check_keys(o, &["append", "every"], "export_hdf5")?;
    Ok(Hdf5Spec {
        file: file.to_string(),
        append: o
            .get("append")
            .map(|v| flag(v, "append"))
            .transpose()?
            .unwrap_or(false),
        every: o
            .get("every")
            .map(|v| int(v, "every"))
            .transpose()?
            .unwrap_or(0),
    })
}

/// The typed spec of `export_html(file, #{...})`: the options of `export html` as map keys
/// (`color_by`, `forces`, `walls`, `series`, `every`), and its range as `balls` (a group
/// name or an array of ball ids) or `group` (a group name).
fn html_spec(file: &str, o: &Map) -> R<(crate::view::HtmlSpec, BallSelection)> {
    let mut spec = exec::html_spec(file);
    let mut sel = BallSelection::All;
    for (k, v) in o.iter() {
        match k.as_str().replace('-', "_").as_str() {
            "color_by" | "colour_by" | "color" => {
                spec.color_by = crate::plot::ColorBy::parse(&text(v, "color_by")?)
                    .map_err(|e| e.to_string())?;
            }
            "forces" => spec.forces = flag(v, "forces")?,
            "walls" => spec.walls = flag(v, "walls")?,
            "series" => spec.series = flag(v, "series")?,
            "every" => {
                spec.every =
                    at_least("every", int(v, "every")?, 0).map_err(|e| e.message.clone())?
            }
            "balls" => sel = balls(v, "balls")?,
            "group" => sel = BallSelection::Group(text(v, "group")?),
            _ => {
                return Err(unknown_key(
                    k,
                    &[
                        "color_by", "forces", "walls", "series", "every", "balls", "group",
                    ],
                    "export_html",
                ))
            }
        }
    }
    Ok((spec, sel))
}

/// Registers the output functions.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    let export_html = move |ctx: NativeCallContext, file: &str, o: Map| -> R<()> {
        let (spec, sel) = html_spec(file, &o)?;
        with_cx(&ctx, &s, "export_html", |cx| {
            exec::export_html_run(cx, spec, &sel, &call_at)
        })
    };
    engine.register_fn("export_html", export_html.clone());
    engine.register_fn(
        "export_html",
        move |ctx: NativeCallContext, file: &str| -> R<()> { export_html(ctx, file, Map::new()) },
    );
    let s = sh.clone();
    engine.register_fn("plot_reference", move |ctx: NativeCallContext| -> R<()> {
        with_cx(&ctx, &s, "plot_reference", exec::plot_reference_run)
    });
    let s = sh.clone();
    let plot_balls = move |ctx: NativeCallContext, file: &str, o: Map| -> R<()> {
        let spec = plot_balls_spec(file, &o)?;
        with_cx(&ctx, &s, "plot_balls", |cx| {
            exec::plot_balls_run(cx, &spec, &call_at)
        })
    };
    engine.register_fn("plot_balls", plot_balls.clone());
    engine.register_fn(
        "plot_balls",
        move |ctx: NativeCallContext, file: &str| -> R<()> { plot_balls(ctx, file, Map::new()) },
    );
    let s = sh.clone();
    let plot_history = move |ctx: NativeCallContext, file: &str, names: Array, o: Map| -> R<()> {
        let spec = plot_history_spec(file, names, &o)?;
        with_cx(&ctx, &s, "plot_history", |cx| {
            exec::plot_history_run(cx, &spec, &call_at)
        })
    };
    let p = plot_history.clone();
    engine.register_fn(
        "plot_history",
        move |ctx: NativeCallContext, file: &str, names: Array| p(ctx, file, names, Map::new()),
    );
    let p = plot_history.clone();
    engine.register_fn(
        "plot_history",
        move |ctx: NativeCallContext, file: &str, name: &str, o: Map| {
            p(ctx, file, vec![Dynamic::from(name.to_string())], o)
        },
    );
    let p = plot_history.clone();
    engine.register_fn(
        "plot_history",
        move |ctx: NativeCallContext, file: &str, name: &str| {
            p(ctx, file, vec![Dynamic::from(name.to_string())], Map::new())
        },
    );
    engine.register_fn("plot_history", plot_history);
    let s = sh.clone();
    let plot_fluid = move |ctx: NativeCallContext, file: &str, o: Map| -> R<()> {
        let spec = plot_fluid_spec(file, &o)?;
        with_cx(&ctx, &s, "plot_fluid", |cx| {
            exec::plot_fluid_run(cx, &spec, &call_at)
        })
    };
    engine.register_fn("plot_fluid", plot_fluid.clone());
    engine.register_fn(
        "plot_fluid",
        move |ctx: NativeCallContext, file: &str| -> R<()> { plot_fluid(ctx, file, Map::new()) },
    );
    let s = sh.clone();
    let history = move |ctx: NativeCallContext, name: &str, what: Dynamic, every: INT| -> R<()> {
        let phrase = if let Some(f) = what.clone().try_cast::<FnPtr>() {
            f.fn_name().to_string()
        } else if what.is_string() {
            what.into_string().unwrap_or_default()
        } else {
            return Err("history(name, quantity, every): the quantity is a string (\"wall.stress name top\") or a function pointer (Fn(\"f\"))".into());
        };
        let spec = HistorySpec::from_phrase(name, &phrase, every).map_err(|e| e.message)?;
        with_cx(&ctx, &s, "history", |cx| {
            exec::history_add_run(cx, &spec, &call_at)
        })
    };
    engine.register_fn("history", history.clone());
    engine.register_fn(
        "history",
        move |ctx: NativeCallContext, name: &str, what: Dynamic| history(ctx, name, what, 10),
    );
    let s = sh.clone();
    engine.register_fn("save", move |ctx: NativeCallContext, file: &str| -> R<()> {
        with_cx(&ctx, &s, "save", |cx| {
            exec::model_save_run(cx, file, &call_at)
        })
    });
    let s = sh.clone();
    engine.register_fn(
        "restore",
        move |ctx: NativeCallContext, file: &str| -> R<()> {
            with_cx(&ctx, &s, "restore", |cx| {
                exec::model_restore_run(cx, file, &call_at)
            })
        },
    );
    let s = sh.clone();
    let export_vtk = move |ctx: NativeCallContext, prefix: &str, o: Map| -> R<()> {
        let spec = vtk_spec(prefix, &o)?;
        with_cx(&ctx, &s, "export_vtk", |cx| {
            exec::export_vtk_run(cx, &spec, &call_at)
        })
    };
    let e = export_vtk.clone();
    engine.register_fn(
        "export_vtk",
        move |ctx: NativeCallContext, prefix: &str| -> R<()> { e(ctx, prefix, Map::new()) },
    );
    let e = export_vtk.clone();
    engine.register_fn(
        "export_vtk",
        move |ctx: NativeCallContext, prefix: &str, every: INT| -> R<()> {
            e(
                ctx,
                prefix,
                Map::from_iter([("every".into(), Dynamic::from(every))]),
            )
        },
    );
    engine.register_fn("export_vtk", export_vtk);
    let s = sh.clone();
    let export_hdf5 = move |ctx: NativeCallContext, file: &str, o: Map| -> R<()> {
        let spec = hdf5_spec(file, &o)?;
        with_cx(&ctx, &s, "export_hdf5", |cx| {
            exec::export_hdf5_run(cx, &spec, &call_at)
        })
    };
    let e = export_hdf5.clone();
    engine.register_fn(
        "export_hdf5",
        move |ctx: NativeCallContext, file: &str| -> R<()> { e(ctx, file, Map::new()) },
    );
    engine.register_fn("export_hdf5", export_hdf5);
    let s = sh.clone();
    engine.register_fn("history_values", move |name: &str| -> R<Array> {
        let m = s.model.try_borrow().map_err(|_| "the model is busy")?;
        let h = m
            .output
            .histories
            .get(name)
            .ok_or_else(|| format!("no history named '{name}'"))?;
        Ok(h.values.iter().map(|&v| Dynamic::from(v)).collect())
    });
}
