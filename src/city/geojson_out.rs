//! The city actually used, as GeoJSON (`city.geojson`, RFC 7946, lon/lat).
//!
//! Every feature has a `kind` property (`district`, `amenity`, `building`, `road`, `no_fly`) and
//! the properties [`crate::city::geojson_in`] reads, so the file loads back into the same city
//! (to well under 1 mm). Coordinates are written with full `f64` precision (RFC 7946 suggests 6
//! decimals, ~0.1 m, too coarse for a 1 mm round trip). Exterior rings are counter-clockwise and
//! holes clockwise (RFC 7946 §3.1.6). One feature per line, so the file diffs well.
//! Terrain is a raster and is not written here.

use super::City;
use crate::geo::GeoFrame;
use geo::orient::{Direction, Orient};
use geo::{LineString, MultiPolygon, Polygon};
use serde_json::{json, Map, Value};

/// The city as a GeoJSON FeatureCollection string (districts, amenities, buildings, roads, no-fly
/// zones, in that order, each in city order).
pub fn city_to_geojson(city: &City, frame: &GeoFrame) -> String {
    let mut feats: Vec<Value> = Vec::new();
    for d in &city.districts {
        feats.push(feature(
            multipolygon(&d.area, frame),
            [
                ("kind", json!("district")),
                ("name", json!(d.name)),
                ("population_density", json!(d.population_density_per_km2)),
                ("traffic_density", json!(d.traffic_density_per_km2)),
                ("sheltering", json!(d.sheltering)),
            ],
        ));
    }
    for a in &city.amenities {
        let (lon, lat) = frame.local_to_lonlat(a.pos.x(), a.pos.y());
        feats.push(feature(
            json!({"type": "Point", "coordinates": [lon, lat]}),
            [("kind", json!("amenity")), ("amenity", json!(a.kind))],
        ));
    }
    for b in &city.buildings {
        feats.push(feature(
            multipolygon(&b.footprint, frame),
            [("kind", json!("building")), ("height", json!(b.height_m))],
        ));
    }
    for r in &city.roads {
        feats.push(feature(
            json!({"type": "LineString", "coordinates": line(&r.line, frame)}),
            [("kind", json!("road")), ("highway", json!(r.kind))],
        ));
    }
    for z in &city.no_fly {
        let mut props = vec![
            ("kind", json!("no_fly")),
            ("name", json!(z.name)),
            ("riskroute:no_fly", json!(true)),
        ];
        if let Some(f) = z.floor_m {
            props.push(("floor_m", json!(f)));
        }
        if let Some(c) = z.ceiling_m {
            props.push(("ceiling_m", json!(c)));
        }
        feats.push(feature(
            json!({"type": "Polygon", "coordinates": polygon(&z.area, frame)}),
            props,
        ));
    }
    let mut out = String::from("{\"type\":\"FeatureCollection\",\"features\":[\n");
    for (n, f) in feats.iter().enumerate() {
        if n > 0 {
            out.push_str(",\n");
        }
        out.push_str(&f.to_string());
    }
    out.push_str("\n]}\n");
    out
}

fn feature(geometry: Value, props: impl IntoIterator<Item = (&'static str, Value)>) -> Value {
    let p: Map<String, Value> = props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    json!({"type": "Feature", "properties": p, "geometry": geometry})
}

fn line(l: &LineString<f64>, frame: &GeoFrame) -> Value {
    Value::Array(
        l.coords()
            .map(|c| {
                let (lon, lat) = frame.local_to_lonlat(c.x, c.y);
                json!([lon, lat])
            })
            .collect(),
    )
}

fn polygon(p: &Polygon<f64>, frame: &GeoFrame) -> Value {
    let p = p.orient(Direction::Default);
    let mut rings = vec![line(p.exterior(), frame)];
    rings.extend(p.interiors().iter().map(|r| line(r, frame)));
    Value::Array(rings)
}

fn multipolygon(m: &MultiPolygon<f64>, frame: &GeoFrame) -> Value {
    if m.0.len() == 1 {
        json!({"type": "Polygon", "coordinates": polygon(&m.0[0], frame)})
    } else {
        json!({"type": "MultiPolygon", "coordinates": Value::Array(m.0.iter().map(|p| polygon(p, frame)).collect())})
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::geojson_in::load_geojson;
    use crate::city::{Amenity, Building, DefaultDensities, District, NoFlyZone, Road};
    use crate::geo::LatLonAlt;
    use geo::{point, polygon, Coord};

    fn close(a: &[Coord<f64>], b: &[Coord<f64>]) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| (p.x - q.x).abs() < 1e-3 && (p.y - q.y).abs() < 1e-3)
    }

    fn poly_close(a: &Polygon<f64>, b: &Polygon<f64>) -> bool {
        close(&a.exterior().0, &b.exterior().0)
            && a.interiors().len() == b.interiors().len()
            && a.interiors()
                .iter()
                .zip(b.interiors())
                .all(|(r, s)| close(&r.0, &s.0))
    }

    #[test]
    fn roundtrip_through_load_geojson() {
        let frame = GeoFrame::new(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.80,
            alt_m: 12.0,
        });
        let sq = |x: f64, y: f64, d: f64| polygon![(x: x, y: y), (x: x + d, y: y), (x: x + d, y: y + d), (x: x, y: y + d)];
        let holed = Polygon::new(
            sq(1000.0, 1000.0, 400.0).exterior().clone(),
            vec![LineString::from(vec![
                (1100.0, 1100.0),
                (1100.0, 1200.0),
                (1200.0, 1200.0),
                (1200.0, 1100.0),
                (1100.0, 1100.0),
            ])],
        );
        let city = City {
            districts: vec![
                District {
                    name: "West".into(),
                    area: MultiPolygon::new(vec![sq(0.0, 0.0, 3000.0)]),
                    population_density_per_km2: 8358.0,
                    traffic_density_per_km2: 7120.0,
                    sheltering: 0.5,
                },
                District {
                    name: "Islands".into(),
                    area: MultiPolygon::new(vec![sq(3000.0, 0.0, 1000.0), sq(5000.0, 0.0, 1000.0)]),
                    population_density_per_km2: 7219.5,
                    traffic_density_per_km2: 0.0,
                    sheltering: 1.0,
                },
            ],
            defaults: DefaultDensities {
                population_density_per_km2: 1.0,
                traffic_density_per_km2: 1.0,
                sheltering: 0.5,
            },
            population: None,
            amenities: vec![
                Amenity {
                    kind: "school".into(),
                    pos: point!(x: 1234.567, y: 5432.1),
                },
                Amenity {
                    kind: "shop:mall".into(),
                    pos: point!(x: 5999.999, y: 0.001),
                },
            ],
            buildings: vec![
                Building {
                    footprint: MultiPolygon::new(vec![holed]),
                    height_m: 21.3,
                },
                Building {
                    footprint: MultiPolygon::new(vec![sq(10.0, 10.0, 5.5), sq(30.0, 10.0, 2.0)]),
                    height_m: 0.0,
                },
            ],
            roads: vec![Road {
                kind: "primary".into(),
                line: LineString::from(vec![(0.0, 600.0), (3000.0, 600.0), (6000.0, 5999.0)]),
            }],
            no_fly: vec![
                NoFlyZone {
                    name: "Base".into(),
                    area: sq(4000.0, 4000.0, 800.0),
                    floor_m: Some(0.0),
                    ceiling_m: Some(60.0),
                },
                NoFlyZone {
                    name: "Airport".into(),
                    area: sq(100.0, 4000.0, 800.0),
                    floor_m: None,
                    ceiling_m: None,
                },
            ],
            terrain: None,
        };
        let text = city_to_geojson(&city, &frame);
        let back = load_geojson(&text, &frame, 99.0, "city.geojson").unwrap();
        assert_eq!(back.skipped, 0);
        assert_eq!(back.districts.len(), 2);
        for (a, b) in city.districts.iter().zip(&back.districts) {
            assert_eq!(
                (
                    &a.name,
                    a.population_density_per_km2,
                    a.traffic_density_per_km2,
                    a.sheltering
                ),
                (
                    &b.name,
                    b.population_density_per_km2,
                    b.traffic_density_per_km2,
                    b.sheltering
                )
            );
            assert!(
                a.area
                    .0
                    .iter()
                    .zip(&b.area.0)
                    .all(|(p, q)| poly_close(p, q))
                    && a.area.0.len() == b.area.0.len()
            );
        }
        assert_eq!(back.amenities.len(), 2);
        for (a, b) in city.amenities.iter().zip(&back.amenities) {
            assert_eq!(a.kind, b.kind);
            assert!((a.pos.x() - b.pos.x()).abs() < 1e-3 && (a.pos.y() - b.pos.y()).abs() < 1e-3);
        }
        assert_eq!(back.buildings.len(), 2);
        for (a, b) in city.buildings.iter().zip(&back.buildings) {
            assert_eq!(a.height_m, b.height_m);
            assert_eq!(a.footprint.0.len(), b.footprint.0.len());
            assert!(a
                .footprint
                .0
                .iter()
                .zip(&b.footprint.0)
                .all(|(p, q)| poly_close(p, q)));
        }
        assert_eq!(back.roads.len(), 1);
        assert_eq!(back.roads[0].kind, "primary");
        assert!(close(&city.roads[0].line.0, &back.roads[0].line.0));
        assert_eq!(back.no_fly.len(), 2);
        for (a, b) in city.no_fly.iter().zip(&back.no_fly) {
            assert_eq!(
                (&a.name, a.floor_m, a.ceiling_m),
                (&b.name, b.floor_m, b.ceiling_m)
            );
            assert!(poly_close(&a.area, &b.area));
        }
        // Valid JSON with the kind of every feature, one per line.
        let v: Value = serde_json::from_str(&text).unwrap();
        let kinds: Vec<&str> = v["features"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["properties"]["kind"].as_str().unwrap())
            .collect();
        assert_eq!(
            kinds,
            [
                "district", "district", "amenity", "amenity", "building", "building", "road",
                "no_fly", "no_fly"
            ]
        );
        assert_eq!(text.lines().count(), 2 + kinds.len());
    }
}
