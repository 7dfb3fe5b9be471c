//! Measurements of the model: porosity, coordination, stress and contact force statistics in a region (see [`crate::core::measure`] for the geometry).

use super::{ContactInfo, Other, World};
use crate::core::error::{CoreError, CoreResult};
use crate::core::generate::CellGrid;
use crate::core::math::{Real, Vec3};
use crate::core::measure::*;

/// Dense indices of the balls whose centre is within `margin` of the region's bounding box.
fn balls_near(w: &World, region: &Region, margin: Real) -> Vec<usize> {
    let (lo, hi) = region.bounds();
    let per = w.domain.periodic_lengths();
    (0..w.balls.len())
        .filter(|&i| {
            let p = wrap_point(&w.domain, &w.balls.pos[i]);
            (0..3).all(|k| near_interval(p[k], lo[k], hi[k], margin, per[k]))
        })
        .collect()
}

/// Porosity of `region` (exact ball volumes, overlap lenses subtracted); 1 with no balls. The
/// region is not checked against the domain (see [`World::porosity`]).
pub fn porosity(w: &World, region: &Region) -> Real {
    let b = &w.balls;
    if b.is_empty() {
        return 1.0;
    }
    let r_max = b.radius.iter().cloned().fold(0.0, Real::max);
    let near = balls_near(w, region, r_max);
    let mut solid = 0.0;
    for &i in &near {
        solid += ball_region_volume(&w.domain, region, &b.pos[i], b.radius[i]);
    }
    // Overlap lenses, each pair once: query the grid before inserting.
    let (lo, hi) = region.bounds();
    let margin = Vec3::repeat(r_max);
    let mut grid = CellGrid::new(&w.domain, lo - margin, hi + margin, 2.0 * r_max, near.len());
    let per = w.domain.periodic_lengths();
    let any_per = per.iter().any(|p| p.is_some());
    let pts: Vec<Vec3> = near
        .iter()
        .map(|&i| wrap_point(&w.domain, &b.pos[i]))
        .collect();
    for (a, &i) in near.iter().enumerate() {
        let (pi, ri) = (pts[a], b.radius[i]);
        grid.for_each_near(&pi, |e| {
            let j = near[e];
            let d = if any_per {
                w.domain.separation(&pi, &pts[e], &per)
            } else {
                pi - pts[e]
            };
            let rj = b.radius[j];
            let dist = d.norm();
            if dist < ri + rj {
                let un = ri + rj - dist;
                let n = if dist > 0.0 { d / dist } else { Vec3::z() };
                let point = wrap_point(&w.domain, &(pi - n * (ri - 0.5 * un)));
                if region.contains(&point) {
                    solid -= lens_volume(ri, rj, dist);
                }
            }
            true
        });
        grid.insert(a, &pi);
    }
    1.0 - solid / region.volume()
}

/// Coordination number in the region (see the module docs), from a contact list.
pub fn coordination(w: &World, region: &Region, contacts: &[ContactInfo]) -> (Real, usize) {
    let inside: Vec<bool> = w
        .balls
        .pos
        .iter()
        .map(|p| region.contains(&wrap_point(&w.domain, p)))
        .collect();
    let nb = inside.iter().filter(|&&x| x).count();
    let mut n = 0usize;
    for c in contacts {
        if inside[c.ball1] {
            n += 1;
        }
        if let Other::Ball(j) = c.other {
            if inside[j] {
                n += 1;
            }
        }
    }
    (if nb > 0 { n as Real / nb as Real } else { 0.0 }, nb)
}

/// Branch vector of a contact (from the other body to ball 1; for a wall, from the contact
/// point to the centre of ball 1), m.
fn branch(w: &World, c: &ContactInfo) -> Vec3 {
    let r1 = w.balls.radius[c.ball1];
    match c.other {
        Other::Ball(j) => c.normal * (r1 + w.balls.radius[j] - c.overlap),
        Other::Wall(_) => c.normal * (r1 - 0.5 * c.overlap),
    }
}

/// Love–Weber average stress over the contacts with their point in the region (compression
/// positive), Pa, and the number of those contacts.
pub fn average_stress(w: &World, region: &Region, contacts: &[ContactInfo]) -> (Tensor, usize) {
    let mut t = [[0.0; 3]; 3];
    let mut n = 0;
    for c in contacts {
        if !region.contains(&wrap_point(&w.domain, &c.point)) {
            continue;
        }
        add(&mut t, &outer(&c.force(), &branch(w, c)), 1.0);
        n += 1;
    }
    let v = region.volume();
    for row in t.iter_mut() {
        for x in row.iter_mut() {
            *x /= v;
        }
    }
    (t, n)
}

/// Stress tensor of every ball (dense index), compression positive, Pa.
pub fn ball_stresses(w: &World, contacts: &[ContactInfo]) -> Vec<Tensor> {
    let b = &w.balls;
    let mut out = vec![[[0.0; 3]; 3]; b.len()];
    for c in contacts {
        let f = c.force();
        let r1 = b.radius[c.ball1];
        add(
            &mut out[c.ball1],
            &outer(&f, &(c.normal * (r1 - 0.5 * c.overlap))),
            1.0,
        );
        if let Other::Ball(j) = c.other {
            add(
                &mut out[j],
                &outer(&f, &(c.normal * (b.radius[j] - 0.5 * c.overlap))),
                1.0,
            );
        }
    }
    for (i, t) in out.iter_mut().enumerate() {
        let v = sphere_volume(b.radius[i]);
        for row in t.iter_mut() {
            for x in row.iter_mut() {
                *x /= v;
            }
        }
    }
    out
}

/// Statistics of contact force magnitudes over the contacts the filter keeps; `bins` histogram
/// bins over [0, max] (at least 1).
pub fn force_stats(
    w: &World,
    contacts: &[ContactInfo],
    filter: &ContactFilter,
    bins: usize,
) -> ForceStats {
    let keep = |c: &ContactInfo| -> bool {
        let is_wall = matches!(c.other, Other::Wall(_));
        if (filter.balls_only && is_wall) || (filter.walls_only && !is_wall) {
            return false;
        }
        if let Some(g) = filter.group {
            let g1 = w.balls.group[c.ball1] == g;
            let g2 = matches!(c.other, Other::Ball(j) if w.balls.group[j] == g);
            if !(g1 || g2) {
                return false;
            }
        }
        match &filter.region {
            Some(r) => r.contains(&wrap_point(&w.domain, &c.point)),
            None => true,
        }
    };
    let mags: Vec<(Real, Real)> = contacts
        .iter()
        .filter(|c| keep(c))
        .map(|c| (c.force().norm(), c.force_normal))
        .collect();
    let count = mags.len();
    let bins = bins.max(1);
    if count == 0 {
        return ForceStats {
            count,
            mean: 0.0,
            max: 0.0,
            min: 0.0,
            std: 0.0,
            mean_normal: 0.0,
            histogram: vec![0; bins],
            bin_width: 0.0,
        };
    }
    let mean = mags.iter().map(|m| m.0).sum::<Real>() / count as Real;
    let mean_normal = mags.iter().map(|m| m.1).sum::<Real>() / count as Real;
    let max = mags.iter().map(|m| m.0).fold(0.0, Real::max);
    let min = mags.iter().map(|m| m.0).fold(Real::INFINITY, Real::min);
    let var = mags.iter().map(|m| (m.0 - mean).powi(2)).sum::<Real>() / count as Real;
    let bin_width = if max > 0.0 { max / bins as Real } else { 1.0 };
    let mut histogram = vec![0u64; bins];
    for m in &mags {
        let k = ((m.0 / bin_width) as usize).min(bins - 1);
        histogram[k] += 1;
    }
    ForceStats {
        count,
        mean,
        max,
        min,
        std: var.sqrt(),
        mean_normal,
        histogram,
        bin_width,
    }
}

impl World {
    /// Touching contacts after bringing the contact lists up to date (a measurement right
    /// after generation or a radius change sees the new contacts).
    pub fn contacts_now(&mut self) -> CoreResult<Vec<ContactInfo>> {
        // Right after a step the lists hold every pair that acted in it, with its force; a
        // rebuild for the drift alone would only trade those forces for re-evaluated ones.
        if self.neighbors.dirty || !self.has_applied_forces() {
            self.ensure_neighbors()?;
        }
        Ok(self.contacts())
    }

    /// Porosity of a region (checked against the periodic domain).
    pub fn porosity(&self, region: &Region) -> CoreResult<Real> {
        region.check_in(&self.domain)?;
        Ok(porosity(self, region))
    }

    /// Porosity, coordination number and average stress of a region.
    pub fn measure_region(&mut self, region: &Region) -> CoreResult<Measurement> {
        region.check_in(&self.domain)?;
        let contacts = self.contacts_now()?;
        let (coord, nb) = coordination(self, region, &contacts);
        let (stress, nc) = average_stress(self, region, &contacts);
        Ok(Measurement {
            porosity: porosity(self, region),
            coordination: coord,
            stress,
            balls: nb,
            contacts: nc,
            volume: region.volume(),
        })
    }

    /// Index of the measurement region called `name` (case-insensitive).
    pub fn measure_index(&self, name: &str) -> Option<usize> {
        self.measures
            .iter()
            .position(|m| m.name.eq_ignore_ascii_case(name))
    }

    /// Add a named measurement region (`measure create`); names are unique.
    pub fn add_measure(&mut self, name: &str, region: Region) -> CoreResult<usize> {
        if name.is_empty() {
            return Err(CoreError::invalid(
                "name",
                "a measurement region needs a name",
            ));
        }
        if self.measure_index(name).is_some() {
            return Err(CoreError::State(format!(
                "a measurement region named '{name}' exists already"
            )));
        }
        match &region {
            Region::Sphere { center, radius } => {
                Region::sphere(*center, *radius)?;
            }
            Region::Box { lo, hi } => {
                Region::cuboid(*lo, *hi)?;
            }
        }
        region.check_in(&self.domain)?;
        self.measures.push(MeasureRegion {
            name: name.to_string(),
            region,
        });
        Ok(self.measures.len() - 1)
    }

    /// Delete a measurement region.
    pub fn delete_measure(&mut self, name: &str) -> CoreResult<()> {
        let i = self
            .measure_index(name)
            .ok_or_else(|| CoreError::NotFound {
                kind: "measurement region",
                name: name.to_string(),
            })?;
        self.measures.remove(i);
        Ok(())
    }

    /// Measure the named region.
    pub fn measure(&mut self, name: &str) -> CoreResult<Measurement> {
        let i = self
            .measure_index(name)
            .ok_or_else(|| CoreError::NotFound {
                kind: "measurement region",
                name: name.to_string(),
            })?;
        let region = self.measures[i].region.clone();
        self.measure_region(&region)
    }

    /// Stress tensor of every ball (dense index), compression positive, Pa.
    pub fn ball_stresses(&mut self) -> CoreResult<Vec<Tensor>> {
        let contacts = self.contacts_now()?;
        Ok(ball_stresses(self, &contacts))
    }

    /// Stress tensor of ball `i` (dense index) alone, compression positive, Pa; cost
    /// proportional to the ball's contacts (for `b.stress` in scripts).
    pub fn ball_stress(&self, i: usize) -> Tensor {
        let contacts = self.ball_contacts(i);
        let mut t = [[0.0; 3]; 3];
        if i >= self.balls.len() {
            return t;
        }
        // Whichever side of the contact the ball is, the term is f ⊗ n (R_i − u_n/2) with f the
        // force on ball 1 and n pointing to ball 1 (see `ball_stresses`).
        for c in &contacts {
            let arm = self.balls.radius[i] - 0.5 * c.overlap;
            add(&mut t, &outer(&c.force(), &(c.normal * arm)), 1.0);
        }
        let v = sphere_volume(self.balls.radius[i]);
        for row in t.iter_mut() {
            for x in row.iter_mut() {
                *x /= v;
            }
        }
        t
    }

    /// One number of a measurement region, for histories and scripts: `porosity`,
    /// `coordination`, `stress-xx|yy|zz|xy|xz|yz|yx|zx|zy`, `stress-mean` (or `pressure`; Pa,
    /// compression positive), `balls`, `contacts`. Reads the contact lists as they are (current
    /// during and after cycling; [`World::measure`] brings them up to date first), computing
    /// only what is asked.
    pub fn measure_quantity(&self, name: &str, what: &str) -> CoreResult<Real> {
        let w = what.to_ascii_lowercase();
        let comp = w.strip_prefix("stress-").and_then(|c| {
            let ax = |ch: char| "xyz".find(ch);
            let cs: Vec<char> = c.chars().collect();
            if cs.len() == 2 {
                Some((ax(cs[0])?, ax(cs[1])?))
            } else {
                None
            }
        });
        let known = [
            "porosity",
            "coordination",
            "stress-mean",
            "pressure",
            "balls",
            "contacts",
        ];
        if !known.contains(&w.as_str()) && comp.is_none() {
            return Err(CoreError::invalid(
                "quantity",
                format!("unknown measurement '{what}' (porosity, coordination, stress-xx ... stress-zz, stress-mean, balls, contacts)"),
            ));
        }
        let i = self
            .measure_index(name)
            .ok_or_else(|| CoreError::NotFound {
                kind: "measurement region",
                name: name.to_string(),
            })?;
        let region = &self.measures[i].region;
        if w == "porosity" {
            return Ok(porosity(self, region));
        }
        let contacts = self.contacts();
        Ok(match (w.as_str(), comp) {
            (_, Some((i, j))) => average_stress(self, region, &contacts).0[i][j],
            ("stress-mean" | "pressure", _) => {
                mean_stress(&average_stress(self, region, &contacts).0)
            }
            ("coordination", _) => coordination(self, region, &contacts).0,
            ("balls", _) => coordination(self, region, &contacts).1 as Real,
            _ => average_stress(self, region, &contacts).1 as Real,
        })
    }

    /// Contact-force statistics over the contacts `filter` keeps.
    pub fn contact_force_stats(
        &mut self,
        filter: &ContactFilter,
        bins: usize,
    ) -> CoreResult<ForceStats> {
        if let Some(r) = &filter.region {
            r.check_in(&self.domain)?;
        }
        let contacts = self.contacts_now()?;
        Ok(force_stats(self, &contacts, filter, bins))
    }

    /// Balls produced (deleted) at each destroy face: [x-, x+, y-, y+, z-, z+].
    pub fn produced_per_face(&self) -> [u64; 6] {
        self.domain.produced
    }
}
