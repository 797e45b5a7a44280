//! The risk map: per-voxel costs and obstacles, the value every planner consumes.

use crate::grid::{GridSpec, Voxel};
use serde::{Deserialize, Serialize};

/// Weights α of the three risk categories (fatality, property, noise), SPEC §3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// Fatality weight.
    pub fatality: f64,
    /// Property-damage weight.
    pub property: f64,
    /// Noise weight.
    pub noise: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            fatality: 0.5,
            property: 0.25,
            noise: 0.25,
        }
    }
}

impl Weights {
    /// As an array (fatality, property, noise).
    pub fn as_array(&self) -> [f64; 3] {
        [self.fatality, self.property, self.noise]
    }

    /// Check SPEC §3: each in [0, 1], finite, summing to 1 (to 1e-9).
    pub fn validate(&self) -> Result<(), WeightsError> {
        for (name, value) in [
            ("fatality", self.fatality),
            ("property", self.property),
            ("noise", self.noise),
        ] {
            if !value.is_finite() || !(0.0..=1.0).contains(&value) {
                return Err(WeightsError::OutOfRange { name, value });
            }
        }
        let sum = self.fatality + self.property + self.noise;
        if (sum - 1.0).abs() > 1e-9 {
            return Err(WeightsError::Sum {
                weights: *self,
                sum,
            });
        }
        Ok(())
    }
}

/// Weights that break SPEC §3's rule.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// One weight outside [0, 1] (or not finite).
    #[error("weight {name} = {value} is outside [0, 1]")]
    OutOfRange {
        /// `fatality`, `property` or `noise`.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// The weights do not sum to 1.
    #[error("weights must sum to 1, got {} + {} + {} = {sum}", weights.fatality, weights.property, weights.noise)]
    Sum {
        /// The weights.
        weights: Weights,
        /// Their sum.
        sum: f64,
    },
}

/// A map's unnormalised categories and obstacles, before its total (each `grid.len()` long).
pub(crate) struct Categories {
    pub(crate) fatality: Vec<f64>,
    pub(crate) property: Vec<f64>,
    pub(crate) noise: Vec<f64>,
    pub(crate) obstacle: Vec<bool>,
}

/// The maxima of two sets of voxels, category by category.
pub(crate) fn max_each(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])]
}

/// Per-voxel risk: the normalised weighted total and the unnormalised categories.
///
/// All vectors have `grid.len()` entries in the grid's flat (nz, ny, nx) C order.
#[derive(Debug, Clone, PartialEq)]
pub struct RiskMap {
    /// The grid the map lives on.
    pub grid: GridSpec,
    /// C_total = Σ α_i ω_i C_i (Eq. 19); `f64::INFINITY` at obstacles (an invariant every
    /// constructor keeps, and code that edits the arrays must keep: the line-of-sight walks read
    /// obstacles from the cost alone).
    pub total: Vec<f64>,
    /// Unnormalised fatality cost C_r_f, expected fatalities per flight hour in the voxel.
    pub fatality: Vec<f64>,
    /// Unnormalised property-damage cost C_r_pd.
    pub property: Vec<f64>,
    /// Unnormalised noise cost C_r_n.
    pub noise: Vec<f64>,
    /// True where the voxel is an obstacle (building or no-fly zone).
    pub obstacle: Vec<bool>,
    /// The weights used for `total`.
    pub weights: Weights,
    /// max C_i over non-obstacle voxels, per category (fatality, property, noise); ω_i = 1/max.
    pub maxima: [f64; 3],
}

impl RiskMap {
    /// Build `total` (and `maxima`) from the categories, weights and obstacles (Eqs. 18–19). A
    /// category whose maximum is 0 contributes 0.
    pub fn from_categories(
        grid: GridSpec,
        fatality: Vec<f64>,
        property: Vec<f64>,
        noise: Vec<f64>,
        obstacle: Vec<bool>,
        weights: Weights,
    ) -> RiskMap {
        let n = grid.len();
        assert!(
            fatality.len() == n && property.len() == n && noise.len() == n && obstacle.len() == n
        );
        // The maximum is exact in any order, so it is taken in parallel (blocks of a layer).
        use rayon::prelude::*;
        const BLOCK: usize = 1 << 16;
        let maxima = obstacle
            .par_chunks(BLOCK)
            .enumerate()
            .map(|(b, obst)| {
                let mut m = [0.0f64; 3];
                for (o, idx) in obst.iter().zip(b * BLOCK..) {
                    if !o {
                        m[0] = m[0].max(fatality[idx]);
                        m[1] = m[1].max(property[idx]);
                        m[2] = m[2].max(noise[idx]);
                    }
                }
                m
            })
            .reduce(|| [0.0f64; 3], max_each);
        let categories = Categories {
            fatality,
            property,
            noise,
            obstacle,
        };
        Self::from_categories_and_maxima(grid, categories, weights, maxima)
    }

    /// [`RiskMap::from_categories`] with the maxima already taken (by a caller that computed
    /// the categories and took them on the way): `maxima` must be, per category, the maximum
    /// over non-obstacle voxels, starting from 0, as `from_categories` takes them.
    pub(crate) fn from_categories_and_maxima(
        grid: GridSpec,
        c: Categories,
        weights: Weights,
        maxima: [f64; 3],
    ) -> RiskMap {
        let n = grid.len();
        let lengths = [
            c.fatality.len(),
            c.property.len(),
            c.noise.len(),
            c.obstacle.len(),
        ];
        assert!(
            lengths.iter().all(|&l| l == n),
            "arrays of {lengths:?} for {n} voxels"
        );
        let mut map = RiskMap {
            grid,
            total: Vec::new(),
            fatality: c.fatality,
            property: c.property,
            noise: c.noise,
            obstacle: c.obstacle,
            weights,
            maxima,
        };
        map.total = map.weighted_total(weights);
        map
    }

    /// The total cost under other weights (same normalisation maxima), e.g. for the paper's
    /// Table 2 ablation. Obstacles are `+inf`.
    pub fn weighted_total(&self, w: Weights) -> Vec<f64> {
        let om = self.maxima.map(|m| if m > 0.0 { 1.0 / m } else { 0.0 });
        let a = w.as_array();
        use rayon::prelude::*;
        (0..self.grid.len())
            .into_par_iter()
            .map(|idx| {
                if self.obstacle[idx] {
                    f64::INFINITY
                } else {
                    a[0] * om[0] * self.fatality[idx]
                        + a[1] * om[1] * self.property[idx]
                        + a[2] * om[2] * self.noise[idx]
                }
            })
            .collect()
    }

    /// A map from a raw cost grid (`--cost-grid`): `+inf`/NaN mark obstacles; the categories are
    /// unknown and left at 0 (fatality metrics then read 0).
    pub fn from_raw_costs(grid: GridSpec, costs: Vec<f64>) -> RiskMap {
        let obstacle: Vec<bool> = costs.iter().map(|c| !c.is_finite()).collect();
        let total: Vec<f64> = costs
            .iter()
            .map(|&c| if c.is_finite() { c } else { f64::INFINITY })
            .collect();
        let max = total
            .iter()
            .copied()
            .filter(|c| c.is_finite())
            .fold(0.0, f64::max);
        let n = grid.len();
        RiskMap {
            grid,
            total,
            fatality: vec![0.0; n],
            property: vec![0.0; n],
            noise: vec![0.0; n],
            obstacle,
            weights: Weights {
                fatality: 1.0,
                property: 0.0,
                noise: 0.0,
            },
            maxima: [max, 0.0, 0.0],
        }
    }

    /// Total cost of a voxel.
    pub fn cost(&self, v: Voxel) -> f64 {
        self.total[self.grid.index(v)]
    }

    /// True when the voxel is an obstacle.
    pub fn is_obstacle(&self, v: Voxel) -> bool {
        self.obstacle[self.grid.index(v)]
    }
}
