//! From a voxel path to a [`Mission`] (SPEC §7): simplification, WGS84 positions, altitudes per
//! frame, geofence, and the ceiling checks. A mission that would break the ceiling is refused with
//! an error naming the item and by how much; nothing is clamped.
//!
//! Layout: NAV_TAKEOFF (at the start column, to the first waypoint's altitude) →
//! DO_CHANGE_SPEED to the cruise speed (default; SPEC §7 revised: without it PX4 flies missions at
//! its own MPC_XY_CRUISE, 5 m/s, not at the speed the risk and time model assume) → one
//! NAV_WAYPOINT per simplified point (the first is the start voxel, straight above the takeoff) →
//! NAV_LAND at the destination column on the ground, or NAV_RETURN_TO_LAUNCH. Home (not an item)
//! is the start column's centroid on the ground, AMSL.
//!
//! DO_CHANGE_SPEED is `[1, cruise, -1, 0]`: param1 speed type 1 = ground speed, param2 the speed
//! in m/s, param3 −1 = throttle unchanged. ArduCopter (`ModeAuto::do_change_speed`,
//! ArduCopter/mode_auto.cpp) sets the horizontal waypoint speed for types 0 and 1 alike (2 and 3
//! are climb and descent); PX4's navigator (`VEHICLE_CMD_DO_CHANGE_SPEED` in
//! src/modules/navigator/navigator_main.cpp) sets the cruising speed from param2 > 0 whatever the
//! type and keeps the throttle for param3 ≤ 0.
//!
//! Item limit ([`MissionOptions::max_items`], default [`DEFAULT_MAX_ITEMS`]): a mission with more
//! items than the vehicle can store is refused with the count and advice. ArduPilot stores
//! `(mission storage bytes − 4) / 15` commands, home included (`AP_Mission::num_commands_max`,
//! libraries/AP_Mission/AP_Mission.cpp; 15 = `AP_MISSION_EEPROM_COMMAND_SIZE`): the copter layout
//! of libraries/StorageManager/StorageManager.cpp gives boards with 8–15 kB of storage 4554 mission
//! bytes = 303 commands, 16 kB boards (Pixhawk-class FRAM, SITL) 9758 bytes = 650, 4 kB boards
//! 161; `BRD_SD_MISSION` (up to 64 kB on the microSD card) raises it to thousands. PX4 stores
//! `NUM_MISSIONS_SUPPORTED` items (src/modules/navigator/navigation.h): 2000 on boards with an SD
//! card, 50 on `MEMORY_CONSTRAINED_SYSTEM` boards. The default, 302 items + home, fits every
//! ArduPilot board with at least 8 kB of storage and PX4 boards with an SD card.
//!
//! Fence: the grid boundary as the inclusion polygon; every no-fly zone that blocks the whole
//! height of the airspace (no floor, or floor ≤ 0; no ceiling, or ceiling ≥ the airspace ceiling)
//! as an exclusion polygon. **Decision:** a zone with a height band is not written to the fence —
//! autopilot polygon fences are 2D, so an exclusion would forbid the legal airspace under or over
//! the band; such zones are enforced by the obstacle voxels and the simplifier's polygon guard.

use crate::airspace::Airspace;
use crate::city::NoFlyZone;
use crate::geo::LatLonAlt;
use crate::grid::{GridSpec, Voxel, MAX_CEILING_M};
use crate::mission::check::{altitude_in_frame, check_mission, CheckContext, Violations};
use crate::mission::{cmd, AltFrame, FencePolygon, Mission, MissionItem, MAV_FRAME_MISSION};
use crate::risk::map::RiskMap;
use crate::waypoints::{simplify, Simplify, SimplifyError, WaypointReport};
use geo::Winding;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// How the mission ends (`--end`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum End {
    /// NAV_LAND at the destination column (default).
    #[default]
    Land,
    /// NAV_RETURN_TO_LAUNCH (the return leg is flown at the autopilot's RTL altitude).
    Rtl,
}

/// Default of [`MissionOptions::max_items`]: 302 items (+ home = 303 ArduPilot commands), the
/// mission storage of ArduPilot boards with 8–15 kB of storage (module docs).
pub const DEFAULT_MAX_ITEMS: usize = 302;

/// Options of [`build_mission`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MissionOptions {
    /// Altitude frame of the positional items (`--frame`).
    pub frame: AltFrame,
    /// NAV_WAYPOINT acceptance radius (param2), metres (`--acceptance-radius`).
    pub acceptance_radius_m: f64,
    /// Land or RTL at the end (`--end`).
    pub end: End,
    /// A DO_CHANGE_SPEED to `cruise_speed_mps` right after takeoff (default true;
    /// `--no-change-speed` leaves it out).
    pub change_speed: bool,
    /// Waypoint simplification (`--simplify`).
    pub simplify: Simplify,
    /// Cruise speed, m/s: the DO_CHANGE_SPEED target and the mission's QGC `cruiseSpeed`.
    pub cruise_speed_mps: f64,
    /// Most mission items (home not counted) the vehicle can store (`--max-items`).
    pub max_items: usize,
}

impl Default for MissionOptions {
    fn default() -> Self {
        MissionOptions {
            frame: AltFrame::Relative,
            acceptance_radius_m: 2.0,
            end: End::Land,
            change_speed: true,
            simplify: Simplify::default(),
            cruise_speed_mps: 10.0,
            max_items: DEFAULT_MAX_ITEMS,
        }
    }
}

/// Why no mission was built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MissionError {
    /// The path is empty.
    #[error("the voxel path is empty")]
    EmptyPath,
    /// A path voxel is outside the grid.
    #[error("path voxel {index} {voxel} is outside the {nx}×{ny}×{nz} grid")]
    OutsideGrid {
        /// Position on the path.
        index: usize,
        /// The voxel.
        voxel: Voxel,
        /// Grid shape.
        nx: usize,
        /// Grid shape.
        ny: usize,
        /// Grid shape.
        nz: usize,
    },
    /// Two consecutive voxels are not one of the 26 moves.
    #[error("path voxels {index} {a} and {} {b} are not neighbours (not one of the 26 moves)", index + 1)]
    NotAMove {
        /// Position of `a` on the path.
        index: usize,
        /// From.
        a: Voxel,
        /// To.
        b: Voxel,
    },
    /// A path voxel is an obstacle.
    #[error("path voxel {index} {voxel} is an obstacle")]
    ObstacleOnPath {
        /// Position on the path.
        index: usize,
        /// The voxel.
        voxel: Voxel,
    },
    /// The airspace ceiling is above the legal maximum.
    #[error("the airspace ceiling {0} m is above the 120 m maximum above ground")]
    CeilingTooHigh(f64),
    /// The grid's top reaches above the ceiling.
    #[error("the grid's top layer reaches {top} m above ground, above the {ceiling} m ceiling (voxel layer {layer})")]
    GridAboveCeiling {
        /// nz · l_z, metres.
        top: f64,
        /// Ceiling, metres.
        ceiling: f64,
        /// The first layer (0-based) whose top is above the ceiling.
        layer: usize,
    },
    /// An option is out of range.
    #[error("{0}")]
    BadOption(String),
    /// Simplification failed.
    #[error(transparent)]
    Simplify(#[from] SimplifyError),
    /// More items than the vehicle can store.
    #[error("mission refused: {items} items ({waypoints} waypoints, {collinear} before simplification) are more than the {max} a vehicle holds (--max-items {max}; ArduPilot stores (storage − 4)/15 commands with home: 302 items on boards with 8–15 kB, 649 with 16 kB, thousands with BRD_SD_MISSION; PX4 2000 with an SD card): allow a larger risk increase (--max-risk-increase) for fewer waypoints, split the route into several flights, or raise --max-items to what your autopilot holds")]
    TooManyItems {
        /// Items of the mission (home not counted).
        items: usize,
        /// The limit.
        max: usize,
        /// Waypoints after simplification.
        waypoints: usize,
        /// Collinear waypoints (before simplification).
        collinear: usize,
    },
    /// The mission breaks a safety rule (ceiling, fence, obstacle…): one line per violation.
    #[error("mission refused:\n{0}")]
    Refused(Violations),
}

fn validate(
    air: &Airspace,
    map: &RiskMap,
    path: &[Voxel],
    opts: &MissionOptions,
) -> Result<(), MissionError> {
    validate_options(air, opts)?;
    validate_path(air, map, path)
}

/// The airspace's ceiling and the mission options.
fn validate_options(air: &Airspace, opts: &MissionOptions) -> Result<(), MissionError> {
    let g: &GridSpec = &air.grid;
    if !(air.ceiling_m.is_finite() && air.ceiling_m <= MAX_CEILING_M) {
        return Err(MissionError::CeilingTooHigh(air.ceiling_m));
    }
    let top = g.nz as f64 * g.l_z_m;
    if top > air.ceiling_m + 1e-9 {
        let layer = (0..g.nz)
            .find(|&k| (k + 1) as f64 * g.l_z_m > air.ceiling_m + 1e-9)
            .unwrap_or(g.nz - 1);
        return Err(MissionError::GridAboveCeiling {
            top,
            ceiling: air.ceiling_m,
            layer,
        });
    }
    if !(opts.acceptance_radius_m.is_finite() && opts.acceptance_radius_m >= 0.0) {
        return Err(MissionError::BadOption(format!(
            "acceptance radius must be ≥ 0 m, got {}",
            opts.acceptance_radius_m
        )));
    }
    if opts.max_items < 3 {
        return Err(MissionError::BadOption(format!(
            "the item limit must allow at least 3 items (takeoff, a waypoint, the end), got {}",
            opts.max_items
        )));
    }
    if !(opts.cruise_speed_mps.is_finite() && opts.cruise_speed_mps > 0.0) {
        return Err(MissionError::BadOption(format!(
            "cruise speed must be > 0 m/s, got {}",
            opts.cruise_speed_mps
        )));
    }
    Ok(())
}

/// The voxel path: in the grid, free, one move at a time.
fn validate_path(air: &Airspace, map: &RiskMap, path: &[Voxel]) -> Result<(), MissionError> {
    let g: &GridSpec = &air.grid;
    if path.is_empty() {
        return Err(MissionError::EmptyPath);
    }
    for (index, &voxel) in path.iter().enumerate() {
        if !g.contains(voxel.i as i64, voxel.j as i64, voxel.k as i64) {
            return Err(MissionError::OutsideGrid {
                index,
                voxel,
                nx: g.nx,
                ny: g.ny,
                nz: g.nz,
            });
        }
        if map.is_obstacle(voxel) {
            return Err(MissionError::ObstacleOnPath { index, voxel });
        }
    }
    for (index, w) in path.windows(2).enumerate() {
        if !GridSpec::is_move(w[0], w[1]) {
            return Err(MissionError::NotAMove {
                index,
                a: w[0],
                b: w[1],
            });
        }
    }
    Ok(())
}

/// True when a no-fly zone blocks the whole height of the airspace, so a 2D exclusion fence
/// represents it exactly.
pub fn zone_is_full_height(z: &NoFlyZone, ceiling_m: f64) -> bool {
    z.floor_m.is_none_or(|f| f <= 0.0) && z.ceiling_m.is_none_or(|c| c >= ceiling_m)
}

/// The geofence of an airspace: the grid boundary (inclusion) and the full-height no-fly zones
/// (exclusion), clockwise, not closed, (lat, lon).
pub fn fence_for(air: &Airspace, zones: &[NoFlyZone]) -> Vec<FencePolygon> {
    let mut fence = vec![FencePolygon {
        inclusion: true,
        vertices: air.boundary_latlon(),
    }];
    for z in zones
        .iter()
        .filter(|z| zone_is_full_height(z, air.ceiling_m))
    {
        let mut ring = z.area.exterior().clone();
        ring.make_cw_winding();
        let mut pts: Vec<(f64, f64)> = ring.coords().map(|c| (c.x, c.y)).collect();
        if pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        let vertices = pts
            .into_iter()
            .map(|(e, n)| {
                let (lon, lat) = air.frame.local_to_lonlat(e, n);
                (lat, lon)
            })
            .collect();
        fence.push(FencePolygon {
            inclusion: false,
            vertices,
        });
    }
    fence
}

/// Build the mission for a voxel path. See the module docs for the layout; the result has passed
/// [`check_mission`] with the airspace and the risk map's obstacles as context.
pub fn build_mission(
    airspace: &Airspace,
    map: &RiskMap,
    city_no_fly: &[NoFlyZone],
    path: &[Voxel],
    opts: &MissionOptions,
) -> Result<(Mission, WaypointReport), MissionError> {
    validate(airspace, map, path, opts)?;
    let vertical = opts.frame.vertical();
    let wps = simplify(airspace, map, city_no_fly, path, opts.simplify, vertical)?;
    let mission = mission_for(airspace, city_no_fly, path, &wps, opts);
    if mission.items.len() > opts.max_items {
        return Err(MissionError::TooManyItems {
            items: mission.items.len(),
            max: opts.max_items,
            waypoints: wps.len(),
            collinear: crate::waypoints::drop_collinear(path).len(),
        });
    }
    let ctx = CheckContext {
        airspace,
        obstacles: Some(&map.obstacle),
    };
    check_mission(&mission, Some(&ctx)).map_err(|v| MissionError::Refused(Violations(v)))?;
    let report = WaypointReport::new(airspace, map, path, wps, opts.simplify, vertical);
    Ok((mission, report))
}

/// The mission from `start` to `goal` with only those two voxels as waypoints (the first and
/// last voxel of any path between them, which every simplification keeps), for the flight-time
/// lower bound of [`crate::flight::bound`] before the search: the same items as
/// [`build_mission`]'s for any path between them but the NAV_WAYPOINTs in between. The options
/// are checked as [`build_mission`] checks them, the simplification's settings included.
pub fn skeleton_mission(
    airspace: &Airspace,
    city_no_fly: &[NoFlyZone],
    start: Voxel,
    goal: Voxel,
    opts: &MissionOptions,
) -> Result<Mission, MissionError> {
    validate_options(airspace, opts)?;
    crate::waypoints::simplify::check(opts.simplify)?;
    let ends = [start, goal];
    let wps = if start == goal { &ends[..1] } else { &ends[..] };
    Ok(mission_for(airspace, city_no_fly, wps, wps, opts))
}

/// The items of the mission flying `wps` (waypoints of `path`, its start and goal among them).
fn mission_for(
    airspace: &Airspace,
    city_no_fly: &[NoFlyZone],
    path: &[Voxel],
    wps: &[Voxel],
    opts: &MissionOptions,
) -> Mission {
    let start = path[0];
    let goal = *path.last().unwrap();
    let home: LatLonAlt = airspace.column_ground(start.i, start.j);
    let frame = opts.frame;
    let pos_frame = frame.mav_frame();
    let alt_of = |v: Voxel| {
        altitude_in_frame(
            frame,
            home,
            airspace.ground_amsl(v.i, v.j),
            airspace.grid.layer_altitude(v.k),
        )
    };

    let mut items = Vec::with_capacity(wps.len() + 3);
    items.push(MissionItem {
        command: cmd::NAV_TAKEOFF,
        frame: pos_frame,
        params: [0.0, 0.0, 0.0, f64::NAN],
        lat_deg: home.lat_deg,
        lon_deg: home.lon_deg,
        alt_m: alt_of(wps[0]),
        autocontinue: true,
    });
    if opts.change_speed {
        items.push(MissionItem {
            command: cmd::DO_CHANGE_SPEED,
            frame: MAV_FRAME_MISSION,
            params: [1.0, opts.cruise_speed_mps, -1.0, 0.0],
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
            autocontinue: true,
        });
    }
    for &v in wps {
        let p = airspace.voxel_position(v);
        items.push(MissionItem {
            command: cmd::NAV_WAYPOINT,
            frame: pos_frame,
            params: [0.0, opts.acceptance_radius_m, 0.0, f64::NAN],
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_m: alt_of(v),
            autocontinue: true,
        });
    }
    match opts.end {
        End::Land => {
            let g = airspace.column_ground(goal.i, goal.j);
            items.push(MissionItem {
                command: cmd::NAV_LAND,
                frame: pos_frame,
                params: [0.0, 0.0, 0.0, f64::NAN],
                lat_deg: g.lat_deg,
                lon_deg: g.lon_deg,
                alt_m: altitude_in_frame(frame, home, g.alt_m, 0.0),
                autocontinue: true,
            });
        }
        End::Rtl => items.push(MissionItem {
            command: cmd::NAV_RETURN_TO_LAUNCH,
            frame: MAV_FRAME_MISSION,
            params: [0.0; 4],
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
            autocontinue: true,
        }),
    }
    Mission {
        home,
        items,
        frame,
        ceiling_m: airspace.ceiling_m,
        cruise_speed_mps: opts.cruise_speed_mps,
        fence: fence_for(airspace, city_no_fly),
        rally: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::Terrain;
    use crate::mission::check::ViolationKind;
    use crate::waypoints::tests::flat_airspace;

    fn free_map(air: &Airspace) -> RiskMap {
        RiskMap::from_raw_costs(air.grid, vec![0.1; air.grid.len()])
    }

    fn line_path(k: usize) -> Vec<Voxel> {
        (0..6).map(|i| Voxel::new(i, 1, k)).collect()
    }

    #[test]
    fn layout_and_altitudes_on_flat_ground() {
        let air = flat_airspace(6, 4, 4, 100.0, 30.0);
        let map = free_map(&air);
        let opts = MissionOptions {
            cruise_speed_mps: 8.0,
            ..Default::default()
        };
        let (m, rep) = build_mission(&air, &map, &[], &line_path(1), &opts).unwrap();
        let cmds: Vec<u16> = m.items.iter().map(|i| i.command).collect();
        assert_eq!(
            cmds,
            vec![
                cmd::NAV_TAKEOFF,
                cmd::DO_CHANGE_SPEED,
                cmd::NAV_WAYPOINT,
                cmd::NAV_WAYPOINT,
                cmd::NAV_LAND
            ]
        );
        assert_eq!(
            rep.waypoints,
            vec![Voxel::new(0, 1, 1), Voxel::new(5, 1, 1)]
        );
        assert_eq!(m.items[0].alt_m, 45.0);
        assert_eq!(m.items[2].alt_m, 45.0);
        assert_eq!(m.items[4].alt_m, 0.0);
        assert_eq!(m.items[1].params, [1.0, 8.0, -1.0, 0.0]);
        assert_eq!(m.items[2].params[1], 2.0);
        assert_eq!(m.cruise_speed_mps, 8.0);
        assert_eq!(m.fence.len(), 1);
        assert!(m.fence[0].inclusion);
        assert_eq!(m.home, air.column_ground(0, 1));
        let (m, _) = build_mission(
            &air,
            &map,
            &[],
            &line_path(1),
            &MissionOptions {
                end: End::Rtl,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(m.items.last().unwrap().command, cmd::NAV_RETURN_TO_LAUNCH);
        assert_eq!(m.items.last().unwrap().frame, MAV_FRAME_MISSION);
    }

    #[test]
    fn no_change_speed_leaves_it_out() {
        let air = flat_airspace(6, 4, 4, 100.0, 30.0);
        let map = free_map(&air);
        let opts = MissionOptions {
            change_speed: false,
            ..Default::default()
        };
        let (m, _) = build_mission(&air, &map, &[], &line_path(1), &opts).unwrap();
        let cmds: Vec<u16> = m.items.iter().map(|i| i.command).collect();
        assert_eq!(
            cmds,
            vec![
                cmd::NAV_TAKEOFF,
                cmd::NAV_WAYPOINT,
                cmd::NAV_WAYPOINT,
                cmd::NAV_LAND
            ]
        );
        assert_eq!(m.cruise_speed_mps, 10.0);
    }

    /// More items than `max_items`: refused with the count, the waypoints before and after
    /// simplification, and advice.
    #[test]
    fn item_limit() {
        let air = flat_airspace(12, 4, 2, 100.0, 30.0);
        let map = free_map(&air);
        // A zigzag: every voxel is a turn point.
        let path: Vec<Voxel> = (0..12).map(|i| Voxel::new(i, i % 2, 0)).collect();
        let opts = MissionOptions {
            simplify: Simplify::Collinear,
            max_items: 10,
            ..Default::default()
        };
        let e = build_mission(&air, &map, &[], &path, &opts).unwrap_err();
        assert_eq!(
            e,
            MissionError::TooManyItems {
                items: 15,
                max: 10,
                waypoints: 12,
                collinear: 12
            }
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("mission refused: 15 items (12 waypoints, 12 before simplification) are more than the 10 a vehicle holds (--max-items 10;"),
            "{msg}"
        );
        assert!(msg.contains("--max-risk-increase") && msg.contains("split the route"));
        // Exactly at the limit it passes; the default simplification needs far fewer.
        assert!(build_mission(
            &air,
            &map,
            &[],
            &path,
            &MissionOptions {
                max_items: 15,
                ..opts
            }
        )
        .is_ok());
        let (m, rep) = build_mission(
            &air,
            &map,
            &[],
            &path,
            &MissionOptions {
                max_items: 10,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(
            m.items.len() <= 10 && rep.waypoints.len() < 12,
            "{:?}",
            rep.waypoints
        );
        assert!(matches!(
            build_mission(
                &air,
                &map,
                &[],
                &path,
                &MissionOptions {
                    max_items: 2,
                    ..opts
                }
            ),
            Err(MissionError::BadOption(_))
        ));
    }

    /// The PX4 SITL observations of issue 11, as the checker sees them: a leg passing exactly over
    /// a blocked voxel's corner (an Eq. 21 move) is refused, naming the voxel; the default
    /// pipeline (Safe moves) plans around it and passes.
    #[test]
    fn legs_over_an_obstacle_corner_are_refused() {
        let air = flat_airspace(14, 14, 4, 100.0, 30.0);
        let g = air.grid;
        let mut costs = vec![0.1; g.len()];
        for k in 0..4 {
            costs[g.index(Voxel::new(3, 3, k))] = f64::INFINITY;
        }
        costs[g.index(Voxel::new(11, 11, 1))] = f64::INFINITY;
        let map = RiskMap::from_raw_costs(g, costs);
        let opts = MissionOptions {
            simplify: Simplify::None,
            ..Default::default()
        };
        let v = |i, j, k| Voxel::new(i, j, k);
        for (path, blocked) in [
            (
                vec![v(5, 3, 0), v(4, 3, 0), v(3, 4, 1), v(3, 5, 1)],
                "(3, 3, 0), (3, 3, 1)",
            ),
            (
                vec![v(10, 10, 1), v(11, 11, 2), v(12, 12, 1)],
                "(11, 11, 1)",
            ),
        ] {
            let e = build_mission(&air, &map, &[], &path, &opts).unwrap_err();
            let MissionError::Refused(viol) = &e else {
                panic!("{e}")
            };
            assert!(
                viol.0.iter().any(|x| x.kind == ViolationKind::Obstacle
                    && x.message
                        .contains(&format!("touches obstacle voxel(s) {blocked}"))),
                "{e}"
            );
            // The same endpoints planned with Safe moves fly clear.
            let q = crate::planner::Query::new(
                path[0],
                *path.last().unwrap(),
                crate::planner::Objective::Vertex,
            );
            let plan = crate::planner::dijkstra(&g, &map.total, &q).unwrap();
            assert!(build_mission(&air, &map, &[], &plan.path, &opts).is_ok());
            assert!(build_mission(&air, &map, &[], &plan.path, &MissionOptions::default()).is_ok());
        }
    }

    fn terrain(air: &Airspace, f: impl Fn(usize, usize) -> (f64, f64, f64)) -> Terrain {
        let g = air.grid;
        let mut t = Terrain {
            centroid_amsl_m: vec![],
            min_amsl_m: vec![],
            max_amsl_m: vec![],
        };
        for j in 0..g.ny {
            for i in 0..g.nx {
                let (c, lo, hi) = f(i, j);
                t.centroid_amsl_m.push(c);
                t.min_amsl_m.push(lo);
                t.max_amsl_m.push(hi);
            }
        }
        t
    }

    #[test]
    fn terrain_falling_away_under_a_segment_is_refused_in_relative_frame() {
        // Flat 100 m plateau, but column 3 has a ravine: its lowest ground is 80 m. A leg at
        // 100 + 105 = 205 m AMSL over it is 125 m above the ravine floor: 5 m over the ceiling.
        let mut air = flat_airspace(6, 4, 4, 100.0, 30.0);
        air.terrain = Some(terrain(&air, |i, _| {
            if i == 3 {
                (100.0, 80.0, 100.0)
            } else {
                (100.0, 100.0, 100.0)
            }
        }));
        let map = free_map(&air);
        let err =
            build_mission(&air, &map, &[], &line_path(3), &MissionOptions::default()).unwrap_err();
        let MissionError::Refused(v) = &err else {
            panic!("{err}")
        };
        let c: Vec<_> =
            v.0.iter()
                .filter(|v| matches!(v.kind, ViolationKind::Ceiling { .. }))
                .collect();
        assert!(!c.is_empty(), "{err}");
        let ViolationKind::Ceiling { excess_m } = c[0].kind else {
            unreachable!()
        };
        assert!((excess_m - 5.0).abs() < 1e-6, "{excess_m}");
        // The message names the item (item 4 = second NAV_WAYPOINT, the end of the leg; item 2
        // is DO_CHANGE_SPEED).
        assert!(err.to_string().contains("item 4 (NAV_WAYPOINT)"), "{err}");
        assert!(err.to_string().contains("by 5.0 m"), "{err}");
        // One layer lower it flies: 75 + 20 = 95 m above the ravine.
        assert!(build_mission(&air, &map, &[], &line_path(2), &MissionOptions::default()).is_ok());
        // Terrain-following frame: heights stay 105 m above the ground beneath.
        let opts = MissionOptions {
            frame: AltFrame::Terrain,
            ..Default::default()
        };
        let (m, _) = build_mission(&air, &map, &[], &line_path(3), &opts).unwrap();
        assert_eq!(m.items[1].command, cmd::DO_CHANGE_SPEED);
        assert_eq!(m.items[2].alt_m, 105.0);
        assert_eq!(m.items[2].frame, 10);
        // AMSL frame behaves like relative.
        let opts = MissionOptions {
            frame: AltFrame::Amsl,
            ..Default::default()
        };
        assert!(matches!(
            build_mission(&air, &map, &[], &line_path(3), &opts),
            Err(MissionError::Refused(_))
        ));
    }

    #[test]
    fn takeoff_over_a_pit_is_refused() {
        // The start column's ground dips 20 m inside the column: climbing to 105 m above its
        // centroid means 125 m above its lowest point.
        let mut air = flat_airspace(6, 4, 4, 100.0, 30.0);
        air.terrain = Some(terrain(&air, |i, j| {
            if (i, j) == (0, 1) {
                (50.0, 30.0, 50.0)
            } else {
                (50.0, 50.0, 50.0)
            }
        }));
        let map = free_map(&air);
        let err =
            build_mission(&air, &map, &[], &line_path(3), &MissionOptions::default()).unwrap_err();
        assert!(err.to_string().contains("item 1 (NAV_TAKEOFF)"), "{err}");
    }

    #[test]
    fn relative_altitudes_follow_terrain_differences() {
        let mut air = flat_airspace(6, 4, 4, 100.0, 30.0);
        air.terrain = Some(terrain(&air, |i, _| {
            let g = 10.0 + i as f64;
            (g, g - 0.5, g + 0.5)
        }));
        let map = free_map(&air);
        let (m, _) = build_mission(
            &air,
            &map,
            &[],
            &line_path(1),
            &MissionOptions {
                simplify: Simplify::None,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(m.home.alt_m, 10.0);
        // Waypoint over column i: ground 10 + i, 45 m above it → relative 45 + i (item 1 is
        // DO_CHANGE_SPEED).
        for (n, it) in m.items[2..8].iter().enumerate() {
            assert!((it.alt_m - (45.0 + n as f64)).abs() < 1e-9);
        }
        assert!((m.items[8].alt_m - 5.0).abs() < 1e-9); // land on ground 15 m, home 10 m
        let (m, _) = build_mission(
            &air,
            &map,
            &[],
            &line_path(1),
            &MissionOptions {
                frame: AltFrame::Amsl,
                ..Default::default()
            },
        )
        .unwrap();
        assert!((m.items[2].alt_m - 55.0).abs() < 1e-9);
    }

    #[test]
    fn bad_airspaces_and_paths_are_refused() {
        let mut air = flat_airspace(6, 4, 4, 100.0, 30.0);
        let map = free_map(&air);
        air.ceiling_m = 150.0;
        assert_eq!(
            build_mission(&air, &map, &[], &line_path(1), &MissionOptions::default()),
            Err(MissionError::CeilingTooHigh(150.0))
        );
        air.ceiling_m = 100.0; // 4 layers of 30 m reach 120 m
        let e =
            build_mission(&air, &map, &[], &line_path(1), &MissionOptions::default()).unwrap_err();
        assert!(
            matches!(e, MissionError::GridAboveCeiling { layer: 3, .. }),
            "{e}"
        );
        air.ceiling_m = 120.0;
        assert_eq!(
            build_mission(&air, &map, &[], &[], &MissionOptions::default()),
            Err(MissionError::EmptyPath)
        );
        let gap = vec![Voxel::new(0, 0, 0), Voxel::new(2, 0, 0)];
        assert!(matches!(
            build_mission(&air, &map, &[], &gap, &MissionOptions::default()),
            Err(MissionError::NotAMove { .. })
        ));
        let mut blocked = map.clone();
        let idx = air.grid.index(Voxel::new(2, 1, 1));
        blocked.obstacle[idx] = true;
        blocked.total[idx] = f64::INFINITY;
        assert!(matches!(
            build_mission(
                &air,
                &blocked,
                &[],
                &line_path(1),
                &MissionOptions::default()
            ),
            Err(MissionError::ObstacleOnPath { index: 2, .. })
        ));
    }

    #[test]
    fn fence_has_full_height_zones_only() {
        let air = flat_airspace(6, 4, 4, 100.0, 30.0);
        let sq = |x0: f64| {
            geo::Polygon::new(
                geo::LineString::from(vec![
                    (x0, 250.0),
                    (x0 + 50.0, 250.0),
                    (x0 + 50.0, 350.0),
                    (x0, 350.0),
                    (x0, 250.0),
                ]),
                vec![],
            )
        };
        let zones = vec![
            NoFlyZone {
                name: "full".into(),
                area: sq(100.0),
                floor_m: None,
                ceiling_m: None,
            },
            NoFlyZone {
                name: "band".into(),
                area: sq(300.0),
                floor_m: Some(60.0),
                ceiling_m: None,
            },
        ];
        let f = fence_for(&air, &zones);
        assert_eq!(f.len(), 2);
        assert!(!f[1].inclusion);
        assert_eq!(f[1].vertices.len(), 4);
        // Clockwise: signed area in (lon, lat) negative.
        let v = &f[1].vertices;
        let area: f64 = (0..v.len())
            .map(|n| {
                let (a, b) = (v[n], v[(n + 1) % v.len()]);
                a.1 * b.0 - b.1 * a.0
            })
            .sum();
        assert!(area < 0.0);
    }
}
