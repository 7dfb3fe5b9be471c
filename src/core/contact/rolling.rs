//! Rolling resistance: a moment at each contact that resists the relative rotation of the two
//! bodies in the contact plane, for any contact law, ball–ball and ball–wall.
//!
//! Notation: `n` the unit normal (b → a), ω_r = (ω_a − ω_b) − n (n·(ω_a − ω_b)) the relative
//! rotation rate in the contact plane (rad/s; the torsional part about `n` is left free), R* =
//! R_a R_b / (R_a + R_b) the effective radius (m; R_a for a wall), F_n the contact's normal force
//! (N), Δt the timestep (s). The stored moment M (N·m) is the moment on a (b gets −M); it is
//! kept per contact, rotated with the contact plane each step (as the tangential history,
//! [`rotate_history`]), and incremented against the relative rotation:
//!
//! ```text
//! M ← M − k_r ω_r Δt,        |M| ≤ M_max = μ_r R* |F_n|
//! ```
//!
//! When the increment takes |M| past M_max the stored moment is scaled back to M_max (the capped
//! value is what is kept, so the spring does not wind up while the contact rolls). The two
//! models differ in the rolling stiffness k_r (N·m/rad) and a damper:
//!
//! - **EPSD2** (PFC `rrlinear`, LIGGGHTS `epsd2`): k_r = k_t R*², with k_t the contact's
//!   tangent shear stiffness (Iwashita & Oda 1998). No damper: with this k_r the rolling
//!   frequency equals the shear frequency, so the contact's own dashpots and local damping
//!   suffice (Wensrich & Katterfeld 2012).
//! - **Type C** (Ai et al. 2011, LIGGGHTS `epsd`): k_r = 2.25 k_n μ_r² R*², with k_n the
//!   contact's tangent normal stiffness, plus a viscous damper M_d = −η_r 2 √(I_r k_r) ω_r
//!   added to the applied moment (not stored) while the spring is below the cap, and off at the
//!   cap. I_r is the reduced moment of inertia of the pair about the contact point,
//!   I_r = I_a I_b / (I_a + I_b) with I = 7/5 m R² (a solid sphere's 2/5 m R² plus m R², by the
//!   parallel-axis theorem), and I_a for a wall.
//!
//! Mixing (two ball groups): μ_r the smaller of the two (a group without rolling resistance
//! gives none), type C when either side asks for it, η_r the mean. A wall contact takes the
//! ball's rolling properties (a wall has none of its own).
//!
//! References: Iwashita K., Oda M. (1998), J. Eng. Mech. 124(3):285–292; Ai J., Chen J.-F.,
//! Rotter J. M., Ooi J. Y. (2011), Powder Technol. 206:269–282; Wensrich C. M., Katterfeld A.
//! (2012), Powder Technol. 217:409–417; Itasca PFC, rolling resistance linear model
//! (`rrlinear`); LIGGGHTS `gran rolling_friction epsd2` and `epsd`.

use super::{rotate_history, LawParam, ParamKind};
use crate::core::error::{CoreError, CoreResult};
use crate::core::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// Which rolling-resistance model a material uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RollingModel {
    /// k_r = k_t R*², no damper (PFC `rrlinear`, LIGGGHTS EPSD2).
    #[default]
    Epsd2,
    /// k_r = 2.25 k_n μ_r² R*² with a viscous damper (Ai et al. 2011 type C, LIGGGHTS EPSD).
    TypeC,
}

impl RollingModel {
    /// Every model, in keyword order.
    pub const ALL: [RollingModel; 2] = [RollingModel::Epsd2, RollingModel::TypeC];

    /// The models' keywords, in [`RollingModel::ALL`] order.
    pub const NAMES: [&'static str; 2] = ["epsd2", "typec"];

    /// The model's keyword (`rolling-model epsd2|typec`).
    pub fn name(self) -> &'static str {
        RollingModel::NAMES[self as usize]
    }

    /// The model of keyword `name`.
    pub fn from_name(name: &str) -> Option<RollingModel> {
        RollingModel::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(name))
    }
}

/// The rolling keywords, rows of every law's parameters ([`super::LAWS`]).
pub const PARAMS: [LawParam; 3] = [
    LawParam::real(
        "rolling-friction",
        "-",
        "0",
        "MU_R",
        "rolling friction coefficient mu_r: the rolling moment M is capped at mu_r R* |Fn| \
         (R* = R1 R2/(R1+R2), R for a wall); 0 = no rolling resistance. See docs/contact.md",
    ),
    LawParam {
        name: "rolling-model",
        kind: ParamKind::Word(&RollingModel::NAMES),
        unit: "-",
        default: "epsd2",
        required: false,
        meta: "M",
        doc: "rolling stiffness: `epsd2` kr = ks R*^2, no damper (PFC rrlinear, LIGGGHTS epsd2); `typec` \
              kr = 2.25 kn mu_r^2 R*^2 with the damper of `rolling-damping` (Ai et al. 2011 type C, LIGGGHTS epsd)",
    },
    LawParam::real(
        "rolling-damping",
        "-",
        "0",
        "ETA_R",
        "type C rolling damper eta_r in [0,1]: a moment -eta_r 2 sqrt(I_r kr) w_r below the cap, off at \
         it (I_r: the pair's reduced inertia about the contact point, 7/5 m R^2 per ball)",
    ),
];

/// Rolling-resistance properties of one ball group.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rolling {
    /// Rolling friction coefficient μ_r, dimensionless (a lever arm in units of R*: the largest
    /// moment is μ_r R* |F_n|); 0: no rolling resistance.
    pub friction: Real,
    /// The stiffness model.
    pub model: RollingModel,
    /// Type C viscous damping ratio η_r, dimensionless, 0 ≤ η_r ≤ 1 (1: critical); 0 for EPSD2.
    pub damping: Real,
}

impl Rolling {
    /// Check the properties: μ_r ≥ 0, 0 ≤ η_r ≤ 1, and a damper only with type C.
    pub fn validate(&self) -> CoreResult<()> {
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(CoreError::invalid(
                "rolling-friction",
                format!("expected a finite value >= 0, got {}", self.friction),
            ));
        }
        if !(self.damping.is_finite() && (0.0..=1.0).contains(&self.damping)) {
            return Err(CoreError::invalid(
                "rolling-damping",
                format!("expected 0 <= eta_r <= 1, got {}", self.damping),
            ));
        }
        if self.damping > 0.0 && self.model != RollingModel::TypeC {
            return Err(CoreError::invalid(
                "rolling-damping",
                "the damper belongs to `rolling-model typec`; epsd2 has none".to_string(),
            ));
        }
        Ok(())
    }
}

/// Mixed rolling parameters of a contact, computed once per material pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RollingPair {
    /// μ_r, dimensionless (0: none).
    pub mu: Real,
    /// k_r / R*² per unit shear stiffness: 1 for EPSD2, 0 for type C.
    pub per_kt: Real,
    /// k_r / R*² per unit normal stiffness: 2.25 μ_r² for type C, 0 for EPSD2.
    pub per_kn: Real,
    /// Type C damping ratio η_r (0: no damper).
    pub eta: Real,
}

impl RollingPair {
    /// Mix two groups' properties (`b = None`: a wall, the ball's alone) by the rules in the
    /// module docs.
    pub fn mix(a: &Rolling, b: Option<&Rolling>) -> RollingPair {
        let (mu, type_c, eta) = match b {
            None => (a.friction, a.model == RollingModel::TypeC, a.damping),
            Some(b) => (
                a.friction.min(b.friction),
                a.model == RollingModel::TypeC || b.model == RollingModel::TypeC,
                0.5 * (a.damping + b.damping),
            ),
        };
        if type_c {
            RollingPair {
                mu,
                per_kt: 0.0,
                per_kn: 2.25 * mu * mu,
                eta,
            }
        } else {
            RollingPair {
                mu,
                per_kt: 1.0,
                per_kn: 0.0,
                eta: 0.0,
            }
        }
    }

    /// Rolling stiffness k_r (N·m/rad) at effective radius `r_eff` (m) for the contact's
    /// tangent normal and shear stiffnesses `kn`, `kt` (N/m).
    #[inline(always)]
    pub fn stiffness(&self, r_eff: Real, kn: Real, kt: Real) -> Real {
        r_eff * r_eff * (self.per_kt * kt + self.per_kn * kn)
    }
}

/// Moment of inertia of a ball about a point on its surface, 7/5 m R² (kg·m²), for the type C
/// damper's I_r.
#[inline(always)]
pub fn contact_inertia(mass: Real, radius: Real) -> Real {
    1.4 * mass * radius * radius
}

/// One step of the rolling moment of a contact (see the module docs). `m`: the stored moment on
/// a (N·m), updated; `w_rel`: ω_a − ω_b (rad/s); `f_n`: the normal force (N); `i_r`: the pair's
/// reduced inertia about the contact point (kg·m², read only by the type C damper). Returns the
/// moment to apply to a (N·m; b gets its opposite) and k_r (N·m/rad, for the timestep).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rolling_moment(
    rp: &RollingPair,
    r_eff: Real,
    kn: Real,
    kt: Real,
    f_n: Real,
    n: &Vec3,
    w_rel: &Vec3,
    i_r: impl FnOnce() -> Real,
    m: &mut Vec3,
    dt: Real,
) -> (Vec3, Real) {
    if rp.mu <= 0.0 {
        *m = Vec3::zeros();
        return (Vec3::zeros(), 0.0);
    }
    rotate_history(m, n);
    let wr = w_rel - n * n.dot(w_rel);
    let kr = rp.stiffness(r_eff, kn, kt);
    *m -= wr * (kr * dt);
    let cap = rp.mu * r_eff * f_n.abs();
    let m2 = m.norm_squared();
    if m2 > cap * cap {
        // At the cap: the stored moment is the capped one, and the damper is off.
        *m *= cap / m2.sqrt();
        return (*m, kr);
    }
    let total = if rp.eta > 0.0 {
        *m - wr * (rp.eta * 2.0 * (i_r() * kr).sqrt())
    } else {
        *m
    };
    (total, kr)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn epsd2(mu: Real) -> RollingPair {
        RollingPair::mix(
            &Rolling {
                friction: mu,
                ..Rolling::default()
            },
            None,
        )
    }

    /// A constant relative rotation rate winds the moment linearly, −k_r ω Δt per step, until it
    /// meets the cap μ_r R* |F_n|, where it stays.
    #[test]
    fn moment_winds_linearly_then_caps() {
        let rp = epsd2(0.2);
        let (r, kt, f_n, dt) = (0.01, 1e5, 10.0, 1e-5);
        let n = Vec3::z();
        let w = Vec3::new(3.0, 0.0, 0.0);
        let kr = kt * r * r;
        let cap = 0.2 * r * f_n;
        let mut m = Vec3::zeros();
        for step in 1..=2000 {
            let (applied, k) = rolling_moment(&rp, r, 0.0, kt, f_n, &n, &w, || 0.0, &mut m, dt);
            assert_eq!(k, kr);
            assert_eq!(applied, m);
            let free = kr * 3.0 * dt * step as Real;
            let expect = free.min(cap);
            assert!(
                (m.x + expect).abs() <= 1e-12 * cap,
                "step {step}: {} vs {}",
                m.x,
                -expect
            );
            assert_eq!((m.y, m.z), (0.0, 0.0));
        }
    }

    /// The torsional part of the relative rotation (about the normal) gives no moment.
    #[test]
    fn twist_is_free() {
        let rp = epsd2(0.5);
        let mut m = Vec3::zeros();
        let n = Vec3::new(0.0, 0.6, 0.8);
        let (t, _) = rolling_moment(
            &rp,
            0.01,
            1e5,
            1e5,
            5.0,
            &n,
            &(n * 7.0),
            || 1.0,
            &mut m,
            1e-4,
        );
        assert!(t.norm() < 1e-18 && m.norm() < 1e-18, "{t:?}");
    }

    /// Type C: k_r = 2.25 k_n μ_r² R*², and the damper −η_r 2√(I_r k_r) ω_r is applied below
    /// the cap but neither stored nor applied at it.
    #[test]
    fn type_c_stiffness_and_damper() {
        let rolling = Rolling {
            friction: 0.3,
            model: RollingModel::TypeC,
            damping: 0.4,
        };
        assert!(rolling.validate().is_ok());
        let rp = RollingPair::mix(&rolling, None);
        let (r, kn, dt, i_r) = (0.01, 2e5, 1e-6, 3e-7);
        let kr = 2.25 * kn * 0.09 * r * r;
        assert!((rp.stiffness(r, kn, 7.0) - kr).abs() <= 1e-15 * kr);
        let w = Vec3::new(0.0, 2.0, 0.0);
        let mut m = Vec3::zeros();
        let (t, k) = rolling_moment(&rp, r, kn, 7.0, 100.0, &Vec3::z(), &w, || i_r, &mut m, dt);
        assert_eq!(k, kr);
        let spring = -kr * 2.0 * dt;
        let damper = -0.4 * 2.0 * (i_r * kr).sqrt() * 2.0;
        assert!((m.y - spring).abs() <= 1e-12 * spring.abs());
        assert!((t.y - (spring + damper)).abs() <= 1e-12 * damper.abs());
        // At the cap (tiny normal force) only the capped spring acts.
        let mut m = Vec3::zeros();
        let (t, _) = rolling_moment(&rp, r, kn, 7.0, 1e-9, &Vec3::z(), &w, || i_r, &mut m, dt);
        let cap = 0.3 * r * 1e-9;
        assert!((m.norm() - cap).abs() <= 1e-12 * cap && t == m);
    }

    #[test]
    fn mixing_and_validation() {
        let a = Rolling {
            friction: 0.4,
            model: RollingModel::Epsd2,
            damping: 0.0,
        };
        let b = Rolling {
            friction: 0.1,
            model: RollingModel::TypeC,
            damping: 0.3,
        };
        let p = RollingPair::mix(&a, Some(&b));
        assert_eq!(p.mu, 0.1);
        assert_eq!(p.per_kt, 0.0);
        assert!((p.per_kn - 2.25 * 0.01).abs() < 1e-15);
        assert_eq!(p.eta, 0.15);
        let e = Rolling { damping: 0.3, ..a }
            .validate()
            .unwrap_err()
            .to_string();
        assert!(e.contains("rolling-damping") && e.contains("typec"), "{e}");
        let e = Rolling {
            friction: -1.0,
            ..a
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("rolling-friction"), "{e}");
        assert_eq!(RollingModel::from_name("TypeC"), Some(RollingModel::TypeC));
        assert_eq!(RollingModel::from_name("cdt"), None);
    }
}
