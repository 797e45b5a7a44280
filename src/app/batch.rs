//! `riskroute plan --requests FILE.csv --out DIR`: many flights on one map. The library plans
//! them ([`pipeline::plan_batch`]); here the requests file is read, each flight's folder
//! written as it is done, a progress bar advanced and `summary.csv` written last.

use super::io::{self, OutputSet};
use super::plan::cli_error;
use super::{ClassExt, ExitClass};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use riskroute::pipeline::{
    self, parse_requests, summary_csv, FileSet, MapContext, PlanRequest, SummaryRow,
};
use std::io::IsTerminal;
use std::path::Path;

/// A progress bar of `len` flights on stderr, hidden when stderr is not a terminal.
fn bar(len: u64) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let pb = ProgressBar::with_draw_target(Some(len), target);
    pb.set_style(
        ProgressStyle::with_template(
            "flights [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb
}

/// Plan every flight of `requests` on `ctx` with the settings of `base`, into `out`.
pub fn run(ctx: &MapContext, base: PlanRequest, requests: &Path, out: &Path) -> Result<()> {
    let text = io::read_text_limited(requests, io::limits::REQUESTS_BYTES, "requests CSV")
        .class(ExitClass::BadInput)?;
    let flights = parse_requests(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", requests.display()))
        .class(ExitClass::BadInput)?;
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow::anyhow!("{}: cannot create the output folder: {e}", out.display()))
        .class(ExitClass::BadInput)?;
    // Each flight's folder holds its mission files, pictures and path.json; the map is the
    // input, so it is not written again (nor the report, which embeds it).
    let base = PlanRequest {
        files: FileSet {
            mission: true,
            risk_map: false,
        },
        ..base
    };
    let pb = bar(flights.len() as u64);
    let rows = pipeline::plan_batch(ctx, &base, &flights, |f, outcome| {
        let row = match outcome {
            Ok(mut o) => {
                let mut set = OutputSet::new();
                for file in o.take_files() {
                    set.add(file.name, file.bytes);
                }
                let dir = out.join(&f.id);
                match set.commit(&dir) {
                    Ok(()) => SummaryRow::ok(&f.id, &o),
                    Err(e) => SummaryRow::refused(&f.id, format!("{e:#}")),
                }
            }
            Err(e) => SummaryRow::refused(&f.id, e.reason()),
        };
        pb.inc(1);
        row
    })
    .map_err(cli_error)?;
    pb.finish_and_clear();
    let summary = out.join("summary.csv");
    io::write_atomic(&summary, summary_csv(&rows).as_bytes()).class(ExitClass::BadInput)?;
    let ok = rows.iter().filter(|r| r.planned.is_some()).count();
    println!(
        "planned {ok} of {} flights on {:?} ({} refused, see the reason column); wrote {} and {ok} flight folders to {}",
        rows.len(),
        ctx.name(),
        rows.len() - ok,
        summary.display(),
        out.display()
    );
    Ok(())
}
