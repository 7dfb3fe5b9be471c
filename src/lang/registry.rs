//! The one registry of commands and keywords. The parser, `help` and tab completion all read
//! these tables, so they cannot drift apart; the executor reads defaults from here too
//! ([`KeywordSpec::default_real`]).
//!
//! A command is `NOUN VERB` ([`CommandSpec`]), then positional values ([`CommandSpec::positional`],
//! which may be given anywhere among the keywords, in their order), keywords
//! ([`CommandSpec::keywords`]), and, where `CommandSpec.range` is set, a closing range phrase
//! ([`RANGE_ELEMENTS`]). A keyword may open a scope of sub-keywords (`KeywordSpec.sub`):
//! `gauss cutoff 0.75 1.25`, `contact model linear kn 1e8 ...`, `timestep auto safety 0.5`.
//!
//! Units are SI strings; `-` marks a dimensionless value or one without a unit (counts, names).

/// The type of a keyword's (or positional's) value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// No value: the keyword's presence is the information.
    Flag,
    /// One real number.
    Real,
    /// One integer (a real literal with an integral value, like `2e5`, is accepted).
    Int,
    /// A vector, written `(x,y,z)` or as three numbers; a substitution may give the whole vector.
    Vec3,
    /// A string: quoted, or a bare word or number taken as text (names, file names).
    Str,
    /// One word out of a list (prefixes accepted).
    Word(&'static [&'static str]),
    /// `min` to `max` reals (`extent` takes 6).
    Reals {
        /// Fewest values.
        min: usize,
        /// Most values.
        max: usize,
    },
    /// `min` to `max` integers.
    Ints {
        /// Fewest values.
        min: usize,
        /// Most values.
        max: usize,
    },
    /// `min` to `max` words out of a list (`condition destroy periodic stop`).
    Words {
        /// The valid words.
        choices: &'static [&'static str],
        /// Fewest values.
        min: usize,
        /// Most values.
        max: usize,
    },
    /// `min` to `max` strings; a bare word that abbreviates a keyword of the command ends the
    /// list (quote such a name).
    Strs {
        /// Fewest values.
        min: usize,
        /// Most values.
        max: usize,
    },
    /// A real, or one word out of a list (`porosity 0.4` or `porosity local`).
    RealOrWord(&'static [&'static str]),
    /// Several values of the given kinds, in order (`inlet x-low 1e5`).
    Seq(&'static [Kind]),
}

impl Kind {
    /// A phrase naming the kind, for help and errors: "a real", "a vector (x,y,z)", ...
    pub fn describe(&self) -> String {
        fn count(min: usize, max: usize, one: &str, many: &str) -> String {
            if min == max {
                if min == 1 {
                    format!("1 {one}")
                } else {
                    format!("{min} {many}")
                }
            } else if max == usize::MAX {
                format!("{min} or more {many}")
            } else {
                format!("{min} to {max} {many}")
            }
        }
        match self {
            Kind::Flag => "no value".into(),
            Kind::Real => "a real".into(),
            Kind::Int => "an integer".into(),
            Kind::Vec3 => "a vector (x,y,z)".into(),
            Kind::Str => "a string".into(),
            Kind::Word(c) => format!("one of {}", choice_list(c)),
            Kind::Reals { min, max } => count(*min, *max, "real", "reals"),
            Kind::Ints { min, max } => count(*min, *max, "integer", "integers"),
            Kind::Words { choices, min, max } => {
                format!(
                    "{} of {}",
                    count(*min, *max, "", "").trim(),
                    choices.join("|")
                )
            }
            Kind::Strs { min, max } => count(*min, *max, "string", "strings"),
            Kind::RealOrWord(c) => format!("a real or one of {}", c.join("|")),
            Kind::Seq(ks) => ks
                .iter()
                .map(|k| k.describe())
                .collect::<Vec<_>>()
                .join(", then "),
        }
    }

    /// The choice words of this kind (for completion), empty when it has none.
    pub fn choices(&self) -> &'static [&'static str] {
        match self {
            Kind::Word(c) | Kind::RealOrWord(c) => c,
            Kind::Words { choices, .. } => choices,
            _ => &[],
        }
    }
}

/// A rule between the keywords of one scope (a command, or a keyword's sub-keywords).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// Exactly one of these must be given.
    ExactlyOne(&'static [&'static str]),
    /// At most one of these may be given.
    AtMostOne(&'static [&'static str]),
    /// At least one of these must be given.
    AtLeastOne(&'static [&'static str]),
    /// If the first is given, the second must be too.
    Requires(&'static str, &'static str),
    /// The two cannot both be given.
    Excludes(&'static str, &'static str),
}

/// One keyword (or positional value) of a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeywordSpec {
    /// Canonical name, lower case (for a positional: the name the executor looks it up by).
    pub name: &'static str,
    /// Value type.
    pub kind: Kind,
    /// The placeholder(s) shown in syntax lines (`N`, `xl xu yl yu zl zu`); derived from the kind
    /// when empty.
    pub meta: &'static str,
    /// SI unit of the value(s), `-` when dimensionless or not a quantity.
    pub unit: &'static str,
    /// Default, as text ("" when the keyword is required or has no default).
    pub default: &'static str,
    /// One-line description.
    pub doc: &'static str,
    /// Must be given (within its scope).
    pub required: bool,
    /// The value may be left out when sub-keywords follow instead (`radius multiply 1.1`);
    /// then the argument's value is [`crate::lang::parse::ArgValue::Flag`].
    pub optional_value: bool,
    /// Sub-keywords accepted right after this one (and its value).
    pub sub: &'static [KeywordSpec],
    /// Rules among the sub-keywords.
    pub rules: &'static [Constraint],
}

impl KeywordSpec {
    /// The default read as a real, when it is a number ("0.8" -> 0.8; "model domain" -> None).
    pub fn default_real(&self) -> Option<f64> {
        crate::lang::lexer::parse_number(self.default.trim()).map(|(v, _)| v)
    }

    /// The placeholder(s) for syntax lines.
    pub fn meta_text(&self) -> String {
        if !self.meta.is_empty() {
            return self.meta.to_string();
        }
        match self.kind {
            Kind::Flag => String::new(),
            Kind::Real | Kind::RealOrWord(_) => "X".into(),
            Kind::Int => "N".into(),
            Kind::Vec3 => "(x,y,z)".into(),
            Kind::Str => "NAME".into(),
            Kind::Word(c) => c.join("|"),
            Kind::Words { choices, .. } => format!("{}...", choices.join("|")),
            Kind::Reals { min, .. } => vec!["X"; min.max(1)].join(" "),
            Kind::Ints { min, .. } => vec!["N"; min.max(1)].join(" "),
            Kind::Strs { .. } => "NAME...".into(),
            Kind::Seq(_) => "...".into(),
        }
    }

    /// The sub-keyword `name` (exact canonical name).
    pub fn find_sub(&self, name: &str) -> Option<&'static KeywordSpec> {
        self.sub.iter().find(|k| k.name == name)
    }
}

const fn kw(
    name: &'static str,
    kind: Kind,
    unit: &'static str,
    default: &'static str,
    doc: &'static str,
) -> KeywordSpec {
    KeywordSpec {
        name,
        kind,
        meta: "",
        unit,
        default,
        doc,
        required: false,
        optional_value: false,
        sub: &[],
        rules: &[],
    }
}

const fn flag(name: &'static str, doc: &'static str) -> KeywordSpec {
    kw(name, Kind::Flag, "-", "off", doc)
}

impl KeywordSpec {
    const fn req(mut self) -> Self {
        self.required = true;
        self
    }
    const fn meta(mut self, meta: &'static str) -> Self {
        self.meta = meta;
        self
    }
    const fn sub(mut self, sub: &'static [KeywordSpec]) -> Self {
        self.sub = sub;
        self
    }
    const fn rules(mut self, rules: &'static [Constraint]) -> Self {
        self.rules = rules;
        self
    }
    const fn optional_value(mut self) -> Self {
        self.optional_value = true;
        self
    }
}

/// A command noun (`model`, `ball`, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NounSpec {
    /// Canonical name.
    pub name: &'static str,
    /// Other accepted names.
    pub aliases: &'static [&'static str],
    /// One-line description.
    pub doc: &'static str,
}

/// One command: `NOUN VERB` and its grammar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSpec {
    /// Canonical noun.
    pub noun: &'static str,
    /// Canonical verb ("" for a command that is a noun alone: `help`).
    pub verb: &'static str,
    /// Other accepted verbs (`step` for `cycle`).
    pub aliases: &'static [&'static str],
    /// One-line description.
    pub doc: &'static str,
    /// Longer description for `help` (may be empty; may hold several lines).
    pub details: &'static str,
    /// Positional values, in order.
    pub positional: &'static [KeywordSpec],
    /// Keywords.
    pub keywords: &'static [KeywordSpec],
    /// Rules among the keywords.
    pub rules: &'static [Constraint],
    /// Accepts a closing `range ...` phrase.
    pub range: bool,
}

impl CommandSpec {
    /// `noun verb` (or `noun` alone).
    pub fn full_name(&self) -> String {
        if self.verb.is_empty() {
            self.noun.to_string()
        } else {
            format!("{} {}", self.noun, self.verb)
        }
    }

    /// The keyword `name` (exact canonical name, top level).
    pub fn find_keyword(&self, name: &str) -> Option<&'static KeywordSpec> {
        self.keywords.iter().find(|k| k.name == name)
    }

    /// The keyword or positional `name` (exact canonical name, top level).
    pub fn find_param(&self, name: &str) -> Option<&'static KeywordSpec> {
        self.find_keyword(name)
            .or_else(|| self.positional.iter().find(|k| k.name == name))
    }
}

const fn cmd(noun: &'static str, verb: &'static str, doc: &'static str) -> CommandSpec {
    CommandSpec {
        noun,
        verb,
        aliases: &[],
        doc,
        details: "",
        positional: &[],
        keywords: &[],
        rules: &[],
        range: false,
    }
}

impl CommandSpec {
    const fn pos(mut self, p: &'static [KeywordSpec]) -> Self {
        self.positional = p;
        self
    }
    const fn kws(mut self, k: &'static [KeywordSpec]) -> Self {
        self.keywords = k;
        self
    }
    const fn rules(mut self, r: &'static [Constraint]) -> Self {
        self.rules = r;
        self
    }
    const fn range(mut self) -> Self {
        self.range = true;
        self
    }
    const fn aliases(mut self, a: &'static [&'static str]) -> Self {
        self.aliases = a;
        self
    }
    const fn details(mut self, d: &'static str) -> Self {
        self.details = d;
        self
    }
}

use super::fields::COLOR_BY_NAMES;

/// Choice words as messages and `help` list them: `a|b|c`, or spaced (`a, b, ...`) when there
/// are many, so that a message does not cut the list as one over-long word.
pub fn choice_list(c: &[&str]) -> String {
    c.join(if c.len() > 8 { ", " } else { "|" })
}
use Constraint::*;

/// The nouns, in help order.
pub static NOUNS: &[NounSpec] = &[
    NounSpec {
        name: "model",
        aliases: &[],
        doc: "the model as a whole: domain, time stepping, cycling, save/restore",
    },
    NounSpec {
        name: "ball",
        aliases: &[],
        doc: "spherical particles: creation, generation, attributes, fixities",
    },
    NounSpec {
        name: "wall",
        aliases: &[],
        doc: "planar walls: creation, kinematics, servo control",
    },
    NounSpec {
        name: "contact",
        aliases: &[],
        doc: "contact laws, their properties, and bonds",
    },
    NounSpec {
        name: "clump",
        aliases: &[],
        doc: "clumps: rigid groups of overlapping spheres moving as one body",
    },
    NounSpec {
        name: "fluid",
        aliases: &[],
        doc: "fluid coupling: pressure-gradient drag or a coarse fluid grid",
    },
    NounSpec {
        name: "measure",
        aliases: &[],
        doc: "measurement regions: porosity, coordination number, stress",
    },
    NounSpec {
        name: "history",
        aliases: &[],
        doc: "time series recorded while cycling",
    },
    NounSpec {
        name: "plot",
        aliases: &[],
        doc: "pictures (PNG or SVG by file extension)",
    },
    NounSpec {
        name: "export",
        aliases: &[],
        doc: "files for other programs: VTK for ParaView, HDF5, a web page",
    },
    NounSpec {
        name: "view",
        aliases: &[],
        doc: "the live view: the model in a web browser while it cycles",
    },
    NounSpec {
        name: "script",
        aliases: &[],
        doc: "Rhai script files",
    },
    NounSpec {
        name: "program",
        aliases: &[],
        doc: "command files",
    },
    NounSpec {
        name: "callback",
        aliases: &[],
        doc: "Rhai functions called between steps",
    },
    NounSpec {
        name: "help",
        aliases: &[],
        doc: "this help",
    },
];

/// Wall faces of a box, for the fluid grid (`x-low` is the face at the lowest x).
pub const FACES: &[&str] = &["x-low", "x-high", "y-low", "y-high", "z-low", "z-high"];

/// Boundary conditions of a domain axis.
pub const CONDITIONS: &[&str] = &["destroy", "periodic", "stop"];

const BOX: KeywordSpec = kw(
    "box",
    Kind::Reals { min: 6, max: 6 },
    "m",
    "",
    "axis-aligned box",
)
.meta("xl xu yl yu zl zu");

const GROUP: KeywordSpec = kw(
    "group",
    Kind::Str,
    "-",
    "",
    "group name given to the new balls",
);

const DENSITY_NEW: KeywordSpec = kw(
    "density",
    Kind::Real,
    "kg/m^3",
    "2650",
    "density of the new balls",
)
.meta("D");

const SEED: KeywordSpec = kw(
    "seed",
    Kind::Int,
    "-",
    "",
    "restart the random stream from seed S first (default: continue the model's stream)",
)
.meta("S");

const GAUSS: KeywordSpec = flag(
    "gauss",
    "radii from a normal law: mean (RLO+RHI)/2, standard deviation (RHI-RLO)/2",
)
.sub(&[kw(
    "cutoff",
    Kind::Reals { min: 2, max: 2 },
    "-",
    "",
    "keep radii within [LO, HI] x mean (redrawn otherwise); without it, radii are only kept positive",
)
.meta("LO HI")]);

const RADII: KeywordSpec = kw(
    "radius",
    Kind::Reals { min: 1, max: 2 },
    "m",
    "",
    "radius range: uniform in [RLO, RHI] (RHI = RLO when left out), or see `gauss`",
)
.meta("RLO [RHI]")
.req();

const STIFFNESS_WALL: [KeywordSpec; 5] = [
    kw(
        "kn",
        Kind::Real,
        "N/m",
        "",
        "normal stiffness (linear law); without elastic properties the wall is rigid",
    )
    .meta("K"),
    kw(
        "ks",
        Kind::Real,
        "N/m",
        "kn",
        "shear stiffness (linear law)",
    )
    .meta("K"),
    kw("shear", Kind::Real, "Pa", "", "shear modulus G (Hertz law)").meta("G"),
    kw(
        "poisson",
        Kind::Real,
        "-",
        "0.2",
        "Poisson's ratio (Hertz law)",
    )
    .meta("NU"),
    kw(
        "friction",
        Kind::Real,
        "-",
        "0",
        "friction coefficient mu = tan(phi)",
    )
    .meta("MU"),
];

const WALL_ELASTIC_RULES: &[Constraint] = &[
    Excludes("kn", "shear"),
    Excludes("kn", "poisson"),
    Excludes("ks", "shear"),
    Excludes("ks", "poisson"),
];

// ---------------------------------------------------------------- contact laws
// The keywords of `contact model LAW` are the core's law table (`LAWS`): one row per law, each
// parameter with its unit, default and help. Only the grammar's rules are written here.

use crate::core::contact::{LawKind, LawParam, ParamKind, LAWS, LAW_KEYWORDS};

/// A law parameter as a keyword.
const fn law_keyword(p: &LawParam) -> KeywordSpec {
    let kind = match p.kind {
        ParamKind::Real => Kind::Real,
        ParamKind::Word(words) => Kind::Word(words),
    };
    let k = kw(p.name, kind, p.unit, p.default, p.doc).meta(p.meta);
    if p.required {
        k.req()
    } else {
        k
    }
}

/// The keywords of every parameter of a law.
const fn law_keywords<const N: usize>(params: &[LawParam]) -> [KeywordSpec; N] {
    assert!(params.len() == N);
    let mut out = [flag("", ""); N];
    let mut i = 0;
    while i < N {
        out[i] = law_keyword(&params[i]);
        i += 1;
    }
    out
}

/// The parameters of law `$kind` as keywords.
macro_rules! law_subs {
    ($kind:ident) => {
        law_keywords::<{ LAWS[LawKind::$kind as usize].params.len() }>(
            LAWS[LawKind::$kind as usize].params,
        )
    };
}
const LINEAR_SUBS: [KeywordSpec; LAWS[LawKind::Linear as usize].params.len()] = law_subs!(Linear);
const HERTZ_SUBS: [KeywordSpec; LAWS[LawKind::Hertz as usize].params.len()] = law_subs!(Hertz);
const BRITTLE_SUBS: [KeywordSpec; LAWS[LawKind::Brittle as usize].params.len()] =
    law_subs!(Brittle);
const NONLINEAR_SUBS: [KeywordSpec; LAWS[LawKind::Nonlinear as usize].params.len()] =
    law_subs!(Nonlinear);

/// Rules of the rolling keywords, on every law.
const ROLLING_RULES: [Constraint; 2] = [
    Requires("rolling-model", "rolling-friction"),
    Requires("rolling-damping", "rolling-friction"),
];
/// Rules of a law with a normal dashpot: `restitution` sets `damp-normal`.
const DASHPOT_RULES: [Constraint; 3] = [
    Excludes("restitution", "damp-normal"),
    ROLLING_RULES[0],
    ROLLING_RULES[1],
];

/// The `contact model` keyword of a law, with its parameters and rules.
const fn law_flag(
    kind: LawKind,
    sub: &'static [KeywordSpec],
    rules: &'static [Constraint],
) -> KeywordSpec {
    let law = &LAWS[kind as usize];
    flag(law.keyword, law.doc).sub(sub).rules(rules)
}

const HISTORY_QUANTITY_DETAILS: &str = "\
Quantities: `time`, `step`, `unbalanced` (mean unbalanced-force ratio), `produced` (balls deleted
at a destroy boundary), `ball-count`, `ball.pos.x|y|z`, `ball.vel.x|y|z` (with `id N`),
`wall.position-x|y|z`, `wall.force-x|y|z`, `wall.stress` (with `name W`),
`rigid.stress`, `rigid.position-x|y|z`, `rigid.velocity-x|y|z`, `rigid.force-x|y|z` (a `ball
servo` group, with `name P`),
`bond-breaks`, `bond-breaks-tension`, `bond-breaks-shear` (bonds broken so far), `bond-count` (intact),
`measure.porosity`, `measure.coordination`, `measure.stress-xx|yy|zz|xy|xz|yz` (with `name M`),
or the name of a Rhai function of no argument that returns a number: one of yours or one of
ballast's (`kinetic_energy`, `bond_count`, ...; see `help rhai`).";

const SERVO_DETAILS: &str = "\
Each step the wall moves along its normal n (which points into the model) with speed
  v = G (sigma_target - sigma_measured),   G = alpha A / (kn_total dt),
capped at velocity-max: v > 0 advances the wall into the pack (when the pack pushes back less
than the target), v < 0 retreats. sigma_measured = normal contact force on the wall / A, with A
the wall's loaded area (`area`, or its extent inside the domain) and kn_total the summed normal
stiffness of the wall's contacts. Without contacts the wall approaches at velocity-max.
`force F` servos on the normal force F (N) instead of a stress; `off` stops the servo (the wall
keeps its last velocity set by `wall attribute`, zero by default).";

const BALL_SERVO_DETAILS: &str = "\
The balls in the range (a new group needs one) become one rigid body: each is fixed in every
velocity and spin component, and each step all get the same velocity along the unit direction n,
  v = G (sigma_target - sigma_measured),   G = alpha A / (kn_total dt),   |v| <= velocity-max,
the law of `wall servo`: sigma_measured = -(resultant contact force on the group) . n / A, and
kn_total the summed normal stiffness of the group's contacts. The group does not rotate, and its
relative positions never change. Balls fixed in every component (a group's, or those of `ball
fix velocity spin`) never touch each other and cost no integration at rest: a fixed face of
grains costs only its contacts with moving balls. Given again, the command changes the group's
values (a range replaces its balls); without a target it prints the group's state. `off` dissolves
the group: its balls stay fixed, at rest. History: `rigid.stress`, `rigid.position-x|y|z` (mean
centre), `rigid.velocity-x|y|z`, `rigid.force-x|y|z` with `name P`.";

const FLUID_GRADIENT_DETAILS: &str = "\
Each ball i gets the body force (Asgian et al. 1995; docs/physics.md eq. 3.26)
  f_i = -grad p / (1 - n) * (pi/6) d_i^3        [N; grad p in Pa/m, d_i in m]
with n the given porosity, or with `local` the porosity of the fluid cells the ball overlaps (a
ball cut by cell faces takes each part's volume with its cell's porosity, so the drag on the balls
of a cell adds up to -grad p times the cell volume). The force is added like `force-applied`, so
local damping acts on it. grad p is the flow's pressure gradient (no buoyancy is added: use the
submerged density, or `fluid grid`, for that).";

const FLUID_GRID_DETAILS: &str = "\
A fixed grid of NX x NY x NZ box cells over the domain (or `box`), solved every I steps for an
incompressible fluid in a saturated, confined domain (Tsuji et al.; docs/physics.md section 8.1):
  porosity   n = 1 - (ball volume in the cell) / (cell volume)        (3.21, exact volumes)
  momentum   n (grad p - rho_f g) = beta (v - u)                       (steady, slow flow)
  continuity div(n u + (1 - n) v) = 0                                  (fluid plus grains)
  beta       150 (1-n)^2 mu/(n d^2) + 1.75 (1-n) rho_f |v-u|/d  for n <= 0.8   (3.28)
             3/4 rho_f C_D (1-n) n^-1.7 |v-u|/d                 for n > 0.8    (3.29)
  C_D = 24/Re (1 + 0.15 Re^0.687) (Re <= 1000, else 0.44),  Re = n |v-u| d rho_f/mu  (3.30-3.31)
  drag       f_i = -(beta/(1-n) (v - u) + grad p) (pi/6) d_i^3                   (3.32)
with v the mean ball velocity and d the mean ball diameter of the cell, u the interstitial fluid
velocity (superficial velocity n u), p the pressure (with its hydrostatic part: gravity gives
buoyancy). The reaction beta (v - u) acts on the fluid (two-way coupling). Faces named in
`inlet`/`outlet` hold the pressure P (Pa); all others are no-flow; periodic axes wrap (no
pressure face there). Cells without balls get the permeability h^2/12 of a slot one cell wide.";

const FLUID_DETAILS: &str = "\
Two ways to couple a fluid to the balls, both applied as a body force on every ball at the start
of each step (SI units: Pa, Pa/m, Pa s, kg/m^3, m/s, N):
  fluid gradient (gx,gy,gz) [porosity N|local]   steady drag -grad p/(1-n) V_i (eq. 3.26)
  fluid grid cells NX NY NZ viscosity MU density RHO [inlet FACE P] [outlet FACE P] [interval I]
                                                   coarse-grid fluid, eq. 3.20-3.32
`fluid off` removes it; `fluid list` prints it. From Rhai: pressure_gradient(vec3(...)),
fluid_grid(#{cells: [nx, ny, nz], viscosity: MU, density: RHO, inlet: [\"x-low\", P], ...}),
fluid_cells() -> #{nx, ny, nz, count}, fluid_cell(i, j, k) -> #{porosity, pressure, velocity,
gradient, centre, beta}, fluid_field(\"porosity\"|\"pressure\"|\"speed\") -> array over the cells
(index i + nx (j + ny k)), b.force_fluid. `help fluid gradient` and `help fluid grid` give the
equations and every keyword with its unit and default.";

/// Extra text for `help NOUN`, after its list of commands.
pub const NOUN_DETAILS: &[(&str, &str)] =
    &[("fluid", FLUID_DETAILS), ("callback", CALLBACK_DETAILS)];

/// How callbacks run (`help callback`, `help callback add`).
const CALLBACK_DETAILS: &str = "Callbacks run after a step has completed, in the order they were added. A callback cannot \
                  step the model itself: `cycle()`, `solve()` or `command(\"model cycle N\")` inside a callback \
                  (or inside a function it calls) stops the running cycle with an error naming the callback, \
                  the steps taken before kept. To cycle in stages, set a global in the callback and cycle \
                  again after the running cycle returns. `model new` removes every callback.";

/// Every command, in help order.
pub static COMMANDS: &[CommandSpec] = &[
    // ---------------------------------------------------------------- model
    cmd("model", "new", "clear the model: balls, walls, contacts, histories, fluid, callbacks (the random seed is kept)")
        .details("Rhai functions and globals are kept; the callbacks are removed, so the old model's \
                  callbacks never fire in the new one (`callback add` them again)."),
    cmd("model", "domain", "set the domain box and its per-axis boundary conditions")
        .details("Balls leaving a `destroy` axis are deleted and counted as produced, once each: a ball \
                  leaving through an edge or corner is credited to the face its centre overshoots most \
                  (ties: x before y before z, low before high); `periodic` wraps them \
                  to the other side; `stop` keeps them in the domain (they are still subject to walls).")
        .kws(&[
            kw("extent", Kind::Reals { min: 6, max: 6 }, "m", "", "domain bounds").meta("xl xu yl yu zl zu").req(),
            kw(
                "condition",
                Kind::Words { choices: CONDITIONS, min: 1, max: 3 },
                "-",
                "stop",
                "boundary condition per axis x y z; one value applies to all three",
            )
            .meta("x [y z]"),
        ]),
    cmd("model", "seed", "set the random seed: the same seed gives the same model, bit for bit")
        .aliases(&["random"])
        .pos(&[kw("seed", Kind::Int, "-", "", "the seed").meta("N").req()]),
    cmd("model", "gravity", "set the gravitational acceleration")
        .pos(&[kw("gravity", Kind::Vec3, "m/s^2", "(0,0,0)", "gravity vector").meta("gx gy gz").req()]),
    cmd("model", "timestep", "choose the timestep: automatic (critical timestep times a safety factor) or fixed")
        .kws(&[
            flag("auto", "critical timestep (docs/physics.md eq. 3.19), recomputed as stiffnesses change, times `safety`")
                .sub(&[
                    kw("safety", Kind::Real, "-", "0.8", "safety factor on the critical timestep").meta("S"),
                    kw(
                        "interval",
                        Kind::Int,
                        "steps",
                        "1",
                        "re-evaluate every N steps from the smallest critical timestep of those steps (at once if the step \
                         in use exceeds the critical one); 100 keeps undamped Hertz packs from gaining energy",
                    )
                    .meta("N"),
                ]),
            kw("fix", Kind::Real, "s", "", "fixed timestep").meta("DT"),
        ])
        .rules(&[ExactlyOne(&["auto", "fix"])]),
    cmd("model", "damping", "set the model-wide damping")
        .kws(&[
            kw("local", Kind::Real, "-", "0", "local damping coefficient alpha of every ball that exists now (new balls get 0; use 0.7 for quasi-static work)").meta("A"),
            kw("viscous", Kind::Real, "1/s", "0", "global viscous damping: a force -C m v on each ball").meta("C"),
        ])
        .rules(&[AtLeastOne(&["local", "viscous"])]),
    cmd("model", "cycle", "advance the model N steps")
        .aliases(&["step"])
        .pos(&[kw("steps", Kind::Int, "-", "", "number of steps").meta("N").req()])
        .kws(&[kw("calm", Kind::Int, "-", "0", "zero all velocities every I steps (0: never)").meta("I")]),
    cmd("model", "solve", "cycle until the mean unbalanced-force ratio is below R, servos hold their target within TOL, or a limit")
        .details("Criteria given together must all hold; `cycles` and `time` are limits that stop the solve in any case. \
                  With no criterion, `ratio` takes its default. A solve stopped by a limit before its criteria \
                  are met is an error (exit code 1; the steps taken are kept). While no contact carries a force \
                  the unbalanced ratio is infinite and a `ratio` criterion cannot be met: the solve warns after \
                  its first step.")
        .kws(&[
            kw("ratio", Kind::Real, "-", "1e-5", "mean unbalanced-force ratio to reach").meta("R"),
            kw("cycles", Kind::Int, "-", "1000000", "most steps").meta("N"),
            kw("time", Kind::Real, "s", "", "most model time").meta("T"),
            kw("servo", Kind::Real, "-", "", "relative tolerance |sigma - target| / target that every active servo must reach").meta("TOL"),
        ]),
    cmd("model", "threads", "set the number of worker threads (results do not depend on it)")
        .pos(&[kw("threads", Kind::Int, "-", "all cores", "number of threads").meta("N").req()]),
    cmd("model", "save", "save the whole state; continuing from it is bit-identical")
        .pos(&[kw("file", Kind::Str, "-", "", "file name").meta("FILE").req()]),
    cmd("model", "restore", "restore a state saved by `model save`")
        .pos(&[kw("file", Kind::Str, "-", "", "file name").meta("FILE").req()]),
    cmd("model", "list", "print a summary: counts, time, step, timestep, energy, unbalanced ratio"),
    // ---------------------------------------------------------------- ball
    cmd("ball", "create", "create one ball")
        .kws(&[
            kw("position", Kind::Vec3, "m", "", "centre").req(),
            kw("radius", Kind::Real, "m", "", "radius").meta("R").req(),
            GROUP,
        ]),
    cmd("ball", "generate", "place N random non-overlapping balls in a box; reports how many were placed")
        .details("Positions are uniform in the box, each ball fully inside it; a ball that overlaps one already \
                  placed is drawn again, up to `tries` times in all. Fewer than N placed is reported, not an error. \
                  N balls need about 564 bytes each while placed and stepped: a generate that cannot fit in \
                  the memory available (system, cgroup limit or `ulimit -v`) is refused up front with the \
                  estimate, and changes nothing.")
        .kws(&[
            kw("number", Kind::Int, "-", "", "number of balls").meta("N").req(),
            RADII,
            GAUSS,
            BOX.doc_box("box to fill").dflt("model domain"),
            kw("tries", Kind::Int, "-", "20000", "most placement attempts in all").meta("T"),
            GROUP,
            DENSITY_NEW,
            SEED,
        ]),
    cmd("ball", "distribute", "place balls, overlaps allowed, up to a target porosity, then relax them")
        .kws(&[
            kw("porosity", Kind::Real, "-", "0.359", "target porosity in (0,1), counted without overlaps").meta("P").req(),
            RADII,
            GAUSS,
            BOX.doc_box("box to fill").dflt("model domain"),
            GROUP,
            DENSITY_NEW,
            SEED,
        ]),
    cmd("ball", "expand", "grow all radii to a target porosity, in steps with relaxation")
        .details("The radius factor is m = ((1-P)/(1-n))^(1/3), n the current porosity in the box.")
        .kws(&[
            kw("porosity", Kind::Real, "-", "", "target porosity in (0,1)").meta("P").req(),
            BOX.doc_box("box in which the porosity is measured").dflt("model domain"),
            kw("tolerance", Kind::Real, "-", "0.005", "accepted |n - P| at the end").meta("TOL"),
            kw("growth", Kind::Real, "-", "0.02", "largest relative radius change per increment").meta("G"),
            kw("relax", Kind::Int, "-", "200", "relaxation steps after each increment").meta("N"),
        ]),
    cmd("ball", "attribute", "set per-ball attributes")
        .aliases(&["initialize"])
        .kws(&[
            kw("density", Kind::Real, "kg/m^3", "", "density (must be > 0 to cycle)").meta("D"),
            kw("damp", Kind::Real, "-", "0", "local damping coefficient alpha of the ball (0 for new balls; 0.7 for quasi-static work)").meta("A"),
            kw("velocity", Kind::Vec3, "m/s", "(0,0,0)", "velocity"),
            kw("spin", Kind::Vec3, "rad/s", "(0,0,0)", "angular velocity"),
            kw("radius", Kind::Real, "m", "", "set the radius, or `radius multiply M`")
                .meta("R")
                .optional_value()
                .sub(&[kw("multiply", Kind::Real, "-", "", "multiply the radius by M").meta("M")]),
            kw("force-applied", Kind::Vec3, "N", "(0,0,0)", "applied force, added to the contact forces"),
        ])
        .rules(&[AtLeastOne(&["density", "damp", "velocity", "spin", "radius", "force-applied"])])
        .range(),
    cmd("ball", "fix", "fix velocity components or spin (they keep their current value)")
        .kws(&FIXITIES)
        .rules(&[AtLeastOne(&["velocity", "velocity-x", "velocity-y", "velocity-z", "spin"])])
        .range(),
    cmd("ball", "free", "free velocity components or spin")
        .kws(&FIXITIES)
        .rules(&[AtLeastOne(&["velocity", "velocity-x", "velocity-y", "velocity-z", "spin"])])
        .range(),
    cmd("ball", "servo", "move a set of balls as one rigid body servo-controlled to a target stress or force, or stop it")
        .details(BALL_SERVO_DETAILS)
        .kws(&[
            kw("name", Kind::Str, "-", "", "the rigid group's name").req(),
            kw("stress", Kind::Real, "Pa", "", "target stress: contact force against `direction` / area (compression positive)").meta("S"),
            kw("force", Kind::Real, "N", "", "target force against `direction` (compression positive)").meta("F"),
            flag("off", "stop the servo and dissolve the group (its balls stay fixed, at rest)"),
            kw("direction", Kind::Vec3, "-", "", "direction the group advances along, into the model (normalised; required for a new group)"),
            kw("gain", Kind::Real, "-", "0.5", "gain factor alpha of G = alpha A / (kn_total dt)").meta("ALPHA"),
            kw("velocity-max", Kind::Real, "m/s", "0.1", "cap on the group's speed").meta("V"),
            kw("area", Kind::Real, "m^2", "", "loaded area A (required with `stress`)").meta("A"),
        ])
        .rules(&[AtMostOne(&["stress", "force", "off"])])
        .range(),
    cmd("ball", "delete", "delete balls (all of them without a range)").range(),
    cmd("ball", "list", "print balls (all of them without a range)").range(),
    // ---------------------------------------------------------------- wall
    cmd("wall", "create", "create a planar wall: infinite, or the part of the plane inside `extent`")
        .details("Contacts with a wall use the wall's elastic properties and friction with the ball's; \
                  without `kn`/`shear` the wall is rigid and the ball's properties alone apply.")
        .kws(&[
            flag("plane", "planar wall (the default and, for now, only type)"),
            kw("name", Kind::Str, "-", "", "unique wall name").req(),
            kw("position", Kind::Vec3, "m", "", "a point of the plane").req(),
            kw("normal", Kind::Vec3, "-", "", "normal, pointing into the model (normalised)").req(),
            kw("extent", Kind::Reals { min: 6, max: 6 }, "m", "infinite", "the wall is the part of the plane inside this box")
                .meta("xl xu yl yu zl zu"),
            STIFFNESS_WALL[0],
            STIFFNESS_WALL[1],
            STIFFNESS_WALL[2],
            STIFFNESS_WALL[3],
            STIFFNESS_WALL[4],
        ])
        .rules(WALL_ELASTIC_RULES),
    cmd("wall", "delete", "delete a wall")
        .kws(&[kw("name", Kind::Str, "-", "", "wall name").req()]),
    cmd("wall", "list", "print the walls: position, normal, velocity, force, stress, servo"),
    cmd("wall", "generate", "create six walls on the faces of a box, normals inward")
        .details("The walls are named PREFIX followed by x-low, x-high, y-low, y-high, z-low, z-high.")
        .kws(&[
            BOX.doc_box("the box").req(),
            kw("name", Kind::Str, "-", "", "prefix of the six wall names").meta("PREFIX"),
            STIFFNESS_WALL[0],
            STIFFNESS_WALL[1],
            STIFFNESS_WALL[2],
            STIFFNESS_WALL[3],
            STIFFNESS_WALL[4],
        ])
        .rules(WALL_ELASTIC_RULES),
    cmd("wall", "attribute", "set wall kinematics")
        .kws(&[
            kw("velocity", Kind::Vec3, "m/s", "(0,0,0)", "translational velocity"),
            kw("spin", Kind::Vec3, "rad/s", "(0,0,0)", "angular velocity about the wall's position"),
            kw("name", Kind::Str, "-", "", "the wall (default: every wall)"),
        ])
        .rules(&[AtLeastOne(&["velocity", "spin"])]),
    cmd("wall", "servo", "servo-control a wall to a target stress or force, or stop its servo")
        .details(SERVO_DETAILS)
        .kws(&[
            kw("name", Kind::Str, "-", "", "the wall").req(),
            kw("stress", Kind::Real, "Pa", "", "target normal stress (compression positive)").meta("S"),
            kw("force", Kind::Real, "N", "", "target normal force (compression positive)").meta("F"),
            flag("off", "stop servo control of the wall"),
            kw("gain", Kind::Real, "-", "0.5", "gain factor alpha of G = alpha A / (kn_total dt)").meta("ALPHA"),
            kw("velocity-max", Kind::Real, "m/s", "0.1", "cap on the wall speed").meta("V"),
            kw("area", Kind::Real, "m^2", "", "loaded area A (default: the wall's extent inside the domain)").meta("A"),
        ])
        .rules(&[ExactlyOne(&["stress", "force", "off"])]),
    // ---------------------------------------------------------------- contact
    cmd("contact", "model", "choose the contact law for ball-ball and ball-wall contacts (those in the range)")
        .details("linear: Hooke with Coulomb slip (PFC \"linear\"); hertz: simplified Hertz-Mindlin (3.14-3.17); \
                  brittle: linear with breakable cohesion on every existing contact; nonlinear: the \
                  Fuente-Felippa gap law. Equations: docs/physics.md section 3. Any law takes rolling resistance \
                  (`rolling-friction`, `rolling-model`, `rolling-damping`): a moment at each ball-ball and ball-wall \
                  contact, M <- M - kr w_r dt capped at mu_r R* |Fn|, with w_r the relative rotation rate in the \
                  contact plane (docs/contact.md).")
        .kws(&[
            law_flag(LawKind::Linear, &LINEAR_SUBS, &DASHPOT_RULES),
            law_flag(LawKind::Hertz, &HERTZ_SUBS, &DASHPOT_RULES),
            law_flag(LawKind::Brittle, &BRITTLE_SUBS, &ROLLING_RULES),
            law_flag(LawKind::Nonlinear, &NONLINEAR_SUBS, &ROLLING_RULES),
        ])
        .rules(&[ExactlyOne(&LAW_KEYWORDS)])
        .range(),
    cmd("contact", "property", "change a property of existing contacts")
        .kws(&[kw("friction", Kind::Real, "-", "", "friction coefficient mu").meta("MU").req()])
        .range(),
    cmd("contact", "bond", "install contact bonds (force only) on existing contacts")
        .kws(&[
            kw("normal-strength", Kind::Real, "N", "", "tensile strength").meta("S").req(),
            kw("shear-strength", Kind::Real, "N", "", "shear strength").meta("S").req(),
            kw("gap", Kind::Real, "m", "0", "also bond pairs closer than this gap").meta("G"),
        ])
        .range(),
    cmd("contact", "parallel-bond", "install parallel bonds (a cement disc carrying force and moment) on existing contacts")
        .kws(&[
            kw("kn", Kind::Real, "Pa/m", "", "normal stiffness per unit area").meta("K").req(),
            kw("ks", Kind::Real, "Pa/m", "kn", "shear stiffness per unit area").meta("K"),
            kw("normal-strength", Kind::Real, "Pa", "", "tensile strength").meta("S").req(),
            kw("shear-strength", Kind::Real, "Pa", "", "shear strength").meta("S").req(),
            kw("radius-multiplier", Kind::Real, "-", "1", "bond radius as a multiple of the smaller ball radius").meta("M"),
            kw("gap", Kind::Real, "m", "0", "also bond pairs closer than this gap").meta("G"),
        ])
        .range(),
    // ---------------------------------------------------------------- clump
    cmd("clump", "template", "define a named clump shape: spheres in the template's own frame")
        .details("The mass properties of the union of the spheres (overlaps counted once) are computed once, by ray \
                  integration (about 2e-4 relative). A template of the same name is replaced. See docs/bonds.md.")
        .kws(&[
            kw("name", Kind::Str, "-", "", "template name").req(),
            kw("spheres", Kind::Reals { min: 4, max: usize::MAX }, "m", "", "centre and radius of each sphere")
                .meta("X Y Z R ...")
                .req(),
        ]),
    cmd("clump", "create", "create one clump (a rigid body of overlapping spheres) from a template or spheres")
        .details("The spheres become balls of the group that move as one rigid body with the mass, centre of mass and \
                  inertia tensor of their union; contacts between them are ignored.")
        .kws(&[
            kw("template", Kind::Str, "-", "", "name of a `clump template`").meta("T"),
            kw("spheres", Kind::Reals { min: 4, max: usize::MAX }, "m", "", "centre and radius of each sphere")
                .meta("X Y Z R ..."),
            kw("position", Kind::Vec3, "m", "", "centre of mass").req(),
            kw("rotation", Kind::Vec3, "rad", "(0,0,0)", "rotation of the shape: axis times angle"),
            kw("scale", Kind::Real, "-", "1", "size factor on the shape").meta("S"),
            kw("density", Kind::Real, "kg/m^3", "2650", "density").meta("D"),
            kw("velocity", Kind::Vec3, "m/s", "(0,0,0)", "velocity of the centre of mass"),
            kw("spin", Kind::Vec3, "rad/s", "(0,0,0)", "angular velocity"),
            kw("damp", Kind::Real, "-", "0", "local damping coefficient alpha of the clump").meta("A"),
            GROUP,
        ])
        .rules(&[ExactlyOne(&["template", "spheres"])]),
    cmd("clump", "generate", "place N random non-overlapping clumps of a template in a box; reports how many were placed")
        .details("Positions (centre of mass) and scales are uniform, orientations uniformly random; every sphere lies \
                  inside the box and overlaps no ball. Fewer than N placed is reported, not an error.")
        .kws(&[
            kw("template", Kind::Str, "-", "", "name of a `clump template`").meta("T").req(),
            kw("number", Kind::Int, "-", "", "number of clumps").meta("N").req(),
            kw("scale", Kind::Reals { min: 1, max: 2 }, "-", "1", "size factor, or a range drawn uniformly").meta("SLO [SHI]"),
            BOX.doc_box("box to fill").dflt("model domain"),
            kw("tries", Kind::Int, "-", "20000", "most placement attempts in all").meta("T"),
            kw("density", Kind::Real, "kg/m^3", "2650", "density").meta("D"),
            GROUP,
        ]),
    cmd("clump", "list", "print the clumps: mass, centre of mass, velocity, spin, principal moments"),
    // ---------------------------------------------------------------- fluid
    cmd("fluid", "gradient", "apply a steady fluid pressure gradient as drag on every ball (docs/physics.md eq. 3.26)")
        .details(FLUID_GRADIENT_DETAILS)
        .pos(&[kw("gradient", Kind::Vec3, "Pa/m", "", "pressure gradient grad p (the drag pushes balls down it)").meta("(gx,gy,gz)").req()])
        .kws(&[
            kw(
                "porosity",
                Kind::RealOrWord(&["local"]),
                "-",
                "local",
                "porosity n in the drag law: a number 0 < n < 1, or `local` (of the fluid cells each ball overlaps)",
            )
            .meta("N|local"),
            kw("cells", Kind::Ints { min: 3, max: 3 }, "-", "about 4 mean diameters", "cells of the porosity grid (local)").meta("NX NY NZ"),
            BOX.doc_box("box of the porosity grid (local)").dflt("model domain, else the balls' bounding box"),
            kw("interval", Kind::Int, "-", "1", "steps between porosity updates (local)").meta("I"),
        ]),
    cmd("fluid", "grid", "solve the fluid on a coarse grid of cells over the domain (docs/physics.md section 8.1)")
        .details(FLUID_GRID_DETAILS)
        .kws(&[
            kw("cells", Kind::Ints { min: 3, max: 3 }, "-", "", "cells along x, y, z (no cell smaller than a ball)").meta("NX NY NZ").req(),
            kw("viscosity", Kind::Real, "Pa s", "", "dynamic viscosity mu_f (> 0; water 1.002e-3)").meta("MU").req(),
            kw("density", Kind::Real, "kg/m^3", "", "fluid density rho_f (> 0; water 998.2)").meta("RHO").req(),
            kw("inlet", Kind::Seq(&[Kind::Word(FACES), Kind::Real]), "Pa", "", "fixed pressure P on a face of the grid").meta("FACE P"),
            kw("outlet", Kind::Seq(&[Kind::Word(FACES), Kind::Real]), "Pa", "", "fixed pressure P on another face").meta("FACE P"),
            kw("interval", Kind::Int, "-", "1", "steps between fluid updates").meta("I"),
            BOX.doc_box("box of the grid").dflt("model domain"),
            kw("tolerance", Kind::Real, "-", "1e-6", "relative change of the fluid velocity that ends the Picard loop").meta("TOL"),
            kw("iterations", Kind::Int, "-", "50", "Picard iterations per update at most").meta("N"),
        ]),
    cmd("fluid", "off", "switch the fluid coupling off"),
    cmd("fluid", "list", "print the fluid settings and, for a grid, pressure and porosity statistics"),
    // ---------------------------------------------------------------- measure
    cmd("measure", "create", "create a measurement region: a sphere (position, radius) or a box")
        .kws(&[
            kw("name", Kind::Str, "-", "", "unique name").req(),
            kw("position", Kind::Vec3, "m", "", "centre of the sphere"),
            kw("radius", Kind::Real, "m", "", "radius of the sphere").meta("R"),
            BOX.doc_box("the box"),
        ])
        .rules(&[ExactlyOne(&["position", "box"]), Requires("position", "radius"), Requires("radius", "position")]),
    cmd("measure", "list", "print every measurement region: porosity, coordination number, stress tensor"),
    // ---------------------------------------------------------------- history
    cmd("history", "add", "record a quantity every N steps")
        .details(HISTORY_QUANTITY_DETAILS)
        .kws(&[
            kw("name", Kind::Str, "-", "", "name of the series").meta("H").req(),
            kw("every", Kind::Int, "-", "10", "steps between samples").meta("N"),
        ])
        .pos(&[kw("quantity", Kind::Str, "-", "", "what to record (see below)")
            .meta("QUANTITY")
            .req()
            .sub(&[
                kw("id", Kind::Int, "-", "", "the ball of a ball quantity").meta("N"),
                kw("name", Kind::Str, "-", "", "the wall or measurement region of the quantity"),
            ])]),
    cmd("history", "export", "write every history to a CSV file")
        .pos(&[kw("file", Kind::Str, "-", "", "file name").meta("FILE").req()]),
    cmd("history", "list", "print the histories: names, quantities, sample counts"),
    // ---------------------------------------------------------------- plot
    cmd("plot", "balls", "picture of the balls: coloured field, force chains, velocity arrows")
        .details(crate::color_by_help!())
        .kws(&[
            kw(
                "color-by",
                Kind::Word(COLOR_BY_NAMES),
                "-",
                "stress",
                "field that colours the balls, with a colour bar in its unit (listed above; stress: darker blue = more compressed, white = unloaded, red = tension)",
            )
            .meta("FIELD"),
            flag("forces", "draw contact forces as lines of width proportional to the force"),
            flag("bonds", "draw bonds as thin lines between centres: intact solid green, broken dashed magenta"),
            flag("velocity", "draw arrows of the velocity in the view plane (scale in the subtitle; with color-by velocity the colour bar's)"),
            kw("view", Kind::Word(&["xz", "xy", "yz"]), "-", "xz", "projection plane (horizontal axis first)"),
            kw("slice", Kind::Reals { min: 2, max: 2 }, "m", "", "show only balls whose centre lies between LO and HI along the axis normal to the view")
                .meta("LO HI"),
            kw("limits", Kind::Reals { min: 2, max: 2 }, "-", "the field's range in view", "colour scale from LO to HI, in the field's SI unit (Pa, m/s, N, ...; listed above)")
                .meta("LO HI"),
            kw("size", Kind::Reals { min: 1, max: 2 }, "px", "1600", "picture width [and height]; the height follows the model's shape when not given")
                .meta("W [H]"),
            kw("title", Kind::Str, "-", "", "title (default: the field, view and slice)").meta("T"),
            kw("file", Kind::Str, "-", "", "output file, .png or .svg").meta("F").req(),
        ]),
    cmd("plot", "history", "line chart of one or more histories")
        .pos(&[kw("histories", Kind::Strs { min: 1, max: usize::MAX }, "-", "", "history names").meta("H...").req()])
        .kws(&[
            flag("step", "steps on the horizontal axis instead of model time"),
            kw("size", Kind::Reals { min: 1, max: 2 }, "px", "1600", "picture width [and height]; the height is 900 px for one history, 500 px more for each further one when not given").meta("W [H]"),
            kw("title", Kind::Str, "-", "", "title (default: the history names)").meta("T"),
            kw("file", Kind::Str, "-", "", "output file, .png or .svg").meta("F").req(),
        ]),
    cmd("plot", "fluid", "map of a fluid-grid field")
        .pos(&[kw("field", Kind::Word(&["pressure", "porosity", "speed"]), "-", "pressure", "field to map (averaged along the view direction)")])
        .kws(&[
            kw("view", Kind::Word(&["xz", "xy", "yz"]), "-", "xz", "projection plane (horizontal axis first)"),
            kw("size", Kind::Reals { min: 1, max: 1 }, "px", "1600", "picture width").meta("W"),
            kw("file", Kind::Str, "-", "", "output file, .png or .svg").meta("F").req(),
        ]),
    cmd("plot", "reference", "record the current ball positions as the reference of `plot balls color-by displacement`")
        .details("The displacement along a periodic axis is the minimum image of the position change: a ball \
                  that crossed the boundary shows the distance it moved; a move of more than half the period \
                  folds back."),
    // ---------------------------------------------------------------- export
    cmd("export", "vtk", "write balls, contacts, walls and bonds as VTK files (.vtp, with a .pvd series) for ParaView")
        .pos(&[kw("prefix", Kind::Str, "-", "", "file name prefix").meta("PREFIX").req()])
        .kws(&[
            kw("every", Kind::Int, "-", "0", "also write a file every N steps while cycling (0: once, now)").meta("N"),
            flag("ascii", "write the arrays as text instead of base64 binary (larger; both exact)"),
        ]),
    cmd("export", "hdf5", "write an HDF5 snapshot (needs the `hdf5` feature)")
        .pos(&[kw("file", Kind::Str, "-", "", "file name").meta("FILE").req()])
        .kws(&[
            flag("append", "add the snapshot to the file as a new group /snapshots/NNNNNN (a time series) instead of replacing it"),
            kw("every", Kind::Int, "-", "0", "also append a snapshot every N steps while cycling (0: once, now)").meta("N"),
        ]),
    cmd("export", "html", "write a self-contained web page of the balls in 3D (rotate, slice, colour bar; opens with no network)")
        .details(concat!(
            "The page draws with WebGL2: drag to rotate, right-drag to pan, wheel to zoom, click a ball for its id, \
             radius, velocity, force and the colouring field's value. `series` with `every N` adds a frame every N \
             steps (a time slider); `every N` alone keeps the file at the latest state. A range chooses the balls \
             when the command runs.\n\n",
            crate::color_by_help!()
        ))
        .pos(&[kw("file", Kind::Str, "-", "", "output file").meta("FILE.html").req()])
        .kws(&[
            kw(
                "color-by",
                Kind::Word(COLOR_BY_NAMES),
                "-",
                "stress",
                "field that colours the balls, with a colour bar in its unit (listed above; as `plot balls`)",
            )
            .meta("FIELD"),
            flag("forces", "draw contact force chains: red lines between centres, from faint to opaque with the normal force"),
            flag("walls", "draw the walls (the domain's box is drawn when it is bounded)"),
            flag("series", "keep every frame written (a time slider) instead of the latest only"),
            kw("every", Kind::Int, "-", "0", "also write a frame every N steps while cycling (0: once, now)").meta("N"),
        ])
        .range(),
    // ---------------------------------------------------------------- view
    cmd("view", "start", "serve the live view on 127.0.0.1: the model in a browser, updated while it cycles, with a stop button")
        .details("A snapshot of the balls is taken between steps at most every N steps and T seconds, once the page has \
                  taken the last one, and handed to the server without waiting, so a slow or absent browser never slows the cycle. The page shows the step, time, \
                  unbalanced ratio and the histories; its stop button interrupts the cycle as Ctrl-C does. Only this machine \
                  can connect: from another one, `ssh -L 8080:127.0.0.1:8080 HOST` and open http://127.0.0.1:8080/.")
        .kws(&[
            kw("port", Kind::Int, "-", "8080", "TCP port on 127.0.0.1 (0: any free port; the address is printed)").meta("P"),
            kw("every", Kind::Int, "-", "1", "least steps between snapshots").meta("N"),
            kw("interval", Kind::Real, "s", "1", "least time between snapshots").meta("T"),
            kw(
                "color-by",
                Kind::Word(COLOR_BY_NAMES),
                "-",
                "stress",
                "field that colours the balls (the fields of `help export html`)",
            )
            .meta("FIELD"),
            flag("forces", "draw contact force chains"),
        ]),
    cmd("view", "stop", "stop serving the live view, and print what it cost: the time of its work on the stepping thread against that thread's time in cycles, and the server thread's CPU time per snapshot (also `GET /stats` while it runs)"),
    // ---------------------------------------------------------------- files, callbacks, help
    cmd("script", "call", "run a Rhai file in the model's global scope (a file not ending in .rhai runs as commands, as with `program call`)")
        .pos(&[kw("file", Kind::Str, "-", "", "file name").meta("FILE.rhai").req()]),
    cmd("program", "call", "run a command file (a .rhai file runs as Rhai, as with `script call`)")
        .pos(&[kw("file", Kind::Str, "-", "", "file name").meta("FILE.dem").req()]),
    cmd("program", "failed", "in a REPL journal: the next input failed when it was typed; the replay runs it, stops it where the interrupt did, and goes on after its error")
        .kws(&[
            kw("step", Kind::Int, "-", "", "the model's step count where an interrupt stopped a cycle").meta("N"),
            kw("operations", Kind::Int, "-", "", "Rhai operations the input had run when the interrupt stopped it").meta("N"),
        ]),
    cmd("callback", "add", "call a Rhai function (no argument) between steps")
        .details(CALLBACK_DETAILS)
        .pos(&[kw("function", Kind::Str, "-", "", "function name").meta("FUNCTION").req()])
        .kws(&[kw("every", Kind::Int, "-", "1", "steps between calls").meta("N")]),
    cmd("callback", "remove", "stop calling a Rhai function")
        .pos(&[kw("function", Kind::Str, "-", "", "function name").meta("FUNCTION").req()]),
    cmd("help", "", "help on the commands: `help`, `help NOUN`, `help NOUN VERB`, `help NOUN VERB KEYWORD`, `help range`, `help syntax`")
        .pos(&[kw("topic", Kind::Strs { min: 0, max: 3 }, "-", "", "command or topic").meta("[TOPIC]")]),
];

const FIXITIES: [KeywordSpec; 5] = [
    flag("velocity", "all three velocity components"),
    flag("velocity-x", "the x velocity component"),
    flag("velocity-y", "the y velocity component"),
    flag("velocity-z", "the z velocity component"),
    flag("spin", "the angular velocity"),
];

impl KeywordSpec {
    const fn doc_box(mut self, doc: &'static str) -> Self {
        self.doc = doc;
        self
    }
    const fn dflt(mut self, default: &'static str) -> Self {
        self.default = default;
        self
    }
}

/// The elements of a range phrase `range ELEMENT... ` (several elements intersect).
pub static RANGE_ELEMENTS: &[KeywordSpec] = &[
    kw(
        "id",
        Kind::Ints { min: 1, max: 2 },
        "-",
        "",
        "ids from A to B inclusive (A alone: one id)",
    )
    .meta("A [B]"),
    kw("group", Kind::Str, "-", "", "balls of group G").meta("G"),
    kw("name", Kind::Str, "-", "", "the wall or object named N").meta("N"),
    kw(
        "position-x",
        Kind::Reals { min: 2, max: 2 },
        "m",
        "",
        "centre x in [A, B]",
    )
    .meta("A B"),
    kw(
        "position-y",
        Kind::Reals { min: 2, max: 2 },
        "m",
        "",
        "centre y in [A, B]",
    )
    .meta("A B"),
    kw(
        "position-z",
        Kind::Reals { min: 2, max: 2 },
        "m",
        "",
        "centre z in [A, B]",
    )
    .meta("A B"),
];

/// The noun `name` (canonical, exact).
pub fn find_noun(name: &str) -> Option<&'static NounSpec> {
    NOUNS.iter().find(|n| n.name == name)
}

/// The commands of noun `noun` (canonical), in registry order.
pub fn commands_of(noun: &str) -> impl Iterator<Item = &'static CommandSpec> + '_ {
    COMMANDS.iter().filter(move |c| c.noun == noun)
}

/// The command `noun verb` (canonical names, exact; verb "" for `help`).
pub fn find_command(noun: &str, verb: &str) -> Option<&'static CommandSpec> {
    COMMANDS.iter().find(|c| c.noun == noun && c.verb == verb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn check_scope(ctx: &str, ks: &[KeywordSpec], rules: &[Constraint]) {
        let mut seen = HashSet::new();
        for k in ks {
            assert!(seen.insert(k.name), "{ctx}: duplicate keyword {}", k.name);
            assert_eq!(k.name, k.name.to_lowercase(), "{ctx}: {}", k.name);
            assert!(
                !k.doc.is_empty() && !k.unit.is_empty(),
                "{ctx}: {} lacks doc or unit",
                k.name
            );
            assert!(
                !(k.required && k.kind == Kind::Flag),
                "{ctx}: required flag {}",
                k.name
            );
            check_scope(&format!("{ctx} {}", k.name), k.sub, k.rules);
        }
        for r in rules {
            let names: Vec<&str> = match r {
                ExactlyOne(n) | AtMostOne(n) | AtLeastOne(n) => n.to_vec(),
                Requires(a, b) | Excludes(a, b) => vec![a, b],
            };
            for n in names {
                assert!(seen.contains(n), "{ctx}: rule names unknown keyword {n}");
            }
        }
    }

    #[test]
    fn registry_is_consistent() {
        let mut names = HashSet::new();
        for c in COMMANDS {
            assert!(find_noun(c.noun).is_some(), "noun of {}", c.full_name());
            assert!(
                names.insert(c.full_name()),
                "duplicate command {}",
                c.full_name()
            );
            assert!(!c.doc.is_empty());
            let mut all: Vec<KeywordSpec> = c.keywords.to_vec();
            all.extend_from_slice(c.positional);
            check_scope(&c.full_name(), &all, c.rules);
            if c.range {
                assert!(c.find_keyword("range").is_none());
            }
        }
        for n in NOUNS {
            assert!(
                commands_of(n.name).count() > 0,
                "noun {} has no command",
                n.name
            );
        }
        check_scope("range", RANGE_ELEMENTS, &[]);
    }

    #[test]
    fn defaults_read_as_numbers() {
        let ts = find_command("model", "timestep").unwrap();
        assert_eq!(
            ts.find_keyword("auto")
                .unwrap()
                .find_sub("safety")
                .unwrap()
                .default_real(),
            Some(0.8)
        );
        let g = find_command("ball", "generate").unwrap();
        assert_eq!(
            g.find_keyword("tries").unwrap().default_real(),
            Some(20000.0)
        );
        assert_eq!(g.find_keyword("box").unwrap().default_real(), None);
    }
}
