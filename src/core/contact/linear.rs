//! PFC's linear model: Hooke springs with Coulomb slip (docs/physics.md §3.1–3.2).
//!
//! f_n = k_n u_n (+ dashpot, no tension), Δf_t = −k_t v_t Δt, |f_t| ≤ μ f_n.
//! Reference: Cundall & Strack (1979), Géotechnique 29(1); Itasca PFC3D manual, linear model.

use super::{
    rolling, ContactLaw, LawParam, PairParams, DAMP_NORMAL, DAMP_SHEAR, DASHPOT_MODE, FRICTION,
    RESTITUTION,
};
use crate::core::math::Real;

/// Normal stiffness (also the brittle law's).
pub(super) const KN: LawParam = LawParam::real("kn", "N/m", "", "K", "normal stiffness").req();
/// Shear stiffness, by default k_n (also the brittle law's).
pub(super) const KS: LawParam = LawParam::real(
    "ks",
    "N/m",
    "kn",
    "K",
    "shear stiffness (default: equal to kn)",
);

/// The keywords of `contact model linear`.
pub(super) const PARAMS: &[LawParam] = &[
    KN,
    KS,
    FRICTION.doc("Coulomb friction coefficient mu = tan(phi); 0 = pure Hooke"),
    DAMP_NORMAL,
    DAMP_SHEAR,
    DASHPOT_MODE,
    RESTITUTION,
    rolling::PARAMS[0],
    rolling::PARAMS[1],
    rolling::PARAMS[2],
];

/// Linear spring-dashpot with slip.
pub struct Linear;

impl ContactLaw for Linear {
    #[inline(always)]
    fn normal_at(p: &PairParams, un: Real, _a: Real) -> (Real, Real) {
        (p.kn * un, p.kn)
    }
    #[inline(always)]
    fn shear_stiffness(p: &PairParams, _a: Real, _fn_el: Real, _ht: Real) -> Real {
        p.ks
    }
    // Constant stiffnesses: 2β√k is precomputed, one √m* per contact serves both dashpots.
    #[inline(always)]
    fn dashpot_normal(p: &PairParams, _kn: Real, m_eff: Real) -> Real {
        p.dash_n_linear * m_eff.sqrt()
    }
    #[inline(always)]
    fn dashpot_shear(p: &PairParams, _kt: Real, m_eff: Real) -> Real {
        p.dash_s_linear * m_eff.sqrt()
    }
}
