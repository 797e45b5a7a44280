//! The voxel layers as the report embeds them: 16-bit quantised, little-endian, base64, so a
//! 10 m city grid (100 × 160 × 12 voxels, four arrays) takes about 2 MB instead of the ~25 MB
//! a JSON of floats would.
//!
//! Quantisation: a value v of an array whose finite non-obstacle values span [min, max] is
//! stored as q = round((v − min) / (max − min) · 65534), clamped to 0..=65534; 65535 marks a
//! non-finite value (the obstacles of C_total). The browser shows min + q · (max − min) / 65534,
//! within (max − min) / 131068 of the true value.
//!
//! Grids too large for [`LAYER_BUDGET_BYTES`] are pooled: blocks of f × f columns (f the
//! smallest factor that fits) become one cell holding the block's largest value (risk is never
//! understated) and counting as an obstacle when any of its voxels is one.

use base64::Engine as _;
use serde::Serialize;

/// The most bytes the quantised arrays (before base64) may take; beyond it columns are pooled.
pub const LAYER_BUDGET_BYTES: usize = 6 * 1024 * 1024;

/// Code of a non-finite value.
pub const Q_NONE: u16 = u16::MAX;
/// Largest code of a finite value.
pub const Q_MAX: u16 = u16::MAX - 1;

/// How the grid is embedded: `pool` × `pool` columns per cell, `nx` × `ny` cells per layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Pooling {
    /// Columns per cell side (1 = every voxel as it is).
    pub pool: usize,
    /// Cells east.
    pub nx: usize,
    /// Cells north.
    pub ny: usize,
    /// Layers.
    pub nz: usize,
}

impl Pooling {
    /// The smallest pooling whose `arrays` u16 arrays fit in [`LAYER_BUDGET_BYTES`].
    pub fn for_grid(nx: usize, ny: usize, nz: usize, arrays: usize) -> Pooling {
        let mut pool = 1;
        loop {
            let (px, py) = (nx.div_ceil(pool), ny.div_ceil(pool));
            if px * py * nz * arrays * 2 <= LAYER_BUDGET_BYTES || (px == 1 && py == 1) {
                return Pooling {
                    pool,
                    nx: px,
                    ny: py,
                    nz,
                };
            }
            pool += 1;
        }
    }

    /// Cells in all layers.
    pub fn len(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// True for an empty grid.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One embedded array.
#[derive(Debug, Clone, Serialize)]
pub struct Layer {
    /// Key (`total`, `fatality`, `property`, `noise`).
    pub key: &'static str,
    /// What it is, for the switch.
    pub label: &'static str,
    /// Units of the values, for the legend and the hover text.
    pub unit: &'static str,
    /// Smallest finite non-obstacle value (code 0).
    pub min: f64,
    /// Largest finite non-obstacle value (code 65534).
    pub max: f64,
    /// The codes, u16 little-endian in (k, j, i) order of the pooled grid, base64.
    pub q: String,
}

/// The values of `src` (shape (nz, ny, nx) of the full grid) pooled by `p` (block maximum, NaN
/// when the block has no finite value), and the pooled obstacle flags (any obstacle).
pub fn pool(
    src: &[f64],
    obstacle: &[bool],
    nx: usize,
    ny: usize,
    p: Pooling,
) -> (Vec<f64>, Vec<bool>) {
    if p.pool == 1 {
        return (src.to_vec(), obstacle.to_vec());
    }
    let mut v = vec![f64::NAN; p.len()];
    let mut o = vec![false; p.len()];
    for k in 0..p.nz {
        for j in 0..ny {
            for i in 0..nx {
                let s = (k * ny + j) * nx + i;
                let d = (k * p.ny + j / p.pool) * p.nx + i / p.pool;
                o[d] |= obstacle[s];
                if src[s].is_finite() && (v[d].is_nan() || v[d] < src[s]) {
                    v[d] = src[s];
                }
            }
        }
    }
    (v, o)
}

/// Range of the finite non-obstacle values (as the PNG top views scale them), never empty.
pub fn range(values: &[f64], obstacle: &[bool]) -> (f64, f64) {
    crate::render::top::value_range(values, obstacle)
}

/// Quantise `values` over [`min`, `max`] (see the module docs).
pub fn quantise(values: &[f64], min: f64, max: f64) -> Vec<u16> {
    let span = max - min;
    values
        .iter()
        .map(|&v| {
            if !v.is_finite() {
                Q_NONE
            } else {
                ((v - min) / span * Q_MAX as f64)
                    .round()
                    .clamp(0.0, Q_MAX as f64) as u16
            }
        })
        .collect()
}

/// The value a code stands for (NaN for [`Q_NONE`]).
pub fn dequantise(q: u16, min: f64, max: f64) -> f64 {
    if q == Q_NONE {
        f64::NAN
    } else {
        min + q as f64 * (max - min) / Q_MAX as f64
    }
}

/// Codes as little-endian bytes, base64 (standard alphabet, padded).
pub fn encode_u16(q: &[u16]) -> String {
    let bytes: Vec<u8> = q.iter().flat_map(|v| v.to_le_bytes()).collect();
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Bytes as base64 (standard alphabet, padded).
pub fn encode_u8(b: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_round_trips_within_half_a_step() {
        let v = [0.0, 1e-9, 0.25, 0.5, 1.0, f64::INFINITY, f64::NAN];
        let q = quantise(&v, 0.0, 1.0);
        assert_eq!(q[0], 0);
        assert_eq!(q[4], Q_MAX);
        assert_eq!(q[5], Q_NONE);
        assert_eq!(q[6], Q_NONE);
        for (a, &c) in v.iter().zip(&q).take(5) {
            assert!((dequantise(c, 0.0, 1.0) - a).abs() <= 0.5 / Q_MAX as f64 + 1e-15);
        }
        assert!(dequantise(Q_NONE, 0.0, 1.0).is_nan());
        // Base64 of [1, 256] little-endian: 01 00 00 01.
        assert_eq!(encode_u16(&[1, 256]), "AQAAAQ==");
    }

    #[test]
    fn pooling_fits_the_budget_and_keeps_the_block_maximum() {
        // The 10 m city grid fits as it is.
        assert_eq!(Pooling::for_grid(100, 160, 12, 4).pool, 1);
        // A 600 × 600 × 12 map does not: 3 × 3 blocks fit.
        let p = Pooling::for_grid(600, 600, 12, 4);
        assert_eq!((p.pool, p.nx, p.ny), (3, 200, 200));
        assert!(p.len() * 8 <= LAYER_BUDGET_BYTES);
        // 3 × 2 × 1 grid pooled by 2: cells (0..2, 0..2) and (2, 0..2).
        let p = Pooling {
            pool: 2,
            nx: 2,
            ny: 1,
            nz: 1,
        };
        let src = [1.0, 5.0, 2.0, f64::INFINITY, 3.0, f64::NAN];
        let obst = [false, false, false, true, false, true];
        let (v, o) = pool(&src, &obst, 3, 2, p);
        assert_eq!(v[0], 5.0);
        assert!(o[0]);
        assert_eq!(v[1], 2.0);
        assert!(o[1]);
    }
}
