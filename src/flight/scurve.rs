//! ArduPilot's jerk-limited straight-track profile, re-derived from the behaviour of
//! `libraries/AP_Math/SCurve.cpp` (ArduPilot/ardupilot): `SCurve::calculate_track`,
//! `SCurve::add_segments`, `SCurve::calculate_path`, and the raised-cosine jerk segments
//! (`calc_javp_for_segment_incr_jerk` / `_decr_jerk`).
//!
//! A leg of length L is flown stop to stop as 23 time segments: one initial point, seven for the
//! acceleration (jerk rises as a raised cosine of duration `tj`, stays at `Jm` for `t2`, falls
//! back; constant acceleration for `t4`; the mirror image for `t6`), seven for a speed change
//! (unused here: always empty), one constant-speed cruise, and seven for the deceleration (the
//! acceleration mirrored). The acceleration has to fit in half the leg; the jerk ramp time is
//! `tj = Jm·π / (2·snap)`. Speed and acceleration along the track are the largest that keep the
//! horizontal component within the horizontal limit and the vertical component within the climb
//! or descent limit (`kinematic_limit` in `libraries/AP_Math/control.cpp`).
//!
//! Everything is in metres and seconds here (ArduPilot works in cm internally; the parameters are
//! converted once in [`crate::flight::ardupilot`]). The closed forms below are our own
//! derivation; where ArduPilot solves a cubic for the reduced acceleration of a short leg we
//! bisect the same equation.

use std::f64::consts::PI;

/// The kinematic limits of one leg, metres and seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackLimits {
    /// Horizontal speed limit, m/s (WPNAV_SPEED).
    pub speed_xy_mps: f64,
    /// Climb speed limit, m/s (WPNAV_SPEED_UP).
    pub speed_up_mps: f64,
    /// Descent speed limit, m/s (WPNAV_SPEED_DN).
    pub speed_down_mps: f64,
    /// Horizontal acceleration limit, m/s² (WPNAV_ACCEL).
    pub accel_xy_mss: f64,
    /// Vertical acceleration limit, m/s² (WPNAV_ACCEL_Z).
    pub accel_z_mss: f64,
    /// Jerk limit, m/s³.
    pub jerk_msss: f64,
    /// Snap limit, m/s⁴.
    pub snap_mssss: f64,
}

/// The largest magnitude along a direction with horizontal extent `horiz` and vertical extent
/// `up` (positive up) whose horizontal component stays within `max_xy` and vertical component
/// within `max_up` (climbing) or `max_down` (descending). Same rule as ArduPilot's
/// `kinematic_limit` (`libraries/AP_Math/control.cpp`).
pub fn kinematic_limit(horiz: f64, up: f64, max_xy: f64, max_up: f64, max_down: f64) -> f64 {
    let len = horiz.hypot(up);
    if len <= 0.0 {
        return 0.0;
    }
    let max_z = if up > 0.0 { max_up } else { max_down };
    if horiz <= 0.0 {
        return max_z;
    }
    if up == 0.0 {
        return max_xy;
    }
    let slope = up.abs() / horiz;
    if slope < max_z / max_xy {
        max_xy * len / horiz
    } else {
        max_z * len / up.abs()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Constant jerk (0 for constant acceleration).
    Const,
    /// Jerk rising from 0 to `jerk` as a raised cosine.
    Rising,
    /// Jerk falling from `jerk` to 0 as a raised cosine.
    Falling,
}

/// Kinematic state at a segment end: time, acceleration, velocity, position along the track.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Time from the start of the leg, s.
    pub t: f64,
    /// Acceleration along the track, m/s².
    pub a: f64,
    /// Speed along the track, m/s.
    pub v: f64,
    /// Distance along the track, m.
    pub p: f64,
}

#[derive(Debug, Clone, Copy)]
struct Segment {
    kind: Kind,
    jerk: f64,
    end: State,
}

/// State after `tau` seconds of a segment of `kind`, `duration` and (peak) `jerk`, from `s0`.
fn advance(s0: State, kind: Kind, jerk: f64, duration: f64, tau: f64) -> State {
    let (a0, v0, p0) = (s0.a, s0.v, s0.p);
    let (a, v, p) = match kind {
        _ if duration <= 0.0 => (a0, v0, p0),
        Kind::Const => (
            a0 + jerk * tau,
            v0 + a0 * tau + 0.5 * jerk * tau * tau,
            p0 + v0 * tau + 0.5 * a0 * tau * tau + jerk * tau.powi(3) / 6.0,
        ),
        Kind::Rising | Kind::Falling => {
            // j(τ) = J/2 (1 ∓ cos(πτ/T)); integrated three times with k = T/π.
            let k = duration / PI;
            let (s, c) = (tau / k).sin_cos();
            let sign = if kind == Kind::Rising { -1.0 } else { 1.0 };
            let h = 0.5 * jerk;
            (
                a0 + h * (tau + sign * k * s),
                v0 + a0 * tau + h * (0.5 * tau * tau - sign * k * k * (c - 1.0)),
                p0 + v0 * tau
                    + 0.5 * a0 * tau * tau
                    + h * (tau.powi(3) / 6.0 + sign * (k * k * tau - k.powi(3) * s)),
            )
        }
    };
    State {
        t: s0.t + tau,
        a,
        v,
        p,
    }
}

/// The durations of one speed change (`SCurve::calculate_path`): jerk `jm`, ramp time `tj`,
/// constant-jerk times `t2` / `t6`, constant-acceleration time `t4`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Shape {
    jm: f64,
    tj: f64,
    t2: f64,
    t4: f64,
    t6: f64,
}

/// Distance of a speed change from `v0` with peak acceleration `am`, ramp duration `c`
/// (= 2·tj + t2) and `t4` at constant acceleration: the speed is point-symmetric about the
/// middle of the change, so the distance is the mean speed times the duration.
fn change_distance(v0: f64, am: f64, c: f64, t4: f64) -> f64 {
    (v0 + 0.5 * am * (c + t4)) * (2.0 * c + t4)
}

/// The constant-acceleration time that reaches `vm` or covers `l`, whichever comes first.
fn const_accel_time(v0: f64, am: f64, vm: f64, l: f64, c: f64) -> f64 {
    let t_vel = (vm - v0) / am - c;
    // (am/2)·t4² + (v0 + 1.5·am·c)·t4 + (2·c·v0 + am·c² − l) = 0, positive root.
    let (qa, qb, qc) = (0.5 * am, v0 + 1.5 * am * c, 2.0 * c * v0 + am * c * c - l);
    let t_dist = (-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa);
    t_vel.min(t_dist).max(0.0)
}

/// The fastest speed change from `v0` towards `vm` within distance `l` under snap `sm`, jerk
/// `jm`, acceleration `am` — the case analysis of `SCurve::calculate_path`.
fn shape(sm: f64, jm: f64, v0: f64, am: f64, vm: f64, l: f64) -> Shape {
    if !(sm > 0.0 && jm > 0.0 && am > 0.0 && vm > 0.0 && l > 0.0) || v0 >= vm {
        return Shape::default();
    }
    let mut tj = jm * PI / (2.0 * sm);
    let at = am
        .min((vm - v0) / (2.0 * tj))
        .min((l - 4.0 * v0 * tj) / (4.0 * tj * tj));
    if at <= 0.0 {
        return Shape::default();
    }
    if at < jm * tj {
        // Not even one full jerk ramp fits: shorten the ramp (from rest) or lower the jerk.
        let (jm, am) = if v0 == 0.0 {
            tj = tj
                .min((l * PI / (8.0 * sm)).powf(0.25))
                .min((vm * PI / (4.0 * sm)).cbrt())
                .min((am * PI / (2.0 * sm)).sqrt());
            let jm = 2.0 * sm * tj / PI;
            (jm, jm * tj)
        } else {
            (at / tj, at)
        };
        let t4 = if vm <= v0 + 2.0 * am * tj || l <= 4.0 * v0 * tj + 4.0 * am * tj * tj {
            0.0
        } else {
            const_accel_time(v0, am, vm, l, 2.0 * tj)
        };
        return Shape {
            jm,
            tj,
            t2: 0.0,
            t4,
            t6: 0.0,
        };
    }
    let c_full = tj + am / jm;
    if vm < v0 + am * c_full || l < change_distance(v0, am, c_full, 0.0) {
        // No constant-acceleration phase: the peak acceleration is lowered until the speed
        // change ends exactly at vm or exactly at l.
        let dv = vm - v0;
        let am_vel = 0.5 * jm * ((tj * tj + 4.0 * dv / jm).sqrt() - tj);
        let (mut lo, mut hi) = (jm * tj, am);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if change_distance(v0, mid, tj + mid / jm, 0.0) > l {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let am = am.min(am_vel).min(lo).max(jm * tj);
        let t2 = am / jm - tj;
        return Shape {
            jm,
            tj,
            t2,
            t4: 0.0,
            t6: t2,
        };
    }
    let t2 = am / jm - tj;
    Shape {
        jm,
        tj,
        t2,
        t4: const_accel_time(v0, am, vm, l, c_full),
        t6: t2,
    }
}

/// Append a segment of `kind`, `jerk` and `dur` seconds.
fn push(segs: &mut Vec<Segment>, kind: Kind, jerk: f64, dur: f64) {
    let prev = segs.last().expect("the initial segment").end;
    let dur = dur.max(0.0);
    let end = advance(prev, kind, jerk, dur, dur);
    segs.push(Segment { kind, jerk, end });
}

/// Append a jerk pulse: jerk rising to `jerk` over `tj`, held for `t_const`, falling over `tj`.
fn push_pulse(segs: &mut Vec<Segment>, tj: f64, jerk: f64, t_const: f64) {
    push(segs, Kind::Rising, jerk, tj);
    push(segs, Kind::Const, jerk, t_const);
    push(segs, Kind::Falling, jerk, tj);
}

/// A leg's stop-to-stop profile along its straight track.
#[derive(Debug, Clone)]
pub struct SCurve {
    segs: Vec<Segment>,
    vel_max: f64,
    accel_z_max: f64,
}

/// Index of the last acceleration segment, of the cruise segment and of the last segment.
const SEG_ACCEL_END: usize = 7;
const SEG_CONST: usize = 15;
const SEG_DECEL_END: usize = 22;

impl SCurve {
    /// The profile of a straight leg with horizontal extent `horiz_m` and vertical extent `up_m`
    /// (positive up). A zero-length leg has no segments and takes no time.
    pub fn track(horiz_m: f64, up_m: f64, lim: &TrackLimits) -> SCurve {
        let len = horiz_m.hypot(up_m);
        let vel_max = kinematic_limit(
            horiz_m,
            up_m,
            lim.speed_xy_mps,
            lim.speed_up_mps,
            lim.speed_down_mps,
        );
        let accel_max = kinematic_limit(
            horiz_m,
            up_m,
            lim.accel_xy_mss,
            lim.accel_z_mss,
            lim.accel_z_mss,
        );
        let mut c = SCurve {
            segs: Vec::new(),
            vel_max,
            accel_z_max: lim.accel_z_mss,
        };
        let usable = |v: f64| v.is_finite() && v > 0.0;
        if !(usable(len) && usable(vel_max) && usable(accel_max)) {
            return c;
        }
        let sh = shape(
            lim.snap_mssss,
            lim.jerk_msss,
            0.0,
            accel_max,
            vel_max,
            0.5 * len,
        );
        let mut segs = vec![Segment {
            kind: Kind::Const,
            jerk: 0.0,
            end: State::default(),
        }];
        push_pulse(&mut segs, sh.tj, sh.jm, sh.t2);
        push(&mut segs, Kind::Const, 0.0, sh.t4);
        push_pulse(&mut segs, sh.tj, -sh.jm, sh.t6);
        segs[SEG_ACCEL_END].end.a = 0.0;
        let top = segs[SEG_ACCEL_END].end;
        for _ in SEG_ACCEL_END + 1..SEG_CONST {
            push(&mut segs, Kind::Const, 0.0, 0.0);
        }
        let cruise = if top.v > 0.0 {
            ((len - 2.0 * top.p) / top.v).max(0.0)
        } else {
            0.0
        };
        push(&mut segs, Kind::Const, 0.0, cruise);
        push_pulse(&mut segs, sh.tj, -sh.jm, sh.t6);
        push(&mut segs, Kind::Const, 0.0, sh.t4);
        push_pulse(&mut segs, sh.tj, sh.jm, sh.t2);
        let last = &mut segs[SEG_DECEL_END].end;
        last.a = 0.0;
        last.v = last.v.max(0.0);
        c.segs = segs;
        c
    }

    /// Duration of the whole profile, s (0 for a zero-length leg).
    pub fn end_s(&self) -> f64 {
        self.segs.get(SEG_DECEL_END).map_or(0.0, |s| s.end.t)
    }

    /// End of the acceleration phase, s.
    pub fn accel_end_s(&self) -> f64 {
        self.segs.get(SEG_ACCEL_END).map_or(0.0, |s| s.end.t)
    }

    /// Start of the deceleration phase, s.
    pub fn decel_start_s(&self) -> f64 {
        self.segs.get(SEG_CONST).map_or(0.0, |s| s.end.t)
    }

    /// Largest speed along the track, m/s (the kinematic limit of its direction).
    pub fn vel_max(&self) -> f64 {
        self.vel_max
    }

    /// Vertical acceleration limit the leg was built with, m/s².
    pub fn accel_z_max(&self) -> f64 {
        self.accel_z_max
    }

    /// State at time `t` (clamped to the profile).
    pub fn at(&self, t: f64) -> State {
        if self.segs.is_empty() {
            return State {
                t,
                ..State::default()
            };
        }
        let t = t.clamp(0.0, self.end_s());
        let n = self.segs[1..]
            .iter()
            .position(|s| t < s.end.t)
            .map_or(self.segs.len() - 1, |i| i + 1);
        let prev = self.segs[n - 1].end;
        let seg = self.segs[n];
        let dur = seg.end.t - prev.t;
        let mut s = advance(prev, seg.kind, seg.jerk, dur, t - prev.t);
        s.p = s.p.max(0.0);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// ArduCopter defaults (AC_WPNav.cpp parameter table, AC_AttitudeControl ATC_INPUT_TC 0.15):
    /// 10 m/s, 2.5/1.5 m/s up/down, 2.5 m/s², 1 m/s² vertical, jerk 1 m/s³, snap from the
    /// input time constant (`AC_WPNav::calc_scurve_jerk_and_snap`).
    fn copter() -> TrackLimits {
        let jerk = 1.0;
        TrackLimits {
            speed_xy_mps: 10.0,
            speed_up_mps: 2.5,
            speed_down_mps: 1.5,
            accel_xy_mss: 2.5,
            accel_z_mss: 1.0,
            jerk_msss: jerk,
            snap_mssss: 0.5 * jerk * PI / (2.0 * 0.15),
        }
    }

    #[test]
    fn kinematic_limit_picks_the_binding_axis() {
        // Flat: the horizontal limit. Vertical: the climb / descent limit.
        assert_eq!(kinematic_limit(100.0, 0.0, 10.0, 2.5, 1.5), 10.0);
        assert_eq!(kinematic_limit(0.0, 30.0, 10.0, 2.5, 1.5), 2.5);
        assert_eq!(kinematic_limit(0.0, -30.0, 10.0, 2.5, 1.5), 1.5);
        // 141.9 m with 30 m down: the descent binds (30/141.9 > 1.5/10): 1.5 · L / 30.
        let l = 141.9f64.hypot(30.0);
        assert_relative_eq!(
            kinematic_limit(141.9, -30.0, 10.0, 2.5, 1.5),
            1.5 * l / 30.0
        );
        // Same leg climbing: the horizontal binds (30/141.9 < 2.5/10): 10 · L / 141.9.
        assert_relative_eq!(
            kinematic_limit(141.9, 30.0, 10.0, 2.5, 1.5),
            10.0 * l / 141.9
        );
        assert_eq!(kinematic_limit(0.0, 0.0, 10.0, 2.5, 1.5), 0.0);
    }

    #[test]
    fn jerk_ramp_time_is_twice_the_input_time_constant() {
        // tj = Jm·π/(2·snap) with snap = ½·Jm·π/(2·tc): tj = 2·tc = 0.3 s.
        let l = copter();
        let s = shape(l.snap_mssss, l.jerk_msss, 0.0, 2.5, 10.0, 500.0);
        assert_relative_eq!(s.tj, 0.3, epsilon = 1e-12);
        // Full acceleration 2.5 m/s² is reached: t2 = 2.5/1 − 0.3.
        assert_relative_eq!(s.t2, 2.2, epsilon = 1e-12);
    }

    #[test]
    fn long_flat_leg_reaches_cruise_and_stops_exactly() {
        let c = SCurve::track(567.6, 0.0, &copter());
        let top = c.at(c.accel_end_s());
        assert_relative_eq!(top.v, 10.0, epsilon = 1e-9);
        assert_relative_eq!(top.a, 0.0, epsilon = 1e-9);
        // From rest to 10 m/s at 2.5 m/s² with 2.5 s jerk ramps (tj 0.3, t2 2.2): the ramps take
        // 2·(2·0.3 + 2.2) = 5.6 s and give 2.5·2.8 = 7 m/s, the remaining 3 m/s take 1.2 s.
        assert_relative_eq!(c.accel_end_s(), 6.8, epsilon = 1e-9);
        // Mean speed 5 m/s over the change: 34 m.
        assert_relative_eq!(top.p, 34.0, epsilon = 1e-9);
        let end = c.at(c.end_s());
        assert_relative_eq!(end.p, 567.6, epsilon = 1e-6);
        assert_relative_eq!(end.v, 0.0, epsilon = 1e-9);
        // Stop to stop costs one acceleration's worth of time over cruising the whole leg.
        assert_relative_eq!(c.end_s(), 56.76 + 6.8, epsilon = 1e-6);
        // Speed never exceeds the limit and never goes negative along the way.
        let n = 2000;
        for i in 0..=n {
            let s = c.at(c.end_s() * i as f64 / n as f64);
            assert!(s.v >= -1e-9 && s.v <= 10.0 + 1e-9, "{s:?}");
            assert!(s.a.abs() <= 2.5 + 1e-9, "{s:?}");
        }
    }

    #[test]
    fn short_legs_never_overshoot_their_length() {
        for len in [0.01, 0.3, 2.0, 8.0, 20.0, 40.0, 69.0, 100.0] {
            let c = SCurve::track(len, 0.0, &copter());
            let mut last_p = 0.0;
            let n = 4000;
            for i in 0..=n {
                let s = c.at(c.end_s() * i as f64 / n as f64);
                assert!(s.p + 1e-9 >= last_p, "{len}: position went back at {s:?}");
                assert!(s.v <= 10.0 + 1e-9 && s.v >= -1e-9, "{len}: {s:?}");
                last_p = s.p;
            }
            assert_relative_eq!(c.at(c.end_s()).p, len, epsilon = 1e-6 * len.max(1.0));
            // Half way through (by symmetry) the leg is half flown.
            assert_relative_eq!(c.at(0.5 * c.end_s()).p, 0.5 * len, epsilon = 1e-6 * len);
        }
    }

    #[test]
    fn descent_bound_leg_flies_at_the_descent_limit() {
        // 141.9 m forward, 30 m down: 1.5 m/s vertical → 7.25 m/s along the track (the SITL
        // track shows 7.06 m/s horizontal and 1.49 m/s down on these legs).
        let c = SCurve::track(141.9, -30.0, &copter());
        let top = c.at(c.accel_end_s());
        assert_relative_eq!(top.v, 1.5 * 141.9f64.hypot(30.0) / 30.0, epsilon = 1e-9);
        assert_relative_eq!(top.v * 141.9 / 141.9f64.hypot(30.0), 7.0951, epsilon = 1e-3);
    }

    #[test]
    fn zero_length_leg_takes_no_time() {
        let c = SCurve::track(0.0, 0.0, &copter());
        assert_eq!(c.end_s(), 0.0);
        assert_eq!(c.at(1.0).p, 0.0);
    }
}
