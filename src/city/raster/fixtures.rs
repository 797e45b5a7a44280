//! Test rasters shared by the raster readers' and the samplers' tests: a plane over Singapore's
//! grid origin as an ESRI grid, and a GeoTIFF writer (with the `tiff` crate's encoder) for any
//! band values, georeference and GeoKeys.

use crate::geo::{GeoFrame, LatLonAlt};
use crate::grid::GridSpec;
use std::io::Cursor;
use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

pub fn frame() -> GeoFrame {
    GeoFrame::new(LatLonAlt {
        lat_deg: 1.27,
        lon_deg: 103.80,
        alt_m: 0.0,
    })
}

pub fn grid() -> GridSpec {
    // 600 m × 600 m, 100 m cells.
    GridSpec::from_extent(600.0, 600.0, 100.0, 30.0, 120.0, 1024).unwrap()
}

/// A plane z = a + b·lon + c·lat over lon 103.79..103.82, lat 1.26..1.29, 0.001° pixels:
/// bilinear interpolation reproduces it exactly.
pub fn plane(lon: f64, lat: f64) -> f64 {
    10.0 + 2000.0 * (lon - 103.79) + 5000.0 * (lat - 1.26)
}

pub fn plane_asc(center: bool) -> String {
    let (nc, nr, d) = (30, 30, 0.001);
    let mut s = if center {
        format!("ncols {nc}\nnrows {nr}\nxllcenter {}\nyllcenter {}\ncellsize {d}\nNODATA_value -9999\n", 103.79 + d / 2.0, 1.26 + d / 2.0)
    } else {
        format!("NCOLS {nc}\nNROWS {nr}\nXLLCORNER 103.79\nYLLCORNER 1.26\nCELLSIZE {d}\nNODATA_VALUE -9999\n")
    };
    for r in 0..nr {
        let lat = 1.26 + (nr as f64 - r as f64 - 0.5) * d;
        let row: Vec<String> = (0..nc)
            .map(|c| format!("{}", plane(103.79 + (c as f64 + 0.5) * d, lat)))
            .collect();
        s.push_str(&row.join(" "));
        s.push('\n');
    }
    s
}

/// A GeoTIFF to write: `values` row-major, row 0 the northernmost.
#[derive(Debug, Clone)]
pub struct GeoTiff {
    /// Columns.
    pub ncols: u32,
    /// Rows.
    pub nrows: u32,
    /// West edge, degrees.
    pub west_deg: f64,
    /// North edge, degrees.
    pub north_deg: f64,
    /// Pixel size, degrees (square pixels).
    pub d_deg: f64,
    /// Band values.
    pub values: Vec<f64>,
    /// Store as f32 (else f64).
    pub f32: bool,
    /// GTRasterTypeGeoKey = PixelIsPoint (the tiepoint is the first pixel's centre).
    pub pixel_is_point: bool,
    /// GeographicTypeGeoKey; `None` writes no GeoKeyDirectory.
    pub epsg: Option<u16>,
    /// ProjectedCSTypeGeoKey (a projected raster), written instead of the geographic keys.
    pub projected_epsg: Option<u16>,
    /// GDAL_NODATA text.
    pub nodata: Option<String>,
    /// Write three bands (RGB) instead of one.
    pub three_bands: bool,
}

impl GeoTiff {
    /// A one-band f64 raster in EPSG:4326 with NODATA -9999.
    pub fn new(
        ncols: u32,
        nrows: u32,
        west_deg: f64,
        north_deg: f64,
        d_deg: f64,
        values: Vec<f64>,
    ) -> Self {
        GeoTiff {
            ncols,
            nrows,
            west_deg,
            north_deg,
            d_deg,
            values,
            f32: false,
            pixel_is_point: false,
            epsg: Some(4326),
            projected_epsg: None,
            nodata: Some("-9999".into()),
            three_bands: false,
        }
    }

    /// The file's bytes.
    pub fn bytes(&self) -> Vec<u8> {
        let (nc, nr, d) = (self.ncols, self.nrows, self.d_deg);
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let half = if self.pixel_is_point { 0.5 } else { 0.0 };
        let tie = [
            0.0,
            0.0,
            0.0,
            self.west_deg + half * d,
            self.north_deg - half * d,
            0.0,
        ];
        let raster_type = if self.pixel_is_point { 2 } else { 1 };
        let geokeys: Vec<u16> = match (self.projected_epsg, self.epsg) {
            (Some(p), _) => vec![
                1,
                1,
                0,
                3,
                1024,
                0,
                1,
                1,
                1025,
                0,
                1,
                raster_type,
                3072,
                0,
                1,
                p,
            ],
            (None, Some(e)) => vec![
                1,
                1,
                0,
                3,
                1024,
                0,
                1,
                2,
                1025,
                0,
                1,
                raster_type,
                2048,
                0,
                1,
                e,
            ],
            (None, None) => vec![],
        };
        macro_rules! write {
            ($ct:ty, $data:expr) => {{
                let mut img = enc.new_image::<$ct>(nc, nr).unwrap();
                img.encoder()
                    .write_tag(Tag::ModelPixelScaleTag, &[d, d, 0.0][..])
                    .unwrap();
                img.encoder()
                    .write_tag(Tag::ModelTiepointTag, &tie[..])
                    .unwrap();
                if !geokeys.is_empty() {
                    img.encoder()
                        .write_tag(Tag::GeoKeyDirectoryTag, &geokeys[..])
                        .unwrap();
                }
                if let Some(n) = &self.nodata {
                    img.encoder()
                        .write_tag(Tag::GdalNodata, n.as_str())
                        .unwrap();
                }
                img.write_data(&$data).unwrap();
            }};
        }
        if self.three_bands {
            let rgb: Vec<u8> = self.values.iter().flat_map(|&v| [v as u8; 3]).collect();
            write!(colortype::RGB8, rgb);
        } else if self.f32 {
            write!(
                colortype::Gray32Float,
                self.values.iter().map(|&v| v as f32).collect::<Vec<f32>>()
            );
        } else {
            write!(colortype::Gray64Float, self.values.clone());
        }
        buf.into_inner()
    }
}

/// The plane of [`plane`] over lon 103.79..103.82, lat 1.26..1.29 in 0.001° pixels, as a GeoTIFF
/// (f32 or f64 samples, PixelIsArea or PixelIsPoint, GeographicTypeGeoKey `epsg`).
pub fn plane_tiff(f32_data: bool, pixel_is_point: bool, epsg: u16) -> Vec<u8> {
    let (nc, nr, d) = (30u32, 30u32, 0.001);
    let vals: Vec<f64> = (0..nr)
        .flat_map(|r| {
            let lat = 1.26 + (nr as f64 - r as f64 - 0.5) * d;
            (0..nc).map(move |c| plane(103.79 + (c as f64 + 0.5) * d, lat))
        })
        .collect();
    GeoTiff {
        f32: f32_data,
        pixel_is_point,
        epsg: Some(epsg),
        ..GeoTiff::new(nc, nr, 103.79, 1.29, d, vals)
    }
    .bytes()
}
