//! The log-normal fit of building heights (SPEC §3, Decision (revised)): μ and σ_ln are the
//! mean and population standard deviation of ln h (maximum likelihood), computed from **exact**
//! moments so that equal heights give σ_ln = 0 exactly, whatever the order of summation.
//!
//! Why not floats: the column pass adds and subtracts moments (row prefix sums), and the textbook
//! Σ ln²h / n − (Σ ln h / n)² cancels: for equal heights it leaves ~1e-6 instead of 0, and the
//! log-normal density at e^μ, 1 / (h σ √(2π)), becomes a spike of 10⁴–10⁵ (issue 12).
//!
//! How: each ln h is rounded to an integer multiple q of 2^−e ([`LnScale`]; e is chosen per city
//! so that |q| ≤ 2^52, i.e. the rounding is at most one ulp of the largest |ln h|, < 1e-15 for
//! building heights). Σq and Σq² are kept exactly in 128-bit integers ([`LnMoments`]), so sums
//! and differences are exact. The variance is formed from the centred sum Σ(q − a)², a = ⌊Σq/n⌋,
//! itself exact in integers: only the final conversion to `f64` rounds, once. Heights that are
//! all equal give q all equal, Σ(q − a)² = 0 and σ_ln = 0 before the floor [`SIGMA_LN_MIN`].

/// The floor of every fitted σ_ln, local or city-wide (SPEC §3, Decision (revised)): building
/// heights are known to about ±10 % (OSM heights are whole metres, `building:levels` × 3 m is a
/// storey-quantised guess, untagged buildings all get the default height), so a spread below
/// ln 1.1 ≈ 0.1 is not information, and without a floor a fit of equal heights (σ_ln → 0) makes
/// the property density a spike.
pub const SIGMA_LN_MIN: f64 = 0.1;

/// The fixed-point scale of ln h: q = round(ln h · 2^e).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LnScale {
    /// The binary exponent e.
    pub exp: i32,
}

/// Bits of the largest |q|: 52, so that every q is an exact `f64` and Σq² over up to 2^21
/// values stays far inside `i128` (fewer bits when more values are summed, see
/// [`LnScale::for_ln_values`]).
const MAX_Q_BITS: i32 = 52;

impl LnScale {
    /// The scale for a set of ln h values (only finite values are looked at): the largest e with
    /// |q| ≤ 2^b for every value, b = 52, or fewer bits when there are more than 2^21 values, so
    /// that Σq² (and every intermediate of [`LnMoments::fit`]) fits in an `i128`:
    /// count · (2 · 2^b)² < 2^127.
    pub fn for_ln_values(values: impl Iterator<Item = f64>) -> LnScale {
        let (mut count, mut max_abs) = (0u64, 0.0f64);
        for v in values.filter(|v| v.is_finite()) {
            count += 1;
            max_abs = max_abs.max(v.abs());
        }
        let count_bits = (64 - count.leading_zeros()) as i32;
        let q_bits = MAX_Q_BITS.min((125 - count_bits) / 2);
        // Smallest k with max_abs ≤ 2^k (values below 2^-60 all round alike).
        let mut k = max_abs.max(f64::powi(2.0, -60)).log2().ceil() as i32;
        while f64::powi(2.0, k) < max_abs {
            k += 1;
        }
        while k > -60 && f64::powi(2.0, k - 1) >= max_abs {
            k -= 1;
        }
        LnScale { exp: q_bits - k }
    }

    /// The fixed-point value of `ln_h` (which must be finite and within the scale's range).
    pub fn quantise(&self, ln_h: f64) -> i64 {
        (ln_h * f64::powi(2.0, self.exp)).round() as i64
    }

    fn unit(&self) -> f64 {
        f64::powi(2.0, -self.exp)
    }
}

/// Exact moments (n, Σq, Σq²) of fixed-point ln h values. Integer arithmetic wraps, so partial
/// sums may be added and subtracted in any order (row prefix sums); the moments of any actual
/// set of values fit in an `i128` by the choice of [`LnScale`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LnMoments {
    /// Number of values.
    pub n: u64,
    s1: i128,
    s2: i128,
}

/// A fitted log-normal: μ and σ_ln of ln h (σ_ln before the floor [`SIGMA_LN_MIN`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogNormalFit {
    /// Mean of ln h.
    pub mu: f64,
    /// Population standard deviation of ln h, before the floor.
    pub sigma_ln: f64,
    /// Number of heights.
    pub n: usize,
}

impl LogNormalFit {
    /// σ_ln floored at `sigma_ln_min`.
    pub fn sigma_ln_floored(&self, sigma_ln_min: f64) -> f64 {
        self.sigma_ln.max(sigma_ln_min)
    }
}

impl LnMoments {
    /// Add one value q (with q² precomputed, as the column pass keeps it per building).
    #[inline]
    pub fn push_q(&mut self, q: i64, q2: i128) {
        self.n += 1;
        self.s1 = self.s1.wrapping_add(q as i128);
        self.s2 = self.s2.wrapping_add(q2);
    }

    /// Add one value q.
    #[inline]
    pub fn push(&mut self, q: i64) {
        self.push_q(q, (q as i128) * (q as i128));
    }

    /// The moments of both sets together.
    #[inline]
    pub fn plus(&self, o: &LnMoments) -> LnMoments {
        LnMoments {
            n: self.n.wrapping_add(o.n),
            s1: self.s1.wrapping_add(o.s1),
            s2: self.s2.wrapping_add(o.s2),
        }
    }

    /// The moments of `self` without the subset `o` (exact).
    #[inline]
    pub fn minus(&self, o: &LnMoments) -> LnMoments {
        LnMoments {
            n: self.n.wrapping_sub(o.n),
            s1: self.s1.wrapping_sub(o.s1),
            s2: self.s2.wrapping_sub(o.s2),
        }
    }

    /// μ and σ_ln (before the floor); `None` for no values.
    pub fn fit(&self, scale: LnScale) -> Option<LogNormalFit> {
        if self.n == 0 {
            return None;
        }
        let n = self.n as i128;
        // Σq = n·a + b with 0 ≤ b < n; Σ(q − a)² = Σq² − n·a² − 2ab, exactly (a is within the
        // values' range, so every term fits).
        let a = self.s1.div_euclid(n);
        let b = self.s1.rem_euclid(n);
        let centred = self
            .s2
            .wrapping_sub(n.wrapping_mul(a.wrapping_mul(a)))
            .wrapping_sub(2i128.wrapping_mul(a).wrapping_mul(b));
        debug_assert!(centred >= 0, "moments of no actual set of values");
        let (nf, bf) = (self.n as f64, b as f64);
        // Σ(q − mean)² = Σ(q − a)² − b²/n; 0 exactly when every q equals a (then b = 0).
        let var_q = ((centred as f64) - bf * bf / nf).max(0.0) / nf;
        let unit = scale.unit();
        Some(LogNormalFit {
            mu: (a as f64 + bf / nf) * unit,
            sigma_ln: var_q.sqrt() * unit,
            n: self.n as usize,
        })
    }
}

/// Maximum-likelihood log-normal fit (mean and population standard deviation of ln h, σ_ln before
/// the floor) of the heights that are finite and positive (others have no logarithm and take no
/// part); `None` when there are none.
pub fn fit_lognormal(heights: impl Iterator<Item = f64>) -> Option<LogNormalFit> {
    let ln: Vec<f64> = heights.filter_map(ln_height).collect();
    let scale = LnScale::for_ln_values(ln.iter().copied());
    let mut m = LnMoments::default();
    for &l in &ln {
        m.push(scale.quantise(l));
    }
    m.fit(scale)
}

/// ln h for a height that takes part in the fit (finite and > 0), else `None`.
pub fn ln_height(h_m: f64) -> Option<f64> {
    (h_m.is_finite() && h_m > 0.0).then(|| h_m.ln())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Mean and population standard deviation of ln h, two passes in `f64` (the reference).
    pub(crate) fn two_pass(heights: &[f64]) -> (f64, f64) {
        let ln: Vec<f64> = heights.iter().map(|h| h.ln()).collect();
        let n = ln.len() as f64;
        let mean = ln.iter().sum::<f64>() / n;
        let var = ln.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / n;
        (mean, var.sqrt())
    }

    #[test]
    fn known_values() {
        let f = fit_lognormal([10.0f64, 20.0, 40.0].into_iter()).unwrap();
        assert_eq!(f.n, 3);
        assert!((f.mu - 20.0f64.ln()).abs() < 1e-14);
        let want = (2.0f64 / 3.0).sqrt() * 2.0f64.ln();
        assert!((f.sigma_ln - want).abs() < 1e-14 * want, "{}", f.sigma_ln);
    }

    /// Regression (issue 12): equal heights gave σ_ln ≈ 1e-6 through cancellation. Now exactly 0,
    /// for counts and heights where Σ ln h / n is not exact in floating point.
    #[test]
    fn equal_heights_give_exactly_zero() {
        for h in [10.0, 18.0, 3.0, 0.3, 12.192, 1.0, 4321.5] {
            for n in [1usize, 3, 5, 6, 7, 49, 1000] {
                let f = fit_lognormal(std::iter::repeat_n(h, n)).unwrap();
                assert_eq!(f.sigma_ln, 0.0, "h {h} × {n}");
                assert!((f.mu - f64::ln(h)).abs() <= 1e-15 * f64::ln(h).abs().max(1.0));
            }
        }
        // Two groups of equal heights in one set are not equal heights.
        let f = fit_lognormal([18.0, 18.0, 18.0, 21.0].into_iter()).unwrap();
        assert!(f.sigma_ln > 0.05);
    }

    #[test]
    fn heights_one_percent_apart() {
        // Half at 20 m, half at 20.2 m: σ_ln = ln(1.01)/2 exactly in real arithmetic.
        let hs: Vec<f64> = (0..10)
            .map(|i| if i % 2 == 0 { 20.0 } else { 20.2 })
            .collect();
        let f = fit_lognormal(hs.iter().copied()).unwrap();
        let want = 1.01f64.ln() / 2.0;
        assert!(
            (f.sigma_ln - want).abs() <= 1e-12 * want,
            "{} vs {want}",
            f.sigma_ln
        );
        let (m, s) = two_pass(&hs);
        assert!((f.mu - m).abs() <= 1e-12 * m && (f.sigma_ln - s).abs() <= 1e-12 * s);
        // Below the floor: the density uses σ_min.
        assert!(f.sigma_ln < SIGMA_LN_MIN);
        assert_eq!(f.sigma_ln_floored(SIGMA_LN_MIN), SIGMA_LN_MIN);
    }

    #[test]
    fn heights_without_a_logarithm_take_no_part() {
        let f = fit_lognormal([0.0, 10.0, f64::NAN, 10.0, -3.0, f64::INFINITY].into_iter());
        let f = f.unwrap();
        assert_eq!((f.n, f.sigma_ln), (2, 0.0));
        assert!(fit_lognormal([0.0, -1.0].into_iter()).is_none());
        assert!(fit_lognormal(std::iter::empty()).is_none());
    }

    #[test]
    fn moments_subtract_exactly() {
        let hs = [3.0, 7.5, 12.0, 12.0, 40.0, 118.0, 9.0];
        let scale = LnScale::for_ln_values(hs.iter().map(|h: &f64| h.ln()));
        let mut all = LnMoments::default();
        let mut head = LnMoments::default();
        for (i, h) in hs.iter().enumerate() {
            let q = scale.quantise(h.ln());
            all.push(q);
            if i < 3 {
                head.push(q);
            }
        }
        let mut tail = LnMoments::default();
        for h in &hs[3..] {
            tail.push(scale.quantise(h.ln()));
        }
        assert_eq!(all.minus(&head), tail);
        assert_eq!(head.plus(&tail), all);
    }

    #[test]
    fn scale_keeps_q_within_52_bits() {
        for max in [0.0, 1e-30, 0.5, 1.0, 2.0, 2.0001, 4.6, 16.0, 709.0] {
            let s = LnScale::for_ln_values([max, -max / 3.0].into_iter());
            let q = s.quantise(max);
            assert!(q.unsigned_abs() <= 1 << 52, "{max}: {q}");
            if max >= 1e-18 {
                // Not wasteful: one bit more would overflow 52 bits.
                assert!(q.unsigned_abs() > 1 << 51, "{max}: {q} (exp {})", s.exp);
            }
        }
        // Many values: fewer bits, so Σq² of them all fits an i128.
        let s = LnScale::for_ln_values(std::iter::repeat_n(4.0, 1 << 23));
        assert!(s.quantise(4.0).unsigned_abs() <= 1 << 51);
    }

    proptest! {
        /// Against the two-pass fit: ≤ 1e-12 relative on μ and σ_ln (before the floor).
        #[test]
        fn matches_two_pass(hs in prop::collection::vec(2.0f64..300.0, 1..400)) {
            let f = fit_lognormal(hs.iter().copied()).unwrap();
            let (m, s) = two_pass(&hs);
            prop_assert!((f.mu - m).abs() <= 1e-12 * m.abs(), "mu {} vs {m}", f.mu);
            prop_assert!((f.sigma_ln - s).abs() <= 1e-12 * s + 1e-15, "sigma {} vs {s}", f.sigma_ln);
        }

        /// Storey-quantised heights (levels × 3 m), many equal: the fit of one repeated value is
        /// 0 exactly, and the fit does not depend on the order of the values.
        #[test]
        fn order_does_not_matter(levels in prop::collection::vec(1u32..12, 1..60), rot in 0usize..60) {
            let hs: Vec<f64> = levels.iter().map(|&l| l as f64 * 3.0).collect();
            let mut r = hs.clone();
            r.rotate_left(rot % hs.len());
            r.reverse();
            prop_assert_eq!(fit_lognormal(hs.iter().copied()), fit_lognormal(r.iter().copied()));
            let same = fit_lognormal(std::iter::repeat_n(hs[0], hs.len())).unwrap();
            prop_assert_eq!(same.sigma_ln, 0.0);
        }
    }
}
