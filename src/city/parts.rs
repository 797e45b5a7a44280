//! The parts of a city as read from its source files (GeoJSON, OSM), in local metres, and the
//! clip to the grid (plus a margin) that every importer applies.

use super::{Amenity, Building, City, DefaultDensities, District, NoFlyZone, Road, Terrain};
use geo::{Coord, Intersects, Rect};
use std::collections::HashSet;

/// The parts of a city read from one source file, in local metres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CityParts {
    /// Districts, in file order.
    pub districts: Vec<District>,
    /// Amenities.
    pub amenities: Vec<Amenity>,
    /// Buildings.
    pub buildings: Vec<Building>,
    /// Roads.
    pub roads: Vec<Road>,
    /// No-fly zones.
    pub no_fly: Vec<NoFlyZone>,
    /// Features (or OSM elements) with no recognised role, skipped.
    pub skipped: usize,
}

impl CityParts {
    /// Append another source's parts (file order is kept: `self` first).
    pub fn extend(&mut self, other: CityParts) {
        self.districts.extend(other.districts);
        self.amenities.extend(other.amenities);
        self.buildings.extend(other.buildings);
        self.roads.extend(other.roads);
        self.no_fly.extend(other.no_fly);
        self.skipped += other.skipped;
    }

    /// Number of features held.
    pub fn len(&self) -> usize {
        self.districts.len()
            + self.amenities.len()
            + self.buildings.len()
            + self.roads.len()
            + self.no_fly.len()
    }

    /// True when nothing was imported.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The city made of these parts.
    pub fn into_city(self, defaults: DefaultDensities, terrain: Option<Terrain>) -> City {
        City {
            districts: self.districts,
            defaults,
            population: None,
            amenities: self.amenities,
            buildings: self.buildings,
            roads: self.roads,
            no_fly: self.no_fly,
            terrain,
        }
    }

    /// Drop every feature wholly outside the rectangle [−margin, X + margin] × [−margin, Y + margin]
    /// (local metres); keep those that intersect it (touching counts), whole, not cut. Returns how
    /// many were dropped.
    ///
    /// `margin_m = 0` is the grid itself. Features just outside the grid still matter to the risk
    /// model (amenities up to 1 km away through the gravity model, buildings up to
    /// `property_radius_m` away through property damage), so importers pass a margin of at least
    /// the larger of the two; see [`RECOMMENDED_CLIP_MARGIN_M`].
    pub fn clip_to_grid(&mut self, x_m: f64, y_m: f64, margin_m: f64) -> usize {
        let rect = Rect::new(
            Coord {
                x: -margin_m,
                y: -margin_m,
            },
            Coord {
                x: x_m + margin_m,
                y: y_m + margin_m,
            },
        );
        let r = rect.to_polygon();
        let before = self.len();
        self.districts.retain(|d| d.area.intersects(&r));
        self.amenities.retain(|a| a.pos.intersects(&r));
        self.buildings.retain(|b| b.footprint.intersects(&r));
        self.roads.retain(|rd| rd.line.intersects(&r));
        self.no_fly.retain(|z| z.area.intersects(&r));
        before - self.len()
    }
}

/// Margin (metres) around the grid within which imported features are kept: the gravity
/// model's 1 km influence radius, which also covers the default 300 m property radius.
pub const RECOMMENDED_CLIP_MARGIN_M: f64 = 1000.0;

/// Number of distinct positions (bitwise) among `cs`: a line needs 2, a ring 3 (both readers).
pub(crate) fn distinct(cs: &[Coord<f64>]) -> usize {
    cs.iter()
        .map(|c| (c.x.to_bits(), c.y.to_bits()))
        .collect::<HashSet<_>>()
        .len()
}
