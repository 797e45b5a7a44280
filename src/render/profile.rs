//! The side profile of a path: height above ground against distance along the path, the ceiling
//! as a dashed red line, the buildings under the path as grey bars.

use super::canvas::{draw_png, draw_series_key, line_chart_mesh, FONT};
use super::top::NO_FLY_RGB;
use super::RenderError;
use plotters::prelude::*;

/// Colour of the building bars.
pub const BUILDING_RGB: RGBColor = RGBColor(150, 150, 150);
/// Colour of the path line and its markers.
pub const PATH_RGB: RGBColor = RGBColor(20, 90, 200);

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
    if distances_m.len() != altitudes_agl_m.len() {
        return Err(RenderError::LengthMismatch {
            what: "the altitude list",
            got: altitudes_agl_m.len(),
            want: distances_m.len(),
        });
    }
    let finite = |v: &f64| v.is_finite();
    if !distances_m.iter().all(finite)
        || !altitudes_agl_m.iter().all(finite)
        || !ground_profile
            .iter()
            .all(|(d, h)| d.is_finite() && h.is_finite())
        || !ceiling_m.is_finite()
    {
        return Err(RenderError::NonFinite("the profile"));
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
    draw_png(w, h, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..dmax, 0.0..top)?;
        line_chart_mesh(
            &mut chart.configure_mesh(),
            "distance along the path (m)",
            "height above ground (m)",
        )
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;
        let mut gp: Vec<(f64, f64)> = ground_profile.to_vec();
        gp.sort_by(|a, b| a.0.total_cmp(&b.0));
        let bars: Vec<Rectangle<(f64, f64)>> = gp
            .iter()
            .enumerate()
            .filter(|(_, (_, hgt))| *hgt > 0.0)
            .map(|(n, &(d, hgt))| {
                let next = gp.get(n + 1).map(|p| p.0).unwrap_or(d + dmax / 200.0);
                Rectangle::new([(d, 0.0), (next.max(d), hgt)], BUILDING_RGB.filled())
            })
            .collect();
        if !bars.is_empty() {
            chart
                .draw_series(bars)?
                .label("buildings under the path")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 20, y + 6)], BUILDING_RGB.filled())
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
            .draw_series(dashes)?
            .label(format!("ceiling {ceiling_m:.0} m"))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], NO_FLY_RGB.stroke_width(2))
            });
        let line: Vec<(f64, f64)> = distances_m
            .iter()
            .copied()
            .zip(altitudes_agl_m.iter().copied())
            .collect();
        chart
            .draw_series(LineSeries::new(line.clone(), PATH_RGB.stroke_width(3)))?
            .label("path")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], PATH_RGB.stroke_width(3))
            });
        chart.draw_series(line.iter().map(|&p| Circle::new(p, 3, PATH_RGB.filled())))?;
        draw_series_key(&mut chart)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::canvas::{png_size, Picture};

    const D: [f64; 5] = [0.0, 100.0, 200.0, 341.4, 500.0];
    const ALT: [f64; 5] = [15.0, 45.0, 75.0, 75.0, 15.0];
    const GROUND: [(f64, f64); 5] = [
        (0.0, 0.0),
        (50.0, 12.0),
        (150.0, 0.0),
        (250.0, 60.0),
        (300.0, 0.0),
    ];

    fn rgb(c: RGBColor) -> (u8, u8, u8) {
        (c.0, c.1, c.2)
    }

    /// Row (pixel y) with the most pixels of colour `c`, and how many it has.
    fn busiest_row(p: &Picture, c: (u8, u8, u8)) -> (u32, u32) {
        (0..p.h)
            .map(|y| (y, (0..p.w).filter(|&x| p.at(x, y) == c).count() as u32))
            .max_by_key(|&(_, n)| n)
            .unwrap()
    }

    #[test]
    fn profile_is_a_png_and_rejects_bad_input() {
        let png = render_profile(&D, &ALT, &GROUND, 120.0, "Profile").unwrap();
        assert!(png_size(&png).is_some());
        if let Ok(dir) = std::env::var("RISKROUTE_RENDER_DIR") {
            std::fs::write(format!("{dir}/profile.png"), &png).unwrap();
        }
        let e = render_profile(&D, &ALT[1..], &GROUND, 120.0, "x").unwrap_err();
        assert!(
            matches!(
                e,
                RenderError::LengthMismatch {
                    got: 4,
                    want: 5,
                    ..
                }
            ),
            "{e}"
        );
        let e = render_profile(&D, &ALT, &GROUND, f64::NAN, "x").unwrap_err();
        assert!(matches!(e, RenderError::NonFinite(_)), "{e}");
    }

    /// What is drawn where: the dashed ceiling is one horizontal red row; the 60 m building bar reaches half-way from the ground to the 120 m ceiling line (the
    /// y axis is linear from 0), and the 12 m bar a tenth of the way; the path's highest pixels
    /// (75 m) sit at 75/120 of that height.
    #[test]
    fn ceiling_buildings_and_path_are_drawn_to_scale() {
        let p = Picture::decode(&render_profile(&D, &ALT, &GROUND, 120.0, "Profile").unwrap());
        let (ceiling_y, n) = busiest_row(&p, rgb(NO_FLY_RGB));
        assert!(n > 300, "the dashed ceiling spans the plot: {n} red pixels");
        // Above the ceiling sits the series key (its swatches have the same colours): look at
        // the rows below the ceiling line only.
        let below = ceiling_y + 3;
        // Pixels in runs of 5 of one colour: drawn shapes, not the anti-aliased axis text.
        let run = |x: u32, y: u32, c: (u8, u8, u8)| {
            let same = |r: std::ops::Range<u32>| r.end <= p.w && r.clone().all(|x| p.at(x, y) == c);
            same(x..x + 5) || (x >= 4 && same(x - 4..x + 1))
        };
        let bars = p
            .bbox(|x, y, c| y > below && c == rgb(BUILDING_RGB) && run(x, y, c))
            .expect("building bars");
        // The bars start at 0 m: their lowest row is the ground; the tallest is the 60 m one.
        let ground_y = bars.3 as f64;
        let frac = |y: f64| (ground_y - y) / (ground_y - ceiling_y as f64);
        assert!(
            (frac(bars.1 as f64) - 0.5).abs() < 0.01,
            "{}",
            frac(bars.1 as f64)
        );
        // The 12 m bar is the leftmost one (distance 50..150).
        let left_bar_top = (below..p.h)
            .find(|&y| p.at(bars.0 + 2, y) == rgb(BUILDING_RGB))
            .unwrap();
        assert!((frac(left_bar_top as f64) - 0.1).abs() < 0.01);
        // The path's highest pixels are the 75 m plateau (3 px line, 3 px markers).
        let path = p
            .bbox(|x, y, c| y > below && c == rgb(PATH_RGB) && run(x, y, c))
            .expect("path pixels");
        let path_top = frac(path.1 as f64);
        assert!((path_top - 75.0 / 120.0).abs() < 0.03, "{path_top}");
        // With a 200 m ceiling the axis grows: the 60 m bar reaches 0.3 of the way to it.
        let p = Picture::decode(&render_profile(&D, &ALT, &GROUND, 200.0, "Profile").unwrap());
        let (ceiling_y, _) = busiest_row(&p, rgb(NO_FLY_RGB));
        let run = |x: u32, y: u32, c: (u8, u8, u8)| {
            let same = |r: std::ops::Range<u32>| r.end <= p.w && r.clone().all(|x| p.at(x, y) == c);
            same(x..x + 5) || (x >= 4 && same(x - 4..x + 1))
        };
        let bars = p
            .bbox(|x, y, c| y > ceiling_y + 3 && c == rgb(BUILDING_RGB) && run(x, y, c))
            .unwrap();
        let frac = (bars.3 - bars.1) as f64 / (bars.3 - ceiling_y) as f64;
        assert!((frac - 0.3).abs() < 0.01, "{frac}");
    }
}
