//! `clump template|create|generate|list`: the command side of [`crate::core::clump`].

use super::pack::{box_of, group_name};
use super::spec::{at_least, command_at, At, OptionError};
use super::{fmt_vec, registry_reals, Cx, ExecResult};
use crate::core::clump::{ClumpGenerateSpec, ClumpSpec};
use crate::core::math::finite;
use crate::core::{vec3, Real, Vec3, World};
use crate::lang::Command;

/// The one-line report of a clump template.
fn template_line(w: &World, k: usize) -> String {
    let t = &w.clumps().templates[k];
    format!(
        "clump template '{}': {} spheres, volume {:.6e} m^3, centroid {}",
        t.name,
        t.spheres.len(),
        t.props.volume,
        fmt_vec(&t.props.centroid)
    )
}

/// `clump template name NAME spheres X Y Z R ...`: a named clump shape, the spheres (centre,
/// m, and radius, m, as X Y Z R per sphere) in the template's own frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClumpTemplateSpec {
    /// The template's name.
    pub name: String,
    /// X Y Z R for each sphere, m.
    pub spheres: Vec<Real>,
}

/// The shape of a new clump: a named template or its own spheres.
#[derive(Clone, Debug, PartialEq)]
pub enum ClumpShape {
    /// The template of this name (`clump template`).
    Template(String),
    /// X Y Z R for each sphere, m, in the clump's own frame.
    Spheres(Vec<Real>),
}

impl Default for ClumpShape {
    fn default() -> Self {
        ClumpShape::Spheres(Vec::new())
    }
}

/// `clump create`: one clump. `None`: the registry's default (no motion for velocity and
/// spin).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClumpCreateSpec {
    /// A template or the spheres.
    pub shape: ClumpShape,
    /// Centre of mass, m.
    pub position: Vec3,
    /// Rotation vector (axis times angle, rad) from the template's frame.
    pub rotation: Option<Vec3>,
    /// Scale of the shape (-).
    pub scale: Option<Real>,
    /// Density, kg/m³.
    pub density: Option<Real>,
    /// Velocity of the centre of mass, m/s.
    pub velocity: Option<Vec3>,
    /// Angular velocity, rad/s.
    pub spin: Option<Vec3>,
    /// Local damping coefficient α (-), in [0, 1).
    pub damp: Option<Real>,
    /// The ball group of its spheres (made if new; undone if the clump is refused).
    pub group: Option<String>,
}

/// `clump generate`: N random non-overlapping clumps of a template in a box.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClumpGenerateRunSpec {
    /// The template's name.
    pub template: String,
    /// Clumps to place (>= 1).
    pub number: i64,
    /// The box, m (lower corner, upper corner); `None`: the model domain.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Scale, one value or a uniform range (lo, hi) (-).
    pub scale: Option<(Real, Real)>,
    /// Most attempts per clump (>= 1).
    pub tries: Option<i64>,
    /// Density, kg/m³.
    pub density: Option<Real>,
    /// The ball group of their spheres.
    pub group: Option<String>,
}

/// The spheres of X Y Z R ..., refused at `spheres` unless they come in fours.
fn spheres_of(v: &[Real], cx: &Cx, at: At) -> ExecResult<Vec<(Vec3, Real)>> {
    if !v.len().is_multiple_of(4) {
        return Err(cx.refused(
            at,
            OptionError::new(
                "spheres",
                format!(
                    "`spheres` takes X Y Z R for each sphere; {} values is not a multiple of 4",
                    v.len()
                ),
            ),
        ));
    }
    Ok(v.chunks(4)
        .map(|c| (vec3(c[0], c[1], c[2]), c[3]))
        .collect())
}

/// The template named `name`, refused at `template` when there is none.
fn template_index(w: &World, name: &str, cx: &Cx, at: At) -> ExecResult<usize> {
    w.clumps().template(name).ok_or_else(|| {
        cx.refused(
            at,
            OptionError::new(
                "template",
                format!("no clump template is named '{name}' (define it with `clump template`)"),
            ),
        )
    })
}

/// Vector option `key`, refused unless every component is finite.
fn finite_at(key: &'static str, v: Vec3, cx: &Cx, at: At) -> ExecResult<Vec3> {
    if finite(&v) {
        return Ok(v);
    }
    Err(cx.refused(
        at,
        OptionError::new(key, format!("`{key}` must have finite components")),
    ))
}

/// Define the template `spec` describes and report it; the model is unchanged on error.
pub fn clump_template_run(cx: &mut Cx, spec: &ClumpTemplateSpec, at: At) -> ExecResult {
    let spheres = spheres_of(&spec.spheres, cx, at)?;
    let mut m = cx.model.borrow_mut();
    let k = m
        .world
        .add_clump_template(&spec.name, spheres)
        .map_err(|e| cx.core_at(at, e))?;
    let msg = template_line(&m.world, k);
    drop(m);
    cx.print(msg);
    Ok(())
}

/// Create the clump `spec` describes, report it and return its id; the model is unchanged on
/// error.
pub fn clump_create_run(cx: &mut Cx, spec: &ClumpCreateSpec, at: At) -> ExecResult<u32> {
    let default = |key: &str| registry_reals("clump", "create", key)[0];
    let optional = |key, v: Option<Vec3>| v.map(|v| finite_at(key, v, cx, at)).transpose();
    let position = finite_at("position", spec.position, cx, at)?;
    let rotation = optional("rotation", spec.rotation)?.unwrap_or_else(Vec3::zeros);
    let vel = optional("velocity", spec.velocity)?;
    let spin = optional("spin", spec.spin)?;
    let damp = spec.damp.unwrap_or_else(|| default("damp"));
    if !(damp.is_finite() && (0.0..1.0).contains(&damp)) {
        return Err(cx.refused(
            at,
            OptionError::new("damp", format!("`damp` must be in [0, 1), got {damp}")),
        ));
    }
    let mut m = cx.model.borrow_mut();
    let w = &mut m.world;
    let (spheres, props) = match &spec.shape {
        ClumpShape::Spheres(v) => (spheres_of(v, cx, at)?, None),
        ClumpShape::Template(name) => {
            let t = &w.clumps().templates[template_index(w, name, cx, at)?];
            (t.spheres.clone(), Some(t.props.clone()))
        }
    };
    let mut core = ClumpSpec {
        spheres,
        props,
        position,
        rotation,
        scale: spec.scale.unwrap_or_else(|| default("scale")),
        density: spec.density.unwrap_or_else(|| default("density")),
        group: 0,
    };
    let id = w
        .in_group(spec.group.as_deref(), None, |w, group| {
            core.group = group;
            w.add_clump(&core)
        })
        .map_err(|e| cx.core_at(at, e))?;
    // Inputs were checked above, so these cannot fail.
    let k = w.clumps().index(id).expect("just made");
    w.set_clump_motion(k, vel, spin)
        .map_err(|e| cx.core_at(at, e))?;
    w.set_clump_damping(k, damp)
        .map_err(|e| cx.core_at(at, e))?;
    let c = &w.clumps().list[k];
    let msg = format!(
        "clump {id}: {} spheres, mass {:.6e} kg, centre of mass {}",
        c.members.len(),
        c.mass,
        fmt_vec(&c.pos)
    );
    drop(m);
    cx.print(msg);
    Ok(id)
}

/// Place the clumps `spec` describes, report and return how many were placed; the model is
/// unchanged on error.
pub fn clump_generate_run(cx: &mut Cx, spec: &ClumpGenerateRunSpec, at: At) -> ExecResult<usize> {
    let default = |key: &str| registry_reals("clump", "generate", key)[0];
    let number = at_least("number", spec.number, 1).map_err(|e| cx.refused(at, e))? as usize;
    let tries = match spec.tries {
        Some(t) => at_least("tries", t, 1).map_err(|e| cx.refused(at, e))?,
        None => default("tries") as u64,
    };
    let scale = spec
        .scale
        .unwrap_or_else(|| (default("scale"), default("scale")));
    let mut m = cx.model.borrow_mut();
    let w = &mut m.world;
    let template = template_index(w, &spec.template, cx, at)?;
    let (lo, hi) = match spec.bounds {
        Some(b) => b,
        None if w.domain().bounded => (w.domain().lo, w.domain().hi),
        None => {
            return Err(cx.refused(
                at,
                OptionError::new(
                    "box",
                    "no box given and no model domain set: give `box xl xu yl yu zl zu`",
                ),
            ))
        }
    };
    let core = ClumpGenerateSpec {
        template,
        number,
        lo,
        hi,
        scale,
        tries,
        density: spec.density.unwrap_or_else(|| default("density")),
        group: spec.group.clone(),
    };
    let rep = w.generate_clumps(&core).map_err(|e| cx.core_at(at, e))?;
    drop(m);
    let warn = if rep.placed < rep.requested {
        "warning: "
    } else {
        ""
    };
    cx.print(format!(
        "{warn}placed {} of {} clumps ({} attempts)",
        rep.placed, rep.requested, rep.attempts
    ));
    Ok(rep.placed)
}

pub(super) fn template(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = ClumpTemplateSpec {
        name: cmd.str("name").unwrap_or("").to_string(),
        spheres: cmd.reals("spheres").unwrap_or_default(),
    };
    clump_template_run(cx, &spec, &command_at(cmd))
}

/// A vector keyword's value (NaN where it is not a vector, refused as not finite).
fn vector(cmd: &Command, name: &str) -> Option<Vec3> {
    cmd.get(name).map(|a| {
        a.value
            .as_vec3()
            .map(|v| vec3(v[0], v[1], v[2]))
            .unwrap_or(vec3(f64::NAN, 0.0, 0.0))
    })
}

pub(super) fn create(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = ClumpCreateSpec {
        shape: match cmd.reals("spheres") {
            Some(v) => ClumpShape::Spheres(v),
            None => ClumpShape::Template(cmd.str("template").unwrap_or("").to_string()),
        },
        position: vector(cmd, "position").expect("required"),
        rotation: vector(cmd, "rotation"),
        scale: cmd.real("scale"),
        density: cmd.real("density"),
        velocity: vector(cmd, "velocity"),
        spin: vector(cmd, "spin"),
        damp: cmd.real("damp"),
        group: group_name(cmd),
    };
    clump_create_run(cx, &spec, &command_at(cmd)).map(drop)
}

pub(super) fn generate(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let scale = cmd
        .reals("scale")
        .map(|s| (s[0], *s.get(1).unwrap_or(&s[0])));
    let spec = ClumpGenerateRunSpec {
        template: cmd.str("template").unwrap_or("").to_string(),
        number: cmd
            .get("number")
            .and_then(|a| a.value.as_int())
            .unwrap_or(0),
        bounds: box_of(cmd),
        scale,
        tries: cmd.get("tries").and_then(|a| a.value.as_int()),
        density: cmd.real("density"),
        group: group_name(cmd),
    };
    clump_generate_run(cx, &spec, &command_at(cmd)).map(drop)
}

pub(super) fn list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let m = cx.model.borrow();
    let mut out = vec![format!("{} clumps", m.world.clumps().list.len())];
    for c in &m.world.clumps().list {
        out.push(format!(
            "clump {}: {} spheres, mass {:.6e} kg, position {}, velocity {}, spin {}, principal moments {} kg m^2",
            c.id,
            c.members.len(),
            c.mass,
            fmt_vec(&c.pos),
            fmt_vec(&c.vel),
            fmt_vec(&c.spin),
            fmt_vec(&c.inertia)
        ));
    }
    drop(m);
    for line in out {
        cx.print(line);
    }
    Ok(())
}
