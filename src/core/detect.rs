//! Contact detection: a cell grid plus a Verlet skin.
//!
//! Candidate pairs (centre distance < R_i + R_j + skin, minimum image on periodic axes) are
//! stored once, by their *owner* — the ball of lower index — in chunks of [`chunk_len`] balls, so a
//! rebuild can replace one chunk at a time (peak memory: one extra chunk) and the force pass
//! can write each pair's new history from exactly one thread. Queries of one ball's contacts
//! find the pairs it does not own through [`Neighbors::foreign`], built on demand. Ball–wall candidates are owned by the ball, with the wall
//! index tagged by [`WALL_BIT`]. A pair's tangential history survives rebuilds by a merge of
//! the old and new sorted lists of its owner.

use super::domain::Domain;
use super::error::{CoreError, CoreResult};
use super::math::{Real, Vec3};
use super::walls::Wall;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Most balls per chunk: the chunk of every model from 16,384 balls on (and the fixed block of
/// the fluid's per-ball reductions).
pub const CHUNK: usize = 1024;
/// Fewest balls per chunk.
pub const MIN_CHUNK: usize = 64;

/// Balls per chunk of the contact lists and the force pass for a model of `n` balls: the
/// power of two from [`MIN_CHUNK`] to [`CHUNK`] that makes at least 16 chunks where it can,
/// so that small models (a 1,800-grain slot: 14 chunks of 128) keep two to eight threads busy,
/// while large ones keep the long chunks that send few reactions across. A function of `n`
/// alone: the force sums, and so the results, never depend on the thread count.
pub fn chunk_len(n: usize) -> usize {
    n.div_ceil(16).next_power_of_two().clamp(MIN_CHUNK, CHUNK)
}
/// Tag of a wall index in a pair's `other` field.
pub const WALL_BIT: u32 = 1 << 31;

/// The pairs owned by one chunk of balls.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairChunk {
    /// Local offsets: the pairs of the chunk's ball `l` are `off[l]..off[l+1]`.
    pub off: Vec<u32>,
    /// Other entity of each pair: a ball index (> owner) or `WALL_BIT | wall index`.
    pub other: Vec<u32>,
    /// Tangential history (elastic tangential force on the owner), N.
    pub hist: Vec<Vec3>,
    /// Rolling-resistance moment on the owner, N·m: one per pair while the model has rolling
    /// resistance, else empty (a save holds it in its own section).
    #[serde(skip)]
    pub roll: Vec<Vec3>,
}

impl PairChunk {
    /// The pair range of local ball `l`.
    #[inline]
    pub fn range(&self, l: usize) -> std::ops::Range<usize> {
        self.off[l] as usize..self.off[l + 1] as usize
    }
}

/// Candidate pairs and their history.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Neighbors {
    /// Owned pairs, chunked by owner.
    pub chunks: Vec<PairChunk>,
    /// Balls per chunk of `chunks`: [`chunk_len`] of the ball count they were built for (or
    /// [`CHUNK`], lists saved before the size varied). Not saved: [`Neighbors::saved_chunk`]
    /// reads it from the lists.
    #[serde(skip, default = "full_chunk")]
    pub(in crate::core) chunk: usize,
    /// Scratch: next history, same shape as `chunks[c].hist` (swapped after a good step).
    #[serde(skip)]
    pub hist_next: Vec<Vec<Vec3>>,
    /// Scratch: next rolling moment, shaped as `chunks[c].roll` (sized by
    /// [`Neighbors::prepare_rolling`]).
    #[serde(skip)]
    pub roll_next: Vec<Vec<Vec3>>,
    /// For each ball, the pairs it belongs to as the non-owner, built on first use (queries
    /// of one ball's contacts; the force pass does not need it).
    #[serde(skip)]
    pub foreign_cache: std::sync::OnceLock<Foreign>,

    /// Verlet skin used by the last rebuild, m.
    pub skin: Real,
    /// Upper bound of any ball's displacement since the last rebuild, m.
    pub drift: Real,
    /// The lists must be rebuilt before the next force pass.
    #[serde(skip)]
    pub dirty: bool,
    /// Number of balls the lists were built for.
    pub built_for: usize,
    /// Number of rebuilds so far (diagnostics).
    pub rebuilds: u64,
    /// Contact range beyond touching, m: a law acting across a gap (the nonlinear law's d_T)
    /// needs its pairs as candidates before they touch. Added to the cutoff, not to the skin.
    #[serde(default)]
    pub extra: Real,
    /// Pairs (owner, other) kept as candidates whatever their distance (intact bonds), sorted.
    /// Set by the world before a rebuild; empty in most models.
    #[serde(skip)]
    pub forced: Vec<(u32, u32)>,
    /// Pairs (owner, other) never candidates (spheres of one clump), sorted.
    #[serde(skip)]
    pub excluded: Vec<(u32, u32)>,
}

fn full_chunk() -> usize {
    CHUNK
}

impl Default for Neighbors {
    fn default() -> Self {
        Neighbors {
            chunks: Vec::new(),
            chunk: chunk_len(0),
            hist_next: Vec::new(),
            roll_next: Vec::new(),
            foreign_cache: Default::default(),
            skin: 0.0,
            drift: 0.0,
            dirty: false,
            built_for: 0,
            rebuilds: 0,
            extra: 0.0,
            forced: Vec::new(),
            excluded: Vec::new(),
        }
    }
}

/// The old sorted list of ball `i` (others, histories, rolling moments) in `old`, chunks of `size` balls of
/// which `old[0]` is chunk number `first`; empty where it has none.
fn old_pairs(old: &[PairChunk], first: usize, size: usize, i: usize) -> (&[u32], &[Vec3], &[Vec3]) {
    match (i / size).checked_sub(first).and_then(|c| old.get(c)) {
        Some(o) if i % size + 1 < o.off.len() => {
            let r = o.range(i % size);
            let roll = if o.roll.len() == o.other.len() {
                &o.roll[r.clone()]
            } else {
                &[]
            };
            (&o.other[r.clone()], &o.hist[r], roll)
        }
        _ => (&[], &[], &[]),
    }
}

/// The entries of a sorted pair list whose owner is `i`.
#[inline]
fn pairs_of(list: &[(u32, u32)], i: u32) -> &[(u32, u32)] {
    let lo = list.partition_point(|p| p.0 < i);
    let hi = lo + list[lo..].partition_point(|p| p.0 == i);
    &list[lo..hi]
}

/// Each ball's pairs as the non-owner: `pairs[off[i]..off[i+1]]`, each (owner index, index
/// of the pair in the owner's chunk).
#[derive(Clone, Debug, Default)]
pub struct Foreign {
    /// Offsets, one per ball plus one.
    pub off: Vec<u32>,
    /// (owner, pair index in the owner's chunk).
    pub pairs: Vec<(u32, u32)>,
}

/// What a rebuild needs to know about the balls.
pub struct BallView<'a> {
    /// Centres, m.
    pub pos: &'a [Vec3],
    /// Radii, m.
    pub radius: &'a [Real],
}

/// A uniform grid of cells over the balls (or the periodic domain).
struct Grid {
    lo: Vec3,
    inv_cell: Vec3,
    dims: [usize; 3],
    periodic: [bool; 3],
    start: Vec<u32>,
    balls: Vec<u32>,
}

impl Grid {
    fn build(b: &BallView, domain: &Domain, cell_min: Real) -> Grid {
        let n = b.pos.len();
        let mut lo = Vec3::repeat(Real::INFINITY);
        let mut hi = Vec3::repeat(Real::NEG_INFINITY);
        for p in b.pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let mut periodic = [false; 3];
        for k in 0..3 {
            if domain.periodic(k) {
                lo[k] = domain.lo[k];
                hi[k] = domain.hi[k];
                periodic[k] = true;
            }
        }
        // Enough cells to be O(N), never so many that empty cells dominate.
        let max_cells = (4 * n + 64) as Real;
        let mut cell = cell_min;
        let count = |c: Real| -> Real {
            (0..3)
                .map(|k| ((hi[k] - lo[k]) / c).floor().max(1.0))
                .product::<Real>()
        };
        while count(cell) > max_cells {
            cell *= 1.26;
        }
        let mut dims = [1usize; 3];
        let mut inv_cell = Vec3::zeros();
        for k in 0..3 {
            let len = (hi[k] - lo[k]).max(0.0);
            let d = ((len / cell).floor() as usize).max(1);
            dims[k] = d;
            // Periodic axes: cells tile the period exactly. Others: cells of size `cell`.
            inv_cell[k] = if periodic[k] {
                d as Real / len
            } else {
                1.0 / cell
            };
        }
        let mut g = Grid {
            lo,
            inv_cell,
            dims,
            periodic,
            start: Vec::new(),
            balls: Vec::new(),
        };
        let ncell = dims[0] * dims[1] * dims[2];
        let cells: Vec<u32> = b.pos.par_iter().map(|p| g.cell_of(p) as u32).collect();
        let mut start = vec![0u32; ncell + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut balls = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            balls[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        g.start = start;
        g.balls = balls;
        g
    }

    #[inline]
    fn coord(&self, p: &Vec3, k: usize) -> usize {
        let c = ((p[k] - self.lo[k]) * self.inv_cell[k]).floor();
        (c.max(0.0) as usize).min(self.dims[k] - 1)
    }

    #[inline]
    fn cell_of(&self, p: &Vec3) -> usize {
        let (x, y, z) = (self.coord(p, 0), self.coord(p, 1), self.coord(p, 2));
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// The distinct cells around `p` (27 at most), wrapping periodic axes.
    fn neighbourhood(&self, p: &Vec3, out: &mut Vec<usize>) {
        out.clear();
        let mut axis: [[Option<usize>; 3]; 3] = [[None; 3]; 3];
        for (k, ax) in axis.iter_mut().enumerate() {
            let c = self.coord(p, k) as isize;
            let d = self.dims[k] as isize;
            for (s, off) in [-1isize, 0, 1].iter().enumerate() {
                let mut q = c + off;
                if self.periodic[k] {
                    q = q.rem_euclid(d);
                } else if q < 0 || q >= d {
                    continue;
                }
                let q = q as usize;
                if !ax[..s].contains(&Some(q)) {
                    ax[s] = Some(q);
                }
            }
        }
        for z in axis[2].iter().flatten() {
            for y in axis[1].iter().flatten() {
                for x in axis[0].iter().flatten() {
                    out.push((z * self.dims[1] + y) * self.dims[0] + x);
                }
            }
        }
    }
}

impl Neighbors {
    /// Balls per chunk of the current lists (ball `i` is local ball `i % chunk()` of chunk
    /// `i / chunk()`).
    #[inline]
    pub fn chunk(&self) -> usize {
        self.chunk
    }

    /// Number of owned pairs (candidates, touching or not).
    pub fn pair_count(&self) -> usize {
        self.chunks.iter().map(|c| c.other.len()).sum()
    }

    /// Bytes held (capacity), for the memory benchmark.
    pub fn heap_bytes(&self) -> usize {
        let mut b = 0;
        for c in &self.chunks {
            b += c.off.capacity() * 4
                + c.other.capacity() * 4
                + (c.hist.capacity() + c.roll.capacity()) * 24;
        }
        for h in self.hist_next.iter().chain(&self.roll_next) {
            b += h.capacity() * 24;
        }

        b + (self.forced.capacity() + self.excluded.capacity()) * 8
    }

    /// Rebuild the candidate lists for the current positions, carrying tangential history.
    pub fn rebuild(
        &mut self,
        balls: &BallView,
        walls: &[Wall],
        domain: &Domain,
        skin: Real,
    ) -> CoreResult<()> {
        let n = balls.pos.len();
        let r_max = balls.radius.iter().cloned().fold(0.0, Real::max);
        // The laws' own range (a gap law) widens the cutoff; the skin stays what drift uses.
        let pad = skin + self.extra.max(0.0);
        let cutoff = 2.0 * r_max + pad;
        for k in 0..3 {
            if domain.periodic(k) && domain.length(k) < 2.0 * cutoff {
                return Err(CoreError::State(format!(
                    "periodic axis {} is {:.4e} m long, shorter than twice the contact range \
                     (2 x {:.4e} m = largest diameter + skin): make the domain wider",
                    ["x", "y", "z"][k],
                    domain.length(k),
                    cutoff
                )));
            }
        }
        let periodic = domain.periodic_lengths();
        let grid = if n > 0 {
            Some(Grid::build(balls, domain, cutoff))
        } else {
            None
        };
        let size = chunk_len(n);
        let old_size = self.chunk;
        let nchunks = n.div_ceil(size);
        let same_layout = self.chunks.len() == nchunks && self.built_for == n && old_size == size;
        let (forced, excluded) = (&self.forced, &self.excluded);
        // Rolling moments travel with the history while the model has them.
        let carry_roll = self.has_rolling();
        let has_edits = !forced.is_empty() || !excluded.is_empty();
        // Chunk c's lists; the old ones are `old`, of which `old[0]` is old chunk `first`.
        let build_chunk = |c: usize, old: &[PairChunk], first: usize| -> PairChunk {
            let lo = c * size;
            let hi = (lo + size).min(n);
            let mut out = PairChunk {
                off: Vec::with_capacity(hi - lo + 1),
                ..Default::default()
            };
            out.off.push(0);
            let mut cells = Vec::with_capacity(27);
            let mut cand: Vec<u32> = Vec::with_capacity(64);
            let grid = grid.as_ref().expect("balls exist");
            for i in lo..hi {
                cand.clear();
                let xi = balls.pos[i];
                let ri = balls.radius[i];
                grid.neighbourhood(&xi, &mut cells);
                for &cell in &cells {
                    let s = grid.start[cell] as usize..grid.start[cell + 1] as usize;
                    for &j in &grid.balls[s] {
                        if (j as usize) <= i {
                            continue;
                        }
                        let reach = ri + balls.radius[j as usize] + pad;
                        let d = domain.separation(&xi, &balls.pos[j as usize], &periodic);
                        if d.norm_squared() < reach * reach {
                            cand.push(j);
                        }
                    }
                }
                if has_edits {
                    let (forced, excluded) =
                        (pairs_of(forced, i as u32), pairs_of(excluded, i as u32));
                    if !excluded.is_empty() {
                        cand.retain(|j| !excluded.iter().any(|p| p.1 == *j));
                    }
                    for p in forced {
                        if (p.1 as usize) < n && !cand.contains(&p.1) {
                            cand.push(p.1);
                        }
                    }
                }
                cand.sort_unstable();
                for (w, wall) in walls.iter().enumerate() {
                    if wall.closest(&xi, ri + pad).is_some() {
                        cand.push(WALL_BIT | w as u32);
                    }
                }
                // Merge with the old sorted list of ball i to carry the history.
                let (old_other, old_hist, old_roll) = old_pairs(old, first, old_size, i);
                let mut k = 0;
                for &j in &cand {
                    while k < old_other.len() && old_other[k] < j {
                        k += 1;
                    }
                    let kept = k < old_other.len() && old_other[k] == j;
                    let h = if kept { old_hist[k] } else { Vec3::zeros() };
                    out.other.push(j);
                    out.hist.push(h);
                    if carry_roll {
                        out.roll.push(
                            old_roll
                                .get(k)
                                .filter(|_| kept)
                                .copied()
                                .unwrap_or_default(),
                        );
                    }
                }
                out.off.push(out.other.len() as u32);
            }
            out.other.shrink_to_fit();
            out.hist.shrink_to_fit();
            out.roll.shrink_to_fit();
            out
        };
        if same_layout {
            // Each chunk reads only its own old lists: replace in place, one chunk at a time.
            self.chunks
                .par_iter_mut()
                .enumerate()
                .for_each(|(c, chunk)| {
                    let fresh = build_chunk(c, std::slice::from_ref(chunk), c);
                    *chunk = fresh;
                });
        } else {
            let old = std::mem::take(&mut self.chunks);
            self.chunks = (0..nchunks)
                .into_par_iter()
                .map(|c| build_chunk(c, &old, 0))
                .collect();
            self.chunk = size;
        }
        self.alloc_scratch();
        self.skin = skin;
        self.drift = 0.0;
        self.dirty = false;
        self.built_for = n;
        self.rebuilds += 1;
        Ok(())
    }

    /// Check restored lists against what the force pass and the rebuild rely on without
    /// bounds checks: one chunk per [`chunk_len`]`(built_for)` balls (or [`CHUNK`], as saves
    /// written before the size varied hold), a ball's pairs in
    /// `off[l]..off[l+1]` (non-decreasing, ending at `other.len()` = `hist.len()`), each pair's
    /// other entity a later ball below `built_for` (and below `balls`) or a wall below `walls`,
    /// strictly increasing within a ball, finite history. `Err` says what is wrong.
    pub fn check(&self, balls: usize, walls: usize) -> Result<(), String> {
        for (name, v) in [
            ("skin", self.skin),
            ("drift", self.drift),
            ("extra range", self.extra),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "contact lists: {name} {v} is not a finite length >= 0"
                ));
            }
        }
        let n = self.built_for;
        if n > balls {
            return Err(format!(
                "contact lists built for {n} balls, the model has {balls}"
            ));
        }
        let size = self.saved_chunk();
        if self.chunks.len() != n.div_ceil(size) {
            return Err(format!(
                "contact lists: {} chunks for {n} balls (expected {} or {})",
                self.chunks.len(),
                n.div_ceil(chunk_len(n)),
                n.div_ceil(CHUNK)
            ));
        }
        for (c, chunk) in self.chunks.iter().enumerate() {
            let base = c * size;
            let owners = (n - base).min(size);
            let bad = |what: String| Err(format!("contact lists, chunk {c}: {what}"));
            if chunk.off.len() != owners + 1 || chunk.off[0] != 0 {
                return bad(format!("{} offsets for {owners} balls", chunk.off.len()));
            }
            if chunk.off[owners] as usize != chunk.other.len()
                || chunk.hist.len() != chunk.other.len()
            {
                return bad("offsets, pairs and history of different lengths".into());
            }
            for l in 0..owners {
                let (lo, hi) = (chunk.off[l], chunk.off[l + 1]);
                if hi < lo || hi as usize > chunk.other.len() {
                    return bad(format!("offsets out of order at ball {}", base + l));
                }
                let mut prev: Option<u32> = None;
                for &o in &chunk.other[lo as usize..hi as usize] {
                    let ok = if o & WALL_BIT != 0 {
                        ((o & !WALL_BIT) as usize) < walls
                    } else {
                        (o as usize) > base + l && (o as usize) < n
                    };
                    if !ok || prev.is_some_and(|p| p >= o) {
                        return bad(format!(
                            "pair ({}, {o:#x}) names no valid ball or wall, or is out of order",
                            base + l
                        ));
                    }
                    prev = Some(o);
                }
            }
            if chunk.hist.iter().any(|h| !h.iter().all(|x| x.is_finite())) {
                return bad("tangential history not finite".into());
            }
        }
        Ok(())
    }

    /// Rebuild what serde skips (the foreign adjacency and the history scratch) from the
    /// owned lists, after a restore: the lists are then exactly as before the save.
    pub fn rebuild_derived(&mut self) {
        self.chunk = self.saved_chunk();
        self.alloc_scratch();
    }

    /// The chunk size of lists read back from a save: [`chunk_len`] of the ball count where the
    /// number of chunks fits it, else [`CHUNK`] (lists saved before the size varied). Above 64
    /// balls the two never give the same number of chunks: where `chunk_len(n)` is 64 there
    /// are at least 2 against 1, and where it is 128 to 512 at least 9 against at most 8.
    fn saved_chunk(&self) -> usize {
        let size = chunk_len(self.built_for);
        if self.chunks.len() == self.built_for.div_ceil(size) {
            size
        } else {
            CHUNK
        }
    }

    /// The non-owner adjacency of the current lists (built once per rebuild, on first use).
    pub fn foreign(&self) -> &Foreign {
        self.foreign_cache.get_or_init(|| {
            let n = self.built_for;
            let mut off = vec![0u32; n + 1];
            for chunk in &self.chunks {
                for &o in &chunk.other {
                    if o & WALL_BIT == 0 && (o as usize) < n {
                        off[o as usize + 1] += 1;
                    }
                }
            }
            for i in 0..n {
                off[i + 1] += off[i];
            }
            let mut fill: Vec<u32> = off[..n].to_vec();
            let mut pairs = vec![(0u32, 0u32); off[n] as usize];
            for (c, chunk) in self.chunks.iter().enumerate() {
                for l in 0..chunk.off.len().saturating_sub(1) {
                    let owner = (c * self.chunk + l) as u32;
                    for k in chunk.range(l) {
                        let o = chunk.other[k];
                        if o & WALL_BIT == 0 && (o as usize) < n {
                            let slot = &mut fill[o as usize];
                            pairs[*slot as usize] = (owner, k as u32);
                            *slot += 1;
                        }
                    }
                }
            }
            Foreign { off, pairs }
        })
    }

    /// Whether any chunk holds rolling moments.
    pub fn has_rolling(&self) -> bool {
        self.chunks.iter().any(|c| !c.roll.is_empty())
    }

    /// Give every pair a rolling moment (zero where it had none) and size the scratch for the
    /// next ones: before a force pass with rolling resistance. Cheap once sized.
    pub fn prepare_rolling(&mut self) {
        self.roll_next.resize_with(self.chunks.len(), Vec::new);
        for (c, next) in self.chunks.iter_mut().zip(&mut self.roll_next) {
            if c.roll.len() != c.other.len() {
                c.roll.clear();
                c.roll.resize(c.other.len(), Vec3::zeros());
            }
            next.resize(c.other.len(), Vec3::zeros());
        }
    }

    /// Drop every rolling moment (the model no longer has rolling resistance).
    pub fn clear_rolling(&mut self) {
        for c in &mut self.chunks {
            c.roll = Vec::new();
        }
        self.roll_next = Vec::new();
    }

    /// The rolling moments of every chunk, for a save (empty when there are none).
    pub fn rolling_moments(&self) -> Vec<Vec<Vec3>> {
        if self.has_rolling() {
            self.chunks.iter().map(|c| c.roll.clone()).collect()
        } else {
            Vec::new()
        }
    }

    /// Restore the rolling moments of a save: none, or one list per chunk of the chunk's
    /// pair count, finite. `Err` says what is wrong; nothing changes then.
    pub fn restore_rolling(&mut self, moments: Vec<Vec<Vec3>>) -> Result<(), String> {
        if moments.is_empty() {
            self.clear_rolling();
            return Ok(());
        }
        if moments.len() != self.chunks.len() {
            return Err(format!(
                "rolling moments for {} chunks, the contact lists have {}",
                moments.len(),
                self.chunks.len()
            ));
        }
        for (c, (m, chunk)) in moments.iter().zip(&self.chunks).enumerate() {
            if m.len() != chunk.other.len() {
                return Err(format!(
                    "contact lists, chunk {c}: {} rolling moments for {} pairs",
                    m.len(),
                    chunk.other.len()
                ));
            }
            if m.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
                return Err(format!(
                    "contact lists, chunk {c}: rolling moment not finite"
                ));
            }
        }
        for (chunk, m) in self.chunks.iter_mut().zip(moments) {
            chunk.roll = m;
        }
        Ok(())
    }

    /// Size the per-pair scratch buffers to the owned lists.
    fn alloc_scratch(&mut self) {
        self.foreign_cache = std::sync::OnceLock::new();
        self.roll_next = Vec::new();
        self.hist_next = self
            .chunks
            .iter()
            .map(|c| vec![Vec3::zeros(); c.hist.len()])
            .collect();
    }

    /// Renumber after balls were deleted (`map`: old index → new, `u32::MAX` deleted) and/or
    /// walls deleted (`wall_map`: old wall index → new, `u32::MAX` deleted). Keeps history.
    pub fn remap(&mut self, map: Option<&[u32]>, wall_map: Option<&[u32]>) {
        let carry_roll = self.has_rolling();
        let old = std::mem::take(&mut self.chunks);
        let n_old = map.map(|m| m.len()).unwrap_or(self.built_for);
        let n_new = map
            .map(|m| m.iter().filter(|&&x| x != u32::MAX).count())
            .unwrap_or(n_old);
        let (old_size, size) = (self.chunk, chunk_len(n_new));
        let mut chunks: Vec<PairChunk> = (0..n_new.div_ceil(size))
            .map(|_| PairChunk {
                off: vec![0],
                ..Default::default()
            })
            .collect();
        // Balls keep their order, so each new chunk receives its balls in turn.
        for (c, chunk) in old.iter().enumerate() {
            for l in 0..chunk.off.len().saturating_sub(1) {
                let i_old = c * old_size + l;
                let i_new = match map {
                    Some(m) => m[i_old],
                    None => i_old as u32,
                };
                if i_new == u32::MAX {
                    continue;
                }
                let dst = &mut chunks[i_new as usize / size];
                for k in chunk.range(l) {
                    let o = chunk.other[k];
                    let o_new = if o & WALL_BIT != 0 {
                        match wall_map {
                            Some(wm) => match wm[(o & !WALL_BIT) as usize] {
                                u32::MAX => continue,
                                w => WALL_BIT | w,
                            },
                            None => o,
                        }
                    } else {
                        match map {
                            Some(m) => m[o as usize],
                            None => o,
                        }
                    };
                    if o_new == u32::MAX {
                        continue;
                    }
                    dst.other.push(o_new);
                    dst.hist.push(chunk.hist[k]);
                    if carry_roll {
                        dst.roll
                            .push(chunk.roll.get(k).copied().unwrap_or_default());
                    }
                }
                dst.off.push(dst.other.len() as u32);
            }
        }
        self.chunks = chunks;
        self.chunk = size;
        self.built_for = n_new;
        self.alloc_scratch();
        self.dirty = true;
    }
}
