//! GeoJSON city import (SPEC §2): an RFC 7946 FeatureCollection in lon/lat → [`CityParts`] in
//! local metres of the grid's ENU frame.
//!
//! Roles, decided per feature from its properties (the OSM tag conventions of SPEC §2):
//!
//! - a `kind` property written by [`crate::city::geojson_out`] (`district`, `amenity`,
//!   `building`, `road`, `no_fly`) decides alone, so `city.geojson` reads back as written;
//! - otherwise a polygon with `riskroute:no_fly=true` is a **no-fly zone** (optional `floor_m`,
//!   `ceiling_m`, metres above ground) and nothing else;
//! - otherwise a polygon with any of `population_density`, `traffic_density`, `sheltering` is a
//!   **district** and nothing else;
//! - otherwise a polygon with `building` (any value but `no`) or a height tag (`height`,
//!   `building:height`, `building:levels`) is a **building**, height from `height`, else
//!   `building:height`, else `building:levels` × 3.0 m, else the default height; heights may be
//!   numbers or strings like `"12"`, `"12 m"`, `"40 ft"`;
//! - a point, or a polygon (its centroid), with `amenity`, `shop` or `riskroute:amenity` is an
//!   **amenity** (a building can also be an amenity, as in OSM); the kind is the `amenity` or
//!   `riskroute:amenity` value, or `shop:<value>`;
//! - a (multi)line with `highway` of a vehicle class ([`tags::is_vehicle_highway`]) or
//!   `riskroute:road=true` is a **road**.
//!
//! Anything else (footways, untagged shapes, null geometries) is skipped and counted in
//! [`CityParts::skipped`]. Multi-geometries become one item per part for amenities, roads and
//! no-fly zones; districts and buildings keep their MultiPolygon.

//!
//! The tag rules shared with the OSM reader are in [`super::tags`], the geometry reading in
//! [`super::geojson_geometry`], and what is read goes into [`CityParts`].

use super::error::ImportError;
use super::geojson_geometry::{read_geometry, Geom};
use super::parts::CityParts;
use super::tags::{self, is_vehicle_highway, parse_height};
use super::{Amenity, Building, DefaultDensities, District, NoFlyZone, Road};
use crate::geo::GeoFrame;
use geo::{Centroid, MultiPolygon};
use serde_json::{Map, Value};

/// Options of [`load_geojson_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoJsonOptions {
    /// Height of a building with no height tag, metres.
    pub default_building_height_m: f64,
    /// Values for district properties a district feature leaves out. `None`: a district must give
    /// all three of `population_density`, `traffic_density` and `sheltering`.
    pub district_defaults: Option<DefaultDensities>,
}

/// Load a GeoJSON FeatureCollection; districts must carry all three density properties.
/// `source_name` names the file in errors.
pub fn load_geojson(
    text: &str,
    frame: &GeoFrame,
    default_building_height_m: f64,
    source_name: &str,
) -> Result<CityParts, ImportError> {
    load_geojson_with(
        text,
        frame,
        &GeoJsonOptions {
            default_building_height_m,
            district_defaults: None,
        },
        source_name,
    )
}

/// Load a GeoJSON FeatureCollection with options.
pub fn load_geojson_with(
    text: &str,
    frame: &GeoFrame,
    opts: &GeoJsonOptions,
    source_name: &str,
) -> Result<CityParts, ImportError> {
    let file = source_name;
    let root: Value = serde_json::from_str(text).map_err(|e| {
        ImportError::file(
            file,
            format!(
                "malformed JSON at line {} column {}: {}",
                e.line(),
                e.column(),
                inner_msg(&e)
            ),
        )
    })?;
    let obj = root
        .as_object()
        .ok_or_else(|| ImportError::file(file, "expected a GeoJSON FeatureCollection object"))?;
    match obj.get("type").and_then(Value::as_str) {
        Some("FeatureCollection") => {}
        Some(t) => {
            return Err(ImportError::file(
                file,
                format!("expected a GeoJSON FeatureCollection, got type \"{t}\""),
            ))
        }
        None => {
            return Err(ImportError::file(
                file,
                "expected a GeoJSON FeatureCollection, no \"type\" member",
            ))
        }
    }
    let features = obj
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(|| ImportError::file(file, "FeatureCollection has no \"features\" array"))?;
    tags::check_default_building_height(file, opts.default_building_height_m)?;
    let mut parts = CityParts::default();
    for (index, f) in features.iter().enumerate() {
        let label = feature_label(index, f);
        read_feature(f, frame, opts, &mut parts)
            .map_err(|msg| ImportError::feature(file, label, msg))?;
    }
    Ok(parts)
}

fn inner_msg(e: &serde_json::Error) -> String {
    // serde_json appends " at line L column C"; we print the position first.
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(p) => s[..p].to_string(),
        None => s,
    }
}

fn feature_label(index: usize, f: &Value) -> String {
    let mut bits = Vec::new();
    if let Some(id) = f.get("id") {
        match id {
            Value::String(s) => bits.push(format!("id \"{s}\"")),
            Value::Number(n) => bits.push(format!("id {n}")),
            _ => {}
        }
    }
    if let Some(Value::String(n)) = f.get("properties").and_then(|p| p.get("name")) {
        bits.push(format!("name \"{n}\""));
    }
    if bits.is_empty() {
        format!("feature {index}")
    } else {
        format!("feature {index} ({})", bits.join(", "))
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    District,
    Amenity,
    Building,
    Road,
    NoFly,
}

fn read_feature(
    f: &Value,
    frame: &GeoFrame,
    opts: &GeoJsonOptions,
    parts: &mut CityParts,
) -> Result<(), String> {
    let fo = f.as_object().ok_or("not a JSON object")?;
    match fo.get("type").and_then(Value::as_str) {
        Some("Feature") => {}
        Some(t) => return Err(format!("expected type \"Feature\", got \"{t}\"")),
        None => return Err("no \"type\": \"Feature\" member".into()),
    }
    let empty = Map::new();
    let props = match fo.get("properties") {
        None | Some(Value::Null) => &empty,
        Some(Value::Object(m)) => m,
        Some(_) => return Err("\"properties\" is not an object".into()),
    };
    let geom = match fo.get("geometry") {
        None | Some(Value::Null) => Geom::None,
        Some(g) => read_geometry(g, frame)?,
    };
    let name = props
        .get("name")
        .and_then(Value::as_str)
        .map(str::to_string);

    let explicit = match props.get("kind").and_then(Value::as_str) {
        Some("district") => Some(Kind::District),
        Some("amenity") => Some(Kind::Amenity),
        Some("building") => Some(Kind::Building),
        Some("road") => Some(Kind::Road),
        Some("no_fly") => Some(Kind::NoFly),
        _ => None,
    };
    let mut roles: Vec<Kind> = Vec::new();
    if let Some(k) = explicit {
        roles.push(k);
    } else {
        match &geom {
            Geom::Polys(_) => {
                if bool_prop(props, "riskroute:no_fly")? {
                    roles.push(Kind::NoFly);
                } else if ["population_density", "traffic_density", "sheltering"]
                    .iter()
                    .any(|k| present(props, k))
                {
                    roles.push(Kind::District);
                } else {
                    let building = match props.get("building") {
                        None | Some(Value::Null) | Some(Value::Bool(false)) => false,
                        Some(Value::String(s)) => tags::is_building_value(s),
                        Some(_) => true,
                    };
                    if building || tags::BUILDING_HEIGHT_KEYS.iter().any(|k| present(props, k)) {
                        roles.push(Kind::Building);
                    }
                    if amenity_kind(props)?.is_some() {
                        roles.push(Kind::Amenity);
                    }
                }
            }
            Geom::Points(_) => {
                if amenity_kind(props)?.is_some() {
                    roles.push(Kind::Amenity);
                }
            }
            Geom::Lines(_) => {
                let hw = props
                    .get("highway")
                    .and_then(Value::as_str)
                    .is_some_and(is_vehicle_highway);
                if hw || bool_prop(props, "riskroute:road")? {
                    roles.push(Kind::Road);
                }
            }
            Geom::None => {}
        }
    }
    if roles.is_empty() {
        parts.skipped += 1;
        return Ok(());
    }
    for role in roles {
        match (role, &geom) {
            (Kind::Building, Geom::Polys(ps)) => {
                let height_m = building_height(props, opts.default_building_height_m)?;
                parts.buildings.push(Building {
                    footprint: MultiPolygon::new(ps.clone()),
                    height_m,
                });
            }
            (Kind::District, Geom::Polys(ps)) => {
                let d = opts.district_defaults;
                let get = |key: &str, dflt: Option<f64>| -> Result<f64, String> {
                    match num_prop(props, key)? {
                        Some(v) => Ok(v),
                        None => dflt.ok_or_else(|| format!("district has no \"{key}\" property")),
                    }
                };
                let pop = get(
                    "population_density",
                    d.map(|d| d.population_density_per_km2),
                )?;
                let traffic = get("traffic_density", d.map(|d| d.traffic_density_per_km2))?;
                let sc = get("sheltering", d.map(|d| d.sheltering))?;
                nonneg("population_density", pop)?;
                nonneg("traffic_density", traffic)?;
                if !(sc > 0.0 && sc <= 1.0) {
                    return Err(format!("sheltering {sc} is outside (0, 1]"));
                }
                parts.districts.push(District {
                    name: name
                        .clone()
                        .unwrap_or_else(|| format!("district {}", parts.districts.len())),
                    area: MultiPolygon::new(ps.clone()),
                    population_density_per_km2: pop,
                    traffic_density_per_km2: traffic,
                    sheltering: sc,
                });
            }
            (Kind::NoFly, Geom::Polys(ps)) => {
                let floor_m = num_prop(props, "floor_m")?;
                let ceiling_m = num_prop(props, "ceiling_m")?;
                if let Some(v) = floor_m {
                    nonneg("floor_m", v)?;
                }
                if let Some(v) = ceiling_m {
                    nonneg("ceiling_m", v)?;
                }
                if let (Some(a), Some(b)) = (floor_m, ceiling_m) {
                    if a >= b {
                        return Err(format!("no-fly floor_m {a} is not below ceiling_m {b}"));
                    }
                }
                let base = name
                    .clone()
                    .unwrap_or_else(|| format!("no-fly {}", parts.no_fly.len()));
                for (n, p) in ps.iter().enumerate() {
                    let name = if ps.len() > 1 {
                        format!("{base} #{}", n + 1)
                    } else {
                        base.clone()
                    };
                    parts.no_fly.push(NoFlyZone {
                        name,
                        area: p.clone(),
                        floor_m,
                        ceiling_m,
                    });
                }
            }
            (Kind::Amenity, g) => {
                let kind = amenity_kind(props)?.unwrap_or_else(|| "amenity".to_string());
                match g {
                    Geom::Points(pts) => {
                        for p in pts {
                            parts.amenities.push(Amenity {
                                kind: kind.clone(),
                                pos: *p,
                            });
                        }
                    }
                    Geom::Polys(ps) => {
                        let c = MultiPolygon::new(ps.clone())
                            .centroid()
                            .ok_or("amenity polygon has no centroid")?;
                        parts.amenities.push(Amenity { kind, pos: c });
                    }
                    Geom::Lines(ls) => {
                        for l in ls {
                            let c = l.centroid().ok_or("amenity line has no centroid")?;
                            parts.amenities.push(Amenity {
                                kind: kind.clone(),
                                pos: c,
                            });
                        }
                    }
                    Geom::None => return Err("amenity has no geometry".into()),
                }
            }
            (Kind::Road, Geom::Lines(ls)) => {
                let kind = props
                    .get("highway")
                    .and_then(Value::as_str)
                    .map(str::to_string)
                    .unwrap_or_else(|| "road".to_string());
                for l in ls {
                    parts.roads.push(Road {
                        kind: kind.clone(),
                        line: l.clone(),
                    });
                }
            }
            (role, g) => {
                let gname = match g {
                    Geom::Points(_) => "a point",
                    Geom::Lines(_) => "a line",
                    Geom::Polys(_) => "a polygon",
                    Geom::None => "no geometry",
                };
                let want = match role {
                    Kind::Road => "a LineString or MultiLineString",
                    _ => "a Polygon or MultiPolygon",
                };
                return Err(format!("{role:?} feature has {gname}, expected {want}").to_lowercase());
            }
        }
    }
    Ok(())
}

fn present(props: &Map<String, Value>, key: &str) -> bool {
    !matches!(props.get(key), None | Some(Value::Null))
}

fn nonneg(key: &str, v: f64) -> Result<(), String> {
    if !v.is_finite() {
        Err(format!("{key} {v} is not a finite number"))
    } else if v < 0.0 {
        Err(format!("{key} {v} is negative"))
    } else {
        Ok(())
    }
}

/// A numeric property: a JSON number or a numeric string (units in metres allowed). Errors when
/// present but not a number or not finite.
fn num_prop(props: &Map<String, Value>, key: &str) -> Result<Option<f64>, String> {
    let v = match props.get(key) {
        None | Some(Value::Null) => return Ok(None),
        Some(Value::Number(n)) => n
            .as_f64()
            .ok_or_else(|| format!("{key} {n} is not a finite number"))?,
        Some(Value::String(s)) => {
            parse_height(s).ok_or_else(|| format!("{key} \"{s}\" is not a number"))?
        }
        Some(other) => return Err(format!("{key} {other} is not a number")),
    };
    if !v.is_finite() {
        return Err(format!("{key} {v} is not a finite number"));
    }
    Ok(Some(v))
}

fn bool_prop(props: &Map<String, Value>, key: &str) -> Result<bool, String> {
    match props.get(key) {
        None | Some(Value::Null) => Ok(false),
        Some(Value::Bool(b)) => Ok(*b),
        Some(Value::String(s)) => match s.to_ascii_lowercase().as_str() {
            "true" | "yes" | "1" => Ok(true),
            "false" | "no" | "0" => Ok(false),
            _ => Err(format!("{key} \"{s}\" is not a boolean")),
        },
        Some(Value::Number(n)) => Ok(n.as_f64() != Some(0.0)),
        Some(other) => Err(format!("{key} {other} is not a boolean")),
    }
}

fn amenity_kind(props: &Map<String, Value>) -> Result<Option<String>, String> {
    let text = |k: &str| props.get(k).and_then(Value::as_str);
    if let Some(v) = text("riskroute:amenity").filter(|v| !v.is_empty() && *v != "no") {
        return Ok(Some(v.to_string()));
    }
    if let Some(kind) = tags::amenity_kind(text) {
        return Ok(Some(kind));
    }
    if props.get("riskroute:amenity") == Some(&Value::Bool(true)) {
        return Ok(Some("amenity".to_string()));
    }
    Ok(None)
}

/// SPEC §2's height rule, strictly: a height tag that is present must be a number ≥ 0.
fn building_height(props: &Map<String, Value>, default_m: f64) -> Result<f64, String> {
    tags::building_height(
        |key| {
            let v = num_prop(props, key)?;
            if let Some(h) = v {
                nonneg(key, h)?;
            }
            Ok(v)
        },
        default_m,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLonAlt;
    use geo::Area;

    fn frame() -> GeoFrame {
        GeoFrame::new(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.80,
            alt_m: 0.0,
        })
    }

    fn square(lon: f64, lat: f64, d: f64) -> String {
        format!(
            "[[[{lon},{lat}],[{},{lat}],[{},{}],[{lon},{}],[{lon},{lat}]]]",
            lon + d,
            lon + d,
            lat + d,
            lat + d
        )
    }

    fn fc(features: &[String]) -> String {
        format!(
            "{{\"type\":\"FeatureCollection\",\"features\":[{}]}}",
            features.join(",")
        )
    }

    fn poly_feature(props: &str, lon: f64, lat: f64) -> String {
        format!(
            "{{\"type\":\"Feature\",\"properties\":{props},\"geometry\":{{\"type\":\"Polygon\",\"coordinates\":{}}}}}",
            square(lon, lat, 0.0002)
        )
    }

    fn load(text: &str) -> Result<CityParts, ImportError> {
        load_geojson(text, &frame(), 10.0, "city.geojson")
    }

    #[test]
    fn building_heights_follow_the_tag_order() {
        let t = fc(&[
            poly_feature(
                r#"{"building":"yes","height":25,"building:height":"99","building:levels":9}"#,
                103.801,
                1.271,
            ),
            poly_feature(
                r#"{"building":"yes","building:height":"12 m","building:levels":9}"#,
                103.802,
                1.271,
            ),
            poly_feature(
                r#"{"building":"yes","building:height":"12"}"#,
                103.803,
                1.271,
            ),
            poly_feature(
                r#"{"building":"apartments","building:levels":"4"}"#,
                103.804,
                1.271,
            ),
            poly_feature(r#"{"building":"yes"}"#, 103.805, 1.271),
            poly_feature(r#"{"height":"40 ft"}"#, 103.806, 1.271),
        ]);
        let p = load(&t).unwrap();
        let h: Vec<f64> = p.buildings.iter().map(|b| b.height_m).collect();
        assert_eq!(h.len(), 6);
        assert_eq!(&h[..5], &[25.0, 12.0, 12.0, 12.0, 10.0]);
        assert!((h[5] - 12.192).abs() < 1e-9);
        // A 0.0002° square near the equator is ~22 m a side.
        let a = p.buildings[0].footprint.unsigned_area();
        assert!((a - 22.1 * 22.1).abs() < 15.0, "{a}");
        let c = p.buildings[0].footprint.centroid().unwrap();
        assert!(
            (c.x() - 122.4).abs() < 2.0 && (c.y() - 121.6).abs() < 2.0,
            "{c:?}"
        );
    }

    #[test]
    fn roles_amenities_districts_nofly_roads() {
        let t = fc(&[
            r#"{"type":"Feature","properties":{"amenity":"school"},"geometry":{"type":"Point","coordinates":[103.81,1.28]}}"#.into(),
            r#"{"type":"Feature","properties":{"shop":"mall"},"geometry":{"type":"Point","coordinates":[103.81,1.28]}}"#.into(),
            r#"{"type":"Feature","properties":{"riskroute:amenity":"square"},"geometry":{"type":"Point","coordinates":[103.81,1.28]}}"#.into(),
            poly_feature(r#"{"building":"hospital","amenity":"hospital","building:levels":5}"#, 103.82, 1.28),
            poly_feature(r#"{"name":"West","population_density":8358,"traffic_density":7120,"sheltering":0.5}"#, 103.8, 1.27),
            poly_feature(r#"{"name":"Base","riskroute:no_fly":true,"floor_m":0,"ceiling_m":60}"#, 103.83, 1.28),
            poly_feature(r#"{"riskroute:no_fly":"yes"}"#, 103.83, 1.29),
            r#"{"type":"Feature","properties":{"highway":"primary"},"geometry":{"type":"LineString","coordinates":[[103.8,1.27],[103.81,1.28]]}}"#.into(),
            r#"{"type":"Feature","properties":{"highway":"motorway_link"},"geometry":{"type":"MultiLineString","coordinates":[[[103.8,1.27],[103.81,1.28]],[[103.8,1.28],[103.81,1.28]]]}}"#.into(),
            r#"{"type":"Feature","properties":{"highway":"footway"},"geometry":{"type":"LineString","coordinates":[[103.8,1.27],[103.81,1.28]]}}"#.into(),
            r#"{"type":"Feature","properties":{"riskroute:road":true},"geometry":{"type":"LineString","coordinates":[[103.8,1.27],[103.81,1.28]]}}"#.into(),
            r#"{"type":"Feature","properties":null,"geometry":null}"#.into(),
            poly_feature(r#"{"landuse":"grass"}"#, 103.84, 1.28),
        ]);
        let p = load(&t).unwrap();
        let kinds: Vec<&str> = p.amenities.iter().map(|a| a.kind.as_str()).collect();
        assert_eq!(kinds, ["school", "shop:mall", "square", "hospital"]);
        assert_eq!(p.buildings.len(), 1);
        assert_eq!(p.buildings[0].height_m, 15.0);
        assert_eq!(p.districts.len(), 1);
        assert_eq!(p.districts[0].name, "West");
        assert_eq!(p.districts[0].population_density_per_km2, 8358.0);
        assert_eq!(p.no_fly.len(), 2);
        assert_eq!(
            (p.no_fly[0].floor_m, p.no_fly[0].ceiling_m),
            (Some(0.0), Some(60.0))
        );
        assert_eq!((p.no_fly[1].floor_m, p.no_fly[1].ceiling_m), (None, None));
        let roads: Vec<&str> = p.roads.iter().map(|r| r.kind.as_str()).collect();
        assert_eq!(roads, ["primary", "motorway_link", "motorway_link", "road"]);
        assert_eq!(p.skipped, 3);
    }

    fn err(text: &str) -> String {
        let e = load(text).unwrap_err().to_string();
        assert!(e.starts_with("city.geojson: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
        e
    }

    #[test]
    fn bad_inputs_are_clear_one_line_errors() {
        let e = err("{\"type\": \"FeatureCollection\", \"features\": [");
        assert!(e.contains("malformed JSON at line 1"), "{e}");
        let e = err(r#"{"type":"Feature","properties":{},"geometry":null}"#);
        assert!(
            e.contains("expected a GeoJSON FeatureCollection, got type \"Feature\""),
            "{e}"
        );
        let e = err(&fc(&[poly_feature(
            r#"{"building":"yes","height":-4}"#,
            103.8,
            1.27,
        )]));
        assert!(
            e.contains("feature 0") && e.contains("height -4 is negative"),
            "{e}"
        );
        let e = err(&fc(&[poly_feature(
            r#"{"building":"yes","height":"NaN"}"#,
            103.8,
            1.27,
        )]));
        assert!(e.contains("not a finite number"), "{e}");
        let e = err(&fc(&[
            poly_feature(r#"{"building":"yes"}"#, 103.8, 1.27),
            format!(
                "{{\"type\":\"Feature\",\"id\":\"b7\",\"properties\":{{\"name\":\"Tower\",\"building\":\"yes\",\"height\":\"tall\"}},\"geometry\":{{\"type\":\"Polygon\",\"coordinates\":{}}}}}",
                square(103.8, 1.27, 0.001)
            ),
        ]));
        assert!(
            e.contains("feature 1 (id \"b7\", name \"Tower\")")
                && e.contains("\"tall\" is not a number"),
            "{e}"
        );
        let e = err(&fc(&[poly_feature(
            r#"{"population_density":-1,"traffic_density":1,"sheltering":0.5}"#,
            103.8,
            1.27,
        )]));
        assert!(e.contains("population_density -1 is negative"), "{e}");
        let e = err(&fc(&[poly_feature(
            r#"{"population_density":1,"traffic_density":1,"sheltering":0}"#,
            103.8,
            1.27,
        )]));
        assert!(e.contains("sheltering 0 is outside (0, 1]"), "{e}");
        let e = err(&fc(&[poly_feature(
            r#"{"population_density":1,"traffic_density":1,"sheltering":1.5}"#,
            103.8,
            1.27,
        )]));
        assert!(e.contains("outside (0, 1]"), "{e}");
        let e = err(&fc(&[poly_feature(
            r#"{"population_density":1}"#,
            103.8,
            1.27,
        )]));
        assert!(e.contains("no \"traffic_density\""), "{e}");
        let e = err(&fc(&[
            r#"{"type":"Feature","properties":{"building":"yes"},"geometry":{"type":"Polygon","coordinates":[[[103.8,1.27],[103.81,1.27],[103.8,1.27],[103.8,1.27]]]}}"#.into(),
        ]));
        assert!(e.contains("2 distinct vertices"), "{e}");
        let e = err(&fc(&[
            r#"{"type":"Feature","properties":{"amenity":"school"},"geometry":{"type":"Point","coordinates":[1.27,103.8]}}"#.into(),
        ]));
        assert!(e.contains("latitude 103.8 outside [-90, 90]"), "{e}");
        let e = err(&fc(&[
            r#"{"type":"Feature","properties":{"amenity":"school"},"geometry":{"type":"Point","coordinates":[103.8,1e999]}}"#.into(),
        ]));
        assert!(e.contains("malformed JSON"), "{e}");
        let e = err(&fc(&[
            r#"{"type":"Feature","properties":{"amenity":"school"},"geometry":{"type":"Point","coordinates":[103.8,"x"]}}"#.into(),
        ]));
        assert!(e.contains("non-number"), "{e}");
        let e = err(&fc(&[poly_feature(
            r#"{"riskroute:no_fly":true,"floor_m":60,"ceiling_m":30}"#,
            103.8,
            1.27,
        )]));
        assert!(e.contains("not below ceiling_m"), "{e}");
    }

    #[test]
    fn district_defaults_fill_missing_values() {
        let t = fc(&[poly_feature(r#"{"population_density":1000}"#, 103.8, 1.27)]);
        let d = DefaultDensities {
            population_density_per_km2: 5.0,
            traffic_density_per_km2: 7.0,
            sheltering: 0.5,
        };
        let opts = GeoJsonOptions {
            default_building_height_m: 10.0,
            district_defaults: Some(d),
        };
        let p = load_geojson_with(&t, &frame(), &opts, "x").unwrap();
        assert_eq!(p.districts[0].population_density_per_km2, 1000.0);
        assert_eq!(p.districts[0].traffic_density_per_km2, 7.0);
        assert_eq!(p.districts[0].sheltering, 0.5);
    }

    #[test]
    fn clip_keeps_intersecting_features() {
        let t = fc(&[
            poly_feature(r#"{"building":"yes"}"#, 103.801, 1.271), // inside
            poly_feature(r#"{"building":"yes"}"#, 103.7999, 1.271), // straddles the west edge
            poly_feature(r#"{"building":"yes"}"#, 103.79, 1.271), // 1.1 km west
            r#"{"type":"Feature","properties":{"amenity":"school"},"geometry":{"type":"Point","coordinates":[103.9,1.28]}}"#.into(),
            r#"{"type":"Feature","properties":{"highway":"primary"},"geometry":{"type":"LineString","coordinates":[[103.79,1.26],[103.79,1.35]]}}"#.into(),
        ]);
        let mut p = load(&t).unwrap();
        let mut q = p.clone();
        assert_eq!(p.clip_to_grid(6000.0, 6000.0, 0.0), 3);
        assert_eq!(p.buildings.len(), 2);
        assert!(p.amenities.is_empty() && p.roads.is_empty());
        assert_eq!(q.clip_to_grid(6000.0, 6000.0, 1200.0), 1);
        assert_eq!(q.buildings.len(), 3);
        assert_eq!(q.roads.len(), 1);
    }
}
