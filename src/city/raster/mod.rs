//! Lon/lat rasters (EPSG:4326) read from an ESRI ASCII grid ([`asc`]) or a single-band GeoTIFF
//! ([`geotiff`]): one reader for every raster input (terrain, population), which says what the
//! values mean.

pub mod asc;
#[cfg(test)]
pub(crate) mod fixtures;
pub mod geotiff;

pub use asc::{parse_asc, read_asc};
pub use geotiff::read_geotiff;

use super::error::ImportError;
use std::path::Path;

/// A north-up lon/lat raster of one band of values (elevations, population…).
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Columns (west → east).
    pub ncols: usize,
    /// Rows (north → south).
    pub nrows: usize,
    /// Longitude of the west edge of column 0, degrees.
    pub west_deg: f64,
    /// Latitude of the north edge of row 0, degrees.
    pub north_deg: f64,
    /// Pixel width, degrees of longitude.
    pub dlon_deg: f64,
    /// Pixel height, degrees of latitude.
    pub dlat_deg: f64,
    /// Values, row-major, row 0 the northernmost (in the unit of what the raster holds).
    pub data: Vec<f64>,
    /// The NODATA value, if any (NaN is always NODATA).
    pub nodata: Option<f64>,
}

impl Raster {
    /// Value of pixel (col, row).
    pub fn at(&self, col: usize, row: usize) -> f64 {
        self.data[row * self.ncols + col]
    }

    /// True for the NODATA value and for NaN / ±inf.
    pub fn is_nodata(&self, v: f64) -> bool {
        !v.is_finite() || self.nodata.is_some_and(|n| v == n)
    }

    /// East edge longitude.
    pub fn east_deg(&self) -> f64 {
        self.west_deg + self.ncols as f64 * self.dlon_deg
    }

    /// South edge latitude.
    pub fn south_deg(&self) -> f64 {
        self.north_deg - self.nrows as f64 * self.dlat_deg
    }

    /// True when (lon, lat) is inside the raster's extent (edges included, with 1e-9° slack).
    pub fn covers(&self, lon: f64, lat: f64) -> bool {
        let eps = 1e-9;
        lon >= self.west_deg - eps
            && lon <= self.east_deg() + eps
            && lat >= self.south_deg() - eps
            && lat <= self.north_deg + eps
    }

    /// The pixel (col, row) whose area contains (lon, lat): west and north edges belong to the
    /// pixel, the raster's east and south edges to the last column and row. `None` outside the
    /// extent.
    pub fn pixel_containing(&self, lon: f64, lat: f64) -> Option<(usize, usize)> {
        let fx = (lon - self.west_deg) / self.dlon_deg;
        let fy = (self.north_deg - lat) / self.dlat_deg;
        let (nc, nr) = (self.ncols as f64, self.nrows as f64);
        if !(fx >= 0.0 && fx <= nc && fy >= 0.0 && fy <= nr) {
            return None;
        }
        Some((
            (fx.floor() as usize).min(self.ncols - 1),
            (fy.floor() as usize).min(self.nrows - 1),
        ))
    }

    /// Latitudes of the south and north edges of pixel row `row`, degrees.
    pub fn row_lat_bounds_deg(&self, row: usize) -> (f64, f64) {
        let north = self.north_deg - row as f64 * self.dlat_deg;
        (north - self.dlat_deg, north)
    }

    /// Bilinear sample between pixel centres. `Err` says why not (outside, NODATA).
    pub fn sample(&self, lon: f64, lat: f64) -> Result<f64, SampleError> {
        if !self.covers(lon, lat) {
            return Err(SampleError::Outside {
                lon,
                lat,
                west: self.west_deg,
                east: self.east_deg(),
                south: self.south_deg(),
                north: self.north_deg,
            });
        }
        let fx = ((lon - self.west_deg) / self.dlon_deg - 0.5).clamp(0.0, (self.ncols - 1) as f64);
        let fy = ((self.north_deg - lat) / self.dlat_deg - 0.5).clamp(0.0, (self.nrows - 1) as f64);
        let (c0, r0) = (fx.floor() as usize, fy.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(self.ncols - 1), (r0 + 1).min(self.nrows - 1));
        let (tx, ty) = (fx - c0 as f64, fy - r0 as f64);
        let mut acc = 0.0;
        for (c, r, w) in [
            (c0, r0, (1.0 - tx) * (1.0 - ty)),
            (c1, r0, tx * (1.0 - ty)),
            (c0, r1, (1.0 - tx) * ty),
            (c1, r1, tx * ty),
        ] {
            let v = self.at(c, r);
            if self.is_nodata(v) {
                if w > 0.0 {
                    return Err(SampleError::Nodata {
                        col: c,
                        row: r,
                        lon,
                        lat,
                    });
                }
                continue;
            }
            acc += w * v;
        }
        Ok(acc)
    }

    /// The raster, once [`Raster::check`] accepts it (what every reader returns).
    pub(crate) fn checked(self, file: &str) -> Result<Raster, ImportError> {
        self.check(file)?;
        Ok(self)
    }

    /// Check the shape and georeference: pixels, positive pixel size, an extent in degrees.
    pub(crate) fn check(&self, file: &str) -> Result<(), ImportError> {
        let ok = |v: f64| v.is_finite();
        if self.ncols == 0 || self.nrows == 0 {
            return Err(ImportError::file(file, "raster has no pixels"));
        }
        if !(ok(self.dlon_deg) && self.dlon_deg > 0.0 && ok(self.dlat_deg) && self.dlat_deg > 0.0) {
            return Err(ImportError::file(
                file,
                format!(
                    "pixel size {} × {} degrees must be positive",
                    self.dlon_deg, self.dlat_deg
                ),
            ));
        }
        if !(ok(self.west_deg) && ok(self.north_deg)) {
            return Err(ImportError::file(file, "raster origin is not finite"));
        }
        if self.west_deg < -180.0 - 1e-9
            || self.east_deg() > 360.0 + 1e-9
            || self.south_deg() < -90.0 - 1e-9
            || self.north_deg > 90.0 + 1e-9
        {
            return Err(ImportError::file(
                file,
                format!(
                    "extent lon {}..{}, lat {}..{} is not in degrees: the raster must be in lon/lat (EPSG:4326), reproject it (e.g. gdalwarp -t_srs EPSG:4326)",
                    self.west_deg,
                    self.east_deg(),
                    self.south_deg(),
                    self.north_deg
                ),
            ));
        }
        if self.data.len() != self.ncols * self.nrows {
            return Err(ImportError::file(
                file,
                format!(
                    "{} values for {} × {} pixels",
                    self.data.len(),
                    self.ncols,
                    self.nrows
                ),
            ));
        }
        Ok(())
    }
}

/// Why a raster could not be sampled at a point.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SampleError {
    /// The point is outside the raster's extent.
    #[error("point lon {lon:.7}, lat {lat:.7} is outside the raster (lon {west:.7}..{east:.7}, lat {south:.7}..{north:.7})")]
    Outside {
        /// Point longitude, degrees.
        lon: f64,
        /// Point latitude, degrees.
        lat: f64,
        /// Raster west edge, degrees.
        west: f64,
        /// Raster east edge, degrees.
        east: f64,
        /// Raster south edge, degrees.
        south: f64,
        /// Raster north edge, degrees.
        north: f64,
    },
    /// A pixel the interpolation needs is NODATA.
    #[error(
        "NODATA at pixel (col {col}, row {row}) near lon {lon:.7}, lat {lat:.7}, inside the grid"
    )]
    Nodata {
        /// Pixel column.
        col: usize,
        /// Pixel row.
        row: usize,
        /// Point longitude, degrees.
        lon: f64,
        /// Point latitude, degrees.
        lat: f64,
    },
}

/// Read a raster file by its extension: `.asc` (ESRI ASCII grid) or `.tif`/`.tiff` (GeoTIFF).
pub fn load_raster(path: &Path) -> Result<Raster, ImportError> {
    let file = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("asc") => {
            let f = std::fs::File::open(path).map_err(|e| ImportError::read(&file, e))?;
            read_asc(std::io::BufReader::new(f), &file)
        }
        Some("tif") | Some("tiff") => {
            let f = std::fs::File::open(path).map_err(|e| ImportError::read(&file, e))?;
            read_geotiff(std::io::BufReader::new(f), &file)
        }
        _ => Err(ImportError::file(
            &file,
            "unknown raster format: expected an ESRI ASCII grid (.asc) or a GeoTIFF (.tif, .tiff)",
        )),
    }
}
