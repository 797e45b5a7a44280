//! Loading a city from files named by a scenario (GeoJSON, OSM PBF, no-fly zones, terrain).

use anyhow::Result;
use riskroute::city::City;
use riskroute::geo::GeoFrame;
use riskroute::scenario::{CityFiles, Scenario};
use std::path::Path;

/// Load every file of `[city.files]` (paths relative to `base`).
pub fn load_city_files(
    _files: &CityFiles,
    _base: &Path,
    _frame: &GeoFrame,
    _s: &Scenario,
) -> Result<City> {
    anyhow::bail!(
        "city.source = \"files\": file import is being merged; use the synthetic city for now"
    )
}
