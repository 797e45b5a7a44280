//! The one safety checker every mission passes before it leaves the program (writers, uploader,
//! `riskroute check`).
//!
//! Items are numbered from 1 in messages, like QGC's `doJumpId` and the `.waypoints` sequence
//! number (where line 0 is home): `item 5 (NAV_WAYPOINT): …`.
//!
//! What is checked:
//! - **Structure**: NAV_TAKEOFF first; then NAV_WAYPOINT / DO_CHANGE_SPEED; NAV_LAND or
//!   NAV_RETURN_TO_LAUNCH last; at least one NAV_WAYPOINT; positional items in `mission.frame`,
//!   the others in MAV_FRAME_MISSION (2); finite numbers, latitude in [-90, 90], longitude in
//!   [-180, 180]; params finite or NaN ("unset"); a ceiling in (0, 120] m.
//! - **Ceiling**: without context, relative/terrain altitudes ≤ ceiling and AMSL altitude − home
//!   altitude ≤ ceiling. With context (the airspace's terrain), the height above the lowest ground
//!   of each item's column and along every leg (the straight line in AMSL for the relative and AMSL
//!   frames, against the lowest ground of every column the leg's projection meets) ≤ ceiling, and
//!   no leg below the highest ground of a column it crosses.
//! - **Geofence**: at least one inclusion polygon; every positional item inside every inclusion
//!   polygon (boundary counts as inside) and outside every exclusion polygon's interior; no leg
//!   entering an exclusion polygon's interior (lat/lon treated as planar, exact enough for a
//!   city-sized grid).
//! - **Obstacles** (with the risk map's obstacle mask): no leg touches an obstacle voxel's closed
//!   box ([`Touch::Closed`](crate::waypoints::Touch::Closed), edges and corners included: a leg
//!   passing exactly over a blocked voxel's edge or corner has zero clearance, and PX4 SITL was
//!   seen flying 0.1 m inside one, issue 11). Missions planned with `--moves safe` (the default)
//!   pass; a diagonal past an obstacle's corner, which `--moves eq21` allows, is refused.
//!
//! Legs: the climb at the takeoff position from home ground to the takeoff altitude, then straight
//! lines between consecutive positional items; the NAV_LAND leg flies at the previous altitude to
//! the landing point and descends there. RTL's return leg is flown at the autopilot's RTL altitude,
//! which the mission does not carry, so it is not checked here.

use crate::airspace::Airspace;
use crate::geo::LatLonAlt;
use crate::grid::MAX_CEILING_M;
use crate::mission::clearance::{segment_height_extremes_agl, segment_obstacles};
use crate::mission::{cmd, AltFrame, Mission, MissionItem, MAV_FRAME_MISSION};
use crate::waypoints::{SegPoint, Vertical};
use geo::algorithm::coordinate_position::CoordPos;
use geo::algorithm::dimensions::Dimensions;
use geo::{Contains, Intersects, Line, LineString, Point, Polygon, Relate};

/// What the checker may know beyond the mission itself.
#[derive(Debug, Clone, Copy)]
pub struct CheckContext<'a> {
    /// The airspace (grid, frame, terrain, ceiling).
    pub airspace: &'a Airspace,
    /// The risk map's obstacle mask (`RiskMap::obstacle`), if known.
    pub obstacles: Option<&'a [bool]>,
}

/// The kind of a violation.
#[derive(Debug, Clone, PartialEq)]
pub enum ViolationKind {
    /// Item order or count.
    Structure,
    /// Wrong MAV_FRAME for the item.
    Frame,
    /// A non-finite or out-of-range number.
    BadNumber,
    /// Height above ground over the ceiling, by `excess_m`.
    Ceiling {
        /// Metres over the ceiling.
        excess_m: f64,
    },
    /// A leg goes below the ground.
    BelowGround,
    /// A position outside the grid (with context).
    OutsideGrid,
    /// A position outside the inclusion fence.
    OutsideFence,
    /// A position or leg inside an exclusion polygon.
    InExclusion {
        /// Index of the polygon in `mission.fence`.
        polygon: usize,
    },
    /// A leg touching an obstacle voxel (its closed box: edges and corners count).
    Obstacle,
    /// A malformed fence.
    Fence,
}

/// One failed check.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// 1-based item number, None for mission-wide problems.
    pub item: Option<usize>,
    /// The item's command.
    pub command: Option<u16>,
    /// What kind of problem.
    pub kind: ViolationKind,
    /// Human-readable detail (without the item prefix).
    pub message: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.item, self.command) {
            (Some(n), Some(c)) => write!(f, "item {n} ({}): {}", cmd::name(c), self.message),
            (Some(n), None) => write!(f, "item {n}: {}", self.message),
            _ => write!(f, "mission: {}", self.message),
        }
    }
}

/// A list of violations, displayed one per line.
#[derive(Debug, Clone, PartialEq)]
pub struct Violations(pub Vec<Violation>);

impl std::fmt::Display for Violations {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (n, v) in self.0.iter().enumerate() {
            if n > 0 {
                writeln!(f)?;
            }
            write!(f, "{v}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Violations {}

struct Out(Vec<Violation>);

impl Out {
    fn item(&mut self, idx: usize, it: &MissionItem, kind: ViolationKind, message: String) {
        self.0.push(Violation {
            item: Some(idx + 1),
            command: Some(it.command),
            kind,
            message,
        });
    }
    fn mission(&mut self, kind: ViolationKind, message: String) {
        self.0.push(Violation {
            item: None,
            command: None,
            kind,
            message,
        });
    }
}

fn fmt_m(x: f64) -> String {
    format!("{x:.1}")
}

/// Check a mission; `Ok(())` or every violation found.
pub fn check_mission(m: &Mission, ctx: Option<&CheckContext>) -> Result<(), Vec<Violation>> {
    let mut out = Out(Vec::new());
    let numbers_ok = check_structure(m, &mut out);
    check_fence_shape(m, &mut out);
    if numbers_ok {
        check_ceiling_plain(m, &mut out);
        check_fence(m, &mut out);
        if let Some(ctx) = ctx {
            check_with_context(m, ctx, &mut out);
        }
    }
    if out.0.is_empty() {
        Ok(())
    } else {
        Err(out.0)
    }
}

/// Returns false when numbers are so broken that geometric checks make no sense.
fn check_structure(m: &Mission, out: &mut Out) -> bool {
    let mut numbers_ok = true;
    if !(m.ceiling_m.is_finite() && m.ceiling_m > 0.0 && m.ceiling_m <= MAX_CEILING_M) {
        out.mission(
            ViolationKind::BadNumber,
            format!("ceiling {} m is not in (0, {MAX_CEILING_M}] m", m.ceiling_m),
        );
        numbers_ok = false;
    }
    let h = m.home;
    if !(h.lat_deg.is_finite()
        && h.lon_deg.is_finite()
        && h.alt_m.is_finite()
        && h.lat_deg.abs() <= 90.0
        && h.lon_deg.abs() <= 180.0)
    {
        out.mission(
            ViolationKind::BadNumber,
            format!("home position {h:?} is not a valid WGS84 position"),
        );
        numbers_ok = false;
    }
    // 0 means "not known" (a mission downloaded from a vehicle without DO_CHANGE_SPEED); the
    // cruise speed only informs ground-station time estimates, it is not flown.
    if !(m.cruise_speed_mps.is_finite() && m.cruise_speed_mps >= 0.0) {
        out.mission(
            ViolationKind::BadNumber,
            format!(
                "cruise speed {} m/s is not a finite number ≥ 0",
                m.cruise_speed_mps
            ),
        );
    }
    let n = m.items.len();
    if n == 0 {
        out.mission(ViolationKind::Structure, "the mission has no items".into());
        return numbers_ok;
    }
    if !m.items.iter().any(|i| i.command == cmd::NAV_WAYPOINT) {
        out.mission(
            ViolationKind::Structure,
            "the mission has no NAV_WAYPOINT".into(),
        );
    }
    for (idx, it) in m.items.iter().enumerate() {
        let role_ok = if idx == 0 {
            it.command == cmd::NAV_TAKEOFF
        } else if idx == n - 1 {
            matches!(it.command, cmd::NAV_LAND | cmd::NAV_RETURN_TO_LAUNCH)
        } else {
            matches!(it.command, cmd::NAV_WAYPOINT | cmd::DO_CHANGE_SPEED)
        };
        if !role_ok {
            let want = if idx == 0 {
                "NAV_TAKEOFF must be the first item"
            } else if idx == n - 1 {
                "the last item must be NAV_LAND or NAV_RETURN_TO_LAUNCH"
            } else {
                "only NAV_WAYPOINT and DO_CHANGE_SPEED may come between takeoff and the end"
            };
            out.item(
                idx,
                it,
                ViolationKind::Structure,
                format!("out of place: {want}"),
            );
        }
        let want_frame = if it.has_position() {
            m.frame.mav_frame()
        } else {
            MAV_FRAME_MISSION
        };
        if it.frame != want_frame {
            out.item(
                idx,
                it,
                ViolationKind::Frame,
                format!(
                    "frame {} but the mission's {} frame needs {want_frame}",
                    it.frame,
                    m.frame.name()
                ),
            );
        }
        if it.params.iter().any(|p| p.is_infinite()) {
            out.item(
                idx,
                it,
                ViolationKind::BadNumber,
                format!("params {:?} contain an infinite value", it.params),
            );
        }
        if it.has_position() {
            if !(it.lat_deg.is_finite() && it.lon_deg.is_finite() && it.alt_m.is_finite()) {
                out.item(
                    idx,
                    it,
                    ViolationKind::BadNumber,
                    format!(
                        "position ({}, {}, {}) is not finite",
                        it.lat_deg, it.lon_deg, it.alt_m
                    ),
                );
                numbers_ok = false;
            } else if it.lat_deg.abs() > 90.0 || it.lon_deg.abs() > 180.0 {
                out.item(
                    idx,
                    it,
                    ViolationKind::BadNumber,
                    format!(
                        "latitude {} / longitude {} out of range",
                        it.lat_deg, it.lon_deg
                    ),
                );
                numbers_ok = false;
            }
        }
        if it.command == cmd::DO_CHANGE_SPEED && !(it.params[1].is_finite() && it.params[1] > 0.0) {
            out.item(
                idx,
                it,
                ViolationKind::BadNumber,
                format!("speed {} m/s is not a positive number", it.params[1]),
            );
        }
    }
    numbers_ok
}

fn check_fence_shape(m: &Mission, out: &mut Out) {
    if !m.fence.iter().any(|p| p.inclusion) {
        out.mission(
            ViolationKind::Fence,
            "no inclusion fence (the grid boundary) in the geofence".into(),
        );
    }
    for (n, p) in m.fence.iter().enumerate() {
        if p.vertices.len() < 3 {
            out.mission(
                ViolationKind::Fence,
                format!(
                    "fence polygon {n} has {} vertices, needs at least 3",
                    p.vertices.len()
                ),
            );
        }
        if p.vertices.iter().any(|&(la, lo)| {
            !(la.is_finite() && lo.is_finite() && la.abs() <= 90.0 && lo.abs() <= 180.0)
        }) {
            out.mission(
                ViolationKind::Fence,
                format!("fence polygon {n} has a vertex that is not a valid lat/lon"),
            );
        }
    }
}

fn check_ceiling_plain(m: &Mission, out: &mut Out) {
    for (idx, it) in m.items.iter().enumerate().filter(|(_, i)| i.has_position()) {
        let h = match m.frame {
            AltFrame::Relative | AltFrame::Terrain => it.alt_m,
            AltFrame::Amsl => it.alt_m - m.home.alt_m,
        };
        if h > m.ceiling_m {
            let what = match m.frame {
                AltFrame::Relative => "above home",
                AltFrame::Terrain => "above ground",
                AltFrame::Amsl => "above home (AMSL minus home altitude)",
            };
            out.item(
                idx,
                it,
                ViolationKind::Ceiling {
                    excess_m: h - m.ceiling_m,
                },
                format!(
                    "altitude {} m {what} exceeds the {} m ceiling by {} m",
                    fmt_m(h),
                    m.ceiling_m,
                    fmt_m(h - m.ceiling_m)
                ),
            );
        }
    }
}

/// Polygons in planar (x = lon, y = lat) coordinates.
fn fence_polys(m: &Mission) -> Vec<(usize, bool, Polygon<f64>)> {
    m.fence
        .iter()
        .enumerate()
        .filter(|(_, p)| p.vertices.len() >= 3)
        .map(|(n, p)| {
            (
                n,
                p.inclusion,
                Polygon::new(
                    LineString::from(
                        p.vertices
                            .iter()
                            .map(|&(la, lo)| (lo, la))
                            .collect::<Vec<_>>(),
                    ),
                    vec![],
                ),
            )
        })
        .collect()
}

fn enters_interior(poly: &Polygon<f64>, a: (f64, f64), b: (f64, f64)) -> bool {
    if a == b {
        return poly.contains(&Point::new(a.0, a.1));
    }
    let line = Line::new(a, b);
    poly.relate(&line).get(CoordPos::Inside, CoordPos::Inside) != Dimensions::Empty
}

fn check_fence(m: &Mission, out: &mut Out) {
    let polys = fence_polys(m);
    let mut prev: Option<(f64, f64)> = None;
    for (idx, it) in m.items.iter().enumerate().filter(|(_, i)| i.has_position()) {
        let p = (it.lon_deg, it.lat_deg);
        for (n, inclusion, poly) in &polys {
            if *inclusion {
                if !poly.intersects(&Point::new(p.0, p.1)) {
                    out.item(
                        idx,
                        it,
                        ViolationKind::OutsideFence,
                        format!(
                            "position ({:.7}, {:.7}) is outside inclusion fence polygon {n}",
                            it.lat_deg, it.lon_deg
                        ),
                    );
                }
            } else if poly.contains(&Point::new(p.0, p.1)) {
                out.item(
                    idx,
                    it,
                    ViolationKind::InExclusion { polygon: *n },
                    format!(
                        "position ({:.7}, {:.7}) is inside exclusion fence polygon {n}",
                        it.lat_deg, it.lon_deg
                    ),
                );
            } else if let Some(q) = prev {
                if enters_interior(poly, q, p) {
                    out.item(
                        idx,
                        it,
                        ViolationKind::InExclusion { polygon: *n },
                        format!("the leg to this item crosses exclusion fence polygon {n}"),
                    );
                }
            }
        }
        prev = Some(p);
    }
}

fn check_with_context(m: &Mission, ctx: &CheckContext, out: &mut Out) {
    let air = ctx.airspace;
    let g = &air.grid;
    let (vertical, frame) = match m.frame {
        AltFrame::Terrain => (Vertical::AboveGround, AltFrame::Terrain),
        f => (Vertical::Amsl, f),
    };
    let column_of = |e: f64, n: f64| -> Option<(usize, usize)> {
        let (u, v) = ((e / g.l_xy_m).floor(), (n / g.l_xy_m).floor());
        (u >= 0.0 && v >= 0.0 && (u as usize) < g.nx && (v as usize) < g.ny)
            .then_some((u as usize, v as usize))
    };
    let z_of = |alt: f64| match frame {
        AltFrame::Relative => m.home.alt_m + alt,
        AltFrame::Amsl | AltFrame::Terrain => alt,
    };
    let mut prev: Option<SegPoint> = None;
    for (idx, it) in m.items.iter().enumerate().filter(|(_, i)| i.has_position()) {
        let (e, n) = air.frame.lonlat_to_local(it.lon_deg, it.lat_deg);
        let Some((i, j)) = column_of(e, n) else {
            out.item(
                idx,
                it,
                ViolationKind::OutsideGrid,
                format!(
                    "position ({:.7}, {:.7}) is outside the airspace grid",
                    it.lat_deg, it.lon_deg
                ),
            );
            prev = None;
            continue;
        };
        let here = SegPoint {
            east_m: e,
            north_m: n,
            z_m: z_of(it.alt_m),
        };
        // The item itself: height above the column's lowest ground.
        let h_item = match vertical {
            Vertical::AboveGround => here.z_m,
            Vertical::Amsl => here.z_m - air.ground_min_amsl(i, j),
        };
        if h_item > m.ceiling_m.min(air.ceiling_m) + 1e-9 {
            let c = m.ceiling_m.min(air.ceiling_m);
            out.item(
                idx,
                it,
                ViolationKind::Ceiling {
                    excess_m: h_item - c,
                },
                format!(
                    "altitude {} m above ground exceeds the {} m ceiling by {} m",
                    fmt_m(h_item),
                    c,
                    fmt_m(h_item - c)
                ),
            );
        }
        // The leg that reaches this item.
        let legs: Vec<(SegPoint, SegPoint, bool)> = match (it.command, prev) {
            (cmd::NAV_TAKEOFF, _) => {
                let ground = match vertical {
                    Vertical::AboveGround => 0.0,
                    Vertical::Amsl => m.home.alt_m,
                };
                vec![(
                    SegPoint {
                        z_m: ground,
                        ..here
                    },
                    here,
                    false,
                )]
            }
            (cmd::NAV_LAND, Some(p)) => {
                let over = SegPoint { z_m: p.z_m, ..here };
                vec![(p, over, true), (over, here, false)]
            }
            (_, Some(p)) => vec![(p, here, true)],
            (_, None) => vec![],
        };
        for (a, b, clearance) in legs {
            check_leg(m, ctx, idx, it, a, b, vertical, clearance, out);
        }
        prev = Some(here);
    }
}

#[allow(clippy::too_many_arguments)]
fn check_leg(
    m: &Mission,
    ctx: &CheckContext,
    idx: usize,
    it: &MissionItem,
    a: SegPoint,
    b: SegPoint,
    vertical: Vertical,
    clearance: bool,
    out: &mut Out,
) {
    let air = ctx.airspace;
    let c = m.ceiling_m.min(air.ceiling_m);
    let (hmax, hmin) = segment_height_extremes_agl(air, a, b, vertical);
    if hmax > c + 1e-9 {
        out.item(
            idx,
            it,
            ViolationKind::Ceiling { excess_m: hmax - c },
            format!(
                "the leg to this item rises to {} m above the lowest ground beneath it, exceeding the {} m ceiling by {} m",
                fmt_m(hmax),
                c,
                fmt_m(hmax - c)
            ),
        );
    }
    if clearance && hmin < -1e-9 {
        out.item(
            idx,
            it,
            ViolationKind::BelowGround,
            format!(
                "the leg to this item goes {} m below the highest ground beneath it",
                fmt_m(-hmin)
            ),
        );
    }
    if let Some(obst) = ctx.obstacles {
        let hit = segment_obstacles(air, obst, a, b, vertical, 5);
        if !hit.is_empty() {
            let list: Vec<String> = hit.iter().map(|v| v.to_string()).collect();
            out.item(
                idx,
                it,
                ViolationKind::Obstacle,
                format!(
                    "the leg to this item touches obstacle voxel(s) {} (edges and corners count: zero clearance)",
                    list.join(", ")
                ),
            );
        }
    }
}

/// Convenience for callers holding a home position and a frame: the altitude an item needs in
/// `frame` to be `h` metres above ground `ground_amsl`.
pub fn altitude_in_frame(frame: AltFrame, home: LatLonAlt, ground_amsl: f64, h: f64) -> f64 {
    match frame {
        AltFrame::Relative => ground_amsl + h - home.alt_m,
        AltFrame::Terrain => h,
        AltFrame::Amsl => ground_amsl + h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{sample_mission, sample_setup};

    fn kinds(r: Result<(), Vec<Violation>>) -> Vec<ViolationKind> {
        r.err()
            .unwrap_or_default()
            .into_iter()
            .map(|v| v.kind)
            .collect()
    }

    fn ctx_check(m: &Mission) -> Result<(), Vec<Violation>> {
        let (air, map, _, _) = sample_setup();
        check_mission(
            m,
            Some(&CheckContext {
                airspace: &air,
                obstacles: Some(&map.obstacle),
            }),
        )
    }

    #[test]
    fn the_sample_mission_passes() {
        let m = sample_mission();
        assert_eq!(check_mission(&m, None), Ok(()));
        assert_eq!(ctx_check(&m), Ok(()));
    }

    #[test]
    fn ceiling_violation_names_item_and_excess() {
        let mut m = sample_mission();
        m.items[4].alt_m = 131.0;
        let v = check_mission(&m, None).unwrap_err();
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].to_string(), "item 5 (NAV_WAYPOINT): altitude 131.0 m above home exceeds the 120 m ceiling by 11.0 m");
        // With the airspace: measured above the ground, and the legs to and from it too.
        let v = ctx_check(&m).unwrap_err();
        assert!(v.iter().any(|x| x.to_string() == "item 5 (NAV_WAYPOINT): altitude 131.0 m above ground exceeds the 120 m ceiling by 11.0 m"), "{v:?}");
        // AMSL frame without context: AMSL minus home altitude.
        let mut m = sample_mission();
        m.frame = AltFrame::Amsl;
        for it in m.items.iter_mut().filter(|i| i.has_position()) {
            it.frame = 0;
            it.alt_m += m.home.alt_m;
        }
        assert_eq!(check_mission(&m, None), Ok(()));
        m.items[4].alt_m = m.home.alt_m + 120.5;
        assert!(matches!(
            kinds(check_mission(&m, None))[..],
            [ViolationKind::Ceiling { .. }]
        ));
    }

    #[test]
    fn structure_and_frames() {
        let mut m = sample_mission();
        m.items.swap(0, 2);
        let k = kinds(check_mission(&m, None));
        assert!(k.contains(&ViolationKind::Structure), "{k:?}");
        let mut m = sample_mission();
        m.items.pop();
        assert!(kinds(check_mission(&m, None)).contains(&ViolationKind::Structure));
        let mut m = sample_mission();
        m.items.retain(|i| i.command != cmd::NAV_WAYPOINT);
        let v = check_mission(&m, None).unwrap_err();
        assert!(v
            .iter()
            .any(|x| x.to_string() == "mission: the mission has no NAV_WAYPOINT"));
        let mut m = sample_mission();
        m.items[3].frame = 0;
        let v = check_mission(&m, None).unwrap_err();
        assert_eq!(v[0].kind, ViolationKind::Frame);
        assert_eq!(
            v[0].to_string(),
            "item 4 (NAV_WAYPOINT): frame 0 but the mission's relative frame needs 3"
        );
        let mut m = sample_mission();
        m.items[3].lat_deg = f64::NAN;
        assert!(kinds(check_mission(&m, None)).contains(&ViolationKind::BadNumber));
        let mut m = sample_mission();
        m.items[3].lat_deg = 91.0;
        assert!(kinds(check_mission(&m, None)).contains(&ViolationKind::BadNumber));
        let mut m = sample_mission();
        m.ceiling_m = 150.0;
        assert!(kinds(check_mission(&m, None)).contains(&ViolationKind::BadNumber));
    }

    #[test]
    fn geofence_violations() {
        // Waypoint outside the grid boundary.
        let mut m = sample_mission();
        m.items[4].lat_deg += 0.01;
        let k = kinds(check_mission(&m, None));
        assert!(k.contains(&ViolationKind::OutsideFence), "{k:?}");
        assert!(kinds(ctx_check(&m)).contains(&ViolationKind::OutsideGrid));
        // Waypoint inside the no-fly zone (fence polygon 1).
        let mut m = sample_mission();
        let z = &m.fence[1].vertices;
        let (la, lo) = (
            z.iter().map(|v| v.0).sum::<f64>() / 4.0,
            z.iter().map(|v| v.1).sum::<f64>() / 4.0,
        );
        m.items[4].lat_deg = la;
        m.items[4].lon_deg = lo;
        let v = check_mission(&m, None).unwrap_err();
        assert!(
            v.iter()
                .any(|x| x.kind == ViolationKind::InExclusion { polygon: 1 } && x.item == Some(5)),
            "{v:?}"
        );
        assert!(kinds(ctx_check(&m)).contains(&ViolationKind::Obstacle));
        // A leg straight through the zone: drop the waypoints that go around it.
        let mut m = sample_mission();
        m.items.drain(3..7);
        let v = check_mission(&m, None).unwrap_err();
        assert_eq!(v.len(), 1, "{v:?}");
        assert_eq!(
            v[0].to_string(),
            "item 4 (NAV_WAYPOINT): the leg to this item crosses exclusion fence polygon 1"
        );
        let v = ctx_check(&m).unwrap_err();
        assert!(
            v.iter().any(|x| x.kind == ViolationKind::Obstacle
                && x.to_string().contains("obstacle voxel(s) (3, 2, 1)")),
            "{v:?}"
        );
        // No inclusion fence at all.
        let mut m = sample_mission();
        m.fence.clear();
        assert_eq!(
            check_mission(&m, None).unwrap_err()[0].to_string(),
            "mission: no inclusion fence (the grid boundary) in the geofence"
        );
    }

    #[test]
    fn legs_into_rising_terrain_are_caught() {
        let (mut air, map, _, _) = sample_setup();
        let m = sample_mission();
        // Terrain rising 50 m inside column (1, 3), which the first leg (45 → 105 m) crosses low.
        let n = air.grid.columns();
        let mut t = crate::city::Terrain {
            centroid_amsl_m: vec![10.0; n],
            min_amsl_m: vec![10.0; n],
            max_amsl_m: vec![10.0; n],
        };
        t.max_amsl_m[3 * air.grid.nx + 1] = 80.0;
        air.terrain = Some(t);
        let v = check_mission(
            &m,
            Some(&CheckContext {
                airspace: &air,
                obstacles: Some(&map.obstacle),
            }),
        )
        .unwrap_err();
        assert!(
            v.iter()
                .any(|x| x.kind == ViolationKind::BelowGround && x.item == Some(4)),
            "{v:?}"
        );
    }

    #[test]
    fn violations_display_one_per_line() {
        let mut m = sample_mission();
        m.items[3].alt_m = 125.0;
        m.items[4].alt_m = 126.0;
        let s = Violations(check_mission(&m, None).unwrap_err()).to_string();
        assert_eq!(s.lines().count(), 2);
        assert!(s.lines().all(|l| l.starts_with("item ")));
    }
}
