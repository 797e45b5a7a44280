//! `riskroute report DIR`: rebuild `DIR/NAME.html` from the files of a plan folder.

use super::{ClassExt, ExitClass};
use anyhow::Result;
use clap::Args;
use riskroute::fsio::{self, FolderSource};
use riskroute::report::{self, Report};
use std::path::PathBuf;

/// Flags of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The plan folder (written by `plan --out`). The report is written into it as NAME.html.
    /// Exit 4 (after writing) when the safety checker finds a violation in NAME.plan.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// The one-line verdict printed after writing a report.
pub fn verdict(r: &Report) -> String {
    if r.safety.passed {
        "safety check passed".to_string()
    } else {
        format!("safety check FAILED: {}", r.safety.violations.join("; "))
    }
}

/// Run `report`.
pub fn run(args: ReportArgs) -> Result<()> {
    let dir = &args.dir;
    let folder = FolderSource::open(dir).class(ExitClass::BadInput)?;
    let r = report::build(&folder)
        .map_err(|e| anyhow::anyhow!("{}: {}", dir.display(), riskroute::error_chain(&e)))
        .class(ExitClass::BadInput)?;
    let path = dir.join(r.file_name());
    fsio::write_atomic(&path, r.html.as_bytes()).class(ExitClass::BadInput)?;
    println!(
        "wrote {} ({} bytes); {}",
        path.display(),
        r.html.len(),
        verdict(&r)
    );
    if !r.safety.passed {
        return Err(anyhow::anyhow!("{}: {}", path.display(), verdict(&r)))
            .class(ExitClass::Safety);
    }
    Ok(())
}
