//! `riskroute risk-map`: build the risk map of a scenario and write it out.

use super::{ClassExt, ExitClass};
use anyhow::Result;
use clap::Args;
use riskroute::fsio::{self, OutputSet};
use riskroute::pipeline::layer_stats;
use riskroute::risk::RiskMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Flags of `risk-map`.
#[derive(Debug, Args)]
pub struct RiskMapArgs {
    /// Scenario file (TOML; see missions/README.md). Default: the embedded paper case
    /// missions/paper-6km.toml.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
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
    let geo = fsio::load_scenario(args.scenario.as_deref(), args.memory_budget_mib)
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
