//! What one flight asks of the pipeline ([`PlanRequest`]), with its defaults, and the named
//! choices the command line offers ([`Choice`]).

use super::PipelineError;
use crate::mission::build::{End, MissionOptions};
use crate::mission::AltFrame;
use crate::planner::{Moves, Objective, PlannerKind, Tie};
use crate::risk::RiskCategory;
use crate::waypoints::{Simplify, DEFAULT_MAX_RISK_INCREASE};
use thiserror::Error;

/// Seed of the stochastic planners when none is given.
pub const DEFAULT_SEED: u64 = 1;

/// The fewest mission items a mission can have: takeoff, a waypoint and the end.
pub const MIN_ITEMS: usize = 3;

/// A choice among named values (a planner, an objective, …): the names and one-line help the
/// command line lists, from the one place that defines the value.
pub trait Choice: Copy + Sized + 'static {
    /// Every value, in the order they are listed.
    const ALL: &'static [Self];
    /// The name on the command line and in files.
    fn name(self) -> &'static str;
    /// One line of help.
    fn help(self) -> &'static str;
}

impl Choice for PlannerKind {
    const ALL: &'static [Self] = &PlannerKind::ALL;
    fn name(self) -> &'static str {
        PlannerKind::name(self)
    }
    fn help(self) -> &'static str {
        PlannerKind::help(self)
    }
}

/// What the path minimises (SPEC §4); the cruise speed of `Exposure` comes from the map's UAV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObjectiveKind {
    /// Σ C_total over the voxels entered (default).
    #[default]
    Vertex,
    /// Risk × time.
    Exposure,
    /// Shortest path, risk breaks ties.
    Distance,
}

impl ObjectiveKind {
    /// Capitalised name for the summary line ("Vertex objective").
    pub fn label(self) -> &'static str {
        match self {
            ObjectiveKind::Vertex => "Vertex",
            ObjectiveKind::Exposure => "Exposure",
            ObjectiveKind::Distance => "Distance",
        }
    }

    /// The planner's objective at `cruise_speed_mps` with tie rule `tie`.
    pub fn objective(self, cruise_speed_mps: f64, tie: Tie) -> Objective {
        match self {
            ObjectiveKind::Vertex => Objective::Vertex,
            ObjectiveKind::Exposure => Objective::Exposure { cruise_speed_mps },
            ObjectiveKind::Distance => Objective::Distance { tie },
        }
    }
}

impl Choice for ObjectiveKind {
    const ALL: &'static [Self] = &[
        ObjectiveKind::Vertex,
        ObjectiveKind::Exposure,
        ObjectiveKind::Distance,
    ];
    fn name(self) -> &'static str {
        match self {
            ObjectiveKind::Vertex => "vertex",
            ObjectiveKind::Exposure => "exposure",
            ObjectiveKind::Distance => "distance",
        }
    }
    fn help(self) -> &'static str {
        match self {
            ObjectiveKind::Vertex => "Σ C_total over the voxels entered (paper Eq. 20/24)",
            ObjectiveKind::Exposure => "Σ ½(C(u)+C(v)) · edge length / cruise speed: risk × time",
            ObjectiveKind::Distance => "Shortest obstacle-free path; risk only breaks ties (--tie)",
        }
    }
}

impl Choice for Tie {
    const ALL: &'static [Self] = &[Tie::LeastRisk, Tie::MostRisk];
    fn name(self) -> &'static str {
        match self {
            Tie::LeastRisk => "least-risk",
            Tie::MostRisk => "most-risk",
        }
    }
    fn help(self) -> &'static str {
        match self {
            Tie::LeastRisk => "Least risky of the shortest paths",
            Tie::MostRisk => "Most risky of the shortest paths",
        }
    }
}

impl Choice for Moves {
    const ALL: &'static [Self] = &[Moves::Safe, Moves::Eq21];
    fn name(self) -> &'static str {
        Moves::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            Moves::Safe => {
                "A move only when every voxel of its bounding box is free: no diagonal passes an \
                 obstacle's edge or corner"
            }
            Moves::Eq21 => {
                "The paper's Eq. 21 graph (corner cutting allowed; a mission whose leg touches an \
                 obstacle voxel is then refused, exit 4)"
            }
        }
    }
}

/// The name of a tie rule in `path.json` (`LeastRisk`, `MostRisk`).
pub fn tie_label(t: Tie) -> &'static str {
    match t {
        Tie::LeastRisk => "LeastRisk",
        Tie::MostRisk => "MostRisk",
    }
}

/// Waypoint simplification, by name; the line-of-sight tolerance is
/// [`MissionRequest::risk_tolerance`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimplifyKind {
    /// Every voxel centroid.
    None,
    /// Drop collinear centroids.
    Collinear,
    /// Straight segments through free, low-risk voxels.
    LineOfSight,
}

impl SimplifyKind {
    /// The kind of a [`Simplify`].
    pub fn of(s: Simplify) -> SimplifyKind {
        match s {
            Simplify::None => SimplifyKind::None,
            Simplify::Collinear => SimplifyKind::Collinear,
            Simplify::LineOfSight { .. } => SimplifyKind::LineOfSight,
        }
    }
}

impl Choice for SimplifyKind {
    const ALL: &'static [Self] = &[
        SimplifyKind::None,
        SimplifyKind::Collinear,
        SimplifyKind::LineOfSight,
    ];
    fn name(self) -> &'static str {
        match self {
            SimplifyKind::None => "none",
            SimplifyKind::Collinear => "collinear",
            SimplifyKind::LineOfSight => "line-of-sight",
        }
    }
    fn help(self) -> &'static str {
        match self {
            SimplifyKind::None => "Every voxel centroid is a waypoint",
            SimplifyKind::Collinear => "Drop centroids where the direction does not change",
            SimplifyKind::LineOfSight => {
                "The fewest waypoints whose legs touch no obstacle voxel (edges and corners count), \
                 stay under the ceiling and within --risk-tolerance and --max-risk-increase"
            }
        }
    }
}

impl Choice for AltFrame {
    const ALL: &'static [Self] = &[AltFrame::Relative, AltFrame::Terrain, AltFrame::Amsl];
    fn name(self) -> &'static str {
        AltFrame::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            AltFrame::Relative => "Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT)",
            AltFrame::Terrain => "Above the terrain below (MAV_FRAME_GLOBAL_TERRAIN_ALT)",
            AltFrame::Amsl => "Above mean sea level (MAV_FRAME_GLOBAL)",
        }
    }
}

impl Choice for End {
    const ALL: &'static [Self] = &[End::Land, End::Rtl];
    fn name(self) -> &'static str {
        match self {
            End::Land => "land",
            End::Rtl => "rtl",
        }
    }
    fn help(self) -> &'static str {
        match self {
            End::Land => "NAV_LAND at the destination",
            End::Rtl => "NAV_RETURN_TO_LAUNCH",
        }
    }
}

/// A place a route starts or ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// Voxel indices (east, north, up), checked against the grid.
    Voxel {
        /// East index.
        i: i64,
        /// North index.
        j: i64,
        /// Layer.
        k: i64,
    },
    /// The column containing a WGS84 point, at a layer (needs a map with a place on Earth).
    LatLon {
        /// Latitude, degrees north.
        lat_deg: f64,
        /// Longitude, degrees east.
        lon_deg: f64,
        /// Layer index k (0 = the lowest layer).
        layer: i64,
    },
}

/// Why a place could not be read (`--from` / `--to` text).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlaceError {
    /// Neither two numbers nor three integers.
    #[error("{0:?}: give a voxel as three integers I,J,K (e.g. 12,30,0) or a place on Earth as LAT,LON in degrees (e.g. 60.53,26.95)")]
    Form(String),
    /// A latitude or longitude out of range.
    #[error(
        "{text:?}: latitude must be in [-90, 90] and longitude in [-180, 180] (degrees, LAT,LON)"
    )]
    Range {
        /// The text.
        text: String,
    },
    /// A layer given for a voxel, which has its own.
    #[error("a layer applies to a LAT,LON place; the voxel {0} gives its own layer K")]
    LayerOnVoxel(Place),
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Place::Voxel { i, j, k } => write!(f, "{i},{j},{k}"),
            Place::LatLon {
                lat_deg, lon_deg, ..
            } => write!(f, "{lat_deg},{lon_deg}"),
        }
    }
}

/// `I,J,K` (three integers: a voxel) or `LAT,LON` (two numbers, degrees: the column containing
/// that point, layer 0). Anything else, a voxel index with a decimal point among them, is an
/// error naming both forms.
impl std::str::FromStr for Place {
    type Err = PlaceError;
    fn from_str(s: &str) -> Result<Place, PlaceError> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let form = || PlaceError::Form(s.to_string());
        match parts[..] {
            [i, j, k] => {
                let int = |p: &str| p.parse::<i64>().map_err(|_| form());
                Ok(Place::Voxel {
                    i: int(i)?,
                    j: int(j)?,
                    k: int(k)?,
                })
            }
            [lat, lon] => {
                let num = |p: &str| {
                    p.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(form)
                };
                let (lat_deg, lon_deg) = (num(lat)?, num(lon)?);
                if !((-90.0..=90.0).contains(&lat_deg) && (-180.0..=180.0).contains(&lon_deg)) {
                    return Err(PlaceError::Range {
                        text: s.to_string(),
                    });
                }
                Ok(Place::LatLon {
                    lat_deg,
                    lon_deg,
                    layer: 0,
                })
            }
            _ => Err(form()),
        }
    }
}

impl Place {
    /// The same place at layer `layer` (`--from-layer`); refused for a voxel, which has its own.
    pub fn at_layer(self, layer: i64) -> Result<Place, PlaceError> {
        match self {
            Place::LatLon {
                lat_deg, lon_deg, ..
            } => Ok(Place::LatLon {
                lat_deg,
                lon_deg,
                layer,
            }),
            v @ Place::Voxel { .. } => Err(PlaceError::LayerOnVoxel(v)),
        }
    }
}

/// How the mission is built from the path (scenario input only). `Default` is
/// [`MissionOptions::default`]'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionRequest {
    /// Waypoint simplification.
    pub simplify: SimplifyKind,
    /// For line-of-sight: the highest C_total a leg may touch (None: the highest voxel risk on
    /// the planned path).
    pub risk_tolerance: Option<f64>,
    /// For line-of-sight: how much the flown risk index may exceed the voxel path's, as a
    /// fraction (0.1 = 10 %).
    pub max_risk_increase: f64,
    /// Altitude frame.
    pub frame: AltFrame,
    /// NAV_WAYPOINT acceptance radius, metres (> 0).
    pub acceptance_radius_m: f64,
    /// How the mission ends.
    pub end: End,
    /// A DO_CHANGE_SPEED to the UAV's cruise speed after takeoff (SPEC §7, default true).
    pub change_speed: bool,
    /// Most mission items (home not counted) the vehicle can store.
    pub max_items: usize,
}

impl Default for MissionRequest {
    fn default() -> Self {
        let m = MissionOptions::default();
        let (risk_tolerance, max_risk_increase) = match m.simplify {
            Simplify::LineOfSight {
                risk_tolerance,
                max_risk_increase,
            } => (risk_tolerance, max_risk_increase),
            _ => (None, DEFAULT_MAX_RISK_INCREASE),
        };
        MissionRequest {
            simplify: SimplifyKind::of(m.simplify),
            risk_tolerance,
            max_risk_increase,
            frame: m.frame,
            acceptance_radius_m: m.acceptance_radius_m,
            end: m.end,
            change_speed: m.change_speed,
            max_items: m.max_items,
        }
    }
}

impl MissionRequest {
    /// The mission builder's options for a UAV at `cruise_speed_mps`. Options this request does
    /// not name keep [`MissionOptions::default`].
    // `..default()` is there for the options a later field adds: they keep their default.
    #[allow(clippy::needless_update)]
    pub fn options(&self, cruise_speed_mps: f64) -> MissionOptions {
        MissionOptions {
            frame: self.frame,
            acceptance_radius_m: self.acceptance_radius_m,
            end: self.end,
            change_speed: self.change_speed,
            simplify: match self.simplify {
                SimplifyKind::None => Simplify::None,
                SimplifyKind::Collinear => Simplify::Collinear,
                SimplifyKind::LineOfSight => Simplify::LineOfSight {
                    risk_tolerance: self.risk_tolerance,
                    max_risk_increase: self.max_risk_increase,
                },
            },
            cruise_speed_mps,
            max_items: self.max_items,
            ..MissionOptions::default()
        }
    }
}

/// Which files [`super::plan`] renders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FileSet {
    /// The mission files (`.plan`, `.waypoints`, `.geojson`), the pictures and `path.json`.
    pub mission: bool,
    /// The risk-map files with the flown path drawn on the pictures (a batch writes the map once
    /// instead, [`super::MapContext::risk_map_files`]).
    pub risk_map: bool,
}

impl FileSet {
    /// No files: plan, build and check the mission only.
    pub const NONE: FileSet = FileSet {
        mission: false,
        risk_map: false,
    };
    /// Everything `plan --out` writes.
    pub const ALL: FileSet = FileSet {
        mission: true,
        risk_map: true,
    };
}

/// One flight. `Default` plans the map's default route with the default planner and mission.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// Start (None: the map's default route start).
    pub from: Option<Place>,
    /// Goal (None: the map's default route goal).
    pub to: Option<Place>,
    /// Planner.
    pub planner: PlannerKind,
    /// Seed of the stochastic planners.
    pub seed: u64,
    /// What the path minimises.
    pub objective: ObjectiveKind,
    /// Tie rule of the distance objective.
    pub tie: Tie,
    /// Move set (SPEC §1): `Safe` never passes an obstacle's edge or corner.
    pub moves: Moves,
    /// λ: cost added per metre flown (≥ 0), for vertex and exposure.
    pub distance_weight_per_m: f64,
    /// Plan on these risk categories only, their weights renormalised (None: all).
    pub risks: Option<Vec<RiskCategory>>,
    /// How the mission is built.
    pub mission: MissionRequest,
    /// Move a start (or, ending with a landing, a goal) whose column is not free down to the
    /// ground to the nearest free column within this many metres (None: refuse instead).
    pub snap_m: Option<f64>,
    /// Base name of the mission files (None: the map's name).
    pub name: Option<String>,
    /// Which files to render.
    pub files: FileSet,
    /// Keep a mission whose estimated flight time exceeds the UAV's endurance less its reserve
    /// (refused otherwise, [`super::PipelineError::Endurance`]).
    pub allow_beyond_endurance: bool,
}

impl Default for PlanRequest {
    fn default() -> Self {
        PlanRequest {
            from: None,
            to: None,
            planner: PlannerKind::default(),
            seed: DEFAULT_SEED,
            objective: ObjectiveKind::default(),
            tie: Tie::default(),
            moves: Moves::default(),
            distance_weight_per_m: 0.0,
            risks: None,
            mission: MissionRequest::default(),
            snap_m: None,
            name: None,
            files: FileSet::NONE,
            allow_beyond_endurance: false,
        }
    }
}

impl PlanRequest {
    /// Check the values that do not depend on the map (so a caller can refuse a request before
    /// loading anything). [`super::plan`] checks them again.
    pub fn check(&self) -> Result<(), PipelineError> {
        let dw = self.distance_weight_per_m;
        if !(dw.is_finite() && dw >= 0.0) {
            return Err(PipelineError::DistanceWeight(dw));
        }
        let r = self.mission.acceptance_radius_m;
        if !(r.is_finite() && r > 0.0) {
            return Err(PipelineError::AcceptanceRadius(r));
        }
        if let Some(m) = self.snap_m {
            if !(m.is_finite() && m >= 0.0) {
                return Err(PipelineError::SnapRadius(m));
            }
        }
        let m = &self.mission;
        if m.max_items < MIN_ITEMS {
            return Err(PipelineError::MaxItems(m.max_items));
        }
        if let Some(t) = m.risk_tolerance {
            if !(t.is_finite() && t >= 0.0) {
                return Err(PipelineError::RiskTolerance(t));
            }
        }
        if !(m.max_risk_increase.is_finite() && m.max_risk_increase >= 0.0) {
            return Err(PipelineError::MaxRiskIncrease(m.max_risk_increase));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_are_voxels_or_coordinates() {
        let p = |s: &str| s.parse::<Place>();
        assert_eq!(p("12,30,0"), Ok(Place::Voxel { i: 12, j: 30, k: 0 }));
        assert_eq!(p(" -1, 2 ,3"), Ok(Place::Voxel { i: -1, j: 2, k: 3 }));
        assert_eq!(
            p("60.53,26.95"),
            Ok(Place::LatLon {
                lat_deg: 60.53,
                lon_deg: 26.95,
                layer: 0
            })
        );
        assert_eq!(
            p("1,2"),
            Ok(Place::LatLon {
                lat_deg: 1.0,
                lon_deg: 2.0,
                layer: 0
            }),
            "two numbers are always a place on Earth"
        );
        for bad in [
            "1.5,2,3", "1,2,3,4", "60.5", "", "a,b", "1,2,x", "nan,3", "inf,1",
        ] {
            let e = p(bad).unwrap_err();
            assert!(matches!(e, PlaceError::Form(_)), "{bad}: {e}");
            let m = e.to_string();
            assert!(m.contains("I,J,K") && m.contains("LAT,LON"), "{m}");
        }
        assert!(matches!(p("91,0"), Err(PlaceError::Range { .. })));
        assert!(matches!(p("0,-180.5"), Err(PlaceError::Range { .. })));
        assert_eq!(p("60.53,26.95").unwrap().to_string(), "60.53,26.95");
        assert_eq!(p("1,2,3").unwrap().to_string(), "1,2,3");
    }

    #[test]
    fn only_coordinates_take_a_layer() {
        let ll: Place = "60.5,26.9".parse().unwrap();
        assert_eq!(
            ll.at_layer(3),
            Ok(Place::LatLon {
                lat_deg: 60.5,
                lon_deg: 26.9,
                layer: 3
            })
        );
        let v: Place = "1,2,3".parse().unwrap();
        assert_eq!(
            v.at_layer(3).unwrap_err().to_string(),
            "a layer applies to a LAT,LON place; the voxel 1,2,3 gives its own layer K"
        );
    }

    #[test]
    fn a_snap_radius_is_metres_at_least_zero() {
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let r = PlanRequest {
                snap_m: Some(bad),
                ..PlanRequest::default()
            };
            assert!(matches!(r.check(), Err(PipelineError::SnapRadius(_))));
        }
        let r = PlanRequest {
            snap_m: Some(0.0),
            ..PlanRequest::default()
        };
        assert!(r.check().is_ok());
    }
}
