//! Rhai functions of packing and measurement: `generate`, `distribute`, `expand`, `porosity`,
//! `measure`, `measure_create`, `contact_force_stats`, `produced_faces`, `servo_error`,
//! `ball_stresses`, and the properties `b.stress_tensor`, `w.stiffness`, `w.area`.
//! (`servo(name, stress, #{gain, vmax})` and `b.stress` are in [`super::api`]; the docs of these
//! functions are listed in [`super::api::RHAI_FUNCTIONS`].)

use super::api::with_cx;
use super::api::{BallRef, WallRef};
use super::convert::{box_of, check_keys, flag, int, num, numbers, reals, text};
use super::Shared;
use crate::core::generate::{DistributeSpec, ExpandSpec, GenerateSpec, RadiusLaw, RelaxSpec};
use crate::core::measure::{mean_stress, ContactFilter, Measurement, Region, Tensor};
use crate::core::vec3;
use crate::core::world::DEFAULT_DENSITY;
use crate::exec::{self, at_least, call_at};
use rhai::{Array, Dynamic, Engine, EvalAltResult, Map, NativeCallContext, FLOAT, INT};
use std::rc::Rc;

use super::api::{ball_index, read, write, R};

/// A core refusal with the message the command gives (Rhai adds the position).
fn plain(e: crate::core::CoreError) -> Box<EvalAltResult> {
    e.to_string().into()
}

fn core<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> Box<EvalAltResult> + '_ {
    move |e| format!("{what}: {e}").into()
}

/// A region from `#{box: [...]}` or `#{sphere: [x, y, z, r]}`.
fn region_of(m: &Map, what: &str) -> R<Option<Region>> {
    match (m.get("box"), m.get("sphere")) {
        (Some(_), Some(_)) => Err(format!("{what}: give `box` or `sphere`, not both").into()),
        (Some(b), None) => {
            let (lo, hi) = box_of(b, "box")?;
            Ok(Some(Region::cuboid(lo, hi).map_err(core(what))?))
        }
        (None, Some(s)) => {
            let v = numbers(s, 4, "sphere")?;
            Ok(Some(
                Region::sphere(vec3(v[0], v[1], v[2]), v[3]).map_err(core(what))?,
            ))
        }
        (None, None) => Ok(None),
    }
}

/// The radius law of `radius`, `gauss`, `cutoff`.
fn law_of(m: &Map, what: &str) -> R<RadiusLaw> {
    let r = m
        .get("radius")
        .ok_or_else(|| format!("{what}: `radius` is required (R or [RLO, RHI])"))?;
    let (lo, hi) = match reals(r, "radius")?.as_slice() {
        [x] => (*x, *x),
        [lo, hi] => (*lo, *hi),
        v => {
            return Err(format!(
                "{what}: `radius` must be R or [RLO, RHI], got {} numbers",
                v.len()
            )
            .into())
        }
    };
    let cutoff = match m.get("cutoff") {
        Some(c) => {
            let v = numbers(c, 2, "cutoff")?;
            Some((v[0], v[1]))
        }
        None => None,
    };
    let gauss = match m.get("gauss") {
        Some(g) => flag(g, "gauss")?,
        None => cutoff.is_some(),
    };
    if gauss {
        RadiusLaw::gauss(lo, hi, cutoff).map_err(plain)
    } else if cutoff.is_some() {
        Err(format!("{what}: `cutoff` applies to a Gaussian law (gauss: true)").into())
    } else {
        RadiusLaw::uniform(lo, hi).map_err(plain)
    }
}

/// The group name of `group` (the core creates a new one, and drops it on failure).
fn group_of(m: &Map) -> R<Option<String>> {
    m.get("group").map(|g| text(g, "group")).transpose()
}

/// `density` (kg/m³), the core's default when absent.
fn density_of(m: &Map) -> R<f64> {
    Ok(m.get("density")
        .map(|d| num(d, "density"))
        .transpose()?
        .unwrap_or(DEFAULT_DENSITY))
}

fn seed_of(m: &Map) -> R<Option<u64>> {
    match m.get("seed") {
        None => Ok(None),
        Some(s) => {
            let v = int(s, "seed")?;
            at_least("seed", v, 0)
                .map(Some)
                .map_err(|e| e.message.into())
        }
    }
}

fn tensor(t: &Tensor) -> Array {
    t.iter()
        .map(|row| Dynamic::from_array(row.iter().map(|&x| Dynamic::from_float(x)).collect()))
        .collect()
}

fn measurement_map(m: &Measurement) -> Map {
    let mut out = Map::new();
    out.insert("porosity".into(), m.porosity.into());
    out.insert("coordination".into(), m.coordination.into());
    out.insert("stress".into(), Dynamic::from_array(tensor(&m.stress)));
    out.insert("mean_stress".into(), mean_stress(&m.stress).into());
    out.insert("balls".into(), (m.balls as INT).into());
    out.insert("contacts".into(), (m.contacts as INT).into());
    out.insert("volume".into(), m.volume.into());
    out
}

/// A count option of at least `min`, with the command's message.
fn count(m: &Map, key: &'static str, min: i64) -> R<Option<u64>> {
    m.get(key)
        .map(|v| at_least(key, int(v, key)?, min).map_err(|e| e.message.into()))
        .transpose()
}

fn generate(ctx: &NativeCallContext, sh: &Rc<Shared>, m: Map) -> R<Map> {
    const WHAT: &str = "generate";
    check_keys(
        &m,
        &[
            "number", "radius", "gauss", "cutoff", "box", "tries", "group", "seed", "density",
        ],
        WHAT,
    )?;
    if !m.contains_key("number") {
        return Err("generate: `number` is required".into());
    }
    let spec = GenerateSpec {
        number: count(&m, "number", 1)?.expect("present") as usize,
        radius: law_of(&m, WHAT)?,
        bounds: m.get("box").map(|b| box_of(b, "box")).transpose()?,
        tries: count(&m, "tries", 1)?,
        group: group_of(&m)?,
        density: density_of(&m)?,
        seed: seed_of(&m)?,
    };
    let rep = with_cx(ctx, sh, WHAT, |cx| exec::generate_run(cx, &spec, &call_at))?;
    let mut out = Map::new();
    out.insert("placed".into(), (rep.placed as INT).into());
    out.insert("requested".into(), (rep.requested as INT).into());
    out.insert("attempts".into(), (rep.attempts as INT).into());
    out.insert("porosity".into(), rep.porosity.into());
    out.insert("first_id".into(), (rep.ids.start as INT).into());
    Ok(out)
}

fn distribute(ctx: &NativeCallContext, sh: &Rc<Shared>, m: Map) -> R<Map> {
    const WHAT: &str = "distribute";
    check_keys(
        &m,
        &[
            "porosity", "radius", "gauss", "cutoff", "box", "group", "seed", "density",
        ],
        WHAT,
    )?;
    let spec = DistributeSpec {
        porosity: num(
            m.get("porosity")
                .ok_or("distribute: `porosity` is required")?,
            "porosity",
        )?,
        radius: law_of(&m, WHAT)?,
        bounds: m.get("box").map(|b| box_of(b, "box")).transpose()?,
        group: group_of(&m)?,
        density: density_of(&m)?,
        seed: seed_of(&m)?,
        relax: Some(RelaxSpec::default()),
    };
    let rep = with_cx(ctx, sh, WHAT, |cx| {
        exec::distribute_run(cx, &spec, &call_at)
    })?;
    let mut out = Map::new();
    out.insert("placed".into(), (rep.placed as INT).into());
    out.insert("porosity".into(), rep.porosity.into());
    out.insert("nominal_porosity".into(), rep.nominal_porosity.into());
    let (steps, overlap) = rep
        .relax
        .map(|r| (r.steps as INT, r.overlap))
        .unwrap_or((0, 0.0));
    out.insert("relax_steps".into(), steps.into());
    out.insert("overlap".into(), overlap.into());
    Ok(out)
}

fn expand(ctx: &NativeCallContext, sh: &Rc<Shared>, m: Map) -> R<Map> {
    const WHAT: &str = "expand";
    check_keys(
        &m,
        &["porosity", "box", "tolerance", "growth", "relax"],
        WHAT,
    )?;
    let mut spec = ExpandSpec::new(num(
        m.get("porosity").ok_or("expand: `porosity` is required")?,
        "porosity",
    )?);
    spec.bounds = m.get("box").map(|b| box_of(b, "box")).transpose()?;
    if let Some(t) = m.get("tolerance") {
        spec.tolerance = num(t, "tolerance")?;
    }
    if let Some(g) = m.get("growth") {
        spec.max_growth = num(g, "growth")?;
    }
    if let Some(r) = count(&m, "relax", 0)? {
        spec.relax_steps = r;
    }
    let rep = with_cx(ctx, sh, WHAT, |cx| exec::expand_run(cx, &spec, &call_at))?;
    let mut out = Map::new();
    out.insert("porosity".into(), rep.porosity.into());
    out.insert("porosity_start".into(), rep.porosity_start.into());
    out.insert("factor".into(), rep.factor.into());
    out.insert("rounds".into(), (rep.rounds as INT).into());
    out.insert("steps".into(), (rep.steps as INT).into());
    out.insert("converged".into(), rep.converged.into());
    Ok(out)
}

fn stats(sh: &Shared, m: Map) -> R<Map> {
    const WHAT: &str = "contact_force_stats";
    check_keys(
        &m,
        &["box", "sphere", "balls_only", "walls_only", "group", "bins"],
        WHAT,
    )?;
    let on =
        |k: &str| -> R<bool> { Ok(m.get(k).map(|v| flag(v, k)).transpose()?.unwrap_or(false)) };
    let mut filter = ContactFilter {
        region: region_of(&m, WHAT)?,
        balls_only: on("balls_only")?,
        walls_only: on("walls_only")?,
        group: None,
    };
    let bins = match m.get("bins") {
        Some(b) => {
            let v = int(b, "bins")?;
            if !(1..=100_000).contains(&v) {
                return Err(format!("{WHAT}: bins must be between 1 and 100000, got {v}").into());
            }
            v as usize
        }
        None => 10,
    };
    write(sh, |w| {
        if let Some(g) = m.get("group") {
            let name = g
                .clone()
                .into_string()
                .map_err(|t| format!("{WHAT}: group must be a string, got {t}"))?;
            filter.group = Some(
                w.find_group(&name)
                    .ok_or_else(|| format!("{WHAT}: no ball group is named '{name}'"))?,
            );
        }
        let s = w.contact_force_stats(&filter, bins).map_err(core(WHAT))?;
        let mut out = Map::new();
        out.insert("count".into(), (s.count as INT).into());
        out.insert("mean".into(), s.mean.into());
        out.insert("max".into(), s.max.into());
        out.insert("min".into(), s.min.into());
        out.insert("std".into(), s.std.into());
        out.insert("mean_normal".into(), s.mean_normal.into());
        out.insert(
            "histogram".into(),
            Dynamic::from_array(
                s.histogram
                    .iter()
                    .map(|&c| Dynamic::from(c as INT))
                    .collect(),
            ),
        );
        out.insert("bin_width".into(), s.bin_width.into());
        Ok(out)
    })
}

/// Registers the functions and properties.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn("generate", move |ctx: NativeCallContext, m: Map| {
        generate(&ctx, &s, m)
    });
    let s = sh.clone();
    engine.register_fn("distribute", move |ctx: NativeCallContext, m: Map| {
        distribute(&ctx, &s, m)
    });
    let s = sh.clone();
    engine.register_fn("expand", move |ctx: NativeCallContext, m: Map| {
        expand(&ctx, &s, m)
    });
    let s = sh.clone();
    engine.register_fn("expand", move |ctx: NativeCallContext, p: Dynamic| {
        let mut m = Map::new();
        m.insert("porosity".into(), p);
        expand(&ctx, &s, m)
    });
    let s = sh.clone();
    engine.register_fn("porosity", move || -> R<FLOAT> {
        read(&s, |w| {
            if !w.domain().bounded {
                return Err("porosity(): no domain; give #{box: [...]} or #{sphere: [...]}".into());
            }
            let r = Region::cuboid(w.domain().lo, w.domain().hi).map_err(core("porosity"))?;
            w.porosity(&r).map_err(core("porosity"))
        })
    });
    let s = sh.clone();
    engine.register_fn("porosity", move |m: Map| -> R<FLOAT> {
        check_keys(&m, &["box", "sphere"], "porosity")?;
        let r = region_of(&m, "porosity")?
            .ok_or("porosity: give #{box: [xl,xu,yl,yu,zl,zu]} or #{sphere: [x,y,z,r]}")?;
        read(&s, |w| w.porosity(&r).map_err(core("porosity")))
    });
    let s = sh.clone();
    engine.register_fn("measure", move |name: &str| -> R<Map> {
        write(&s, |w| {
            Ok(measurement_map(&w.measure(name).map_err(core("measure"))?))
        })
    });
    let s = sh.clone();
    engine.register_fn("measure", move |m: Map| -> R<Map> {
        check_keys(&m, &["box", "sphere"], "measure")?;
        let r = region_of(&m, "measure")?
            .ok_or("measure: give a region name, #{box: [...]} or #{sphere: [...]}")?;
        write(&s, |w| {
            Ok(measurement_map(
                &w.measure_region(&r).map_err(core("measure"))?,
            ))
        })
    });
    let s = sh.clone();
    engine.register_fn("measure_create", move |name: &str, m: Map| -> R<()> {
        check_keys(&m, &["box", "sphere"], "measure_create")?;
        let r = region_of(&m, "measure_create")?
            .ok_or("measure_create: give #{box: [...]} or #{sphere: [...]}")?;
        write(&s, |w| {
            w.add_measure(name, r)
                .map(|_| ())
                .map_err(core("measure_create"))
        })
    });
    let s = sh.clone();
    engine.register_fn("contact_force_stats", move || stats(&s, Map::new()));
    let s = sh.clone();
    engine.register_fn("contact_force_stats", move |m: Map| stats(&s, m));
    let s = sh.clone();
    engine.register_fn("produced_faces", move || -> R<Map> {
        read(&s, |w| {
            let mut out = Map::new();
            for (face, n) in crate::lang::registry::FACES
                .iter()
                .zip(w.produced_per_face())
            {
                out.insert((*face).into(), (n as INT).into());
            }
            Ok(out)
        })
    });
    let s = sh.clone();
    engine.register_fn("domain_box", move || -> R<Dynamic> {
        read(&s, |w| {
            if !w.domain().bounded {
                return Ok(Dynamic::UNIT);
            }
            let (lo, hi) = (w.domain().lo, w.domain().hi);
            Ok(Dynamic::from_array(
                [lo.x, hi.x, lo.y, hi.y, lo.z, hi.z]
                    .iter()
                    .map(|&x| Dynamic::from_float(x))
                    .collect(),
            ))
        })
    });
    let s = sh.clone();
    engine.register_fn("servo_error", move || -> R<Dynamic> {
        read(&s, |w| {
            Ok(w.servo_error()
                .map(Dynamic::from_float)
                .unwrap_or(Dynamic::UNIT))
        })
    });
    let s = sh.clone();
    engine.register_fn("ball_stresses", move || -> R<Array> {
        write(&s, |w| {
            Ok(w.ball_stresses()
                .map_err(core("ball_stresses"))?
                .iter()
                .map(|t| Dynamic::from_float(mean_stress(t)))
                .collect())
        })
    });
    let s = sh.clone();
    engine.register_get("stress_tensor", move |b: &mut BallRef| -> R<Array> {
        read(&s, |w| {
            let i = ball_index(w, b.id)?;
            Ok(tensor(&w.ball_stress(i)))
        })
    });
    let s = sh.clone();
    engine.register_get("stiffness", move |h: &mut WallRef| -> R<FLOAT> {
        read(&s, |w| {
            let k = w
                .wall_index(&h.name)
                .ok_or_else(|| format!("no wall is named '{}'", h.name))?;
            Ok(w.walls()[k].stiffness_sum)
        })
    });
    let s = sh.clone();
    engine.register_get("area", move |h: &mut WallRef| -> R<Dynamic> {
        read(&s, |w| {
            let k = w
                .wall_index(&h.name)
                .ok_or_else(|| format!("no wall is named '{}'", h.name))?;
            Ok(w.wall_area(k)
                .map(Dynamic::from_float)
                .unwrap_or(Dynamic::UNIT))
        })
    });
}
