//! PX4 storage, from `src/modules/mavlink/mavlink_mission.cpp` (PX4/PX4-Autopilot) in int mode
//! (what a GCS sending MISSION_ITEM_INT gets):
//!
//! - `MavlinkMissionManager::parse_mavlink_mission_item` takes positional frames GLOBAL(_INT)
//!   and GLOBAL_RELATIVE_ALT(_INT) (0, 3, 5, 6) and MAV_FRAME_MISSION (2) for items without a
//!   position; every other frame, terrain included, is `UNSUPPORTED_FRAME`, and a command it
//!   does not list is `UNSUPPORTED`. Positional items keep `lat = x * 1e-7` / `lon` as doubles,
//!   `altitude = z` (a float) and whether it is relative; per command: NAV_WAYPOINT
//!   `time_inside = param1`, `acceptance_radius = param2`, `yaw = wrap_2pi(radians(param4))`;
//!   NAV_LAND `land_precision = param2` (a `uint8_t`), yaw; NAV_TAKEOFF `params[0] = param1`
//!   (pitch), yaw. Fence vertices keep `vertex_count = (uint16_t)(param1 + 0.5f)`, circles
//!   `circle_radius = param1`, rally points only the position. Items in MAV_FRAME_MISSION
//!   (DO_CHANGE_SPEED, NAV_RETURN_TO_LAUNCH) keep param1–4 and z as floats and x / y in the
//!   float slots `params[4]` / `params[5]` of `mission_item_s`.
//! - `MavlinkMissionManager::format_mavlink_mission_item` (the read-back) writes x / y =
//!   `round(lat * 1e7)` (the degE7 sent, exactly), z = altitude, frame GLOBAL_RELATIVE_ALT_INT
//!   (6) if `altitude_is_relative` else GLOBAL_INT (5), and per command: NAV_WAYPOINT param1,
//!   param2, param4 = `degrees(yaw)` (param3 0); NAV_LAND param2, param4 (param1 0); NAV_TAKEOFF
//!   only param4 (the pitch in param1 is not read back); fence param1 = vertex count or radius;
//!   rally nothing. `send_mission_item` builds fence and rally items from their storage without
//!   `altitude_is_relative`, so both read back with frame GLOBAL_INT (5) whatever was sent.
//!   MISSION-frame items read back param1–4, x / y = `round(params[4])`, z.
//!
//! PX4 keeps the acceptance radius (param2), so nothing it uses is dropped; the pitch of
//! NAV_TAKEOFF and param3 of NAV_WAYPOINT are not read back.

use super::{Kept, Refusal, Stored, NAV_FENCE_CIRCLE_EXCLUSION, NAV_FENCE_CIRCLE_INCLUSION};
use crate::link::proto::ItemInt;
use crate::link::types::MissionType;
use crate::mission::{cmd, MAV_FRAME_MISSION};
use mavlink::dialects::common::MavMissionResult as R;

/// degrees → radians → `wrap_2pi` → degrees in f32 may differ by an ulp between builds.
const YAW_TOLERANCE_DEG: f32 = 1e-3;

/// What PX4 keeps of `it` (see the module doc).
pub fn store(it: &ItemInt) -> Result<Stored, Refusal> {
    if it.frame == MAV_FRAME_MISSION && it.mission_type == MissionType::Mission {
        return no_position(it);
    }
    if !matches!(it.frame, 0 | 3 | 5 | 6) {
        return Err(Refusal::new(
            R::MAV_MISSION_UNSUPPORTED_FRAME,
            format!("parse_mavlink_mission_item takes no frame {}", it.frame),
        ));
    }
    let relative = matches!(it.frame, 3 | 6);
    let p = it.params;
    let mut back = [0.0f32; 4];
    let mut kept = [false; 4];
    let mut tol = [0.0f32; 4];
    let mut frame = if relative { 6 } else { 5 };
    match (it.mission_type, it.command) {
        (MissionType::Mission, cmd::NAV_WAYPOINT) => {
            back[0] = p[0];
            back[1] = p[1];
            back[3] = yaw_deg(p[3]);
            kept = [true, true, false, true];
            tol[3] = YAW_TOLERANCE_DEG;
        }
        (MissionType::Mission, cmd::NAV_LAND) => {
            back[1] = p[1].trunc().clamp(0.0, 255.0);
            back[3] = yaw_deg(p[3]);
            kept = [false, true, false, true];
            tol[3] = YAW_TOLERANCE_DEG;
        }
        (MissionType::Mission, cmd::NAV_TAKEOFF) => {
            back[3] = yaw_deg(p[3]);
            kept = [false, false, false, true];
            tol[3] = YAW_TOLERANCE_DEG;
        }
        (
            MissionType::Fence,
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        ) => {
            back[0] = ((p[0] + 0.5) as u16) as f32;
            kept[0] = true;
            frame = 5;
        }
        (MissionType::Fence, NAV_FENCE_CIRCLE_INCLUSION | NAV_FENCE_CIRCLE_EXCLUSION) => {
            back[0] = p[0];
            kept[0] = true;
            frame = 5;
        }
        (MissionType::Fence, cmd::NAV_FENCE_RETURN_POINT)
        | (MissionType::Rally, cmd::NAV_RALLY_POINT) => frame = 5,
        (MissionType::Mission, _) => return Ok(Stored::verbatim(it)), // not modelled
        (t, c) => {
            return Err(Refusal::new(
                R::MAV_MISSION_UNSUPPORTED,
                format!("parse_mavlink_mission_item: no {t} item of command {c}"),
            ))
        }
    }
    Ok(Stored {
        readback: ItemInt {
            frame,
            params: back,
            current: 0,
            ..*it
        },
        kept: Kept {
            frame: true,
            params: kept,
            lat_lon: true,
            alt: true,
        },
        param_tolerance: tol,
        alt_tolerance_m: 0.0,
    })
}

/// MAV_FRAME_MISSION items: the commands `parse_mavlink_mission_item` lists for it (the ones
/// riskroute sends), params and z as floats, x / y through the float slots.
fn no_position(it: &ItemInt) -> Result<Stored, Refusal> {
    if !matches!(it.command, cmd::DO_CHANGE_SPEED | cmd::NAV_RETURN_TO_LAUNCH) {
        return Ok(Stored::verbatim(it)); // not modelled
    }
    Ok(Stored {
        readback: ItemInt {
            x: (it.x as f32).round() as i32,
            y: (it.y as f32).round() as i32,
            current: 0,
            ..*it
        },
        kept: Kept::ALL,
        param_tolerance: [0.0; 4],
        alt_tolerance_m: 0.0,
    })
}

/// `math::degrees(wrap_2pi(math::radians(deg)))` in f32, as PX4 stores and reports a yaw
/// (`lib/matrix/matrix/helper_functions.hpp` `wrap`: unchanged in [0, 2π), else
/// `x - range * floor(x / range)`). NaN stays NaN.
pub fn yaw_deg(deg: f32) -> f32 {
    let pi = std::f32::consts::PI;
    let rad = deg * (pi / 180.0);
    let two_pi = 2.0 * pi;
    let wrapped = if (0.0..two_pi).contains(&rad) {
        rad
    } else {
        rad - two_pi * (rad * (1.0 / two_pi)).floor()
    };
    wrapped * (180.0 / pi)
}

/// The PX4 parameter that governs what a dropped field would have set.
pub fn governed_by(_command: u16, _field: &str) -> Option<&'static str> {
    None
}

#[cfg(test)]
mod tests {
    //! Expected values from `src/modules/mavlink/mavlink_mission.cpp`
    //! (`parse_mavlink_mission_item`, `format_mavlink_mission_item`, `send_mission_item`).
    use super::*;
    use crate::link::storage::test_item;

    fn item(ty: MissionType, command: u16, frame: u8, params: [f32; 4]) -> ItemInt {
        test_item(ty, command, frame, params, 31.237)
    }

    #[test]
    fn waypoint_keeps_hold_acceptance_radius_and_yaw() {
        let s = store(&item(
            MissionType::Mission,
            16,
            6,
            [1.5, 2.0, 7.0, f32::NAN],
        ))
        .unwrap();
        assert_eq!(s.readback.params[..3], [1.5, 2.0, 0.0]);
        assert!(s.readback.params[3].is_nan());
        assert_eq!(s.kept.params, [true, true, false, true]);
        assert_eq!(
            (s.readback.frame, s.readback.x, s.readback.z),
            (6, 12_700_000, 31.237)
        );
        // wrap_2pi: -90 deg reads back as 270 deg.
        let s = store(&item(MissionType::Mission, 16, 5, [0.0, 0.0, 0.0, -90.0])).unwrap();
        assert!((s.readback.params[3] - 270.0).abs() < 1e-3);
        assert_eq!(s.readback.frame, 5);
    }

    #[test]
    fn takeoff_land_and_mission_frame_items() {
        let s = store(&item(MissionType::Mission, 22, 6, [15.0, 0.0, 0.0, 45.0])).unwrap();
        assert_eq!(
            s.readback.params[0], 0.0,
            "the pitch (param1) is not read back"
        );
        assert!((s.readback.params[3] - 45.0).abs() < 1e-3);
        let s = store(&item(
            MissionType::Mission,
            21,
            6,
            [3.0, 2.0, 5.0, f32::NAN],
        ))
        .unwrap();
        assert_eq!(s.readback.params[..3], [0.0, 2.0, 0.0]);
        let mut cs = item(MissionType::Mission, 178, 2, [1.0, 10.0, -1.0, 0.0]);
        cs.x = 0;
        cs.y = 0;
        cs.z = 0.0;
        let s = store(&cs).unwrap();
        assert_eq!(s.readback, cs);
        assert_eq!(s.kept, Kept::ALL);
        for f in [10, 11, 1] {
            let e = store(&item(MissionType::Mission, 16, f, [0.0; 4])).unwrap_err();
            assert_eq!(e.result, R::MAV_MISSION_UNSUPPORTED_FRAME);
        }
    }

    #[test]
    fn fence_and_rally_read_back_as_global_int() {
        let s = store(&item(MissionType::Fence, 5001, 5, [4.0, 0.0, 0.0, 0.0])).unwrap();
        assert_eq!((s.readback.frame, s.readback.params[0]), (5, 4.0));
        let s = store(&item(MissionType::Fence, 5002, 5, [2.6, 0.0, 0.0, 0.0])).unwrap();
        assert_eq!(s.readback.params[0], 3.0, "(uint16_t)(param1 + 0.5f)");
        let s = store(&item(MissionType::Rally, 5100, 6, [0.0; 4])).unwrap();
        assert_eq!(
            (s.readback.frame, s.readback.z),
            (5, 31.237),
            "send_mission_item does not set altitude_is_relative for rally points"
        );
        let e = store(&item(MissionType::Rally, 16, 6, [0.0; 4])).unwrap_err();
        assert_eq!(e.result, R::MAV_MISSION_UNSUPPORTED);
    }

    #[test]
    fn yaw_round_trips_within_the_tolerance() {
        for d in [
            0.0f32, 1.0, 45.0, 90.0, 179.9, 359.0, 360.0, 721.5, -1.0, -359.0,
        ] {
            let back = yaw_deg(d);
            assert!((0.0..=360.0).contains(&back), "{d} -> {back}");
            let diff = (back - d).rem_euclid(360.0);
            assert!(!(1e-3..=360.0 - 1e-3).contains(&diff), "{d} -> {back}");
        }
    }
}
