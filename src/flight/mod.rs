//! Flight time of a mission as the autopilot flies it, and the endurance check (issue 11).
//!
//! The estimate goes item by item over a [`Mission`] (built by riskroute or read from a `.plan`)
//! and flies each leg with the autopilot's own navigation: [`ardupilot`] re-traces ArduCopter's
//! AUTO mode (S-curve legs blended at the corners, takeoff, LAND), [`px4`] PX4's multicopter
//! mission (jerk-limited legs, corner speed, stops where the altitude changes). Their
//! parameters default to the autopilots' documented defaults and can be overridden per UAV
//! profile (`[<profile>.nav.ardupilot]`, `[uav.nav.px4]`, …; see `missions/README.md`).
//!
//! The estimate is the **airborne time**: from lift-off to touchdown. Arming, spool-up and the
//! disarm delay on the ground are not in it. [`endurance`] compares it with the UAV's endurance
//! less its reserve.
//!
//! No I/O here; positions come from the mission (home is the frame origin).

pub mod ardupilot;
pub mod bound;
pub mod endurance;
mod jerk;
pub mod px4;
pub mod scurve;

#[cfg(test)]
mod recorded_tests;

use crate::geo::GeoFrame;
use crate::mission::{cmd, AltFrame, Mission};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The autopilot whose navigation the estimate models (`flight_time_autopilot` in the UAV
/// profile). ArduPilot by default: riskroute's `.plan` files are written for ArduPilot
/// (`firmwareType` 3), and the recorded SITL flight the model is checked against is ArduCopter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Autopilot {
    /// ArduCopter (AUTO mode).
    #[default]
    ArduPilot,
    /// PX4 multicopter (mission mode).
    Px4,
}

impl Autopilot {
    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            Autopilot::ArduPilot => "ArduPilot",
            Autopilot::Px4 => "PX4",
        }
    }
}

/// Navigation parameters of both autopilots (`[<profile>.nav]`): each table holds that
/// autopilot's parameters, named after them with their unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct NavParams {
    /// ArduCopter parameters.
    pub ardupilot: ardupilot::ArduCopterNav,
    /// PX4 parameters.
    pub px4: px4::Px4Nav,
}

impl NavParams {
    /// Check every parameter against the range its autopilot documents; the error names the key
    /// (`nav.ardupilot.wpnav_speed_cms = 0: must be in [20, 2000]`).
    pub fn validate(&self) -> Result<(), String> {
        self.ardupilot
            .validate()
            .map_err(|e| format!("nav.ardupilot.{e}"))?;
        self.px4.validate().map_err(|e| format!("nav.px4.{e}"))
    }
}

/// When one mission item is done, as the autopilot reports it (MISSION_ITEM_REACHED).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ItemTime {
    /// Index in `Mission::items` (0-based; ArduPilot's seq is index + 1).
    pub index: usize,
    /// MAV_CMD.
    pub command: u16,
    /// Seconds after lift-off.
    pub reached_s: f64,
}

/// The estimated flight of a mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightEstimate {
    /// Autopilot modelled.
    pub autopilot: Autopilot,
    /// Lift-off to touchdown, s.
    pub airborne_s: f64,
    /// Lift-off to the takeoff altitude, s.
    pub takeoff_s: f64,
    /// Start of the final descent to touchdown, s.
    pub landing_s: f64,
    /// Length of the flown legs (takeoff and landing included), m.
    pub distance_m: f64,
    /// Per positional item: when it is reached.
    pub items: Vec<ItemTime>,
}

/// Why no flight time can be given for a mission.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FlightTimeError {
    /// The first positional item is not a takeoff.
    #[error("flight time: the mission does not start with NAV_TAKEOFF (item {} is {}): the airborne time counts from the takeoff", index + 1, cmd::name(*command))]
    NoTakeoff {
        /// Item index.
        index: usize,
        /// Its MAV_CMD.
        command: u16,
    },
    /// The mission has no landing or return.
    #[error("flight time: the mission does not end with NAV_LAND or NAV_RETURN_TO_LAUNCH, so the time in the air after the last waypoint is unknown")]
    NoLanding,
    /// An item after the landing.
    #[error("flight time: item {} ({}) follows the {} of item {}: the flight ends there", index + 1, cmd::name(*command), cmd::name(*end_command), end + 1)]
    AfterLanding {
        /// Item index.
        index: usize,
        /// Its MAV_CMD.
        command: u16,
        /// Index of the landing item.
        end: usize,
        /// Landing MAV_CMD.
        end_command: u16,
    },
    /// A navigation command the model does not know.
    #[error("flight time: item {} ({}) is not a command the flight-time model knows (NAV_TAKEOFF, NAV_WAYPOINT, DO_CHANGE_SPEED, NAV_LAND, NAV_RETURN_TO_LAUNCH)", index + 1, cmd::name(*command))]
    Unsupported {
        /// Item index.
        index: usize,
        /// Its MAV_CMD.
        command: u16,
    },
    /// A position or parameter that is not a finite number.
    #[error("flight time: item {} ({}): {what} is not a finite number", index + 1, cmd::name(*command))]
    NotFinite {
        /// Item index.
        index: usize,
        /// Its MAV_CMD.
        command: u16,
        /// Which value.
        what: &'static str,
    },
}

/// What a DO_CHANGE_SPEED changes (its param1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedKind {
    /// 0 airspeed, 1 ground speed: the horizontal speed (multicopters fly ground speed).
    Horizontal,
    /// 2: climb speed.
    Climb,
    /// 3: descent speed.
    Descent,
}

/// One mission item reduced to what the flight time depends on. Positions are local ENU metres
/// from home (up = altitude in the mission's frame above home).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// NAV_TAKEOFF to `alt_m` above home.
    Takeoff {
        /// Item index.
        index: usize,
        /// Target altitude, m above home.
        alt_m: f64,
    },
    /// NAV_WAYPOINT.
    Waypoint {
        /// Item index.
        index: usize,
        /// Position, m (east, north, up).
        pos: Vector3<f64>,
        /// Hold time at the waypoint (param1), s.
        hold_s: f64,
    },
    /// DO_CHANGE_SPEED.
    ChangeSpeed {
        /// Item index.
        index: usize,
        /// Which speed.
        kind: SpeedKind,
        /// New speed, m/s.
        speed_mps: f64,
    },
    /// NAV_LAND at `pos` (east, north; None: where the vehicle is), ground at `ground_up_m`.
    Land {
        /// Item index.
        index: usize,
        /// Landing point (east, north), m; None when lat/lon are 0 (land in place).
        pos: Option<(f64, f64)>,
        /// Ground altitude at the landing point, m above home.
        ground_up_m: f64,
    },
    /// NAV_RETURN_TO_LAUNCH.
    ReturnToLaunch {
        /// Item index.
        index: usize,
    },
}

/// Reduce a mission to [`Step`]s, checking its shape: NAV_TAKEOFF first, NAV_LAND or
/// NAV_RETURN_TO_LAUNCH last, only commands the model knows in between (other DO_ commands take
/// no flight time and are skipped).
///
/// Altitudes: the relative frame is above home; AMSL is converted with the home altitude; the
/// terrain frame is taken as above home too (the mission does not carry the terrain, so climbs
/// over rising ground are not seen).
pub fn mission_steps(m: &Mission) -> Result<Vec<Step>, FlightTimeError> {
    let frame = GeoFrame::new(m.home);
    let mut steps = Vec::with_capacity(m.items.len());
    let mut end: Option<(usize, u16)> = None;
    for (index, it) in m.items.iter().enumerate() {
        let command = it.command;
        if let Some((e, ec)) = end {
            return Err(FlightTimeError::AfterLanding {
                index,
                command,
                end: e,
                end_command: ec,
            });
        }
        let finite = |what: &'static str, v: f64| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(FlightTimeError::NotFinite {
                    index,
                    command,
                    what,
                })
            }
        };
        let up = |alt: f64| -> Result<f64, FlightTimeError> {
            let alt = finite("altitude", alt)?;
            Ok(
                match AltFrame::from_mav_frame(it.frame).unwrap_or(m.frame) {
                    AltFrame::Amsl => alt - m.home.alt_m,
                    AltFrame::Relative | AltFrame::Terrain => alt,
                },
            )
        };
        let local = || -> Result<(f64, f64), FlightTimeError> {
            let lat = finite("latitude", it.lat_deg)?;
            let lon = finite("longitude", it.lon_deg)?;
            Ok(frame.lonlat_to_local(lon, lat))
        };
        let step = match command {
            cmd::NAV_TAKEOFF => Step::Takeoff {
                index,
                alt_m: up(it.alt_m)?,
            },
            cmd::NAV_WAYPOINT => {
                let (e, n) = local()?;
                let hold = if it.params[0].is_nan() {
                    0.0
                } else {
                    finite("param1 (hold)", it.params[0])?.max(0.0)
                };
                Step::Waypoint {
                    index,
                    pos: Vector3::new(e, n, up(it.alt_m)?),
                    hold_s: hold,
                }
            }
            cmd::DO_CHANGE_SPEED => {
                let kind = match it.params[0] as i64 {
                    2 => SpeedKind::Climb,
                    3 => SpeedKind::Descent,
                    _ => SpeedKind::Horizontal,
                };
                let speed = it.params[1];
                // −1 (or any value ≤ 0) means "no change" in the MAVLink definition.
                if speed.is_finite() && speed > 0.0 {
                    Step::ChangeSpeed {
                        index,
                        kind,
                        speed_mps: speed,
                    }
                } else {
                    continue;
                }
            }
            cmd::NAV_LAND => {
                let pos = if it.lat_deg == 0.0 && it.lon_deg == 0.0 {
                    None
                } else {
                    Some(local()?)
                };
                end = Some((index, command));
                Step::Land {
                    index,
                    pos,
                    ground_up_m: up(it.alt_m)?,
                }
            }
            cmd::NAV_RETURN_TO_LAUNCH => {
                end = Some((index, command));
                Step::ReturnToLaunch { index }
            }
            // Other DO_ commands (MAV_CMD 80–239 are DO/CONDITION commands): no flight time.
            c if (80..240).contains(&c) && c != cmd::DO_CHANGE_SPEED => continue,
            _ => return Err(FlightTimeError::Unsupported { index, command }),
        };
        if steps.is_empty() && !matches!(step, Step::Takeoff { .. } | Step::ChangeSpeed { .. }) {
            return Err(FlightTimeError::NoTakeoff { index, command });
        }
        steps.push(step);
    }
    if end.is_none() {
        return Err(FlightTimeError::NoLanding);
    }
    Ok(steps)
}

/// Estimate the airborne time of `mission` as `autopilot` flies it with `nav`'s parameters.
pub fn estimate(
    mission: &Mission,
    autopilot: Autopilot,
    nav: &NavParams,
) -> Result<FlightEstimate, FlightTimeError> {
    let steps = mission_steps(mission)?;
    Ok(match autopilot {
        Autopilot::ArduPilot => ardupilot::fly(&steps, &nav.ardupilot),
        Autopilot::Px4 => px4::fly(&steps, &nav.px4),
    })
}

/// Check parameter values `(key, value, lo, hi)` against their documented ranges; the error
/// names the first key out of range.
fn in_ranges(table: &[(&str, f64, f64, f64)]) -> Result<(), String> {
    for &(key, v, lo, hi) in table {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(format!("{key} = {v}: must be in [{lo}, {hi}]"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLonAlt;
    use crate::mission::MissionItem;

    fn item(command: u16, lat: f64, lon: f64, alt: f64) -> MissionItem {
        MissionItem {
            command,
            frame: 3,
            params: [0.0, 0.0, 0.0, f64::NAN],
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
            autocontinue: true,
        }
    }

    pub(super) fn mission(items: Vec<MissionItem>) -> Mission {
        Mission {
            home: LatLonAlt {
                lat_deg: 1.27,
                lon_deg: 103.8,
                alt_m: 10.0,
            },
            items,
            frame: AltFrame::Relative,
            ceiling_m: 120.0,
            cruise_speed_mps: 10.0,
            fence: vec![],
            rally: vec![],
        }
    }

    #[test]
    fn steps_of_a_riskroute_mission() {
        let mut speed = item(cmd::DO_CHANGE_SPEED, 0.0, 0.0, 0.0);
        speed.params = [1.0, 8.0, -1.0, 0.0];
        speed.frame = 2;
        let mut amsl = item(cmd::NAV_WAYPOINT, 1.271, 103.8, 70.0);
        amsl.frame = 0;
        let m = mission(vec![
            item(cmd::NAV_TAKEOFF, 1.27, 103.8, 15.0),
            speed,
            item(cmd::NAV_WAYPOINT, 1.27, 103.8, 15.0),
            amsl,
            item(cmd::NAV_LAND, 1.271, 103.8, 0.0),
        ]);
        let s = mission_steps(&m).unwrap();
        assert_eq!(s.len(), 5);
        assert_eq!(
            s[1],
            Step::ChangeSpeed {
                index: 1,
                kind: SpeedKind::Horizontal,
                speed_mps: 8.0
            }
        );
        let Step::Waypoint { pos, .. } = s[3] else {
            panic!()
        };
        // 0.001° of latitude ≈ 110.6 m north; AMSL 70 m is 60 m above the 10 m home.
        assert!((pos.y - 110.6).abs() < 0.5 && pos.x.abs() < 1e-6, "{pos}");
        assert!((pos.z - 60.0).abs() < 1e-9);
        assert!(matches!(s[4], Step::Land { pos: Some(_), .. }));
    }

    #[test]
    fn bad_shapes_are_refused_with_the_item() {
        let wp = item(cmd::NAV_WAYPOINT, 1.27, 103.8, 15.0);
        let e = mission_steps(&mission(vec![wp, item(cmd::NAV_LAND, 0.0, 0.0, 0.0)])).unwrap_err();
        assert!(e.to_string().contains("item 1 is NAV_WAYPOINT"), "{e}");
        let e = mission_steps(&mission(vec![
            item(cmd::NAV_TAKEOFF, 1.27, 103.8, 15.0),
            wp,
        ]))
        .unwrap_err();
        assert_eq!(e, FlightTimeError::NoLanding);
        let e = mission_steps(&mission(vec![
            item(cmd::NAV_TAKEOFF, 1.27, 103.8, 15.0),
            item(cmd::NAV_LAND, 0.0, 0.0, 0.0),
            wp,
        ]))
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("item 3 (NAV_WAYPOINT) follows the NAV_LAND of item 2"),
            "{e}"
        );
        let e = mission_steps(&mission(vec![
            item(cmd::NAV_TAKEOFF, 1.27, 103.8, 15.0),
            item(17, 1.27, 103.8, 15.0), // NAV_LOITER_UNLIM
            item(cmd::NAV_LAND, 0.0, 0.0, 0.0),
        ]))
        .unwrap_err();
        assert!(e.to_string().contains("item 2 (CMD_17)"), "{e}");
        let e = mission_steps(&mission(vec![
            item(cmd::NAV_TAKEOFF, 1.27, 103.8, f64::NAN),
            item(cmd::NAV_LAND, 0.0, 0.0, 0.0),
        ]))
        .unwrap_err();
        assert!(
            e.to_string().contains("altitude is not a finite number"),
            "{e}"
        );
    }

    #[test]
    fn nav_params_ranges_name_the_key() {
        let mut n = NavParams::default();
        assert_eq!(n.validate(), Ok(()));
        n.ardupilot.wpnav_speed_cms = 0.0;
        let e = n.validate().unwrap_err();
        assert!(
            e.starts_with("nav.ardupilot.wpnav_speed_cms = 0: must be in"),
            "{e}"
        );
        let mut n = NavParams::default();
        n.px4.mpc_xy_cruise_mps = f64::NAN;
        assert!(n
            .validate()
            .unwrap_err()
            .starts_with("nav.px4.mpc_xy_cruise_mps = NaN"));
    }
}
