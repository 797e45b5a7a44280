//! Mission items: the one value every writer (.plan, .waypoints, GeoJSON) and the uploader read.
//!
//! Positions are WGS84 degrees and metres here; conversion to MAVLink wire units (degE7) happens
//! in exactly one place, in the link layer.

use crate::geo::LatLonAlt;
use serde::{Deserialize, Serialize};

pub mod build;
pub mod check;
pub mod clearance;
#[cfg(test)]
mod invariants_tests;

/// MAV_CMD values used by riskroute.
pub mod cmd {
    /// MAV_CMD_NAV_WAYPOINT.
    pub const NAV_WAYPOINT: u16 = 16;
    /// MAV_CMD_NAV_RETURN_TO_LAUNCH.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// MAV_CMD_NAV_LAND.
    pub const NAV_LAND: u16 = 21;
    /// MAV_CMD_NAV_TAKEOFF.
    pub const NAV_TAKEOFF: u16 = 22;
    /// MAV_CMD_DO_CHANGE_SPEED.
    pub const DO_CHANGE_SPEED: u16 = 178;
    /// MAV_CMD_NAV_FENCE_RETURN_POINT.
    pub const NAV_FENCE_RETURN_POINT: u16 = 5000;
    /// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION.
    pub const NAV_FENCE_POLYGON_VERTEX_INCLUSION: u16 = 5001;
    /// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION.
    pub const NAV_FENCE_POLYGON_VERTEX_EXCLUSION: u16 = 5002;
    /// MAV_CMD_NAV_RALLY_POINT.
    pub const NAV_RALLY_POINT: u16 = 5100;

    /// The MAV_CMD name without its `MAV_CMD_` prefix (`NAV_WAYPOINT`), or `CMD_<n>`.
    pub fn name(command: u16) -> std::borrow::Cow<'static, str> {
        match command {
            NAV_WAYPOINT => "NAV_WAYPOINT".into(),
            NAV_RETURN_TO_LAUNCH => "NAV_RETURN_TO_LAUNCH".into(),
            NAV_LAND => "NAV_LAND".into(),
            NAV_TAKEOFF => "NAV_TAKEOFF".into(),
            DO_CHANGE_SPEED => "DO_CHANGE_SPEED".into(),
            NAV_FENCE_RETURN_POINT => "NAV_FENCE_RETURN_POINT".into(),
            NAV_FENCE_POLYGON_VERTEX_INCLUSION => "NAV_FENCE_POLYGON_VERTEX_INCLUSION".into(),
            NAV_FENCE_POLYGON_VERTEX_EXCLUSION => "NAV_FENCE_POLYGON_VERTEX_EXCLUSION".into(),
            NAV_RALLY_POINT => "NAV_RALLY_POINT".into(),
            n => format!("CMD_{n}").into(),
        }
    }
}

/// The altitude reference of a mission (SPEC §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AltFrame {
    /// Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT = 3 / _INT = 6). The default.
    #[default]
    Relative,
    /// Above the terrain beneath (MAV_FRAME_GLOBAL_TERRAIN_ALT = 10 / _INT = 11).
    Terrain,
    /// Above mean sea level (MAV_FRAME_GLOBAL = 0 / _INT = 5).
    Amsl,
}

impl AltFrame {
    /// How the vehicle's altitude varies along a leg flown in this frame: it keeps its height
    /// above the terrain in the terrain frame, and flies a straight AMSL line in the others.
    pub fn vertical(self) -> crate::waypoints::Vertical {
        match self {
            AltFrame::Terrain => crate::waypoints::Vertical::AboveGround,
            AltFrame::Relative | AltFrame::Amsl => crate::waypoints::Vertical::Amsl,
        }
    }

    /// The frame of a non-INT MAV_FRAME number (3, 10, 0), if it is one of the three.
    pub fn from_mav_frame(frame: u8) -> Option<AltFrame> {
        match frame {
            3 => Some(AltFrame::Relative),
            10 => Some(AltFrame::Terrain),
            0 => Some(AltFrame::Amsl),
            _ => None,
        }
    }

    /// The lowercase name (`relative`, `terrain`, `amsl`), as the CLI and `.plan` use it.
    pub fn name(self) -> &'static str {
        match self {
            AltFrame::Relative => "relative",
            AltFrame::Terrain => "terrain",
            AltFrame::Amsl => "amsl",
        }
    }

    /// The non-INT MAV_FRAME number (as `.plan` and `.waypoints` files carry it).
    pub fn mav_frame(self) -> u8 {
        match self {
            AltFrame::Relative => 3,
            AltFrame::Terrain => 10,
            AltFrame::Amsl => 0,
        }
    }

    /// The `_INT` MAV_FRAME twin (as MISSION_ITEM_INT carries it).
    pub fn mav_frame_int(self) -> u8 {
        match self {
            AltFrame::Relative => 6,
            AltFrame::Terrain => 11,
            AltFrame::Amsl => 5,
        }
    }

    /// QGroundControl's AltitudeMode (1 Relative, 2 Absolute, 4 TerrainFrame).
    pub fn qgc_altitude_mode(self) -> u8 {
        match self {
            AltFrame::Relative => 1,
            AltFrame::Terrain => 4,
            AltFrame::Amsl => 2,
        }
    }
}

/// MAV_FRAME_MISSION: the frame of items without a position (e.g. DO_CHANGE_SPEED).
pub const MAV_FRAME_MISSION: u8 = 2;

/// One mission item, in file units (degrees, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MissionItem {
    /// MAV_CMD.
    pub command: u16,
    /// Non-INT MAV_FRAME number (3, 10, 0, or 2 for items without a position).
    pub frame: u8,
    /// params 1–4 (NaN = "unset", written as `null` in `.plan`).
    pub params: [f64; 4],
    /// Latitude, degrees (0 for items without a position).
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude in the item's frame, metres.
    pub alt_m: f64,
    /// Continue to the next item automatically.
    pub autocontinue: bool,
}

impl MissionItem {
    /// True when the command carries a position/altitude (NAV_* commands with x/y/z).
    pub fn has_position(&self) -> bool {
        matches!(
            self.command,
            cmd::NAV_WAYPOINT | cmd::NAV_TAKEOFF | cmd::NAV_LAND
        )
    }
}

/// A fence polygon, vertices as (lat, lon) degrees, clockwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FencePolygon {
    /// Inclusion (true) or exclusion (false).
    pub inclusion: bool,
    /// Vertices (lat_deg, lon_deg), not closed (first ≠ last).
    pub vertices: Vec<(f64, f64)>,
}

/// A complete mission: items, home, fence and rally points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mission {
    /// Planned home: the start column on the ground, altitude AMSL.
    pub home: LatLonAlt,
    /// Items in order (home is *not* among them; ArduPilot's seq-0 home is added by the uploader).
    pub items: Vec<MissionItem>,
    /// Altitude frame of the positional items.
    pub frame: AltFrame,
    /// Ceiling above ground, metres, that every item respects.
    pub ceiling_m: f64,
    /// Cruise speed, m/s.
    pub cruise_speed_mps: f64,
    /// Geofence polygons (grid boundary inclusion, no-fly exclusions).
    pub fence: Vec<FencePolygon>,
    /// Rally points (altitude relative to home).
    pub rally: Vec<LatLonAlt>,
}

fn same_f64(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

impl MissionItem {
    /// Equality that treats NaN params (the "unset" value) as equal to each other.
    pub fn same_as(&self, o: &MissionItem) -> bool {
        self.command == o.command
            && self.frame == o.frame
            && self
                .params
                .iter()
                .zip(&o.params)
                .all(|(&a, &b)| same_f64(a, b))
            && same_f64(self.lat_deg, o.lat_deg)
            && same_f64(self.lon_deg, o.lon_deg)
            && same_f64(self.alt_m, o.alt_m)
            && self.autocontinue == o.autocontinue
    }
}

impl Mission {
    /// Equality that treats NaN params as equal (`==` cannot: NaN ≠ NaN). Used by round-trip
    /// tests and by read-back verification.
    pub fn same_as(&self, o: &Mission) -> bool {
        self.home == o.home
            && self.items.len() == o.items.len()
            && self.items.iter().zip(&o.items).all(|(a, b)| a.same_as(b))
            && self.frame == o.frame
            && same_f64(self.ceiling_m, o.ceiling_m)
            && same_f64(self.cruise_speed_mps, o.cruise_speed_mps)
            && self.fence == o.fence
            && self.rally == o.rally
    }

    /// AMSL altitude of a positional item when the frame allows it without terrain data
    /// (relative: home + alt; amsl: alt); None for the terrain frame or items without a position.
    pub fn item_amsl(&self, item: &MissionItem) -> Option<f64> {
        if !item.has_position() {
            return None;
        }
        match AltFrame::from_mav_frame(item.frame)? {
            AltFrame::Relative => Some(self.home.alt_m + item.alt_m),
            AltFrame::Amsl => Some(item.alt_m),
            AltFrame::Terrain => None,
        }
    }
}
