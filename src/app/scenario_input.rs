//! Loading a scenario and its city from disk (or the embedded default): the inputs' file I/O.

use super::{io, ClassExt, ExitClass};
use anyhow::Result;
use riskroute::geo::GeoFrame;
use riskroute::scenario::{CitySource, Scenario, DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME};
use std::path::{Path, PathBuf};

/// A loaded scenario with its city, on its airspace.
pub use riskroute::pipeline::Geography as Loaded;

/// Load `path` (or the embedded default when None), then its city. `memory_budget_mib`
/// (`--memory-budget-mib`) replaces the scenario's `[limits] memory_budget_mib` when given.
pub fn load(path: Option<&Path>, memory_budget_mib: Option<u64>) -> Result<Loaded> {
    let (text, name, base) = match path {
        Some(p) => (
            io::read_text_limited(p, io::limits::SCENARIO_BYTES, "scenario")
                .class(ExitClass::BadInput)?,
            p.display().to_string(),
            p.parent().map(Path::to_path_buf).unwrap_or_default(),
        ),
        None => (
            DEFAULT_SCENARIO.to_string(),
            DEFAULT_SCENARIO_NAME.to_string(),
            PathBuf::from("."),
        ),
    };
    load_text(&text, name, &base, memory_budget_mib)
}

/// Load a scenario from its `text` (named `name` in messages; its file paths relative to
/// `base`), then its city.
pub fn load_text(
    text: &str,
    name: String,
    base: &Path,
    memory_budget_mib: Option<u64>,
) -> Result<Loaded> {
    let scenario =
        Scenario::parse_with_budget(text, &name, memory_budget_mib).class(ExitClass::BadInput)?;
    let city = match &scenario.city {
        CitySource::Synthetic(_) => {
            return Ok(Loaded::synthetic(scenario, name).expect("a synthetic scenario"))
        }
        CitySource::Files(files) => {
            let frame = GeoFrame::new(scenario.origin);
            super::city_files::load_city_files(files, base, &frame, &scenario)
                .class(ExitClass::BadInput)?
        }
    };
    Ok(Loaded::new(scenario, name, city))
}
