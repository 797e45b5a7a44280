//! `path.json`: the planned voxel path, its metrics and how it was planned (written by
//! `plan --out` for scenario and raw cost-grid input alike).
//!
//! Written with its keys in alphabetical order at every level (through `serde_json::Value`), the
//! order the file always had, so its bytes do not depend on the order of the fields here.

use crate::grid::Voxel;
use crate::metrics::PathMetrics;
use crate::risk::Weights;
use serde::{Deserialize, Serialize};

/// A voxel as `[i, j, k]`.
pub type VoxelIndices = [usize; 3];

/// `[i, j, k]` of a voxel.
pub fn indices(v: Voxel) -> VoxelIndices {
    [v.i, v.j, v.k]
}

/// The whole `path.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathJson {
    /// The riskroute version that wrote it.
    pub riskroute_version: String,
    /// Base name of the mission files.
    pub name: String,
    /// Planner name (`dijkstra`, `astar`, …: [`crate::planner::PlannerKind::name`]).
    pub planner: String,
    /// Objective (`vertex`, `exposure`, `distance`).
    pub objective: String,
    /// Tie rule of the distance objective (`LeastRisk`, `MostRisk`; written for every
    /// objective).
    pub tie: String,
    /// Distance weight λ, cost per metre flown.
    pub distance_weight_per_m: f64,
    /// Start voxel.
    pub start: VoxelIndices,
    /// Goal voxel.
    pub goal: VoxelIndices,
    /// The voxel path, start and goal included.
    pub path: Vec<VoxelIndices>,
    /// The objective value of the path.
    pub cost: f64,
    /// True when the planner is exact (or fell back to an exact search).
    pub optimal: bool,
    /// Voxels expanded by the search that returned the path.
    pub expanded: usize,
    /// Wall-clock time of the planner call, seconds (the one value that differs between runs).
    pub plan_seconds: f64,
    /// Metrics of the voxel path.
    pub metrics: PathMetrics,
    /// The mission's waypoints (null for a raw cost grid: no mission).
    pub waypoints: Option<Vec<VoxelIndices>>,
    /// Risk index of the flown path through the waypoints (null without a mission).
    pub flown_risk_index: Option<f64>,
    /// The category weights of the cost.
    pub weights: Weights,
}

impl PathJson {
    /// The file text: pretty JSON, keys sorted at every level, one trailing newline.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(&serde_json::to_value(self)?)? + "\n")
    }

    /// Parse a `path.json`.
    pub fn from_json(text: &str) -> Result<PathJson, serde_json::Error> {
        serde_json::from_str(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_with_sorted_keys() {
        let p = PathJson {
            riskroute_version: "0".into(),
            name: "n".into(),
            planner: "dijkstra".into(),
            objective: "vertex".into(),
            tie: "LeastRisk".into(),
            distance_weight_per_m: 0.0,
            start: [0, 0, 0],
            goal: [1, 1, 0],
            path: vec![[0, 0, 0], [1, 1, 0]],
            cost: 0.5,
            optimal: true,
            expanded: 2,
            plan_seconds: 0.001,
            metrics: PathMetrics {
                risk_index: 0.5,
                distance_km: 0.1,
                flight_time_s: 10.0,
                expected_fatalities: 0.0,
                max_voxel_risk: 0.5,
                mean_voxel_risk: 0.25,
                voxels: 2,
            },
            waypoints: None,
            flown_risk_index: None,
            weights: Weights::default(),
        };
        let text = p.to_json().unwrap();
        assert_eq!(PathJson::from_json(&text).unwrap(), p);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string_pretty(&v).unwrap() + "\n", text);
        assert!(v["waypoints"].is_null() && v["flown_risk_index"].is_null());
        assert!(text.find("\"cost\"").unwrap() < text.find("\"distance_weight_per_m\"").unwrap());
    }
}
