//! The one error type of the city importers (GeoJSON, OSM PBF, terrain rasters).
//!
//! Every message is one line that names the file, then (when it applies) the feature, and then
//! what is wrong, e.g. `city.geojson: feature 3 (id "b7"): height -4 is negative`. Where a lower
//! layer failed (the file system, the TIFF decoder, the PBF decoder), that error is kept as the
//! [`std::error::Error::source`] and not repeated in `Display`: print the chain (`{:#}` with
//! anyhow, or [`ImportError::chain_message`]) for the whole line,
//! e.g. `dem.tif: cannot read: No such file or directory (os error 2)`.

use thiserror::Error;

/// An import failure. `Display` gives the one-line message for the user (without the source).
#[derive(Debug, Error)]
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
    /// The file could not be opened or read.
    #[error("{file}: cannot read")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The TIFF decoder failed on a GeoTIFF (not a TIFF, a bad tag, unreadable pixels).
    #[error("{file}: {what}")]
    Tiff {
        /// The file.
        file: String,
        /// What was being read, e.g. `tag ModelPixelScaleTag (33550)`.
        what: String,
        /// The decoder's error.
        #[source]
        source: tiff::TiffError,
    },
    /// A raster could not be sampled where the grid needs it (outside, NODATA).
    #[error("{file}")]
    Sample {
        /// The file.
        file: String,
        /// Where and why.
        #[source]
        source: crate::city::raster::SampleError,
    },
    /// The OpenStreetMap PBF decoder failed.
    #[error("{file}: {what}")]
    Pbf {
        /// The file.
        file: String,
        /// `cannot read` (opening) or `malformed PBF` (decoding).
        what: &'static str,
        /// The decoder's error.
        #[source]
        source: osmpbf::Error,
    },
}

/// Equal when the whole message (with its sources) is: the sources (I/O, TIFF, PBF errors) have no
/// equality of their own.
impl PartialEq for ImportError {
    fn eq(&self, other: &Self) -> bool {
        self.chain_message() == other.chain_message()
    }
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

    /// An I/O error on `file`.
    pub fn read(file: &str, source: std::io::Error) -> Self {
        ImportError::Read {
            file: one_line(file.to_string()),
            source,
        }
    }

    /// A TIFF decoder error while reading `what` of `file`.
    pub fn tiff(file: &str, what: &str, source: tiff::TiffError) -> Self {
        ImportError::Tiff {
            file: one_line(file.to_string()),
            what: one_line(what.to_string()),
            source,
        }
    }

    /// A raster sampling failure on `file`.
    pub fn sample(file: &str, source: crate::city::raster::SampleError) -> Self {
        ImportError::Sample {
            file: one_line(file.to_string()),
            source,
        }
    }

    /// A PBF decoder error; `what` is `cannot read` or `malformed PBF`.
    pub fn pbf(file: &str, what: &'static str, source: osmpbf::Error) -> Self {
        ImportError::Pbf {
            file: one_line(file.to_string()),
            what,
            source,
        }
    }

    /// The message with every source after it, `: `-separated, on one line (what the CLI prints).
    pub fn chain_message(&self) -> String {
        one_line(crate::error_chain(self))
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
