//! EDA-RA* (paper §4.2, Algorithm 1): an estimation-of-distribution algorithm over binary voxel
//! masks, with an exact A* restricted to each mask as the inner loop.
//!
//! - A population of masks is sampled from a probability array `p` (one entry per voxel): a free
//!   voxel is open with probability `p[v]`; the start and the goal are always open, obstacles
//!   always closed (Algorithm 1, Lines 7–11).
//! - Each mask is evaluated by [`Workspace::astar_restricted`] (exact within the mask, admissible
//!   heuristic), so every mask's path is the optimum *inside* that mask; its fitness is Eq. 24, the
//!   path's objective value (for the default `Vertex` objective: Σ C_total of the voxels entered).
//! - Masks without a path get the population's maximum fitness (Line 18); if no mask of a
//!   generation has a path they are all equal and the update uses the whole population.
//! - The `dominant_fraction` best masks update `p` by Eq. 23:
//!   `p ← (1 − l_rate)·p + l_rate·DS/DN` where DS is the element-wise sum of the dominant masks
//!   and DN their number ([`eq23_update`]).
//! - The best path over all generations is returned (elitism: a later generation never makes the
//!   answer worse).
//!
//! **Decision (initial p, paper: "initialize the probability matrix"):** `p0` is informative and
//! cheap to compute, no search involved ([`initial_probabilities`]):
//! `p0(v) = p_min + (p_max − p_min) · s_risk(v)^γ · s_corr(v)`, where `s_risk` = 1 − (rank of
//! the voxel's cost among the free voxels)/(free − 1) (1 = cheapest), and `s_corr` =
//! exp(−(d/W)²) with d the horizontal distance of the column centroid from the straight
//! origin–destination segment and W = `corridor_width` × that segment's horizontal length
//! (`corridor_width` = 0 switches the corridor term off). This keeps the masks sparse
//! (mean open share ≈ 0.4 with the defaults), so A* really searches a restricted region.
//!
//! **Determinism:** all masks of a generation are sampled from one ChaCha8 stream in index
//! order on the calling thread; the A* evaluations run in parallel (rayon) and are collected in
//! index order; sorting is stable with the index as tie-break. Same seed ⇒ same path on every
//! machine and with any number of threads.

use super::{CostField, PlanError, PlanResult, Query, VoxelMask, Workspace};
use crate::grid::GridSpec;
use crate::seeded::StableDraws;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Parameters of the EDA (Algorithm 1). Defaults: see [`EdaParams::default`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdaParams {
    /// Masks per generation (populationSize).
    pub population: usize,
    /// Generations (iterations of the outer loop).
    pub iterations: usize,
    /// Share of the population used as dominant species, in (0, 1] (DN = ceil(share · population)).
    pub dominant_fraction: f64,
    /// Learning rate l_rate of Eq. 23, in (0, 1].
    pub learning_rate: f64,
    /// Initial probability of the most promising voxels, in (0, 1].
    pub p_max: f64,
    /// Initial probability floor of every free voxel, in [0, p_max].
    pub p_min: f64,
    /// Exponent γ on the risk-rank score (≥ 0; 0 ignores risk).
    pub risk_exponent: f64,
    /// Corridor half-width W as a fraction of the origin–destination horizontal length
    /// (≥ 0; 0 switches the corridor term off).
    pub corridor_width: f64,
    /// Evaluate the population on all cores (results are identical either way).
    pub parallel: bool,
}

impl Default for EdaParams {
    /// The defaults reproduce the paper's quality on the default city and its random patterns
    /// (see `src/experiment/README.md`): 30 masks × 12 generations, top 20 % dominant,
    /// l_rate 0.3, p0 from 0.02 to 0.95 with γ = 1 and a corridor of half-width 0.5 × OD length
    /// (final masks open ≈ 41 % of the free voxels on the paper's grid).
    fn default() -> Self {
        EdaParams {
            population: 30,
            iterations: 12,
            dominant_fraction: 0.2,
            learning_rate: 0.3,
            p_max: 0.95,
            p_min: 0.02,
            risk_exponent: 1.0,
            corridor_width: 0.5,
            parallel: true,
        }
    }
}

impl EdaParams {
    /// Check the ranges; the error names the parameter.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |what: &'static str, value: f64, rule: &'static str| {
            Err(PlanError::InvalidParameter { what, value, rule })
        };
        if self.population == 0 {
            return bad("EDA population", 0.0, "≥ 1");
        }
        if self.iterations == 0 {
            return bad("EDA iterations", 0.0, "≥ 1");
        }
        if !(self.dominant_fraction > 0.0 && self.dominant_fraction <= 1.0) {
            return bad("EDA dominant fraction", self.dominant_fraction, "in (0, 1]");
        }
        if !(self.learning_rate > 0.0 && self.learning_rate <= 1.0) {
            return bad("EDA learning rate", self.learning_rate, "in (0, 1]");
        }
        if !(self.p_max > 0.0 && self.p_max <= 1.0) {
            return bad("EDA p_max", self.p_max, "in (0, 1]");
        }
        if !(self.p_min >= 0.0 && self.p_min <= self.p_max) {
            return bad("EDA p_min", self.p_min, "in [0, p_max]");
        }
        if !(self.risk_exponent.is_finite() && self.risk_exponent >= 0.0) {
            return bad("EDA risk exponent", self.risk_exponent, "≥ 0");
        }
        if !(self.corridor_width.is_finite() && self.corridor_width >= 0.0) {
            return bad("EDA corridor width", self.corridor_width, "≥ 0");
        }
        Ok(())
    }

    /// DN: the number of dominant masks.
    pub fn dominant_count(&self) -> usize {
        ((self.dominant_fraction * self.population as f64).ceil() as usize)
            .clamp(1, self.population)
    }
}

/// What a metaheuristic run did, beside its path.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MetaStats {
    /// Generations (EDA) or iterations (ACO) run.
    pub iterations: usize,
    /// Calls of A* (EDA: one per mask; EDA-FRA: plus the RiskA* runs).
    pub astar_calls: usize,
    /// Voxels expanded by all the searches together.
    pub expanded: usize,
    /// Mean over the final generation's masks of (open voxels / free voxels); 0 for ACO.
    pub mean_open_share: f64,
    /// Open share of the mask whose path was returned (EDA) ; 0 for ACO.
    pub best_open_share: f64,
    /// Masks (or ants) that found no path, over the whole run.
    pub infeasible: usize,
    /// Generation (1-based) in which the returned path was found.
    pub best_iteration: usize,
    /// Anything the caller should know (EDA-FRA fallbacks, widened ε).
    pub notes: Vec<String>,
}

/// The result of a metaheuristic: the path (with `optimal = false`) and the run's statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct MetaResult {
    /// The path found (legal, start and goal included).
    pub plan: PlanResult,
    /// Run statistics.
    pub stats: MetaStats,
}

/// The informative initial probability array (module docs, **Decision**): obstacles 0, start and
/// goal 1.
pub fn initial_probabilities(
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    params: &EdaParams,
) -> Vec<f64> {
    let n = grid.len();
    let mut free: Vec<usize> = (0..n).filter(|&v| cost[v] < f64::INFINITY).collect();
    // Rank by cost (stable: index breaks ties), 0 = cheapest.
    free.sort_by(|&a, &b| cost[a].total_cmp(&cost[b]).then(a.cmp(&b)));
    let mut s_risk = vec![0.0f64; n];
    let denom = (free.len().max(2) - 1) as f64;
    for (rank, &v) in free.iter().enumerate() {
        s_risk[v] = 1.0 - rank as f64 / denom;
    }
    let (sx, sy) = grid.column_centroid(q.start.i, q.start.j);
    let (gx, gy) = grid.column_centroid(q.goal.i, q.goal.j);
    let (dx, dy) = (gx - sx, gy - sy);
    let len2 = dx * dx + dy * dy;
    let w = params.corridor_width * len2.sqrt().max(grid.l_xy_m);
    let ncols = grid.columns();
    let s_corr: Vec<f64> = (0..ncols)
        .map(|col| {
            if params.corridor_width == 0.0 {
                return 1.0;
            }
            let (x, y) = grid.column_centroid(col % grid.nx, col / grid.nx);
            let t = if len2 > 0.0 {
                (((x - sx) * dx + (y - sy) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (px, py) = (sx + t * dx - x, sy + t * dy - y);
            let d2 = px * px + py * py;
            (-d2 / (w * w)).exp()
        })
        .collect();
    let mut p = vec![0.0f64; n];
    for &v in &free {
        let sr = if params.risk_exponent == 0.0 {
            1.0
        } else {
            s_risk[v].powf(params.risk_exponent)
        };
        p[v] = params.p_min + (params.p_max - params.p_min) * sr * s_corr[v % ncols];
    }
    p[grid.index(q.start)] = 1.0;
    p[grid.index(q.goal)] = 1.0;
    p
}

/// Sample one mask from `p` (Algorithm 1, Lines 8–9): voxel v is open when a uniform draw is
/// below `p[v]`; obstacles are always closed, start and goal always open. One draw per free
/// voxel, in index order.
pub fn sample_mask(
    cost: &[f64],
    p: &[f64],
    start: usize,
    goal: usize,
    rng: &mut ChaCha8Rng,
) -> VoxelMask {
    let mut m = VoxelMask::new(p.len(), false);
    let words = m.words_mut();
    for (v, (&c, &pv)) in cost.iter().zip(p).enumerate() {
        if c < f64::INFINITY && rng.unit_f64() < pv {
            words[v >> 6] |= 1 << (v & 63);
        }
    }
    m.set(start, true);
    m.set(goal, true);
    m
}

/// Eq. 23: `p ← (1 − l_rate)·p + l_rate·DS/DN`, with DS the element-wise sum of the `dominant`
/// masks and DN their number.
pub fn eq23_update(p: &mut [f64], dominant: &[&VoxelMask], l_rate: f64) {
    let dn = dominant.len() as f64;
    if dominant.is_empty() {
        return;
    }
    let mut ds = vec![0u32; p.len()];
    for m in dominant {
        for (v, d) in ds.iter_mut().enumerate() {
            *d += m.get(v) as u32;
        }
    }
    for (pv, &d) in p.iter_mut().zip(&ds) {
        *pv = (1.0 - l_rate) * *pv + l_rate * (d as f64 / dn);
    }
}

/// Line 18: masks without a path (`None`) get the maximum fitness of the population (or +inf
/// when no mask found a path).
pub fn fill_infeasible(fitness: &[Option<f64>]) -> Vec<f64> {
    let max = fitness
        .iter()
        .flatten()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let fill = if max.is_finite() { max } else { f64::INFINITY };
    fitness.iter().map(|f| f.unwrap_or(fill)).collect()
}

/// Indices of the population sorted by fitness (stable: the index breaks ties).
pub fn rank(fitness: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..fitness.len()).collect();
    idx.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]).then(a.cmp(&b)));
    idx
}

/// The EDA loop (Algorithm 1), returning the best path found, its mask and the statistics.
pub(crate) fn run_eda(
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    params: &EdaParams,
    seed: u64,
) -> Result<(MetaResult, VoxelMask), PlanError> {
    params.validate()?;
    let field = CostField::new(grid, cost)?;
    // Endpoints inside the grid and not blocked, parameters finite: the exact planner's errors.
    super::check_query(grid, cost, q)?;
    let (s, g) = (grid.index(q.start), grid.index(q.goal));
    let free = field.free_voxels().max(1) as f64;
    let mut p = initial_probabilities(grid, cost, q, params);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dn = params.dominant_count();
    let mut best: Option<(PlanResult, VoxelMask, usize)> = None;
    let mut stats = MetaStats::default();
    let mut last_masks: Vec<VoxelMask> = Vec::new();
    let mut serial_ws = Workspace::new();
    for it in 0..params.iterations {
        let masks: Vec<VoxelMask> = (0..params.population)
            .map(|_| sample_mask(cost, &p, s, g, &mut rng))
            .collect();
        let eval = |ws: &mut Workspace, m: &VoxelMask| ws.astar_restricted(&field, q, m);
        let results: Vec<Result<PlanResult, PlanError>> = if params.parallel {
            masks
                .par_iter()
                .map_init(Workspace::new, |ws, m| eval(ws, m))
                .collect()
        } else {
            masks.iter().map(|m| eval(&mut serial_ws, m)).collect()
        };
        stats.astar_calls += results.len();
        let mut fit = Vec::with_capacity(results.len());
        let mut plans: Vec<Option<PlanResult>> = Vec::with_capacity(results.len());
        for r in results {
            match r {
                Ok(pr) => {
                    stats.expanded += pr.expanded;
                    fit.push(Some(pr.cost));
                    plans.push(Some(pr));
                }
                Err(PlanError::NoPath { .. }) => {
                    stats.infeasible += 1;
                    fit.push(None);
                    plans.push(None);
                }
                Err(e) => return Err(e),
            }
        }
        let fitness = fill_infeasible(&fit);
        let order = rank(&fitness);
        if let Some(pr) = plans[order[0]].take() {
            if best.as_ref().is_none_or(|(b, _, _)| pr.cost < b.cost) {
                best = Some((pr, masks[order[0]].clone(), it + 1));
            }
        }
        let dominant: Vec<&VoxelMask> = order[..dn].iter().map(|&i| &masks[i]).collect();
        eq23_update(&mut p, &dominant, params.learning_rate);
        stats.iterations = it + 1;
        last_masks = masks;
    }
    stats.mean_open_share = last_masks
        .iter()
        .map(|m| m.count() as f64 / free)
        .sum::<f64>()
        / last_masks.len().max(1) as f64;
    match best {
        Some((mut plan, mask, it)) => {
            plan.optimal = false;
            stats.best_open_share = mask.count() as f64 / free;
            stats.best_iteration = it;
            Ok((MetaResult { plan, stats }, mask))
        }
        None => {
            // No mask of any generation had a path (masks far too sparse for this map): the
            // exact planner on the whole map decides, and the note says so.
            let mut plan = Workspace::new().astar(&field, q)?;
            plan.optimal = true;
            stats.notes.push(format!(
                "no mask of {} generations had a path; fell back to plain A* on the whole map",
                stats.iterations
            ));
            stats.astar_calls += 1;
            stats.expanded += plan.expanded;
            stats.best_open_share = 1.0;
            Ok((MetaResult { plan, stats }, VoxelMask::new(grid.len(), true)))
        }
    }
}

/// EDA-RA* (Algorithm 1): the best path over all generations; `plan.optimal` is false,
/// `plan.expanded` is the expansions of the search that produced it, `stats.expanded` the total.
pub fn eda_ra(
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    params: &EdaParams,
    seed: u64,
) -> Result<MetaResult, PlanError> {
    run_eda(grid, cost, q, params, seed).map(|(r, _)| r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Voxel;
    use crate::planner::aco::{aco, AcoParams};
    use crate::planner::fra::{eda_fra, FraParams};
    use crate::planner::{dijkstra, path_cost, Objective};
    use crate::seeded::StableDraws;
    use proptest::prelude::*;

    fn grid(nx: usize, ny: usize, nz: usize) -> GridSpec {
        crate::planner::tests::g(nx, ny, nz, 100.0, 30.0)
    }

    /// Every step one of the 26 moves, never an obstacle, start and goal included, cost as
    /// recomputed, never below the exact optimum.
    pub(crate) fn check_legal(g: &GridSpec, cost: &[f64], q: &Query, r: &PlanResult) {
        assert_eq!(r.path.first(), Some(&q.start));
        assert_eq!(r.path.last(), Some(&q.goal));
        for w in r.path.windows(2) {
            assert!(GridSpec::is_move(w[0], w[1]), "{} -> {}", w[0], w[1]);
        }
        for v in &r.path {
            assert!(cost[g.index(*v)].is_finite(), "enters obstacle {v}");
        }
        let bad = crate::planner::first_disallowed_step(g, cost, &r.path, q.moves);
        assert!(bad.is_none(), "{bad:?} not allowed under {} moves", q.moves);
        let c = path_cost(g, cost, &r.path, q.objective, q.distance_weight);
        assert!(
            (c - r.cost).abs() <= 1e-9 * c.abs().max(1.0),
            "{c} vs {}",
            r.cost
        );
        let exact = dijkstra(g, cost, q).unwrap();
        assert!(
            r.cost >= exact.cost * (1.0 - 1e-12),
            "beats the exact optimum: {} < {}",
            r.cost,
            exact.cost
        );
    }

    fn random_map(g: &GridSpec, seed: u64, obstacle_share: f64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..g.len())
            .map(|_| {
                if rng.unit_f64() < obstacle_share {
                    f64::INFINITY
                } else {
                    rng.unit_f64() * rng.unit_f64()
                }
            })
            .collect()
    }

    #[test]
    fn eq23_hand_computed() {
        // p = [0.5, 0.2, 0.9, 0.0], l = 0.25, dominant masks {1,1,0,0}, {1,0,0,1}:
        // DS/DN = [1, 0.5, 0, 0.5] → p' = 0.75 p + 0.25 DS/DN.
        let mut p = vec![0.5, 0.2, 0.9, 0.0];
        let a = VoxelMask::from_bools(&[true, true, false, false]);
        let b = VoxelMask::from_bools(&[true, false, false, true]);
        eq23_update(&mut p, &[&a, &b], 0.25);
        let want = [0.625, 0.275, 0.675, 0.125];
        for (x, y) in p.iter().zip(want) {
            assert!((x - y).abs() < 1e-15, "{p:?}");
        }
    }

    #[test]
    fn infeasible_masks_get_the_population_max() {
        assert_eq!(
            fill_infeasible(&[Some(3.0), None, Some(5.0), None]),
            vec![3.0, 5.0, 5.0, 5.0]
        );
        assert_eq!(fill_infeasible(&[None, None]), vec![f64::INFINITY; 2]);
        // Ranking is stable: ties keep index order, infeasible ones go last.
        assert_eq!(rank(&[5.0, 3.0, 5.0, 5.0]), vec![1, 0, 2, 3]);
    }

    #[test]
    fn sparse_masks_mostly_infeasible_still_plan() {
        // p ≈ 0: most masks have no path; the run still ends with a legal path and counts them.
        let g = grid(8, 8, 2);
        let cost = random_map(&g, 1, 0.0);
        let q = Query::new(Voxel::new(0, 0, 0), Voxel::new(7, 7, 1), Objective::Vertex);
        let p = EdaParams {
            population: 6,
            iterations: 3,
            p_min: 0.0,
            p_max: 0.05,
            corridor_width: 0.0,
            ..EdaParams::default()
        };
        let r = eda_ra(&g, &cost, &q, &p, 2).unwrap();
        assert!(r.stats.infeasible > 0);
        check_legal(&g, &cost, &q, &r.plan);
    }

    #[test]
    fn masks_respect_obstacles_and_endpoints() {
        let cost = vec![1.0, f64::INFINITY, 1.0, 1.0];
        let p = vec![0.0, 1.0, 1.0, 0.0];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let m = sample_mask(&cost, &p, 0, 3, &mut rng);
        assert!(m.get(0) && !m.get(1) && m.get(2) && m.get(3));
    }

    #[test]
    fn initial_probabilities_favour_cheap_corridor_voxels() {
        let g = grid(10, 10, 2);
        let mut cost: Vec<f64> = (0..g.len()).map(|v| v as f64).collect();
        cost[5] = f64::INFINITY;
        let q = Query::new(Voxel::new(0, 0, 0), Voxel::new(9, 9, 1), Objective::Vertex);
        let p = initial_probabilities(&g, &cost, &q, &EdaParams::default());
        assert_eq!(p[5], 0.0);
        assert_eq!(p[0], 1.0);
        assert_eq!(p[g.len() - 1], 1.0);
        // On the diagonal: cheaper (layer 0) beats dearer (layer 1); off the corridor is lower.
        let on0 = p[g.index(Voxel::new(4, 4, 0))];
        let on1 = p[g.index(Voxel::new(4, 4, 1))];
        let off0 = p[g.index(Voxel::new(9, 0, 0))];
        assert!(on0 > on1 && on0 > off0, "{on0} {on1} {off0}");
        assert!(p.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }

    #[test]
    fn deterministic_and_thread_independent() {
        let g = grid(12, 12, 3);
        let cost = random_map(&g, 7, 0.15);
        let mut cost = cost;
        cost[0] = 0.5;
        let last = g.len() - 1;
        cost[last] = 0.5;
        let q = Query::new(
            Voxel::new(0, 0, 0),
            Voxel::new(11, 11, 2),
            Objective::Vertex,
        );
        if dijkstra(&g, &cost, &q).is_err() {
            return;
        }
        let par = EdaParams {
            population: 8,
            iterations: 4,
            ..EdaParams::default()
        };
        let ser = EdaParams {
            parallel: false,
            ..par
        };
        let a = eda_ra(&g, &cost, &q, &par, 11).unwrap();
        let b = eda_ra(&g, &cost, &q, &ser, 11).unwrap();
        assert_eq!(a, b);
        check_legal(&g, &cost, &q, &a.plan);
        assert!(a.stats.mean_open_share > 0.0 && a.stats.mean_open_share < 1.0);
        let fp = FraParams {
            eda: par,
            ..FraParams::default()
        };
        let f1 = eda_fra(&g, &cost, &q, &fp, 5).unwrap();
        let f2 = eda_fra(&g, &cost, &q, &FraParams { eda: ser, ..fp }, 5).unwrap();
        assert_eq!(f1, f2);
        check_legal(&g, &cost, &q, &f1.plan);
        let ap = AcoParams {
            ants: 8,
            iterations: 5,
            ..AcoParams::default()
        };
        let a1 = aco(&g, &cost, &q, &ap, 3).unwrap();
        let a2 = aco(
            &g,
            &cost,
            &q,
            &AcoParams {
                parallel: false,
                ..ap
            },
            3,
        )
        .unwrap();
        assert_eq!(a1, a2);
        check_legal(&g, &cost, &q, &a1.plan);
    }

    #[test]
    fn blocked_goal_is_the_exact_planners_error() {
        let g = grid(4, 4, 1);
        let mut cost = vec![1.0; g.len()];
        cost[g.len() - 1] = f64::INFINITY;
        let q = Query::new(Voxel::new(0, 0, 0), Voxel::new(3, 3, 0), Objective::Vertex);
        assert!(matches!(
            eda_ra(&g, &cost, &q, &EdaParams::default(), 1),
            Err(PlanError::GoalBlocked { .. })
        ));
        // Walled off: no path at all.
        let mut cost = vec![1.0; g.len()];
        for j in 0..4 {
            cost[g.index(Voxel::new(2, j, 0))] = f64::INFINITY;
        }
        assert!(matches!(
            eda_ra(&g, &cost, &q, &EdaParams::default(), 1),
            Err(PlanError::NoPath { .. })
        ));
        assert!(matches!(
            aco(&g, &cost, &q, &AcoParams::default(), 1),
            Err(PlanError::NoPath { .. })
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        #[test]
        fn never_below_the_exact_optimum(seed in 0u64..10_000, nx in 3usize..9, ny in 3usize..9, nz in 1usize..4) {
            let g = grid(nx, ny, nz);
            let mut cost = random_map(&g, seed, 0.2);
            cost[0] = 0.1;
            let last = g.len() - 1;
            cost[last] = 0.1;
            let moves = if seed % 2 == 0 { crate::planner::Moves::Safe } else { crate::planner::Moves::Eq21 };
            let q = Query::new(Voxel::new(0, 0, 0), g.voxel(last), Objective::Vertex).with_moves(moves);
            if dijkstra(&g, &cost, &q).is_err() {
                return Ok(());
            }
            let ep = EdaParams { population: 6, iterations: 3, ..EdaParams::default() };
            check_legal(&g, &cost, &q, &eda_ra(&g, &cost, &q, &ep, seed).unwrap().plan);
            let fp = FraParams { eda: ep, ..FraParams::default() };
            check_legal(&g, &cost, &q, &eda_fra(&g, &cost, &q, &fp, seed).unwrap().plan);
            let ap = AcoParams { ants: 6, iterations: 4, ..AcoParams::default() };
            check_legal(&g, &cost, &q, &aco(&g, &cost, &q, &ap, seed).unwrap().plan);
        }
    }
}
