//! Bonds on the model: installing, breaking and listing them (see [`crate::core::bond`]).

use super::World;
use crate::core::bond::*;
use crate::core::contact::LawKind;
use crate::core::detect::WALL_BIT;
use crate::core::error::{non_negative, CoreError, CoreResult};
use crate::core::math::Real;

impl World {
    /// Install bonds of `params` on the ball–ball pairs that touch (or are closer than
    /// `target.gap`) now. A pair keeps at most one record: an intact bond of any kind is
    /// replaced (a parallel bond starts unloaded), a broken one stays broken (pairs never
    /// re-bond). Members of the same clump are not bonded. Returns the number of bonds made.
    pub fn install_bonds(&mut self, params: BondParams, target: &BondTarget) -> CoreResult<usize> {
        params.validate()?;
        non_negative("gap", target.gap)?;
        if params.kind == BondKind::Contact
            && !matches!(self.law, LawKind::Linear | LawKind::Brittle)
        {
            return Err(CoreError::State(format!(
                "contact bonds act with the linear contact law in tension; the model uses the {} law \
                 (install `contact model linear ...` first, or use `contact parallel-bond`)",
                self.law.name()
            )));
        }
        if self.bonds.params.len() >= u16::MAX as usize {
            return Err(CoreError::State("too many bond installs".into()));
        }
        // Candidates within the gap.
        self.ensure_neighbors_reach(target.gap)?;
        let periodic = self.domain.periodic_lengths();
        let b = &self.balls;
        let members = self.clumps.member_pairs(b);
        let mut fresh: Vec<(u32, u32, Real)> = Vec::new();
        let size = self.neighbors.chunk();
        for (c, chunk) in self.neighbors.chunks.iter().enumerate() {
            for l in 0..chunk.off.len().saturating_sub(1) {
                let a = c * size + l;
                if a >= b.len() {
                    continue;
                }
                if target.group.is_some_and(|g| b.group[a] != g) {
                    continue;
                }
                for k in chunk.range(l) {
                    let o = chunk.other[k];
                    if o & WALL_BIT != 0 {
                        continue;
                    }
                    let j = o as usize;
                    if j >= b.len() || target.group.is_some_and(|g| b.group[j] != g) {
                        continue;
                    }
                    let sum = b.radius[a] + b.radius[j];
                    let dist = self
                        .domain
                        .separation(&b.pos[a], &b.pos[j], &periodic)
                        .norm();
                    let un = sum - dist;
                    if un >= -target.gap - TOUCH_TOL * sum
                        && members.binary_search(&(a as u32, j as u32)).is_err()
                    {
                        fresh.push((a as u32, j as u32, un.min(0.0)));
                    }
                }
            }
        }
        let param = self.bonds.params.len() as u16;
        let kind = params.kind;
        self.bonds.params.push(params);
        // Merge the sorted fresh pairs into the sorted list.
        let old = std::mem::take(&mut self.bonds.list);
        let mut merged = Vec::with_capacity(old.len() + fresh.len());
        let mut made = 0usize;
        let mut it = old.into_iter().peekable();
        for (a, j, un) in fresh {
            while let Some(bd) = it.peek() {
                if (bd.a, bd.b) < (a, j) {
                    merged.push(it.next().expect("peeked"));
                } else {
                    break;
                }
            }
            let rest = if kind == BondKind::Parallel { 0.0 } else { un };
            match it.peek() {
                Some(bd) if (bd.a, bd.b) == (a, j) => {
                    let bd = it.next().expect("peeked");
                    if bd.intact() {
                        merged.push(Bond::new(a, j, param, kind, rest));
                        made += 1;
                    } else {
                        merged.push(bd);
                    }
                }
                _ => {
                    merged.push(Bond::new(a, j, param, kind, rest));
                    made += 1;
                }
            }
        }
        merged.extend(it);
        self.bonds.list = merged;
        self.bonds.work = BondWork::default();
        self.neighbors.dirty = true;
        Ok(made)
    }

    /// Breakages so far (all kinds and modes).
    pub fn bond_breaks(&self) -> u64 {
        self.bonds.broken_total()
    }
}
