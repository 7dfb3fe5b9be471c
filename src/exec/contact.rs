//! `contact ...` commands.

use super::{range_group, Cx, ExecResult};
use crate::core::bond::{BondKind, BondParams, BondTarget};
use crate::core::contact::{damping_ratio_for_restitution_in, DashpotMode, Rolling, RollingModel};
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
        LawKind::Brittle => {
            m.kn = get("kn").unwrap_or(f64::NAN);
            m.ks = get("ks").unwrap_or(m.kn);
            m.tension = get("tension").unwrap_or(f64::NAN);
            m.cohesion = get("cohesion").unwrap_or(0.0);
        }
        LawKind::Nonlinear => {
            m.p0 = get("p0").unwrap_or(f64::NAN);
            m.d0 = get("d0").unwrap_or(f64::NAN);
            m.d_t = get("dt").unwrap_or(f64::NAN);
            m.ks = get("ks").unwrap_or(0.0);
        }
    }
    m.friction = get("friction").unwrap_or(0.0);
    m.damp_normal = get("damp-normal").unwrap_or(0.0);
    m.damp_shear = get("damp-shear").unwrap_or(0.0);
    m.dashpot_mode = match a.get("dashpot-mode").and_then(|s| s.value.as_word()) {
        Some("full") => DashpotMode::Full,
        _ => DashpotMode::NoTension,
    };
    m.rolling = Rolling {
        friction: get("rolling-friction").unwrap_or(0.0),
        // The parser admits only the registry's words.
        model: a
            .get("rolling-model")
            .and_then(|s| s.value.as_word())
            .and_then(RollingModel::from_name)
            .unwrap_or_default(),
        damping: get("rolling-damping").unwrap_or(0.0),
    };
    if let Some(e) = a.get("restitution") {
        let ev = e.value.as_real().unwrap_or(f64::NAN);
        m.damp_normal = damping_ratio_for_restitution_in(law, m.dashpot_mode, ev)
            .map_err(|err| cx.core(e.value_span, err))?;
    }
    if let Err(err) = m.validate() {
        // Point at the keyword the message names, when it is there (the longest name that
        // matches: `rolling-friction` before `friction`).
        let msg = err.to_string();
        let span = a
            .sub
            .iter()
            .filter(|s| {
                msg.contains(s.name) || (s.name == "shear" && msg.contains("shear modulus"))
            })
            .max_by_key(|s| s.name.len())
            .map(|s| s.value_span)
            .unwrap_or(a.span);
        return Err(cx.core(span, err));
    }
    Ok(m)
}

pub(super) fn model(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let laws = [
        LawKind::Linear,
        LawKind::Hertz,
        LawKind::Brittle,
        LawKind::Nonlinear,
    ];
    let Some((law, a)) = laws.iter().find_map(|&l| cmd.get(l.name()).map(|a| (l, a))) else {
        return Err(cx.err(
            cmd.span,
            "`contact model` needs one law: linear, hertz, brittle or nonlinear",
        ));
    };
    let mut m = cx.model.borrow_mut();
    let group = range_group(&m.world, cmd, cx)?;
    let base = m.world.materials()[group.unwrap_or(0) as usize].clone();
    let mat = material_from(law, a, &base, cx)?;
    m.world
        .set_contact_model(law, mat, group)
        .map_err(|e| cx.core(cmd.span, e))
}

pub(super) fn property(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let f = cmd.get("friction").expect("required");
    let mu = f.value.as_real().unwrap_or(f64::NAN);
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(cx.err(f.value_span, format!("friction must be >= 0, got {mu}")));
    }
    let mut m = cx.model.borrow_mut();
    let group = range_group(&m.world, cmd, cx)?;
    m.world
        .set_friction(mu, group)
        .map_err(|e| cx.core(f.value_span, e))
}

/// `contact bond` / `contact parallel-bond`: bonds on the pairs touching now (or closer than
/// `gap`), within `range group G`. The model is unchanged on error.
fn install(cmd: &Command, cx: &mut Cx, params: BondParams) -> ExecResult {
    let gap = cmd.real_or_default("gap").unwrap_or(0.0);
    let mut m = cx.model.borrow_mut();
    let group = range_group(&m.world, cmd, cx)?;
    let made = m
        .world
        .install_bonds(params, &BondTarget { group, gap })
        .map_err(|e| {
            // Point at the keyword the message names, when it is there.
            let msg = e.to_string();
            let span = cmd
                .args
                .iter()
                .find(|a| msg.contains(a.name))
                .map(|a| a.value_span)
                .unwrap_or(cmd.span);
            cx.core(span, e)
        })?;
    let intact = m.world.bonds.intact_count();
    drop(m);
    cx.print(format!(
        "bonded {made} pairs ({intact} intact bonds in the model)"
    ));
    Ok(())
}

pub(super) fn bond(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let sn = cmd.real("normal-strength").unwrap_or(f64::NAN);
    let ss = cmd.real("shear-strength").unwrap_or(f64::NAN);
    install(cmd, cx, BondParams::contact(BondKind::Contact, sn, ss))
}

pub(super) fn parallel_bond(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let kn = cmd.real("kn").unwrap_or(f64::NAN);
    let ks = cmd.real("ks").unwrap_or(kn);
    let sn = cmd.real("normal-strength").unwrap_or(f64::NAN);
    let ss = cmd.real("shear-strength").unwrap_or(f64::NAN);
    let lambda = cmd.real_or_default("radius-multiplier").unwrap_or(1.0);
    install(cmd, cx, BondParams::parallel(kn, ks, sn, ss, lambda))
}
