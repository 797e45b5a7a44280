//! ArduPilot (ArduCopter) storage, from its source (ArduPilot/ardupilot master, 2024–2025, the
//! code of 4.7.0-dev):
//!
//! Mission items (`libraries/AP_Mission/AP_Mission.cpp`):
//! - `AP_Mission::sanity_check_params`: an infinite param is always refused with
//!   `INVALID_PARAMn`; NaN only where the command's `nan_mask` allows it — param4 of
//!   NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF (and VTOL_TAKEOFF; param3 and param4 of VTOL_LAND) —
//!   and refused with `INVALID_PARAMn` everywhere else (so NaN in DO_CHANGE_SPEED or
//!   NAV_RETURN_TO_LAUNCH is a refusal).
//! - `AP_Mission::mavlink_int_to_mission_cmd` keeps per command (ArduCopter, i.e. not
//!   `APM_BUILD_ArduPlane`): NAV_WAYPOINT param1 (hold time) as `p1`, a `uint16_t` (whole
//!   seconds) — its acceptance radius (param2), pass radius (param3) and yaw (param4) are not
//!   stored at all; NAV_TAKEOFF param1 as `p1` (`uint16_t`); NAV_LAND param1 as `p1`
//!   (`uint16_t`) and of param4 only its sign, `loiter_ccw = is_negative(param4)`;
//!   NAV_RETURN_TO_LAUNCH nothing; DO_CHANGE_SPEED `speed_type = param1` (a `uint8_t`),
//!   `target_ms = param2` and `throttle_pct = param3` (floats), not param4.
//! - Commands `stored_in_location` (NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF, ...) keep x/y as the
//!   `Location`'s degE7 lat/lng (after `check_lat` / `check_lng`, else `INVALID_PARAM5_X` /
//!   `INVALID_PARAM6_Y`), and the altitude as `int32_t alt = packet.z * 100.0f` — whole
//!   centimetres, truncated toward zero — packed into 24 bits (`PackedLocation`, ±83 km); NaN
//!   or |z| ≥ `LOCATION_ALT_MAX_M` (83 000 m) is `INVALID_PARAM7`. The frame becomes flags:
//!   MISSION / GLOBAL / GLOBAL_INT absolute, RELATIVE_ALT(_INT) relative to home,
//!   TERRAIN_ALT(_INT) above terrain (SITL has `AP_TERRAIN_AVAILABLE`); any other frame is
//!   `UNSUPPORTED_FRAME`.
//! - `AP_Mission::mission_cmd_to_mavlink_int` (the read-back) starts from param1–4 = 0 and
//!   autocontinue = 1, sets the params above (NAV_LAND param4 = `loiter_ccw ? -1 : 1`, so a
//!   NaN or 0 sent reads back 1), and for location commands x/y = lat/lng, z = `alt / 100.0f`
//!   (`alt * 0.01f` above terrain) with the **non-INT** frames GLOBAL (0), GLOBAL_RELATIVE_ALT
//!   (3) or GLOBAL_TERRAIN_ALT (10). Commands without a location leave frame/x/y/z as
//!   `MissionItemProtocol::handle_mission_request_int` zero-initialised them (frame 0).
//! - `AP_Mission::read_cmd_from_storage` returns the AHRS home for index 0, whatever was
//!   uploaded there: seq 0 of a mission is ArduPilot's own home.
//!
//! Fence (`libraries/GCS_MAVLink/MissionItemProtocol_Fence.cpp`,
//! `convert_MISSION_ITEM_INT_to_AC_PolyFenceItem` / `get_item_as_mission_item`): frames 0, 3, 5,
//! 6, 10, 11 (else `UNSUPPORTED_FRAME`); param1 must be finite (`INVALID_PARAM1`); polygon
//! vertices keep `vertex_count = (uint8_t)param1` (0–255, else `INVALID_PARAM1`) and x/y (int32,
//! 8 bytes per vertex in `AC_PolyFence_loader`); circles keep the radius (param1, a float);
//! the return point keeps x/y. Read back: param1 as kept, x/y, z = 0, params 2–4 = 0, frame 0
//! (the designated initialiser leaves it zero).
//!
//! Rally (`libraries/GCS_MAVLink/MissionItemProtocol_Rally.cpp`,
//! `convert_MISSION_ITEM_INT_to_RallyLocation` / `get_item`): only NAV_RALLY_POINT
//! (`UNSUPPORTED`), frames GLOBAL_RELATIVE_ALT(_INT) (`UNSUPPORTED_FRAME`), lat/lng checked, z
//! within int16 (`INVALID_PARAM7`); `RallyLocation.alt` is an `int16_t` in **whole metres**
//! (truncated); read back with frame GLOBAL_RELATIVE_ALT (3), params 0.
//!
//! What was seen on a real ArduCopter 4.7.0-dev SITL (issue 11) follows from these rules:
//! NAV_WAYPOINT param4 NaN → 0 and param2 2 → 0 (not stored), NAV_LAND param4 0 → 1 (the sign
//! flag reads back as +1).

use super::{Kept, Refusal, Stored, NAV_FENCE_CIRCLE_EXCLUSION, NAV_FENCE_CIRCLE_INCLUSION};
use crate::link::proto::ItemInt;
use crate::link::types::MissionType;
use crate::mission::cmd;
use mavlink::dialects::common::MavMissionResult as R;

/// `LOCATION_ALT_MAX_M` (`libraries/AP_Common/Location.h`): ±83 km fits the 24-bit altitude.
const LOCATION_ALT_MAX_M: f32 = 83_000.0;
const MAV_CMD_NAV_VTOL_TAKEOFF: u16 = 84;
const MAV_CMD_NAV_VTOL_LAND: u16 = 85;
/// The read-back altitude is `alt / 100.0f`; allow for a build that multiplies by 0.01f.
const ALT_TOLERANCE_M: f32 = 1e-4;

/// What ArduPilot keeps of `it` (see the module doc).
pub fn store(it: &ItemInt) -> Result<Stored, Refusal> {
    match it.mission_type {
        MissionType::Fence => fence(it),
        MissionType::Rally => rally(it),
        _ if it.seq == 0 => Ok(home(it)),
        _ => mission(it),
    }
}

/// The ArduPilot parameter that governs what a dropped field would have set.
pub fn governed_by(command: u16, field: &str) -> Option<&'static str> {
    match (command, field) {
        (cmd::NAV_WAYPOINT, "param2") => Some(
            "ArduCopter uses its WPNAV_RADIUS parameter (cm, default 200) as the acceptance \
             radius of every waypoint",
        ),
        _ => None,
    }
}

/// `check_lat` / `check_lng` (`libraries/AP_Common/Location.cpp`): |lat| ≤ 90°, |lng| ≤ 180°.
fn check_lat_lng(it: &ItemInt) -> Result<(), Refusal> {
    if it.x.unsigned_abs() > 900_000_000 {
        return Err(Refusal::new(R::MAV_MISSION_INVALID_PARAM5_X, "check_lat"));
    }
    if it.y.unsigned_abs() > 1_800_000_000 {
        return Err(Refusal::new(R::MAV_MISSION_INVALID_PARAM6_Y, "check_lng"));
    }
    Ok(())
}

/// C's float → `uint16_t` / `uint8_t` conversion for the values a GCS sends (truncation;
/// out-of-range values are undefined in C, clamped here).
fn trunc_to(v: f32, max: f32) -> f32 {
    v.trunc().clamp(0.0, max)
}

/// `AP_Mission::sanity_check_params`.
fn sanity_check_params(it: &ItemInt) -> Result<(), Refusal> {
    let nan_ok: [bool; 4] = match it.command {
        cmd::NAV_WAYPOINT | cmd::NAV_LAND | cmd::NAV_TAKEOFF | MAV_CMD_NAV_VTOL_TAKEOFF => {
            [false, false, false, true]
        }
        MAV_CMD_NAV_VTOL_LAND => [false, false, true, true],
        _ => [false; 4],
    };
    const INVALID: [R; 4] = [
        R::MAV_MISSION_INVALID_PARAM1,
        R::MAV_MISSION_INVALID_PARAM2,
        R::MAV_MISSION_INVALID_PARAM3,
        R::MAV_MISSION_INVALID_PARAM4,
    ];
    for k in 0..4 {
        let p = it.params[k];
        if p.is_infinite() || (p.is_nan() && !nan_ok[k]) {
            return Err(Refusal::new(
                INVALID[k],
                format!(
                    "AP_Mission::sanity_check_params allows no {} in param{}",
                    if p.is_nan() { "NaN" } else { "infinity" },
                    k + 1
                ),
            ));
        }
    }
    Ok(())
}

/// Seq 0 of a mission: ArduPilot returns its own home there (`read_cmd_from_storage(0)`),
/// NAV_WAYPOINT, frame GLOBAL, params 0. Only the command is ours.
fn home(it: &ItemInt) -> Stored {
    let mut r = *it;
    r.frame = 0;
    r.params = [0.0; 4];
    r.current = 0;
    r.autocontinue = 1;
    Stored {
        readback: r,
        kept: Kept::NOTHING,
        param_tolerance: [0.0; 4],
        alt_tolerance_m: ALT_TOLERANCE_M,
    }
}

fn mission(it: &ItemInt) -> Result<Stored, Refusal> {
    sanity_check_params(it)?;
    let p = it.params;
    let mut back = [0.0f32; 4];
    let mut kept = [false; 4];
    let located = match it.command {
        cmd::NAV_WAYPOINT | cmd::NAV_TAKEOFF => {
            back[0] = trunc_to(p[0], 65535.0);
            kept[0] = true;
            true
        }
        cmd::NAV_LAND => {
            back[0] = trunc_to(p[0], 65535.0);
            // is_negative(x): x <= -FLT_EPSILON (libraries/AP_Math/AP_Math.h)
            back[3] = if p[3] <= -f32::EPSILON { -1.0 } else { 1.0 };
            kept[0] = true;
            kept[3] = true;
            true
        }
        cmd::NAV_RETURN_TO_LAUNCH => false,
        cmd::DO_CHANGE_SPEED => {
            back[0] = trunc_to(p[0], 255.0);
            back[1] = p[1];
            back[2] = p[2];
            kept[..3].copy_from_slice(&[true; 3]);
            false
        }
        // Not modelled (riskroute sends none of these): expected back as sent.
        _ => return Ok(Stored::verbatim(it)),
    };
    let mut r = ItemInt {
        params: back,
        current: 0,
        autocontinue: 1,
        frame: 0,
        x: 0,
        y: 0,
        z: 0.0,
        ..*it
    };
    let mut k = Kept {
        params: kept,
        ..Kept::NOTHING
    };
    if located {
        check_lat_lng(it)?;
        if it.z.is_nan() || it.z.abs() >= LOCATION_ALT_MAX_M {
            return Err(Refusal::new(
                R::MAV_MISSION_INVALID_PARAM7,
                "mavlink_int_to_mission_cmd: altitude NaN or beyond LOCATION_ALT_MAX_M",
            ));
        }
        let terrain = match it.frame {
            0 | 2 | 5 => {
                r.frame = 0;
                false
            }
            3 | 6 => {
                r.frame = 3;
                false
            }
            10 | 11 => {
                r.frame = 10;
                true
            }
            f => {
                return Err(Refusal::new(
                    R::MAV_MISSION_UNSUPPORTED_FRAME,
                    format!("mavlink_int_to_mission_cmd takes no frame {f}"),
                ))
            }
        };
        let alt_cm = (it.z * 100.0f32) as i32;
        r.z = if terrain {
            alt_cm as f32 * 0.01f32
        } else {
            alt_cm as f32 / 100.0f32
        };
        r.x = it.x;
        r.y = it.y;
        k.frame = true;
        k.lat_lon = true;
        k.alt = true;
    }
    Ok(Stored {
        readback: r,
        kept: k,
        param_tolerance: [0.0; 4],
        alt_tolerance_m: ALT_TOLERANCE_M,
    })
}

fn fence(it: &ItemInt) -> Result<Stored, Refusal> {
    if !matches!(it.frame, 0 | 3 | 5 | 6 | 10 | 11) {
        return Err(Refusal::new(
            R::MAV_MISSION_UNSUPPORTED_FRAME,
            format!(
                "convert_MISSION_ITEM_INT_to_AC_PolyFenceItem takes no frame {}",
                it.frame
            ),
        ));
    }
    let p1 = it.params[0];
    if !p1.is_finite() {
        return Err(Refusal::new(
            R::MAV_MISSION_INVALID_PARAM1,
            "the fence's param1 must be finite",
        ));
    }
    let back1 = match it.command {
        cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
            if !(0.0..=255.0).contains(&p1) {
                return Err(Refusal::new(
                    R::MAV_MISSION_INVALID_PARAM1,
                    "a polygon's vertex count (param1) must be 0..255",
                ));
            }
            p1.trunc()
        }
        NAV_FENCE_CIRCLE_INCLUSION | NAV_FENCE_CIRCLE_EXCLUSION => p1,
        cmd::NAV_FENCE_RETURN_POINT => 0.0,
        c => {
            return Err(Refusal::new(
                R::MAV_MISSION_UNSUPPORTED,
                format!("no fence item of command {c}"),
            ))
        }
    };
    Ok(Stored {
        readback: ItemInt {
            frame: 0,
            current: 0,
            autocontinue: 0,
            params: [back1, 0.0, 0.0, 0.0],
            z: 0.0,
            ..*it
        },
        kept: Kept {
            params: [
                it.command != cmd::NAV_FENCE_RETURN_POINT,
                false,
                false,
                false,
            ],
            lat_lon: true,
            ..Kept::NOTHING
        },
        param_tolerance: [0.0; 4],
        alt_tolerance_m: 0.0,
    })
}

fn rally(it: &ItemInt) -> Result<Stored, Refusal> {
    if it.command != cmd::NAV_RALLY_POINT {
        return Err(Refusal::new(
            R::MAV_MISSION_UNSUPPORTED,
            format!("no rally item of command {}", it.command),
        ));
    }
    if !matches!(it.frame, 3 | 6) {
        return Err(Refusal::new(
            R::MAV_MISSION_UNSUPPORTED_FRAME,
            "rally points must be GLOBAL_RELATIVE_ALT(_INT)",
        ));
    }
    check_lat_lng(it)?;
    if !(it.z >= i16::MIN as f32 && it.z <= i16::MAX as f32) {
        return Err(Refusal::new(
            R::MAV_MISSION_INVALID_PARAM7,
            "a rally altitude must fit RallyLocation's int16 metres",
        ));
    }
    Ok(Stored {
        readback: ItemInt {
            frame: 3,
            current: 0,
            autocontinue: 0,
            params: [0.0; 4],
            z: it.z.trunc(),
            ..*it
        },
        kept: Kept {
            lat_lon: true,
            alt: true,
            ..Kept::NOTHING
        },
        param_tolerance: [0.0; 4],
        alt_tolerance_m: 0.0,
    })
}

#[cfg(test)]
mod tests {
    //! Expected values from ArduPilot's source (file and function in each test) and, where
    //! noted, from the real ArduCopter 4.7.0-dev SITL read-back of issue 11.
    use super::*;
    use crate::link::storage::{compare, test_item};
    use crate::link::types::Autopilot;

    fn item(command: u16, frame: u8, params: [f32; 4], z: f32) -> ItemInt {
        test_item(MissionType::Mission, command, frame, params, z)
    }

    #[test]
    fn nav_waypoint_keeps_only_the_hold_time_as_seen_on_sitl() {
        // AP_Mission.cpp mavlink_int_to_mission_cmd (copter: cmd.p1 = packet.param1) and
        // mission_cmd_to_mavlink_int (params default 0; NAV_WAYPOINT: param1 = cmd.p1).
        // SITL 4.7.0-dev: param4 NaN read back 0, param2 2 read back 0.
        let s = store(&item(16, 6, [2.7, 2.0, 0.0, f32::NAN], 60.0)).unwrap();
        assert_eq!(s.readback.params, [2.0, 0.0, 0.0, 0.0]);
        assert_eq!(s.kept.params, [true, false, false, false]);
        assert_eq!((s.readback.frame, s.readback.z), (3, 60.0));
        assert_eq!(s.readback.autocontinue, 1);
    }

    #[test]
    fn nav_land_param4_reads_back_as_its_sign_as_seen_on_sitl() {
        // mavlink_int_to_mission_cmd: loiter_ccw = is_negative(param4);
        // mission_cmd_to_mavlink_int: param4 = loiter_ccw ? -1 : 1. SITL: 0 → 1.
        for (p4, want) in [(0.0, 1.0), (f32::NAN, 1.0), (5.0, 1.0), (-2.0, -1.0)] {
            let s = store(&item(21, 6, [0.0, 3.0, 0.0, p4], 0.0)).unwrap();
            assert_eq!(s.readback.params, [0.0, 0.0, 0.0, want], "param4 {p4}");
        }
    }

    #[test]
    fn takeoff_rtl_and_change_speed() {
        // NAV_TAKEOFF: cmd.p1 = param1 (uint16); NaN param4 allowed by sanity_check_params.
        let s = store(&item(22, 6, [0.0, 0.0, 0.0, f32::NAN], 45.0)).unwrap();
        assert_eq!(s.readback.params, [0.0; 4]);
        assert!(s.kept.alt && s.kept.lat_lon && s.kept.frame);
        // NAV_RETURN_TO_LAUNCH: nothing stored, not stored_in_location: frame 0, x = y = 0.
        let s = store(&item(20, 2, [0.0; 4], 0.0)).unwrap();
        assert_eq!(s.kept, Kept::NOTHING);
        assert_eq!((s.readback.frame, s.readback.x, s.readback.y), (0, 0, 0));
        // DO_CHANGE_SPEED: speed_type (uint8) = param1, target_ms = param2, throttle_pct =
        // param3; param4 not stored.
        let s = store(&item(178, 2, [1.0, 9.5, -1.0, 7.0], 0.0)).unwrap();
        assert_eq!(s.readback.params, [1.0, 9.5, -1.0, 0.0]);
        assert_eq!(s.kept.params, [true, true, true, false]);
    }

    #[test]
    fn nan_is_refused_where_the_nan_mask_does_not_allow_it() {
        // AP_Mission::sanity_check_params
        let e = store(&item(178, 2, [1.0, 9.5, -1.0, f32::NAN], 0.0)).unwrap_err();
        assert_eq!(e.result, R::MAV_MISSION_INVALID_PARAM4);
        let e = store(&item(16, 6, [f32::NAN, 0.0, 0.0, 0.0], 9.0)).unwrap_err();
        assert_eq!(e.result, R::MAV_MISSION_INVALID_PARAM1);
        let e = store(&item(20, 2, [0.0, f32::NAN, 0.0, 0.0], 0.0)).unwrap_err();
        assert_eq!(e.result, R::MAV_MISSION_INVALID_PARAM2);
        let e = store(&item(16, 6, [0.0, 0.0, 0.0, f32::INFINITY], 9.0)).unwrap_err();
        assert_eq!(e.result, R::MAV_MISSION_INVALID_PARAM4);
    }

    #[test]
    fn altitude_is_whole_centimetres_truncated_and_frames_come_back_non_int() {
        // alt = packet.z * 100.0f (int32, truncated); read back alt / 100.0f.
        let s = store(&item(16, 5, [0.0; 4], 488.379)).unwrap();
        assert_eq!(s.readback.z, 488.37);
        assert_eq!(s.readback.frame, 0);
        let s = store(&item(16, 6, [0.0; 4], -0.019)).unwrap();
        assert_eq!(s.readback.z, -0.01);
        let s = store(&item(16, 11, [0.0; 4], 25.0)).unwrap();
        assert_eq!(s.readback.frame, 10);
        for f in [1, 4, 7, 8] {
            let e = store(&item(16, f, [0.0; 4], 25.0)).unwrap_err();
            assert_eq!(e.result, R::MAV_MISSION_UNSUPPORTED_FRAME, "frame {f}");
        }
        let e = store(&item(16, 6, [0.0; 4], 83_000.0)).unwrap_err();
        assert_eq!(e.result, R::MAV_MISSION_INVALID_PARAM7);
        let mut far = item(16, 6, [0.0; 4], 10.0);
        far.x = 900_000_001;
        assert_eq!(
            store(&far).unwrap_err().result,
            R::MAV_MISSION_INVALID_PARAM5_X
        );
    }

    #[test]
    fn seq_0_is_the_vehicles_home() {
        // read_cmd_from_storage(0) returns AP::ahrs().get_home().
        let mut h = item(16, 5, [0.0; 4], 488.0);
        h.seq = 0;
        let s = store(&h).unwrap();
        assert_eq!(s.kept, Kept::NOTHING);
        let mut back = s.readback;
        back.x += 1234;
        back.z = 12.0;
        compare(&[h], &[back], Autopilot::ArduPilot).unwrap();
    }

    #[test]
    fn fence_vertices_circles_and_return_point() {
        // MissionItemProtocol_Fence.cpp: vertex_count = (uint8_t)param1; read back frame 0,
        // z 0, param1 = vertex_count.
        let mut v = item(5001, 5, [4.0, 0.0, 0.0, 0.0], 0.0);
        v.mission_type = MissionType::Fence;
        let s = store(&v).unwrap();
        assert_eq!(
            (s.readback.frame, s.readback.params, s.readback.z),
            (0, [4.0, 0.0, 0.0, 0.0], 0.0)
        );
        assert!(s.kept.lat_lon && s.kept.params[0] && !s.kept.frame && !s.kept.alt);
        v.params[0] = 300.0;
        assert_eq!(store(&v).unwrap_err().result, R::MAV_MISSION_INVALID_PARAM1);
        v.params[0] = f32::NAN;
        assert_eq!(store(&v).unwrap_err().result, R::MAV_MISSION_INVALID_PARAM1);
        let mut c = v;
        c.command = 5003;
        c.params[0] = 120.5;
        assert_eq!(store(&c).unwrap().readback.params[0], 120.5);
        c.command = 5000;
        assert_eq!(store(&c).unwrap().readback.params[0], 0.0);
        c.frame = 2;
        assert_eq!(
            store(&c).unwrap_err().result,
            R::MAV_MISSION_UNSUPPORTED_FRAME
        );
    }

    #[test]
    fn rally_altitude_is_whole_metres() {
        // MissionItemProtocol_Rally.cpp: ret.alt = cmd.z (int16_t); read back frame
        // GLOBAL_RELATIVE_ALT with z = alt.
        let mut r = item(5100, 6, [0.0; 4], 40.7);
        r.mission_type = MissionType::Rally;
        let s = store(&r).unwrap();
        assert_eq!((s.readback.frame, s.readback.z), (3, 40.0));
        r.frame = 5;
        assert_eq!(
            store(&r).unwrap_err().result,
            R::MAV_MISSION_UNSUPPORTED_FRAME
        );
        r.frame = 6;
        r.z = 40_000.0;
        assert_eq!(store(&r).unwrap_err().result, R::MAV_MISSION_INVALID_PARAM7);
    }
}
