//! `riskroute report DIR`: rebuild `DIR/NAME.html` from the files of a plan folder.

use super::io;
use super::{ClassExt, ExitClass};
use anyhow::Result;
use clap::Args;
use riskroute::report::{self, PlanSource, Report};
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Flags of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The plan folder (written by `plan --out`). The report is written into it as NAME.html.
    /// Exit 4 (after writing) when the safety checker finds a violation in NAME.plan.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// The files of a plan folder on disk, read when the report asks for them.
pub struct DirSource<'a>(pub &'a Path);

impl PlanSource for DirSource<'_> {
    fn read(&self, name: &str) -> std::io::Result<Option<Cow<'_, [u8]>>> {
        match std::fs::read(self.0.join(name)) {
            Ok(b) => Ok(Some(Cow::Owned(b))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
        }
    }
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
    if !dir.is_dir() {
        return Err(anyhow::anyhow!("{}: not a plan folder", dir.display()))
            .class(ExitClass::BadInput);
    }
    let r = report::build(&DirSource(dir))
        .map_err(|e| anyhow::anyhow!("{}: {}", dir.display(), riskroute::error_chain(&e)))
        .class(ExitClass::BadInput)?;
    let path = dir.join(r.file_name());
    io::write_atomic(&path, r.html.as_bytes()).class(ExitClass::BadInput)?;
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
