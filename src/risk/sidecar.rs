//! `risk.json`, the sidecar of the risk-map arrays (SPEC §8): one typed schema, written by the
//! risk-map writer, read back by `plan --cost-grid` (the cell sizes and shape, [`GridSidecar`])
//! and by anyone who recomputes the map.
//!
//! Together with `city.geojson` it is enough to recompute every voxel of every category: the
//! grid, the origin, the model parameters (`model`, with the UAV and the constants), and the
//! provenance of the values no feature carries: `defaults` (densities and sheltering outside
//! every district) and `default_building_height_m` (the height of untagged buildings). Terrain is
//! a raster and is not part of it (`city.terrain` says whether one was used).
//!
//! The file is written with its keys in alphabetical order at every level (through
//! `serde_json::Value`), so its bytes do not depend on the order of the fields here.

use super::build::RiskParams;
use super::map::{RiskMap, Weights};
use super::model::{noise_weight, UavProfile};
use crate::city::{City, DefaultDensities};
use crate::geo::LatLonAlt;
use crate::grid::GridSpec;
use serde::{Deserialize, Deserializer, Serialize};
use thiserror::Error;

/// What each array file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArrayDocs {
    /// `risk.npy`.
    #[serde(rename = "risk.npy")]
    pub total: String,
    /// `risk_fatality.npy`.
    #[serde(rename = "risk_fatality.npy")]
    pub fatality: String,
    /// `risk_property.npy`.
    #[serde(rename = "risk_property.npy")]
    pub property: String,
    /// `risk_noise.npy`.
    #[serde(rename = "risk_noise.npy")]
    pub noise: String,
    /// `obstacles.npy`.
    #[serde(rename = "obstacles.npy")]
    pub obstacles: String,
}

impl Default for ArrayDocs {
    fn default() -> Self {
        ArrayDocs {
            total: "C_total = sum_i alpha_i * omega_i * C_i (Eq. 19), +inf at obstacles".into(),
            fatality: "C_r_f = C_r_p + C_r_v, expected fatalities per flight hour in the voxel (unnormalised)".into(),
            property: "C_r_pd = rho_b * f(max(h, e^mu); mu, sigma) (unnormalised)".into(),
            noise: "C_r_n = varpi * L_h / (h^2 + d^2) for h <= h_thr (unnormalised)".into(),
            obstacles: "uint8, 1 = obstacle (building or no-fly zone)".into(),
        }
    }
}

/// How the arrays are laid out.
pub const AXIS_ORDER: &str = "arrays have shape (nz, ny, nx) in C order: value[k][j][i] is voxel (i east, j north, k up); voxel centroid = ((i+0.5)*l_xy_m, (j+0.5)*l_xy_m, (k+0.5)*l_z_m) in ENU metres from the origin, altitude above local ground";

/// The grid's south-west corner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SidecarOrigin {
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees (WGS84).
    pub lon_deg: f64,
    /// Ground altitude at the origin, metres above mean sea level.
    pub ground_alt_m_amsl: f64,
}

/// One value per risk category.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerCategory {
    /// Fatality.
    pub fatality: f64,
    /// Property damage.
    pub property: f64,
    /// Noise.
    pub noise: f64,
}

/// How many features of each kind the city had.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CityCounts {
    /// Districts.
    pub districts: usize,
    /// Amenities.
    pub amenities: usize,
    /// Buildings.
    pub buildings: usize,
    /// Roads.
    pub roads: usize,
    /// No-fly zones.
    pub no_fly_zones: usize,
    /// True when a terrain raster was used (it is not in `city.geojson`).
    pub terrain: bool,
}

/// The values used outside every district (`[city.defaults]`; for a synthetic city, the
/// generator's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SidecarDefaults {
    /// People per km².
    pub population_density: f64,
    /// Vehicles per km².
    pub traffic_density: f64,
    /// Sheltering coefficient S_c ∈ (0, 1].
    pub sheltering: f64,
}

impl From<DefaultDensities> for SidecarDefaults {
    fn from(d: DefaultDensities) -> Self {
        SidecarDefaults {
            population_density: d.population_density_per_km2,
            traffic_density: d.traffic_density_per_km2,
            sheltering: d.sheltering,
        }
    }
}

impl From<SidecarDefaults> for DefaultDensities {
    fn from(d: SidecarDefaults) -> Self {
        DefaultDensities {
            population_density_per_km2: d.population_density,
            traffic_density_per_km2: d.traffic_density,
            sheltering: d.sheltering,
        }
    }
}

/// The whole `risk.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RiskSidecar {
    /// The riskroute version that wrote it.
    pub riskroute_version: String,
    /// Scenario name.
    pub scenario: String,
    /// Where the scenario came from (a path, or the embedded default).
    pub scenario_source: String,
    /// Scenario description.
    pub description: String,
    /// The grid's south-west corner.
    pub origin: SidecarOrigin,
    /// Cell size east and north, metres.
    pub l_xy_m: f64,
    /// Layer thickness, metres.
    pub l_z_m: f64,
    /// Cells east.
    pub nx: usize,
    /// Cells north.
    pub ny: usize,
    /// Layers.
    pub nz: usize,
    /// Ceiling above ground, metres.
    pub ceiling_m: f64,
    /// Array layout ([`AXIS_ORDER`]).
    pub axis_order: String,
    /// Centroid altitude of each layer above ground, metres.
    pub layer_altitudes_m: Vec<f64>,
    /// What each array file holds.
    pub arrays: ArrayDocs,
    /// The category weights α the total was built with.
    pub weights: Weights,
    /// Per-category maxima over the free voxels (the Eq. 18 normalisation).
    pub normalisation_maxima: PerCategory,
    /// The UAV profile (also inside `model`).
    pub uav: UavProfile,
    /// Every model parameter (`build_risk_map`'s input besides the city and the grid).
    pub model: RiskParams,
    /// ϖ of the noise model (derived from `model.constants`).
    pub noise_weight_varpi: f64,
    /// Obstacle voxels.
    pub obstacle_voxels: usize,
    /// Feature counts.
    pub city: CityCounts,
    /// Densities and sheltering outside every district.
    pub defaults: SidecarDefaults,
    /// Height given to buildings without a height, metres. A synthetic city has none; it then
    /// records the scenario default.
    pub default_building_height_m: f64,
}

/// What the sidecar describes besides the map itself.
#[derive(Debug, Clone, Copy)]
pub struct SidecarSource<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Where the scenario came from.
    pub scenario_source: &'a str,
    /// Scenario description.
    pub description: &'a str,
    /// The grid's south-west corner, ground altitude AMSL.
    pub origin: LatLonAlt,
    /// Ceiling above ground, metres.
    pub ceiling_m: f64,
    /// The model parameters of the scenario.
    pub model: &'a RiskParams,
    /// The city the map was built from.
    pub city: &'a City,
    /// Height given to untagged buildings, metres.
    pub default_building_height_m: f64,
}

impl RiskSidecar {
    /// The sidecar of `map`, built from `src`.
    pub fn new(src: &SidecarSource<'_>, map: &RiskMap) -> RiskSidecar {
        let g = map.grid;
        let c = src.city;
        RiskSidecar {
            riskroute_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: src.scenario.to_string(),
            scenario_source: src.scenario_source.to_string(),
            description: src.description.to_string(),
            origin: SidecarOrigin {
                lat_deg: src.origin.lat_deg,
                lon_deg: src.origin.lon_deg,
                ground_alt_m_amsl: src.origin.alt_m,
            },
            l_xy_m: g.l_xy_m,
            l_z_m: g.l_z_m,
            nx: g.nx,
            ny: g.ny,
            nz: g.nz,
            ceiling_m: src.ceiling_m,
            axis_order: AXIS_ORDER.to_string(),
            layer_altitudes_m: (0..g.nz).map(|k| g.layer_altitude(k)).collect(),
            arrays: ArrayDocs::default(),
            weights: map.weights,
            normalisation_maxima: PerCategory {
                fatality: map.maxima[0],
                property: map.maxima[1],
                noise: map.maxima[2],
            },
            uav: src.model.uav.clone(),
            model: src.model.clone(),
            noise_weight_varpi: noise_weight(&src.model.constants),
            obstacle_voxels: map.obstacle.iter().filter(|&&o| o).count(),
            city: CityCounts {
                districts: c.districts.len(),
                amenities: c.amenities.len(),
                buildings: c.buildings.len(),
                roads: c.roads.len(),
                no_fly_zones: c.no_fly.len(),
                terrain: c.terrain.is_some(),
            },
            defaults: c.defaults.into(),
            default_building_height_m: src.default_building_height_m,
        }
    }

    /// The file text: pretty JSON, keys sorted at every level, one trailing newline.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(&serde_json::to_value(self)?)? + "\n")
    }

    /// Parse a `risk.json`.
    pub fn from_json(text: &str) -> Result<RiskSidecar, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// The grid the arrays live on.
    pub fn grid(&self) -> GridSpec {
        GridSpec {
            nx: self.nx,
            ny: self.ny,
            nz: self.nz,
            l_xy_m: self.l_xy_m,
            l_z_m: self.l_z_m,
        }
    }

    /// The origin as a position.
    pub fn origin(&self) -> LatLonAlt {
        LatLonAlt {
            lat_deg: self.origin.lat_deg,
            lon_deg: self.origin.lon_deg,
            alt_m: self.origin.ground_alt_m_amsl,
        }
    }

    /// The model parameters the total was built with (`model`, with the map's `weights`).
    pub fn params(&self) -> RiskParams {
        RiskParams {
            weights: self.weights,
            ..self.model.clone()
        }
    }
}

/// The part of a sidecar that `plan --cost-grid FILE.npy` reads from `FILE.json`: cell sizes
/// (default 1 m) and, when present, the shape, which must match the array. Any other key is
/// ignored, so a `risk.json` is a valid sidecar of `risk.npy` (the field names are
/// [`RiskSidecar`]'s; a unit test keeps them in step).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
pub struct GridSidecar {
    /// Cell size east and north, metres.
    #[serde(default, deserialize_with = "present")]
    pub l_xy_m: Option<f64>,
    /// Layer thickness, metres.
    #[serde(default, deserialize_with = "present")]
    pub l_z_m: Option<f64>,
    /// Cells east.
    #[serde(default, deserialize_with = "present")]
    pub nx: Option<usize>,
    /// Cells north.
    #[serde(default, deserialize_with = "present")]
    pub ny: Option<usize>,
    /// Layers.
    #[serde(default, deserialize_with = "present")]
    pub nz: Option<usize>,
}

/// A key that is present must hold a value (`null` is not "absent").
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

/// Why a grid sidecar is refused.
#[derive(Debug, Error)]
pub enum GridSidecarError {
    /// Not a JSON object, or a key of the wrong type.
    #[error("not valid JSON")]
    Json(#[source] serde_json::Error),
    /// A cell size that is not a positive number of metres.
    #[error("{key} = {value}: must be a positive number of metres")]
    CellSize {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// The shape disagrees with the array's.
    #[error("shape (nz, ny, nx) = ({}, {}, {}) disagrees with the array's ({}, {}, {})",
        sidecar[0], sidecar[1], sidecar[2], array[0], array[1], array[2])]
    Shape {
        /// The sidecar's (nz, ny, nx), with the array's value where a key is absent.
        sidecar: [usize; 3],
        /// The array's (nz, ny, nx).
        array: [usize; 3],
    },
}

impl GridSidecar {
    /// Parse the sidecar text: a JSON object (any other keys are ignored; the keys above are
    /// checked for type).
    pub fn from_json(text: &str) -> Result<GridSidecar, GridSidecarError> {
        // Through a map first: serde would also read a struct from an array.
        let object: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(text).map_err(GridSidecarError::Json)?;
        GridSidecar::deserialize(serde_json::Value::Object(object)).map_err(GridSidecarError::Json)
    }

    /// The grid of an array of shape `[nz, ny, nx]` described by this sidecar.
    pub fn grid(&self, shape: [usize; 3]) -> Result<GridSpec, GridSidecarError> {
        let [nz, ny, nx] = shape;
        let size = |key: &'static str, v: Option<f64>| match v {
            None => Ok(1.0),
            Some(f) if f.is_finite() && f > 0.0 => Ok(f),
            Some(value) => Err(GridSidecarError::CellSize { key, value }),
        };
        let l_xy_m = size("l_xy_m", self.l_xy_m)?;
        let l_z_m = size("l_z_m", self.l_z_m)?;
        let stated = [
            self.nz.unwrap_or(nz),
            self.ny.unwrap_or(ny),
            self.nx.unwrap_or(nx),
        ];
        if stated != shape {
            return Err(GridSidecarError::Shape {
                sidecar: stated,
                array: shape,
            });
        }
        Ok(GridSpec {
            nx,
            ny,
            nz,
            l_xy_m,
            l_z_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::synthetic::{generate, SyntheticParams};
    use crate::risk::build::RiskParams;

    fn sample() -> (RiskSidecar, RiskMap) {
        let grid = GridSpec::from_extent(1000.0, 800.0, 100.0, 30.0, 120.0, 64).unwrap();
        let city = generate(&grid, &SyntheticParams::default(), &[(0, 0)]);
        let map = RiskMap::from_categories(
            grid,
            vec![1.0; grid.len()],
            vec![2.0; grid.len()],
            vec![3.0; grid.len()],
            vec![false; grid.len()],
            Weights::default(),
        );
        let params = RiskParams::default();
        let src = SidecarSource {
            scenario: "t",
            scenario_source: "t.toml",
            description: "d",
            origin: LatLonAlt {
                lat_deg: 1.25,
                lon_deg: 103.5,
                alt_m: 7.0,
            },
            ceiling_m: 120.0,
            model: &params,
            city: &city,
            default_building_height_m: 10.0,
        };
        (RiskSidecar::new(&src, &map), map)
    }

    #[test]
    fn round_trips_and_records_the_provenance() {
        let (s, map) = sample();
        let text = s.to_json().unwrap();
        assert!(text.ends_with("}\n"));
        let back = RiskSidecar::from_json(&text).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.grid(), map.grid);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for key in ["population_density", "traffic_density", "sheltering"] {
            assert!(
                v["defaults"][key].is_number(),
                "defaults.{key} missing: {text}"
            );
        }
        assert_eq!(v["default_building_height_m"], 10.0);
        assert_eq!(v["normalisation_maxima"]["noise"], 3.0);
    }

    /// The file's keys are sorted at every level (the order `risk.json` always had): writing
    /// it again through an untyped value, which sorts, changes nothing.
    #[test]
    fn keys_are_sorted_at_every_level() {
        let (s, _) = sample();
        let text = s.to_json().unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string_pretty(&v).unwrap() + "\n", text);
        assert!(text.find("\"arrays\"").unwrap() < text.find("\"weights\"").unwrap());
        assert!(text.find("\"constants\"").unwrap() < text.find("\"fallback_mu\"").unwrap());
    }

    /// `plan --cost-grid risk.npy` reads `risk.json` as its sidecar: the keys it reads are the
    /// ones the writer writes.
    #[test]
    fn a_risk_sidecar_is_a_grid_sidecar() {
        let (s, map) = sample();
        let g = GridSidecar::from_json(&s.to_json().unwrap()).unwrap();
        let shape = [map.grid.nz, map.grid.ny, map.grid.nx];
        assert_eq!(g.grid(shape).unwrap(), map.grid);
        assert!(matches!(
            g.grid([1, 1, 1]),
            Err(GridSidecarError::Shape { .. })
        ));
    }

    #[test]
    fn grid_sidecar_checks_its_values() {
        let g = GridSidecar::from_json("{}")
            .unwrap()
            .grid([1, 2, 3])
            .unwrap();
        assert_eq!((g.nx, g.ny, g.nz, g.l_xy_m, g.l_z_m), (3, 2, 1, 1.0, 1.0));
        let e = GridSidecar::from_json(r#"{"l_xy_m": -2}"#)
            .unwrap()
            .grid([1, 1, 1])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "l_xy_m = -2: must be a positive number of metres"
        );
        for bad in [r#"{"l_z_m": null}"#, r#"{"l_z_m": "5"}"#, "[1]", "nope"] {
            assert!(
                matches!(GridSidecar::from_json(bad), Err(GridSidecarError::Json(_))),
                "{bad}"
            );
        }
        let e = GridSidecar::from_json(r#"{"nx": 4}"#)
            .unwrap()
            .grid([1, 2, 3])
            .unwrap_err();
        assert!(e.to_string().contains("(1, 2, 4)"), "{e}");
    }
}
