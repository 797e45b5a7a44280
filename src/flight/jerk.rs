//! Constant-jerk (7-segment) speed profiles: the time and distance of a speed change and of a
//! leg flown from one speed to another. PX4's trajectory generator is of this kind
//! (`src/lib/motion_planning/VelocitySmoothing.cpp` in PX4/PX4-Autopilot: jerk-limited,
//! acceleration-limited, speed-limited); ArduCopter's vertical input shaping too (PSC_JERK_Z).

/// Time (s) and distance (m) to change speed from `v0` to `v1` (both ≥ 0) with acceleration at
/// most `accel` and jerk at most `jerk`. The speed is point-symmetric about the middle of the
/// change, so the distance is the mean speed times the time.
pub fn speed_change(v0: f64, v1: f64, accel: f64, jerk: f64) -> (f64, f64) {
    let dv = (v1 - v0).abs();
    if dv == 0.0 {
        return (0.0, 0.0);
    }
    let t = if dv >= accel * accel / jerk {
        dv / accel + accel / jerk
    } else {
        2.0 * (dv / jerk).sqrt()
    };
    (t, 0.5 * (v0 + v1) * t)
}

/// The speed reached from `v0` by accelerating (`v_goal` > `v0`) or decelerating towards
/// `v_goal` over exactly `dist` metres, when the full change does not fit.
fn speed_after(v0: f64, v_goal: f64, dist: f64, accel: f64, jerk: f64) -> f64 {
    let (mut lo, mut hi) = (v0.min(v_goal), v0.max(v_goal));
    // distance(v) is monotonic in v between v0 and v_goal: bisect for distance == dist.
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        let d = speed_change(v0, mid, accel, jerk).1;
        let too_far = d > dist;
        // Accelerating: too far means the speed is too high. Decelerating (v < v0): a lower
        // final speed takes longer, so too far means the speed is too low.
        if (v_goal > v0) == too_far {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A leg flown along a straight line: its duration and the speed at its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegTime {
    /// Duration, s.
    pub time_s: f64,
    /// Speed at the end of the leg, m/s (the requested one unless it could not be reached).
    pub end_speed_mps: f64,
}

/// The fastest way to fly `length` metres entering at `v_in` and leaving at `v_out`, never
/// faster than `v_max`, accelerating at most `accel_up`, braking at most `accel_down`, jerk at
/// most `jerk`: accelerate to the highest speed the length allows, cruise, brake.
pub fn leg_time(
    length: f64,
    v_in: f64,
    v_out: f64,
    v_max: f64,
    accel_up: f64,
    accel_down: f64,
    jerk: f64,
) -> LegTime {
    let v_in = v_in.clamp(0.0, v_max);
    let v_out = v_out.clamp(0.0, v_max);
    if length <= 0.0 {
        return LegTime {
            time_s: 0.0,
            end_speed_mps: v_in,
        };
    }
    // The end speed alone may not be reachable within the length.
    let accel_for = |a: f64, b: f64| if b > a { accel_up } else { accel_down };
    let (_, d_direct) = speed_change(v_in, v_out, accel_for(v_in, v_out), jerk);
    if d_direct >= length {
        let v_end = speed_after(v_in, v_out, length, accel_for(v_in, v_out), jerk);
        let (t, _) = speed_change(v_in, v_end, accel_for(v_in, v_end), jerk);
        return LegTime {
            time_s: t,
            end_speed_mps: v_end,
        };
    }
    let fits = |vp: f64| {
        speed_change(v_in, vp, accel_up, jerk).1 + speed_change(vp, v_out, accel_down, jerk).1
            <= length
    };
    let floor = v_in.max(v_out);
    let peak = if fits(v_max) {
        v_max
    } else {
        let (mut lo, mut hi) = (floor, v_max);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if fits(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    let (t1, d1) = speed_change(v_in, peak, accel_up, jerk);
    let (t2, d2) = speed_change(peak, v_out, accel_down, jerk);
    let cruise = if peak > 0.0 {
        (length - d1 - d2).max(0.0) / peak
    } else {
        0.0
    };
    LegTime {
        time_s: t1 + cruise + t2,
        end_speed_mps: v_out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn speed_change_hand_values() {
        // 0 → 5 m/s at 3 m/s², 4 m/s³: the full acceleration is reached (5 ≥ 9/4):
        // 5/3 + 3/4 s, mean speed 2.5 m/s.
        let (t, d) = speed_change(0.0, 5.0, 3.0, 4.0);
        assert_relative_eq!(t, 5.0 / 3.0 + 0.75);
        assert_relative_eq!(d, 2.5 * t);
        // A small change never reaches the acceleration limit: 2·sqrt(Δv/j).
        let (t, _) = speed_change(2.0, 2.5, 3.0, 4.0);
        assert_relative_eq!(t, 2.0 * (0.5f64 / 4.0).sqrt());
        assert_eq!(speed_change(3.0, 3.0, 1.0, 1.0), (0.0, 0.0));
    }

    #[test]
    fn long_leg_cruises_short_leg_does_not() {
        let long = leg_time(1000.0, 0.0, 0.0, 5.0, 3.0, 3.0, 4.0);
        let (ta, da) = speed_change(0.0, 5.0, 3.0, 4.0);
        assert_relative_eq!(
            long.time_s,
            2.0 * ta + (1000.0 - 2.0 * da) / 5.0,
            epsilon = 1e-9
        );
        // A leg too short to reach 5 m/s takes longer than length / 5 m/s but less than the
        // long leg's acceleration overhead.
        // A leg too short to reach 5 m/s (2·da > 4 m) is slower than cruising it, and quicker
        // than a full acceleration to 5 m/s and back.
        assert!(2.0 * da > 4.0);
        let short = leg_time(4.0, 0.0, 0.0, 5.0, 3.0, 3.0, 4.0);
        assert!(short.time_s > 4.0 / 5.0, "{short:?}");
        assert!(short.time_s < 2.0 * ta, "{short:?}");
        // Entering and leaving at the cruise speed costs nothing.
        let through = leg_time(100.0, 5.0, 5.0, 5.0, 3.0, 3.0, 4.0);
        assert_relative_eq!(through.time_s, 20.0);
    }

    #[test]
    fn unreachable_end_speed_is_reported() {
        // From 5 m/s, 1 m is far too short to stop.
        let l = leg_time(1.0, 5.0, 0.0, 5.0, 3.0, 3.0, 4.0);
        assert!(l.end_speed_mps > 0.0 && l.end_speed_mps < 5.0, "{l:?}");
        assert!(l.time_s > 0.0 && l.time_s < 1.0 / l.end_speed_mps, "{l:?}");
    }
}
