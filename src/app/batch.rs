//! `riskroute plan --requests FILE.csv --out DIR`: many flights on one map. The library plans
//! them into the folder ([`plan_batch_into`]); here the requests file is read and parsed, a
//! progress bar advanced and the result printed.

use super::plan::cli_error;
use super::{classify, ClassExt, ExitClass};
use anyhow::Result;
use riskroute::fsio::{limits, plan_batch_into, read_text_limited, BatchError, BatchWritten};
use riskroute::pipeline::{parse_requests, MapContext, PlanRequest};
use std::path::Path;

/// Plan every flight of `requests` on `ctx` with the settings of `base`, into `out`.
pub fn run(ctx: &MapContext, base: PlanRequest, requests: &Path, out: &Path) -> Result<()> {
    let text = read_text_limited(requests, limits::REQUESTS_BYTES, "requests CSV")
        .class(ExitClass::BadInput)?;
    let flights = parse_requests(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", requests.display()))
        .class(ExitClass::BadInput)?;
    let pb = super::progress_bar(
        flights.len() as u64,
        "flights [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})",
    );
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
