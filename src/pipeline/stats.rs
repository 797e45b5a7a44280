//! Per-layer statistics of a risk map (the table `riskroute risk-map` prints).

use crate::risk::RiskMap;

/// Mean and maximum of one quantity over a layer's free voxels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanMax {
    /// Mean over the free voxels (0 when there is none).
    pub mean: f64,
    /// Maximum over the free voxels (0 when there is none).
    pub max: f64,
}

/// One layer of a risk map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerStats {
    /// Layer index k.
    pub layer: usize,
    /// Centroid altitude above ground, metres.
    pub altitude_m: f64,
    /// Fatality cost (expected fatalities per flight hour).
    pub fatality: MeanMax,
    /// Property cost (unnormalised).
    pub property: MeanMax,
    /// Noise cost (unnormalised).
    pub noise: MeanMax,
    /// Total normalised cost.
    pub total: MeanMax,
    /// Obstacle voxels in the layer.
    pub obstacle_voxels: usize,
    /// Voxels in the layer.
    pub voxels: usize,
}

impl LayerStats {
    /// Percentage of the layer's voxels that are obstacles.
    pub fn obstacle_percent(&self) -> f64 {
        100.0 * self.obstacle_voxels as f64 / self.voxels as f64
    }
}

/// The statistics of every layer of `map`, bottom first.
pub fn layer_stats(map: &RiskMap) -> Vec<LayerStats> {
    let g = map.grid;
    let nc = g.columns();
    (0..g.nz)
        .map(|k| {
            let free: Vec<usize> = (k * nc..(k + 1) * nc)
                .filter(|&i| !map.obstacle[i])
                .collect();
            let stat = |v: &[f64]| {
                if free.is_empty() {
                    return MeanMax {
                        mean: 0.0,
                        max: 0.0,
                    };
                }
                let sum: f64 = free.iter().map(|&i| v[i]).sum();
                MeanMax {
                    mean: sum / free.len() as f64,
                    max: free.iter().map(|&i| v[i]).fold(0.0, f64::max),
                }
            };
            LayerStats {
                layer: k,
                altitude_m: g.layer_altitude(k),
                fatality: stat(&map.fatality),
                property: stat(&map.property),
                noise: stat(&map.noise),
                total: stat(&map.total),
                obstacle_voxels: nc - free.len(),
                voxels: nc,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;
    use crate::risk::Weights;

    #[test]
    fn means_and_maxima_skip_obstacles() {
        let g = GridSpec {
            nx: 2,
            ny: 1,
            nz: 2,
            l_xy_m: 10.0,
            l_z_m: 10.0,
        };
        let map = RiskMap::from_categories(
            g,
            vec![1.0, 3.0, 5.0, 100.0],
            vec![0.0; 4],
            vec![2.0; 4],
            vec![false, false, false, true],
            Weights::default(),
        );
        let s = layer_stats(&map);
        assert_eq!(s.len(), 2);
        assert_eq!(
            s[0].fatality,
            MeanMax {
                mean: 2.0,
                max: 3.0
            }
        );
        assert_eq!(
            s[1].fatality,
            MeanMax {
                mean: 5.0,
                max: 5.0
            }
        );
        assert_eq!(
            (s[0].obstacle_percent(), s[1].obstacle_percent()),
            (0.0, 50.0)
        );
        assert_eq!(s[1].altitude_m, 15.0);
        assert_eq!(
            s[0].property,
            MeanMax {
                mean: 0.0,
                max: 0.0
            }
        );
    }
}
