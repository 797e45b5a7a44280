//! Many flights planned into one folder (`plan --requests FILE.csv --out DIR`): each flight's
//! files into `DIR/ID/` as soon as it is planned, `DIR/summary.csv` last.

use super::output::{create_output_folder, write_atomic, OutputSet};
use super::FsError;
use crate::pipeline::{
    plan_batch, summary_csv, FileSet, Flight, MapContext, PipelineError, PlanRequest, SummaryRow,
};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a batch wrote no summary (a flight's own refusal is a row of `summary.csv` instead).
#[derive(Debug, Error)]
pub enum BatchError {
    /// The output folder or the summary could not be written.
    #[error(transparent)]
    File(#[from] FsError),
    /// The whole batch was refused (bad settings in the base request).
    #[error(transparent)]
    Plan(#[from] PipelineError),
}

/// What a batch wrote.
#[derive(Debug, Clone)]
pub struct BatchWritten {
    /// One row per flight, in the order of the flights.
    pub rows: Vec<SummaryRow>,
    /// The summary file.
    pub summary: PathBuf,
}

/// Plan every flight of `flights` on `ctx` with the settings of `base` into the folder `out`,
/// calling `done` after each flight (from the worker threads). A flight whose folder cannot be
/// written is refused in its row.
pub fn plan_batch_into(
    ctx: &MapContext,
    base: PlanRequest,
    flights: &[Flight],
    out: &Path,
    done: impl Fn() + Sync,
) -> Result<BatchWritten, BatchError> {
    create_output_folder(out)?;
    // Each flight's folder holds its mission files, pictures and path.json; the map is the
    // input, so it is not written again (nor the report, which embeds it).
    let base = PlanRequest {
        files: FileSet {
            mission: true,
            risk_map: false,
        },
        ..base
    };
    let rows = plan_batch(ctx, &base, flights, |f, outcome| {
        let row = match outcome {
            Ok(mut o) => {
                let set: OutputSet = o.take_files().into_iter().collect();
                match set.commit(&out.join(&f.id)) {
                    Ok(()) => SummaryRow::ok(&f.id, &o),
                    Err(e) => SummaryRow::refused(&f.id, crate::error_chain(&e)),
                }
            }
            Err(e) => SummaryRow::refused(&f.id, e.reason()),
        };
        done();
        row
    })?;
    let summary = out.join("summary.csv");
    write_atomic(&summary, summary_csv(&rows).as_bytes())?;
    Ok(BatchWritten { rows, summary })
}
