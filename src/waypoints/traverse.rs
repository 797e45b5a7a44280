//! Exact voxel traversal of straight segments (SPEC §7: "3D voxel traversal, every voxel the
//! segment touches").
//!
//! [`walk_columns`] visits the grid columns the 2D projection of a segment meets. It is exact (no
//! sampling): an Amanatides–Woo walk in grid units (east/l_xy, north/l_xy, so the anisotropic
//! cell sizes are handled by the scaling) visits every column boundary crossing in order and
//! gives each column the parameter interval `[t0, t1]` the segment spends in it. Inside one
//! column the segment's height above that column's ground is linear in `t`, so the layers it
//! meets there are exactly those whose height range meets `[h(t0), h(t1)]` ([`for_each_touch`]).
//! This is the set a 3D Amanatides–Woo walk gives on flat ground, and it stays exact over
//! terrain, where layers follow each column's ground.
//!
//! Two notions of "touch" ([`Touch`]):
//! - [`Touch::Closed`] (clearance): every voxel whose *closed* box meets the segment. A segment
//!   through an edge or a corner touches every voxel sharing it; a segment touching an obstacle
//!   voxel's closed box is refused by the line-of-sight simplification and by the mission
//!   checker. This is exactly the bounding box of a planner move under
//!   [`Moves::Safe`](crate::planner::Moves::Safe), so every safe move passes.
//! - [`Touch::Open`] (exposure): every voxel whose interior the segment enters. A planner's
//!   diagonal move between two centroids enters exactly its two endpoint voxels. Used for the
//!   flown risk index.
//!
//! [`for_each_flat`] walks a segment between two voxel centroids on flat ground in integer
//! arithmetic: the closed walk's voxels, each marked whether the open walk enters it, the entered
//! ones in the open walk's order (its docs say why); [`for_each_open_flat`] keeps the entered
//! ones. The line-of-sight simplification tests its legs (risk budget and clearance) with one
//! such walk.
//!
//! Crossings closer than [`TOUCH_EPS`] grid units to an edge or corner count as exact, so rounding
//! can only add voxels in closed mode, never lose one. The walks call back per column span and
//! per voxel and stop as soon as the callback breaks, without allocating per voxel; a voxel can be
//! reported more than once (e.g. as the end of one span and a point of the next).

use crate::airspace::Airspace;
use crate::grid::{GridSpec, Voxel};
use crate::rounding::{ceil, floor, round};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::ops::ControlFlow;

/// Tolerance, in grid units (fractions of a cell), under which a coordinate counts as lying on a
/// cell boundary.
pub const TOUCH_EPS: f64 = 1e-9;

/// How the vehicle's altitude varies along a segment, which decides what "the voxels it touches"
/// means over terrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Vertical {
    /// The vehicle keeps a height above ground, interpolated linearly between the endpoints
    /// (terrain-following frame). Endpoint `z` is the height above ground.
    AboveGround,
    /// The vehicle flies a straight line in AMSL (relative and AMSL frames). Endpoint `z` is AMSL.
    Amsl,
}

/// Closed (edges and corners count) or open (interior only) touching, see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Touch {
    /// Every voxel whose closed box meets the segment.
    Closed,
    /// Every voxel whose interior the segment enters.
    Open,
}

/// A segment endpoint in local metres: east, north, and `z` as [`Vertical`] says.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegPoint {
    /// Metres east of the origin.
    pub east_m: f64,
    /// Metres north of the origin.
    pub north_m: f64,
    /// Height above ground ([`Vertical::AboveGround`]) or AMSL ([`Vertical::Amsl`]), metres.
    pub z_m: f64,
}

/// The part of a segment inside (or, for `t0 == t1`, touching) one grid column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnSpan {
    /// Column east index.
    pub i: usize,
    /// Column north index.
    pub j: usize,
    /// Segment parameter where it enters the column (0 = start, 1 = end).
    pub t0: f64,
    /// Segment parameter where it leaves the column.
    pub t1: f64,
}

/// A voxel met by a segment, or a place where the segment leaves the grid vertically.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Touched {
    /// A voxel of the grid.
    Voxel(Voxel),
    /// The segment goes below the ground of column (i, j).
    BelowGround(usize, usize),
    /// The segment goes above the top layer of column (i, j).
    AboveTop(usize, usize),
}

fn near_int(x: f64) -> bool {
    (x - round(x)).abs() < TOUCH_EPS
}

/// The cells of one axis whose closed interval contains `x` (grid units): one cell, or both
/// neighbours when `x` lies on a boundary.
fn closed_cells(x: f64) -> ([i64; 2], usize) {
    if near_int(x) {
        let r = round(x) as i64;
        ([r - 1, r], 2)
    } else {
        ([floor(x) as i64, 0], 1)
    }
}

/// The parameters `t` in (0, 1) at which `p + d·t` crosses a whole number (a grid boundary of
/// one axis, in grid units), in increasing `t`: each is `(m − p) / d` for its boundary `m`.
struct Crossings {
    p: f64,
    d: f64,
    /// First and last boundary strictly inside the segment's span of the axis.
    first: f64,
    last: f64,
    n: usize,
    count: usize,
}

impl Crossings {
    fn new(p: f64, d: f64) -> Crossings {
        let end = p + d;
        let (lo, hi) = (p.min(end), p.max(end));
        let (first, last) = (floor(lo) + 1.0, ceil(hi) - 1.0);
        let count = if d != 0.0 && last >= first {
            (last - first) as usize + 1
        } else {
            0
        };
        Crossings {
            p,
            d,
            first,
            last,
            n: 0,
            count,
        }
    }
}

impl Iterator for Crossings {
    type Item = f64;

    fn next(&mut self) -> Option<f64> {
        while self.n < self.count {
            let n = self.n as f64;
            self.n += 1;
            let m = if self.d > 0.0 {
                self.first + n
            } else {
                self.last - n
            };
            let t = (m - self.p) / self.d;
            if t > 0.0 && t < 1.0 {
                return Some(t);
            }
        }
        None
    }
}

/// Visit the grid columns the 2D projection of `a → b` (local metres) meets, each with its
/// parameter interval (see the module docs), until `f` breaks. Spans come in order of entry;
/// in closed mode every crossing point (and the endpoints) is also visited as a point span
/// `t0 == t1` for each column whose closed square contains it. Columns outside the grid are
/// skipped.
pub fn walk_columns(
    grid: &GridSpec,
    a: (f64, f64),
    b: (f64, f64),
    touch: Touch,
    mut f: impl FnMut(ColumnSpan) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let (u0, v0) = (a.0 / grid.l_xy_m, a.1 / grid.l_xy_m);
    let (du, dv) = (b.0 / grid.l_xy_m - u0, b.1 / grid.l_xy_m - v0);
    let at = |t: f64| (u0 + du * t, v0 + dv * t);
    // Crossing parameters, per axis, computed freshly from the boundary index (no accumulated
    // tDelta), so equal rationals give equal floats; each axis's crossings come in increasing t
    // and the two are merged as the walk goes, so a walk that stops early computes only the
    // crossings it passed.
    let (mut tu, mut tv) = (
        Crossings::new(u0, du).peekable(),
        Crossings::new(v0, dv).peekable(),
    );
    let mut next_t = move || -> Option<f64> {
        match (tu.peek(), tv.peek()) {
            (None, None) => None,
            (Some(&a), Some(&b)) if a <= b => tu.next(),
            (Some(_), None) => tu.next(),
            _ => tv.next(),
        }
    };
    let len_units = (du * du + dv * dv).sqrt();
    let (nx, ny) = (grid.nx as i64, grid.ny as i64);
    let mut emit = |u: f64, v: f64, t0: f64, t1: f64| -> ControlFlow<()> {
        let (ci, ni) = closed_cells(u);
        let (cj, nj) = closed_cells(v);
        for &i in &ci[..ni] {
            for &j in &cj[..nj] {
                if i >= 0 && j >= 0 && i < nx && j < ny {
                    f(ColumnSpan {
                        i: i as usize,
                        j: j as usize,
                        t0,
                        t1,
                    })?;
                }
            }
        }
        ControlFlow::Continue(())
    };
    let mut ta = 0.0;
    let mut done = false;
    while !done {
        // The next distinct crossing, or the end of the segment.
        let tb = loop {
            match next_t() {
                Some(t) if t == ta => continue,
                Some(t) => break t,
                None => {
                    done = true;
                    break 1.0;
                }
            }
        };
        let ta = std::mem::replace(&mut ta, tb);
        if touch == Touch::Open && (tb - ta) * len_units < TOUCH_EPS && len_units > 0.0 {
            continue; // a sliver through an edge or corner: not the interior
        }
        // A segment running along a grid line lies in both columns' closures (and in neither
        // interior); both count, for safety.
        let (um, vm) = at(0.5 * (ta + tb));
        emit(um, vm, ta, tb)?;
        if touch == Touch::Closed {
            let (u, v) = at(ta);
            emit(u, v, ta, ta)?;
        }
    }
    if touch == Touch::Closed {
        let (u, v) = at(1.0);
        emit(u, v, 1.0, 1.0)?;
    }
    ControlFlow::Continue(())
}

/// The grid columns the 2D projection of `a → b` meets (see [`walk_columns`]), collected.
pub fn columns_along(
    grid: &GridSpec,
    a: (f64, f64),
    b: (f64, f64),
    touch: Touch,
) -> Vec<ColumnSpan> {
    let mut out = Vec::new();
    let _ = walk_columns(grid, a, b, touch, |s| {
        out.push(s);
        ControlFlow::Continue(())
    });
    out
}

/// The height-above-ground range `[lo, hi]` of the segment inside a column span, against the
/// column's ground `g` (AMSL). For [`Vertical::AboveGround`] `g` is ignored.
pub fn height_range(
    a: SegPoint,
    b: SegPoint,
    s: &ColumnSpan,
    vertical: Vertical,
    g: f64,
) -> (f64, f64) {
    let z = |t: f64| a.z_m + (b.z_m - a.z_m) * t;
    let (z0, z1) = (z(s.t0), z(s.t1));
    let (lo, hi) = (z0.min(z1), z0.max(z1));
    match vertical {
        Vertical::AboveGround => (lo, hi),
        Vertical::Amsl => (lo - g, hi - g),
    }
}

/// Layers of a column met by heights `[lo, hi]` (metres above that column's ground), as signed
/// layer indices so callers can see when a segment leaves the grid below the ground (`k < 0`) or
/// above the top layer (`k ≥ nz`).
fn layers(grid: &GridSpec, lo: f64, hi: f64, touch: Touch) -> std::ops::RangeInclusive<i64> {
    let (a, b) = (lo / grid.l_z_m, hi / grid.l_z_m);
    let (k0, k1) = match touch {
        Touch::Closed => {
            let (ca, _) = closed_cells(a);
            let (cb, nb) = closed_cells(b);
            (ca[0], cb[nb - 1])
        }
        Touch::Open => {
            if (b - a) < TOUCH_EPS {
                let (c, n) = closed_cells(0.5 * (a + b));
                (c[0], c[n - 1])
            } else {
                // Open interval (a, b) meets the open layer (k, k+1) iff k < b and k + 1 > a.
                let k0 = if near_int(a) {
                    round(a) as i64
                } else {
                    floor(a) as i64
                };
                let k1 = if near_int(b) {
                    round(b) as i64 - 1
                } else {
                    floor(b) as i64
                };
                (k0, k1)
            }
        }
    };
    k0..=k1
}

/// Visit every voxel the segment `a → b` touches (module docs), and the markers where it goes
/// below the ground or above the top layer of a column, until `f` breaks. Ground per column is
/// the column-centroid ground ([`Airspace::ground_amsl`]), the reference of the voxel layers.
pub fn for_each_touch(
    air: &Airspace,
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
    touch: Touch,
    mut f: impl FnMut(Touched) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let g = &air.grid;
    walk_columns(
        g,
        (a.east_m, a.north_m),
        (b.east_m, b.north_m),
        touch,
        |s| {
            let (lo, hi) = height_range(a, b, &s, vertical, air.ground_amsl(s.i, s.j));
            for k in layers(g, lo, hi, touch) {
                if k < 0 {
                    f(Touched::BelowGround(s.i, s.j))?;
                } else if k as usize >= g.nz {
                    f(Touched::AboveTop(s.i, s.j))?;
                } else {
                    f(Touched::Voxel(Voxel::new(s.i, s.j, k as usize)))?;
                }
            }
            ControlFlow::Continue(())
        },
    )
}

/// [`for_each_touch`] in [`Touch::Open`] mode for a segment between the centroids of voxels `a`
/// and `b` of a grid on flat ground (no terrain), in either [`Vertical`] frame: the same voxels in
/// the same order, found with integer arithmetic ([`for_each_flat`], its entered voxels).
pub fn for_each_open_flat(
    a: Voxel,
    b: Voxel,
    mut f: impl FnMut(Voxel) -> ControlFlow<()>,
) -> ControlFlow<()> {
    for_each_flat(a, b, |v, entered| {
        if entered {
            f(v)
        } else {
            ControlFlow::Continue(())
        }
    })
}

/// Every voxel whose closed box the segment between the centroids of voxels `a` and `b` of a
/// grid on flat ground (no terrain) touches, in either [`Vertical`] frame, with `entered` = true
/// for the voxels whose interior it enters, until `f` breaks. The entered voxels are exactly
/// [`for_each_touch`]'s in [`Touch::Open`] mode, in its order and with its repeats; all of them
/// together are exactly its set in [`Touch::Closed`] mode (which never leaves the grid here: the
/// segment stays half a cell and half a layer inside its outer faces). Integer arithmetic only.
///
/// Why it is the same: between two centroids the segment is `a + t·(DI, DJ, DK)` in cells and
/// layers, every column crossing at a rational `t = (2s − 1) / (2·|DI|)` (or `|DJ|`). Two
/// distinct crossings are at least `1 / (4·|DI|·|DJ|)` apart in `t` (a span of at least
/// `1 / (4·min(|DI|, |DJ|))` cells), and a height at a crossing that is not a whole layer is at
/// least `1 / (2·max(|DI|, |DJ|))` layers from one. On every grid riskroute accepts (≤ 2^31
/// voxels, so ≤ 46 341 cells a side) these gaps are above 5·10⁻⁶, far above [`TOUCH_EPS`] and
/// the float walk's rounding, so each of its tolerance tests (a coordinate on a boundary, a
/// sliver span through a corner, two crossings at the same `t`) decides as exact arithmetic
/// does.
///
/// Per column, in order of entry, the layers of its closed height range `[lo, hi]` come
/// ascending: the open walk's `floor(lo) ..= ceil(hi) − 1` entered, and the layer below or above
/// that when `lo` or `hi` is a whole layer (the segment touches the boundary at a crossing)
/// touched only. Where the segment crosses a column corner (both axes at the same `t`), the two
/// columns beside the corner are touched at that one point, in the layers whose closed interval
/// holds its height. Checked against [`for_each_touch`] in both modes by property tests on
/// random grids, cell sizes, frames and endpoints.
pub fn for_each_flat(
    a: Voxel,
    b: Voxel,
    mut f: impl FnMut(Voxel, bool) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let (di, dj, dk) = (
        b.i as i64 - a.i as i64,
        b.j as i64 - a.j as i64,
        b.k as i64 - a.k as i64,
    );
    let (adi, adj) = (di.abs(), dj.abs());
    // Parameter t in units of 1/den: x crossing s (1-based) at (2s − 1)·cx, y crossing r at
    // (2r − 1)·cy, the end at den.
    let (cx, cy) = (adj.max(1), adi.max(1));
    let den = 2 * cx * cy;
    // Height in layers at parameter T (units 1/den), times 2·den: an integer.
    let two_den = 2 * den;
    let z = |t: i64| two_den * a.k as i64 + den + 2 * dk * t;
    let (mut i, mut j) = (a.i as i64, a.j as i64);
    let (mut s, mut r) = (1i64, 1i64);
    let voxel = |i: i64, j: i64, k: i64| Voxel::new(i as usize, j as usize, k as usize);
    // The height is positive all along (between a.k and b.k layers plus a half), so a floor
    // division is `/`; the height at the span's start and its quotient and remainder are
    // carried from the span before (one division per column).
    let split = |h: i64| (h / two_den, h % two_den);
    let mut start = split(z(0));
    loop {
        let nx = if s <= adi { (2 * s - 1) * cx } else { i64::MAX };
        let ny = if r <= adj { (2 * r - 1) * cy } else { i64::MAX };
        let t1 = nx.min(ny).min(den);
        let end = if dk == 0 { start } else { split(z(t1)) };
        if dk == 0 {
            // The height stays at the layer's middle.
            f(voxel(i, j, a.k as i64), true)?;
        } else {
            let (lo, hi) = if dk > 0 { (start, end) } else { (end, start) };
            // Open: floor(lo) ..= ceil(hi) − 1; closed: ceil(lo) − 1 ..= floor(hi).
            let (o0, o1) = (lo.0, if hi.1 == 0 { hi.0 - 1 } else { hi.0 });
            let (c0, c1) = (if lo.1 == 0 { lo.0 - 1 } else { lo.0 }, hi.0);
            for k in c0..=c1 {
                f(voxel(i, j, k), (o0..=o1).contains(&k))?;
            }
        }
        if t1 == den {
            return ControlFlow::Continue(());
        }
        if nx == t1 && ny == t1 {
            // Through the corner: the two columns beside it, at that point, in the layers whose
            // closed interval holds its height (one, or two on a layer boundary).
            let (k0, k1) = if dk == 0 {
                (a.k as i64, a.k as i64)
            } else {
                (if end.1 == 0 { end.0 - 1 } else { end.0 }, end.0)
            };
            for (ci, cj) in [(i + di.signum(), j), (i, j + dj.signum())] {
                for k in k0..=k1 {
                    f(voxel(ci, cj, k), false)?;
                }
            }
        }
        if nx == t1 {
            i += di.signum();
            s += 1;
        }
        if ny == t1 {
            j += dj.signum();
            r += 1;
        }
        start = end;
    }
}

/// Every voxel the segment `a → b` touches, plus the below-ground / above-top markers, each once,
/// sorted (see [`for_each_touch`]).
pub fn segment_touches(
    air: &Airspace,
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
    touch: Touch,
) -> Vec<Touched> {
    let mut out = BTreeSet::new();
    let _ = for_each_touch(air, a, b, vertical, touch, |t| {
        out.insert(t);
        ControlFlow::Continue(())
    });
    out.into_iter().collect()
}

/// The in-grid voxels the segment touches, each once, sorted (see [`segment_touches`]).
pub fn segment_voxels(
    air: &Airspace,
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
    touch: Touch,
) -> Vec<Voxel> {
    segment_touches(air, a, b, vertical, touch)
        .into_iter()
        .filter_map(|t| match t {
            Touched::Voxel(v) => Some(v),
            _ => None,
        })
        .collect()
}

/// The segment endpoint of a voxel centroid for the given vertical mode.
pub fn centroid_point(air: &Airspace, v: Voxel, vertical: Vertical) -> SegPoint {
    let (e, n, h) = air.grid.centroid(v);
    let z_m = match vertical {
        Vertical::AboveGround => h,
        Vertical::Amsl => air.ground_amsl(v.i, v.j) + h,
    };
    SegPoint {
        east_m: e,
        north_m: n,
        z_m,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    use crate::geo::{GeoFrame, LatLonAlt};

    pub(crate) fn flat_airspace(nx: usize, ny: usize, nz: usize, l_xy: f64, l_z: f64) -> Airspace {
        Airspace {
            grid: GridSpec {
                nx,
                ny,
                nz,
                l_xy_m: l_xy,
                l_z_m: l_z,
            },
            frame: GeoFrame::new(LatLonAlt {
                lat_deg: 1.27,
                lon_deg: 103.8,
                alt_m: 0.0,
            }),
            ceiling_m: nz as f64 * l_z,
            terrain: None,
        }
    }

    /// The voxels `for_each_touch` reports in open mode between two centroids, in order, with
    /// repeats.
    fn open_sequence(air: &Airspace, a: Voxel, b: Voxel, v: Vertical) -> Vec<Voxel> {
        let mut out = Vec::new();
        let _ = for_each_touch(
            air,
            centroid_point(air, a, v),
            centroid_point(air, b, v),
            v,
            Touch::Open,
            |t| {
                match t {
                    Touched::Voxel(x) => out.push(x),
                    other => panic!("{other:?} between two centroids on flat ground"),
                }
                ControlFlow::Continue(())
            },
        );
        out
    }

    fn flat_sequence(a: Voxel, b: Voxel) -> Vec<Voxel> {
        let mut out = Vec::new();
        let _ = for_each_open_flat(a, b, |x| {
            out.push(x);
            ControlFlow::Continue(())
        });
        out
    }

    /// The voxels (each once) and markers `for_each_touch` reports in closed mode between two
    /// centroids.
    fn closed_set(air: &Airspace, a: Voxel, b: Voxel, v: Vertical) -> BTreeSet<Touched> {
        segment_touches(
            air,
            centroid_point(air, a, v),
            centroid_point(air, b, v),
            v,
            Touch::Closed,
        )
        .into_iter()
        .collect()
    }

    fn flat_closed_set(a: Voxel, b: Voxel) -> BTreeSet<Touched> {
        let mut out = BTreeSet::new();
        let _ = for_each_flat(a, b, |x, _| {
            out.insert(Touched::Voxel(x));
            ControlFlow::Continue(())
        });
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 2000, ..Default::default() })]
        /// The integer walk is the float walk on flat ground: its entered voxels are the open
        /// walk's, voxel for voxel and in order, and all its voxels the closed walk's set.
        #[test]
        fn flat_walks_are_the_float_walks(
            (nx, ny, nz) in (1usize..60, 1usize..60, 1usize..12),
            cells in proptest::sample::select(vec![(10.0, 10.0), (100.0, 30.0), (7.3, 2.9), (1.0, 0.05), (20.0, 10.0), (2.5, 33.3)]),
            alt in proptest::sample::select(vec![0.0, 35.7, -12.25, 1234.5]),
            amsl in proptest::bool::ANY,
            ends in proptest::collection::vec((0f64..1.0, 0f64..1.0, 0f64..1.0), 2),
        ) {
            let mut air = flat_airspace(nx, ny, nz, cells.0, cells.1);
            air.frame = GeoFrame::new(LatLonAlt { lat_deg: 1.27, lon_deg: 103.8, alt_m: alt });
            let vox = |(x, y, z): (f64, f64, f64)| Voxel::new(
                (x * nx as f64) as usize, (y * ny as f64) as usize, (z * nz as f64) as usize);
            let (a, b) = (vox(ends[0]), vox(ends[1]));
            let v = if amsl { Vertical::Amsl } else { Vertical::AboveGround };
            proptest::prop_assert_eq!(flat_sequence(a, b), open_sequence(&air, a, b, v));
            proptest::prop_assert_eq!(flat_closed_set(a, b), closed_set(&air, a, b, v));
        }
    }

    /// Lines through column corners, along rows and columns, straight up, and the longest lines
    /// of a 2000 × 2000 grid.
    #[test]
    fn flat_walks_on_corners_and_long_lines() {
        let air = flat_airspace(2000, 2000, 12, 10.0, 10.0);
        let cases = [
            ((0, 0, 0), (3, 3, 0)),
            ((0, 0, 0), (3, 3, 3)),
            ((5, 2, 1), (1, 6, 1)),
            ((0, 0, 0), (0, 9, 0)),
            ((4, 4, 0), (4, 4, 11)),
            ((0, 0, 0), (1999, 1999, 11)),
            ((0, 1999, 11), (1999, 0, 0)),
            ((0, 0, 5), (1999, 1, 6)),
            ((17, 3, 2), (1500, 1999, 9)),
        ];
        for (a, b) in cases {
            let (a, b) = (Voxel::new(a.0, a.1, a.2), Voxel::new(b.0, b.1, b.2));
            for v in [Vertical::AboveGround, Vertical::Amsl] {
                for (p, q) in [(a, b), (b, a)] {
                    assert_eq!(
                        flat_sequence(p, q),
                        open_sequence(&air, p, q, v),
                        "{p:?} → {q:?}"
                    );
                    assert_eq!(
                        flat_closed_set(p, q),
                        closed_set(&air, p, q, v),
                        "{p:?} → {q:?}"
                    );
                }
            }
        }
    }

    pub(crate) fn vset(v: &[Voxel]) -> BTreeSet<Voxel> {
        v.iter().copied().collect()
    }

    pub(crate) fn seg(air: &Airspace, a: Voxel, b: Voxel, touch: Touch) -> BTreeSet<Voxel> {
        let v = Vertical::AboveGround;
        vset(&segment_voxels(
            air,
            centroid_point(air, a, v),
            centroid_point(air, b, v),
            v,
            touch,
        ))
    }

    #[test]
    fn straight_face_move_touches_two_voxels() {
        let air = flat_airspace(5, 5, 4, 100.0, 30.0);
        let s = seg(
            &air,
            Voxel::new(1, 1, 1),
            Voxel::new(2, 1, 1),
            Touch::Closed,
        );
        assert_eq!(s, vset(&[Voxel::new(1, 1, 1), Voxel::new(2, 1, 1)]));
    }

    #[test]
    fn diagonal_through_edge_and_corner() {
        let air = flat_airspace(5, 5, 4, 100.0, 30.0);
        // Horizontal diagonal: passes exactly through the vertical edge shared by 4 columns.
        let c = seg(
            &air,
            Voxel::new(1, 1, 1),
            Voxel::new(2, 2, 1),
            Touch::Closed,
        );
        let expect: BTreeSet<Voxel> = [(1, 1), (2, 1), (1, 2), (2, 2)]
            .iter()
            .map(|&(i, j)| Voxel::new(i, j, 1))
            .collect();
        assert_eq!(c, expect);
        let o = seg(&air, Voxel::new(1, 1, 1), Voxel::new(2, 2, 1), Touch::Open);
        assert_eq!(o, vset(&[Voxel::new(1, 1, 1), Voxel::new(2, 2, 1)]));
        // Space diagonal: through a corner shared by 8 voxels.
        let c = seg(
            &air,
            Voxel::new(1, 1, 1),
            Voxel::new(2, 2, 2),
            Touch::Closed,
        );
        assert_eq!(c.len(), 8);
        let o = seg(&air, Voxel::new(1, 1, 1), Voxel::new(2, 2, 2), Touch::Open);
        assert_eq!(o.len(), 2);
    }

    /// The closed touches of every one of the 26 moves are exactly its bounding box (what
    /// `Moves::Safe` requires free), for anisotropic cells too.
    #[test]
    fn closed_touches_of_a_move_are_its_bounding_box() {
        for (lxy, lz) in [(100.0, 30.0), (10.0, 10.0), (37.5, 25.0)] {
            let air = flat_airspace(5, 5, 5, lxy, lz);
            let a = Voxel::new(2, 2, 2);
            for &(di, dj, dk) in crate::grid::MOVES.iter() {
                let b = Voxel::new(
                    (2 + di as i64) as usize,
                    (2 + dj as i64) as usize,
                    (2 + dk as i64) as usize,
                );
                let want: BTreeSet<Voxel> = crate::planner::moves::bounding_box(a, b).collect();
                assert_eq!(seg(&air, a, b, Touch::Closed), want, "{a} → {b}");
                assert_eq!(seg(&air, a, b, Touch::Open), vset(&[a, b]), "{a} → {b}");
            }
        }
    }

    #[test]
    fn anisotropic_long_segment_matches_dense_sampling() {
        // Compare against a very dense sampling (which can only miss voxels, never add).
        let air = flat_airspace(12, 9, 4, 100.0, 30.0);
        let cases = [
            (Voxel::new(0, 0, 0), Voxel::new(11, 3, 3)),
            (Voxel::new(2, 8, 3), Voxel::new(9, 1, 0)),
            (Voxel::new(0, 0, 0), Voxel::new(7, 5, 2)),
            (Voxel::new(1, 0, 3), Voxel::new(4, 8, 0)),
        ];
        for (a, b) in cases {
            let exact = seg(&air, a, b, Touch::Open);
            let (pa, pb) = (
                centroid_point(&air, a, Vertical::AboveGround),
                centroid_point(&air, b, Vertical::AboveGround),
            );
            let mut sampled = BTreeSet::new();
            let n = 200_000;
            for s in 0..=n {
                let t = s as f64 / n as f64;
                let (e, no, z) = (
                    pa.east_m + (pb.east_m - pa.east_m) * t,
                    pa.north_m + (pb.north_m - pa.north_m) * t,
                    pa.z_m + (pb.z_m - pa.z_m) * t,
                );
                sampled.insert(Voxel::new(
                    (e / 100.0) as usize,
                    (no / 100.0) as usize,
                    (z / 30.0) as usize,
                ));
            }
            // Every voxel whose interior the segment enters is entered over a positive length,
            // so dense sampling finds it; sampling may also land exactly on an edge or corner,
            // which only closed touching counts.
            let closed = seg(&air, a, b, Touch::Closed);
            assert!(
                exact.is_subset(&sampled),
                "{a} → {b}: sampled {:?} open {:?}",
                sampled,
                exact
            );
            assert!(
                sampled.is_subset(&closed),
                "{a} → {b}: sampled {:?} closed {:?}",
                sampled,
                closed
            );
        }
    }

    /// A segment along a grid line touches the columns on both sides (closed), and a segment that
    /// only grazes a column's corner touches it in closed mode only.
    #[test]
    fn grid_lines_and_corner_grazes() {
        let air = flat_airspace(6, 6, 2, 10.0, 10.0);
        let p = |e: f64, n: f64| SegPoint {
            east_m: e,
            north_m: n,
            z_m: 5.0,
        };
        let v = Vertical::AboveGround;
        let along = vset(&segment_voxels(
            &air,
            p(20.0, 5.0),
            p(20.0, 25.0),
            v,
            Touch::Closed,
        ));
        for j in 0..3 {
            assert!(along.contains(&Voxel::new(1, j, 0)) && along.contains(&Voxel::new(2, j, 0)));
        }
        // From (15, 25) to (25, 15): passes exactly through the corner point (20, 20).
        let graze = |t| vset(&segment_voxels(&air, p(15.0, 25.0), p(25.0, 15.0), v, t));
        assert!(graze(Touch::Closed).contains(&Voxel::new(1, 1, 0)));
        assert!(graze(Touch::Closed).contains(&Voxel::new(2, 2, 0)));
        assert!(!graze(Touch::Open).contains(&Voxel::new(1, 1, 0)));
        assert!(!graze(Touch::Open).contains(&Voxel::new(2, 2, 0)));
    }

    #[test]
    fn walks_stop_when_the_callback_breaks() {
        let air = flat_airspace(50, 50, 2, 10.0, 10.0);
        let (a, b) = (
            centroid_point(&air, Voxel::new(0, 0, 0), Vertical::Amsl),
            centroid_point(&air, Voxel::new(49, 30, 1), Vertical::Amsl),
        );
        let mut n = 0;
        let r = for_each_touch(&air, a, b, Vertical::Amsl, Touch::Closed, |_| {
            n += 1;
            if n == 3 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        assert!(r.is_break());
        assert_eq!(n, 3);
    }
}
