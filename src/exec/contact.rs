//! `contact ...` commands.

use super::{range_group, Cx, ExecResult};
use crate::core::bond::{BondKind, BondParams, BondTarget};
use crate::core::contact::{ParamValue, LAWS, LAW_KEYWORDS};
use crate::core::{CoreError, LawKind, Material};
use crate::lang::{Arg, Command};

/// Builds the material of `contact model LAW ...` from the law keyword's sub-arguments, on top
/// of `base` (the current material, so unrelated fields are kept); the defaults, and which
/// keyword sets which field, are the core's law table. An error points at the keyword it names.
fn material_from(law: LawKind, a: &Arg, base: &Material, cx: &Cx) -> ExecResult<Material> {
    let given = |name: &str| {
        a.get(name).map(|s| match s.value.as_word() {
            Some(w) => ParamValue::Word(w),
            None => ParamValue::Real(s.value.as_real().unwrap_or(f64::NAN)),
        })
    };
    law.spec().material(base, given).map_err(|err| {
        let span = match &err {
            CoreError::InvalidParameter { name, .. } => a.get(name).map(|s| s.value_span),
            _ => None,
        };
        cx.core(span.unwrap_or(a.span), err)
    })
}

pub(super) fn model(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let Some((law, a)) = LAWS
        .iter()
        .find_map(|l| cmd.get(l.keyword).map(|a| (l.kind, a)))
    else {
        return Err(cx.err(
            cmd.span,
            format!(
                "`contact model` needs one law: {} or {}",
                LAW_KEYWORDS[..LAW_KEYWORDS.len() - 1].join(", "),
                LAW_KEYWORDS[LAW_KEYWORDS.len() - 1]
            ),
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
    let intact = m.world.bonds().intact_count();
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
