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
    /// a = √(R* u_n), shared by both stiffnesses.
    #[inline(always)]
    fn contact_radius(_p: &PairParams, un: Real, r_eff: Real) -> Real {
        (r_eff * un).sqrt()
    }
    #[inline(always)]
    fn normal_at(p: &PairParams, un: Real, a: Real) -> (Real, Real) {
        (4.0 / 3.0 * p.e_star * a * un, 2.0 * p.e_star * a)
    }
    #[inline(always)]
    fn shear_stiffness(p: &PairParams, a: Real, fn_el: Real, ht: Real) -> Real {
        let k0 = 8.0 * p.g_star * a;
        let limit = p.friction * fn_el;
        if limit.is_finite() && limit > 0.0 {
            // Mindlin's factor; cbrt(1) is exactly 1, so a contact without tangential load
            // (or one too small to change 1 − |f_t|/(μ f_n)) skips the root with the same bits.
            let x = (1.0 - ht / limit).max(0.0);
            if x < 1.0 {
                k0 * cbrt(x)
            } else {
                k0
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::contact::Material;

    /// The contact radius a = √(R* u) is computed once and handed on: the forces and
    /// stiffnesses from it are the closed forms bit for bit, and skipping Mindlin's root where
    /// its argument is exactly 1 gives the bits of taking it (cbrt(1) = 1 exactly).
    #[test]
    fn stiffnesses_from_one_contact_radius() {
        let m = Material {
            shear_modulus: 2e9,
            poisson: 0.25,
            friction: 0.5,
            ..Material::default()
        };
        let p = PairParams::mix(&m, Some(&m));
        let (r_eff, un): (Real, Real) = (2.5e-4, 3.7e-7);
        let root = (r_eff * un).sqrt();
        let a = HertzMindlin::contact_radius(&p, un, r_eff);
        assert_eq!(a.to_bits(), root.to_bits());
        let (f, kn) = HertzMindlin::normal(&p, un, r_eff);
        assert_eq!(f.to_bits(), (4.0 / 3.0 * p.e_star * root * un).to_bits());
        assert_eq!(kn.to_bits(), (2.0 * p.e_star * root).to_bits());
        let k0 = 8.0 * p.g_star * root;
        assert_eq!(cbrt(1.0).to_bits(), 1.0f64.to_bits());
        // No tangential load, one too small to show in 1 − |f_t|/(μ f_n), and a real one.
        for ht in [0.0, 1e-17 * f, 0.3 * 0.5 * f] {
            let kt = HertzMindlin::shear_stiffness(&p, a, f, ht);
            let full = k0 * cbrt((1.0 - ht / (0.5 * f)).max(0.0));
            assert_eq!(kt.to_bits(), full.to_bits(), "ht {ht:e}");
        }
        // At the Coulomb limit the tangential stiffness vanishes; without friction it is k0.
        assert_eq!(HertzMindlin::shear_stiffness(&p, a, f, 0.5 * f), 0.0);
        let p0 = PairParams {
            friction: Real::INFINITY,
            ..p
        };
        assert_eq!(HertzMindlin::shear_stiffness(&p0, a, f, 1.0), k0);
        // k_t(0) / k_n = 4 G*/E*, Mindlin's ratio.
        let ratio = k0 / kn;
        assert!((ratio - 4.0 * p.g_star / p.e_star).abs() < 1e-15 * ratio);
    }
}
