//! The paper's experiments (SPEC §6; paper §5, Tables 1–4, Figs. 12–14) as library functions:
//! random urban patterns, planner runs with timing, statistics, the tables' text, their CSV
//! files and plots. Pure: no file or terminal I/O. Each experiment ([`table1`], [`table2`],
//! [`table3`], [`table4`], [`scaling`]) returns a [`Report`] (the text and the named files) that
//! the `riskroute experiment` command prints and writes; progress is reported to the caller's
//! callback as [`Progress`] events (the command draws its progress bars from them).
//!
//! Results and the exact commands that produced them: `src/experiment/README.md`.

pub mod paper;
pub mod patterns;
pub mod plot;
pub mod run;
mod scaling;
pub mod stats;
mod table1;
mod table2;
mod table3;
mod table4;

pub use scaling::{scaling, SCALING_CELLS_M};
pub use table1::table1;
pub use table2::table2;
pub use table3::table3;
pub use table4::table4;

use crate::city::synthetic::SyntheticParams;
use crate::grid::{GridError, Voxel};
use crate::pipeline::{local_polyline, ErrorKind, Geography, NamedFile};
use crate::planner::{Moves, PlanError};
use crate::render::{render_paths, LabelledPath, LayerView, RenderError};
use crate::risk::RiskMap;
use run::Run;
use std::fmt::Write as _;
use thiserror::Error;

/// Random urban patterns of Tables 3 and 4 unless told otherwise (the paper's 100).
pub const PAPER_PATTERNS: usize = 100;

/// Master seed unless told otherwise.
pub const DEFAULT_SEED: u64 = 1;

/// What an experiment tells its caller while it runs, in this order: one `Begin`, then per
/// step an optional `Step` (what runs now) and a `Done`, then one `End`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress<'a> {
    /// The experiment begins; it has `steps` steps (planners, patterns or cell sizes).
    Begin {
        /// "table1", "table3", …
        experiment: &'a str,
        /// Steps to run.
        steps: usize,
    },
    /// The next step runs: a planner's name, a cell size.
    Step {
        /// What runs.
        label: &'a str,
    },
    /// One more step is done.
    Done,
    /// Every step is done (what is left is assembling the tables and plots).
    End,
}

/// What an experiment produced: the tables (ours beside the paper's) as text, and the CSV and
/// PNG files in the order they were made.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The tables, for a terminal (each line ends with '\n').
    pub text: String,
    /// The files, named relative to the output folder.
    pub files: Vec<NamedFile>,
}

/// Why an experiment could not run.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// A planner failed (an endpoint blocked or unreachable, a parameter out of range).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// Table 3 or 4 was asked for with no random patterns.
    #[error("need at least one pattern")]
    NoPatterns,
    /// Random patterns need a synthetic city to vary.
    #[error("{source_name}: this experiment generates random urban patterns and needs a synthetic city ([city] source = \"synthetic\")")]
    NotSynthetic {
        /// Where the scenario came from.
        source_name: String,
    },
    /// A cell size of the scaling experiment does not fit the scenario's extent.
    #[error("cell size {cell_m} m")]
    Cells {
        /// The cell size asked for, m.
        cell_m: f64,
        /// Why it does not fit.
        #[source]
        source: GridError,
    },
    /// A plot could not be drawn (a bug).
    #[error("drawing {what}")]
    Render {
        /// The file.
        what: &'static str,
        /// Why.
        #[source]
        source: RenderError,
    },
}

impl ExperimentError {
    /// The class of the failure (the command line's exit code).
    pub fn kind(&self) -> ErrorKind {
        match self {
            ExperimentError::Plan(PlanError::InvalidParameter { .. }) => ErrorKind::BadInput,
            ExperimentError::Plan(_) => ErrorKind::NoPlan,
            ExperimentError::NoPatterns
            | ExperimentError::NotSynthetic { .. }
            | ExperimentError::Cells { .. } => ErrorKind::BadInput,
            ExperimentError::Render { .. } => ErrorKind::Internal,
        }
    }
}

/// The error of drawing `what`.
fn drawing(what: &'static str) -> impl FnOnce(RenderError) -> ExperimentError {
    move |source| ExperimentError::Render { what, source }
}

/// The line naming the move set that an experiment's output begins with.
pub fn moves_line(moves: Moves) -> &'static str {
    match moves {
        Moves::Eq21 => "moves: eq21 (the paper's Eq. 21 graph, corner cutting allowed; --moves safe for the corner-safe graph)",
        Moves::Safe => "moves: safe (a move only when its whole bounding box is free; the paper's graph is --moves eq21)",
    }
}

/// The top view of `paths` (label, voxel path) on `map`'s total cost, max over layers, with
/// `geo`'s city: Figs. 11 and 12. Each path comes with its colour index and label.
fn top_view_figure<'a>(
    geo: &Geography,
    map: &RiskMap,
    title: &str,
    paths: impl Iterator<Item = (usize, &'a str, &'a [Voxel])>,
    file: &'static str,
) -> Result<Vec<u8>, ExperimentError> {
    let paths: Vec<LabelledPath> = paths
        .map(|(colour, label, path)| LabelledPath {
            label,
            polyline_m: local_polyline(&map.grid, path),
            colour,
        })
        .collect();
    render_paths(
        map,
        &map.total,
        LayerView::MaxProjection,
        title,
        &geo.city,
        &paths,
        "C_total (max over layers)",
    )
    .map_err(drawing(file))
}

/// The checks and the `Begin` event of an experiment on `patterns` random patterns: the
/// synthetic city parameters the patterns vary.
fn begin_patterns(
    geo: &Geography,
    experiment: &'static str,
    patterns: usize,
    progress: &mut dyn FnMut(Progress),
) -> Result<SyntheticParams, ExperimentError> {
    if patterns == 0 {
        return Err(ExperimentError::NoPatterns);
    }
    let base = patterns::synthetic_base(geo)?;
    progress(Progress::Begin {
        experiment,
        steps: patterns,
    });
    Ok(base)
}

/// A fraction as a percentage with two decimals: 1.25 → "125.00%".
fn pct(x: f64) -> String {
    format!("{:.2}%", 100.0 * x)
}

/// One "note (planner): …" line per note of the runs.
fn note_lines(runs: &[Run]) -> String {
    let mut s = String::new();
    for r in runs {
        if let Some(st) = &r.stats {
            for n in &st.notes {
                let _ = writeln!(s, "note ({}): {n}", r.planner.label());
            }
        }
    }
    s
}
