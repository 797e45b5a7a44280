//! A raw cost grid (`plan --cost-grid FILE.npy`): a `.npy` of shape (nz, ny, nx) and its
//! optional sidecar, checked and turned into a [`RiskMap`] with no place on Earth.
//!
//! The caller opens the files (the `.npy` is streamed: its header's shape is checked against the
//! memory budget before any data is read) and passes their names for the messages.

use crate::npy::{read_cost_grid, NpyError};
use crate::risk::sidecar::{GridSidecar, GridSidecarError};
use crate::risk::RiskMap;
use std::io::Read;
use thiserror::Error;

/// The sidecar of a cost grid, as read by the caller.
#[derive(Debug, Clone, Copy)]
pub struct SidecarText<'a> {
    /// File name, for messages.
    pub name: &'a str,
    /// Its text.
    pub text: &'a str,
}

/// Why a raw cost grid was refused. Each message starts with the file concerned.
#[derive(Debug, Error)]
pub enum CostGridError {
    /// The `.npy` cannot be read, has the wrong shape or type, or is over the memory budget.
    #[error("{file}")]
    Npy {
        /// The `.npy` file.
        file: String,
        /// Why.
        #[source]
        source: Box<NpyError>,
    },
    /// The sidecar is not valid.
    #[error("{file}")]
    Sidecar {
        /// The sidecar file.
        file: String,
        /// Why.
        #[source]
        source: GridSidecarError,
    },
    /// A negative cost (the planners need costs ≥ 0).
    #[error("{file}: voxel {voxel} has negative cost {value}: costs must be ≥ 0 (+inf or NaN = obstacle)")]
    NegativeCost {
        /// The `.npy` file.
        file: String,
        /// The first such voxel.
        voxel: crate::grid::Voxel,
        /// Its cost.
        value: f64,
    },
}

/// Read a cost grid from `data` (a `.npy` named `name`) with its optional sidecar, refusing a
/// shape over `budget_mib` before reading the data.
pub fn load_cost_grid<R: Read>(
    data: R,
    name: &str,
    sidecar: Option<SidecarText<'_>>,
    budget_mib: u64,
) -> Result<RiskMap, CostGridError> {
    let (shape, values) = read_cost_grid(data, budget_mib).map_err(|e| CostGridError::Npy {
        file: name.to_string(),
        source: Box::new(e),
    })?;
    let side = |source| CostGridError::Sidecar {
        file: sidecar.map(|s| s.name).unwrap_or_default().to_string(),
        source,
    };
    let cells = match sidecar {
        Some(s) => GridSidecar::from_json(s.text).map_err(side)?,
        None => GridSidecar::default(),
    };
    let grid = cells.grid(shape).map_err(side)?;
    if let Some((idx, &value)) = values.iter().enumerate().find(|(_, v)| **v < 0.0) {
        return Err(CostGridError::NegativeCost {
            file: name.to_string(),
            voxel: grid.voxel(idx),
            value,
        });
    }
    Ok(RiskMap::from_raw_costs(grid, values))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::npy::encode_f64;

    #[test]
    fn reads_shape_cell_sizes_and_obstacles() {
        let bytes = encode_f64(&[1, 2, 3], &[1.0, f64::NAN, 2.0, 0.5, f64::INFINITY, 0.0]);
        let side = SidecarText {
            name: "g.json",
            text: r#"{"l_xy_m": 10, "l_z_m": 5, "note": "other keys are ignored"}"#,
        };
        let map = load_cost_grid(&bytes[..], "g.npy", Some(side), 64).unwrap();
        assert_eq!((map.grid.nx, map.grid.ny, map.grid.nz), (3, 2, 1));
        assert_eq!((map.grid.l_xy_m, map.grid.l_z_m), (10.0, 5.0));
        assert_eq!(map.obstacle, [false, true, false, false, true, false]);
        let map = load_cost_grid(&bytes[..], "g.npy", None, 64).unwrap();
        assert_eq!((map.grid.l_xy_m, map.grid.l_z_m), (1.0, 1.0));
    }

    #[test]
    fn refusals_name_the_file() {
        let neg = encode_f64(&[1, 1, 2], &[1.0, -1.0]);
        let e = load_cost_grid(&neg[..], "neg.npy", None, 64).unwrap_err();
        assert_eq!(
            e.to_string(),
            "neg.npy: voxel (1, 0, 0) has negative cost -1: costs must be ≥ 0 (+inf or NaN = obstacle)"
        );
        let e = load_cost_grid(&b"garbage"[..], "bad.npy", None, 64).unwrap_err();
        assert!(matches!(e, CostGridError::Npy { .. }), "{e:?}");
        let line = crate::pipeline::PipelineError::from(e).reason();
        assert!(line.starts_with("bad.npy: not a valid .npy file"), "{line}");
        let ok = encode_f64(&[1, 1, 2], &[1.0, 1.0]);
        let side = SidecarText {
            name: "s.json",
            text: r#"{"l_xy_m": 0}"#,
        };
        let e = load_cost_grid(&ok[..], "ok.npy", Some(side), 64).unwrap_err();
        let line = crate::pipeline::PipelineError::from(e).reason();
        assert_eq!(
            line,
            "s.json: l_xy_m = 0: must be a positive number of metres"
        );
    }
}
