//! What a report reads from a plan folder, through [`PlanSource`] (a folder on disk or the
//! in-memory outputs of `plan --out` before they are committed), each file parsed into a typed
//! value and checked against the others (grid shape, waypoint counts).
//!
//! Files read: `path.json`, `risk.json`, `city.geojson`, `NAME.plan` (NAME from `path.json`),
//! `risk.npy`, `risk_fatality.npy`, `risk_property.npy`, `risk_noise.npy`. The obstacle mask is
//! `risk.npy`'s non-finite voxels (risk.json: "+inf at obstacles"), the same mask `plan` wrote to
//! `obstacles.npy`.

use super::ReportError;
use crate::city::geojson_in::{load_geojson_with, GeoJsonOptions};
use crate::city::CityParts;
use crate::export::path_json::{FlightTimeJson, PlaceJson};
use crate::export::plan_file::read_plan;
use crate::geo::{GeoFrame, LatLonAlt};
use crate::grid::{GridSpec, Voxel};
use crate::metrics::PathMetrics;
use crate::mission::Mission;
use crate::risk::map::Weights;
use serde::Deserialize;
use std::borrow::Cow;
use std::collections::BTreeMap;

/// The files of a plan folder, by name.
pub trait PlanSource {
    /// The bytes of the file `name` (no folders), `Ok(None)` when it is not there.
    fn read(&self, name: &str) -> std::io::Result<Option<Cow<'_, [u8]>>>;

    /// The f64 array of the `.npy` file `name` as (shape, values), when the source holds it
    /// unencoded (the outputs of `plan --out`, borrowed from the map): the report then reads
    /// the values as they are instead of decoding [`PlanSource::read`]'s bytes, which are the
    /// same values encoded. None (the default): read and decode the bytes.
    fn f64_array(&self, _name: &str) -> Option<([usize; 3], &[f64])> {
        None
    }
}

impl PlanSource for BTreeMap<String, Vec<u8>> {
    fn read(&self, name: &str) -> std::io::Result<Option<Cow<'_, [u8]>>> {
        Ok(self.get(name).map(|b| Cow::Borrowed(b.as_slice())))
    }
}

/// The parts of `path.json` the report shows.
#[derive(Debug, Clone, Deserialize)]
pub struct PathJson {
    /// Base name of the mission files.
    pub name: String,
    /// Planner name.
    pub planner: String,
    /// Objective name.
    pub objective: String,
    /// Distance weight λ.
    #[serde(default)]
    pub distance_weight_per_m: f64,
    /// Voxel path.
    pub path: Vec<[usize; 3]>,
    /// Objective cost.
    pub cost: f64,
    /// Whether the planner proved the path optimal.
    pub optimal: bool,
    /// Voxels expanded.
    pub expanded: u64,
    /// Planning time.
    pub plan_seconds: f64,
    /// Metrics of the voxel path.
    pub metrics: PathMetrics,
    /// Flown waypoints (voxels), one per NAV_WAYPOINT.
    pub waypoints: Option<Vec<[usize; 3]>>,
    /// Risk index of the flown legs.
    pub flown_risk_index: Option<f64>,
    /// The autopilot model's flight-time estimate (`crate::flight`), when path.json has one.
    #[serde(default)]
    pub flight_time: Option<FlightTimeJson>,
    /// Where the start is on Earth, the point asked for and any snap (null without a place).
    #[serde(default)]
    pub start_place: Option<PlaceJson>,
    /// The same for the goal.
    #[serde(default)]
    pub goal_place: Option<PlaceJson>,
}

/// `risk.json`'s origin.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct Origin {
    /// Latitude of the grid's south-west corner.
    pub lat_deg: f64,
    /// Longitude.
    pub lon_deg: f64,
    /// Ground altitude there, AMSL.
    pub ground_alt_m_amsl: f64,
}

/// The UAV of `risk.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct Uav {
    /// Model name.
    pub name: String,
    /// Cruise speed.
    pub cruise_speed_mps: f64,
}

/// What `risk.json` says about the city.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct CitySummary {
    /// Whether the city had a terrain raster (not part of the plan folder).
    pub terrain: bool,
}

/// The parts of `risk.json` the report uses.
#[derive(Debug, Clone, Deserialize)]
pub struct RiskJson {
    /// Scenario name.
    pub scenario: String,
    /// Where the scenario came from.
    #[serde(default)]
    pub scenario_source: Option<String>,
    /// Scenario description.
    #[serde(default)]
    pub description: Option<String>,
    /// Grid origin.
    pub origin: Origin,
    /// Cell size.
    pub l_xy_m: f64,
    /// Layer height.
    pub l_z_m: f64,
    /// Columns east.
    pub nx: usize,
    /// Columns north.
    pub ny: usize,
    /// Layers.
    pub nz: usize,
    /// Ceiling above ground.
    pub ceiling_m: f64,
    /// Category weights α.
    pub weights: Weights,
    /// The UAV.
    pub uav: Uav,
    /// City facts.
    pub city: CitySummary,
}

impl RiskJson {
    /// The grid.
    pub fn grid(&self) -> GridSpec {
        GridSpec {
            nx: self.nx,
            ny: self.ny,
            nz: self.nz,
            l_xy_m: self.l_xy_m,
            l_z_m: self.l_z_m,
        }
    }

    /// The ENU frame at the grid's south-west corner.
    pub fn frame(&self) -> GeoFrame {
        GeoFrame::new(LatLonAlt {
            lat_deg: self.origin.lat_deg,
            lon_deg: self.origin.lon_deg,
            alt_m: self.origin.ground_alt_m_amsl,
        })
    }
}

/// The voxel arrays, shape (nz, ny, nx) in C order: decoded from the files, or borrowed from
/// a source that holds them ([`PlanSource::f64_array`]).
#[derive(Debug, Clone)]
pub struct Arrays<'a> {
    /// C_total, +inf at obstacles.
    pub total: Cow<'a, [f64]>,
    /// C_r_f, expected fatalities per flight hour.
    pub fatality: Cow<'a, [f64]>,
    /// C_r_pd.
    pub property: Cow<'a, [f64]>,
    /// C_r_n.
    pub noise: Cow<'a, [f64]>,
    /// Obstacle voxels (non-finite C_total).
    pub obstacle: Vec<bool>,
}

/// Everything read from a plan folder.
#[derive(Debug, Clone)]
pub struct PlanFolder<'a> {
    /// `path.json`.
    pub path: PathJson,
    /// `risk.json`.
    pub risk: RiskJson,
    /// `NAME.plan`.
    pub mission: Mission,
    /// `city.geojson`, in local metres.
    pub city: CityParts,
    /// The `.npy` arrays.
    pub arrays: Arrays<'a>,
}

/// Names of the `.npy` files, in the order of [`Arrays`]' fields.
pub const ARRAY_FILES: [&str; 4] = [
    "risk.npy",
    "risk_fatality.npy",
    "risk_property.npy",
    "risk_noise.npy",
];

fn need<'a>(src: &'a dyn PlanSource, name: &str) -> Result<Cow<'a, [u8]>, ReportError> {
    src.read(name)
        .map_err(|source| ReportError::Read {
            file: name.to_string(),
            source,
        })?
        .ok_or_else(|| ReportError::Missing(name.to_string()))
}

fn json<T: serde::de::DeserializeOwned>(
    src: &dyn PlanSource,
    name: &str,
) -> Result<T, ReportError> {
    serde_json::from_slice(&need(src, name)?).map_err(|source| ReportError::Json {
        file: name.to_string(),
        source,
    })
}

fn text(src: &dyn PlanSource, name: &str) -> Result<String, ReportError> {
    String::from_utf8(need(src, name)?.into_owned())
        .map_err(|_| ReportError::NotUtf8(name.to_string()))
}

fn bad(file: &str, problem: String) -> ReportError {
    ReportError::Inconsistent {
        file: file.to_string(),
        problem,
    }
}

fn check_voxels(file: &str, what: &str, g: &GridSpec, v: &[[usize; 3]]) -> Result<(), ReportError> {
    if let Some(p) = v
        .iter()
        .find(|p| p[0] >= g.nx || p[1] >= g.ny || p[2] >= g.nz)
    {
        return Err(bad(
            file,
            format!(
                "{what} voxel {} is outside the {}×{}×{} grid of risk.json",
                Voxel::new(p[0], p[1], p[2]),
                g.nx,
                g.ny,
                g.nz
            ),
        ));
    }
    Ok(())
}

/// Read and cross-check a plan folder. A folder written by `plan --cost-grid` (no `risk.json`:
/// a raw cost grid has no place on the Earth, hence no basemap and no mission) is refused with
/// [`ReportError::NoGeography`].
pub fn read_folder(src: &dyn PlanSource) -> Result<PlanFolder<'_>, ReportError> {
    let path: PathJson = json(src, "path.json")?;
    if src
        .read("risk.json")
        .map_err(|source| ReportError::Read {
            file: "risk.json".into(),
            source,
        })?
        .is_none()
    {
        return Err(ReportError::NoGeography);
    }
    let risk: RiskJson = json(src, "risk.json")?;
    let g = risk.grid();
    let sane = |v: f64| v.is_finite() && v > 0.0;
    if g.nx == 0 || g.ny == 0 || g.nz == 0 || !sane(g.l_xy_m) || !sane(g.l_z_m) {
        return Err(bad(
            "risk.json",
            format!(
                "grid {}×{}×{} with cells of {} m × {} m: every size must be positive",
                g.nx, g.ny, g.nz, g.l_xy_m, g.l_z_m
            ),
        ));
    }
    if !sane(risk.ceiling_m) || !sane(risk.uav.cruise_speed_mps) {
        return Err(bad(
            "risk.json",
            format!(
                "ceiling {} m, cruise speed {} m/s: both must be positive",
                risk.ceiling_m, risk.uav.cruise_speed_mps
            ),
        ));
    }
    check_voxels("path.json", "path", &g, &path.path)?;
    let wps = path.waypoints.clone().unwrap_or_default();
    check_voxels("path.json", "waypoint", &g, &wps)?;
    let plan_name = format!("{}.plan", path.name);
    let mission = read_plan(&text(src, &plan_name)?).map_err(|source| ReportError::Plan {
        file: plan_name.clone(),
        source: Box::new(source),
    })?;
    let nav = mission
        .items
        .iter()
        .filter(|i| i.command == crate::mission::cmd::NAV_WAYPOINT)
        .count();
    if nav != wps.len() || wps.is_empty() {
        return Err(bad(
            &plan_name,
            format!(
                "{nav} NAV_WAYPOINT items, but path.json lists {} waypoints",
                wps.len()
            ),
        ));
    }
    let city = load_geojson_with(
        &text(src, "city.geojson")?,
        &risk.frame(),
        &GeoJsonOptions {
            // city.geojson gives every building its height; 0 m only for hand-edited files.
            default_building_height_m: 0.0,
            district_defaults: None,
        },
        "city.geojson",
    )
    .map_err(|e| ReportError::City(Box::new(e)))?;
    let mut arrays = Vec::with_capacity(4);
    for name in ARRAY_FILES {
        let (shape, values) = match src.f64_array(name) {
            Some((shape, values)) => (shape, Cow::Borrowed(values)),
            None => {
                let (shape, values) =
                    crate::npy::decode_cost_grid(&need(src, name)?).map_err(|source| {
                        ReportError::Npy {
                            file: name.to_string(),
                            source: Box::new(source),
                        }
                    })?;
                (shape, Cow::Owned(values))
            }
        };
        if shape != [g.nz, g.ny, g.nx] {
            return Err(bad(
                name,
                format!(
                    "shape {shape:?}, but risk.json's grid is (nz, ny, nx) = ({}, {}, {})",
                    g.nz, g.ny, g.nx
                ),
            ));
        }
        arrays.push(values);
    }
    let mut it = arrays.into_iter();
    let total = it.next().expect("four arrays");
    let obstacle = total.iter().map(|v| !v.is_finite()).collect();
    let arrays = Arrays {
        total,
        fatality: it.next().expect("four arrays"),
        property: it.next().expect("four arrays"),
        noise: it.next().expect("four arrays"),
        obstacle,
    };
    Ok(PlanFolder {
        path,
        risk,
        mission,
        city,
        arrays,
    })
}
