//! Fluid–particle friction coefficient β (docs/physics.md §8.1, eq. 3.28–3.31; Bouillard et al. 1989,
//! the Ergun / Wen–Yu pair that Tsuji et al. used).
//!
//! β is the interaction force per unit volume of mixture per unit relative velocity,
//! kg/(m³·s) = Pa·s/m²: f_int = β (v̄ − u) (eq. 3.27), u the interstitial fluid velocity.

use crate::core::math::Real;

/// Porosity at and below which eq. 3.28 (Ergun) is used; above it, eq. 3.29 (Wen–Yu).
pub const DENSE_LIMIT: Real = 0.8;

/// Which correlation gave β.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// Eq. 3.28 (Ergun), n ≤ 0.8.
    Ergun,
    /// Eq. 3.29 (Wen–Yu, single-sphere C_D corrected by n^−1.7), n > 0.8.
    WenYu,
}

/// Particle Reynolds number, eq. 3.31: Re = n |v − u| d / ν_f with ν_f = μ / ρ.
#[inline]
pub fn reynolds(n: Real, w: Real, d: Real, mu: Real, rho: Real) -> Real {
    n * w * d * rho / mu
}

/// Drag coefficient of a sphere, eq. 3.30 (Schiller–Naumann): 24/Re (1 + 0.15 Re^0.687) for
/// Re ≤ 1000, 0.44 above.
#[inline]
pub fn drag_coefficient(re: Real) -> Real {
    if re <= 1000.0 {
        24.0 / re * (1.0 + 0.15 * re.powf(0.687))
    } else {
        0.44
    }
}

/// Eq. 3.28: β = 150 (1−n)² μ / (n d²) + 1.75 (1−n) ρ |v−u| / d.
#[inline]
pub fn beta_ergun(n: Real, d: Real, w: Real, mu: Real, rho: Real) -> Real {
    ergun_phi(n, 1.0 - n, d, w, mu, rho)
}

/// Eq. 3.29: β = ¾ ρ C_D (1−n) n^−1.7 |v−u| / d, C_D from eq. 3.30 at Re from eq. 3.31.
#[inline]
pub fn beta_wen_yu(n: Real, d: Real, w: Real, mu: Real, rho: Real) -> Real {
    wen_yu_phi(n, 1.0 - n, d, w, mu, rho)
}

/// β for porosity `n`, mean diameter `d` (m), relative speed `w` = |v̄ − u| (m/s), viscosity
/// `mu` (Pa·s) and density `rho` (kg/m³): eq. 3.28 for n ≤ 0.8, eq. 3.29 above.
#[inline]
pub fn beta(n: Real, d: Real, w: Real, mu: Real, rho: Real) -> (Real, Branch) {
    beta_phi(n, 1.0 - n, d, w, mu, rho)
}

/// [`beta`] with the solid fraction φ = 1 − n passed separately, so that β/φ keeps its
/// precision in nearly empty cells (φ ≪ 1).
#[inline]
pub fn beta_phi(n: Real, phi: Real, d: Real, w: Real, mu: Real, rho: Real) -> (Real, Branch) {
    if n <= DENSE_LIMIT {
        (ergun_phi(n, phi, d, w, mu, rho), Branch::Ergun)
    } else {
        (wen_yu_phi(n, phi, d, w, mu, rho), Branch::WenYu)
    }
}

#[inline]
fn ergun_phi(n: Real, phi: Real, d: Real, w: Real, mu: Real, rho: Real) -> Real {
    150.0 * phi * phi * mu / (n * d * d) + 1.75 * phi * rho * w / d
}

/// Written with C_D |v−u| so that it stays finite (Stokes limit) as |v−u| → 0.
#[inline]
fn wen_yu_phi(n: Real, phi: Real, d: Real, w: Real, mu: Real, rho: Real) -> Real {
    let re = reynolds(n, w, d, mu, rho);
    let cd_w = if re <= 1000.0 {
        // 24/Re · w = 24 μ / (n d ρ)
        24.0 * mu / (n * d * rho) * (1.0 + 0.15 * re.powf(0.687))
    } else {
        0.44 * w
    };
    0.75 * rho * cd_w * phi * n.powf(-1.7) / d
}

/// d ln β / d ln |v − u| at the given state: 0 for a purely viscous (linear) drag, 1 for a
/// purely inertial (quadratic) one. The grid solver uses it to relax its Picard iteration.
pub fn beta_elasticity(n: Real, phi: Real, d: Real, w: Real, mu: Real, rho: Real) -> Real {
    if n <= DENSE_LIMIT {
        let b1 = 150.0 * phi * phi * mu / (n * d * d);
        let b2w = 1.75 * phi * rho * w / d;
        if b1 + b2w > 0.0 {
            b2w / (b1 + b2w)
        } else {
            0.0
        }
    } else {
        let re = reynolds(n, w, d, mu, rho);
        if re <= 1000.0 {
            let x = 0.15 * re.powf(0.687);
            0.687 * x / (1.0 + x)
        } else {
            1.0
        }
    }
}
