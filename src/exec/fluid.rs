//! `fluid gradient`, `fluid grid`, `fluid off`, `fluid list` (the physics is in
//! [`crate::core::fluid`]).

use super::{Cx, ExecResult};
use crate::core::fluid::{Face, GradientSettings, GridSettings, Porosity};
use crate::core::{vec3, CoreError, Vec3};
use crate::lang::{Arg, ArgValue, Command, Span};

/// The span of the keyword a core error names, else `fallback`.
fn span_for(cmd: &Command, e: &CoreError, fallback: Span) -> Span {
    if let CoreError::InvalidParameter { name, .. } = e {
        let key = match name.as_str() {
            "cells" | "box" | "interval" | "viscosity" | "density" | "inlet" | "outlet"
            | "porosity" => name.as_str(),
            "gradient" => "gradient",
            _ => "",
        };
        if let Some(a) = cmd.get(key) {
            return a.value_span;
        }
    }
    fallback
}

fn cells_of(a: &Arg, cx: &Cx) -> ExecResult<[usize; 3]> {
    let v = match &a.value {
        ArgValue::Ints(v) => v.clone(),
        _ => Vec::new(),
    };
    if v.len() != 3 || v.iter().any(|&n| n < 1) {
        return Err(cx.err(
            a.value_span,
            format!("`cells` takes three integers >= 1, got {v:?}"),
        ));
    }
    Ok([v[0] as usize, v[1] as usize, v[2] as usize])
}

fn box_of(a: &Arg, cx: &Cx) -> ExecResult<(Vec3, Vec3)> {
    let e = a.value.as_reals().unwrap_or_default();
    if e.len() != 6
        || e.iter().any(|x| !x.is_finite())
        || e[1] <= e[0]
        || e[3] <= e[2]
        || e[5] <= e[4]
    {
        return Err(cx.err(
            a.value_span,
            "`box` takes xl xu yl yu zl zu with each upper bound above its lower bound",
        ));
    }
    Ok((vec3(e[0], e[2], e[4]), vec3(e[1], e[3], e[5])))
}

fn interval_of(cmd: &Command, cx: &Cx) -> ExecResult<u64> {
    super::int_at_least(cmd, "interval", 1, cx)
}

fn boundary(a: &Arg, cx: &Cx) -> ExecResult<(Face, f64)> {
    let (face, p) = match &a.value {
        ArgValue::List(v) if v.len() == 2 => (v[0].as_word(), v[1].as_real()),
        _ => (None, None),
    };
    let face = face.and_then(Face::parse).ok_or_else(|| {
        cx.err(
            a.value_span,
            "expected a face (x-low, x-high, y-low, y-high, z-low, z-high)",
        )
    })?;
    let p = p
        .filter(|p| p.is_finite())
        .ok_or_else(|| cx.err(a.value_span, "the pressure must be a finite number, Pa"))?;
    Ok((face, p))
}

pub(super) fn gradient(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let g = cmd.get("gradient").expect("required");
    let gv = g.value.as_vec3().unwrap_or([f64::NAN; 3]);
    let mut s = GradientSettings::new(vec3(gv[0], gv[1], gv[2]));
    if let Some(p) = cmd.get("porosity") {
        s.porosity = match &p.value {
            ArgValue::Word(_) => Porosity::Local,
            v => {
                let n = v.as_real().unwrap_or(f64::NAN);
                if !(n.is_finite() && n > 0.0 && n < 1.0) {
                    return Err(cx.err(
                        p.value_span,
                        format!("the porosity must satisfy 0 < n < 1, got {n}"),
                    ));
                }
                Porosity::Fixed(n)
            }
        };
    }
    if let Some(a) = cmd.get("cells") {
        s.cells = Some(cells_of(a, cx)?);
    }
    if let Some(a) = cmd.get("box") {
        s.region = Some(box_of(a, cx)?);
    }
    s.interval = interval_of(cmd, cx)?;
    let mut m = cx.model.borrow_mut();
    m.world
        .fluid_gradient(s)
        .map_err(|e| cx.core(span_for(cmd, &e, g.value_span), e))
}

pub(super) fn grid(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let cells = cells_of(cmd.get("cells").expect("required"), cx)?;
    let mu_arg = cmd.get("viscosity").expect("required");
    let rho_arg = cmd.get("density").expect("required");
    let mu = mu_arg.value.as_real().unwrap_or(f64::NAN);
    let rho = rho_arg.value.as_real().unwrap_or(f64::NAN);
    if !(mu.is_finite() && mu > 0.0) {
        return Err(cx.err(
            mu_arg.value_span,
            format!("the viscosity must be > 0 Pa s, got {mu}"),
        ));
    }
    if !(rho.is_finite() && rho > 0.0) {
        return Err(cx.err(
            rho_arg.value_span,
            format!("the density must be > 0 kg/m^3, got {rho}"),
        ));
    }
    let mut s = GridSettings::new(cells, mu, rho);
    if let Some(a) = cmd.get("inlet") {
        s.inlet = Some(boundary(a, cx)?);
    }
    if let Some(a) = cmd.get("outlet") {
        s.outlet = Some(boundary(a, cx)?);
    }
    if let Some(a) = cmd.get("box") {
        s.region = Some(box_of(a, cx)?);
    }
    s.interval = interval_of(cmd, cx)?;
    let mut m = cx.model.borrow_mut();
    m.world
        .fluid_grid(s)
        .map_err(|e| cx.core(span_for(cmd, &e, cmd.span), e))
}

pub(super) fn off(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    cx.model.borrow_mut().world.fluid_off();
    Ok(())
}

pub(super) fn list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let text = match cx.model.borrow().world.fluid.as_ref() {
        Some(f) => f.summary(),
        None => "fluid: off".to_string(),
    };
    cx.print(text);
    Ok(())
}
