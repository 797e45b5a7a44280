//! A [`Mission`] as JSON (serde): `riskroute download --out FILE.json` writes it and
//! `riskroute upload --mission-json` reads it.
//!
//! Unset item params are NaN; serde_json writes NaN as `null` but cannot read `null` back into
//! an `f64`, so [`from_json`] reads a `null` param as NaN.

use crate::mission::Mission;

/// The mission as pretty JSON.
pub fn to_json(m: &Mission) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(m)
}

/// Parse a mission written by [`to_json`], reading `null` item params as NaN.
pub fn from_json(text: &str) -> Result<Mission, serde_json::Error> {
    let mut v: serde_json::Value = serde_json::from_str(text)?;
    let mut nans = Vec::new();
    if let Some(items) = v.get_mut("items").and_then(|i| i.as_array_mut()) {
        for (i, it) in items.iter_mut().enumerate() {
            if let Some(ps) = it.get_mut("params").and_then(|p| p.as_array_mut()) {
                for (k, p) in ps.iter_mut().enumerate() {
                    if p.is_null() {
                        *p = serde_json::Value::from(0.0);
                        nans.push((i, k));
                    }
                }
            }
        }
    }
    let mut m: Mission = serde_json::from_value(v)?;
    for (i, k) in nans {
        m.items[i].params[k] = f64::NAN;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_params_survive_the_round_trip() {
        let (air, map, zones, path) = crate::export::tests::sample_setup();
        let (m, _) = crate::mission::build::build_mission(
            &air,
            &map,
            &zones,
            &path,
            &crate::mission::build::MissionOptions::default(),
        )
        .unwrap();
        assert!(m
            .items
            .iter()
            .any(|it| it.params.iter().any(|p| p.is_nan())));
        let text = to_json(&m).unwrap();
        assert!(text.contains("null"));
        let back = from_json(&text).unwrap();
        assert!(back.same_as(&m));
        assert!(from_json("{").is_err());
    }
}
