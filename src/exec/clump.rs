//! `clump template|create|generate|list`: the command side of [`crate::core::clump`].

use super::pack::{box_of, count, group_name};
use super::{fmt_vec, real_or_registry, registry_default, Cx, ExecResult};
use crate::core::clump::{ClumpGenerateSpec, ClumpSpec};
use crate::core::math::finite;
use crate::core::{vec3, CoreError, Real, Vec3, World};
use crate::lang::{Arg, Command, Span};

/// The span of the keyword a core error names (its parameter), else the command's.
fn span_for(cmd: &Command, e: &CoreError) -> Span {
    let name = match e {
        CoreError::InvalidParameter { name, .. } => name.as_str(),
        _ => return cmd.span,
    };
    cmd.args
        .iter()
        .find(|a| name.contains(a.name))
        .map(|a| a.value_span)
        .unwrap_or(cmd.span)
}

/// The spheres of `spheres X Y Z R ...`.
fn spheres_of(a: &Arg, cx: &Cx) -> ExecResult<Vec<(Vec3, Real)>> {
    let v = a.value.as_reals().unwrap_or_default();
    if !v.len().is_multiple_of(4) {
        return Err(cx.err(
            a.value_span,
            format!(
                "`spheres` takes X Y Z R for each sphere; {} values is not a multiple of 4",
                v.len()
            ),
        ));
    }
    Ok(v.chunks(4)
        .map(|c| (vec3(c[0], c[1], c[2]), c[3]))
        .collect())
}

/// The template named by `template T`.
fn template_of(cmd: &Command, w: &World, cx: &Cx) -> ExecResult<usize> {
    let a = cmd.get("template").expect("checked by the caller");
    let name = a.value.as_str().unwrap_or("");
    w.clumps().template(name).ok_or_else(|| {
        cx.err(
            a.value_span,
            format!("no clump template is named '{name}' (define it with `clump template`)"),
        )
    })
}

/// The vector of `name`, checked finite.
fn vector(cmd: &Command, name: &str, cx: &Cx) -> ExecResult<Option<Vec3>> {
    match cmd.get(name) {
        Some(a) => {
            let v = a
                .value
                .as_vec3()
                .map(|v| vec3(v[0], v[1], v[2]))
                .unwrap_or(vec3(f64::NAN, 0.0, 0.0));
            if !finite(&v) {
                return Err(cx.err(
                    a.value_span,
                    format!("`{name}` must have finite components"),
                ));
            }
            Ok(Some(v))
        }
        None => Ok(None),
    }
}

pub(super) fn template(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let name = cmd.str("name").unwrap_or("").to_string();
    let sp = cmd.get("spheres").expect("required");
    let spheres = spheres_of(sp, cx)?;
    let mut m = cx.model.borrow_mut();
    let k = m
        .world
        .add_clump_template(&name, spheres)
        .map_err(|e| cx.core(span_for(cmd, &e), e))?;
    let t = &m.world.clumps().templates[k];
    let msg = format!(
        "clump template '{}': {} spheres, volume {:.6e} m^3, centroid {}",
        t.name,
        t.spheres.len(),
        t.props.volume,
        fmt_vec(&t.props.centroid)
    );
    drop(m);
    cx.print(msg);
    Ok(())
}

pub(super) fn create(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let position = vector(cmd, "position", cx)?.expect("required");
    let rotation = vector(cmd, "rotation", cx)?.unwrap_or_else(Vec3::zeros);
    let (vel, spin) = (vector(cmd, "velocity", cx)?, vector(cmd, "spin", cx)?);
    let damp = real_or_registry(cmd, "damp", cx)?;
    if !(damp.is_finite() && (0.0..1.0).contains(&damp)) {
        let span = cmd.get("damp").map(|a| a.value_span).unwrap_or(cmd.span);
        return Err(cx.err(span, format!("`damp` must be in [0, 1), got {damp}")));
    }
    let mut m = cx.model.borrow_mut();
    let w = &mut m.world;
    let (spheres, props) = match cmd.get("spheres") {
        Some(a) => (spheres_of(a, cx)?, None),
        None => {
            let t = &w.clumps().templates[template_of(cmd, w, cx)?];
            (t.spheres.clone(), Some(t.props.clone()))
        }
    };
    let mut spec = ClumpSpec {
        spheres,
        props,
        position,
        rotation,
        scale: real_or_registry(cmd, "scale", cx)?,
        density: real_or_registry(cmd, "density", cx)?,
        group: 0,
    };
    let id = w
        .in_group(group_name(cmd).as_deref(), None, |w, group| {
            spec.group = group;
            w.add_clump(&spec)
        })
        .map_err(|e| cx.core(span_for(cmd, &e), e))?;
    // Inputs were checked above, so these cannot fail.
    let k = w.clumps().index(id).expect("just made");
    w.set_clump_motion(k, vel, spin)
        .map_err(|e| cx.core(cmd.span, e))?;
    w.set_clump_damping(k, damp)
        .map_err(|e| cx.core(cmd.span, e))?;
    let c = &w.clumps().list[k];
    let msg = format!(
        "clump {id}: {} spheres, mass {:.6e} kg, centre of mass {}",
        c.members.len(),
        c.mass,
        fmt_vec(&c.pos)
    );
    drop(m);
    cx.print(msg);
    Ok(())
}

pub(super) fn generate(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let number = count(cmd, "number", cx)?.expect("required") as usize;
    let tries = match count(cmd, "tries", cx)? {
        Some(t) => t,
        None => registry_default(cmd, &["tries"], cx)? as u64,
    };
    let scale = match cmd.reals("scale") {
        Some(s) => s,
        None => vec![registry_default(cmd, &["scale"], cx)?],
    };
    let scale = (scale[0], *scale.get(1).unwrap_or(&scale[0]));
    let mut m = cx.model.borrow_mut();
    let w = &mut m.world;
    let template = template_of(cmd, w, cx)?;
    let (lo, hi) = match box_of(cmd) {
        Some(b) => b,
        None if w.domain().bounded => (w.domain().lo, w.domain().hi),
        None => {
            return Err(cx.err(
                cmd.span,
                "no box given and no model domain set: give `box xl xu yl yu zl zu`",
            ))
        }
    };
    let spec = ClumpGenerateSpec {
        template,
        number,
        lo,
        hi,
        scale,
        tries,
        density: real_or_registry(cmd, "density", cx)?,
        group: group_name(cmd),
    };
    match w.generate_clumps(&spec) {
        Ok(rep) => {
            drop(m);
            let warn = if rep.placed < rep.requested {
                "warning: "
            } else {
                ""
            };
            cx.print(format!(
                "{warn}placed {} of {} clumps ({} attempts)",
                rep.placed, rep.requested, rep.attempts
            ));
            Ok(())
        }
        Err(e) => Err(cx.core(span_for(cmd, &e), e)),
    }
}

pub(super) fn list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let m = cx.model.borrow();
    let mut out = vec![format!("{} clumps", m.world.clumps().list.len())];
    for c in &m.world.clumps().list {
        out.push(format!(
            "clump {}: {} spheres, mass {:.6e} kg, position {}, velocity {}, spin {}, principal moments {} kg m^2",
            c.id,
            c.members.len(),
            c.mass,
            fmt_vec(&c.pos),
            fmt_vec(&c.vel),
            fmt_vec(&c.spin),
            fmt_vec(&c.inertia)
        ));
    }
    drop(m);
    for line in out {
        cx.print(line);
    }
    Ok(())
}
