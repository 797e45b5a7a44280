//! `floor`, `ceil` and `round` without the libm calls that `f64::floor` and friends are on the
//! x86-64 baseline (no SSE4.1 `roundsd`): the hot loops of the risk map's column pass and of the
//! voxel walks call them per step. Each gives `std`'s value for every input (tests below).

// Why they are exact: below 2^52 in magnitude `x as i64` truncates exactly and `x - t` is the
// exact fraction; above it every f64 is already a whole number. NaN and ±∞ come back as they are;
// only the sign of a zero result can differ from `std`'s (callers cast it or add to it).
/// 2^52: every f64 of at least this magnitude is a whole number.
const WHOLE: f64 = 4_503_599_627_370_496.0;

#[inline(always)]
pub(crate) fn floor(x: f64) -> f64 {
    if x.abs() < WHOLE {
        let t = x as i64 as f64;
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x
    }
}

#[inline(always)]
pub(crate) fn ceil(x: f64) -> f64 {
    -floor(-x)
}

/// Half away from zero, as `f64::round`.
#[inline(always)]
pub(crate) fn round(x: f64) -> f64 {
    if x.abs() < WHOLE {
        let t = x as i64 as f64;
        let d = x - t;
        if d >= 0.5 {
            t + 1.0
        } else if d <= -0.5 {
            t - 1.0
        } else {
            t
        }
    } else {
        x
    }
}

/// `x.floor() as i64`, exactly (the same value for every f64, NaN and out-of-range included),
/// without the `floor` library call that targets without SSE4.1 make (the per-column geometry
/// makes four per bin row per column).
#[inline]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.ceil() as i64`, exactly (see [`floor_i64`]).
#[inline]
pub(crate) fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) < x {
        t.saturating_add(1)
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_floor_and_ceil_are_exact() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.5,
            -2.5,
            1e-300,
            -1e-300,
            4503599627370495.5,
            -4503599627370495.5,
            9007199254740993.0,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
            f64::MIN,
        ];
        xs.extend((-2000..2000).map(|k| k as f64 * 0.37 - 0.001));
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "floor {x}");
            assert_eq!(ceil_i64(x), x.ceil() as i64, "ceil {x}");
        }
    }

    #[test]
    fn inline_floor_ceil_round_equal_the_std_ones() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            1.0 - f64::EPSILON / 2.0,
            -(1.0 - f64::EPSILON / 2.0),
            1e-300,
            -1e-300,
            4503599627370495.5,
            -4503599627370495.5,
            WHOLE,
            -WHOLE,
            WHOLE + 1.0,
            9.007199254740993e15,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
        ];
        // Whole numbers, halves and their neighbours, and a seeded spread of magnitudes.
        for k in -3000i64..3000 {
            let x = k as f64 * 0.25;
            xs.extend([x, x.next_up(), x.next_down()]);
        }
        let mut u = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..100_000 {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            let x = f64::from_bits(u);
            if x.is_finite() {
                xs.extend([x, x * 1e-300, (u % 100_000) as f64 / 997.0 - 50.0]);
            }
        }
        for x in xs {
            assert_eq!(floor(x), x.floor(), "floor({x:e})");
            assert_eq!(ceil(x), x.ceil(), "ceil({x:e})");
            assert_eq!(round(x), x.round(), "round({x:e})");
        }
        assert!(floor(f64::NAN).is_nan() && ceil(f64::NAN).is_nan() && round(f64::NAN).is_nan());
    }
}
