//! GeoJSON geometries (RFC 7946, lon/lat positions) → geometry in local metres of the grid's ENU
//! frame, with the checks a reader owes its user: positions in range and finite, lines of at
//! least 2 and rings of at least 3 distinct positions.

use super::parts::distinct;
use crate::geo::GeoFrame;
use geo::{Coord, LineString, Point, Polygon};
use serde_json::Value;

/// Geometry in local metres.
pub(crate) enum Geom {
    /// Points (Point, MultiPoint).
    Points(Vec<Point<f64>>),
    /// Lines (LineString, MultiLineString).
    Lines(Vec<LineString<f64>>),
    /// Polygons (Polygon, MultiPolygon).
    Polys(Vec<Polygon<f64>>),
    /// A null geometry.
    None,
}

/// Read a GeoJSON geometry object; the error says what is wrong (the caller adds the feature).
pub(crate) fn read_geometry(g: &Value, frame: &GeoFrame) -> Result<Geom, String> {
    let go = g.as_object().ok_or("geometry is not an object")?;
    let t = go
        .get("type")
        .and_then(Value::as_str)
        .ok_or("geometry has no \"type\"")?;
    if t == "GeometryCollection" {
        return Err(
            "GeometryCollection geometries are not supported; split them into features".into(),
        );
    }
    let c = go
        .get("coordinates")
        .ok_or_else(|| format!("{t} has no \"coordinates\""))?;
    let arr = |v: &Value, what: &str| -> Result<Vec<Value>, String> {
        v.as_array()
            .cloned()
            .ok_or_else(|| format!("{t} {what} is not an array"))
    };
    Ok(match t {
        "Point" => Geom::Points(vec![read_pos(c, frame)?.into()]),
        "MultiPoint" => Geom::Points(
            arr(c, "coordinates")?
                .iter()
                .map(|p| read_pos(p, frame).map(Point::from))
                .collect::<Result<_, _>>()?,
        ),
        "LineString" => Geom::Lines(vec![read_line(c, frame)?]),
        "MultiLineString" => Geom::Lines(
            arr(c, "coordinates")?
                .iter()
                .map(|l| read_line(l, frame))
                .collect::<Result<_, _>>()?,
        ),
        "Polygon" => Geom::Polys(vec![read_polygon(c, frame)?]),
        "MultiPolygon" => {
            let ps: Vec<Polygon<f64>> = arr(c, "coordinates")?
                .iter()
                .map(|p| read_polygon(p, frame))
                .collect::<Result<_, _>>()?;
            if ps.is_empty() {
                return Err("MultiPolygon has no polygon".into());
            }
            Geom::Polys(ps)
        }
        other => return Err(format!("unknown geometry type \"{other}\"")),
    })
}

fn read_pos(p: &Value, frame: &GeoFrame) -> Result<Coord<f64>, String> {
    let a = p
        .as_array()
        .ok_or_else(|| format!("position {p} is not an array"))?;
    if a.len() < 2 {
        return Err(format!("position {p} has fewer than 2 numbers"));
    }
    let num = |v: &Value| {
        v.as_f64()
            .ok_or_else(|| format!("position {p} has a non-number {v}"))
    };
    let (lon, lat) = (num(&a[0])?, num(&a[1])?);
    if !lon.is_finite() || !lat.is_finite() {
        return Err(format!("position [{lon}, {lat}] is not finite"));
    }
    if !(-90.0..=90.0).contains(&lat) {
        return Err(format!(
            "position [{lon}, {lat}] has latitude {lat} outside [-90, 90] (GeoJSON is [lon, lat])"
        ));
    }
    if !(-180.0..=180.0).contains(&lon) {
        return Err(format!(
            "position [{lon}, {lat}] has longitude {lon} outside [-180, 180]"
        ));
    }
    let (x, y) = frame.lonlat_to_local(lon, lat);
    Ok(Coord { x, y })
}

fn read_line(l: &Value, frame: &GeoFrame) -> Result<LineString<f64>, String> {
    let a = l.as_array().ok_or("line coordinates are not an array")?;
    let cs: Vec<Coord<f64>> = a
        .iter()
        .map(|p| read_pos(p, frame))
        .collect::<Result<_, _>>()?;
    if distinct(&cs) < 2 {
        return Err(format!(
            "line has {} distinct positions (need at least 2)",
            distinct(&cs)
        ));
    }
    Ok(LineString::new(cs))
}

fn read_polygon(p: &Value, frame: &GeoFrame) -> Result<Polygon<f64>, String> {
    let rings = p.as_array().ok_or("polygon coordinates are not an array")?;
    if rings.is_empty() {
        return Err("polygon has no ring".into());
    }
    let mut out = Vec::with_capacity(rings.len());
    for (r, ring) in rings.iter().enumerate() {
        let a = ring
            .as_array()
            .ok_or_else(|| format!("polygon ring {r} is not an array"))?;
        let cs: Vec<Coord<f64>> = a
            .iter()
            .map(|p| read_pos(p, frame))
            .collect::<Result<_, _>>()?;
        let n = distinct(&cs);
        if n < 3 {
            return Err(format!(
                "polygon ring {r} has {n} distinct vertices (need at least 3)"
            ));
        }
        out.push(LineString::new(cs));
    }
    let exterior = out.remove(0);
    Ok(Polygon::new(exterior, out))
}
