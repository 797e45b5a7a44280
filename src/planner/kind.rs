//! The planners by name: one enum for every caller (`riskroute plan --planner`, the experiments,
//! batch planning) and one dispatcher.
//!
//! A new planner is added here: a variant, its name and one-line help (the command line's list
//! of choices is generated from [`PlannerKind::ALL`]), and its arm in [`run_with`].

use super::aco::{aco, AcoParams};
use super::eda::{eda_ra, EdaParams, MetaStats};
use super::fra::{eda_fra, FraParams};
use super::{PlanError, PlanResult, Query};
use crate::grid::GridSpec;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// A planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum PlannerKind {
    /// Exact: Dijkstra or A*, whichever the map's costs favour ([`auto_choice`]; the default).
    #[default]
    Auto,
    /// Exact Dijkstra.
    Dijkstra,
    /// Exact A*.
    Astar,
    /// The paper's EDA-RA* (Algorithm 1).
    EdaRa,
    /// The paper's EDA-FRA* (Algorithms 2–3).
    EdaFra,
    /// Ant colony optimisation (paper §5.2).
    Aco,
}

impl PlannerKind {
    /// Every planner, in the order the command line lists them.
    pub const ALL: [PlannerKind; 6] = [
        PlannerKind::Auto,
        PlannerKind::Dijkstra,
        PlannerKind::Astar,
        PlannerKind::EdaRa,
        PlannerKind::EdaFra,
        PlannerKind::Aco,
    ];

    /// The name on the command line and in `path.json`.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Auto => "auto",
            PlannerKind::Dijkstra => "dijkstra",
            PlannerKind::Astar => "astar",
            PlannerKind::EdaRa => "eda-ra",
            PlannerKind::EdaFra => "eda-fra",
            PlannerKind::Aco => "aco",
        }
    }

    /// One line of help for `--help`.
    pub fn help(self) -> &'static str {
        match self {
            PlannerKind::Auto => {
                "Exact: A* when its heuristic is strong enough to pay for itself (least free cost \
                 at least a fifth of the mean), else Dijkstra; says which it ran"
            }
            PlannerKind::Dijkstra => {
                "Exact Dijkstra (bucket queue or radix heap), stops when the goal is settled"
            }
            PlannerKind::Astar => {
                "Exact A* with an admissible, consistent heuristic; same cost as Dijkstra"
            }
            PlannerKind::EdaRa => {
                "The paper's EDA-RA* (Algorithm 1): masks sampled by an EDA, A* restricted to each; seeded"
            }
            PlannerKind::EdaFra => {
                "The paper's EDA-FRA* (Algorithms 2-3): EDA + k-means + RiskA*; seeded"
            }
            PlannerKind::Aco => "Ant colony optimisation baseline (paper §5.2); seeded",
        }
    }

    /// The paper's name for it (tables and plots).
    pub fn label(self) -> &'static str {
        match self {
            PlannerKind::Auto => "auto",
            PlannerKind::Dijkstra => "Dijkstra",
            PlannerKind::Astar => "A*",
            PlannerKind::EdaRa => "EDA-RA*",
            PlannerKind::EdaFra => "EDA-FRA*",
            PlannerKind::Aco => "ACO",
        }
    }

    /// True for the exact planners (their result is optimal); the others are seeded
    /// metaheuristics.
    pub fn is_exact(self) -> bool {
        matches!(
            self,
            PlannerKind::Auto | PlannerKind::Dijkstra | PlannerKind::Astar
        )
    }
}

/// Smallest heuristic strength at which `auto` runs A*: see [`heuristic_strength`].
pub const AUTO_ASTAR_MIN_STRENGTH: f64 = 0.2;

/// How much of a move's typical cost A*'s heuristic accounts for: the lower bound it charges per
/// move over the mean cost of a move. A* expands fewer voxels than Dijkstra only in proportion
/// to this, and pays ~1.8× per expansion for it (issue 15: on random costs in [0.01, 1], strength
/// 0.02, A* was 1.8× slower). Vertex: (least free cost + λ·l_min) / (mean free cost + λ·l_min),
/// l_min the shortest move; exposure: the same per metre, (least/v + λ) / (mean/v + λ); the
/// distance objective, whose A* is not benchmarked, 0.
pub fn heuristic_strength(field: &super::CostField<'_>, q: &Query) -> f64 {
    let (lo, mean) = (field.min_free(), field.mean_free());
    let lam = q.distance_weight;
    let l_min = field.grid().l_xy_m.min(field.grid().l_z_m);
    let (num, den) = match q.objective {
        super::Objective::Vertex => (lo + lam * l_min, mean + lam * l_min),
        super::Objective::Exposure { cruise_speed_mps } => {
            (lo / cruise_speed_mps + lam, mean / cruise_speed_mps + lam)
        }
        super::Objective::Distance { .. } => (0.0, 1.0),
    };
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// The exact planner `auto` runs on `field` for `q`: A* when [`heuristic_strength`] is at least
/// [`AUTO_ASTAR_MIN_STRENGTH`], else Dijkstra.
pub fn auto_choice(field: &super::CostField<'_>, q: &Query) -> PlannerKind {
    if heuristic_strength(field, q) >= AUTO_ASTAR_MIN_STRENGTH {
        PlannerKind::Astar
    } else {
        PlannerKind::Dijkstra
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A planner name that is not one of [`PlannerKind::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown planner {0:?} (use dijkstra, astar, eda-ra, eda-fra, aco)")]
pub struct UnknownPlanner(pub String);

impl FromStr for PlannerKind {
    type Err = UnknownPlanner;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PlannerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownPlanner(s.to_string()))
    }
}

/// Parameters of the seeded planners (the exact ones have none). `Default` is each planner's
/// documented default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlannerParams {
    /// EDA-RA*.
    pub eda: EdaParams,
    /// EDA-FRA*.
    pub fra: FraParams,
    /// ACO.
    pub aco: AcoParams,
}

/// What a planner returned: the path, and for the metaheuristics their run statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerRun {
    /// The planner that ran (for `auto`, the exact planner it chose).
    pub kind: PlannerKind,
    /// The path found.
    pub plan: PlanResult,
    /// Statistics of a metaheuristic run (None for the exact planners).
    pub stats: Option<MetaStats>,
}

impl PlannerRun {
    /// Voxels expanded by all the searches of the run together (for the exact planners, their
    /// one search).
    pub fn expanded_total(&self) -> usize {
        self.stats
            .as_ref()
            .map_or(self.plan.expanded, |s| s.expanded)
    }
}

/// Run planner `kind` on `cost` with `params` and `seed` (ignored by the exact planners).
pub fn run_with(
    kind: PlannerKind,
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    params: &PlannerParams,
    seed: u64,
) -> Result<PlannerRun, PlanError> {
    let mut ran = kind;
    let (plan, stats) = match kind {
        PlannerKind::Auto | PlannerKind::Dijkstra | PlannerKind::Astar => {
            let field = super::CostField::new(grid, cost)?;
            if kind == PlannerKind::Auto {
                ran = auto_choice(&field, q);
            }
            let mut ws = super::Workspace::new();
            let plan = match ran {
                PlannerKind::Astar => ws.astar(&field, q),
                _ => ws.dijkstra(&field, q),
            };
            ws.drop_in_background();
            (plan?, None)
        }
        PlannerKind::EdaRa => {
            let r = eda_ra(grid, cost, q, &params.eda, seed)?;
            (r.plan, Some(r.stats))
        }
        PlannerKind::EdaFra => {
            let r = eda_fra(grid, cost, q, &params.fra, seed)?;
            (r.plan, Some(r.stats))
        }
        PlannerKind::Aco => {
            let r = aco(grid, cost, q, &params.aco, seed)?;
            (r.plan, Some(r.stats))
        }
    };
    Ok(PlannerRun {
        kind: ran,
        plan,
        stats,
    })
}

/// Run planner `kind` with its default parameters and `seed`; the path only.
pub fn run(
    kind: PlannerKind,
    grid: &GridSpec,
    cost: &[f64],
    q: &Query,
    seed: u64,
) -> Result<PlanResult, PlanError> {
    run_with(kind, grid, cost, q, &PlannerParams::default(), seed).map(|r| r.plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Voxel;
    use crate::planner::{Objective, Workspace};

    #[test]
    fn names_round_trip_and_are_unique() {
        for k in PlannerKind::ALL {
            assert_eq!(k.name().parse::<PlannerKind>(), Ok(k));
            assert_eq!(k.to_string(), k.name());
        }
        let mut names: Vec<&str> = PlannerKind::ALL.iter().map(|k| k.name()).collect();
        names.dedup();
        assert_eq!(names.len(), PlannerKind::ALL.len());
        assert!("Dijkstra".parse::<PlannerKind>().is_err());
        assert_eq!(PlannerKind::default(), PlannerKind::Auto);
    }

    /// `auto` runs Dijkstra where the heuristic is weak (random costs spanning two decades) and
    /// A* where the least cost is close to the mean, and gives that planner's result exactly.
    #[test]
    fn auto_chooses_by_heuristic_strength() {
        let g = GridSpec {
            nx: 30,
            ny: 20,
            nz: 3,
            l_xy_m: 10.0,
            l_z_m: 10.0,
        };
        let q = Query::new(
            Voxel::new(0, 0, 0),
            Voxel::new(29, 19, 2),
            Objective::Vertex,
        );
        let weak: Vec<f64> = (0..g.len())
            .map(|i| 0.01 + ((i * 7919) % 1000) as f64 / 1000.0)
            .collect();
        let strong: Vec<f64> = (0..g.len())
            .map(|i| 0.5 + ((i * 7919) % 1000) as f64 / 4000.0)
            .collect();
        for (cost, want) in [
            (&weak, PlannerKind::Dijkstra),
            (&strong, PlannerKind::Astar),
        ] {
            let field = crate::planner::CostField::new(&g, cost).unwrap();
            assert_eq!(auto_choice(&field, &q), want);
            let auto = run_with(
                PlannerKind::Auto,
                &g,
                cost,
                &q,
                &PlannerParams::default(),
                1,
            )
            .unwrap();
            let direct = run_with(want, &g, cost, &q, &PlannerParams::default(), 1).unwrap();
            assert_eq!(auto.kind, want);
            assert_eq!(auto.plan, direct.plan);
        }
        // A distance weight strengthens the bound: λ·l_min per move on both sides.
        let field = crate::planner::CostField::new(&g, &weak).unwrap();
        let heavy = q.with_distance_weight(1.0);
        assert!(heuristic_strength(&field, &heavy) > 0.9);
        assert_eq!(auto_choice(&field, &heavy), PlannerKind::Astar);
    }

    /// Every planner runs through the dispatcher: the exact ones agree on the cost, the seeded
    /// ones are reproducible, never cheaper than the optimum, and report their statistics.
    #[test]
    fn dispatcher_runs_every_planner() {
        let g = GridSpec {
            nx: 12,
            ny: 10,
            nz: 3,
            l_xy_m: 10.0,
            l_z_m: 5.0,
        };
        let cost: Vec<f64> = (0..g.len())
            .map(|i| {
                if i % 17 == 5 {
                    f64::INFINITY
                } else {
                    0.1 + (i % 7) as f64 * 0.13
                }
            })
            .collect();
        let q = Query::new(Voxel::new(0, 0, 0), Voxel::new(11, 9, 2), Objective::Vertex);
        let exact = Workspace::new()
            .dijkstra(&crate::planner::CostField::new(&g, &cost).unwrap(), &q)
            .unwrap();
        for k in PlannerKind::ALL {
            let a = run_with(k, &g, &cost, &q, &PlannerParams::default(), 3).unwrap();
            let b = run(k, &g, &cost, &q, 3).unwrap();
            assert_eq!(a.plan, b, "{k}: run and run_with differ");
            if k == PlannerKind::Auto {
                assert!(matches!(a.kind, PlannerKind::Dijkstra | PlannerKind::Astar));
            } else {
                assert_eq!(a.kind, k);
            }
            assert_eq!(a.stats.is_none(), k.is_exact(), "{k}");
            if k.is_exact() {
                assert!(a.plan.optimal, "{k}");
                assert!((a.plan.cost - exact.cost).abs() <= 1e-9 * exact.cost, "{k}");
            } else {
                assert!(a.plan.cost >= exact.cost - 1e-9 * exact.cost, "{k}");
                assert!(a.expanded_total() >= a.plan.expanded, "{k}");
            }
        }
    }
}
