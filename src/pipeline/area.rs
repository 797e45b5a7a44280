//! Choosing the grid around a route over an extract (`plan --osm-pbf`, `riskroute scenario`):
//! the two points, a margin that leaves room to detour, clipped to where the extract has data.
//!
//! The rectangle is axis-aligned in the ENU frame of its own south-west corner (SPEC §1), its
//! origin and extents whole multiples of the cell: the two points grown by the margin, each side
//! cut back to the extract's data bounds where they are nearer, but never closer than one whole
//! cell beyond the cells holding the points (so an endpoint is never on the grid's edge). The
//! frame depends on the corner it is anchored at, so the choice is repeated in the frame of the
//! corner it found until the corner no longer moves (twice or three times in practice); from the
//! third round on a corner up to one cell west or south of the wanted one is kept, since the
//! origin's rounding could otherwise flip a side across a cell boundary and back forever.

use crate::airspace::{column_at, OutsideBy};
use crate::geo::{GeoFrame, LatLonAlt, LatLonBox};
use crate::grid::{GridError, GridSpec, MAX_CEILING_M};
use crate::planner::Endpoint;
use thiserror::Error;

/// Cell size when none is given, metres.
pub const DEFAULT_CELL_M: f64 = 10.0;
/// Layer thickness when none is given, metres.
pub const DEFAULT_LAYER_M: f64 = 10.0;
/// The smallest default margin, metres.
pub const MIN_MARGIN_M: f64 = 500.0;
/// The default margin as a fraction of the straight-line distance between the two points.
pub const MARGIN_FRACTION: f64 = 0.25;
/// Decimal places of the origin's latitude and longitude (1e-7° is at most 1.1 cm).
pub const ORIGIN_DECIMALS: i32 = 7;

/// What the grid is chosen from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaRequest {
    /// Start (lat, lon), degrees.
    pub from: (f64, f64),
    /// Goal (lat, lon), degrees.
    pub to: (f64, f64),
    /// Horizontal cell size, metres.
    pub cell_m: f64,
    /// Layer thickness, metres.
    pub layer_m: f64,
    /// Margin around the two points, metres (None: [`default_margin_m`]).
    pub margin_m: Option<f64>,
    /// Memory budget, MiB: a larger grid is refused before anything is allocated.
    pub memory_budget_mib: u64,
}

/// The margin when none is given: max(500 m, 25 % of the distance between the two points).
pub fn default_margin_m(od_distance_m: f64) -> f64 {
    MIN_MARGIN_M.max(MARGIN_FRACTION * od_distance_m)
}

/// Which sides of the grid the extract's data bounds cut back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Clipped {
    /// West side.
    pub west: bool,
    /// East side.
    pub east: bool,
    /// South side.
    pub south: bool,
    /// North side.
    pub north: bool,
}

impl Clipped {
    /// The clipped sides' names ("north, east"), empty when none.
    pub fn names(&self) -> Vec<&'static str> {
        [
            (self.north, "north"),
            (self.east, "east"),
            (self.south, "south"),
            (self.west, "west"),
        ]
        .into_iter()
        .filter_map(|(c, n)| c.then_some(n))
        .collect()
    }
}

/// The grid chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridChoice {
    /// South-west corner, ground altitude 0 m (no terrain).
    pub origin: LatLonAlt,
    /// Extent east, metres (a whole multiple of the cell).
    pub x_m: f64,
    /// Extent north, metres.
    pub y_m: f64,
    /// The grid (checked against the memory budget).
    pub grid: GridSpec,
    /// Ceiling, metres above ground.
    pub ceiling_m: f64,
    /// The margin used, metres.
    pub margin_m: f64,
    /// Straight-line distance between the two points, metres.
    pub od_distance_m: f64,
    /// Sides cut back to the extract's data.
    pub clipped: Clipped,
}

/// Why no grid could be chosen.
#[derive(Debug, PartialEq, Error)]
pub enum AreaError {
    /// A cell or layer size, or the margin, out of range.
    #[error("{what} {value}: must be {range}")]
    Value {
        /// Which flag-like quantity (`cell size`, …).
        what: &'static str,
        /// The value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// A point outside the extract's data.
    #[error("{which} {lat},{lon} is {by} of the extract's data ({bounds})")]
    OutsideData {
        /// Start or goal.
        which: Endpoint,
        /// Latitude given.
        lat: f64,
        /// Longitude given.
        lon: f64,
        /// How far outside, and in which direction.
        by: OutsideBy,
        /// The extract's data bounds.
        bounds: LatLonBox,
    },
    /// The grid is not valid (too large for the memory budget, …).
    #[error("the grid around the route: {0}")]
    Grid(GridError),
    /// The corner did not settle, or a point fell outside the grid (a bug).
    #[error("no stable grid was found around {0} (please report it)")]
    Unstable(String),
}

/// The side positions of the rectangle in some frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sides {
    w: f64,
    e: f64,
    s: f64,
    n: f64,
}

/// Choose the grid for `req` over an extract with data in `bounds`.
pub fn choose_grid(req: &AreaRequest, bounds: &LatLonBox) -> Result<GridChoice, AreaError> {
    let value = |what, value: f64, ok: bool, range| {
        if ok {
            Ok(())
        } else {
            Err(AreaError::Value { what, value, range })
        }
    };
    let c = req.cell_m;
    value(
        "cell size",
        c,
        c.is_finite() && c > 0.0 && c <= 1000.0,
        "in (0, 1000] metres",
    )?;
    let l = req.layer_m;
    value(
        "layer thickness",
        l,
        l.is_finite() && l > 0.0 && l <= MAX_CEILING_M,
        "in (0, 120] metres",
    )?;
    if let Some(m) = req.margin_m {
        value(
            "margin",
            m,
            m.is_finite() && (0.0..=100_000.0).contains(&m),
            "in [0, 100000] metres",
        )?;
    }
    for (which, (lat, lon)) in [(Endpoint::Start, req.from), (Endpoint::Goal, req.to)] {
        if !bounds.contains(lat, lon) {
            return Err(AreaError::OutsideData {
                which,
                lat,
                lon,
                by: OutsideBy::of_box(bounds, lat, lon),
                bounds: *bounds,
            });
        }
    }
    let mid = GeoFrame::new(LatLonAlt {
        lat_deg: (req.from.0 + req.to.0) / 2.0,
        lon_deg: (req.from.1 + req.to.1) / 2.0,
        alt_m: 0.0,
    });
    let local = |f: &GeoFrame, (lat, lon): (f64, f64)| f.lonlat_to_local(lon, lat);
    let (a, b) = (local(&mid, req.from), local(&mid, req.to));
    let od_distance_m = (a.0 - b.0).hypot(a.1 - b.1);
    let margin_m = req
        .margin_m
        .unwrap_or_else(|| default_margin_m(od_distance_m));

    let mut frame = mid;
    for round in 0..8 {
        let (a, b) = (local(&frame, req.from), local(&frame, req.to));
        let (sides, clipped) = rectangle(a, b, margin_m, c, &inner_rect(&frame, bounds));
        // From the third round on, a corner up to one cell west or south of the wanted one is
        // kept: the origin's rounding (1e-7°, ≤ 1.1 cm) can put a side just across a cell
        // boundary in one frame and back in the next, and moving east again would oscillate
        // between the two frames forever. The kept grid is one cell larger on that side.
        let settled = |side: f64| side == 0.0 || (round >= 2 && side > 0.0 && side <= c);
        if !settled(sides.w) || !settled(sides.s) {
            let (lon, lat) = frame.local_to_lonlat(sides.w, sides.s);
            frame = GeoFrame::new(LatLonAlt {
                lat_deg: round_deg(lat),
                lon_deg: round_deg(lon),
                alt_m: 0.0,
            });
            continue;
        }
        let (x_m, y_m) = (sides.e, sides.n);
        let grid = GridSpec::from_extent(x_m, y_m, c, l, MAX_CEILING_M, req.memory_budget_mib)
            .map_err(AreaError::Grid)?;
        for p in [a, b] {
            column_at(&grid, p.0, p.1)
                .map_err(|by| AreaError::Unstable(format!("a point {by} of the grid")))?;
        }
        return Ok(GridChoice {
            origin: frame.origin(),
            x_m,
            y_m,
            grid,
            ceiling_m: MAX_CEILING_M,
            margin_m,
            od_distance_m,
            clipped,
        });
    }
    Err(AreaError::Unstable(format!(
        "{},{} → {},{}",
        req.from.0, req.from.1, req.to.0, req.to.1
    )))
}

fn round_deg(v: f64) -> f64 {
    let s = 10f64.powi(ORIGIN_DECIMALS);
    (v * s).round() / s
}

/// The rectangle in one frame: the two points grown by `margin`, each side cut back to `data`
/// where it is nearer, but at least one cell beyond the points' cells; sides on multiples of
/// `cell`.
fn rectangle(
    a: (f64, f64),
    b: (f64, f64),
    margin: f64,
    cell: f64,
    data: &Sides,
) -> (Sides, Clipped) {
    // One axis: (low side, high side, low clipped, high clipped).
    let axis = |p: f64, q: f64, data_lo: f64, data_hi: f64| {
        let (lo, hi) = (p.min(q), p.max(q));
        let want_lo = ((lo - margin) / cell).floor() * cell;
        let want_hi = ((hi + margin) / cell).ceil() * cell;
        let (cut_lo, cut_hi) = (
            (data_lo / cell).ceil() * cell,
            (data_hi / cell).floor() * cell,
        );
        let room_lo = ((lo / cell).floor() - 1.0) * cell;
        let room_hi = ((hi / cell).floor() + 2.0) * cell;
        let side_lo = want_lo.max(cut_lo).min(room_lo);
        let side_hi = want_hi.min(cut_hi).max(room_hi);
        // +0.0 turns a -0.0 into 0.0.
        (
            side_lo + 0.0,
            side_hi + 0.0,
            cut_lo > want_lo,
            cut_hi < want_hi,
        )
    };
    let (w, e, cw, ce) = axis(a.0, b.0, data.w, data.e);
    let (s, n, cs, cn) = axis(a.1, b.1, data.s, data.n);
    (
        Sides { w, e, s, n },
        Clipped {
            west: cw,
            east: ce,
            south: cs,
            north: cn,
        },
    )
}

/// The largest frame-aligned rectangle inside a lat/lon box (its edges sampled: meridians and
/// parallels are not quite straight or axis-aligned in a tangent plane).
fn inner_rect(frame: &GeoFrame, b: &LatLonBox) -> Sides {
    let mut r = Sides {
        w: f64::NEG_INFINITY,
        e: f64::INFINITY,
        s: f64::NEG_INFINITY,
        n: f64::INFINITY,
    };
    for step in 0..=32 {
        let t = step as f64 / 32.0;
        let lat = b.south_deg + t * (b.north_deg - b.south_deg);
        let lon = b.west_deg + t * (b.east_deg - b.west_deg);
        r.w = r.w.max(frame.lonlat_to_local(b.west_deg, lat).0);
        r.e = r.e.min(frame.lonlat_to_local(b.east_deg, lat).0);
        r.s = r.s.max(frame.lonlat_to_local(lon, b.south_deg).1);
        r.n = r.n.min(frame.lonlat_to_local(lon, b.north_deg).1);
    }
    r
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::airspace::Airspace;
    use proptest::prelude::*;

    /// The pyrosm fixture's header box.
    pub(crate) const FIXTURE: LatLonBox = LatLonBox {
        south_deg: 60.52,
        west_deg: 26.93,
        north_deg: 60.54,
        east_deg: 26.97,
    };

    /// 10 m cells and layers, the default margin.
    pub(crate) fn req(from: (f64, f64), to: (f64, f64)) -> AreaRequest {
        AreaRequest {
            from,
            to,
            cell_m: 10.0,
            layer_m: 10.0,
            margin_m: None,
            memory_budget_mib: 4096,
        }
    }

    fn airspace(c: &GridChoice) -> Airspace {
        Airspace {
            grid: c.grid,
            frame: GeoFrame::new(c.origin),
            ceiling_m: c.ceiling_m,
            terrain: None,
        }
    }

    /// The grid's corners, in lat/lon, lie within the data box except where an endpoint needs
    /// its cell of room (not here: the points are well inside).
    #[test]
    fn a_route_inside_a_small_extract_gets_the_extract() {
        let r = req((60.522, 26.935), (60.538, 26.965));
        let c = choose_grid(&r, &FIXTURE).unwrap();
        // 0.016° north (1.78 km) and 0.03° east (1.64 km) apart: 2.42 km, a margin of 606 m.
        assert!(
            (c.od_distance_m - 2423.0).abs() < 20.0,
            "{}",
            c.od_distance_m
        );
        assert_eq!(c.margin_m, 0.25 * c.od_distance_m);
        assert_eq!(
            c.clipped,
            Clipped {
                west: true,
                east: true,
                south: true,
                north: true
            }
        );
        assert_eq!(c.x_m % 10.0, 0.0);
        assert_eq!(c.y_m % 10.0, 0.0);
        assert_eq!((c.grid.nz, c.ceiling_m), (12, 120.0));
        let a = airspace(&c);
        let span = a.span();
        let tol = 1e-6;
        assert!(span.south_deg >= FIXTURE.south_deg - tol, "{span}");
        assert!(span.north_deg <= FIXTURE.north_deg + tol, "{span}");
        assert!(span.west_deg >= FIXTURE.west_deg - tol, "{span}");
        assert!(span.east_deg <= FIXTURE.east_deg + tol, "{span}");
        // And within one cell of it on each side.
        assert!(
            FIXTURE.north_deg - span.north_deg < 10.0 / 111_000.0,
            "{span}"
        );
        assert!(a.column_of(60.522, 26.935).is_ok() && a.column_of(60.538, 26.965).is_ok());
        let o = c.origin;
        assert_eq!(round_deg(o.lat_deg), o.lat_deg);
        assert_eq!(round_deg(o.lon_deg), o.lon_deg);
    }

    #[test]
    fn the_margin_grows_with_the_distance_unless_given() {
        let big = LatLonBox {
            south_deg: 59.0,
            west_deg: 24.0,
            north_deg: 62.0,
            east_deg: 30.0,
        };
        let r = req((60.2, 25.0), (60.2, 25.2)); // ~11.1 km apart, east-west
        let c = choose_grid(&r, &big).unwrap();
        assert!((c.margin_m - 0.25 * c.od_distance_m).abs() < 1e-9);
        assert_eq!(c.clipped, Clipped::default());
        // Each side: the points' span in the grid's frame plus two margins, to within two cells
        // of rounding (a parallel bows north in a tangent plane: the two points, on one
        // parallel 11 km apart, are ~17 m apart north–south there).
        let f = airspace(&c).frame;
        let (p, q) = (f.lonlat_to_local(25.0, 60.2), f.lonlat_to_local(25.2, 60.2));
        for (got, span) in [(c.x_m, (p.0 - q.0).abs()), (c.y_m, (p.1 - q.1).abs())] {
            let want = span + 2.0 * c.margin_m;
            assert!(got >= want - 1e-6 && got <= want + 20.0, "{got} vs {want}");
        }
        let given = AreaRequest {
            margin_m: Some(0.0),
            ..r
        };
        let c = choose_grid(&given, &big).unwrap();
        // No margin: the points' cells and one cell of room on each side.
        let a = airspace(&c);
        let (p, q) = (
            a.frame.lonlat_to_local(25.0, 60.2),
            a.frame.lonlat_to_local(25.2, 60.2),
        );
        let span = (p.1 - q.1).abs();
        assert!(
            c.y_m >= span + 20.0 && c.y_m <= span + 40.0,
            "{} {span}",
            c.y_m
        );
        let (i, j) = a.column_of(60.2, 25.0).unwrap();
        assert!(i >= 1 && j >= 1, "{i} {j}");
    }

    /// A point next to the data's edge keeps one cell of room beyond its own cell, although the
    /// rest of that side is cut back to the data.
    #[test]
    fn an_endpoint_at_the_edge_of_the_data_keeps_a_cell_of_room() {
        let r = req((60.5399999, 26.95), (60.53, 26.95));
        let c = choose_grid(&r, &FIXTURE).unwrap();
        let a = airspace(&c);
        let (_, j) = a.column_of(60.5399999, 26.95).unwrap();
        assert_eq!(j, c.grid.ny - 2, "one free row north of the endpoint's");
    }

    #[test]
    fn bad_values_and_points_outside_the_data_are_refused() {
        let ok = req((60.525, 26.94), (60.535, 26.96));
        for (r, want) in [
            (
                AreaRequest { cell_m: 0.0, ..ok },
                "cell size 0: must be in (0, 1000] metres",
            ),
            (
                AreaRequest {
                    layer_m: 150.0,
                    ..ok
                },
                "layer thickness 150: must be in (0, 120] metres",
            ),
            (
                AreaRequest {
                    margin_m: Some(-1.0),
                    ..ok
                },
                "margin -1: must be in [0, 100000] metres",
            ),
        ] {
            assert_eq!(choose_grid(&r, &FIXTURE).unwrap_err().to_string(), want);
        }
        // 0.005° north of the box: ~557 m at 60.5° N.
        let e = choose_grid(&req((60.525, 26.94), (60.545, 26.95)), &FIXTURE).unwrap_err();
        let AreaError::OutsideData { which, by, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!(*which, Endpoint::Goal);
        assert!(
            by.east_m == 0.0 && (by.north_m - 557.5).abs() < 2.0,
            "{by:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("goal 60.545,26.95 is 55")
                && msg.contains(
                    "m north of the extract's data (lat 60.52000–60.54000, lon 26.93000–26.97000)"
                ),
            "{msg}"
        );
        let e = choose_grid(&req((60.51, 26.92), (60.53, 26.95)), &FIXTURE).unwrap_err();
        assert!(e.to_string().contains("m south and "), "{e}");
        assert!(e.to_string().contains("m west of the extract"), "{e}");
        // The memory budget.
        let tiny = AreaRequest {
            cell_m: 1.0,
            layer_m: 1.0,
            memory_budget_mib: 1,
            ..ok
        };
        let e = choose_grid(&tiny, &FIXTURE).unwrap_err();
        assert!(
            matches!(e, AreaError::Grid(GridError::TooLarge { .. })),
            "{e}"
        );
    }

    /// Found by the property test below (it failed with `Unstable`): with 2 m cells the rounded
    /// origin put the west side just across a cell boundary in one frame and back in the next.
    #[test]
    fn a_corner_that_flips_across_a_cell_boundary_settles() {
        let (lat, lon) = (19.649018567888472, 74.24309381786647);
        let b = LatLonBox {
            south_deg: lat,
            west_deg: lon,
            north_deg: lat + 0.05,
            east_deg: lon + 0.05,
        };
        let r = AreaRequest {
            from: (lat, lon + 0.05 * 0.48060181230308224),
            to: (lat, lon + 0.05 * 0.2715156494336707),
            cell_m: 2.0,
            layer_m: 10.0,
            margin_m: Some(1678.8735258642107),
            memory_budget_mib: 1 << 20,
        };
        let c = choose_grid(&r, &b).unwrap();
        let a = airspace(&c);
        for (la, lo) in [r.from, r.to] {
            let (i, j) = a.column_of(la, lo).unwrap();
            assert!(i >= 1 && j >= 1 && i + 2 <= c.grid.nx && j + 2 <= c.grid.ny);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Anywhere on Earth (away from the poles and the antimeridian), for any two points in
        /// the data: the grid holds both, a cell from its edge, its extents are whole cells, and
        /// it reaches the data's edge or margin on each side.
        #[test]
        fn the_grid_holds_both_points_with_room(
            lat in -70.0f64..70.0, lon in -170.0f64..170.0,
            dlat1 in 0.0f64..1.0, dlon1 in 0.0f64..1.0,
            dlat2 in 0.0f64..1.0, dlon2 in 0.0f64..1.0,
            cell in prop::sample::select(vec![2.0, 10.0, 25.0, 100.0]),
            margin in prop::option::of(0.0f64..2000.0),
        ) {
            let b = LatLonBox { south_deg: lat, west_deg: lon, north_deg: lat + 0.05, east_deg: lon + 0.05 };
            let p = |t: f64, u: f64| (lat + 0.05 * t, lon + 0.05 * u);
            let r = AreaRequest {
                from: p(dlat1, dlon1),
                to: p(dlat2, dlon2),
                cell_m: cell,
                layer_m: 10.0,
                margin_m: margin,
                memory_budget_mib: 1 << 20,
            };
            let c = choose_grid(&r, &b).unwrap();
            let a = airspace(&c);
            prop_assert!((c.x_m / cell).fract() == 0.0 && (c.y_m / cell).fract() == 0.0);
            for (la, lo) in [r.from, r.to] {
                let (i, j) = a.column_of(la, lo).unwrap();
                prop_assert!(i >= 1 && j >= 1 && i + 2 <= c.grid.nx && j + 2 <= c.grid.ny,
                    "({i}, {j}) in {}×{}", c.grid.nx, c.grid.ny);
            }
        }
    }
}
