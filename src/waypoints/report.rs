//! What the waypoint stage reports: the risk index of the voxel path and of the path actually
//! flown through the waypoints, before (collinear waypoints) and after simplification.

use super::simplify::drop_collinear;
use super::traverse::{centroid_point, segment_voxels, Touch, Vertical};
use super::Simplify;
use crate::airspace::Airspace;
use crate::grid::Voxel;
use crate::risk::map::RiskMap;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// The highest voxel cost (C_total) on a voxel path: the line-of-sight per-voxel cap by default.
pub fn path_max_risk(map: &RiskMap, path: &[Voxel]) -> f64 {
    path.iter().map(|&v| map.cost(v)).fold(0.0, f64::max)
}

/// The risk index of a voxel path: Σ C_total over its voxels, start included (SPEC §4).
// TODO(merge): use the one risk-index fn
pub fn voxel_path_risk(map: &RiskMap, path: &[Voxel]) -> f64 {
    path.iter().map(|&v| map.cost(v)).sum()
}

/// The risk index of the path flown through `waypoints` (voxel centroids): Σ C_total over the
/// union of the voxels whose interior the flown segments enter ([`Touch::Open`]), each voxel once.
/// For an unsimplified planner path this equals [`voxel_path_risk`]; a shortcut that clips a
/// voxel's interior pays for that voxel.
pub fn flown_risk(air: &Airspace, map: &RiskMap, waypoints: &[Voxel], vertical: Vertical) -> f64 {
    flown_voxels(air, waypoints, vertical)
        .iter()
        .map(|&v| map.cost(v))
        .sum()
}

/// The union of voxels whose interior the flown segments enter.
pub fn flown_voxels(air: &Airspace, waypoints: &[Voxel], vertical: Vertical) -> Vec<Voxel> {
    let mut set: BTreeSet<Voxel> = waypoints.iter().copied().collect();
    for w in waypoints.windows(2) {
        let (a, b) = (
            centroid_point(air, w[0], vertical),
            centroid_point(air, w[1], vertical),
        );
        set.extend(segment_voxels(air, a, b, vertical, Touch::Open));
    }
    set.into_iter().collect()
}

/// Σ of the straight-line lengths of the legs between consecutive waypoints, metres.
pub fn flown_length_m(air: &Airspace, waypoints: &[Voxel], vertical: Vertical) -> f64 {
    waypoints
        .windows(2)
        .map(|w| {
            let (a, b) = (
                centroid_point(air, w[0], vertical),
                centroid_point(air, w[1], vertical),
            );
            ((b.east_m - a.east_m).powi(2)
                + (b.north_m - a.north_m).powi(2)
                + (b.z_m - a.z_m).powi(2))
            .sqrt()
        })
        .sum()
}

/// What the waypoint stage reports next to the mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointReport {
    /// The simplification used.
    pub simplify: Simplify,
    /// Voxels on the planner's path.
    pub voxels: usize,
    /// The waypoints kept (voxel centroids, a subsequence of the path).
    pub waypoints: Vec<Voxel>,
    /// Risk index of the voxel path (Σ C_total, start included, SPEC §4).
    pub voxel_path_risk: f64,
    /// Risk index of the flown path ([`flown_risk`]).
    pub flown_risk: f64,
    /// Highest C_total among the voxels the flown segments enter.
    pub flown_max_voxel_risk: f64,
    /// Highest C_total on the voxel path.
    pub voxel_path_max_risk: f64,
    /// Waypoints before simplification: the collinear waypoints (turn points of the path).
    pub collinear_waypoints: usize,
    /// Flown risk index through the collinear waypoints.
    pub collinear_flown_risk: f64,
    /// Length of the flown legs between the waypoints, metres (3D, local ENU; the climb and the
    /// landing not included).
    pub flown_length_m: f64,
}

impl WaypointReport {
    /// Compute the report for a path and its waypoints.
    pub fn new(
        air: &Airspace,
        map: &RiskMap,
        path: &[Voxel],
        waypoints: Vec<Voxel>,
        simplify: Simplify,
        vertical: Vertical,
    ) -> Self {
        let flown = flown_voxels(air, &waypoints, vertical);
        let collinear = drop_collinear(path);
        WaypointReport {
            simplify,
            voxels: path.len(),
            voxel_path_risk: voxel_path_risk(map, path),
            flown_risk: flown.iter().map(|&v| map.cost(v)).sum(),
            flown_max_voxel_risk: flown.iter().map(|&v| map.cost(v)).fold(0.0, f64::max),
            voxel_path_max_risk: path_max_risk(map, path),
            collinear_waypoints: collinear.len(),
            collinear_flown_risk: flown_risk(air, map, &collinear, vertical),
            flown_length_m: flown_length_m(air, &waypoints, vertical),
            waypoints,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::waypoints::simplify::tests::map_with;
    use crate::waypoints::traverse::tests::flat_airspace;

    #[test]
    fn flown_risk_of_unsimplified_path_is_the_voxel_risk() {
        let air = flat_airspace(6, 6, 3, 100.0, 30.0);
        let map = map_with(&air, &[], |v| 0.01 * (v.i + 2 * v.j + 3 * v.k) as f64);
        let path: Vec<Voxel> = [(0, 0, 0), (1, 1, 1), (2, 2, 2), (3, 2, 2), (4, 3, 1)]
            .iter()
            .map(|&(i, j, k)| Voxel::new(i, j, k))
            .collect();
        let r = WaypointReport::new(
            &air,
            &map,
            &path,
            path.clone(),
            Simplify::None,
            Vertical::AboveGround,
        );
        assert!((r.flown_risk - r.voxel_path_risk).abs() < 1e-12);
        assert!((r.collinear_flown_risk - r.voxel_path_risk).abs() < 1e-12);
        assert_eq!(r.collinear_waypoints, 4);
        // The voxel path's own length: two space diagonals, a face move, a space diagonal.
        let diag = (100f64.powi(2) * 2.0 + 30f64.powi(2)).sqrt();
        assert!((r.flown_length_m - (3.0 * diag + 100.0)).abs() < 1e-9);
    }
}
