//! The per-ball fields that colour balls (`color-by`): their keywords, names, SI units, colour
//! maps and default scales, and which value of the balls each one is ([`ColorBy`]). The one
//! definition read by the parser and `help` (here, in the language), `plot balls` and the
//! browser view; the values are read from a model by `crate::plot::balls::field`, the colours
//! drawn by [`crate::plot::colormap`]. Imports nothing of the crate.

/// What colours the balls: a per-ball field of [`FIELDS`], the group, or nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorBy {
    /// Mean stress, Pa (darker = more compressed).
    Stress,
    /// Speed, m/s.
    Velocity,
    /// One velocity component (0: x, 1: y, 2: z), m/s.
    VelocityAxis(usize),
    /// Angular speed |ω|, rad/s.
    Spin,
    /// Magnitude of the resultant force of the last step, N.
    Force,
    /// Magnitude of the applied force (user loads), N.
    ForceApplied,
    /// Magnitude of the fluid force, N.
    ForceFluid,
    /// Number of touching contacts (balls and walls), dimensionless.
    Coordination,
    /// Radius, m.
    Radius,
    /// Mass, kg.
    Mass,
    /// Density, kg/m³.
    Density,
    /// Local damping coefficient, dimensionless.
    Damp,
    /// One coordinate of the centre (0: x, 1: y, 2: z), m.
    PositionAxis(usize),
    /// Displacement from the reference positions, m.
    Displacement,
    /// Group (one colour per group, with a legend).
    Group,
    /// One neutral colour.
    Uniform,
}

/// How a field's colour scale is chosen when no limits are given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Span {
    /// From 0 to the largest value (magnitudes, counts).
    FromZero,
    /// The values' range (sizes, coordinates).
    Data,
    /// Symmetric about 0 (signed components), on a two-sided map.
    Symmetric,
}

/// A per-ball field that colours balls: the one definition read by `plot balls`, `export html`,
/// the live view, `help` and the parser.
#[derive(Clone, Copy, Debug)]
pub struct FieldDef {
    /// Keyword after `color-by`.
    pub key: &'static str,
    /// The field.
    pub color_by: ColorBy,
    /// What it is (the colour bar's label).
    pub name: &'static str,
    /// Picture title.
    pub title: &'static str,
    /// SI unit (`-`: dimensionless).
    pub unit: &'static str,
    /// Colour map.
    pub map: Colormap,
    /// Default colour scale.
    pub span: Span,
}

const fn fd(
    key: &'static str,
    color_by: ColorBy,
    name: &'static str,
    title: &'static str,
    unit: &'static str,
    map: Colormap,
    span: Span,
) -> FieldDef {
    FieldDef {
        key,
        color_by,
        name,
        title,
        unit,
        map,
        span,
    }
}

/// Every per-ball field a picture or page can be coloured by, in `help` order.
#[rustfmt::skip]
pub const FIELDS: &[FieldDef] = &[
    fd("stress", ColorBy::Stress, "mean stress", "Mean stress", "Pa", Colormap::Stress, Span::FromZero),
    fd("velocity", ColorBy::Velocity, "speed", "Speed", "m/s", Colormap::Speed, Span::FromZero),
    fd("vx", ColorBy::VelocityAxis(0), "velocity x", "Velocity x", "m/s", Colormap::Diverging, Span::Symmetric),
    fd("vy", ColorBy::VelocityAxis(1), "velocity y", "Velocity y", "m/s", Colormap::Diverging, Span::Symmetric),
    fd("vz", ColorBy::VelocityAxis(2), "velocity z", "Velocity z", "m/s", Colormap::Diverging, Span::Symmetric),
    fd("spin", ColorBy::Spin, "angular speed", "Angular speed", "rad/s", Colormap::Speed, Span::FromZero),
    fd("force", ColorBy::Force, "resultant force", "Resultant force", "N", Colormap::Viridis, Span::FromZero),
    fd("force-applied", ColorBy::ForceApplied, "applied force", "Applied force", "N", Colormap::Viridis, Span::FromZero),
    fd("force-fluid", ColorBy::ForceFluid, "fluid force", "Fluid force", "N", Colormap::Viridis, Span::FromZero),
    fd("coordination", ColorBy::Coordination, "contacts", "Coordination number", "-", Colormap::Viridis, Span::FromZero),
    fd("radius", ColorBy::Radius, "radius", "Radius", "m", Colormap::Viridis, Span::Data),
    fd("mass", ColorBy::Mass, "mass", "Mass", "kg", Colormap::Viridis, Span::Data),
    fd("density", ColorBy::Density, "density", "Density", "kg/m³", Colormap::Viridis, Span::Data),
    fd("damp", ColorBy::Damp, "local damping", "Local damping", "-", Colormap::Viridis, Span::Data),
    fd("position-x", ColorBy::PositionAxis(0), "x", "Position x", "m", Colormap::Viridis, Span::Data),
    fd("position-y", ColorBy::PositionAxis(1), "y", "Position y", "m", Colormap::Viridis, Span::Data),
    fd("position-z", ColorBy::PositionAxis(2), "z", "Position z", "m", Colormap::Viridis, Span::Data),
    fd("displacement", ColorBy::Displacement, "displacement", "Displacement", "m", Colormap::Displacement, Span::FromZero),
];

/// The words `color-by` takes: [`FIELDS`]' keys, then `group` and `none` (the registry's
/// choice list; a test keeps it equal to the table).
pub const COLOR_BY_NAMES: &[&str] = &[
    "stress",
    "velocity",
    "vx",
    "vy",
    "vz",
    "spin",
    "force",
    "force-applied",
    "force-fluid",
    "coordination",
    "radius",
    "mass",
    "density",
    "damp",
    "position-x",
    "position-y",
    "position-z",
    "displacement",
    "group",
    "none",
];

/// The `color-by` words with their units and meaning, as `help` shows them below a command
/// (a literal, so the registry can join it to a command's text; a test keeps it equal to
/// [`FIELDS`]).
#[macro_export]
macro_rules! color_by_help {
    () => {
        "color-by FIELD, one of (unit; colour scale from 0, over the values' range, or symmetric about 0):
  stress         Pa     mean stress, compression positive (white: unloaded; red: tension)
  velocity       m/s    speed (also `speed`)
  vx             m/s    velocity component, blue < 0 < red; also vy, vz
  spin           rad/s  angular speed
  force          N      resultant force of the last step
  force-applied  N      applied force (user loads)
  force-fluid    N      fluid force (0 without a fluid grid)
  coordination   -      touching contacts (balls and walls)
  radius         m      radius (over the values' range)
  mass           kg     mass (over the values' range)
  density        kg/m³  density (over the values' range)
  damp           -      local damping coefficient (over the values' range)
  position-x     m      centre coordinate (over the values' range); also position-y, position-z
  displacement   m      distance from the reference positions of `plot reference`
  group          -      one colour per group, with a legend
  none           -      one neutral colour"
    };
}

/// A `color-by` word that names no field (the word as given).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownColorBy(pub String);

impl std::fmt::Display for UnknownColorBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unknown color-by '{}' (expected one of: {})",
            self.0,
            COLOR_BY_NAMES.join(", ")
        )
    }
}

impl std::error::Error for UnknownColorBy {}

impl ColorBy {
    /// From a keyword: a key of [`FIELDS`], `speed` (velocity), `group`, `none` (or `uniform`);
    /// the error names the valid words.
    pub fn from_key(s: &str) -> Result<ColorBy, UnknownColorBy> {
        let w = s.to_ascii_lowercase();
        Ok(match w.as_str() {
            "speed" => ColorBy::Velocity,
            "group" => ColorBy::Group,
            "none" | "uniform" => ColorBy::Uniform,
            _ => match FIELDS.iter().find(|f| f.key == w) {
                Some(f) => f.color_by,
                None => return Err(UnknownColorBy(s.to_string())),
            },
        })
    }

    /// Its entry of [`FIELDS`] (`None` for group and uniform colouring).
    pub fn def(self) -> Option<&'static FieldDef> {
        FIELDS.iter().find(|f| f.color_by == self)
    }
}

/// A sequential or categorical colour map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colormap {
    /// Light to dark blue: mean stress (darker = more compressed, as in PFC's stress plots).
    Stress,
    /// Light yellow to dark red: speed (darker = faster).
    Speed,
    /// Viridis: radius.
    Viridis,
    /// Light yellow to dark green: displacement (darker = farther).
    Displacement,
    /// Light to dark grey.
    Greys,
    /// Blue–white–red, for signed fields (pressure differences).
    Diverging,
    /// Red (tension) through white (0) to blue (compression): mean stress of both signs.
    StressSigned,
    /// Ten distinct colours (Tableau 10): groups.
    Categorical,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_color_by_words_and_help_are_the_field_table() {
        let keys: Vec<&str> = FIELDS
            .iter()
            .map(|f| f.key)
            .chain(["group", "none"])
            .collect();
        assert_eq!(keys, COLOR_BY_NAMES);
        for f in FIELDS {
            assert_eq!(ColorBy::from_key(f.key).unwrap(), f.color_by);
            assert_eq!(
                f.color_by.def().map(|d| d.key),
                Some(f.key),
                "one entry each"
            );
        }
        let help: &str = crate::color_by_help!();
        for f in FIELDS {
            // Components are listed once, with their siblings named.
            let listed = help.lines().any(|l| {
                let w: Vec<&str> = l.split_whitespace().collect();
                w.len() > 2 && w[0] == f.key && w[1] == f.unit
            });
            assert!(
                listed
                    || help.contains(&format!("also {}", f.key))
                    || help.contains(&format!(", {}", f.key)),
                "help lists {} [{}]",
                f.key,
                f.unit
            );
        }
    }

    #[test]
    fn a_wrong_field_names_the_valid_ones() {
        let e = ColorBy::from_key("spinn").unwrap_err();
        assert_eq!(e, UnknownColorBy("spinn".into()));
        let e = e.to_string();
        assert!(e.contains("unknown color-by 'spinn'"), "{e}");
        for k in COLOR_BY_NAMES {
            assert!(e.contains(k), "{k} missing from: {e}");
        }
        assert_eq!(ColorBy::from_key("SPEED").unwrap(), ColorBy::Velocity);
    }
}
