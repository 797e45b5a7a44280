//! The airspace: the voxel grid placed on the Earth (grid + WGS84 frame + ceiling + ground).
//!
//! This is the one place that turns a voxel into a WGS84 position, so planners never see degrees
//! and mission writers never see voxel arithmetic.

use crate::city::Terrain;
use crate::geo::{GeoFrame, LatLonAlt};
use crate::grid::{GridSpec, Voxel};

/// The grid on the Earth.
#[derive(Debug, Clone, PartialEq)]
pub struct Airspace {
    /// Voxel grid.
    pub grid: GridSpec,
    /// ENU frame at the grid's south-west corner (origin ground altitude AMSL).
    pub frame: GeoFrame,
    /// Ceiling, metres above ground (≤ 120).
    pub ceiling_m: f64,
    /// Terrain per column; None = flat at the origin altitude.
    pub terrain: Option<Terrain>,
}

impl Airspace {
    /// Ground elevation AMSL at a column centroid.
    pub fn ground_amsl(&self, i: usize, j: usize) -> f64 {
        match &self.terrain {
            Some(t) => t.centroid_amsl_m[j * self.grid.nx + i],
            None => self.frame.origin().alt_m,
        }
    }

    /// Lowest ground AMSL inside a column (for ceiling checks: height above ground is largest
    /// where the ground is lowest).
    pub fn ground_min_amsl(&self, i: usize, j: usize) -> f64 {
        match &self.terrain {
            Some(t) => t.min_amsl_m[j * self.grid.nx + i],
            None => self.frame.origin().alt_m,
        }
    }

    /// Highest ground AMSL inside a column (for clearance checks).
    pub fn ground_max_amsl(&self, i: usize, j: usize) -> f64 {
        match &self.terrain {
            Some(t) => t.max_amsl_m[j * self.grid.nx + i],
            None => self.frame.origin().alt_m,
        }
    }

    /// WGS84 position of a voxel centroid: lat/lon of the column centroid, altitude AMSL = ground
    /// at the column centroid + the layer's centroid height (SPEC §1 Decision).
    pub fn voxel_position(&self, v: Voxel) -> LatLonAlt {
        let (e, n, h) = self.grid.centroid(v);
        let (lon, lat) = self.frame.local_to_lonlat(e, n);
        LatLonAlt {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: self.ground_amsl(v.i, v.j) + h,
        }
    }

    /// WGS84 position of a column centroid on the ground.
    pub fn column_ground(&self, i: usize, j: usize) -> LatLonAlt {
        let (e, n) = self.grid.column_centroid(i, j);
        let (lon, lat) = self.frame.local_to_lonlat(e, n);
        LatLonAlt {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: self.ground_amsl(i, j),
        }
    }

    /// The grid boundary as (lat, lon) vertices, clockwise from the south-west corner.
    pub fn boundary_latlon(&self) -> Vec<(f64, f64)> {
        let (x, y) = (self.grid.x_m(), self.grid.y_m());
        [(0.0, 0.0), (0.0, y), (x, y), (x, 0.0)]
            .iter()
            .map(|&(e, n)| {
                let (lon, lat) = self.frame.local_to_lonlat(e, n);
                (lat, lon)
            })
            .collect()
    }
}
