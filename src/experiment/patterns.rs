//! The seeded random urban patterns of the paper's §5.3 and the maps built on them.
//!
//! Pattern `i` of master seed `s` is the scenario's synthetic city with its own generator seed
//! and, per district (west and east half), a population density drawn uniformly from the
//! integers 5…25 × 10³ people/km²; building heights are log-normal (the generator's μ = 3.0467,
//! σ_ln = 0.5), traffic as in §5.1. Everything derives from (s, i) through ChaCha8, so a
//! pattern is the same on every machine and does not depend on how many patterns are run.

use super::ExperimentError;
use crate::airspace::Airspace;
use crate::city::{synthetic, City};
use crate::geo::GeoFrame;
use crate::grid::{GridSpec, Voxel};
use crate::pipeline::Geography;
use crate::risk::build::{build_risk_map, RiskParams};
use crate::risk::RiskMap;
use crate::scenario::{CitySource, Scenario};
use crate::seeded::StableDraws;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Parameters of one random pattern, derived from the base parameters.
pub fn pattern(
    base: &synthetic::SyntheticParams,
    seed: u64,
    index: usize,
) -> synthetic::SyntheticParams {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64 + 1);
    let west = rng.uniform_i32_inclusive(5..=25) as f64 * 1000.0;
    let east = rng.uniform_i32_inclusive(5..=25) as f64 * 1000.0;
    synthetic::SyntheticParams {
        seed: rng.next_u64(),
        west_population_density: west,
        east_population_density: east,
        ..base.clone()
    }
}

/// A city and its risk map on `grid` (the scenario's origin, ceiling and risk parameters),
/// with the route's columns kept free of buildings.
pub fn build_map(
    scenario: &Scenario,
    grid: &GridSpec,
    params: &synthetic::SyntheticParams,
    risk: &RiskParams,
    keep_free: &[(usize, usize)],
) -> (City, RiskMap) {
    let city = synthetic::generate(grid, params, keep_free);
    let airspace = Airspace {
        grid: *grid,
        frame: GeoFrame::new(scenario.origin),
        ceiling_m: scenario.ceiling_m,
        terrain: None,
    };
    let map = build_risk_map(&airspace, &city, risk);
    (city, map)
}

/// The synthetic city parameters the patterns vary (an error for a city read from files).
pub fn synthetic_base(geo: &Geography) -> Result<synthetic::SyntheticParams, ExperimentError> {
    match &geo.scenario.city {
        CitySource::Synthetic(p) => Ok(p.clone()),
        CitySource::Files(_) => Err(ExperimentError::NotSynthetic {
            source_name: geo.source_name.clone(),
        }),
    }
}

/// Pattern `index` of master seed `seed` on the scenario's grid, with the scenario's route.
#[derive(Debug, Clone)]
pub struct PatternMap {
    /// Its risk map.
    pub map: RiskMap,
    /// The route's start voxel.
    pub start: Voxel,
    /// The route's goal voxel.
    pub goal: Voxel,
    /// The city parameters drawn for it.
    pub params: synthetic::SyntheticParams,
}

/// Build pattern `index` of `seed` from the `base` city of `geo`'s scenario.
pub fn pattern_map(
    geo: &Geography,
    base: &synthetic::SyntheticParams,
    seed: u64,
    index: usize,
) -> PatternMap {
    let (start, goal) = geo.scenario.route();
    let params = pattern(base, seed, index);
    let (_, map) = build_map(
        &geo.scenario,
        &geo.scenario.grid,
        &params,
        &geo.scenario.risk,
        &[(start.i, start.j), (goal.i, goal.j)],
    );
    PatternMap {
        map,
        start,
        goal,
        params,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn densities_are_integers_in_range_and_reproducible() {
        let base = synthetic::SyntheticParams::default();
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..200 {
            let p = pattern(&base, 7, i);
            for d in [p.west_population_density, p.east_population_density] {
                assert!((5000.0..=25000.0).contains(&d) && d % 1000.0 == 0.0, "{d}");
                seen.insert(d as u64);
            }
            assert_eq!(p, pattern(&base, 7, i));
            assert_eq!(p.buildings, base.buildings);
        }
        assert_eq!(seen.len(), 21, "all 21 values drawn");
        assert_ne!(pattern(&base, 7, 0).seed, pattern(&base, 7, 1).seed);
        assert_ne!(pattern(&base, 7, 0), pattern(&base, 8, 0));
    }
}
