//! The map every flight is planned on: built once ([`prepare`]), shared by many flights.

use super::files::{self, NamedFile};
use super::PipelineError;
use crate::airspace::Airspace;
use crate::city::City;
use crate::geo::GeoFrame;
use crate::grid::{GridSpec, Voxel};
use crate::risk::build::{build_risk_map, columns_overlapping, RiskParams};
use crate::risk::sidecar::{SidecarEndpoint, SidecarRoute, SidecarSource};
use crate::risk::{RiskMap, Weights};
use crate::scenario::{CitySource, RawEndpoint, Scenario, DEFAULT_BUILDING_HEIGHT_M};
use std::sync::OnceLock;

/// Where a map lies on Earth: the scenario, the city built from it and their airspace.
#[derive(Debug)]
pub struct Geography {
    /// The scenario.
    pub scenario: Scenario,
    /// Where the scenario came from (a path, or the embedded default), for messages and
    /// `risk.json`.
    pub source_name: String,
    /// The city, in local metres.
    pub city: City,
    /// The airspace (grid, WGS84 frame, ceiling, terrain).
    pub airspace: Airspace,
    /// The default route (None: a saved map that records none).
    route: Option<Route>,
    /// Tallest building per column, metres (the side profile's ground), computed when first
    /// asked for.
    building_heights_m: OnceLock<Vec<f64>>,
}

impl Geography {
    /// The geography of `scenario` with its `city` (the airspace is the scenario's grid, frame
    /// and ceiling over the city's terrain).
    pub fn new(scenario: Scenario, source_name: String, city: City) -> Geography {
        let (start, goal) = scenario.route();
        Geography::with_route(scenario, source_name, city, Some(Route { start, goal }))
    }

    /// [`Geography::new`] with the default route given (None: no default route; the
    /// scenario's own `from`/`to` are then not read, e.g. for a saved map that records none).
    pub fn with_route(
        scenario: Scenario,
        source_name: String,
        city: City,
        route: Option<Route>,
    ) -> Geography {
        let airspace = Airspace {
            grid: scenario.grid,
            frame: GeoFrame::new(scenario.origin),
            ceiling_m: scenario.ceiling_m,
            terrain: city.terrain.clone(),
        };
        Geography {
            scenario,
            source_name,
            city,
            airspace,
            route,
            building_heights_m: OnceLock::new(),
        }
    }

    /// The default route, when there is one.
    pub fn route(&self) -> Option<Route> {
        self.route
    }

    /// The geography of a synthetic scenario: its seeded city, kept clear at the route's two
    /// columns. None for file input (the caller reads the files and calls [`Geography::new`]).
    pub fn synthetic(scenario: Scenario, source_name: String) -> Option<Geography> {
        let CitySource::Synthetic(p) = &scenario.city else {
            return None;
        };
        let (start, goal) = scenario.route();
        let city = crate::city::synthetic::generate(
            &scenario.grid,
            p,
            &[(start.i, start.j), (goal.i, goal.j)],
        );
        Some(Geography::new(scenario, source_name, city))
    }

    /// Tallest building per column (index `j * nx + i`), metres; 0 where there is none.
    pub fn building_heights_m(&self) -> &[f64] {
        self.building_heights_m.get_or_init(|| {
            let g = self.airspace.grid;
            let mut h = vec![0.0f64; g.columns()];
            for b in &self.city.buildings {
                for (i, j) in columns_overlapping(&g, &b.footprint) {
                    let c = j * g.nx + i;
                    h[c] = h[c].max(b.height_m);
                }
            }
            h
        })
    }

    /// Height given to untagged buildings: the scenario's for file input; a synthetic city has
    /// none and records the scenario default.
    pub fn default_building_height_m(&self) -> f64 {
        match &self.scenario.city {
            CitySource::Files(f) => f.default_building_height_m,
            CitySource::Synthetic(_) => DEFAULT_BUILDING_HEIGHT_M,
        }
    }

    /// What `risk.json` records about the map's origin.
    pub fn sidecar_source(&self) -> SidecarSource<'_> {
        let s = &self.scenario;
        SidecarSource {
            scenario: &s.name,
            scenario_source: &self.source_name,
            description: &s.description,
            origin: s.origin,
            ceiling_m: s.ceiling_m,
            model: &s.risk,
            city: &self.city,
            default_building_height_m: self.default_building_height_m(),
            route: self.route.map(|_| SidecarRoute {
                from: as_written(&s.from),
                to: as_written(&s.to),
            }),
        }
    }
}

/// A scenario endpoint as `risk.json` records it.
fn as_written(e: &RawEndpoint) -> SidecarEndpoint {
    SidecarEndpoint {
        voxel: e.voxel,
        lat: e.lat,
        lon: e.lon,
        layer: e.layer,
    }
}

/// A route's default endpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Route {
    /// Start voxel.
    pub start: Voxel,
    /// Goal voxel.
    pub goal: Voxel,
}

/// Everything a flight is planned from: the risk map and, for scenario input, its geography.
/// Immutable after it is built, so one context serves many flights on many threads.
#[derive(Debug)]
pub struct MapContext {
    map: RiskMap,
    geography: Option<Geography>,
    name: String,
    cruise_speed_mps: f64,
    route: Option<Route>,
}

/// Build the risk map of `geo`'s scenario (the expensive step, once per map).
pub fn prepare(geo: Geography) -> MapContext {
    let map = build_risk_map(&geo.airspace, &geo.city, &geo.scenario.risk);
    MapContext::with_map(geo, map).expect("a map built on the scenario's own grid")
}

impl MapContext {
    /// A context over an already-built `map` of `geo` (e.g. one read back from disk); refused
    /// when the map is not on the scenario's grid.
    pub fn with_map(geo: Geography, map: RiskMap) -> Result<MapContext, PipelineError> {
        let (a, b) = (map.grid, geo.scenario.grid);
        if (a.nx, a.ny, a.nz, a.l_xy_m, a.l_z_m) != (b.nx, b.ny, b.nz, b.l_xy_m, b.l_z_m) {
            let dims = |g: GridSpec| {
                format!(
                    "{}×{}×{} of {} m × {} m",
                    g.nx, g.ny, g.nz, g.l_xy_m, g.l_z_m
                )
            };
            return Err(PipelineError::GridMismatch {
                map: dims(a),
                scenario: dims(b),
            });
        }
        Ok(MapContext {
            name: geo.scenario.name.clone(),
            cruise_speed_mps: geo.scenario.risk.uav.cruise_speed_mps,
            route: geo.route(),
            map,
            geography: Some(geo),
        })
    }

    /// A context over a raw cost grid named `name` (no place on Earth: no mission). Its default
    /// route runs corner to corner, (0, 0, 0) to the opposite top corner, and its speed is the
    /// default UAV's cruise speed.
    pub fn from_cost_grid(map: RiskMap, name: String) -> MapContext {
        let g = map.grid;
        MapContext {
            name,
            cruise_speed_mps: RiskParams::default().uav.cruise_speed_mps,
            route: Some(Route {
                start: Voxel::new(0, 0, 0),
                goal: Voxel::new(g.nx - 1, g.ny - 1, g.nz - 1),
            }),
            map,
            geography: None,
        }
    }

    /// The same map with the total rebuilt for `weights` (same normalisation), e.g. once for a
    /// whole batch planned on some categories only.
    pub fn reweighted(self, weights: Weights) -> MapContext {
        MapContext {
            map: reweight(&self.map, weights),
            ..self
        }
    }

    /// The risk map.
    pub fn map(&self) -> &RiskMap {
        &self.map
    }

    /// The geography (None for a raw cost grid).
    pub fn geography(&self) -> Option<&Geography> {
        self.geography.as_ref()
    }

    /// Default base name of the output files.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The UAV's cruise speed, m/s.
    pub fn cruise_speed_mps(&self) -> f64 {
        self.cruise_speed_mps
    }

    /// The default route (None: a saved map that records none; every flight then names both
    /// endpoints).
    pub fn route(&self) -> Option<Route> {
        self.route
    }

    /// The risk-map files (arrays, `risk.json`, `city.geojson`, pictures) without a path, for
    /// `risk-map --out` and for a batch that writes the map once. Empty for a raw cost grid
    /// (its array is the input).
    pub fn risk_map_files(&self) -> Result<Vec<NamedFile>, PipelineError> {
        match &self.geography {
            Some(geo) => files::risk_map_files(geo, &self.map, None),
            None => Ok(Vec::new()),
        }
    }

    /// The same files as [`Self::risk_map_files`], the f64 arrays borrowed from the map
    /// ([`files::risk_map_outputs`]): what `risk-map --out` writes.
    pub fn risk_map_outputs(&self) -> Result<Vec<files::OutputFile<'_>>, PipelineError> {
        match &self.geography {
            Some(geo) => files::risk_map_outputs(geo, &self.map, None),
            None => Ok(Vec::new()),
        }
    }
}

/// `map` with its total rebuilt for `weights`.
pub(super) fn reweight(map: &RiskMap, weights: Weights) -> RiskMap {
    RiskMap {
        total: map.weighted_total(weights),
        weights,
        grid: map.grid,
        fatality: map.fatality.clone(),
        property: map.property.clone(),
        noise: map.noise.clone(),
        obstacle: map.obstacle.clone(),
        maxima: map.maxima,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn assert_sync<T: Sync + Send>() {}

    #[test]
    fn a_context_can_be_shared_between_threads() {
        assert_sync::<MapContext>();
    }

    /// The embedded paper scenario's geography.
    pub(crate) fn paper() -> Geography {
        Geography::synthetic(Scenario::default_paper(), "paper".into()).unwrap()
    }

    #[test]
    fn a_map_off_the_scenario_grid_is_refused() {
        let geo = paper();
        let mut g = geo.scenario.grid;
        g.nx -= 1;
        let map = RiskMap::from_raw_costs(g, vec![1.0; g.len()]);
        let e = MapContext::with_map(geo, map).unwrap_err();
        assert!(e.to_string().contains("59×60×4"), "{e}");
    }

    #[test]
    fn reweighting_equals_building_with_the_weights() {
        let geo = paper();
        let w = Weights {
            fatality: 0.0,
            property: 0.5,
            noise: 0.5,
        };
        let mut params = geo.scenario.risk.clone();
        params.weights = w;
        let direct = build_risk_map(&geo.airspace, &geo.city, &params);
        let ctx = prepare(geo).reweighted(w);
        assert_eq!(ctx.map(), &direct);
    }
}
