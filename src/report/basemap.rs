//! The basemap from `city.geojson` in compact form: local metres east/north of the grid's
//! south-west corner, in whole decimetres, each ring or line one flat array `[x0, y0, x1, y1, …]`
//! (exterior rings only; holes are not drawn).

use crate::city::CityParts;
use geo::{LineString, Polygon};
use serde::Serialize;

/// A building footprint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Footprint {
    /// Height, metres.
    pub h: f64,
    /// Exterior ring, decimetres.
    pub r: Vec<i64>,
}

/// A named area (district or no-fly zone).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Area {
    /// Name.
    pub name: String,
    /// Exterior rings, decimetres.
    pub rings: Vec<Vec<i64>>,
    /// Floor of a no-fly zone, metres above ground (None: from the ground).
    pub floor_m: Option<f64>,
    /// Ceiling of a no-fly zone (None: the whole airspace).
    pub ceiling_m: Option<f64>,
}

/// The basemap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Basemap {
    /// Buildings.
    pub buildings: Vec<Footprint>,
    /// Roads, decimetres.
    pub roads: Vec<Vec<i64>>,
    /// Districts.
    pub districts: Vec<Area>,
    /// No-fly zones.
    pub no_fly: Vec<Area>,
    /// Amenity points, decimetres `[x, y]`.
    pub amenities: Vec<[i64; 2]>,
}

/// Metres → whole decimetres.
pub fn dm(v: f64) -> i64 {
    (v * 10.0).round() as i64
}

/// A line as flat decimetres.
pub fn flat(l: &LineString<f64>) -> Vec<i64> {
    l.coords().flat_map(|c| [dm(c.x), dm(c.y)]).collect()
}

fn ring(p: &Polygon<f64>) -> Vec<i64> {
    flat(p.exterior())
}

/// The basemap of a city.
pub fn basemap(city: &CityParts) -> Basemap {
    Basemap {
        buildings: city
            .buildings
            .iter()
            .flat_map(|b| {
                b.footprint.0.iter().map(|p| Footprint {
                    h: b.height_m,
                    r: ring(p),
                })
            })
            .collect(),
        roads: city.roads.iter().map(|r| flat(&r.line)).collect(),
        districts: city
            .districts
            .iter()
            .map(|d| Area {
                name: d.name.clone(),
                rings: d.area.0.iter().map(ring).collect(),
                floor_m: None,
                ceiling_m: None,
            })
            .collect(),
        no_fly: city
            .no_fly
            .iter()
            .map(|z| Area {
                name: z.name.clone(),
                rings: vec![ring(&z.area)],
                floor_m: z.floor_m,
                ceiling_m: z.ceiling_m,
            })
            .collect(),
        amenities: city
            .amenities
            .iter()
            .map(|a| [dm(a.pos.x()), dm(a.pos.y())])
            .collect(),
    }
}
