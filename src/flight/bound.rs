//! A lower bound of the airborne time that holds before any path is searched (issue 15): the
//! endurance check can then refuse a flight whose goal is out of reach without the search and
//! the waypoint search.
//!
//! The bound is computed on a **skeleton** mission: the mission as riskroute builds it, but with
//! only the start and the goal voxel as NAV_WAYPOINTs (the first and last voxel of any path
//! between them, which every simplification keeps). Any mission that differs from it only by NAV_WAYPOINTs inserted
//! between those two flies at least as long as [`airborne_lower_bound`]:
//!
//! - lift-off to the takeoff altitude, and the last waypoint to touchdown (hold, LAND or RTL),
//!   are the same items flown from the same state (at rest, with the same speeds in force), so
//!   both models give them the same time: they are taken from the model's own flight of the
//!   skeleton;
//! - the waypoint legs in between cover at least the skeleton's horizontal distance (triangle
//!   inequality), and no model flies them faster horizontally than the largest horizontal speed
//!   in force ([`max_xy_speed`]):
//!   - **PX4** ([`super::px4`]) flies its legs one after the other, each never faster than its
//!     along-track limit, whose horizontal part is the cruise speed (`kinematic_limit`), so a
//!     leg takes at least its horizontal length over the cruise speed
//!     (`px4_leg_is_never_faster_than_its_limit`);
//!   - **ArduPilot** ([`super::ardupilot`]) blends a corner by starting the next leg's S-curve
//!     while the current one still has `R` seconds to go, with `R` at most the current leg's
//!     deceleration and at most the next leg's acceleration (`fly_chain`: the overlap starts
//!     only after `decel_start_s` and when `remaining <= accel_end_s` of the next leg). A corner
//!     saves `R` plus at most one loop step. An S-curve's acceleration is symmetric (its jerk
//!     pulses mirror each other), so it takes `T_a` seconds at half its top speed on average and
//!     the deceleration is its mirror: a leg of length L lasts `L/v_top + T_a`. Summing, and
//!     charging each corner half of each neighbour's `T_a`, the chain lasts at least
//!     `Σ L_i / v_top,i` minus a loop step per corner, and `v_top` along a leg has a horizontal
//!     part within the horizontal speed limit (`scurve_leg_outlasts_its_horizontal_time`).
//!
//! So `bound = takeoff + horizontal distance / max speed − slack + landing`, where the slack is two
//! ArduPilot loop steps per waypoint of the longest mission the bound must cover (the mission
//! item limit, `--max-items`: a longer mission is refused anyway). Property tests fly random missions with
//! both models and check the bound against the full estimate.

use super::{
    ardupilot, mission_steps, px4, Autopilot, FlightTimeError, NavParams, SpeedKind, Step,
};
use crate::mission::{cmd, Mission};

/// The largest horizontal speed any waypoint leg of `steps` can be flown with, m/s: the
/// autopilot's default and every horizontal DO_CHANGE_SPEED (a speed the autopilot clamps or
/// ignores is no faster than the one asked for).
pub fn max_xy_speed(steps: &[Step], autopilot: Autopilot, nav: &NavParams) -> f64 {
    let default = match autopilot {
        Autopilot::ArduPilot => nav.ardupilot.wpnav_speed_cms / 100.0,
        Autopilot::Px4 => nav.px4.mpc_xy_cruise_mps.min(nav.px4.mpc_xy_vel_max_mps),
    };
    steps
        .iter()
        .filter_map(|s| match *s {
            Step::ChangeSpeed {
                kind: SpeedKind::Horizontal,
                speed_mps,
                ..
            } => Some(speed_mps),
            _ => None,
        })
        .fold(default, f64::max)
}

/// A lower bound of the airborne time, s, of every mission that is `skeleton` with NAV_WAYPOINTs
/// inserted between its first and its last one, `max_waypoints` waypoints at most in all (module
/// docs). For the skeleton itself it is at most its estimate.
pub fn airborne_lower_bound(
    skeleton: &Mission,
    autopilot: Autopilot,
    nav: &NavParams,
    max_waypoints: usize,
) -> Result<f64, FlightTimeError> {
    let steps = mission_steps(skeleton)?;
    let est = match autopilot {
        Autopilot::ArduPilot => ardupilot::fly(&steps, &nav.ardupilot),
        Autopilot::Px4 => px4::fly(&steps, &nav.px4),
    };
    let reached = |command: u16| {
        est.items
            .iter()
            .rev()
            .find(|i| i.command == command)
            .map(|i| i.reached_s)
    };
    let Some(last_waypoint_s) = reached(cmd::NAV_WAYPOINT) else {
        // No waypoint to insert between: the estimate itself.
        return Ok(est.airborne_s);
    };
    let takeoff_s = reached(cmd::NAV_TAKEOFF).unwrap_or(0.0);
    let landing_s = est.airborne_s - last_waypoint_s;
    // Waypoint legs start where the takeoff leaves the vehicle: straight above home.
    let (mut east, mut north) = (0.0f64, 0.0f64);
    let mut horizontal_m = 0.0;
    for s in &steps {
        if let Step::Waypoint { pos, .. } = s {
            horizontal_m += (pos.x - east).hypot(pos.y - north);
            (east, north) = (pos.x, pos.y);
        }
    }
    let legs_s = horizontal_m / max_xy_speed(&steps, autopilot, nav);
    let slack_s = 2.0 * max_waypoints as f64 / ardupilot::LOOP_RATE_HZ + 1e-9 * legs_s;
    Ok(takeoff_s + (legs_s - slack_s).max(0.0) + landing_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::jerk::leg_time;
    use crate::flight::scurve::{kinematic_limit, SCurve, TrackLimits};
    use crate::flight::{estimate, tests::mission};
    use crate::mission::{MissionItem, MAV_FRAME_MISSION};
    use proptest::prelude::*;

    #[test]
    fn scurve_leg_outlasts_its_horizontal_time() {
        // ArduPilot's lemma: a leg's S-curve, less its acceleration (the most a corner blend can
        // take off each of its ends, half at each), lasts at least its horizontal length over
        // the horizontal speed limit; and the deceleration mirrors the acceleration.
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        runner
            .run(
                &(
                    0.0f64..3000.0,
                    -150.0f64..150.0,
                    0.2f64..20.0,
                    0.1f64..10.0,
                    0.1f64..5.0,
                    (0.5f64..10.0, 0.5f64..5.0, 0.5f64..20.0, 0.05f64..1.0),
                ),
                |(horiz, up, xy, vup, vdn, (acc, acc_z, jerk, tc))| {
                    let lim = TrackLimits {
                        speed_xy_mps: xy,
                        speed_up_mps: vup,
                        speed_down_mps: vdn,
                        accel_xy_mss: acc,
                        accel_z_mss: acc_z,
                        jerk_msss: jerk,
                        snap_mssss: 0.5 * jerk * std::f64::consts::PI / (2.0 * tc),
                    };
                    let c = SCurve::track(horiz, up, &lim);
                    let rest = c.end_s() - c.accel_end_s();
                    prop_assert!(
                        rest >= horiz / xy * (1.0 - 1e-9) - 1e-9,
                        "{horiz} m at {xy} m/s: {rest} s"
                    );
                    let decel = c.end_s() - c.decel_start_s();
                    prop_assert!((decel - c.accel_end_s()).abs() <= 1e-9 * c.end_s().max(1.0));
                    Ok(())
                },
            )
            .unwrap();
    }

    #[test]
    fn px4_leg_is_never_faster_than_its_limit() {
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        runner
            .run(
                &(
                    0.0f64..3000.0,
                    0.0f64..15.0,
                    0.0f64..15.0,
                    0.5f64..15.0,
                    (0.5f64..5.0, 0.5f64..5.0, 0.5f64..10.0),
                ),
                |(len, v_in, v_out, v_max, (up, down, jerk))| {
                    let t = leg_time(len, v_in, v_out, v_max, up, down, jerk).time_s;
                    prop_assert!(t >= len / v_max * (1.0 - 1e-9), "{len} m at {v_max}: {t} s");
                    Ok(())
                },
            )
            .unwrap();
        // Its limit's horizontal part is the cruise speed.
        for (h, z) in [(100.0, 0.0), (100.0, 30.0), (100.0, -80.0), (3.0, 40.0)] {
            let v = kinematic_limit(h, z, 10.0, 3.0, 1.5);
            assert!(v * h / f64::hypot(h, z) <= 10.0 + 1e-12, "{h} {z}: {v}");
        }
    }

    /// A riskroute-shaped mission (relative frame, the test mission's home): takeoff to `alt`, an
    /// optional DO_CHANGE_SPEED, the waypoints (east, north, up in metres), then LAND at the
    /// last one's column or RTL.
    fn built(alt: f64, speed: Option<f64>, wps: &[(f64, f64, f64)], land: bool) -> Mission {
        let deg = |m: f64| m / 111_319.490_793_273_6;
        let at = |command, (e, n, u): (f64, f64, f64)| MissionItem {
            command,
            frame: 3, // MAV_FRAME_GLOBAL_RELATIVE_ALT
            params: [0.0, 0.0, 0.0, f64::NAN],
            lat_deg: 1.27 + deg(n),
            lon_deg: 103.8 + deg(e),
            alt_m: u,
            autocontinue: true,
        };
        let mut items = vec![at(cmd::NAV_TAKEOFF, (0.0, 0.0, alt))];
        if let Some(v) = speed {
            items.push(MissionItem {
                command: cmd::DO_CHANGE_SPEED,
                frame: MAV_FRAME_MISSION,
                params: [1.0, v, -1.0, 0.0],
                lat_deg: 0.0,
                lon_deg: 0.0,
                alt_m: 0.0,
                autocontinue: true,
            });
        }
        items.extend(wps.iter().map(|&p| at(cmd::NAV_WAYPOINT, p)));
        let last = *wps.last().unwrap();
        items.push(if land {
            at(cmd::NAV_LAND, (last.0, last.1, 0.0))
        } else {
            MissionItem {
                command: cmd::NAV_RETURN_TO_LAUNCH,
                frame: MAV_FRAME_MISSION,
                params: [0.0; 4],
                lat_deg: 0.0,
                lon_deg: 0.0,
                alt_m: 0.0,
                autocontinue: true,
            }
        });
        mission(items)
    }

    fn waypoint() -> impl Strategy<Value = (f64, f64, f64)> {
        (-3000.0f64..3000.0, -3000.0f64..3000.0, 5.0f64..120.0)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

        /// The bound of the skeleton (first and last waypoint) never exceeds the estimate of
        /// the mission with waypoints between them, for either model, either end, any speed.
        #[test]
        fn bound_never_exceeds_a_mission_with_more_waypoints(
            first in waypoint(),
            between in proptest::collection::vec(waypoint(), 0..12),
            last in waypoint(),
            alt in 5.0f64..60.0,
            speed in proptest::option::of(1.0f64..15.0),
            land in any::<bool>(),
            near in any::<bool>(),
        ) {
            // Half the cases: waypoints close together (corners blend, legs never reach speed).
            let scale = |p: (f64, f64, f64)| if near { (p.0 / 100.0, p.1 / 100.0, p.2) } else { p };
            let mut full = vec![scale(first)];
            full.extend(between.iter().copied().map(scale));
            full.push(scale(last));
            let skeleton = built(alt, speed, &[full[0], full[full.len() - 1]], land);
            let mission = built(alt, speed, &full, land);
            let nav = NavParams::default();
            for autopilot in [Autopilot::ArduPilot, Autopilot::Px4] {
                let bound = airborne_lower_bound(&skeleton, autopilot, &nav, full.len()).unwrap();
                let est = estimate(&mission, autopilot, &nav).unwrap().airborne_s;
                prop_assert!(bound <= est, "{autopilot:?}: bound {bound} s > estimate {est} s");
            }
        }
    }

    #[test]
    fn bound_is_close_on_a_long_straight_flight() {
        // ~8 km straight at 10 m/s: the bound is the takeoff, the leg at 10 m/s less two loop
        // steps per waypoint, and the landing; the estimate adds the acceleration and the
        // deceleration only.
        let skeleton = built(
            30.0,
            Some(10.0),
            &[(0.0, 0.0, 30.0), (8000.0, 0.0, 30.0)],
            true,
        );
        let steps = mission_steps(&skeleton).unwrap();
        let Step::Waypoint { pos, .. } = steps[3] else {
            panic!("{steps:?}")
        };
        let nav = NavParams::default();
        for autopilot in [Autopilot::ArduPilot, Autopilot::Px4] {
            let est = estimate(&skeleton, autopilot, &nav).unwrap();
            let bound = airborne_lower_bound(&skeleton, autopilot, &nav, 2).unwrap();
            let legs = pos.x.hypot(pos.y) / 10.0 - 4.0 / 400.0;
            let expected = est.takeoff_s + legs + (est.airborne_s - est.items[2].reached_s);
            assert!(
                (bound - expected).abs() < 0.01,
                "{autopilot:?}: {bound} vs {expected}"
            );
            assert!(
                bound <= est.airborne_s && bound > est.airborne_s - 10.0,
                "{autopilot:?}"
            );
        }
    }
}
