//! The endurance check (issue 11 point 5): a mission whose estimated airborne time exceeds the
//! UAV's endurance less its reserve is refused, with both times and how much shorter the path
//! must be.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// How the estimate compares with the usable endurance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnduranceMargin {
    /// Estimated airborne time, s.
    pub estimate_s: f64,
    /// The UAV's endurance, s.
    pub endurance_s: f64,
    /// Reserve, fraction of the endurance.
    pub reserve: f64,
    /// Endurance × (1 − reserve), s.
    pub usable_s: f64,
    /// usable − estimate, s (negative: beyond the usable endurance).
    pub margin_s: f64,
}

impl EnduranceMargin {
    /// Compare `estimate_s` with `endurance_s` less `reserve` (a fraction in [0, 1)).
    pub fn new(estimate_s: f64, endurance_s: f64, reserve: f64) -> EnduranceMargin {
        let usable_s = endurance_s * (1.0 - reserve);
        EnduranceMargin {
            estimate_s,
            endurance_s,
            reserve,
            usable_s,
            margin_s: usable_s - estimate_s,
        }
    }

    /// True when the estimate fits in the usable endurance.
    pub fn within(&self) -> bool {
        self.margin_s >= 0.0
    }
}

/// The mission would fly longer than the usable endurance.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("{}", self.describe())]
pub struct BeyondEndurance {
    /// The comparison (`estimate_s` is the lower bound when `lower_bound` is set).
    pub margin: EnduranceMargin,
    /// Cruise speed used to turn the excess time into a distance, m/s.
    pub cruise_speed_mps: f64,
    /// How much shorter the path must be, m (excess time × cruise speed: the long legs a
    /// shorter path drops are flown at the cruise speed).
    pub shorter_m: f64,
    /// The time compared is a lower bound known before any path is searched
    /// ([`crate::flight::bound`]): every mission between these endpoints is beyond.
    pub lower_bound: bool,
}

impl BeyondEndurance {
    fn describe(&self) -> String {
        let m = &self.margin;
        let usable = format!(
            "the usable endurance of {:.0} s ({:.1} min: {:.0} s less the {:.0} % reserve)",
            m.usable_s,
            m.usable_s / 60.0,
            m.endurance_s,
            100.0 * m.reserve
        );
        if self.lower_bound {
            format!(
                "the goal is out of reach: any flight from the start to it takes at least {} (flown straight, before any path is searched), more than {usable} by at least {:.0} s: the goal must be about {:.0} m closer at the {} m/s cruise speed",
                clock(m.estimate_s),
                -m.margin_s,
                self.shorter_m,
                self.cruise_speed_mps
            )
        } else {
            format!(
                "estimated flight time {} exceeds {usable} by {:.0} s: the path must be about {:.0} m shorter at the {} m/s cruise speed",
                clock(m.estimate_s),
                -m.margin_s,
                self.shorter_m,
                self.cruise_speed_mps
            )
        }
    }
}

/// Seconds as `1082 s (18.0 min)`.
pub fn clock(s: f64) -> String {
    format!("{:.0} s ({:.1} min)", s, s / 60.0)
}

/// Check `estimate_s` against `endurance_s` less `reserve`; `cruise_speed_mps` turns an excess
/// into the distance to save.
pub fn check(
    estimate_s: f64,
    endurance_s: f64,
    reserve: f64,
    cruise_speed_mps: f64,
) -> Result<EnduranceMargin, BeyondEndurance> {
    let margin = EnduranceMargin::new(estimate_s, endurance_s, reserve);
    if margin.within() {
        Ok(margin)
    } else {
        Err(BeyondEndurance {
            margin,
            cruise_speed_mps,
            shorter_m: -margin.margin_s * cruise_speed_mps,
            lower_bound: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_and_beyond() {
        // Phantom 4: 1680 s, 20 % reserve → 1344 s usable.
        let m = check(1082.0, 1680.0, 0.2, 10.0).unwrap();
        assert!((m.usable_s - 1344.0).abs() < 1e-9);
        assert!((m.margin_s - 262.0).abs() < 1e-9);
        // 47 min at 10 m/s (the 20 km corner-to-corner case).
        let e = check(2820.0, 1680.0, 0.2, 10.0).unwrap_err();
        assert!((e.shorter_m - 14_760.0).abs() < 1e-6);
        assert_eq!(
            e.to_string(),
            "estimated flight time 2820 s (47.0 min) exceeds the usable endurance of 1344 s \
             (22.4 min: 1680 s less the 20 % reserve) by 1476 s: the path must be about 14760 m \
             shorter at the 10 m/s cruise speed"
        );
        // A lower bound says so, and that no path helps.
        let b = BeyondEndurance {
            lower_bound: true,
            ..e
        };
        assert_eq!(
            b.to_string(),
            "the goal is out of reach: any flight from the start to it takes at least 2820 s \
             (47.0 min) (flown straight, before any path is searched), more than the usable \
             endurance of 1344 s (22.4 min: 1680 s less the 20 % reserve) by at least 1476 s: the \
             goal must be about 14760 m closer at the 10 m/s cruise speed"
        );
        // Exactly at the limit is allowed.
        assert!(check(1344.0, 1680.0, 0.2, 10.0).is_ok());
    }
}
