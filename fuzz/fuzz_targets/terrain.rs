//! Rasters (terrain, population): the ESRI ASCII grid reader (streamed, `read_asc`) and the GeoTIFF reader
//! (`read_geotiff`); the first byte picks which. Invariants: errors (with their sources) are one
//! line naming the file; an accepted raster has ≥ 1 × 1 pixels, exactly ncols·nrows values, a finite positive
//! pixel size, a finite origin and a lon/lat extent; an accepted ASCII grid written back
//! (shortest round-trip decimals) reads to the same raster. libFuzzer's `-malloc_limit_mb`
//! turns an allocation that the input does not justify into a crash.
#![no_main]

use libfuzzer_sys::fuzz_target;
use riskroute::city::raster::{read_asc, read_geotiff, Raster};

fn check(r: &Raster) {
    assert!(r.ncols >= 1 && r.nrows >= 1);
    assert_eq!(r.data.len(), r.ncols * r.nrows);
    assert!(r.dlon_deg.is_finite() && r.dlon_deg > 0.0);
    assert!(r.dlat_deg.is_finite() && r.dlat_deg > 0.0);
    assert!(r.west_deg.is_finite() && r.north_deg.is_finite());
    assert!(r.west_deg >= -180.0 - 1e-9 && r.north_deg <= 90.0 + 1e-9);
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

fn write_asc(r: &Raster) -> String {
    let mut s = format!(
        "ncols {}\nnrows {}\nxllcorner {:?}\nyllcorner {:?}\ndx {:?}\ndy {:?}\n",
        r.ncols,
        r.nrows,
        r.west_deg,
        r.north_deg - r.nrows as f64 * r.dlat_deg,
        r.dlon_deg,
        r.dlat_deg
    );
    if let Some(nd) = r.nodata {
        s += &format!("NODATA_value {nd:?}\n");
    }
    for row in r.data.chunks(r.ncols) {
        let line: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
        s += &line.join(" ");
        s.push('\n');
    }
    s
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    if which & 1 == 0 {
        match read_asc(rest, "dem.asc") {
            Ok(r) => {
                check(&r);
                let back = read_asc(write_asc(&r).as_bytes(), "back.asc")
                    .unwrap_or_else(|e| panic!("written-back grid refused: {e}"));
                assert_eq!((back.ncols, back.nrows), (r.ncols, r.nrows));
                assert!(r.data.iter().zip(&back.data).all(|(a, b)| same(*a, *b)));
            }
            Err(e) => {
                let m = e.chain_message();
                assert!(!m.contains('\n') && m.starts_with("dem.asc"), "{m:?}");
            }
        }
    } else {
        match read_geotiff(std::io::Cursor::new(rest), "dem.tif") {
            Ok(r) => check(&r),
            Err(e) => {
                let m = e.chain_message();
                assert!(!m.contains('\n') && m.starts_with("dem.tif"), "{m:?}");
            }
        }
    }
});
