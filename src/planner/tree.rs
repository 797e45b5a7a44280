//! One search, many paths: a Dijkstra run from a start to exhaustion (no goal), after which the
//! least-cost path to any voxel is read off the labels. A batch of flights from one origin
//! shares it.
//!
//! The tree's path to a goal is the path a Dijkstra search stopped at that goal returns
//! ([`super::Workspace::dijkstra`]), voxel for voxel: both runs pop the same voxels in the same
//! order up to the goal (the same deterministic search; the tree only does not stop), and the
//! path is read back by the same walk over exact predecessors. The walk could differ only where
//! a neighbour reached after the goal ties exactly: that needs an edge weight that adds nothing
//! to the largest label, so [`dijkstra_tree`] returns None unless every weight is large enough
//! to move every label (`label + w_min > label` in f64); a caller then runs one search per
//! goal. `expanded` of a tree's path is the whole tree's expansions.
//!
//! A tree may stop once given goals are all expanded ([`dijkstra_tree_to`]): every label below
//! the last goal's is final then, and a voxel that is an exact predecessor on a path to a goal
//! has a label below that goal's (weights are positive), so the walk back from each goal sees
//! the same final labels, in the same move order, as in the full tree: the same paths. A
//! tentative label cannot pass for an exact predecessor: it is above the final one, which plus
//! the weight already equals the goal-side label. A batch's tree stops at its flights' goals.
//!
//! Objectives: vertex and exposure (f64 labels). The distance objective's lexicographic labels
//! are not covered (None).

use super::search::{
    All, Edge, ExposureEdge, F64State, Geometry, Outcome, Targets, VertexEdge, Zero,
};
use super::{
    bucket_layout, check_query, path_length_m, weight_bounds, CostField, Endpoint, Moves,
    Objective, PlanError, PlanResult, Query,
};
use crate::grid::{GridSpec, Voxel};

enum TreeEdge {
    Vertex(VertexEdge),
    Exposure(Box<ExposureEdge>),
}

/// The labels of a Dijkstra search from one start over the whole reachable grid.
pub struct DijkstraTree {
    state: F64State,
    edge: TreeEdge,
    grid: GridSpec,
    start: Voxel,
    free: usize,
    reached: usize,
    /// The search stopped at its goals (only those may be asked of it).
    stopped: bool,
}

/// The tree of least-cost paths from `start` for `objective`, `distance_weight_per_m` and
/// `moves` on `field`, or None when its paths could differ from single searches' (module doc)
/// or the objective is not covered. Refused as a single search would be: a start outside the
/// grid or blocked, an invalid parameter.
pub fn dijkstra_tree(
    field: &CostField<'_>,
    start: Voxel,
    objective: Objective,
    distance_weight_per_m: f64,
    moves: Moves,
) -> Result<Option<DijkstraTree>, PlanError> {
    dijkstra_tree_to(field, start, objective, distance_weight_per_m, moves, None)
}

/// [`dijkstra_tree`] stopped once every voxel of `goals` is expanded (when `goals` is Some):
/// every label up to the last goal's is then final, so the path to each goal is the full tree's
/// (module docs). Only those goals may be asked of it; a goal the search cannot reach lets it
/// run to exhaustion, and `expanded` is what it expanded.
pub fn dijkstra_tree_to(
    field: &CostField<'_>,
    start: Voxel,
    objective: Objective,
    distance_weight_per_m: f64,
    moves: Moves,
    goals: Option<&[Voxel]>,
) -> Result<Option<DijkstraTree>, PlanError> {
    let grid = *field.grid();
    let q = Query::new(start, start, objective)
        .with_distance_weight(distance_weight_per_m)
        .with_moves(moves);
    check_query(&grid, field.cost(), &q)?;
    let geo = Geometry::new(&grid);
    let edge = match objective {
        Objective::Vertex => TreeEdge::Vertex(VertexEdge::new(&geo, distance_weight_per_m)),
        Objective::Exposure { cruise_speed_mps } => TreeEdge::Exposure(Box::new(
            ExposureEdge::new(&geo, cruise_speed_mps, distance_weight_per_m),
        )),
        Objective::Distance { .. } => return Ok(None),
    };
    let mut state = F64State::default();
    let s = grid.index(start);
    let near = field.near_for(moves);
    let mut targets = goals.map(|g| Targets::new(&geo, g.iter().map(|&v| grid.index(v))));
    // No voxel has index usize::MAX: the search never stops at a goal.
    let (outcome, w_min) = match &edge {
        TreeEdge::Vertex(e) => run(&mut state, &geo, field, near, s, e, targets.as_mut()),
        TreeEdge::Exposure(e) => run(
            &mut state,
            &geo,
            field,
            near,
            s,
            e.as_ref(),
            targets.as_mut(),
        ),
    };
    debug_assert!(matches!(outcome, Outcome::Exhausted | Outcome::Targets));
    let max_label = state.max_label();
    if !(w_min > 0.0 && max_label + w_min > max_label) {
        return Ok(None);
    }
    let reached = state.reached();
    Ok(Some(DijkstraTree {
        state,
        edge,
        grid,
        start,
        free: field.free_voxels(),
        reached,
        stopped: matches!(outcome, Outcome::Targets),
    }))
}

fn run<E: Edge>(
    state: &mut F64State,
    geo: &Geometry,
    field: &CostField<'_>,
    near: &[u64],
    s: usize,
    e: &E,
    targets: Option<&mut Targets>,
) -> (Outcome, f64) {
    let buckets = bucket_layout(e, field);
    let outcome = state.run(
        geo,
        field.cost(),
        near,
        s,
        usize::MAX,
        e,
        &Zero,
        &All,
        buckets,
        targets,
    );
    (outcome, weight_bounds(e, field, |_| 0.0).0)
}

impl DijkstraTree {
    /// The start.
    pub fn start(&self) -> Voxel {
        self.start
    }

    /// Voxels the search expanded (every voxel reachable from the start).
    pub fn expanded(&self) -> usize {
        self.reached
    }

    /// The least-cost path to `goal`: what [`super::dijkstra`] from the start returns, but for
    /// `expanded` (the whole tree's). `field` is the one the tree was built on.
    pub fn path_to(&self, field: &CostField<'_>, goal: Voxel) -> Result<PlanResult, PlanError> {
        let g = &self.grid;
        if !(goal.i < g.nx && goal.j < g.ny && goal.k < g.nz) {
            return Err(PlanError::OutsideGrid {
                which: Endpoint::Goal,
                voxel: goal,
                nx: g.nx,
                ny: g.ny,
                nz: g.nz,
            });
        }
        let gi = g.index(goal);
        let cost = field.cost()[gi];
        // +inf or NaN: an obstacle.
        if cost.is_nan() || cost == f64::INFINITY {
            return Err(PlanError::GoalBlocked { voxel: goal, cost });
        }
        let Some(label) = self.state.label_bits(gi) else {
            return Err(PlanError::NoPath {
                start: self.start,
                goal,
                reachable_voxels: self.reached,
                free_voxels: self.free,
                total_voxels: g.len(),
                restricted: false,
            });
        };
        assert!(
            !self.stopped || self.state.is_closed(gi),
            "a tree stopped at its goals is asked for another voxel"
        );
        let s = g.index(self.start);
        let idx = match &self.edge {
            TreeEdge::Vertex(e) => self.state.path(e, s, gi),
            TreeEdge::Exposure(e) => self.state.path(e.as_ref(), s, gi),
        };
        let path: Vec<Voxel> = idx.iter().map(|&v| g.voxel(v)).collect();
        debug_assert!(path_length_m(g, &path).is_finite());
        Ok(PlanResult {
            path,
            cost: f64::from_bits(label),
            expanded: self.reached,
            optimal: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::{dijkstra, Tie};

    fn grid(nx: usize, ny: usize, nz: usize) -> GridSpec {
        crate::planner::tests::g(nx, ny, nz, 10.0, 5.0)
    }

    /// Pseudo-random costs in [0.01, 1) with a share `obstacles` of the voxels blocked
    /// (splitmix64, so the test does not depend on a random-number crate's draws).
    fn costs(g: &GridSpec, seed: u64, obstacles: f64) -> Vec<f64> {
        let mut x = seed;
        let mut unit = move || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..g.len())
            .map(|_| {
                if unit() < obstacles {
                    f64::INFINITY
                } else {
                    0.01 + 0.99 * unit()
                }
            })
            .collect()
    }

    /// Dijkstra stopped at each goal is the oracle: same path, same cost, same refusals.
    #[test]
    fn every_path_of_the_tree_is_dijkstras() {
        let g = grid(14, 11, 4);
        for (seed, objective, lambda, moves) in [
            (1, Objective::Vertex, 0.0, Moves::Safe),
            (2, Objective::Vertex, 0.01, Moves::Eq21),
            (
                3,
                Objective::Exposure {
                    cruise_speed_mps: 10.0,
                },
                0.0,
                Moves::Safe,
            ),
        ] {
            let cost = costs(&g, seed, 0.15);
            let field = CostField::new(&g, &cost).unwrap();
            let start = (0..g.len())
                .map(|i| g.voxel(i))
                .find(|v| cost[g.index(*v)].is_finite())
                .unwrap();
            let tree = dijkstra_tree(&field, start, objective, lambda, moves)
                .unwrap()
                .expect("positive weights: the tree applies");
            let mut found = 0;
            for idx in 0..g.len() {
                let goal = g.voxel(idx);
                let q = Query::new(start, goal, objective)
                    .with_distance_weight(lambda)
                    .with_moves(moves);
                let alone = dijkstra(&g, &cost, &q);
                let shared = tree.path_to(&field, goal);
                match (alone, shared) {
                    (Ok(a), Ok(b)) => {
                        assert_eq!(a.path, b.path, "seed {seed}: path to {goal}");
                        assert_eq!(a.cost.to_bits(), b.cost.to_bits());
                        assert!(b.expanded >= a.expanded);
                        found += 1;
                    }
                    (Err(a), Err(b)) => assert_eq!(a, b, "seed {seed}: refusal for {goal}"),
                    (a, b) => panic!("seed {seed}, goal {goal}: alone {a:?}, tree {b:?}"),
                }
            }
            assert!(found > g.len() / 2, "seed {seed}: {found} paths");
        }
    }

    /// A tree stopped at a few goals gives each of them Dijkstra's path, and expands fewer
    /// voxels than the full tree when its goals are near the start.
    #[test]
    fn a_tree_stopped_at_its_goals_gives_dijkstras_paths() {
        let g = grid(16, 13, 4);
        let mut fewer = 0;
        for (seed, objective, moves) in [
            (4, Objective::Vertex, Moves::Safe),
            (5, Objective::Vertex, Moves::Eq21),
            (
                6,
                Objective::Exposure {
                    cruise_speed_mps: 10.0,
                },
                Moves::Safe,
            ),
        ] {
            let cost = costs(&g, seed, 0.15);
            let field = CostField::new(&g, &cost).unwrap();
            let free: Vec<Voxel> = (0..g.len())
                .map(|i| g.voxel(i))
                .filter(|v| cost[g.index(*v)].is_finite())
                .collect();
            let start = free[0];
            let full = dijkstra_tree(&field, start, objective, 0.0, moves)
                .unwrap()
                .unwrap();
            // Goal sets: near ones, spread ones, one repeated, the start itself.
            let sets: Vec<Vec<Voxel>> = vec![
                free[1..6].to_vec(),
                free.iter().step_by(37).copied().collect(),
                vec![free[20], free[20], start],
                vec![start],
            ];
            for goals in sets {
                let tree = dijkstra_tree_to(&field, start, objective, 0.0, moves, Some(&goals))
                    .unwrap()
                    .unwrap();
                for &goal in &goals {
                    let q = Query::new(start, goal, objective).with_moves(moves);
                    let alone = dijkstra(&g, &cost, &q);
                    let stopped = tree.path_to(&field, goal);
                    match (alone, stopped, full.path_to(&field, goal)) {
                        (Ok(a), Ok(b), Ok(c)) => {
                            assert_eq!(a.path, b.path, "seed {seed}: path to {goal}");
                            assert_eq!(a.cost.to_bits(), b.cost.to_bits());
                            assert_eq!(b.path, c.path);
                        }
                        (Err(a), Err(b), _) => assert_eq!(a, b, "seed {seed}: {goal}"),
                        (a, b, _) => panic!("seed {seed}, goal {goal}: alone {a:?}, tree {b:?}"),
                    }
                }
                fewer += usize::from(tree.expanded() < full.expanded());
            }
        }
        assert!(fewer >= 6, "{fewer} stopped trees expanded fewer voxels");
    }

    #[test]
    fn ties_of_equal_costs_give_dijkstras_paths_too() {
        // Every voxel costs the same: many shortest paths of equal cost.
        let g = grid(9, 9, 3);
        let cost = vec![0.5; g.len()];
        let field = CostField::new(&g, &cost).unwrap();
        let start = Voxel::new(4, 4, 1);
        let tree = dijkstra_tree(&field, start, Objective::Vertex, 0.0, Moves::Safe)
            .unwrap()
            .unwrap();
        for idx in 0..g.len() {
            let goal = g.voxel(idx);
            let a = dijkstra(&g, &cost, &Query::new(start, goal, Objective::Vertex)).unwrap();
            assert_eq!(a.path, tree.path_to(&field, goal).unwrap().path, "{goal}");
        }
    }

    #[test]
    fn zero_weights_and_the_distance_objective_are_left_to_single_searches() {
        let g = grid(5, 5, 2);
        let mut cost = vec![0.5; g.len()];
        cost[3] = 0.0;
        let field = CostField::new(&g, &cost).unwrap();
        let s = Voxel::new(0, 0, 0);
        assert!(
            dijkstra_tree(&field, s, Objective::Vertex, 0.0, Moves::Safe)
                .unwrap()
                .is_none()
        );
        // λ > 0 gives every move a positive weight again.
        assert!(
            dijkstra_tree(&field, s, Objective::Vertex, 0.001, Moves::Safe)
                .unwrap()
                .is_some()
        );
        let distance = Objective::Distance {
            tie: Tie::LeastRisk,
        };
        assert!(dijkstra_tree(&field, s, distance, 0.0, Moves::Safe)
            .unwrap()
            .is_none());
        // A blocked start is refused as a single search refuses it.
        cost[0] = f64::INFINITY;
        let field = CostField::new(&g, &cost).unwrap();
        assert!(matches!(
            dijkstra_tree(&field, s, Objective::Vertex, 0.01, Moves::Safe),
            Err(PlanError::StartBlocked { .. })
        ));
    }
}
