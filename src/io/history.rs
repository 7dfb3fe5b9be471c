//! Histories: named time series of model quantities, sampled every N steps, exported as CSV
//! and drawn as line charts ([`crate::plot::chart`]).
//!
//! Quantities the core answers are evaluated here; measurement regions and Rhai functions are
//! answered by the layer that owns them, through the `resolve` callback of
//! [`Histories::sample`].

use super::{IoError, IoResult};
use crate::core::math::Shown;
use crate::core::{Real, World};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// What is inconsistent in a restored session state (the histories and what a save file
/// keeps beside the model); a save file that holds one is refused as damaged.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StateError {
    /// A history with an empty or repeated name, `every` 0, an axis past z, or samples that
    /// do not line up.
    #[error("history '{0}' is inconsistent")]
    History(String),
    /// A displacement reference position that is not finite.
    #[error("displacement reference not finite")]
    Reference,
    /// A callback called every 0 steps.
    #[error("a callback called every 0 steps")]
    Callback,
}

/// A quantity a history can record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Quantity {
    /// Model time, s.
    Time,
    /// Step count.
    Step,
    /// Timestep, s.
    Timestep,
    /// Mean unbalanced-force ratio.
    Unbalanced,
    /// Balls deleted at destroy boundaries.
    Produced,
    /// Number of balls.
    BallCount,
    /// Number of touching contacts.
    ContactCount,
    /// Kinetic energy, J.
    KineticEnergy,
    /// Mean contact force, N.
    MeanContactForce,
    /// Largest contact force, N.
    MaxContactForce,
    /// A ball's position component (ball id, axis 0..3), m.
    BallPos(u32, usize),
    /// A ball's velocity component, m/s.
    BallVel(u32, usize),
    /// A ball's spin component, rad/s.
    BallSpin(u32, usize),
    /// A ball's speed, m/s.
    BallSpeed(u32),
    /// A wall's position component (its point), m.
    WallPos(String, usize),
    /// A wall's velocity component, m/s.
    WallVel(String, usize),
    /// The force of the balls on a wall, component, N.
    WallForce(String, usize),
    /// Normal stress on a wall (normal force / loaded area), Pa, compression positive.
    WallStress(String),
    /// A measurement-region value (region name, what: porosity, coordination, stress-xx, ...).
    Measure(String, String),
    /// A Rhai function of no argument returning a number (its name).
    Script(String),
    /// Bonds broken so far: all (`None`) or by mode.
    BondBreaks(Option<crate::core::bond::BreakMode>),
    /// Intact bonds.
    BondCount,
    /// A rigid group's normal stress (normal force / area), Pa, compression positive.
    RigidStress(String),
    /// A rigid group's mean ball centre, component, m.
    RigidPos(String, usize),
    /// A rigid group's velocity, component, m/s.
    RigidVel(String, usize),
    /// The resultant contact force on a rigid group, component, N.
    RigidForce(String, usize),
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn axis_of(s: &str) -> Option<usize> {
    AXES.iter().position(|a| a.eq_ignore_ascii_case(s))
}

impl Quantity {
    /// Parse a quantity as written after `history add`: `time`, `unbalanced`, `ball.pos.z`
    /// (with `id`), `wall.stress` (with `name`), `measure.porosity` (with `name`), or a Rhai
    /// function name.
    pub fn parse(text: &str, id: Option<u32>, name: Option<&str>) -> IoResult<Quantity> {
        let t = text.to_ascii_lowercase();
        let need_id = || {
            id.ok_or_else(|| {
                IoError::Invalid(format!("history quantity '{text}' needs `id N` (the ball)"))
            })
        };
        let need_name = |what: &str| {
            name.map(str::to_string).ok_or_else(|| {
                IoError::Invalid(format!("history quantity '{text}' needs `name {what}`"))
            })
        };
        let parts: Vec<&str> = t.split('.').collect();
        let q = match parts.as_slice() {
            ["time"] => Quantity::Time,
            ["step"] | ["cycle"] => Quantity::Step,
            ["timestep"] | ["dt"] => Quantity::Timestep,
            ["unbalanced"] | ["ratio"] => Quantity::Unbalanced,
            ["produced"] => Quantity::Produced,
            ["ball-count"] | ["balls"] => Quantity::BallCount,
            ["contact-count"] | ["contacts"] => Quantity::ContactCount,
            ["bond-breaks"] => Quantity::BondBreaks(None),
            ["bond-breaks-tension"] => {
                Quantity::BondBreaks(Some(crate::core::bond::BreakMode::Tension))
            }
            ["bond-breaks-shear"] => {
                Quantity::BondBreaks(Some(crate::core::bond::BreakMode::Shear))
            }
            ["bond-count"] | ["bonds"] => Quantity::BondCount,
            ["kinetic-energy"] | ["energy"] => Quantity::KineticEnergy,
            ["contact-force-mean"] | ["mean-force"] => Quantity::MeanContactForce,
            ["contact-force-max"] | ["max-force"] => Quantity::MaxContactForce,
            ["ball", what, ax] if axis_of(ax).is_some() => {
                let k = axis_of(ax).expect("checked");
                match *what {
                    "pos" | "position" => Quantity::BallPos(need_id()?, k),
                    "vel" | "velocity" => Quantity::BallVel(need_id()?, k),
                    "spin" => Quantity::BallSpin(need_id()?, k),
                    _ => return Err(unknown(text)),
                }
            }
            ["ball", "speed"] => Quantity::BallSpeed(need_id()?),
            ["wall", what] => {
                let (w, k) = match what.rsplit_once('-') {
                    Some((w, ax)) if axis_of(ax).is_some() => (w, axis_of(ax)),
                    _ => (*what, None),
                };
                match (w, k) {
                    ("stress", None) => Quantity::WallStress(need_name("W")?),
                    ("position" | "pos", Some(k)) => Quantity::WallPos(need_name("W")?, k),
                    ("velocity" | "vel", Some(k)) => Quantity::WallVel(need_name("W")?, k),
                    ("force", Some(k)) => Quantity::WallForce(need_name("W")?, k),
                    _ => return Err(unknown(text)),
                }
            }
            ["rigid", what] => {
                let (w, k) = match what.rsplit_once('-') {
                    Some((w, ax)) if axis_of(ax).is_some() => (w, axis_of(ax)),
                    _ => (*what, None),
                };
                match (w, k) {
                    ("stress", None) => Quantity::RigidStress(need_name("P")?),
                    ("position" | "pos", Some(k)) => Quantity::RigidPos(need_name("P")?, k),
                    ("velocity" | "vel", Some(k)) => Quantity::RigidVel(need_name("P")?, k),
                    ("force", Some(k)) => Quantity::RigidForce(need_name("P")?, k),
                    _ => return Err(unknown(text)),
                }
            }
            ["measure", what] => Quantity::Measure(need_name("M")?, what.to_string()),
            [f] if is_identifier(text) && !f.is_empty() => Quantity::Script(text.to_string()),
            _ => return Err(unknown(text)),
        };
        Ok(q)
    }

    /// The SI unit, for CSV headers and chart axes (`-`: dimensionless or a count).
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::Time | Quantity::Timestep => "s",
            Quantity::Step
            | Quantity::Unbalanced
            | Quantity::Produced
            | Quantity::BallCount
            | Quantity::ContactCount
            | Quantity::BondBreaks(_)
            | Quantity::BondCount => "-",
            Quantity::KineticEnergy => "J",
            Quantity::MeanContactForce
            | Quantity::MaxContactForce
            | Quantity::WallForce(..)
            | Quantity::RigidForce(..) => "N",
            Quantity::BallPos(..) | Quantity::WallPos(..) | Quantity::RigidPos(..) => "m",
            Quantity::BallVel(..)
            | Quantity::BallSpeed(_)
            | Quantity::WallVel(..)
            | Quantity::RigidVel(..) => "m/s",
            Quantity::BallSpin(..) => "rad/s",
            Quantity::WallStress(_) | Quantity::RigidStress(_) => "Pa",
            Quantity::Measure(_, what) => {
                if what.starts_with("stress") {
                    "Pa"
                } else {
                    "-"
                }
            }
            Quantity::Script(_) => "",
        }
    }

    /// A short description: `ball 5 position z`, `wall top stress`, ...
    pub fn describe(&self) -> String {
        match self {
            Quantity::Time => "time".into(),
            Quantity::Step => "step".into(),
            Quantity::Timestep => "timestep".into(),
            Quantity::Unbalanced => "unbalanced-force ratio".into(),
            Quantity::Produced => "balls produced".into(),
            Quantity::BallCount => "ball count".into(),
            Quantity::ContactCount => "contact count".into(),
            Quantity::KineticEnergy => "kinetic energy".into(),
            Quantity::MeanContactForce => "mean contact force".into(),
            Quantity::MaxContactForce => "largest contact force".into(),
            Quantity::BallPos(id, k) => format!("ball {id} position {}", AXES[*k]),
            Quantity::BallVel(id, k) => format!("ball {id} velocity {}", AXES[*k]),
            Quantity::BallSpin(id, k) => format!("ball {id} spin {}", AXES[*k]),
            Quantity::BallSpeed(id) => format!("ball {id} speed"),
            Quantity::WallPos(w, k) => format!("wall {w} position {}", AXES[*k]),
            Quantity::WallVel(w, k) => format!("wall {w} velocity {}", AXES[*k]),
            Quantity::WallForce(w, k) => format!("wall {w} force {}", AXES[*k]),
            Quantity::WallStress(w) => format!("wall {w} stress"),
            Quantity::Measure(m, what) => format!("measure {m} {what}"),
            Quantity::Script(f) => format!("{f}()"),
            Quantity::BondBreaks(None) => "bonds broken".into(),
            Quantity::BondBreaks(Some(m)) => format!("bonds broken in {}", m.name()),
            Quantity::BondCount => "intact bonds".into(),
            Quantity::RigidStress(g) => format!("rigid group {g} stress"),
            Quantity::RigidPos(g, k) => format!("rigid group {g} position {}", AXES[*k]),
            Quantity::RigidVel(g, k) => format!("rigid group {g} velocity {}", AXES[*k]),
            Quantity::RigidForce(g, k) => format!("rigid group {g} force {}", AXES[*k]),
        }
    }

    /// Check the quantity against the model now (the ball or wall exists), so that `history
    /// add` fails at once rather than while cycling.
    pub fn check(&self, world: &World) -> IoResult<()> {
        match self.eval_core(world) {
            Some(Err(e)) => Err(e),
            _ => Ok(()),
        }
    }

    /// The value from the core, or `None` for quantities another layer answers.
    pub fn eval_core(&self, w: &World) -> Option<IoResult<Real>> {
        let ball = |id: u32| {
            w.balls()
                .index(id)
                .ok_or_else(|| IoError::Invalid(format!("history: ball {id} does not exist")))
        };
        let wall = |name: &str| {
            w.wall_index(name)
                .ok_or_else(|| IoError::Invalid(format!("history: no wall named '{name}'")))
        };
        let rigid = |name: &str| {
            w.rigid_index(name).ok_or_else(|| {
                IoError::Invalid(format!(
                    "history: no rigid group named '{name}' (see `ball servo`)"
                ))
            })
        };
        let v = match self {
            Quantity::Time => Ok(w.time()),
            Quantity::Step => Ok(w.step_count() as Real),
            Quantity::Timestep => Ok(w.dt()),
            Quantity::Unbalanced => Ok(w.unbalanced_ratio()),
            Quantity::Produced => Ok(w.produced() as Real),
            Quantity::BallCount => Ok(w.balls().len() as Real),
            Quantity::ContactCount => Ok(w.stats().contacts as Real),
            Quantity::BondBreaks(None) => Ok(w.bond_breaks() as Real),
            Quantity::BondBreaks(Some(m)) => {
                let k = if *m == crate::core::bond::BreakMode::Tension {
                    0
                } else {
                    1
                };
                Ok(w.bonds().broken_count.iter().map(|c| c[k]).sum::<u64>() as Real)
            }
            Quantity::BondCount => Ok(w.bonds().intact_count() as Real),
            Quantity::KineticEnergy => Ok(w.kinetic_energy()),
            Quantity::MeanContactForce => Ok(w.stats().mean_contact_force),
            Quantity::MaxContactForce => Ok(w.stats().max_contact_force),
            Quantity::BallPos(id, k) => ball(*id).map(|i| w.balls().pos[i][*k]),
            Quantity::BallVel(id, k) => ball(*id).map(|i| w.balls().vel[i][*k]),
            Quantity::BallSpin(id, k) => ball(*id).map(|i| w.balls().spin[i][*k]),
            Quantity::BallSpeed(id) => ball(*id).map(|i| w.balls().vel[i].norm()),
            Quantity::WallPos(n, k) => wall(n).map(|i| w.walls()[i].point[*k]),
            Quantity::WallVel(n, k) => wall(n).map(|i| w.walls()[i].vel[*k]),
            Quantity::WallForce(n, k) => wall(n).map(|i| w.walls()[i].force[*k]),
            // NaN where the wall has no loaded area (an infinite plane in an unbounded domain).
            Quantity::WallStress(n) => wall(n).map(|i| w.wall_stress(i).unwrap_or(Real::NAN)),
            Quantity::Measure(name, what) => measure_value(w, name, what),
            // NaN where the group has no area (a force target given without one).
            Quantity::RigidStress(n) => {
                rigid(n).map(|k| w.rigid()[k].stress().unwrap_or(Real::NAN))
            }
            Quantity::RigidPos(n, k) => rigid(n).map(|g| w.rigid_position(g)[*k]),
            Quantity::RigidVel(n, k) => rigid(n).map(|g| w.rigid()[g].vel[*k]),
            Quantity::RigidForce(n, k) => rigid(n).map(|g| w.rigid()[g].force[*k]),
            Quantity::Script(_) => return None,
        };
        Some(v)
    }
}

/// A value of a named measurement region: porosity, coordination, stress-xx..zz|xy|xz|yz,
/// stress-mean (Pa, compression positive).
fn measure_value(w: &World, name: &str, what: &str) -> IoResult<Real> {
    w.measure_quantity(name, what)
        .map_err(|e| IoError::Invalid(format!("history: {e}")))
}

fn unknown(text: &str) -> IoError {
    IoError::Invalid(format!(
        "unknown history quantity '{text}' (expected time, step, unbalanced, produced, ball-count, \
         ball.pos.x|y|z, ball.vel.x|y|z, wall.stress, wall.position-x|y|z, wall.force-x|y|z, \
         rigid.stress, rigid.position-x|y|z, rigid.velocity-x|y|z, rigid.force-x|y|z, \
         measure.porosity|coordination|stress-xx..., or a Rhai function name)"
    ))
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

/// One recorded series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Name (unique, case-insensitive).
    pub name: String,
    /// What it records.
    pub quantity: Quantity,
    /// Steps between samples.
    pub every: u64,
    /// Unit override (Rhai functions have none of their own).
    pub unit: Option<String>,
    /// Step of each sample.
    pub steps: Vec<u64>,
    /// Model time of each sample, s.
    pub times: Vec<Real>,
    /// Values.
    pub values: Vec<Real>,
}

impl History {
    /// The unit of the values.
    pub fn unit(&self) -> &str {
        self.unit.as_deref().unwrap_or_else(|| self.quantity.unit())
    }

    /// `name [unit]`, for headers and legends.
    pub fn label(&self) -> String {
        match self.unit() {
            "" | "-" => self.name.clone(),
            u => format!("{} [{u}]", self.name),
        }
    }
}

/// Every history of a session.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Histories {
    /// In creation order.
    pub list: Vec<History>,
}

impl Histories {
    /// Add a history and take its first sample now. The name must be new.
    pub fn add(
        &mut self,
        name: &str,
        quantity: Quantity,
        every: u64,
        world: &World,
        resolve: &mut dyn FnMut(&Quantity) -> Option<IoResult<Real>>,
    ) -> IoResult<()> {
        if name.is_empty() {
            return Err(IoError::Invalid("a history needs a name".into()));
        }
        if self.get(name).is_some() {
            return Err(IoError::Invalid(format!(
                "a history named '{name}' exists already"
            )));
        }
        if every == 0 {
            return Err(IoError::Invalid(
                "history: `every` must be at least 1".into(),
            ));
        }
        quantity.check(world)?;
        let mut h = History {
            name: name.to_string(),
            quantity,
            every,
            unit: None,
            steps: vec![],
            times: vec![],
            values: vec![],
        };
        let v = eval(&h.quantity, world, resolve)?;
        h.steps.push(world.step_count());
        h.times.push(world.time());
        h.values.push(v);
        self.list.push(h);
        Ok(())
    }

    /// Check restored histories: names unique, `every` at least 1, axes 0..3, one step, time
    /// and value per sample. `Err` says what is wrong.
    pub fn check(&self) -> Result<(), StateError> {
        for (k, h) in self.list.iter().enumerate() {
            let axis = match &h.quantity {
                Quantity::BallPos(_, a) | Quantity::BallVel(_, a) | Quantity::BallSpin(_, a) => *a,
                Quantity::WallPos(_, a) | Quantity::WallVel(_, a) | Quantity::WallForce(_, a) => *a,
                Quantity::RigidPos(_, a)
                | Quantity::RigidVel(_, a)
                | Quantity::RigidForce(_, a) => *a,
                _ => 0,
            };
            let dup = self.list[..k]
                .iter()
                .any(|o| o.name.eq_ignore_ascii_case(&h.name));
            if h.name.is_empty()
                || dup
                || h.every == 0
                || axis >= 3
                || h.steps.len() != h.values.len()
                || h.times.len() != h.values.len()
            {
                return Err(StateError::History(h.name.clone()));
            }
        }
        Ok(())
    }

    /// A history by name (case-insensitive).
    pub fn get(&self, name: &str) -> Option<&History> {
        self.list.iter().find(|h| h.name.eq_ignore_ascii_case(name))
    }

    /// Remove a history; false when there was none of that name.
    pub fn remove(&mut self, name: &str) -> bool {
        let n = self.list.len();
        self.list.retain(|h| !h.name.eq_ignore_ascii_case(name));
        self.list.len() != n
    }

    /// The Rhai functions of the histories due at `step` (the caller evaluates them before
    /// [`Histories::sample`], with no borrow of the model held).
    pub fn scripts_due(&self, step: u64) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for h in &self.list {
            if let Quantity::Script(f) = &h.quantity {
                if step.is_multiple_of(h.every) && h.steps.last() != Some(&step) && !out.contains(f)
                {
                    out.push(f.clone());
                }
            }
        }
        out
    }

    /// True when some history samples at the world's current step.
    pub fn due(&self, step: u64) -> bool {
        self.list
            .iter()
            .any(|h| step.is_multiple_of(h.every) && h.steps.last() != Some(&step))
    }

    /// Record every history due at the world's current step (call after each step). All
    /// values are evaluated before any is stored, so an error records nothing.
    pub fn sample(
        &mut self,
        world: &World,
        resolve: &mut dyn FnMut(&Quantity) -> Option<IoResult<Real>>,
    ) -> IoResult<()> {
        let step = world.step_count();
        if !self.due(step) {
            return Ok(());
        }
        let mut vals = Vec::new();
        for (k, h) in self.list.iter().enumerate() {
            if step.is_multiple_of(h.every) && h.steps.last() != Some(&step) {
                let v = eval(&h.quantity, world, resolve)
                    .map_err(|e| IoError::Invalid(format!("history '{}': {e}", h.name)))?;
                vals.push((k, v));
            }
        }
        for (k, v) in vals {
            let h = &mut self.list[k];
            h.steps.push(step);
            h.times.push(world.time());
            h.values.push(v);
        }
        Ok(())
    }

    /// CSV text: `step,time [s],NAME [unit],...`, one row per step at which any of the chosen
    /// histories (all when `names` is empty) has a sample; blank where one has none.
    pub fn to_csv(&self, names: &[&str]) -> IoResult<String> {
        let chosen = self.choose(names)?;
        let mut steps: Vec<(u64, Real)> = Vec::new();
        for h in &chosen {
            steps.extend(h.steps.iter().copied().zip(h.times.iter().copied()));
        }
        steps.sort_by_key(|s| s.0);
        steps.dedup_by_key(|s| s.0);
        let mut out = String::from("step,time [s]");
        for h in &chosen {
            out.push(',');
            out.push_str(&csv_field(&h.label()));
        }
        out.push('\n');
        let mut cursor = vec![0usize; chosen.len()];
        for (step, time) in steps {
            let _ = write!(out, "{step},{:e}", Shown(time));
            for (k, h) in chosen.iter().enumerate() {
                out.push(',');
                if cursor[k] < h.steps.len() && h.steps[cursor[k]] == step {
                    let _ = write!(out, "{:e}", Shown(h.values[cursor[k]]));
                    cursor[k] += 1;
                }
            }
            out.push('\n');
        }
        Ok(out)
    }

    /// Write [`Histories::to_csv`] to `path` (atomically).
    pub fn export_csv(&self, path: &Path, names: &[&str]) -> IoResult<()> {
        let text = self.to_csv(names)?;
        super::write_atomic(path, text.as_bytes())
    }

    /// The histories named (all when empty), or an error naming the unknown one.
    pub fn choose(&self, names: &[&str]) -> IoResult<Vec<&History>> {
        if names.is_empty() {
            return Ok(self.list.iter().collect());
        }
        names
            .iter()
            .map(|n| {
                self.get(n).ok_or_else(|| {
                    let known: Vec<&str> = self.list.iter().map(|h| h.name.as_str()).collect();
                    IoError::Invalid(if known.is_empty() {
                        format!(
                            "no history named '{n}' (there are none: `history add` records one)"
                        )
                    } else {
                        format!("no history named '{n}' (known: {})", known.join(", "))
                    })
                })
            })
            .collect()
    }

    /// One line per history: name, quantity, every, samples, last value.
    pub fn list_text(&self) -> String {
        if self.list.is_empty() {
            return "no histories\n".into();
        }
        let mut s = String::new();
        for h in &self.list {
            let last = h
                .values
                .last()
                .map(|v| format!("{v:.6e}"))
                .unwrap_or_else(|| "-".into());
            let _ = writeln!(
                s,
                "{:<16} {:<28} every {:<6} {:>7} samples, last {} {}",
                h.name,
                h.quantity.describe(),
                h.every,
                h.values.len(),
                last,
                h.unit()
            );
        }
        s
    }
}

fn eval(
    q: &Quantity,
    world: &World,
    resolve: &mut dyn FnMut(&Quantity) -> Option<IoResult<Real>>,
) -> IoResult<Real> {
    match q.eval_core(world) {
        Some(v) => v,
        None => resolve(q).unwrap_or_else(|| {
            Err(IoError::Invalid(format!(
                "history quantity {} cannot be evaluated here",
                q.describe()
            )))
        }),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
