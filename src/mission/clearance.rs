//! Clearance queries on one straight segment: the questions [`check`](super::check) asks of
//! every leg of a mission, and the line-of-sight simplification of every shortcut, answered by
//! one implementation so that both mean the same thing by "clear".
//!
//! - Heights: the highest height above the *lowest* ground and the lowest height above the
//!   *highest* ground of every column the segment's projection meets (closed), so terrain inside
//!   a column is taken at its worst for the ceiling and for the ground.
//! - Obstacles: every obstacle voxel whose closed box the segment touches ([`Touch::Closed`]:
//!   a segment passing exactly over an obstacle voxel's edge or corner touches it and is
//!   refused; such a leg has zero clearance, and a real autopilot flies a little inside it).
//! - No-fly zones: the segment against the polygons themselves, within their height bands.

use crate::airspace::Airspace;
use crate::city::NoFlyZone;
use crate::grid::Voxel;
use crate::waypoints::traverse::{
    for_each_touch, height_range, walk_columns, SegPoint, Touch, Touched, Vertical,
};
use geo::{Intersects, Line, Polygon};
use std::ops::ControlFlow;

/// `(highest, lowest)` height of the segment above ground: the highest against the lowest
/// ground (`ground_min_amsl`) and the lowest against the highest ground (`ground_max_amsl`) of
/// every column its projection meets (closed), in one walk. For [`Vertical::AboveGround`] the
/// heights are the endpoints' (the vehicle follows the ground).
pub fn segment_height_extremes_agl(
    air: &Airspace,
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
) -> (f64, f64) {
    match vertical {
        Vertical::AboveGround => (a.z_m.max(b.z_m), a.z_m.min(b.z_m)),
        Vertical::Amsl if air.terrain.is_none() && inside(air, a) && inside(air, b) => {
            // Flat ground: one ground height, and the walk's heights `a.z + (b.z − a.z)·t` for
            // t in [0, 1] lie between those at t = 0 and t = 1 (rounding is monotone), both of
            // which it visits when the endpoints are in the grid. So its extremes are these.
            let g = air.frame.origin().alt_m;
            let z1 = a.z_m + (b.z_m - a.z_m) * 1.0;
            (a.z_m.max(z1) - g, a.z_m.min(z1) - g)
        }
        Vertical::Amsl => height_extremes_walk(air, a, b),
    }
}

/// True when `p` lies inside the grid's horizontal extent, at least 10⁻⁶ cell from its outer
/// edges.
fn inside(air: &Airspace, p: SegPoint) -> bool {
    let g = &air.grid;
    let (u, v) = (p.east_m / g.l_xy_m, p.north_m / g.l_xy_m);
    let m = 1e-6;
    u >= m && v >= m && u <= g.nx as f64 - m && v <= g.ny as f64 - m
}

/// [`segment_height_extremes_agl`] in the AMSL frame by walking the columns.
fn height_extremes_walk(air: &Airspace, a: SegPoint, b: SegPoint) -> (f64, f64) {
    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
    let v = Vertical::Amsl;
    let _ = walk_columns(
        &air.grid,
        (a.east_m, a.north_m),
        (b.east_m, b.north_m),
        Touch::Closed,
        |s| {
            hi = hi.max(height_range(a, b, &s, v, air.ground_min_amsl(s.i, s.j)).1);
            lo = lo.min(height_range(a, b, &s, v, air.ground_max_amsl(s.i, s.j)).0);
            ControlFlow::Continue(())
        },
    );
    (hi, lo)
}

/// Highest height above ground of the segment anywhere along it (see
/// [`segment_height_extremes_agl`]).
pub fn segment_max_height_agl(air: &Airspace, a: SegPoint, b: SegPoint, vertical: Vertical) -> f64 {
    segment_height_extremes_agl(air, a, b, vertical).0
}

/// Lowest height above ground of the segment: negative means it would fly into the terrain (see
/// [`segment_height_extremes_agl`]).
pub fn segment_min_height_agl(air: &Airspace, a: SegPoint, b: SegPoint, vertical: Vertical) -> f64 {
    segment_height_extremes_agl(air, a, b, vertical).1
}

/// The obstacle voxels (`obstacle[grid.index(v)]`) whose closed box the segment touches, each
/// once, sorted, at most `limit` of them (the walk stops there).
pub fn segment_obstacles(
    air: &Airspace,
    obstacle: &[bool],
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
    limit: usize,
) -> Vec<Voxel> {
    let mut hit: Vec<Voxel> = Vec::new();
    let _ = for_each_touch(air, a, b, vertical, Touch::Closed, |t| {
        if let Touched::Voxel(v) = t {
            if obstacle.get(air.grid.index(v)).copied().unwrap_or(false) && !hit.contains(&v) {
                hit.push(v);
                if hit.len() >= limit {
                    return ControlFlow::Break(());
                }
            }
        }
        ControlFlow::Continue(())
    });
    hit.sort();
    hit
}

/// True when a no-fly zone's height band `[floor, ceiling]` (above ground, None = unbounded)
/// meets the height range `[lo, hi]`.
fn band_meets(z: &NoFlyZone, lo: f64, hi: f64) -> bool {
    let floor = z.floor_m.unwrap_or(f64::NEG_INFINITY);
    let ceil = z.ceiling_m.unwrap_or(f64::INFINITY);
    hi >= floor && lo <= ceil
}

/// Direct test of a segment against the no-fly polygons with their height bands (the second
/// guard next to the obstacle voxels): the index of the first zone whose polygon the segment's 2D
/// projection meets (touching counts) in a column span where its height range above ground meets
/// the zone's band. Over terrain the height range uses the column's lowest and highest ground, so
/// the test errs on the safe side.
pub fn segment_hits_no_fly(
    air: &Airspace,
    zones: &[NoFlyZone],
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
) -> Option<usize> {
    if zones.is_empty() {
        return None;
    }
    let pa = (a.east_m, a.north_m);
    let pb = (b.east_m, b.north_m);
    let at = |t: f64| geo::coord! { x: pa.0 + (pb.0 - pa.0) * t, y: pa.1 + (pb.1 - pa.1) * t };
    let spans = crate::waypoints::traverse::columns_along(&air.grid, pa, pb, Touch::Closed);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::waypoints::traverse::centroid_point;
    use crate::waypoints::traverse::tests::flat_airspace;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 1000, ..Default::default() })]
        /// On flat ground the closed form of the AMSL height extremes is the column walk's.
        #[test]
        fn flat_height_extremes_are_the_walks(
            (nx, ny) in (1usize..40, 1usize..40),
            cells in proptest::sample::select(vec![(10.0, 10.0), (7.3, 2.9), (100.0, 30.0), (2.5, 33.3)]),
            alt in proptest::sample::select(vec![0.0, 35.7, -12.25, 1234.5]),
            ends in proptest::collection::vec((0f64..1.0, 0f64..1.0, -50f64..500.0), 2),
            centroids in proptest::bool::ANY,
        ) {
            let mut air = flat_airspace(nx, ny, 6, cells.0, cells.1);
            air.frame = crate::geo::GeoFrame::new(crate::geo::LatLonAlt { lat_deg: 1.27, lon_deg: 103.8, alt_m: alt });
            let p = |(x, y, z): (f64, f64, f64)| {
                let (u, v) = (x * nx as f64, y * ny as f64);
                let (u, v) = if centroids { (u.floor() + 0.5, v.floor() + 0.5) } else { (u, v) };
                SegPoint { east_m: u * cells.0, north_m: v * cells.0, z_m: alt + z }
            };
            let (a, b) = (p(ends[0]), p(ends[1]));
            proptest::prop_assume!(inside(&air, a) && inside(&air, b));
            let fast = segment_height_extremes_agl(&air, a, b, Vertical::Amsl);
            let walk = height_extremes_walk(&air, a, b);
            proptest::prop_assert_eq!(fast.0.to_bits(), walk.0.to_bits());
            proptest::prop_assert_eq!(fast.1.to_bits(), walk.1.to_bits());
        }
    }

    /// The PX4 observations of issue 11, as segments: each passes exactly over an obstacle
    /// voxel's edge or corner, which closed touching counts.
    #[test]
    fn corner_passes_touch_the_obstacle() {
        let air = flat_airspace(14, 14, 4, 100.0, 30.0);
        let g = air.grid;
        let v = Vertical::Amsl;
        let mut obstacle = vec![false; g.len()];
        for k in 0..4 {
            obstacle[g.index(Voxel::new(3, 3, k))] = true;
        }
        obstacle[g.index(Voxel::new(11, 11, 1))] = true;
        let c = |x: Voxel| centroid_point(&air, x, v);
        let hits = |a: Voxel, b: Voxel| segment_obstacles(&air, &obstacle, c(a), c(b), v, 8);
        assert_eq!(
            hits(Voxel::new(4, 3, 0), Voxel::new(3, 4, 1)),
            vec![Voxel::new(3, 3, 0), Voxel::new(3, 3, 1)]
        );
        assert_eq!(
            hits(Voxel::new(10, 10, 1), Voxel::new(11, 11, 2)),
            vec![Voxel::new(11, 11, 1)]
        );
        assert_eq!(
            hits(Voxel::new(11, 11, 2), Voxel::new(12, 12, 1)),
            vec![Voxel::new(11, 11, 1)]
        );
        // One cell further away it is clear.
        assert!(hits(Voxel::new(10, 10, 2), Voxel::new(11, 11, 3)).is_empty());
    }

    #[test]
    fn heights_over_flat_ground() {
        let air = flat_airspace(6, 6, 4, 100.0, 30.0);
        let a = centroid_point(&air, Voxel::new(0, 0, 0), Vertical::Amsl);
        let b = centroid_point(&air, Voxel::new(5, 3, 3), Vertical::Amsl);
        assert_eq!(
            segment_height_extremes_agl(&air, a, b, Vertical::Amsl),
            (105.0, 15.0)
        );
    }
}
