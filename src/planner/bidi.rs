//! Bidirectional Dijkstra that gives exactly one-way Dijkstra's answer: the same cost bits and
//! the same path, at a fraction of the settled voxels on large grids.
//!
//! Why not a textbook bidirectional search: its answer is a path of optimal cost, but it is
//! not necessarily the path one-way Dijkstra gives (the path is read off the labels, see
//! [`F64State::path`], and backward labels round differently), and a batch flight must get
//! exactly the path a single `plan` gives it (one Dijkstra tree per origin). So the backward
//! search here only *prunes* the forward one, and every label the path is read from is a
//! forward Dijkstra label computed exactly as one-way Dijkstra computes it.
//!
//! Three phases, on Dial's bucket queue (edge weights ≥ `w_min > 0`):
//! 1. The forward search from the start and a backward search from the goal settle whole
//!    buckets in turn, the side with the lower bucket first (so both reach about half the
//!    optimum), except that the backward side never settles more voxels than the forward one
//!    (a goal in a cheap area would flood it). A voxel settled by the backward search that already has a forward label gives
//!    an upper bound `μ` of the optimum. They stop once the two current buckets' floors add up
//!    to `μ`, or when the forward search settles the goal (then it *was* one-way Dijkstra).
//! 2. The forward search goes on alone, but expands a voxel `u` only when
//!    `label(u) + lb(u) ≤ μ·(1 + 2^-18)`, where `lb(u)` is `u`'s backward label when the
//!    backward search settled it, else the floor of its last bucket (no unsettled voxel is
//!    closer to the goal). The other voxels are dropped unexpanded; it stops when it settles
//!    the goal.
//! 3. [`F64State::path`] walks back from the goal over exact predecessors, as after one-way.
//!
//! Why it is exact. Let `L` be one-way Dijkstra's (floating-point) labels. The walk at a path
//! voxel `v` takes the first neighbour `u` (grid move order) with `label(u) + w(u, v) == L(v)`.
//! A recorded label is never below `L` and rounding is monotone, so a neighbour passes with its
//! recorded label only if it passes with `L(u)`; and every `u` that passes with `L(u)` (an
//! "fp-predecessor") has `L(u) ≤ L(v) − w_min`, so one-way Dijkstra settled it before the goal's
//! bucket and recorded exactly `L(u)`. It remains to show that this search also records exactly
//! `L(u)` for every fp-predecessor chain ending at the goal. Such a chain is a real path whose
//! floating-point sum is the optimum `μ*`; summing `n ≤ 2^31` non-negative terms is off by a
//! relative `γ ≤ 2^-22` at most, so every voxel `x` on it has, with the backward label `B(x)` a
//! complete backward search would give it, `L(x) + B(x) ≤ (1 + γ)²/((1 − γ)²(1 − 2^-53))·μ ≤
//! μ·(1 + 2^-20)` for the `μ` of phase 1 (itself the rounded sum of a forward and a backward
//! label along one real path, so at least `μ*` less the same relative error). `lb(x) ≤ B(x)`,
//! so phase 2 never drops `x` once its label is `L(x)` — and by induction along the chain
//! (each link adds at least `w_min`, four buckets) its predecessor was expanded with its exact
//! label first. The `2^-18` slack leaves a factor of four to spare.
//!
//! Cost: a backward label per voxel (8 bytes; the backward search reads the cost word and the
//! near-obstacle bit from the forward records, and a safe move is safe from either end). On
//! the 48 M-voxel city corner to corner (see the README's Scale section) it settles about 0.6
//! of one-way's voxels.

use super::queue::{BucketQueue, Frontier};
use super::search::each_move;
use super::search::{
    expand_f64, moves_f64, prefetch, prefetch_neighbourhood, search_f64, All, Edge, F64State,
    Geometry, Outcome, SearchLayout, Zero, CLOSED_BIT, GRID_MOVE, NEAR_BIT, OBSTACLE_COST,
    UNREACHED_LABEL,
};
use rayon::prelude::*;

/// Relative slack of phase 2's bound (module docs: four times the rounding it must absorb).
const SLACK: f64 = 1.0 / (1u64 << 18) as f64;

/// A backward label word: `UNREACHED_LABEL − label bits`, so that an unreached voxel is 0 (a
/// zeroed page) and a lower label is a larger word; [`CLOSED_BIT`] once settled.
const BACK_UNREACHED: u64 = 0;

/// The word of backward label bits `l`.
#[inline(always)]
fn back_word(l: u64) -> u64 {
    UNREACHED_LABEL - l
}

/// The label bits of a backward word (closed or not).
#[inline(always)]
fn back_label(w: u64) -> u64 {
    UNREACHED_LABEL - (w & !CLOSED_BIT)
}

/// Bits of +inf, above every finite label's.
const INFINITY_BITS: u64 = 0x7FF0_0000_0000_0000;

/// What one bidirectional search did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct BidiStats {
    /// Voxels settled by the forward search (both phases).
    pub forward: usize,
    /// Voxels settled by the backward search.
    pub backward: usize,
    /// Forward pops dropped by phase 2's bound.
    pub pruned: usize,
}

impl F64State {
    /// Dijkstra from `start` to `goal` (grid indices) on Dial's buckets `(1/δ, count)`, by the
    /// bidirectional search of the module docs: the same outcome (cost bits) and, through
    /// [`F64State::path`], the same path as [`F64State::run`] with [`Zero`] and the same
    /// buckets. `expanded` counts the voxels settled by both sides.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run_bidi<E: Edge>(
        &mut self,
        grid: &Geometry,
        cost: &[f64],
        near: &[u64],
        start: usize,
        goal: usize,
        edge: &E,
        (inv, count): (f64, usize),
    ) -> Outcome {
        let layout = SearchLayout::new(grid);
        let (start, goal) = (layout.to_search(start), layout.to_search(goal));
        self.fill(grid, cost, near, start, &All);
        let layout = self.layout.insert(layout);
        self.heap.clear();
        self.buckets.reset(inv, count);
        self.bidi = BidiStats::default();
        if start == goal || self.node[goal][0] & CLOSED_BIT != 0 {
            // Nothing to meet: one-way gives the answer (found at once, or exhausted).
            return search_f64(
                &mut self.node,
                &mut self.buckets,
                layout,
                start,
                goal,
                edge,
                &Zero,
                None,
            );
        }
        // Backward labels, encoded so that a zeroed word is an unreached voxel (`back_word`):
        // the kernel's zeroed pages, touched once on both cores so that the backward search
        // does not pay their page faults one by one. On the city corner to corner the touch
        // took 0.12 s and saved 0.3–0.4 s of backward search; filling the words with the
        // forward records' closed bits instead cost 0.7–0.9 s.
        // A reused workspace clears its words in place (no new page faults).
        if self.back.len() != self.node.len() {
            self.back = Vec::new();
            self.back = vec![BACK_UNREACHED; self.node.len()];
        }
        self.back
            .par_chunks_mut(1 << 16)
            .for_each(|c| c.fill(BACK_UNREACHED));
        self.back_buckets.reset(inv, count);
        let (outcome, stats) = bidi_core(
            &mut self.node,
            &mut self.back,
            &mut self.buckets,
            &mut self.back_buckets,
            &layout.geo,
            start,
            goal,
            edge,
        );
        self.bidi = stats;
        outcome
    }
}

/// The three phases of the module docs on filled records (search indices).
#[allow(clippy::too_many_arguments)]
fn bidi_core<E: Edge>(
    node: &mut [[u64; 2]],
    back: &mut [u64],
    fwd: &mut BucketQueue,
    bwd: &mut BucketQueue,
    geo: &Geometry,
    start: usize,
    goal: usize,
    edge: &E,
) -> (Outcome, BidiStats) {
    let inv = fwd.inv_width();
    let mut st = BidiStats::default();
    node[start][0] = 0f64.to_bits();
    fwd.push(0f64.to_bits(), start as u32);
    back[goal] = back_word(0f64.to_bits());
    bwd.push(0f64.to_bits(), goal as u32);
    let found = |lu: u64, st: BidiStats| {
        (
            Outcome::Found {
                cost_bits: lu as u128,
                expanded: st.forward + st.backward,
            },
            st,
        )
    };
    // A forward pop: skipped when stale, dropped (counted) unless `$keep(u, label bits)`, else
    // settled and expanded; returns at the goal.
    macro_rules! settle_forward {
        ($u:expr, $keep:expr) => {{
            let u = $u as usize;
            let [lu, cu_word] = node[u];
            if lu & CLOSED_BIT == 0 {
                if ($keep)(u, lu) {
                    node[u][0] = lu | CLOSED_BIT;
                    st.forward += 1;
                    if u == goal {
                        return found(lu, st);
                    }
                    expand_f64(node, fwd, geo, u, lu, cu_word, edge, &Zero);
                } else {
                    st.pruned += 1;
                }
            }
        }};
    }
    // Phase 1. `mu`: the least forward + backward label met so far (an upper bound).
    let mut mu = f64::INFINITY;
    let floor_b = loop {
        let Some(bf) = fwd.lowest() else {
            return (Outcome::Exhausted, st);
        };
        let Some(bb) = bwd.lowest() else {
            // Every voxel that can reach the goal is settled backward.
            break f64::INFINITY;
        };
        if (bf + bb) as f64 / inv >= mu {
            // One bucket lower than the current one: no rounding of `label / δ` can put an
            // unsettled voxel's backward label below it.
            break bb.saturating_sub(1) as f64 / inv;
        }
        // The side with the lower floor, except that the backward side never gets ahead of the
        // forward one in settled voxels: where the goal's side floods a cheap area it would
        // otherwise settle more than it saves (`benches/plan.rs`, 600×600×12: 2.78 M settled
        // in all against one-way's 2.65 M; 2.38 M with this rule).
        if bf <= bb || st.backward > st.forward {
            while let Some(u) = fwd.pop_current() {
                settle_forward!(u, |_, _| true);
            }
        } else {
            while let Some(v) = bwd.pop_current() {
                let v = v as usize;
                let w = back[v];
                if w & CLOSED_BIT != 0 {
                    continue;
                }
                back[v] = w | CLOSED_BIT;
                let [lf, cv_word] = node[v];
                if cv_word == OBSTACLE_COST {
                    // Relaxed into (Eq. 21 moves: no near-obstacle bits stop it) but not entered.
                    continue;
                }
                st.backward += 1;
                let lv = back_label(w);
                let lf = lf & !CLOSED_BIT;
                if lf != UNREACHED_LABEL {
                    mu = mu.min(f64::from_bits(lf) + f64::from_bits(lv));
                }
                expand_back(node, back, bwd, geo, v, lv, cv_word, edge);
            }
        }
    };
    // Phase 2.
    let bound = mu * (1.0 + SLACK);
    let within = |u: usize, lu: u64| {
        let b = back[u];
        let lb = if b & CLOSED_BIT != 0 {
            f64::from_bits(back_label(b))
        } else {
            floor_b
        };
        f64::from_bits(lu) + lb <= bound
    };
    while let Some(u) = fwd.pop() {
        settle_forward!(u, within);
    }
    (Outcome::Exhausted, st)
}

/// Relax the predecessors of voxel `v` (search index, backward label bits `lv`, cost word
/// `cv_word`), just settled by the backward search: each free, admitted `u` from which a move
/// reaches `v` gets `back[v] + w(u, v)`, the forward edge's own weight.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn expand_back<E: Edge>(
    node: &[[u64; 2]],
    back: &mut [u64],
    q: &mut BucketQueue,
    geo: &Geometry,
    v: usize,
    lv: u64,
    cv_word: u64,
    edge: &E,
) {
    let dv = f64::from_bits(lv);
    let cv = f64::from_bits(cv_word & !NEAR_BIT);
    let (a, b, c) = geo.coords(v);
    if let Some(next) = q.peek_ahead() {
        prefetch_neighbourhood(back, geo, next as usize);
        // Its own forward record (cost word, forward label) is read when it is popped.
        prefetch(node, next as usize);
    }
    macro_rules! relax {
        ($r:expr) => {{
            let r: usize = $r;
            let u = (v as isize + geo.off[r]) as usize;
            // SAFETY: `r` is an in-grid move from `v` (interior voxel or set bit of the
            // valid-move mask), so `u < n`, the length of both arrays.
            let wu = unsafe { *back.get_unchecked(u) };
            // Not settled backward. An obstacle may get a finite label here (under Eq. 21 and
            // the vertex edge, which ignores its cost); it is dropped when popped.
            if wu & CLOSED_BIT == 0 {
                let cu = f64::from_bits(unsafe { node.get_unchecked(u) }[1] & !NEAR_BIT);
                // The forward move u → v is the opposite of grid move GRID_MOVE[r].
                let nd = (dv + edge.w(cu, cv, 25 - GRID_MOVE[r])).to_bits();
                let wn = back_word(nd);
                // An obstacle's infinite cost (the exposure edge) gives no label.
                if wn > wu && nd < INFINITY_BITS {
                    // SAFETY: as above.
                    unsafe { *back.get_unchecked_mut(u) = wn };
                    if wu == BACK_UNREACHED || !q.keeps(back_label(wu), nd) {
                        q.push(nd, u as u32);
                    }
                }
            }
        }};
    }
    // Safe moves are symmetric: u → v is allowed iff v → u is.
    each_move!(moves_f64(node, geo, v, (a, b, c), cv_word), relax);
}
