//! Rigid groups of balls under a servo (see [`crate::core::rigid`]).

use super::World;
use crate::core::balls::fix;
use crate::core::error::{CoreError, CoreResult};
use crate::core::math::{finite, Real, Vec3};
use crate::core::rigid::*;
use crate::core::walls::Servo;

impl World {
    /// Index of the rigid group named `name` (case-insensitive).
    pub fn rigid_index(&self, name: &str) -> Option<usize> {
        self.rigid
            .iter()
            .position(|g| g.name.eq_ignore_ascii_case(name))
    }

    /// Create or change the rigid group `name` under a servo. A new group needs its balls, a
    /// direction and a target (and an area for a stress target). Its balls become fixed in
    /// every component, at rest. Nothing changes on error.
    pub fn set_rigid_servo(&mut self, name: &str, spec: RigidServoSpec) -> CoreResult<()> {
        let existing = self.rigid_index(name);
        let old = existing.map(|k| self.rigid[k].clone());
        let missing =
            |what: &str| CoreError::State(format!("a new rigid group '{name}' needs {what}"));
        if name.is_empty() {
            return Err(CoreError::invalid("name", "must not be empty"));
        }
        let members =
            match &spec.balls {
                Some(sel) => {
                    let mut ids = Vec::with_capacity(sel.len());
                    for &i in sel {
                        self.check_index(i)?;
                        let id = self.balls.id[i];
                        if self.clumps.clump_of_ball(id).is_some() {
                            return Err(CoreError::State(format!(
                                "ball {id} belongs to a clump: a rigid group takes single balls"
                            )));
                        }
                        if let Some((_, g)) = self.rigid.iter().enumerate().find(|(k, g)| {
                            Some(*k) != existing && g.members.binary_search(&id).is_ok()
                        }) {
                            return Err(CoreError::State(format!(
                                "ball {id} already belongs to the rigid group '{}'",
                                g.name
                            )));
                        }
                        ids.push(id);
                    }
                    ids.sort_unstable();
                    ids.dedup();
                    if ids.is_empty() {
                        return Err(CoreError::State(format!(
                            "rigid group '{name}': the selection holds no ball"
                        )));
                    }
                    ids
                }
                None => match &old {
                    Some(g) => g.members.clone(),
                    None => return Err(missing("its balls (a range)")),
                },
            };
        let direction = match (spec.direction, &old) {
            (Some(d), _) => {
                let n = d.norm();
                if !(finite(&d) && n > 0.0) {
                    return Err(CoreError::invalid(
                        "direction",
                        "expected a non-zero, finite vector",
                    ));
                }
                d / n
            }
            (None, Some(g)) => g.direction,
            (None, None) => return Err(missing("a direction")),
        };
        let target = match (spec.target, &old) {
            (Some(t), _) => t,
            (None, Some(g)) => g.servo.target,
            (None, None) => return Err(missing("a target stress or force")),
        };
        let group = RigidGroup {
            name: old.as_ref().map_or(name.to_string(), |g| g.name.clone()),
            members,
            direction,
            area: spec.area.or(old.as_ref().and_then(|g| g.area)),
            servo: Servo {
                target,
                gain: spec
                    .gain
                    .or(old.as_ref().map(|g| g.servo.gain))
                    .unwrap_or(0.5),
                velocity_max: spec
                    .velocity_max
                    .or(old.as_ref().map(|g| g.servo.velocity_max))
                    .unwrap_or(0.1),
            },
            vel: old.as_ref().map_or(Vec3::zeros(), |g| g.vel),
            force: old.as_ref().map_or(Vec3::zeros(), |g| g.force),
            stiffness_sum: old.as_ref().map_or(0.0, |g| g.stiffness_sum),
        };
        group.check()?;
        // Balls that leave the group stop where they are (still fixed).
        if let Some(g) = &old {
            for &id in &g.members {
                if let Some(i) = self.balls.index(id) {
                    if group.members.binary_search(&id).is_err() {
                        self.balls.vel[i] = Vec3::zeros();
                    }
                }
            }
        }
        for &id in &group.members {
            if let Some(i) = self.balls.index(id) {
                self.set_fixity(i, fix::ALL);
                self.balls.vel[i] = group.vel;
                self.balls.spin[i] = Vec3::zeros();
            }
        }
        match existing {
            Some(k) => self.rigid[k] = group,
            None => self.rigid.push(group),
        }
        Ok(())
    }

    /// Stop the servo of rigid group `name` and dissolve it: its balls stay fixed, at rest.
    pub fn clear_rigid_servo(&mut self, name: &str) -> CoreResult<()> {
        let k = self.rigid_index(name).ok_or_else(|| CoreError::NotFound {
            kind: "rigid group",
            name: name.to_string(),
        })?;
        let g = self.rigid.remove(k);
        for id in g.members {
            if let Some(i) = self.balls.index(id) {
                self.balls.vel[i] = Vec3::zeros();
            }
        }
        Ok(())
    }

    /// Mean centre of the live balls of rigid group `k`, m (NaN when none is left).
    pub fn rigid_position(&self, k: usize) -> Vec3 {
        let mut sum = Vec3::zeros();
        let mut n = 0usize;
        for &id in &self.rigid[k].members {
            if let Some(i) = self.balls.index(id) {
                sum += self.balls.pos[i];
                n += 1;
            }
        }
        if n == 0 {
            Vec3::repeat(Real::NAN)
        } else {
            sum / n as Real
        }
    }

    /// Per-ball rigid group plus one (0: none) for the force pass, rebuilt every step (ids
    /// map to indices that change when balls are deleted). A ball freed since it joined (no
    /// longer fixed in every component) is left out. Empty without rigid groups.
    pub(crate) fn rigid_map(&self, out: &mut Vec<u32>) {
        out.clear();
        if self.rigid.is_empty() {
            return;
        }
        out.resize(self.balls.len(), 0);
        for (k, g) in self.rigid.iter().enumerate() {
            for &id in &g.members {
                if let Some(i) = self.balls.index(id) {
                    if self.balls.fixity[i] == fix::ALL {
                        out[i] = k as u32 + 1;
                    }
                }
            }
        }
    }

    /// After a force pass: record each group's resultant and set its velocity from the servo
    /// law along its direction (a velocity across it stays zero: the group only translates
    /// along `direction`), on the group and each of its balls.
    pub(crate) fn rigid_servo_control(&mut self, force: &[Vec3], stiffness: &[Real]) {
        let dt = self.dt;
        for (k, g) in self.rigid.iter_mut().enumerate() {
            g.force = force.get(k).copied().unwrap_or_else(Vec3::zeros);
            g.stiffness_sum = stiffness.get(k).copied().unwrap_or(0.0);
            let (measured, area) = g.reading();
            let speed = g.servo.speed(measured, area, g.stiffness_sum, dt);
            g.vel = g.direction * speed;
            for &id in &g.members {
                if let Some(i) = self.balls.index(id) {
                    if self.balls.fixity[i] == fix::ALL {
                        self.balls.vel[i] = g.vel;
                    }
                }
            }
        }
    }

    /// Check restored rigid groups: valid values, unique names, existing balls fixed in every
    /// component, no ball in two groups.
    pub(crate) fn check_rigid(&self) -> Result<(), String> {
        let mut seen = std::collections::HashSet::new();
        for (k, g) in self.rigid.iter().enumerate() {
            let at = |e: String| format!("rigid group '{}': {e}", g.name);
            if g.name.is_empty()
                || self.rigid[..k]
                    .iter()
                    .any(|o| o.name.eq_ignore_ascii_case(&g.name))
            {
                return Err(format!("rigid group '{}' unnamed or named twice", g.name));
            }
            g.check().map_err(|e| at(e.to_string()))?;
            if !(finite(&g.vel) && finite(&g.force) && g.stiffness_sum >= 0.0) {
                return Err(at("velocity, force or stiffness not finite".into()));
            }
            if g.members.windows(2).any(|w| w[0] >= w[1]) {
                return Err(at("ball ids not ascending".into()));
            }
            for &id in &g.members {
                if !seen.insert(id) {
                    return Err(at(format!("ball {id} in two rigid groups")));
                }
            }
        }
        Ok(())
    }
}
