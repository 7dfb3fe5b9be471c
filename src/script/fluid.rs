//! Rhai functions of the fluid coupling: `pressure_gradient`, `fluid_grid`, `fluid_off`,
//! `fluid_update`, the per-cell readers `fluid_cells`, `fluid_cell`, `fluid_field`, and the ball
//! property `force_fluid`.

use super::api::with_cx;
use super::api::BallRef;
use super::convert::{box_of, check_keys, int, num, to_vec3, v3r};
use super::Shared;
use crate::core::fluid::{CellInfo, Face, GradientSettings, GridSettings, Porosity};
use crate::core::Vec3;
use crate::exec::{self, at_least, call_at};
use rhai::{Array, Dynamic, Engine, EvalAltResult, Map, NativeCallContext, INT};
use std::rc::Rc;

use super::api::{ball_index, read, write, R};

fn vr(v: &Vec3) -> Dynamic {
    Dynamic::from(v3r(v))
}

fn cells(d: &Dynamic) -> R<[usize; 3]> {
    let v = d
        .as_array_ref()
        .map_err(|t| format!("`cells` must be an array of 3 integers, got {t}"))?
        .iter()
        .map(|x| int(x, "cells"))
        .collect::<R<Vec<i64>>>()?;
    exec::cells(&v).map_err(|e| e.message.into())
}

fn face_pressure(d: &Dynamic, what: &str) -> R<(Face, f64)> {
    let a = d
        .as_array_ref()
        .map_err(|_| format!("{what} must be [face, pressure], e.g. [\"x-low\", 1e5]"))?;
    if a.len() != 2 {
        return Err(format!("{what} must be [face, pressure]").into());
    }
    let name = a[0]
        .clone()
        .into_string()
        .map_err(|t| format!("{what}: the face must be a string, got {t}"))?;
    let face = Face::parse(&name).ok_or_else(|| {
        format!("{what}: unknown face '{name}' (x-low, x-high, y-low, y-high, z-low, z-high)")
    })?;
    Ok((face, num(&a[1], what)?))
}

fn interval(d: &Dynamic) -> R<u64> {
    at_least("interval", int(d, "interval")?, 1).map_err(|e| e.message.into())
}

fn porosity(d: &Dynamic) -> R<Porosity> {
    if let Ok(s) = d.clone().into_string() {
        if s.eq_ignore_ascii_case("local") {
            return Ok(Porosity::Local);
        }
        return Err(format!("porosity must be a number or \"local\", got \"{s}\"").into());
    }
    Ok(Porosity::Fixed(num(d, "porosity")?))
}

fn gradient_settings(g: Vec3, opts: Option<&Dynamic>) -> R<GradientSettings> {
    let mut s = GradientSettings::new(g);
    match opts {
        None => {}
        Some(d) if d.is_map() => {
            let m = d.clone().cast::<Map>();
            check_keys(
                &m,
                &["porosity", "cells", "box", "interval"],
                "pressure_gradient",
            )?;
            if let Some(p) = m.get("porosity") {
                s.porosity = porosity(p)?;
            }
            if let Some(c) = m.get("cells") {
                s.cells = Some(cells(c)?);
            }
            if let Some(b) = m.get("box") {
                s.region = Some(box_of(b, "box")?);
            }
            if let Some(i) = m.get("interval") {
                s.interval = interval(i)?;
            }
        }
        Some(d) => s.porosity = porosity(d)?,
    }
    Ok(s)
}

fn grid_settings(m: &Map) -> R<GridSettings> {
    check_keys(
        m,
        &[
            "cells",
            "viscosity",
            "density",
            "inlet",
            "outlet",
            "interval",
            "box",
            "tolerance",
            "iterations",
        ],
        "fluid_grid",
    )?;
    let need = |k: &str| {
        m.get(k)
            .ok_or_else(|| -> Box<EvalAltResult> { format!("fluid_grid needs `{k}`").into() })
    };
    let mut s = GridSettings::new(
        cells(need("cells")?)?,
        num(need("viscosity")?, "viscosity")?,
        num(need("density")?, "density")?,
    );
    if let Some(d) = m.get("inlet") {
        s.inlet = Some(face_pressure(d, "inlet")?);
    }
    if let Some(d) = m.get("outlet") {
        s.outlet = Some(face_pressure(d, "outlet")?);
    }
    if let Some(d) = m.get("interval") {
        s.interval = interval(d)?;
    }
    if let Some(d) = m.get("box") {
        s.region = Some(box_of(d, "box")?);
    }
    if let Some(d) = m.get("tolerance") {
        s.tolerance = num(d, "tolerance")?;
    }
    if let Some(d) = m.get("iterations") {
        s.max_iterations = at_least("iterations", int(d, "iterations")?, 1)
            .map_err(|e| e.message.clone())? as usize;
    }
    Ok(s)
}

fn cell_map(c: &CellInfo) -> Map {
    let mut m = Map::new();
    m.insert("index".into(), (c.index as INT).into());
    m.insert("i".into(), (c.ijk[0] as INT).into());
    m.insert("j".into(), (c.ijk[1] as INT).into());
    m.insert("k".into(), (c.ijk[2] as INT).into());
    m.insert("centre".into(), vr(&c.centre));
    m.insert("porosity".into(), c.porosity.into());
    m.insert("pressure".into(), c.pressure.into());
    m.insert("gradient".into(), vr(&c.gradient));
    m.insert("velocity".into(), vr(&c.velocity));
    m.insert("ball_velocity".into(), vr(&c.ball_velocity));
    m.insert("beta".into(), c.beta.into());
    m
}

fn no_grid() -> Box<EvalAltResult> {
    "no fluid grid (use `fluid grid ...`, or `fluid gradient ... porosity local`)".into()
}

/// Registers the fluid functions.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn(
        "pressure_gradient",
        move |ctx: NativeCallContext, g: Dynamic| -> R<()> {
            let st = gradient_settings(to_vec3(&g, "pressure_gradient")?, None)?;
            with_cx(&ctx, &s, "pressure_gradient", |cx| {
                exec::fluid_gradient_run(cx, st, &call_at)
            })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "pressure_gradient",
        move |ctx: NativeCallContext, g: Dynamic, o: Dynamic| -> R<()> {
            let st = gradient_settings(to_vec3(&g, "pressure_gradient")?, Some(&o))?;
            with_cx(&ctx, &s, "pressure_gradient", |cx| {
                exec::fluid_gradient_run(cx, st, &call_at)
            })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "fluid_grid",
        move |ctx: NativeCallContext, m: Map| -> R<()> {
            let st = grid_settings(&m)?;
            with_cx(&ctx, &s, "fluid_grid", |cx| {
                exec::fluid_grid_run(cx, st, &call_at)
            })
        },
    );
    let s = sh.clone();
    engine.register_fn("fluid_off", move || -> R<()> {
        write(&s, |w| {
            w.fluid_off();
            Ok(())
        })
    });
    let s = sh.clone();
    engine.register_fn("fluid_update", move || -> R<()> {
        write(&s, |w| w.update_fluid().map_err(|e| e.to_string().into()))
    });
    let s = sh.clone();
    engine.register_fn("fluid_cells", move || -> R<Dynamic> {
        read(&s, |w| {
            let Some(g) = w.fluid().and_then(|f| f.grid.as_ref()) else {
                return Ok(Dynamic::UNIT);
            };
            let mut m = Map::new();
            m.insert("nx".into(), (g.n[0] as INT).into());
            m.insert("ny".into(), (g.n[1] as INT).into());
            m.insert("nz".into(), (g.n[2] as INT).into());
            m.insert("count".into(), (g.len() as INT).into());
            m.insert("lo".into(), vr(&g.lo));
            m.insert("hi".into(), vr(&g.hi));
            m.insert("size".into(), vr(&g.h));
            Ok(m.into())
        })
    });
    let s = sh.clone();
    engine.register_fn("fluid_cell", move |i: INT, j: INT, k: INT| -> R<Map> {
        read(&s, |w| {
            let f = w.fluid().ok_or_else(no_grid)?;
            let g = f.grid.as_ref().ok_or_else(no_grid)?;
            let ok = |v: INT, n: usize| v >= 0 && (v as usize) < n;
            if !(ok(i, g.n[0]) && ok(j, g.n[1]) && ok(k, g.n[2])) {
                return Err(format!(
                    "cell ({i}, {j}, {k}) outside the grid of {} x {} x {}",
                    g.n[0], g.n[1], g.n[2]
                )
                .into());
            }
            Ok(cell_map(
                &f.cell(g.index(i as usize, j as usize, k as usize))
                    .expect("inside"),
            ))
        })
    });
    let s = sh.clone();
    engine.register_fn("fluid_cell", move |c: INT| -> R<Map> {
        read(&s, |w| {
            let f = w.fluid().ok_or_else(no_grid)?;
            let g = f.grid.as_ref().ok_or_else(no_grid)?;
            if c < 0 || c as usize >= g.len() {
                return Err(format!("cell {c} outside the grid of {} cells", g.len()).into());
            }
            Ok(cell_map(&f.cell(c as usize).expect("inside")))
        })
    });
    let s = sh.clone();
    engine.register_fn("fluid_field", move |name: &str| -> R<Array> {
        read(&s, |w| {
            let f = w.fluid().ok_or_else(no_grid)?;
            let g = f.grid.as_ref().ok_or_else(no_grid)?;
            let cl = &f.cells;
            let vel = |c: usize| cl.velocity.get(c).copied().unwrap_or_else(Vec3::zeros);
            let get: Box<dyn Fn(usize) -> f64> = match name.to_ascii_lowercase().as_str() {
                "porosity" => Box::new(|c| cl.porosity[c]),
                "pressure" => Box::new(|c| cl.pressure[c]),
                "solid" => Box::new(|c| cl.solid[c]),
                "beta" => Box::new(move |c| cl.beta.get(c).copied().unwrap_or(0.0)),
                "speed" => Box::new(move |c| vel(c).norm()),
                "velocity-x" => Box::new(move |c| vel(c).x),
                "velocity-y" => Box::new(move |c| vel(c).y),
                "velocity-z" => Box::new(move |c| vel(c).z),
                "gradient-x" => Box::new(|c| cl.gradient[c].x),
                "gradient-y" => Box::new(|c| cl.gradient[c].y),
                "gradient-z" => Box::new(|c| cl.gradient[c].z),
                other => {
                    return Err(format!(
                        "unknown fluid field '{other}' (porosity, pressure, speed, velocity-x|y|z, gradient-x|y|z, beta, solid)"
                    )
                    .into())
                }
            };
            Ok((0..g.len()).map(|c| Dynamic::from(get(c))).collect())
        })
    });
    let s = sh.clone();
    engine.register_get("force_fluid", move |b: &mut BallRef| -> R<Dynamic> {
        read(&s, |w| {
            let i = ball_index(w, b.id)?;
            Ok(vr(&w.fluid_force(i)))
        })
    });
}
