//! Sample statistics and the paper's confidence interval for the mitigation (§5.3).

/// Arithmetic mean (0 for an empty sample).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// Sample variance with the n − 1 denominator (0 below two values).
pub fn variance(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64
}

/// Sample standard deviation (n − 1).
pub fn sd(x: &[f64]) -> f64 {
    variance(x).sqrt()
}

/// z_{α/2} of the 95 % two-sided normal interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// What the paper's Table 3 gives of a sample: its size, mean and variance (n − 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleSummary {
    /// Sample size n.
    pub n: usize,
    /// Sample mean x̄.
    pub mean: f64,
    /// Sample variance s² (n − 1 denominator).
    pub variance: f64,
}

impl SampleSummary {
    /// The summary of `x`.
    pub fn of(x: &[f64]) -> SampleSummary {
        SampleSummary {
            n: x.len(),
            mean: mean(x),
            variance: variance(x),
        }
    }
}

/// A confidence interval of a relative mitigation: (μ2 − μ1) / x̄2 ∈ [low, high].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower bound (a fraction: 0.5 is 50 %).
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

impl Interval {
    /// The point estimate the interval is centred on.
    pub fn centre(&self) -> f64 {
        (self.low + self.high) / 2.0
    }

    /// True when `x` lies in the interval (bounds included).
    pub fn contains(&self, x: f64) -> bool {
        self.low <= x && x <= self.high
    }
}

/// The paper's mitigation interval (§5.3) from the two groups' summaries, group 1 the mitigated
/// (risk-based) and group 2 the unmitigated (distance-only) risks:
/// `[(x̄2 − x̄1) ± z·sqrt(s1²/n1 + s2²/n2)] / x̄2`, normal approximation.
pub fn mitigation_interval(
    mitigated: &SampleSummary,
    unmitigated: &SampleSummary,
    z: f64,
) -> Interval {
    let (m1, m2) = (mitigated.mean, unmitigated.mean);
    let se = (mitigated.variance / mitigated.n.max(1) as f64
        + unmitigated.variance / unmitigated.n.max(1) as f64)
        .sqrt();
    Interval {
        low: (m2 - m1 - z * se) / m2,
        high: (m2 - m1 + z * se) / m2,
    }
}

/// The paper's mitigation interval (§5.3) of two samples: [`mitigation_interval`] of their
/// summaries.
pub fn mitigation_ci(mitigated: &[f64], unmitigated: &[f64], z: f64) -> Interval {
    mitigation_interval(
        &SampleSummary::of(mitigated),
        &SampleSummary::of(unmitigated),
        z,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::paper;

    #[test]
    fn paper_table3_numbers_and_its_interval() {
        // The formula as printed, on the paper's own Table 3 (n = 100 each), gives
        // [41.88 %, 44.91 %]: the same centre as the published [42.64 %, 44.15 %] but twice
        // its width (the published half-width matches z·se/2). We use the formula as printed.
        // By hand: se = sqrt(1594657/100 + 4859067/100) = sqrt(64537.24) = 254.042;
        // z·se = 1.95996 · 254.042 = 497.91; (32831 − 18584 ∓ 497.91) / 32831 = 0.41878, 0.44912.
        let ci = mitigation_interval(&paper::TABLE3.mitigated, &paper::TABLE3.unmitigated, Z95);
        assert!(
            (ci.low - 0.41878).abs() < 1e-4 && (ci.high - 0.44912).abs() < 1e-4,
            "{ci:?}"
        );
        let published = paper::TABLE3.ci;
        assert!((ci.centre() - published.centre()).abs() < 1e-4);
        assert!(((ci.high - ci.low) / 2.0 - (published.high - published.low)).abs() < 2e-4);
    }

    /// `mitigation_ci` on samples with variance, against the paper's formula worked by hand.
    #[test]
    fn mitigation_ci_on_samples_with_variance() {
        // Group 1 (mitigated) 2, 4, 6: x̄1 = 4, s1² = ((−2)² + 0² + 2²) / 2 = 4.
        // Group 2 (unmitigated) 8, 10, 12, 14: x̄2 = 11, s2² = (9 + 1 + 1 + 9) / 3 = 20/3.
        // se = sqrt(4/3 + (20/3)/4) = sqrt(4/3 + 5/3) = sqrt(3) = 1.7320508.
        // z·se = 1.959964 · 1.7320508 = 3.3947572.
        // CI = (11 − 4 ∓ 3.3947572) / 11 = [3.6052428 / 11, 10.3947572 / 11]
        //    = [0.3277493, 0.9449779].
        let g1 = [2.0, 4.0, 6.0];
        let g2 = [8.0, 10.0, 12.0, 14.0];
        assert_eq!(
            SampleSummary::of(&g1),
            SampleSummary {
                n: 3,
                mean: 4.0,
                variance: 4.0
            }
        );
        let ci = mitigation_ci(&g1, &g2, Z95);
        assert!((ci.low - 0.327_749_3).abs() < 1e-7, "{ci:?}");
        assert!((ci.high - 0.944_977_9).abs() < 1e-7, "{ci:?}");
        assert!(ci.contains((11.0 - 4.0) / 11.0));
        // Swapping the groups is not symmetric: x̄2 is the denominator.
        let swapped = mitigation_ci(&g2, &g1, Z95);
        assert!((swapped.centre() - (4.0 - 11.0) / 4.0).abs() < 1e-12);
        // A wider z widens the interval about the same centre.
        let wide = mitigation_ci(&g1, &g2, 2.0 * Z95);
        assert!((wide.centre() - ci.centre()).abs() < 1e-12);
        assert!(wide.low < ci.low && wide.high > ci.high);
    }

    #[test]
    fn small_samples() {
        assert_eq!(mean(&[1.0, 2.0, 3.0]), 2.0);
        assert_eq!(variance(&[1.0, 2.0, 3.0]), 1.0);
        assert_eq!(sd(&[5.0]), 0.0);
        let ci = mitigation_ci(&[1.0, 1.0], &[2.0, 2.0], Z95);
        assert_eq!((ci.low, ci.high), (0.5, 0.5));
    }
}
