//! Command-line interface definition (clap derive). No I/O here: every subcommand's flags live
//! beside its glue in `app/<command>.rs`.

use crate::app;
use clap::{Parser, Subcommand};

/// riskroute: plan minimum-risk UAV paths over a 3D urban risk map and turn them into MAVLink
/// missions that never exceed the 120 m ceiling.
#[derive(Debug, Parser)]
#[command(name = "riskroute", version, about, long_about = None, after_help = app::all_exit_codes_help())]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build the 3D risk map of a scenario and write it (npy, json, geojson, PNG) into --out.
    RiskMap(app::risk_map::RiskMapArgs),
    /// Plan the minimum-risk path; with --out, write the mission (.plan, .waypoints, GeoJSON),
    /// path.json, pictures and the risk map.
    Plan(app::plan::PlanArgs),
    /// Rebuild a plan folder's offline HTML report (NAME.html): the route on the city's risk
    /// map, the layers, each waypoint's numbers, the altitude profile and the safety check.
    Report(app::report::ReportArgs),
    /// Write a scenario file (TOML, on stdout) for a route over an .osm.pbf extract: the grid
    /// and city values `plan --osm-pbf` would choose, to edit and plan with --scenario.
    Scenario(app::extract::ScenarioArgs),
    /// Read a QGroundControl .plan back and check it: structure, ceiling, fence.
    Check(app::check::CheckArgs),
    /// Upload a mission (and optionally fence/rally) over MAVLink and verify it by read-back.
    Upload(app::upload::UploadArgs),
    /// Download mission, fence and rally from a vehicle into a JSON Mission.
    Download(app::upload::DownloadArgs),
    /// Reproduce the paper's experiments (tables on stdout, CSV + PNG into --out).
    Experiment(app::experiment::ExperimentArgs),
}
