//! `ball generate`, `ball distribute`, `ball expand`, `measure create`, `measure list`: the
//! command side of [`crate::core::generate`] and [`crate::core::measure`].

use super::spec::{command_at, At};
use super::{Cx, ExecResult};
use crate::core::generate::{
    DistributeReport, DistributeSpec, ExpandReport, ExpandSpec, GenerateReport, GenerateSpec,
    RadiusLaw, RelaxSpec,
};
use crate::core::measure::{Measurement, Region, Tensor};
use crate::core::world::DEFAULT_DENSITY;
use crate::core::{vec3, Vec3};
use crate::io::progress::Progress;
use crate::lang::Command;

pub(super) fn box_of(cmd: &Command) -> Option<(Vec3, Vec3)> {
    cmd.reals("box")
        .filter(|e| e.len() == 6)
        .map(|e| (vec3(e[0], e[2], e[4]), vec3(e[1], e[3], e[5])))
}

/// The radius law of `radius RLO [RHI] [gauss [cutoff LO HI]]`.
fn radius_law(cmd: &Command, cx: &Cx) -> ExecResult<RadiusLaw> {
    let a = cmd.get("radius").expect("required");
    let r = a.value.as_reals().unwrap_or_default();
    let (lo, hi) = (
        r.first().copied().unwrap_or(f64::NAN),
        r.get(1)
            .copied()
            .unwrap_or(r.first().copied().unwrap_or(f64::NAN)),
    );
    let law = match cmd.get("gauss") {
        Some(g) => {
            let cutoff = match g.get("cutoff") {
                Some(c) => {
                    let v = c.value.as_reals().unwrap_or_default();
                    Some((
                        v.first().copied().unwrap_or(f64::NAN),
                        v.get(1).copied().unwrap_or(f64::NAN),
                    ))
                }
                None => None,
            };
            RadiusLaw::gauss(lo, hi, cutoff)
        }
        None => RadiusLaw::uniform(lo, hi),
    };
    law.map_err(|e| cx.core_at(&command_at(cmd), e))
}

/// The group of `group G`, for a spec (the core creates it, and drops it on failure).
pub(super) fn group_name(cmd: &Command) -> Option<String> {
    cmd.str("group").map(str::to_string)
}

pub(super) fn count(cmd: &Command, name: &str, cx: &Cx) -> ExecResult<Option<u64>> {
    if cmd.get(name).is_none() {
        return Ok(None);
    }
    super::int_at_least(cmd, name, 1, cx).map(Some)
}

/// `seed S` (an integer >= 0).
fn seed(cmd: &Command, cx: &Cx) -> ExecResult<Option<u64>> {
    if cmd.get("seed").is_none() {
        return Ok(None);
    }
    super::int_at_least(cmd, "seed", 0, cx).map(Some)
}

pub(super) fn generate(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = GenerateSpec {
        number: count(cmd, "number", cx)?.expect("required") as usize,
        radius: radius_law(cmd, cx)?,
        bounds: box_of(cmd),
        tries: count(cmd, "tries", cx)?,
        group: group_name(cmd),
        density: cmd.real("density").unwrap_or(DEFAULT_DENSITY),
        seed: seed(cmd, cx)?,
    };
    generate_run(cx, &spec, &command_at(cmd)).map(|_| ())
}

/// Run `ball generate` / Rhai `generate`: place the balls with a progress display and print
/// the report. A refusal changes nothing (no group, no seed, no ball).
pub fn generate_run(cx: &mut Cx, spec: &GenerateSpec, at: At) -> ExecResult<GenerateReport> {
    let mut progress = Progress::new("generate", Some(spec.number as u64), "balls");
    let r = cx
        .model
        .borrow_mut()
        .world
        .generate_observed(spec, &mut |placed| progress.set(placed as u64));
    progress.finish();
    let rep = r.map_err(|e| cx.core_at(at, e))?;
    cx.print(rep.message());
    Ok(rep)
}

pub(super) fn distribute(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = DistributeSpec {
        porosity: cmd.real("porosity").unwrap_or(f64::NAN),
        radius: radius_law(cmd, cx)?,
        bounds: box_of(cmd),
        group: group_name(cmd),
        density: cmd.real("density").unwrap_or(DEFAULT_DENSITY),
        seed: seed(cmd, cx)?,
        relax: Some(RelaxSpec::default()),
    };
    distribute_run(cx, &spec, &command_at(cmd)).map(|_| ())
}

/// Run `ball distribute` / Rhai `distribute` and print the report. The relaxation steps the
/// model: a refused step leaves the balls placed so far.
pub fn distribute_run(cx: &mut Cx, spec: &DistributeSpec, at: At) -> ExecResult<DistributeReport> {
    let r = cx.model.borrow_mut().world.distribute(spec);
    let rep = r.map_err(|e| cx.core_at(at, e))?;
    let relax = rep
        .relax
        .as_ref()
        .map(|r| {
            format!(
                "; relaxed {} steps, mean overlap {:.2e} of the smaller radius{}",
                r.steps,
                r.overlap,
                if r.converged {
                    ""
                } else {
                    " (warning: not below the target 5e-3)"
                }
            )
        })
        .unwrap_or_default();
    cx.print(format!(
        "distributed {} balls: porosity {:.4} without overlaps, {:.4} measured{relax}",
        rep.placed, rep.nominal_porosity, rep.porosity
    ));
    Ok(rep)
}

pub(super) fn expand(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let mut spec = ExpandSpec::new(cmd.real("porosity").unwrap_or(f64::NAN));
    spec.bounds = box_of(cmd);
    if let Some(t) = cmd.real("tolerance") {
        spec.tolerance = t;
    }
    if let Some(g) = cmd.real("growth") {
        spec.max_growth = g;
    }
    if cmd.get("relax").is_some() {
        spec.relax_steps = super::int_at_least(cmd, "relax", 0, cx)?;
    }
    expand_run(cx, &spec, &command_at(cmd)).map(|_| ())
}

/// Run `ball expand` / Rhai `expand` with a progress display and print the report.
pub fn expand_run(cx: &mut Cx, spec: &ExpandSpec, at: At) -> ExecResult<ExpandReport> {
    let target = spec.porosity;
    let mut progress = Progress::new("expand", None, "rounds");
    let r = cx
        .model
        .borrow_mut()
        .world
        .expand_observed(spec, &mut |rounds, steps, n| {
            progress.set_with(rounds as u64, || {
                format!("porosity {n:.4} (target {target}), {steps} relaxation steps")
            })
        });
    progress.finish();
    let rep = r.map_err(|e| cx.core_at(at, e))?;
    cx.print(rep.message());
    Ok(rep)
}

pub(super) fn measure_create(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let name_arg = cmd.get("name").expect("required");
    let name = name_arg.value.as_str().unwrap_or("").to_string();
    let region = if let Some(p) = cmd.vec3("position") {
        let r = cmd.get("radius").expect("rule: position requires radius");
        Region::sphere(
            vec3(p[0], p[1], p[2]),
            r.value.as_real().unwrap_or(f64::NAN),
        )
        .map_err(|e| cx.core(r.value_span, e))?
    } else {
        let b = cmd.get("box").expect("rule: position or box");
        let (lo, hi) = box_of(cmd).expect("6 reals");
        Region::cuboid(lo, hi).map_err(|e| cx.core(b.value_span, e))?
    };
    let span = match &region {
        Region::Sphere { .. } => cmd.get("position").map(|a| a.value_span),
        Region::Box { .. } => cmd.get("box").map(|a| a.value_span),
    }
    .unwrap_or(cmd.span);
    let mut m = cx.model.borrow_mut();
    let w = &mut m.world;
    if name.is_empty() || w.measure_index(&name).is_some() {
        let e = w
            .add_measure(&name, region)
            .expect_err("duplicate or empty name");
        return Err(cx.core(name_arg.value_span, e));
    }
    w.add_measure(&name, region)
        .map(|_| ())
        .map_err(|e| cx.core(span, e))
}

/// Lines of a measurement for `measure list`.
pub fn measurement_text(name: &str, region: &Region, m: &Measurement) -> String {
    let shape = match region {
        Region::Sphere { center, radius } => format!(
            "sphere centre ({:.6e}, {:.6e}, {:.6e}) radius {:.6e} m",
            center.x, center.y, center.z, radius
        ),
        Region::Box { lo, hi } => format!(
            "box [{:.6e}, {:.6e}] x [{:.6e}, {:.6e}] x [{:.6e}, {:.6e}] m",
            lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
        ),
    };
    format!(
        "measure {name}: {shape}\n  porosity      {:.6}\n  coordination  {:.4} ({} balls)\n  stress (Pa, compression positive; {} contacts)\n{}",
        m.porosity,
        m.coordination,
        m.balls,
        m.contacts,
        tensor_text(&m.stress, "    ")
    )
}

/// A tensor as three indented rows.
pub fn tensor_text(t: &Tensor, indent: &str) -> String {
    t.iter()
        .map(|r| format!("{indent}[{:>13.6e} {:>13.6e} {:>13.6e}]", r[0], r[1], r[2]))
        .collect::<Vec<_>>()
        .join("\n")
}

pub(super) fn measure_list(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let mut out = Vec::new();
    {
        let mut m = cx.model.borrow_mut();
        let w = &mut m.world;
        if w.measures().is_empty() {
            out.push("no measurement regions (see `measure create`)".to_string());
        }
        for k in 0..w.measures().len() {
            let (name, region) = (w.measures()[k].name.clone(), w.measures()[k].region.clone());
            let r = w
                .measure_region(&region)
                .map_err(|e| cx.core(cmd.span, e))?;
            out.push(measurement_text(&name, &region, &r));
        }
    }
    cx.print(out.join("\n"));
    Ok(())
}
