//! Simplified Hertz-Mindlin (docs/physics.md §3.3, eq. 3.14–3.17; Mindlin & Deresiewicz 1953).
//!
//! Normal: f_n = 4/3 E* √R* u_n^{3/2}, tangent stiffness k_n = 2 E* √(R* u_n), which for two
//! equal spheres is eq. 3.16, k_n = [3 r G² f_n / (1−ν)²]^{1/3} with r = 2R*.
//! Tangential: k_t = 8 G* √(R* u_n) (1 − |f_t| / (μ f_n))^{1/3}, which for equal materials is
//! eq. 3.17, k_t = 2(1−ν)/(2−ν) (1 − f_t/(f_n tan φ))^{1/3} k_n. Slip at |f_t| = μ f_n.
//! Verified against Chung & Ooi (2011), Granular Matter 13, tests 1–4.

use super::{
    restitution_hertz_in, rolling, ContactLaw, LawParam, PairParams, DAMP_NORMAL, DAMP_SHEAR,
    DASHPOT_MODE, FRICTION, RESTITUTION,
};
use crate::core::math::{cbrt, Real};

/// The keywords of `contact model hertz`.
pub(super) const PARAMS: &[LawParam] = &[
    LawParam::real("shear", "Pa", "", "G", "shear modulus G of the grains").req(),
    LawParam::real("poisson", "-", "0.2", "NU", "Poisson's ratio nu"),
    FRICTION,
    DAMP_NORMAL,
    DAMP_SHEAR,
    DASHPOT_MODE,
    RESTITUTION,
    rolling::PARAMS[0],
    rolling::PARAMS[1],
    rolling::PARAMS[2],
];

/// Hertz normal, Mindlin–Deresiewicz tangential.
pub struct HertzMindlin;

impl ContactLaw for HertzMindlin {
    #[inline(always)]
    fn normal(p: &PairParams, un: Real, r_eff: Real) -> (Real, Real) {
        let root = (r_eff * un).sqrt();
        (4.0 / 3.0 * p.e_star * root * un, 2.0 * p.e_star * root)
    }
    #[inline(always)]
    fn shear_stiffness(p: &PairParams, un: Real, r_eff: Real, fn_el: Real, ht: Real) -> Real {
        let k0 = 8.0 * p.g_star * (r_eff * un).sqrt();
        let limit = p.friction * fn_el;
        if limit.is_finite() && limit > 0.0 {
            k0 * cbrt((1.0 - ht / limit).max(0.0))
        } else {
            k0
        }
    }
    /// The tangent stiffness of a ball–ball contact of the group at an overlap of 1 % of the
    /// radius of its smallest ball (1 mm for a group without balls).
    fn k_ref(p: &PairParams, r_min: Real) -> Real {
        let r = if r_min.is_finite() { r_min } else { 1e-3 };
        2.0 * p.e_star * (0.5 * r * 0.01 * r).sqrt()
    }
    /// The dashpot follows the tangent stiffness (Tsuji et al. 1992), see [`restitution_hertz_in`].
    fn restitution(beta: Real, full: bool) -> Real {
        restitution_hertz_in(beta, full)
    }
    fn damping_for_restitution(_e: Real, _full: bool) -> Option<Real> {
        None
    }
}
