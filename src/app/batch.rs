//! `riskroute plan --requests FILE.csv --out DIR`: many flights on one map. The library plans
//! them into the folder ([`plan_batch_into`]); here the requests file is read and parsed, a
//! progress bar advanced and the result printed.

use super::plan::cli_error;
use super::{classify, ClassExt, ExitClass};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use riskroute::fsio::{limits, plan_batch_into, read_text_limited, BatchError, BatchWritten};
use riskroute::pipeline::{parse_requests, MapContext, PlanRequest};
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
    let text = read_text_limited(requests, limits::REQUESTS_BYTES, "requests CSV")
        .class(ExitClass::BadInput)?;
    let flights = parse_requests(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", requests.display()))
        .class(ExitClass::BadInput)?;
    let pb = bar(flights.len() as u64);
    let BatchWritten { rows, summary } = plan_batch_into(ctx, base, &flights, out, || pb.inc(1))
        .map_err(|e| match e {
            BatchError::Plan(e) => cli_error(e),
            // An output folder that cannot be written is a bad --out (exit 2).
            e => classify(e, ExitClass::BadInput),
        })?;
    pb.finish_and_clear();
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
