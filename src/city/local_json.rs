//! The city as exact JSON in local metres (`city_local.json` of a risk-map folder).
//!
//! `city.geojson` is the city in WGS84 for GIS tools; converting its lon/lat back to local
//! metres is exact only to well under 1 mm, not bit for bit, so a map folder that is planned on
//! later (`plan --map`) also keeps the city exactly as the arrays were built from it: every
//! coordinate is the `f64` of the local frame, written in its shortest round-trip form, so
//! reading the file gives back the same city, bit for bit. The rasters are not here: the map
//! folder writes the terrain as `terrain.npy` ([`terrain_array`]) and the population raster as
//! `population.npy` ([`population_array`]).
//!
//! Layout: `{"districts": [...], "defaults": {...}, "amenities": [...], "buildings": [...],
//! "roads": [...], "no_fly": [...]}`; a polygon is `[exterior, hole, ...]`, a ring or line
//! `[[x, y], ...]`, a multipolygon a list of polygons. One feature per line.

use super::{
    Amenity, Building, City, DefaultDensities, District, NoFlyZone, PopulationColumns, Road,
    Terrain,
};
use geo::{Coord, LineString, MultiPolygon, Point, Polygon};
use serde::{Deserialize, Serialize};

type Line = Vec<[f64; 2]>;
type Poly = Vec<Line>;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DistrictJson {
    name: String,
    area: Vec<Poly>,
    population_density_per_km2: f64,
    traffic_density_per_km2: f64,
    sheltering: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DefaultsJson {
    population_density_per_km2: f64,
    traffic_density_per_km2: f64,
    sheltering: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AmenityJson {
    kind: String,
    pos: [f64; 2],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BuildingJson {
    footprint: Vec<Poly>,
    height_m: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RoadJson {
    kind: String,
    line: Line,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFlyJson {
    name: String,
    area: Poly,
    floor_m: Option<f64>,
    ceiling_m: Option<f64>,
}

fn line(l: &LineString<f64>) -> Line {
    l.0.iter().map(|c| [c.x, c.y]).collect()
}

fn poly(p: &Polygon<f64>) -> Poly {
    std::iter::once(p.exterior())
        .chain(p.interiors())
        .map(line)
        .collect()
}

fn multi(m: &MultiPolygon<f64>) -> Vec<Poly> {
    m.0.iter().map(poly).collect()
}

fn to_line(l: Line) -> LineString<f64> {
    LineString(l.into_iter().map(|[x, y]| Coord { x, y }).collect())
}

/// Rings as written: `Polygon::new` would close an open ring, which changes nothing for a ring
/// that was a `Polygon`'s (they are closed), so the round trip stays exact.
fn to_poly(p: Poly) -> Result<Polygon<f64>, serde_json::Error> {
    let mut rings = p.into_iter().map(to_line);
    let exterior = rings
        .next()
        .ok_or_else(|| serde::de::Error::custom("a polygon needs an exterior ring"))?;
    Ok(Polygon::new(exterior, rings.collect()))
}

fn to_multi(m: Vec<Poly>) -> Result<MultiPolygon<f64>, serde_json::Error> {
    Ok(MultiPolygon(
        m.into_iter().map(to_poly).collect::<Result<_, _>>()?,
    ))
}

fn push_section<T: Serialize>(out: &mut String, key: &str, items: &[T], last: bool) {
    out.push_str(&format!("\"{key}\":["));
    for (n, item) in items.iter().enumerate() {
        out.push_str(if n == 0 { "\n" } else { ",\n" });
        out.push_str(&serde_json::to_string(item).expect("finite city values serialise"));
    }
    out.push_str(if items.is_empty() { "]" } else { "\n]" });
    out.push_str(if last { "\n" } else { ",\n" });
}

/// The city (without its terrain) as `city_local.json` text.
pub fn city_to_local_json(city: &City) -> String {
    // Destructured so that a new field of `City` is a compile error here until it is written.
    let City {
        districts,
        defaults,
        amenities,
        buildings,
        roads,
        no_fly,
        population: _,
        terrain: _,
    } = city;
    let mut out = String::from("{\n");
    let d = DefaultsJson {
        population_density_per_km2: defaults.population_density_per_km2,
        traffic_density_per_km2: defaults.traffic_density_per_km2,
        sheltering: defaults.sheltering,
    };
    out.push_str(&format!(
        "\"defaults\":{},\n",
        serde_json::to_string(&d).expect("finite defaults serialise")
    ));
    let ds: Vec<DistrictJson> = districts
        .iter()
        .map(|d| DistrictJson {
            name: d.name.clone(),
            area: multi(&d.area),
            population_density_per_km2: d.population_density_per_km2,
            traffic_density_per_km2: d.traffic_density_per_km2,
            sheltering: d.sheltering,
        })
        .collect();
    push_section(&mut out, "districts", &ds, false);
    let am: Vec<AmenityJson> = amenities
        .iter()
        .map(|a| AmenityJson {
            kind: a.kind.clone(),
            pos: [a.pos.x(), a.pos.y()],
        })
        .collect();
    push_section(&mut out, "amenities", &am, false);
    let bs: Vec<BuildingJson> = buildings
        .iter()
        .map(|b| BuildingJson {
            footprint: multi(&b.footprint),
            height_m: b.height_m,
        })
        .collect();
    push_section(&mut out, "buildings", &bs, false);
    let rs: Vec<RoadJson> = roads
        .iter()
        .map(|r| RoadJson {
            kind: r.kind.clone(),
            line: line(&r.line),
        })
        .collect();
    push_section(&mut out, "roads", &rs, false);
    let zs: Vec<NoFlyJson> = no_fly
        .iter()
        .map(|z| NoFlyJson {
            name: z.name.clone(),
            area: poly(&z.area),
            floor_m: z.floor_m,
            ceiling_m: z.ceiling_m,
        })
        .collect();
    push_section(&mut out, "no_fly", &zs, true);
    out.push_str("}\n");
    out
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CityJson {
    defaults: DefaultsJson,
    districts: Vec<DistrictJson>,
    amenities: Vec<AmenityJson>,
    buildings: Vec<BuildingJson>,
    roads: Vec<RoadJson>,
    no_fly: Vec<NoFlyJson>,
}

/// Read `city_local.json` text back into the city, with its rasters `population` and
/// `terrain` (read separately).
pub fn city_from_local_json(
    text: &str,
    population: Option<PopulationColumns>,
    terrain: Option<Terrain>,
) -> Result<City, serde_json::Error> {
    let c: CityJson = serde_json::from_str(text)?;
    Ok(City {
        districts: c
            .districts
            .into_iter()
            .map(|d| {
                Ok(District {
                    name: d.name,
                    area: to_multi(d.area)?,
                    population_density_per_km2: d.population_density_per_km2,
                    traffic_density_per_km2: d.traffic_density_per_km2,
                    sheltering: d.sheltering,
                })
            })
            .collect::<Result<_, serde_json::Error>>()?,
        defaults: DefaultDensities {
            population_density_per_km2: c.defaults.population_density_per_km2,
            traffic_density_per_km2: c.defaults.traffic_density_per_km2,
            sheltering: c.defaults.sheltering,
        },
        amenities: c
            .amenities
            .into_iter()
            .map(|a| Amenity {
                kind: a.kind,
                pos: Point::new(a.pos[0], a.pos[1]),
            })
            .collect(),
        buildings: c
            .buildings
            .into_iter()
            .map(|b| {
                Ok(Building {
                    footprint: to_multi(b.footprint)?,
                    height_m: b.height_m,
                })
            })
            .collect::<Result<_, serde_json::Error>>()?,
        roads: c
            .roads
            .into_iter()
            .map(|r| Road {
                kind: r.kind,
                line: to_line(r.line),
            })
            .collect(),
        no_fly: c
            .no_fly
            .into_iter()
            .map(|z| {
                Ok(NoFlyZone {
                    name: z.name,
                    area: to_poly(z.area)?,
                    floor_m: z.floor_m,
                    ceiling_m: z.ceiling_m,
                })
            })
            .collect::<Result<_, serde_json::Error>>()?,
        population,
        terrain,
    })
}

/// Terrain as one array of shape (3, ny, nx): the centroid, lowest and highest elevation per
/// column (metres AMSL), in that order.
pub fn terrain_array(t: &Terrain) -> Vec<f64> {
    let mut v = Vec::with_capacity(3 * t.centroid_amsl_m.len());
    v.extend_from_slice(&t.centroid_amsl_m);
    v.extend_from_slice(&t.min_amsl_m);
    v.extend_from_slice(&t.max_amsl_m);
    v
}

/// The terrain of [`terrain_array`] back (None when the length is not a multiple of 3).
pub fn terrain_from_array(mut v: Vec<f64>) -> Option<Terrain> {
    if !v.len().is_multiple_of(3) {
        return None;
    }
    let n = v.len() / 3;
    let max_amsl_m = v.split_off(2 * n);
    let min_amsl_m = v.split_off(n);
    Some(Terrain {
        centroid_amsl_m: v,
        min_amsl_m,
        max_amsl_m,
    })
}

/// The population raster as one array of shape (1, ny, nx), people/km², NaN where the raster
/// has no data.
pub fn population_array(p: &PopulationColumns) -> Vec<f64> {
    p.density_per_km2
        .iter()
        .map(|d| d.unwrap_or(f64::NAN))
        .collect()
}

/// The population raster of [`population_array`] back.
pub fn population_from_array(v: Vec<f64>) -> PopulationColumns {
    PopulationColumns {
        density_per_km2: v.into_iter().map(|d| (!d.is_nan()).then_some(d)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::synthetic::{generate, SyntheticParams};
    use crate::grid::GridSpec;

    fn sample() -> City {
        let grid = GridSpec::from_extent(1000.0, 800.0, 100.0, 30.0, 120.0, 64).unwrap();
        let mut city = generate(&grid, &SyntheticParams::default(), &[(0, 0)]);
        // Coordinates that are not short decimals, a hole, a road and a banded zone.
        city.districts.push(District {
            name: "core \"quoted\"".into(),
            area: MultiPolygon(vec![Polygon::new(
                LineString::from(vec![
                    (0.1, 0.2),
                    (300.0 / 7.0, 0.2),
                    (1.0 / 3.0, 99.9),
                    (0.1, 0.2),
                ]),
                vec![LineString::from(vec![
                    (1.0, 1.0),
                    (2.0, 1.0),
                    (1.5, 2.0),
                    (1.0, 1.0),
                ])],
            )]),
            population_density_per_km2: 12345.678,
            traffic_density_per_km2: 0.1,
            sheltering: 0.7,
        });
        city.roads.push(Road {
            kind: "primary".into(),
            line: LineString::from(vec![(0.0, 0.0), (std::f64::consts::PI, 1e-9)]),
        });
        city.no_fly.push(NoFlyZone {
            name: "band".into(),
            area: Polygon::new(
                LineString::from(vec![(5.0, 5.0), (50.0, 5.0), (50.0, 50.0), (5.0, 5.0)]),
                vec![],
            ),
            floor_m: Some(30.0),
            ceiling_m: None,
        });
        city.population = Some(PopulationColumns {
            density_per_km2: (0..grid.columns())
                .map(|c| (c % 3 != 0).then_some(c as f64 / 7.0))
                .collect(),
        });
        city.terrain = Some(Terrain {
            centroid_amsl_m: vec![1.5; grid.columns()],
            min_amsl_m: vec![1.0; grid.columns()],
            max_amsl_m: vec![2.0; grid.columns()],
        });
        city
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let city = sample();
        assert!(!city.buildings.is_empty() && !city.amenities.is_empty());
        let text = city_to_local_json(&city);
        let terrain = terrain_from_array(terrain_array(city.terrain.as_ref().unwrap()));
        let population = population_from_array(population_array(city.population.as_ref().unwrap()));
        let back = city_from_local_json(&text, Some(population), terrain).unwrap();
        assert_eq!(back, city);
        assert_eq!(city_to_local_json(&back), text);
        // One feature per line.
        assert_eq!(
            text.lines().count(),
            city.districts.len()
                + city.amenities.len()
                + city.buildings.len()
                + city.roads.len()
                + city.no_fly.len()
                + 13
        );
    }

    #[test]
    fn malformed_text_is_refused() {
        let text = city_to_local_json(&sample()).replace("\"height_m\"", "\"height\"");
        assert!(city_from_local_json(&text, None, None).is_err());
        let text = city_to_local_json(&sample()).replace("\"no_fly\":[", "\"no_fly\":[[],");
        assert!(city_from_local_json(&text, None, None).is_err());
        assert!(terrain_from_array(vec![1.0; 4]).is_none());
    }
}
