//! `path.json`: the planned voxel path, its metrics and how it was planned (written by
//! `plan --out` for scenario and raw cost-grid input alike).
//!
//! Written with its keys in alphabetical order at every level (through `serde_json::Value`), the
//! order the file always had, so its bytes do not depend on the order of the fields here.

use crate::flight::endurance::EnduranceMargin;
use crate::flight::{Autopilot, FlightEstimate, ItemTime};
use crate::geo::LatLonAlt;
use crate::grid::Voxel;
use crate::metrics::PathMetrics;
use crate::planner::Moves;
use crate::risk::Weights;
use crate::waypoints::Simplify;
use serde::{Deserialize, Serialize};

/// A voxel as `[i, j, k]`.
pub type VoxelIndices = [usize; 3];

/// `[i, j, k]` of a voxel.
pub fn indices(v: Voxel) -> VoxelIndices {
    [v.i, v.j, v.k]
}

/// A latitude and longitude, degrees WGS84.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatLonJson {
    /// Degrees north.
    pub lat_deg: f64,
    /// Degrees east.
    pub lon_deg: f64,
}

/// An endpoint moved to the nearest free column (`--snap-m`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SnapJson {
    /// The voxel asked for, whose column is not free down to the ground.
    pub from: VoxelIndices,
    /// Horizontal distance between the two column centroids, metres.
    pub moved_m: f64,
    /// The snap radius allowed, metres.
    pub radius_m: f64,
}

/// Where an endpoint is on Earth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaceJson {
    /// The voxel centroid: lat/lon of its column centroid, altitude AMSL.
    pub position: LatLonAlt,
    /// The point asked for (`--from` / `--to` LAT,LON, or a scenario's lat/lon); null for a
    /// voxel.
    pub asked: Option<LatLonJson>,
    /// Set when the endpoint was moved to a free column.
    pub snapped: Option<SnapJson>,
}

/// An endpoint on one line, as `plan` prints it and the report shows it: its voxel, where that
/// is on Earth, the point asked for and any move to a free column.
pub fn endpoint_line(voxel: VoxelIndices, place: Option<&PlaceJson>) -> String {
    use std::fmt::Write as _;
    let [i, j, k] = voxel;
    let mut s = format!("voxel ({i}, {j}, {k})");
    let Some(p) = place else {
        return s;
    };
    let at = p.position;
    let _ = write!(
        s,
        " at {:.6},{:.6}, {:.1} m AMSL",
        at.lat_deg, at.lon_deg, at.alt_m
    );
    if let Some(a) = p.asked {
        let _ = write!(s, " (asked {},{})", a.lat_deg, a.lon_deg);
    }
    if let Some(m) = p.snapped {
        let [i, j, k] = m.from;
        let _ = write!(
            s,
            "; moved {:.1} m from ({i}, {j}, {k}) to the nearest column free down to the ground (--snap-m {})",
            m.moved_m, m.radius_m
        );
    }
    s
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
    /// The planner that ran: `planner` itself, or for `auto` the exact planner it chose
    /// (`dijkstra` or `astar`).
    #[serde(default)]
    pub planner_ran: String,
    /// Objective (`vertex`, `exposure`, `distance`).
    pub objective: String,
    /// Tie rule of the distance objective (`LeastRisk`, `MostRisk`; written for every
    /// objective).
    pub tie: String,
    /// Distance weight λ, cost per metre flown.
    pub distance_weight_per_m: f64,
    /// Move set of the search (`safe`, `eq21`; SPEC §1).
    #[serde(default)]
    pub moves: Moves,
    /// Start voxel.
    pub start: VoxelIndices,
    /// Goal voxel.
    pub goal: VoxelIndices,
    /// The start on Earth (null for a raw cost grid).
    #[serde(default)]
    pub start_place: Option<PlaceJson>,
    /// The goal on Earth (null for a raw cost grid).
    #[serde(default)]
    pub goal_place: Option<PlaceJson>,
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
    /// Length of the legs between the waypoints, km (null without a mission).
    #[serde(default)]
    pub flown_distance_km: Option<f64>,
    /// The simplification that chose the waypoints (null without a mission).
    #[serde(default)]
    pub simplify: Option<Simplify>,
    /// Waypoints before simplification (the collinear turn points; null without a mission).
    #[serde(default)]
    pub waypoints_collinear: Option<usize>,
    /// Flown risk index through the collinear waypoints (null without a mission).
    #[serde(default)]
    pub flown_risk_index_collinear: Option<f64>,
    /// Most mission items the mission was allowed (home not counted).
    #[serde(default)]
    pub max_items: Option<usize>,
    /// The mission's flight-time estimate (null for a raw cost grid: no mission).
    #[serde(default)]
    pub flight_time: Option<FlightTimeJson>,
    /// The estimate against the UAV's endurance (null without a mission).
    #[serde(default)]
    pub endurance: Option<EnduranceMargin>,
    /// The category weights of the cost.
    pub weights: Weights,
}

/// `path.json`'s `flight_time`: the autopilot model's estimate (`crate::flight`) beside the plain
/// distance / cruise speed number.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightTimeJson {
    /// Autopilot modelled.
    pub autopilot: Autopilot,
    /// Estimated airborne time, lift-off to touchdown, s.
    pub estimated_s: f64,
    /// The voxel path's length over the cruise speed, s (no takeoff, landing or turns).
    pub cruise_only_s: f64,
    /// Lift-off to the takeoff altitude, s.
    pub takeoff_s: f64,
    /// Start of the final descent to touchdown, s.
    pub landing_s: f64,
    /// Length of the flown legs (takeoff and landing included), m.
    pub distance_m: f64,
    /// Per positional mission item: when it is reached, s after lift-off.
    pub items: Vec<ItemTime>,
}

impl FlightTimeJson {
    /// From an estimate and the cruise-only time of the same path.
    pub fn new(f: &FlightEstimate, cruise_only_s: f64) -> FlightTimeJson {
        FlightTimeJson {
            autopilot: f.autopilot,
            estimated_s: f.airborne_s,
            cruise_only_s,
            takeoff_s: f.takeoff_s,
            landing_s: f.landing_s,
            distance_m: f.distance_m,
            items: f.items.clone(),
        }
    }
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

    /// The endpoint line: the voxel alone without a place; with one, where it is, what was
    /// asked and the move, in the words `plan` has always printed.
    #[test]
    fn endpoint_line_names_the_place_the_point_asked_and_the_snap() {
        assert_eq!(endpoint_line([1, 2, 0], None), "voxel (1, 2, 0)");
        let place = PlaceJson {
            position: LatLonAlt {
                lat_deg: 60.5374876,
                lon_deg: 26.96504,
                alt_m: 5.0,
            },
            asked: Some(LatLonJson {
                lat_deg: 60.5375,
                lon_deg: 26.965,
            }),
            snapped: Some(SnapJson {
                from: [184, 195, 0],
                moved_m: 10.04,
                radius_m: 10.0,
            }),
        };
        assert_eq!(
            endpoint_line([184, 194, 0], Some(&place)),
            "voxel (184, 194, 0) at 60.537488,26.965040, 5.0 m AMSL (asked 60.5375,26.965); \
             moved 10.0 m from (184, 195, 0) to the nearest column free down to the ground \
             (--snap-m 10)"
        );
    }

    #[test]
    fn round_trips_with_sorted_keys() {
        let p = PathJson {
            riskroute_version: "0".into(),
            name: "n".into(),
            planner: "auto".into(),
            planner_ran: "dijkstra".into(),
            objective: "vertex".into(),
            tie: "LeastRisk".into(),
            distance_weight_per_m: 0.0,
            moves: Moves::Safe,
            start: [0, 0, 0],
            goal: [1, 1, 0],
            start_place: None,
            goal_place: Some(PlaceJson {
                position: LatLonAlt {
                    lat_deg: 60.5,
                    lon_deg: 26.9,
                    alt_m: 15.0,
                },
                asked: Some(LatLonJson {
                    lat_deg: 60.50001,
                    lon_deg: 26.9,
                }),
                snapped: Some(SnapJson {
                    from: [2, 1, 0],
                    moved_m: 10.0,
                    radius_m: 20.0,
                }),
            }),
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
            flown_distance_km: None,
            simplify: Some(Simplify::default()),
            waypoints_collinear: None,
            flown_risk_index_collinear: None,
            max_items: Some(302),
            flight_time: None,
            endurance: None,
            weights: Weights::default(),
        };
        let text = p.to_json().unwrap();
        assert_eq!(PathJson::from_json(&text).unwrap(), p);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string_pretty(&v).unwrap() + "\n", text);
        assert!(v["waypoints"].is_null() && v["flown_risk_index"].is_null());
        assert!(v["start_place"].is_null());
        assert_eq!(
            v["goal_place"]["snapped"]["from"],
            serde_json::json!([2, 1, 0])
        );
        assert_eq!(v["goal_place"]["position"]["lat_deg"], 60.5);
        // A path.json written before the places were recorded still reads.
        let mut old = v.clone();
        let o = old.as_object_mut().unwrap();
        o.remove("start_place");
        o.remove("goal_place");
        let back = PathJson::from_json(&old.to_string()).unwrap();
        assert!(back.start_place.is_none() && back.goal_place.is_none());
        assert!(text.find("\"cost\"").unwrap() < text.find("\"distance_weight_per_m\"").unwrap());
    }
}
