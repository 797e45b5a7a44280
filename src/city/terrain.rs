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
use super::Terrain;
use crate::geo::GeoFrame;
use crate::grid::GridSpec;
use std::io::{Read, Seek};
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

/// A north-up lon/lat raster of elevations.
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
    /// Values, row-major, row 0 the northernmost, metres AMSL.
    pub data: Vec<f64>,
    /// The NODATA value, if any (NaN is always NODATA).
    pub nodata: Option<f64>,
}

impl Raster {
    /// Value of pixel (col, row).
    pub fn at(&self, col: usize, row: usize) -> f64 {
        self.data[row * self.ncols + col]
    }

    fn is_nodata(&self, v: f64) -> bool {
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

    /// Bilinear sample between pixel centres. `Err` describes why not (outside, NODATA).
    pub fn sample(&self, lon: f64, lat: f64) -> Result<f64, String> {
        if !self.covers(lon, lat) {
            return Err(format!(
                "point lon {lon:.7}, lat {lat:.7} is outside the raster (lon {:.7}..{:.7}, lat {:.7}..{:.7})",
                self.west_deg,
                self.east_deg(),
                self.south_deg(),
                self.north_deg
            ));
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
                    return Err(format!(
                        "NODATA at pixel (col {c}, row {r}) near lon {lon:.7}, lat {lat:.7}, inside the grid"
                    ));
                }
                continue;
            }
            acc += w * v;
        }
        Ok(acc)
    }

    fn check(&self, file: &str) -> Result<(), ImportError> {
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

/// Whitespace-separated tokens of a byte stream with their 1-based line numbers, read through a
/// `BufRead` so that a file of any size is never held whole (the ESRI grid can be gigabytes on
/// one line). A token longer than [`MAX_TOKEN`] bytes is an error, so memory stays bounded.
struct Tokens<R> {
    r: R,
    line: usize,
    buf: Vec<u8>,
    peeked: Option<(String, usize)>,
}

/// Longest accepted token (a number or a header key), bytes.
const MAX_TOKEN: usize = 64;

impl<R: std::io::BufRead> Tokens<R> {
    fn new(r: R) -> Self {
        Tokens {
            r,
            line: 1,
            buf: Vec::new(),
            peeked: None,
        }
    }

    fn next(&mut self, file: &str) -> Result<Option<(String, usize)>, ImportError> {
        if let Some(t) = self.peeked.take() {
            return Ok(Some(t));
        }
        self.buf.clear();
        let mut start_line = self.line;
        loop {
            let chunk = self
                .r
                .fill_buf()
                .map_err(|e| ImportError::file(file, format!("cannot read: {e}")))?;
            if chunk.is_empty() {
                break;
            }
            let mut used = 0;
            let mut done = false;
            for &b in chunk {
                used += 1;
                if b.is_ascii_whitespace() {
                    if b == b'\n' {
                        self.line += 1;
                    }
                    if !self.buf.is_empty() {
                        done = true;
                        break;
                    }
                    start_line = self.line;
                } else {
                    if self.buf.len() == MAX_TOKEN {
                        return Err(ImportError::file(
                            file,
                            format!(
                                "line {start_line}: a value longer than {MAX_TOKEN} characters"
                            ),
                        ));
                    }
                    self.buf.push(b);
                }
            }
            self.r.consume(used);
            if done {
                break;
            }
        }
        if self.buf.is_empty() {
            return Ok(None);
        }
        let text = String::from_utf8(std::mem::take(&mut self.buf))
            .map_err(|_| ImportError::file(file, format!("line {start_line}: not UTF-8 text")))?;
        Ok(Some((text, start_line)))
    }

    fn peek(&mut self, file: &str) -> Result<Option<&(String, usize)>, ImportError> {
        if self.peeked.is_none() {
            self.peeked = self.next(file)?;
        }
        Ok(self.peeked.as_ref())
    }
}

/// Parse an ESRI ASCII grid held in memory (see [`read_asc`]).
pub fn parse_asc(text: &str, source_name: &str) -> Result<Raster, ImportError> {
    read_asc(text.as_bytes(), source_name)
}

/// Read an ESRI ASCII grid (`ncols`, `nrows`, `xllcorner`|`xllcenter`, `yllcorner`|`yllcenter`,
/// `cellsize` (or `dx` and `dy`), optional `NODATA_value`, one per line; then the values, rows
/// north to south), streamed: memory is the raster itself (grown as values arrive, never
/// reserved from the header alone) plus one token.
pub fn read_asc<R: std::io::BufRead>(reader: R, source_name: &str) -> Result<Raster, ImportError> {
    let file = source_name;
    let mut ncols = None;
    let mut nrows = None;
    let mut xll: Option<(f64, bool)> = None; // (value, is_center)
    let mut yll: Option<(f64, bool)> = None;
    let mut cellsize = None;
    let mut dx = None;
    let mut dy = None;
    let mut nodata = None;
    let mut tokens = Tokens::new(reader);
    while let Some((key, _)) = tokens.peek(file)? {
        if key.parse::<f64>().is_ok() || key.eq_ignore_ascii_case("nan") {
            break; // first data value
        }
        let (key, lineno) = tokens.next(file)?.expect("peeked");
        let val = match tokens.peek(file)? {
            Some((v, l)) if *l == lineno => v.clone(),
            _ => {
                return Err(ImportError::file(
                    file,
                    format!("line {lineno}: header \"{key}\" has no value"),
                ))
            }
        };
        tokens.next(file)?;
        let num = val.parse::<f64>().map_err(|_| {
            ImportError::file(
                file,
                format!("line {lineno}: header {key} value \"{val}\" is not a number"),
            )
        })?;
        let int = |v: f64| -> Result<usize, ImportError> {
            if v >= 1.0 && v.fract() == 0.0 && v < 1e9 {
                Ok(v as usize)
            } else {
                Err(ImportError::file(
                    file,
                    format!("line {lineno}: {key} {val} must be a positive integer"),
                ))
            }
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => ncols = Some(int(num)?),
            "nrows" => nrows = Some(int(num)?),
            "xllcorner" => xll = Some((num, false)),
            "xllcenter" => xll = Some((num, true)),
            "yllcorner" => yll = Some((num, false)),
            "yllcenter" => yll = Some((num, true)),
            "cellsize" => cellsize = Some(num),
            "dx" => dx = Some(num),
            "dy" => dy = Some(num),
            "nodata_value" => nodata = Some(num),
            _ => {
                return Err(ImportError::file(
                    file,
                    format!("line {lineno}: unknown header \"{key}\""),
                ))
            }
        }
        // The rest of a header line must be empty.
        if let Some((extra, l)) = tokens.peek(file)? {
            if *l == lineno {
                return Err(ImportError::file(
                    file,
                    format!("line {lineno}: unexpected \"{extra}\" after header {key}"),
                ));
            }
        }
    }
    let need = |v: Option<usize>, k: &str| {
        v.ok_or_else(|| ImportError::file(file, format!("header has no {k}")))
    };
    let ncols = need(ncols, "ncols")?;
    let nrows = need(nrows, "nrows")?;
    let (dlon, dlat) = match (cellsize, dx, dy) {
        (Some(c), _, _) => (c, c),
        (None, Some(x), Some(y)) => (x, y),
        _ => {
            return Err(ImportError::file(
                file,
                "header has no cellsize (or dx and dy)",
            ))
        }
    };
    let (x, xc) =
        xll.ok_or_else(|| ImportError::file(file, "header has no xllcorner or xllcenter"))?;
    let (y, yc) =
        yll.ok_or_else(|| ImportError::file(file, "header has no yllcorner or yllcenter"))?;
    let west = if xc { x - dlon / 2.0 } else { x };
    let south = if yc { y - dlat / 2.0 } else { y };
    let total = ncols
        .checked_mul(nrows)
        .filter(|&t| t <= 500_000_000)
        .ok_or_else(|| {
            ImportError::file(
                file,
                format!("{ncols} × {nrows} pixels is too large a raster; crop it to the grid"),
            )
        })?;
    // Grown as values arrive: a header alone never reserves the raster.
    let mut data = Vec::with_capacity(total.min(1 << 16));
    while let Some((t, line)) = tokens.next(file)? {
        let v = t.parse::<f64>().map_err(|_| {
            ImportError::file(file, format!("line {line}: value \"{t}\" is not a number"))
        })?;
        if data.len() == total {
            return Err(ImportError::file(
                file,
                format!("line {line}: more than ncols × nrows = {total} values"),
            ));
        }
        data.push(v);
    }
    if data.len() != total {
        return Err(ImportError::file(
            file,
            format!(
                "expected ncols × nrows = {ncols} × {nrows} = {total} values, found {}",
                data.len()
            ),
        ));
    }
    let r = Raster {
        ncols,
        nrows,
        west_deg: west,
        north_deg: south + nrows as f64 * dlat,
        dlon_deg: dlon,
        dlat_deg: dlat,
        data,
        nodata,
    };
    r.check(file)?;
    Ok(r)
}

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
    let terr = |what: &str, e: tiff::TiffError| ImportError::file(file, format!("{what}: {e}"));
    let mut dec = Decoder::new(reader).map_err(|e| terr("not a readable TIFF", e))?;
    let (w, h) = dec.dimensions().map_err(|e| terr("image size", e))?;
    let spp = dec
        .find_tag_unsigned::<u16>(Tag::SamplesPerPixel)
        .map_err(|e| terr("tag SamplesPerPixel (277)", e))?;
    if spp.unwrap_or(1) != 1 {
        return Err(ImportError::file(
            file,
            format!(
                "tag SamplesPerPixel (277) is {}: a single-band elevation raster is required",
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
        for k in keys.get(4..).unwrap_or(&[]).chunks_exact(4) {
            let (id, loc, val) = (k[0], k[1], k[3]);
            if loc != 0 {
                continue; // value stored elsewhere (doubles/ascii): not one we check
            }
            match id {
                GEOKEY_MODEL_TYPE if val != 2 => {
                    return Err(ImportError::file(
                        file,
                        format!("tag GeoKeyDirectoryTag (34735): GTModelTypeGeoKey is {val}, not 2 (geographic); the raster must be in lon/lat (EPSG:4326)"),
                    ))
                }
                GEOKEY_PROJECTED_CS => {
                    return Err(ImportError::file(
                        file,
                        format!("tag GeoKeyDirectoryTag (34735): projected CRS EPSG:{val}; the raster must be in lon/lat (EPSG:4326)"),
                    ))
                }
                GEOKEY_GEOGRAPHIC_TYPE if val != 4326 => {
                    return Err(ImportError::file(
                        file,
                        format!("tag GeoKeyDirectoryTag (34735): geographic CRS {val} is not EPSG:4326 (WGS84)"),
                    ))
                }
                GEOKEY_RASTER_TYPE => pixel_is_point = val == 2,
                _ => {}
            }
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
    let r = Raster {
        ncols: w as usize,
        nrows: h as usize,
        west_deg: tx - (ti + half) * sx,
        north_deg: ty + (tj + half) * sy,
        dlon_deg: sx,
        dlat_deg: sy,
        data,
        nodata,
    };
    r.check(file)?;
    Ok(r)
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
            let f = std::fs::File::open(path)
                .map_err(|e| ImportError::file(&file, format!("cannot read: {e}")))?;
            read_asc(std::io::BufReader::new(f), &file)
        }
        Some("tif") | Some("tiff") => {
            let f = std::fs::File::open(path)
                .map_err(|e| ImportError::file(&file, format!("cannot read: {e}")))?;
            read_geotiff(std::io::BufReader::new(f), &file)
        }
        _ => Err(ImportError::file(
            &file,
            "unknown terrain format: expected an ESRI ASCII grid (.asc) or a GeoTIFF (.tif, .tiff)",
        )),
    }
}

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
                .map_err(|m| ImportError::file(file, m))?;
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
                .map_err(|m| ImportError::file(file, m))?;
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
    use super::*;
    use crate::geo::LatLonAlt;
    use std::io::Cursor;
    use tiff::encoder::{colortype, TiffEncoder};

    fn frame() -> GeoFrame {
        GeoFrame::new(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.80,
            alt_m: 0.0,
        })
    }

    fn grid() -> GridSpec {
        // 600 m × 600 m, 100 m cells.
        GridSpec::from_extent(600.0, 600.0, 100.0, 30.0, 120.0, 1024).unwrap()
    }

    /// A plane z = a + b·lon + c·lat over lon 103.79..103.82, lat 1.26..1.29, 0.001° pixels:
    /// bilinear interpolation reproduces it exactly.
    fn plane(lon: f64, lat: f64) -> f64 {
        10.0 + 2000.0 * (lon - 103.79) + 5000.0 * (lat - 1.26)
    }

    fn plane_asc(center: bool) -> String {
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
    fn asc_is_streamed_with_bounded_memory() {
        let head = "ncols 20000\nnrows 20000\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.0001\n";
        // A header promising 400 M values reserves nothing: the error comes at once.
        let e = parse_asc(&format!("{head}1 2 3\n"), "dem.asc").unwrap_err();
        assert!(e.to_string().contains("found 3"), "{e}");
        // One endless token is refused after MAX_TOKEN bytes, not buffered.
        let long = format!("{head}{}", "7".repeat(10_000));
        let e = parse_asc(&long, "dem.asc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 6: a value longer than 64 characters"
        );
        // All values on one line, CRLF line ends, a tiny BufReader buffer: same raster.
        let text = "ncols 2\r\nnrows 2\r\nxllcorner 103.8\r\nyllcorner 1.27\r\ncellsize 0.1\r\n1 2 3 4\r\n";
        let r = read_asc(
            std::io::BufReader::with_capacity(3, text.as_bytes()),
            "dem.asc",
        )
        .unwrap();
        assert_eq!(r.data, vec![1.0, 2.0, 3.0, 4.0]);
        // A header value on the next line is missing, extra tokens on a header line are refused.
        let e = parse_asc("ncols\n2\n", "dem.asc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 1: header \"ncols\" has no value"
        );
        let e = parse_asc("ncols 2 3\n", "dem.asc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 1: unexpected \"3\" after header ncols"
        );
    }

    #[test]
    fn asc_errors_name_file_and_line() {
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize x\n1 2\n3 4\n",
            "dem.asc",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 5: header cellsize value \"x\" is not a number"
        );
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.1\n1 2\n3 q\n",
            "dem.asc",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 7: value \"q\" is not a number"
        );
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.1\n1 2\n3\n",
            "dem.asc",
        )
        .unwrap_err();
        assert!(e.to_string().contains("found 3"), "{e}");
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 350000\nyllcorner 140000\ncellsize 30\n1 2\n3 4\n",
            "dem.asc",
        )
        .unwrap_err();
        assert!(e.to_string().contains("EPSG:4326"), "{e}");
        let e = parse_asc(
            "ncols 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.1\n1 2\n3 4\n",
            "dem.asc",
        )
        .unwrap_err();
        assert!(e.to_string().contains("no nrows"), "{e}");
    }

    #[test]
    fn coverage_and_nodata_are_errors() {
        // Raster ends at lon 103.803: the 600 m grid reaches lon ~103.8054.
        let small = "ncols 3\nnrows 3\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.001\n1 1 1\n1 1 1\n1 1 1\n";
        let r = parse_asc(small, "dem.asc").unwrap();
        let e = sample_terrain(&r, &frame(), &grid(), "dem.asc")
            .unwrap_err()
            .to_string();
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
            .to_string();
        assert!(e.contains("NODATA"), "{e}");
        // NODATA outside the grid is fine.
        let mut r = parse_asc(&plane_asc(false), "dem.asc").unwrap();
        r.data[0] = -9999.0;
        sample_terrain(&r, &frame(), &grid(), "dem.asc").unwrap();
    }

    fn tiff_bytes(f32_data: bool, pixel_is_point: bool, epsg: u16) -> Vec<u8> {
        let (nc, nr, d) = (30u32, 30u32, 0.001);
        let vals: Vec<f64> = (0..nr)
            .flat_map(|r| {
                let lat = 1.26 + (nr as f64 - r as f64 - 0.5) * d;
                (0..nc).map(move |c| plane(103.79 + (c as f64 + 0.5) * d, lat))
            })
            .collect();
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let half = if pixel_is_point { 0.5 } else { 0.0 };
        let tie = [0.0, 0.0, 0.0, 103.79 + half * d, 1.29 - half * d, 0.0];
        let geokeys: [u16; 16] = [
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
            if pixel_is_point { 2 } else { 1 },
            2048,
            0,
            1,
            epsg,
        ];
        macro_rules! write {
            ($ct:ty, $data:expr) => {{
                let mut img = enc.new_image::<$ct>(nc, nr).unwrap();
                img.encoder()
                    .write_tag(Tag::ModelPixelScaleTag, &[d, d, 0.0][..])
                    .unwrap();
                img.encoder()
                    .write_tag(Tag::ModelTiepointTag, &tie[..])
                    .unwrap();
                img.encoder()
                    .write_tag(Tag::GeoKeyDirectoryTag, &geokeys[..])
                    .unwrap();
                img.encoder().write_tag(Tag::GdalNodata, "-9999").unwrap();
                img.write_data(&$data).unwrap();
            }};
        }
        if f32_data {
            write!(
                colortype::Gray32Float,
                vals.iter().map(|&v| v as f32).collect::<Vec<f32>>()
            );
        } else {
            write!(colortype::Gray64Float, vals);
        }
        buf.into_inner()
    }

    #[test]
    fn geotiff_plane_is_sampled() {
        let r = read_geotiff(Cursor::new(tiff_bytes(false, false, 4326)), "dem.tif").unwrap();
        assert_eq!((r.ncols, r.nrows, r.nodata), (30, 30, Some(-9999.0)));
        assert!((r.west_deg - 103.79).abs() < 1e-12 && (r.north_deg - 1.29).abs() < 1e-12);
        check_plane(&sample_terrain(&r, &frame(), &grid(), "dem.tif").unwrap());
        let p = read_geotiff(Cursor::new(tiff_bytes(false, true, 4326)), "dem.tif").unwrap();
        assert!((p.west_deg - 103.79).abs() < 1e-12 && (p.north_deg - 1.29).abs() < 1e-12);
        let f = read_geotiff(Cursor::new(tiff_bytes(true, false, 4326)), "dem.tif").unwrap();
        let t = sample_terrain(&f, &frame(), &grid(), "dem.tif").unwrap();
        assert!(t.centroid_amsl_m.iter().all(|v| (10.0..200.0).contains(v)));
    }

    #[test]
    fn geotiff_errors() {
        let e = read_geotiff(Cursor::new(tiff_bytes(false, false, 4230)), "dem.tif")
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
}
