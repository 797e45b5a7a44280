//! Terrain (SPEC §2): ground elevation AMSL from an ESRI ASCII grid (`.asc`) or a single-band
//! GeoTIFF, both in lon/lat degrees (EPSG:4326), sampled per grid column into [`Terrain`].
//!
//! Sampling (per column, index `j * nx + i`):
//! - `centroid_amsl_m`: bilinear between pixel centres at the column centroid's lon/lat;
//! - `min_amsl_m` / `max_amsl_m`: over every pixel whose centre falls inside the column square,
//!   the bilinear values at the column's four corners, and the centroid value, so columns smaller
//!   than a pixel still get sensible bounds.
//!
//! Bilinear interpolation is between pixel centres; in the outer half pixel (between the last
//! centre and the raster edge) the edge pixels' values are held constant. The raster must cover
//! the whole grid rectangle (every column corner inside the raster's extent), and no pixel used
//! for the grid may be NODATA (or NaN): both are errors naming the file and the place.

use super::error::ImportError;
use super::raster::{load_raster, Raster};
use super::Terrain;
use crate::geo::GeoFrame;
use crate::grid::GridSpec;
use std::path::Path;

/// Load and sample a terrain file for a grid.
pub fn load_terrain(
    path: &Path,
    frame: &GeoFrame,
    grid: &GridSpec,
) -> Result<Terrain, ImportError> {
    let r = load_raster(path)?;
    sample_terrain(&r, frame, grid, &path.display().to_string())
}

/// Sample a raster per grid column (see the module documentation).
pub fn sample_terrain(
    raster: &Raster,
    frame: &GeoFrame,
    grid: &GridSpec,
    source_name: &str,
) -> Result<Terrain, ImportError> {
    let file = source_name;
    let (nx, ny, l) = (grid.nx, grid.ny, grid.l_xy_m);
    // Corners first: they prove coverage (the grid rectangle is convex and the raster extent a
    // lon/lat rectangle, so checking the grid's boundary corners is enough to within curvature;
    // every corner of every column is checked anyway).
    let mut corners = vec![0.0; (nx + 1) * (ny + 1)];
    let mut lon_min = f64::INFINITY;
    let mut lon_max = f64::NEG_INFINITY;
    let mut lat_min = f64::INFINITY;
    let mut lat_max = f64::NEG_INFINITY;
    for cj in 0..=ny {
        for ci in 0..=nx {
            let (e, n) = (ci as f64 * l, cj as f64 * l);
            let (lon, lat) = frame.local_to_lonlat(e, n);
            lon_min = lon_min.min(lon);
            lon_max = lon_max.max(lon);
            lat_min = lat_min.min(lat);
            lat_max = lat_max.max(lat);
            if !raster.covers(lon, lat) {
                return Err(ImportError::file(
                    file,
                    format!(
                        "raster (lon {:.6}..{:.6}, lat {:.6}..{:.6}) does not cover the grid: corner ({e} m E, {n} m N) at lon {lon:.6}, lat {lat:.6} is outside",
                        raster.west_deg,
                        raster.east_deg(),
                        raster.south_deg(),
                        raster.north_deg
                    ),
                ));
            }
            corners[cj * (nx + 1) + ci] = raster
                .sample(lon, lat)
                .map_err(|e| ImportError::sample(file, e))?;
        }
    }
    let mut centroid = vec![0.0; nx * ny];
    let mut min = vec![f64::INFINITY; nx * ny];
    let mut max = vec![f64::NEG_INFINITY; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let (e, n) = grid.column_centroid(i, j);
            let (lon, lat) = frame.local_to_lonlat(e, n);
            let c = raster
                .sample(lon, lat)
                .map_err(|e| ImportError::sample(file, e))?;
            let col = j * nx + i;
            centroid[col] = c;
            let mut lo = c;
            let mut hi = c;
            for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let v = corners[(j + dj) * (nx + 1) + i + di];
                lo = lo.min(v);
                hi = hi.max(v);
            }
            min[col] = lo;
            max[col] = hi;
        }
    }
    // Pixel centres inside the grid's lon/lat bounding box (one pixel of slack).
    let c_from = (((lon_min - raster.west_deg) / raster.dlon_deg).floor() - 1.0).max(0.0) as usize;
    let c_to = (((lon_max - raster.west_deg) / raster.dlon_deg).ceil() + 1.0)
        .min(raster.ncols as f64) as usize;
    let r_from = (((raster.north_deg - lat_max) / raster.dlat_deg).floor() - 1.0).max(0.0) as usize;
    let r_to = (((raster.north_deg - lat_min) / raster.dlat_deg).ceil() + 1.0)
        .min(raster.nrows as f64) as usize;
    let (xm, ym) = (grid.x_m(), grid.y_m());
    for r in r_from..r_to {
        let lat = raster.north_deg - (r as f64 + 0.5) * raster.dlat_deg;
        for c in c_from..c_to {
            let lon = raster.west_deg + (c as f64 + 0.5) * raster.dlon_deg;
            let (e, n) = frame.lonlat_to_local(lon, lat);
            if !(e >= 0.0 && e < xm && n >= 0.0 && n < ym) {
                continue;
            }
            let v = raster.at(c, r);
            if raster.is_nodata(v) {
                return Err(ImportError::file(
                    file,
                    format!("NODATA at pixel (col {c}, row {r}), lon {lon:.7}, lat {lat:.7}, inside the grid ({e:.1} m E, {n:.1} m N)"),
                ));
            }
            let col = ((n / l) as usize).min(ny - 1) * nx + ((e / l) as usize).min(nx - 1);
            min[col] = min[col].min(v);
            max[col] = max[col].max(v);
        }
    }
    Ok(Terrain {
        centroid_amsl_m: centroid,
        min_amsl_m: min,
        max_amsl_m: max,
    })
}

#[cfg(test)]
mod tests {
    use super::super::raster::fixtures::{frame, grid, plane, plane_asc, plane_tiff};
    use super::super::raster::{parse_asc, read_geotiff};
    use super::*;
    use std::io::Cursor;

    fn check_plane(t: &Terrain) {
        let (f, g) = (frame(), grid());
        assert_eq!(t.centroid_amsl_m.len(), 36);
        for j in 0..g.ny {
            for i in 0..g.nx {
                let (e, n) = g.column_centroid(i, j);
                let (lon, lat) = f.local_to_lonlat(e, n);
                let col = j * g.nx + i;
                assert!((t.centroid_amsl_m[col] - plane(lon, lat)).abs() < 1e-6);
                // The plane rises to the north-east: min at the SW corner, max at the NE corner.
                let (lon0, lat0) = f.local_to_lonlat(e - 50.0, n - 50.0);
                let (lon1, lat1) = f.local_to_lonlat(e + 50.0, n + 50.0);
                assert!(
                    (t.min_amsl_m[col] - plane(lon0, lat0)).abs() < 1e-6,
                    "{} {}",
                    t.min_amsl_m[col],
                    plane(lon0, lat0)
                );
                assert!((t.max_amsl_m[col] - plane(lon1, lat1)).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn asc_plane_is_sampled_exactly() {
        for center in [false, true] {
            let r = parse_asc(&plane_asc(center), "dem.asc").unwrap();
            assert!((r.west_deg - 103.79).abs() < 1e-12 && (r.north_deg - 1.29).abs() < 1e-12);
            check_plane(&sample_terrain(&r, &frame(), &grid(), "dem.asc").unwrap());
        }
    }

    #[test]
    fn pixels_inside_a_column_count_for_min_max() {
        // A single spike inside column (2, 3): the column's max is the spike itself (bilinear
        // samples alone would blur it); far columns do not see it.
        let mut r = parse_asc(&plane_asc(false), "dem.asc").unwrap();
        for v in r.data.iter_mut() {
            *v = 5.0;
        }
        let (lon, lat) = frame().local_to_lonlat(250.0, 350.0);
        let c = ((lon - r.west_deg) / r.dlon_deg) as usize;
        let row = ((r.north_deg - lat) / r.dlat_deg) as usize;
        r.data[row * r.ncols + c] = 99.0;
        let t = sample_terrain(&r, &frame(), &grid(), "dem.asc").unwrap();
        assert_eq!(t.max_amsl_m[3 * 6 + 2], 99.0);
        assert!(t.min_amsl_m[3 * 6 + 2] < 99.0);
        assert_eq!(t.max_amsl_m[0], 5.0);
    }

    #[test]
    fn coverage_and_nodata_are_errors() {
        // Raster ends at lon 103.803: the 600 m grid reaches lon ~103.8054.
        let small = "ncols 3\nnrows 3\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.001\n1 1 1\n1 1 1\n1 1 1\n";
        let r = parse_asc(small, "dem.asc").unwrap();
        let e = sample_terrain(&r, &frame(), &grid(), "dem.asc")
            .unwrap_err()
            .chain_message();
        assert!(
            e.starts_with("dem.asc: raster") && e.contains("does not cover the grid"),
            "{e}"
        );
        let mut r = parse_asc(&plane_asc(false), "dem.asc").unwrap();
        let (lon, lat) = frame().local_to_lonlat(310.0, 220.0);
        let c = ((lon - r.west_deg) / r.dlon_deg) as usize;
        let row = ((r.north_deg - lat) / r.dlat_deg) as usize;
        r.data[row * r.ncols + c] = -9999.0;
        let e = sample_terrain(&r, &frame(), &grid(), "dem.asc")
            .unwrap_err()
            .chain_message();
        assert!(e.contains("NODATA"), "{e}");
        // NODATA outside the grid is fine.
        let mut r = parse_asc(&plane_asc(false), "dem.asc").unwrap();
        r.data[0] = -9999.0;
        sample_terrain(&r, &frame(), &grid(), "dem.asc").unwrap();
    }

    #[test]
    fn geotiff_plane_is_sampled() {
        let r = read_geotiff(Cursor::new(plane_tiff(false, false, 4326)), "dem.tif").unwrap();
        check_plane(&sample_terrain(&r, &frame(), &grid(), "dem.tif").unwrap());
        let f = read_geotiff(Cursor::new(plane_tiff(true, false, 4326)), "dem.tif").unwrap();
        let t = sample_terrain(&f, &frame(), &grid(), "dem.tif").unwrap();
        assert!(t.centroid_amsl_m.iter().all(|v| (10.0..200.0).contains(v)));
    }
}
