//! The column beside a top view: the colour bar with its ticks and wrapped label, and under it
//! the key of the overlays (obstacle, building outline, no-fly zone, each path, start/goal).

use super::canvas::{Area, FONT};
use super::colormap;
use super::top::{NO_FLY_RGB, OBSTACLE_RGB};
use super::RenderError;
use plotters::prelude::*;

/// A path named in the key, with its colour.
pub struct KeyedPath {
    /// Key text.
    pub label: String,
    /// Line colour.
    pub colour: RGBColor,
}

/// Tick label for a colour-scale value: scientific for very small or large magnitudes.
pub fn fmt_value(v: f64, span: f64) -> String {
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

/// Draw the colour bar over `vmin..vmax` (label above it, `top`/`bottom` pixels of margin to
/// line up with the plot beside it) and the overlay key into `area`.
pub fn draw_colourbar(
    area: &Area,
    vmin: f64,
    vmax: f64,
    label: &str,
    top: u32,
    bottom: u32,
    paths: &[KeyedPath],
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
        .build_cartesian_2d(0.0..1.0, vmin..vmax)?;
    let span = vmax - vmin;
    let fmt = move |v: &f64| fmt_value(*v, span);
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(7)
        .y_label_formatter(&fmt)
        .label_style((FONT, 13))
        .draw()?;
    let steps = 128;
    cb.draw_series((0..steps).map(|s| {
        let t0 = s as f64 / steps as f64;
        let t1 = (s + 1) as f64 / steps as f64;
        let (r, g, b) = colormap::viridis((t0 + t1) / 2.0);
        Rectangle::new(
            [(0.0, vmin + t0 * span), (1.0, vmin + t1 * span)],
            RGBColor(r, g, b).filled(),
        )
    }))?;
    cb.draw_series(std::iter::once(Rectangle::new(
        [(0.0, vmin), (1.0, vmax)],
        BLACK.stroke_width(1),
    )))?;
    draw_label(&bar_area, label, top)?;
    draw_key(&legend, paths)
}

/// The colour-scale label above the bar, wrapped to the column width.
fn draw_label(bar_area: &Area, label: &str, top: u32) -> Result<(), RenderError> {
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
        bar_area.draw(&Text::new(line.as_str(), (10, y.max(2)), font.clone()))?;
    }
    Ok(())
}

/// What a row of the overlay key shows.
enum Swatch {
    Obstacle,
    Outline,
    NoFly,
    Path(RGBColor),
    StartGoal,
}

/// The key of the overlays, one row each.
fn draw_key(legend: &Area, paths: &[KeyedPath]) -> Result<(), RenderError> {
    let small = (FONT, 13).into_font().color(&BLACK);
    let mut rows: Vec<(String, Swatch)> = vec![
        ("obstacle".into(), Swatch::Obstacle),
        ("building outline".into(), Swatch::Outline),
        ("no-fly zone".into(), Swatch::NoFly),
    ];
    rows.extend(
        paths
            .iter()
            .map(|p| (p.label.clone(), Swatch::Path(p.colour))),
    );
    rows.push(("S start, G goal".into(), Swatch::StartGoal));
    for (r, (text, swatch)) in rows.iter().enumerate() {
        let y = 6 + r as i32 * 24;
        let sw = [(10, y), (32, y + 14)];
        match swatch {
            Swatch::Obstacle => legend.draw(&Rectangle::new(sw, OBSTACLE_RGB.filled()))?,
            Swatch::Outline => legend.draw(&Rectangle::new(sw, BLACK.stroke_width(1)))?,
            Swatch::NoFly => legend.draw(&Rectangle::new(sw, NO_FLY_RGB.stroke_width(3)))?,
            Swatch::Path(c) => {
                legend.draw(&PathElement::new(
                    vec![(10, y + 7), (32, y + 7)],
                    BLACK.stroke_width(5),
                ))?;
                legend.draw(&PathElement::new(
                    vec![(10, y + 7), (32, y + 7)],
                    c.stroke_width(3),
                ))?;
            }
            Swatch::StartGoal => {
                legend.draw(&Circle::new((14, y + 7), 5, BLACK.stroke_width(2)))?;
                legend.draw(&Rectangle::new(
                    [(23, y + 3), (31, y + 11)],
                    BLACK.stroke_width(2),
                ))?;
            }
        }
        legend.draw(&Text::new(text.as_str(), (40, y), small.clone()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_labels() {
        assert_eq!(fmt_value(2.18292e-9, 1e-9), "2.18e-9");
        assert_eq!(fmt_value(0.5, 1.0), "0.50");
        assert_eq!(fmt_value(0.25, 0.5), "0.250");
        assert_eq!(fmt_value(150.0, 200.0), "150");
        assert_eq!(fmt_value(0.0, 1.0), "0");
    }
}
