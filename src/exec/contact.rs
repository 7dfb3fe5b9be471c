//! `contact ...` commands.

use super::{range_group, Cx, ExecResult};
use crate::core::contact::damping_ratio_for_restitution;
use crate::core::{LawKind, Material};
use crate::lang::{Arg, Command};

/// Builds the material of `contact model linear|hertz ...` from the law keyword's
/// sub-arguments, on top of `base` (the current material, so unrelated fields are kept).
fn material_from(law: LawKind, a: &Arg, base: &Material, cx: &Cx) -> ExecResult<Material> {
    let mut m = base.clone();
    let get = |n: &str| a.get(n).and_then(|s| s.value.as_real());
    match law {
        LawKind::Linear => {
            m.kn = get("kn").unwrap_or(f64::NAN);
            m.ks = get("ks").unwrap_or(m.kn);
        }
        LawKind::Hertz => {
            m.shear_modulus = get("shear").unwrap_or(f64::NAN);
            m.poisson = get("poisson").unwrap_or(0.2);
        }
        #[allow(unreachable_patterns)]
        _ => {}
    }
    m.friction = get("friction").unwrap_or(0.0);
    m.damp_normal = get("damp-normal").unwrap_or(0.0);
    m.damp_shear = get("damp-shear").unwrap_or(0.0);
    if let Some(e) = a.get("restitution") {
        let ev = e.value.as_real().unwrap_or(f64::NAN);
        m.damp_normal = damping_ratio_for_restitution(law, ev).map_err(|err| cx.core(e.value_span, err))?;
    }
    if let Err(err) = m.validate() {
        // Point at the keyword the message names, when it is there.
        let span = a
            .sub
            .iter()
            .find(|s| err.to_string().contains(s.name) || (s.name == "shear" && err.to_string().contains("shear modulus")))
            .map(|s| s.value_span)
            .unwrap_or(a.span);
        return Err(cx.core(span, err));
    }
    Ok(m)
}

pub(super) fn model(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let (law, a) = if let Some(a) = cmd.get("linear") {
        (LawKind::Linear, a)
    } else if let Some(a) = cmd.get("hertz") {
        (LawKind::Hertz, a)
    } else {
        let which = cmd.get("brittle").or_else(|| cmd.get("nonlinear")).map(|a| (a.name, a.span));
        let (name, span) = which.unwrap_or(("?", cmd.span));
        return Err(cx.err(span, format!("`contact model {name}` is not available yet in this version of ballast")));
    };
    let mut m = cx.model.borrow_mut();
    let group = range_group(&m.world, cmd, cx)?;
    let base = m.world.materials[group.unwrap_or(0) as usize].clone();
    let mat = material_from(law, a, &base, cx)?;
    m.world.set_contact_model(law, mat, group).map_err(|e| cx.core(cmd.span, e))
}

pub(super) fn property(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let f = cmd.get("friction").expect("required");
    let mu = f.value.as_real().unwrap_or(f64::NAN);
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(cx.err(f.value_span, format!("friction must be >= 0, got {mu}")));
    }
    let mut m = cx.model.borrow_mut();
    let group = range_group(&m.world, cmd, cx)?;
    m.world.set_friction(mu, group).map_err(|e| cx.core(f.value_span, e))
}
