//! Scenario files (`missions/*.toml`): parsing and validation into typed values.
//!
//! Unknown keys and out-of-range values are errors that name the key and the allowed range.
//! No file I/O here: the caller passes the text (and resolves the file paths it names).

use crate::city::population::PopulationUnit;
use crate::city::synthetic::SyntheticParams;
use crate::city::DefaultDensities;
use crate::geo::LatLonAlt;
use crate::grid::{GridError, GridSpec, Voxel, MAX_CEILING_M};
use crate::risk::build::RiskParams;
use crate::risk::model::UavProfile;
use crate::risk::Weights;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// The embedded default scenario (the paper's §5.1 case).
pub const DEFAULT_SCENARIO: &str = include_str!("../missions/paper-6km.toml");
/// Its name, for messages.
pub const DEFAULT_SCENARIO_NAME: &str = "missions/paper-6km.toml (embedded)";
/// The profile table.
pub const UAV_PROFILES: &str = include_str!("../missions/uav_profiles.toml");

/// A scenario error: always names the source and the key.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// TOML syntax or schema error (unknown key, wrong type).
    #[error("{source_name}: {message}")]
    Parse {
        /// File name.
        source_name: String,
        /// Parser message (one line).
        message: String,
    },
    /// A value out of range.
    #[error("{source_name}: {message}")]
    Invalid {
        /// File name.
        source_name: String,
        /// What is wrong, naming the key.
        message: String,
    },
    /// The grid is not valid. (The grid error is part of the message, not a `source`: a
    /// source would be printed twice by `{:#}` chains.)
    #[error("{source_name}: [grid]: {error}")]
    Grid {
        /// File name.
        source_name: String,
        /// Grid error.
        error: GridError,
    },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: String,
    grid: RawGrid,
    #[serde(default)]
    uav: RawUav,
    #[serde(default)]
    risk: RawRisk,
    route: RawRoute,
    city: RawCity,
    #[serde(default)]
    limits: RawLimits,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOrigin {
    lat: f64,
    lon: f64,
    #[serde(default)]
    alt_m: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    origin: RawOrigin,
    x_m: f64,
    y_m: f64,
    l_xy_m: f64,
    l_z_m: f64,
    #[serde(default = "default_ceiling")]
    ceiling_m: f64,
}

fn default_ceiling() -> f64 {
    MAX_CEILING_M
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawUav {
    profile: Option<String>,
    name: Option<String>,
    mass_kg: Option<f64>,
    p_crash_per_h: Option<f64>,
    impact_area_m2: Option<f64>,
    drag_coefficient: Option<f64>,
    cruise_speed_mps: Option<f64>,
    endurance_s: Option<f64>,
    reserve: Option<f64>,
    flight_time_autopilot: Option<crate::flight::Autopilot>,
    /// `[uav.nav.ardupilot]` / `[uav.nav.px4]`: overrides key by key over the profile's.
    nav: Option<toml::Table>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawRisk {
    weights: Weights,
    property_radius_m: f64,
    road_buffer_m: f64,
    vertical_clearance_m: f64,
}

impl Default for RawRisk {
    fn default() -> Self {
        let p = RiskParams::default();
        RawRisk {
            weights: p.weights,
            property_radius_m: p.property_radius_m,
            road_buffer_m: p.road_buffer_m,
            vertical_clearance_m: p.vertical_clearance_m,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRoute {
    from: RawEndpoint,
    to: RawEndpoint,
}

/// A route endpoint as written: a voxel, or a lat/lon with a layer.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawEndpoint {
    /// `[i, j, k]`.
    pub voxel: Option<[i64; 3]>,
    /// Latitude, degrees.
    pub lat: Option<f64>,
    /// Longitude, degrees.
    pub lon: Option<f64>,
    /// Layer index k (default 0) with lat/lon.
    pub layer: Option<i64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCity {
    source: String,
    synthetic: Option<SyntheticParams>,
    files: Option<CityFiles>,
    defaults: Option<RawDefaults>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDefaults {
    population_density: f64,
    traffic_density: f64,
    #[serde(default = "half")]
    sheltering: f64,
}

fn half() -> f64 {
    0.5
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawLimits {
    memory_budget_mib: u64,
}

impl Default for RawLimits {
    fn default() -> Self {
        RawLimits {
            memory_budget_mib: default_memory_budget_mib(),
        }
    }
}

/// Budget when the machine's memory cannot be read (not Linux, or no `/proc/meminfo`).
pub const FALLBACK_MEMORY_BUDGET_MIB: u64 = 8 * 1024;

/// The default memory budget: half of the machine's physical memory (`MemTotal` in
/// `/proc/meminfo`), so that a grid the machine cannot hold is refused up front with the bytes it
/// needs instead of being swapped or killed; [`FALLBACK_MEMORY_BUDGET_MIB`] where it cannot be
/// read. Half, not all: the risk map, the planner and the outputs are estimated together at 64
/// bytes per voxel, and the rest of the machine keeps running. `MemTotal` rather than
/// `MemAvailable` so that the same scenario is accepted or refused the same way on one machine
/// whatever else is running. Read once per process.
pub fn default_memory_budget_mib() -> u64 {
    static BUDGET: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *BUDGET.get_or_init(|| {
        std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|text| budget_from_meminfo(&text))
            .unwrap_or(FALLBACK_MEMORY_BUDGET_MIB)
    })
}

/// Half of `MemTotal` (kB) from a `/proc/meminfo` text, in MiB, at least 256 MiB.
fn budget_from_meminfo(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let mut parts = line.split_whitespace().skip(1);
    let kib: u64 = parts.next()?.parse().ok()?;
    if parts.next() != Some("kB") {
        return None;
    }
    Some((kib / 1024 / 2).max(256))
}

/// City input files (paths as written, relative to the scenario file's folder).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CityFiles {
    /// GeoJSON FeatureCollections (buildings, amenities, districts, roads, no-fly zones).
    #[serde(default)]
    pub geojson: Vec<String>,
    /// An OpenStreetMap `.osm.pbf` extract.
    pub osm_pbf: Option<String>,
    /// Extra GeoJSON files holding only no-fly zones.
    #[serde(default)]
    pub no_fly: Vec<String>,
    /// Terrain raster (`.asc` or GeoTIFF, EPSG:4326).
    pub terrain: Option<String>,
    /// Population raster (single-band GeoTIFF or `.asc`, EPSG:4326) replacing the district and
    /// default population densities where it has data; needs `population_unit`.
    pub population: Option<String>,
    /// What the population raster's values count: people per km² or per raster cell.
    pub population_unit: Option<PopulationUnit>,
    /// Height of buildings without a height tag, metres (default
    /// [`DEFAULT_BUILDING_HEIGHT_M`]).
    #[serde(default = "default_building_height_m")]
    pub default_building_height_m: f64,
}

/// Height of buildings without a height tag when the scenario does not say, metres.
pub const DEFAULT_BUILDING_HEIGHT_M: f64 = 10.0;

fn default_building_height_m() -> f64 {
    DEFAULT_BUILDING_HEIGHT_M
}

/// Where the city comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum CitySource {
    /// The seeded synthetic generator.
    Synthetic(SyntheticParams),
    /// Files.
    Files(CityFiles),
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Grid origin (south-west corner, ground altitude AMSL).
    pub origin: LatLonAlt,
    /// Grid shape.
    pub grid: GridSpec,
    /// Ceiling above ground, metres.
    pub ceiling_m: f64,
    /// Risk parameters (UAV profile, weights, radii).
    pub risk: RiskParams,
    /// Start endpoint as written.
    pub from: RawEndpoint,
    /// Goal endpoint as written.
    pub to: RawEndpoint,
    /// City source.
    pub city: CitySource,
    /// Densities outside districts.
    pub defaults: DefaultDensities,
    /// Memory budget, MiB.
    pub memory_budget_mib: u64,
}

fn finite_in(key: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), String> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(format!("{key} = {v}: must be in {l}{lo}, {hi}]"))
    }
}

/// Load the profile table.
pub fn uav_profiles() -> BTreeMap<String, UavProfile> {
    toml::from_str(UAV_PROFILES).expect("embedded uav_profiles.toml is valid")
}

impl Scenario {
    /// Parse and validate scenario text. `source_name` is used in messages.
    pub fn parse(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
        Self::parse_with_budget(text, source_name, None)
    }

    /// [`Scenario::parse`] with a memory budget (MiB) that, when given (`--memory-budget-mib`),
    /// replaces the file's `[limits] memory_budget_mib`.
    pub fn parse_with_budget(
        text: &str,
        source_name: &str,
        memory_budget_mib: Option<u64>,
    ) -> Result<Scenario, ScenarioError> {
        let mut raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            source_name: source_name.to_string(),
            message: one_line_toml_error(&e),
        })?;
        if let Some(b) = memory_budget_mib {
            raw.limits.memory_budget_mib = b;
        }
        let invalid = |message: String| ScenarioError::Invalid {
            source_name: source_name.to_string(),
            message,
        };
        let g = &raw.grid;
        finite_in("grid.origin.lat", g.origin.lat, -89.0, 89.0, false).map_err(invalid)?;
        finite_in("grid.origin.lon", g.origin.lon, -180.0, 180.0, false).map_err(invalid)?;
        finite_in("grid.origin.alt_m", g.origin.alt_m, -500.0, 9000.0, false).map_err(invalid)?;
        if !g.ceiling_m.is_nan() && g.ceiling_m > MAX_CEILING_M {
            return Err(invalid(format!(
                "grid.ceiling_m = {}: must be in (0, 120] (120 m above ground is the legal maximum; a scenario may set it lower, never higher)",
                g.ceiling_m
            )));
        }
        let grid = GridSpec::from_extent(
            g.x_m,
            g.y_m,
            g.l_xy_m,
            g.l_z_m,
            g.ceiling_m,
            raw.limits.memory_budget_mib,
        )
        .map_err(|error| ScenarioError::Grid {
            source_name: source_name.to_string(),
            error,
        })?;

        // UAV profile: table entry + overrides.
        let profiles = uav_profiles();
        let pname = raw.uav.profile.clone().unwrap_or_else(|| "phantom4".into());
        let mut uav = profiles.get(&pname).cloned().ok_or_else(|| {
            invalid(format!(
                "uav.profile = {pname:?}: unknown profile (known: {})",
                profiles.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })?;
        let u = &raw.uav;
        if let Some(n) = &u.name {
            uav.name = n.clone();
        }
        for (key, slot, v, lo, hi) in [
            ("uav.mass_kg", &mut uav.mass_kg, u.mass_kg, 0.0, 25.0),
            (
                "uav.p_crash_per_h",
                &mut uav.p_crash_per_h,
                u.p_crash_per_h,
                0.0,
                1.0,
            ),
            (
                "uav.impact_area_m2",
                &mut uav.impact_area_m2,
                u.impact_area_m2,
                0.0,
                10.0,
            ),
            (
                "uav.drag_coefficient",
                &mut uav.drag_coefficient,
                u.drag_coefficient,
                0.0,
                5.0,
            ),
            (
                "uav.cruise_speed_mps",
                &mut uav.cruise_speed_mps,
                u.cruise_speed_mps,
                0.0,
                100.0,
            ),
        ] {
            if let Some(v) = v {
                finite_in(key, v, lo, hi, true).map_err(invalid)?;
                *slot = v;
            }
        }
        apply_flight_overrides(&mut uav, u).map_err(invalid)?;

        let r = &raw.risk;
        r.weights
            .validate()
            .map_err(|m| invalid(format!("risk.weights: {m}")))?;
        finite_in(
            "risk.property_radius_m",
            r.property_radius_m,
            0.0,
            10_000.0,
            true,
        )
        .map_err(invalid)?;
        finite_in("risk.road_buffer_m", r.road_buffer_m, 0.0, 1_000.0, false).map_err(invalid)?;
        finite_in(
            "risk.vertical_clearance_m",
            r.vertical_clearance_m,
            0.0,
            100.0,
            false,
        )
        .map_err(invalid)?;
        let risk = RiskParams {
            uav,
            weights: r.weights,
            property_radius_m: r.property_radius_m,
            road_buffer_m: r.road_buffer_m,
            vertical_clearance_m: r.vertical_clearance_m,
            ..RiskParams::default()
        };

        let city = match raw.city.source.as_str() {
            "synthetic" => {
                if raw.city.files.is_some() {
                    return Err(invalid("city.files is set but city.source = \"synthetic\" (use source = \"files\")".into()));
                }
                let p = raw.city.synthetic.clone().unwrap_or_default();
                p.validate().map_err(|e| invalid(e.to_string()))?;
                CitySource::Synthetic(p)
            }
            "files" => {
                let f = raw.city.files.clone().ok_or_else(|| {
                    invalid("city.source = \"files\" needs a [city.files] section".into())
                })?;
                if f.geojson.is_empty() && f.osm_pbf.is_none() {
                    return Err(invalid(
                        "city.files: give at least one of geojson = [..] or osm_pbf".into(),
                    ));
                }
                match (&f.population, f.population_unit) {
                    (Some(_), None) => return Err(invalid(
                        "city.files.population needs population_unit = \"per_km2\" (people per km², e.g. a WorldPop density grid) or \"per_cell\" (people per raster cell, e.g. WorldPop ppp or GHSL GHS-POP)".into(),
                    )),
                    (None, Some(_)) => {
                        return Err(invalid(
                            "city.files.population_unit is set but there is no population raster (population = \"pop.tif\")".into(),
                        ))
                    }
                    _ => {}
                }
                finite_in(
                    "city.files.default_building_height_m",
                    f.default_building_height_m,
                    0.0,
                    1000.0,
                    true,
                )
                .map_err(invalid)?;
                CitySource::Files(f)
            }
            other => {
                return Err(invalid(format!(
                    "city.source = {other:?}: must be \"synthetic\" or \"files\""
                )))
            }
        };
        let defaults = match (&raw.city.defaults, &city) {
            (Some(d), _) => {
                finite_in("city.defaults.population_density", d.population_density, 0.0, 1e6, false).map_err(invalid)?;
                finite_in("city.defaults.traffic_density", d.traffic_density, 0.0, 1e6, false).map_err(invalid)?;
                finite_in("city.defaults.sheltering", d.sheltering, 0.0, 1.0, true).map_err(invalid)?;
                DefaultDensities {
                    population_density_per_km2: d.population_density,
                    traffic_density_per_km2: d.traffic_density,
                    sheltering: d.sheltering,
                }
            }
            (None, CitySource::Synthetic(p)) => DefaultDensities {
                population_density_per_km2: p.east_population_density.min(p.west_population_density),
                traffic_density_per_km2: p.traffic_density,
                sheltering: p.sheltering,
            },
            (None, CitySource::Files(_)) => {
                return Err(invalid(
                    "city.defaults is required with file input (population_density, traffic_density per km², sheltering) for cells outside every district".into(),
                ))
            }
        };
        let s = Scenario {
            name: raw.name,
            description: raw.description,
            origin: LatLonAlt {
                lat_deg: g.origin.lat,
                lon_deg: g.origin.lon,
                alt_m: g.origin.alt_m,
            },
            grid,
            ceiling_m: g.ceiling_m,
            risk,
            from: raw.route.from,
            to: raw.route.to,
            city,
            defaults,
            memory_budget_mib: raw.limits.memory_budget_mib,
        };
        // Resolve endpoints now so that errors surface at load time.
        s.endpoint("route.from", &s.from).map_err(invalid)?;
        s.endpoint("route.to", &s.to).map_err(invalid)?;
        Ok(s)
    }

    /// The embedded default scenario.
    pub fn default_paper() -> Scenario {
        Scenario::parse(DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME)
            .expect("embedded scenario is valid")
    }

    /// Resolve an endpoint to a voxel (lat/lon → the column containing it, through the WGS84
    /// frame). The error names the key.
    pub fn endpoint(&self, key: &str, e: &RawEndpoint) -> Result<Voxel, String> {
        let g = &self.grid;
        let check = |i: i64, j: i64, k: i64| -> Result<Voxel, String> {
            if g.contains(i, j, k) {
                Ok(Voxel::new(i as usize, j as usize, k as usize))
            } else {
                Err(format!(
                    "{key}: voxel ({i}, {j}, {k}) is outside the grid (0..{}, 0..{}, 0..{})",
                    g.nx, g.ny, g.nz
                ))
            }
        };
        match (e.voxel, e.lat, e.lon) {
            (Some([i, j, k]), None, None) if e.layer.is_none() => check(i, j, k),
            (None, Some(lat), Some(lon)) => {
                finite_in(&format!("{key}.lat"), lat, -90.0, 90.0, false)?;
                finite_in(&format!("{key}.lon"), lon, -180.0, 180.0, false)?;
                let frame = crate::geo::GeoFrame::new(self.origin);
                let (x, y) = frame.lonlat_to_local(lon, lat);
                let (i, j) = crate::airspace::column_at(g, x, y).map_err(|by| {
                    format!(
                        "{key}: lat {lat}, lon {lon} is {by} of the grid (the grid spans {} × {} m east and north of the origin)",
                        g.x_m(),
                        g.y_m()
                    )
                })?;
                check(i as i64, j as i64, e.layer.unwrap_or(0))
            }
            _ => Err(format!("{key}: give either voxel = [i, j, k] or lat = …, lon = … (and optionally layer = k)")),
        }
    }

    /// Start and goal voxels.
    pub fn route(&self) -> (Voxel, Voxel) {
        (
            self.endpoint("route.from", &self.from).expect("validated"),
            self.endpoint("route.to", &self.to).expect("validated"),
        )
    }
}

/// The flight-time keys of `[uav]`: endurance, reserve, autopilot and the `[uav.nav.*]`
/// parameter tables (merged key by key over the profile's), each validated against its range.
fn apply_flight_overrides(uav: &mut UavProfile, u: &RawUav) -> Result<(), String> {
    if let Some(v) = u.endurance_s {
        // Up to ten hours: beyond any battery multirotor.
        finite_in("uav.endurance_s", v, 0.0, 36_000.0, true)?;
        uav.endurance_s = v;
    }
    if let Some(v) = u.reserve {
        if !(v.is_finite() && (0.0..1.0).contains(&v)) {
            return Err(format!(
                "uav.reserve = {v}: must be in [0, 1) (a fraction of the endurance: 0.2 keeps 20 %)"
            ));
        }
        uav.reserve = v;
    }
    if let Some(a) = u.flight_time_autopilot {
        uav.flight_time_autopilot = a;
    }
    if let Some(over) = &u.nav {
        let mut base = toml::Table::try_from(uav.nav).map_err(|e| format!("uav.nav: {e}"))?;
        for (key, value) in over {
            match (base.get_mut(key), value) {
                (Some(toml::Value::Table(b)), toml::Value::Table(o)) => {
                    for (k, v) in o {
                        b.insert(k.clone(), v.clone());
                    }
                }
                _ => {
                    return Err(format!(
                        "uav.nav.{key}: unknown table (use [uav.nav.ardupilot] or [uav.nav.px4])"
                    ))
                }
            }
        }
        uav.nav = toml::Value::Table(base)
            .try_into()
            .map_err(|e: toml::de::Error| format!("uav.nav: {}", e.message().replace('\n', " ")))?;
    }
    uav.nav.validate().map_err(|e| format!("uav.{e}"))
}

fn one_line_toml_error(e: &toml::de::Error) -> String {
    let msg = e.message().replace('\n', " ");
    match e.span() {
        Some(span) => format!("{msg} (at byte {})", span.start),
        None => msg,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn memory_budget_is_half_of_memtotal() {
        let text =
            "MemTotal:       24579580 kB\nMemFree:         1000 kB\nMemAvailable:   20000000 kB\n";
        assert_eq!(super::budget_from_meminfo(text), Some(24579580 / 1024 / 2));
        assert_eq!(super::budget_from_meminfo("MemTotal: 100 kB\n"), Some(256));
        assert_eq!(super::budget_from_meminfo("MemFree: 5 kB\n"), None);
        assert_eq!(super::budget_from_meminfo("MemTotal: lots kB\n"), None);
        let b = super::default_memory_budget_mib();
        assert!(b >= 256, "{b}");
        #[cfg(target_os = "linux")]
        {
            let total = std::fs::read_to_string("/proc/meminfo").unwrap();
            assert_eq!(Some(b), super::budget_from_meminfo(&total));
        }
    }

    use super::*;

    #[test]
    fn default_scenario_is_the_paper_case() {
        let s = Scenario::default_paper();
        assert_eq!((s.grid.nx, s.grid.ny, s.grid.nz), (60, 60, 4));
        assert_eq!(s.route(), (Voxel::new(0, 0, 0), Voxel::new(59, 59, 3)));
        assert_eq!(s.risk.uav, UavProfile::phantom4());
    }

    fn with(replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
        let text = DEFAULT_SCENARIO.replace(replace, by);
        assert_ne!(
            text, DEFAULT_SCENARIO,
            "replacement {replace:?} did not apply"
        );
        Scenario::parse(&text, "t.toml")
    }

    #[test]
    fn errors_name_the_key() {
        let cases = [
            (
                "ceiling_m = 120.0",
                "ceiling_m = 150.0",
                "grid.ceiling_m = 150",
            ),
            ("x_m = 6000.0", "x_m = 6050.0", "not a whole multiple"),
            ("fatality = 0.5", "fatality = 0.6", "must sum to 1"),
            (
                "sheltering = 0.5",
                "sheltering = 1.5",
                "city.synthetic.sheltering",
            ),
            (
                "east_population_density = 7219.0",
                "east_population_density = -1.0",
                "east_population_density",
            ),
            ("l_xy_m = 100.0", "l_xy_m = nan", "cell size"),
            (
                "to = { voxel = [59, 59, 3] }",
                "to = { voxel = [60, 59, 3] }",
                "route.to: voxel (60, 59, 3) is outside",
            ),
            (
                "to = { voxel = [59, 59, 3] }",
                "to = { lat = 2.0, lon = 103.9 }",
                "route.to: lat 2",
            ),
            ("seed = 42", "seed = 42\nbogus = 1", "unknown field `bogus`"),
            ("l_xy_m = 100.0", "l_xy_m = 0.5", "MiB"),
            (
                "profile = \"phantom4\"",
                "profile = \"x\"",
                "unknown profile",
            ),
        ];
        for (a, b, want) in cases {
            let e = with(a, b).unwrap_err().to_string();
            assert!(e.contains(want), "{b}: {e}");
            assert!(e.starts_with("t.toml"), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    /// Regression (exit-code audit): grid errors were printed twice on the command line, once
    /// in the message and once more as its `source` in the `{:#}` chain.
    #[test]
    fn grid_errors_print_once_in_a_chain() {
        let e = with("x_m = 6000.0", "x_m = 6050.0").unwrap_err();
        let chain = format!("{:#}", anyhow::Error::new(e));
        assert_eq!(chain.matches("not a whole multiple").count(), 1, "{chain}");
    }

    #[test]
    fn flight_time_keys_override_the_profile() {
        let s = with(
            "profile = \"phantom4\"",
            "profile = \"phantom4\"\nendurance_s = 1500.0\nreserve = 0.3\nflight_time_autopilot = \"px4\"\n[uav.nav.ardupilot]\nwpnav_speed_cms = 800.0\n[uav.nav.px4]\nmpc_xy_cruise_mps = 8.0",
        )
        .unwrap();
        let u = &s.risk.uav;
        assert_eq!((u.endurance_s, u.reserve), (1500.0, 0.3));
        assert_eq!(u.flight_time_autopilot, crate::flight::Autopilot::Px4);
        assert_eq!(u.nav.ardupilot.wpnav_speed_cms, 800.0);
        // Keys not given keep the profile's (the autopilot defaults).
        assert_eq!(u.nav.ardupilot.wpnav_speed_up_cms, 250.0);
        assert_eq!(u.nav.px4.mpc_xy_cruise_mps, 8.0);
        // The Phantom 4 profile: DJI's 28 minutes, 20 % reserve, ArduPilot.
        let p = UavProfile::phantom4();
        assert_eq!((p.endurance_s, p.reserve), (1680.0, 0.2));
        assert_eq!(uav_profiles()["phantom4"], p);
    }

    #[test]
    fn flight_time_keys_are_validated() {
        let cases = [
            (
                "endurance_s = 0.0",
                "uav.endurance_s = 0: must be in (0, 36000]",
            ),
            ("reserve = 1.0", "uav.reserve = 1: must be in [0, 1)"),
            ("reserve = -0.1", "uav.reserve = -0.1"),
            ("flight_time_autopilot = \"inav\"", "unknown variant `inav`"),
            (
                "[uav.nav.ardupilot]\nwpnav_speed_cms = 5000.0",
                "uav.nav.ardupilot.wpnav_speed_cms = 5000: must be in [20, 2000]",
            ),
            (
                "[uav.nav.ardupilot]\nwpnav_sped_cms = 500.0",
                "uav.nav: unknown field `wpnav_sped_cms`",
            ),
            (
                "[uav.nav.betaflight]\nx = 1",
                "uav.nav.betaflight: unknown table",
            ),
            (
                "[uav.nav.px4]\nmpc_land_alt2_m = 20.0",
                "uav.nav.px4.mpc_land_alt2_m = 20: must not be above mpc_land_alt1_m = 10",
            ),
        ];
        for (extra, want) in cases {
            let e = with(
                "profile = \"phantom4\"",
                &format!("profile = \"phantom4\"\n{extra}"),
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains(want), "{extra}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn latlon_endpoint() {
        let s = with(
            "from = { voxel = [0, 0, 0] }",
            "from = { lat = 1.2705, lon = 103.8005, layer = 1 }",
        )
        .unwrap();
        assert_eq!(s.route().0, Voxel::new(0, 0, 1));
    }

    #[test]
    fn population_raster_keys() {
        let files = |extra: &str| {
            format!(
                "name = \"f\"\n[grid]\norigin = {{ lat = 1.27, lon = 103.8 }}\nx_m = 600.0\ny_m = 600.0\nl_xy_m = 100.0\nl_z_m = 30.0\n[route]\nfrom = {{ voxel = [0, 0, 0] }}\nto = {{ voxel = [5, 5, 0] }}\n[city]\nsource = \"files\"\n[city.defaults]\npopulation_density = 1.0\ntraffic_density = 1.0\n[city.files]\ngeojson = [\"c.geojson\"]\n{extra}\n"
            )
        };
        for (unit, want) in [
            ("per_cell", PopulationUnit::PerCell),
            ("per_km2", PopulationUnit::PerKm2),
        ] {
            let text = files(&format!(
                "population = \"pop.tif\"\npopulation_unit = \"{unit}\""
            ));
            let s = Scenario::parse(&text, "t.toml").unwrap();
            let CitySource::Files(f) = &s.city else {
                panic!("not files")
            };
            assert_eq!(
                (f.population.as_deref(), f.population_unit),
                (Some("pop.tif"), Some(want))
            );
        }
        for (extra, want) in [
            (
                "population = \"pop.tif\"",
                "city.files.population needs population_unit",
            ),
            ("population_unit = \"per_km2\"", "no population raster"),
            (
                "population = \"pop.tif\"\npopulation_unit = \"per_m2\"",
                "unknown variant `per_m2`",
            ),
        ] {
            let e = Scenario::parse(&files(extra), "t.toml")
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("t.toml: ") && e.contains(want) && !e.contains('\n'),
                "{extra}: {e}"
            );
        }
    }

    #[test]
    fn ceiling_lower_is_fine() {
        let text = DEFAULT_SCENARIO
            .replace("ceiling_m = 120.0", "ceiling_m = 90.0")
            .replace("[59, 59, 3]", "[59, 59, 2]");
        let s = Scenario::parse(&text, "t.toml").unwrap();
        assert_eq!(s.grid.nz, 3);
        // Without moving the goal down, the old top layer no longer exists: a clear error.
        let e = with("ceiling_m = 120.0", "ceiling_m = 90.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("route.to"), "{e}");
    }
}
