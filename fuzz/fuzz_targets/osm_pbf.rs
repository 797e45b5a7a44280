//! `.osm.pbf` reader. Invariants: an import that succeeds holds finite coordinates, finite
//! non-negative heights, polygons with at least 3 distinct vertices, roads with at least 2
//! points, and only features touching the grid grown by the margin; the report's counts are
//! consistent (nothing kept when no element was read).
#![no_main]

use geo::{CoordsIter, Intersects, Rect};
use libfuzzer_sys::fuzz_target;
use riskroute::city::osm::{load_osm_pbf_bytes, OsmOptions};
use riskroute::geo::{GeoFrame, LatLonAlt};

/// libFuzzer's panic hook aborts on every panic; let through (quietly) the ones the reader
/// catches inside the osmpbf decoder and reports as a malformed file.
fn install_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let fuzzer_hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !riskroute::city::osm::in_guarded_decode() {
                fuzzer_hook(info);
            }
        }));
    });
}

fuzz_target!(|data: &[u8]| {
    install_hook();
    // The fixture's frame (tests/data/small.osm.pbf lies around 1.27 N, 103.80 E).
    let frame = GeoFrame::new(LatLonAlt {
        lat_deg: 1.27,
        lon_deg: 103.8,
        alt_m: 0.0,
    });
    let opts = OsmOptions {
        default_building_height_m: 10.0,
        x_m: 6000.0,
        y_m: 6000.0,
        margin_m: 1000.0,
    };
    let (parts, report) = match load_osm_pbf_bytes(data, "fuzz.osm.pbf", &frame, &opts) {
        Ok(r) => r,
        Err(e) => {
            let m = e.chain_message();
            assert!(m.starts_with("fuzz.osm.pbf: "), "{m}");
            assert!(!m.contains('\n'), "{m:?}");
            return;
        }
    };
    let grown = Rect::new((-1000.0, -1000.0), (7000.0, 7000.0)).to_polygon();
    for b in &parts.buildings {
        assert!(b.height_m.is_finite() && b.height_m >= 0.0, "{b:?}");
        assert!(b
            .footprint
            .coords_iter()
            .all(|c| c.x.is_finite() && c.y.is_finite()));
        assert!(b.footprint.0.iter().all(|p| p.exterior().0.len() >= 3));
        assert!(
            b.footprint.intersects(&grown),
            "building outside the kept area"
        );
    }
    for a in &parts.amenities {
        assert!(a.pos.x().is_finite() && a.pos.y().is_finite(), "{a:?}");
        assert!(a.pos.intersects(&grown));
    }
    for r in &parts.roads {
        assert!(r.line.0.len() >= 2);
        assert!(r
            .line
            .coords_iter()
            .all(|c| c.x.is_finite() && c.y.is_finite()));
        assert!(r.line.intersects(&grown));
    }
    assert!(parts.no_fly.is_empty() && parts.districts.is_empty());
    if report.nodes == 0 && report.ways == 0 {
        assert!(parts.buildings.is_empty() && parts.roads.is_empty() && parts.amenities.is_empty());
    }
});
