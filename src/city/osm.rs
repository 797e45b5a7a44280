//! OpenStreetMap `.osm.pbf` import (SPEC §2) with the `osmpbf` crate, streamed blob by blob.
//!
//! What becomes what:
//! - **buildings**: closed ways with `building=*` (not `no`), and `type=multipolygon` relations
//!   with `building=*`: outer member ways are joined into rings; inner rings become holes of the
//!   outer ring that contains them, when they close (otherwise they are dropped and the building
//!   is solid, the safe side for obstacles). Height from `height`, else `building:height`, else
//!   `building:levels` × 3.0 m, else the default; a tag that does not parse as a non-negative
//!   number (`height=tall`) is ignored and the next rule applies (counted in
//!   [`OsmReport::bad_tags`]), since OSM data is messy and one bad tag must not stop an import;
//! - **amenities**: nodes, and ways (their centroid), with `amenity=*` or `shop=*` (kind
//!   `<amenity>` or `shop:<shop>`); a building way can also be an amenity;
//! - **roads**: ways with `highway=*` of a vehicle class
//!   ([`crate::city::tags::is_vehicle_highway`]), not `area=yes`.
//!
//! Clipping: only nodes inside the lon/lat bounding box of the grid rectangle grown by
//! `margin_m` are kept (so memory follows the grid, not the extract); features are then kept when
//! they intersect that grown rectangle ([`CityParts::clip_to_grid`]), whole, not cut. A road
//! leaving the bounding box is split into its runs of kept nodes (so it is, in effect, cut at the
//! box, far enough from the grid not to matter); a building or amenity way wholly outside the box
//! counts as clipped, one with only some nodes outside is dropped (counted in
//! [`OsmReport::incomplete`]).
//!
//! The file is read twice, each time streamed: first the relations (to learn which untagged ways
//! are multipolygon members), then nodes and ways. Nodes must come before ways, as in every
//! sorted extract (Geofabrik, `osmium sort`); otherwise the import stops with an error that says
//! so. Ways with embedded node locations (`LocationsOnWays`) are read without the nodes.

use super::error::ImportError;
use super::parts::{distinct, CityParts};
use super::tags::{self, is_vehicle_highway, parse_height};
use super::{Amenity, Building, Road};
use crate::geo::GeoFrame;
use geo::{Centroid, Contains, Coord, LineString, MultiPoint, MultiPolygon, Point, Polygon};
use osmpbf::{Element, ElementReader, RelMemberType};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// Options of [`load_osm_pbf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OsmOptions {
    /// Height of a building with no usable height tag, metres.
    pub default_building_height_m: f64,
    /// Grid extent east, metres.
    pub x_m: f64,
    /// Grid extent north, metres.
    pub y_m: f64,
    /// Features within this distance of the grid are kept (see
    /// [`crate::city::parts::RECOMMENDED_CLIP_MARGIN_M`]).
    pub margin_m: f64,
}

/// What the import saw, for the caller's report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OsmReport {
    /// Nodes read (all, before the bounding-box filter).
    pub nodes: u64,
    /// Ways read.
    pub ways: u64,
    /// Relations read.
    pub relations: u64,
    /// Buildings/amenities dropped because some (not all) of their nodes lie outside the kept box
    /// or are missing from the file, or a multipolygon's outer ring does not close.
    pub incomplete: usize,
    /// Height tags ignored because they did not parse as a non-negative number.
    pub bad_tags: usize,
    /// Features dropped by the clip to the grid (plus margin), including ways wholly outside the
    /// kept box.
    pub clipped: usize,
}

struct BuildingRel {
    height_m: f64,
    amenity: Option<String>,
    outer: Vec<i64>,
    inner: Vec<i64>,
}

fn tag<'a>(tags: &'a [(&'a str, &'a str)], key: &str) -> Option<&'a str> {
    tags.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
}

fn is_building(tags: &[(&str, &str)]) -> bool {
    tag(tags, "building").is_some_and(tags::is_building_value)
}

fn amenity_kind(tags: &[(&str, &str)]) -> Option<String> {
    tags::amenity_kind(|k| tag(tags, k))
}

/// Height by SPEC §2's rule order, leniently: a tag that does not parse as a number ≥ 0 is
/// skipped (counted in `bad`) and the next rule applies. Heights may carry units (`"12 m"`),
/// levels are plain numbers.
fn height(tags: &[(&str, &str)], default_m: f64, bad: &mut usize) -> f64 {
    let [_, _, levels_key] = tags::BUILDING_HEIGHT_KEYS;
    let read = |key: &'static str| -> Result<Option<f64>, std::convert::Infallible> {
        let Some(v) = tag(tags, key) else {
            return Ok(None);
        };
        let parsed = if key == levels_key {
            v.trim().replace(',', ".").parse::<f64>().ok()
        } else {
            parse_height(v)
        };
        match parsed {
            Some(h) if h.is_finite() && h >= 0.0 => Ok(Some(h)),
            _ => {
                *bad += 1;
                Ok(None)
            }
        }
    };
    match tags::building_height(read, default_m) {
        Ok(h) => h,
        Err(never) => match never {},
    }
}

/// Load the buildings, amenities and roads of an `.osm.pbf` file that lie on (or within
/// `margin_m` of) the grid.
pub fn load_osm_pbf(
    path: &Path,
    frame: &GeoFrame,
    opts: &OsmOptions,
) -> Result<(CityParts, OsmReport), ImportError> {
    let file = path.display().to_string();
    load_osm_pbf_from(&file, || ElementReader::from_path(path), frame, opts)
}

/// [`load_osm_pbf`] from bytes in memory (tests and fuzzing); `source_name` names them in errors.
pub fn load_osm_pbf_bytes(
    bytes: &[u8],
    source_name: &str,
    frame: &GeoFrame,
    opts: &OsmOptions,
) -> Result<(CityParts, OsmReport), ImportError> {
    load_osm_pbf_from(
        source_name,
        || Ok(ElementReader::new(std::io::Cursor::new(bytes))),
        frame,
        opts,
    )
}

/// The import over a source that can be opened twice (once per pass).
fn load_osm_pbf_from<R: std::io::Read + Send>(
    file: &str,
    open_reader: impl Fn() -> Result<ElementReader<R>, osmpbf::Error>,
    frame: &GeoFrame,
    opts: &OsmOptions,
) -> Result<(CityParts, OsmReport), ImportError> {
    let open = || open_reader().map_err(|source| ImportError::pbf(file, "cannot read", source));
    tags::check_default_building_height(file, opts.default_building_height_m)?;
    let mut report = OsmReport::default();

    // Pass 1: building multipolygon relations.
    let mut rels: Vec<BuildingRel> = Vec::new();
    let mut bad_tags = 0usize;
    let reader = open()?;
    guarded(file, || {
        reader.for_each(|el| {
            if let Element::Relation(r) = el {
                report.relations += 1;
                let tags: Vec<(&str, &str)> = r.tags().collect();
                if tag(&tags, "type") != Some("multipolygon") || !is_building(&tags) {
                    return;
                }
                let mut rel = BuildingRel {
                    height_m: height(&tags, opts.default_building_height_m, &mut bad_tags),
                    amenity: amenity_kind(&tags),
                    outer: Vec::new(),
                    inner: Vec::new(),
                };
                for m in r.members() {
                    if m.member_type != RelMemberType::Way {
                        continue;
                    }
                    match m.role() {
                        Ok("inner") => rel.inner.push(m.member_id),
                        _ => rel.outer.push(m.member_id),
                    }
                }
                rels.push(rel);
            }
        })
    })?
    .map_err(|source| ImportError::pbf(file, "malformed PBF", source))?;
    let members: HashSet<i64> = rels
        .iter()
        .flat_map(|r| r.outer.iter().chain(&r.inner).copied())
        .collect();

    // The kept box, in lon/lat: the grown grid rectangle's boundary, sampled, plus slack.
    let m = opts.margin_m;
    let (mut lon0, mut lon1, mut lat0, mut lat1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in 0..=16 {
        let t = s as f64 / 16.0;
        let (w, e, so, no) = (-m, opts.x_m + m, -m, opts.y_m + m);
        for (x, y) in [
            (w + t * (e - w), so),
            (w + t * (e - w), no),
            (w, so + t * (no - so)),
            (e, so + t * (no - so)),
        ] {
            let (lon, lat) = frame.local_to_lonlat(x, y);
            lon0 = lon0.min(lon);
            lon1 = lon1.max(lon);
            lat0 = lat0.min(lat);
            lat1 = lat1.max(lat);
        }
    }
    let slack = 1e-4;
    let in_box = |lon: f64, lat: f64| {
        lon >= lon0 - slack && lon <= lon1 + slack && lat >= lat0 - slack && lat <= lat1 + slack
    };

    // Pass 2: nodes, then ways.
    let mut parts = CityParts::default();
    let mut nodes: HashMap<i64, Coord<f64>> = HashMap::new();
    let mut member_ways: HashMap<i64, Vec<i64>> = HashMap::new();
    let mut member_locs: HashMap<i64, Coord<f64>> = HashMap::new();
    let mut seen_way = false;
    let mut unsorted: Option<i64> = None;
    let mut incomplete = 0usize;
    let mut outside = 0usize;
    let dflt = opts.default_building_height_m;
    let on_node = |id: i64,
                   lon: f64,
                   lat: f64,
                   tags: Vec<(&str, &str)>,
                   nodes: &mut HashMap<i64, Coord<f64>>,
                   parts: &mut CityParts| {
        if !in_box(lon, lat) {
            return;
        }
        let (x, y) = frame.lonlat_to_local(lon, lat);
        nodes.insert(id, Coord { x, y });
        if tags.is_empty() {
            return;
        }
        match amenity_kind(&tags) {
            Some(kind) => parts.amenities.push(Amenity {
                kind,
                pos: Point::new(x, y),
            }),
            None => parts.skipped += 1,
        }
    };
    let reader = open()?;
    guarded(file, || {
        reader.for_each(|el| match el {
            Element::Node(n) => {
                report.nodes += 1;
                if seen_way && unsorted.is_none() {
                    unsorted = Some(n.id());
                }
                let tags: Vec<(&str, &str)> = n.tags().collect();
                on_node(n.id(), n.lon(), n.lat(), tags, &mut nodes, &mut parts);
            }
            Element::DenseNode(n) => {
                report.nodes += 1;
                if seen_way && unsorted.is_none() {
                    unsorted = Some(n.id());
                }
                let tags: Vec<(&str, &str)> = n.tags().collect();
                on_node(n.id(), n.lon(), n.lat(), tags, &mut nodes, &mut parts);
            }
            Element::Way(w) => {
                report.ways += 1;
                seen_way = true;
                let refs: Vec<i64> = w.refs().collect();
                let embedded: Vec<(f64, f64)> =
                    w.node_locations().map(|l| (l.lon(), l.lat())).collect();
                let coords: Vec<Option<Coord<f64>>> =
                    if !embedded.is_empty() && embedded.len() == refs.len() {
                        embedded
                            .iter()
                            .map(|&(lon, lat)| {
                                in_box(lon, lat).then(|| {
                                    let (x, y) = frame.lonlat_to_local(lon, lat);
                                    Coord { x, y }
                                })
                            })
                            .collect()
                    } else {
                        refs.iter().map(|r| nodes.get(r).copied()).collect()
                    };
                if members.contains(&w.id()) {
                    for (r, c) in refs.iter().zip(&coords) {
                        if let Some(c) = c {
                            member_locs.insert(*r, *c);
                        }
                    }
                    member_ways.insert(w.id(), refs.clone());
                }
                let tags: Vec<(&str, &str)> = w.tags().collect();
                if tags.is_empty() {
                    return;
                }
                let mut role = false;
                let closed = refs.len() >= 4 && refs.first() == refs.last();
                let complete = coords.iter().all(Option::is_some);
                let all: Vec<Coord<f64>> = coords.iter().flatten().copied().collect();
                let outside_box = all.is_empty();
                if is_building(&tags) && closed {
                    role = true;
                    if outside_box {
                        outside += 1;
                    } else if complete && distinct(&all) >= 3 {
                        let h = height(&tags, dflt, &mut bad_tags);
                        parts.buildings.push(Building {
                            footprint: MultiPolygon::new(vec![Polygon::new(
                                LineString::new(all.clone()),
                                vec![],
                            )]),
                            height_m: h,
                        });
                    } else {
                        incomplete += 1;
                    }
                }
                if let Some(kind) = amenity_kind(&tags) {
                    role = true;
                    if outside_box {
                        outside += 1;
                    } else if !complete {
                        incomplete += 1;
                    } else if let Some(c) = way_centroid(&all, closed) {
                        parts.amenities.push(Amenity { kind, pos: c });
                    }
                }
                if let Some(hw) = tag(&tags, "highway") {
                    if is_vehicle_highway(hw) && tag(&tags, "area") != Some("yes") {
                        role = true;
                        // Runs of consecutive kept nodes.
                        let mut run: Vec<Coord<f64>> = Vec::new();
                        for c in coords.iter().chain(std::iter::once(&None)) {
                            match c {
                                Some(c) => run.push(*c),
                                None => {
                                    if distinct(&run) >= 2 {
                                        parts.roads.push(Road {
                                            kind: hw.to_string(),
                                            line: LineString::new(run.clone()),
                                        });
                                    }
                                    run.clear();
                                }
                            }
                        }
                    }
                }
                if !role && !members.contains(&w.id()) {
                    parts.skipped += 1;
                }
            }
            Element::Relation(_) => {}
        })
    })?
    .map_err(|source| ImportError::pbf(file, "malformed PBF", source))?;
    if let Some(id) = unsorted {
        return Err(ImportError::file(
            file,
            format!("node {id} comes after ways: the file is not sorted (nodes, then ways, then relations); sort it with `osmium sort`"),
        ));
    }

    // Multipolygon buildings.
    for rel in &rels {
        let rings = |ids: &[i64]| -> Option<Vec<Vec<Coord<f64>>>> {
            let ways: Vec<Vec<i64>> = ids
                .iter()
                .map(|w| member_ways.get(w).cloned())
                .collect::<Option<_>>()?;
            let rings = join_rings(ways)?;
            rings
                .iter()
                .map(|r| {
                    r.iter()
                        .map(|n| member_locs.get(n).copied())
                        .collect::<Option<Vec<_>>>()
                })
                .collect()
        };
        let Some(outer) = rings(&rel.outer).filter(|o| !o.is_empty()) else {
            incomplete += 1;
            continue;
        };
        let mut polys: Vec<Polygon<f64>> = outer
            .into_iter()
            .filter(|r| distinct(r) >= 3)
            .map(|r| Polygon::new(LineString::new(r), vec![]))
            .collect();
        if polys.is_empty() {
            incomplete += 1;
            continue;
        }
        // Inner rings: only when they all close; each goes to the outer ring containing it.
        if let Some(inner) = rings(&rel.inner) {
            for r in inner.into_iter().filter(|r| distinct(r) >= 3) {
                let probe = Point::from(r[0]);
                if let Some(p) = polys.iter_mut().find(|p| p.contains(&probe)) {
                    p.interiors_push(LineString::new(r));
                }
            }
        }
        let footprint = MultiPolygon::new(polys);
        if let Some(kind) = rel.amenity.clone() {
            if let Some(c) = footprint.centroid() {
                parts.amenities.push(Amenity { kind, pos: c });
            }
        }
        parts.buildings.push(Building {
            footprint,
            height_m: rel.height_m,
        });
    }

    report.incomplete = incomplete;
    report.bad_tags = bad_tags;
    report.clipped = outside + parts.clip_to_grid(opts.x_m, opts.y_m, opts.margin_m);
    Ok((parts, report))
}

thread_local! {
    static GUARDED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// True while this thread runs the `osmpbf` decoder under [`guarded`]: a panic there is caught
/// and reported as a malformed file, so a panic hook may stay quiet (the binary's hook and the
/// fuzz target check this).
pub fn in_guarded_decode() -> bool {
    GUARDED.with(|g| g.get())
}

/// Run the `osmpbf` decoder, turning a panic inside it into a "malformed PBF" error. `osmpbf`
/// 0.3 unwraps protobuf enums, so a relation member of unknown type panics (fuzz finding, see
/// docs/FUZZING.md); a corrupt file must be bad input, not a crash.
fn guarded<T>(file: &str, f: impl FnOnce() -> T) -> Result<T, ImportError> {
    let was = GUARDED.with(|g| g.replace(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(was));
    r.map_err(|p| {
        let what = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "invalid data".into());
        ImportError::file(file, format!("malformed PBF: the decoder failed ({what})"))
    })
}

fn way_centroid(cs: &[Coord<f64>], closed: bool) -> Option<Point<f64>> {
    if closed && distinct(cs) >= 3 {
        Polygon::new(LineString::new(cs.to_vec()), vec![]).centroid()
    } else if cs.len() >= 2 {
        LineString::new(cs.to_vec()).centroid()
    } else {
        MultiPoint::from(cs.iter().map(|c| Point::from(*c)).collect::<Vec<_>>()).centroid()
    }
}

/// Join way node lists into closed rings by matching end nodes. `None` when a ring stays open.
fn join_rings(mut ways: Vec<Vec<i64>>) -> Option<Vec<Vec<i64>>> {
    let mut rings = Vec::new();
    while let Some(mut cur) = ways.pop() {
        loop {
            if cur.len() >= 4 && cur.first() == cur.last() {
                rings.push(cur);
                break;
            }
            let end = *cur.last()?;
            let pos = ways
                .iter()
                .position(|w| w.first() == Some(&end) || w.last() == Some(&end))?;
            let mut next = ways.swap_remove(pos);
            if next.first() != Some(&end) {
                next.reverse();
            }
            cur.extend_from_slice(&next[1..]);
        }
    }
    Some(rings)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLonAlt;
    use geo::Area;

    fn fixture() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small.osm.pbf")
    }

    fn opts() -> OsmOptions {
        OsmOptions {
            default_building_height_m: 10.0,
            x_m: 6000.0,
            y_m: 6000.0,
            margin_m: 1000.0,
        }
    }

    fn frame() -> GeoFrame {
        GeoFrame::new(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.80,
            alt_m: 0.0,
        })
    }

    #[test]
    fn small_fixture() {
        let (p, r) = load_osm_pbf(&fixture(), &frame(), &opts()).unwrap();
        let mut h: Vec<f64> = p.buildings.iter().map(|b| b.height_m).collect();
        h.sort_by(f64::total_cmp);
        // 101 height=25, 102 "12 m", 103 4 levels, 104 default, 108 "tall" → default, rel 201 18;
        // way 107 (20 km east) is clipped.
        assert_eq!(h, [10.0, 10.0, 12.0, 12.0, 18.0, 25.0]);
        assert_eq!(r.clipped, 1);
        assert_eq!(r.bad_tags, 1);
        assert_eq!(r.incomplete, 0);
        let rel = p.buildings.iter().find(|b| b.height_m == 18.0).unwrap();
        assert_eq!(rel.footprint.0.len(), 1);
        assert_eq!(
            rel.footprint.0[0].interiors().len(),
            1,
            "inner ring is a hole"
        );
        // 0.0006° outer (~66 m) minus 0.0002° inner (~22 m) squares.
        let a = rel.footprint.unsigned_area();
        assert!(
            (a - (66.4f64.powi(2) - 22.1f64.powi(2))).abs() < 60.0,
            "{a}"
        );
        let b101 = p.buildings.iter().find(|b| b.height_m == 25.0).unwrap();
        let c = b101.footprint.centroid().unwrap();
        let (ex, ny) = frame().lonlat_to_local(103.8051, 1.2751);
        assert!((c.x() - ex).abs() < 0.01 && (c.y() - ny).abs() < 0.01);

        let mut kinds: Vec<&str> = p.amenities.iter().map(|a| a.kind.as_str()).collect();
        kinds.sort();
        assert_eq!(kinds, ["hospital", "school", "shop:supermarket"]);
        let mut roads: Vec<&str> = p.roads.iter().map(|r| r.kind.as_str()).collect();
        roads.sort();
        assert_eq!(
            roads,
            ["primary", "residential"],
            "footway and area=yes service excluded"
        );
        assert!(p.roads.iter().all(|r| r.line.0.len() >= 2));
        assert_eq!(p.skipped, 3, "crossing node, footway, area=yes service");
        assert!(r.nodes > 30 && r.ways == 12 && r.relations == 1, "{r:?}");
    }

    #[test]
    fn bytes_entry_matches_the_file_entry() {
        let bytes = std::fs::read(fixture()).unwrap();
        let from_file = load_osm_pbf(&fixture(), &frame(), &opts()).unwrap();
        let from_bytes = load_osm_pbf_bytes(&bytes, "mem", &frame(), &opts()).unwrap();
        assert_eq!(from_file, from_bytes);
        let e = load_osm_pbf_bytes(&bytes[..100], "mem", &frame(), &opts()).unwrap_err();
        assert!(e.to_string().starts_with("mem: malformed PBF"), "{e}");
    }

    /// Regression (fuzzing the PBF reader): a relation member of unknown type made `osmpbf`
    /// panic; it is a malformed file.
    #[test]
    fn decoder_panic_is_a_malformed_file() {
        let bytes = std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data/fuzz-unknown-member-type.osm.pbf"),
        )
        .unwrap();
        let e = load_osm_pbf_bytes(&bytes, "f.osm.pbf", &frame(), &opts()).unwrap_err();
        assert!(e.to_string().starts_with("f.osm.pbf: malformed PBF"), "{e}");
        assert!(!in_guarded_decode());
    }

    #[test]
    fn margin_and_clip() {
        // A grid of 200 m × 200 m with no margin keeps only what touches it: the buildings near
        // (556 m, 553 m) are outside, the primary road (y ≈ 442 m) too.
        let o = OsmOptions {
            x_m: 200.0,
            y_m: 200.0,
            margin_m: 0.0,
            ..opts()
        };
        let (p, _) = load_osm_pbf(&fixture(), &frame(), &o).unwrap();
        assert!(
            p.buildings.is_empty() && p.amenities.is_empty() && p.roads.is_empty(),
            "{p:?}"
        );
    }

    #[test]
    fn errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("bad.osm.pbf");
        std::fs::write(&bad, b"\x00\x00\x00\x0dthis is not a pbf file at all").unwrap();
        let e = load_osm_pbf(&bad, &frame(), &opts())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(&format!("{}: malformed PBF", bad.display())),
            "{e}"
        );
        assert!(!e.contains('\n'));
        let missing = dir.path().join("missing.osm.pbf");
        let e = load_osm_pbf(&missing, &frame(), &opts())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(&format!("{}: cannot read", missing.display())),
            "{e}"
        );
    }

    #[test]
    fn rings_join_across_ways() {
        let r = join_rings(vec![vec![1, 2, 3], vec![5, 4, 3], vec![5, 6, 1]]).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].first(), r[0].last());
        assert_eq!(r[0].len(), 7);
        assert!(join_rings(vec![vec![1, 2, 3], vec![3, 4]]).is_none());
    }
}
