use super::*;
use proptest::prelude::*;

/// A grid of nx × ny × nz voxels of l_xy_m × l_xy_m × l_z_m (the planner tests' one builder).
pub(crate) fn g(nx: usize, ny: usize, nz: usize, l_xy_m: f64, l_z_m: f64) -> GridSpec {
    GridSpec {
        nx,
        ny,
        nz,
        l_xy_m,
        l_z_m,
    }
}

fn v(i: usize, j: usize, k: usize) -> Voxel {
    Voxel::new(i, j, k)
}

const MOVE_SETS: [Moves; 2] = [Moves::Safe, Moves::Eq21];

const OBJECTIVES: [Objective; 4] = [
    Objective::Vertex,
    Objective::Exposure {
        cruise_speed_mps: 10.0,
    },
    Objective::Distance {
        tie: Tie::LeastRisk,
    },
    Objective::Distance { tie: Tie::MostRisk },
];

fn rel_eq(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Path checks common to every result.
fn check_path(grid: &GridSpec, cost: &[f64], q: &Query, r: &PlanResult) {
    assert_eq!(r.path.first(), Some(&q.start));
    assert_eq!(r.path.last(), Some(&q.goal));
    for w in r.path.windows(2) {
        assert!(
            GridSpec::is_move(w[0], w[1]),
            "{} -> {} is not a move",
            w[0],
            w[1]
        );
    }
    for &p in &r.path {
        assert!(cost[grid.index(p)].is_finite(), "path enters obstacle {p}");
    }
    // Every step allowed under the query's moves (Safe: the move's whole bounding box is free).
    if let Some((n, a, b)) = first_disallowed_step(grid, cost, &r.path, q.moves) {
        panic!("step {n} {a} -> {b} is not allowed under {} moves", q.moves);
    }
    let recomputed = path_cost(grid, cost, &r.path, q.objective, q.distance_weight);
    assert!(
        rel_eq(recomputed, r.cost),
        "path_cost {recomputed} != reported {}",
        r.cost
    );
    assert!(r.optimal);
}

#[test]
fn corridor_3x1x1() {
    let grid = g(3, 1, 1, 100.0, 30.0);
    let cost = vec![1.0, 2.0, 4.0];
    let q = Query::new(v(0, 0, 0), v(2, 0, 0), Objective::Vertex);
    for r in [
        dijkstra(&grid, &cost, &q).unwrap(),
        astar(&grid, &cost, &q).unwrap(),
    ] {
        assert_eq!(r.path, vec![v(0, 0, 0), v(1, 0, 0), v(2, 0, 0)]);
        assert_eq!(r.cost, 6.0); // entered voxels only: 2 + 4
    }
    let q = q.with_distance_weight(0.01);
    assert!((dijkstra(&grid, &cost, &q).unwrap().cost - 8.0).abs() < 1e-12);
    let q = Query::new(
        v(0, 0, 0),
        v(2, 0, 0),
        Objective::Exposure {
            cruise_speed_mps: 10.0,
        },
    );
    // ½(1+2)·100/10 + ½(2+4)·100/10 = 15 + 30
    assert!((astar(&grid, &cost, &q).unwrap().cost - 45.0).abs() < 1e-12);
    let q = Query::new(
        v(0, 0, 0),
        v(2, 0, 0),
        Objective::Distance {
            tie: Tie::LeastRisk,
        },
    );
    assert_eq!(astar(&grid, &cost, &q).unwrap().cost, 200.0);
}

#[test]
fn start_equals_goal() {
    let grid = g(2, 2, 2, 1.0, 1.0);
    let cost = vec![1.0; 8];
    for obj in OBJECTIVES {
        let q = Query::new(v(1, 1, 1), v(1, 1, 1), obj);
        let r = astar(&grid, &cost, &q).unwrap();
        assert_eq!(r.path, vec![v(1, 1, 1)]);
        assert_eq!(r.cost, 0.0);
    }
}

/// A wall across the grid with one gap: the path must go through the gap.
#[test]
fn wall_with_gap() {
    let grid = g(5, 5, 1, 10.0, 10.0);
    let mut cost = vec![1.0; 25];
    for j in 0..5 {
        if j != 4 {
            cost[grid.index(v(2, j, 0))] = f64::INFINITY;
        }
    }
    cost[grid.index(v(2, 0, 0))] = f64::NAN; // NaN is an obstacle too
    for obj in OBJECTIVES {
        let q = Query::new(v(0, 0, 0), v(4, 0, 0), obj);
        let d = dijkstra(&grid, &cost, &q).unwrap();
        let a = astar(&grid, &cost, &q).unwrap();
        check_path(&grid, &cost, &q, &d);
        check_path(&grid, &cost, &q, &a);
        assert!(d.path.contains(&v(2, 4, 0)), "{obj:?}: {:?}", d.path);
        assert!(rel_eq(d.cost, a.cost));
    }
    // Vertex, Eq. 21: shortest in steps is 8 moves (up 4 diagonally-ish, then down); each
    // entered costs 1. Safe: the gap can only be crossed straight, (1,4) → (2,4) → (3,4) (a
    // diagonal into it passes the wall's corner): 4 + 2 + 4 = 10 moves.
    let q = Query::new(v(0, 0, 0), v(4, 0, 0), Objective::Vertex);
    assert_eq!(
        dijkstra(&grid, &cost, &q.with_moves(Moves::Eq21))
            .unwrap()
            .cost,
        8.0
    );
    assert_eq!(dijkstra(&grid, &cost, &q).unwrap().cost, 10.0);
    // Distance, Eq. 21: (0,0)→(2,4) needs 4 steps, 2 diagonal + 2 straight, and the same back.
    // Safe: (0,0)→(1,4) is 1 diagonal + 3 straight, 2 straight through the gap, and back.
    let q = Query::new(
        v(0, 0, 0),
        v(4, 0, 0),
        Objective::Distance {
            tie: Tie::LeastRisk,
        },
    );
    let len = dijkstra(&grid, &cost, &q.with_moves(Moves::Eq21))
        .unwrap()
        .cost;
    assert!(
        (len - 2.0 * (2.0 * 10.0 * 2f64.sqrt() + 20.0)).abs() < 1e-9,
        "{len}"
    );
    let len = dijkstra(&grid, &cost, &q).unwrap().cost;
    assert!(
        (len - (2.0 * (10.0 * 2f64.sqrt() + 30.0) + 20.0)).abs() < 1e-9,
        "{len}"
    );
}

#[test]
fn distance_on_empty_grid_is_the_straight_line() {
    let grid = g(9, 6, 4, 100.0, 30.0);
    let cost = vec![0.5; grid.len()];
    // Pure diagonal: 3 steps (1,1,1).
    let q = Query::new(
        v(0, 0, 0),
        v(3, 3, 3),
        Objective::Distance {
            tie: Tie::LeastRisk,
        },
    );
    for r in [
        dijkstra(&grid, &cost, &q).unwrap(),
        astar(&grid, &cost, &q).unwrap(),
    ] {
        assert_eq!(r.path, vec![v(0, 0, 0), v(1, 1, 1), v(2, 2, 2), v(3, 3, 3)]);
        assert!((r.cost - 3.0 * grid.step_length(1, 1, 1)).abs() < 1e-9);
    }
    // Along one axis: a straight row.
    let q = Query::new(
        v(0, 2, 1),
        v(8, 2, 1),
        Objective::Distance { tie: Tie::MostRisk },
    );
    let r = astar(&grid, &cost, &q).unwrap();
    assert_eq!(r.path, (0..9).map(|i| v(i, 2, 1)).collect::<Vec<_>>());
    assert!((r.cost - 800.0).abs() < 1e-9);
    // General displacement: the length is the empty-grid optimum (5 diag-h + 3 axis ... )
    let q = Query::new(
        v(0, 0, 0),
        v(8, 5, 3),
        Objective::Distance {
            tie: Tie::LeastRisk,
        },
    );
    let r = dijkstra(&grid, &cost, &q).unwrap();
    let expect = 3.0 * grid.step_length(1, 1, 1) + 2.0 * grid.step_length(1, 1, 0) + 3.0 * 100.0;
    assert!((r.cost - expect).abs() < 1e-9, "{} vs {expect}", r.cost);
}

#[test]
fn tie_rules_bracket_the_risk() {
    // Many equally short paths from (0,0) to (4,2): all have 2 diagonal + 2 axis steps.
    let grid = g(5, 3, 1, 1.0, 1.0);
    let mut cost = vec![1.0; grid.len()];
    cost[grid.index(v(1, 1, 0))] = 9.0;
    cost[grid.index(v(3, 1, 0))] = 7.0;
    cost[grid.index(v(2, 0, 0))] = 0.1;
    let least = Query::new(
        v(0, 0, 0),
        v(4, 2, 0),
        Objective::Distance {
            tie: Tie::LeastRisk,
        },
    );
    let most = Query::new(
        v(0, 0, 0),
        v(4, 2, 0),
        Objective::Distance { tie: Tie::MostRisk },
    );
    for f in [dijkstra, astar] {
        let l = f(&grid, &cost, &least).unwrap();
        let m = f(&grid, &cost, &most).unwrap();
        assert!(rel_eq(l.cost, m.cost));
        let (rl, rm) = (
            path_risk(&grid, &cost, &l.path),
            path_risk(&grid, &cost, &m.path),
        );
        assert!(rl < rm, "{rl} vs {rm}");
        // Hand-checked: the most risky takes both expensive voxels (9 + 1 + 7 + 1).
        assert_eq!(rm, 18.0);
        // and the least risky avoids both (the 0.1 voxel would force the 7 one): 4 × 1.
        assert_eq!(rl, 4.0, "{:?}", l.path);
    }
}

#[test]
fn error_cases_name_the_voxel() {
    let grid = g(3, 3, 2, 10.0, 10.0);
    let mut cost = vec![1.0; grid.len()];
    cost[grid.index(v(1, 1, 1))] = f64::INFINITY;
    let e = dijkstra(
        &grid,
        &cost,
        &Query::new(v(1, 1, 1), v(0, 0, 0), Objective::Vertex),
    )
    .unwrap_err();
    assert!(matches!(e, PlanError::StartBlocked { voxel, .. } if voxel == v(1, 1, 1)));
    assert!(
        e.to_string().contains("(1, 1, 1)") && e.to_string().contains("obstacle"),
        "{e}"
    );
    let e = astar(
        &grid,
        &cost,
        &Query::new(v(0, 0, 0), v(1, 1, 1), Objective::Vertex),
    )
    .unwrap_err();
    assert!(
        matches!(e, PlanError::GoalBlocked { voxel, .. } if voxel == v(1, 1, 1)),
        "{e}"
    );
    let e = astar(
        &grid,
        &cost,
        &Query::new(v(0, 0, 0), v(3, 0, 0), Objective::Vertex),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::OutsideGrid {
                which: Endpoint::Goal,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("(3, 0, 0)") && e.to_string().contains("3×3×2"),
        "{e}"
    );
    let e = dijkstra(
        &grid,
        &cost,
        &Query::new(v(0, 9, 0), v(0, 0, 0), Objective::Vertex),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::OutsideGrid {
                which: Endpoint::Start,
                ..
            }
        ),
        "{e}"
    );
    let mut neg = cost.clone();
    neg[grid.index(v(2, 1, 0))] = -0.5;
    let e = dijkstra(
        &grid,
        &neg,
        &Query::new(v(0, 0, 0), v(2, 2, 0), Objective::Vertex),
    )
    .unwrap_err();
    assert_eq!(
        e,
        PlanError::InvalidCost {
            voxel: v(2, 1, 0),
            value: -0.5
        }
    );
    assert!(e.to_string().contains("(2, 1, 0)"), "{e}");
    let e = dijkstra(
        &grid,
        &cost[1..],
        &Query::new(v(0, 0, 0), v(2, 2, 0), Objective::Vertex),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::CostLength {
                expected: 18,
                got: 17,
                ..
            }
        ),
        "{e}"
    );
    let e = dijkstra(
        &grid,
        &cost,
        &Query::new(
            v(0, 0, 0),
            v(2, 2, 0),
            Objective::Exposure {
                cruise_speed_mps: 0.0,
            },
        ),
    )
    .unwrap_err();
    assert!(matches!(e, PlanError::InvalidParameter { .. }), "{e}");
    let e = dijkstra(
        &grid,
        &cost,
        &Query::new(v(0, 0, 0), v(2, 2, 0), Objective::Vertex).with_distance_weight(-1.0),
    )
    .unwrap_err();
    assert!(matches!(e, PlanError::InvalidParameter { .. }), "{e}");
}

#[test]
fn no_path_reports_reachable_part() {
    // Goal boxed in: a full wall at i = 2.
    let grid = g(4, 3, 2, 10.0, 10.0);
    let mut cost = vec![1.0; grid.len()];
    for j in 0..3 {
        for k in 0..2 {
            cost[grid.index(v(2, j, k))] = f64::INFINITY;
        }
    }
    for obj in OBJECTIVES {
        for f in [dijkstra, astar] {
            let e = f(&grid, &cost, &Query::new(v(0, 0, 0), v(3, 2, 1), obj)).unwrap_err();
            assert_eq!(
                e,
                PlanError::NoPath {
                    start: v(0, 0, 0),
                    goal: v(3, 2, 1),
                    reachable_voxels: 12,
                    free_voxels: 18,
                    total_voxels: 24,
                    restricted: false
                },
                "{obj:?}"
            );
            assert!(
                e.to_string().contains("only 12 voxels are reachable"),
                "{e}"
            );
        }
    }
}

#[test]
fn restricted_search_stays_in_the_mask() {
    let grid = g(6, 6, 1, 10.0, 10.0);
    let cost = vec![1.0; grid.len()];
    // Allow only the border ring (plus start/goal, always open).
    let allowed: Vec<bool> = (0..grid.len())
        .map(|idx| {
            let p = grid.voxel(idx);
            p.i == 0 || p.j == 5 || p.i == 5
        })
        .collect();
    let q = Query::new(v(0, 0, 0), v(5, 0, 0), Objective::Vertex);
    let r = restricted::astar(&grid, &cost, &q, &allowed).unwrap();
    check_path(&grid, &cost, &q, &r);
    for &p in &r.path[..r.path.len() - 1] {
        assert!(allowed[grid.index(p)], "{p} outside the mask");
    }
    // With the mask the path detours: 5 up, 5 across (diagonals at corners), 5 down... = 14 steps.
    assert!(r.cost > 5.0);
    let field = CostField::new(&grid, &cost).unwrap();
    let mut ws = Workspace::new();
    let mut mask = VoxelMask::new(grid.len(), false);
    let e = ws.astar_restricted(&field, &q, &mask).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::NoPath {
                restricted: true,
                reachable_voxels: 1,
                ..
            }
        ),
        "{e}"
    );
    mask.set(grid.index(v(1, 0, 0)), true);
    mask.set(grid.index(v(2, 1, 0)), true);
    mask.set(grid.index(v(3, 1, 0)), true);
    mask.set(grid.index(v(4, 0, 0)), true);
    assert_eq!(mask.count(), 4);
    let r = ws.astar_restricted(&field, &q, &mask).unwrap();
    assert_eq!(
        r.path,
        vec![
            v(0, 0, 0),
            v(1, 0, 0),
            v(2, 1, 0),
            v(3, 1, 0),
            v(4, 0, 0),
            v(5, 0, 0)
        ]
    );
    // The same workspace reused without a mask.
    assert_eq!(ws.astar(&field, &q).unwrap().cost, 5.0);
}

// ---------------------------------------------------------------------------------------------
// Properties on random small grids

fn arb_case() -> impl Strategy<Value = (GridSpec, Vec<f64>, Voxel, Voxel, f64)> {
    (
        1usize..7,
        1usize..7,
        1usize..5,
        prop_oneof![Just((100.0, 30.0)), Just((1.0, 1.0)), Just((10.0, 25.0))],
    )
        .prop_flat_map(|(nx, ny, nz, (lxy, lz))| {
            let n = nx * ny * nz;
            (
                Just(GridSpec {
                    nx,
                    ny,
                    nz,
                    l_xy_m: lxy,
                    l_z_m: lz,
                }),
                proptest::collection::vec(
                    prop_oneof![
                        6 => 0.0f64..1.0,
                        1 => Just(0.0),
                        1 => Just(0.25),
                        2 => Just(f64::INFINITY),
                    ],
                    n,
                ),
                (0..nx, 0..ny, 0..nz),
                (0..nx, 0..ny, 0..nz),
                prop_oneof![Just(0.0), Just(0.001), 0.0f64..0.1],
            )
                .prop_map(|(grid, cost, s, t, lam)| {
                    (grid, cost, v(s.0, s.1, s.2), v(t.0, t.1, t.2), lam)
                })
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn astar_equals_dijkstra((grid, mut cost, s, t, lam) in arb_case()) {
        cost[grid.index(s)] = cost[grid.index(s)].min(0.5);
        cost[grid.index(t)] = cost[grid.index(t)].min(0.5);
        for (obj, moves) in OBJECTIVES.into_iter().flat_map(|o| MOVE_SETS.map(|m| (o, m))) {
            let q = Query::new(s, t, obj).with_distance_weight(lam).with_moves(moves);
            let d = dijkstra(&grid, &cost, &q);
            let a = astar(&grid, &cost, &q);
            match (&d, &a) {
                (Ok(d), Ok(a)) => {
                    check_path(&grid, &cost, &q, d);
                    check_path(&grid, &cost, &q, a);
                    prop_assert!(rel_eq(d.cost, a.cost), "{:?}: dijkstra {} astar {}", obj, d.cost, a.cost);
                    if let Objective::Distance { tie } = obj {
                        // Same tie-broken risk too.
                        let (rd, ra) = (path_risk(&grid, &cost, &d.path), path_risk(&grid, &cost, &a.path));
                        prop_assert!(rel_eq(rd, ra) || (rd - ra).abs() < 1e-12, "{:?} risk {} vs {}", tie, rd, ra);
                    }
                }
                (Err(PlanError::NoPath { reachable_voxels: x, .. }), Err(PlanError::NoPath { reachable_voxels: y, .. })) => {
                    prop_assert_eq!(x, y);
                }
                _ => prop_assert!(false, "{:?} vs {:?}", d, a),
            }
        }
    }

    /// Dial's bucket queue (Dijkstra with positive weights) settles voxels in another order than
    /// the radix heap, but must compute bit-identical labels, hence the same cost bits and the
    /// same path (recovered from the labels), on every input; weights are made positive by
    /// raising every cost to at least `floor`, including grids with a wide weight range.
    #[test]
    fn bucket_queue_equals_radix_heap((grid, mut cost, s, t, lam) in arb_case(), floor in prop_oneof![Just(1e-6), Just(0.01), 0.001f64..0.3]) {
        for c in cost.iter_mut() {
            *c = c.max(floor);
        }
        cost[grid.index(s)] = cost[grid.index(s)].min(0.5);
        cost[grid.index(t)] = cost[grid.index(t)].min(0.5);
        let field = CostField::new(&grid, &cost).unwrap();
        let (mut buckets, mut radix) = (Workspace::new(), Workspace::new());
        radix.radix_only = true;
        for (obj, moves) in OBJECTIVES.into_iter().flat_map(|o| MOVE_SETS.map(|m| (o, m))) {
            let q = Query::new(s, t, obj).with_distance_weight(lam).with_moves(moves);
            match (buckets.dijkstra(&field, &q), radix.dijkstra(&field, &q)) {
                (Ok(b), Ok(r)) => {
                    check_path(&grid, &cost, &q, &b);
                    prop_assert_eq!(b.cost.to_bits(), r.cost.to_bits(), "{:?}", obj);
                    prop_assert_eq!(&b.path, &r.path, "{:?}", obj);
                }
                (Err(PlanError::NoPath { reachable_voxels: a, .. }), Err(PlanError::NoPath { reachable_voxels: b, .. })) => prop_assert_eq!(a, b),
                (b, r) => prop_assert!(false, "{:?}: {:?} vs {:?}", obj, b, r),
            }
            // A* on the buckets (heuristic scaled by 1 − ε) and on the radix heap (full
            // heuristic): the same optimum.
            match (buckets.astar(&field, &q), radix.astar(&field, &q)) {
                (Ok(b), Ok(r)) => {
                    check_path(&grid, &cost, &q, &b);
                    prop_assert!(rel_eq(b.cost, r.cost), "{:?}: {} vs {}", obj, b.cost, r.cost);
                }
                (Err(PlanError::NoPath { .. }), Err(PlanError::NoPath { .. })) => {}
                (b, r) => prop_assert!(false, "{:?}: {:?} vs {:?}", obj, b, r),
            }
        }
    }

    #[test]
    fn restricted_equals_masked_costs((grid, mut cost, s, t, lam) in arb_case(), seed in 0u64..1000) {
        cost[grid.index(s)] = cost[grid.index(s)].min(0.5);
        cost[grid.index(t)] = cost[grid.index(t)].min(0.5);
        let allowed: Vec<bool> = (0..grid.len()).map(|i| !(i as u64 * 2654435761 + seed).is_multiple_of(5)).collect();
        let masked: Vec<f64> = (0..grid.len())
            .map(|i| if allowed[i] || i == grid.index(s) || i == grid.index(t) { cost[i] } else { f64::INFINITY })
            .collect();
        let field = CostField::new(&grid, &cost).unwrap();
        let mask = VoxelMask::from_bools(&allowed);
        let mut ws = Workspace::new();
        for obj in OBJECTIVES {
            // Eq. 21: a mask is exactly "the other voxels are obstacles".
            let q = Query::new(s, t, obj).with_distance_weight(lam).with_moves(Moves::Eq21);
            let r = ws.astar_restricted(&field, &q, &mask);
            let d = dijkstra(&grid, &masked, &q);
            match (&r, &d) {
                (Ok(r), Ok(d)) => {
                    check_path(&grid, &masked, &q, r);
                    prop_assert!(rel_eq(r.cost, d.cost), "{:?}: {} vs {}", obj, r.cost, d.cost);
                }
                (Err(PlanError::NoPath { .. }), Err(PlanError::NoPath { .. })) => {}
                _ => prop_assert!(false, "{:?} vs {:?}", r, d),
            }
            // Safe: a voxel outside the mask is not an obstacle (it may not be entered, but a
            // diagonal may pass its corner), so the restricted optimum is at most the one on
            // the masked costs, every step is safe on the real obstacles, and the path stays
            // in the mask.
            let q = q.with_moves(Moves::Safe);
            match (ws.astar_restricted(&field, &q, &mask), dijkstra(&grid, &masked, &q)) {
                (Ok(r), d) => {
                    check_path(&grid, &cost, &q, &r);
                    for p in &r.path {
                        let i = grid.index(*p);
                        prop_assert!(allowed[i] || *p == s || *p == t, "{} outside the mask", p);
                    }
                    if let Ok(d) = d {
                        prop_assert!(r.cost <= d.cost * (1.0 + 1e-9) + 1e-12, "{:?}: {} vs {}", obj, r.cost, d.cost);
                    }
                }
                (Err(PlanError::NoPath { .. }), Err(PlanError::NoPath { .. })) => {}
                (r, d) => prop_assert!(false, "{:?}: {:?} vs {:?}", obj, r, d),
            }
        }
    }

    #[test]
    fn optimum_matches_brute_force((grid, mut cost, s, t, lam) in arb_case()) {
        cost[grid.index(s)] = cost[grid.index(s)].min(0.5);
        cost[grid.index(t)] = cost[grid.index(t)].min(0.5);
        for (obj, moves) in [Objective::Vertex, Objective::Exposure { cruise_speed_mps: 7.0 }]
            .into_iter()
            .flat_map(|o| MOVE_SETS.map(|m| (o, m)))
        {
            let q = Query::new(s, t, obj).with_distance_weight(lam).with_moves(moves);
            let best = bellman_ford(&grid, &cost, &q);
            match dijkstra(&grid, &cost, &q) {
                Ok(r) => prop_assert!(rel_eq(r.cost, best), "{:?}: {} vs brute {}", obj, r.cost, best),
                Err(_) => prop_assert!(best.is_infinite()),
            }
        }
    }

    #[test]
    fn tie_rules_same_length_ordered_risk((grid, mut cost, s, t, _lam) in arb_case()) {
        cost[grid.index(s)] = cost[grid.index(s)].min(0.5);
        cost[grid.index(t)] = cost[grid.index(t)].min(0.5);
        for moves in MOVE_SETS {
            let ql = Query::new(s, t, Objective::Distance { tie: Tie::LeastRisk }).with_moves(moves);
            let qm = Query::new(s, t, Objective::Distance { tie: Tie::MostRisk }).with_moves(moves);
            if let (Ok(l), Ok(m)) = (dijkstra(&grid, &cost, &ql), astar(&grid, &cost, &qm)) {
                prop_assert!(rel_eq(l.cost, m.cost));
                prop_assert!(path_risk(&grid, &cost, &l.path) <= path_risk(&grid, &cost, &m.path) + 1e-12);
                // The shortest length equals a brute-force shortest path.
                let qd = Query::new(s, t, Objective::Vertex).with_distance_weight(1.0).with_moves(moves);
                let zero: Vec<f64> = cost.iter().map(|&c| if c.is_finite() { 0.0 } else { c }).collect();
                prop_assert!(rel_eq(bellman_ford(&grid, &zero, &qd), l.cost));
            }
        }
    }

    /// Safe moves are a subgraph of Eq. 21: never cheaper, never a path where Eq. 21 has none;
    /// and no step of a Safe path has an obstacle in its bounding box (checked by `check_path`
    /// through `first_disallowed_step`, and here directly on the box).
    #[test]
    fn safe_costs_at_least_eq21((grid, mut cost, s, t, lam) in arb_case()) {
        cost[grid.index(s)] = cost[grid.index(s)].min(0.5);
        cost[grid.index(t)] = cost[grid.index(t)].min(0.5);
        for obj in OBJECTIVES {
            let q = Query::new(s, t, obj).with_distance_weight(lam);
            let safe = dijkstra(&grid, &cost, &q.with_moves(Moves::Safe));
            let eq21 = dijkstra(&grid, &cost, &q.with_moves(Moves::Eq21));
            match (&safe, &eq21) {
                (Ok(a), Ok(b)) => {
                    prop_assert!(a.cost >= b.cost * (1.0 - 1e-12) - 1e-12, "{:?}: safe {} < eq21 {}", obj, a.cost, b.cost);
                    for w in a.path.windows(2) {
                        for bx in moves::bounding_box(w[0], w[1]) {
                            prop_assert!(cost[grid.index(bx)].is_finite(), "{} -> {} passes obstacle {}", w[0], w[1], bx);
                        }
                    }
                }
                (Err(PlanError::NoPath { .. }), _) => {}
                (Ok(_), Err(e)) => prop_assert!(false, "safe found a path, eq21 did not: {e}"),
                (Err(e), _) => prop_assert!(false, "{e}"),
            }
        }
    }
}

/// Reference optimum by Bellman-Ford relaxation (f64 objectives).
fn bellman_ford(grid: &GridSpec, cost: &[f64], q: &Query) -> f64 {
    let n = grid.len();
    let mut dist = vec![f64::INFINITY; n];
    dist[grid.index(q.start)] = 0.0;
    for _ in 0..n {
        let mut changed = false;
        for u in 0..n {
            if !dist[u].is_finite() {
                continue;
            }
            let pu = grid.voxel(u);
            for (pv, len) in grid.neighbours(pu) {
                let vi = grid.index(pv);
                let cv = cost[vi];
                if !move_allowed(grid, cost, pu, pv, q.moves) {
                    continue;
                }
                let w = match q.objective {
                    Objective::Vertex => cv,
                    Objective::Exposure { cruise_speed_mps } => {
                        0.5 * (cost[u] + cv) * len / cruise_speed_mps
                    }
                    Objective::Distance { .. } => unreachable!(),
                } + q.distance_weight * len;
                if dist[u] + w < dist[vi] * (1.0 - 1e-15) {
                    dist[vi] = dist[u] + w;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    dist[grid.index(q.goal)]
}

/// Zero-weight edges (zero cost, λ = 0): every path costs 0; the path recovery must still end at
/// the start without cycling.
#[test]
fn zero_cost_plateau() {
    let grid = g(7, 5, 3, 100.0, 30.0);
    let mut cost = vec![0.0; grid.len()];
    cost[grid.index(v(3, 2, 1))] = f64::INFINITY;
    for obj in [
        Objective::Vertex,
        Objective::Exposure {
            cruise_speed_mps: 10.0,
        },
    ] {
        let q = Query::new(v(0, 0, 0), v(6, 4, 2), obj);
        for f in [dijkstra, astar] {
            let r = f(&grid, &cost, &q).unwrap();
            check_path(&grid, &cost, &q, &r);
            assert_eq!(r.cost, 0.0);
        }
    }
}

/// The two corner cases seen on PX4 SITL (issue 11): Eq. 21 takes the diagonal past the blocked
/// voxel's corner, Safe goes around; both planners agree.
#[test]
fn px4_corner_cases_are_avoided_under_safe() {
    let grid = g(8, 8, 3, 100.0, 30.0);
    let mut cost = vec![0.1; grid.len()];
    for k in 0..3 {
        cost[grid.index(v(3, 3, k))] = f64::INFINITY;
    }
    let q = Query::new(v(4, 3, 0), v(3, 4, 1), Objective::Vertex);
    let eq21 = dijkstra(&grid, &cost, &q.with_moves(Moves::Eq21)).unwrap();
    assert_eq!(eq21.path, vec![v(4, 3, 0), v(3, 4, 1)]);
    for f in [dijkstra, astar] {
        let safe = f(&grid, &cost, &q).unwrap();
        check_path(&grid, &cost, &q, &safe);
        assert!(safe.path.len() > 2, "{:?}", safe.path);
    }
    let grid = g(14, 14, 4, 100.0, 30.0);
    let mut cost = vec![0.1; grid.len()];
    cost[grid.index(v(11, 11, 1))] = f64::INFINITY;
    let q = Query::new(v(10, 10, 1), v(12, 12, 1), Objective::Vertex);
    let eq21 = dijkstra(&grid, &cost, &q.with_moves(Moves::Eq21)).unwrap();
    assert_eq!(eq21.path.len(), 3, "{:?}", eq21.path);
    for f in [dijkstra, astar] {
        let safe = f(&grid, &cost, &q).unwrap();
        check_path(&grid, &cost, &q, &safe);
        assert!(!safe.path.contains(&v(11, 11, 2)) && !safe.path.contains(&v(11, 11, 0)));
        assert!(safe.cost > eq21.cost);
    }
}

/// The cost field's one pass runs on all cores over fixed blocks: its counts, extremes, mean
/// and obstacle bits are those of a plain sequential pass (grids smaller and larger than a
/// block, obstacles as +inf and NaN, -inf and negative costs refused at the first one).
#[test]
fn cost_field_pass_equals_a_sequential_pass() {
    for (nx, ny, nz) in [(7, 5, 3), (300, 200, 4), (257, 129, 5)] {
        let grid = g(nx, ny, nz, 1.0, 1.0);
        let n = grid.len();
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(n as u64);
        let cost: Vec<f64> = (0..n)
            .map(|_| match rng.next_u64() % 50 {
                0 => f64::INFINITY,
                1 => f64::NAN,
                r => 0.01 + r as f64 * 0.37,
            })
            .collect();
        let field = CostField::new(&grid, &cost).unwrap();
        let free: Vec<f64> = cost
            .iter()
            .copied()
            .filter(|&c| c < f64::INFINITY)
            .collect();
        assert_eq!(field.free, free.len());
        assert_eq!(
            field.min_free(),
            free.iter().copied().fold(f64::INFINITY, f64::min)
        );
        assert_eq!(field.max_free, free.iter().copied().fold(0.0, f64::max));
        let mean = free.iter().sum::<f64>() / free.len() as f64;
        assert!(
            rel_eq(field.mean_free(), mean),
            "{} vs {mean}",
            field.mean_free()
        );
        let mut obstacle = vec![0u64; n.div_ceil(64)];
        for (idx, &c) in cost.iter().enumerate() {
            if moves::is_obstacle(c) {
                obstacle[idx >> 6] |= 1 << (idx & 63);
            }
        }
        assert_eq!(
            field.near_for(Moves::Safe),
            moves::near_obstacle_bits(n, nx, ny, &obstacle)
        );
        for bad in [-1e-12, f64::NEG_INFINITY] {
            let mut c = cost.clone();
            let (first, later) = (n / 2 + 3, n - 1);
            c[later] = -5.0;
            c[first] = bad;
            match CostField::new(&grid, &c) {
                Err(PlanError::InvalidCost { voxel, .. }) => assert_eq!(voxel, grid.voxel(first)),
                other => panic!("{:?}", other.err()),
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The bidirectional Dijkstra (`bidi.rs`) against one-way Dijkstra

/// Grids large enough for the two searches to meet well inside, with costs from a few values
/// (so that many paths tie for the optimum: the case where a bidirectional search could pick
/// another path) and free costs ≥ `floor` (Dial's buckets, hence the bidirectional search).
fn arb_tied_case() -> impl Strategy<Value = (GridSpec, Vec<f64>, Voxel, Voxel, f64)> {
    (
        2usize..26,
        2usize..26,
        1usize..7,
        prop_oneof![Just((10.0, 10.0)), Just((1.0, 1.0)), Just((10.0, 25.0))],
    )
        .prop_flat_map(|(nx, ny, nz, (lxy, lz))| {
            (
                Just(g(nx, ny, nz, lxy, lz)),
                proptest::collection::vec(
                    prop_oneof![
                        6 => Just(0.1),
                        2 => Just(0.2),
                        1 => Just(0.3),
                        2 => 0.05f64..1.0,
                        1 => Just(f64::INFINITY),
                    ],
                    nx * ny * nz,
                ),
                (0..nx, 0..ny, 0..nz),
                (0..nx, 0..ny, 0..nz),
                prop_oneof![Just(0.0), Just(0.01), 0.0f64..0.1],
            )
                .prop_map(|(grid, cost, s, t, lam)| {
                    (grid, cost, v(s.0, s.1, s.2), v(t.0, t.1, t.2), lam)
                })
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// The bidirectional search only prunes the forward one, so it must give one-way
    /// Dijkstra's cost bits and path exactly (the batch's flights get a single plan's path),
    /// and the same unreachable report.
    #[test]
    fn bidirectional_equals_one_way((grid, mut cost, s, t, lam) in arb_tied_case()) {
        cost[grid.index(s)] = 0.1;
        cost[grid.index(t)] = 0.1;
        let field = CostField::new(&grid, &cost).unwrap();
        let (mut bidi, mut one) = (Workspace::new(), Workspace::new());
        one.set_one_way(true);
        for (obj, moves) in OBJECTIVES[..2].iter().flat_map(|&o| MOVE_SETS.map(|m| (o, m))) {
            let q = Query::new(s, t, obj).with_distance_weight(lam).with_moves(moves);
            match (bidi.dijkstra(&field, &q), one.dijkstra(&field, &q)) {
                (Ok(b), Ok(o)) => {
                    check_path(&grid, &cost, &q, &b);
                    prop_assert_eq!(b.cost.to_bits(), o.cost.to_bits(), "{:?}", obj);
                    prop_assert_eq!(&b.path, &o.path, "{:?} {:?}", obj, moves);
                    // It ran (the test is not one-way against itself).
                    prop_assert!(s == t || bidi.f64s.bidi.forward > 0, "{:?}", bidi.f64s.bidi);
                    prop_assert_eq!(one.f64s.bidi, bidi::BidiStats::default());
                }
                (Err(PlanError::NoPath { reachable_voxels: a, .. }), Err(PlanError::NoPath { reachable_voxels: b, .. })) => prop_assert_eq!(a, b),
                (b, o) => prop_assert!(false, "{:?}: {:?} vs {:?}", obj, b, o),
            }
        }
    }
}

/// On a uniform grid every monotone staircase ties: the bidirectional search settles two balls
/// of half the radius (fewer voxels than one-way's ball), drops the rest of its frontier, and
/// still returns one-way's path.
#[test]
fn bidirectional_settles_less_and_keeps_the_path_on_a_uniform_grid() {
    let grid = g(60, 40, 6, 10.0, 10.0);
    let cost = vec![0.2; grid.len()];
    let field = CostField::new(&grid, &cost).unwrap();
    let q = Query::new(v(0, 0, 0), v(59, 39, 5), Objective::Vertex).with_distance_weight(0.01);
    let (mut bidi, mut one) = (Workspace::new(), Workspace::new());
    one.set_one_way(true);
    let (b, o) = (
        bidi.dijkstra(&field, &q).unwrap(),
        one.dijkstra(&field, &q).unwrap(),
    );
    assert_eq!(b.cost.to_bits(), o.cost.to_bits());
    assert_eq!(b.path, o.path);
    let st = bidi.f64s.bidi;
    assert!(st.backward > 0 && st.pruned > 0, "{st:?}");
    assert_eq!(b.expanded, st.forward + st.backward);
    assert!(b.expanded < o.expanded, "{} vs {}", b.expanded, o.expanded);
}

/// `Workspace::drop_in_background`: a workspace above the threshold goes to a thread of its own,
/// which clears the flag when done; while one is being freed, the next is freed inline; at or
/// below the threshold (every workspace of this test suite at 64 MiB) it is freed inline.
#[test]
fn a_large_workspace_is_freed_on_one_thread_at_a_time() {
    use std::sync::atomic::Ordering;
    let grid = g(20, 20, 3, 10.0, 10.0);
    let cost = vec![1.0; grid.len()];
    let field = CostField::new(&grid, &cost).unwrap();
    let q = Query::new(v(0, 0, 0), v(19, 19, 2), Objective::Vertex);
    let used = || {
        let mut ws = Workspace::new();
        ws.dijkstra(&field, &q).unwrap();
        ws
    };
    let ws = used();
    let bytes = ws.bytes_reserved();
    assert!(bytes > 0 && bytes <= BACKGROUND_DROP_BYTES);
    assert!(
        !ws.drop_in_background_above(bytes),
        "at the threshold: inline"
    );
    assert!(used().drop_in_background_above(0), "above it: a thread");
    // The thread clears the flag once the workspace is freed (bounded wait).
    let mut waited = 0;
    while FREEING.load(Ordering::Acquire) {
        assert!(waited < 500, "the freeing thread never finished");
        std::thread::sleep(std::time::Duration::from_millis(10));
        waited += 1;
    }
    // One at a time: while a workspace is being freed, the next one is freed inline.
    FREEING.store(true, Ordering::Release);
    assert!(!used().drop_in_background_above(0));
    FREEING.store(false, Ordering::Release);
}
