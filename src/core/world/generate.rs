//! Ball generation in the model: random packs, radius expansion, relaxation (see [`crate::core::generate`] for the specs).

use super::World;
use crate::core::error::{positive, CoreError, CoreResult};
use crate::core::generate::*;
use crate::core::math::{Real, Vec3, PI};

fn resolve_box(world: &World, bounds: Option<(Vec3, Vec3)>) -> CoreResult<(Vec3, Vec3)> {
    let (lo, hi) = match bounds {
        Some(b) => b,
        None => {
            if !world.domain.bounded {
                return Err(CoreError::State(
                    "no box given and no model domain set: give `box xl xu yl yu zl zu`".into(),
                ));
            }
            (world.domain.lo, world.domain.hi)
        }
    };
    for k in 0..3 {
        if !(lo[k].is_finite() && hi[k].is_finite()) {
            return Err(CoreError::invalid("box", "bounds must be finite"));
        }
        if hi[k] <= lo[k] {
            return Err(CoreError::invalid(
                "box",
                format!(
                    "upper bound {} must exceed lower bound {} on axis {}",
                    hi[k],
                    lo[k],
                    ["x", "y", "z"][k]
                ),
            ));
        }
    }
    Ok((lo, hi))
}

fn placement(world: &World, lo: Vec3, hi: Vec3) -> Placement {
    let d = &world.domain;
    let mut wrap = [false; 3];
    for (k, w) in wrap.iter_mut().enumerate() {
        let tol = 1e-9 * d.length(k).abs().max(1e-300);
        *w = d.periodic(k) && (lo[k] - d.lo[k]).abs() <= tol && (hi[k] - d.hi[k]).abs() <= tol;
    }
    Placement { lo, hi, wrap }
}

fn check_group_density(world: &World, group: u16, density: Real) -> CoreResult<()> {
    positive("density", density)?;
    if group as usize >= world.groups.len() {
        return Err(CoreError::NotFound {
            kind: "group",
            name: group.to_string(),
        });
    }
    Ok(())
}

impl World {
    /// `ball generate`: up to `number` random non-overlapping balls fully inside the box (on a
    /// periodic axis that the box spans, anywhere, with overlaps tested across the boundary),
    /// not overlapping existing balls either. Each ball's radius is drawn first (all radii, in
    /// order); then positions are drawn for it until it fits, at most `tries` attempts in all.
    /// The overlap test uses a cell grid, so the cost is O(N). Fewer balls than asked is not an
    /// error: see [`GenerateReport::short`]. On an error nothing has changed.
    pub fn generate(&mut self, spec: &GenerateSpec) -> CoreResult<GenerateReport> {
        self.generate_observed(spec, &mut |_| {})
    }

    /// [`World::generate`], calling `placed(count)` after each ball is placed (for a progress
    /// display; the callback sees nothing of the model).
    pub fn generate_observed(
        &mut self,
        spec: &GenerateSpec,
        placed_so_far: &mut dyn FnMut(usize),
    ) -> CoreResult<GenerateReport> {
        self.in_group(spec.group.as_deref(), spec.seed, |w, group| {
            w.generate_in(spec, group, placed_so_far)
        })
    }

    fn generate_in(
        &mut self,
        spec: &GenerateSpec,
        group: u16,
        placed_so_far: &mut dyn FnMut(usize),
    ) -> CoreResult<GenerateReport> {
        if spec.number == 0 {
            return Err(CoreError::invalid("number", "expected at least 1 ball"));
        }
        if spec.number > 50_000_000 {
            return Err(CoreError::invalid(
                "number",
                format!(
                    "{} balls is more than ballast supports (50,000,000)",
                    spec.number
                ),
            ));
        }
        spec.radius.validate()?;
        check_group_density(self, group, spec.density)?;
        let (lo, hi) = resolve_box(self, spec.bounds)?;
        let pl = placement(self, lo, hi);
        check_fits(&pl, spec.radius.min_radius())?;
        let tries = match spec.tries {
            Some(0) => return Err(CoreError::invalid("tries", "expected at least 1")),
            Some(t) => t,
            None => default_tries(spec.number),
        };

        // Refused before anything changes (the generator's state included) when the balls
        // cannot fit in memory; the big arrays are reserved fallibly.
        let what = format!("generating {} balls", spec.number);
        crate::core::budget::check_balls(&what, spec.number as u64)?;
        let n_old = self.balls.len();
        let oom = |e| crate::core::budget::reserve_error(&what, e);
        let mut radii: Vec<Real> = Vec::new();
        let mut pos: Vec<Vec3> = Vec::new();
        let mut rad: Vec<Real> = Vec::new();
        radii.try_reserve_exact(spec.number).map_err(oom)?;
        pos.try_reserve_exact(n_old + spec.number).map_err(oom)?;
        rad.try_reserve_exact(n_old + spec.number).map_err(oom)?;
        radii.extend((0..spec.number).map(|_| spec.radius.sample(&mut self.rng)));
        let r_new = radii.iter().cloned().fold(0.0, Real::max);
        let r_old = self.balls.radius.iter().cloned().fold(0.0, Real::max);
        let reach = r_new + r_new.max(r_old);
        let mut grid = CellGrid::new(&self.domain, lo, hi, reach, n_old + spec.number);
        for i in 0..n_old {
            grid.insert(i, &self.balls.pos[i]);
            pos.push(self.balls.pos[i]);
            rad.push(self.balls.radius[i]);
        }
        let periodic = self.domain.periodic_lengths();
        let any_periodic = periodic.iter().any(|p| p.is_some());
        let mut attempts = 0u64;
        let mut placed = 0usize;
        'balls: for &r in &radii {
            if check_fits(&pl, r).is_err() {
                continue;
            }
            // Old balls bigger than the new ones are caught: the grid reach covers r + r_old.
            while attempts < tries {
                attempts += 1;
                let p = draw_position(&mut self.rng, &pl, r);
                let mut free = true;
                grid.for_each_near(&p, |j| {
                    let d = if any_periodic {
                        self.domain.separation(&p, &pos[j], &periodic)
                    } else {
                        p - pos[j]
                    };
                    let s = r + rad[j];
                    if d.norm_squared() < s * s {
                        free = false;
                    }
                    free
                });
                if free {
                    grid.insert(pos.len(), &p);
                    pos.push(p);
                    rad.push(r);
                    placed += 1;
                    placed_so_far(placed);
                    continue 'balls;
                }
            }
            break;
        }
        let first = self.balls.next_id();
        self.balls.try_reserve_exact(placed).map_err(oom)?;
        for i in n_old..pos.len() {
            self.add_ball(pos[i], rad[i], spec.density, group)?;
        }
        let porosity =
            super::measure::porosity(self, &crate::core::measure::Region::Box { lo, hi });
        Ok(GenerateReport {
            requested: spec.number,
            placed,
            attempts,
            tries,
            ids: first..self.balls.next_id(),
            porosity,
        })
    }

    /// `ball distribute`: balls at uniform random positions, overlaps allowed, until the
    /// porosity counted without overlaps (1 − Σ V_ball / V_box) reaches the target (the last
    /// ball is kept when that brings the count closer), then [`World::relax`].
    /// A failed distribute drops the group it created only when no ball joined it (a
    /// refused relaxation step keeps the balls placed so far).
    pub fn distribute(&mut self, spec: &DistributeSpec) -> CoreResult<DistributeReport> {
        self.in_group(spec.group.as_deref(), spec.seed, |w, group| {
            w.distribute_in(spec, group)
        })
    }

    fn distribute_in(&mut self, spec: &DistributeSpec, group: u16) -> CoreResult<DistributeReport> {
        check_porosity(spec.porosity)?;
        spec.radius.validate()?;
        check_group_density(self, group, spec.density)?;
        let (lo, hi) = resolve_box(self, spec.bounds)?;
        let pl = placement(self, lo, hi);
        check_fits(&pl, spec.radius.min_radius())?;
        if let Some(r) = &spec.relax {
            check_relax(r)?;
        }
        let v_box = (hi - lo).product();
        let target = (1.0 - spec.porosity) * v_box;
        let mean_v = 4.0 / 3.0 * PI * spec.radius.mean().powi(3);
        if target / mean_v > 50_000_000.0 {
            return Err(CoreError::invalid(
                "porosity",
                "the box would need more than 50,000,000 balls",
            ));
        }
        // At most this many balls (E[r^3] >= mean^3): refused up front when they cannot fit.
        let most = (target / mean_v).ceil() as usize;
        let what = format!("distributing up to {most} balls");
        crate::core::budget::check_balls(&what, most as u64)?;
        let oom = |e| crate::core::budget::reserve_error(&what, e);
        let mut radii = Vec::new();
        radii.try_reserve_exact(most).map_err(oom)?;
        let mut solid = 0.0;
        while solid < target {
            let r = spec.radius.sample(&mut self.rng);
            if check_fits(&pl, r).is_err() {
                continue;
            }
            let v = 4.0 / 3.0 * PI * r * r * r;
            if solid + v > target && (solid + v - target) > (target - solid) {
                break;
            }
            solid += v;
            radii.push(r);
        }
        let first = self.balls.next_id();
        self.balls.try_reserve_exact(radii.len()).map_err(oom)?;
        let positions: Vec<Vec3> = radii
            .iter()
            .map(|&r| draw_position(&mut self.rng, &pl, r))
            .collect();
        for (p, &r) in positions.iter().zip(&radii) {
            self.add_ball(*p, r, spec.density, group)?;
        }
        let ids = first..self.balls.next_id();
        let relax = match &spec.relax {
            Some(r) => Some(self.relax(r)?),
            None => None,
        };
        let porosity =
            super::measure::porosity(self, &crate::core::measure::Region::Box { lo, hi });
        Ok(DistributeReport {
            placed: radii.len(),
            ids,
            nominal_porosity: 1.0 - solid / v_box,
            porosity,
            relax,
        })
    }

    /// Relax the model: steps with local damping at least `spec.damp` (each ball's own damping
    /// is restored afterwards) and FIRE mixing or velocities zeroed every `spec.calm` steps,
    /// until the mean relative overlap of ball–ball contacts is below `spec.overlap` or
    /// `spec.max_steps`. Velocities are zeroed at the end.
    pub fn relax(&mut self, spec: &RelaxSpec) -> CoreResult<RelaxReport> {
        check_relax(spec)?;
        // Saved by id: balls may be deleted at destroy faces while relaxing.
        let saved: Vec<(u32, Real)> = self
            .balls
            .id
            .iter()
            .copied()
            .zip(self.balls.damp.iter().copied())
            .collect();
        for d in self.balls.damp.iter_mut() {
            *d = d.max(spec.damp);
        }
        let result = self.relax_inner(spec);
        self.calm();
        for (id, d) in saved {
            if let Some(i) = self.balls.index(id) {
                self.balls.damp[i] = d;
            }
        }
        result
    }

    fn relax_inner(&mut self, spec: &RelaxSpec) -> CoreResult<RelaxReport> {
        let check_every = 50u64;
        let mut steps = 0u64;
        let mut fire = Fire::new();
        let (mut mean, mut max) = overlap_stats(self)?;
        if mean <= spec.overlap {
            return Ok(RelaxReport {
                steps,
                overlap: mean,
                max_overlap: max,
                converged: true,
            });
        }
        while steps < spec.max_steps {
            self.step()?;
            steps += 1;
            if spec.fire {
                fire.mix(self);
            } else if spec.calm > 0 && steps.is_multiple_of(spec.calm) {
                self.calm();
            }
            if steps.is_multiple_of(check_every) || steps == spec.max_steps {
                (mean, max) = overlap_stats(self)?;
                if mean <= spec.overlap {
                    return Ok(RelaxReport {
                        steps,
                        overlap: mean,
                        max_overlap: max,
                        converged: true,
                    });
                }
            }
        }
        Ok(RelaxReport {
            steps,
            overlap: mean,
            max_overlap: max,
            converged: false,
        })
    }

    /// Zero every ball's velocity and spin (PFC's `calm`).
    pub fn calm(&mut self) {
        for v in self.balls.vel.iter_mut() {
            *v = Vec3::zeros();
        }
        for w in self.balls.spin.iter_mut() {
            *w = Vec3::zeros();
        }
    }

    /// `ball expand`: scale the radii of the balls whose centre is in the box by
    /// m = ((1 − P)/(1 − n))^(1/3) (n the porosity measured in the box, overlaps subtracted),
    /// at most `max_growth` per increment, relaxing after each, until |n − P| ≤ tolerance / 2
    /// (or `max_rounds`). Radii change at constant density. On an error nothing has changed.
    pub fn expand(&mut self, spec: &ExpandSpec) -> CoreResult<ExpandReport> {
        self.expand_observed(spec, &mut |_, _, _| {})
    }

    /// [`World::expand`], calling `round(rounds, relaxation steps, porosity)` after each
    /// increment (for a progress display).
    pub fn expand_observed(
        &mut self,
        spec: &ExpandSpec,
        round: &mut dyn FnMut(usize, u64, Real),
    ) -> CoreResult<ExpandReport> {
        // Rounds of growth and relaxation: a failure in a later one must not keep the earlier.
        self.all_or_nothing(|w| w.expand_rounds(spec, round))
    }

    fn expand_rounds(
        &mut self,
        spec: &ExpandSpec,
        round: &mut dyn FnMut(usize, u64, Real),
    ) -> CoreResult<ExpandReport> {
        check_porosity(spec.porosity)?;
        positive("tolerance", spec.tolerance)?;
        positive("growth", spec.max_growth)?;
        let (lo, hi) = resolve_box(self, spec.bounds)?;
        let region = crate::core::measure::Region::Box { lo, hi };
        let members: Vec<usize> = (0..self.balls.len())
            .filter(|&i| {
                region.contains(&crate::core::measure::wrap_point(
                    &self.domain,
                    &self.balls.pos[i],
                ))
            })
            .collect();
        if members.is_empty() {
            return Err(CoreError::State(
                "no ball has its centre in the box: nothing to expand".into(),
            ));
        }
        let relax = RelaxSpec {
            max_steps: spec.relax_steps,
            overlap: 0.0,
            calm: spec.calm,
            damp: 0.7,
            fire: false,
        };
        let n0 = super::measure::porosity(self, &region);
        let mut n = n0;
        let mut factor = 1.0;
        let mut rounds = 0;
        let mut steps = 0;
        let target = spec.porosity;
        while rounds < spec.max_rounds {
            if (n - target).abs() <= 0.5 * spec.tolerance {
                break;
            }
            let g = spec.max_growth;
            let m = ((1.0 - target) / (1.0 - n))
                .cbrt()
                .clamp(1.0 / (1.0 + g), 1.0 + g);
            for &i in &members {
                let r = self.balls.radius[i] * m;
                self.set_radius(i, r)?;
            }
            self.invalidate_tables();
            factor *= m;
            rounds += 1;
            if spec.relax_steps > 0 {
                steps += self.relax(&relax)?.steps;
            }
            n = super::measure::porosity(self, &region);
            round(rounds as usize, steps, n);
        }
        Ok(ExpandReport {
            porosity_start: n0,
            porosity: n,
            factor,
            rounds,
            steps,
            converged: (n - target).abs() <= spec.tolerance,
        })
    }
}

/// FIRE velocity mixing (Bitzek et al. 2006, Phys. Rev. Lett. 97, 170201) on top of the
/// model's own steps (the timestep is left alone): while the power P = Σ f·v is positive the
/// velocities are steered towards the forces, v ← (1−a) v + a |v| f/|f|, with `a` decaying
/// after 5 good steps; when P ≤ 0 all velocities are zeroed and `a` is reset.
struct Fire {
    a: Real,
    good: u32,
}

/// Mean and largest ball–ball overlap relative to the smaller radius of the pair.
fn overlap_stats(w: &mut World) -> CoreResult<(Real, Real)> {
    w.ensure_neighbors()?;
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for c in w.contacts() {
        if let super::Other::Ball(j) = c.other {
            let rel = c.overlap / w.balls.radius[c.ball1].min(w.balls.radius[j]);
            sum += rel;
            max = max.max(rel);
            n += 1;
        }
    }
    Ok((if n > 0 { sum / n as Real } else { 0.0 }, max))
}

impl Fire {
    fn new() -> Fire {
        Fire { a: 0.1, good: 0 }
    }

    fn mix(&mut self, w: &mut World) {
        use crate::core::balls::fix;
        let b = &mut w.balls;
        let (mut p, mut f2, mut v2) = (0.0, 0.0, 0.0);
        for i in 0..b.len() {
            if b.fixity[i] & fix::VEL != 0 {
                continue;
            }
            p += b.force[i].dot(&b.vel[i]);
            f2 += b.force[i].norm_squared();
            v2 += b.vel[i].norm_squared();
        }
        if p > 0.0 && f2 > 0.0 {
            let scale = self.a * (v2 / f2).sqrt();
            for i in 0..b.len() {
                if b.fixity[i] & fix::VEL != 0 {
                    continue;
                }
                b.vel[i] = b.vel[i] * (1.0 - self.a) + b.force[i] * scale;
            }
            self.good += 1;
            if self.good > 5 {
                self.a *= 0.99;
            }
        } else {
            for i in 0..b.len() {
                if b.fixity[i] & fix::VEL == 0 {
                    b.vel[i] = Vec3::zeros();
                }
                if b.fixity[i] & fix::SPIN == 0 {
                    b.spin[i] = Vec3::zeros();
                }
            }
            self.a = 0.1;
            self.good = 0;
        }
    }
}
