//! Simple line plots for the experiments (the paper's Figs. 13 and 14, and the scaling plot),
//! drawn with plotters' bitmap backend and encoded to PNG in memory by `render::canvas`, which
//! also gives them the embedded font (`assets/DejaVuSans.ttf`) and the grid and key styling of
//! the side profile.

use crate::render::canvas::{draw_png, draw_series_key, line_chart_mesh, FONT};
use crate::render::RenderError;
use plotters::prelude::*;

/// Series colours, by index.
pub const COLOURS: [RGBColor; 5] = [
    RGBColor(20, 90, 200),
    RGBColor(220, 60, 30),
    RGBColor(30, 160, 60),
    RGBColor(150, 60, 180),
    RGBColor(90, 90, 90),
];

/// One series of a [`line_plot`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its name in the key.
    pub label: String,
    /// Its points (x, y), in the order the line joins them.
    pub points: Vec<(f64, f64)>,
}

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic (all values must be > 0).
    Log,
}

/// A line plot with markers of several series; PNG bytes.
pub fn line_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    x_scale: Scale,
    y_scale: Scale,
) -> Result<Vec<u8>, RenderError> {
    let pts = || series.iter().flat_map(|s| s.points.iter());
    if pts().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
        return Err(RenderError::NonFinite("the plot"));
    }
    let bounds = |f: &dyn Fn(&(f64, f64)) -> f64, s: Scale| -> Result<(f64, f64), RenderError> {
        let (mut lo, mut hi) = pts()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
                (a.0.min(v), a.1.max(v))
            });
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        match s {
            Scale::Linear => {
                let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-3).max(1e-12);
                Ok((lo - pad, hi + pad))
            }
            Scale::Log => {
                if lo <= 0.0 {
                    return Err(RenderError::LogAxisNotPositive);
                }
                Ok((lo / 1.3, hi * 1.3))
            }
        }
    };
    let (x0, x1) = bounds(&|p| p.0, x_scale)?;
    let (y0, y1) = bounds(&|p| p.1, y_scale)?;
    let (w, h) = (1000u32, 520u32);
    draw_png(w, h, |root| {
        let mut b = ChartBuilder::on(root);
        b.caption(title, (FONT, 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                line_chart_mesh(&mut chart.configure_mesh(), x_label, y_label).draw()?;
                for (n, s) in series.iter().enumerate() {
                    let (label, p) = (&s.label, &s.points);
                    let c = COLOURS[n % COLOURS.len()];
                    chart
                        .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))?
                        .label(label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                        });
                    chart.draw_series(p.iter().map(|&q| Circle::new(q, 3, c.filled())))?;
                }
                draw_series_key(&mut chart)?;
            }};
        }
        match (x_scale, y_scale) {
            (Scale::Linear, Scale::Linear) => draw!(b.build_cartesian_2d(x0..x1, y0..y1)?),
            (Scale::Log, Scale::Linear) => {
                draw!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?)
            }
            (Scale::Linear, Scale::Log) => {
                draw!(b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?)
            }
            (Scale::Log, Scale::Log) => {
                draw!(b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?)
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_are_pngs() {
        let series = |label: &str, points: &[(f64, f64)]| Series {
            label: label.to_string(),
            points: points.to_vec(),
        };
        let s = vec![
            series("a", &[(1.0, 2.0), (2.0, 3.0), (3.0, 2.5)]),
            series("b", &[(1.0, 1.0), (3.0, 4.0)]),
        ];
        for (xs, ys) in [(Scale::Linear, Scale::Linear), (Scale::Log, Scale::Log)] {
            let png = line_plot("t", "x", "y", &s, xs, ys).unwrap();
            assert_eq!(crate::render::png_size(&png), Some((1000, 520)));
        }
        let bad = vec![series("a", &[(0.0, 1.0)])];
        assert!(line_plot("t", "x", "y", &bad, Scale::Log, Scale::Linear).is_err());
    }
}
