//! From a voxel path to waypoints (SPEC §7): simplification, exact voxel traversal of segments,
//! and the risk index of the path actually flown.
//!
//! # Segment traversal
//!
//! [`segment_voxels`] finds the voxels a straight segment between two local points touches. It is
//! exact (no sampling): an Amanatides–Woo walk over the grid columns in grid units (east/l_xy,
//! north/l_xy, so the anisotropic cell sizes are handled by the scaling), visiting every column
//! boundary crossing in order, gives each column the parameter interval `[t0, t1]` the segment
//! spends in it; inside one column the segment's height above that column's ground is linear in
//! `t`, so the layers it meets there are exactly those whose height range meets
//! `[h(t0), h(t1)]`. This is the same set a 3D Amanatides–Woo walk gives on flat ground, and it
//! stays exact over terrain, where layers follow each column's ground.
//!
//! Two notions of "touch" ([`Touch`]):
//! - [`Touch::Closed`] (safety): every voxel whose *closed* box meets the segment. When the
//!   segment passes exactly through an edge or a corner, all voxels sharing it count. Used to
//!   accept line-of-sight shortcuts.
//! - [`Touch::Open`]: every voxel whose interior the segment enters. Passing exactly through an
//!   edge or corner of a voxel does not enter it, so a planner's diagonal move between two voxel
//!   centroids enters exactly its two endpoint voxels. Used for the flown risk index and by the
//!   mission checker (a planner move is legal, SPEC §1).
//!
//! Crossings closer than [`TOUCH_EPS`] grid units to an edge/corner are treated as exact, so
//! rounding can only add voxels in closed mode, never lose one.

use crate::airspace::Airspace;
use crate::city::NoFlyZone;
use crate::grid::{GridSpec, Voxel};
use crate::risk::map::RiskMap;
use geo::{Intersects, Line, Polygon};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// Tolerance, in grid units (fractions of a cell), under which a coordinate counts as lying on a
/// cell boundary.
pub const TOUCH_EPS: f64 = 1e-9;

/// How a voxel path is reduced to waypoints (`--simplify`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Simplify {
    /// Every voxel centroid is a waypoint.
    None,
    /// Drop centroids where the direction of travel does not change (default).
    #[default]
    Collinear,
    /// Replace runs of voxels by straight segments when every voxel the segment touches
    /// ([`Touch::Closed`]) is free, has a total cost `≤ risk_tolerance`, lies under the ceiling,
    /// and the segment stays out of every no-fly zone (tested directly on the polygons too).
    ///
    /// `risk_tolerance` is an absolute bound on the per-voxel total cost C_total (the normalised,
    /// weighted cost of SPEC §3, in [0, 1] for the default weights). [`path_max_risk`] gives the
    /// natural choice: the highest voxel cost on the voxel path, so no shortcut flies through a
    /// voxel riskier than one the planner already chose. The planner's own moves are kept as the
    /// fallback when no shortcut qualifies.
    LineOfSight {
        /// Per-voxel bound on C_total for every voxel a shortcut touches.
        risk_tolerance: f64,
    },
}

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

/// The part of a segment inside one grid column.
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

fn near_int(x: f64) -> bool {
    (x - x.round()).abs() < TOUCH_EPS
}

/// The cells of one axis whose closed interval contains `x` (grid units): one cell, or both
/// neighbours when `x` lies on a boundary.
fn closed_cells(x: f64) -> [i64; 2] {
    if near_int(x) {
        let r = x.round() as i64;
        [r - 1, r]
    } else {
        let f = x.floor() as i64;
        [f, f]
    }
}

/// The grid columns the 2D projection of the segment `a → b` (local metres) meets, each with its
/// parameter interval, in order of entry. An Amanatides–Woo walk in grid units: the crossings of
/// the vertical grid lines (`u` integer) and horizontal ones (`v` integer) are visited in order;
/// between two consecutive crossings the segment is inside one column. Columns outside the grid
/// are dropped.
pub fn columns_along(
    grid: &GridSpec,
    a: (f64, f64),
    b: (f64, f64),
    touch: Touch,
) -> Vec<ColumnSpan> {
    let (u0, v0) = (a.0 / grid.l_xy_m, a.1 / grid.l_xy_m);
    let (du, dv) = (b.0 / grid.l_xy_m - u0, b.1 / grid.l_xy_m - v0);
    let at = |t: f64| (u0 + du * t, v0 + dv * t);
    // Crossing parameters, per axis, computed freshly from the boundary index (no accumulated
    // tDelta), so equal rationals give equal floats.
    let mut ts = vec![0.0, 1.0];
    for (p, d) in [(u0, du), (v0, dv)] {
        if d == 0.0 {
            continue;
        }
        let end = p + d;
        let (lo, hi) = (p.min(end), p.max(end));
        let mut m = lo.floor() + 1.0;
        while m < hi {
            let t = (m - p) / d;
            if t > 0.0 && t < 1.0 {
                ts.push(t);
            }
            m += 1.0;
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    let len_units = (du * du + dv * dv).sqrt();
    let mut spans: Vec<ColumnSpan> = Vec::new();
    let mut add = |i: i64, j: i64, t0: f64, t1: f64| {
        if i < 0 || j < 0 || i as usize >= grid.nx || j as usize >= grid.ny {
            return;
        }
        let (i, j) = (i as usize, j as usize);
        if let Some(s) = spans.iter_mut().find(|s| s.i == i && s.j == j) {
            s.t0 = s.t0.min(t0);
            s.t1 = s.t1.max(t1);
        } else {
            spans.push(ColumnSpan { i, j, t0, t1 });
        }
    };
    // Open parts between crossings.
    for w in ts.windows(2) {
        let (ta, tb) = (w[0], w[1]);
        if touch == Touch::Open && (tb - ta) * len_units < TOUCH_EPS && len_units > 0.0 {
            continue; // a sliver through an edge or corner: not the interior
        }
        let (um, vm) = at(0.5 * (ta + tb));
        // A segment running along a grid line lies in both columns' closures (and in neither
        // interior); count both, for safety.
        for ci in closed_cells(um).into_iter().collect::<BTreeSet<_>>() {
            for cj in closed_cells(vm).into_iter().collect::<BTreeSet<_>>() {
                add(ci, cj, ta, tb);
            }
        }
    }
    if touch == Touch::Closed {
        for &t in &ts {
            let (u, v) = at(t);
            for ci in closed_cells(u).into_iter().collect::<BTreeSet<_>>() {
                for cj in closed_cells(v).into_iter().collect::<BTreeSet<_>>() {
                    add(ci, cj, t, t);
                }
            }
        }
    }
    spans.sort_by(|x, y| {
        x.t0.total_cmp(&y.t0)
            .then(x.t1.total_cmp(&y.t1))
            .then((x.j, x.i).cmp(&(y.j, y.i)))
    });
    spans
}

/// The height-above-ground range `[lo, hi]` of the segment inside a column span, against the
/// column's ground `g` (AMSL). For [`Vertical::AboveGround`] `g` is ignored.
fn height_range(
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
        Touch::Closed => (closed_cells(a)[0], closed_cells(b)[1]),
        Touch::Open => {
            if (b - a) < TOUCH_EPS {
                let c = closed_cells(0.5 * (a + b));
                (c[0], c[1])
            } else {
                // Open interval (a, b) meets the open layer (k, k+1) iff k < b and k + 1 > a.
                let k0 = if near_int(a) {
                    a.round() as i64
                } else {
                    a.floor() as i64
                };
                let k1 = if near_int(b) {
                    b.round() as i64 - 1
                } else {
                    b.floor() as i64
                };
                (k0, k1)
            }
        }
    };
    k0..=k1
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

/// Every voxel the segment `a → b` touches (module docs), plus markers where it goes below the
/// ground or above the top layer of a column. Ground per column is the column-centroid ground
/// ([`Airspace::ground_amsl`]), the reference of the voxel layers.
pub fn segment_touches(
    air: &Airspace,
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
    touch: Touch,
) -> Vec<Touched> {
    let g = &air.grid;
    let mut out = BTreeSet::new();
    for s in columns_along(g, (a.east_m, a.north_m), (b.east_m, b.north_m), touch) {
        let (lo, hi) = height_range(a, b, &s, vertical, air.ground_amsl(s.i, s.j));
        for k in layers(g, lo, hi, touch) {
            if k < 0 {
                out.insert(Touched::BelowGround(s.i, s.j));
            } else if k as usize >= g.nz {
                out.insert(Touched::AboveTop(s.i, s.j));
            } else {
                out.insert(Touched::Voxel(Voxel::new(s.i, s.j, k as usize)));
            }
        }
    }
    out.into_iter().collect()
}

/// The in-grid voxels the segment touches (see [`segment_touches`]).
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

/// The highest voxel cost (C_total) on a voxel path: the natural line-of-sight tolerance.
pub fn path_max_risk(map: &RiskMap, path: &[Voxel]) -> f64 {
    path.iter().map(|&v| map.cost(v)).fold(0.0, f64::max)
}

/// The risk index of a voxel path: Σ C_total over its voxels, start included (SPEC §4).
pub fn voxel_path_risk(map: &RiskMap, path: &[Voxel]) -> f64 {
    path.iter().map(|&v| map.cost(v)).sum()
}

/// The risk index of the path flown through `waypoints` (voxel centroids): Σ C_total over the
/// union of the voxels whose interior the flown segments enter ([`Touch::Open`]), each voxel once.
/// For an unsimplified planner path this equals [`voxel_path_risk`]; a shortcut that clips a
/// voxel's interior pays for that voxel.
pub fn flown_risk(air: &Airspace, map: &RiskMap, waypoints: &[Voxel], vertical: Vertical) -> f64 {
    flown_voxels(air, waypoints, vertical)
        .iter()
        .map(|&v| map.cost(v))
        .sum()
}

/// The union of voxels whose interior the flown segments enter.
pub fn flown_voxels(air: &Airspace, waypoints: &[Voxel], vertical: Vertical) -> Vec<Voxel> {
    let mut set: BTreeSet<Voxel> = waypoints.iter().copied().collect();
    for w in waypoints.windows(2) {
        let (a, b) = (
            centroid_point(air, w[0], vertical),
            centroid_point(air, w[1], vertical),
        );
        set.extend(segment_voxels(air, a, b, vertical, Touch::Open));
    }
    set.into_iter().collect()
}

/// True when a no-fly zone's height band `[floor, ceiling]` (above ground, None = unbounded)
/// meets the height range `[lo, hi]`.
fn band_meets(z: &NoFlyZone, lo: f64, hi: f64) -> bool {
    let floor = z.floor_m.unwrap_or(f64::NEG_INFINITY);
    let ceil = z.ceiling_m.unwrap_or(f64::INFINITY);
    hi >= floor && lo <= ceil
}

/// Direct test of a segment against the no-fly polygons with their height bands (the second
/// guard next to the obstacle voxels): true when the segment's 2D projection meets (touching
/// counts) a zone polygon in a column span where its height range above ground meets the zone's
/// band. Over terrain the height range uses the column's lowest and highest ground, so the test
/// errs on the safe side.
pub fn segment_hits_no_fly(
    air: &Airspace,
    zones: &[NoFlyZone],
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
) -> Option<usize> {
    let pa = (a.east_m, a.north_m);
    let pb = (b.east_m, b.north_m);
    let at = |t: f64| geo::coord! { x: pa.0 + (pb.0 - pa.0) * t, y: pa.1 + (pb.1 - pa.1) * t };
    let spans = columns_along(&air.grid, pa, pb, Touch::Closed);
    for (zi, z) in zones.iter().enumerate() {
        let poly: &Polygon<f64> = &z.area;
        for s in &spans {
            let (lo, hi) = match vertical {
                Vertical::AboveGround => height_range(a, b, s, vertical, 0.0),
                Vertical::Amsl => {
                    let (lo, _) = height_range(a, b, s, vertical, air.ground_max_amsl(s.i, s.j));
                    let (_, hi) = height_range(a, b, s, vertical, air.ground_min_amsl(s.i, s.j));
                    (lo, hi)
                }
            };
            if !band_meets(z, lo, hi) {
                continue;
            }
            let piece = Line::new(at(s.t0), at(s.t1));
            let hit = if s.t1 - s.t0 <= 0.0 {
                poly.intersects(&piece.start)
            } else {
                poly.intersects(&piece)
            };
            if hit {
                return Some(zi);
            }
        }
        // Spans cover only the grid; a segment is inside the grid by construction, but test the
        // whole segment too when the grid walk found nothing (e.g. zero-length segments).
        if spans.is_empty() && poly.intersects(&Line::new(at(0.0), at(1.0))) {
            let (lo, hi) = (a.z_m.min(b.z_m), a.z_m.max(b.z_m));
            if vertical == Vertical::Amsl || band_meets(z, lo, hi) {
                return Some(zi);
            }
        }
    }
    None
}

/// Highest height above ground of the segment anywhere along it, against the lowest ground
/// (`ground_min_amsl`) of every column its projection meets (closed). For
/// [`Vertical::AboveGround`] it is the larger endpoint height.
pub fn segment_max_height_agl(air: &Airspace, a: SegPoint, b: SegPoint, vertical: Vertical) -> f64 {
    match vertical {
        Vertical::AboveGround => a.z_m.max(b.z_m),
        Vertical::Amsl => columns_along(
            &air.grid,
            (a.east_m, a.north_m),
            (b.east_m, b.north_m),
            Touch::Closed,
        )
        .iter()
        .map(|s| height_range(a, b, s, vertical, air.ground_min_amsl(s.i, s.j)).1)
        .fold(f64::NEG_INFINITY, f64::max),
    }
}

/// Lowest height above ground of the segment, against the highest ground (`ground_max_amsl`) of
/// every column its projection meets: negative means it would fly into the terrain.
pub fn segment_min_height_agl(air: &Airspace, a: SegPoint, b: SegPoint, vertical: Vertical) -> f64 {
    match vertical {
        Vertical::AboveGround => a.z_m.min(b.z_m),
        Vertical::Amsl => columns_along(
            &air.grid,
            (a.east_m, a.north_m),
            (b.east_m, b.north_m),
            Touch::Closed,
        )
        .iter()
        .map(|s| height_range(a, b, s, vertical, air.ground_max_amsl(s.i, s.j)).0)
        .fold(f64::INFINITY, f64::min),
    }
}

/// Errors of the simplification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimplifyError {
    /// The tolerance is not a number.
    #[error("line-of-sight risk tolerance must be a number ≥ 0, got {0}")]
    BadTolerance(f64),
}

/// True when the shortcut `a → b` qualifies under line of sight (see [`Simplify::LineOfSight`]).
pub fn shortcut_ok(
    air: &Airspace,
    map: &RiskMap,
    zones: &[NoFlyZone],
    a: Voxel,
    b: Voxel,
    vertical: Vertical,
    tolerance: f64,
) -> bool {
    let (pa, pb) = (
        centroid_point(air, a, vertical),
        centroid_point(air, b, vertical),
    );
    for t in segment_touches(air, pa, pb, vertical, Touch::Closed) {
        match t {
            Touched::Voxel(v) => {
                let c = map.cost(v);
                if map.is_obstacle(v) || !c.is_finite() || c > tolerance {
                    return false;
                }
            }
            Touched::BelowGround(..) | Touched::AboveTop(..) => return false,
        }
    }
    if segment_max_height_agl(air, pa, pb, vertical) > air.ceiling_m {
        return false;
    }
    if vertical == Vertical::Amsl && segment_min_height_agl(air, pa, pb, vertical) < 0.0 {
        return false;
    }
    segment_hits_no_fly(air, zones, pa, pb, vertical).is_none()
}

/// Drop the points of `pts` where the direction does not change (integer voxel differences
/// parallel and pointing the same way). Start and end are kept.
pub fn drop_collinear(pts: &[Voxel]) -> Vec<Voxel> {
    let d = |a: Voxel, b: Voxel| {
        [
            b.i as i64 - a.i as i64,
            b.j as i64 - a.j as i64,
            b.k as i64 - a.k as i64,
        ]
    };
    let mut out: Vec<Voxel> = Vec::with_capacity(pts.len());
    for &p in pts {
        if out.last() == Some(&p) {
            continue;
        }
        if out.len() >= 2 {
            let (a, b) = (out[out.len() - 2], out[out.len() - 1]);
            let (u, v) = (d(a, b), d(b, p));
            let cross = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            if cross == [0, 0, 0] && dot > 0 {
                out.pop();
            }
        }
        out.push(p);
    }
    out
}

/// Reduce a voxel path to waypoints (voxel centroids, a subsequence of `path` with start and end
/// kept). Line of sight is greedy: from each kept point, the farthest later path voxel reachable
/// by a qualifying shortcut is next (the planner's next move when none qualifies); collinear
/// points are then dropped.
pub fn simplify(
    air: &Airspace,
    map: &RiskMap,
    zones: &[NoFlyZone],
    path: &[Voxel],
    how: Simplify,
    vertical: Vertical,
) -> Result<Vec<Voxel>, SimplifyError> {
    match how {
        Simplify::None => Ok(path.to_vec()),
        Simplify::Collinear => Ok(drop_collinear(path)),
        Simplify::LineOfSight { risk_tolerance } => {
            if risk_tolerance.is_nan() || risk_tolerance < 0.0 {
                return Err(SimplifyError::BadTolerance(risk_tolerance));
            }
            if path.len() <= 2 {
                return Ok(path.to_vec());
            }
            let mut out = vec![path[0]];
            let mut a = 0;
            while a + 1 < path.len() {
                let mut next = a + 1;
                for b in (a + 2..path.len()).rev() {
                    if shortcut_ok(air, map, zones, path[a], path[b], vertical, risk_tolerance) {
                        next = b;
                        break;
                    }
                }
                out.push(path[next]);
                a = next;
            }
            Ok(drop_collinear(&out))
        }
    }
}

/// What the waypoint stage reports next to the mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointReport {
    /// The simplification used.
    pub simplify: Simplify,
    /// Voxels on the planner's path.
    pub voxels: usize,
    /// The waypoints kept (voxel centroids, a subsequence of the path).
    pub waypoints: Vec<Voxel>,
    /// Risk index of the voxel path (Σ C_total, start included, SPEC §4).
    pub voxel_path_risk: f64,
    /// Risk index of the flown path ([`flown_risk`]).
    pub flown_risk: f64,
    /// Highest C_total among the voxels the flown segments enter.
    pub flown_max_voxel_risk: f64,
    /// Highest C_total on the voxel path.
    pub voxel_path_max_risk: f64,
}

impl WaypointReport {
    /// Compute the report for a path and its waypoints.
    pub fn new(
        air: &Airspace,
        map: &RiskMap,
        path: &[Voxel],
        waypoints: Vec<Voxel>,
        simplify: Simplify,
        vertical: Vertical,
    ) -> Self {
        let flown = flown_voxels(air, &waypoints, vertical);
        WaypointReport {
            simplify,
            voxels: path.len(),
            voxel_path_risk: voxel_path_risk(map, path),
            flown_risk: flown.iter().map(|&v| map.cost(v)).sum(),
            flown_max_voxel_risk: flown.iter().map(|&v| map.cost(v)).fold(0.0, f64::max),
            voxel_path_max_risk: path_max_risk(map, path),
            waypoints,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geo::{GeoFrame, LatLonAlt};
    use crate::risk::map::RiskMap;
    use proptest::prelude::*;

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

    fn vset(v: &[Voxel]) -> BTreeSet<Voxel> {
        v.iter().copied().collect()
    }

    fn seg(air: &Airspace, a: Voxel, b: Voxel, touch: Touch) -> BTreeSet<Voxel> {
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

    #[test]
    fn collinear_drops_straight_runs_only() {
        let p: Vec<Voxel> = [
            (0, 0, 0),
            (1, 0, 0),
            (2, 0, 0),
            (3, 1, 0),
            (4, 2, 0),
            (4, 2, 1),
        ]
        .iter()
        .map(|&(i, j, k)| Voxel::new(i, j, k))
        .collect();
        assert_eq!(drop_collinear(&p), vec![p[0], p[2], p[4], p[5]]);
    }

    fn map_with(air: &Airspace, obstacles: &[Voxel], cost: impl Fn(Voxel) -> f64) -> RiskMap {
        let g = air.grid;
        let costs: Vec<f64> = (0..g.len())
            .map(|idx| {
                if obstacles.contains(&g.voxel(idx)) {
                    f64::INFINITY
                } else {
                    cost(g.voxel(idx))
                }
            })
            .collect();
        RiskMap::from_raw_costs(g, costs)
    }

    #[test]
    fn line_of_sight_goes_straight_in_the_open_and_around_a_wall() {
        let air = flat_airspace(10, 10, 2, 100.0, 30.0);
        let map = map_with(&air, &[], |_| 0.1);
        let path: Vec<Voxel> = (0..10).map(|i| Voxel::new(i, i.min(5), 0)).collect();
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            Simplify::LineOfSight {
                risk_tolerance: 0.1,
            },
            Vertical::AboveGround,
        )
        .unwrap();
        assert_eq!(w, vec![path[0], path[9]]);
        // Tolerance below the costs: nothing is shortened beyond collinear.
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            Simplify::LineOfSight {
                risk_tolerance: 0.05,
            },
            Vertical::AboveGround,
        )
        .unwrap();
        assert_eq!(w, drop_collinear(&path));
        // An obstacle exactly on the straight line.
        let map = map_with(&air, &[Voxel::new(4, 2, 0)], |_| 0.1);
        let w = simplify(
            &air,
            &map,
            &[],
            &path,
            Simplify::LineOfSight {
                risk_tolerance: 1.0,
            },
            Vertical::AboveGround,
        )
        .unwrap();
        assert!(w.len() > 2);
        for s in w.windows(2) {
            assert!(!seg(&air, s[0], s[1], Touch::Closed).contains(&Voxel::new(4, 2, 0)));
        }
    }

    #[test]
    fn no_fly_polygon_is_a_second_guard() {
        // The map has no obstacle, but a zone sits on the straight line: the guard refuses it.
        let air = flat_airspace(10, 10, 2, 100.0, 30.0);
        let map = map_with(&air, &[], |_| 0.1);
        let zone = NoFlyZone {
            name: "z".into(),
            area: Polygon::new(
                geo::LineString::from(vec![
                    (420.0, 180.0),
                    (480.0, 180.0),
                    (480.0, 260.0),
                    (420.0, 260.0),
                ]),
                vec![],
            ),
            floor_m: None,
            ceiling_m: None,
        };
        let path: Vec<Voxel> = (0..10).map(|i| Voxel::new(i, i.min(5), 0)).collect();
        assert!(!shortcut_ok(
            &air,
            &map,
            std::slice::from_ref(&zone),
            path[0],
            path[9],
            Vertical::AboveGround,
            1.0
        ));
        // A zone with a floor above the flight level does not block.
        let high = NoFlyZone {
            floor_m: Some(40.0),
            ..zone.clone()
        };
        assert!(shortcut_ok(
            &air,
            &map,
            &[high],
            path[0],
            path[9],
            Vertical::AboveGround,
            1.0
        ));
    }

    #[test]
    fn flown_risk_of_unsimplified_path_is_the_voxel_risk() {
        let air = flat_airspace(6, 6, 3, 100.0, 30.0);
        let map = map_with(&air, &[], |v| 0.01 * (v.i + 2 * v.j + 3 * v.k) as f64);
        let path: Vec<Voxel> = [(0, 0, 0), (1, 1, 1), (2, 2, 2), (3, 2, 2), (4, 3, 1)]
            .iter()
            .map(|&(i, j, k)| Voxel::new(i, j, k))
            .collect();
        let r = WaypointReport::new(
            &air,
            &map,
            &path,
            path.clone(),
            Simplify::None,
            Vertical::AboveGround,
        );
        assert!((r.flown_risk - r.voxel_path_risk).abs() < 1e-12);
    }

    /// BFS over 6-connected (face) moves, so that every move of the path touches only its two
    /// voxels even in closed mode; returns None if unreachable.
    fn bfs(g: &GridSpec, obstacle: &[bool], s: Voxel, t: Voxel) -> Option<Vec<Voxel>> {
        let mut prev = vec![usize::MAX; g.len()];
        let mut q = std::collections::VecDeque::new();
        prev[g.index(s)] = g.index(s);
        q.push_back(s);
        while let Some(u) = q.pop_front() {
            if u == t {
                let mut p = vec![t];
                let mut c = g.index(t);
                while c != g.index(s) {
                    c = prev[c];
                    p.push(g.voxel(c));
                }
                p.reverse();
                return Some(p);
            }
            for (di, dj, dk) in [
                (1, 0, 0),
                (-1, 0, 0),
                (0, 1, 0),
                (0, -1, 0),
                (0, 0, 1),
                (0, 0, -1),
            ] {
                let (i, j, k) = (u.i as i64 + di, u.j as i64 + dj, u.k as i64 + dk);
                if !g.contains(i, j, k) {
                    continue;
                }
                let v = Voxel::new(i as usize, j as usize, k as usize);
                if obstacle[g.index(v)] || prev[g.index(v)] != usize::MAX {
                    continue;
                }
                prev[g.index(v)] = g.index(u);
                q.push_back(v);
            }
        }
        None
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
        #[test]
        fn line_of_sight_never_touches_obstacles_or_exceeds_tolerance(
            nx in 3usize..10, ny in 3usize..10, nz in 1usize..4,
            l_xy in prop::sample::select(vec![30.0, 50.0, 100.0, 37.5]),
            l_z in prop::sample::select(vec![10.0, 30.0, 25.0]),
            seed in any::<u64>(), density in 0.0f64..0.35, tol_frac in prop::sample::select(vec![0.3, 0.6, 0.9, 1.0, 1.0]),
            zone in prop::option::of((0.0f64..1.0, 0.0f64..1.0, 0.05f64..0.5, 0.05f64..0.5)),
        ) {
            let air = flat_airspace(nx, ny, nz, l_xy, l_z);
            let g = air.grid;
            let mut state = seed | 1;
            let mut rnd = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state >> 11) as f64 / (1u64 << 53) as f64 };
            let mut obstacle: Vec<bool> = (0..g.len()).map(|_| rnd() < density).collect();
            // An optional full-height no-fly rectangle; the columns it overlaps with positive area
            // are obstacles, as the risk map makes them (SPEC §3).
            let mut in_zone = vec![false; g.len()];
            let zones: Vec<NoFlyZone> = zone.map(|(x, y, w, h)| {
                let (x0, y0) = (x * g.x_m(), y * g.y_m());
                let (x1, y1) = ((x0 + w * g.x_m()).min(g.x_m()), (y0 + h * g.y_m()).min(g.y_m()));
                for idx in 0..g.len() {
                    let v = g.voxel(idx);
                    let (cx0, cy0) = (v.i as f64 * l_xy, v.j as f64 * l_xy);
                    if cx0 < x1 && cx0 + l_xy > x0 && cy0 < y1 && cy0 + l_xy > y0 {
                        obstacle[idx] = true;
                        in_zone[idx] = true;
                    }
                }
                NoFlyZone {
                    name: "z".into(),
                    area: Polygon::new(geo::LineString::from(vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]), vec![]),
                    floor_m: None,
                    ceiling_m: None,
                }
            }).into_iter().collect();
            let costs: Vec<f64> = (0..g.len()).map(|_| rnd()).collect();
            let s = Voxel::new(0, 0, 0);
            let t = Voxel::new(nx - 1, ny - 1, nz - 1);
            if in_zone[g.index(s)] || in_zone[g.index(t)] {
                return Ok(()); // the zone covers the start or the goal: no legal path
            }
            obstacle[g.index(s)] = false;
            obstacle[g.index(t)] = false;
            let costs: Vec<f64> = costs.iter().zip(&obstacle).map(|(&c, &o)| if o { f64::INFINITY } else { c }).collect();
            let map = RiskMap::from_raw_costs(g, costs);
            let Some(path) = bfs(&g, &obstacle, s, t) else { return Ok(()) };
            let tol = tol_frac * path_max_risk(&map, &path);
            let w = simplify(&air, &map, &zones, &path, Simplify::LineOfSight { risk_tolerance: tol }, Vertical::AboveGround).unwrap();
            prop_assert_eq!(w[0], s);
            prop_assert_eq!(*w.last().unwrap(), t);
            // Waypoints are a subsequence of the path.
            let mut it = path.iter();
            for p in &w { prop_assert!(it.any(|q| q == p)); }
            for sgm in w.windows(2) {
                let touched = seg(&air, sgm[0], sgm[1], Touch::Closed);
                let pos = |v: Voxel| path.iter().position(|&q| q == v).unwrap();
                let is_planner_run = pos(sgm[1]) - pos(sgm[0]) >= 1 && {
                    // A straight run of planner moves (collinear merge) or a single move.
                    let run = &path[pos(sgm[0])..=pos(sgm[1])];
                    drop_collinear(run).len() == 2
                };
                let (pa, pb) = (centroid_point(&air, sgm[0], Vertical::AboveGround), centroid_point(&air, sgm[1], Vertical::AboveGround));
                prop_assert!(segment_hits_no_fly(&air, &zones, pa, pb, Vertical::AboveGround).is_none(), "segment {} → {} meets the no-fly zone", sgm[0], sgm[1]);
                for v in &touched {
                    prop_assert!(!map.is_obstacle(*v), "segment {} → {} touches obstacle {}", sgm[0], sgm[1], v);
                    if tol_frac >= 1.0 - 1e-12 || tol >= path_max_risk(&map, &path) {
                        prop_assert!(map.cost(*v) <= tol);
                    }
                    if !is_planner_run {
                        prop_assert!(map.cost(*v) <= tol, "segment {} → {} touches {} with cost {} > {}", sgm[0], sgm[1], v, map.cost(*v), tol);
                    }
                }
            }
        }
    }
}
