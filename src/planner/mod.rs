//! Exact minimum-risk planners over a voxel cost grid (SPEC §4–5): Dijkstra and A*.
//!
//! Plain functions over a per-voxel cost slice, no I/O. `cost[idx]` is the cost of entering the
//! voxel of flat index `idx` (the grid's `(k·ny + j)·nx + i` order, e.g. [`RiskMap::total`]);
//! `+inf` or NaN marks an obstacle, which is never entered; a negative cost is an error.
//!
//! Objectives ([`Objective`], SPEC §4), λ = [`Query::distance_weight`] per metre:
//! - `Vertex`: Σ cost of the voxels entered (start excluded) + λ·length.
//! - `Exposure`: Σ over edges ½(c(u)+c(v))·length/cruise speed + λ·length.
//! - `Distance`: the shortest path (metres), ties among shortest paths broken exactly toward the
//!   least or most risky (vertex risk sum). λ has no effect on it.
//!
//! Edge lengths are the true anisotropic step lengths ([`GridSpec::step_length`]), moves are the
//! 26 neighbours. [`dijkstra`] and [`astar`] return the same optimum (to rounding, ≤ 1e-9
//! relative; for `Distance` the length is exact in integer units, see `search.rs`). For repeated
//! searches on one map (the EDA planners) use a [`Workspace`] with a validated [`CostField`],
//! and [`Workspace::astar_restricted`] to confine the search to a [`VoxelMask`].
//!
//! Design and benchmark numbers: `src/planner/README.md`.
//!
//! [`RiskMap::total`]: crate::risk::map::RiskMap::total

pub mod aco;
mod bidi;
pub mod eda;
pub mod fra;
pub mod kind;
pub mod kmeans;
mod lex;
pub mod moves;
mod queue;
mod search;
#[cfg(test)]
mod tests;
pub mod tree;

use crate::grid::{GridSpec, Voxel};
pub use kind::{PlannerKind, PlannerParams, PlannerRun};
use lex::LexState;
pub use moves::{first_disallowed_step, move_allowed, Moves};
use queue::BucketQueue;
use search::{
    All, Bits, Edge, ExposureEdge, F64State, Geometry, LowerBound, Outcome, VertexEdge, Zero,
};
use std::fmt;
use thiserror::Error;

/// What a path costs (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Objective {
    /// Σ cost of the voxels entered (the paper's Eq. 20/24; start excluded).
    #[default]
    Vertex,
    /// Σ ½(c(u)+c(v))·edge length / cruise speed: risk × time.
    Exposure {
        /// Cruise speed, m/s (> 0).
        cruise_speed_mps: f64,
    },
    /// Shortest path, risk only breaks ties.
    Distance {
        /// Which shortest path to prefer.
        tie: Tie,
    },
}

/// Tie rule of the distance objective among equally short paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tie {
    /// The least risky shortest path (default).
    #[default]
    LeastRisk,
    /// The most risky shortest path.
    MostRisk,
}

/// A planning request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Query {
    /// First voxel of the path.
    pub start: Voxel,
    /// Last voxel of the path.
    pub goal: Voxel,
    /// What to minimise.
    pub objective: Objective,
    /// λ: cost added per metre flown (≥ 0), for `Vertex` and `Exposure`.
    pub distance_weight: f64,
    /// Which moves are allowed (SPEC §1): [`Moves::Safe`] unless set.
    pub moves: Moves,
}

impl Query {
    /// A query with λ = 0 and [`Moves::Safe`].
    pub fn new(start: Voxel, goal: Voxel, objective: Objective) -> Query {
        Query {
            start,
            goal,
            objective,
            distance_weight: 0.0,
            moves: Moves::Safe,
        }
    }

    /// The same query with the move set `moves`.
    pub fn with_moves(mut self, moves: Moves) -> Query {
        self.moves = moves;
        self
    }

    /// The same query with distance weight λ (per metre).
    pub fn with_distance_weight(mut self, lambda: f64) -> Query {
        self.distance_weight = lambda;
        self
    }
}

/// A found path.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanResult {
    /// Voxels from start to goal, both included; consecutive voxels are one of the 26 moves,
    /// allowed under the query's [`Moves`].
    pub path: Vec<Voxel>,
    /// The objective value of `path` (for `Distance`: its length in metres).
    pub cost: f64,
    /// Voxels expanded (popped and not stale; A* re-expansions counted).
    pub expanded: usize,
    /// True: both planners here are exact.
    pub optimal: bool,
}

/// Which end of a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// The start voxel.
    Start,
    /// The goal voxel.
    Goal,
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Endpoint::Start => "start",
            Endpoint::Goal => "goal",
        })
    }
}

/// Why no plan was made. Every variant carries the voxel concerned, so callers can add its
/// lat/lon/alt.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// An endpoint is not in the grid.
    #[error("{which} voxel {voxel} is outside the grid of {nx}×{ny}×{nz} voxels (valid indices are 0..{nx}, 0..{ny}, 0..{nz})")]
    OutsideGrid {
        /// Start or goal.
        which: Endpoint,
        /// The voxel given.
        voxel: Voxel,
        /// Grid cells east.
        nx: usize,
        /// Grid cells north.
        ny: usize,
        /// Grid layers.
        nz: usize,
    },
    /// The start voxel is an obstacle.
    #[error("start voxel {voxel} is an obstacle (cost {cost}): a building or no-fly zone occupies it, so no path can start there")]
    StartBlocked {
        /// The start voxel.
        voxel: Voxel,
        /// Its cost (+inf or NaN).
        cost: f64,
    },
    /// The goal voxel is an obstacle.
    #[error("goal voxel {voxel} is an obstacle (cost {cost}): a building or no-fly zone occupies it, so no path can end there")]
    GoalBlocked {
        /// The goal voxel.
        voxel: Voxel,
        /// Its cost (+inf or NaN).
        cost: f64,
    },
    /// The goal cannot be reached from the start.
    #[error("no obstacle-free path from {start} to {goal}: only {reachable_voxels} voxels are reachable from the start, of {free_voxels} free voxels ({total_voxels} in the grid){restricted}",
        restricted = if *.restricted { " within the search mask" } else { "" })]
    NoPath {
        /// The start voxel.
        start: Voxel,
        /// The goal voxel.
        goal: Voxel,
        /// Voxels reachable from the start (start included).
        reachable_voxels: usize,
        /// Non-obstacle voxels in the grid.
        free_voxels: usize,
        /// Voxels in the grid.
        total_voxels: usize,
        /// True when the search was confined to a [`VoxelMask`].
        restricted: bool,
    },
    /// A voxel has a negative cost.
    #[error("voxel {voxel} has cost {value}: costs must be ≥ 0 (+inf or NaN marks an obstacle)")]
    InvalidCost {
        /// The voxel.
        voxel: Voxel,
        /// Its cost.
        value: f64,
    },
    /// The cost slice does not match the grid.
    #[error("cost grid has {got} values but the {nx}×{ny}×{nz} grid has {expected} voxels")]
    CostLength {
        /// nx·ny·nz.
        expected: usize,
        /// Length of the slice.
        got: usize,
        /// Grid cells east.
        nx: usize,
        /// Grid cells north.
        ny: usize,
        /// Grid layers.
        nz: usize,
    },
    /// A voxel mask does not match the grid.
    #[error("voxel mask has {got} entries but the grid has {expected} voxels")]
    MaskLength {
        /// nx·ny·nz.
        expected: usize,
        /// Mask length.
        got: usize,
    },
    /// A query parameter is out of range.
    #[error("{what} = {value} is invalid: it must be a finite number {rule}")]
    InvalidParameter {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The rule broken.
        rule: &'static str,
    },
    /// Too many voxels for the planner's 32-bit voxel indices.
    #[error("grid of {voxels} voxels is too large for the planner (at most {max})")]
    TooLarge {
        /// Voxels in the grid.
        voxels: usize,
        /// The limit.
        max: usize,
    },
}

/// Largest grid the planner accepts (voxel indices are `u32` in the queue; lengths must fit
/// the integer label of the distance objective).
pub const MAX_VOXELS: usize = 1 << 31;

/// A cost slice checked once against its grid (no negative cost), with the minimum free-voxel
/// cost (for A*), the number of free voxels and the voxels next to an obstacle (for
/// [`Moves::Safe`], one bit per voxel). Build it once and reuse it for many searches.
#[derive(Debug, Clone)]
pub struct CostField<'a> {
    grid: GridSpec,
    cost: &'a [f64],
    min_free: f64,
    max_free: f64,
    /// Σ of the free costs (their mean for `auto`'s choice).
    sum_free: f64,
    free: usize,
    /// Voxels with an obstacle among their 26 neighbours (a superset; empty without obstacles).
    near: Vec<u64>,
}

impl<'a> CostField<'a> {
    /// Check `cost` against `grid`: right length, every value ≥ 0, +inf or NaN (obstacle).
    pub fn new(grid: &GridSpec, cost: &'a [f64]) -> Result<CostField<'a>, PlanError> {
        let n = grid.len();
        if n > MAX_VOXELS {
            return Err(PlanError::TooLarge {
                voxels: n,
                max: MAX_VOXELS,
            });
        }
        if cost.len() != n {
            return Err(PlanError::CostLength {
                expected: n,
                got: cost.len(),
                nx: grid.nx,
                ny: grid.ny,
                nz: grid.nz,
            });
        }
        // One pass without early exit, on all cores over fixed blocks (so the sums do not depend
        // on the thread count): obstacles (+inf, NaN) count as the neutral value of each
        // reduction and set their bit, and a negative cost (including -inf) shows up as a
        // negative minimum and is only then located.
        use rayon::prelude::*;
        const BLOCK: usize = 1 << 16; // voxels per block, a multiple of 64 (whole bit words)
        let mut obstacle = vec![0u64; n.div_ceil(64)];
        let blocks: Vec<(usize, f64, f64, f64)> = cost
            .par_chunks(BLOCK)
            .zip(obstacle.par_chunks_mut(BLOCK / 64))
            .map(|(block, bits)| {
                let (mut free, mut min_free, mut max_free) = (0usize, f64::INFINITY, 0f64);
                let mut sum_free = 0.0;
                for (i, &c) in block.iter().enumerate() {
                    let f = c < f64::INFINITY; // false for +inf and NaN (obstacles)
                    free += f as usize;
                    if f {
                        min_free = min_free.min(c);
                        max_free = max_free.max(c);
                        sum_free += c;
                    } else {
                        bits[i >> 6] |= 1 << (i & 63);
                    }
                }
                (free, min_free, max_free, sum_free)
            })
            .collect();
        let (mut free, mut min_free, mut max_free) = (0usize, f64::INFINITY, 0f64);
        let mut sum_free = 0.0;
        for (f, lo, hi, sum) in blocks {
            free += f;
            min_free = min_free.min(lo);
            max_free = max_free.max(hi);
            sum_free += sum;
        }
        if min_free < 0.0 {
            let idx = cost.iter().position(|&c| c < 0.0).expect("a negative cost");
            return Err(PlanError::InvalidCost {
                voxel: grid.voxel(idx),
                value: cost[idx],
            });
        }
        let near = if free < n {
            moves::near_obstacle_bits(n, grid.nx, grid.ny, &obstacle)
        } else {
            Vec::new()
        };
        Ok(CostField {
            grid: *grid,
            cost,
            min_free: if free > 0 { min_free } else { 0.0 },
            max_free,
            sum_free,
            free,
            near,
        })
    }

    /// The near-obstacle bits a search under `moves` must honour (empty for Eq. 21).
    pub(crate) fn near_for(&self, moves: Moves) -> &[u64] {
        match moves {
            Moves::Safe => &self.near,
            Moves::Eq21 => &[],
        }
    }

    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        &self.grid
    }

    /// The least free cost (0 without free voxels).
    pub fn min_free(&self) -> f64 {
        self.min_free
    }

    /// The mean free cost (0 without free voxels).
    pub fn mean_free(&self) -> f64 {
        if self.free > 0 {
            self.sum_free / self.free as f64
        } else {
            0.0
        }
    }

    /// The costs.
    pub fn cost(&self) -> &'a [f64] {
        self.cost
    }

    /// Minimum cost over the free voxels (0 when there is none).
    pub fn min_free_cost(&self) -> f64 {
        self.min_free
    }

    /// Number of free (finite-cost) voxels.
    pub fn free_voxels(&self) -> usize {
        self.free
    }
}

/// A set of voxels, one bit each, for [`Workspace::astar_restricted`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VoxelMask {
    bits: Vec<u64>,
    len: usize,
}

impl VoxelMask {
    /// A mask of `len` voxels, all set to `value`.
    pub fn new(len: usize, value: bool) -> VoxelMask {
        let mut m = VoxelMask {
            bits: vec![if value { u64::MAX } else { 0 }; len.div_ceil(64)],
            len,
        };
        m.trim();
        m
    }

    /// From one bool per voxel.
    pub fn from_bools(allowed: &[bool]) -> VoxelMask {
        let mut m = VoxelMask::new(allowed.len(), false);
        for (idx, _) in allowed.iter().enumerate().filter(|(_, &a)| a) {
            m.bits[idx >> 6] |= 1 << (idx & 63);
        }
        m
    }

    fn trim(&mut self) {
        if !self.len.is_multiple_of(64) {
            if let Some(last) = self.bits.last_mut() {
                *last &= (1u64 << (self.len % 64)) - 1;
            }
        }
    }

    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the mask covers no voxel.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Is voxel `idx` in the set?
    #[inline]
    pub fn get(&self, idx: usize) -> bool {
        (self.bits[idx >> 6] >> (idx & 63)) & 1 != 0
    }

    /// Put voxel `idx` in or out of the set.
    #[inline]
    pub fn set(&mut self, idx: usize, value: bool) {
        let w = &mut self.bits[idx >> 6];
        if value {
            *w |= 1 << (idx & 63);
        } else {
            *w &= !(1 << (idx & 63));
        }
    }

    /// Number of voxels in the set.
    pub fn count(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The raw 64-voxel words (voxel `idx` is bit `idx % 64` of word `idx / 64`).
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.bits
    }
}

/// Which exact algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Dijkstra, stops when the goal is settled.
    #[default]
    Dijkstra,
    /// A* with an admissible, consistent heuristic.
    AStar,
}

/// Reusable search state: repeated searches on grids of the same size do not reallocate.
///
/// Per-voxel memory: 16 bytes, `[f64 label, cost]` for `Vertex`/`Exposure` and a `u128`
/// (length, risk) label for `Distance`, no parent array, plus 8 bytes of backward labels for the
/// bidirectional Dijkstra (`bidi.rs`); plus the queues, which hold the search frontier (4 bytes
/// per entry on the bucket queue, 16 on the radix heap).
#[derive(Debug, Default)]
pub struct Workspace {
    f64s: F64State,
    lex: LexState,
    /// Tests: run Dijkstra on the radix heap even where the bucket queue applies.
    pub(crate) radix_only: bool,
    /// Tests and benchmarks: run Dijkstra one way only where the bidirectional search applies.
    one_way: bool,
}

impl Workspace {
    /// An empty workspace (allocates on first use).
    pub fn new() -> Workspace {
        Workspace::default()
    }

    /// Benchmarks: run Dijkstra one way only (`true`) or, where Dial's buckets apply, as the
    /// bidirectional search (`false`, the default). Both give the same cost bits and the same
    /// path; only the work differs.
    #[doc(hidden)]
    pub fn set_one_way(&mut self, one_way: bool) {
        self.one_way = one_way;
    }

    /// Exact Dijkstra.
    pub fn dijkstra(&mut self, field: &CostField<'_>, q: &Query) -> Result<PlanResult, PlanError> {
        self.plan(field, q, Algorithm::Dijkstra, None)
    }

    /// Exact A*.
    pub fn astar(&mut self, field: &CostField<'_>, q: &Query) -> Result<PlanResult, PlanError> {
        self.plan(field, q, Algorithm::AStar, None)
    }

    /// Exact A* that may enter only voxels of `allowed` (and free): the start and the goal are
    /// always open (SPEC §5, EDA planners).
    pub fn astar_restricted(
        &mut self,
        field: &CostField<'_>,
        q: &Query,
        allowed: &VoxelMask,
    ) -> Result<PlanResult, PlanError> {
        self.plan(field, q, Algorithm::AStar, Some(allowed))
    }

    /// Any algorithm, optionally restricted to a mask.
    pub fn plan(
        &mut self,
        field: &CostField<'_>,
        q: &Query,
        algorithm: Algorithm,
        allowed: Option<&VoxelMask>,
    ) -> Result<PlanResult, PlanError> {
        let grid = field.grid;
        let cost = field.cost;
        check_query(&grid, cost, q)?;
        if let Some(m) = allowed {
            if m.len() != grid.len() {
                return Err(PlanError::MaskLength {
                    expected: grid.len(),
                    got: m.len(),
                });
            }
        }
        let (s, g) = (grid.index(q.start), grid.index(q.goal));
        let near = field.near_for(q.moves);
        let geo = Geometry::new(&grid);
        let astar = algorithm == Algorithm::AStar;
        let lam = q.distance_weight;
        let goal_c = (q.goal.i, q.goal.j, q.goal.k);

        macro_rules! with_admit {
            ($admit:ident => $body:expr) => {
                match allowed {
                    None => {
                        let $admit = All;
                        $body
                    }
                    Some(m) => {
                        let $admit = Bits {
                            bits: &m.bits,
                            goal: g,
                        };
                        $body
                    }
                }
            };
        }

        let (outcome, path_idx) = match q.objective {
            Objective::Vertex | Objective::Exposure { .. } => {
                let ws = &mut self.f64s;
                // The heuristic's per-step and per-metre lower bounds (see `LowerBound`).
                let (per_step, per_metre) = match q.objective {
                    Objective::Exposure { cruise_speed_mps } => {
                        (0.0, field.min_free / cruise_speed_mps + lam)
                    }
                    _ => (field.min_free, lam),
                };
                macro_rules! run_f64 {
                    ($e:expr) => {{
                        let e = $e;
                        // Dial's bucket queue when every (reduced) edge weight has a positive
                        // lower bound, else the radix heap. Dijkstra: the bounds come from the
                        // edge's own arithmetic on the extreme free costs, so they bound every
                        // weight the search forms. A*: the heuristic is scaled by 1 − ε, which
                        // keeps it consistent and makes every reduced weight
                        // w − h'(u) + h'(v) ≥ ε·w (see `astar_bucket_layout`).
                        let outcome = if astar {
                            match (!self.radix_only)
                                .then(|| astar_bucket_layout(&e, field, &geo, per_step, per_metre))
                                .flatten()
                            {
                                Some(layout) => {
                                    let k = 1.0 - ASTAR_BUCKET_EPS;
                                    let h = LowerBound::new(&grid, goal_c, per_step * k, per_metre * k);
                                    with_admit!(a => ws.run(&geo, cost, near, s, g, &e, &h, &a, Some(layout), None))
                                }
                                None => {
                                    let h = LowerBound::new(&grid, goal_c, per_step, per_metre);
                                    with_admit!(a => ws.run(&geo, cost, near, s, g, &e, &h, &a, None, None))
                                }
                            }
                        } else {
                            let buckets = (!self.radix_only).then(|| bucket_layout(&e, field)).flatten();
                            match buckets {
                                // On Dial's buckets: the bidirectional search that gives
                                // one-way's labels on the path (`bidi.rs`).
                                Some(layout) if allowed.is_none() && !self.one_way => {
                                    ws.run_bidi(&geo, cost, near, s, g, &e, layout)
                                }
                                _ => with_admit!(a => ws.run(&geo, cost, near, s, g, &e, &Zero, &a, buckets, None)),
                            }
                        };
                        let path = match outcome {
                            Outcome::Found { .. } => ws.path(&e, s, g),
                            // Single searches have no targets.
                            Outcome::Exhausted | Outcome::Targets => Vec::new(),
                        };
                        (outcome, path)
                    }};
                }
                match q.objective {
                    Objective::Vertex => run_f64!(VertexEdge::new(&geo, lam)),
                    Objective::Exposure { cruise_speed_mps } => {
                        run_f64!(ExposureEdge::new(&geo, cruise_speed_mps, lam))
                    }
                    Objective::Distance { .. } => unreachable!(),
                }
            }
            Objective::Distance { tie } => {
                let ws = &mut self.lex;
                let outcome = match tie {
                    Tie::LeastRisk => {
                        with_admit!(a => ws.run::<false, _>(&geo, cost, near, s, g, astar, &a))
                    }
                    Tie::MostRisk => {
                        with_admit!(a => ws.run::<true, _>(&geo, cost, near, s, g, astar, &a))
                    }
                };
                let path = match (&outcome, tie) {
                    (Outcome::Found { .. }, Tie::LeastRisk) => {
                        ws.path::<false>(&geo, cost, near, s, g)
                    }
                    (Outcome::Found { .. }, Tie::MostRisk) => {
                        ws.path::<true>(&geo, cost, near, s, g)
                    }
                    _ => Vec::new(),
                };
                (outcome, path)
            }
        };
        match outcome {
            Outcome::Found {
                cost_bits,
                expanded,
            } => {
                let path: Vec<Voxel> = path_idx.iter().map(|&idx| grid.voxel(idx)).collect();
                let value = match q.objective {
                    // The search label is bit-identical to the recomputation along the path.
                    Objective::Vertex | Objective::Exposure { .. } => {
                        f64::from_bits(cost_bits as u64)
                    }
                    Objective::Distance { .. } => path_length_m(&grid, &path),
                };
                Ok(PlanResult {
                    path,
                    cost: value,
                    expanded,
                    optimal: true,
                })
            }
            // Single searches have no targets: only the exhausted case is left.
            Outcome::Exhausted | Outcome::Targets => {
                let reachable_voxels = match q.objective {
                    Objective::Distance { .. } => self.lex.reached(),
                    _ => self.f64s.reached(),
                };
                Err(PlanError::NoPath {
                    start: q.start,
                    goal: q.goal,
                    reachable_voxels,
                    free_voxels: field.free,
                    total_voxels: grid.len(),
                    restricted: allowed.is_some(),
                })
            }
        }
    }

    /// Give the workspace back to the allocator on a short-lived thread when it holds more than
    /// [`BACKGROUND_DROP_BYTES`] and no other workspace is being freed that way, else at once.
    /// Unmapping a city-scale workspace (1.15 GB on the 20 km city: 280 000 pages) took
    /// 0.11–0.15 s of a single `plan`; on another core it overlaps with the work after the
    /// search. One at a time, so that flights planned alone in parallel hold at most one extra
    /// workspace.
    pub fn drop_in_background(self) {
        self.drop_in_background_above(BACKGROUND_DROP_BYTES);
    }

    /// [`Workspace::drop_in_background`] with the size threshold as a parameter (tests); true
    /// when a thread took the workspace.
    fn drop_in_background_above(self, threshold_bytes: usize) -> bool {
        use std::sync::atomic::Ordering;
        if self.bytes_reserved() <= threshold_bytes || FREEING.swap(true, Ordering::AcqRel) {
            return false;
        }
        let spawned = std::thread::Builder::new()
            .name("riskroute-free".into())
            .spawn(move || {
                drop(self);
                FREEING.store(false, Ordering::Release);
            });
        // A failed spawn drops the closure, and the workspace with it, here.
        if spawned.is_err() {
            FREEING.store(false, Ordering::Release);
        }
        spawned.is_ok()
    }

    /// Bytes currently held by the workspace (per-voxel arrays and queue capacity).
    pub fn bytes_reserved(&self) -> usize {
        self.f64s.node.capacity() * 16
            + self.f64s.back.capacity() * 8
            + self.f64s.heap.capacity_bytes()
            + self.f64s.buckets.capacity_bytes()
            + self.f64s.back_buckets.capacity_bytes()
            + self.lex.label.capacity() * 16
            + self.lex.radix.capacity_bytes()
            + self.lex.heap.capacity() * std::mem::size_of::<(u128, u32)>()
    }

    /// Largest number of queue entries held during the last `Vertex`/`Exposure` search.
    pub fn queue_peak(&self) -> usize {
        self.f64s.queue_peak()
    }
}

/// Lowest and highest edge weight of `e` on `field`, each move's highest raised by
/// `extra(move)`. Computed with the edge's own arithmetic on the extreme free costs (rounding
/// is monotone), so they bound every weight the search forms.
pub(crate) fn weight_bounds<E: Edge>(
    e: &E,
    field: &CostField<'_>,
    extra: impl Fn(usize) -> f64,
) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0f64);
    for d in 0..26 {
        lo = lo.min(e.w(field.min_free, field.min_free, d));
        hi = hi.max(e.w(field.max_free, field.max_free, d) + extra(d));
    }
    (lo, hi)
}

/// Dial bucket layout for Dijkstra with edge `e` on `field`, when every weight has a positive
/// lower bound.
pub(crate) fn bucket_layout<E: Edge>(e: &E, field: &CostField<'_>) -> Option<(f64, usize)> {
    let (lo, hi) = weight_bounds(e, field, |_| 0.0);
    BucketQueue::layout(lo, hi, field.free)
}

/// Share of the A* heuristic given up so that A* can use the bucket queue (see
/// [`astar_bucket_layout`]): the heuristic is multiplied by `1 − ε`.
const ASTAR_BUCKET_EPS: f64 = 0.05;

/// Dial bucket layout for A* with the heuristic `(1 − ε)·h`, `h = per_step · Chebyshev steps +
/// per_metre · straight-line metres` (consistent, so `h(u) − h(v) ≤ w(u, v)`). Its reduced
/// weights `w − (1 − ε)(h(u) − h(v))` lie in `[ε·w_min, w_max + max |h(u) − h(v)|]`, where one
/// move changes h by at most `per_step + per_metre · length`; keys (g + h) stay below twice the
/// largest label.
fn astar_bucket_layout<E: Edge>(
    e: &E,
    field: &CostField<'_>,
    geo: &Geometry,
    per_step: f64,
    per_metre: f64,
) -> Option<(f64, usize)> {
    let (lo, hi) = weight_bounds(e, field, |d| per_step + per_metre * geo.len[d]);
    BucketQueue::layout(ASTAR_BUCKET_EPS * lo, hi, 2 * field.free)
}

pub(crate) fn check_query(grid: &GridSpec, cost: &[f64], q: &Query) -> Result<(), PlanError> {
    for (which, v) in [(Endpoint::Start, q.start), (Endpoint::Goal, q.goal)] {
        if !(v.i < grid.nx && v.j < grid.ny && v.k < grid.nz) {
            return Err(PlanError::OutsideGrid {
                which,
                voxel: v,
                nx: grid.nx,
                ny: grid.ny,
                nz: grid.nz,
            });
        }
    }
    let cs = cost[grid.index(q.start)];
    if !(cs < f64::INFINITY) {
        return Err(PlanError::StartBlocked {
            voxel: q.start,
            cost: cs,
        });
    }
    let cg = cost[grid.index(q.goal)];
    if !(cg < f64::INFINITY) {
        return Err(PlanError::GoalBlocked {
            voxel: q.goal,
            cost: cg,
        });
    }
    if !(q.distance_weight.is_finite() && q.distance_weight >= 0.0) {
        return Err(PlanError::InvalidParameter {
            what: "distance weight",
            value: q.distance_weight,
            rule: "≥ 0",
        });
    }
    if let Objective::Exposure { cruise_speed_mps } = q.objective {
        if !(cruise_speed_mps.is_finite() && cruise_speed_mps > 0.0) {
            return Err(PlanError::InvalidParameter {
                what: "cruise speed (m/s)",
                value: cruise_speed_mps,
                rule: "> 0",
            });
        }
    }
    Ok(())
}

/// Workspaces larger than this are freed on their own thread by
/// [`Workspace::drop_in_background`] (64 MiB: about 3 M voxels of records and backward labels).
pub const BACKGROUND_DROP_BYTES: usize = 64 << 20;

/// Set while a thread of [`Workspace::drop_in_background`] is freeing a workspace.
static FREEING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Exact Dijkstra from `q.start` to `q.goal` (stops when the goal is settled).
pub fn dijkstra(grid: &GridSpec, cost: &[f64], q: &Query) -> Result<PlanResult, PlanError> {
    Workspace::new().dijkstra(&CostField::new(grid, cost)?, q)
}

/// Exact A* from `q.start` to `q.goal`; same optimum as [`dijkstra`].
pub fn astar(grid: &GridSpec, cost: &[f64], q: &Query) -> Result<PlanResult, PlanError> {
    Workspace::new().astar(&CostField::new(grid, cost)?, q)
}

/// Searches confined to a set of voxels (the EDA planners' inner loop).
pub mod restricted {
    use super::*;

    /// Exact A* that enters only voxels with `allowed[idx]` (start and goal are always open).
    /// For many searches on one map, build a [`CostField`] once and call
    /// [`Workspace::astar_restricted`] on a reused [`Workspace`].
    pub fn astar(
        grid: &GridSpec,
        cost: &[f64],
        q: &Query,
        allowed: &[bool],
    ) -> Result<PlanResult, PlanError> {
        Workspace::new().astar_restricted(
            &CostField::new(grid, cost)?,
            q,
            &VoxelMask::from_bools(allowed),
        )
    }
}

/// Length of a voxel path in metres (Σ step lengths).
pub fn path_length_m(grid: &GridSpec, path: &[Voxel]) -> f64 {
    path.windows(2).map(|w| step(grid, w[0], w[1]).1).sum()
}

/// Vertex risk of a path: Σ cost of the voxels entered (start excluded).
pub fn path_risk(grid: &GridSpec, cost: &[f64], path: &[Voxel]) -> f64 {
    path.iter().skip(1).map(|&v| cost[grid.index(v)]).sum()
}

fn step(grid: &GridSpec, a: Voxel, b: Voxel) -> (usize, f64) {
    assert!(
        GridSpec::is_move(a, b),
        "{a} → {b} is not one of the 26 moves"
    );
    let (di, dj, dk) = (
        b.i as i64 - a.i as i64,
        b.j as i64 - a.j as i64,
        b.k as i64 - a.k as i64,
    );
    (search::dir_index(di, dj, dk), grid.step_length(di, dj, dk))
}

/// The objective value of `path` (start..=goal) recomputed from the costs, with the same
/// arithmetic as the planners (so it equals [`PlanResult::cost`]). For `Distance` it is the
/// length in metres and `lambda` is ignored. Panics if two consecutive voxels are not a move.
pub fn path_cost(
    grid: &GridSpec,
    cost: &[f64],
    path: &[Voxel],
    objective: Objective,
    lambda: f64,
) -> f64 {
    let geo = Geometry::new(grid);
    let sum = |e: &dyn Edge| {
        let mut acc = 0.0f64;
        for w in path.windows(2) {
            let (d, _) = step(grid, w[0], w[1]);
            acc += e.w(cost[grid.index(w[0])], cost[grid.index(w[1])], d);
        }
        acc
    };
    match objective {
        Objective::Vertex => sum(&VertexEdge::new(&geo, lambda)),
        Objective::Exposure { cruise_speed_mps } => {
            sum(&ExposureEdge::new(&geo, cruise_speed_mps, lambda))
        }
        Objective::Distance { .. } => path_length_m(grid, path),
    }
}
