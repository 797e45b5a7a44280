//! From a voxel path to waypoints (SPEC §7), one concern per file:
//!
//! - [`traverse`]: exact voxel traversal of straight segments (closed and open touching);
//! - [`simplify`]: collinear merging and the line-of-sight simplification with the fewest
//!   waypoints under the clearance and risk rules;
//! - [`report`]: the risk index of the voxel path and of the path flown, before and after.
//!
//! The clearance queries a leg must pass (heights over terrain, obstacles, no-fly polygons) live
//! beside the mission checker in [`crate::mission::clearance`], which both the simplifier and
//! [`crate::mission::check`] use.

pub mod report;
pub mod simplify;
pub mod traverse;

pub use report::{
    flown_length_m, flown_risk, flown_voxels, path_max_risk, voxel_path_risk, WaypointReport,
};
pub use simplify::{
    drop_collinear, shortcut_ok, simplify, Simplify, SimplifyError, DEFAULT_MAX_RISK_INCREASE,
};
pub use traverse::{
    centroid_point, columns_along, segment_touches, segment_voxels, ColumnSpan, SegPoint, Touch,
    Touched, Vertical, TOUCH_EPS,
};

#[cfg(test)]
pub(crate) mod tests {
    pub(crate) use super::traverse::tests::flat_airspace;

    use super::*;
    use crate::city::NoFlyZone;
    use crate::grid::Voxel;
    use crate::mission::clearance::{segment_hits_no_fly, segment_max_height_agl};
    use crate::planner::{self, Moves, Objective, Query};
    use crate::risk::map::RiskMap;
    use geo::Polygon;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
        /// Issue 11: under Safe moves, no planned move and no simplified leg touches an obstacle
        /// voxel's closed box or a no-fly polygon, no leg rises above the ceiling, every leg
        /// touches only voxels within the per-voxel cap (planner runs excepted), and the flown
        /// risk index stays within the tolerance of the voxel path's.
        #[test]
        fn safe_paths_and_simplified_legs_keep_clear(
            nx in 3usize..11, ny in 3usize..11, nz in 1usize..4,
            l_xy in prop::sample::select(vec![30.0, 50.0, 100.0, 37.5]),
            l_z in prop::sample::select(vec![10.0, 30.0, 25.0]),
            seed in any::<u64>(), density in 0.0f64..0.3,
            tol_frac in prop::sample::select(vec![0.5, 0.9, 1.0, 1.0]),
            increase in prop::sample::select(vec![0.0, 0.05, 0.1, 0.5]),
            amsl in any::<bool>(),
            zone in prop::option::of((0.0f64..1.0, 0.0f64..1.0, 0.05f64..0.5, 0.05f64..0.5)),
        ) {
            let air = flat_airspace(nx, ny, nz, l_xy, l_z);
            let g = air.grid;
            let mut state = seed | 1;
            let mut rnd = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state >> 11) as f64 / (1u64 << 53) as f64 };
            let mut obstacle: Vec<bool> = (0..g.len()).map(|_| rnd() < density).collect();
            // An optional full-height no-fly rectangle; the columns it overlaps with positive
            // area are obstacles, as the risk map makes them (SPEC §3).
            let mut in_zone = vec![false; g.len()];
            let zones: Vec<NoFlyZone> = zone.map(|(x, y, w, h)| {
                let (x0, y0) = (x * g.x_m(), y * g.y_m());
                let (x1, y1) = ((x0 + w * g.x_m()).min(g.x_m()), (y0 + h * g.y_m()).min(g.y_m()));
                for idx in 0..g.len() {
                    let v = g.voxel(idx);
                    let (cx0, cy0) = (v.i as f64 * l_xy, v.j as f64 * l_xy);
                    if cx0 < x1 && cx0 + l_xy > x0 && cy0 < y1 && cy0 + l_xy > y0 {
                        obstacle[idx] = true;
                        in_zone[idx] = true;
                    }
                }
                NoFlyZone {
                    name: "z".into(),
                    area: Polygon::new(geo::LineString::from(vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]), vec![]),
                    floor_m: None,
                    ceiling_m: None,
                }
            }).into_iter().collect();
            let costs: Vec<f64> = (0..g.len()).map(|_| 0.01 + rnd()).collect();
            let s = Voxel::new(0, 0, 0);
            let t = Voxel::new(nx - 1, ny - 1, nz - 1);
            if in_zone[g.index(s)] || in_zone[g.index(t)] {
                return Ok(()); // the zone covers the start or the goal: no legal path
            }
            obstacle[g.index(s)] = false;
            obstacle[g.index(t)] = false;
            let costs: Vec<f64> = costs.iter().zip(&obstacle).map(|(&c, &o)| if o { f64::INFINITY } else { c }).collect();
            let map = RiskMap::from_raw_costs(g, costs);
            let q = Query::new(s, t, Objective::Vertex).with_moves(Moves::Safe);
            let Ok(plan) = planner::dijkstra(&g, &map.total, &q) else { return Ok(()) };
            let path = plan.path;
            let vertical = if amsl { Vertical::Amsl } else { Vertical::AboveGround };
            let closed = |a: Voxel, b: Voxel| -> BTreeSet<Voxel> {
                segment_voxels(&air, centroid_point(&air, a, vertical), centroid_point(&air, b, vertical), vertical, Touch::Closed).into_iter().collect()
            };
            // Every planned move: its closed boxes are free.
            for m in path.windows(2) {
                for v in closed(m[0], m[1]) {
                    prop_assert!(!map.is_obstacle(v), "move {} → {} touches obstacle {}", m[0], m[1], v);
                }
            }
            let tol = tol_frac * path_max_risk(&map, &path);
            let how = Simplify::LineOfSight { risk_tolerance: Some(tol), max_risk_increase: increase };
            let w = simplify(&air, &map, &zones, &path, how, vertical).unwrap();
            prop_assert_eq!(w[0], s);
            prop_assert_eq!(*w.last().unwrap(), t);
            prop_assert!(w.len() <= drop_collinear(&path).len());
            // Waypoints are a subsequence of the path.
            let mut it = path.iter();
            for p in &w { prop_assert!(it.any(|q| q == p)); }
            let pos = |v: Voxel| path.iter().position(|&q| q == v).unwrap();
            for sgm in w.windows(2) {
                let (pa, pb) = (centroid_point(&air, sgm[0], vertical), centroid_point(&air, sgm[1], vertical));
                prop_assert!(segment_hits_no_fly(&air, &zones, pa, pb, vertical).is_none(), "leg {} → {} meets the no-fly zone", sgm[0], sgm[1]);
                prop_assert!(segment_max_height_agl(&air, pa, pb, vertical) <= air.ceiling_m + 1e-9);
                // A straight run of planner moves (collinear merge) keeps its voxels' costs.
                let planner_run = drop_collinear(&path[pos(sgm[0])..=pos(sgm[1])]).len() == 2;
                for v in closed(sgm[0], sgm[1]) {
                    prop_assert!(!map.is_obstacle(v), "leg {} → {} touches obstacle {}", sgm[0], sgm[1], v);
                    prop_assert!(planner_run || map.cost(v) <= tol, "leg {} → {} touches {} with cost {} > {}", sgm[0], sgm[1], v, map.cost(v), tol);
                }
            }
            let (flown, voxel) = (flown_risk(&air, &map, &w, vertical), voxel_path_risk(&map, &path));
            prop_assert!(flown <= (1.0 + increase) * voxel * (1.0 + 1e-12), "flown {} > (1 + {}) × {}", flown, increase, voxel);
        }
    }
}
