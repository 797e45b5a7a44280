//! The plan pipeline as library calls: a scenario (or a saved map, or a raw cost grid) and a
//! route in, a checked mission, its metrics and its output files out.
//!
//! ```text
//! Geography::new(scenario, source, city) ──prepare──▶ MapContext   (once per map: the risk map)
//! MapContext + PlanRequest ──plan──▶ PlanOutput                   (once per flight)
//!     route ─▶ planner::kind ─▶ metrics ─▶ mission::build + check ─▶ files (named byte buffers)
//! ```
//!
//! [`MapContext`] is immutable and `Sync`: a batch builds it once and plans many flights on it,
//! on many threads. [`plan`] writes nothing to disk; the caller writes the buffers
//! ([`PlanOutput::take_files`], the risk-map arrays borrowed from the map, not encoded; a
//! batch writes the map once, [`MapContext::risk_map_outputs`]). Every failure is a
//! [`PipelineError`] whose [`PipelineError::kind`] says whether it was bad input, no plan or a
//! safety refusal.
//!
//! A raw cost grid ([`load_cost_grid`], [`MapContext::from_cost_grid`]) goes through the same
//! [`plan`]; with no place on Earth it gets no mission and writes `path.json` only.

mod area;
mod batch;
mod context;
mod cost_grid;
mod endpoints;
mod error;
mod extract;
mod files;
mod flight;
mod request;
mod saved_map;
mod stats;

pub use area::{
    choose_grid, default_margin_m, AreaError, AreaRequest, Clipped, GridChoice, DEFAULT_CELL_M,
    DEFAULT_LAYER_M, MARGIN_FRACTION, MIN_MARGIN_M,
};
pub use batch::{
    parse_requests, plan_batch, summary_csv, Flight, Planned, RequestsError, RowProblem, SummaryRow,
};
pub use context::{prepare, Geography, MapContext, Route};
pub use cost_grid::{load_cost_grid, CostGridError, SidecarText};
pub use endpoints::{first_obstacle, nearest_free_column, FreeColumn, NotFree, Resolved, Snap};
pub use error::{EndpointLocation, ErrorKind, PipelineError};
pub use extract::{
    scenario_toml, CityValues, ExtractScenario, RoutePoint, DEFAULT_POPULATION_DENSITY_PER_KM2,
    DEFAULT_SHELTERING, DEFAULT_TRAFFIC_DENSITY_PER_KM2,
};
pub use files::{
    local_polyline, risk_map_files, risk_map_outputs, side_profile, Contents, NamedFile,
    OutputFile, SideProfile,
};
pub use flight::{plan, EndpointInfo, PlanOutput};
pub use request::{
    tie_label, Choice, FileSet, MissionRequest, ObjectiveKind, Place, PlaceError, PlanRequest,
    SimplifyKind, DEFAULT_SEED,
};
pub use saved_map::{load_map, SavedMapError};
pub use stats::{layer_stats, LayerStats, MeanMax};
