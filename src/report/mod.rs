//! One self-contained HTML report per plan (`NAME.html`): the route over the city's risk map,
//! switchable layers, each waypoint's numbers, the altitude profile, the plan summary and the
//! safety checker's verdict. It opens offline in any browser: no tiles, no CDN, no fonts from
//! the network; the styles, the script and the data are inside the file.
//!
//! The library builds the HTML as a `String` from the files of a plan folder, read through
//! [`PlanSource`] (a folder on disk, or the in-memory outputs of `plan --out` before they are
//! committed); it does no file I/O.
//!
//! - [`inputs`]: the files read, typed and cross-checked.
//! - [`layers`]: the voxel layers, quantised to 16 bits (pooled for very large grids).
//! - [`basemap`]: `city.geojson` in compact local metres.
//! - [`flight`]: the mission items' numbers and the altitude profile.
//! - [`safety`]: the safety checker re-run on the mission, and what it could check.
//! - [`model`]: the embedded data (`<script type="application/json" id="report-data">`).
//! - `html`: the page (`report.css`, `report.js` beside this file).
//!
//! DOM contract (what browser tests may rely on): the document title is `riskroute — NAME`;
//! every drawn waypoint is an element with class `waypoint` and `data-seq` = its 1-based mission
//! item number; the layer switches are `<input>` elements inside the element with id `layers`;
//! `document.body.dataset.ready` is `"1"` once the page has drawn itself.

pub mod basemap;
pub mod flight;
mod html;
pub mod inputs;
pub mod layers;
pub mod model;
pub mod safety;

pub use inputs::{PlanFolder, PlanSource};
pub use model::ReportData;
pub use safety::SafetyOutcome;

use thiserror::Error;

/// Why no report was built.
#[derive(Debug, Error)]
pub enum ReportError {
    /// A file the report needs is not in the folder.
    #[error("{0}: not in the plan folder")]
    Missing(String),
    /// A file could not be read.
    #[error("{file}: cannot read")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A folder of `plan --cost-grid`.
    #[error("no risk.json: a plan on a raw --cost-grid has no place on the Earth (no city, no mission), so it has no report")]
    NoGeography,
    /// Malformed JSON.
    #[error("{file}: malformed JSON")]
    Json {
        /// The file.
        file: String,
        /// The parse error.
        #[source]
        source: serde_json::Error,
    },
    /// Not UTF-8 text.
    #[error("{0}: not valid UTF-8 text")]
    NotUtf8(String),
    /// A malformed `.plan`.
    #[error("{file}: not a readable QGroundControl plan")]
    Plan {
        /// The file.
        file: String,
        /// The reader's error.
        #[source]
        source: Box<crate::export::plan_file::PlanFileError>,
    },
    /// A malformed `city.geojson`.
    #[error(transparent)]
    City(Box<crate::city::ImportError>),
    /// A malformed `.npy`.
    #[error("{file}: not a readable voxel array")]
    Npy {
        /// The file.
        file: String,
        /// The reader's error.
        #[source]
        source: Box<crate::npy::NpyError>,
    },
    /// Files that do not fit together.
    #[error("{file}: {problem}")]
    Inconsistent {
        /// The file that disagrees.
        file: String,
        /// How.
        problem: String,
    },
}

/// A built report.
#[derive(Debug, Clone)]
pub struct Report {
    /// Plan name: the report is `NAME.html`.
    pub name: String,
    /// The page.
    pub html: String,
    /// The safety checker's verdict (also shown in the page).
    pub safety: SafetyOutcome,
}

impl Report {
    /// File name of the report in the plan folder.
    pub fn file_name(&self) -> String {
        format!("{}.html", self.name)
    }
}

/// Build the report of the plan folder `src`.
pub fn build(src: &dyn PlanSource) -> Result<Report, ReportError> {
    let folder = inputs::read_folder(src)?;
    let data = model::report_data(&folder);
    let html = html::page(&data);
    Ok(Report {
        name: data.name,
        html,
        safety: data.safety,
    })
}
