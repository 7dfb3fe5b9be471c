//! `contact ...` commands.

use super::{
    command_at, range_group, registry_reals, At, BallSelection, Cx, ExecResult, OptionError,
};
use crate::core::bond::{BondKind, BondParams, BondTarget};
use crate::core::contact::{ParamValue, LAWS, LAW_KEYWORDS};
use crate::core::{CoreError, LawKind, Material, Real};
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

/// `contact bond` / `contact parallel-bond` and Rhai `bond` / `parallel_bond`: bonds on the
/// pairs touching now (or closer than `gap`), of every ball or of one ball group. `None`: the
/// registry's default; a required value left out is refused.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BondSpec {
    /// A parallel bond (a cement disc carrying force and moment), else a contact bond (force
    /// only).
    pub parallel: bool,
    /// Tensile strength: N for a contact bond, Pa for a parallel bond (required).
    pub normal_strength: Option<Real>,
    /// Shear strength: N for a contact bond, Pa for a parallel bond (required).
    pub shear_strength: Option<Real>,
    /// Normal stiffness per unit area, Pa/m (a parallel bond's; required).
    pub kn: Option<Real>,
    /// Shear stiffness per unit area, Pa/m (`None`: `kn`).
    pub ks: Option<Real>,
    /// Bond radius as a multiple of the smaller ball radius (-).
    pub radius_multiplier: Option<Real>,
    /// Also bond pairs closer than this gap, m.
    pub gap: Option<Real>,
    /// The balls whose pairs are bonded: all, or one ball group.
    pub balls: BallSelection,
}

fn bond_command(cmd: &Command, parallel: bool) -> BondSpec {
    BondSpec {
        parallel,
        normal_strength: cmd.real("normal-strength"),
        shear_strength: cmd.real("shear-strength"),
        kn: cmd.real("kn"),
        ks: cmd.real("ks"),
        radius_multiplier: cmd.real("radius-multiplier"),
        gap: cmd.real("gap"),
        balls: BallSelection::of(cmd),
    }
}

pub(super) fn bond(cmd: &Command, cx: &mut Cx) -> ExecResult {
    bond_run(cx, &bond_command(cmd, false), &command_at(cmd))
}

pub(super) fn parallel_bond(cmd: &Command, cx: &mut Cx) -> ExecResult {
    bond_run(cx, &bond_command(cmd, true), &command_at(cmd))
}

/// Install the bonds `spec` describes and report how many; the model is unchanged on error.
pub fn bond_run(cx: &mut Cx, spec: &BondSpec, at: At) -> ExecResult {
    let verb = if spec.parallel {
        "parallel-bond"
    } else {
        "bond"
    };
    let need = |key: &'static str, v: Option<Real>| {
        v.ok_or_else(|| {
            cx.refused(
                at,
                OptionError::new(key, format!("`contact {verb}` needs `{key}`")),
            )
        })
    };
    let default = |key: &str| registry_reals("contact", verb, key)[0];
    let sn = need("normal-strength", spec.normal_strength)?;
    let ss = need("shear-strength", spec.shear_strength)?;
    let params = if spec.parallel {
        let kn = need("kn", spec.kn)?;
        let lambda = spec
            .radius_multiplier
            .unwrap_or_else(|| default("radius-multiplier"));
        BondParams::parallel(kn, spec.ks.unwrap_or(kn), sn, ss, lambda)
    } else {
        BondParams::contact(BondKind::Contact, sn, ss)
    };
    let gap = spec.gap.unwrap_or_else(|| default("gap"));
    let mut m = cx.model.borrow_mut();
    let group = spec
        .balls
        .group(&m.world, &format!("contact {verb}"), cx, at)?;
    let made = m
        .world
        .install_bonds(params, &BondTarget { group, gap })
        .map_err(|e| cx.core_at(at, e))?;
    let intact = m.world.bonds().intact_count();
    drop(m);
    cx.print(format!(
        "bonded {made} pairs ({intact} intact bonds in the model)"
    ));
    Ok(())
}
