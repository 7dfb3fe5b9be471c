//! Nonlinear elastic gap law (Fuente & Felippa 1991, "Ephemeral penalty functions for
//! contact-impact dynamics", Finite Elem. Anal. Des. 9; docs/physics.md §3.5, eq. 3.18).
//!
//! With the gap d = −u_n (d > 0: apart, d < 0: overlapping) the normal force is
//!
//! ```text
//! f_n = 0                      d > d_T
//! f_n = p0 / (1 + (d/d0)^2)    0 <= d <= d_T
//! f_n = p0                     d < 0
//! ```
//!
//! so f_n = p0/2 at d = d0 and p0 at contact. The law acts across a gap: pairs closer than
//! d_T interact, and the contact detection adds d_T to its cutoff ([`ContactLaw::GAP`]).
//! Tangential: linear elastic (k_s) with the Coulomb limit μ f_n, accumulated while the pair
//! is within range.
//!
//! The stiffness reported for the critical timestep and the servo gain is the largest tangent
//! stiffness of the curve, max |df_n/dd| = (3√3/8) p0/d0 (at d = d0/√3), a constant.

use super::{rolling, ContactLaw, LawParam, Material, PairParams, FRICTION};
use crate::core::math::Real;

/// The keywords of `contact model nonlinear`.
pub(super) const PARAMS: &[LawParam] = &[
    LawParam::real("p0", "N", "", "P", "peak normal force").req(),
    LawParam::real("d0", "m", "", "D", "gap at which the normal force is p0/2").req(),
    LawParam::real(
        "dt",
        "m",
        "",
        "D",
        "gap beyond which the normal force is zero",
    )
    .req(),
    LawParam::real("ks", "N/m", "0", "K", "shear stiffness"),
    FRICTION,
    rolling::PARAMS[0],
    rolling::PARAMS[1],
    rolling::PARAMS[2],
];

/// Fuente–Felippa nonlinear elastic normal force, linear tangential with slip.
pub struct Nonlinear;

/// (3√3/8): the largest slope of 1/(1+x²).
const MAX_SLOPE: Real = 0.649_519_052_838_329;

impl Nonlinear {
    /// Largest tangent normal stiffness max |df_n/dd| = (3√3/8) p0/d0, N/m.
    #[inline(always)]
    pub fn max_stiffness(p: &PairParams) -> Real {
        MAX_SLOPE * p.p0 / p.d0
    }
}

impl ContactLaw for Nonlinear {
    #[inline(always)]
    fn normal_at(p: &PairParams, un: Real, _a: Real) -> (Real, Real) {
        let k = Self::max_stiffness(p);
        if un >= 0.0 {
            return (p.p0, k);
        }
        let d = -un;
        if d > p.d_t {
            return (0.0, 0.0);
        }
        let x = d / p.d0;
        (p.p0 / (1.0 + x * x), k)
    }
    #[inline(always)]
    fn shear_stiffness(p: &PairParams, _a: Real, _fn_el: Real, _ht: Real) -> Real {
        p.ks
    }
    const GAP: bool = true;
    #[inline(always)]
    fn range(p: &PairParams) -> Real {
        p.d_t
    }
    fn range_of(materials: &[Material]) -> Real {
        materials.iter().map(|m| m.d_t).fold(0.0, Real::max)
    }
    fn k_ref(p: &PairParams, _r_min: Real) -> Real {
        Self::max_stiffness(p)
    }
}
