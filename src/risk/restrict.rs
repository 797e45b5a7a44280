//! Planning on part of the risk model: the paper's Table 2 ablation (`plan --risks`).

use super::map::Weights;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// One of the three risk categories of the model (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RiskCategory {
    /// Fatalities (people and vehicles on the ground).
    Fatality,
    /// Property damage.
    Property,
    /// Noise.
    Noise,
}

impl RiskCategory {
    /// Every category, in the order of [`Weights::as_array`].
    pub const ALL: [RiskCategory; 3] = [
        RiskCategory::Fatality,
        RiskCategory::Property,
        RiskCategory::Noise,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            RiskCategory::Fatality => "fatality",
            RiskCategory::Property => "property",
            RiskCategory::Noise => "noise",
        }
    }
}

impl fmt::Display for RiskCategory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a restriction of the weights is refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RestrictError {
    /// A name that is not a category.
    #[error("unknown category {0:?} (use fatality, property, noise)")]
    Unknown(String),
    /// Every chosen category has weight 0: nothing would be left to minimise.
    #[error("the chosen categories all have weight 0")]
    AllZero,
}

impl FromStr for RiskCategory {
    type Err = RestrictError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RiskCategory::ALL
            .into_iter()
            .find(|c| c.name() == s.trim())
            .ok_or_else(|| RestrictError::Unknown(s.trim().to_string()))
    }
}

impl Weights {
    /// The weights of `categories` only, renormalised to sum to 1; the others get 0.
    pub fn restrict(self, categories: &[RiskCategory]) -> Result<Weights, RestrictError> {
        let keep = |c: RiskCategory, w: f64| if categories.contains(&c) { w } else { 0.0 };
        let w = Weights {
            fatality: keep(RiskCategory::Fatality, self.fatality),
            property: keep(RiskCategory::Property, self.property),
            noise: keep(RiskCategory::Noise, self.noise),
        };
        let s = w.fatality + w.property + w.noise;
        if s <= 0.0 {
            return Err(RestrictError::AllZero);
        }
        Ok(Weights {
            fatality: w.fatality / s,
            property: w.property / s,
            noise: w.noise / s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restrict_renormalises_the_chosen_weights() {
        let w = Weights::default(); // 0.5, 0.25, 0.25
        let r = w
            .restrict(&[RiskCategory::Fatality, RiskCategory::Noise])
            .unwrap();
        assert_eq!(
            (r.fatality, r.property, r.noise),
            (0.5 / 0.75, 0.0, 0.25 / 0.75)
        );
        assert_eq!(w.restrict(&RiskCategory::ALL).unwrap(), w);
        let only_fatality = Weights {
            fatality: 1.0,
            property: 0.0,
            noise: 0.0,
        };
        assert_eq!(
            only_fatality.restrict(&[RiskCategory::Property]),
            Err(RestrictError::AllZero)
        );
        assert_eq!(only_fatality.restrict(&[]), Err(RestrictError::AllZero));
    }

    #[test]
    fn categories_parse_by_name() {
        for c in RiskCategory::ALL {
            assert_eq!(c.name().parse::<RiskCategory>(), Ok(c));
        }
        assert_eq!(" noise ".parse::<RiskCategory>(), Ok(RiskCategory::Noise));
        let e = "weather".parse::<RiskCategory>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown category \"weather\" (use fatality, property, noise)"
        );
    }
}
