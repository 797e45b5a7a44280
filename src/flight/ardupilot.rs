//! ArduCopter's AUTO mode, leg by leg, from its own source (ArduPilot/ardupilot):
//!
//! - **Waypoint legs** (`libraries/AC_WPNav/AC_WPNav.cpp`, `libraries/AP_Math/SCurve.cpp`): each
//!   leg is a stop-to-stop S-curve ([`SCurve`]) with the leg's kinematic limits. When the next
//!   waypoint is known (`set_wp_destination_next`, i.e. the next command is a NAV_WAYPOINT and
//!   this one has no hold time) the waypoint is *fast*: `SCurve::advance_target_along_track`
//!   starts the next leg's acceleration while this leg decelerates, as soon as this leg is in its
//!   deceleration phase, its remaining time is no longer than the next leg's acceleration, and at
//!   the middle of the overlap the combined target is within WPNAV_RADIUS of the corner, slower
//!   than both legs' speed limits, and within the corner (horizontal, `WPNAV_ACCEL_C`, 0 = twice
//!   WPNAV_ACCEL) and vertical (WPNAV_ACCEL_Z) accelerations. The waypoint is reached half way
//!   through the overlap. A waypoint that is not fast is reached when the leg has stopped. We step
//!   this at ArduCopter's 400 Hz loop.
//! - **Jerk and snap** (`AC_WPNav::calc_scurve_jerk_and_snap`): jerk = WPNAV_JERK (the
//!   ATC_RATE_R/P_MAX bound is off by default), snap = jerk·π / (2·max(ATC_INPUT_TC, 0.1)) / 2,
//!   so the jerk ramps last 2·ATC_INPUT_TC.
//! - **Takeoff** (`ArduCopter/takeoff.cpp`, `_AutoTakeoff::run`): a vertical climb to the takeoff
//!   altitude shaped by the position controller at WPNAV_SPEED_UP, WPNAV_ACCEL_Z and PSC_JERK_Z.
//! - **DO_CHANGE_SPEED** (`ModeAuto::do_change_speed`): ground or air speed sets the horizontal
//!   speed (`AC_WPNav::set_speed_xy`), type 2 the climb and type 3 the descent speed, for the
//!   legs after it (ArduPilot also re-plans the rest of a leg already under way; we do not).
//! - **LAND** (`ModeAuto::do_land`, `Mode::land_run_vertical_control` in `ArduCopter/mode.cpp`):
//!   fly to the landing point at the current altitude and stop, then descend at LAND_SPEED_HIGH
//!   (0: WPNAV_SPEED_DN), slowing with the square-root controller (PSC_POSZ_P, WPNAV_ACCEL_Z)
//!   towards LAND_ALT_LOW, below which the descent is LAND_SPEED, to touchdown.
//! - **RTL** (`ArduCopter/mode_rtl.cpp`): climb to RTL_ALT if lower, fly home at RTL_SPEED (0:
//!   WPNAV_SPEED), loiter RTL_LOIT_TIME, land.
//!
//! Defaults are the parameter defaults in those files (ArduCopter 4.5–4.7; cited per field).
//! Not modelled: wind, the position controller's lag behind its target (small in SITL:
//! MISSION_ITEM_REACHED follows the target), the vehicle's small drift from a waypoint that makes
//! a zero-length leg (the first waypoint straight above the takeoff) take about a second in
//! reality and none here, yaw, terrain following.

use super::jerk::leg_time;
use super::scurve::{SCurve, TrackLimits};
use super::{in_ranges, Autopilot, FlightEstimate, ItemTime, SpeedKind, Step};
use crate::mission::cmd;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// ArduCopter's main loop rate, Hz (SCHED_LOOP_RATE default 400): the S-curve time step.
pub const LOOP_RATE_HZ: f64 = 400.0;

/// ArduCopter parameters the flight time depends on, named after the parameter with the unit it
/// is set in. Defaults: ArduCopter's parameter defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArduCopterNav {
    /// WPNAV_SPEED, cm/s (AC_WPNav.cpp: 1000).
    pub wpnav_speed_cms: f64,
    /// WPNAV_SPEED_UP, cm/s (250).
    pub wpnav_speed_up_cms: f64,
    /// WPNAV_SPEED_DN, cm/s (150).
    pub wpnav_speed_dn_cms: f64,
    /// WPNAV_ACCEL, cm/s² (250).
    pub wpnav_accel_cmss: f64,
    /// WPNAV_ACCEL_Z, cm/s² (100).
    pub wpnav_accel_z_cmss: f64,
    /// WPNAV_ACCEL_C, cm/s² (0 = twice WPNAV_ACCEL, since ArduPilot PR #25928).
    pub wpnav_accel_c_cmss: f64,
    /// WPNAV_JERK, m/s³ (1).
    pub wpnav_jerk_msss: f64,
    /// WPNAV_RADIUS, cm (200).
    pub wpnav_radius_cm: f64,
    /// ATC_INPUT_TC, s (AC_AttitudeControl: 0.15).
    pub atc_input_tc_s: f64,
    /// PSC_JERK_Z, m/s³ (AC_PosControl: 5).
    pub psc_jerk_z_msss: f64,
    /// PSC_POSZ_P, 1/s (AC_PosControl: 1).
    pub psc_posz_p: f64,
    /// LAND_SPEED, cm/s (ArduCopter Parameters.cpp: 50).
    pub land_speed_cms: f64,
    /// LAND_SPEED_HIGH, cm/s (0 = WPNAV_SPEED_DN).
    pub land_speed_high_cms: f64,
    /// LAND_ALT_LOW, cm (1000).
    pub land_alt_low_cm: f64,
    /// RTL_ALT, cm (1500).
    pub rtl_alt_cm: f64,
    /// RTL_SPEED, cm/s (0 = WPNAV_SPEED).
    pub rtl_speed_cms: f64,
    /// RTL_LOIT_TIME, ms (5000).
    pub rtl_loit_time_ms: f64,
}

impl Default for ArduCopterNav {
    fn default() -> Self {
        ArduCopterNav {
            wpnav_speed_cms: 1000.0,
            wpnav_speed_up_cms: 250.0,
            wpnav_speed_dn_cms: 150.0,
            wpnav_accel_cmss: 250.0,
            wpnav_accel_z_cmss: 100.0,
            wpnav_accel_c_cmss: 0.0,
            wpnav_jerk_msss: 1.0,
            wpnav_radius_cm: 200.0,
            atc_input_tc_s: 0.15,
            psc_jerk_z_msss: 5.0,
            psc_posz_p: 1.0,
            land_speed_cms: 50.0,
            land_speed_high_cms: 0.0,
            land_alt_low_cm: 1000.0,
            rtl_alt_cm: 1500.0,
            rtl_speed_cms: 0.0,
            rtl_loit_time_ms: 5000.0,
        }
    }
}

impl ArduCopterNav {
    /// Check every value against the @Range of its parameter documentation.
    pub fn validate(&self) -> Result<(), String> {
        in_ranges(&[
            ("wpnav_speed_cms", self.wpnav_speed_cms, 20.0, 2000.0),
            ("wpnav_speed_up_cms", self.wpnav_speed_up_cms, 10.0, 1000.0),
            ("wpnav_speed_dn_cms", self.wpnav_speed_dn_cms, 10.0, 500.0),
            ("wpnav_accel_cmss", self.wpnav_accel_cmss, 50.0, 500.0),
            ("wpnav_accel_z_cmss", self.wpnav_accel_z_cmss, 50.0, 500.0),
            ("wpnav_accel_c_cmss", self.wpnav_accel_c_cmss, 0.0, 500.0),
            ("wpnav_jerk_msss", self.wpnav_jerk_msss, 1.0, 20.0),
            ("wpnav_radius_cm", self.wpnav_radius_cm, 5.0, 1000.0),
            ("atc_input_tc_s", self.atc_input_tc_s, 0.0, 1.0),
            ("psc_jerk_z_msss", self.psc_jerk_z_msss, 5.0, 50.0),
            ("psc_posz_p", self.psc_posz_p, 1.0, 3.0),
            ("land_speed_cms", self.land_speed_cms, 30.0, 200.0),
            ("land_speed_high_cms", self.land_speed_high_cms, 0.0, 500.0),
            ("land_alt_low_cm", self.land_alt_low_cm, 100.0, 10000.0),
            ("rtl_alt_cm", self.rtl_alt_cm, 30.0, 300000.0),
            ("rtl_speed_cms", self.rtl_speed_cms, 0.0, 2000.0),
            ("rtl_loit_time_ms", self.rtl_loit_time_ms, 0.0, 60000.0),
        ])
    }

    /// The S-curve limits for waypoint legs at the given speeds (m/s).
    fn limits(&self, speed: &Speeds) -> TrackLimits {
        let jerk = self.wpnav_jerk_msss;
        TrackLimits {
            speed_xy_mps: speed.xy,
            speed_up_mps: speed.up,
            speed_down_mps: speed.down,
            accel_xy_mss: self.wpnav_accel_cmss / 100.0,
            accel_z_mss: self.wpnav_accel_z_cmss / 100.0,
            jerk_msss: jerk,
            snap_mssss: 0.5 * jerk * PI / (2.0 * self.atc_input_tc_s.max(0.1)),
        }
    }

    /// Corner acceleration, m/s² (`AC_WPNav::get_corner_acceleration`).
    fn corner_accel_mss(&self) -> f64 {
        if self.wpnav_accel_c_cmss > 0.0 {
            self.wpnav_accel_c_cmss / 100.0
        } else {
            2.0 * self.wpnav_accel_cmss / 100.0
        }
    }
}

/// The speeds in force, m/s (changed by DO_CHANGE_SPEED).
#[derive(Debug, Clone, Copy)]
struct Speeds {
    xy: f64,
    up: f64,
    down: f64,
}

/// One waypoint leg of a chain: where it ends and with which limits it is flown.
struct ChainLeg {
    dest: Vector3<f64>,
    limits: TrackLimits,
}

/// The prepared legs of a chain.
struct Legs {
    delta: Vec<Vector3<f64>>,
    unit: Vec<Vector3<f64>>,
    curve: Vec<SCurve>,
}

impl Legs {
    fn new(start: Vector3<f64>, chain: &[ChainLeg]) -> Legs {
        let mut from = start;
        let (mut delta, mut unit, mut curve) = (vec![], vec![], vec![]);
        for leg in chain {
            let d = leg.dest - from;
            let horiz = d.x.hypot(d.y);
            curve.push(SCurve::track(horiz, d.z, &leg.limits));
            unit.push(if d.norm() > 0.0 { d / d.norm() } else { d });
            delta.push(d);
            from = leg.dest;
        }
        Legs { delta, unit, curve }
    }

    /// Would `SCurve::advance_target_along_track` start leg `nx` now that leg `cur` has
    /// `remaining` seconds left? The combined target at the middle of the overlap must be near
    /// the corner, slow enough and within the corner accelerations.
    fn turn_ok(&self, cur: usize, nx: usize, t_cur: f64, remaining: f64, corner: &Corner) -> bool {
        let a = self.curve[cur].at(t_cur + 0.5 * remaining);
        let b = self.curve[nx].at(0.5 * remaining);
        let pos = self.unit[cur] * a.p - self.delta[cur] + self.unit[nx] * b.p;
        let vel = self.unit[cur] * a.v + self.unit[nx] * b.v;
        let acc = self.unit[cur] * a.a + self.unit[nx] * b.a;
        let speed_min = self.curve[cur].vel_max().min(self.curve[nx].vel_max());
        let accel_z = self.curve[cur]
            .accel_z_max()
            .min(self.curve[nx].accel_z_max());
        pos.norm() < corner.radius_m
            && vel.norm() < speed_min
            && acc.x.hypot(acc.y) < corner.accel_mss
            && acc.z.abs() < accel_z
    }
}

/// The corner limits: WPNAV_RADIUS and the corner acceleration.
struct Corner {
    radius_m: f64,
    accel_mss: f64,
}

/// Fly a chain of waypoint legs from rest at `start`, every waypoint but the last one fast;
/// returns when each waypoint is reached, seconds from the chain's start. The last one is
/// reached when the target stops there.
fn fly_chain(start: Vector3<f64>, chain: &[ChainLeg], corner: &Corner) -> Vec<f64> {
    let legs = Legs::new(start, chain);
    let m = chain.len();
    let dt = 1.0 / LOOP_RATE_HZ;
    let mut elapsed = vec![0.0f64; m];
    let mut reached = Vec::with_capacity(m);
    let mut cur = 0;
    // Steps are counted, not accumulated, so that a long chain does not drift. Blending only
    // shortens a chain, so the legs flown one after the other bound the number of steps.
    let mut steps: u64 = 0;
    let bound: f64 = legs.curve.iter().map(|c| c.end_s()).sum::<f64>() / dt;
    let max_steps = bound.min(1e12) as u64 + 2 * m as u64 + 10;
    while cur < m && steps < max_steps {
        steps += 1;
        let clock = steps as f64 * dt;
        let c = &legs.curve[cur];
        elapsed[cur] = (elapsed[cur] + dt).min(c.end_s());
        let mut finished = elapsed[cur] >= c.end_s();
        if cur + 1 < m {
            let nx = cur + 1;
            let remaining = c.end_s() - elapsed[cur];
            if elapsed[nx] == 0.0 {
                if elapsed[cur] >= c.decel_start_s()
                    && remaining <= legs.curve[nx].accel_end_s()
                    && legs.turn_ok(cur, nx, elapsed[cur], remaining, corner)
                {
                    elapsed[nx] = dt.min(legs.curve[nx].end_s());
                }
            } else {
                elapsed[nx] = (elapsed[nx] + dt).min(legs.curve[nx].end_s());
                if elapsed[nx] >= remaining {
                    // Half way through the turn: this waypoint is reached.
                    finished = true;
                }
            }
        }
        if finished {
            reached.push(clock);
            cur += 1;
        }
    }
    debug_assert_eq!(cur, m, "chain did not finish within its bound");
    while reached.len() < m {
        reached.push(steps as f64 * dt);
    }
    reached
}

/// Square-root controller (`sqrt_controller` in `libraries/AP_Math/control.cpp`): linear
/// (gain `p`) near zero, constant deceleration `accel` further out.
fn sqrt_controller(error: f64, p: f64, accel: f64) -> f64 {
    let linear = accel / (p * p);
    if error.abs() > linear {
        error.signum() * (2.0 * accel * (error.abs() - 0.5 * linear)).sqrt()
    } else {
        error * p
    }
}

/// Duration of the final descent from `height_m` above the landing ground to touchdown
/// (`Mode::land_run_vertical_control`), integrated at the loop rate; the climb rate follows
/// its demand within WPNAV_ACCEL_Z and PSC_JERK_Z.
fn land_descent_s(height_m: f64, nav: &ArduCopterNav, speed_down_mps: f64) -> f64 {
    let land = nav.land_speed_cms / 100.0;
    let fast = if nav.land_speed_high_cms > 0.0 {
        nav.land_speed_high_cms / 100.0
    } else {
        speed_down_mps
    }
    .max(land);
    let low = (nav.land_alt_low_cm / 100.0).max(1.0);
    let accel = nav.wpnav_accel_z_cmss / 100.0;
    let jerk = nav.psc_jerk_z_msss;
    let dt = 1.0 / LOOP_RATE_HZ;
    let (mut alt, mut v, mut a) = (height_m, 0.0f64, 0.0f64);
    let mut steps: u64 = 0;
    while alt > 0.0 && steps < 100_000_000 {
        let demand = sqrt_controller(alt - low, nav.psc_posz_p, accel).clamp(land, fast);
        let a_want = sqrt_controller(demand - v, jerk / accel, jerk).clamp(-accel, accel);
        a += (a_want - a).clamp(-jerk * dt, jerk * dt);
        v += a * dt;
        alt -= v.max(0.0) * dt;
        steps += 1;
    }
    steps as f64 * dt
}

/// Fly `steps` as ArduCopter does.
pub fn fly(steps: &[Step], nav: &ArduCopterNav) -> FlightEstimate {
    let mut speed = Speeds {
        xy: nav.wpnav_speed_cms / 100.0,
        up: nav.wpnav_speed_up_cms / 100.0,
        down: nav.wpnav_speed_dn_cms / 100.0,
    };
    let corner = Corner {
        radius_m: nav.wpnav_radius_cm / 100.0,
        accel_mss: nav.corner_accel_mss(),
    };
    let accel_z = nav.wpnav_accel_z_cmss / 100.0;
    let mut est = FlightEstimate {
        autopilot: Autopilot::ArduPilot,
        airborne_s: 0.0,
        takeoff_s: 0.0,
        landing_s: 0.0,
        distance_m: 0.0,
        items: Vec::new(),
    };
    let mut t = 0.0;
    let mut pos: Vector3<f64> = Vector3::zeros();
    // A stop-to-stop leg (not fast: the next command is no waypoint).
    let single_leg = |from: Vector3<f64>, to: Vector3<f64>, lim: &TrackLimits| -> f64 {
        let d = to - from;
        SCurve::track(d.x.hypot(d.y), d.z, lim).end_s()
    };
    let mut i = 0;
    while i < steps.len() {
        match steps[i] {
            Step::Takeoff { index, alt_m } => {
                let h = (alt_m - pos.z).max(0.0);
                let climb = leg_time(h, 0.0, 0.0, speed.up, accel_z, accel_z, nav.psc_jerk_z_msss);
                t += climb.time_s;
                est.takeoff_s = climb.time_s;
                est.distance_m += h;
                pos.z += h;
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_TAKEOFF,
                    reached_s: t,
                });
                i += 1;
            }
            Step::ChangeSpeed {
                kind, speed_mps, ..
            } => {
                apply_speed(&mut speed, kind, speed_mps);
                i += 1;
            }
            Step::Waypoint { .. } => {
                // A chain: waypoints (and speed changes between them) up to a hold or the end.
                let mut chain = Vec::new();
                let mut indices = Vec::new();
                let mut hold = 0.0;
                while i < steps.len() {
                    match steps[i] {
                        Step::Waypoint { index, pos, hold_s } => {
                            chain.push(ChainLeg {
                                dest: pos,
                                limits: nav.limits(&speed),
                            });
                            indices.push(index);
                            i += 1;
                            if hold_s > 0.0 {
                                hold = hold_s;
                                break;
                            }
                        }
                        Step::ChangeSpeed {
                            kind, speed_mps, ..
                        } => {
                            apply_speed(&mut speed, kind, speed_mps);
                            i += 1;
                        }
                        _ => break,
                    }
                }
                let reached = fly_chain(pos, &chain, &corner);
                let mut from = pos;
                for ((leg, &at), &index) in chain.iter().zip(&reached).zip(&indices) {
                    est.distance_m += (leg.dest - from).norm();
                    from = leg.dest;
                    est.items.push(ItemTime {
                        index,
                        command: cmd::NAV_WAYPOINT,
                        reached_s: t + at,
                    });
                }
                t += reached.last().copied().unwrap_or(0.0) + hold;
                pos = from;
            }
            Step::Land {
                index,
                pos: land_at,
                ground_up_m,
            } => {
                if let Some((e, n)) = land_at {
                    let to = Vector3::new(e, n, pos.z);
                    t += single_leg(pos, to, &nav.limits(&speed));
                    est.distance_m += (to - pos).norm();
                    pos = to;
                }
                let h = (pos.z - ground_up_m).max(0.0);
                est.landing_s = land_descent_s(h, nav, speed.down);
                est.distance_m += h;
                t += est.landing_s;
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_LAND,
                    reached_s: t,
                });
                i += 1;
            }
            Step::ReturnToLaunch { index } => {
                let rtl_alt = nav.rtl_alt_cm / 100.0;
                let lim = nav.limits(&speed);
                if pos.z < rtl_alt {
                    let up = Vector3::new(pos.x, pos.y, rtl_alt);
                    t += single_leg(pos, up, &lim);
                    est.distance_m += rtl_alt - pos.z;
                    pos = up;
                }
                let home = Vector3::new(0.0, 0.0, pos.z);
                let mut rtl_speed = speed;
                if nav.rtl_speed_cms > 0.0 {
                    rtl_speed.xy = nav.rtl_speed_cms / 100.0;
                }
                t += single_leg(pos, home, &nav.limits(&rtl_speed));
                est.distance_m += (home - pos).norm();
                t += nav.rtl_loit_time_ms / 1000.0;
                est.landing_s = land_descent_s(home.z.max(0.0), nav, speed.down);
                est.distance_m += home.z.max(0.0);
                t += est.landing_s;
                pos = Vector3::zeros();
                est.items.push(ItemTime {
                    index,
                    command: cmd::NAV_RETURN_TO_LAUNCH,
                    reached_s: t,
                });
                i += 1;
            }
        }
    }
    est.airborne_s = t;
    est
}

/// `ModeAuto::do_change_speed`; `AC_WPNav::set_speed_xy` ignores speeds under
/// WPNAV_WP_SPEED_MIN (20 cm/s).
fn apply_speed(speed: &mut Speeds, kind: SpeedKind, v: f64) {
    match kind {
        SpeedKind::Horizontal if v < 0.2 => {}
        SpeedKind::Horizontal => speed.xy = v,
        SpeedKind::Climb => speed.up = v,
        SpeedKind::Descent => speed.down = v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn wp(index: usize, e: f64, n: f64, u: f64) -> Step {
        Step::Waypoint {
            index,
            pos: Vector3::new(e, n, u),
            hold_s: 0.0,
        }
    }

    fn nav() -> ArduCopterNav {
        ArduCopterNav::default()
    }

    /// WPNAV_RADIUS `radius_m`, the default corner acceleration (2 × 2.5 m/s²).
    fn corner(radius_m: f64) -> Corner {
        Corner {
            radius_m,
            accel_mss: nav().corner_accel_mss(),
        }
    }

    /// Leg limits at the default speeds.
    fn default_limits() -> TrackLimits {
        nav().limits(&Speeds {
            xy: 10.0,
            up: 2.5,
            down: 1.5,
        })
    }

    #[test]
    fn straight_through_waypoints_cost_nothing() {
        // Five collinear 200 m legs at 45 m: the corners blend completely (the decelerating and
        // the accelerating profile sum to the cruise speed), so the chain takes as long as one
        // 1000 m leg, to within a few loop steps.
        let (radius_2m, lim) = (corner(2.0), default_limits());
        let chain: Vec<ChainLeg> = (1..=5)
            .map(|k| ChainLeg {
                dest: Vector3::new(200.0 * k as f64, 0.0, 45.0),
                limits: lim,
            })
            .collect();
        let r = fly_chain(Vector3::new(0.0, 0.0, 45.0), &chain, &radius_2m);
        let one = SCurve::track(1000.0, 0.0, &lim).end_s();
        assert_relative_eq!(*r.last().unwrap(), one, epsilon = 0.05);
        // Each intermediate waypoint is reached when the target passes it, 20 s apart.
        for w in r.windows(2).take(3) {
            assert_relative_eq!(w[1] - w[0], 20.0, epsilon = 0.05);
        }
    }

    #[test]
    fn a_right_angle_corner_nearly_stops() {
        // 90° turn: the combined target may only cut 2 m (WPNAV_RADIUS) from the corner, so the
        // next leg starts late in this one's deceleration: part of a stop-and-go is paid (the
        // recorded flight slows to about 3 m/s at its right-angle corners).
        let (radius_2m, lim) = (corner(2.0), default_limits());
        let chain = [
            ChainLeg {
                dest: Vector3::new(300.0, 0.0, 45.0),
                limits: lim,
            },
            ChainLeg {
                dest: Vector3::new(300.0, 300.0, 45.0),
                limits: lim,
            },
        ];
        let r = fly_chain(Vector3::new(0.0, 0.0, 45.0), &chain, &radius_2m);
        let stop_and_go = 2.0 * SCurve::track(300.0, 0.0, &lim).end_s();
        let blended = SCurve::track(600.0, 0.0, &lim).end_s();
        assert!(r[1] < stop_and_go - 2.0, "{r:?} vs {stop_and_go}");
        assert!(r[1] > blended + 1.0, "{r:?} vs {blended}");
        // A wider radius lets it cut the corner more: faster.
        let wide = fly_chain(Vector3::new(0.0, 0.0, 45.0), &chain, &corner(10.0));
        assert!(wide[1] < r[1] - 0.5, "{wide:?} vs {r:?}");
    }

    #[test]
    fn landing_from_105_m_matches_the_land_speeds() {
        // 95 m at WPNAV_SPEED_DN 1.5 m/s, slowing towards LAND_ALT_LOW 10 m, then 10 m at
        // LAND_SPEED 0.5 m/s: about 63 + 20 s plus the speed changes.
        let t = land_descent_s(105.0, &nav(), 1.5);
        assert!((84.0..90.0).contains(&t), "{t}");
        // LAND_SPEED_HIGH overrides WPNAV_SPEED_DN.
        let fast = ArduCopterNav {
            land_speed_high_cms: 300.0,
            ..nav()
        };
        assert!(land_descent_s(105.0, &fast, 1.5) < t - 25.0);
    }

    #[test]
    fn do_change_speed_applies_to_later_legs() {
        let steps = |s: Option<f64>| {
            let mut v = vec![Step::Takeoff {
                index: 0,
                alt_m: 45.0,
            }];
            if let Some(s) = s {
                v.push(Step::ChangeSpeed {
                    index: 1,
                    kind: SpeedKind::Horizontal,
                    speed_mps: s,
                });
            }
            v.push(wp(2, 0.0, 0.0, 45.0));
            v.push(wp(3, 2000.0, 0.0, 45.0));
            v.push(Step::Land {
                index: 4,
                pos: None,
                ground_up_m: 0.0,
            });
            v
        };
        let base = fly(&steps(None), &nav()).airborne_s;
        let slow = fly(&steps(Some(5.0)), &nav()).airborne_s;
        // 2000 m at 5 instead of 10 m/s: about 200 s more (less the shorter acceleration).
        assert!((190.0..201.0).contains(&(slow - base)), "{base} {slow}");
    }

    #[test]
    fn rtl_climbs_flies_home_loiters_and_lands() {
        let steps = [
            Step::Takeoff {
                index: 0,
                alt_m: 10.0,
            },
            wp(1, 500.0, 0.0, 10.0),
            Step::ReturnToLaunch { index: 2 },
        ];
        let e = fly(&steps, &nav());
        // Out 500 m at 10 m, climb to RTL_ALT 15 m, back 500 m, 5 s loiter, land from 15 m.
        assert_relative_eq!(
            e.distance_m,
            10.0 + 500.0 + 5.0 + 500.0 + 15.0,
            epsilon = 1e-6
        );
        let back = SCurve::track(500.0, 0.0, &default_limits()).end_s();
        assert!(e.airborne_s > e.items[1].reached_s + back + 5.0 + e.landing_s);
    }
}
