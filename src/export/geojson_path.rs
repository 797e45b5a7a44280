//! GeoJSON (RFC 7946, [lon, lat, alt]) of a mission: the flown path as a LineString with
//! altitudes, each positional item as a Point with its item number and command, the planned home,
//! and the fence polygons (grid boundary, no-fly zones).
//!
//! Altitudes: RFC 7946 positions carry height above the WGS84 ellipsoid, which riskroute treats
//! as AMSL. The path uses the caller's AMSL positions when given (e.g. the waypoint voxel
//! centroids), else the items' altitudes converted to AMSL (relative: home + alt); in the terrain
//! frame, without terrain data, the item altitude (above ground) is written and the LineString's
//! `altitude_reference` property says `"above_ground"`.

use crate::geo::LatLonAlt;
use crate::mission::{cmd, AltFrame, Mission};
use serde_json::{json, Value};

/// The mission as a GeoJSON FeatureCollection (pretty-printed, trailing newline). `path_amsl`,
/// when given, is the flown path (AMSL) to draw instead of the items' positions.
pub fn to_geojson(m: &Mission, path_amsl: Option<&[LatLonAlt]>) -> String {
    let mut features = Vec::new();
    let (coords, reference): (Vec<Value>, &str) = match path_amsl {
        Some(p) => (
            p.iter()
                .map(|q| json!([q.lon_deg, q.lat_deg, q.alt_m]))
                .collect(),
            "amsl",
        ),
        None => {
            let terrain = m.frame == AltFrame::Terrain;
            let mut c = vec![json!([
                m.home.lon_deg,
                m.home.lat_deg,
                if terrain { 0.0 } else { m.home.alt_m }
            ])];
            c.extend(
                m.items
                    .iter()
                    .filter(|i| i.has_position())
                    .map(|i| json!([i.lon_deg, i.lat_deg, m.item_amsl(i).unwrap_or(i.alt_m)])),
            );
            (c, if terrain { "above_ground" } else { "amsl" })
        }
    };
    features.push(json!({
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": {"kind": "path", "altitude_reference": reference, "frame": m.frame.name(), "ceiling_m": m.ceiling_m},
    }));
    features.push(json!({
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [m.home.lon_deg, m.home.lat_deg, m.home.alt_m]},
        "properties": {"kind": "home", "item": 0},
    }));
    for (n, it) in m.items.iter().enumerate().filter(|(_, i)| i.has_position()) {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [it.lon_deg, it.lat_deg, m.item_amsl(it).unwrap_or(it.alt_m)]},
            "properties": {
                "kind": "waypoint",
                "item": n + 1,
                "command": it.command,
                "command_name": cmd::name(it.command),
                "frame": it.frame,
                "altitude_m": it.alt_m,
            },
        }));
    }
    for (n, p) in m.fence.iter().enumerate() {
        let mut ring: Vec<Value> = p.vertices.iter().map(|&(la, lo)| json!([lo, la])).collect();
        // RFC 7946: closed rings, exterior counter-clockwise (the fence stores clockwise).
        ring.reverse();
        if let Some(first) = ring.first().cloned() {
            ring.push(first);
        }
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {"kind": if p.inclusion { "boundary" } else { "no_fly" }, "inclusion": p.inclusion, "fence_index": n},
        }));
    }
    let fc = json!({"type": "FeatureCollection", "features": features});
    let mut s = serde_json::to_string_pretty(&fc).expect("serialising a Value cannot fail");
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::sample_mission;

    #[test]
    fn feature_collection_parses_with_the_geojson_crate() {
        let m = sample_mission();
        let text = to_geojson(&m, None);
        let gj: geojson::GeoJson = text.parse().unwrap();
        let geojson::GeoJson::FeatureCollection(fc) = gj else {
            panic!("not a FeatureCollection")
        };
        let kinds: Vec<String> = fc
            .features
            .iter()
            .map(|f| f.property("kind").unwrap().as_str().unwrap().to_string())
            .collect();
        assert_eq!(kinds[0], "path");
        assert_eq!(
            kinds.iter().filter(|k| *k == "waypoint").count(),
            m.items.iter().filter(|i| i.has_position()).count()
        );
        assert_eq!(kinds.iter().filter(|k| *k == "no_fly").count(), 1);
        assert_eq!(kinds.iter().filter(|k| *k == "boundary").count(), 1);
        let geojson::GeometryValue::LineString { coordinates: ls } =
            &fc.features[0].geometry.as_ref().unwrap().value
        else {
            panic!()
        };
        assert_eq!(ls[0].len(), 3, "positions carry altitude");
        // Relative frame: AMSL = home + relative altitude.
        assert!((ls[1][2] - (m.home.alt_m + m.items[0].alt_m)).abs() < 1e-9);
    }
}
