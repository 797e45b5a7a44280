//! The airspace: the voxel grid placed on the Earth (grid + WGS84 frame + ceiling + ground).
//!
//! This is the one place that turns a voxel into a WGS84 position, so planners never see degrees
//! and mission writers never see voxel arithmetic.

use crate::city::Terrain;
use crate::geo::{GeoFrame, LatLonAlt, LatLonBox};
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

    /// The column containing the point (lat, lon) (its local east/north through the WGS84 frame,
    /// SPEC §1), or how far outside the grid rectangle it lies.
    /// A point more than [`FAR_M`] away is measured from the grid's lat/lon span instead (a
    /// tangent plane is no measure of distance that far from its origin).
    pub fn column_of(&self, lat_deg: f64, lon_deg: f64) -> Result<(usize, usize), OutsideBy> {
        let (e, n) = self.frame.lonlat_to_local(lon_deg, lat_deg);
        column_at(&self.grid, e, n).map_err(|by| {
            if by.distance_m() > FAR_M {
                OutsideBy::of_box(&self.span(), lat_deg, lon_deg)
            } else {
                by
            }
        })
    }

    /// The smallest lat/lon box holding the grid rectangle.
    pub fn span(&self) -> LatLonBox {
        let mut b = LatLonBox::EMPTY;
        for (lat, lon) in self.boundary_latlon() {
            b.add(lat, lon);
        }
        b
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

/// Points this close outside the grid rectangle (metres) count as on its edge: a coordinate
/// printed from a boundary centroid or corner and read back must not be refused.
pub const EDGE_TOLERANCE_M: f64 = 1e-6;

/// How far a point lies outside the grid rectangle, metres: positive east (north) of it,
/// negative west (south), 0 on an axis where it is within the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutsideBy {
    /// Metres east of the east edge (> 0) or west of the west edge (< 0).
    pub east_m: f64,
    /// Metres north of the north edge (> 0) or south of the south edge (< 0).
    pub north_m: f64,
}

impl OutsideBy {
    /// Straight-line distance to the grid rectangle, metres.
    pub fn distance_m(&self) -> f64 {
        self.east_m.hypot(self.north_m)
    }
}

/// Beyond this distance from the grid (metres), how far a point is outside it is measured from
/// the grid's lat/lon span in the point's own frame.
pub const FAR_M: f64 = 50_000.0;

impl OutsideBy {
    /// How far (lat, lon) lies outside a lat/lon box: from the nearest point of the box, in the
    /// ENU frame of the point (0 on an axis where the point is within the box's range).
    pub fn of_box(b: &LatLonBox, lat_deg: f64, lon_deg: f64) -> OutsideBy {
        let (lat_q, lon_q) = (
            lat_deg.clamp(b.south_deg, b.north_deg),
            lon_deg.clamp(b.west_deg, b.east_deg),
        );
        let f = GeoFrame::new(LatLonAlt {
            lat_deg,
            lon_deg,
            alt_m: 0.0,
        });
        let (e, n) = f.lonlat_to_local(lon_q, lat_q);
        // The box is `e` east and `n` north of the point: the point is the opposite way.
        OutsideBy {
            east_m: if lon_q == lon_deg { 0.0 } else { -e },
            north_m: if lat_q == lat_deg { 0.0 } else { -n },
        }
    }
}

/// "512 m north and 40 m east": the north–south part first, each only when it is not zero.
impl std::fmt::Display for OutsideBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let metres = |v: f64| {
            if v.abs() < 10.0 {
                format!("{:.1} m", v.abs())
            } else {
                format!("{:.0} m", v.abs())
            }
        };
        let mut parts = Vec::new();
        if self.north_m != 0.0 {
            let dir = if self.north_m > 0.0 { "north" } else { "south" };
            parts.push(format!("{} {dir}", metres(self.north_m)));
        }
        if self.east_m != 0.0 {
            let dir = if self.east_m > 0.0 { "east" } else { "west" };
            parts.push(format!("{} {dir}", metres(self.east_m)));
        }
        f.write_str(&parts.join(" and "))
    }
}

/// The column (i, j) containing local (east, north) metres, or how far outside the grid it is.
/// A point on the east or north edge belongs to the last column; points within
/// [`EDGE_TOLERANCE_M`] outside count as on the edge.
pub fn column_at(grid: &GridSpec, east_m: f64, north_m: f64) -> Result<(usize, usize), OutsideBy> {
    let out = |v: f64, extent: f64| {
        if !v.is_finite() {
            f64::INFINITY
        } else if v < -EDGE_TOLERANCE_M {
            v
        } else if v > extent + EDGE_TOLERANCE_M {
            v - extent
        } else {
            0.0
        }
    };
    let by = OutsideBy {
        east_m: out(east_m, grid.x_m()),
        north_m: out(north_m, grid.y_m()),
    };
    if by.east_m != 0.0 || by.north_m != 0.0 {
        return Err(by);
    }
    let cell = |v: f64, n: usize| ((v.max(0.0) / grid.l_xy_m).floor() as usize).min(n - 1);
    Ok((cell(east_m, grid.nx), cell(north_m, grid.ny)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn air() -> Airspace {
        Airspace {
            grid: GridSpec::from_extent(200.0, 100.0, 10.0, 10.0, 120.0, 1024).unwrap(),
            frame: GeoFrame::new(LatLonAlt {
                lat_deg: 60.52,
                lon_deg: 26.93,
                alt_m: 0.0,
            }),
            ceiling_m: 120.0,
            terrain: None,
        }
    }

    #[test]
    fn columns_of_local_points() {
        let g = air().grid;
        assert_eq!(column_at(&g, 0.0, 0.0), Ok((0, 0)));
        assert_eq!(column_at(&g, 15.0, 99.9), Ok((1, 9)));
        assert_eq!(column_at(&g, 200.0, 100.0), Ok((19, 9)), "the far edges");
        assert_eq!(column_at(&g, -1e-7, 200.0 + 1e-7 - 100.0), Ok((0, 9)));
        let e = column_at(&g, 240.0, 612.0).unwrap_err();
        assert_eq!((e.east_m, e.north_m), (40.0, 512.0));
        assert_eq!(e.to_string(), "512 m north and 40 m east");
        let e = column_at(&g, -3.25, 50.0).unwrap_err();
        assert_eq!(e.to_string(), "3.2 m west");
        assert_eq!(
            column_at(&g, 5.0, -20.0).unwrap_err().to_string(),
            "20 m south"
        );
        assert!(column_at(&g, f64::NAN, 5.0).is_err());
    }

    /// Every column centroid, printed as lat/lon and read back, is its own column; the grid's
    /// span holds every corner.
    #[test]
    fn latlon_round_trips_to_the_column() {
        let a = air();
        for j in 0..a.grid.ny {
            for i in 0..a.grid.nx {
                let p = a.column_ground(i, j);
                assert_eq!(a.column_of(p.lat_deg, p.lon_deg), Ok((i, j)));
            }
        }
        let span = a.span();
        for (lat, lon) in a.boundary_latlon() {
            assert!(span.contains(lat, lon));
        }
        // 0.001° of latitude is about 111 m at 60° N: a point that far north of the north edge.
        let (lon, lat) = a.frame.local_to_lonlat(100.0, 100.0);
        let e = a.column_of(lat + 0.001, lon).unwrap_err();
        assert!(
            e.east_m.abs() < 0.1 && (e.north_m - 111.4).abs() < 0.5,
            "{e:?}"
        );
        // One degree north (about 111.4 km at 61° N) and far beyond: measured from the span.
        let e = a.column_of(lat + 1.0, lon).unwrap_err();
        assert!(
            e.east_m == 0.0 && (e.north_m - 111_400.0).abs() < 300.0,
            "{e:?}"
        );
        let e = a.column_of(1.3, 103.8).unwrap_err();
        assert!(
            e.north_m < -5.0e6 && e.east_m > 3.0e6 && e.distance_m() < 1.0e7,
            "Singapore is south and east, less than 10 000 km away: {e:?}"
        );
    }
}
