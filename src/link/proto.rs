//! Wire items and the one conversion from [`Mission`] (degrees, metres) to MAVLink wire units.
//!
//! Everything above this module speaks degrees; everything below (the transfer state machines,
//! the driver) only sees [`ItemInt`], the raw MISSION_ITEM_INT fields. The degree → degE7
//! conversion is [`deg_to_e7`], used nowhere else.
//!
//! Conventions (decided here, see `src/link/README.md`):
//! - Positional items go on the wire with the `_INT` frames (6 relative, 5 AMSL, 11 terrain);
//!   items without a position keep MAV_FRAME_MISSION (2).
//! - ArduPilot: the planned home is item 0 (MAV_CMD_NAV_WAYPOINT, frame 5, AMSL altitude).
//!   ArduPilot returns its own home there on read-back (see [`super::storage`], which also
//!   holds the read-back comparison).
//! - `current`: exactly one mission item, seq 0, has `current = 1` (for ArduPilot that is the
//!   home item, as QGroundControl does); values 2/3 are refused because ArduPilot treats them as
//!   guided / altitude-change requests. Fence and rally items all have `current = 0`.
//! - Fence polygons are 5001 (inclusion) / 5002 (exclusion) vertex items, param1 = vertex
//!   count, frame 5, z = 0. Rally points are 5100 items, frame 6 (altitude above home).
//! - PX4 refuses terrain frames (10/11) with UNSUPPORTED_FRAME, so we refuse them before any I/O.

// The legacy MISSION_REQUEST / MISSION_ITEM are deprecated in common.xml but the protocol
// still requires answering them (ArduPilot sends MISSION_REQUEST).
#![allow(deprecated)]

use super::error::LinkError;
use crate::mission::{cmd, AltFrame, Mission, MissionItem, MAV_FRAME_MISSION};
use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
};
use num_traits::FromPrimitive;
use serde::{Deserialize, Serialize};

pub use super::types::{Autopilot, MissionType};

/// The raw fields of one MISSION_ITEM_INT (what the protocol code sees).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ItemInt {
    /// Sequence number, from 0 without gaps.
    pub seq: u16,
    /// MAV_FRAME.
    pub frame: u8,
    /// MAV_CMD.
    pub command: u16,
    /// 1 for the current item.
    pub current: u8,
    /// 1 to continue automatically.
    pub autocontinue: u8,
    /// param1–param4.
    pub params: [f32; 4],
    /// Latitude degE7 (or param5 as integer).
    pub x: i32,
    /// Longitude degE7 (or param6).
    pub y: i32,
    /// Altitude metres (param7).
    pub z: f32,
    /// Mission type.
    pub mission_type: MissionType,
}

/// Degrees → degE7, rounded to nearest. **The** conversion; nothing else multiplies by 1e7.
pub fn deg_to_e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}

/// degE7 → degrees.
pub fn e7_to_deg(e7: i32) -> f64 {
    e7 as f64 / 1e7
}

/// MAV_MISSION_RESULT name without the `MAV_MISSION_` prefix, by wire value.
pub fn result_name(value: u8) -> String {
    const NAMES: [&str; 16] = [
        "ACCEPTED",
        "ERROR",
        "UNSUPPORTED_FRAME",
        "UNSUPPORTED",
        "NO_SPACE",
        "INVALID",
        "INVALID_PARAM1",
        "INVALID_PARAM2",
        "INVALID_PARAM3",
        "INVALID_PARAM4",
        "INVALID_PARAM5_X",
        "INVALID_PARAM6_Y",
        "INVALID_PARAM7",
        "INVALID_SEQUENCE",
        "DENIED",
        "OPERATION_CANCELLED",
    ];
    NAMES
        .get(value as usize)
        .map(|s| s.to_string())
        .unwrap_or_else(|| format!("RESULT_{value}"))
}

/// The `_INT` twin of a non-INT global frame (3→6, 0→5, 10→11); other frames unchanged.
pub fn int_frame(frame: u8) -> u8 {
    match frame {
        0 => 5,
        3 => 6,
        10 => 11,
        f => f,
    }
}

/// The non-INT twin of an `_INT` global frame (6→3, 5→0, 11→10); other frames unchanged.
pub fn non_int_frame(frame: u8) -> u8 {
    match frame {
        5 => 0,
        6 => 3,
        11 => 10,
        f => f,
    }
}

fn bad(msg: impl Into<String>) -> LinkError {
    LinkError::BadInput(msg.into())
}

fn check_latlon(what: &str, lat: f64, lon: f64) -> Result<(), LinkError> {
    if !lat.is_finite() || !lon.is_finite() || lat.abs() > 90.0 || lon.abs() > 180.0 {
        return Err(bad(format!(
            "{what}: position ({lat}, {lon}) is not a valid lat/lon"
        )));
    }
    Ok(())
}

fn item_from_mission_item(
    it: &MissionItem,
    seq: u16,
    ap: Autopilot,
    m: &Mission,
) -> Result<ItemInt, LinkError> {
    let what = format!("mission item {seq} (command {})", it.command);
    let frame = match it.frame {
        0 | 3 | 10 => int_frame(it.frame),
        5 | 6 | 11 => it.frame,
        MAV_FRAME_MISSION => MAV_FRAME_MISSION,
        f => return Err(bad(format!("{what}: unsupported frame {f}"))),
    };
    if frame == 11 && ap == Autopilot::Px4 {
        return Err(bad(format!(
            "{what}: PX4 does not support terrain-relative frames (MAV_FRAME_GLOBAL_TERRAIN_ALT); \
             use --frame relative or amsl"
        )));
    }
    if let Some(p) = it.params.iter().find(|p| p.is_infinite()) {
        return Err(bad(format!("{what}: param {p} is infinite")));
    }
    let positional = frame != MAV_FRAME_MISSION;
    if positional {
        check_latlon(&what, it.lat_deg, it.lon_deg)?;
        if !it.alt_m.is_finite() {
            return Err(bad(format!("{what}: altitude {} is not finite", it.alt_m)));
        }
        // Ceiling: altitude above the reference must not exceed the mission's ceiling.
        let above = if frame == 5 {
            it.alt_m - m.home.alt_m
        } else {
            it.alt_m
        };
        if m.ceiling_m.is_finite() && above > m.ceiling_m + 1e-6 {
            return Err(bad(format!(
                "{what}: altitude {above:.2} m above {} exceeds the {:.1} m ceiling",
                if frame == 5 { "home" } else { "the reference" },
                m.ceiling_m
            )));
        }
    } else if !(it.lat_deg.is_finite() && it.lon_deg.is_finite() && it.alt_m.is_finite()) {
        return Err(bad(format!("{what}: x/y/z must be finite")));
    }
    Ok(ItemInt {
        seq,
        frame,
        command: it.command,
        current: 0,
        autocontinue: it.autocontinue as u8,
        params: it.params.map(|p| p as f32),
        x: deg_to_e7(it.lat_deg),
        y: deg_to_e7(it.lon_deg),
        z: it.alt_m as f32,
        mission_type: MissionType::Mission,
    })
}

/// Mission → wire items for MISSION_TYPE_MISSION, with the autopilot's conventions.
pub fn mission_items(m: &Mission, ap: Autopilot) -> Result<Vec<ItemInt>, LinkError> {
    if m.items.is_empty() {
        return Err(bad("the mission has no items"));
    }
    let mut out = Vec::with_capacity(m.items.len() + 1);
    if ap.has_home_item() {
        check_latlon("home", m.home.lat_deg, m.home.lon_deg)?;
        if !m.home.alt_m.is_finite() {
            return Err(bad("home altitude is not finite"));
        }
        out.push(ItemInt {
            seq: 0,
            frame: 5,
            command: cmd::NAV_WAYPOINT,
            current: 0,
            autocontinue: 1,
            params: [0.0; 4],
            x: deg_to_e7(m.home.lat_deg),
            y: deg_to_e7(m.home.lon_deg),
            z: m.home.alt_m as f32,
            mission_type: MissionType::Mission,
        });
    }
    for it in &m.items {
        let seq = u16::try_from(out.len()).map_err(|_| bad("more than 65535 items"))?;
        out.push(item_from_mission_item(it, seq, ap, m)?);
    }
    out[0].current = 1;
    validate(&out, MissionType::Mission, ap)?;
    Ok(out)
}

/// Fence polygons → wire items for MISSION_TYPE_FENCE (5001/5002 vertices, param1 = count).
pub fn fence_items(m: &Mission, ap: Autopilot) -> Result<Vec<ItemInt>, LinkError> {
    let mut out = Vec::new();
    for (pi, poly) in m.fence.iter().enumerate() {
        if poly.vertices.len() < 3 {
            return Err(bad(format!(
                "fence polygon {pi} has {} vertices (at least 3 needed)",
                poly.vertices.len()
            )));
        }
        let command = if poly.inclusion {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
        } else {
            cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        };
        for &(lat, lon) in &poly.vertices {
            check_latlon(&format!("fence polygon {pi}"), lat, lon)?;
            let seq = u16::try_from(out.len()).map_err(|_| bad("more than 65535 fence items"))?;
            out.push(ItemInt {
                seq,
                frame: 5,
                command,
                current: 0,
                autocontinue: 0,
                params: [poly.vertices.len() as f32, 0.0, 0.0, 0.0],
                x: deg_to_e7(lat),
                y: deg_to_e7(lon),
                z: 0.0,
                mission_type: MissionType::Fence,
            });
        }
    }
    validate(&out, MissionType::Fence, ap)?;
    Ok(out)
}

/// Rally points → wire items for MISSION_TYPE_RALLY (5100, frame 6).
pub fn rally_items(m: &Mission, ap: Autopilot) -> Result<Vec<ItemInt>, LinkError> {
    let mut out = Vec::new();
    for (i, p) in m.rally.iter().enumerate() {
        check_latlon(&format!("rally point {i}"), p.lat_deg, p.lon_deg)?;
        if !p.alt_m.is_finite() {
            return Err(bad(format!("rally point {i}: altitude is not finite")));
        }
        out.push(ItemInt {
            seq: i as u16,
            frame: 6,
            command: cmd::NAV_RALLY_POINT,
            current: 0,
            autocontinue: 0,
            params: [0.0; 4],
            x: deg_to_e7(p.lat_deg),
            y: deg_to_e7(p.lon_deg),
            z: p.alt_m as f32,
            mission_type: MissionType::Rally,
        });
    }
    validate(&out, MissionType::Rally, ap)?;
    Ok(out)
}

/// Checks wire items before any I/O: contiguous seq from 0, one mission type, exactly one
/// current item for missions (none for fence/rally), `_INT` or MISSION frames, frames the
/// autopilot accepts, finite values, commands the dialect knows.
pub fn validate(items: &[ItemInt], ty: MissionType, ap: Autopilot) -> Result<(), LinkError> {
    if ty == MissionType::All {
        return Err(bad("mission type ALL can only be cleared"));
    }
    let mut currents = 0;
    for (i, it) in items.iter().enumerate() {
        let what = format!("{ty} item {i}");
        if it.seq as usize != i {
            return Err(bad(format!(
                "{what}: seq {} (sequence must be 0..n)",
                it.seq
            )));
        }
        if it.mission_type != ty {
            return Err(bad(format!(
                "{what}: mission type {} in a {ty} upload",
                it.mission_type
            )));
        }
        match it.current {
            0 => {}
            1 => currents += 1,
            c => return Err(bad(format!("{what}: current = {c} (only 0 or 1 allowed)"))),
        }
        if !matches!(it.frame, 2 | 5 | 6 | 11) {
            return Err(bad(format!(
                "{what}: frame {} (only MISSION 2 and the INT frames 5/6/11 go on the wire)",
                it.frame
            )));
        }
        if it.frame == 11 && ap == Autopilot::Px4 {
            return Err(bad(format!("{what}: PX4 does not support terrain frames")));
        }
        if it.params.iter().any(|p| p.is_infinite()) || !it.z.is_finite() {
            return Err(bad(format!("{what}: non-finite value")));
        }
        if MavCmd::from_u16(it.command).is_none() {
            return Err(bad(format!("{what}: unknown MAV_CMD {}", it.command)));
        }
    }
    let want = if ty == MissionType::Mission && !items.is_empty() {
        1
    } else {
        0
    };
    if currents != want {
        return Err(bad(format!(
            "{ty}: {currents} items marked current (exactly {want} expected)"
        )));
    }
    Ok(())
}

/// A MISSION_ITEM_INT message for `it`, addressed to the target.
pub fn item_message(it: &ItemInt, target_system: u8, target_component: u8) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: it.params[0],
        param2: it.params[1],
        param3: it.params[2],
        param4: it.params[3],
        x: it.x,
        y: it.y,
        z: it.z,
        seq: it.seq,
        // validate() has checked the command; unknown commands cannot reach the wire.
        command: MavCmd::from_u16(it.command).unwrap_or(MavCmd::MAV_CMD_NAV_WAYPOINT),
        target_system,
        target_component,
        frame: MavFrame::from_u8(it.frame).unwrap_or(MavFrame::MAV_FRAME_MISSION),
        current: it.current,
        autocontinue: it.autocontinue,
        mission_type: it.mission_type.to_mav(),
    })
}

/// The item carried by a received MISSION_ITEM_INT.
pub fn from_item_int(d: &MISSION_ITEM_INT_DATA) -> ItemInt {
    ItemInt {
        seq: d.seq,
        frame: d.frame as u8,
        command: d.command as u16,
        current: d.current,
        autocontinue: d.autocontinue,
        params: [d.param1, d.param2, d.param3, d.param4],
        x: d.x,
        y: d.y,
        z: d.z,
        mission_type: MissionType::from_mav(d.mission_type).unwrap_or(MissionType::Mission),
    }
}

/// The item carried by a received legacy MISSION_ITEM (float degrees in x/y for global frames).
pub fn from_item_float(d: &MISSION_ITEM_DATA) -> ItemInt {
    let global = matches!(d.frame as u8, 0 | 3 | 5 | 6 | 10 | 11);
    let (x, y) = if global {
        (deg_to_e7(d.x as f64), deg_to_e7(d.y as f64))
    } else {
        (d.x as i32, d.y as i32)
    };
    ItemInt {
        seq: d.seq,
        frame: d.frame as u8,
        command: d.command as u16,
        current: d.current,
        autocontinue: d.autocontinue,
        params: [d.param1, d.param2, d.param3, d.param4],
        x,
        y,
        z: d.z,
        mission_type: MissionType::from_mav(d.mission_type).unwrap_or(MissionType::Mission),
    }
}

/// `it` as a legacy MISSION_ITEM (float degrees in x/y for global frames), the inverse of
/// [`from_item_float`]; for vehicles and tests that answer with the deprecated message.
#[allow(deprecated)]
pub fn legacy_item_message(it: &ItemInt, target_system: u8, target_component: u8) -> MavMessage {
    let global = matches!(it.frame, 0 | 3 | 5 | 6 | 10 | 11);
    let (x, y) = if global {
        (e7_to_deg(it.x) as f32, e7_to_deg(it.y) as f32)
    } else {
        (it.x as f32, it.y as f32)
    };
    MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
        param1: it.params[0],
        param2: it.params[1],
        param3: it.params[2],
        param4: it.params[3],
        x,
        y,
        z: it.z,
        seq: it.seq,
        command: MavCmd::from_u16(it.command).unwrap_or(MavCmd::MAV_CMD_NAV_WAYPOINT),
        target_system,
        target_component,
        frame: MavFrame::from_u8(it.frame).unwrap_or(MavFrame::MAV_FRAME_MISSION),
        current: it.current,
        autocontinue: it.autocontinue,
        mission_type: it.mission_type.to_mav(),
    })
}

/// Best-effort inverse of [`mission_items`]/[`fence_items`]/[`rally_items`]: builds a
/// [`Mission`] from downloaded items (for `riskroute download`). ArduPilot's seq 0 becomes the
/// home; the ceiling is the highest altitude found (0 if none); cruise speed comes from the first
/// DO_CHANGE_SPEED (0 if none).
pub fn items_to_mission(
    mission: &[ItemInt],
    fence: &[ItemInt],
    rally: &[ItemInt],
    ap: Autopilot,
) -> Mission {
    let mut home = crate::geo::LatLonAlt {
        lat_deg: 0.0,
        lon_deg: 0.0,
        alt_m: 0.0,
    };
    let mut rest = mission;
    if ap.has_home_item() && !mission.is_empty() {
        let h = &mission[0];
        home = crate::geo::LatLonAlt {
            lat_deg: e7_to_deg(h.x),
            lon_deg: e7_to_deg(h.y),
            alt_m: h.z as f64,
        };
        rest = &mission[1..];
    }
    let mut frame = AltFrame::Relative;
    let mut ceiling: f64 = 0.0;
    let mut speed = 0.0;
    let items: Vec<MissionItem> = rest
        .iter()
        .map(|it| {
            let nf = non_int_frame(it.frame);
            let positional = it.frame != MAV_FRAME_MISSION;
            if positional {
                frame = match nf {
                    0 => AltFrame::Amsl,
                    10 => AltFrame::Terrain,
                    _ => AltFrame::Relative,
                };
                ceiling = ceiling.max(it.z as f64);
            }
            if it.command == cmd::DO_CHANGE_SPEED && speed == 0.0 {
                speed = it.params[1] as f64;
            }
            MissionItem {
                command: it.command,
                frame: nf,
                params: it.params.map(|p| p as f64),
                lat_deg: if positional {
                    e7_to_deg(it.x)
                } else {
                    it.x as f64
                },
                lon_deg: if positional {
                    e7_to_deg(it.y)
                } else {
                    it.y as f64
                },
                alt_m: it.z as f64,
                autocontinue: it.autocontinue != 0,
            }
        })
        .collect();
    let mut polys: Vec<crate::mission::FencePolygon> = Vec::new();
    let mut left = 0usize;
    for it in fence {
        let inclusion = match it.command {
            cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION => true,
            cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => false,
            _ => continue,
        };
        if left == 0 {
            polys.push(crate::mission::FencePolygon {
                inclusion,
                vertices: Vec::new(),
            });
            left = it.params[0].max(1.0) as usize;
        }
        if let Some(p) = polys.last_mut() {
            p.vertices.push((e7_to_deg(it.x), e7_to_deg(it.y)));
        }
        left -= 1;
    }
    let rally = rally
        .iter()
        .filter(|it| it.command == cmd::NAV_RALLY_POINT)
        .map(|it| crate::geo::LatLonAlt {
            lat_deg: e7_to_deg(it.x),
            lon_deg: e7_to_deg(it.y),
            alt_m: it.z as f64,
        })
        .collect();
    Mission {
        home,
        items,
        frame,
        ceiling_m: ceiling,
        cruise_speed_mps: speed,
        fence: polys,
        rally,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geo::LatLonAlt;
    use crate::mission::FencePolygon;

    pub(crate) fn sample_mission(n: usize) -> Mission {
        let mut items = vec![MissionItem {
            command: cmd::NAV_TAKEOFF,
            frame: 3,
            params: [0.0, 0.0, 0.0, f64::NAN],
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_m: 30.0,
            autocontinue: true,
        }];
        for i in 1..n.max(2) - 1 {
            items.push(MissionItem {
                command: cmd::NAV_WAYPOINT,
                frame: 3,
                params: [0.0, 2.0, 0.0, f64::NAN],
                lat_deg: 47.397742 + i as f64 * 1.234_567_8e-5,
                lon_deg: 8.545594 + i as f64 * 2.345_678_9e-5,
                alt_m: 30.0 + (i % 50) as f64 * 1.237,
                autocontinue: true,
            });
        }
        items.push(MissionItem {
            command: cmd::NAV_LAND,
            frame: 3,
            params: [0.0; 4],
            lat_deg: 47.3979,
            lon_deg: 8.5461,
            alt_m: 0.0,
            autocontinue: true,
        });
        Mission {
            home: LatLonAlt {
                lat_deg: 47.397742,
                lon_deg: 8.545594,
                alt_m: 488.0,
            },
            items,
            frame: AltFrame::Relative,
            ceiling_m: 120.0,
            cruise_speed_mps: 10.0,
            fence: vec![
                FencePolygon {
                    inclusion: true,
                    vertices: vec![(47.39, 8.54), (47.40, 8.54), (47.40, 8.55), (47.39, 8.55)],
                },
                FencePolygon {
                    inclusion: false,
                    vertices: vec![(47.395, 8.545), (47.396, 8.545), (47.396, 8.546)],
                },
            ],
            rally: vec![LatLonAlt {
                lat_deg: 47.398,
                lon_deg: 8.546,
                alt_m: 40.0,
            }],
        }
    }

    #[test]
    fn ardupilot_gets_home_at_seq0_and_int_frames() {
        let m = sample_mission(5);
        let it = mission_items(&m, Autopilot::ArduPilot).unwrap();
        assert_eq!(it.len(), 6);
        assert_eq!(it[0].command, cmd::NAV_WAYPOINT);
        assert_eq!(it[0].x, 473_977_420);
        assert_eq!(it[0].current, 1);
        assert!(it[1..].iter().all(|i| i.frame == 6 && i.current == 0));
        let px = mission_items(&m, Autopilot::Px4).unwrap();
        assert_eq!(px.len(), 5);
        assert_eq!(px[0].command, cmd::NAV_TAKEOFF);
        assert_eq!(px[0].current, 1);
    }

    #[test]
    fn degree_conversion_rounds() {
        assert_eq!(deg_to_e7(8.5455941), 85_455_941);
        assert_eq!(deg_to_e7(-33.86785), -338_678_500);
        assert_eq!(deg_to_e7(179.99999999), 1_800_000_000);
    }

    #[test]
    fn terrain_refused_for_px4_only() {
        let mut m = sample_mission(4);
        for i in &mut m.items {
            i.frame = 10;
        }
        m.frame = AltFrame::Terrain;
        let e = mission_items(&m, Autopilot::Px4).unwrap_err();
        assert!(e.to_string().contains("PX4"), "{e}");
        assert_eq!(e.exit_code(), 2);
        let ap = mission_items(&m, Autopilot::ArduPilot).unwrap();
        assert!(ap[1..].iter().all(|i| i.frame == 11));
    }

    #[test]
    fn validation_catches_bad_input() {
        let m = sample_mission(4);
        let good = mission_items(&m, Autopilot::Px4).unwrap();
        let mut gap = good.clone();
        gap[2].seq = 5;
        assert!(validate(&gap, MissionType::Mission, Autopilot::Px4).is_err());
        let mut two = good.clone();
        two[2].current = 1;
        assert!(validate(&two, MissionType::Mission, Autopilot::Px4).is_err());
        let mut none = good.clone();
        none[0].current = 0;
        assert!(validate(&none, MissionType::Mission, Autopilot::Px4).is_err());
        let mut frame = good.clone();
        frame[1].frame = 3;
        assert!(validate(&frame, MissionType::Mission, Autopilot::Px4).is_err());
        let mut inf = good.clone();
        inf[1].params[0] = f32::INFINITY;
        assert!(validate(&inf, MissionType::Mission, Autopilot::Px4).is_err());
        let mut high = m.clone();
        high.items[1].alt_m = 121.0;
        assert!(mission_items(&high, Autopilot::Px4)
            .unwrap_err()
            .to_string()
            .contains("ceiling"));
        let mut nanpos = m.clone();
        nanpos.items[1].lat_deg = f64::NAN;
        assert!(mission_items(&nanpos, Autopilot::Px4).is_err());
        let mut empty = m.clone();
        empty.items.clear();
        assert!(mission_items(&empty, Autopilot::Px4).is_err());
    }

    #[test]
    fn fence_and_rally_items() {
        let m = sample_mission(3);
        let f = fence_items(&m, Autopilot::Px4).unwrap();
        assert_eq!(f.len(), 7);
        assert!(f[..4]
            .iter()
            .all(|i| i.command == 5001 && i.params[0] == 4.0));
        assert!(f[4..]
            .iter()
            .all(|i| i.command == 5002 && i.params[0] == 3.0));
        assert!(f
            .iter()
            .all(|i| i.mission_type == MissionType::Fence && i.current == 0));
        let r = rally_items(&m, Autopilot::Px4).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].command, 5100);
        let mut small = m.clone();
        small.fence[1].vertices.pop();
        assert!(fence_items(&small, Autopilot::Px4).is_err());
    }

    #[test]
    fn items_to_mission_round_trips() {
        let m = sample_mission(6);
        let ap = Autopilot::ArduPilot;
        let back = items_to_mission(
            &mission_items(&m, ap).unwrap(),
            &fence_items(&m, ap).unwrap(),
            &rally_items(&m, ap).unwrap(),
            ap,
        );
        assert_eq!(back.items.len(), m.items.len());
        assert_eq!(back.fence, m.fence);
        assert!((back.home.alt_m - 488.0).abs() < 1e-9);
        assert!((back.items[2].lat_deg - m.items[2].lat_deg).abs() < 1e-7);
        assert_eq!(back.rally.len(), 1);
    }
}
