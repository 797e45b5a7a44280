//! The GeoTIFF reader: single band, north-up, EPSG:4326.

use super::Raster;
use crate::city::error::ImportError;
use std::io::{Read, Seek};
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

const GEOKEY_MODEL_TYPE: u16 = 1024;
const GEOKEY_RASTER_TYPE: u16 = 1025;
const GEOKEY_GEOGRAPHIC_TYPE: u16 = 2048;
const GEOKEY_PROJECTED_CS: u16 = 3072;

/// Read a single-band GeoTIFF in EPSG:4326, georeferenced by ModelTiepointTag (33922) and
/// ModelPixelScaleTag (33550); GDAL_NODATA (42113) is honoured; the GeoKeyDirectory (34735), when
/// present, must say geographic / EPSG:4326 (PixelIsPoint rasters are shifted by half a pixel).
/// Samples: u8/u16/u32/i8/i16/i32/f32/f64 (and 64-bit ints).
pub fn read_geotiff<R: Read + Seek>(reader: R, source_name: &str) -> Result<Raster, ImportError> {
    let file = source_name;
    let terr = |what: &str, e: tiff::TiffError| ImportError::tiff(file, what, e);
    let mut dec = Decoder::new(reader).map_err(|e| terr("not a readable TIFF", e))?;
    let (w, h) = dec.dimensions().map_err(|e| terr("image size", e))?;
    let spp = dec
        .find_tag_unsigned::<u16>(Tag::SamplesPerPixel)
        .map_err(|e| terr("tag SamplesPerPixel (277)", e))?;
    if spp.unwrap_or(1) != 1 {
        return Err(ImportError::file(
            file,
            format!(
                "tag SamplesPerPixel (277) is {}: a single-band raster is required",
                spp.unwrap_or(1)
            ),
        ));
    }
    if dec
        .find_tag(Tag::Unknown(34264))
        .map_err(|e| terr("tag ModelTransformationTag (34264)", e))?
        .is_some()
    {
        return Err(ImportError::file(
            file,
            "tag ModelTransformationTag (34264) (rotated/sheared raster) is not supported; use a north-up raster with ModelTiepointTag and ModelPixelScaleTag",
        ));
    }
    let scale = dec
        .find_tag(Tag::ModelPixelScaleTag)
        .map_err(|e| terr("tag ModelPixelScaleTag (33550)", e))?
        .ok_or_else(|| {
            ImportError::file(
                file,
                "no ModelPixelScaleTag (33550): not a georeferenced GeoTIFF",
            )
        })?
        .into_f64_vec()
        .map_err(|e| terr("tag ModelPixelScaleTag (33550)", e))?;
    let tie = dec
        .find_tag(Tag::ModelTiepointTag)
        .map_err(|e| terr("tag ModelTiepointTag (33922)", e))?
        .ok_or_else(|| {
            ImportError::file(
                file,
                "no ModelTiepointTag (33922): not a georeferenced GeoTIFF",
            )
        })?
        .into_f64_vec()
        .map_err(|e| terr("tag ModelTiepointTag (33922)", e))?;
    if scale.len() < 2 {
        return Err(ImportError::file(
            file,
            format!(
                "tag ModelPixelScaleTag (33550) has {} values, need 3",
                scale.len()
            ),
        ));
    }
    if tie.len() < 6 {
        return Err(ImportError::file(
            file,
            format!(
                "tag ModelTiepointTag (33922) has {} values, need 6",
                tie.len()
            ),
        ));
    }
    let mut pixel_is_point = false;
    if let Some(v) = dec
        .find_tag(Tag::GeoKeyDirectoryTag)
        .map_err(|e| terr("tag GeoKeyDirectoryTag (34735)", e))?
    {
        let keys = v
            .into_u16_vec()
            .map_err(|e| terr("tag GeoKeyDirectoryTag (34735)", e))?;
        let (mut model, mut projected, mut geographic) = (None, None, None);
        for k in keys.get(4..).unwrap_or(&[]).chunks_exact(4) {
            let (id, loc, val) = (k[0], k[1], k[3]);
            if loc != 0 {
                continue; // value stored elsewhere (doubles/ascii): not one we check
            }
            match id {
                GEOKEY_MODEL_TYPE => model = Some(val),
                GEOKEY_PROJECTED_CS => projected = Some(val),
                GEOKEY_GEOGRAPHIC_TYPE => geographic = Some(val),
                GEOKEY_RASTER_TYPE => pixel_is_point = val == 2,
                _ => {}
            }
        }
        // The most telling key first: a projected CRS names its EPSG code.
        let wrong = |m: String| {
            Err(ImportError::file(
                file,
                format!("tag GeoKeyDirectoryTag (34735): {m}"),
            ))
        };
        if let Some(p) = projected {
            return wrong(format!("projected CRS EPSG:{p}; the raster must be in lon/lat (EPSG:4326), reproject it (e.g. gdalwarp -t_srs EPSG:4326)"));
        }
        if let Some(m) = model.filter(|&m| m != 2) {
            return wrong(format!("GTModelTypeGeoKey is {m}, not 2 (geographic); the raster must be in lon/lat (EPSG:4326)"));
        }
        if let Some(g) = geographic.filter(|&g| g != 4326) {
            return wrong(format!("geographic CRS {g} is not EPSG:4326 (WGS84)"));
        }
    }
    let nodata = match dec
        .find_tag(Tag::GdalNodata)
        .map_err(|e| terr("tag GDAL_NODATA (42113)", e))?
    {
        Some(v) => {
            let s = v
                .into_string()
                .map_err(|e| terr("tag GDAL_NODATA (42113)", e))?;
            let s = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            Some(s.parse::<f64>().map_err(|_| {
                ImportError::file(
                    file,
                    format!("tag GDAL_NODATA (42113) value \"{s}\" is not a number"),
                )
            })?)
        }
        None => None,
    };
    let img = dec
        .read_image()
        .map_err(|e| terr("reading the pixels", e))?;
    let data: Vec<f64> = match img {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f64::from).collect(), // tiff 0.11 decodes half floats
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
    };
    let (sx, sy) = (scale[0], scale[1]);
    let (ti, tj, tx, ty) = (tie[0], tie[1], tie[3], tie[4]);
    let half = if pixel_is_point { 0.5 } else { 0.0 };
    Raster {
        ncols: w as usize,
        nrows: h as usize,
        west_deg: tx - (ti + half) * sx,
        north_deg: ty + (tj + half) * sy,
        dlon_deg: sx,
        dlat_deg: sy,
        data,
        nodata,
    }
    .checked(file)
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{plane_tiff, GeoTiff};
    use super::*;
    use std::io::Cursor;
    use tiff::encoder::{colortype, TiffEncoder};

    #[test]
    fn geotiff_georeference() {
        let r = read_geotiff(Cursor::new(plane_tiff(false, false, 4326)), "dem.tif").unwrap();
        assert_eq!((r.ncols, r.nrows, r.nodata), (30, 30, Some(-9999.0)));
        assert!((r.west_deg - 103.79).abs() < 1e-12 && (r.north_deg - 1.29).abs() < 1e-12);
        let p = read_geotiff(Cursor::new(plane_tiff(false, true, 4326)), "dem.tif").unwrap();
        assert!((p.west_deg - 103.79).abs() < 1e-12 && (p.north_deg - 1.29).abs() < 1e-12);
        let f = read_geotiff(Cursor::new(plane_tiff(true, false, 4326)), "dem.tif").unwrap();
        // The plane runs from 10 m (south-west) to 220 m (north-east).
        assert!(f.data.iter().all(|v| (10.0..220.0).contains(v)));
    }

    #[test]
    fn geotiff_errors() {
        let e = read_geotiff(Cursor::new(plane_tiff(false, false, 4230)), "dem.tif")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("dem.tif: tag GeoKeyDirectoryTag (34735)") && e.contains("4230"),
            "{e}"
        );
        let e = read_geotiff(Cursor::new(b"not a tiff at all".to_vec()), "dem.tif")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("dem.tif: not a readable TIFF"), "{e}");
        // A plain TIFF without geo tags.
        let mut buf = Cursor::new(Vec::new());
        TiffEncoder::new(&mut buf)
            .unwrap()
            .write_image::<colortype::Gray16>(2, 2, &[1, 2, 3, 4])
            .unwrap();
        let e = read_geotiff(Cursor::new(buf.into_inner()), "dem.tif")
            .unwrap_err()
            .to_string();
        assert!(e.contains("ModelPixelScaleTag (33550)"), "{e}");
    }

    #[test]
    fn projected_and_multi_band_rasters_are_refused() {
        let one = |t: GeoTiff| {
            read_geotiff(Cursor::new(t.bytes()), "pop.tif")
                .unwrap_err()
                .chain_message()
        };
        let base = GeoTiff::new(2, 2, 26.93, 60.53, 0.01, vec![1.0; 4]);
        let e = one(GeoTiff {
            projected_epsg: Some(32635),
            ..base.clone()
        });
        assert!(
            e.starts_with("pop.tif: tag GeoKeyDirectoryTag (34735): projected CRS EPSG:32635;"),
            "{e}"
        );
        let e = one(GeoTiff {
            three_bands: true,
            ..base.clone()
        });
        assert_eq!(
            e,
            "pop.tif: tag SamplesPerPixel (277) is 3: a single-band raster is required"
        );
        // No GeoKeyDirectory at all: taken as lon/lat (GDAL writes one; hand-made files may not).
        let r = read_geotiff(
            Cursor::new(GeoTiff { epsg: None, ..base }.bytes()),
            "pop.tif",
        )
        .unwrap();
        assert_eq!((r.ncols, r.nrows), (2, 2));
    }
}
