//! The safety invariants as a property test (issue 7, item 2): random synthetic cities (seeds,
//! 10–20 cell grids, building counts, no-fly zones with and without height bands, optional
//! terrain) and random origin/destination pairs go through the whole pipeline — risk map →
//! Dijkstra → [`build_mission`] → [`export::render`] — and every mission that comes out
//!
//! - passes [`check_mission`] with the airspace and the obstacle mask as context, and, checked
//!   here independently of the checker's code:
//! - has NAV_TAKEOFF first and NAV_LAND (at the goal column) or RTL last;
//! - every positional item, and every point along every leg (sampled every metre), at most the
//!   ceiling above the lowest ground of the column beneath it;
//! - every positional item inside the grid rectangle (the inclusion fence) and, within each
//!   zone's height band, outside every no-fly polygon — the legs too (sampled);
//! - no leg touching an obstacle voxel's closed box, edges and corners included
//!   ([`segment_voxels`] with [`Touch::Closed`] of the waypoints and of the items' own
//!   positions), and with line-of-sight the flown risk index within its tolerance.
//!
//! Refusals (blocked endpoint, no path, a mission over the ceiling on hilly terrain) are allowed,
//! as errors; a planner path that is not a chain of legal moves is not.

use crate::airspace::Airspace;
use crate::city::synthetic::{generate, SyntheticParams};
use crate::city::{NoFlyZone, Terrain};
use crate::export;
use crate::geo::{GeoFrame, LatLonAlt};
use crate::grid::{GridSpec, Voxel};
use crate::mission::build::{build_mission, End, MissionError, MissionOptions};
use crate::mission::check::{check_mission, CheckContext};
use crate::mission::{cmd, AltFrame, Mission};
use crate::planner::{self, Objective, PlanError, Query};
use crate::risk::build::{build_risk_map, RiskParams};
use crate::waypoints::{
    centroid_point, drop_collinear, flown_risk, flown_voxels, path_max_risk, segment_voxels,
    SegPoint, Simplify, Touch,
};
use geo::{Contains, LineString, Point, Polygon};
use proptest::prelude::*;

/// Metres of slack for round trips through WGS84 (< 1 mm by SPEC §7).
const EPS_M: f64 = 1e-3;

#[derive(Debug, Clone)]
struct Case {
    nx: usize,
    ny: usize,
    ceiling: f64,
    seed: u64,
    buildings: usize,
    amenities: usize,
    keep_free: bool,
    zones: Vec<(f64, f64, f64, f64, Option<f64>, Option<f64>)>,
    terrain: Option<(u64, f64)>,
    from: (usize, usize, usize),
    to: (usize, usize, usize),
    frame: AltFrame,
    end: End,
    simplify: u8,
    change_speed: bool,
    increase: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        (
            10usize..=20,
            10usize..=20,
            prop::sample::select(vec![90.0, 120.0]),
        ),
        (any::<u64>(), 0usize..120, 0usize..6, any::<bool>()),
        prop::collection::vec(
            (
                0.0f64..1.0,
                0.0f64..1.0,
                0.05f64..0.4,
                0.05f64..0.4,
                prop::option::of(prop::sample::select(vec![0.0, 30.0, 45.0])),
                prop::option::of(prop::sample::select(vec![60.0, 75.0, 200.0])),
            ),
            0..3,
        ),
        prop::option::of((any::<u64>(), prop::sample::select(vec![3.0, 10.0, 25.0]))),
        (any::<u64>(), any::<u64>()),
        (
            prop::sample::select(vec![AltFrame::Relative, AltFrame::Terrain, AltFrame::Amsl]),
            prop::sample::select(vec![End::Land, End::Rtl]),
            0u8..3,
            any::<bool>(),
            prop::sample::select(vec![0.0, 0.1, 0.5]),
        ),
    )
        .prop_map(
            |(
                (nx, ny, ceiling),
                (seed, buildings, amenities, keep_free),
                zones,
                terrain,
                (a, b),
                (frame, end, simplify, change_speed, increase),
            )| {
                let nz = (ceiling / 30.0) as usize;
                let vox = |r: u64| {
                    (
                        (r % nx as u64) as usize,
                        ((r / 97) % ny as u64) as usize,
                        ((r / 9973) % nz as u64) as usize,
                    )
                };
                Case {
                    nx,
                    ny,
                    ceiling,
                    seed,
                    buildings,
                    amenities,
                    keep_free,
                    zones,
                    terrain,
                    from: vox(a),
                    to: vox(b),
                    frame,
                    end,
                    simplify,
                    change_speed,
                    increase,
                }
            },
        )
}

/// A smooth-ish random terrain: a tilted plane plus per-column noise, with the column's lowest
/// and highest ground a few metres either side of its centroid.
fn terrain(g: &GridSpec, base: f64, seed: u64, relief: f64) -> Terrain {
    let mut s = seed | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (tx, ty) = (rnd() - 0.5, rnd() - 0.5);
    let n = g.columns();
    let (mut c, mut lo, mut hi) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let idx = j * g.nx + i;
            let z = base + relief * (tx * i as f64 + ty * j as f64) / 4.0 + relief * rnd();
            c[idx] = z;
            lo[idx] = z - relief * rnd() / 2.0;
            hi[idx] = z + relief * rnd() / 2.0;
        }
    }
    Terrain {
        centroid_amsl_m: c,
        min_amsl_m: lo,
        max_amsl_m: hi,
    }
}

fn column_of(air: &Airspace, lat: f64, lon: f64) -> (f64, f64, usize, usize) {
    let (x, y) = air.frame.lonlat_to_local(lon, lat);
    let g = &air.grid;
    let i = ((x / g.l_xy_m).floor().max(0.0) as usize).min(g.nx - 1);
    let j = ((y / g.l_xy_m).floor().max(0.0) as usize).min(g.ny - 1);
    (x, y, i, j)
}

/// A point of the flight: local metres, and its height as AMSL (relative/AMSL frames) or above
/// ground (terrain frame), as the vehicle flies it.
#[derive(Debug, Clone, Copy)]
struct Fp {
    x: f64,
    y: f64,
    z: f64,
}

/// The flown polyline of a mission, from home on the ground to the landing point on the ground
/// (RTL: to the last waypoint; its return leg is flown at the autopilot's RTL altitude).
fn flight(m: &Mission, air: &Airspace) -> Vec<Fp> {
    let pos: Vec<_> = m.items.iter().filter(|i| i.has_position()).collect();
    let z_of = |alt: f64| match m.frame {
        AltFrame::Relative => m.home.alt_m + alt,
        AltFrame::Amsl | AltFrame::Terrain => alt,
    };
    let ground = |lat: f64, lon: f64| {
        let (x, y, i, j) = column_of(air, lat, lon);
        let z = match m.frame {
            AltFrame::Terrain => 0.0,
            _ => air.ground_amsl(i, j),
        };
        Fp { x, y, z }
    };
    let mut pts = vec![ground(m.home.lat_deg, m.home.lon_deg)];
    for (n, it) in pos.iter().enumerate() {
        let (x, y, _, _) = column_of(air, it.lat_deg, it.lon_deg);
        if it.command == cmd::NAV_LAND {
            // At the previous altitude to the landing point, then straight down.
            let prev = pts.last().unwrap().z;
            pts.push(Fp { x, y, z: prev });
            pts.push(ground(it.lat_deg, it.lon_deg));
        } else {
            let _ = n;
            pts.push(Fp {
                x,
                y,
                z: z_of(it.alt_m),
            });
        }
    }
    pts
}

fn agl(air: &Airspace, frame: AltFrame, p: Fp, lowest: bool) -> f64 {
    let g = &air.grid;
    let i = ((p.x / g.l_xy_m).floor().max(0.0) as usize).min(g.nx - 1);
    let j = ((p.y / g.l_xy_m).floor().max(0.0) as usize).min(g.ny - 1);
    match frame {
        AltFrame::Terrain => p.z,
        _ if lowest => p.z - air.ground_min_amsl(i, j),
        _ => p.z - air.ground_amsl(i, j),
    }
}

fn verify(
    m: &Mission,
    air: &Airspace,
    zones: &[NoFlyZone],
    obstacle: &[bool],
    waypoints: &[Voxel],
    start: Voxel,
    goal: Voxel,
) -> Result<(), TestCaseError> {
    let g = air.grid;
    // Structure.
    let n = m.items.len();
    prop_assert!(n >= 3);
    prop_assert_eq!(m.items[0].command, cmd::NAV_TAKEOFF);
    prop_assert!(matches!(
        m.items[n - 1].command,
        cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH
    ));
    prop_assert!(m.ceiling_m <= 120.0 && m.ceiling_m == air.ceiling_m);
    let home = column_of(air, m.home.lat_deg, m.home.lon_deg);
    prop_assert_eq!((home.2, home.3), (start.i, start.j));
    if m.items[n - 1].command == cmd::NAV_LAND {
        let l = &m.items[n - 1];
        let c = column_of(air, l.lat_deg, l.lon_deg);
        prop_assert_eq!((c.2, c.3), (goal.i, goal.j), "landing column");
    }
    prop_assert_eq!(waypoints.first(), Some(&start));
    prop_assert_eq!(waypoints.last(), Some(&goal));
    // Items: inside the grid rectangle (the inclusion fence), under the ceiling.
    for (idx, it) in m.items.iter().enumerate().filter(|(_, i)| i.has_position()) {
        let (x, y, _, _) = column_of(air, it.lat_deg, it.lon_deg);
        prop_assert!(
            x >= -EPS_M && y >= -EPS_M && x <= g.x_m() + EPS_M && y <= g.y_m() + EPS_M,
            "item {} at ({x}, {y}) m is outside the grid",
            idx + 1
        );
    }
    // The flown polyline, sampled every metre.
    let pts = flight(m, air);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt();
        let steps = (len.ceil() as usize).max(1);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let p = Fp {
                x: a.x + t * (b.x - a.x),
                y: a.y + t * (b.y - a.y),
                z: a.z + t * (b.z - a.z),
            };
            let h_max = agl(air, m.frame, p, true);
            prop_assert!(
                h_max <= m.ceiling_m + EPS_M,
                "{h_max} m above the lowest ground at ({}, {}) m: over the {} m ceiling",
                p.x,
                p.y,
                m.ceiling_m
            );
            // No-fly zones, within their bands (height above the column-centroid ground, the
            // reference of the voxel layers and of the zones' floors and ceilings).
            let h = agl(air, m.frame, p, false);
            for z in zones {
                let inside = z.area.contains(&Point::new(p.x, p.y));
                let floor = z.floor_m.unwrap_or(f64::NEG_INFINITY);
                let ceil = z.ceiling_m.unwrap_or(f64::INFINITY);
                prop_assert!(
                    !(inside && h > floor + EPS_M && h < ceil - EPS_M),
                    "({}, {}) m at {h} m is inside no-fly zone {} [{floor}, {ceil}]",
                    p.x,
                    p.y,
                    z.name
                );
            }
        }
    }
    // No leg touching an obstacle voxel (closed boxes): the planner's waypoints, and the items'
    // own positions.
    let vertical = m.frame.vertical();
    for v in flown_voxels(air, waypoints, vertical) {
        prop_assert!(!obstacle[g.index(v)], "flown voxel {v} is an obstacle");
    }
    for w in waypoints.windows(2) {
        let (a, b) = (
            centroid_point(air, w[0], vertical),
            centroid_point(air, w[1], vertical),
        );
        for v in segment_voxels(air, a, b, vertical, Touch::Closed) {
            prop_assert!(
                !obstacle[g.index(v)],
                "leg {} → {} touches obstacle voxel {v}",
                w[0],
                w[1]
            );
        }
    }
    let wp: Vec<SegPoint> = m
        .items
        .iter()
        .filter(|i| i.command == cmd::NAV_WAYPOINT)
        .map(|it| {
            let (x, y, _, _) = column_of(air, it.lat_deg, it.lon_deg);
            let z = match m.frame {
                AltFrame::Relative => m.home.alt_m + it.alt_m,
                _ => it.alt_m,
            };
            SegPoint {
                east_m: x,
                north_m: y,
                z_m: z,
            }
        })
        .collect();
    for w in wp.windows(2) {
        for v in segment_voxels(air, w[0], w[1], vertical, Touch::Closed) {
            prop_assert!(
                !obstacle[g.index(v)],
                "leg {w:?} touches obstacle voxel {v}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]
    #[test]
    fn every_mission_out_of_the_pipeline_is_safe(c in case()) {
        let grid = GridSpec::from_extent(c.nx as f64 * 100.0, c.ny as f64 * 100.0, 100.0, 30.0, c.ceiling, 64).unwrap();
        let origin = LatLonAlt { lat_deg: 1.27, lon_deg: 103.8, alt_m: 15.0 };
        let start = Voxel::new(c.from.0, c.from.1, c.from.2);
        let goal = Voxel::new(c.to.0, c.to.1, c.to.2);
        let params = SyntheticParams {
            seed: c.seed,
            buildings: c.buildings,
            amenities: c.amenities,
            amenity_centres: 2,
            arterial_spacing_m: 400.0,
            ..SyntheticParams::default()
        };
        let keep: Vec<(usize, usize)> = if c.keep_free { vec![(start.i, start.j), (goal.i, goal.j)] } else { vec![] };
        let mut city = generate(&grid, &params, &keep);
        for (n, &(x, y, w, h, floor, ceil)) in c.zones.iter().enumerate() {
            let (x0, y0) = (x * grid.x_m(), y * grid.y_m());
            let (x1, y1) = (x0 + w * grid.x_m(), y0 + h * grid.y_m());
            // Alternate rectangles and triangles, so edges are not always on the cell lines.
            let ring = if n % 2 == 0 {
                vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
            } else {
                vec![(x0, y0), (x1, y0 + 0.3 * (y1 - y0)), (x0 + 0.2 * (x1 - x0), y1), (x0, y0)]
            };
            let (floor_m, ceiling_m) = match (floor, ceil) {
                (Some(f), Some(c)) if f >= c => (None, Some(c)),
                fc => fc,
            };
            city.no_fly.push(NoFlyZone { name: format!("zone {n}"), area: Polygon::new(LineString::from(ring), vec![]), floor_m, ceiling_m });
        }
        let air = Airspace {
            grid,
            frame: GeoFrame::new(origin),
            ceiling_m: c.ceiling,
            terrain: c.terrain.map(|(s, relief)| terrain(&grid, origin.alt_m, s, relief)),
        };
        let map = build_risk_map(&air, &city, &RiskParams::default());
        let plan = match planner::dijkstra(&grid, &map.total, &Query::new(start, goal, Objective::Vertex)) {
            Ok(p) => p,
            Err(PlanError::StartBlocked { .. } | PlanError::GoalBlocked { .. } | PlanError::NoPath { .. }) => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(format!("planner: {e}"))),
        };
        let simplify = match c.simplify {
            0 => Simplify::None,
            1 => Simplify::Collinear,
            _ => Simplify::LineOfSight { risk_tolerance: Some(path_max_risk(&map, &plan.path)), max_risk_increase: c.increase },
        };
        let opts = MissionOptions {
            frame: c.frame,
            end: c.end,
            simplify,
            change_speed: c.change_speed,
            ..MissionOptions::default()
        };
        let (m, rep) = match build_mission(&air, &map, &city.no_fly, &plan.path, &opts) {
            Ok(x) => x,
            // Allowed: a refusal (e.g. a leg over the ceiling above a dip in the terrain).
            Err(MissionError::Refused(_)) | Err(MissionError::Simplify(_)) => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(format!("build_mission on a planner path: {e}"))),
        };
        let ctx = CheckContext { airspace: &air, obstacles: Some(&map.obstacle) };
        let flown: Vec<_> = rep.waypoints.iter().map(|&v| air.voxel_position(v)).collect();
        let files = export::render(&m, Some(&ctx), Some(&flown));
        prop_assert!(files.is_ok(), "render refused a built mission: {:?}", files.err());
        prop_assert_eq!(check_mission(&m, Some(&ctx)), Ok(()));
        // What was written reads back to a mission that passes the checker without context too.
        let back = export::plan_file::read_plan(&files.unwrap().plan).unwrap();
        prop_assert!(back.same_as(&m));
        prop_assert_eq!(check_mission(&back, None), Ok(()));
        verify(&m, &air, &city.no_fly, &map.obstacle, &rep.waypoints, start, goal)?;
        if let Simplify::LineOfSight { max_risk_increase, .. } = simplify {
            // The tolerance: against the voxel path, or over terrain in the AMSL frames against
            // the collinear flight's legs (start voxel + each run's flown voxels but its first).
            let vertical = c.frame.vertical();
            let col = drop_collinear(&plan.path);
            let legs: f64 = map.cost(col[0]) + col.windows(2).map(|w| flown_risk(&air, &map, w, vertical) - map.cost(w[0])).sum::<f64>();
            let bound = (1.0 + max_risk_increase) * rep.voxel_path_risk.max(legs);
            prop_assert!(rep.flown_risk <= bound * (1.0 + 1e-12),
                "flown risk {} over (1 + {}) × max({}, {})", rep.flown_risk, max_risk_increase, rep.voxel_path_risk, legs);
            if c.terrain.is_none() || c.frame == AltFrame::Terrain {
                prop_assert!(rep.flown_risk <= (1.0 + max_risk_increase) * rep.voxel_path_risk * (1.0 + 1e-12));
            }
        }
    }
}
