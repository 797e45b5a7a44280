//! The search cores shared by Dijkstra and A* (and the restricted A* of the EDA planners): the
//! move tables ([`Geometry`]), voxel admission, and the f64 objectives.
//!
//! Two label types:
//! - `vertex` / `exposure` (here): an `f64` label stored as its bit pattern in a `u64`
//!   (non-negative floats order like their bits), interleaved with a copy of the voxel's cost,
//!   Dial's buckets or a [`RadixHeap`] of u64 keys, no parent array. 16 bytes per voxel (see
//!   [`F64State`]), stored column by column ([`SearchLayout`]).
//! - `distance` (`lex.rs`): an exact lexicographic label `(length, ±risk)` packed in a `u128`,
//!   in the grid's order.
//!
//! Neighbour loop: the 26 flat-index offsets, step lengths and per-move edge coefficients are
//! precomputed; a 6-bit "which faces of the grid does this voxel touch" code selects a 26-bit mask
//! of in-grid moves from a 64-entry table, so interior voxels run a plain 0..26 loop and no move
//! needs a coordinate bounds check. Indices are then in range by construction and read unchecked.
//!
//! Safe moves ([`super::Moves::Safe`]): the searches get the field's near-obstacle bits (empty
//! for Eq. 21). A voxel without one keeps the plain in-grid mask (so the unrolled interior case
//! is unchanged); a voxel with one intersects it with [`safe_mask`] of its neighbours' obstacle
//! pattern. The f64 records carry that bit as the sign bit of the cost word (free costs are
//! ≥ 0, so the bit is otherwise unused), so the expanded voxel's own record says which case
//! applies and the search reads no extra memory.

use super::moves::{move_index, safe_mask};
use super::queue::{BucketQueue, Frontier, RadixHeap};
use crate::grid::{GridSpec, MOVES};
use rayon::prelude::*;

pub(super) const FULL: u32 = (1 << 26) - 1;

/// Index in [`MOVES`] of the move (di, dj, dk).
#[inline]
pub(crate) fn dir_index(di: i64, dj: i64, dk: i64) -> usize {
    let t = ((dk + 1) * 9 + (dj + 1) * 3 + (di + 1)) as usize;
    if t < 13 {
        t
    } else {
        t - 1
    }
}

/// `SEARCH_MOVE[d]`: the index, among the search layout's moves, of the grid move `d`. The f64
/// searches store their records column by column (see [`SearchLayout`]): the search's axes
/// (a, b, c) are the grid's (k, i, j), so the grid move (di, dj, dk) is the search move
/// (dk, di, dj).
const SEARCH_MOVE: [usize; 26] = {
    let mut out = [0usize; 26];
    let mut d = 0;
    while d < 26 {
        let (di, dj, dk) = MOVES[d];
        out[d] = move_index(dk, di, dj);
        d += 1;
    }
    out
};

/// `GRID_MOVE[e]`: the grid move of search move `e` (the inverse of [`SEARCH_MOVE`]).
pub(super) const GRID_MOVE: [usize; 26] = {
    let mut out = [0usize; 26];
    let mut d = 0;
    while d < 26 {
        out[SEARCH_MOVE[d]] = d;
        d += 1;
    }
    out
};

/// A mask of search moves (bit `e`) as the mask of the same grid moves (bit `GRID_MOVE[e]`).
#[inline]
fn grid_move_mask(search: u32) -> u32 {
    let mut out = 0u32;
    let mut bits = search;
    while bits != 0 {
        let e = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        out |= 1 << GRID_MOVE[e];
    }
    out
}

/// The order in which the f64 searches store their per-voxel records: column by column, the
/// layers of one (i, j) column side by side (flat search index `(j·nx + i)·nz + k`), where the
/// grid's own order puts the layers of a column a whole layer (nx·ny voxels) apart.
///
/// Why: the search is bound by the loads of neighbour records. In grid order the 26 neighbours
/// of a voxel lie in 9 row segments on 9 different memory pages (rows nx apart, layers nx·ny
/// apart); column by column they lie in 3 contiguous runs of about 2·nz + 3 records (rows j − 1,
/// j, j + 1), on 3 pages. On the 48 M-voxel city (2000 × 2000 × 12) the corner-to-corner
/// Dijkstra search took 7.1–7.2 s in grid order and 4.9–5.1 s column by column, in the same
/// process, with bit-identical labels.
///
/// Only the search's own records use this order: costs, near-obstacle bits, admission masks,
/// starts, goals and returned paths stay grid indices, converted at the boundary. The search's
/// move tables ([`Geometry`] of the permuted dimensions) index moves in the search's order;
/// edge weights and heuristics are always given grid moves and grid coordinates, so they compute
/// exactly what they computed in grid order.
#[derive(Debug, Clone)]
pub(crate) struct SearchLayout {
    /// Move tables over the search's axes (a, b, c) = (k, i, j), dimensions (nz, nx, ny).
    pub(super) geo: Geometry,
    nxy: usize,
}

impl SearchLayout {
    pub(crate) fn new(grid: &Geometry) -> SearchLayout {
        let spec = GridSpec {
            nx: grid.nz,
            ny: grid.nx,
            nz: grid.ny,
            l_xy_m: 1.0,
            l_z_m: 1.0,
        };
        let mut geo = Geometry::new(&spec);
        // Step lengths of the grid's moves (the permuted spec's would swap the axes' lengths).
        geo.len = GRID_MOVE.map(|d| grid.len[d]);
        geo.lenq = GRID_MOVE.map(|d| grid.lenq[d]);
        SearchLayout {
            geo,
            nxy: grid.nx * grid.ny,
        }
    }

    /// Search index of grid index `idx`.
    #[inline]
    pub(crate) fn to_search(&self, idx: usize) -> usize {
        let k = idx / self.nxy;
        let r = idx - k * self.nxy;
        r * self.geo.nx + k
    }

    /// Grid index of search index `p`.
    #[inline]
    pub(crate) fn to_grid(&self, p: usize) -> usize {
        let r = self.geo.div_nx.div(p);
        let k = p - r * self.geo.nx;
        k * self.nxy + r
    }

    /// Grid coordinates (i, j, k) of search index `p`.
    #[inline(always)]
    fn grid_coords(&self, p: usize) -> (usize, usize, usize) {
        let (k, i, j) = self.geo.coords(p);
        (i, j, k)
    }
}

/// Precomputed move tables for one grid.
#[derive(Debug, Clone)]
pub(crate) struct Geometry {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    /// Flat-index offset of each move.
    pub off: [isize; 26],
    /// Step length of each move, metres.
    pub len: [f64; 26],
    /// Step length of each move in integer units of `1/scale` metres.
    pub lenq: [u64; 26],
    /// In-grid move mask for each boundary code.
    valid: [u32; 64],
    /// Offsets of the first and last voxel of the nine 3-voxel row segments around a voxel.
    pub rows: [isize; 18],
    div_nx: FastDiv,
    div_ny: FastDiv,
}

/// Exact division of indices below 2^32 by a fixed divisor below 2^32 with one 64×64→128-bit
/// multiply: `n / d = ⌊n · m / 2^64⌋` for `m = ⌊(2^64 − 1) / d⌋ + 1` (Lemire, Kaser & Kurz 2019,
/// "Faster remainder by direct computation": exact whenever n and d fit in 32 bits). Grids are
/// limited to 2^31 voxels, so every flat index qualifies.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FastDiv {
    /// ⌊(2^64 − 1) / d⌋ + 1, which is 2^64 for d = 1 (hence u128).
    m: u128,
}

impl FastDiv {
    pub(crate) fn new(d: usize) -> FastDiv {
        assert!(d >= 1 && d <= u32::MAX as usize, "divisor {d} out of range");
        FastDiv {
            m: (u64::MAX / d as u64) as u128 + 1,
        }
    }

    #[inline(always)]
    pub(crate) fn div(self, n: usize) -> usize {
        debug_assert!(n <= u32::MAX as usize);
        ((n as u128 * self.m) >> 64) as usize
    }
}

impl Geometry {
    pub(crate) fn new(grid: &GridSpec) -> Geometry {
        let (nx, ny) = (grid.nx as isize, grid.ny as isize);
        let mut off = [0isize; 26];
        let mut len = [0f64; 26];
        for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
            off[d] = (dk as isize * ny + dj as isize) * nx + di as isize;
            len[d] = grid.step_length(di as i64, dj as i64, dk as i64);
        }
        // Units: the longest step maps into [2^31, 2^32), a power-of-two scale so that cell
        // sizes that are (dyadic) integers, like 100 m and 30 m, give exact integer steps.
        let longest = len.iter().copied().fold(0.0, f64::max);
        let p = 31 - longest.log2().floor() as i32;
        let scale = 2f64.powi(p);
        let lenq = len.map(|l| (l * scale).round() as u64);
        let mut valid = [0u32; 64];
        for (code, slot) in valid.iter_mut().enumerate() {
            let mut m = 0u32;
            for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
                let blocked = (di < 0 && code & 1 != 0)
                    || (di > 0 && code & 2 != 0)
                    || (dj < 0 && code & 4 != 0)
                    || (dj > 0 && code & 8 != 0)
                    || (dk < 0 && code & 16 != 0)
                    || (dk > 0 && code & 32 != 0);
                if !blocked {
                    m |= 1 << d;
                }
            }
            *slot = m;
        }
        let mut rows = [0isize; 18];
        for (n, (dk, dj)) in (-1isize..=1)
            .flat_map(|dk| (-1isize..=1).map(move |dj| (dk, dj)))
            .enumerate()
        {
            let centre = (dk * ny + dj) * nx;
            rows[2 * n] = centre - 1;
            rows[2 * n + 1] = centre + 1;
        }
        Geometry {
            nx: grid.nx,
            ny: grid.ny,
            nz: grid.nz,
            off,
            len,
            lenq,
            valid,
            rows,
            div_nx: FastDiv::new(grid.nx),
            div_ny: FastDiv::new(grid.ny),
        }
    }

    /// (i, j, k) of a flat index. Called once per expanded voxel, so the two divisions by the
    /// run-time `nx` and `ny` use precomputed reciprocals ([`FastDiv`]) instead of `div`.
    #[inline(always)]
    pub(crate) fn coords(&self, idx: usize) -> (usize, usize, usize) {
        let r = self.div_nx.div(idx);
        let k = self.div_ny.div(r);
        (idx - r * self.nx, r - k * self.ny, k)
    }

    /// Mask of the moves that stay inside the grid from (i, j, k).
    #[inline(always)]
    pub(crate) fn valid_mask(&self, i: usize, j: usize, k: usize) -> u32 {
        let code = (i == 0) as usize
            | ((i + 1 == self.nx) as usize) << 1
            | ((j == 0) as usize) << 2
            | ((j + 1 == self.ny) as usize) << 3
            | ((k == 0) as usize) << 4
            | ((k + 1 == self.nz) as usize) << 5;
        self.valid[code]
    }
}

/// Exact shortest length, on the *empty* 26-connected grid with the given step lengths, of a
/// displacement (dx, dy, dz) ≥ 0. `cls` = lengths of the steps with (horizontal axis, horizontal
/// diagonal, vertical, axis + vertical, diagonal + vertical). Since it is a true graph distance on
/// a supergraph of every obstacle grid (same edge weights), it is an admissible and exactly
/// consistent heuristic for the length.
///
/// Derivation: w.l.o.g. every step's components are 0 or the sign of the displacement. With p
/// horizontal-diagonal steps (p ≤ b = min(dx, dy)) there are q = dx + dy − 2p horizontal-axis
/// steps; the dz vertical components go greedily to the cheapest of: a diagonal step (+E−B), an
/// axis step (+C−A), a pure vertical step (+Z). The cost is piecewise linear in p, so its minimum
/// over [0, b] is at an end or a breakpoint: p = dz, p = dx + dy − dz, p = (dx + dy − dz)/2.
macro_rules! empty_grid_length {
    ($name:ident, $t:ty) => {
        #[inline]
        pub(crate) fn $name(dx: usize, dy: usize, dz: usize, cls: &[$t; 5]) -> $t {
            let (a, b) = if dx >= dy { (dx, dy) } else { (dy, dx) };
            let [la, lb, lz, lc, le] = *cls;
            let mut incs = [(le - lb, 0usize), (lc - la, 1usize), (lz, 2usize)];
            // Sort the three increments (ascending).
            if incs[0].0 > incs[1].0 {
                incs.swap(0, 1);
            }
            if incs[1].0 > incs[2].0 {
                incs.swap(1, 2);
            }
            if incs[0].0 > incs[1].0 {
                incs.swap(0, 1);
            }
            let eval = |p: usize| -> $t {
                let q = a + b - 2 * p;
                let caps = [p, q, usize::MAX];
                let mut left = dz;
                let mut total = (p as $t) * lb + (q as $t) * la;
                for &(inc, which) in &incs {
                    let take = left.min(caps[which]);
                    total += (take as $t) * inc;
                    left -= take;
                }
                total
            };
            let s = (a + b) as i64 - dz as i64;
            let cands = [
                0i64,
                b as i64,
                dz as i64,
                s,
                s.div_euclid(2),
                s.div_euclid(2) + 1,
            ];
            let mut best = eval(b);
            for c in cands {
                let p = c.clamp(0, b as i64) as usize;
                let v = eval(p);
                if v < best {
                    best = v;
                }
            }
            best
        }
    };
}
#[cfg(test)]
empty_grid_length!(empty_len_f64, f64);
empty_grid_length!(empty_len_u64, u64);

pub(crate) fn classes<T: Copy>(t: &[T; 26]) -> [T; 5] {
    [
        t[dir_index(1, 0, 0)],
        t[dir_index(1, 1, 0)],
        t[dir_index(0, 0, 1)],
        t[dir_index(1, 0, 1)],
        t[dir_index(1, 1, 1)],
    ]
}

// ---------------------------------------------------------------------------------------------
// Voxel admission (restricted searches)

/// Which voxels a search may enter besides the finite-cost test.
pub(crate) trait Admit: Sync {
    fn admits(&self, v: usize) -> bool;
}

/// Every finite-cost voxel.
pub(crate) struct All;
impl Admit for All {
    #[inline(always)]
    fn admits(&self, _v: usize) -> bool {
        true
    }
}

/// Only voxels whose bit is set, plus the goal (always open).
pub(crate) struct Bits<'a> {
    pub bits: &'a [u64],
    pub goal: usize,
}
impl Admit for Bits<'_> {
    #[inline(always)]
    fn admits(&self, v: usize) -> bool {
        v == self.goal || (self.bits[v >> 6] >> (v & 63)) & 1 != 0
    }
}

// ---------------------------------------------------------------------------------------------
// f64 objectives

/// Edge weight of the f64 objectives; used by the search and by `path_cost`, so both compute
/// bit-identical sums.
pub(crate) trait Edge {
    fn w(&self, cu: f64, cv: f64, d: usize) -> f64;
}

/// Vertex objective: cost of the voxel entered + λ·length.
pub(crate) struct VertexEdge {
    pub lam: [f64; 26],
}
impl Edge for VertexEdge {
    #[inline(always)]
    fn w(&self, _cu: f64, cv: f64, d: usize) -> f64 {
        cv + self.lam[d]
    }
}

/// Exposure objective: ½(c(u)+c(v))·length/speed + λ·length.
pub(crate) struct ExposureEdge {
    pub coef: [f64; 26],
    pub lam: [f64; 26],
}
impl Edge for ExposureEdge {
    #[inline(always)]
    fn w(&self, cu: f64, cv: f64, d: usize) -> f64 {
        (cu + cv) * self.coef[d] + self.lam[d]
    }
}

impl VertexEdge {
    pub(crate) fn new(geo: &Geometry, lambda: f64) -> Self {
        VertexEdge {
            lam: geo.len.map(|l| lambda * l),
        }
    }
}
impl ExposureEdge {
    pub(crate) fn new(geo: &Geometry, speed: f64, lambda: f64) -> Self {
        ExposureEdge {
            coef: geo.len.map(|l| 0.5 * l / speed),
            lam: geo.len.map(|l| lambda * l),
        }
    }
}

/// A* heuristic of the f64 objectives.
pub(crate) trait Heuristic {
    fn h(&self, i: usize, j: usize, k: usize) -> f64;
}

/// h = 0 (Dijkstra).
pub(crate) struct Zero;
impl Heuristic for Zero {
    #[inline(always)]
    fn h(&self, _: usize, _: usize, _: usize) -> f64 {
        0.0
    }
}

/// h = per_step · (Chebyshev steps to go) + per_metre · (straight-line metres to go). Each term
/// is a consistent lower bound of its part of the cost (every move enters one voxel and changes
/// the Chebyshev distance by at most 1; a move's length is the Euclidean length of its
/// displacement, so the triangle inequality holds), so their sum is too. The straight line is
/// used rather than the exact empty-grid length (`empty_len_f64`, up to ~8 % larger) because
/// it costs one square root per push instead of a small optimisation.
pub(crate) struct LowerBound {
    pub goal: (usize, usize, usize),
    pub per_step: f64,
    pub per_metre: f64,
    pub l_xy: f64,
    pub l_z: f64,
}
impl LowerBound {
    pub(crate) fn new(
        grid: &GridSpec,
        goal: (usize, usize, usize),
        per_step: f64,
        per_metre: f64,
    ) -> Self {
        LowerBound {
            goal,
            per_step,
            per_metre,
            l_xy: grid.l_xy_m,
            l_z: grid.l_z_m,
        }
    }
}
impl Heuristic for LowerBound {
    #[inline(always)]
    fn h(&self, i: usize, j: usize, k: usize) -> f64 {
        let dx = i.abs_diff(self.goal.0);
        let dy = j.abs_diff(self.goal.1);
        let dz = k.abs_diff(self.goal.2);
        let steps = dx.max(dy).max(dz) as f64;
        let (x, y, z) = (
            dx as f64 * self.l_xy,
            dy as f64 * self.l_xy,
            dz as f64 * self.l_z,
        );
        self.per_step * steps + self.per_metre * (x * x + y * y + z * z).sqrt()
    }
}

/// Result of a search core.
pub(crate) enum Outcome {
    Found {
        cost_bits: u128,
        expanded: usize,
    },
    Exhausted,
    /// Every voxel of the [`Targets`] was expanded (a tree's early stop).
    Targets,
}

/// Voxels a tree search stops after: once the last of them is expanded, every label up to
/// theirs is final (the tree's paths to them are read off those).
pub(crate) struct Targets {
    /// One bit per search index.
    bits: Vec<u64>,
    /// Targets not yet expanded.
    left: usize,
}

impl Targets {
    /// The grid indices `voxels` (repeats allowed) as targets of a search on `geo`.
    pub(crate) fn new(geo: &Geometry, voxels: impl IntoIterator<Item = usize>) -> Targets {
        let layout = SearchLayout::new(geo);
        let len = geo.nx * geo.ny * geo.nz;
        let mut t = Targets {
            bits: vec![0; len.div_ceil(64)],
            left: 0,
        };
        for v in voxels.into_iter().filter(|&v| v < len) {
            let v = layout.to_search(v);
            let (w, b) = (v >> 6, 1u64 << (v & 63));
            if t.bits[w] & b == 0 {
                t.bits[w] |= b;
                t.left += 1;
            }
        }
        t
    }

    /// `u` (a search index) is expanded: true when it was the last target.
    #[inline]
    fn expanded(&mut self, u: usize) -> bool {
        if (self.bits[u >> 6] >> (u & 63)) & 1 != 0 {
            self.left -= 1;
            return self.left == 0;
        }
        false
    }
}

/// Scratch state of the f64 searches.
///
/// One 16-byte record per voxel, `[label, cost]`, stored column by column ([`SearchLayout`]):
/// the search reads a neighbour's state and cost from one cache line instead of three arrays (the search is memory-bound: on 4.3 M voxels the
/// profile is dominated by the loads of neighbour records). `label` is the `f64` path cost's bit
/// pattern (non-negative, so its sign bit is free) with bit 63 = closed; [`UNREACHED_LABEL`] is a NaN
/// pattern above every finite label, so "unreached" needs no separate test. Obstacles and voxels
/// outside a search mask are written as closed when the records are filled, so the inner loop
/// has a single "closed?" branch and no mask or obstacle test. There is no parent array: the
/// path is recovered by finding, at each voxel, a neighbour whose label plus the edge weight is
/// bit-identical to this voxel's label (see [`F64State::path`]).
#[derive(Debug, Default)]
pub(crate) struct F64State {
    /// The records, by search index.
    pub node: Vec<[u64; 2]>,
    /// The layout of the last search's grid.
    pub(super) layout: Option<SearchLayout>,
    pub heap: RadixHeap<u64>,
    pub buckets: BucketQueue,
    /// The bidirectional search's backward labels (by search index) and queue (`bidi.rs`).
    pub(super) back: Vec<u64>,
    pub(super) back_buckets: BucketQueue,
    /// What the last bidirectional search did (zero after any other search).
    pub(crate) bidi: super::bidi::BidiStats,
}

/// Hint the CPU to load the 3×3 row segments around voxel `v` (a no-op off x86-64). Addresses
/// outside the array are only computed (wrapping) and prefetched, never dereferenced.
#[inline(always)]
pub(super) fn prefetch_neighbourhood<T>(node: &[T], geo: &Geometry, v: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let base = node.as_ptr();
        for &o in &geo.rows {
            let p = base.wrapping_offset(v as isize + o) as *const i8;
            // SAFETY: prefetch never faults and does not dereference in the language sense.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (node, geo, v);
}

/// Run the relaxation macro `$relax` for every move of `$mask` (search move indices): unrolled
/// into 26 copies with constant move indices for an interior voxel (all moves), a loop over the
/// set bits otherwise. A macro, so that the copies get constant indices (a closure was left as
/// a call per move on the boundary path).
macro_rules! each_move {
    ($mask:expr, $relax:ident) => {{
        let mask: u32 = $mask;
        if mask == $crate::planner::search::FULL {
            $relax!(0);
            $relax!(1);
            $relax!(2);
            $relax!(3);
            $relax!(4);
            $relax!(5);
            $relax!(6);
            $relax!(7);
            $relax!(8);
            $relax!(9);
            $relax!(10);
            $relax!(11);
            $relax!(12);
            $relax!(13);
            $relax!(14);
            $relax!(15);
            $relax!(16);
            $relax!(17);
            $relax!(18);
            $relax!(19);
            $relax!(20);
            $relax!(21);
            $relax!(22);
            $relax!(23);
            $relax!(24);
            $relax!(25);
        } else {
            let mut bits = mask;
            while bits != 0 {
                let d = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                $relax!(d);
            }
        }
    }};
}
pub(super) use each_move;

/// Hint the CPU to load element `v` of `data` (a no-op off x86-64; never dereferenced).
#[inline(always)]
pub(super) fn prefetch<T>(data: &[T], v: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = data.as_ptr().wrapping_add(v) as *const i8;
        // SAFETY: prefetch never faults and does not dereference in the language sense.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, v);
}

/// Closed flag (bit 63) of an f64 label.
pub(super) const CLOSED_BIT: u64 = 1 << 63;
/// Near-obstacle flag (bit 63, the sign bit) of a free voxel's cost word.
pub(super) const NEAR_BIT: u64 = 1 << 63;
/// Cost word of an obstacle record (+inf; free costs are finite, with or without [`NEAR_BIT`]).
pub(super) const OBSTACLE_COST: u64 = 0x7FF0_0000_0000_0000;

/// The allowed moves among `valid` from voxel `u` next to an obstacle: the obstacle pattern of
/// its in-grid neighbours (`blocked(v)`), through [`safe_mask`]. Out of line: it runs only next
/// to obstacles.
#[inline(never)]
fn safe_moves(geo: &Geometry, u: usize, valid: u32, blocked: impl Fn(usize) -> bool) -> u32 {
    let mut pattern = 0u32;
    let mut bits = valid;
    while bits != 0 {
        let d = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        if blocked((u as isize + geo.off[d]) as usize) {
            pattern |= 1 << d;
        }
    }
    valid & safe_mask(pattern)
}

/// [`safe_moves`] on the f64 records (obstacles carry [`OBSTACLE_COST`]).
pub(super) fn safe_moves_f64(node: &[[u64; 2]], geo: &Geometry, u: usize, valid: u32) -> u32 {
    safe_moves(geo, u, valid, |v| node[v][1] == OBSTACLE_COST)
}

/// The search moves allowed from voxel `u` (search index, search coordinates `abc`, cost word
/// `word`): the in-grid moves, through [`safe_moves_f64`] next to an obstacle. Safe moves are
/// symmetric, so they are also the moves by which `u` is entered.
#[inline(always)]
pub(super) fn moves_f64(
    node: &[[u64; 2]],
    geo: &Geometry,
    u: usize,
    (a, b, c): (usize, usize, usize),
    word: u64,
) -> u32 {
    let valid = geo.valid_mask(a, b, c);
    if word & NEAR_BIT != 0 {
        safe_moves_f64(node, geo, u, valid)
    } else {
        valid
    }
}

/// [`safe_moves`] reading obstacles from the cost slice (the distance objective).
pub(crate) fn safe_moves_cost(cost: &[f64], geo: &Geometry, u: usize, valid: u32) -> u32 {
    safe_moves(geo, u, valid, |v| super::moves::is_obstacle(cost[v]))
}

/// Label of a voxel not reached yet: a NaN bit pattern, above every finite label's bits.
pub(super) const UNREACHED_LABEL: u64 = 0x7FFF_FFFF_FFFF_FFFF;

impl F64State {
    /// Fill the records from the costs, the near-obstacle bits and the admission rule. A free
    /// voxel outside the mask keeps its cost (closed, so never relaxed): only obstacles carry
    /// [`OBSTACLE_COST`], which the safe-move test reads.
    /// `start` is a search index; `cost`, `near` and `admit` are by grid index.
    pub(super) fn fill<A: Admit>(
        &mut self,
        grid: &Geometry,
        cost: &[f64],
        near: &[u64],
        start: usize,
        admit: &A,
    ) {
        let n = cost.len();
        self.node.clear();
        self.node.reserve(n);
        let (nxy, nz) = (grid.nx * grid.ny, grid.nz);
        // Column by column: the nz layers of column r = j·nx + i are grid indices r + k·nxy.
        // Blocks of columns in parallel: the first search in a process also pays the page faults
        // of its records here, which the kernel then serves on every core.
        const COLUMNS: usize = 4096;
        self.node.spare_capacity_mut()[..n]
            .par_chunks_mut(COLUMNS * nz)
            .enumerate()
            .for_each(|(block, recs)| {
                for (c, column) in recs.chunks_mut(nz).enumerate() {
                    let r = block * COLUMNS + c;
                    for (k, rec) in column.iter_mut().enumerate() {
                        let idx = r + k * nxy;
                        let c = cost[idx];
                        rec.write(if c < f64::INFINITY {
                            let nb = near.get(idx >> 6).map_or(0, |w| (w >> (idx & 63)) & 1);
                            let bits = c.to_bits() | nb << 63;
                            if admit.admits(idx) {
                                [UNREACHED_LABEL, bits]
                            } else {
                                [CLOSED_BIT | UNREACHED_LABEL, bits]
                            }
                        } else {
                            [CLOSED_BIT | UNREACHED_LABEL, OBSTACLE_COST]
                        });
                    }
                }
            });
        // SAFETY: the loop above wrote every one of the first n records (n = nxy·nz: the blocks
        // of nz-record columns cover them all).
        unsafe { self.node.set_len(n) };
        self.node[start][0] = UNREACHED_LABEL;
    }

    /// Dijkstra (with `Zero`) or A* (closed set, no re-opening: the heuristics are consistent).
    /// `buckets` = a [`BucketQueue::layout`] to use Dial's bucket queue (Dijkstra only: its
    /// keys are the labels) instead of the radix heap.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run<E: Edge, H: Heuristic, A: Admit>(
        &mut self,
        geo: &Geometry,
        cost: &[f64],
        near: &[u64],
        start: usize,
        goal: usize,
        edge: &E,
        heur: &H,
        admit: &A,
        buckets: Option<(f64, usize)>,
        mut targets: Option<&mut Targets>,
    ) -> Outcome {
        let layout = SearchLayout::new(geo);
        let start = layout.to_search(start);
        // A goal outside the grid (a tree's usize::MAX) stays one.
        let goal = if goal < cost.len() {
            layout.to_search(goal)
        } else {
            usize::MAX
        };
        self.fill(geo, cost, near, start, admit);
        let layout = self.layout.insert(layout);
        self.bidi = Default::default();
        match buckets {
            Some((inv, count)) => {
                self.buckets.reset(inv, count);
                self.heap.clear();
                search_f64(
                    &mut self.node,
                    &mut self.buckets,
                    layout,
                    start,
                    goal,
                    edge,
                    heur,
                    targets.as_deref_mut(),
                )
            }
            None => {
                self.heap.clear();
                search_f64(
                    &mut self.node,
                    &mut self.heap,
                    layout,
                    start,
                    goal,
                    edge,
                    heur,
                    targets.as_deref_mut(),
                )
            }
        }
    }

    /// Largest number of queue entries held during the last search.
    pub(crate) fn queue_peak(&self) -> usize {
        self.heap.peak().max(
            self.buckets.peak()
                + if self.bidi.backward > 0 {
                    self.back_buckets.peak()
                } else {
                    0
                },
        )
    }
}

/// The search loop of [`F64State::run`] over any frontier. Voxels are search indices, moves
/// search moves; the edge weight and the heuristic are given the grid move and grid coordinates.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn search_f64<E: Edge, H: Heuristic, Q: Frontier>(
    node: &mut [[u64; 2]],
    heap: &mut Q,
    layout: &SearchLayout,
    start: usize,
    goal: usize,
    edge: &E,
    heur: &H,
    mut targets: Option<&mut Targets>,
) -> Outcome {
    let geo = &layout.geo;
    {
        node[start][0] = 0f64.to_bits();
        let (si, sj, sk) = layout.grid_coords(start);
        heap.push(heur.h(si, sj, sk).to_bits(), start as u32);
        let mut expanded = 0usize;
        while let Some(u) = heap.pop() {
            let u = u as usize;
            let [lu, cu_word] = node[u];
            if lu & CLOSED_BIT != 0 {
                continue; // stale entry
            }
            node[u][0] = lu | CLOSED_BIT;
            expanded += 1;
            if u == goal {
                return Outcome::Found {
                    cost_bits: lu as u128,
                    expanded,
                };
            }
            if let Some(t) = targets.as_deref_mut() {
                if t.expanded(u) {
                    return Outcome::Targets;
                }
            }
            expand_f64(node, heap, geo, u, lu, cu_word, edge, heur);
        }
        Outcome::Exhausted
    }
}

/// Relax the moves of voxel `u` (search index, label bits `lu`, cost word `cu_word`), just
/// closed by a search over `heap`: the body of [`search_f64`]'s loop, shared with the
/// bidirectional search's forward side (`bidi.rs`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn expand_f64<E: Edge, H: Heuristic, Q: Frontier>(
    node: &mut [[u64; 2]],
    heap: &mut Q,
    geo: &Geometry,
    u: usize,
    lu: u64,
    cu_word: u64,
    edge: &E,
    heur: &H,
) {
    let du = f64::from_bits(lu);
    let cu = f64::from_bits(cu_word & !NEAR_BIT);
    let (a, b, c) = geo.coords(u);
    let (i, j, k) = (b, c, a);
    // The search is bound by the latency of loading neighbour records: start loading the
    // neighbourhood of the next voxel to expand while this one's is processed.
    if let Some(next) = heap.peek_ahead() {
        prefetch_neighbourhood(node, geo, next as usize);
    }
    // A macro rather than a closure, so that the interior case below unrolls into 26
    // copies with constant move indices (a closure was left as a call per move on the
    // boundary path).
    macro_rules! relax {
        ($d:expr) => {{
            let d: usize = $d;
            let v = (u as isize + geo.off[d]) as usize;
            // SAFETY: `d` is an in-grid move from `u` (interior voxel or set bit of the
            // valid-move mask), so `v < n` = the length of `node`.
            let rec = unsafe { node.get_unchecked_mut(v) };
            let lv = rec[0];
            // Closed: expanded, obstacle or outside the mask.
            if lv & CLOSED_BIT == 0 {
                let cv = f64::from_bits(rec[1] & !NEAR_BIT);
                let gd = GRID_MOVE[d];
                let nd = (du + edge.w(cu, cv, gd)).to_bits();
                if nd < lv {
                    rec[0] = nd;
                    let (di, dj, dk) = MOVES[gd];
                    let hv = heur.h(
                        (i as isize + di as isize) as usize,
                        (j as isize + dj as isize) as usize,
                        (k as isize + dk as isize) as usize,
                    );
                    let key_of = |l: u64| {
                        if hv == 0.0 {
                            l
                        } else {
                            (f64::from_bits(l) + hv).to_bits()
                        }
                    };
                    let key = key_of(nd);
                    // A queued voxel (its old key computed as it was pushed) may keep
                    // its entry.
                    if lv == UNREACHED_LABEL || !heap.keeps(key_of(lv), key) {
                        heap.push(key, v as u32);
                    }
                }
            }
        }};
    }
    each_move!(moves_f64(node, geo, u, (a, b, c), cu_word), relax);
}

impl F64State {
    /// The path start..=goal, by walking back over exact predecessors: a reached neighbour `u`
    /// of `v` with `label(u) + w(u, v) == label(v)` bit for bit. The voxel that last lowered
    /// `label(v)` is one, so one always exists, and any one gives a path of exactly the found
    /// cost. Labels strictly decrease along the walk except over zero-weight edges (zero cost and
    /// λ = 0), where a depth-first search with a visited set avoids cycling.
    ///
    /// `start`, `goal` and the path are grid indices. The neighbours are tried in the grid's move
    /// order, so the path does not depend on the records' layout.
    pub(crate) fn path<E: Edge>(&self, edge: &E, start: usize, goal: usize) -> Vec<usize> {
        let layout = self.layout.as_ref().expect("a search ran");
        let geo = &layout.geo;
        let (start, goal) = (layout.to_search(start), layout.to_search(goal));
        let label = |v: usize| self.node[v][0] & !CLOSED_BIT;
        let mut stack: Vec<(usize, u32)> = vec![(goal, 0)];
        let mut visited = std::collections::HashSet::new();
        visited.insert(goal);
        while let Some(&mut (v, ref mut tried)) = stack.last_mut() {
            if v == start {
                break;
            }
            let (a, b, c) = geo.coords(v);
            let cv_word = self.node[v][1];
            let cv = f64::from_bits(cv_word & !NEAR_BIT);
            // Safe moves are symmetric: u → v is allowed iff v → u is.
            let valid = moves_f64(&self.node, geo, v, (a, b, c), cv_word);
            // Bits of grid moves from here on.
            let mut bits = grid_move_mask(valid) & !*tried;
            let mut next = None;
            while bits != 0 {
                let d = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                *tried |= 1 << d;
                let u = (v as isize + geo.off[SEARCH_MOVE[d]]) as usize;
                let lu = label(u);
                if lu == UNREACHED_LABEL || visited.contains(&u) {
                    continue;
                }
                let cu = f64::from_bits(self.node[u][1] & !NEAR_BIT);
                // The move from u to v is the opposite of d: index 25 - d.
                if (f64::from_bits(lu) + edge.w(cu, cv, 25 - d)).to_bits() == label(v) {
                    next = Some(u);
                    break;
                }
            }
            match next {
                Some(u) => {
                    visited.insert(u);
                    stack.push((u, 0));
                }
                None => {
                    stack.pop();
                }
            }
        }
        assert!(
            !stack.is_empty(),
            "exact predecessors always lead back to the start"
        );
        let mut path: Vec<usize> = stack.into_iter().map(|(v, _)| layout.to_grid(v)).collect();
        path.reverse();
        path
    }

    /// The label (path cost bits) of voxel `v` (grid index) after the last search, None when
    /// not reached.
    pub(crate) fn label_bits(&self, v: usize) -> Option<u64> {
        let layout = self.layout.as_ref().expect("a search ran");
        let l = self.node[layout.to_search(v)][0] & !CLOSED_BIT;
        (l != UNREACHED_LABEL).then_some(l)
    }

    /// True when the last search expanded grid index `v` (or `v` is an obstacle or masked out).
    pub(crate) fn is_closed(&self, v: usize) -> bool {
        let layout = self.layout.as_ref().expect("a search ran");
        self.node[layout.to_search(v)][0] & CLOSED_BIT != 0
    }

    /// The largest label reached by the last search (0 when none).
    pub(crate) fn max_label(&self) -> f64 {
        self.node
            .iter()
            .map(|r| r[0] & !CLOSED_BIT)
            .filter(|&l| l != UNREACHED_LABEL)
            .map(f64::from_bits)
            .fold(0f64, f64::max)
    }

    /// Number of voxels reached by the last search.
    pub(crate) fn reached(&self) -> usize {
        self.node
            .iter()
            .filter(|r| r[0] & !CLOSED_BIT != UNREACHED_LABEL)
            .count()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_div_is_exact() {
        let ns = [
            0usize,
            1,
            2,
            3,
            599,
            600,
            601,
            4_319_999,
            1 << 31,
            u32::MAX as usize - 1,
        ];
        for d in (1usize..700).chain([1200, 65_535, 65_536, 1 << 31, u32::MAX as usize]) {
            let f = super::FastDiv::new(d);
            for &n in &ns {
                for n in [n, n.saturating_sub(d), (n / d) * d, (n / d) * d + d - 1] {
                    let n = n.min(u32::MAX as usize);
                    assert_eq!(f.div(n), n / d, "{n} / {d}");
                }
            }
        }
    }

    use super::*;

    #[test]
    fn dir_index_matches_moves() {
        for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
            assert_eq!(dir_index(di as i64, dj as i64, dk as i64), d);
            assert_eq!(MOVES[25 - d], (-di, -dj, -dk));
        }
    }

    /// The closed form equals a brute-force Dijkstra on the empty grid.
    #[test]
    fn empty_grid_length_is_exact() {
        for &(lxy, lz) in &[
            (100.0, 30.0),
            (1.0, 1.0),
            (10.0, 50.0),
            (20.0, 10.0),
            (1.0, 0.05),
        ] {
            let grid = GridSpec {
                nx: 7,
                ny: 5,
                nz: 6,
                l_xy_m: lxy,
                l_z_m: lz,
            };
            let geo = Geometry::new(&grid);
            let cls = classes(&geo.lenq);
            // Bellman-Ford style relaxation from voxel (0,0,0), integer lengths.
            let n = grid.len();
            let mut dist = vec![u64::MAX; n];
            dist[0] = 0;
            let mut changed = true;
            while changed {
                changed = false;
                for u in 0..n {
                    if dist[u] == u64::MAX {
                        continue;
                    }
                    let (i, j, k) = geo.coords(u);
                    let mut bits = geo.valid_mask(i, j, k);
                    while bits != 0 {
                        let d = bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        let v = (u as isize + geo.off[d]) as usize;
                        if dist[u] + geo.lenq[d] < dist[v] {
                            dist[v] = dist[u] + geo.lenq[d];
                            changed = true;
                        }
                    }
                }
            }
            for v in 0..n {
                let (i, j, k) = geo.coords(v);
                assert_eq!(
                    empty_len_u64(i, j, k, &cls),
                    dist[v],
                    "{lxy}/{lz} at {i},{j},{k}"
                );
                let f = empty_len_f64(i, j, k, &classes(&geo.len));
                let scale = geo.lenq[0] as f64 / geo.len[0];
                assert!((f - dist[v] as f64 / scale).abs() <= 1e-6 * f.max(1.0));
            }
        }
    }

    #[test]
    fn search_moves_are_the_grid_moves_with_axes_permuted() {
        for (d, &(di, dj, dk)) in MOVES.iter().enumerate() {
            assert_eq!(MOVES[SEARCH_MOVE[d]], (dk, di, dj));
            assert_eq!(GRID_MOVE[SEARCH_MOVE[d]], d);
            // Opposite moves stay opposite.
            assert_eq!(SEARCH_MOVE[25 - d], 25 - SEARCH_MOVE[d]);
            assert_eq!(grid_move_mask(1 << SEARCH_MOVE[d]), 1 << d);
        }
        assert_eq!(grid_move_mask(FULL), FULL);
    }

    /// The column-by-column layout is a bijection of the flat indices whose move tables reach the
    /// same neighbours, with the same in-grid moves and step lengths, as the grid's own.
    #[test]
    fn search_layout_matches_the_grid() {
        for (nx, ny, nz) in [(5, 4, 3), (1, 3, 2), (4, 1, 1), (3, 3, 7)] {
            let grid = GridSpec {
                nx,
                ny,
                nz,
                l_xy_m: 10.0,
                l_z_m: 4.0,
            };
            let geo = Geometry::new(&grid);
            let lay = SearchLayout::new(&geo);
            let n = grid.len();
            let mut seen = vec![false; n];
            for idx in 0..n {
                let p = lay.to_search(idx);
                assert!(p < n && !seen[p], "{nx}×{ny}×{nz}: {idx} → {p}");
                seen[p] = true;
                assert_eq!(lay.to_grid(p), idx);
                let (i, j, k) = geo.coords(idx);
                assert_eq!(lay.grid_coords(p), (i, j, k));
                assert_eq!(p, (j * nx + i) * nz + k);
                let (a, b, c) = lay.geo.coords(p);
                let valid = geo.valid_mask(i, j, k);
                assert_eq!(grid_move_mask(lay.geo.valid_mask(a, b, c)), valid);
                let mut bits = valid;
                while bits != 0 {
                    let d = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let e = SEARCH_MOVE[d];
                    let v = (idx as isize + geo.off[d]) as usize;
                    assert_eq!((p as isize + lay.geo.off[e]) as usize, lay.to_search(v));
                    assert_eq!(lay.geo.len[e].to_bits(), geo.len[d].to_bits());
                    assert_eq!(lay.geo.lenq[e], geo.lenq[d]);
                }
            }
        }
    }

    #[test]
    fn boundary_masks() {
        let grid = GridSpec {
            nx: 3,
            ny: 1,
            nz: 2,
            l_xy_m: 1.0,
            l_z_m: 1.0,
        };
        let geo = Geometry::new(&grid);
        // (0,0,0): can move +i and +k only: (1,0,0), (0,0,1), (1,0,1).
        assert_eq!(geo.valid_mask(0, 0, 0).count_ones(), 3);
        assert_eq!(geo.valid_mask(1, 0, 1).count_ones(), 5);
        let g2 = GridSpec {
            nx: 4,
            ny: 4,
            nz: 4,
            l_xy_m: 1.0,
            l_z_m: 1.0,
        };
        assert_eq!(Geometry::new(&g2).valid_mask(1, 2, 1), FULL);
    }
}
