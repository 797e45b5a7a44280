//! Running the planners of the comparison on one map, with timing, and the per-table
//! experiment steps.

use crate::grid::{GridSpec, Voxel};
use crate::metrics::risk_index;
use crate::planner::eda::MetaStats;
use crate::planner::kind::{run_with, PlannerKind, PlannerParams};
use crate::planner::{
    path_length_m, CostField, Moves, Objective, PlanError, Query, Tie, Workspace,
};
use crate::risk::{RiskMap, Weights};
use std::time::Instant;

/// The planners of Table 1, in its column order (Dijkstra first: the ratios are to it).
pub const TABLE1_PLANNERS: [PlannerKind; 4] = [
    PlannerKind::Dijkstra,
    PlannerKind::Aco,
    PlannerKind::EdaRa,
    PlannerKind::EdaFra,
];

/// The planners of Table 4 and of the scaling experiment (Dijkstra first).
pub const TABLE4_PLANNERS: [PlannerKind; 3] = [
    PlannerKind::Dijkstra,
    PlannerKind::EdaRa,
    PlannerKind::EdaFra,
];

/// The move set of the paper's experiments by default: Eq. 21 as written (the experiments
/// reproduce the paper's tables on the paper's graph; `riskroute experiment --moves safe` runs
/// them on the corner-safe graph of SPEC §1 instead). `src/experiment/README.md`, decisions.
pub const PAPER_MOVES: Moves = Moves::Eq21;

/// Planner parameters, the move set and the seed of the stochastic planners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Parameters of the seeded planners.
    pub params: PlannerParams,
    /// Seed of the stochastic planners.
    pub seed: u64,
    /// The move set every query of the experiment uses ([`PAPER_MOVES`] by default).
    pub moves: Moves,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            params: PlannerParams::default(),
            seed: 0,
            moves: PAPER_MOVES,
        }
    }
}

impl PlannerConfig {
    /// The vertex-objective query of an experiment from `start` to `goal`, with the
    /// configuration's move set.
    pub fn query(&self, start: Voxel, goal: Voxel) -> Query {
        Query::new(start, goal, Objective::Vertex).with_moves(self.moves)
    }

    /// Check every planner's parameter ranges; the error names the parameter.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.params.eda.validate()?;
        self.params.fra.validate()?;
        self.params.aco.validate()
    }
}

/// One planner's result on one map.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Which planner.
    pub planner: PlannerKind,
    /// The path, start and goal included.
    pub path: Vec<Voxel>,
    /// Objective value (`Vertex`: Σ C_total of the voxels entered).
    pub cost: f64,
    /// Risk index: Σ C_total over the path's voxels, start included (SPEC §4).
    pub risk_index: f64,
    /// Length, km.
    pub distance_km: f64,
    /// Wall-clock time of the planner call, seconds.
    pub time_s: f64,
    /// Voxels expanded (all searches together).
    pub expanded: usize,
    /// Metaheuristic statistics (None for Dijkstra).
    pub stats: Option<MetaStats>,
}

impl Run {
    /// Mean open share of the final masks (EDA planners; 0 otherwise).
    pub fn mean_open_share(&self) -> f64 {
        self.stats.as_ref().map_or(0.0, |s| s.mean_open_share)
    }

    /// The run's notes (fallbacks, widened ε), joined by "; ".
    pub fn notes(&self) -> String {
        self.stats
            .as_ref()
            .map(|s| s.notes.join("; "))
            .unwrap_or_default()
    }
}

/// Run one planner on `cost` (the `Vertex` objective and the move set of `q`), timed.
pub fn run_planner(
    planner: PlannerKind,
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    cfg: &PlannerConfig,
) -> Result<Run, PlanError> {
    let t = Instant::now();
    let r = run_with(planner, grid, cost, q, &cfg.params, cfg.seed)?;
    let time_s = t.elapsed().as_secs_f64();
    let expanded = r.expanded_total();
    Ok(Run {
        planner,
        risk_index: risk_index(grid, cost, &r.plan.path),
        distance_km: path_length_m(grid, &r.plan.path) / 1000.0,
        cost: r.plan.cost,
        path: r.plan.path,
        time_s,
        expanded,
        stats: r.stats,
    })
}

/// Run several planners on one map, in order.
pub fn run_all(
    planners: &[PlannerKind],
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    cfg: &PlannerConfig,
) -> Result<Vec<Run>, PlanError> {
    planners
        .iter()
        .map(|&p| run_planner(p, grid, cost, q, cfg))
        .collect()
}

/// One row of Table 2: a path planned on a partial risk model, evaluated on the full map.
#[derive(Debug, Clone, PartialEq)]
pub struct AblationRow {
    /// "Path1 (distance, least-risk tie)" …
    pub label: String,
    /// The weights the path was planned with (None: distance only).
    pub weights: Option<Weights>,
    /// The path.
    pub path: Vec<Voxel>,
    /// Risk index on the full map (default weights).
    pub risk_index: f64,
    /// Length, km.
    pub distance_km: f64,
    /// Its fatality, property and noise parts on the full map (α_i ω_i C_i summed, start
    /// included), which add up to the risk index.
    pub parts: [f64; 3],
    /// Voxels of the path per layer.
    pub per_layer: Vec<usize>,
}

/// Table 2's paths: Path1 distance only (both tie rules), Path2 fatality only, Path3 fatality +
/// property, Path4 all three. **Decision:** the partial models renormalise the map's weights α
/// over the categories they keep (Path2 (1, 0, 0), Path3 (⅔, ⅓, 0) with the default α), and every
/// path is planned with exact Dijkstra, so the comparison is about the risk model, not about
/// planner noise.
pub fn table2(
    map: &RiskMap,
    start: Voxel,
    goal: Voxel,
    moves: Moves,
) -> Result<Vec<AblationRow>, PlanError> {
    let grid = map.grid;
    let full = &map.total;
    let w = map.weights;
    let part = |keep: [bool; 3]| {
        let a = w.as_array();
        let s: f64 = (0..3).filter(|&i| keep[i]).map(|i| a[i]).sum();
        let f = |i: usize| if keep[i] && s > 0.0 { a[i] / s } else { 0.0 };
        Weights {
            fatality: f(0),
            property: f(1),
            noise: f(2),
        }
    };
    let mut cases: Vec<(String, Option<Weights>, Objective)> = vec![
        (
            "Path1 (distance only, least-risk tie)".into(),
            None,
            Objective::Distance {
                tie: Tie::LeastRisk,
            },
        ),
        (
            "Path1 (distance only, most-risk tie)".into(),
            None,
            Objective::Distance { tie: Tie::MostRisk },
        ),
    ];
    for (name, keep) in [
        ("Path2 (fatality)", [true, false, false]),
        ("Path3 (fatality + property)", [true, true, false]),
        ("Path4 (all three)", [true, true, true]),
    ] {
        cases.push((name.into(), Some(part(keep)), Objective::Vertex));
    }
    let om = map.maxima.map(|m| if m > 0.0 { 1.0 / m } else { 0.0 });
    let a = w.as_array();
    let mut rows = Vec::new();
    for (label, weights, objective) in cases {
        let cost = match weights {
            Some(ws) => map.weighted_total(ws),
            None => full.clone(),
        };
        let q = Query::new(start, goal, objective).with_moves(moves);
        let r = Workspace::new().dijkstra(&CostField::new(&grid, &cost)?, &q)?;
        let mut parts = [0.0; 3];
        let mut per_layer = vec![0usize; grid.nz];
        for &v in &r.path {
            let i = grid.index(v);
            parts[0] += a[0] * om[0] * map.fatality[i];
            parts[1] += a[1] * om[1] * map.property[i];
            parts[2] += a[2] * om[2] * map.noise[i];
            per_layer[v.k] += 1;
        }
        rows.push(AblationRow {
            label,
            weights,
            risk_index: risk_index(&grid, full, &r.path),
            distance_km: path_length_m(&grid, &r.path) / 1000.0,
            path: r.path,
            parts,
            per_layer,
        });
    }
    Ok(rows)
}

/// Table 3's sample of one pattern: the risk index of the risk-based Dijkstra path and of the
/// distance-only paths under both tie rules, all on the pattern's full map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitigationSample {
    /// Risk-based (mitigated).
    pub mitigated: f64,
    /// Distance-only, least-risk tie (the smallest unmitigated risk).
    pub unmitigated_least: f64,
    /// Distance-only, most-risk tie (the largest).
    pub unmitigated_most: f64,
    /// Length of the risk-based path, km.
    pub mitigated_km: f64,
    /// Length of the shortest path, km.
    pub shortest_km: f64,
}

/// Table 3 on one map, every path on the move set `moves`.
pub fn mitigation(
    grid: &GridSpec,
    cost: &[f64],
    start: Voxel,
    goal: Voxel,
    moves: Moves,
) -> Result<MitigationSample, PlanError> {
    let field = CostField::new(grid, cost)?;
    let mut ws = Workspace::new();
    let q = |objective| Query::new(start, goal, objective).with_moves(moves);
    let risk = ws.dijkstra(&field, &q(Objective::Vertex))?;
    let least = ws.dijkstra(
        &field,
        &q(Objective::Distance {
            tie: Tie::LeastRisk,
        }),
    )?;
    let most = ws.dijkstra(&field, &q(Objective::Distance { tie: Tie::MostRisk }))?;
    Ok(MitigationSample {
        mitigated: risk_index(grid, cost, &risk.path),
        unmitigated_least: risk_index(grid, cost, &least.path),
        unmitigated_most: risk_index(grid, cost, &most.path),
        mitigated_km: path_length_m(grid, &risk.path) / 1000.0,
        shortest_km: path_length_m(grid, &least.path) / 1000.0,
    })
}

/// Summary of one planner over many maps, as in Table 4 (ratios to Dijkstra on the same map).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSummary {
    /// Which planner.
    pub planner: PlannerKind,
    /// Mean cost ratio.
    pub cost_ratio_mean: f64,
    /// Its sample standard deviation.
    pub cost_ratio_sd: f64,
    /// Largest cost ratio.
    pub cost_ratio_max: f64,
    /// Mean distance ratio.
    pub distance_ratio_mean: f64,
    /// Its sample standard deviation.
    pub distance_ratio_sd: f64,
    /// Mean time, s.
    pub time_mean_s: f64,
    /// Mean time / Dijkstra's mean time.
    pub time_ratio: f64,
    /// Mean voxels expanded.
    pub expanded_mean: f64,
    /// Mean open share of the final masks (EDA planners; 0 otherwise).
    pub open_share_mean: f64,
    /// Largest open share of the final masks.
    pub open_share_max: f64,
    /// Runs with a note (fallbacks, widened ε).
    pub noted_runs: usize,
    /// Runs whose cost was below Dijkstra's (must be 0: a bug otherwise).
    pub below_exact: usize,
}

/// Summaries of `runs[map][planner]`, with Dijkstra at `runs[map][0]`.
pub fn summarise(runs: &[Vec<Run>]) -> Vec<PlannerSummary> {
    use super::stats::{mean, sd};
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    let t0 = mean(&runs.iter().map(|r| r[0].time_s).collect::<Vec<_>>());
    (0..first.len())
        .map(|p| {
            let cr: Vec<f64> = runs.iter().map(|r| r[p].cost / r[0].cost).collect();
            let dr: Vec<f64> = runs
                .iter()
                .map(|r| r[p].distance_km / r[0].distance_km)
                .collect();
            let tm = mean(&runs.iter().map(|r| r[p].time_s).collect::<Vec<_>>());
            let os: Vec<f64> = runs.iter().map(|r| r[p].mean_open_share()).collect();
            PlannerSummary {
                planner: first[p].planner,
                cost_ratio_mean: mean(&cr),
                cost_ratio_sd: sd(&cr),
                cost_ratio_max: cr.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                distance_ratio_mean: mean(&dr),
                distance_ratio_sd: sd(&dr),
                time_mean_s: tm,
                time_ratio: if t0 > 0.0 { tm / t0 } else { f64::NAN },
                expanded_mean: mean(
                    &runs
                        .iter()
                        .map(|r| r[p].expanded as f64)
                        .collect::<Vec<_>>(),
                ),
                open_share_mean: mean(&os),
                open_share_max: os.iter().copied().fold(0.0, f64::max),
                noted_runs: runs
                    .iter()
                    .filter(|r| r[p].stats.as_ref().is_some_and(|s| !s.notes.is_empty()))
                    .count(),
                below_exact: runs
                    .iter()
                    .filter(|r| r[p].cost < r[0].cost * (1.0 - 1e-12))
                    .count(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn table2_parts_add_up_and_path1_is_shortest() {
        let s = Scenario::default_paper();
        let crate::scenario::CitySource::Synthetic(sp) = &s.city else {
            panic!()
        };
        let grid = GridSpec::from_extent(2000.0, 2000.0, 100.0, 30.0, 120.0, 1024).unwrap();
        let sp = crate::city::synthetic::SyntheticParams {
            buildings: 100,
            ..sp.clone()
        };
        let (start, goal) = (Voxel::new(0, 0, 0), Voxel::new(19, 19, 3));
        let (_, map) =
            super::super::patterns::build_map(&s, &grid, &sp, &s.risk, &[(0, 0), (19, 19)]);
        let rows = table2(&map, start, goal, PAPER_MOVES).unwrap();
        assert_eq!(rows.len(), 5);
        for r in &rows {
            let sum: f64 = r.parts.iter().sum();
            assert!((sum - r.risk_index).abs() < 1e-9 * r.risk_index.max(1.0));
            assert!(rows[0].distance_km <= r.distance_km + 1e-12);
        }
        assert!(
            rows[4].risk_index <= rows[0].risk_index && rows[4].risk_index <= rows[1].risk_index
        );
        assert!(rows[0].risk_index <= rows[1].risk_index);
        let m = mitigation(&grid, &map.total, start, goal, PAPER_MOVES).unwrap();
        assert!(m.mitigated <= m.unmitigated_least && m.unmitigated_least <= m.unmitigated_most);
        // On the corner-safe graph: every ordering still holds, and no path is cheaper.
        let safe = mitigation(&grid, &map.total, start, goal, Moves::Safe).unwrap();
        assert!(
            safe.mitigated <= safe.unmitigated_least
                && safe.unmitigated_least <= safe.unmitigated_most
        );
        assert!(safe.mitigated >= m.mitigated * (1.0 - 1e-12));
        assert!(safe.shortest_km >= m.shortest_km * (1.0 - 1e-12));
    }
}
