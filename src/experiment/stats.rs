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

/// The paper's mitigation interval (§5.3): with group 1 the mitigated (risk-based) and group 2
/// the unmitigated (distance-only) risks,
/// `[(x̄2 − x̄1) ± z·sqrt(s1²/n1 + s2²/n2)] / x̄2`, normal approximation.
pub fn mitigation_ci(mitigated: &[f64], unmitigated: &[f64], z: f64) -> (f64, f64) {
    let (m1, m2) = (mean(mitigated), mean(unmitigated));
    let se = (variance(mitigated) / mitigated.len().max(1) as f64
        + variance(unmitigated) / unmitigated.len().max(1) as f64)
        .sqrt();
    ((m2 - m1 - z * se) / m2, (m2 - m1 + z * se) / m2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table3_numbers_and_its_interval() {
        // The formula as printed, on the paper's own summary statistics (n = 100 each), gives
        // [41.88 %, 44.91 %]: the same centre as the published [42.64 %, 44.15 %] but twice
        // its width (the published half-width matches z·se/2). We use the formula as printed.
        let (x1, s1, x2, s2, n) = (18584.0f64, 1594657.0f64, 32831.0f64, 4859067.0f64, 100.0);
        let se = (s1 / n + s2 / n).sqrt();
        let lo = (x2 - x1 - Z95 * se) / x2;
        let hi = (x2 - x1 + Z95 * se) / x2;
        assert!(
            (lo - 0.41878).abs() < 1e-4 && (hi - 0.44912).abs() < 1e-4,
            "{lo} {hi}"
        );
        let centre = (0.4264 + 0.4415) / 2.0;
        assert!(((lo + hi) / 2.0 - centre).abs() < 1e-4);
        assert!(((hi - lo) / 2.0 - (0.4415 - 0.4264)).abs() < 2e-4);
    }

    #[test]
    fn small_samples() {
        assert_eq!(mean(&[1.0, 2.0, 3.0]), 2.0);
        assert_eq!(variance(&[1.0, 2.0, 3.0]), 1.0);
        assert_eq!(sd(&[5.0]), 0.0);
        let (lo, hi) = mitigation_ci(&[1.0, 1.0], &[2.0, 2.0], Z95);
        assert_eq!((lo, hi), (0.5, 0.5));
    }
}
