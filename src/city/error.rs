//! The one error type of the city importers (GeoJSON, OSM PBF, terrain rasters).
//!
//! Every message is one line that names the file, then (when it applies) the feature, and then
//! what is wrong, e.g. `city.geojson: feature 3 (id "b7"): height -4 is negative`.

use thiserror::Error;

/// An import failure. `Display` gives the one-line message for the user.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ImportError {
    /// A problem with the file as a whole (unreadable, malformed, wrong type, no coverage…).
    #[error("{file}: {msg}")]
    File {
        /// The file (as the user named it).
        file: String,
        /// What is wrong.
        msg: String,
    },
    /// A problem with one feature (GeoJSON feature, OSM element).
    #[error("{file}: {feature}: {msg}")]
    Feature {
        /// The file.
        file: String,
        /// The feature, e.g. `feature 3 (id "b7", name "Tower")` or `way 123`.
        feature: String,
        /// What is wrong.
        msg: String,
    },
}

impl ImportError {
    /// A whole-file error.
    pub fn file(file: &str, msg: impl Into<String>) -> Self {
        ImportError::File {
            file: file.to_string(),
            msg: msg.into(),
        }
    }

    /// A per-feature error.
    pub fn feature(file: &str, feature: impl Into<String>, msg: impl Into<String>) -> Self {
        ImportError::Feature {
            file: file.to_string(),
            feature: feature.into(),
            msg: msg.into(),
        }
    }
}
