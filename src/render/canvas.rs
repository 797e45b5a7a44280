//! What every picture of the crate shares: the embedded font, the RGB pixel buffer drawn with
//! plotters and encoded to PNG in memory, and the styling of line charts (grid lines, axis text,
//! the series key). Used by [`super::profile`], [`super::top`] and `experiment::plot`.

use super::RenderError;
use plotters::chart::{ChartContext, MeshStyle, SeriesLabelPosition};
use plotters::coord::{ranged1d::Ranged, CoordTranslate, Shift};
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::sync::Once;

/// Family name the embedded font is registered under.
pub const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Register the embedded DejaVu Sans (once per process); [`draw_png`] calls this.
fn ensure_font() {
    REGISTER.call_once(|| {
        // The embedded font is known to be valid; a failure would show in every render test.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

/// The drawing area of a picture.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A `w` × `h` white picture drawn by `draw`, as PNG bytes (8-bit RGB).
pub fn draw_png(
    w: u32,
    h: u32,
    draw: impl FnOnce(&Area) -> Result<(), RenderError>,
) -> Result<Vec<u8>, RenderError> {
    ensure_font();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    encode_rgb(&buf, w, h)
}

/// Encode an 8-bit RGB buffer of `w` × `h` pixels as PNG bytes.
pub fn encode_rgb(buf: &[u8], w: u32, h: u32) -> Result<Vec<u8>, RenderError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header()?;
        wr.write_image_data(buf)?;
    }
    Ok(out)
}

/// The grid and axis text of a line chart: light grey grid lines, 14 px tick labels, 15 px axis
/// descriptions.
pub fn line_chart_mesh<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    x_desc: &str,
    y_desc: &str,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
}

/// The key of the labelled series of a chart, in its upper right corner.
pub fn draw_series_key<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
}

/// Width and height of a PNG from its IHDR chunk, after checking the signature (`None` when the
/// bytes are not a PNG). For tests and sanity checks.
pub fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    if bytes.len() < 24 || bytes[..8] != SIG || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    Some((be(&bytes[16..20]), be(&bytes[20..24])))
}

/// A decoded 8-bit RGB picture, for tests that check what was drawn where.
#[cfg(test)]
pub(crate) struct Picture {
    pub w: u32,
    pub h: u32,
    pub rgb: Vec<u8>,
}

#[cfg(test)]
impl Picture {
    pub fn decode(bytes: &[u8]) -> Picture {
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut r = dec.read_info().expect("a PNG");
        let mut rgb = vec![
            0;
            r.output_buffer_size()
                .expect("a buffer size that fits in memory")
        ];
        let info = r.next_frame(&mut rgb).expect("one frame");
        assert_eq!(info.color_type, png::ColorType::Rgb);
        rgb.truncate(info.buffer_size());
        Picture {
            w: info.width,
            h: info.height,
            rgb,
        }
    }

    pub fn at(&self, x: u32, y: u32) -> (u8, u8, u8) {
        let o = ((y * self.w + x) * 3) as usize;
        (self.rgb[o], self.rgb[o + 1], self.rgb[o + 2])
    }

    /// Bounding box (x0, y0, x1, y1), inclusive, of the pixels for which `f` holds.
    pub fn bbox(&self, f: impl Fn(u32, u32, (u8, u8, u8)) -> bool) -> Option<(u32, u32, u32, u32)> {
        let mut b: Option<(u32, u32, u32, u32)> = None;
        for y in 0..self.h {
            for x in 0..self.w {
                if f(x, y, self.at(x, y)) {
                    b = Some(match b {
                        None => (x, y, x, y),
                        Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
                    });
                }
            }
        }
        b
    }
}
