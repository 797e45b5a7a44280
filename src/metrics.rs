//! The metrics every plan reports (SPEC §4), and the one risk-index function.

use crate::grid::{GridSpec, Voxel};
use crate::risk::RiskMap;
use serde::{Deserialize, Serialize};

/// Risk index of a voxel path: Σ `cost` over its voxels, start included (SPEC §4, the paper's
/// Tables 1–2). `cost` is a per-voxel array of `grid` (e.g. [`RiskMap::total`]); every voxel of
/// `path` must be in the grid. This is the one place the sum is written: the experiments, the
/// waypoint report and [`PathMetrics`] all call it.
pub fn risk_index(grid: &GridSpec, cost: &[f64], path: &[Voxel]) -> f64 {
    path.iter().map(|&v| cost[grid.index(v)]).sum()
}

/// Metrics of a voxel path on a risk map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathMetrics {
    /// Risk index: Σ C_total over the path's voxels, start included (paper Table 1/2).
    pub risk_index: f64,
    /// Path length, km.
    pub distance_km: f64,
    /// Flight time at cruise speed, s.
    pub flight_time_s: f64,
    /// Expected fatalities of the flight: Σ C_r_f (per hour) × hours spent in each voxel, where
    /// each edge's time is split evenly between its two voxels.
    pub expected_fatalities: f64,
    /// Highest C_total on the path.
    pub max_voxel_risk: f64,
    /// Mean C_total on the path.
    pub mean_voxel_risk: f64,
    /// Voxels on the path.
    pub voxels: usize,
}

impl PathMetrics {
    /// Compute the metrics of `path` (start and goal included) at `cruise_speed_mps`.
    pub fn compute(map: &RiskMap, path: &[Voxel], cruise_speed_mps: f64) -> PathMetrics {
        let g: &GridSpec = &map.grid;
        let cost = |v: Voxel| map.total[g.index(v)];
        let risk_index = risk_index(g, &map.total, path);
        let mut length = 0.0;
        let mut fatalities_h = 0.0; // Σ C_r_f · seconds
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = g.step_length(
                b.i as i64 - a.i as i64,
                b.j as i64 - a.j as i64,
                b.k as i64 - a.k as i64,
            );
            length += d;
            let t = d / cruise_speed_mps;
            fatalities_h += 0.5 * t * (map.fatality[g.index(a)] + map.fatality[g.index(b)]);
        }
        let n = path.len().max(1) as f64;
        PathMetrics {
            risk_index,
            distance_km: length / 1000.0,
            flight_time_s: length / cruise_speed_mps,
            expected_fatalities: fatalities_h / 3600.0,
            max_voxel_risk: path.iter().map(|&v| cost(v)).fold(0.0, f64::max),
            mean_voxel_risk: risk_index / n,
            voxels: path.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::risk::Weights;

    #[test]
    fn hand_checked_metrics() {
        let g = GridSpec {
            nx: 3,
            ny: 1,
            nz: 1,
            l_xy_m: 100.0,
            l_z_m: 30.0,
        };
        let fat = vec![3600.0, 7200.0, 0.0];
        let map = RiskMap::from_categories(
            g,
            fat,
            vec![0.0; 3],
            vec![0.0; 3],
            vec![false; 3],
            Weights {
                fatality: 1.0,
                property: 0.0,
                noise: 0.0,
            },
        );
        let path = [
            Voxel::new(0, 0, 0),
            Voxel::new(1, 0, 0),
            Voxel::new(2, 0, 0),
        ];
        let m = PathMetrics::compute(&map, &path, 10.0);
        assert_eq!(m.distance_km, 0.2);
        assert_eq!(m.flight_time_s, 20.0);
        // Normalised: 0.5, 1, 0 → risk index 1.5.
        assert!((m.risk_index - 1.5).abs() < 1e-12);
        assert_eq!(m.max_voxel_risk, 1.0);
        // Edges of 10 s: (3600+7200)/2 · 10 s + (7200+0)/2 · 10 s = 90 000 per-hour·s = 25.
        assert!((m.expected_fatalities - 25.0).abs() < 1e-9);
    }
}
