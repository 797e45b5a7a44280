//! Top views of a risk map: one layer ([`render_layer`], the paper's Fig. 9) or several paths
//! over a layer or the max projection ([`render_paths`], Fig. 12). See the module docs of
//! [`crate::render`] for what is drawn.

use super::canvas::{draw_png, FONT};
use super::colormap;
use super::colourbar::{draw_colourbar, KeyedPath};
use super::RenderError;
use crate::city::City;
use crate::risk::map::RiskMap;
use plotters::prelude::*;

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
    let range = value_range(values, &map.obstacle);
    render_layer_in_range(map, values, range, k, title, city, path, legend_label)
}

/// [`render_layer`] with the colour scale's range given (`value_range(values, &map.obstacle)`,
/// which scans every voxel): for a caller drawing several layers of one array.
#[allow(clippy::too_many_arguments)]
pub fn render_layer_in_range(
    map: &RiskMap,
    values: &[f64],
    range: (f64, f64),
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
        Some(range),
    )
}

/// A path for [`render_paths`].
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledPath<'a> {
    /// Its name in the legend.
    pub label: &'a str,
    /// The points drawn, in local metres (x east, y north).
    pub polyline_m: Vec<(f64, f64)>,
    /// Its colour: an index into [`PATH_PALETTE`] (modulo its length).
    pub colour: usize,
}

/// A top view comparing several paths over one layer or the max projection (the paper's
/// Fig. 12). Colours from [`PATH_PALETTE`].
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
        .map(|p| PathSpec {
            label: Some(p.label),
            pts: &p.polyline_m,
            colour: PATH_PALETTE[p.colour % PATH_PALETTE.len()],
        })
        .collect();
    top_view(map, values, view, title, city, &specs, legend_label, None)
}

struct PathSpec<'a> {
    label: Option<&'a str>,
    pts: &'a [(f64, f64)],
    colour: RGBColor,
}

fn check_polyline(pts: &[(f64, f64)]) -> Result<(), RenderError> {
    if pts.iter().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
        return Err(RenderError::NonFinite("path"));
    }
    Ok(())
}

/// The cells of one view: values, obstacle flags (per column) and the caption.
fn view_cells(
    map: &RiskMap,
    values: &[f64],
    view: LayerView,
    title: &str,
) -> Result<(Vec<f64>, Vec<bool>, String), RenderError> {
    let g = map.grid;
    let cols = g.columns();
    match view {
        LayerView::Layer(k) => {
            if k >= g.nz {
                return Err(RenderError::NoSuchLayer { k, nz: g.nz });
            }
            let r = k * cols..(k + 1) * cols;
            Ok((
                values[r.clone()].to_vec(),
                map.obstacle[r].to_vec(),
                format!("{title} — layer {k}, {:.0} m AGL", g.layer_altitude(k)),
            ))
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
            Ok((v, o, format!("{title} — max over layers")))
        }
    }
}

/// The colour-scale range: the finite non-obstacle values of the whole array (all layers), never
/// empty.
pub fn value_range(values: &[f64], obstacle: &[bool]) -> (f64, f64) {
    let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for (v, o) in values.iter().zip(obstacle) {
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
    (vmin, vmax)
}

/// `range`: the colour scale's (None: [`value_range`] of `values`).
#[allow(clippy::too_many_arguments)]
fn top_view(
    map: &RiskMap,
    values: &[f64],
    view: LayerView,
    title: &str,
    city: &City,
    paths: &[PathSpec],
    legend_label: &str,
    range: Option<(f64, f64)>,
) -> Result<Vec<u8>, RenderError> {
    let g = map.grid;
    if values.len() != g.len() {
        return Err(RenderError::LengthMismatch {
            what: "the value array",
            got: values.len(),
            want: g.len(),
        });
    }
    let (cell_vals, cell_obst, caption) = view_cells(map, values, view, title)?;
    for p in paths {
        check_polyline(p.pts)?;
    }
    let (vmin, vmax) = range.unwrap_or_else(|| value_range(values, &map.obstacle));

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
    draw_png(w, h, |root| {
        let (left, right) = root.split_horizontally(w - bar);
        let mut chart = ChartBuilder::on(&left)
            .caption(&caption, (FONT, 20))
            .margin(marg)
            .x_label_area_size(xlab)
            .y_label_area_size(ylab)
            .build_cartesian_2d(0.0..xm, 0.0..ym)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()?;
        let colour = |c: usize| {
            if cell_obst[c] || !cell_vals[c].is_finite() {
                OBSTACLE_RGB
            } else {
                let (r, gg, b) = colormap::viridis((cell_vals[c] - vmin) / (vmax - vmin));
                RGBColor(r, gg, b)
            }
        };
        chart.draw_series(std::iter::once(CellRaster::new(g, &colour)))?;
        // Building footprints.
        let outline = BLACK.mix(0.75).stroke_width(1);
        for b in &city.buildings {
            for p in &b.footprint.0 {
                let ring: Vec<(f64, f64)> = p.exterior().coords().map(|c| (c.x, c.y)).collect();
                chart.draw_series(std::iter::once(PathElement::new(ring, outline)))?;
            }
        }
        // No-fly zones.
        for z in &city.no_fly {
            let ring: Vec<(f64, f64)> = z.area.exterior().coords().map(|c| (c.x, c.y)).collect();
            chart.draw_series(std::iter::once(PathElement::new(
                ring,
                NO_FLY_RGB.stroke_width(3),
            )))?;
        }
        // Paths: black casing, colour on top, start/goal markers.
        for p in paths {
            if p.pts.is_empty() {
                continue;
            }
            let pts = p.pts.to_vec();
            chart.draw_series(std::iter::once(PathElement::new(
                pts.clone(),
                BLACK.stroke_width(5),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                pts,
                p.colour.stroke_width(3),
            )))?;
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
            chart.draw_series(std::iter::once(start))?;
            chart.draw_series(std::iter::once(goal))?;
        }
        let keyed: Vec<KeyedPath> = if paths.iter().any(|p| p.label.is_some()) {
            paths
                .iter()
                .map(|p| KeyedPath {
                    label: p.label.unwrap_or("path").to_string(),
                    colour: p.colour,
                })
                .collect()
        } else {
            vec![KeyedPath {
                label: "path".to_string(),
                colour: PATH_PALETTE[0],
            }]
        };
        draw_colourbar(
            &right,
            vmin,
            vmax,
            legend_label,
            cap + marg,
            xlab + marg,
            &keyed,
        )
    })
}

/// The cells of a top view as one element: each cell is drawn exactly as a filled
/// `Rectangle::new([(x0, y0), (x0 + l, y0 + l)], colour.filled())` would be (corners mapped
/// and clipped to the plotting area by plotters, then `draw_rect` with the corners ordered),
/// in the same order, but a cell costs one `draw_rect` instead of an element: the corners'
/// pixel positions are separable (x from i, y from j), so plotters maps 2·max(nx, ny) points
/// instead of 2·nx·ny, and cells narrower than a pixel (drawn as nothing) are skipped before
/// their colour is looked up. The pictures are byte-identical to drawing the rectangles.
struct CellRaster<'c> {
    nx: usize,
    ny: usize,
    /// Per index k: (k·l, k·l) and (k·l + l, k·l + l), k < max(nx, ny).
    corners: Vec<(f64, f64)>,
    colour: &'c dyn Fn(usize) -> RGBColor,
}

impl<'c> CellRaster<'c> {
    fn new(g: crate::grid::GridSpec, colour: &'c dyn Fn(usize) -> RGBColor) -> Self {
        let l = g.l_xy_m;
        let corners = (0..g.nx.max(g.ny))
            .flat_map(|k| {
                let v0 = k as f64 * l;
                [(v0, v0), (v0 + l, v0 + l)]
            })
            .collect();
        CellRaster {
            nx: g.nx,
            ny: g.ny,
            corners,
            colour,
        }
    }
}

impl<'a, 'c> plotters::element::PointCollection<'a, (f64, f64)> for &'a CellRaster<'c> {
    type Point = &'a (f64, f64);
    type IntoIter = &'a [(f64, f64)];
    fn point_iter(self) -> Self::IntoIter {
        &self.corners
    }
}

impl<DB: DrawingBackend> plotters::element::Drawable<DB> for CellRaster<'_> {
    fn draw<I: Iterator<Item = plotters_backend::BackendCoord>>(
        &self,
        points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), plotters_backend::DrawingErrorKind<DB::ErrorType>> {
        let mapped: Vec<(i32, i32)> = points.collect();
        // Pixel span [lo, hi] of cell index k along x (`.0`) or y (`.1`), as Rectangle orders
        // its corners.
        let span = |k: usize, axis: fn((i32, i32)) -> i32| {
            let (a, b) = (axis(mapped[2 * k]), axis(mapped[2 * k + 1]));
            (a.min(b), a.max(b))
        };
        let xs: Vec<(i32, i32)> = (0..self.nx).map(|i| span(i, |p| p.0)).collect();
        for j in 0..self.ny {
            let (y0, y1) = span(j, |p| p.1);
            if y0 == y1 {
                continue; // a zero-height rectangle fills nothing
            }
            for (i, &(x0, x1)) in xs.iter().enumerate() {
                if x0 == x1 {
                    continue;
                }
                let c = (self.colour)(j * self.nx + i);
                backend.draw_rect((x0, y0), (x1, y1), &c.filled(), true)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::city::{Building, DefaultDensities, NoFlyZone};
    use crate::grid::{GridSpec, Voxel};
    use crate::render::canvas::{png_size, Picture};
    use crate::risk::map::Weights;
    use geo::{polygon, MultiPolygon};
    use std::collections::HashSet;

    /// A 1200 × 800 m map of 12 × 8 × 4 cells: obstacles in cells (5..=6, 4) of layers 0-1, a
    /// building over them and a no-fly zone at (900..1150, 100..300) m.
    pub(crate) fn tiny() -> (RiskMap, City) {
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
            obst[g.index(Voxel::new(5, 4, k))] = true;
            obst[g.index(Voxel::new(6, 4, k))] = true;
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

    fn rgb(c: RGBColor) -> (u8, u8, u8) {
        (c.0, c.1, c.2)
    }

    #[test]
    fn layer_png_is_valid_and_rejects_bad_input() {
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
        assert!(png_size(&png).is_some());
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
        assert!(matches!(e, RenderError::LengthMismatch { .. }), "{e}");
        let bad = [(0.0, f64::NAN)];
        let e = render_layer(&map, &map.total, 0, "x", &city, Some(&bad), "x").unwrap_err();
        assert!(matches!(e, RenderError::NonFinite("path")), "{e}");
    }

    /// What is drawn where, found in the picture itself: the colour bar is a vertical run of the
    /// scale's colours, yellow (the maximum) at the top and purple (the minimum) at the bottom;
    /// the cells fill a plot whose aspect is the grid's 3:2; the obstacle cells (5..=6, 4) and
    /// the no-fly outline sit where their metres put them in that plot, north up.
    #[test]
    fn colour_bar_cells_and_overlays_are_where_they_belong() {
        let (map, city) = tiny();
        let p = Picture::decode(
            &render_layer(&map, &map.total, 0, "Total", &city, None, "C_total").unwrap(),
        );
        // The colour bar's colours (128 steps) and the column where most of them are.
        let bar: HashSet<(u8, u8, u8)> = (0..128)
            .map(|s| colormap::viridis((s as f64 + 0.5) / 128.0))
            .collect();
        let count = |x: u32| (0..p.h).filter(|&y| bar.contains(&p.at(x, y))).count();
        let bar_x = (0..p.w).max_by_key(|&x| count(x)).unwrap();
        assert!(count(bar_x) > 200, "a tall colour bar: {}", count(bar_x));
        let column: Vec<(u8, u8, u8)> = (0..p.h)
            .map(|y| p.at(bar_x, y))
            .filter(|c| bar.contains(c))
            .collect();
        assert_eq!(
            column[0],
            colormap::viridis(127.5 / 128.0),
            "maximum on top"
        );
        assert_eq!(*column.last().unwrap(), colormap::viridis(0.5 / 128.0));
        let bar_left = (0..bar_x).rev().find(|&x| count(x) < 100).unwrap();
        // The plot: the bounding box of the cell colours left of the bar.
        let (vmin, vmax) = value_range(&map.total, &map.obstacle);
        let cols = map.grid.columns();
        let cells: HashSet<(u8, u8, u8)> = (0..cols)
            .filter(|&c| !map.obstacle[c])
            .map(|c| colormap::viridis((map.total[c] - vmin) / (vmax - vmin)))
            .collect();
        let plot = p
            .bbox(|x, _, c| x < bar_left && cells.contains(&c))
            .expect("cells");
        let (pw, ph) = ((plot.2 - plot.0 + 1) as f64, (plot.3 - plot.1 + 1) as f64);
        // Metres → pixels in that plot, per axis. (The plot is 719 × 493 px: plotters' caption
        // takes more than the 40 px the layout reserves, so the scale is not quite equal.)
        assert!(pw > 600.0 && ph > 400.0, "{pw} × {ph}");
        let px = |e: f64| plot.0 as f64 + e / 1200.0 * pw;
        let py = |n: f64| plot.1 as f64 + (800.0 - n) / 800.0 * ph;
        // Pixels in runs of 5 of one colour: drawn shapes, not the anti-aliased axis text.
        let run = |x: u32, y: u32, c: (u8, u8, u8)| {
            let inside = (plot.0..=plot.2).contains(&x) && (plot.1..=plot.3).contains(&y);
            let same = |r: std::ops::Range<u32>| r.end <= p.w && r.clone().all(|x| p.at(x, y) == c);
            inside && (same(x..x + 5) || (x >= 4 && same(x - 4..x + 1)))
        };
        let grey = p
            .bbox(|x, y, c| x < bar_left && c == rgb(OBSTACLE_RGB) && run(x, y, c))
            .expect("obstacle cells");
        let near = |a: u32, b: f64, tol: f64| (a as f64 - b).abs() <= tol;
        assert!(
            near(grey.0, px(500.0), 1.5) && near(grey.2, px(700.0) - 1.0, 1.5),
            "{grey:?}"
        );
        assert!(
            near(grey.1, py(500.0), 1.5) && near(grey.3, py(400.0) - 1.0, 1.5),
            "{grey:?}"
        );
        let red = p
            .bbox(|x, y, c| x < bar_left && c == rgb(NO_FLY_RGB) && run(x, y, c))
            .expect("no-fly outline");
        assert!(
            near(red.0, px(900.0), 3.0) && near(red.2, px(1150.0), 3.0),
            "{red:?}"
        );
        assert!(
            near(red.1, py(300.0), 3.0) && near(red.3, py(100.0), 3.0),
            "{red:?}"
        );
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
            &[
                LabelledPath {
                    label: "Path1 distance",
                    polyline_m: a,
                    colour: 0,
                },
                LabelledPath {
                    label: "Path4 all risks",
                    polyline_m: b,
                    colour: 1,
                },
            ],
            "C_total",
        )
        .unwrap();
        assert!(png_size(&png).is_some());
        if let Ok(dir) = std::env::var("RISKROUTE_RENDER_DIR") {
            std::fs::write(format!("{dir}/paths.png"), &png).unwrap();
        }
    }
}
