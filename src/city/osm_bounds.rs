//! Where an `.osm.pbf` extract has data: the lon/lat box of its header (`HeaderBBox`, written by
//! Geofabrik, BBBike, `osmium extract`), else the extent of its nodes (streamed, nothing kept).
//!
//! The OSM PBF format (wiki "PBF Format", `osmformat.proto`) stores the header box as
//! `left`/`right` (longitude) and `top`/`bottom` (latitude) in nanodegrees; osmpbf 0.3 converts
//! them to degrees (`HeaderBlock::bbox`). The fallback reads only node coordinates (plain, dense,
//! and the locations embedded in ways): never a relation's members, whose unknown member types
//! make osmpbf 0.3 panic (docs/FUZZING.md, finding 3).

use super::error::ImportError;
pub use crate::geo::LatLonBox;
use osmpbf::{BlobDecode, BlobReader};
use std::io::Read;
use std::path::Path;

/// Where the data bounds came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundsSource {
    /// The file header's bounding box.
    Header,
    /// The extent of the nodes (the header has no box).
    Nodes,
}

impl BoundsSource {
    /// How the summary says it.
    pub fn describe(self) -> &'static str {
        match self {
            BoundsSource::Header => "the file header's bounding box",
            BoundsSource::Nodes => "the extent of its nodes (the header has no bounding box)",
        }
    }
}

/// The data bounds of an extract and where they came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtractBounds {
    /// The box.
    pub bounds: LatLonBox,
    /// Header box or node extent.
    pub source: BoundsSource,
}

/// The data bounds of the extract at `path`.
pub fn osm_pbf_bounds(path: &Path) -> Result<ExtractBounds, ImportError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| ImportError::Read {
        file: name.clone(),
        source,
    })?;
    let reopen = || {
        std::fs::File::open(path)
            .map(std::io::BufReader::new)
            .map_err(|source| ImportError::Read {
                file: name.clone(),
                source,
            })
    };
    bounds_from(&name, std::io::BufReader::new(file), reopen)
}

/// [`osm_pbf_bounds`] of bytes in memory; `source_name` names them in errors.
pub fn osm_pbf_bounds_bytes(bytes: &[u8], source_name: &str) -> Result<ExtractBounds, ImportError> {
    bounds_from(source_name, bytes, || Ok(bytes))
}

fn bounds_from<R: Read + Send>(
    name: &str,
    first: impl Read + Send,
    reopen: impl FnOnce() -> Result<R, ImportError>,
) -> Result<ExtractBounds, ImportError> {
    let malformed = |source| ImportError::pbf(name, "malformed PBF", source);
    // The header is the first blob (PBF Format: "OSMHeader" comes first); reading stops there.
    let mut blobs = BlobReader::new(first);
    if let Some(blob) = blobs.next() {
        if let BlobDecode::OsmHeader(h) = blob.map_err(malformed)?.decode().map_err(malformed)? {
            if let Some(b) = h.bbox() {
                let bounds = LatLonBox {
                    south_deg: b.top.min(b.bottom),
                    north_deg: b.top.max(b.bottom),
                    west_deg: b.left.min(b.right),
                    east_deg: b.left.max(b.right),
                };
                if bounds.is_valid() {
                    return Ok(ExtractBounds {
                        bounds,
                        source: BoundsSource::Header,
                    });
                }
            }
        }
    } else {
        return Err(ImportError::file(name, "malformed PBF: the file is empty"));
    }
    let mut ext = LatLonBox::EMPTY;
    for blob in BlobReader::new(reopen()?) {
        let BlobDecode::OsmData(block) = blob.map_err(malformed)?.decode().map_err(malformed)?
        else {
            continue;
        };
        for group in block.groups() {
            for n in group.nodes() {
                ext.add(n.lat(), n.lon());
            }
            for n in group.dense_nodes() {
                ext.add(n.lat(), n.lon());
            }
            for w in group.ways() {
                for l in w.node_locations() {
                    ext.add(l.lat(), l.lon());
                }
            }
        }
    }
    // No node, or all on one line: no area.
    ext.is_valid()
        .then_some(ExtractBounds {
            bounds: ext,
            source: BoundsSource::Nodes,
        })
        .ok_or_else(|| {
            ImportError::file(
            name,
            "has no bounding box in its header and no node with a location: no data to plan over",
        )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name)
    }

    /// The pyrosm fixture's header box (issue 12 gives its data as lat 60.520–60.540,
    /// lon 26.930–26.970).
    #[test]
    fn header_box_of_the_pyrosm_fixture() {
        let b = osm_pbf_bounds(&data("pyrosm-test.osm.pbf")).unwrap();
        assert_eq!(b.source, BoundsSource::Header);
        let x = b.bounds;
        assert!((x.south_deg - 60.52).abs() < 0.005, "{x}");
        assert!((x.north_deg - 60.54).abs() < 0.005, "{x}");
        assert!((x.west_deg - 26.93).abs() < 0.005, "{x}");
        assert!((x.east_deg - 26.97).abs() < 0.005, "{x}");
    }

    /// `small.osm.pbf` (written by tests/data/make_small_pbf.py) has no header box: the nodes'
    /// extent is used: its roads' ends give 1.271–1.279 N and the west edge 103.795 E (way 301),
    /// building way 107, 20 km east, the east edge 104.0052 E.
    #[test]
    fn node_extent_without_a_header_box() {
        let b = osm_pbf_bounds(&data("small.osm.pbf")).unwrap();
        assert_eq!(b.source, BoundsSource::Nodes);
        let x = b.bounds;
        for (got, want) in [
            (x.south_deg, 1.271),
            (x.north_deg, 1.279),
            (x.west_deg, 103.795),
            (x.east_deg, 104.0052),
        ] {
            assert!((got - want).abs() < 1e-7, "{x}");
        }
    }

    #[test]
    fn bad_files_are_errors_naming_the_file() {
        let e = osm_pbf_bounds_bytes(b"", "empty.pbf").unwrap_err();
        assert_eq!(e.to_string(), "empty.pbf: malformed PBF: the file is empty");
        let e = osm_pbf_bounds_bytes(b"\x00\x00\x00\x05hello", "junk.pbf").unwrap_err();
        assert!(e.to_string().starts_with("junk.pbf: malformed PBF"), "{e}");
        let e = osm_pbf_bounds(Path::new("/nonexistent/x.osm.pbf")).unwrap_err();
        assert!(
            e.chain_message().contains("No such file"),
            "{}",
            e.chain_message()
        );
    }
}
