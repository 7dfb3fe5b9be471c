//! `wall ...` commands.

use super::spec::{command_at, At, OptionError};
use super::{fmt_vec, Cx, ExecResult};
use crate::core::{vec3, Material, Real, ServoTarget, Vec3, Wall, WallShape};
use crate::lang::{Arg, Command, Span};

fn v3(a: [f64; 3]) -> Vec3 {
    vec3(a[0], a[1], a[2])
}

/// Elastic properties and friction from `kn ks shear poisson friction` (shared by `wall
/// create` and `wall generate`).
fn wall_material(cmd: &Command, cx: &Cx) -> ExecResult<(Option<Material>, Option<Real>)> {
    let mut mat = None;
    if let Some(kn) = cmd.get("kn") {
        let kn_v = kn.value.as_real().unwrap_or(f64::NAN);
        let ks_v = cmd.real("ks").unwrap_or(kn_v);
        mat = Some(Material {
            kn: kn_v,
            ks: ks_v,
            ..Material::default()
        });
        let m = mat.as_ref().expect("set");
        m.validate().map_err(|e| cx.core(kn.value_span, e))?;
    } else if let Some(ks) = cmd.get("ks") {
        return Err(cx.err(
            ks.span,
            "`ks` needs `kn` (a wall without `kn` or `shear` is rigid)",
        ));
    }
    if let Some(g) = cmd.get("shear") {
        let m = Material {
            shear_modulus: g.value.as_real().unwrap_or(f64::NAN),
            poisson: match cmd.real("poisson") {
                Some(v) => v,
                None => super::registry_default(cmd, &["poisson"], cx)?,
            },
            ..Material::default()
        };
        m.validate().map_err(|e| cx.core(g.value_span, e))?;
        mat = Some(m);
    } else if let Some(p) = cmd.get("poisson") {
        return Err(cx.err(
            p.span,
            "`poisson` needs `shear` (a wall without `kn` or `shear` is rigid)",
        ));
    }
    let friction = match cmd.get("friction") {
        Some(f) => {
            let mu = f.value.as_real().unwrap_or(f64::NAN);
            if !(mu.is_finite() && mu >= 0.0) {
                return Err(cx.err(f.value_span, format!("friction must be >= 0, got {mu}")));
            }
            if let Some(m) = mat.as_mut() {
                m.friction = mu;
            }
            Some(mu)
        }
        None => None,
    };
    Ok((mat, friction))
}

fn unit_normal(a: &Arg, cx: &Cx) -> ExecResult<Vec3> {
    let n = v3(a.value.as_vec3().unwrap_or([0.0; 3]));
    let len = n.norm();
    if !(len.is_finite() && len > 0.0) {
        return Err(cx.err(a.value_span, "the normal must be a finite, non-zero vector"));
    }
    Ok(n / len)
}

pub(super) fn create(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let name_arg = cmd.get("name").expect("required");
    let name = name_arg.value.as_str().unwrap_or("").to_string();
    let p = cmd.get("position").expect("required");
    let point = v3(p.value.as_vec3().unwrap_or([0.0; 3]));
    let n = unit_normal(cmd.get("normal").expect("required"), cx)?;
    let (material, friction) = wall_material(cmd, cx)?;
    let mut shape = WallShape::Plane;
    let mut centre = point;
    if let Some(ext) = cmd.get("extent") {
        let e = ext.value.as_reals().unwrap_or_default();
        let Some(k) = (0..3).find(|&k| n[k].abs() > 1.0 - 1e-9) else {
            return Err(cx.err(
                ext.span,
                "`extent` needs a normal along x, y or z (the rectangle is the box's face)",
            ));
        };
        for a in 0..3 {
            if e[2 * a + 1].partial_cmp(&e[2 * a]) != Some(std::cmp::Ordering::Greater) {
                return Err(cx.err(
                    ext.value_span,
                    format!(
                        "extent: upper bound must exceed lower bound on axis {}",
                        ["x", "y", "z"][a]
                    ),
                ));
            }
        }
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let mut u = Vec3::zeros();
        u[a] = 1.0;
        let v = n.cross(&u);
        centre[a] = 0.5 * (e[2 * a] + e[2 * a + 1]);
        centre[b] = 0.5 * (e[2 * b] + e[2 * b + 1]);
        // The plane's own coordinate along the normal stays the position's.
        shape = WallShape::Rect {
            u,
            v,
            half_u: 0.5 * (e[2 * a + 1] - e[2 * a]),
            half_v: 0.5 * (e[2 * b + 1] - e[2 * b]),
        };
    }
    let mut wall = Wall::new(&name, shape, centre, n);
    wall.material = material;
    wall.friction = friction;
    let r = cx.model.borrow_mut().world.add_wall(wall);
    r.map_err(|e| cx.core(name_arg.value_span, e))?;
    Ok(())
}

fn wall_by_name(cx: &Cx, a: &Arg) -> ExecResult<usize> {
    wall_named(cx, a.value.as_str().unwrap_or(""), a.value_span)
}

/// The index of the wall `name`, else an error at `span` listing the walls.
fn wall_named(cx: &Cx, name: &str, span: Span) -> ExecResult<usize> {
    let m = cx.model.borrow();
    m.world.wall_index(name).ok_or_else(|| {
        let names: Vec<String> = m.world.walls().iter().map(|w| w.name.clone()).collect();
        let known = if names.is_empty() {
            "there are no walls".to_string()
        } else {
            format!("walls: {}", names.join(", "))
        };
        cx.err(span, format!("no wall is named '{name}' ({known})"))
    })
}

pub(super) fn delete(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let a = cmd.get("name").expect("required");
    let w = wall_by_name(cx, a)?;
    let name = cx.model.borrow().world.walls()[w].name.clone();
    let r = cx.model.borrow_mut().world.delete_wall(&name);
    r.map_err(|e| cx.core(a.value_span, e))
}

pub(super) fn list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let text = {
        let m = cx.model.borrow();
        let w = &m.world;
        let mut s = format!("{} wall(s)", w.walls().len());
        for (i, wall) in w.walls().iter().enumerate() {
            let shape = match &wall.shape {
                WallShape::Plane => "plane".to_string(),
                WallShape::Rect { half_u, half_v, .. } => {
                    format!("rectangle {:.4e} x {:.4e} m", 2.0 * half_u, 2.0 * half_v)
                }
            };
            let stress = w
                .wall_stress(i)
                .map(|s| format!("{:.4e} Pa", s + 0.0))
                .unwrap_or_else(|| "-".into());
            let servo = match &wall.servo {
                None => "off".to_string(),
                Some(sv) => match sv.target {
                    ServoTarget::Stress(t) => format!("stress {t:.4e} Pa"),
                    ServoTarget::Force(f) => format!("force {f:.4e} N"),
                },
            };
            s.push_str(&format!(
                "\n{}: {}\n  position {}  normal {}\n  velocity {}  force {}\n  stress {}  contacts {}  servo {}",
                wall.name,
                shape,
                fmt_vec(&wall.point),
                fmt_vec(&wall.normal),
                fmt_vec(&wall.vel),
                fmt_vec(&wall.force),
                stress,
                wall.contact_count,
                servo
            ));
        }
        s
    };
    cx.print(text);
    Ok(())
}

/// Names of the six `wall generate box` walls for `prefix`.
pub fn box_wall_names(prefix: &str) -> [String; 6] {
    let faces = crate::lang::registry::FACES;
    let sep = if prefix.is_empty() || prefix.ends_with(['-', '_', '.']) {
        ""
    } else {
        "-"
    };
    std::array::from_fn(|k| format!("{prefix}{sep}{}", faces[k]))
}

pub(super) fn generate(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let b = cmd.get("box").expect("required");
    let e = b.value.as_reals().unwrap_or_default();
    for a in 0..3 {
        if !(e[2 * a].is_finite() && e[2 * a + 1].is_finite() && e[2 * a + 1] > e[2 * a]) {
            return Err(cx.err(
                b.value_span,
                format!(
                    "box: upper bound must exceed lower bound on axis {}",
                    ["x", "y", "z"][a]
                ),
            ));
        }
    }
    let prefix = cmd.str("name").unwrap_or("").to_string();
    let names = box_wall_names(&prefix);
    let (material, friction) = wall_material(cmd, cx)?;
    let mut m = cx.model.borrow_mut();
    for nm in &names {
        if m.world.wall_index(nm).is_some() {
            let span = cmd.get("name").map(|a| a.value_span).unwrap_or(cmd.span);
            return Err(cx.err(
                span,
                format!("a wall named '{nm}' exists already (choose another `name` prefix)"),
            ));
        }
    }
    let len = [e[1] - e[0], e[3] - e[2], e[5] - e[4]];
    let mut walls = Vec::new();
    for (k, nm) in names.iter().enumerate() {
        let axis = k / 2;
        let high = k % 2 == 1;
        let mut p = vec3(
            0.5 * (e[0] + e[1]),
            0.5 * (e[2] + e[3]),
            0.5 * (e[4] + e[5]),
        );
        p[axis] = if high { e[2 * axis + 1] } else { e[2 * axis] };
        let mut n = Vec3::zeros();
        n[axis] = if high { -1.0 } else { 1.0 };
        let mut w = Wall::new(nm, WallShape::Plane, p, n);
        w.material = material.clone();
        w.friction = friction;
        w.area = Some(len[(axis + 1) % 3] * len[(axis + 2) % 3]);
        walls.push(w);
    }
    let before = m.world.walls().len();
    for w in walls {
        if let Err(err) = m.world.add_wall(w) {
            // Undo the walls added so far.
            while m.world.walls().len() > before {
                let nm = m
                    .world
                    .walls()
                    .last()
                    .map(|w| w.name.clone())
                    .unwrap_or_default();
                let _ = m.world.delete_wall(&nm);
            }
            return Err(cx.core(cmd.span, err));
        }
    }
    Ok(())
}

pub(super) fn attribute(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let vel = cmd.get("velocity");
    let spin = cmd.get("spin");
    for a in [vel, spin].into_iter().flatten() {
        let v = a.value.as_vec3().unwrap_or([f64::NAN; 3]);
        if !v.iter().all(|x| x.is_finite()) {
            return Err(cx.err(a.value_span, "the vector must be finite"));
        }
    }
    let targets: Vec<usize> = match cmd.get("name") {
        Some(a) => vec![wall_by_name(cx, a)?],
        None => (0..cx.model.borrow().world.walls().len()).collect(),
    };
    let mut m = cx.model.borrow_mut();
    for w in targets {
        if let Some(a) = vel {
            let v = v3(a.value.as_vec3().unwrap_or([0.0; 3]));
            m.world
                .set_wall_velocity(w, v)
                .map_err(|e| cx.core(a.value_span, e))?;
        }
        if let Some(a) = spin {
            let v = v3(a.value.as_vec3().unwrap_or([0.0; 3]));
            m.world
                .set_wall_spin(w, v)
                .map_err(|e| cx.core(a.value_span, e))?;
        }
    }
    Ok(())
}

/// `wall servo` and Rhai `servo`/`servo_off`: servo-control a wall, or stop it.
#[derive(Clone, Debug, PartialEq)]
pub struct WallServoSpec {
    /// The wall's name.
    pub wall: String,
    /// The target normal stress (Pa) or force (N), compression positive; `None`: stop the
    /// servo (and the wall's normal velocity).
    pub target: Option<ServoTarget>,
    /// Gain factor alpha (-); `None`: the registry's default.
    pub gain: Option<Real>,
    /// Cap on the wall speed, m/s; `None`: the registry's default.
    pub velocity_max: Option<Real>,
    /// Loaded area, m²; `None`: the wall's extent inside the domain.
    pub area: Option<Real>,
}

/// `v` when finite and > 0: `` `key` must be > 0, got v ``.
pub(super) fn positive(key: &'static str, v: Real) -> Result<Real, OptionError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(OptionError::new(
            key,
            format!("`{key}` must be > 0, got {v}"),
        ))
    }
}

pub(super) fn servo(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let target = if cmd.has("off") {
        None
    } else if let Some(a) = cmd.get("stress") {
        Some(ServoTarget::Stress(a.value.as_real().unwrap_or(f64::NAN)))
    } else {
        let a = cmd.get("force").expect("exactly one of stress/force/off");
        Some(ServoTarget::Force(a.value.as_real().unwrap_or(f64::NAN)))
    };
    let spec = WallServoSpec {
        wall: cmd.str("name").unwrap_or("").to_string(),
        target,
        gain: cmd.real("gain"),
        velocity_max: cmd.real("velocity-max"),
        area: cmd.real("area"),
    };
    let at = |key: &str| match key {
        "target" => cmd
            .get("stress")
            .or(cmd.get("force"))
            .map_or(cmd.span, |a| a.value_span),
        k => command_at(cmd)(k),
    };
    wall_servo_run(cx, &spec, &at)
}

/// Start, change or stop the servo `spec` describes; a refusal changes nothing.
pub fn wall_servo_run(cx: &mut Cx, spec: &WallServoSpec, at: At) -> ExecResult {
    let w = wall_named(cx, &spec.wall, at("name"))?;
    let Some(target) = spec.target else {
        // Stops the servo and its (normal) velocity; a tangential velocity stays.
        let r = cx.model.borrow_mut().world.clear_servo(w);
        return r.map_err(|e| cx.core(at("name"), e));
    };
    let def = |k: &str| {
        crate::lang::registry::find_command("wall", "servo")
            .and_then(|c| c.find_keyword(k))
            .and_then(|k| k.default_real())
            .expect("wall servo's defaults are in the registry")
    };
    let checked = |key: &'static str, v: Option<Real>, d: &str| -> ExecResult<Real> {
        positive(key, v.unwrap_or_else(|| def(d))).map_err(|e| cx.refused(at, e))
    };
    let gain = checked("gain", spec.gain, "gain")?;
    let vmax = checked("velocity-max", spec.velocity_max, "velocity-max")?;
    let area = match spec.area {
        Some(a) => Some(positive("area", a).map_err(|e| cx.refused(at, e))?),
        None => None,
    };
    let mut m = cx.model.borrow_mut();
    if let Err(e) = m.world.set_servo_with_area(w, target, gain, vmax, area) {
        return Err(cx.core(at("target"), e));
    }
    Ok(())
}
