//! PNG rendering of risk maps and paths (SPEC §8; the paper's Figs. 9–12), with plotters' bitmap
//! backend and an embedded font (`assets/DejaVuSans.ttf`), so no system font is ever needed.
//!
//! Every function returns PNG bytes; writing files is the caller's job (atomically).
//!
//! Top views ([`render_layer`], [`render_paths`]): cells coloured on a viridis-like scale
//! ([`colormap::viridis`]) whose range is the finite, non-obstacle values of the **whole** `values`
//! array (all layers), so the per-layer images of one map share a scale and can be compared side
//! by side; obstacle voxels in dark grey; building footprints outlined in black; no-fly zones
//! outlined in red; paths in white (with a black casing) or, for several paths, in a palette;
//! start (circle, "S") and goal (square, "G") markers. Axes in metres east/north of the grid's
//! south-west corner, equal scale.

pub mod colormap;

use crate::city::City;
use crate::risk::map::RiskMap;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::sync::Once;
use thiserror::Error;

/// Rendering failures.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RenderError {
    /// The inputs do not fit together (lengths, layer index…).
    #[error("cannot render: {0}")]
    BadInput(String),
    /// plotters failed.
    #[error("rendering failed: {0}")]
    Plot(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

/// Family name the embedded font is registered under.
pub(crate) const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Register the embedded DejaVu Sans (once per process); every plot in the crate calls this.
pub(crate) fn ensure_font() {
    REGISTER.call_once(|| {
        // The embedded font is known to be valid; a failure would show in every render test.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

/// plotters error → [`RenderError`].
pub(crate) fn pe<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Plot(e.to_string())
}

/// Which view of the voxel values a top view shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayerView {
    /// One layer k.
    Layer(usize),
    /// Per column, the largest finite value over the layers that are not obstacles; a column is
    /// drawn as an obstacle only when every layer of it is one.
    MaxProjection,
}

/// Colour of obstacle cells.
pub const OBSTACLE_RGB: RGBColor = RGBColor(64, 64, 64);
/// Colour of no-fly outlines.
pub const NO_FLY_RGB: RGBColor = RGBColor(230, 20, 20);
/// Colours of the paths of [`render_paths`], by colour index (modulo the length).
pub const PATH_PALETTE: [RGBColor; 6] = [
    RGBColor(255, 255, 255),
    RGBColor(255, 140, 0),
    RGBColor(0, 220, 255),
    RGBColor(255, 0, 255),
    RGBColor(0, 0, 0),
    RGBColor(160, 255, 160),
];

/// A top view of layer `k` of `values` (one category or the total, `grid.len()` entries), the
/// paper's Fig. 9 style, with an optional path (local metres) drawn on top. The title gets the
/// layer's centroid altitude appended; `legend_label` names the colour scale.
pub fn render_layer(
    map: &RiskMap,
    values: &[f64],
    k: usize,
    title: &str,
    city: &City,
    path: Option<&[(f64, f64)]>,
    legend_label: &str,
) -> Result<Vec<u8>, RenderError> {
    let paths: Vec<PathSpec> = path
        .map(|p| PathSpec {
            label: None,
            pts: p,
            colour: PATH_PALETTE[0],
        })
        .into_iter()
        .collect();
    top_view(
        map,
        values,
        LayerView::Layer(k),
        title,
        city,
        &paths,
        legend_label,
    )
}

/// A path for [`render_paths`]: (legend label, polyline in local metres, colour index into
/// [`PATH_PALETTE`]).
pub type LabelledPath<'a> = (&'a str, Vec<(f64, f64)>, usize);

/// A top view comparing several paths (`(label, polyline in local metres, colour index)`) over
/// one layer or the max projection (the paper's Fig. 12). Colours from [`PATH_PALETTE`].
pub fn render_paths(
    map: &RiskMap,
    values: &[f64],
    view: LayerView,
    title: &str,
    city: &City,
    paths: &[LabelledPath],
    legend_label: &str,
) -> Result<Vec<u8>, RenderError> {
    let specs: Vec<PathSpec> = paths
        .iter()
        .map(|(l, p, c)| PathSpec {
            label: Some(l),
            pts: p,
            colour: PATH_PALETTE[c % PATH_PALETTE.len()],
        })
        .collect();
    top_view(map, values, view, title, city, &specs, legend_label)
}

struct PathSpec<'a> {
    label: Option<&'a str>,
    pts: &'a [(f64, f64)],
    colour: RGBColor,
}

/// Tick label for a colour-scale value: scientific for very small or large magnitudes.
fn fmt_value(v: f64, span: f64) -> String {
    let m = v.abs().max(span.abs());
    if v == 0.0 {
        "0".to_string()
    } else if !(1e-2..1e5).contains(&m) {
        format!("{v:.2e}")
    } else if span < 1.0 {
        format!("{v:.3}")
    } else if span < 10.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.0}")
    }
}

fn to_png(buf: &[u8], w: u32, h: u32) -> Result<Vec<u8>, RenderError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| RenderError::Png(e.to_string()))?;
        wr.write_image_data(buf)
            .map_err(|e| RenderError::Png(e.to_string()))?;
    }
    Ok(out)
}

fn check_polyline(pts: &[(f64, f64)], what: &str) -> Result<(), RenderError> {
    if pts.iter().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
        return Err(RenderError::BadInput(format!(
            "{what} has a non-finite point"
        )));
    }
    Ok(())
}

fn top_view(
    map: &RiskMap,
    values: &[f64],
    view: LayerView,
    title: &str,
    city: &City,
    paths: &[PathSpec],
    legend_label: &str,
) -> Result<Vec<u8>, RenderError> {
    ensure_font();
    let g = map.grid;
    if values.len() != g.len() {
        return Err(RenderError::BadInput(format!(
            "{} values for a grid of {} voxels",
            values.len(),
            g.len()
        )));
    }
    let cols = g.columns();
    let (cell_vals, cell_obst, caption) = match view {
        LayerView::Layer(k) => {
            if k >= g.nz {
                return Err(RenderError::BadInput(format!(
                    "layer {k} does not exist (the grid has {} layers)",
                    g.nz
                )));
            }
            let r = k * cols..(k + 1) * cols;
            (
                values[r.clone()].to_vec(),
                map.obstacle[r].to_vec(),
                format!("{title} — layer {k}, {:.0} m AGL", g.layer_altitude(k)),
            )
        }
        LayerView::MaxProjection => {
            let mut v = vec![f64::NEG_INFINITY; cols];
            let mut o = vec![true; cols];
            for k in 0..g.nz {
                for c in 0..cols {
                    let idx = k * cols + c;
                    if !map.obstacle[idx] && values[idx].is_finite() {
                        o[c] = false;
                        v[c] = v[c].max(values[idx]);
                    }
                }
            }
            (v, o, format!("{title} — max over layers"))
        }
    };
    for p in paths {
        check_polyline(p.pts, "path")?;
    }
    // Scale over the whole array (all layers), finite non-obstacle values.
    let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for (v, o) in values.iter().zip(&map.obstacle) {
        if !*o && v.is_finite() {
            vmin = vmin.min(*v);
            vmax = vmax.max(*v);
        }
    }
    if !vmin.is_finite() {
        (vmin, vmax) = (0.0, 1.0);
    }
    if vmax <= vmin {
        vmax = vmin + if vmin == 0.0 { 1.0 } else { vmin.abs() * 1e-3 };
    }

    let (xm, ym) = (g.x_m(), g.y_m());
    let side = 720.0;
    let (pw, ph) = if xm >= ym {
        (side, side * ym / xm)
    } else {
        (side * xm / ym, side)
    };
    let (pw, ph) = (pw.max(200.0) as u32, ph.max(200.0) as u32);
    let (ylab, xlab, cap, marg, bar) = (80u32, 55u32, 40u32, 15u32, 200u32);
    let w = pw + ylab + 2 * marg + bar;
    let h = ph + xlab + cap + 2 * marg;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        let (left, right) = root.split_horizontally(w - bar);
        let mut chart = ChartBuilder::on(&left)
            .caption(&caption, (FONT, 20))
            .margin(marg)
            .x_label_area_size(xlab)
            .y_label_area_size(ylab)
            .build_cartesian_2d(0.0..xm, 0.0..ym)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(pe)?;
        let l = g.l_xy_m;
        chart
            .draw_series((0..cols).map(|c| {
                let (i, j) = (c % g.nx, c / g.nx);
                let colour = if cell_obst[c] || !cell_vals[c].is_finite() {
                    OBSTACLE_RGB
                } else {
                    let (r, gg, b) = colormap::viridis((cell_vals[c] - vmin) / (vmax - vmin));
                    RGBColor(r, gg, b)
                };
                let (x0, y0) = (i as f64 * l, j as f64 * l);
                Rectangle::new([(x0, y0), (x0 + l, y0 + l)], colour.filled())
            }))
            .map_err(pe)?;
        // Building footprints.
        let outline = BLACK.mix(0.75).stroke_width(1);
        for b in &city.buildings {
            for p in &b.footprint.0 {
                let ring: Vec<(f64, f64)> = p.exterior().coords().map(|c| (c.x, c.y)).collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(ring, outline)))
                    .map_err(pe)?;
            }
        }
        // No-fly zones.
        for z in &city.no_fly {
            let ring: Vec<(f64, f64)> = z.area.exterior().coords().map(|c| (c.x, c.y)).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    ring,
                    NO_FLY_RGB.stroke_width(3),
                )))
                .map_err(pe)?;
        }
        // Paths: black casing, colour on top, start/goal markers.
        for p in paths {
            if p.pts.is_empty() {
                continue;
            }
            let pts = p.pts.to_vec();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    BLACK.stroke_width(5),
                )))
                .map_err(pe)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts,
                    p.colour.stroke_width(3),
                )))
                .map_err(pe)?;
        }
        for p in paths {
            let (Some(&a), Some(&b)) = (p.pts.first(), p.pts.last()) else {
                continue;
            };
            let font = (FONT, 16).into_font().color(&BLACK);
            let start = EmptyElement::at(a)
                + Circle::new((0, 0), 7, WHITE.filled())
                + Circle::new((0, 0), 7, BLACK.stroke_width(2))
                + Text::new("S", (9, -18), font.clone());
            let goal = EmptyElement::at(b)
                + Rectangle::new([(-6, -6), (6, 6)], WHITE.filled())
                + Rectangle::new([(-6, -6), (6, 6)], BLACK.stroke_width(2))
                + Text::new("G", (9, -18), font);
            chart.draw_series(std::iter::once(start)).map_err(pe)?;
            chart.draw_series(std::iter::once(goal)).map_err(pe)?;
        }
        let keyed: Vec<(String, RGBColor)> = if paths.iter().any(|p| p.label.is_some()) {
            paths
                .iter()
                .map(|p| (p.label.unwrap_or("path").to_string(), p.colour))
                .collect()
        } else {
            vec![("path".to_string(), PATH_PALETTE[0])]
        };
        draw_colourbar(
            &right,
            vmin,
            vmax,
            legend_label,
            cap + marg,
            xlab + marg,
            &keyed,
        )?;
        root.present().map_err(pe)?;
    }
    to_png(&buf, w, h)
}

fn draw_colourbar(
    area: &DrawingArea<BitMapBackend, Shift>,
    vmin: f64,
    vmax: f64,
    label: &str,
    top: u32,
    bottom: u32,
    paths: &[(String, RGBColor)],
) -> Result<(), RenderError> {
    let (aw, ah) = area.dim_in_pixel();
    let legend_h = 24 * (4 + paths.len() as u32) + 4;
    let (bar_area, legend) = area.split_vertically(ah.saturating_sub(legend_h));
    let mut cb = ChartBuilder::on(&bar_area)
        .margin_top(top)
        .margin_bottom(bottom.saturating_sub(legend_h.min(bottom)))
        .margin_left(10)
        .margin_right(5)
        .y_label_area_size(0)
        .right_y_label_area_size(aw.saturating_sub(60).min(110))
        .build_cartesian_2d(0.0..1.0, vmin..vmax)
        .map_err(pe)?;
    let span = vmax - vmin;
    let fmt = move |v: &f64| fmt_value(*v, span);
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(7)
        .y_label_formatter(&fmt)
        .label_style((FONT, 13))
        .draw()
        .map_err(pe)?;
    let steps = 128;
    cb.draw_series((0..steps).map(|s| {
        let t0 = s as f64 / steps as f64;
        let t1 = (s + 1) as f64 / steps as f64;
        let (r, g, b) = colormap::viridis((t0 + t1) / 2.0);
        Rectangle::new(
            [(0.0, vmin + t0 * span), (1.0, vmin + t1 * span)],
            RGBColor(r, g, b).filled(),
        )
    }))
    .map_err(pe)?;
    cb.draw_series(std::iter::once(Rectangle::new(
        [(0.0, vmin), (1.0, vmax)],
        BLACK.stroke_width(1),
    )))
    .map_err(pe)?;
    // Label above the bar, wrapped to the column width.
    let font = (FONT, 14).into_font().color(&BLACK);
    let mut lines: Vec<String> = vec![String::new()];
    for word in label.split_whitespace() {
        let cur = lines.last_mut().expect("non-empty");
        if !cur.is_empty() && cur.len() + word.len() + 1 > 24 {
            lines.push(word.to_string());
        } else {
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(word);
        }
    }
    let n = lines.len() as i32;
    for (i, line) in lines.iter().enumerate() {
        let y = top as i32 - 8 - 17 * (n - i as i32);
        bar_area
            .draw(&Text::new(line.as_str(), (10, y.max(2)), font.clone()))
            .map_err(pe)?;
    }
    // Key for the overlays.
    let small = (FONT, 13).into_font().color(&BLACK);
    let mut rows: Vec<(String, Option<RGBColor>, u8)> = vec![
        ("obstacle".into(), None, 0),
        ("building outline".into(), None, 1),
        ("no-fly zone".into(), None, 2),
    ];
    rows.extend(paths.iter().map(|(l, c)| (l.clone(), Some(*c), 3)));
    rows.push(("S start, G goal".into(), None, 4));
    for (r, (text, colour, kind)) in rows.iter().enumerate() {
        let y = 6 + r as i32 * 24;
        let sw = [(10, y), (32, y + 14)];
        match kind {
            0 => legend
                .draw(&Rectangle::new(sw, OBSTACLE_RGB.filled()))
                .map_err(pe)?,
            1 => legend
                .draw(&Rectangle::new(sw, BLACK.stroke_width(1)))
                .map_err(pe)?,
            2 => legend
                .draw(&Rectangle::new(sw, NO_FLY_RGB.stroke_width(3)))
                .map_err(pe)?,
            3 => {
                let c = colour.unwrap_or(WHITE);
                legend
                    .draw(&PathElement::new(
                        vec![(10, y + 7), (32, y + 7)],
                        BLACK.stroke_width(5),
                    ))
                    .map_err(pe)?;
                legend
                    .draw(&PathElement::new(
                        vec![(10, y + 7), (32, y + 7)],
                        c.stroke_width(3),
                    ))
                    .map_err(pe)?;
            }
            _ => {
                legend
                    .draw(&Circle::new((14, y + 7), 5, BLACK.stroke_width(2)))
                    .map_err(pe)?;
                legend
                    .draw(&Rectangle::new(
                        [(23, y + 3), (31, y + 11)],
                        BLACK.stroke_width(2),
                    ))
                    .map_err(pe)?;
            }
        }
        legend
            .draw(&Text::new(text.as_str(), (40, y), small.clone()))
            .map_err(pe)?;
    }
    Ok(())
}

/// A side profile of a path: altitude above ground vs distance along the path, the ceiling as a
/// dashed red line, and the building heights under the path as grey bars (`ground_profile` is
/// (distance, building height or 0) samples; each bar spans to the next sample).
pub fn render_profile(
    distances_m: &[f64],
    altitudes_agl_m: &[f64],
    ground_profile: &[(f64, f64)],
    ceiling_m: f64,
    title: &str,
) -> Result<Vec<u8>, RenderError> {
    ensure_font();
    if distances_m.len() != altitudes_agl_m.len() {
        return Err(RenderError::BadInput(format!(
            "{} distances for {} altitudes",
            distances_m.len(),
            altitudes_agl_m.len()
        )));
    }
    let finite = |v: &f64| v.is_finite();
    if !distances_m.iter().all(finite)
        || !altitudes_agl_m.iter().all(finite)
        || !ground_profile
            .iter()
            .all(|(d, h)| d.is_finite() && h.is_finite())
        || !ceiling_m.is_finite()
    {
        return Err(RenderError::BadInput(
            "profile has a non-finite value".into(),
        ));
    }
    let dmax = distances_m
        .iter()
        .chain(ground_profile.iter().map(|(d, _)| d))
        .fold(0.0f64, |a, &b| a.max(b))
        .max(1.0);
    let top = altitudes_agl_m
        .iter()
        .chain(ground_profile.iter().map(|(_, h)| h))
        .fold(ceiling_m, |a, &b| a.max(b))
        .max(1.0)
        * 1.4; // headroom so the legend (upper right) sits above the ceiling line
    let (w, h) = (1000u32, 420u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..dmax, 0.0..top)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(210, 210, 210))
            .x_desc("distance along the path (m)")
            .y_desc("height above ground (m)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(pe)?;
        let mut gp: Vec<(f64, f64)> = ground_profile.to_vec();
        gp.sort_by(|a, b| a.0.total_cmp(&b.0));
        let bars: Vec<Rectangle<(f64, f64)>> = gp
            .iter()
            .enumerate()
            .filter(|(_, (_, hgt))| *hgt > 0.0)
            .map(|(n, &(d, hgt))| {
                let next = gp.get(n + 1).map(|p| p.0).unwrap_or(d + dmax / 200.0);
                Rectangle::new(
                    [(d, 0.0), (next.max(d), hgt)],
                    RGBColor(150, 150, 150).filled(),
                )
            })
            .collect();
        if !bars.is_empty() {
            chart
                .draw_series(bars)
                .map_err(pe)?
                .label("buildings under the path")
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 6), (x + 20, y + 6)],
                        RGBColor(150, 150, 150).filled(),
                    )
                });
        }
        // Dashed ceiling.
        let dash = dmax / 80.0;
        let dashes: Vec<PathElement<(f64, f64)>> = (0..80)
            .step_by(2)
            .map(|s| {
                PathElement::new(
                    vec![
                        (s as f64 * dash, ceiling_m),
                        ((s + 1) as f64 * dash, ceiling_m),
                    ],
                    NO_FLY_RGB.stroke_width(2),
                )
            })
            .collect();
        chart
            .draw_series(dashes)
            .map_err(pe)?
            .label(format!("ceiling {ceiling_m:.0} m"))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], NO_FLY_RGB.stroke_width(2))
            });
        let line: Vec<(f64, f64)> = distances_m
            .iter()
            .copied()
            .zip(altitudes_agl_m.iter().copied())
            .collect();
        let blue = RGBColor(20, 90, 200);
        chart
            .draw_series(LineSeries::new(line.clone(), blue.stroke_width(3)))
            .map_err(pe)?
            .label("path")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(3))
            });
        chart
            .draw_series(line.iter().map(|&p| Circle::new(p, 3, blue.filled())))
            .map_err(pe)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(pe)?;
        root.present().map_err(pe)?;
    }
    to_png(&buf, w, h)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::{Building, DefaultDensities, NoFlyZone};
    use crate::grid::GridSpec;
    use crate::risk::map::Weights;
    use geo::{polygon, MultiPolygon};

    fn tiny() -> (RiskMap, City) {
        let g = GridSpec::from_extent(1200.0, 800.0, 100.0, 30.0, 120.0, 1024).unwrap();
        let n = g.len();
        let fat: Vec<f64> = (0..n)
            .map(|i| 1e-9 * (1.0 + (i % 12) as f64 + (i / 12 % 8) as f64 * 0.5))
            .collect();
        let prop: Vec<f64> = (0..n).map(|i| (i % 7) as f64).collect();
        let noise: Vec<f64> = (0..n)
            .map(|i| if i < g.columns() { 200.0 } else { 0.0 })
            .collect();
        let mut obst = vec![false; n];
        for k in 0..2 {
            obst[g.index(crate::grid::Voxel::new(5, 4, k))] = true;
            obst[g.index(crate::grid::Voxel::new(6, 4, k))] = true;
        }
        let map = RiskMap::from_categories(g, fat, prop, noise, obst, Weights::default());
        let city = City {
            districts: vec![],
            defaults: DefaultDensities {
                population_density_per_km2: 1.0,
                traffic_density_per_km2: 1.0,
                sheltering: 0.5,
            },
            population: None,
            amenities: vec![],
            buildings: vec![Building {
                footprint: MultiPolygon::new(vec![
                    polygon![(x: 520.0, y: 420.0), (x: 680.0, y: 420.0), (x: 680.0, y: 480.0), (x: 520.0, y: 480.0)],
                ]),
                height_m: 50.0,
            }],
            roads: vec![],
            no_fly: vec![NoFlyZone {
                name: "base".into(),
                area: polygon![(x: 900.0, y: 100.0), (x: 1150.0, y: 100.0), (x: 1150.0, y: 300.0), (x: 900.0, y: 300.0)],
                floor_m: None,
                ceiling_m: None,
            }],
            terrain: None,
        };
        (map, city)
    }

    #[test]
    fn layer_png_is_valid_and_sized() {
        let (map, city) = tiny();
        let path = [
            (50.0, 50.0),
            (450.0, 350.0),
            (450.0, 650.0),
            (1150.0, 750.0),
        ];
        let png = render_layer(
            &map,
            &map.total,
            0,
            "Total risk",
            &city,
            Some(&path),
            "C_total (normalised)",
        )
        .unwrap();
        let (w, h) = png_size(&png).expect("a PNG");
        // 1200 × 800 m grid: plot 720 × 480 px plus axes, caption and colour bar.
        assert_eq!((w, h), (720 + 80 + 30 + 200, 480 + 55 + 40 + 30));
        if let Ok(dir) = std::env::var("RISKROUTE_RENDER_DIR") {
            std::fs::write(format!("{dir}/layer.png"), &png).unwrap();
            let f = render_layer(
                &map,
                &map.fatality,
                1,
                "Fatality",
                &city,
                None,
                "expected fatalities per flight hour",
            )
            .unwrap();
            std::fs::write(format!("{dir}/fatality.png"), &f).unwrap();
        }
        let e = render_layer(&map, &map.total, 4, "x", &city, None, "x").unwrap_err();
        assert!(e.to_string().contains("layer 4 does not exist"), "{e}");
        let e = render_layer(&map, &map.total[1..], 0, "x", &city, None, "x").unwrap_err();
        assert!(matches!(e, RenderError::BadInput(_)));
    }

    #[test]
    fn paths_png_is_valid() {
        let (map, city) = tiny();
        let a = vec![(50.0, 50.0), (1150.0, 750.0)];
        let b = vec![(50.0, 50.0), (50.0, 750.0), (1150.0, 750.0)];
        let png = render_paths(
            &map,
            &map.total,
            LayerView::MaxProjection,
            "Paths",
            &city,
            &[("Path1 distance", a, 0), ("Path4 all risks", b, 1)],
            "C_total",
        )
        .unwrap();
        assert!(png_size(&png).is_some());
        if let Ok(dir) = std::env::var("RISKROUTE_RENDER_DIR") {
            std::fs::write(format!("{dir}/paths.png"), &png).unwrap();
        }
    }

    #[test]
    fn profile_png_is_valid() {
        let d = [0.0, 100.0, 200.0, 341.4, 500.0];
        let alt = [15.0, 45.0, 75.0, 75.0, 15.0];
        let ground = [
            (0.0, 0.0),
            (50.0, 12.0),
            (150.0, 0.0),
            (250.0, 60.0),
            (300.0, 0.0),
        ];
        let png = render_profile(&d, &alt, &ground, 120.0, "Profile").unwrap();
        assert_eq!(png_size(&png), Some((1000, 420)));
        if let Ok(dir) = std::env::var("RISKROUTE_RENDER_DIR") {
            std::fs::write(format!("{dir}/profile.png"), &png).unwrap();
        }
        assert!(render_profile(&d, &alt[1..], &ground, 120.0, "x").is_err());
    }

    #[test]
    fn value_labels() {
        assert_eq!(fmt_value(2.18292e-9, 1e-9), "2.18e-9");
        assert_eq!(fmt_value(0.5, 1.0), "0.50");
        assert_eq!(fmt_value(0.25, 0.5), "0.250");
        assert_eq!(fmt_value(150.0, 200.0), "150");
        assert_eq!(fmt_value(0.0, 1.0), "0");
    }
}
