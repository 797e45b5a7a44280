//! The city description (SPEC §2): districts, amenities, buildings, roads, no-fly zones, terrain.
//!
//! Every geometry here is in **local metres** (east, north) of the grid's ENU frame; the loaders
//! convert lon/lat with [`crate::geo::GeoFrame::lonlat_to_local`]. No risk math, no geodesy.

//!
//! Readers: [`geojson_in`] (with [`geojson_geometry`]) and [`osm`], sharing the tag rules of
//! [`tags`] and collecting into [`parts::CityParts`]; rasters through [`raster`], sampled per grid
//! column by [`terrain`] and [`population`].

pub mod error;
pub mod geojson_geometry;
pub mod geojson_in;
pub mod geojson_out;
pub mod osm;
pub mod osm_bounds;
pub mod parts;
pub mod population;
pub mod raster;
pub mod tags;
pub mod terrain;

pub use error::ImportError;
pub use parts::{CityParts, RECOMMENDED_CLIP_MARGIN_M};

use geo::{LineString, MultiPolygon, Point, Polygon};

pub mod synthetic;

/// A district with average densities (SPEC §2).
#[derive(Debug, Clone, PartialEq)]
pub struct District {
    /// Name (for reports).
    pub name: String,
    /// Outline, local metres.
    pub area: MultiPolygon<f64>,
    /// Average population density σ_p,avg, people/km².
    pub population_density_per_km2: f64,
    /// Average traffic density σ_v,avg, vehicles/km².
    pub traffic_density_per_km2: f64,
    /// Sheltering coefficient S_c ∈ (0, 1].
    pub sheltering: f64,
}

/// A point of interest that attracts people (gravity model, Eqs. 10–11).
#[derive(Debug, Clone, PartialEq)]
pub struct Amenity {
    /// What it is (`school`, `hospital`, `shop:mall`, …).
    pub kind: String,
    /// Position, local metres.
    pub pos: Point<f64>,
}

/// A building footprint with a height.
#[derive(Debug, Clone, PartialEq)]
pub struct Building {
    /// Footprint, local metres.
    pub footprint: MultiPolygon<f64>,
    /// Height above ground, metres.
    pub height_m: f64,
}

/// A road centre line (vehicles are on roads).
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    /// OSM-like class (`primary`, `residential`, …).
    pub kind: String,
    /// Centre line, local metres.
    pub line: LineString<f64>,
}

/// A no-fly zone: a polygon with an optional height band above ground.
#[derive(Debug, Clone, PartialEq)]
pub struct NoFlyZone {
    /// Name (for reports and fences).
    pub name: String,
    /// Outline, local metres.
    pub area: Polygon<f64>,
    /// Floor above ground, metres (None = from the ground).
    pub floor_m: Option<f64>,
    /// Ceiling above ground, metres (None = unlimited).
    pub ceiling_m: Option<f64>,
}

/// Ground elevation per grid column, metres AMSL.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    /// Elevation sampled at each column centroid, index j * nx + i.
    pub centroid_amsl_m: Vec<f64>,
    /// Lowest elevation found inside each column.
    pub min_amsl_m: Vec<f64>,
    /// Highest elevation found inside each column.
    pub max_amsl_m: Vec<f64>,
}

/// Population density per grid column from a raster ([`population`]), index `j * nx + i`.
#[derive(Debug, Clone, PartialEq)]
pub struct PopulationColumns {
    /// People/km² where the raster has data for the column centroid; `None` elsewhere (the
    /// district or default density applies).
    pub density_per_km2: Vec<Option<f64>>,
}

/// Densities used where no district applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultDensities {
    /// People/km².
    pub population_density_per_km2: f64,
    /// Vehicles/km².
    pub traffic_density_per_km2: f64,
    /// S_c.
    pub sheltering: f64,
}

/// A whole city, in local metres.
#[derive(Debug, Clone, PartialEq)]
pub struct City {
    /// Districts, in file order (the first containing a column centroid wins).
    pub districts: Vec<District>,
    /// Densities outside every district.
    pub defaults: DefaultDensities,
    /// Population density from a raster, replacing σ_p,avg (district or default) where it has
    /// data; None = districts and defaults only.
    pub population: Option<PopulationColumns>,
    /// Amenities.
    pub amenities: Vec<Amenity>,
    /// Buildings.
    pub buildings: Vec<Building>,
    /// Roads; when empty, traffic density applies everywhere (paper), else only near roads.
    pub roads: Vec<Road>,
    /// No-fly zones.
    pub no_fly: Vec<NoFlyZone>,
    /// Terrain; None = flat at the origin's ground altitude.
    pub terrain: Option<Terrain>,
}
