//! The local building fit of the property-damage model (SPEC §3, Decisions): per column, μ and
//! σ_ln of ln h over the buildings whose footprint centroid lies within `property_radius_m` of
//! the column centroid, and their coverage ρ_b = Σ footprint area / (π r²), capped at 1.
//!
//! Exact "centroid within radius" through per-cell bins: bins wholly inside the disc come from
//! row prefix sums, bins on its rim are checked building by building. The moments are exact
//! integers ([`super::fit`]), so prefix differences lose nothing and equal heights give σ_ln = 0
//! exactly. Buildings whose height has no logarithm (0 m, which GeoJSON and OSM tags allow) take
//! part in neither the fit nor the coverage.
//!
//! Speed (the 4 M columns of a 20 km city at 10 m cells): the bin ranges of a row are integer
//! shifts of the column index, computed once per grid row; columns are walked in tiles whose
//! prefix sums stay in cache, bin row by bin row across a tile's columns. Each column's sums
//! still come in the same order (the coverage is a floating-point sum), so every walk gives the
//! same bits (`Walk`, tested against the plain per-column walk).

use super::build::RiskParams;
use super::fit::{self, LnMoments, LnScale};
use crate::city::City;
use crate::grid::GridSpec;
use crate::rounding::{ceil_i64, floor_i64};

/// Per-column results of the local fit, index `j * nx + i`.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFits {
    /// μ of ln h (local, else city-wide, else the fallback).
    pub mu: Vec<f64>,
    /// σ_ln of ln h before the floor (local, else city-wide, else the fallback).
    pub sigma_ln: Vec<f64>,
    /// Building coverage ρ_b ∈ [0, 1].
    pub coverage: Vec<f64>,
}

/// A building as the column pass sees it.
#[derive(Clone, Copy)]
struct Binned {
    x: f64,
    y: f64,
    q: i64,
    area_m2: f64,
    q2: i128,
}

/// The city-wide fit (≥ `min_fit_buildings` buildings), else the fallback (μ, σ_ln).
pub fn city_wide_fit(city: &City, p: &RiskParams) -> (f64, f64) {
    match fit::fit_lognormal(city.buildings.iter().map(|b| b.height_m)) {
        Some(f) if f.n >= p.min_fit_buildings => (f.mu, f.sigma_ln),
        _ => (p.fallback_mu, p.fallback_sigma),
    }
}

/// The local fit and coverage of every column (see the module documentation).
pub fn local_fits(grid: &GridSpec, city: &City, p: &RiskParams) -> LocalFits {
    local_fits_with(grid, city, p, Walk::FAST)
}

/// How the column pass walks the columns. Every walk gives each column the same bins and the
/// same sums in the same order, so the same fits bit for bit (a test); [`Walk::FAST`] is several
/// times faster than a plain walk, row by row with per-column geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Walk {
    geometry: BinGeometry,
    /// Grid rows per parallel task.
    band_rows: usize,
    /// Columns per tile (see [`local_fits_with`]); `None`: as many as fit [`TILE_BYTES`].
    tile_columns: Option<usize>,
}

impl Walk {
    const FAST: Walk = Walk {
        geometry: BinGeometry::PerRow,
        band_rows: BAND_ROWS,
        tile_columns: None,
    };
}

/// How a column finds the bins its disc meets: the same bins, so the same fits bit for bit (a
/// test); [`BinGeometry::PerRow`] is several times faster.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BinGeometry {
    /// Each column computes its own bin ranges with floors of its centroid's coordinates.
    #[cfg_attr(not(test), allow(dead_code))]
    PerColumn,
    /// The ranges are computed once per grid row as integer shifts ([`bin_shifts`]) of the
    /// column index, falling back to the per-column floors where a shift is not provably exact.
    PerRow,
}

fn local_fits_with(grid: &GridSpec, city: &City, p: &RiskParams, walk: Walk) -> LocalFits {
    use geo::{Area, Centroid};
    let nc = grid.columns();
    let (nx, ny, l) = (grid.nx, grid.ny, grid.l_xy_m);
    let r = p.property_radius_m;
    let (gmu, gsigma) = city_wide_fit(city, p);
    let scale = LnScale::for_ln_values(
        city.buildings
            .iter()
            .filter_map(|b| fit::ln_height(b.height_m)),
    );
    // Bins by centroid cell (clamped to a one-radius margin outside the grid), stored CSR-style
    // (one contiguous array sorted by bin + offsets) so that scanning rim bins stays in cache.
    let margin = (r / l).ceil() as i64 + 1;
    let bw = nx as i64 + 2 * margin;
    let bh = ny as i64 + 2 * margin;
    let mut keyed: Vec<(usize, Binned)> = Vec::with_capacity(city.buildings.len());
    for b in &city.buildings {
        let (Some(c), Some(ln_h)) = (b.footprint.centroid(), fit::ln_height(b.height_m)) else {
            continue;
        };
        let bi = (c.x() / l).floor() as i64 + margin;
        let bj = (c.y() / l).floor() as i64 + margin;
        if bi < 0 || bj < 0 || bi >= bw || bj >= bh {
            continue;
        }
        let q = scale.quantise(ln_h);
        keyed.push((
            (bj * bw + bi) as usize,
            Binned {
                x: c.x(),
                y: c.y(),
                q,
                area_m2: b.footprint.unsigned_area(),
                q2: (q as i128) * (q as i128),
            },
        ));
    }
    keyed.sort_by_key(|&(k, _)| k);
    let nbins = (bw * bh) as usize;
    let mut offsets = vec![0usize; nbins + 1];
    for &(k, _) in &keyed {
        offsets[k + 1] += 1;
    }
    for k in 0..nbins {
        offsets[k + 1] += offsets[k];
    }
    let items: Vec<Binned> = keyed.into_iter().map(|(_, b)| b).collect();
    let bin = |k: usize| &items[offsets[k]..offsets[k + 1]];
    // Row prefix sums per bin row: moments (exact) and footprint area.
    let stride = (bw + 1) as usize;
    let mut pre_m = vec![LnMoments::default(); (bh as usize) * stride];
    let mut pre_area = vec![0.0f64; (bh as usize) * stride];
    for bj in 0..bh as usize {
        for bi in 0..bw as usize {
            let (mut m, mut a) = (pre_m[bj * stride + bi], pre_area[bj * stride + bi]);
            for b in bin(bj * bw as usize + bi) {
                m.push_q(b.q, b.q2);
                a += b.area_m2;
            }
            pre_m[bj * stride + bi + 1] = m;
            pre_area[bj * stride + bi + 1] = a;
        }
    }
    let r2 = r * r;
    // The rows of bins that the discs of one grid row's columns meet, and the disc's x
    // half-widths on them, depend on the row only (the centroids' y): computed once per grid
    // row, not once per column.
    let row_geometry = |cy: f64| -> Vec<BinRow> {
        let bj0 = (floor_i64((cy - r) / l) + margin).max(0);
        let bj1 = (floor_i64((cy + r) / l) + margin).min(bh - 1);
        let mut rows = Vec::new();
        for bj in bj0..=bj1 {
            let y0 = (bj - margin) as f64 * l;
            let y1 = y0 + l;
            let dy_near = if cy < y0 {
                y0 - cy
            } else if cy > y1 {
                cy - y1
            } else {
                0.0
            };
            if dy_near * dy_near > r2 {
                continue;
            }
            let dy_far = (cy - y0).abs().max((cy - y1).abs());
            let half_out = (r2 - dy_near * dy_near).sqrt();
            let half_in = (dy_far * dy_far <= r2).then(|| (r2 - dy_far * dy_far).sqrt());
            rows.push(BinRow {
                bj,
                half_out,
                half_in,
                // The shifts' error bound holds for rows of fewer than 10⁶ bins.
                shifts: bin_shifts(half_out, half_in, l)
                    .filter(|_| walk.geometry == BinGeometry::PerRow && bw < 1_000_000),
            });
        }
        rows
    };
    // The buildings of bins [a, b] of bin row `bj`: `offsets` counts the buildings before each
    // bin, so they are one slice of `items`, in bin order.
    let stretch = |bj: i64, a: i64, b: i64| {
        let base = (bj * bw) as usize;
        &items[offsets[base + a as usize]..offsets[base + b as usize + 1]]
    };
    // Add the buildings of `stretch` whose centroid is within the radius of (cx, cy).
    let add_near = |m: &mut LnMoments, area: &mut f64, cx: f64, cy: f64, near: &[Binned]| {
        for b in near {
            let (dx, dy) = (b.x - cx, b.y - cy);
            if dx * dx + dy * dy <= r2 {
                m.push_q(b.q, b.q2);
                *area += b.area_m2;
            }
        }
    };
    // One column's sums from one bin row, its bin ranges computed from its own centroid: the
    // bins that meet the disc, [bi0, bi1], and the wholly-inside ones, a contiguous range
    // [in0, in1] around cx (bin [x0, x0 + l] is inside iff cx − half_in ≤ x0 and
    // x0 + l ≤ cx + half_in). First the inside bins from the prefix sums, then the rim's
    // buildings one by one, left, then right.
    let add_row_one = |m: &mut LnMoments, area: &mut f64, cx: f64, cy: f64, row: &BinRow| {
        let bi0 = (floor_i64((cx - row.half_out) / l) + margin).max(0);
        let bi1 = (floor_i64((cx + row.half_out) / l) + margin).min(bw - 1);
        let (in0, in1) = match row.half_in {
            Some(half_in) => (
                (ceil_i64((cx - half_in) / l) + margin).max(bi0),
                (floor_i64((cx + half_in) / l) - 1 + margin).min(bi1),
            ),
            None => (i64::MAX, i64::MIN),
        };
        if bi0 > bi1 {
            return;
        }
        if in0 <= in1 {
            let pre = row.bj as usize * stride;
            let (a, b) = (pre + in0 as usize, pre + in1 as usize + 1);
            *m = m.plus(&pre_m[b].minus(&pre_m[a]));
            *area += pre_area[b] - pre_area[a];
            add_near(m, area, cx, cy, stretch(row.bj, bi0, in0 - 1));
            add_near(m, area, cx, cy, stretch(row.bj, in1 + 1, bi1));
        } else {
            add_near(m, area, cx, cy, stretch(row.bj, bi0, bi1));
        }
    };
    // The same for the columns i0, i0 + 1, … of one grid row (centroid y `cy`), each into its own
    // sums (`ms[k]`, `areas[k]` for column i0 + k), so each column's additions come in the same
    // order as [`add_row_one`]'s. With the row's shifts every column's ranges are its index plus
    // constants: the inside bins of consecutive columns are consecutive prefix differences.
    let add_row = |ms: &mut [LnMoments], areas: &mut [f64], i0: usize, cy: f64, row: &BinRow| {
        let n = ms.len() as i64;
        let c0 = i0 as i64 + margin;
        // With shifts the clamps of `add_row_one` change nothing (the margin is wider than the
        // radius); checked at the tile's two ends, else every column computes its own.
        let shifts = row
            .shifts
            .filter(|&[o0, o1, _, _]| c0 + o0 >= 0 && c0 + n - 1 + o1 < bw);
        let Some([o0, o1, n0, n1]) = shifts else {
            for (k, (m, area)) in ms.iter_mut().zip(areas.iter_mut()).enumerate() {
                let cx = grid.column_centroid(i0 + k, 0).0;
                add_row_one(m, area, cx, cy, row);
            }
            return;
        };
        let cx = |k: usize| grid.column_centroid(i0 + k, 0).0;
        if row.half_in.is_some() && n0 <= n1 {
            let pre = row.bj * stride as i64 + c0;
            let (a, b) = ((pre + n0) as usize, (pre + n1 + 1) as usize);
            let (hi, lo) = (&pre_m[b..b + ms.len()], &pre_m[a..a + ms.len()]);
            for ((m, h), o) in ms.iter_mut().zip(hi).zip(lo) {
                *m = m.plus(&h.minus(o));
            }
            let (hi, lo) = (&pre_area[b..b + ms.len()], &pre_area[a..a + ms.len()]);
            for ((area, h), o) in areas.iter_mut().zip(hi).zip(lo) {
                *area += h - o;
            }
            // The rims: bins [c + o0, c + n0) on the left and (c + n1, c + o1] on the right of
            // column c; their buildings' slices start and end at these offsets.
            let off = &offsets[(row.bj * bw + c0 + o0) as usize..];
            let ends = |d: i64| &off[d as usize..d as usize + ms.len()];
            let rims = ends(0)
                .iter()
                .zip(ends(n0 - o0))
                .zip(ends(n1 + 1 - o0))
                .zip(ends(o1 + 1 - o0));
            for (k, ((m, area), (((&l0, &l1), &r0), &r1))) in
                ms.iter_mut().zip(areas.iter_mut()).zip(rims).enumerate()
            {
                if l0 != l1 || r0 != r1 {
                    add_near(m, area, cx(k), cy, &items[l0..l1]);
                    add_near(m, area, cx(k), cy, &items[r0..r1]);
                }
            }
        } else {
            let off = &offsets[(row.bj * bw + c0 + o0) as usize..];
            let ends = |d: i64| &off[d as usize..d as usize + ms.len()];
            let rims = ends(0).iter().zip(ends(o1 + 1 - o0));
            for (k, ((m, area), (&s0, &s1))) in
                ms.iter_mut().zip(areas.iter_mut()).zip(rims).enumerate()
            {
                if s0 != s1 {
                    add_near(m, area, cx(k), cy, &items[s0..s1]);
                }
            }
        }
    };
    let mut out = LocalFits {
        mu: vec![gmu; nc],
        sigma_ln: vec![gsigma; nc],
        coverage: vec![0.0; nc],
    };
    let disc = std::f64::consts::PI * r * r;
    // Cache blocking: a column reads the prefix sums of every bin row its disc meets (about
    // 2·r/l rows) around its own bin. A whole grid row at a time, those bin rows span the grid's
    // width (7 MB at 10 m cells and r = 300 m, more than a core's cache), so every grid row would
    // read them again from memory. Instead, bands of grid rows are cut into tiles of columns
    // narrow enough that a tile's stretch of those bin rows stays in cache while the band's grid
    // rows are done one after the other (each column's result does not depend on the order).
    let bin_rows = (2 * margin + 1) as usize;
    let tile = walk.tile_columns.unwrap_or_else(|| {
        (TILE_BYTES / (bin_rows * (std::mem::size_of::<LnMoments>() + 8)))
            .saturating_sub(2 * margin as usize)
            .max(MIN_TILE_COLUMNS)
    });
    {
        use rayon::prelude::*;
        let band = walk.band_rows * nx;
        out.mu
            .par_chunks_mut(band)
            .zip(out.sigma_ln.par_chunks_mut(band))
            .zip(out.coverage.par_chunks_mut(band))
            .enumerate()
            .for_each(|(b, ((mu, sigma), cov))| {
                let j0 = b * walk.band_rows;
                let geometry: Vec<(f64, Vec<BinRow>)> = (j0..j0 + mu.len() / nx)
                    .map(|j| {
                        let cy = grid.column_centroid(0, j).1;
                        (cy, row_geometry(cy))
                    })
                    .collect();
                let mut ms = vec![LnMoments::default(); tile.min(nx)];
                let mut areas = vec![0.0f64; tile.min(nx)];
                for i0 in (0..nx).step_by(tile) {
                    let w = tile.min(nx - i0);
                    for (dj, (cy, rows)) in geometry.iter().enumerate() {
                        let (ms, areas) = (&mut ms[..w], &mut areas[..w]);
                        ms.fill(LnMoments::default());
                        areas.fill(0.0);
                        for row in rows {
                            add_row(ms, areas, i0, *cy, row);
                        }
                        for (k, (m, area)) in ms.iter().zip(areas.iter()).enumerate() {
                            let at = dj * nx + i0 + k;
                            if m.n >= p.min_fit_buildings as u64 {
                                let f = m.fit(scale).expect("n > 0");
                                mu[at] = f.mu;
                                sigma[at] = f.sigma_ln;
                            }
                            cov[at] = (area / disc).min(1.0);
                        }
                    }
                }
            });
    }
    debug_assert_eq!(out.mu.len(), nx * ny);
    out
}

/// Grid rows per parallel task of the column pass.
const BAND_ROWS: usize = 32;
/// The bytes of prefix sums one tile of columns reads: well inside a core's L2 cache.
const TILE_BYTES: usize = 1 << 20;
/// The narrowest tile, columns.
const MIN_TILE_COLUMNS: usize = 64;

/// One row of bins that the discs of a grid row's columns meet: its index, the disc's half-width
/// at the row's nearest edge and, when the row's far edge is inside the disc too, the half-width
/// there.
#[derive(Clone, Copy)]
struct BinRow {
    bj: i64,
    half_out: f64,
    half_in: Option<f64>,
    /// [`bin_shifts`] of the half-widths, when exact.
    shifts: Option<[i64; 4]>,
}

/// The bin ranges of a row relative to the column: for the column of centroid cx = (i + ½)·l,
/// ⌊(cx ∓ half_out)/l⌋ = i + ⌊½ ∓ half_out/l⌋, ⌈(cx − half_in)/l⌉ = i + ⌈½ − half_in/l⌉ and
/// ⌊(cx + half_in)/l⌋ − 1 = i + ⌊½ + half_in/l⌋ − 1 in exact arithmetic. The floating-point
/// quotients the per-column formulas compute are within ~1e-10 bins of the exact ones (three
/// correctly rounded operations on values below 10⁶ bins), so the shifts give the same integers
/// whenever each exact value is more than 1e-6 from an integer; `None` when one is not (then
/// every column of the row computes its own). Returns [out_lo, out_hi, in_lo, in_hi].
fn bin_shifts(half_out: f64, half_in: Option<f64>, l: f64) -> Option<[i64; 4]> {
    let clear = |t: f64| t.is_finite() && (t - t.round()).abs() > 1e-6;
    let (a, b) = (0.5 - half_out / l, 0.5 + half_out / l);
    let (c, d) = match half_in {
        Some(h) => (0.5 - h / l, 0.5 + h / l),
        None => (0.25, 0.25),
    };
    [a, b, c, d]
        .into_iter()
        .all(clear)
        .then(|| [floor_i64(a), floor_i64(b), ceil_i64(c), floor_i64(d) - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::Building;
    use crate::risk::fit::SIGMA_LN_MIN;
    use crate::risk::model;
    use geo::{MultiPolygon, Rect};
    use proptest::prelude::*;

    fn grid() -> GridSpec {
        GridSpec::from_extent(1000.0, 1000.0, 100.0, 30.0, 120.0, 1024).unwrap()
    }

    fn city(buildings: Vec<Building>) -> City {
        City {
            buildings,
            ..crate::risk::build::tests::empty_city()
        }
    }

    fn building(x: f64, y: f64, w: f64, h: f64, height_m: f64) -> Building {
        Building {
            footprint: MultiPolygon(vec![Rect::new((x, y), (x + w, y + h)).to_polygon()]),
            height_m,
        }
    }

    /// Heights of the buildings whose footprint centroid is within `r` of column (i, j)'s
    /// centroid, and their footprint area: the definition, building by building.
    fn near(g: &GridSpec, c: &City, i: usize, j: usize, r: f64) -> (Vec<f64>, f64) {
        use geo::{Area, Centroid};
        let (cx, cy) = g.column_centroid(i, j);
        let mut hs = Vec::new();
        let mut area = 0.0;
        for b in &c.buildings {
            let p = b.footprint.centroid().unwrap();
            if (p.x() - cx).powi(2) + (p.y() - cy).powi(2) <= r * r && b.height_m > 0.0 {
                hs.push(b.height_m);
                area += b.footprint.unsigned_area();
            }
        }
        (hs, area)
    }

    fn two_pass(hs: &[f64]) -> (f64, f64) {
        crate::risk::fit::tests::two_pass(hs)
    }

    #[test]
    fn local_fit_matches_brute_force() {
        use crate::seeded::StableDraws;
        use rand::SeedableRng;
        let g = grid();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let bs = (0..300)
            .map(|_| {
                let (x, y) = (
                    rng.uniform_f64(-200.0..1200.0),
                    rng.uniform_f64(-200.0..1200.0),
                );
                building(x, y, 8.0, 12.0, rng.uniform_f64(5.0..80.0))
            })
            .collect();
        let c = city(bs);
        let p = RiskParams::default();
        let f = local_fits(&g, &c, &p);
        for j in 0..g.ny {
            for i in 0..g.nx {
                let (hs, area) = near(&g, &c, i, j, 300.0);
                let col = j * g.nx + i;
                let want_cov = (area / (std::f64::consts::PI * 90000.0)).min(1.0);
                assert!(
                    (f.coverage[col] - want_cov).abs() < 1e-9,
                    "coverage at {i},{j}"
                );
                let (m, s) = two_pass(&hs);
                assert!((f.mu[col] - m).abs() <= 1e-12 * m, "mu at {i},{j}");
                assert!((f.sigma_ln[col] - s).abs() <= 1e-12 * s, "sigma at {i},{j}");
            }
        }
    }

    /// Regression (issue 12): a column whose buildings are all 18 m had σ_ln ≈ 1e-6 and a
    /// property density of ~10⁴. Now σ_ln = 0 exactly before the floor, and the density is the
    /// floored formula, finite and the same as for σ_ln = σ_min.
    #[test]
    fn equal_heights_fit_zero_and_floored_density() {
        let g = grid();
        // Six 18 m buildings around (450, 450), others 2 km away (outside every disc).
        let mut bs: Vec<Building> = (0..6)
            .map(|k| building(420.0 + 10.0 * k as f64, 440.0, 6.0, 6.0, 18.0))
            .collect();
        bs.extend(
            (0..5).map(|k| building(3000.0, 3000.0 + 20.0 * k as f64, 5.0, 5.0, 7.0 + k as f64)),
        );
        let c = city(bs);
        let p = RiskParams::default();
        let f = local_fits(&g, &c, &p);
        let col = 4 * g.nx + 4;
        assert_eq!(f.sigma_ln[col], 0.0);
        assert!((f.mu[col] - 18f64.ln()).abs() < 1e-14);
        for h in [15.0, 45.0, 75.0, 105.0] {
            let d =
                model::property_cost(f.coverage[col], h, f.mu[col], f.sigma_ln[col], SIGMA_LN_MIN);
            let mu = f.mu[col];
            let want = f.coverage[col] * model::lognormal_pdf(h.max(mu.exp()), mu, SIGMA_LN_MIN);
            assert!(d.is_finite() && d == want, "h {h}: {d} vs {want}");
            let by_hand =
                f.coverage[col] * model::lognormal_pdf(h.max(18.0), 18f64.ln(), SIGMA_LN_MIN);
            assert!(
                (d - by_hand).abs() <= 1e-12 * by_hand,
                "h {h}: {d} vs {by_hand}"
            );
        }
        // At 15 m the density is the mode cap f(e^μ) = 1 / (e^μ σ_min √(2π)): about 0.22, not 10⁴.
        let cap = 1.0 / (18.0 * SIGMA_LN_MIN * (2.0 * std::f64::consts::PI).sqrt());
        let d15 = model::property_cost(1.0, 15.0, f.mu[col], f.sigma_ln[col], SIGMA_LN_MIN);
        assert!((d15 - cap).abs() < 1e-12 * cap, "{d15} vs {cap}");
    }

    #[test]
    fn heights_one_percent_apart_fit_exactly() {
        let g = grid();
        let bs = (0..8)
            .map(|k| {
                building(
                    400.0 + 12.0 * k as f64,
                    450.0,
                    6.0,
                    6.0,
                    if k % 2 == 0 { 30.0 } else { 30.3 },
                )
            })
            .collect();
        let c = city(bs);
        let f = local_fits(&g, &c, &RiskParams::default());
        let col = 4 * g.nx + 4;
        let want = 1.01f64.ln() / 2.0;
        assert!(
            (f.sigma_ln[col] - want).abs() <= 1e-12 * want,
            "{}",
            f.sigma_ln[col]
        );
        // Below the floor: the cost uses σ_min.
        let d = model::property_cost(1.0, 45.0, f.mu[col], f.sigma_ln[col], SIGMA_LN_MIN);
        assert_eq!(d, model::property_density(45.0, f.mu[col], SIGMA_LN_MIN));
    }

    #[test]
    fn city_wide_fit_and_fallback() {
        let p = RiskParams::default();
        // Four buildings: the fallback.
        let c = city(
            (0..4)
                .map(|k| building(0.0, 10.0 * k as f64, 5.0, 5.0, 12.0))
                .collect(),
        );
        assert_eq!(city_wide_fit(&c, &p), (p.fallback_mu, p.fallback_sigma));
        // Five equal heights: the city-wide fit, σ_ln 0 (floored where used), not the fallback.
        let c = city(
            (0..5)
                .map(|k| building(0.0, 10.0 * k as f64, 5.0, 5.0, 12.0))
                .collect(),
        );
        let (mu, s) = city_wide_fit(&c, &p);
        assert!((mu - 12f64.ln()).abs() < 1e-14 && s == 0.0);
        // Zero-height buildings take no part.
        let mut bs: Vec<Building> = (0..5)
            .map(|k| building(0.0, 10.0 * k as f64, 5.0, 5.0, 12.0))
            .collect();
        bs.push(building(500.0, 500.0, 5.0, 5.0, 0.0));
        let f = local_fits(&grid(), &city(bs), &p);
        assert!(f
            .mu
            .iter()
            .chain(&f.sigma_ln)
            .chain(&f.coverage)
            .all(|v| v.is_finite()));
    }

    /// The fast walk (per-row bin shifts, bands and tiles) gives the plain walk's fits bit for
    /// bit, on cell sizes whose centroids are exact binary fractions and on ones that are not,
    /// with storey-quantised (many equal) heights and free ones.
    #[test]
    fn bin_shifts_change_no_bit() {
        use crate::seeded::StableDraws;
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (l, radius) in [
            (10.0, 300.0),
            (100.0, 300.0),
            (100.0 / 3.0, 250.0),
            (7.3, 41.0),
            (10.0, 45.0),
        ] {
            let g = GridSpec::from_extent(60.0 * l, 45.0 * l, l, 30.0, 120.0, 1024).unwrap();
            let bs = (0..400)
                .map(|k| {
                    let x = rng.uniform_f64(-radius..g.x_m() + radius);
                    let y = rng.uniform_f64(-radius..g.y_m() + radius);
                    let h = if k % 2 == 0 {
                        3.0 * (1.0 + (rng.unit_f64() * 8.0).floor())
                    } else {
                        rng.uniform_f64(5.0..80.0)
                    };
                    building(x, y, 3.0, 4.0, h)
                })
                .collect();
            let c = city(bs);
            let p = RiskParams {
                property_radius_m: radius,
                ..RiskParams::default()
            };
            // The plain walk: row by row, every column its own floors.
            let plain = Walk {
                geometry: BinGeometry::PerColumn,
                band_rows: 1,
                tile_columns: Some(g.nx),
            };
            let slow = local_fits_with(&g, &c, &p, plain);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            // The fast walk, and small bands and tiles that do not divide the grid.
            let small = Walk {
                geometry: BinGeometry::PerRow,
                band_rows: 7,
                tile_columns: Some(11),
            };
            for walk in [Walk::FAST, small] {
                let fast = local_fits_with(&g, &c, &p, walk);
                assert_eq!(bits(&fast.mu), bits(&slow.mu), "mu, l = {l}, {walk:?}");
                assert_eq!(bits(&fast.sigma_ln), bits(&slow.sigma_ln), "sigma, l = {l}");
                assert_eq!(
                    bits(&fast.coverage),
                    bits(&slow.coverage),
                    "coverage, l = {l}"
                );
            }
        }
    }

    /// The shifts are refused where a bound lands within 1e-6 of an integer (the per-column
    /// floors decide there) and equal the floors of the column formula elsewhere.
    #[test]
    fn bin_shifts_refuse_near_integers() {
        // half_out / l = 4.5: ½ − 4.5 = −4 exactly.
        assert_eq!(bin_shifts(45.0, None, 10.0), None);
        assert_eq!(bin_shifts(44.0, Some(45.0), 10.0), None);
        let l = 10.0;
        let (half_out, half_in) = (43.0, 21.0);
        let [o0, o1, n0, n1] = bin_shifts(half_out, Some(half_in), l).unwrap();
        for i in 0..50i64 {
            let cx = (i as f64 + 0.5) * l;
            assert_eq!(i + o0, ((cx - half_out) / l).floor() as i64);
            assert_eq!(i + o1, ((cx + half_out) / l).floor() as i64);
            assert_eq!(i + n0, ((cx - half_in) / l).ceil() as i64);
            assert_eq!(i + n1, ((cx + half_in) / l).floor() as i64 - 1);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// Random cities (some heights storey-quantised, so many are equal): every column's
        /// μ and σ_ln (before the floor) agree with a direct two-pass fit of the buildings within
        /// the radius, to 1e-12 relative; where those heights are all equal σ_ln is exactly 0.
        #[test]
        fn local_fit_matches_two_pass(
            bs in prop::collection::vec(
                (-400.0f64..1400.0, -400.0f64..1400.0, 2.0f64..60.0, prop::option::of(1u32..15), 0.0f64..200.0),
                0..400,
            ),
            radius in 80.0f64..400.0,
        ) {
            let g = grid();
            let c = city(bs.iter().map(|&(x, y, w, levels, h)| {
                building(x, y, w, w * 0.7, levels.map_or(2.0 + h, |l| 3.0 * l as f64))
            }).collect());
            let p = RiskParams { property_radius_m: radius, ..RiskParams::default() };
            let f = local_fits(&g, &c, &p);
            let (gmu, gs) = city_wide_fit(&c, &p);
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let col = j * g.nx + i;
                    let (hs, _) = near(&g, &c, i, j, radius);
                    if hs.len() < p.min_fit_buildings {
                        prop_assert_eq!((f.mu[col], f.sigma_ln[col]), (gmu, gs));
                        continue;
                    }
                    let (m, s) = two_pass(&hs);
                    prop_assert!((f.mu[col] - m).abs() <= 1e-12 * m.abs(), "mu {} vs {}", f.mu[col], m);
                    prop_assert!((f.sigma_ln[col] - s).abs() <= 1e-12 * s + 1e-15, "sigma {} vs {}", f.sigma_ln[col], s);
                    if hs.iter().all(|&h| h == hs[0]) {
                        prop_assert_eq!(f.sigma_ln[col], 0.0);
                    }
                }
            }
        }
    }
}
