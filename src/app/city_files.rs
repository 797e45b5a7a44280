//! Loading a city from the files a scenario names (GeoJSON, OSM PBF, no-fly zones, terrain,
//! population raster).
//! Paths are relative to the scenario file's folder.

use anyhow::Result;
use riskroute::city::geojson_in::load_geojson;
use riskroute::city::osm::{load_osm_pbf, OsmOptions};
use riskroute::city::population::load_population;
use riskroute::city::terrain::load_terrain;
use riskroute::city::{City, CityParts, RECOMMENDED_CLIP_MARGIN_M};
use riskroute::geo::GeoFrame;
use riskroute::scenario::{CityFiles, Scenario};
use std::path::Path;

/// Load every file of `[city.files]`.
pub fn load_city_files(
    files: &CityFiles,
    base: &Path,
    frame: &GeoFrame,
    s: &Scenario,
) -> Result<City> {
    let mut parts = CityParts::default();
    for f in &files.geojson {
        let path = base.join(f);
        let text =
            super::io::read_text_limited(&path, super::io::limits::GEOJSON_BYTES, "GeoJSON")?;
        parts.extend(load_geojson(
            &text,
            frame,
            files.default_building_height_m,
            &path.display().to_string(),
        )?);
    }
    for f in &files.no_fly {
        let path = base.join(f);
        let text =
            super::io::read_text_limited(&path, super::io::limits::GEOJSON_BYTES, "GeoJSON")?;
        let zones = load_geojson(
            &text,
            frame,
            files.default_building_height_m,
            &path.display().to_string(),
        )?;
        if zones.no_fly.is_empty() {
            anyhow::bail!(
                "{}: no no-fly zone found (polygons need riskroute:no_fly=true)",
                path.display()
            );
        }
        parts.no_fly.extend(zones.no_fly);
    }
    if let Some(f) = &files.osm_pbf {
        let path = base.join(f);
        if !path.is_file() {
            anyhow::bail!("{}: cannot read: no such file", path.display());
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
