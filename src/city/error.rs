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

/// Control characters (a newline inside a quoted property or geometry type from the file)
/// escaped, so every message stays one line (fuzz finding, see docs/FUZZING.md).
fn one_line(s: String) -> String {
    if !s.chars().any(char::is_control) {
        return s;
    }
    s.chars()
        .flat_map(|c| {
            let e: Vec<char> = if c.is_control() {
                c.escape_default().collect()
            } else {
                vec![c]
            };
            e
        })
        .collect()
}

impl ImportError {
    /// A whole-file error.
    pub fn file(file: &str, msg: impl Into<String>) -> Self {
        ImportError::File {
            file: one_line(file.to_string()),
            msg: one_line(msg.into()),
        }
    }

    /// A per-feature error.
    pub fn feature(file: &str, feature: impl Into<String>, msg: impl Into<String>) -> Self {
        ImportError::Feature {
            file: one_line(file.to_string()),
            feature: one_line(feature.into()),
            msg: one_line(msg.into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (fuzzing the GeoJSON loader): a geometry type or property value with a
    /// newline in it made a two-line message.
    #[test]
    fn messages_from_file_contents_stay_one_line() {
        let e = ImportError::feature(
            "c.geojson",
            "feature 3 (id \"a\nb\")",
            "unknown geometry type \"Poi\nt\"",
        );
        let m = e.to_string();
        assert_eq!(
            m,
            r#"c.geojson: feature 3 (id "a\nb"): unknown geometry type "Poi\nt""#
        );
        let text = r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"building":"yes"},"geometry":{"type":"Poi\nt","coordinates":[0,0]}}]}"#;
        let frame = crate::geo::GeoFrame::new(crate::geo::LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.8,
            alt_m: 0.0,
        });
        let e = crate::city::geojson_in::load_geojson(text, &frame, 10.0, "f.geojson").unwrap_err();
        assert!(!e.to_string().contains('\n'), "{e}");
    }
}
