//! The distance objective's search core: an exact lexicographic label `(length, ±risk)` packed in
//! a `u128` (see `search.rs` for the shared move tables and the f64 objectives). The high 64 bits
//! are the path length in integer units of 2^-p m (every step length rounded once to that grid,
//! so all orderings of the same steps sum to *exactly* the same length, and a tie is a tie), the
//! low 63 bits are the vertex risk sum (`f64` bits, complemented for `most-risk`). No parent
//! array: the path is recovered by finding, at each voxel, a neighbour whose label relaxes to
//! exactly this voxel's label (the length strictly decreases, so this terminates). 16 bytes per
//! voxel.

use super::moves::{bit, is_obstacle};
use super::queue::RadixHeap;
use super::search::{classes, empty_len_u64, safe_moves_cost, Admit, Geometry, Outcome};
use crate::grid::MOVES;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

const INF_BITS: u64 = 0x7FF0_0000_0000_0000;
const LO63: u128 = (1 << 63) - 1;
const GOAL_FLAG: u128 = 1 << 63;

#[inline(always)]
fn enc<const MOST: bool>(risk: f64) -> u128 {
    let b = risk.to_bits();
    (if MOST { INF_BITS - b } else { b }) as u128
}
#[inline(always)]
fn dec<const MOST: bool>(lo: u128) -> f64 {
    let e = (lo & LO63) as u64;
    f64::from_bits(if MOST { INF_BITS - e } else { e })
}
/// Label of the path extended by move `d` into a voxel of cost `cv`.
#[inline(always)]
pub(crate) fn lex_relax<const MOST: bool>(geo: &Geometry, label: u128, cv: f64, d: usize) -> u128 {
    let len = (label >> 64) as u64 + geo.lenq[d];
    ((len as u128) << 64) | enc::<MOST>(dec::<MOST>(label) + cv)
}

/// Scratch state of the distance-objective searches.
#[derive(Debug, Default)]
pub(crate) struct LexState {
    pub label: Vec<u128>,
    pub radix: RadixHeap<u128>,
    pub heap: BinaryHeap<Reverse<(u128, u32)>>,
    pub heap_peak: usize,
}

impl LexState {
    /// Dijkstra (`astar = false`, radix heap) or A* (`astar = true`, binary heap, re-opening).
    ///
    /// A*'s key is `(length + H, goal?, ±risk)`: H is the exact empty-grid length to go (integer,
    /// consistent); the risk part gets no heuristic, which for `most-risk` means the
    /// heuristic is only admissible (as if −∞ risk-to-go for every voxel but the goal): hence the
    /// goal flag (a goal label is popped after every other label of equal primary key), the
    /// re-opening of improved voxels, and a binary heap (keys are not monotone).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run<const MOST: bool, A: Admit>(
        &mut self,
        geo: &Geometry,
        cost: &[f64],
        near: &[u64],
        start: usize,
        goal: usize,
        astar: bool,
        admit: &A,
    ) -> Outcome {
        let n = cost.len();
        self.label.clear();
        self.label.resize(n, u128::MAX);
        self.radix.clear();
        self.heap.clear();
        self.heap_peak = 0;
        let label = &mut self.label[..];
        let cls = classes(&geo.lenq);
        let goal_c = geo.coords(goal);
        let hq = |i: usize, j: usize, k: usize| -> u64 {
            if astar {
                empty_len_u64(
                    i.abs_diff(goal_c.0),
                    j.abs_diff(goal_c.1),
                    k.abs_diff(goal_c.2),
                    &cls,
                )
            } else {
                0
            }
        };
        let key_of = |lab: u128, v: usize, h: u64| -> u128 {
            let primary = ((lab >> 64) as u64 + h) as u128;
            (primary << 64) | if astar && v == goal { GOAL_FLAG } else { 0 } | (lab & LO63)
        };
        label[start] = enc::<MOST>(0.0);
        let (si, sj, sk) = geo.coords(start);
        let k0 = key_of(label[start], start, hq(si, sj, sk));
        if astar {
            self.heap.push(Reverse((k0, start as u32)));
        } else {
            self.radix.push(k0, start as u32);
        }
        let mut expanded = 0usize;
        loop {
            let popped = if astar {
                self.heap.pop().map(|Reverse(e)| e)
            } else {
                self.radix.pop()
            };
            let Some((key, u)) = popped else { break };
            let u = u as usize;
            let lu = label[u];
            let (i, j, k) = geo.coords(u);
            if key != key_of(lu, u, hq(i, j, k)) {
                continue; // stale
            }
            expanded += 1;
            if u == goal {
                return Outcome::Found {
                    cost_bits: lu,
                    expanded,
                };
            }
            let mut relax = |d: usize| {
                let v = (u as isize + geo.off[d]) as usize;
                // SAFETY: in-grid move, see F64State::run.
                let cv = unsafe { *cost.get_unchecked(v) };
                if is_obstacle(cv) || !admit.admits(v) {
                    return;
                }
                let nl = lex_relax::<MOST>(geo, lu, cv, d);
                let lv = unsafe { label.get_unchecked_mut(v) };
                if nl < *lv {
                    *lv = nl;
                    let (di, dj, dk) = MOVES[d];
                    let h = hq(
                        (i as isize + di as isize) as usize,
                        (j as isize + dj as isize) as usize,
                        (k as isize + dk as isize) as usize,
                    );
                    let key = key_of(nl, v, h);
                    if astar {
                        self.heap.push(Reverse((key, v as u32)));
                        self.heap_peak = self.heap_peak.max(self.heap.len());
                    } else {
                        self.radix.push(key, v as u32);
                    }
                }
            };
            let mut mask = geo.valid_mask(i, j, k);
            if bit(near, u) {
                mask = safe_moves_cost(cost, geo, u, mask);
            }
            let mut bits = mask;
            while bits != 0 {
                let d = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                relax(d);
            }
        }
        Outcome::Exhausted
    }

    /// Recover start..=goal: at each voxel take a reached neighbour whose label relaxes to
    /// exactly this voxel's label (such a neighbour exists and its label is final, and the
    /// length part strictly decreases, so this ends at the start).
    pub(crate) fn path<const MOST: bool>(
        &self,
        geo: &Geometry,
        cost: &[f64],
        near: &[u64],
        start: usize,
        goal: usize,
    ) -> Vec<usize> {
        let mut path = vec![goal];
        let mut v = goal;
        while v != start {
            let (i, j, k) = geo.coords(v);
            let mut bits = geo.valid_mask(i, j, k);
            if bit(near, v) {
                bits = safe_moves_cost(cost, geo, v, bits);
            }
            let mut next = None;
            while bits != 0 {
                let d = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let u = (v as isize + geo.off[d]) as usize;
                let lu = self.label[u];
                // The move from u to v is the opposite of d: index 25 - d.
                if lu != u128::MAX && lex_relax::<MOST>(geo, lu, cost[v], 25 - d) == self.label[v] {
                    next = Some(u);
                    break;
                }
            }
            v = next.expect("a settled voxel always has a predecessor with a matching label");
            path.push(v);
        }
        path.reverse();
        path
    }

    /// Number of voxels reached by the last search.
    pub(crate) fn reached(&self) -> usize {
        self.label.iter().filter(|&&l| l != u128::MAX).count()
    }
}
