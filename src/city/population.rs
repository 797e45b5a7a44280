//! Population density from a raster (issue 12): a single-band lon/lat (EPSG:4326) grid the way
//! open population data comes (WorldPop, GHSL), read by [`super::raster`] and sampled per grid
//! column into [`PopulationColumns`].
//!
//! Per column, the value is that of the raster pixel containing the column centroid's lon/lat
//! (no interpolation: a population pixel is a count or an average over its area, not a point
//! sample of a smooth field). Its unit is given by the scenario ([`PopulationUnit`]): people per
//! km², or people per raster cell, divided by that cell's true area on the WGS84 ellipsoid
//! ([`wgs84_cell_area_m2`]).
//!
//! Where the raster says nothing the column keeps its district (or `[city.defaults]`) density:
//! columns whose centroid is outside the raster's extent, and pixels that are NODATA (the
//! `GDAL_NODATA` tag of a GeoTIFF, `NODATA_value` of an ESRI grid, NaN or ±inf) or negative (no
//! population is negative: GHSL and WorldPop mark "no data" with negative sentinels such as -200
//! and -99999). A raster that covers no column of the grid at all is an error (the wrong file
//! or region), and so is a density above [`MAX_DENSITY_PER_KM2`] (usually a per-km² raster
//! declared `per_cell`).

use super::error::ImportError;
use super::raster::{load_raster, Raster};
use super::PopulationColumns;
use crate::geo::{Ellipsoid, GeoFrame};
use crate::grid::GridSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a population raster's values count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PopulationUnit {
    /// People per km² (a density grid, e.g. WorldPop "population density").
    PerKm2,
    /// People per raster cell (a count grid, e.g. WorldPop "ppp" or GHSL GHS-POP): divided by the
    /// cell's area on the WGS84 ellipsoid at its latitude.
    PerCell,
}

/// The highest density accepted, people/km² (the range of `[city.defaults] population_density`):
/// the densest city blocks on Earth hold ~1e5/km²; more is a unit mistake.
pub const MAX_DENSITY_PER_KM2: f64 = 1e6;

/// How the raster met the grid, for the caller's report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PopulationReport {
    /// Columns whose density comes from the raster.
    pub columns_with_data: usize,
    /// Columns inside the raster's extent on a NODATA or negative pixel (district values kept).
    pub columns_nodata: usize,
    /// Columns whose centroid lies outside the raster (district values kept).
    pub columns_outside: usize,
}

/// Area of the lon/lat cell between latitudes `lat_south_deg` and `lat_north_deg` and
/// `dlon_deg` of longitude on the WGS84 ellipsoid, m²:
/// A = Δλ · b²/2 · [q(φ₂) − q(φ₁)], q(φ) = sin φ / (1 − e² sin² φ) + atanh(e sin φ) / e
/// (the closed form of ∫ M(φ) N(φ) cos φ dφ dλ, M and N the meridian and prime-vertical radii).
pub fn wgs84_cell_area_m2(lat_south_deg: f64, lat_north_deg: f64, dlon_deg: f64) -> f64 {
    let ell = Ellipsoid::WGS84;
    let e2 = ell.e2();
    let e = e2.sqrt();
    let b = ell.a * (1.0 - ell.f);
    let q = |lat_deg: f64| {
        let s = lat_deg.to_radians().sin();
        s / (1.0 - e2 * s * s) + (e * s).atanh() / e
    };
    dlon_deg.to_radians() * b * b / 2.0 * (q(lat_north_deg) - q(lat_south_deg))
}

/// Load a population raster (`.tif`/`.tiff` GeoTIFF or `.asc` ESRI grid, EPSG:4326) and sample it
/// per grid column.
pub fn load_population(
    path: &Path,
    unit: PopulationUnit,
    frame: &GeoFrame,
    grid: &GridSpec,
) -> Result<(PopulationColumns, PopulationReport), ImportError> {
    let r = load_raster(path)?;
    sample_population(&r, unit, frame, grid, &path.display().to_string())
}

/// Sample a population raster per grid column (see the module documentation).
pub fn sample_population(
    raster: &Raster,
    unit: PopulationUnit,
    frame: &GeoFrame,
    grid: &GridSpec,
    source_name: &str,
) -> Result<(PopulationColumns, PopulationReport), ImportError> {
    let file = source_name;
    let mut report = PopulationReport::default();
    let mut density = vec![None; grid.columns()];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let (e, n) = grid.column_centroid(i, j);
            let (lon, lat) = frame.local_to_lonlat(e, n);
            let Some((c, r)) = raster.pixel_containing(lon, lat) else {
                report.columns_outside += 1;
                continue;
            };
            let v = raster.at(c, r);
            if raster.is_nodata(v) || v < 0.0 {
                report.columns_nodata += 1;
                continue;
            }
            let per_km2 = match unit {
                PopulationUnit::PerKm2 => v,
                PopulationUnit::PerCell => {
                    let (south, north) = raster.row_lat_bounds_deg(r);
                    v / (wgs84_cell_area_m2(south, north, raster.dlon_deg) * 1e-6)
                }
            };
            if per_km2 > MAX_DENSITY_PER_KM2 {
                let unit_hint = match unit {
                    PopulationUnit::PerCell => {
                        " (is it a per-km² raster? set population_unit = \"per_km2\")"
                    }
                    PopulationUnit::PerKm2 => "",
                };
                return Err(ImportError::file(
                    file,
                    format!(
                        "pixel (col {c}, row {r}) near lon {lon:.6}, lat {lat:.6}: {v} gives {per_km2:.0} people/km², above {MAX_DENSITY_PER_KM2:e}{unit_hint}"
                    ),
                ));
            }
            report.columns_with_data += 1;
            density[j * grid.nx + i] = Some(per_km2);
        }
    }
    if report.columns_outside == grid.columns() {
        let (lon0, lat0) = frame.local_to_lonlat(0.0, 0.0);
        return Err(ImportError::file(
            file,
            format!(
                "raster (lon {:.6}..{:.6}, lat {:.6}..{:.6}) covers no column of the grid (origin lon {lon0:.6}, lat {lat0:.6})",
                raster.west_deg,
                raster.east_deg(),
                raster.south_deg(),
                raster.north_deg
            ),
        ));
    }
    Ok((
        PopulationColumns {
            density_per_km2: density,
        },
        report,
    ))
}

#[cfg(test)]
mod tests {
    use super::super::raster::fixtures::{frame, grid, GeoTiff};
    use super::super::raster::read_geotiff;
    use super::*;
    use std::io::Cursor;

    /// Reference areas from the closed form evaluated with 40-digit arithmetic (mpmath), and the
    /// same to 1e-30 by numerical quadrature of M(φ) N(φ) cos φ.
    #[test]
    fn cell_areas_on_the_ellipsoid() {
        let d = 1.0 / 120.0; // 30 arc-seconds (GHSL / WorldPop 1 km grids)
        let cases = [
            (60.525, d, 424_843.650_505_362_9),
            (0.0, d, 854_796.669_240_228_4),
            (1.2, d / 10.0, 8_546.140_927_885_118),
        ];
        for (lat, dd, want) in cases {
            let a = wgs84_cell_area_m2(lat, lat + dd, dd);
            assert!((a - want).abs() <= 1e-9 * want, "lat {lat}: {a} vs {want}");
        }
        // Symmetric about the equator; the whole ellipsoid is 4π·(6371007.2 m)² (authalic radius).
        assert!(
            (wgs84_cell_area_m2(-10.0, -9.0, 1.0) - wgs84_cell_area_m2(9.0, 10.0, 1.0)).abs()
                < 1e-3
        );
        let all = wgs84_cell_area_m2(-90.0, 90.0, 360.0);
        let want = 4.0 * std::f64::consts::PI * 6_371_007.180_9f64.powi(2);
        assert!((all - want).abs() < 1e-9 * want, "{all} vs {want}");
    }

    /// A 16 × 16 raster of 0.0005° pixels starting two pixels west and south of the grid origin
    /// (lon 103.8, lat 1.27): the 600 m grid (0.0054° × 0.0054°) lies inside.
    fn raster(values: impl Fn(usize, usize) -> f64) -> GeoTiff {
        let (nc, nr, d) = (16u32, 16u32, 0.0005);
        let vals = (0..nr as usize)
            .flat_map(|r| (0..nc as usize).map(move |c| (c, r)))
            .map(|(c, r)| values(c, r))
            .collect();
        GeoTiff::new(nc, nr, 103.799, 1.27 + 14.0 * d, d, vals)
    }

    fn sample(
        t: &GeoTiff,
        unit: PopulationUnit,
    ) -> Result<(PopulationColumns, PopulationReport), ImportError> {
        let r = read_geotiff(Cursor::new(t.bytes()), "pop.tif").unwrap();
        sample_population(&r, unit, &frame(), &grid(), "pop.tif")
    }

    #[test]
    fn per_km2_is_taken_as_is_per_cell_is_divided_by_the_true_area() {
        let t = raster(|c, r| (100 * r + c) as f64);
        let (p, rep) = sample(&t, PopulationUnit::PerKm2).unwrap();
        assert_eq!(
            rep,
            PopulationReport {
                columns_with_data: 36,
                columns_nodata: 0,
                columns_outside: 0
            }
        );
        let (g, f) = (grid(), frame());
        for j in 0..g.ny {
            for i in 0..g.nx {
                let (e, n) = g.column_centroid(i, j);
                let (lon, lat) = f.local_to_lonlat(e, n);
                let c = ((lon - 103.799) / 0.0005).floor();
                let r = ((1.277 - lat) / 0.0005).floor();
                assert_eq!(p.density_per_km2[j * g.nx + i], Some(100.0 * r + c));
            }
        }
        // Per cell: column (0, 0)'s centroid (50 m E, 50 m N of the origin: lon 103.80045,
        // lat 1.27045) is in pixel (col 2, row 13) of value 1302, between 1.2700 and 1.2705 N.
        // That cell's area by hand (the closed form in 40-digit arithmetic, mpmath):
        // 3 076.532 037 871 m² (55.66 m × 55.27 m), so 1302 people are 423 203.78… per km².
        let (p, _) = sample(&t, PopulationUnit::PerCell).unwrap();
        let area_m2 = 3_076.532_037_871_466;
        assert!((wgs84_cell_area_m2(1.27, 1.2705, 0.0005) - area_m2).abs() < 1e-8 * area_m2);
        let want = 1302.0 / (area_m2 * 1e-6);
        assert!((want - 423_203.78).abs() < 0.01, "{want}");
        let got = p.density_per_km2[0].unwrap();
        assert!((got - want).abs() < 1e-8 * want, "{got} vs {want}");
    }

    #[test]
    fn nodata_negative_and_outside_keep_the_district_values() {
        // Grid columns i = 0, 1, 2, 3, 4, 5 have their centroids in pixel columns 2, 4, 6, 8,
        // 10, 11. NODATA (the GDAL_NODATA tag, -9999) in pixel column 2, a negative sentinel
        // (-200, GHSL's) in 4, NaN in 6; the rest 500.
        let t = raster(|c, _| match c {
            2 => -9999.0,
            4 => -200.0,
            6 => f64::NAN,
            _ => 500.0,
        });
        let (p, rep) = sample(&t, PopulationUnit::PerKm2).unwrap();
        assert_eq!(
            rep,
            PopulationReport {
                columns_with_data: 18,
                columns_nodata: 18,
                columns_outside: 0
            }
        );
        let g = grid();
        for col in 0..g.columns() {
            let want = if col % g.nx < 3 { None } else { Some(500.0) };
            assert_eq!(p.density_per_km2[col], want, "column {col}");
        }
        // A raster of 9 pixel columns (east edge lon 103.8035) covers grid columns i = 0..=3;
        // i = 4, 5 are outside.
        let west = GeoTiff::new(9, 16, 103.799, 1.277, 0.0005, vec![10.0; 9 * 16]);
        let (p, rep) = sample(&west, PopulationUnit::PerKm2).unwrap();
        assert_eq!(
            (rep.columns_with_data, rep.columns_outside),
            (24, 12),
            "{rep:?}"
        );
        assert_eq!(
            (p.density_per_km2[3], p.density_per_km2[4]),
            (Some(10.0), None)
        );
    }

    #[test]
    fn errors() {
        // Nowhere near the grid.
        let far = GeoTiff::new(4, 4, 10.0, 50.0, 0.01, vec![1.0; 16]);
        let e = sample(&far, PopulationUnit::PerKm2)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("pop.tif: raster (lon 10.000000..10.040000")
                && e.contains("covers no column"),
            "{e}"
        );
        // A density grid declared per cell: 50 000/km² per 0.003 km² cell is 1.6e7/km².
        let t = raster(|_, _| 50_000.0);
        let e = sample(&t, PopulationUnit::PerCell).unwrap_err().to_string();
        assert!(
            e.contains("above 1e6") && e.contains("population_unit = \"per_km2\""),
            "{e}"
        );
        assert!(!e.contains('\n'));
    }
}
