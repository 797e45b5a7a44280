//! PX4's multicopter mission, leg by leg, from its own source (PX4/PX4-Autopilot):
//!
//! - **Legs**: a jerk-limited trajectory along each leg (`FlightTaskAuto`,
//!   `VelocitySmoothing`): MPC_XY_CRUISE (or the DO_CHANGE_SPEED speed, at most
//!   MPC_XY_VEL_MAX) horizontally and MPC_Z_V_AUTO_UP / _DN vertically, the velocity vector
//!   scaled as a whole so the vehicle stays on the line (`clampToXYNorm` / `clampToZNorm`);
//!   acceleration MPC_ACC_HOR (MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX vertically), jerk
//!   MPC_JERK_AUTO.
//! - **Corners** (`computeXYSpeedFromWaypoints` in `src/lib/mathlib/math/TrajectoryConstraints.hpp`,
//!   `computeMaxSpeedInWaypoint` / `computeMaxSpeedFromDistance` in `TrajMath.hpp`): the speed
//!   at a waypoint is √(MPC_XY_TRAJ_P · MPC_ACC_HOR · NAV_ACC_RAD · tan(α/2)) (α the angle at the
//!   waypoint, π for straight on), no more than what still allows stopping on the next leg and
//!   the cruise speed — but **zero** when the altitude changes on this leg or the next (more
//!   than NAV_MC_ALT_RAD), or the next waypoint is within NAV_ACC_RAD.
//! - **Takeoff**: vertical at MPC_TKO_SPEED, the climb-rate ramp taking MPC_TKO_RAMP_T, to at
//!   least MIS_TAKEOFF_ALT.
//! - **Land**: fly to the landing point and stop, descend at MPC_Z_V_AUTO_DN, slowing linearly
//!   between MPC_LAND_ALT1 and MPC_LAND_ALT2 to MPC_LAND_SPEED, which holds to touchdown.
//! - **RTL**: climb to RTL_RETURN_ALT if lower, fly home, descend to RTL_DESCEND_ALT, land.
//!
//! Defaults from the parameter definitions (`src/modules/mc_pos_control/*_params.c`,
//! `src/modules/navigator/*_params.c`). This model has not been checked against a recorded PX4
//! flight (only ArduCopter's is in `tests/data/sitl-tracks/`); issue 11 reports the default
//! mission flying 1 924 s on PX4 SITL, which the tests compare with.

use super::jerk::leg_time;
use super::scurve::kinematic_limit;
use super::{in_ranges, Autopilot, FlightEstimate, ItemTime, SpeedKind, Step};
use crate::mission::cmd;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// PX4 parameters the flight time depends on, named after the parameter with its unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Px4Nav {
    /// MPC_XY_CRUISE, m/s (multicopter_autonomous_params.c: 5).
    pub mpc_xy_cruise_mps: f64,
    /// MPC_XY_VEL_MAX, m/s (multicopter_position_control_limits_params.c: 12).
    pub mpc_xy_vel_max_mps: f64,
    /// MPC_Z_V_AUTO_UP, m/s (3).
    pub mpc_z_v_auto_up_mps: f64,
    /// MPC_Z_V_AUTO_DN, m/s (1.5).
    pub mpc_z_v_auto_dn_mps: f64,
    /// MPC_ACC_HOR, m/s² (3).
    pub mpc_acc_hor_mss: f64,
    /// MPC_ACC_UP_MAX, m/s² (multicopter_altitude_mode_params.c: 4).
    pub mpc_acc_up_max_mss: f64,
    /// MPC_ACC_DOWN_MAX, m/s² (3).
    pub mpc_acc_down_max_mss: f64,
    /// MPC_JERK_AUTO, m/s³ (4).
    pub mpc_jerk_auto_msss: f64,
    /// MPC_XY_TRAJ_P (0.5).
    pub mpc_xy_traj_p: f64,
    /// NAV_ACC_RAD, m (navigator_params.c: 10).
    pub nav_acc_rad_m: f64,
    /// NAV_MC_ALT_RAD, m (0.8).
    pub nav_mc_alt_rad_m: f64,
    /// MPC_TKO_SPEED, m/s (multicopter_takeoff_land_params.c: 1.5).
    pub mpc_tko_speed_mps: f64,
    /// MPC_TKO_RAMP_T, s (3).
    pub mpc_tko_ramp_t_s: f64,
    /// MIS_TAKEOFF_ALT, m (mission_params.c: 2.5).
    pub mis_takeoff_alt_m: f64,
    /// MPC_LAND_SPEED, m/s (0.7).
    pub mpc_land_speed_mps: f64,
    /// MPC_LAND_ALT1, m (10).
    pub mpc_land_alt1_m: f64,
    /// MPC_LAND_ALT2, m (5).
    pub mpc_land_alt2_m: f64,
    /// RTL_RETURN_ALT, m (rtl_params.c: 60).
    pub rtl_return_alt_m: f64,
    /// RTL_DESCEND_ALT, m (30).
    pub rtl_descend_alt_m: f64,
    /// RTL_LAND_DELAY, s (0).
    pub rtl_land_delay_s: f64,
}

impl Default for Px4Nav {
    fn default() -> Self {
        Px4Nav {
            mpc_xy_cruise_mps: 5.0,
            mpc_xy_vel_max_mps: 12.0,
            mpc_z_v_auto_up_mps: 3.0,
            mpc_z_v_auto_dn_mps: 1.5,
            mpc_acc_hor_mss: 3.0,
            mpc_acc_up_max_mss: 4.0,
            mpc_acc_down_max_mss: 3.0,
            mpc_jerk_auto_msss: 4.0,
            mpc_xy_traj_p: 0.5,
            nav_acc_rad_m: 10.0,
            nav_mc_alt_rad_m: 0.8,
            mpc_tko_speed_mps: 1.5,
            mpc_tko_ramp_t_s: 3.0,
            mis_takeoff_alt_m: 2.5,
            mpc_land_speed_mps: 0.7,
            mpc_land_alt1_m: 10.0,
            mpc_land_alt2_m: 5.0,
            rtl_return_alt_m: 60.0,
            rtl_descend_alt_m: 30.0,
            rtl_land_delay_s: 0.0,
        }
    }
}

impl Px4Nav {
    /// Check every value against the @min/@max of its parameter definition.
    pub fn validate(&self) -> Result<(), String> {
        in_ranges(&[
            ("mpc_xy_cruise_mps", self.mpc_xy_cruise_mps, 3.0, 20.0),
            ("mpc_xy_vel_max_mps", self.mpc_xy_vel_max_mps, 0.1, 20.0),
            ("mpc_z_v_auto_up_mps", self.mpc_z_v_auto_up_mps, 0.5, 8.0),
            ("mpc_z_v_auto_dn_mps", self.mpc_z_v_auto_dn_mps, 0.5, 4.0),
            ("mpc_acc_hor_mss", self.mpc_acc_hor_mss, 2.0, 15.0),
            ("mpc_acc_up_max_mss", self.mpc_acc_up_max_mss, 2.0, 15.0),
            ("mpc_acc_down_max_mss", self.mpc_acc_down_max_mss, 2.0, 15.0),
            ("mpc_jerk_auto_msss", self.mpc_jerk_auto_msss, 1.0, 80.0),
            ("mpc_xy_traj_p", self.mpc_xy_traj_p, 0.1, 1.0),
            ("nav_acc_rad_m", self.nav_acc_rad_m, 0.05, 200.0),
            ("nav_mc_alt_rad_m", self.nav_mc_alt_rad_m, 0.05, 10.0),
            ("mpc_tko_speed_mps", self.mpc_tko_speed_mps, 1.0, 5.0),
            ("mpc_tko_ramp_t_s", self.mpc_tko_ramp_t_s, 0.0, 5.0),
            ("mis_takeoff_alt_m", self.mis_takeoff_alt_m, 0.0, 80.0),
            ("mpc_land_speed_mps", self.mpc_land_speed_mps, 0.6, 10.0),
            ("mpc_land_alt1_m", self.mpc_land_alt1_m, 0.0, 122.0),
            ("mpc_land_alt2_m", self.mpc_land_alt2_m, 0.0, 122.0),
            ("rtl_return_alt_m", self.rtl_return_alt_m, 0.0, 150.0),
            ("rtl_descend_alt_m", self.rtl_descend_alt_m, 2.0, 100.0),
            ("rtl_land_delay_s", self.rtl_land_delay_s, 0.0, 300.0),
        ])?;
        if self.mpc_land_alt2_m > self.mpc_land_alt1_m {
            return Err(format!(
                "mpc_land_alt2_m = {}: must not be above mpc_land_alt1_m = {}",
                self.mpc_land_alt2_m, self.mpc_land_alt1_m
            ));
        }
        Ok(())
    }
}

/// `computeMaxSpeedFromDistance`: the highest speed from which `final_speed` can still be
/// reached within `distance` (constant deceleration after a delay of 2·accel/jerk).
fn max_speed_from_distance(jerk: f64, accel: f64, distance: f64, final_speed: f64) -> f64 {
    let b = 4.0 * accel * accel / jerk;
    let c = -2.0 * accel * distance - final_speed * final_speed;
    0.5 * (-b + (b * b - 4.0 * c).sqrt())
}

/// The horizontal speed at waypoint `b` between legs a→b and b→c.
fn corner_speed(
    a: Vector3<f64>,
    b: Vector3<f64>,
    c: Vector3<f64>,
    cruise: f64,
    nav: &Px4Nav,
) -> f64 {
    let (back, ahead) = ((b - a).xy(), (b - c).xy());
    let altitude_changes =
        (b.z - a.z).abs() >= nav.nav_mc_alt_rad_m || (c.z - b.z).abs() >= nav.nav_mc_alt_rad_m;
    if ahead.norm() <= 0.001 || ahead.norm() < nav.nav_acc_rad_m || altitude_changes {
        return 0.0;
    }
    let cos = match (back.try_normalize(0.0), ahead.try_normalize(0.0)) {
        (Some(u), Some(w)) => u.dot(&w).clamp(-1.0, 1.0),
        _ => return 0.0,
    };
    let alpha = cos.acos();
    let turn = (nav.mpc_xy_traj_p * nav.mpc_acc_hor_mss * nav.nav_acc_rad_m * (alpha / 2.0).tan())
        .max(0.0)
        .sqrt();
    let stop_next = max_speed_from_distance(
        nav.mpc_jerk_auto_msss,
        nav.mpc_acc_hor_mss,
        ahead.norm(),
        0.0,
    );
    turn.min(stop_next).min(cruise)
}

/// Final descent from `height_m` to touchdown: MPC_Z_V_AUTO_DN, then linearly down to
/// MPC_LAND_SPEED between MPC_LAND_ALT1 and MPC_LAND_ALT2, then MPC_LAND_SPEED; the climb rate
/// follows within MPC_ACC_DOWN_MAX and MPC_JERK_AUTO.
fn land_descent_s(height_m: f64, nav: &Px4Nav) -> f64 {
    let (fast, slow) = (nav.mpc_z_v_auto_dn_mps, nav.mpc_land_speed_mps);
    let (a1, a2) = (nav.mpc_land_alt1_m, nav.mpc_land_alt2_m);
    let demand = |alt: f64| {
        if alt >= a1 {
            fast
        } else if alt <= a2 || a1 <= a2 {
            slow
        } else {
            slow + (fast - slow) * (alt - a2) / (a1 - a2)
        }
    };
    let (accel, jerk) = (nav.mpc_acc_down_max_mss, nav.mpc_jerk_auto_msss);
    let dt = 0.01;
    let (mut alt, mut v, mut a) = (height_m, 0.0f64, 0.0f64);
    let mut steps: u64 = 0;
    while alt > 0.0 && steps < 100_000_000 {
        let want = ((demand(alt) - v) * jerk / accel).clamp(-accel, accel);
        a += (want - a).clamp(-jerk * dt, jerk * dt);
        v += a * dt;
        alt -= v.max(0.0) * dt;
        steps += 1;
    }
    steps as f64 * dt
}

/// A straight leg flown from `v_in` to `v_out` (horizontal speeds at its ends), as PX4's
/// trajectory does: along-track limits from the leg's direction.
fn leg(d: Vector3<f64>, v_in_xy: f64, v_out_xy: f64, cruise: f64, nav: &Px4Nav) -> f64 {
    let horiz = d.x.hypot(d.y);
    let len = d.norm();
    if len <= 0.0 {
        return 0.0;
    }
    let v_max = kinematic_limit(
        horiz,
        d.z,
        cruise,
        nav.mpc_z_v_auto_up_mps,
        nav.mpc_z_v_auto_dn_mps,
    );
    let vertical_accel = if d.z > 0.0 {
        nav.mpc_acc_up_max_mss
    } else {
        nav.mpc_acc_down_max_mss
    };
    let accel = kinematic_limit(
        horiz,
        d.z,
        nav.mpc_acc_hor_mss,
        vertical_accel,
        vertical_accel,
    );
    // Horizontal corner speeds → speeds along this leg (corners are only kept on flat legs).
    let scale = if horiz > 0.0 { len / horiz } else { 1.0 };
    leg_time(
        len,
        v_in_xy * scale,
        v_out_xy * scale,
        v_max,
        accel,
        accel,
        nav.mpc_jerk_auto_msss,
    )
    .time_s
}

/// Fly `steps` as PX4 does.
pub fn fly(steps: &[Step], nav: &Px4Nav) -> FlightEstimate {
    let mut est = FlightEstimate {
        autopilot: Autopilot::Px4,
        airborne_s: 0.0,
        takeoff_s: 0.0,
        landing_s: 0.0,
        distance_m: 0.0,
        items: Vec::new(),
    };
    let mut cruise = nav.mpc_xy_cruise_mps.min(nav.mpc_xy_vel_max_mps);
    let mut t = 0.0;
    let mut pos: Vector3<f64> = Vector3::zeros();
    let mut v_xy = 0.0;
    for (n, step) in steps.iter().enumerate() {
        match *step {
            Step::Takeoff { index, alt_m } => {
                let h = (alt_m.max(nav.mis_takeoff_alt_m) - pos.z).max(0.0);
                let v = nav.mpc_tko_speed_mps;
                // The climb-rate ramp accelerates at MPC_TKO_SPEED / MPC_TKO_RAMP_T.
                let ramp_accel = if nav.mpc_tko_ramp_t_s > 0.0 {
                    (v / nav.mpc_tko_ramp_t_s).min(nav.mpc_acc_up_max_mss)
                } else {
                    nav.mpc_acc_up_max_mss
                };
                let climb = leg_time(
                    h,
                    0.0,
                    0.0,
                    v,
                    ramp_accel,
                    nav.mpc_acc_down_max_mss,
                    nav.mpc_jerk_auto_msss,
                );
                t += climb.time_s;
                est.takeoff_s = climb.time_s;
                est.distance_m += h;
                pos.z += h;
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_TAKEOFF,
                    reached_s: t,
                });
            }
            Step::ChangeSpeed {
                kind: SpeedKind::Horizontal,
                speed_mps,
                ..
            } => cruise = speed_mps.min(nav.mpc_xy_vel_max_mps),
            // PX4 multicopters take climb and descent speeds from MPC_Z_V_AUTO_UP / _DN.
            Step::ChangeSpeed { .. } => {}
            Step::Waypoint { index, pos: to, .. } => {
                let next = steps[n + 1..].iter().find_map(|s| match s {
                    Step::Waypoint { pos, .. } => Some(*pos),
                    Step::ChangeSpeed { .. } => None,
                    _ => Some(Vector3::new(f64::NAN, f64::NAN, f64::NAN)),
                });
                let v_out = match next {
                    Some(c) if c.x.is_finite() => corner_speed(pos, to, c, cruise, nav),
                    _ => 0.0,
                };
                let hold = match *step {
                    Step::Waypoint { hold_s, .. } => hold_s,
                    _ => 0.0,
                };
                let v_out = if hold > 0.0 { 0.0 } else { v_out };
                t += leg(to - pos, v_xy, v_out, cruise, nav);
                est.distance_m += (to - pos).norm();
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_WAYPOINT,
                    reached_s: t,
                });
                t += hold;
                pos = to;
                v_xy = v_out;
            }
            Step::Land {
                index,
                pos: at,
                ground_up_m,
            } => {
                if let Some((e, n)) = at {
                    let to = Vector3::new(e, n, pos.z);
                    t += leg(to - pos, v_xy, 0.0, cruise, nav);
                    est.distance_m += (to - pos).norm();
                    pos = to;
                }
                let h = (pos.z - ground_up_m).max(0.0);
                est.landing_s = land_descent_s(h, nav);
                est.distance_m += h;
                t += est.landing_s;
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_LAND,
                    reached_s: t,
                });
            }
            Step::ReturnToLaunch { index } => {
                if pos.z < nav.rtl_return_alt_m {
                    let up = Vector3::new(pos.x, pos.y, nav.rtl_return_alt_m);
                    t += leg(up - pos, 0.0, 0.0, cruise, nav);
                    est.distance_m += up.z - pos.z;
                    pos = up;
                }
                let home = Vector3::new(0.0, 0.0, pos.z);
                t += leg(home - pos, 0.0, 0.0, cruise, nav);
                est.distance_m += (home - pos).norm();
                let descend = (home.z - nav.rtl_descend_alt_m).max(0.0);
                if descend > 0.0 {
                    t += leg_time(
                        descend,
                        0.0,
                        0.0,
                        nav.mpc_z_v_auto_dn_mps,
                        nav.mpc_acc_down_max_mss,
                        nav.mpc_acc_down_max_mss,
                        nav.mpc_jerk_auto_msss,
                    )
                    .time_s;
                }
                t += nav.rtl_land_delay_s;
                let h = home.z.min(nav.rtl_descend_alt_m).max(0.0);
                est.landing_s = land_descent_s(h, nav);
                est.distance_m += home.z.max(0.0);
                t += est.landing_s;
                pos = Vector3::zeros();
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_RETURN_TO_LAUNCH,
                    reached_s: t,
                });
            }
        }
    }
    est.airborne_s = t;
    est
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn corner_speed_formula() {
        let nav = Px4Nav::default();
        let a = Vector3::new(0.0, 0.0, 45.0);
        let b = Vector3::new(200.0, 0.0, 45.0);
        // Straight on: α = π, tan(π/2) is huge: the cruise speed.
        assert_relative_eq!(
            corner_speed(a, b, Vector3::new(400.0, 0.0, 45.0), 5.0, &nav),
            5.0
        );
        // Right angle: α = π/2: √(0.5 · 3 · 10 · tan(π/4)) = √15 m/s.
        assert_relative_eq!(
            corner_speed(a, b, Vector3::new(200.0, 200.0, 45.0), 5.0, &nav),
            15f64.sqrt(),
            epsilon = 1e-9
        );
        // Any altitude change on either leg: stop at the waypoint.
        assert_eq!(
            corner_speed(a, b, Vector3::new(400.0, 0.0, 75.0), 5.0, &nav),
            0.0
        );
        // Next waypoint inside NAV_ACC_RAD: stop.
        assert_eq!(
            corner_speed(a, b, Vector3::new(205.0, 0.0, 45.0), 5.0, &nav),
            0.0
        );
    }

    #[test]
    fn speed_from_distance_matches_its_definition() {
        // v² = v_f² + 2·a·(x − v·2a/j) at the returned v.
        let (j, a, x) = (4.0, 3.0, 50.0);
        let v = max_speed_from_distance(j, a, x, 0.0);
        assert_relative_eq!(v * v, 2.0 * a * (x - v * 2.0 * a / j), epsilon = 1e-9);
    }

    #[test]
    fn landing_profile() {
        let nav = Px4Nav::default();
        // From 105 m: 95 m at 1.5 m/s, 5 m slowing, 5 m at 0.7 m/s: about 63 + 5 + 7 s.
        let t = land_descent_s(105.0, &nav);
        assert!((74.0..80.0).contains(&t), "{t}");
    }
}
