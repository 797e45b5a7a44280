//! Loading the inputs by path: a scenario and the files its `[city.files]` name (paths relative
//! to the scenario file's folder), a raw cost grid with its sidecar, a route over an `.osm.pbf`
//! extract as a scenario, a mission file, a plan folder.

use super::read::{limits, read_text_limited};
use super::FsError;
use crate::city::geojson_in::load_geojson;
use crate::city::osm::{load_osm_pbf, OsmOptions};
use crate::city::osm_bounds::osm_pbf_bounds;
use crate::city::population::load_population;
use crate::city::terrain::load_terrain;
use crate::city::{City, CityParts, ImportError, RECOMMENDED_CLIP_MARGIN_M};
use crate::export::plan_file::PlanFileError;
use crate::geo::GeoFrame;
use crate::mission::Mission;
use crate::pipeline::{
    choose_grid, load_cost_grid, scenario_toml, AreaError, AreaRequest, CityValues, CostGridError,
    ExtractScenario, Geography, GridChoice, MapContext, RoutePoint, SidecarText,
};
use crate::report::PlanSource;
use crate::scenario::{
    CityFiles, CitySource, Scenario, ScenarioError, DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME,
};
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why an input could not be loaded. Each message names the file.
#[derive(Debug, Error)]
pub enum InputError {
    /// The file could not be read.
    #[error(transparent)]
    File(#[from] FsError),
    /// The scenario is not valid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A city file is not valid.
    #[error(transparent)]
    City(#[from] ImportError),
    /// A `[city.files] no_fly` file holds no no-fly zone.
    #[error("{}: no no-fly zone found (polygons need riskroute:no_fly=true)", .0.display())]
    NoNoFlyZone(PathBuf),
    /// The raw cost grid was refused.
    #[error(transparent)]
    CostGrid(#[from] CostGridError),
    /// A mission JSON file is not a Mission.
    #[error("{}", .path.display())]
    MissionJson {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
    /// A `.plan` file is not a QGroundControl plan riskroute reads.
    #[error("{}", .path.display())]
    PlanFile {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: PlanFileError,
    },
}

/// Load the scenario at `path` (or the embedded default when None), then its city.
/// `memory_budget_mib` replaces the scenario's `[limits] memory_budget_mib` when given.
pub fn load_scenario(
    path: Option<&Path>,
    memory_budget_mib: Option<u64>,
) -> Result<Geography, InputError> {
    let (text, name, base) = match path {
        Some(p) => (
            read_text_limited(p, limits::SCENARIO_BYTES, "scenario")?,
            p.display().to_string(),
            p.parent().map(Path::to_path_buf).unwrap_or_default(),
        ),
        None => (
            DEFAULT_SCENARIO.to_string(),
            DEFAULT_SCENARIO_NAME.to_string(),
            PathBuf::from("."),
        ),
    };
    load_scenario_text(&text, name, &base, memory_budget_mib)
}

/// Load a scenario from its `text` (named `name` in messages; its file paths relative to
/// `base`), then its city.
pub fn load_scenario_text(
    text: &str,
    name: String,
    base: &Path,
    memory_budget_mib: Option<u64>,
) -> Result<Geography, InputError> {
    let scenario = Scenario::parse_with_budget(text, &name, memory_budget_mib)?;
    let city = match &scenario.city {
        CitySource::Synthetic(_) => {
            return Ok(Geography::synthetic(scenario, name).expect("a synthetic scenario"))
        }
        CitySource::Files(files) => {
            let frame = GeoFrame::new(scenario.origin);
            load_city_files(files, base, &frame, &scenario)?
        }
    };
    Ok(Geography::new(scenario, name, city))
}

/// Load every file of `[city.files]` (GeoJSON, OSM PBF, no-fly zones, terrain, population
/// raster), paths relative to `base`.
pub fn load_city_files(
    files: &CityFiles,
    base: &Path,
    frame: &GeoFrame,
    s: &Scenario,
) -> Result<City, InputError> {
    let geojson = |path: &Path| -> Result<CityParts, InputError> {
        let text = read_text_limited(path, limits::GEOJSON_BYTES, "GeoJSON")?;
        Ok(load_geojson(
            &text,
            frame,
            files.default_building_height_m,
            &path.display().to_string(),
        )?)
    };
    let mut parts = CityParts::default();
    for f in &files.geojson {
        parts.extend(geojson(&base.join(f))?);
    }
    for f in &files.no_fly {
        let path = base.join(f);
        let zones = geojson(&path)?;
        if zones.no_fly.is_empty() {
            return Err(InputError::NoNoFlyZone(path));
        }
        parts.no_fly.extend(zones.no_fly);
    }
    if let Some(f) = &files.osm_pbf {
        let path = base.join(f);
        if !path.is_file() {
            return Err(FsError::Missing(path).into());
        }
        let opts = OsmOptions {
            default_building_height_m: files.default_building_height_m,
            x_m: s.grid.x_m(),
            y_m: s.grid.y_m(),
            margin_m: RECOMMENDED_CLIP_MARGIN_M,
        };
        let (osm, report) = load_osm_pbf(&path, frame, &opts)?;
        tracing::info!(
            "{}: {} nodes, {} ways, {} relations read; {} clipped, {} incomplete",
            path.display(),
            report.nodes,
            report.ways,
            report.relations,
            report.clipped,
            report.incomplete
        );
        parts.extend(osm);
    }
    let dropped = parts.clip_to_grid(s.grid.x_m(), s.grid.y_m(), RECOMMENDED_CLIP_MARGIN_M);
    if dropped > 0 {
        tracing::info!("{dropped} features lie more than {RECOMMENDED_CLIP_MARGIN_M} m outside the grid and were left out");
    }
    let terrain = match &files.terrain {
        Some(f) => Some(load_terrain(&base.join(f), frame, &s.grid)?),
        None => None,
    };
    let mut city = parts.into_city(s.defaults, terrain);
    if let (Some(f), Some(unit)) = (&files.population, files.population_unit) {
        let path = base.join(f);
        let (population, report) = load_population(&path, unit, frame, &s.grid)?;
        tracing::info!(
            "{}: population for {} columns; {} on NODATA, {} outside the raster keep the district values",
            path.display(),
            report.columns_with_data,
            report.columns_nodata,
            report.columns_outside
        );
        city.population = Some(population);
    }
    Ok(city)
}

/// The map of a raw cost grid `path` (`.npy`, streamed) with its sidecar `FILE.json` when there
/// is one, refused over `budget_mib` before its data is read.
pub fn load_cost_grid_file(path: &Path, budget_mib: u64) -> Result<MapContext, InputError> {
    let file = std::fs::File::open(path).map_err(FsError::read(path))?;
    let sidecar_path = path.with_extension("json");
    let sidecar_text = if sidecar_path.is_file() {
        Some(read_text_limited(
            &sidecar_path,
            limits::SIDECAR_BYTES,
            "sidecar JSON",
        )?)
    } else {
        None
    };
    let (name, sidecar_name) = (
        path.display().to_string(),
        sidecar_path.display().to_string(),
    );
    let sidecar = sidecar_text.as_deref().map(|text| SidecarText {
        name: &sidecar_name,
        text,
    });
    let map = load_cost_grid(std::io::BufReader::new(file), &name, sidecar, budget_mib)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "cost-grid".into());
    Ok(MapContext::from_cost_grid(map, stem))
}

/// A route over an `.osm.pbf` extract, for [`extract_scenario`].
#[derive(Debug, Clone)]
pub struct ExtractRoute<'a> {
    /// The extract.
    pub osm_pbf: &'a Path,
    /// Where the route starts.
    pub from: RoutePoint,
    /// Where it ends.
    pub to: RoutePoint,
    /// Horizontal cell size, metres.
    pub cell_m: f64,
    /// Layer thickness, metres.
    pub layer_m: f64,
    /// Room around the two points (None: the default margin).
    pub margin_m: Option<f64>,
    /// The city values written into the scenario.
    pub city: CityValues,
    /// Memory budget, MiB: written as `[limits] memory_budget_mib` when given, else the
    /// machine's default bounds the grid chosen.
    pub memory_budget_mib: Option<u64>,
}

/// The scenario an extract and a route make: its text and the grid chosen.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The scenario as TOML.
    pub text: String,
    /// The grid chosen.
    pub choice: GridChoice,
}

/// Why no scenario was made for a route over an extract.
#[derive(Debug, Error)]
pub enum ExtractError {
    /// A value, or the grid around the route, was refused.
    #[error(transparent)]
    Area(#[from] AreaError),
    /// The extract's bounds could not be read.
    #[error(transparent)]
    Bounds(#[from] ImportError),
}

/// Choose the grid around `r.from` → `r.to` over the extract's data and write the scenario
/// (naming the extract by its absolute path, so the text reads it wherever it is saved).
pub fn extract_scenario(r: &ExtractRoute<'_>) -> Result<Generated, ExtractError> {
    r.city.check()?;
    let req = AreaRequest {
        from: (r.from.lat_deg, r.from.lon_deg),
        to: (r.to.lat_deg, r.to.lon_deg),
        cell_m: r.cell_m,
        layer_m: r.layer_m,
        margin_m: r.margin_m,
        memory_budget_mib: r
            .memory_budget_mib
            .unwrap_or_else(crate::scenario::default_memory_budget_mib),
    };
    let path = r.osm_pbf;
    let bounds = osm_pbf_bounds(path)?;
    let choice = choose_grid(&req, &bounds.bounds)?;
    let absolute = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.trim_end_matches(".pbf").trim_end_matches(".osm");
    let stem = if stem.is_empty() { "extract" } else { stem };
    let text = scenario_toml(&ExtractScenario {
        name: stem,
        osm_pbf: &absolute.to_string_lossy(),
        bounds: &bounds,
        choice: &choice,
        from: r.from,
        to: r.to,
        city: r.city,
        memory_budget_mib: r.memory_budget_mib,
    });
    Ok(Generated { text, choice })
}

/// The kind of a mission file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionFile {
    /// A QGroundControl `.plan`.
    Plan,
    /// A riskroute [`Mission`] as JSON (serde).
    Json,
}

/// Read the mission file `path` of `kind`, at most [`limits::PLAN_BYTES`] long.
pub fn read_mission(path: &Path, kind: MissionFile) -> Result<Mission, InputError> {
    let what = match kind {
        MissionFile::Plan => ".plan",
        MissionFile::Json => "mission JSON",
    };
    let text = read_text_limited(path, limits::PLAN_BYTES, what)?;
    let path = path.to_path_buf();
    match kind {
        MissionFile::Json => crate::export::mission_json::from_json(&text)
            .map_err(|source| InputError::MissionJson { path, source }),
        MissionFile::Plan => crate::export::plan_file::read_plan(&text)
            .map_err(|source| InputError::PlanFile { path, source }),
    }
}

/// A plan folder (`plan --out`) on disk, its files read when the report asks for them.
#[derive(Debug, Clone, Copy)]
pub struct FolderSource<'a>(&'a Path);

impl<'a> FolderSource<'a> {
    /// The plan folder `dir`.
    pub fn open(dir: &'a Path) -> Result<Self, FsError> {
        if !dir.is_dir() {
            return Err(FsError::NotAPlanFolder(dir.to_path_buf()));
        }
        Ok(FolderSource(dir))
    }
}

impl PlanSource for FolderSource<'_> {
    fn read(&self, name: &str) -> std::io::Result<Option<Cow<'_, [u8]>>> {
        match std::fs::read(self.0.join(name)) {
            Ok(b) => Ok(Some(Cow::Owned(b))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(e: &InputError, dir: &Path) -> String {
        crate::error_chain(e).replace(&dir.display().to_string(), "D")
    }

    #[test]
    fn mission_files_name_the_file_in_every_refusal() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("m.plan");
        let e = read_mission(&p, MissionFile::Plan).unwrap_err();
        assert_eq!(
            chain(&e, d.path()),
            "D/m.plan: cannot read: No such file or directory (os error 2)"
        );
        // Over the size limit: refused from the size alone (a sparse file).
        std::fs::File::create(&p)
            .unwrap()
            .set_len(limits::PLAN_BYTES + 1)
            .unwrap();
        let e = read_mission(&p, MissionFile::Json).unwrap_err();
        assert_eq!(
            chain(&e, d.path()),
            "D/m.plan: mission JSON file is 268435457 bytes, over the 256 MiB limit for mission JSON input"
        );
        std::fs::write(&p, "{").unwrap();
        let e = read_mission(&p, MissionFile::Plan).unwrap_err();
        assert!(
            chain(&e, d.path()).starts_with("D/m.plan: not valid JSON: "),
            "{e}"
        );
        let e = read_mission(&p, MissionFile::Json).unwrap_err();
        assert!(
            chain(&e, d.path()).starts_with("D/m.plan: EOF while parsing"),
            "{e}"
        );
    }

    #[test]
    fn a_no_fly_file_without_zones_and_a_missing_extract_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let empty = r#"{"type": "FeatureCollection", "features": []}"#;
        std::fs::write(d.path().join("zones.geojson"), empty).unwrap();
        let none = CityFiles {
            geojson: vec![],
            osm_pbf: None,
            no_fly: vec![],
            terrain: None,
            population: None,
            population_unit: None,
            default_building_height_m: crate::scenario::DEFAULT_BUILDING_HEIGHT_M,
        };
        let files = CityFiles {
            no_fly: vec!["zones.geojson".into()],
            ..none.clone()
        };
        let s = Scenario::parse_with_budget(DEFAULT_SCENARIO, "s", None).unwrap();
        let frame = GeoFrame::new(s.origin);
        let e = load_city_files(&files, d.path(), &frame, &s).unwrap_err();
        assert_eq!(
            chain(&e, d.path()),
            "D/zones.geojson: no no-fly zone found (polygons need riskroute:no_fly=true)"
        );
        let files = CityFiles {
            osm_pbf: Some("city.osm.pbf".into()),
            ..none
        };
        let e = load_city_files(&files, d.path(), &frame, &s).unwrap_err();
        assert_eq!(
            chain(&e, d.path()),
            "D/city.osm.pbf: cannot read: no such file"
        );
    }
}
