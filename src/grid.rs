//! The airspace voxel grid (SPEC §1): indices, centroids and the 26-neighbour moves.
//!
//! Knows nothing of risk. Voxel (i, j, k) is 0-based: i east, j north, k up. The flat index is
//! `(k * ny + j) * nx + i`, i.e. C order of an array of shape (nz, ny, nx), the order of every
//! `.npy` riskroute writes.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The hard ceiling of the airspace in metres above ground (SPEC §1).
pub const MAX_CEILING_M: f64 = 120.0;

/// Shape and cell sizes of a voxel grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    /// Cells east.
    pub nx: usize,
    /// Cells north.
    pub ny: usize,
    /// Layers up.
    pub nz: usize,
    /// Horizontal cell size, metres.
    pub l_xy_m: f64,
    /// Layer thickness, metres.
    pub l_z_m: f64,
}

/// A voxel index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Voxel {
    /// East index.
    pub i: usize,
    /// North index.
    pub j: usize,
    /// Up index.
    pub k: usize,
}

impl Voxel {
    /// A voxel from its three indices.
    pub const fn new(i: usize, j: usize, k: usize) -> Self {
        Voxel { i, j, k }
    }
}

impl std::fmt::Display for Voxel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {}, {})", self.i, self.j, self.k)
    }
}

/// Errors building a grid.
#[derive(Debug, Error, PartialEq)]
pub enum GridError {
    /// A size is not a positive finite number.
    #[error("{what} must be a positive finite number of metres, got {value}")]
    NotPositive {
        /// Which quantity.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// Extent / cell ratio is not an integer.
    #[error("{what} extent {extent} m is not a whole multiple of the cell size {cell} m")]
    NotMultiple {
        /// Which axis.
        what: &'static str,
        /// Extent, metres.
        extent: f64,
        /// Cell size, metres.
        cell: f64,
    },
    /// Ceiling above the legal maximum.
    #[error("ceiling {0} m is above the 120 m maximum above ground (a scenario may set it lower, never higher)")]
    CeilingTooHigh(f64),
    /// Ceiling below one layer.
    #[error(
        "ceiling {ceiling} m is lower than one layer ({l_z} m): the grid would have no layers"
    )]
    NoLayers {
        /// Ceiling, metres.
        ceiling: f64,
        /// Layer thickness, metres.
        l_z: f64,
    },
    /// Too many voxels for the memory budget.
    #[error("grid of {nx}×{ny}×{nz} = {voxels} voxels would need about {need_bytes} bytes ({need_mib} MiB), over the memory budget of {budget_mib} MiB (use larger cells, or raise --memory-budget-mib or [limits] memory_budget_mib)", need_mib = need_bytes.div_ceil(1024 * 1024))]
    TooLarge {
        /// Cells east.
        nx: usize,
        /// Cells north.
        ny: usize,
        /// Layers.
        nz: usize,
        /// nx·ny·nz.
        voxels: u128,
        /// Estimated need, bytes (saturated at `u128::MAX`).
        need_bytes: u128,
        /// Budget, MiB.
        budget_mib: u128,
    },
}

/// Bytes per voxel the pipeline needs at peak (risk layers, obstacle mask, planner state); used
/// to refuse absurd grids before allocating anything.
pub const BYTES_PER_VOXEL_ESTIMATE: u128 = 64;

fn whole_ratio(what: &'static str, extent: f64, cell: f64) -> Result<usize, GridError> {
    let r = extent / cell;
    let n = r.round();
    // `!(..)` so that an infinite or NaN ratio (1e300 m / 1e-300 m) is refused, not cast to
    // usize::MAX (fuzz finding, see docs/FUZZING.md).
    if !((r - n).abs() <= 1e-9 * r.max(1.0)) || n < 1.0 || !r.is_finite() {
        return Err(GridError::NotMultiple { what, extent, cell });
    }
    Ok(n as usize)
}

fn positive(what: &'static str, value: f64) -> Result<f64, GridError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(GridError::NotPositive { what, value })
    }
}

impl GridSpec {
    /// Build a grid from extents, cell sizes and a ceiling, checking SPEC §1's rules and a memory
    /// budget in MiB.
    pub fn from_extent(
        x_m: f64,
        y_m: f64,
        l_xy_m: f64,
        l_z_m: f64,
        ceiling_m: f64,
        memory_budget_mib: u64,
    ) -> Result<GridSpec, GridError> {
        positive("extent east (x_m)", x_m)?;
        positive("extent north (y_m)", y_m)?;
        positive("cell size (l_xy_m)", l_xy_m)?;
        positive("layer thickness (l_z_m)", l_z_m)?;
        positive("ceiling (ceiling_m)", ceiling_m)?;
        if ceiling_m > MAX_CEILING_M {
            return Err(GridError::CeilingTooHigh(ceiling_m));
        }
        let nx = whole_ratio("east", x_m, l_xy_m)?;
        let ny = whole_ratio("north", y_m, l_xy_m)?;
        let nz = (ceiling_m / l_z_m + 1e-9).floor() as usize;
        if nz == 0 {
            return Err(GridError::NoLayers {
                ceiling: ceiling_m,
                l_z: l_z_m,
            });
        }
        let spec = GridSpec {
            nx,
            ny,
            nz,
            l_xy_m,
            l_z_m,
        };
        spec.check_budget(memory_budget_mib)?;
        Ok(spec)
    }

    /// Refuse the grid when its estimated peak memory exceeds `budget_mib`.
    pub fn check_budget(&self, budget_mib: u64) -> Result<(), GridError> {
        // Saturating: three usize factors can overflow even u128 (fuzz finding, see
        // docs/FUZZING.md), and a wrapped product would slip under the budget.
        let voxels = (self.nx as u128)
            .saturating_mul(self.ny as u128)
            .saturating_mul(self.nz as u128);
        let need = voxels.saturating_mul(BYTES_PER_VOXEL_ESTIMATE);
        let budget = budget_mib as u128 * 1024 * 1024;
        if need > budget
            || self
                .nx
                .checked_mul(self.ny)
                .and_then(|c| c.checked_mul(self.nz))
                .is_none()
        {
            return Err(GridError::TooLarge {
                nx: self.nx,
                ny: self.ny,
                nz: self.nz,
                voxels,
                need_bytes: need,
                budget_mib: budget_mib as u128,
            });
        }
        Ok(())
    }

    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// True when the grid has no voxel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of columns (nx·ny).
    pub fn columns(&self) -> usize {
        self.nx * self.ny
    }

    /// Flat index of a voxel (C order of shape (nz, ny, nx)).
    #[inline]
    pub fn index(&self, v: Voxel) -> usize {
        (v.k * self.ny + v.j) * self.nx + v.i
    }

    /// Column index (j * nx + i) of a voxel.
    #[inline]
    pub fn column(&self, v: Voxel) -> usize {
        v.j * self.nx + v.i
    }

    /// Voxel of a flat index.
    #[inline]
    pub fn voxel(&self, idx: usize) -> Voxel {
        let i = idx % self.nx;
        let rest = idx / self.nx;
        Voxel {
            i,
            j: rest % self.ny,
            k: rest / self.ny,
        }
    }

    /// True when (i, j, k) lies in the grid.
    #[inline]
    pub fn contains(&self, i: i64, j: i64, k: i64) -> bool {
        i >= 0
            && j >= 0
            && k >= 0
            && (i as usize) < self.nx
            && (j as usize) < self.ny
            && (k as usize) < self.nz
    }

    /// Centroid of a column in local metres (east, north).
    #[inline]
    pub fn column_centroid(&self, i: usize, j: usize) -> (f64, f64) {
        (
            (i as f64 + 0.5) * self.l_xy_m,
            (j as f64 + 0.5) * self.l_xy_m,
        )
    }

    /// Centroid altitude of layer k above local ground, metres (SPEC §1 Decision).
    #[inline]
    pub fn layer_altitude(&self, k: usize) -> f64 {
        (k as f64 + 0.5) * self.l_z_m
    }

    /// Bottom of layer k above local ground, metres.
    #[inline]
    pub fn layer_bottom(&self, k: usize) -> f64 {
        k as f64 * self.l_z_m
    }

    /// Centroid of a voxel in local metres (east, north, up above ground).
    pub fn centroid(&self, v: Voxel) -> (f64, f64, f64) {
        let (e, n) = self.column_centroid(v.i, v.j);
        (e, n, self.layer_altitude(v.k))
    }

    /// Extent east, metres.
    pub fn x_m(&self) -> f64 {
        self.nx as f64 * self.l_xy_m
    }

    /// Extent north, metres.
    pub fn y_m(&self) -> f64 {
        self.ny as f64 * self.l_xy_m
    }

    /// Length in metres of the move (di, dj, dk).
    #[inline]
    pub fn step_length(&self, di: i64, dj: i64, dk: i64) -> f64 {
        let h = self.l_xy_m;
        let v = self.l_z_m;
        (((di * di + dj * dj) as f64) * h * h + ((dk * dk) as f64) * v * v).sqrt()
    }

    /// The in-grid neighbours of `v` under the 26 moves, with step lengths in metres.
    pub fn neighbours(&self, v: Voxel) -> impl Iterator<Item = (Voxel, f64)> + '_ {
        MOVES.iter().filter_map(move |&(di, dj, dk)| {
            let (i, j, k) = (
                v.i as i64 + di as i64,
                v.j as i64 + dj as i64,
                v.k as i64 + dk as i64,
            );
            self.contains(i, j, k).then(|| {
                (
                    Voxel::new(i as usize, j as usize, k as usize),
                    self.step_length(di as i64, dj as i64, dk as i64),
                )
            })
        })
    }

    /// True when `a` → `b` is one of the 26 moves.
    pub fn is_move(a: Voxel, b: Voxel) -> bool {
        let d = |x: usize, y: usize| (x as i64 - y as i64).abs();
        let (di, dj, dk) = (d(a.i, b.i), d(a.j, b.j), d(a.k, b.k));
        di <= 1 && dj <= 1 && dk <= 1 && (di + dj + dk) > 0
    }
}

/// The 26 moves (Eq. 21): every (di, dj, dk) in {-1, 0, 1}³ except (0, 0, 0), in a fixed order.
pub const MOVES: [(i8, i8, i8); 26] = {
    let mut m = [(0i8, 0i8, 0i8); 26];
    let mut n = 0;
    let mut dk = -1i8;
    while dk <= 1 {
        let mut dj = -1i8;
        while dj <= 1 {
            let mut di = -1i8;
            while di <= 1 {
                if !(di == 0 && dj == 0 && dk == 0) {
                    m[n] = (di, dj, dk);
                    n += 1;
                }
                di += 1;
            }
            dj += 1;
        }
        dk += 1;
    }
    m
};

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> GridSpec {
        GridSpec::from_extent(6000.0, 6000.0, 100.0, 30.0, 120.0, 1024).unwrap()
    }

    #[test]
    fn paper_grid_shape_and_centroids() {
        let g = paper();
        assert_eq!((g.nx, g.ny, g.nz), (60, 60, 4));
        let alts: Vec<f64> = (0..4).map(|k| g.layer_altitude(k)).collect();
        assert_eq!(alts, vec![15.0, 45.0, 75.0, 105.0]);
        assert_eq!(g.centroid(Voxel::new(59, 59, 3)), (5950.0, 5950.0, 105.0));
    }

    #[test]
    fn index_roundtrip() {
        let g = paper();
        for idx in [0, 1, 59, 60, 3599, 3600, g.len() - 1] {
            assert_eq!(g.index(g.voxel(idx)), idx);
        }
        assert_eq!(g.index(Voxel::new(1, 2, 3)), (3 * 60 + 2) * 60 + 1);
    }

    #[test]
    fn bad_grids_are_refused() {
        assert_eq!(
            GridSpec::from_extent(6000.0, 6000.0, 100.0, 30.0, 150.0, 1024),
            Err(GridError::CeilingTooHigh(150.0))
        );
        assert!(matches!(
            GridSpec::from_extent(6050.0, 6000.0, 100.0, 30.0, 120.0, 1024),
            Err(GridError::NotMultiple { .. })
        ));
        assert!(matches!(
            GridSpec::from_extent(f64::NAN, 6000.0, 100.0, 30.0, 120.0, 1024),
            Err(GridError::NotPositive { .. })
        ));
        assert!(matches!(
            GridSpec::from_extent(6000.0, 6000.0, 100.0, 30.0, 20.0, 1024),
            Err(GridError::NoLayers { .. })
        ));
        let e = GridSpec::from_extent(600_000.0, 600_000.0, 1.0, 1.0, 120.0, 1024).unwrap_err();
        assert!(e.to_string().contains("MiB"), "{e}");
        assert!(e.to_string().contains("bytes"), "{e}");
    }

    /// Regression (fuzzing the scenario loader): an infinite extent/cell ratio became
    /// nx = usize::MAX, and nx·ny·nz then overflowed u128 in the budget check.
    #[test]
    fn absurd_ratios_and_shapes_are_refused_without_overflow() {
        assert!(matches!(
            GridSpec::from_extent(1e300, 1e300, 1e-300, 30.0, 120.0, 1024),
            Err(GridError::NotMultiple { .. })
        ));
        let g = GridSpec {
            nx: usize::MAX,
            ny: usize::MAX,
            nz: 4,
            l_xy_m: 1.0,
            l_z_m: 1.0,
        };
        let e = g.check_budget(u64::MAX).unwrap_err();
        assert!(
            matches!(
                e,
                GridError::TooLarge {
                    need_bytes: u128::MAX,
                    ..
                }
            ),
            "{e:?}"
        );
        // Fits u128 but not usize: still refused (len() would overflow).
        let g = GridSpec {
            nx: 1 << 40,
            ny: 1 << 40,
            nz: 1,
            ..g
        };
        assert!(g.check_budget(u64::MAX).is_err());
    }

    #[test]
    fn moves_and_neighbours() {
        assert_eq!(MOVES.len(), 26);
        let g = paper();
        assert_eq!(g.neighbours(Voxel::new(0, 0, 0)).count(), 7);
        assert_eq!(g.neighbours(Voxel::new(5, 5, 1)).count(), 26);
        let diag = g.step_length(1, 1, 1);
        assert!((diag - (100.0f64 * 100.0 * 2.0 + 900.0).sqrt()).abs() < 1e-12);
    }
}
