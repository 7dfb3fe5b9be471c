//! Brittle (cohesive) law (Oñate & Rojek 2004, "Combination of discrete element and finite
//! element methods for dynamic analysis of geomechanics problems", CMAME 193; docs/physics.md §3.4).
//!
//! Linear elastic with cohesion: every ball–ball contact present (touching) when the law is
//! installed gets a cohesive bond ([`crate::core::bond::BondKind::Cohesion`]). While it holds,
//! the contact carries tension, f_n = k_n u_n (u_n < 0 apart), and shear without slip,
//! Δf_t = −k_s v_t Δt. It breaks for good when the tensile force reaches the tensile strength
//! (−f_n ≥ T) or, when a shear strength C > 0 is given, when |f_t| ≥ C. A broken contact, and
//! every contact formed later, is Hooke–Coulomb (the linear law: no tension, |f_t| ≤ μ f_n).
//! Compression is unlimited. Pairs never re-bond.
//!
//! A PFC contact bond ([`crate::core::bond::BondKind::Contact`]) is the same mechanism
//! installed by `contact bond` on the linear law, so both use [`evaluate_cohesive`].

use super::linear::{KN, KS};
use super::{
    rolling, rotate_history, ContactLaw, ContactOut, LawParam, PairParams, DAMP_NORMAL, DAMP_SHEAR,
    DASHPOT_MODE, FRICTION,
};
use crate::core::bond::BreakMode;
use crate::core::math::{Real, Vec3};

/// The brittle law's contacts are the linear law's (its dashpots included); the cohesion lives
/// in the bonds.
pub type Brittle = super::Linear;

/// The keywords of `contact model brittle`.
pub(super) const PARAMS: &[LawParam] = &[
    KN,
    KS,
    FRICTION.doc("friction coefficient once the cohesion is broken"),
    LawParam::real("tension", "N", "", "T", "tensile strength of the cohesion").req(),
    LawParam::real("cohesion", "N", "0", "C", "shear strength of the cohesion"),
    DAMP_NORMAL,
    DAMP_SHEAR,
    DASHPOT_MODE,
    rolling::PARAMS[0],
    rolling::PARAMS[1],
    rolling::PARAMS[2],
];

/// A cohesive (bonded) contact: like [`super::evaluate`] without the no-tension cut and without
/// slip, with the breakage test. `rest` is the overlap at which the bond was made (≤ 0 for a
/// pair bonded across a gap, so the bond starts unloaded), `tension` and `shear` the strengths
/// (N; `shear` 0: no shear breakage). On a tensile break the contact force is zero and the
/// history cleared; on a shear break the Coulomb limit applies at once (no tension).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_cohesive<L: ContactLaw>(
    p: &PairParams,
    un: Real,
    rest: Real,
    r_eff: Real,
    m_eff: Real,
    n: &Vec3,
    vrel: &Vec3,
    vn: Real,
    h: &mut Vec3,
    dt: Real,
    tension: Real,
    shear: Real,
) -> (ContactOut, Option<BreakMode>) {
    rotate_history(h, n);
    let vt = vrel - n * vn;
    let (fn_el, kn) = L::normal(p, un - rest, r_eff);
    let damp_n = L::dashpot_normal(p, kn, m_eff);
    let fn_total = fn_el - damp_n * vn;
    // The shear stiffness follows the overlap itself, the normal force the overlap since bonding.
    let a = L::contact_radius(p, un, r_eff);
    let kt = L::shear_stiffness(p, a, fn_total.max(0.0), h.norm());
    *h -= vt * (kt * dt);
    let damp_t = L::dashpot_shear(p, kt, m_eff);
    let mut ft = *h - vt * damp_t;
    if -fn_total >= tension {
        *h = Vec3::zeros();
        return (
            ContactOut {
                force: Vec3::zeros(),
                normal_force: 0.0,
                kn,
                kt,
            },
            Some(BreakMode::Tension),
        );
    }
    if shear > 0.0 && ft.norm_squared() >= shear * shear {
        // Broken in shear: from now on Hooke–Coulomb, already for this step.
        let fn_c = fn_total.max(0.0);
        let limit = p.friction * fn_c;
        let ft2 = ft.norm_squared();
        if fn_c == 0.0 {
            ft = Vec3::zeros();
            *h = Vec3::zeros();
        } else if ft2 > limit * limit {
            ft *= limit / ft2.sqrt();
            *h = ft + vt * damp_t;
        }
        return (
            ContactOut {
                force: n * fn_c + ft,
                normal_force: fn_c,
                kn,
                kt,
            },
            Some(BreakMode::Shear),
        );
    }
    (
        ContactOut {
            force: n * fn_total + ft,
            normal_force: fn_total,
            kn,
            kt,
        },
        None,
    )
}
