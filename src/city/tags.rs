//! The OpenStreetMap tag conventions of SPEC §2, shared by the GeoJSON and the OSM PBF readers:
//! which `highway` values carry vehicles, how a building's height is found, what makes an
//! amenity, and how heights like `"12 m"` or `"40 ft"` are read.

use super::error::ImportError;

/// Metres per building level when only `building:levels` is known (SPEC §2).
pub const METRES_PER_LEVEL: f64 = 3.0;

/// The tags that give a building's height, in SPEC §2's order of preference: `height` (m), else
/// `building:height` (m), else `building:levels` (× [`METRES_PER_LEVEL`]).
pub const BUILDING_HEIGHT_KEYS: [&str; 3] = ["height", "building:height", "building:levels"];

/// A building's height by SPEC §2's rule: the first of [`BUILDING_HEIGHT_KEYS`] that `read`
/// gives a number for (levels × [`METRES_PER_LEVEL`]), else `default_m`.
///
/// `read(key)` is the reader's policy: `Ok(None)` when the tag is absent (or, for a lenient
/// reader such as OSM's, unusable), `Err` when a strict reader (GeoJSON) refuses it.
pub fn building_height<E>(
    mut read: impl FnMut(&'static str) -> Result<Option<f64>, E>,
    default_m: f64,
) -> Result<f64, E> {
    let [height, building_height, levels] = BUILDING_HEIGHT_KEYS;
    for key in [height, building_height] {
        if let Some(h) = read(key)? {
            return Ok(h);
        }
    }
    if let Some(l) = read(levels)? {
        return Ok(l * METRES_PER_LEVEL);
    }
    Ok(default_m)
}

/// The height given to buildings without a usable height tag must be a finite number ≥ 0 (the
/// check both readers make before reading anything).
pub fn check_default_building_height(file: &str, default_m: f64) -> Result<(), ImportError> {
    if default_m.is_finite() && default_m >= 0.0 {
        Ok(())
    } else {
        Err(ImportError::file(
            file,
            format!("default building height {default_m} m must be a finite number ≥ 0"),
        ))
    }
}

/// True for a `building` tag value that makes a building (any value but `no`).
pub fn is_building_value(v: &str) -> bool {
    v != "no"
}

/// The amenity kind of a feature from its tags (`get(key)` gives a tag's text): the `amenity`
/// value, else `shop:<shop value>`; empty values and `no` do not count.
pub fn amenity_kind<'a>(get: impl Fn(&str) -> Option<&'a str>) -> Option<String> {
    let value = |k: &str| get(k).filter(|v| !v.is_empty() && *v != "no");
    if let Some(v) = value("amenity") {
        return Some(v.to_string());
    }
    value("shop").map(|v| format!("shop:{v}"))
}

/// True for OSM `highway` values that carry vehicles (SPEC §2): motorway, trunk, primary,
/// secondary, tertiary, unclassified, residential, service and their `_link` forms.
pub fn is_vehicle_highway(v: &str) -> bool {
    const CLASSES: [&str; 8] = [
        "motorway",
        "trunk",
        "primary",
        "secondary",
        "tertiary",
        "unclassified",
        "residential",
        "service",
    ];
    let base = v.strip_suffix("_link").unwrap_or(v);
    CLASSES.contains(&base)
}

/// Parse a height such as `12`, `"12"`, `"12 m"`, `"12.5m"`, `"40 ft"`, `"40'"`, `"12,5"` into
/// metres. `None` when it is not a height.
pub fn parse_height(s: &str) -> Option<f64> {
    let t = s.trim();
    let (num, factor) = if let Some(n) = t.strip_suffix("ft").or_else(|| t.strip_suffix("feet")) {
        (n, 0.3048)
    } else if let Some(n) = t.strip_suffix('\'') {
        (n, 0.3048)
    } else if let Some(n) = t
        .strip_suffix("metres")
        .or_else(|| t.strip_suffix("meters"))
    {
        (n, 1.0)
    } else if let Some(n) = t.strip_suffix('m') {
        (n, 1.0)
    } else {
        (t, 1.0)
    };
    let num = num.trim().replace(',', ".");
    if num.is_empty()
        || num
            .chars()
            .any(|c| c.is_alphabetic() && c != 'e' && c != 'E')
    {
        // Keep "NaN"/"inf" from Rust's permissive float parsing out, except as a non-finite
        // value reported by the caller.
        if !matches!(
            num.to_ascii_lowercase().as_str(),
            "nan" | "inf" | "infinity" | "-inf"
        ) {
            return None;
        }
    }
    num.parse::<f64>().ok().map(|v| v * factor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_classes() {
        for v in [
            "motorway",
            "trunk_link",
            "primary",
            "secondary_link",
            "tertiary",
            "unclassified",
            "residential",
            "service",
        ] {
            assert!(is_vehicle_highway(v), "{v}");
        }
        for v in [
            "footway",
            "path",
            "cycleway",
            "steps",
            "pedestrian",
            "track",
            "bridleway",
        ] {
            assert!(!is_vehicle_highway(v), "{v}");
        }
    }

    #[test]
    fn heights_parse() {
        assert_eq!(parse_height("12"), Some(12.0));
        assert_eq!(parse_height(" 12 m"), Some(12.0));
        assert_eq!(parse_height("12.5m"), Some(12.5));
        assert_eq!(parse_height("12,5"), Some(12.5));
        assert!((parse_height("10 ft").unwrap() - 3.048).abs() < 1e-12);
        assert_eq!(parse_height("tall"), None);
        assert_eq!(parse_height(""), None);
        assert!(parse_height("NaN").unwrap().is_nan());
    }

    #[test]
    fn height_rule_order() {
        let tags = |pairs: &'static [(&'static str, f64)]| {
            move |k: &str| -> Result<Option<f64>, ()> {
                Ok(pairs.iter().find(|(key, _)| *key == k).map(|(_, v)| *v))
            }
        };
        assert_eq!(
            building_height(tags(&[("building:levels", 4.0), ("height", 25.0)]), 10.0),
            Ok(25.0)
        );
        assert_eq!(
            building_height(
                tags(&[("building:levels", 4.0), ("building:height", 13.0)]),
                10.0
            ),
            Ok(13.0)
        );
        assert_eq!(
            building_height(tags(&[("building:levels", 4.0)]), 10.0),
            Ok(12.0)
        );
        assert_eq!(building_height(tags(&[]), 10.0), Ok(10.0));
        assert_eq!(
            building_height(|_| Err::<Option<f64>, _>("bad"), 10.0),
            Err("bad")
        );
    }

    #[test]
    fn default_height_and_amenity_rules() {
        assert!(check_default_building_height("f", 0.0).is_ok());
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = check_default_building_height("f", bad)
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("f: default building height") && e.contains("finite number ≥ 0"),
                "{e}"
            );
        }
        let get = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| pairs.iter().find(|(key, _)| *key == k).map(|(_, v)| *v)
        };
        assert_eq!(
            amenity_kind(get(&[("amenity", "school"), ("shop", "mall")])),
            Some("school".into())
        );
        assert_eq!(
            amenity_kind(get(&[("amenity", "no"), ("shop", "mall")])),
            Some("shop:mall".into())
        );
        assert_eq!(amenity_kind(get(&[("amenity", ""), ("shop", "no")])), None);
        assert!(is_building_value("yes") && !is_building_value("no"));
    }
}
