//! The scripting side of save files and the output Rhai functions.
//!
//! - [`save_state`] / [`restore_state`]: the Rhai globals (as plain [`Value`]s), the sources of
//!   the persistent functions (re-compiled on restore: their functions and top-level imports
//!   come back, their statements are not run again), and the callbacks.
//! - Rhai functions `plot_balls`, `plot_history`, `history`, `save`, `restore`, `export_vtk`,
//!   `export_hdf5`: each builds the equivalent command and runs it through the executor, so
//!   the command language and Rhai share one implementation and one set of checks.

use super::api::{BallRef, Vec3R, WallRef};
use super::{Callback, Globals, SessionHost, Shared};
use crate::exec;
use crate::io::save::{CallbackSpec, GlobalVar, HostState, Value};
use rhai::{
    Array, Blob, Dynamic, Engine, EvalAltResult, FnPtr, ImmutableString, Map, NativeCallContext,
    Stmt, AST, INT,
};
use std::collections::HashMap;
use std::rc::Rc;

type R<T> = Result<T, Box<EvalAltResult>>;

/// A Rhai value as plain data; `Err` names the type that cannot be saved.
pub fn to_saved(v: &Dynamic) -> Result<Value, String> {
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
    Err(v.type_name().to_string())
}

/// A saved value back as a Rhai value.
pub fn from_saved(v: &Value) -> Result<Dynamic, String> {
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
                id: key.parse().map_err(|_| format!("bad ball id '{key}'"))?,
            }),
            "Wall" => Dynamic::from(WallRef {
                name: key.as_str().into(),
            }),
            "Fn" => Dynamic::from(FnPtr::new(key.as_str()).map_err(|e| e.to_string())?),
            other => return Err(format!("unknown saved handle type '{other}'")),
        },
    })
}

/// The host's part of a save file; globals holding values that cannot be saved (contact
/// snapshots, closures) are left out with a note.
pub(super) fn save_state(h: &SessionHost) -> Result<(HostState, Vec<String>), String> {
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
pub(super) fn restore_state(h: &SessionHost, s: &HostState) -> Result<(), String> {
    // Functions and imports.
    let mut lib = AST::empty();
    let mut imports: Vec<Stmt> = Vec::new();
    let mut fn_names: Vec<(String, usize)> = Vec::new();
    for (k, src) in s.function_sources.iter().enumerate() {
        let ast = h
            .engine
            .compile(src)
            .map_err(|e| format!("saved Rhai source {} does not compile: {e}", k + 1))?;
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
        let v = from_saved(&g.value).map_err(|e| format!("global `{}`: {e}", g.name))?;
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
            return Err(format!(
                "callback `{}` names no saved function of no argument",
                c.function
            ));
        }
        let f = FnPtr::new(c.function.as_str()).map_err(|e| e.to_string())?;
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

/// Quote a file name or title for command text.
fn quote(s: &str) -> R<String> {
    if !s.contains('"') {
        Ok(format!("\"{s}\""))
    } else if !s.contains('\'') {
        Ok(format!("'{s}'"))
    } else {
        Err(format!("a name with both kinds of quotes cannot be used: {s}").into())
    }
}

fn num(d: &Dynamic, what: &str) -> R<f64> {
    super::api::as_f64(d)
        .ok_or_else(|| format!("`{what}` must be a number, got {}", d.type_name()).into())
}

fn nums(d: &Dynamic, what: &str, n: &[usize]) -> R<Vec<f64>> {
    let v: Vec<f64> = if let Ok(a) = d.as_array_ref() {
        a.iter().map(|x| num(x, what)).collect::<R<Vec<f64>>>()?
    } else {
        vec![num(d, what)?]
    };
    if !n.contains(&v.len()) {
        return Err(format!(
            "`{what}` takes {} numbers, got {}",
            n.iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(" or "),
            v.len()
        )
        .into());
    }
    Ok(v)
}

fn run(ctx: &NativeCallContext, sh: &Rc<Shared>, name: &str, text: &str) -> R<()> {
    let mut host = SessionHost::new(ctx.engine(), sh.clone());
    exec::run_source(&format!("<{name}>"), text, &sh.model, &mut host).map_err(|e| host.to_rhai(e))
}

/// The command text of `plot_balls(file, #{...})`.
fn plot_balls_command(file: &str, o: &Map) -> R<String> {
    let mut c = String::from("plot balls");
    for (k, v) in o.iter() {
        match k.as_str().replace('_', "-").as_str() {
            "color-by" | "color" | "colour-by" => c.push_str(&format!(" color-by {}", v.clone().into_string().map_err(|_| "`color_by` must be a string")?)),
            "view" => c.push_str(&format!(" view {}", v.clone().into_string().map_err(|_| "`view` must be a string")?)),
            "forces" => {
                if v.as_bool().map_err(|_| "`forces` must be true or false")? {
                    c.push_str(" forces")
                }
            }
            "bonds" => {
                if v.as_bool().map_err(|_| "`bonds` must be true or false")? {
                    c.push_str(" bonds")
                }
            }
            "velocity" | "arrows" => {
                if v.as_bool().map_err(|_| "`velocity` must be true or false")? {
                    c.push_str(" velocity")
                }
            }
            "slice" => {
                let s = nums(v, "slice", &[2])?;
                c.push_str(&format!(" slice {:?} {:?}", s[0], s[1]));
            }
            "limits" | "range" => {
                let s = nums(v, "limits", &[2])?;
                c.push_str(&format!(" limits {:?} {:?}", s[0], s[1]));
            }
            "size" | "width" => {
                let s = nums(v, "size", &[1, 2])?;
                c.push_str(" size");
                for x in s {
                    c.push_str(&format!(" {}", x.round() as i64));
                }
            }
            "title" => c.push_str(&format!(" title {}", quote(&v.to_string())?)),
            other => {
                return Err(format!(
                    "plot_balls: unknown option `{other}` (color_by, forces, bonds, velocity, view, slice, limits, size, title)"
                )
                .into())
            }
        }
    }
    c.push_str(&format!(" file {}", quote(file)?));
    Ok(c)
}

/// The typed spec of `export_html(file, #{...})`: the options of `export html` as map keys
/// (`color_by`, `forces`, `walls`, `series`, `every`, and `group` for a range of one group).
fn html_spec(file: &str, o: &Map, sh: &Shared) -> R<crate::view::HtmlSpec> {
    let mut spec = crate::view::HtmlSpec::new(file);
    let flag = |v: &Dynamic, k: &str| -> R<bool> {
        v.as_bool().map_err(|_| {
            format!(
                "export_html: `{k}` must be true or false, got a {}",
                v.type_name()
            )
            .into()
        })
    };
    for (k, v) in o.iter() {
        match k.as_str().replace('-', "_").as_str() {
            "color_by" | "colour_by" | "color" => {
                let w = v.clone().into_string().map_err(|_| "export_html: `color_by` must be a string")?;
                spec.color_by = crate::plot::ColorBy::parse(&w).map_err(|e| format!("export_html: {e}"))?;
            }
            "forces" => spec.forces = flag(v, "forces")?,
            "walls" => spec.walls = flag(v, "walls")?,
            "series" => spec.series = flag(v, "series")?,
            "every" => {
                let n = v.as_int().map_err(|_| "export_html: `every` must be an integer (steps)")?;
                if n < 0 {
                    return Err(format!("export_html: `every` must be >= 0, got {n}").into());
                }
                spec.every = n as u64;
            }
            "group" => {
                let g = v.clone().into_string().map_err(|_| "export_html: `group` must be a string")?;
                let m = sh.model.try_borrow().map_err(|_| "the model is busy")?;
                let w = &m.world;
                let gid = w.find_group(&g).ok_or_else(|| format!("export_html: no ball group is named '{g}'"))?;
                spec.ids = Some((0..w.balls.len()).filter(|&i| w.balls.group[i] == gid).map(|i| w.balls.id[i]).collect());
            }
            other => return Err(format!("export_html: unknown option `{other}` (color_by, forces, walls, series, every, group)").into()),
        }
    }
    Ok(spec)
}

/// Registers the output functions.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn(
        "export_html",
        move |ctx: NativeCallContext, file: &str, o: Map| -> R<()> {
            let spec = html_spec(file, &o, &s)?;
            super::api::with_cx(&ctx, &s, "export_html", |cx| {
                exec::export_html_spec(cx, spec, crate::lang::Span::new(1, 1, 1))
            })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "export_html",
        move |ctx: NativeCallContext, file: &str| -> R<()> {
            let spec = html_spec(file, &Map::new(), &s)?;
            super::api::with_cx(&ctx, &s, "export_html", |cx| {
                exec::export_html_spec(cx, spec, crate::lang::Span::new(1, 1, 1))
            })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "plot_balls",
        move |ctx: NativeCallContext, file: &str, o: Map| -> R<()> {
            let text = plot_balls_command(file, &o)?;
            run(&ctx, &s, "plot_balls", &text)
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "plot_balls",
        move |ctx: NativeCallContext, file: &str| -> R<()> {
            let text = plot_balls_command(file, &Map::new())?;
            run(&ctx, &s, "plot_balls", &text)
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "plot_history",
        move |ctx: NativeCallContext, file: &str, names: Array| -> R<()> {
            if names.is_empty() {
                return Err("plot_history: give at least one history name".into());
            }
            let mut c = String::from("plot history");
            for n in names {
                c.push(' ');
                c.push_str(&quote(
                    &n.into_string()
                        .map_err(|_| "plot_history: history names are strings")?,
                )?);
            }
            c.push_str(&format!(" file {}", quote(file)?));
            run(&ctx, &s, "plot_history", &c)
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "plot_history",
        move |ctx: NativeCallContext, file: &str, name: &str| -> R<()> {
            run(
                &ctx,
                &s,
                "plot_history",
                &format!("plot history {} file {}", quote(name)?, quote(file)?),
            )
        },
    );
    let s = sh.clone();
    let history = move |ctx: NativeCallContext, name: &str, what: Dynamic, every: INT| -> R<()> {
        let q = if let Some(f) = what.clone().try_cast::<FnPtr>() {
            f.fn_name().to_string()
        } else if what.is_string() {
            what.into_string().unwrap_or_default()
        } else {
            return Err("history(name, quantity, every): the quantity is a string (\"wall.stress name top\") or a function pointer (Fn(\"f\"))".into());
        };
        if every < 1 {
            return Err(format!("history: `every` must be >= 1, got {every}").into());
        }
        run(
            &ctx,
            &s,
            "history",
            &format!("history add name {} {q} every {every}", quote(name)?),
        )
    };
    engine.register_fn("history", history.clone());
    engine.register_fn(
        "history",
        move |ctx: NativeCallContext, name: &str, what: Dynamic| history(ctx, name, what, 10),
    );
    let s = sh.clone();
    engine.register_fn("save", move |ctx: NativeCallContext, file: &str| -> R<()> {
        run(&ctx, &s, "save", &format!("model save {}", quote(file)?))
    });
    let s = sh.clone();
    engine.register_fn(
        "restore",
        move |ctx: NativeCallContext, file: &str| -> R<()> {
            run(
                &ctx,
                &s,
                "restore",
                &format!("model restore {}", quote(file)?),
            )
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "export_vtk",
        move |ctx: NativeCallContext, prefix: &str| -> R<()> {
            run(
                &ctx,
                &s,
                "export_vtk",
                &format!("export vtk {}", quote(prefix)?),
            )
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "export_vtk",
        move |ctx: NativeCallContext, prefix: &str, every: INT| -> R<()> {
            run(
                &ctx,
                &s,
                "export_vtk",
                &format!("export vtk {} every {every}", quote(prefix)?),
            )
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "export_hdf5",
        move |ctx: NativeCallContext, file: &str| -> R<()> {
            run(
                &ctx,
                &s,
                "export_hdf5",
                &format!("export hdf5 {}", quote(file)?),
            )
        },
    );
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
