//! Seeded draws with one fixed algorithm each, so that a seed means the same city whatever
//! `rand` version is in the tree.
//!
//! The synthetic city, the experiment patterns and the planners' seeded searches are pinned by
//! fingerprints (`tests/data/golden/default-plan.sha256`) and by reference values in unit tests.
//! rand 0.9 changed how `gen_range` turns generator output into numbers (Canon's method for
//! integers, `usize` drawn through `u32` when the range fits, a different scale for inclusive
//! float ranges), which would have moved every building of the default city. These are the
//! algorithms rand 0.8.5 used on a 64-bit target, written against the raw stream (`next_u32`,
//! `next_u64`) of [`rand::Rng`], so the values depend only on the generator (ChaCha8, seeded
//! with `SeedableRng::seed_from_u64`). Use them for every draw that feeds a fingerprint or a
//! reference value; tests that only need "some random input" may use `rand::RngExt` directly.
//!
//! Like `rand`, the range draws panic on an empty or non-finite range (a caller's bug, not
//! input: callers validate their parameters first).

use std::ops::{Range, RangeInclusive};

use rand::Rng;

/// The largest value [`unit_from_high_bits`] returns: 1 − 2⁻⁵².
const MAX_UNIT: f64 = 1.0 - f64::EPSILON;

/// A value in [0, 1) from the 52 high bits of `bits`: those bits as the mantissa of a float in
/// [1, 2), minus one (rand 0.8's `UniformFloat` sampling step).
fn unit_from_high_bits(bits: u64) -> f64 {
    f64::from_bits(0x3ff0_0000_0000_0000 | (bits >> 12)) - 1.0
}

/// The draws, for any generator of the `rand` family.
pub trait StableDraws: Rng {
    /// A uniform value in [0, 1) with 53 random bits (rand 0.8's `gen::<f64>()`).
    fn unit_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// `true` with probability `p` (rand 0.8's `gen_bool`: one `u64` compared with p·2⁶⁴;
    /// `p == 1` draws nothing).
    fn chance(&mut self, p: f64) -> bool {
        assert!(
            (0.0..=1.0).contains(&p),
            "probability {p} is outside [0, 1]"
        );
        if p == 1.0 {
            return true;
        }
        let threshold = (p * 2.0 * (1u64 << 63) as f64) as u64;
        self.next_u64() < threshold
    }

    /// A uniform value in `range` (rand 0.8's `gen_range(a..b)` for `f64`: draw again when
    /// rounding reaches the upper bound).
    fn uniform_f64(&mut self, range: Range<f64>) -> f64 {
        let (low, high) = (range.start, range.end);
        assert!(low < high, "empty range {low}..{high}");
        let scale = high - low;
        assert!(scale.is_finite(), "range {low}..{high} is not finite");
        loop {
            let v = unit_from_high_bits(self.next_u64()) * scale + low;
            if v < high {
                return v;
            }
        }
    }

    /// A uniform value in `range`, both ends included (rand 0.8's `gen_range(a..=b)` for `f64`:
    /// the scale is widened by 1/(1 − 2⁻⁵²), then narrowed ulp by ulp until the largest draw
    /// lands on or below the upper bound).
    fn uniform_f64_inclusive(&mut self, range: RangeInclusive<f64>) -> f64 {
        let (low, high) = (*range.start(), *range.end());
        assert!(low <= high, "empty range {low}..={high}");
        let mut scale = (high - low) / MAX_UNIT;
        assert!(scale.is_finite(), "range {low}..={high} is not finite");
        while scale * MAX_UNIT + low > high {
            scale = f64::from_bits(scale.to_bits() - 1);
        }
        unit_from_high_bits(self.next_u64()) * scale + low
    }

    /// A uniform integer in `0..n` (rand 0.8's `gen_range(0..n)` for `u32`: a widening multiply
    /// of one `u32`, rejecting the low word above the zone `(n << n.leading_zeros()) − 1`).
    fn below_u32(&mut self, n: u32) -> u32 {
        assert!(n > 0, "empty range 0..0");
        let zone = (n << n.leading_zeros()).wrapping_sub(1);
        loop {
            let m = u64::from(self.next_u32()) * u64::from(n);
            if m as u32 <= zone {
                return (m >> 32) as u32;
            }
        }
    }

    /// A uniform integer in `0..n` (rand 0.8's `gen_range(0..n)` for `u64`, and for `usize` on
    /// a 64-bit target: the same widening multiply on one `u64`).
    fn below_u64(&mut self, n: u64) -> u64 {
        assert!(n > 0, "empty range 0..0");
        let zone = (n << n.leading_zeros()).wrapping_sub(1);
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            if m as u64 <= zone {
                return (m >> 64) as u64;
            }
        }
    }

    /// A uniform index in `0..len` (rand 0.8's `gen_range(0..len)` on a 64-bit target).
    fn index(&mut self, len: usize) -> usize {
        assert!(len > 0, "cannot pick an index of an empty collection");
        self.below_u64(len as u64) as usize
    }

    /// A uniform integer in `range`, both ends included (rand 0.8's `gen_range(a..=b)` for
    /// `i32`: `a` plus a draw below the width, one `u32`).
    fn uniform_i32_inclusive(&mut self, range: RangeInclusive<i32>) -> i32 {
        let (low, high) = (*range.start(), *range.end());
        assert!(low <= high, "empty range {low}..={high}");
        match high.wrapping_sub(low).wrapping_add(1) as u32 {
            0 => self.next_u32() as i32, // the whole i32 range
            width => low.wrapping_add(self.below_u32(width) as i32),
        }
    }

    /// A uniform integer in `range`, both ends included (rand 0.8's `gen_range(a..=b)` for
    /// `u64`).
    fn uniform_u64_inclusive(&mut self, range: RangeInclusive<u64>) -> u64 {
        let (low, high) = (*range.start(), *range.end());
        assert!(low <= high, "empty range {low}..={high}");
        match high.wrapping_sub(low).wrapping_add(1) {
            0 => self.next_u64(), // the whole u64 range
            width => low.wrapping_add(self.below_u64(width)),
        }
    }
}

impl<R: Rng + ?Sized> StableDraws for R {}

#[cfg(test)]
mod tests {
    //! Reference values printed by rand 0.8.8 + rand_chacha 0.3.1 (`ChaCha8Rng::seed_from_u64`,
    //! the same calls through `gen_range`, `gen_bool`, `gen::<f64>`, `gen::<u64>`) before the
    //! upgrade to rand 0.10: they pin both the generator's stream and our draws.
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn draws_match_rand_0_8_for_a_seed() {
        let mut r = ChaCha8Rng::seed_from_u64(2024);
        let a: Vec<i32> = (0..4).map(|_| r.uniform_i32_inclusive(5..=25)).collect();
        let b: Vec<usize> = (0..4).map(|_| r.index(7)).collect();
        let c: Vec<f64> = (0..3).map(|_| r.uniform_f64(0.05..0.45)).collect();
        let d: Vec<f64> = (0..3)
            .map(|_| r.uniform_f64_inclusive(6.0..=30.0))
            .collect();
        let e: Vec<bool> = (0..6).map(|_| r.chance(0.6)).collect();
        let f: Vec<f64> = (0..3).map(|_| r.unit_f64()).collect();
        assert_eq!(a, [8, 25, 25, 19]);
        assert_eq!(b, [2, 2, 1, 6]);
        assert_eq!(
            c,
            [0.2617809808846467, 0.325619663793001, 0.13662307350760933]
        );
        assert_eq!(d, [12.05086227610091, 20.60626468591098, 11.76109368525149]);
        assert_eq!(e, [false, false, false, true, true, true]);
        assert_eq!(
            f,
            [0.7944504999525349, 0.6443872065232065, 0.35583616473622526]
        );
    }

    /// 5 000 mixed draws (u32- and u64-based interleaved, so the generator's buffer boundaries
    /// are crossed at odd word positions), folded into one FNV-style hash.
    #[test]
    fn long_mixed_sequence_matches_rand_0_8() {
        fn mix(h: u64, v: u64) -> u64 {
            (h ^ v).wrapping_mul(0x100_0000_01b3)
        }
        let mut r = ChaCha8Rng::seed_from_u64(7);
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for k in 0..500usize {
            h = mix(h, r.uniform_i32_inclusive(5..=25) as u64);
            h = mix(h, r.index(k % 13 + 1) as u64);
            h = mix(h, r.uniform_f64(-200.0..1200.0).to_bits());
            h = mix(h, r.uniform_f64_inclusive(6.0..=30.0).to_bits());
            h = mix(h, r.chance(0.6) as u64);
            h = mix(h, r.unit_f64().to_bits());
            h = mix(h, r.next_u64());
            h = mix(h, u64::from(r.below_u32(100)));
            h = mix(h, r.uniform_u64_inclusive(1..=30));
            h = mix(h, r.uniform_i32_inclusive(-3..=3) as u64);
        }
        assert_eq!(h, 0xdc666d1053e4ca52);
    }

    #[test]
    fn certain_chance_draws_nothing_and_degenerate_ranges_hit_their_bound() {
        let mut a = ChaCha8Rng::seed_from_u64(1);
        let mut b = a.clone();
        assert!(a.chance(1.0));
        assert!(!a.chance(0.0));
        b.next_u64(); // chance(1.0) drew nothing, chance(0.0) drew one u64
        assert_eq!(a.next_u64(), b.next_u64());
        assert_eq!(a.uniform_f64_inclusive(12.5..=12.5), 12.5);
        assert_eq!(a.uniform_i32_inclusive(3..=3), 3);
        assert_eq!(a.index(1), 0);
        assert_eq!(a.uniform_u64_inclusive(9..=9), 9);
    }

    #[test]
    fn draws_stay_in_their_ranges() {
        let mut r = ChaCha8Rng::seed_from_u64(99);
        for _ in 0..10_000 {
            let x = r.uniform_f64(-1.0..1.0);
            assert!((-1.0..1.0).contains(&x));
            let y = r.uniform_f64_inclusive(6.0..=30.0);
            assert!((6.0..=30.0).contains(&y));
            assert!(r.index(5) < 5);
            assert!((-3..=3).contains(&r.uniform_i32_inclusive(-3..=3)));
            assert!((0.0..1.0).contains(&r.unit_f64()));
        }
    }

    #[test]
    #[should_panic(expected = "outside [0, 1]")]
    fn chance_rejects_a_probability_above_one() {
        ChaCha8Rng::seed_from_u64(0).chance(1.5);
    }
}
