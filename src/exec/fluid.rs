//! `fluid gradient`, `fluid grid`, `fluid off`, `fluid list` (the physics is in
//! [`crate::core::fluid`]).

use super::spec::{at_least, command_at, At, OptionError};
use super::{Cx, ExecResult};
use crate::core::fluid::{Face, GradientSettings, GridSettings, Porosity};
use crate::core::{vec3, Vec3};
use crate::lang::{Arg, ArgValue, Command};

/// `cells NX NY NZ`: three integers >= 1.
pub fn cells(v: &[i64]) -> Result<[usize; 3], OptionError> {
    if v.len() != 3 || v.iter().any(|&n| n < 1) {
        return Err(OptionError::new(
            "cells",
            format!("`cells` takes three integers >= 1, got {v:?}"),
        ));
    }
    Ok([v[0] as usize, v[1] as usize, v[2] as usize])
}

fn check_box(b: Option<(Vec3, Vec3)>) -> Result<(), OptionError> {
    match b {
        Some((lo, hi))
            if !(lo.iter().chain(hi.iter()).all(|x| x.is_finite())
                && (0..3).all(|k| hi[k] > lo[k])) =>
        {
            Err(OptionError::new(
                "box",
                "`box` takes xl xu yl yu zl zu with each upper bound above its lower bound",
            ))
        }
        _ => Ok(()),
    }
}

fn check_interval(i: u64) -> Result<(), OptionError> {
    at_least("interval", i.min(i64::MAX as u64) as i64, 1).map(|_| ())
}

/// Refuses what `fluid gradient` and Rhai `pressure_gradient` refuse.
pub fn check_gradient(s: &GradientSettings) -> Result<(), OptionError> {
    if let Porosity::Fixed(n) = s.porosity {
        if !(n.is_finite() && n > 0.0 && n < 1.0) {
            return Err(OptionError::new(
                "porosity",
                format!("the porosity must satisfy 0 < n < 1, got {n}"),
            ));
        }
    }
    check_box(s.region)?;
    check_interval(s.interval)
}

/// Refuses what `fluid grid` and Rhai `fluid_grid` refuse.
pub fn check_grid(s: &GridSettings) -> Result<(), OptionError> {
    let (mu, rho) = (s.viscosity, s.density);
    if !(mu.is_finite() && mu > 0.0) {
        return Err(OptionError::new(
            "viscosity",
            format!("the viscosity must be > 0 Pa s, got {mu}"),
        ));
    }
    if !(rho.is_finite() && rho > 0.0) {
        return Err(OptionError::new(
            "density",
            format!("the density must be > 0 kg/m^3, got {rho}"),
        ));
    }
    for (key, b) in [("inlet", s.inlet), ("outlet", s.outlet)] {
        if b.is_some_and(|(_, p)| !p.is_finite()) {
            return Err(OptionError::new(
                key,
                "the pressure must be a finite number, Pa",
            ));
        }
    }
    if !(s.tolerance.is_finite() && s.tolerance > 0.0) {
        return Err(OptionError::new(
            "tolerance",
            format!("`tolerance` must be > 0, got {}", s.tolerance),
        ));
    }
    at_least(
        "iterations",
        s.max_iterations.min(i64::MAX as usize) as i64,
        1,
    )?;
    check_box(s.region)?;
    check_interval(s.interval)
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
    Ok((face, p.unwrap_or(f64::NAN)))
}

/// The box of `box xl xu yl yu zl zu`, m.
fn region(cmd: &Command) -> Option<(Vec3, Vec3)> {
    cmd.reals("box")
        .map(|e| (vec3(e[0], e[2], e[4]), vec3(e[1], e[3], e[5])))
}

fn ints(cmd: &Command, name: &str) -> Vec<i64> {
    match cmd.get(name).map(|a| &a.value) {
        Some(ArgValue::Ints(v)) => v.clone(),
        _ => Vec::new(),
    }
}

/// `interval I` (checked by the spec; a value below 1 is kept as 0 to be refused there).
fn interval(cmd: &Command) -> u64 {
    cmd.get("interval")
        .map_or(1, |a| a.value.as_int().unwrap_or(0).max(0) as u64)
}

pub(super) fn gradient(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let gv = cmd.vec3("gradient").unwrap_or([f64::NAN; 3]);
    let mut s = GradientSettings::new(vec3(gv[0], gv[1], gv[2]));
    if let Some(p) = cmd.get("porosity") {
        s.porosity = match &p.value {
            ArgValue::Word(_) => Porosity::Local,
            v => Porosity::Fixed(v.as_real().unwrap_or(f64::NAN)),
        };
    }
    if cmd.get("cells").is_some() {
        s.cells = Some(cells(&ints(cmd, "cells")).map_err(|e| cx.refused(&command_at(cmd), e))?);
    }
    s.region = region(cmd);
    s.interval = interval(cmd);
    let at = |k: &str| match k {
        "" => command_at(cmd)("gradient"),
        k => command_at(cmd)(k),
    };
    fluid_gradient_run(cx, s, &at)
}

/// Apply the steady pressure gradient `s` (`fluid gradient`, Rhai `pressure_gradient`).
pub fn fluid_gradient_run(cx: &mut Cx, s: GradientSettings, at: At) -> ExecResult {
    check_gradient(&s).map_err(|e| cx.refused(at, e))?;
    let r = cx.model.borrow_mut().world.fluid_gradient(s);
    r.map_err(|e| cx.core_at(at, e))
}

pub(super) fn grid(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let c = cells(&ints(cmd, "cells")).map_err(|e| cx.refused(&command_at(cmd), e))?;
    let mut s = GridSettings::new(
        c,
        cmd.real("viscosity").unwrap_or(f64::NAN),
        cmd.real("density").unwrap_or(f64::NAN),
    );
    if let Some(a) = cmd.get("inlet") {
        s.inlet = Some(boundary(a, cx)?);
    }
    if let Some(a) = cmd.get("outlet") {
        s.outlet = Some(boundary(a, cx)?);
    }
    if let Some(t) = cmd.real("tolerance") {
        s.tolerance = t;
    }
    if cmd.get("iterations").is_some() {
        s.max_iterations = super::int_at_least(cmd, "iterations", 1, cx)? as usize;
    }
    s.region = region(cmd);
    s.interval = interval(cmd);
    fluid_grid_run(cx, s, &command_at(cmd))
}

/// Solve the fluid on the grid `s` (`fluid grid`, Rhai `fluid_grid`).
pub fn fluid_grid_run(cx: &mut Cx, s: GridSettings, at: At) -> ExecResult {
    check_grid(&s).map_err(|e| cx.refused(at, e))?;
    let r = cx.model.borrow_mut().world.fluid_grid(s);
    r.map_err(|e| cx.core_at(at, e))
}

pub(super) fn off(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    cx.model.borrow_mut().world.fluid_off();
    Ok(())
}

pub(super) fn list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let text = match cx.model.borrow().world.fluid() {
        Some(f) => f.summary(),
        None => "fluid: off".to_string(),
    };
    cx.print(text);
    Ok(())
}
