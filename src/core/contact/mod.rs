//! Contact laws: a trait as the contract, an enum as the dispatch (hoisted out of the
//! per-contact loop), one shared kernel for what all laws do alike (dashpots, tangential
//! history, Coulomb limit), and one table ([`LAWS`]) of every law's keyword and parameters,
//! which the command registry, the executor and [`Material::default`] read.
//!
//! # To add a contact law
//!
//! 1. Write `src/core/contact/NAME.rs`: a unit struct implementing [`ContactLaw`] (`normal_at`:
//!    the elastic normal force and tangent stiffness; `shear_stiffness`; `contact_radius` if
//!    both stiffnesses scale with the contact's size; the dashpots if the
//!    stiffness is not constant; `GAP`, `range` and `range_of` for a law that acts across a
//!    gap; `k_ref` if its reference stiffness is not `k_n`; `restitution` if its dashpot does
//!    not give the linear law's), with its equations and references in the module doc, and
//!    `pub(super) const PARAMS: &[LawParam]`, its keywords (name, unit, default, help).
//! 2. Here: `mod NAME;`, a [`LawKind`] variant, its row in [`LAWS`] (in `LawKind` order), its
//!    arm in [`with_law!`], and any new [`Material`] field (unit in its doc, its keyword in
//!    [`Material::param`], its check in [`Material::validate`], its mixing in
//!    [`PairParams::mix`]).
//! 3. Test it against a closed form in `tests/it/law_NAME.rs`; write its equations in
//!    docs/physics.md §3 and its use in docs/contact.md.
//!
//! The world, the force pass, the contact listing, the `contact model` command, `help` and
//! completion follow from the trait, the row and the macro.
//!
//! Conventions for every law: `n` is the unit normal from entity b to entity a, `un > 0` the
//! overlap (m), `vrel` the velocity of a relative to b at the contact point (m/s). The
//! tangential history `h` is the elastic tangential force on a (N), kept per contact,
//! rotated with the contact plane each step and incremented by −k_t v_t Δt.
//!
//! Mixing rules (contact between materials A and B, or a ball and a wall with material B):
//! - linear: k = 2 k_A k_B / (k_A + k_B) (two springs in series, scaled so equal materials
//!   keep their value); a rigid wall (no material) gives the ball's k;
//! - Hertz: 1/E* = (1−ν_A²)/E_A + (1−ν_B²)/E_B and 1/G* = (2−ν_A)/G_A + (2−ν_B)/G_B with
//!   E = 2G(1+ν); a rigid wall drops its term (Chung & Ooi's rigid plane);
//! - friction: the smaller coefficient (a coefficient of 0 means *no* Coulomb limit, i.e. pure
//!   Hooke / pure Mindlin, as PFC's linear model has it);
//! - damping ratios: the mean of the two; a rigid wall takes the ball's.
//! - dashpot mode: full when either side asks for it (walls never do, so a wall contact takes
//!   the ball's mode).
//! - nonlinear law (p0, d0, d_T): the mean of the two; a rigid wall takes the ball's.
//! - rolling resistance (μ_r, model, η_r): see [`rolling`]; a wall contact takes the ball's.
//!
//! Rolling resistance is not a law but a moment added to any law's contacts, in its own file
//! ([`rolling`]): its properties are a field of [`Material`], its mixed parameters a field of
//! [`PairParams`], its keywords rows of every law's parameters ([`rolling::PARAMS`]), and the
//! force pass adds its moment where a model has it.

mod brittle;
mod hertz_mindlin;
mod linear;
mod nonlinear;
pub mod rolling;

pub use brittle::{evaluate_cohesive, Brittle};
pub use hertz_mindlin::HertzMindlin;
pub use linear::Linear;
pub use nonlinear::Nonlinear;
pub use rolling::{Rolling, RollingModel, RollingPair};

use super::error::{non_negative, positive, CoreError, CoreResult};
use super::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// Which law the model's contacts use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LawKind {
    /// Linear spring with Coulomb slip (PFC "linear"), see [`Linear`].
    Linear,
    /// Simplified Hertz-Mindlin, see [`HertzMindlin`].
    Hertz,
    /// Linear with breakable cohesion on the contacts present at installation, see [`Brittle`].
    Brittle,
    /// Fuente–Felippa nonlinear elastic gap law, see [`Nonlinear`].
    Nonlinear,
}

impl LawKind {
    /// The law's keyword (`contact model NAME`).
    pub fn name(self) -> &'static str {
        self.spec().keyword
    }

    /// The law's row of [`LAWS`].
    pub fn spec(self) -> &'static LawSpec {
        &LAWS[self as usize]
    }

    /// The law of keyword `name`.
    pub fn from_name(name: &str) -> Option<LawKind> {
        LAWS.iter().find(|l| l.keyword == name).map(|l| l.kind)
    }
}

/// Run `$body` with `$L` the [`ContactLaw`] type of the [`LawKind`] `$kind`: the one match
/// from a law's kind to its code (monomorphised, so the body runs at full speed).
macro_rules! with_law {
    ($kind:expr, $L:ident => $body:expr) => {
        match $kind {
            $crate::core::contact::LawKind::Linear => {
                type $L = $crate::core::contact::Linear;
                $body
            }
            $crate::core::contact::LawKind::Hertz => {
                type $L = $crate::core::contact::HertzMindlin;
                $body
            }
            $crate::core::contact::LawKind::Brittle => {
                type $L = $crate::core::contact::Brittle;
                $body
            }
            $crate::core::contact::LawKind::Nonlinear => {
                type $L = $crate::core::contact::Nonlinear;
                $body
            }
        }
    };
}
pub(crate) use with_law;

/// The type of a law parameter's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamKind {
    /// A real number.
    Real,
    /// One word out of a list.
    Word(&'static [&'static str]),
}

/// One keyword of a law's scope (`contact model NAME KEYWORD VALUE ...`): the schema the command
/// registry, `help` and the executor read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawParam {
    /// The keyword, which is also the parameter's name in [`Material::param`] and in errors.
    pub name: &'static str,
    /// Its value's type.
    pub kind: ParamKind,
    /// SI unit, `-` when dimensionless.
    pub unit: &'static str,
    /// Default as text: a number, a word, the name of an earlier parameter whose value it takes
    /// (`ks` defaults to `kn`), or "" (required, or not set unless given).
    pub default: &'static str,
    /// Must be given.
    pub required: bool,
    /// Placeholder in syntax lines (`K`, `MU`).
    pub meta: &'static str,
    /// One-line help.
    pub doc: &'static str,
}

impl LawParam {
    /// A real parameter.
    pub(crate) const fn real(
        name: &'static str,
        unit: &'static str,
        default: &'static str,
        meta: &'static str,
        doc: &'static str,
    ) -> LawParam {
        LawParam {
            name,
            kind: ParamKind::Real,
            unit,
            default,
            required: false,
            meta,
            doc,
        }
    }

    /// The same parameter, required.
    pub(crate) const fn req(mut self) -> LawParam {
        self.required = true;
        self
    }

    /// The same parameter with another help line (the law's own wording).
    pub(crate) const fn doc(mut self, doc: &'static str) -> LawParam {
        self.doc = doc;
        self
    }

    /// The default as a number, when it is one.
    pub fn default_real(&self) -> Option<Real> {
        self.default.trim().parse().ok()
    }
}

/// A value given for a law parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue<'a> {
    /// A number.
    Real(Real),
    /// A word.
    Word(&'a str),
}

/// One contact law: its kind, keyword, help and parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawSpec {
    /// The law.
    pub kind: LawKind,
    /// Its keyword (`contact model NAME`).
    pub keyword: &'static str,
    /// One-line help.
    pub doc: &'static str,
    /// Its keywords, in help order (a parameter defaulting to another comes after it).
    pub params: &'static [LawParam],
}

/// Every contact law, in [`LawKind`] order: one row per law.
pub const LAWS: [LawSpec; 4] = [
    LawSpec {
        kind: LawKind::Linear,
        keyword: "linear",
        doc: "linear spring-dashpot with Coulomb slip",
        params: linear::PARAMS,
    },
    LawSpec {
        kind: LawKind::Hertz,
        keyword: "hertz",
        doc: "simplified Hertz-Mindlin",
        params: hertz_mindlin::PARAMS,
    },
    LawSpec {
        kind: LawKind::Brittle,
        keyword: "brittle",
        doc: "linear elastic with breakable cohesion (Onate and Rojek 2004)",
        params: brittle::PARAMS,
    },
    LawSpec {
        kind: LawKind::Nonlinear,
        keyword: "nonlinear",
        doc: "nonlinear elastic gap law (Fuente and Felippa 1991)",
        params: nonlinear::PARAMS,
    },
];

/// The keywords of [`LAWS`], in order.
pub const LAW_KEYWORDS: [&str; LAWS.len()] = {
    let mut k = [""; LAWS.len()];
    let mut i = 0;
    while i < LAWS.len() {
        k[i] = LAWS[i].keyword;
        i += 1;
    }
    k
};

/// Friction: the same keyword on every law (each law words its help).
pub(crate) const FRICTION: LawParam = LawParam::real(
    "friction",
    "-",
    "0",
    "MU",
    "friction coefficient mu = tan(phi)",
);
/// Normal dashpot ratio.
pub(crate) const DAMP_NORMAL: LawParam = LawParam::real(
    "damp-normal",
    "-",
    "0",
    "B",
    "normal dashpot, as a fraction of critical damping",
);
/// Shear dashpot ratio.
pub(crate) const DAMP_SHEAR: LawParam = LawParam::real(
    "damp-shear",
    "-",
    "0",
    "B",
    "shear dashpot, as a fraction of critical damping",
);
/// The dashpot mode.
pub(crate) const DASHPOT_MODE: LawParam = LawParam {
    name: "dashpot-mode",
    kind: ParamKind::Word(&DashpotMode::NAMES),
    unit: "-",
    default: "no-tension",
    required: false,
    meta: "M",
    doc: "what the normal dashpot may do (PFC dashpot mode 0 full, 1 no tension): `full` lets the total \
     normal force k un - c vn turn tensile while the balls separate, until the overlap ends; `no-tension` \
     cuts it at zero, so a rebounding ball leaves with no force on it once the dashpot would pull",
};
/// The restitution coefficient, which sets `damp-normal`.
pub(crate) const RESTITUTION: LawParam = LawParam::real(
    "restitution",
    "-",
    "",
    "E",
    "coefficient of restitution e in (0,1]: sets the normal dashpot from e instead of `damp-normal` \
     (for the chosen `dashpot-mode`)",
);
/// The dashpot parameters, which every law's kernel applies: a law that does not list them
/// gets their defaults.
const DASHPOTS: [LawParam; 3] = [DAMP_NORMAL, DAMP_SHEAR, DASHPOT_MODE];

impl LawSpec {
    /// The material of this law: `base` (fields this law does not use are kept), each of its
    /// parameters set to the value `given` returns for its keyword or else to its default, and
    /// `restitution`, when given, turned into `damp-normal`. An error names the parameter by
    /// its keyword ([`CoreError::InvalidParameter`]); nothing is changed then.
    pub fn material<'a>(
        &self,
        base: &Material,
        given: impl Fn(&str) -> Option<ParamValue<'a>>,
    ) -> CoreResult<Material> {
        let mut m = base.clone();
        let listed = |name: &str| self.params.iter().any(|p| p.name == name);
        let defaults = DASHPOTS.iter().filter(|p| !listed(p.name));
        let mut restitution = None;
        for p in self.params.iter().chain(defaults) {
            let value = match given(p.name) {
                Some(v) => v,
                None if p.default.is_empty() && !p.required => continue,
                None => match p.kind {
                    ParamKind::Word(_) => ParamValue::Word(p.default),
                    ParamKind::Real => ParamValue::Real(match p.default_real() {
                        Some(x) => x,
                        None if p.required => Real::NAN,
                        // The value of the parameter it names, set earlier.
                        None => m.param(p.default).map_or(Real::NAN, |x| *x),
                    }),
                },
            };
            if p.name == RESTITUTION.name {
                restitution = Some(value);
                continue;
            }
            m.set_param(p.name, value)?;
        }
        if let Some(e) = restitution {
            let ParamValue::Real(e) = e else {
                return Err(CoreError::invalid(RESTITUTION.name, "expected a number"));
            };
            m.damp_normal = damping_ratio_for_restitution_in(self.kind, m.dashpot_mode, e)?;
        }
        m.validate()?;
        Ok(m)
    }
}

/// What the normal dashpot may do to the total normal force (PFC's dashpot mode).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DashpotMode {
    /// PFC mode 0: the dashpot acts in full, so while the balls separate the total normal force
    /// k u_n − c_n v_n may turn tensile (an attraction) until the overlap ends.
    Full,
    /// PFC mode 1: no tension, the total normal force is cut at zero; a rebounding ball leaves
    /// the contact with no force on it once the dashpot would pull.
    #[default]
    NoTension,
}

impl DashpotMode {
    /// Every mode, in keyword order.
    pub const ALL: [DashpotMode; 2] = [DashpotMode::Full, DashpotMode::NoTension];
    /// The modes' keywords, in [`DashpotMode::ALL`] order.
    pub const NAMES: [&'static str; 2] = ["full", "no-tension"];

    /// The mode's keyword (`dashpot-mode full|no-tension`).
    pub fn name(self) -> &'static str {
        DashpotMode::NAMES[self as usize]
    }

    /// The mode of keyword `name`.
    pub fn from_name(name: &str) -> Option<DashpotMode> {
        DashpotMode::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Contact properties of one ball group or one wall. Only the fields of the active law are used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Linear normal stiffness, N/m.
    pub kn: Real,
    /// Linear shear stiffness, N/m.
    pub ks: Real,
    /// Hertz: shear modulus G, Pa.
    pub shear_modulus: Real,
    /// Hertz: Poisson's ratio ν, dimensionless.
    pub poisson: Real,
    /// Coulomb friction coefficient μ = tan φ, dimensionless (0: no slip limit).
    pub friction: Real,
    /// Normal dashpot as a fraction of critical damping, dimensionless.
    pub damp_normal: Real,
    /// Shear dashpot as a fraction of critical damping, dimensionless.
    pub damp_shear: Real,
    /// What the normal dashpot may do to the total normal force.
    #[serde(default)]
    pub dashpot_mode: DashpotMode,
    /// Brittle: tensile strength of the cohesion, N.
    #[serde(default = "default_tension")]
    pub tension: Real,
    /// Brittle: shear strength of the cohesion, N (0: it does not break in shear).
    #[serde(default)]
    pub cohesion: Real,
    /// Nonlinear: peak normal force p0, N.
    #[serde(default = "default_p0")]
    pub p0: Real,
    /// Nonlinear: gap d0 at which the normal force is p0/2, m.
    #[serde(default = "default_d0")]
    pub d0: Real,
    /// Nonlinear: gap d_T beyond which the normal force is zero, m.
    #[serde(default = "default_dt")]
    pub d_t: Real,
    /// Rolling resistance (μ_r 0: none). Saved in the save file's own rolling section, so that
    /// files written before it existed decode unchanged.
    #[serde(skip)]
    pub rolling: Rolling,
}

fn default_tension() -> Real {
    1.0
}
fn default_p0() -> Real {
    1.0
}
fn default_d0() -> Real {
    1e-4
}
fn default_dt() -> Real {
    1e-3
}

/// The table's numeric default of parameter `name`, from the first law that gives one.
fn table_default(name: &str) -> Real {
    LAWS.iter()
        .flat_map(|l| l.params)
        .filter(|p| p.name == name)
        .find_map(|p| p.default_real())
        .unwrap_or_else(|| panic!("no law gives `{name}` a numeric default"))
}

impl Default for Material {
    /// The material of a model before any `contact model`: the defaults of [`LAWS`], and for
    /// the parameters a law requires (stiffnesses, moduli, strengths) values that pass
    /// [`Material::validate`].
    fn default() -> Self {
        Material {
            kn: 1e6,
            ks: 1e6,
            shear_modulus: 1e9,
            poisson: table_default("poisson"),
            friction: table_default("friction"),
            damp_normal: table_default("damp-normal"),
            damp_shear: table_default("damp-shear"),
            dashpot_mode: DashpotMode::NoTension,
            tension: default_tension(),
            cohesion: table_default("cohesion"),
            p0: default_p0(),
            d0: default_d0(),
            d_t: default_dt(),
            rolling: Rolling {
                friction: table_default("rolling-friction"),
                model: RollingModel::default(),
                damping: table_default("rolling-damping"),
            },
        }
    }
}

impl Material {
    /// The real field of law parameter `name` (a keyword of [`LAWS`]).
    pub fn param(&mut self, name: &str) -> Option<&mut Real> {
        Some(match name {
            "kn" => &mut self.kn,
            "ks" => &mut self.ks,
            "shear" => &mut self.shear_modulus,
            "poisson" => &mut self.poisson,
            "friction" => &mut self.friction,
            "damp-normal" => &mut self.damp_normal,
            "damp-shear" => &mut self.damp_shear,
            "tension" => &mut self.tension,
            "cohesion" => &mut self.cohesion,
            "p0" => &mut self.p0,
            "d0" => &mut self.d0,
            "dt" => &mut self.d_t,
            "rolling-friction" => &mut self.rolling.friction,
            "rolling-damping" => &mut self.rolling.damping,
            _ => return None,
        })
    }

    /// Set law parameter `name` (a keyword of [`LAWS`]; the value is checked by
    /// [`Material::validate`]).
    pub fn set_param(&mut self, name: &str, value: ParamValue) -> CoreResult<()> {
        let bad = |what: &str| Err(CoreError::invalid(name, format!("expected {what}")));
        match (name, value) {
            ("dashpot-mode", ParamValue::Word(w)) => match DashpotMode::from_name(w) {
                Some(mode) => self.dashpot_mode = mode,
                None => return bad("full or no-tension"),
            },
            ("rolling-model", ParamValue::Word(w)) => match RollingModel::from_name(w) {
                Some(model) => self.rolling.model = model,
                None => return bad("epsd2 or typec"),
            },
            ("dashpot-mode" | "rolling-model", ParamValue::Real(_)) => return bad("a word"),
            (_, ParamValue::Real(x)) => match self.param(name) {
                Some(field) => *field = x,
                None => {
                    return Err(CoreError::invalid(name, "no such contact law parameter"));
                }
            },
            (_, ParamValue::Word(_)) => return bad("a number"),
        }
        Ok(())
    }

    /// Check every field against its valid range; an error names the field by its keyword.
    pub fn validate(&self) -> CoreResult<()> {
        positive("kn", self.kn)?;
        non_negative("ks", self.ks)?;
        positive("shear", self.shear_modulus)?;
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(CoreError::invalid(
                "poisson",
                format!("expected -1 < nu < 0.5, got {}", self.poisson),
            ));
        }
        non_negative("friction", self.friction)?;
        for (name, b) in [
            ("damp-normal", self.damp_normal),
            ("damp-shear", self.damp_shear),
        ] {
            if !(b.is_finite() && (0.0..1.0).contains(&b)) {
                return Err(CoreError::invalid(
                    name,
                    format!("expected 0 <= ratio < 1, got {b}"),
                ));
            }
        }
        positive("tension", self.tension)?;
        non_negative("cohesion", self.cohesion)?;
        positive("p0", self.p0)?;
        positive("d0", self.d0)?;
        non_negative("dt", self.d_t)?;
        self.rolling.validate()?;
        Ok(())
    }

    /// Young's modulus E = 2G(1+ν), Pa.
    pub fn young(&self) -> Real {
        2.0 * self.shear_modulus * (1.0 + self.poisson)
    }
}

/// Mixed properties of a contact between two entities, computed once per material pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairParams {
    /// Linear normal stiffness, N/m.
    pub kn: Real,
    /// Linear shear stiffness, N/m.
    pub ks: Real,
    /// Hertz effective modulus E*, Pa.
    pub e_star: Real,
    /// Mindlin effective shear modulus G*, Pa.
    pub g_star: Real,
    /// Friction coefficient (`INFINITY` for no limit).
    pub friction: Real,
    /// Normal critical damping ratio.
    pub beta_n: Real,
    /// Shear critical damping ratio.
    pub beta_s: Real,
    /// Smallest total normal force the dashpot may leave, N: 0 in no-tension mode, −∞ in full
    /// mode (one `max` in the kernel either way).
    pub fn_floor: Real,
    /// Nonlinear law: peak normal force p0, N.
    pub p0: Real,
    /// Nonlinear law: half-force gap d0, m.
    pub d0: Real,
    /// Nonlinear law: range d_T (no force beyond this gap), m.
    pub d_t: Real,
    /// 2 β_n √k_n, kg^½/s: the normal dashpot per √(effective mass) of a constant-stiffness law
    /// (saves a square root per contact).
    pub dash_n_linear: Real,
    /// 2 β_s √k_s, kg^½/s: the same for the shear dashpot.
    pub dash_s_linear: Real,
    /// Rolling resistance of the pair (μ_r 0: none).
    pub rolling: RollingPair,
}

impl PairParams {
    /// Mix two materials (`b = None`: a rigid wall) by the rules in the module docs.
    pub fn mix(a: &Material, b: Option<&Material>) -> PairParams {
        let series = |x: Real, y: Real| {
            if x + y > 0.0 {
                2.0 * x * y / (x + y)
            } else {
                0.0
            }
        };
        let mu = |m: &Material| {
            if m.friction > 0.0 {
                m.friction
            } else {
                Real::INFINITY
            }
        };
        let inv_e = |m: &Material| (1.0 - m.poisson * m.poisson) / m.young();
        let inv_g = |m: &Material| (2.0 - m.poisson) / m.shear_modulus;
        let floor = |full: bool| if full { Real::NEG_INFINITY } else { 0.0 };
        let p = match b {
            None => PairParams {
                kn: a.kn,
                ks: a.ks,
                e_star: 1.0 / inv_e(a),
                g_star: 1.0 / inv_g(a),
                friction: mu(a),
                beta_n: a.damp_normal,
                beta_s: a.damp_shear,
                fn_floor: floor(a.dashpot_mode == DashpotMode::Full),
                p0: a.p0,
                d0: a.d0,
                d_t: a.d_t,
                rolling: RollingPair::mix(&a.rolling, None),
                ..Default::default()
            },
            Some(b) => PairParams {
                kn: series(a.kn, b.kn),
                ks: series(a.ks, b.ks),
                e_star: 1.0 / (inv_e(a) + inv_e(b)),
                g_star: 1.0 / (inv_g(a) + inv_g(b)),
                friction: mu(a).min(mu(b)),
                beta_n: 0.5 * (a.damp_normal + b.damp_normal),
                beta_s: 0.5 * (a.damp_shear + b.damp_shear),
                fn_floor: floor(
                    a.dashpot_mode == DashpotMode::Full || b.dashpot_mode == DashpotMode::Full,
                ),
                p0: 0.5 * (a.p0 + b.p0),
                d0: 0.5 * (a.d0 + b.d0),
                d_t: 0.5 * (a.d_t + b.d_t),
                rolling: RollingPair::mix(&a.rolling, Some(&b.rolling)),
                ..Default::default()
            },
        };
        PairParams {
            dash_n_linear: 2.0 * p.beta_n * p.kn.sqrt(),
            dash_s_linear: 2.0 * p.beta_s * p.ks.sqrt(),
            ..p
        }
    }
}

/// The part of a contact law that differs between laws: elastic normal force and stiffnesses.
pub trait ContactLaw: Send + Sync {
    /// Radius of the contact area (m) at overlap `un` (m) for effective radius `r_eff` (m), for a
    /// law whose stiffnesses scale with it (Hertz: a = √(R* u_n)), computed once per contact and
    /// handed to [`ContactLaw::normal_at`] and [`ContactLaw::shear_stiffness`]. Laws that do not
    /// read it: 0.
    #[inline(always)]
    fn contact_radius(_p: &PairParams, _un: Real, _r_eff: Real) -> Real {
        0.0
    }
    /// Elastic normal force (N) and tangent normal stiffness (N/m) at overlap `un` (m), with
    /// `a` (m) the law's [`ContactLaw::contact_radius`] at that overlap.
    fn normal_at(p: &PairParams, un: Real, a: Real) -> (Real, Real);
    /// Elastic normal force (N) and tangent normal stiffness (N/m) at overlap `un` (m) for
    /// effective radius `r_eff` (m).
    #[inline(always)]
    fn normal(p: &PairParams, un: Real, r_eff: Real) -> (Real, Real) {
        Self::normal_at(p, un, Self::contact_radius(p, un, r_eff))
    }
    /// Tangential stiffness (N/m) given the [`ContactLaw::contact_radius`] `a` (m), the normal
    /// force `fn_el` (N) that sets the Coulomb limit (elastic plus dashpot, after the dashpot
    /// mode's cut) and the magnitude of the tangential history `ht` (N).
    fn shear_stiffness(p: &PairParams, a: Real, fn_el: Real, ht: Real) -> Real;
    /// Normal dashpot coefficient c_n = 2β_n √(m* k_n), N·s/m, for tangent stiffness `kn`
    /// (N/m) and effective mass `m_eff` (kg).
    #[inline(always)]
    fn dashpot_normal(p: &PairParams, kn: Real, m_eff: Real) -> Real {
        if p.beta_n > 0.0 {
            2.0 * p.beta_n * (m_eff * kn).sqrt()
        } else {
            0.0
        }
    }
    /// Shear dashpot coefficient c_s = 2β_s √(m* k_t), N·s/m.
    #[inline(always)]
    fn dashpot_shear(p: &PairParams, kt: Real, m_eff: Real) -> Real {
        if p.beta_s > 0.0 {
            2.0 * p.beta_s * (m_eff * kt).sqrt()
        } else {
            0.0
        }
    }
    /// True for a law that acts across a gap (`un < 0`): its pairs interact while
    /// `un > -range(p)`, and the detection cutoff includes that range.
    const GAP: bool = false;
    /// Largest gap across which the law acts, m (read only when `GAP`).
    #[inline(always)]
    fn range(_p: &PairParams) -> Real {
        0.0
    }
    /// Largest gap across which the law acts for any pair of `materials`, m: what the
    /// contact detection adds to its cutoff.
    fn range_of(_materials: &[Material]) -> Real {
        0.0
    }
    /// Reference stiffness of a ball with no contact (N/m), for the automatic timestep:
    /// `p` the group's own ball–ball parameters, `r_min` the radius of its smallest ball (m;
    /// infinite for a group without balls). Linear laws: k_n.
    fn k_ref(p: &PairParams, _r_min: Real) -> Real {
        p.kn
    }
    /// Restitution of a normal impact with damping ratio `beta` (no tension unless `full`),
    /// which [`damping_ratio_for_restitution_in`] inverts. The linear spring-dashpot's unless
    /// the law says otherwise.
    fn restitution(beta: Real, full: bool) -> Real {
        if full {
            restitution_linear_full(beta)
        } else {
            restitution_linear(beta)
        }
    }
    /// The damping ratio that gives restitution `e`, where a closed form exists: the linear
    /// spring-dashpot in full mode, e = exp(−βπ/√(1−β²)). `None`: found by bisection on
    /// [`ContactLaw::restitution`].
    fn damping_for_restitution(e: Real, full: bool) -> Option<Real> {
        full.then(|| {
            let l = e.ln();
            -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
        })
    }
}

/// What a contact evaluation produces.
#[derive(Clone, Copy, Debug)]
pub struct ContactOut {
    /// Total force on entity a, N.
    pub force: Vec3,
    /// Normal force (compression positive; negative only for a bonded contact in tension or a
    /// full-mode dashpot pulling), N.
    pub normal_force: Real,
    /// Tangent normal stiffness, N/m (for the critical timestep and servo gain).
    pub kn: Real,
    /// Tangential stiffness, N/m.
    pub kt: Real,
}

/// Normal force with dashpot, cut at the dashpot mode's floor (N), and the tangent normal
/// stiffness (N/m). `a`: the law's [`ContactLaw::contact_radius`] at overlap `un` (m), which
/// the caller also hands to [`ContactLaw::shear_stiffness`]; `vn`: normal relative velocity
/// (m/s), negative while approaching. Both sides of a contact call this with the same
/// arguments, so their forces agree to the bit.
#[inline(always)]
pub fn normal_force<L: ContactLaw>(
    p: &PairParams,
    un: Real,
    a: Real,
    m_eff: Real,
    vn: Real,
) -> (Real, Real) {
    let (fn_el, kn) = L::normal_at(p, un, a);
    let damp_n = L::dashpot_normal(p, kn, m_eff);
    ((fn_el - damp_n * vn).max(p.fn_floor), kn)
}

/// Keep the tangential history `h` (N) in the contact plane of the current (unit) normal `n`
/// as the plane rotates, preserving its magnitude: h ← s (h − n (n·h)), s = |h| / |h − n (n·h)|.
#[inline(always)]
pub fn rotate_history(h: &mut Vec3, n: &Vec3) {
    let h_mag2 = h.norm_squared();
    if h_mag2 > 0.0 {
        let c = n.dot(h);
        let ht = *h - n * c;
        // s = (1 − x)^(−1/2) with x = c² / |h|², the squared sine of the angle the plane turned
        // through since the last step, which is tiny. For x < 1e-4 the series to x³ is exact to
        // round-off (the next term, 35/128 x⁴, is below 3e-17), and 1/|h|² needs only the stored
        // history, so it is ready early: this skips a division and a root that would wait on
        // the normal, the longest dependent chain of a contact.
        let x = c * c * (1.0 / h_mag2);
        *h = if x < 1e-4 {
            ht * (1.0 + x * (0.5 + x * (0.375 + x * 0.3125)))
        } else {
            let ht2 = ht.norm_squared();
            if ht2 > 0.0 {
                ht * (h_mag2 / ht2).sqrt()
            } else {
                Vec3::zeros()
            }
        };
    }
}

/// The shared kernel: normal dashpot and the dashpot mode's cut, tangential history rotated
/// into the current contact plane, incremented, damped and capped at μ max(f_n, 0) (the
/// LAMMPS/PFC scheme: when sliding, the stored elastic force is reset to what the cap allows;
/// a full-mode dashpot pulling leaves no friction).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<L: ContactLaw>(
    p: &PairParams,
    un: Real,
    r_eff: Real,
    m_eff: Real,
    n: &Vec3,
    vrel: &Vec3,
    vn: Real,
    h: &mut Vec3,
    dt: Real,
) -> ContactOut {
    rotate_history(h, n);
    let vt = vrel - n * vn;
    let a = L::contact_radius(p, un, r_eff);
    let (fn_total, kn) = normal_force::<L>(p, un, a, m_eff, vn);
    let kt = L::shear_stiffness(p, a, fn_total, h.norm());
    *h -= vt * (kt * dt);
    let damp_t = L::dashpot_shear(p, kt, m_eff);
    let mut ft = *h - vt * damp_t;
    let limit = p.friction * fn_total.max(0.0);
    let ft2 = ft.norm_squared();
    if ft2 > limit * limit {
        ft *= limit / ft2.sqrt();
        *h = ft + vt * damp_t;
    }
    ContactOut {
        force: n * fn_total + ft,
        normal_force: fn_total,
        kn,
        kt,
    }
}

/// Damping ratio β (fraction of critical) that gives restitution coefficient `e` for a normal
/// impact under `law`, with the no-tension cut (the contact ends when the force reaches zero).
/// See [`damping_ratio_for_restitution_in`] for either dashpot mode.
pub fn damping_ratio_for_restitution(law: LawKind, e: Real) -> CoreResult<Real> {
    damping_ratio_for_restitution_in(law, DashpotMode::NoTension, e)
}

/// Damping ratio β (fraction of critical) that gives restitution coefficient `e` for a normal
/// impact under `law` with dashpot mode `mode`.
///
/// Full mode, linear: the contact lasts until the overlap ends, half a damped period, and
/// e = exp(−βπ/√(1−β²)) (inverted in closed form).
///
/// Linear: the overlap obeys x'' + 2βω x' + ω² x = 0, x(t) = v₀/ω_d e^(−βωt) sin(ω_d t);
/// the force k x + c x' first vanishes at ω_d t* = π − atan2(2β√(1−β²), 1−2β²) and
/// e = −x'(t*)/v₀. Hertz: c = 2β √(m* k_n(x)) with the tangent stiffness, which makes e
/// independent of the impact velocity (Tsuji et al. 1992); e(β) is integrated numerically in
/// dimensionless form. Both are inverted by bisection to 1e-12.
pub fn damping_ratio_for_restitution_in(
    law: LawKind,
    mode: DashpotMode,
    e: Real,
) -> CoreResult<Real> {
    if !(e.is_finite() && e > 0.0 && e <= 1.0) {
        return Err(CoreError::invalid(
            "restitution",
            format!("expected 0 < e <= 1, got {e}"),
        ));
    }
    if e == 1.0 {
        return Ok(0.0);
    }
    let full = mode == DashpotMode::Full;
    if let Some(beta) = with_law!(law, L => L::damping_for_restitution(e, full)) {
        return Ok(beta);
    }
    let f = |beta: Real| with_law!(law, L => L::restitution(beta, full));
    // e(β) decreases monotonically from 1 at β = 0.
    let (mut lo, mut hi) = (0.0, 0.999);
    if f(hi) > e {
        return Err(CoreError::invalid(
            "restitution",
            format!("{e} is below what a dashpot gives"),
        ));
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > e {
            lo = mid
        } else {
            hi = mid
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Restitution of a linear spring-dashpot with damping ratio `beta` and no tension.
pub fn restitution_linear(beta: Real) -> Real {
    if beta <= 0.0 {
        return 1.0;
    }
    let wd = (1.0 - beta * beta).sqrt(); // ω_d / ω
    let s = std::f64::consts::PI - (2.0 * beta * wd).atan2(1.0 - 2.0 * beta * beta);
    // x'(t)/v0 = e^{-βωt} (cos ω_d t − β/√(1−β²) sin ω_d t), ωt = s / wd.
    let decay = (-beta * s / wd).exp();
    -(decay * (s.cos() - beta / wd * s.sin()))
}

/// Restitution of a linear spring-dashpot with damping ratio `beta` in full mode (the contact
/// ends with the overlap): e = exp(−βπ/√(1−β²)).
pub fn restitution_linear_full(beta: Real) -> Real {
    (-beta * std::f64::consts::PI / (1.0 - beta * beta).sqrt()).exp()
}

/// Restitution of a Hertz contact with damping c = 2β√(m* k_n(x)), no tension, integrated
/// in dimensionless form x'' = −x^{3/2} − 2β √(3/2) x^{1/4} x' (RK4, 20,000 steps per
/// contact duration).
pub fn restitution_hertz(beta: Real) -> Real {
    restitution_hertz_in(beta, false)
}

/// [`restitution_hertz`] in either dashpot mode (`full`: the force may turn tensile, the
/// contact ends with the overlap).
pub fn restitution_hertz_in(beta: Real, full: bool) -> Real {
    if beta <= 0.0 {
        return 1.0;
    }
    // With F = K x^{3/2}, k = 3/2 K x^{1/2}, units where m* = K = v0 = 1.
    let c = 2.0 * beta * 1.5f64.sqrt();
    let acc = |x: Real, v: Real| {
        let xp = x.max(0.0);
        let f = xp.powf(1.5) + c * xp.powf(0.25) * v;
        if full {
            -f
        } else {
            -f.max(0.0)
        }
    };
    let (mut x, mut v) = (0.0f64, 1.0f64);
    let h = 3.3 / 20000.0; // undamped duration is about 3.22 in these units
    for _ in 0..200_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        // Contact over once the ball moves apart with zero force (x<=0, or force cut).
        if v < 0.0 && (x <= 0.0 || (!full && x.powf(1.5) + c * x.powf(0.25) * v <= 0.0)) {
            return -v;
        }
    }
    -v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table is in `LawKind` order, and every parameter names a field of `Material`.
    #[test]
    fn law_table_rows_match_kinds_and_fields() {
        for (i, law) in LAWS.iter().enumerate() {
            assert_eq!(law.kind as usize, i, "{} out of order", law.keyword);
            assert_eq!(LawKind::from_name(law.keyword), Some(law.kind));
            for p in law.params {
                let mut m = Material::default();
                let known = match p.kind {
                    ParamKind::Word(w) => m.set_param(p.name, ParamValue::Word(w[0])).is_ok(),
                    ParamKind::Real => p.name == RESTITUTION.name || m.param(p.name).is_some(),
                };
                assert!(known, "{} {}: no field", law.keyword, p.name);
            }
        }
    }

    /// `Material::default` holds the table's defaults (and valid values where a law requires
    /// the parameter).
    #[test]
    fn default_material_has_the_table_defaults() {
        let m = Material::default();
        m.validate().unwrap();
        assert_eq!(m.friction, 0.0);
        assert_eq!(m.poisson, 0.2);
        assert_eq!((m.damp_normal, m.damp_shear, m.cohesion), (0.0, 0.0, 0.0));
        assert_eq!(m.dashpot_mode, DashpotMode::NoTension);
        assert_eq!(m.rolling, Rolling::default());
    }

    /// A law's material from its keywords: defaults filled in (`ks` follows `kn`), fields of
    /// other laws kept, restitution turned into damp-normal, errors naming the keyword.
    #[test]
    fn law_material_from_keywords() {
        let base = Material {
            shear_modulus: 7e9,
            damp_normal: 0.3,
            ..Material::default()
        };
        let linear = LawKind::Linear.spec();
        let m = linear
            .material(&base, |n| (n == "kn").then_some(ParamValue::Real(2e7)))
            .unwrap();
        assert_eq!(
            (m.kn, m.ks, m.friction, m.damp_normal),
            (2e7, 2e7, 0.0, 0.0)
        );
        assert_eq!(m.shear_modulus, 7e9);
        let e = 0.5;
        let m = linear
            .material(&base, |n| match n {
                "kn" => Some(ParamValue::Real(1e6)),
                "restitution" => Some(ParamValue::Real(e)),
                "dashpot-mode" => Some(ParamValue::Word("full")),
                _ => None,
            })
            .unwrap();
        assert_eq!(m.dashpot_mode, DashpotMode::Full);
        assert!((restitution_linear_full(m.damp_normal) - e).abs() < 1e-12);
        // The nonlinear law has no dashpot keywords: it gets their defaults.
        let m = LawKind::Nonlinear
            .spec()
            .material(&base, |n| match n {
                "p0" | "d0" | "dt" => Some(ParamValue::Real(1e-3)),
                _ => None,
            })
            .unwrap();
        assert_eq!((m.ks, m.damp_normal), (0.0, 0.0));
        let err = LawKind::Hertz
            .spec()
            .material(&base, |n| (n == "shear").then_some(ParamValue::Real(-1.0)))
            .unwrap_err();
        assert!(
            matches!(&err, CoreError::InvalidParameter { name, .. } if name == "shear"),
            "{err}"
        );
        let err = linear.material(&base, |_| None).unwrap_err();
        assert!(matches!(&err, CoreError::InvalidParameter { name, .. } if name == "kn"));
    }
    #[test]
    fn restitution_maps_invert() {
        for law in [LawKind::Linear, LawKind::Hertz] {
            for e in [0.2, 0.5, 0.8, 0.98] {
                let b = damping_ratio_for_restitution(law, e).unwrap();
                let back = match law {
                    LawKind::Hertz => restitution_hertz(b),
                    _ => restitution_linear(b),
                };
                assert!((back - e).abs() < 1e-9, "{law:?} {e} -> {b} -> {back}");
            }
        }
        // Small damping: linear e ≈ exp(−πβ) (the tension cut matters little).
        let b = 0.01;
        assert!((restitution_linear(b) - (-std::f64::consts::PI * b).exp()).abs() < 1e-3);
    }

    /// A history in the old contact plane, after the normal turns by θ: it must lie in the new
    /// plane with its old magnitude, to round-off, on both sides of the series' range
    /// (x = sin²θ' = 1e-4 at θ' ≈ 0.01 rad, θ' the history's angle out of the new plane).
    #[test]
    fn rotated_history_keeps_magnitude_and_plane() {
        let n_old = Vec3::new(0.0, 0.0, 1.0);
        for theta in [1e-9, 1e-6, 1e-3, 0.0099, 0.0101, 0.1, 0.7, 1.4_f64] {
            for phi in [0.0, 0.4, 1.3_f64] {
                // The normal turns about the y axis; the history points at angle φ in the old plane.
                let n = Vec3::new(theta.sin(), 0.0, theta.cos());
                let h0 = Vec3::new(phi.cos(), phi.sin(), 0.0) * 2.5;
                assert_eq!(h0.dot(&n_old), 0.0);
                let mut h = h0;
                rotate_history(&mut h, &n);
                let rel = (h.norm() - h0.norm()).abs() / h0.norm();
                assert!(rel < 4e-16, "θ {theta} φ {phi}: |h| off by {rel:e}");
                let off_plane = h.dot(&n).abs() / h0.norm();
                assert!(
                    off_plane < 4e-16,
                    "θ {theta} φ {phi}: h·n/|h| = {off_plane:e}"
                );
            }
        }
        // No history stays none; a history along the new normal has no part in its plane.
        let mut h = Vec3::zeros();
        rotate_history(&mut h, &n_old);
        assert_eq!(h, Vec3::zeros());
        let mut h = n_old * 3.0;
        rotate_history(&mut h, &n_old);
        assert_eq!(h, Vec3::zeros());
    }
}
