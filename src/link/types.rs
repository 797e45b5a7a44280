//! The two small vocabularies every layer of the link shares: which list a transfer is about
//! ([`MissionType`]) and whose conventions the vehicle follows ([`Autopilot`]). They depend on
//! nothing else in the link, so [`super::error`] and [`super::proto`] can both use them without
//! depending on each other.

use mavlink::dialects::common::MavMissionType;
use serde::{Deserialize, Serialize};
use std::fmt;

/// MAV_MISSION_TYPE of a transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MissionType {
    /// MAV_MISSION_TYPE_MISSION (0).
    Mission,
    /// MAV_MISSION_TYPE_FENCE (1).
    Fence,
    /// MAV_MISSION_TYPE_RALLY (2).
    Rally,
    /// MAV_MISSION_TYPE_ALL (255), only for clearing.
    All,
}

impl MissionType {
    /// Wire value.
    pub fn to_mav(self) -> MavMissionType {
        match self {
            MissionType::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            MissionType::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            MissionType::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
            MissionType::All => MavMissionType::MAV_MISSION_TYPE_ALL,
        }
    }

    /// From the wire value (None for values we do not know).
    pub fn from_mav(t: MavMissionType) -> Option<Self> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(MissionType::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(MissionType::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(MissionType::Rally),
            MavMissionType::MAV_MISSION_TYPE_ALL => Some(MissionType::All),
        }
    }
}

impl fmt::Display for MissionType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MissionType::Mission => "mission",
            MissionType::Fence => "fence",
            MissionType::Rally => "rally",
            MissionType::All => "all",
        })
    }
}

/// Which autopilot conventions to follow, from HEARTBEAT.autopilot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Autopilot {
    /// MAV_AUTOPILOT_ARDUPILOTMEGA (3): home at seq 0, legacy MISSION_REQUEST, non-INT read-back.
    ArduPilot,
    /// MAV_AUTOPILOT_PX4 (12): no home item, no terrain frames.
    Px4,
    /// Anything else: MAVLink spec behaviour, no home item.
    Generic,
}

impl Autopilot {
    /// From HEARTBEAT.autopilot.
    pub fn from_heartbeat(ap: mavlink::dialects::common::MavAutopilot) -> Self {
        use mavlink::dialects::common::MavAutopilot as A;
        match ap {
            A::MAV_AUTOPILOT_ARDUPILOTMEGA => Autopilot::ArduPilot,
            A::MAV_AUTOPILOT_PX4 => Autopilot::Px4,
            _ => Autopilot::Generic,
        }
    }

    /// ArduPilot keeps the home position as mission item 0.
    pub fn has_home_item(self) -> bool {
        self == Autopilot::ArduPilot
    }
}

impl fmt::Display for Autopilot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Autopilot::ArduPilot => "ArduPilot",
            Autopilot::Px4 => "PX4",
            Autopilot::Generic => "generic autopilot",
        })
    }
}
