//! PFC's linear model: Hooke springs with Coulomb slip (docs/physics.md §3.1–3.2).
//!
//! f_n = k_n u_n (+ dashpot, no tension), Δf_t = −k_t v_t Δt, |f_t| ≤ μ f_n.
//! Reference: Cundall & Strack (1979), Géotechnique 29(1); Itasca PFC3D manual, linear model.

use super::{ContactLaw, PairParams};
use crate::core::math::Real;

/// Linear spring-dashpot with slip.
pub struct Linear;

impl ContactLaw for Linear {
    #[inline(always)]
    fn normal(p: &PairParams, un: Real, _r_eff: Real) -> (Real, Real) {
        (p.kn * un, p.kn)
    }
    #[inline(always)]
    fn shear_stiffness(p: &PairParams, _un: Real, _r: Real, _fn_el: Real, _ht: Real) -> Real {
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
