//! Ant colony optimisation, the paper's §5.2 benchmark (the paper gives no details; this is a
//! standard max–min ant system on the voxel graph).
//!
//! - Pheromone τ on voxels (τ0 = 1, clamped to [`AcoParams::tau_min`], [`AcoParams::tau_max`]).
//! - Each ant walks from the start over the query's moves ([`Moves`](super::Moves)), never into
//!   an obstacle nor a voxel it has
//!   already visited (so its path is simple), choosing the next voxel w with probability
//!   ∝ τ(w)^α · η(w)^β · π(u, w)^γ, where η(w) = 1 / (c(w) + κ) is the risk desirability
//!   (c = the weight of a horizontal step into w, κ = 1 % of the mean free c), and
//!   π(u, w) ∈ [0, 1] the goal-directedness of the move (1 straight to the goal, ½ sideways,
//!   0 straight away; index coordinates). An ant that is stuck or exceeds
//!   `max_steps_factor × (nx + ny + nz)` steps fails.
//! - After each iteration τ evaporates (τ ← (1 − ρ)τ) and the iteration-best and the best-so-far
//!   ants deposit Q / cost on their voxels, Q = the cost of the first path found.
//! - Determinism: ant a of iteration t draws from its own ChaCha8 stream derived from
//!   (seed, t, a); ants run in parallel and are combined in index order.

use super::eda::{MetaResult, MetaStats};
use super::fra::step_cost;
use super::moves::allowed_mask;
use super::{check_query, path_cost, CostField, PlanError, PlanResult, Query};
use crate::grid::{GridSpec, Voxel, MOVES};
use crate::seeded::StableDraws;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Parameters of the ant colony.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcoParams {
    /// Ants per iteration.
    pub ants: usize,
    /// Iterations.
    pub iterations: usize,
    /// Evaporation rate ρ in (0, 1].
    pub evaporation: f64,
    /// Pheromone exponent α (≥ 0).
    pub alpha: f64,
    /// Risk-desirability exponent β (≥ 0).
    pub beta: f64,
    /// Goal-directedness exponent γ (≥ 0).
    pub goal_bias: f64,
    /// Lower pheromone bound (> 0).
    pub tau_min: f64,
    /// Upper pheromone bound (≥ tau_min).
    pub tau_max: f64,
    /// Step limit per ant, as a multiple of nx + ny + nz.
    pub max_steps_factor: usize,
    /// Run the ants of an iteration on all cores (results are identical either way).
    pub parallel: bool,
}

impl Default for AcoParams {
    /// 40 ants × 60 iterations, ρ = 0.1, α = 1, β = 2, γ = 6, τ ∈ [0.01, 10].
    fn default() -> Self {
        AcoParams {
            ants: 40,
            iterations: 60,
            evaporation: 0.1,
            alpha: 1.0,
            beta: 2.0,
            goal_bias: 6.0,
            tau_min: 0.01,
            tau_max: 10.0,
            max_steps_factor: 4,
            parallel: true,
        }
    }
}

impl AcoParams {
    /// Check the ranges.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |what: &'static str, value: f64, rule: &'static str| {
            Err(PlanError::InvalidParameter { what, value, rule })
        };
        if self.ants == 0 {
            return bad("ACO ants", 0.0, "≥ 1");
        }
        if self.iterations == 0 {
            return bad("ACO iterations", 0.0, "≥ 1");
        }
        if !(self.evaporation > 0.0 && self.evaporation <= 1.0) {
            return bad("ACO evaporation", self.evaporation, "in (0, 1]");
        }
        for (w, v) in [
            ("ACO alpha", self.alpha),
            ("ACO beta", self.beta),
            ("ACO goal bias", self.goal_bias),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(w, v, "≥ 0");
            }
        }
        if !(self.tau_min > 0.0 && self.tau_max >= self.tau_min && self.tau_max.is_finite()) {
            return bad("ACO tau_min", self.tau_min, "> 0 and ≤ tau_max");
        }
        if self.max_steps_factor == 0 {
            return bad("ACO max steps factor", 0.0, "≥ 1");
        }
        Ok(())
    }
}

fn dist_idx(a: Voxel, b: Voxel) -> f64 {
    let d = |x: usize, y: usize| x as f64 - y as f64;
    (d(a.i, b.i).powi(2) + d(a.j, b.j).powi(2) + d(a.k, b.k).powi(2)).sqrt()
}

fn ant_seed(seed: u64, it: usize, ant: usize) -> u64 {
    // splitmix64 over the triple: independent, machine-independent streams.
    let mut z = seed
        ^ (it as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (ant as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

struct Colony<'a> {
    grid: &'a GridSpec,
    cost: &'a [f64],
    q: &'a Query,
    eta: Vec<f64>,
    p: AcoParams,
    max_steps: usize,
}

impl Colony<'_> {
    fn walk(&self, tau: &[f64], rng: &mut ChaCha8Rng) -> Option<Vec<Voxel>> {
        let g = self.grid;
        let goal = self.q.goal;
        let mut visited = vec![false; g.len()];
        let mut u = self.q.start;
        visited[g.index(u)] = true;
        let mut path = vec![u];
        let mut cand: Vec<(Voxel, f64)> = Vec::with_capacity(26);
        while u != goal {
            if path.len() > self.max_steps {
                return None;
            }
            cand.clear();
            let du = dist_idx(u, goal);
            let mut total = 0.0;
            let mut bits = allowed_mask(g, self.cost, u, self.q.moves);
            while bits != 0 {
                let d = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let (di, dj, dk) = MOVES[d];
                let w = Voxel::new(
                    (u.i as i64 + di as i64) as usize,
                    (u.j as i64 + dj as i64) as usize,
                    (u.k as i64 + dk as i64) as usize,
                );
                let wi = g.index(w);
                if visited[wi] {
                    continue;
                }
                if w == goal {
                    // The goal in reach: take it (any other move only lengthens the path).
                    cand.clear();
                    cand.push((w, 1.0));
                    total = 1.0;
                    break;
                }
                let step = ((di * di + dj * dj + dk * dk) as f64).sqrt();
                let prog = (((du - dist_idx(w, goal)) / step + 1.0) * 0.5).clamp(0.0, 1.0);
                let mut wt = self.eta[wi] * prog.powf(self.p.goal_bias);
                if self.p.alpha != 0.0 {
                    wt *= if self.p.alpha == 1.0 {
                        tau[wi]
                    } else {
                        tau[wi].powf(self.p.alpha)
                    };
                }
                if wt > 0.0 {
                    total += wt;
                    cand.push((w, wt));
                }
            }
            if cand.is_empty() || !(total > 0.0) {
                return None;
            }
            let mut r = rng.unit_f64() * total;
            let mut next = cand[cand.len() - 1].0;
            for &(w, wt) in &cand {
                if r < wt {
                    next = w;
                    break;
                }
                r -= wt;
            }
            visited[g.index(next)] = true;
            path.push(next);
            u = next;
        }
        Some(path)
    }
}

/// ACO baseline. `plan.optimal` is false; `stats.infeasible` counts the ants that failed.
pub fn aco(
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    params: &AcoParams,
    seed: u64,
) -> Result<MetaResult, PlanError> {
    params.validate()?;
    let field = CostField::new(grid, cost)?;
    check_query(grid, cost, q)?;
    let n = grid.len();
    let sc: Vec<f64> = cost.iter().map(|&c| step_cost(grid, q, c)).collect();
    let free: Vec<f64> = sc.iter().copied().filter(|c| c.is_finite()).collect();
    let mean = free.iter().sum::<f64>() / free.len().max(1) as f64;
    let kappa = (0.01 * mean).max(1e-12);
    let eta: Vec<f64> = sc
        .iter()
        .map(|&c| {
            if c.is_finite() {
                (1.0 / (c + kappa)).powf(params.beta)
            } else {
                0.0
            }
        })
        .collect();
    let colony = Colony {
        grid,
        cost,
        q,
        eta,
        p: *params,
        max_steps: params.max_steps_factor * (grid.nx + grid.ny + grid.nz),
    };
    let mut tau = vec![1.0f64; n];
    let mut best: Option<(Vec<Voxel>, f64, usize)> = None;
    let mut q_dep = 0.0;
    let mut stats = MetaStats::default();
    for it in 0..params.iterations {
        let run = |a: usize| {
            let mut rng = ChaCha8Rng::seed_from_u64(ant_seed(seed, it, a));
            colony.walk(&tau, &mut rng)
        };
        let paths: Vec<Option<Vec<Voxel>>> = if params.parallel {
            (0..params.ants).into_par_iter().map(run).collect()
        } else {
            (0..params.ants).map(run).collect()
        };
        let mut it_best: Option<(Vec<Voxel>, f64)> = None;
        for p in paths {
            match p {
                None => stats.infeasible += 1,
                Some(p) => {
                    stats.expanded += p.len();
                    let c = path_cost(grid, cost, &p, q.objective, q.distance_weight);
                    if it_best.as_ref().is_none_or(|(_, bc)| c < *bc) {
                        it_best = Some((p, c));
                    }
                }
            }
        }
        for t in tau.iter_mut() {
            *t *= 1.0 - params.evaporation;
        }
        if let Some((p, c)) = it_best {
            if best.is_none() {
                q_dep = c.max(1e-300);
            }
            if best.as_ref().is_none_or(|(_, bc, _)| c < *bc) {
                best = Some((p.clone(), c, it + 1));
            }
            for v in &p {
                tau[grid.index(*v)] += q_dep / c.max(1e-300);
            }
        }
        if let Some((bp, bc, _)) = &best {
            for v in bp {
                tau[grid.index(*v)] += q_dep / bc.max(1e-300);
            }
        }
        for t in tau.iter_mut() {
            *t = t.clamp(params.tau_min, params.tau_max);
        }
        stats.iterations = it + 1;
    }
    match best {
        Some((path, c, it)) => {
            stats.best_iteration = it;
            Ok(MetaResult {
                plan: PlanResult {
                    expanded: path.len(),
                    path,
                    cost: c,
                    optimal: false,
                },
                stats,
            })
        }
        None => {
            // No ant reached the goal: the exact planner decides (its NoPath error when there
            // is no path at all), and the note says so.
            let plan = super::Workspace::new().astar(&field, q)?;
            stats.notes.push(format!(
                "no ant of {} iterations reached the goal; returned plain A*",
                stats.iterations
            ));
            Ok(MetaResult { plan, stats })
        }
    }
}
