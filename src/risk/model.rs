//! The per-voxel formulas of the risk model (SPEC §3, paper Eqs. 1–17), as plain functions.

use crate::flight::{Autopilot, NavParams};
use serde::{Deserialize, Serialize};

/// A UAV profile (SPEC §3 table). Profiles are data: see `missions/uav_profiles.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavProfile {
    /// Display name.
    pub name: String,
    /// Mass m, kg.
    pub mass_kg: f64,
    /// Failure probability P_crash, per flight hour.
    pub p_crash_per_h: f64,
    /// Impact area S_hit, m².
    pub impact_area_m2: f64,
    /// Drag coefficient R_I.
    pub drag_coefficient: f64,
    /// Cruise speed, m/s (flight time and exposure).
    pub cruise_speed_mps: f64,
    /// Flight time on a full battery, s (the maker's figure): the endurance check's budget.
    pub endurance_s: f64,
    /// Fraction of the endurance kept in reserve (0.2 = 20 %): a mission may use at most
    /// `endurance_s × (1 − reserve)`.
    #[serde(default = "default_reserve")]
    pub reserve: f64,
    /// Autopilot whose navigation the flight-time estimate models.
    #[serde(default)]
    pub flight_time_autopilot: Autopilot,
    /// The autopilots' navigation parameters for the estimate (default: theirs).
    #[serde(default)]
    pub nav: NavParams,
}

/// Default endurance reserve: 20 % (issue 11).
pub const DEFAULT_RESERVE: f64 = 0.2;

fn default_reserve() -> f64 {
    DEFAULT_RESERVE
}

impl UavProfile {
    /// The DJI Phantom 4 of the paper (§5.1).
    pub fn phantom4() -> Self {
        UavProfile {
            name: "DJI Phantom 4".into(),
            mass_kg: 1.38,
            p_crash_per_h: 6.04e-5,
            impact_area_m2: 0.0188,
            drag_coefficient: 0.3,
            cruise_speed_mps: 10.0,
            // DJI's Phantom 4 specifications: "Max Flight Time: Approx. 28 minutes".
            endurance_s: 28.0 * 60.0,
            reserve: DEFAULT_RESERVE,
            flight_time_autopilot: Autopilot::ArduPilot,
            nav: NavParams::default(),
        }
    }
}

/// Physical and model constants (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Constants {
    /// Gravitational acceleration g, m/s² (serialized as `g`, the name risk.json has always used).
    #[serde(rename = "g")]
    pub gravity_mps2: f64,
    /// Air density ρ_A, kg/m³ (serialized as `air_density`).
    #[serde(rename = "air_density")]
    pub air_density_kg_m3: f64,
    /// α, J (impact energy for a 50 % fatality probability with S_c = 0.5).
    pub alpha_j: f64,
    /// β, J (impact energy below which fatality needs a very high value).
    pub beta_j: f64,
    /// Fatality probability for a vehicle hit R_f^v.
    pub rf_vehicle: f64,
    /// Gravity-model influence radius, km (σ = e^(1−r²)σ_avg inside, σ_avg outside).
    pub gravity_radius_km: f64,
    /// Noise source level L_h, dB.
    pub noise_level_db: f64,
    /// Noise offset distance d, m.
    pub noise_offset_m: f64,
    /// Noise threshold altitude h_thr, m.
    pub noise_threshold_m: f64,
    /// Noise level at h_thr, dB (fixes ϖ; SPEC Decision: 40 dB).
    pub noise_at_threshold_db: f64,
}

impl Default for Constants {
    fn default() -> Self {
        Constants {
            gravity_mps2: 9.8,
            air_density_kg_m3: 1.225,
            alpha_j: 1e6,
            beta_j: 100.0,
            rf_vehicle: 0.27,
            gravity_radius_km: 1.0,
            noise_level_db: 60.0,
            noise_offset_m: 9.144,
            noise_threshold_m: 40.0,
            noise_at_threshold_db: 40.0,
        }
    }
}

/// Impact speed after falling from `h_m` with quadratic drag (Eq. 2–4).
pub fn impact_speed(u: &UavProfile, c: &Constants, h_m: f64) -> f64 {
    let k = u.drag_coefficient * u.impact_area_m2 * c.air_density_kg_m3;
    (2.0 * u.mass_kg * c.gravity_mps2 / k * (1.0 - (-h_m * k / u.mass_kg).exp())).sqrt()
}

/// Terminal speed (h → ∞).
pub fn terminal_speed(u: &UavProfile, c: &Constants) -> f64 {
    let k = u.drag_coefficient * u.impact_area_m2 * c.air_density_kg_m3;
    (2.0 * u.mass_kg * c.gravity_mps2 / k).sqrt()
}

/// Impact energy ½mv², J (Eq. 5).
pub fn impact_energy(u: &UavProfile, c: &Constants, h_m: f64) -> f64 {
    let v = impact_speed(u, c, h_m);
    0.5 * u.mass_kg * v * v
}

/// Probability of fatality for a person hit, R_f^p (Eq. 6), with sheltering S_c ∈ (0, 1].
pub fn fatality_probability(c: &Constants, e_imp_j: f64, sheltering: f64) -> f64 {
    1.0 / (1.0
        + (c.alpha_j / c.beta_j).sqrt() * (c.beta_j / e_imp_j).powf(1.0 / (4.0 * sheltering)))
}

/// Fatality cost for people, C_r_p = P_crash · S_hit · σ_p · R_f^p (Eq. 7), σ_p in people/km².
pub fn people_cost(u: &UavProfile, sigma_p_per_km2: f64, rf_p: f64) -> f64 {
    u.p_crash_per_h * u.impact_area_m2 * (sigma_p_per_km2 * 1e-6) * rf_p
}

/// Fatality cost for vehicles, C_r_v = P_crash · S_hit · σ_v · R_f^v (Eqs. 8–9), σ_v per km².
pub fn vehicle_cost(u: &UavProfile, c: &Constants, sigma_v_per_km2: f64) -> f64 {
    u.p_crash_per_h * u.impact_area_m2 * (sigma_v_per_km2 * 1e-6) * c.rf_vehicle
}

/// Gravity-model factor e^(1 − r²) for r < radius, 1 beyond (Eqs. 10–11, SPEC Decision).
pub fn gravity_factor(c: &Constants, r_km: f64) -> f64 {
    if r_km >= c.gravity_radius_km {
        1.0
    } else {
        (1.0 - r_km * r_km).exp()
    }
}

/// Log-normal probability density f(x; μ, σ).
pub fn lognormal_pdf(x: f64, mu: f64, sigma: f64) -> f64 {
    lognormal_pdf_ln(x, x.ln(), mu, sigma)
}

/// [`lognormal_pdf`] with ln x given (`ln_x` = `x.ln()`): the same value, bit for bit, for a
/// caller that evaluates many densities at one x (the risk map, per layer).
#[inline]
pub fn lognormal_pdf_ln(x: f64, ln_x: f64, mu: f64, sigma: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let z = (ln_x - mu) / sigma;
    (-0.5 * z * z).exp() / (x * sigma * (2.0 * std::f64::consts::PI).sqrt())
}

/// Property-damage cost before coverage (Eqs. 13–14): f(e^μ) for h ≤ e^μ, f(h) above.
pub fn property_density(h_m: f64, mu: f64, sigma: f64) -> f64 {
    lognormal_pdf(h_m.max(mu.exp()), mu, sigma)
}

/// Property-damage cost (SPEC §3, Decision (revised)):
/// C_r_pd = ρ_b · f(max(h, e^μ); μ, max(σ_ln, σ_min)), with σ_ln the fitted value before the
/// floor (see [`super::fit::SIGMA_LN_MIN`]).
pub fn property_cost(coverage: f64, h_m: f64, mu: f64, sigma_ln: f64, sigma_ln_min: f64) -> f64 {
    coverage * property_density(h_m, mu, sigma_ln.max(sigma_ln_min))
}

/// The property density of one column (μ and floored σ fixed) at many altitudes (the risk map,
/// layer by layer): f(e^μ) is computed once, so an altitude at or below e^μ costs nothing and one
/// above it a single `exp` given ln h. [`PropertyDensity::at`] equals [`property_density`] with
/// σ = max(σ_ln, σ_min) bit for bit (a test).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropertyDensity {
    mu: f64,
    sigma: f64,
    exp_mu: f64,
    at_exp_mu: f64,
}

impl PropertyDensity {
    /// The density of a fit (μ, σ_ln before the floor), with σ floored at `sigma_ln_min`.
    pub fn new(mu: f64, sigma_ln: f64, sigma_ln_min: f64) -> PropertyDensity {
        let sigma = sigma_ln.max(sigma_ln_min);
        let exp_mu = mu.exp();
        PropertyDensity {
            mu,
            sigma,
            exp_mu,
            at_exp_mu: lognormal_pdf(exp_mu, mu, sigma),
        }
    }

    /// f(max(h, e^μ); μ, σ), with `ln_h` = `h_m.ln()`.
    #[inline]
    pub fn at(&self, h_m: f64, ln_h: f64) -> f64 {
        // `h_m.max(exp_mu)` is h when e^μ is NaN or below h, else e^μ (also when h is NaN).
        if self.exp_mu.is_nan() || h_m > self.exp_mu {
            lognormal_pdf_ln(h_m, ln_h, self.mu, self.sigma)
        } else {
            self.at_exp_mu
        }
    }
}

/// The noise weight ϖ such that the level at h_thr equals `noise_at_threshold_db`.
pub fn noise_weight(c: &Constants) -> f64 {
    c.noise_at_threshold_db * (c.noise_threshold_m.powi(2) + c.noise_offset_m.powi(2))
        / c.noise_level_db
}

/// Noise cost C_r_n(h) = ϖ L_h / (h² + d²) for h ≤ h_thr, else 0 (Eqs. 15–17).
pub fn noise_cost(c: &Constants, h_m: f64) -> f64 {
    if h_m > c.noise_threshold_m {
        0.0
    } else {
        noise_weight(c) * c.noise_level_db / (h_m * h_m + c.noise_offset_m * c.noise_offset_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn p4() -> (UavProfile, Constants) {
        (UavProfile::phantom4(), Constants::default())
    }

    #[test]
    fn impact_speed_reference_values() {
        let (u, c) = p4();
        for (h, v) in [
            (15.0, 16.8295),
            (45.0, 28.1017),
            (75.0, 35.0078),
            (105.0, 40.0075),
        ] {
            assert_relative_eq!(impact_speed(&u, &c, h), v, epsilon = 5e-4);
        }
        assert_relative_eq!(terminal_speed(&u, &c), 62.569, epsilon = 5e-4);
    }

    #[test]
    fn fatality_probability_reference_values() {
        let (u, c) = p4();
        for (h, rf) in [
            (15.0, 0.013787),
            (45.0, 0.022811),
            (75.0, 0.028258),
            (105.0, 0.032164),
        ] {
            let e = impact_energy(&u, &c, h);
            assert_relative_eq!(fatality_probability(&c, e, 0.5), rf, epsilon = 5e-7);
        }
    }

    #[test]
    fn vehicle_cost_reference_value() {
        let (u, c) = p4();
        assert_relative_eq!(
            vehicle_cost(&u, &c, 7120.0),
            2.18292e-9,
            max_relative = 1e-5
        );
    }

    #[test]
    fn noise_reference_values() {
        let c = Constants::default();
        assert_relative_eq!(noise_weight(&c), 1122.408, epsilon = 1e-3);
        assert_relative_eq!(noise_cost(&c, 15.0), 218.217, epsilon = 1e-3);
        assert_relative_eq!(noise_cost(&c, 30.0), 68.466, epsilon = 1e-3);
        assert_relative_eq!(noise_cost(&c, 40.0), 40.000, epsilon = 1e-9);
        assert_eq!(noise_cost(&c, 40.0001), 0.0);
    }

    #[test]
    fn gravity_model() {
        let c = Constants::default();
        assert_relative_eq!(gravity_factor(&c, 0.0), std::f64::consts::E);
        assert_relative_eq!(gravity_factor(&c, 0.5), 0.75f64.exp());
        assert_relative_eq!(gravity_factor(&c, 1.0), 1.0);
        assert_relative_eq!(gravity_factor(&c, 0.999_999), 1.0, epsilon = 1e-5);
        assert_eq!(gravity_factor(&c, 2.0), 1.0);
    }

    #[test]
    fn lognormal_piecewise_rule() {
        let (mu, s) = (3.0467f64, 0.5f64);
        let mode_cap = property_density(mu.exp(), mu, s);
        assert_eq!(property_density(5.0, mu, s), mode_cap);
        assert_eq!(property_density(15.0, mu, s), mode_cap);
        assert_relative_eq!(property_density(45.0, mu, s), lognormal_pdf(45.0, mu, s));
        assert!(property_density(45.0, mu, s) < mode_cap);
        // Density integrates to ~1.
        let dx = 0.01;
        let total: f64 = (1..20000)
            .map(|i| lognormal_pdf(i as f64 * dx, mu, s) * dx)
            .sum();
        assert_relative_eq!(total, 1.0, epsilon = 1e-3);
    }

    /// The per-column density equals `property_cost` (with coverage 1) bit for bit, at layer
    /// altitudes around e^μ, for σ_ln below and above the floor, and for odd μ.
    #[test]
    fn property_density_column_is_property_cost() {
        let mus = [
            3.0467,
            18f64.ln(),
            0.0,
            -2.0,
            1e-300,
            45f64.ln(),
            700.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut hs: Vec<f64> = (0..200).map(|k| 0.5 + 0.75 * k as f64).collect();
        hs.extend([45.0, 18.0, 1e-9, f64::NAN, f64::INFINITY]);
        for mu in mus {
            for sigma_ln in [0.0, 0.004, 0.1, 0.5, 2.0] {
                let d = PropertyDensity::new(mu, sigma_ln, 0.1);
                for &h in &hs {
                    let want = property_cost(1.0, h, mu, sigma_ln, 0.1);
                    let got = d.at(h, h.ln());
                    assert!(
                        got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                        "mu {mu} sigma {sigma_ln} h {h}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
