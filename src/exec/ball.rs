//! `ball ...` commands.

use super::wall::positive;
use super::{command_at, fmt_vec, select_balls, At, BallSelection, Cx, ExecResult};
use crate::core::balls::fix;
use crate::core::rigid::RigidServoSpec;
use crate::core::world::DEFAULT_DENSITY;
use crate::core::{vec3, Real, ServoTarget, Vec3, World};
use crate::lang::Command;

fn v3(a: [f64; 3]) -> Vec3 {
    vec3(a[0], a[1], a[2])
}

pub(super) fn create(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let p = cmd.get("position").expect("required");
    let r = cmd.get("radius").expect("required");
    let pos = v3(p.value.as_vec3().unwrap_or([0.0; 3]));
    let radius = r.value.as_real().unwrap_or(0.0);
    if !(radius.is_finite() && radius > 0.0) {
        return Err(cx.err(
            r.value_span,
            format!("the radius must be > 0, got {radius}"),
        ));
    }
    if !(pos.x.is_finite() && pos.y.is_finite() && pos.z.is_finite()) {
        return Err(cx.err(p.value_span, "the position must be finite"));
    }
    let mut m = cx.model.borrow_mut();
    let w = &mut m.world;
    let group = match cmd.get("group") {
        Some(g) => {
            let name = g.value.as_str().unwrap_or("default").to_string();
            if w.find_group(&name).is_none() {
                // Validate before creating the group, so a failure leaves no trace.
                w.group_id(&name).map_err(|e| cx.core(g.value_span, e))?
            } else {
                w.find_group(&name).unwrap_or(0)
            }
        }
        None => 0,
    };
    w.add_ball(pos, radius, DEFAULT_DENSITY, group)
        .map_err(|e| cx.core(cmd.span, e))?;
    Ok(())
}

pub(super) fn attribute(cmd: &Command, cx: &mut Cx) -> ExecResult {
    // Validate every value first.
    let real = |name: &str| {
        cmd.get(name)
            .map(|a| (a.value.as_real().unwrap_or(f64::NAN), a.value_span))
    };
    let vec = |name: &str| {
        cmd.get(name).map(|a| {
            (
                a.value
                    .as_vec3()
                    .map(v3)
                    .unwrap_or(vec3(f64::NAN, 0.0, 0.0)),
                a.value_span,
            )
        })
    };
    let density = real("density");
    let damp = real("damp");
    let velocity = vec("velocity");
    let spin = vec("spin");
    let force = vec("force-applied");
    enum Radius {
        Set(f64),
        Multiply(f64),
    }
    let radius = match cmd.get("radius") {
        None => None,
        Some(a) => match (a.value.as_real(), a.get("multiply")) {
            (Some(v), None) => Some((Radius::Set(v), a.value_span)),
            (None, Some(m)) => Some((
                Radius::Multiply(m.value.as_real().unwrap_or(f64::NAN)),
                m.value_span,
            )),
            (Some(_), Some(m)) => {
                return Err(cx.err(
                    m.span,
                    "give either `radius R` or `radius multiply M`, not both",
                ))
            }
            (None, None) => return Err(cx.err(a.span, "`radius` needs a value R, or `multiply M`")),
        },
    };
    if let Some((d, s)) = density {
        if !(d.is_finite() && d > 0.0) {
            return Err(cx.err(s, format!("the density must be > 0, got {d}")));
        }
    }
    if let Some((d, s)) = damp {
        if !(d.is_finite() && (0.0..1.0).contains(&d)) {
            return Err(cx.err(
                s,
                format!("local damping must satisfy 0 <= alpha < 1, got {d}"),
            ));
        }
    }
    for (v, s) in [velocity, spin, force].into_iter().flatten() {
        if !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite()) {
            return Err(cx.err(s, "the vector must be finite"));
        }
    }
    match &radius {
        Some((Radius::Set(v), s)) | Some((Radius::Multiply(v), s))
            if !(v.is_finite() && *v > 0.0) =>
        {
            return Err(cx.err(
                *s,
                format!("the radius (or its multiplier) must be > 0, got {v}"),
            ));
        }
        _ => {}
    }
    let mut m = cx.model.borrow_mut();
    let sel = select_balls(&m.world, cmd, cx)?;
    let w: &mut World = &mut m.world;
    for &i in &sel {
        // Radius first: density is kept by set_radius, then reset by set_density.
        if let Some((r, _)) = &radius {
            let nr = match r {
                Radius::Set(v) => *v,
                Radius::Multiply(f) => w.balls().radius[i] * f,
            };
            if !(nr.is_finite() && nr > 0.0) {
                continue;
            }
            let _ = w.set_radius(i, nr);
        }
        if let Some((d, _)) = density {
            let _ = w.set_density(i, d);
        }
        if let Some((d, _)) = damp {
            let _ = w.set_local_damping(i, d);
        }
        if let Some((v, _)) = velocity {
            w.balls_mut().vel_mut()[i] = v;
        }
        if let Some((v, _)) = spin {
            w.balls_mut().spin_mut()[i] = v;
        }
        if let Some((v, _)) = force {
            w.balls_mut().set_applied(i, v);
        }
    }
    Ok(())
}

fn fixity_bits(cmd: &Command) -> u8 {
    let mut bits = 0;
    for (name, b) in [
        ("velocity", fix::VEL),
        ("velocity-x", fix::VX),
        ("velocity-y", fix::VY),
        ("velocity-z", fix::VZ),
        ("spin", fix::SPIN),
    ] {
        if cmd.has(name) {
            bits |= b;
        }
    }
    bits
}

pub(super) fn fix(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let bits = fixity_bits(cmd);
    let mut m = cx.model.borrow_mut();
    let sel = select_balls(&m.world, cmd, cx)?;
    for i in sel {
        let b = m.world.balls().fixity[i] | bits;
        m.world.set_fixity(i, b);
    }
    Ok(())
}

pub(super) fn free(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let bits = fixity_bits(cmd);
    let mut m = cx.model.borrow_mut();
    let sel = select_balls(&m.world, cmd, cx)?;
    for i in sel {
        let b = m.world.balls().fixity[i] & !bits;
        m.world.set_fixity(i, b);
    }
    Ok(())
}

pub(super) fn delete(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let n = {
        let mut m = cx.model.borrow_mut();
        let sel = select_balls(&m.world, cmd, cx)?;
        m.world.delete_balls(&sel);
        sel.len()
    };
    cx.print(format!("{n} ball(s) deleted"));
    Ok(())
}

/// Most balls `ball list` prints.
const LIST_MAX: usize = 1000;

pub(super) fn list(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let text = {
        let m = cx.model.borrow();
        let w = &m.world;
        let sel = select_balls(w, cmd, cx)?;
        let b = w.balls();
        let mut s = format!("{} ball(s)", sel.len());
        if !sel.is_empty() {
            s.push_str(&format!(
                "\n{:>8}  {:<44} {:>12} {:<44} {}",
                "id", "position (m)", "radius (m)", "velocity (m/s)", "group"
            ));
        }
        for &i in sel.iter().take(LIST_MAX) {
            s.push_str(&format!(
                "\n{:>8}  {:<44} {:>12.5e} {:<44} {}",
                b.id[i],
                fmt_vec(&b.pos[i]),
                b.radius[i],
                fmt_vec(&b.vel[i]),
                w.groups()
                    .get(b.group[i] as usize)
                    .map(String::as_str)
                    .unwrap_or("?")
            ));
        }
        if sel.len() > LIST_MAX {
            s.push_str(&format!(
                "\n... and {} more (narrow the range)",
                sel.len() - LIST_MAX
            ));
        }
        s
    };
    cx.print(text);
    Ok(())
}

/// What `ball servo` (and Rhai's `ball_servo` / `ball_servo_off`) does to a rigid group of
/// balls under a servo; `None` keeps an existing group's value (a new group takes the
/// registry's defaults).
#[derive(Clone, Debug, Default)]
pub struct BallServoSpec {
    /// The rigid group's name.
    pub name: String,
    /// Stop the servo and dissolve the group (its balls stay fixed, at rest).
    pub off: bool,
    /// The balls of a new group, or the new balls of an existing one (`All`: an existing
    /// group keeps its balls).
    pub balls: BallSelection,
    /// Direction the group advances along (normalised; required for a new group).
    pub direction: Option<Vec3>,
    /// Target stress (Pa) or force (N), compression positive.
    pub target: Option<ServoTarget>,
    /// Gain factor alpha (-).
    pub gain: Option<Real>,
    /// Cap on the group's speed, m/s.
    pub velocity_max: Option<Real>,
    /// Loaded area, m² (required with a stress target).
    pub area: Option<Real>,
}

/// `ball servo`: a rigid group of balls under a servo (create, change, or `off`).
pub(super) fn servo(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let mut spec = BallServoSpec {
        name: cmd.str("name").unwrap_or("").to_string(),
        off: cmd.has("off"),
        balls: BallSelection::of(cmd),
        direction: cmd
            .get("direction")
            .map(|a| v3(a.value.as_vec3().unwrap_or([f64::NAN; 3]))),
        gain: cmd.real("gain"),
        velocity_max: cmd.real("velocity-max"),
        area: cmd.real("area"),
        ..Default::default()
    };
    if let Some(a) = cmd.get("stress") {
        spec.target = Some(ServoTarget::Stress(a.value.as_real().unwrap_or(f64::NAN)));
    } else if let Some(a) = cmd.get("force") {
        spec.target = Some(ServoTarget::Force(a.value.as_real().unwrap_or(f64::NAN)));
    }
    let at = |key: &str| match key {
        "target" => cmd
            .get("stress")
            .or(cmd.get("force"))
            .map_or(cmd.get("name").map_or(cmd.span, |a| a.value_span), |a| {
                a.value_span
            }),
        "balls" => cmd.span,
        k => command_at(cmd)(k),
    };
    ball_servo_run(cx, &spec, &at)
}

/// Create, change or stop the rigid group `spec` describes, and print its state; a refusal
/// changes nothing.
pub fn ball_servo_run(cx: &mut Cx, spec: &BallServoSpec, at: At) -> ExecResult {
    let name = &spec.name;
    if spec.off {
        let r = cx.model.borrow_mut().world.clear_rigid_servo(name);
        return r.map_err(|e| cx.core(at("name"), e));
    }
    let checked = |key: &'static str, v: Option<Real>| -> ExecResult<Option<Real>> {
        v.map(|v| positive(key, v).map_err(|e| cx.refused(at, e)))
            .transpose()
    };
    let gain = checked("gain", spec.gain)?;
    let velocity_max = checked("velocity-max", spec.velocity_max)?;
    let area = checked("area", spec.area)?;
    if let Some(d) = spec.direction {
        if !(d.x.is_finite() && d.y.is_finite() && d.z.is_finite()) || d.norm() == 0.0 {
            return Err(cx.err(
                at("direction"),
                "`direction` must be a non-zero, finite vector",
            ));
        }
    }
    let text = {
        let mut m = cx.model.borrow_mut();
        let new = m.world.rigid_index(name).is_none();
        let balls = match &spec.balls {
            BallSelection::All if new => {
                return Err(cx.err(
                    at("balls"),
                    format!(
                        "`ball servo`: '{name}' is a new rigid group: give its balls with `range` \
                         (a group, ids or a box; `balls` of `ball_servo`)"
                    ),
                ));
            }
            BallSelection::All => None,
            sel => Some(sel.indices(&m.world, cx, at)?),
        };
        // A new group takes the documented defaults; an existing one keeps what is not given.
        let def = |k: &str| new.then(|| ball_servo_default(k));
        let core = RigidServoSpec {
            balls,
            direction: spec.direction,
            area,
            target: spec.target,
            gain: gain.or_else(|| def("gain")),
            velocity_max: velocity_max.or_else(|| def("velocity-max")),
        };
        m.world
            .set_rigid_servo(name, core)
            .map_err(|e| cx.core(at("target"), e))?;
        let w = &m.world;
        let k = w.rigid_index(name).expect("just set");
        let g = &w.rigid()[k];
        let target = match g.servo.target {
            ServoTarget::Stress(t) => format!("stress {t:.4e} Pa"),
            ServoTarget::Force(f) => format!("force {f:.4e} N"),
        };
        let stress = g
            .stress()
            .map_or("-".into(), |s| format!("{:.4e} Pa", s + 0.0));
        format!(
            "rigid group {}: {} ball(s), direction {}, target {target}\n  stress {stress}  \
             position {}  velocity {}",
            g.name,
            g.members.len(),
            fmt_vec(&g.direction),
            fmt_vec(&w.rigid_position(k)),
            fmt_vec(&g.vel)
        )
    };
    cx.print(text);
    Ok(())
}

/// A default of `ball servo` from the registry.
fn ball_servo_default(key: &str) -> Real {
    crate::lang::registry::find_command("ball", "servo")
        .and_then(|c| c.find_keyword(key))
        .and_then(|k| k.default_real())
        .expect("ball servo's defaults are in the registry")
}
