//! EDA-FRA* (paper §4.3, Algorithms 2–3): an EDA to a best mask, k-means on its open voxels,
//! and one call of RiskA*, an A* guided by the heuristic distance (Eqs. 25–26) and pruned by the
//! deviation test against the main track (Algorithm 3, Lines 9–15).
//!
//! **Decisions where the paper is silent:**
//! - *EDA stage (Line 5):* Algorithm 1 itself ([`super::eda`]) with its own, smaller budget
//!   ([`FraParams::default`]); its best mask is the feasible region. (The paper's EDA-FRA* takes
//!   ~1/8 of EDA-RA*'s time, so its EDA must be the cheaper one.)
//! - *Coordinates:* Eq. 25 and k-means use voxel index coordinates (i, j, k), as the paper's
//!   (1, 1, 1)…(60, 60, 4) notation does; one step moves 1, √2 or √3.
//! - *Eq. 26:* C at a centroid is the cost of the open voxel of its cluster nearest to it (a
//!   centroid is a point, not always a free voxel). For objectives other than `Vertex` the
//!   per-voxel "cost" of Eq. 26 is the weight of a horizontal step into that voxel (for
//!   `Vertex` with λ = 0 this is exactly C_r).
//! - *Main track:* origin → centroids (ordered by their projection on the origin–destination
//!   line) → destination. `hDistCtrs(c)` (Line 10) = f_heuDist · (|c − T_{s+1}| + length of the
//!   track from T_{s+1} to the destination), with s the track segment nearest to c.
//! - *Deviation test (Line 11), ε = 0.2:* relative to the origin's heuristic distance:
//!   `(hDistCtrs(c) − hDistDest(c)) / hDistDest(origin) < ε` keeps c with h = hDistDest(c);
//!   otherwise c is discarded (infinite cost, as the paper's text says). Scale-free, so the same
//!   ε works on any grid.
//! - *Heuristic weight (not in the paper):* RiskA* uses h = w · hDistDest with w =
//!   [`FraParams::heuristic_weight`] (default 0.25). With w = 1 (Eq. 25 as printed) the mean
//!   open-voxel cost of Eq. 26 is several times the per-step cost of a good path (which picks the
//!   cheapest voxels), the search is nearly greedy and costs 10–25 % more than Dijkstra on the
//!   random patterns (worst cases +40–70 %); the paper itself calls the heuristic value a
//!   trade-off between quality and speed ("the solution will reach optimum when the heuristic
//!   value goes down to zero"). w = 0.25 gives about +1 % on average.
//! - *k:* default 2. More clusters make the track zigzag across the corridor, so the origin
//!   itself fails the ε = 0.2 test and ε must be widened (k = 4: on every pattern), which prunes
//!   good regions (worst case +46 %).
//! - *RiskA* search:* on the whole map (Algorithm 3 reads `CostDataset`), closed set, no
//!   re-expansion (the heuristic is not admissible); returns the first path to the goal. Its
//!   moves are the query's [`Moves`](super::Moves), as for every planner.
//! - *Fallback:* if the pruned search finds no path, ε is multiplied by `epsilon_growth` up to
//!   `max_widenings` times; if it still fails, the best mask's own path (plain A* restricted to the
//!   best mask, computed by the EDA stage) is returned. Every widening and the fallback are
//!   reported in [`MetaStats::notes`].

use super::eda::{run_eda, EdaParams, MetaResult};
use super::kmeans::kmeans;
use super::moves::allowed_mask;
use super::{check_query, path_cost, CostField, Objective, PlanError, PlanResult, Query};
use crate::grid::{GridSpec, Voxel, MOVES};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Parameters of EDA-FRA*.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FraParams {
    /// The EDA stage (Algorithm 1 with its own budget).
    pub eda: EdaParams,
    /// Clusters k of the k-means stage (≥ 1).
    pub k: usize,
    /// Deviation threshold ε (Algorithm 3, Line 11; paper 0.2), ≥ 0.
    pub epsilon: f64,
    /// Factor applied to ε when the pruned search finds no path (> 1).
    pub epsilon_growth: f64,
    /// How many times ε may be widened before falling back to the best mask's path.
    pub max_widenings: usize,
    /// Weight w on the heuristic distance: RiskA* uses h = w · hDistDest (w = 1 is Eq. 25
    /// as printed; w = 0 is Dijkstra on the pruned graph). In (0, ∞), see the module docs.
    pub heuristic_weight: f64,
}

impl Default for FraParams {
    /// 10 masks × 3 generations for the EDA stage (otherwise as [`EdaParams::default`]),
    /// k = 2, ε = 0.2 (paper), widened ×2 up to 3 times, heuristic weight 0.25.
    fn default() -> Self {
        FraParams {
            eda: EdaParams {
                population: 10,
                iterations: 3,
                ..EdaParams::default()
            },
            k: 2,
            epsilon: 0.2,
            epsilon_growth: 2.0,
            max_widenings: 3,
            heuristic_weight: 0.25,
        }
    }
}

impl FraParams {
    /// Check the ranges.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.eda.validate()?;
        let bad = |what: &'static str, value: f64, rule: &'static str| {
            Err(PlanError::InvalidParameter { what, value, rule })
        };
        if self.k == 0 {
            return bad("EDA-FRA k", 0.0, "≥ 1");
        }
        if !(self.epsilon.is_finite() && self.epsilon >= 0.0) {
            return bad("EDA-FRA epsilon", self.epsilon, "≥ 0");
        }
        if !(self.heuristic_weight.is_finite() && self.heuristic_weight >= 0.0) {
            return bad("EDA-FRA heuristic weight", self.heuristic_weight, "≥ 0");
        }
        if !(self.epsilon_growth.is_finite() && self.epsilon_growth > 1.0) {
            return bad("EDA-FRA epsilon growth", self.epsilon_growth, "> 1");
        }
        Ok(())
    }
}

/// The heuristic information of Algorithm 2, Line 10.
#[derive(Debug, Clone, PartialEq)]
pub struct HeuristicInfo {
    /// f_heuDist (Eq. 26).
    pub factor: f64,
    /// Mean cost of the open voxels (first term of Eq. 26).
    pub mean_open_cost: f64,
    /// Mean cost at the centroids (second term of Eq. 26).
    pub mean_centroid_cost: f64,
    /// The main track in index coordinates: origin, centroids in order, destination.
    pub track: Vec<[f64; 3]>,
    /// `rest[m]`: track length from `track[m]` to the destination.
    pub rest: Vec<f64>,
}

fn coords(v: Voxel) -> [f64; 3] {
    [v.i as f64, v.j as f64, v.k as f64]
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn seg_dist2(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1] + (p[2] - a[2]) * ab[2]) / l2)
            .clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]];
    (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
}

/// The weight of a horizontal unit step into a voxel of cost `c`: the per-voxel cost used in
/// Eq. 26 (= `c` for `Vertex` with λ = 0).
pub fn step_cost(grid: &GridSpec, q: &Query, c: f64) -> f64 {
    edge_weight(q, c, c, grid.l_xy_m)
}

fn edge_weight(q: &Query, cu: f64, cv: f64, len: f64) -> f64 {
    match q.objective {
        Objective::Vertex => cv + q.distance_weight * len,
        Objective::Exposure { cruise_speed_mps } => {
            0.5 * (cu + cv) * len / cruise_speed_mps + q.distance_weight * len
        }
        Objective::Distance { .. } => len,
    }
}

/// Eq. 25: `h_Dist = f · |destination − v|` (index coordinates).
pub fn h_dist(factor: f64, v: Voxel, goal: Voxel) -> f64 {
    factor * dist(&coords(v), &coords(goal))
}

impl HeuristicInfo {
    /// Build the heuristic information from the open voxels of the best mask and the
    /// k-means centroids (`centroids[c]`, `members[c]` = open voxels of cluster c).
    pub fn new(
        grid: &GridSpec,
        cost: &[f64],
        q: &Query,
        open: &[usize],
        centroids: &[[f64; 3]],
        assignment: &[usize],
    ) -> HeuristicInfo {
        let sc = |v: usize| step_cost(grid, q, cost[v]);
        let mean_open_cost = if open.is_empty() {
            0.0
        } else {
            open.iter().map(|&v| sc(v)).sum::<f64>() / open.len() as f64
        };
        // Cost at each centroid: its cluster's open voxel nearest to it.
        let mut near: Vec<(f64, usize)> = vec![(f64::INFINITY, usize::MAX); centroids.len()];
        for (&v, &c) in open.iter().zip(assignment) {
            let d = dist(&coords(grid.voxel(v)), &centroids[c]);
            if d < near[c].0 {
                near[c] = (d, v);
            }
        }
        let cc: Vec<f64> = near
            .iter()
            .filter(|(_, v)| *v != usize::MAX)
            .map(|&(_, v)| sc(v))
            .collect();
        let mean_centroid_cost = if cc.is_empty() {
            mean_open_cost
        } else {
            cc.iter().sum::<f64>() / cc.len() as f64
        };
        // Eq. 26.
        let factor = mean_open_cost.min(mean_centroid_cost);
        let (o, d) = (coords(q.start), coords(q.goal));
        let od = [d[0] - o[0], d[1] - o[1], d[2] - o[2]];
        let mut ordered: Vec<(f64, usize)> = centroids
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let t = (c[0] - o[0]) * od[0] + (c[1] - o[1]) * od[1] + (c[2] - o[2]) * od[2];
                (t, i)
            })
            .collect();
        ordered.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut track = vec![o];
        track.extend(ordered.iter().map(|&(_, i)| centroids[i]));
        track.push(d);
        let mut rest = vec![0.0; track.len()];
        for m in (0..track.len() - 1).rev() {
            rest[m] = rest[m + 1] + dist(&track[m], &track[m + 1]);
        }
        HeuristicInfo {
            factor,
            mean_open_cost,
            mean_centroid_cost,
            track,
            rest,
        }
    }

    /// Algorithm 3, Line 10: heuristic distance along the main track (see the module docs).
    pub fn h_ctrs(&self, v: Voxel) -> f64 {
        let p = coords(v);
        let mut best = (f64::INFINITY, 0usize);
        for s in 0..self.track.len() - 1 {
            let d = seg_dist2(&p, &self.track[s], &self.track[s + 1]);
            if d < best.0 {
                best = (d, s);
            }
        }
        let t = best.1 + 1;
        self.factor * (dist(&p, &self.track[t]) + self.rest[t])
    }

    /// The deviation of Line 11, relative to the origin's heuristic distance.
    pub fn deviation(&self, v: Voxel, start: Voxel, goal: Voxel) -> f64 {
        let scale = h_dist(self.factor, start, goal);
        if !(scale > 0.0) {
            return 0.0;
        }
        (self.h_ctrs(v) - h_dist(self.factor, v, goal)) / scale
    }
}

#[derive(PartialEq)]
struct Entry {
    f: f64,
    g: f64,
    v: u32,
}
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on f, then larger g (deeper), then lower index: deterministic.
        o.f.total_cmp(&self.f)
            .then(self.g.total_cmp(&o.g))
            .then(o.v.cmp(&self.v))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// RiskA* (Algorithm 3) on the whole map with threshold `epsilon`. Returns the path (start and
/// goal included) and the voxels expanded, or `None` when the pruned graph has no path.
pub fn risk_astar(
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    info: &HeuristicInfo,
    epsilon: f64,
    weight: f64,
) -> (Option<Vec<Voxel>>, usize) {
    let n = grid.len();
    let (s, g) = (grid.index(q.start), grid.index(q.goal));
    // Per voxel: 0 unknown, 1 admitted (h computed), 2 pruned.
    let mut state = vec![0u8; n];
    let mut h = vec![0.0f64; n];
    let mut gbest = vec![f64::INFINITY; n];
    let mut parent = vec![u32::MAX; n];
    let mut closed = vec![false; n];
    let mut heap = BinaryHeap::new();
    let admit = |v: usize, state: &mut [u8], h: &mut [f64]| -> bool {
        if state[v] == 0 {
            let vox = grid.voxel(v);
            let keep = v == s || v == g || info.deviation(vox, q.start, q.goal) < epsilon;
            state[v] = if keep { 1 } else { 2 };
            h[v] = weight * h_dist(info.factor, vox, q.goal);
        }
        state[v] == 1
    };
    admit(s, &mut state, &mut h);
    gbest[s] = 0.0;
    heap.push(Entry {
        f: h[s],
        g: 0.0,
        v: s as u32,
    });
    let mut expanded = 0usize;
    while let Some(Entry { g: gu, v, .. }) = heap.pop() {
        let u = v as usize;
        if closed[u] || gu > gbest[u] {
            continue;
        }
        closed[u] = true;
        expanded += 1;
        if u == g {
            let mut path = vec![grid.voxel(g)];
            let mut c = g;
            while c != s {
                c = parent[c] as usize;
                path.push(grid.voxel(c));
            }
            path.reverse();
            return (Some(path), expanded);
        }
        let vu = grid.voxel(u);
        let mut bits = allowed_mask(grid, cost, vu, q.moves);
        while bits != 0 {
            let d = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let (di, dj, dk) = MOVES[d];
            let w = grid.index(Voxel::new(
                (vu.i as i64 + di as i64) as usize,
                (vu.j as i64 + dj as i64) as usize,
                (vu.k as i64 + dk as i64) as usize,
            ));
            if closed[w] || !admit(w, &mut state, &mut h) {
                continue;
            }
            let len = grid.step_length(di as i64, dj as i64, dk as i64);
            let gw = gu + edge_weight(q, cost[u], cost[w], len);
            if gw < gbest[w] {
                gbest[w] = gw;
                parent[w] = u as u32;
                heap.push(Entry {
                    f: gw + h[w],
                    g: gw,
                    v: w as u32,
                });
            }
        }
    }
    (None, expanded)
}

/// EDA-FRA* (Algorithm 2). `plan.optimal` is false; the notes say when ε was widened or the
/// best mask's path was used instead of RiskA*'s.
pub fn eda_fra(
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    params: &FraParams,
    seed: u64,
) -> Result<MetaResult, PlanError> {
    params.validate()?;
    CostField::new(grid, cost)?;
    check_query(grid, cost, q)?;
    let (eda, mask) = run_eda(grid, cost, q, &params.eda, seed)?;
    let mut stats = eda.stats.clone();
    // Lines 6–9: the open voxels of the best mask (obstacles are never open).
    let open: Vec<usize> = (0..grid.len()).filter(|&v| mask.get(v)).collect();
    let pts: Vec<[f64; 3]> = open.iter().map(|&v| coords(grid.voxel(v))).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6b6d_6561_6e73); // "kmeans"
    let cl = kmeans(&pts, params.k, 100, &mut rng);
    let info = HeuristicInfo::new(grid, cost, q, &open, &cl.centroids, &cl.assignment);
    let mut eps = params.epsilon;
    for attempt in 0..=params.max_widenings {
        let (path, expanded) = risk_astar(grid, cost, q, &info, eps, params.heuristic_weight);
        stats.astar_calls += 1;
        stats.expanded += expanded;
        if let Some(path) = path {
            if attempt > 0 {
                stats.notes.push(format!(
                    "deviation rule ε = {} left no path; widened to ε = {eps}",
                    params.epsilon
                ));
            }
            let c = path_cost(grid, cost, &path, q.objective, q.distance_weight);
            return Ok(MetaResult {
                plan: PlanResult {
                    path,
                    cost: c,
                    expanded,
                    optimal: false,
                },
                stats,
            });
        }
        eps *= params.epsilon_growth;
    }
    stats.notes.push(format!(
        "deviation rule left no path up to ε = {}; returned the best mask's A* path",
        eps / params.epsilon_growth
    ));
    Ok(MetaResult {
        plan: eda.plan,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize, nz: usize) -> GridSpec {
        crate::planner::tests::g(nx, ny, nz, 100.0, 30.0)
    }

    #[test]
    fn eq25_eq26_on_a_tiny_grid() {
        // 3×3×1 grid, costs 1..9 by index; goal (2,2,0).
        let g = grid(3, 3, 1);
        let cost: Vec<f64> = (1..=9).map(|c| c as f64).collect();
        let q = Query::new(Voxel::new(0, 0, 0), Voxel::new(2, 2, 0), Objective::Vertex);
        // Eq. 25: f · Euclid distance in index units.
        assert!((h_dist(2.0, Voxel::new(0, 0, 0), q.goal) - 2.0 * 8f64.sqrt()).abs() < 1e-12);
        assert_eq!(h_dist(2.0, q.goal, q.goal), 0.0);
        // Open voxels: 0 (c=1), 1 (c=2), 4 (c=5), 8 (c=9): mean 4.25.
        let open = [0usize, 1, 4, 8];
        // One centroid at (1,1,0) → nearest open voxel 4 (c=5): mean centroid cost 5.
        let info = HeuristicInfo::new(&g, &cost, &q, &open, &[[1.0, 1.0, 0.0]], &[0, 0, 0, 0]);
        assert!((info.mean_open_cost - 4.25).abs() < 1e-12);
        assert!((info.mean_centroid_cost - 5.0).abs() < 1e-12);
        assert!(
            (info.factor - 4.25).abs() < 1e-12,
            "Eq. 26 takes the minimum"
        );
        // Two centroids: (0.4,0.2,0) → voxel 0 (c=1) and (1.9,1.6,0) → voxel 8 (c=9) → mean 5;
        // with cheaper centroids the min switches to the centroid term.
        let info2 = HeuristicInfo::new(
            &g,
            &cost,
            &q,
            &open,
            &[[0.4, 0.2, 0.0], [0.6, 0.9, 0.0]],
            &[0, 0, 1, 1],
        );
        // Cluster 1 = {4 (c=5), 8 (c=9)}: nearest to (0.6,0.9) is voxel 4 (c=5); cluster 0 nearest voxel 0 (c=1).
        assert!((info2.mean_centroid_cost - 3.0).abs() < 1e-12);
        assert!((info2.factor - 3.0).abs() < 1e-12);
        // The track is origin → centroids → goal; on the straight line the deviation is 0.
        let info3 = HeuristicInfo::new(&g, &cost, &q, &open, &[[1.0, 1.0, 0.0]], &[0, 0, 0, 0]);
        assert_eq!(info3.track.len(), 3);
        assert!((info3.rest[0] - 8f64.sqrt()).abs() < 1e-12);
        assert!(info3.deviation(Voxel::new(1, 1, 0), q.start, q.goal).abs() < 1e-12);
        // Off the track: (2,0,0) nearest segment 0 → target (1,1): h_ctrs = f(√2 + √2), h_dest = 2f.
        let dev = info3.deviation(Voxel::new(2, 0, 0), q.start, q.goal);
        assert!((dev - (2.0 * 2f64.sqrt() - 2.0) / 8f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn fallback_when_nothing_passes_the_deviation_test() {
        // A wall forces a detour that the straight track forbids with ε = 0.
        let g = grid(7, 7, 1);
        let mut cost = vec![1.0; g.len()];
        for j in 0..6 {
            cost[g.index(Voxel::new(3, j, 0))] = f64::INFINITY;
        }
        let q = Query::new(Voxel::new(0, 0, 0), Voxel::new(6, 0, 0), Objective::Vertex);
        let p = FraParams {
            epsilon: 0.0,
            epsilon_growth: 2.0,
            max_widenings: 1,
            eda: EdaParams {
                population: 4,
                iterations: 2,
                corridor_width: 0.0,
                p_min: 1.0,
                p_max: 1.0,
                parallel: false,
                ..EdaParams::default()
            },
            k: 1,
            heuristic_weight: 1.0,
        };
        let r = eda_fra(&g, &cost, &q, &p, 3).unwrap();
        assert!(
            r.stats.notes.iter().any(|n| n.contains("best mask")),
            "{:?}",
            r.stats.notes
        );
        let exact = super::super::dijkstra(&g, &cost, &q).unwrap();
        assert_eq!(
            r.plan.cost, exact.cost,
            "full mask: the fallback path is optimal"
        );
        // With a wide ε RiskA* itself finds a path.
        let p2 = FraParams { epsilon: 5.0, ..p };
        let r2 = eda_fra(&g, &cost, &q, &p2, 3).unwrap();
        assert!(r2.stats.notes.is_empty(), "{:?}", r2.stats.notes);
        assert!(r2.plan.cost >= exact.cost);
    }
}
