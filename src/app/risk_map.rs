//! `riskroute risk-map`: build the risk map of a scenario and write it out.

use super::extract::{generate, generated_name, place, ExtractArgs};
use super::{ClassExt, ExitClass};
use anyhow::Result;
use clap::Args;
use riskroute::fsio::{self, OutputSet};
use riskroute::pipeline::layer_stats;
use riskroute::risk::RiskMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Flags of `risk-map`.
#[derive(Debug, Args)]
pub struct RiskMapArgs {
    /// Scenario file (TOML; see missions/README.md). Default: the embedded paper case
    /// missions/paper-6km.toml.
    #[arg(long, value_name = "FILE", conflicts_with = "osm_pbf")]
    pub scenario: Option<PathBuf>,
    /// With --osm-pbf: one end of the route the grid is chosen around, LAT,LON (degrees WGS84);
    /// recorded in risk.json as the map's default route.
    #[arg(long, value_name = "LAT,LON", requires = "osm_pbf")]
    pub from: Option<String>,
    /// With --osm-pbf: the other end, LAT,LON.
    #[arg(long, value_name = "LAT,LON", requires = "osm_pbf")]
    pub to: Option<String>,
    /// With --osm-pbf: layer of the route's start, default 0.
    #[arg(long, value_name = "K", requires = "from")]
    pub from_layer: Option<i64>,
    /// With --osm-pbf: layer of the route's goal, default 0.
    #[arg(long, value_name = "K", requires = "to")]
    pub to_layer: Option<i64>,
    /// The map of an OpenStreetMap extract around --from and --to, as `plan --osm-pbf` builds it.
    #[command(flatten)]
    pub extract: ExtractArgs,
    /// Output folder (created; files in it are replaced atomically).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Memory budget in MiB: a grid whose estimated peak need is larger is refused before
    /// anything is allocated (default: the scenario's [limits] memory_budget_mib, else half the
    /// machine's memory).
    #[arg(long, value_name = "MIB")]
    pub memory_budget_mib: Option<u64>,
}

/// Run `risk-map`.
pub fn run(args: RiskMapArgs) -> Result<()> {
    let geo = match &args.extract.osm_pbf {
        // The scenario `plan --osm-pbf` would choose with the same flags.
        Some(pbf) => {
            let from = place("--from", args.from.as_deref(), args.from_layer)?;
            let to = place("--to", args.to.as_deref(), args.to_layer)?;
            let g = generate(&args.extract, from, to, args.memory_budget_mib)?;
            println!("grid chosen around the route: {}", g.choice.describe());
            fsio::load_scenario_text(
                &g.text,
                generated_name(pbf),
                Path::new("."),
                args.memory_budget_mib,
            )
        }
        None => fsio::load_scenario(args.scenario.as_deref(), args.memory_budget_mib),
    }
    .class(ExitClass::BadInput)?;
    let t = std::time::Instant::now();
    let ctx = riskroute::pipeline::prepare(geo);
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    let out: OutputSet = ctx.risk_map_outputs()?.into_iter().collect();
    out.commit(&args.out).class(ExitClass::BadInput)?;
    let map = ctx.map();
    print!("{}", summary_table(map));
    println!(
        "risk map of {:?}: {}×{}×{} voxels built in {build_ms:.1} ms; wrote {} files to {}",
        ctx.name(),
        map.grid.nx,
        map.grid.ny,
        map.grid.nz,
        out.names().count(),
        args.out.display()
    );
    Ok(())
}

/// Per layer: mean/max of each category and of the total (non-obstacle voxels), obstacle share.
pub fn summary_table(map: &RiskMap) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>5} {:>6} | {:>21} | {:>21} | {:>17} | {:>13} | {:>9}",
        "layer",
        "alt m",
        "fatality/h mean  max",
        "property mean   max",
        "noise mean  max",
        "total mean max",
        "obstacles"
    );
    for l in layer_stats(map) {
        let _ = writeln!(
            s,
            "{:>5} {:>6.1} | {:>10.3e} {:>10.3e} | {:>10.3e} {:>10.3e} | {:>8.2} {:>8.2} | {:>6.3} {:>6.3} | {:>8.1}%",
            l.layer,
            l.altitude_m,
            l.fatality.mean,
            l.fatality.max,
            l.property.mean,
            l.property.max,
            l.noise.mean,
            l.noise.max,
            l.total.mean,
            l.total.max,
            l.obstacle_percent()
        );
    }
    s
}
