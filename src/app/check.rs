//! `riskroute check FILE.plan`: read a QGroundControl plan back and run the safety checker.

use super::{ClassExt, ExitClass};
use anyhow::Result;
use clap::Args;
use riskroute::export::plan_file::read_plan;
use riskroute::fsio::{limits, read_text_limited};
use riskroute::mission::check::{check_mission, Violations};
use std::path::PathBuf;

/// Flags of `check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The QGroundControl `.plan` file to check.
    #[arg(value_name = "FILE.plan")]
    pub plan: PathBuf,
}

/// Run `check`.
pub fn run(args: CheckArgs) -> Result<()> {
    let text =
        read_text_limited(&args.plan, limits::PLAN_BYTES, ".plan").class(ExitClass::BadInput)?;
    let name = args.plan.display().to_string();
    let m = read_plan(&text)
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))
        .class(ExitClass::BadInput)?;
    check_mission(&m, None)
        .map_err(|v| anyhow::anyhow!("{name}: {}", Violations(v).to_string().replace('\n', "; ")))
        .class(ExitClass::Safety)?;
    let positional = m.items.iter().filter(|i| i.has_position()).count();
    println!(
        "{name}: OK — {} items ({positional} with a position), {} frame, every item within the {} m ceiling, inside the inclusion fence and outside {} exclusion zone(s)",
        m.items.len(),
        m.frame.name(),
        m.ceiling_m,
        m.fence.iter().filter(|f| !f.inclusion).count()
    );
    Ok(())
}
