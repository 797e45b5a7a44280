//! QGroundControl `.plan` (JSON) writer and strict reader (PROTOCOLS.md §1, SPEC §8).
//!
//! Decisions where QGC leaves a choice:
//! - `groundStation` is `"riskroute"` (QGC reads but does not check it).
//! - `firmwareType` is 3 (MAV_AUTOPILOT_ARDUPILOTMEGA): ArduPilot accepts all three altitude
//!   frames riskroute writes (PX4 rejects the terrain frame 10). `vehicleType` is 2 (quadrotor),
//!   `hoverSpeed` 5 m/s, `cruiseSpeed` the mission's cruise speed.
//! - `globalPlanAltitudeMode` and each item's `AltitudeMode` follow the mission frame with QGC's
//!   current enum (1 relative, 2 absolute, 4 terrain frame); `AMSLAltAboveTerrain` is `null`.
//! - Items without a position (DO_CHANGE_SPEED, RTL) carry no `Altitude*` keys and 0 in params
//!   5–7, as QGC writes them.
//! - NaN params (e.g. yaw "unchanged") are written `null`.
//! - Keys are sorted (like QGC's QJsonObject), 4-space indentation, full f64 precision.
//! - riskroute's own facts that QGC has no place for live under a top-level `"riskroute"` key,
//!   which QGC ignores: `{"ceiling_m": 120, "frame": "relative", "version": 1}`. Without it a
//!   reader assumes a 120 m ceiling.
//!
//! The reader is strict: every required key with the right type, `params` exactly 7 values
//! (numbers or `null`), versions exactly as QGC writes them; errors name the JSON path
//! (`mission.items[3].params: expected 7 values, got 6`). It only parses; call
//! [`crate::mission::check::check_mission`] on the result before using it.

use crate::geo::LatLonAlt;
use crate::grid::MAX_CEILING_M;
use crate::mission::{AltFrame, FencePolygon, Mission, MissionItem};
use serde_json::{json, Map, Value};
use thiserror::Error;

/// `groundStation` written to every plan.
pub const GROUND_STATION: &str = "riskroute";
/// `firmwareType`: MAV_AUTOPILOT_ARDUPILOTMEGA.
pub const FIRMWARE_TYPE: u64 = 3;
/// `vehicleType`: MAV_TYPE_QUADROTOR.
pub const VEHICLE_TYPE: u64 = 2;
/// `hoverSpeed`, m/s.
pub const HOVER_SPEED_MPS: f64 = 5.0;
/// Ceiling assumed when a plan has no `riskroute.ceiling_m`.
pub const DEFAULT_CEILING_M: f64 = MAX_CEILING_M;
/// Cruise speed assumed when a plan has no `mission.cruiseSpeed`.
pub const DEFAULT_CRUISE_SPEED_MPS: f64 = 10.0;

/// A `.plan` that does not follow the schema.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanFileError {
    /// Not JSON at all.
    #[error("not valid JSON: {0}")]
    Json(String),
    /// A schema violation at a JSON path.
    #[error("{path}: {message}")]
    Schema {
        /// JSON path, e.g. `mission.items[3].params`.
        path: String,
        /// What is wrong.
        message: String,
    },
}

fn num(x: f64) -> Value {
    // serde_json turns non-finite floats into null, which is how QGC writes NaN.
    Value::from(x)
}

/// Rebuild every object with its keys inserted in sorted order, so the output is sorted whatever
/// map type serde_json was built with.
fn sorted(v: Value) -> Value {
    match v {
        Value::Object(m) => {
            let mut kv: Vec<(String, Value)> = m.into_iter().collect();
            kv.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Object(
                kv.into_iter()
                    .map(|(k, v)| (k, sorted(v)))
                    .collect::<Map<String, Value>>(),
            )
        }
        Value::Array(a) => Value::Array(a.into_iter().map(sorted).collect()),
        other => other,
    }
}

fn item_json(n: usize, it: &MissionItem, frame: AltFrame) -> Value {
    let p = it.params;
    let mut o = json!({
        "autoContinue": it.autocontinue,
        "command": it.command,
        "doJumpId": n + 1,
        "frame": it.frame,
        "params": [num(p[0]), num(p[1]), num(p[2]), num(p[3]), num(it.lat_deg), num(it.lon_deg), num(it.alt_m)],
        "type": "SimpleItem",
    });
    if it.has_position() {
        let mode = AltFrame::from_mav_frame(it.frame)
            .unwrap_or(frame)
            .qgc_altitude_mode();
        let m = o.as_object_mut().unwrap();
        m.insert("AMSLAltAboveTerrain".into(), Value::Null);
        m.insert("Altitude".into(), num(it.alt_m));
        m.insert("AltitudeMode".into(), json!(mode));
    }
    o
}

/// The mission as a QGroundControl `.plan` document (pretty-printed JSON, trailing newline).
pub fn to_plan_json(m: &Mission) -> String {
    let items: Vec<Value> = m
        .items
        .iter()
        .enumerate()
        .map(|(n, it)| item_json(n, it, m.frame))
        .collect();
    let polygons: Vec<Value> = m
        .fence
        .iter()
        .map(|p| {
            json!({
                "inclusion": p.inclusion,
                "polygon": p.vertices.iter().map(|&(la, lo)| json!([num(la), num(lo)])).collect::<Vec<_>>(),
                "version": 1,
            })
        })
        .collect();
    let doc = json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": GROUND_STATION,
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_TYPE,
            "vehicleType": VEHICLE_TYPE,
            "cruiseSpeed": num(m.cruise_speed_mps),
            "hoverSpeed": HOVER_SPEED_MPS,
            "globalPlanAltitudeMode": m.frame.qgc_altitude_mode(),
            "plannedHomePosition": [num(m.home.lat_deg), num(m.home.lon_deg), num(m.home.alt_m)],
            "items": items,
        },
        "geoFence": {"version": 2, "circles": [], "polygons": polygons},
        "rallyPoints": {
            "version": 2,
            "points": m.rally.iter().map(|r| json!([num(r.lat_deg), num(r.lon_deg), num(r.alt_m)])).collect::<Vec<_>>(),
        },
        "riskroute": {"version": 1, "ceiling_m": num(m.ceiling_m), "frame": m.frame.name()},
    });
    let mut buf = Vec::new();
    let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
    serde::Serialize::serialize(&sorted(doc), &mut ser).expect("serialising a Value cannot fail");
    let mut s = String::from_utf8(buf).expect("serde_json writes UTF-8");
    s.push('\n');
    s
}

// ---------------------------------------------------------------------------------------------
// Reader.

fn err<T>(path: &str, message: impl Into<String>) -> Result<T, PlanFileError> {
    Err(PlanFileError::Schema {
        path: path.to_string(),
        message: message.into(),
    })
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn get<'a>(o: &'a Map<String, Value>, path: &str, key: &str) -> Result<&'a Value, PlanFileError> {
    match o.get(key) {
        Some(v) => Ok(v),
        None => err(&join(path, key), "missing required key"),
    }
}

fn as_obj<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>, PlanFileError> {
    v.as_object().map_or_else(
        || err(path, format!("expected an object, got {}", type_name(v))),
        Ok,
    )
}

fn as_arr<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>, PlanFileError> {
    v.as_array().map_or_else(
        || err(path, format!("expected an array, got {}", type_name(v))),
        Ok,
    )
}

fn as_num(v: &Value, path: &str) -> Result<f64, PlanFileError> {
    v.as_f64().map_or_else(
        || err(path, format!("expected a number, got {}", type_name(v))),
        Ok,
    )
}

/// A number or `null` (= NaN).
fn as_num_or_null(v: &Value, path: &str) -> Result<f64, PlanFileError> {
    match v {
        Value::Null => Ok(f64::NAN),
        _ => v.as_f64().map_or_else(
            || {
                err(
                    path,
                    format!("expected a number or null, got {}", type_name(v)),
                )
            },
            Ok,
        ),
    }
}

fn as_uint(v: &Value, path: &str, max: u64) -> Result<u64, PlanFileError> {
    match v.as_u64() {
        Some(n) if n <= max => Ok(n),
        Some(n) => err(path, format!("{n} is out of range (max {max})")),
        None => err(
            path,
            format!(
                "expected a non-negative integer, got {}",
                if v.is_number() {
                    "a non-integer number"
                } else {
                    type_name(v)
                }
            ),
        ),
    }
}

fn as_bool(v: &Value, path: &str) -> Result<bool, PlanFileError> {
    v.as_bool().map_or_else(
        || err(path, format!("expected a boolean, got {}", type_name(v))),
        Ok,
    )
}

fn expect_version(o: &Map<String, Value>, path: &str, want: u64) -> Result<(), PlanFileError> {
    let p = join(path, "version");
    let v = as_uint(get(o, path, "version")?, &p, u64::MAX)?;
    if v != want {
        return err(&p, format!("expected version {want}, got {v}"));
    }
    Ok(())
}

fn num_array(v: &Value, path: &str, len: usize) -> Result<Vec<f64>, PlanFileError> {
    let a = as_arr(v, path)?;
    if a.len() != len {
        return err(path, format!("expected {len} values, got {}", a.len()));
    }
    a.iter()
        .enumerate()
        .map(|(n, x)| as_num(x, &format!("{path}[{n}]")))
        .collect()
}

fn read_item(v: &Value, path: &str) -> Result<MissionItem, PlanFileError> {
    let o = as_obj(v, path)?;
    let ty = get(o, path, "type")?;
    if ty.as_str() != Some("SimpleItem") {
        return err(
            &join(path, "type"),
            format!("expected \"SimpleItem\", got {ty} (complex items are not supported)"),
        );
    }
    let frame = as_uint(get(o, path, "frame")?, &join(path, "frame"), u8::MAX as u64)? as u8;
    let command = as_uint(
        get(o, path, "command")?,
        &join(path, "command"),
        u16::MAX as u64,
    )? as u16;
    let autocontinue = as_bool(get(o, path, "autoContinue")?, &join(path, "autoContinue"))?;
    if let Some(d) = o.get("doJumpId") {
        as_uint(d, &join(path, "doJumpId"), u32::MAX as u64)?;
    }
    let pp = join(path, "params");
    let params = as_arr(get(o, path, "params")?, &pp)?;
    if params.len() != 7 {
        return err(&pp, format!("expected 7 values, got {}", params.len()));
    }
    let mut p = [0.0f64; 7];
    for (n, x) in params.iter().enumerate() {
        p[n] = as_num_or_null(x, &format!("{pp}[{n}]"))?;
    }
    let item = MissionItem {
        command,
        frame,
        params: [p[0], p[1], p[2], p[3]],
        lat_deg: p[4],
        lon_deg: p[5],
        alt_m: p[6],
        autocontinue,
    };
    if item.has_position() {
        for (n, what) in [(4, "latitude"), (5, "longitude"), (6, "altitude")] {
            if p[n].is_nan() {
                return err(
                    &format!("{pp}[{n}]"),
                    format!("the {what} of a positional item must be a number, got null"),
                );
            }
        }
        if let Some(a) = o.get("Altitude") {
            let alt = as_num(a, &join(path, "Altitude"))?;
            if alt != item.alt_m {
                return err(
                    &join(path, "Altitude"),
                    format!("{alt} disagrees with params[6] = {}", item.alt_m),
                );
            }
        }
        if let Some(m) = o.get("AltitudeMode") {
            let mode = as_uint(m, &join(path, "AltitudeMode"), 5)?;
            if let Some(f) = AltFrame::from_mav_frame(frame) {
                if mode != f.qgc_altitude_mode() as u64 {
                    return err(
                        &join(path, "AltitudeMode"),
                        format!(
                            "{mode} disagrees with frame {frame} (expected {})",
                            f.qgc_altitude_mode()
                        ),
                    );
                }
            }
        }
        if let Some(t) = o.get("AMSLAltAboveTerrain") {
            as_num_or_null(t, &join(path, "AMSLAltAboveTerrain"))?;
        }
    }
    Ok(item)
}

fn read_fence(v: &Value) -> Result<Vec<FencePolygon>, PlanFileError> {
    let path = "geoFence";
    let o = as_obj(v, path)?;
    expect_version(o, path, 2)?;
    let circles = as_arr(get(o, path, "circles")?, "geoFence.circles")?;
    if !circles.is_empty() {
        return err(
            "geoFence.circles",
            format!(
                "{} circle fence(s): circles are not supported by riskroute",
                circles.len()
            ),
        );
    }
    let polys = as_arr(get(o, path, "polygons")?, "geoFence.polygons")?;
    let mut out = Vec::with_capacity(polys.len());
    for (n, p) in polys.iter().enumerate() {
        let pp = format!("geoFence.polygons[{n}]");
        let po = as_obj(p, &pp)?;
        expect_version(po, &pp, 1)?;
        let inclusion = as_bool(get(po, &pp, "inclusion")?, &join(&pp, "inclusion"))?;
        let vp = join(&pp, "polygon");
        let verts = as_arr(get(po, &pp, "polygon")?, &vp)?;
        if verts.len() < 3 {
            return err(
                &vp,
                format!("expected at least 3 vertices, got {}", verts.len()),
            );
        }
        let vertices = verts
            .iter()
            .enumerate()
            .map(|(k, x)| num_array(x, &format!("{vp}[{k}]"), 2).map(|a| (a[0], a[1])))
            .collect::<Result<Vec<_>, _>>()?;
        out.push(FencePolygon {
            inclusion,
            vertices,
        });
    }
    Ok(out)
}

/// Parse and validate a `.plan` and rebuild the [`Mission`] it holds: items from
/// `mission.items`, home from `plannedHomePosition`, frame from the positional items (which must
/// agree, and agree with `riskroute.frame` when present), fence from `geoFence`, rally points
/// from `rallyPoints`, ceiling from `riskroute.ceiling_m` (else 120 m).
pub fn read_plan(text: &str) -> Result<Mission, PlanFileError> {
    let doc: Value = serde_json::from_str(text).map_err(|e| PlanFileError::Json(e.to_string()))?;
    let top = as_obj(&doc, "(top level)")?;
    let ft = get(top, "", "fileType")?;
    if ft.as_str() != Some("Plan") {
        return err("fileType", format!("expected \"Plan\", got {ft}"));
    }
    expect_version(top, "", 1)?;
    let gs = get(top, "", "groundStation")?;
    if !gs.is_string() {
        return err(
            "groundStation",
            format!("expected a string, got {}", type_name(gs)),
        );
    }

    let mo = as_obj(get(top, "", "mission")?, "mission")?;
    expect_version(mo, "mission", 2)?;
    as_num(get(mo, "mission", "firmwareType")?, "mission.firmwareType")?;
    for key in ["vehicleType", "hoverSpeed", "globalPlanAltitudeMode"] {
        if let Some(v) = mo.get(key) {
            as_num(v, &join("mission", key))?;
        }
    }
    let cruise = match mo.get("cruiseSpeed") {
        Some(v) => as_num(v, "mission.cruiseSpeed")?,
        None => DEFAULT_CRUISE_SPEED_MPS,
    };
    let h = num_array(
        get(mo, "mission", "plannedHomePosition")?,
        "mission.plannedHomePosition",
        3,
    )?;
    let home = LatLonAlt {
        lat_deg: h[0],
        lon_deg: h[1],
        alt_m: h[2],
    };
    let items_v = as_arr(get(mo, "mission", "items")?, "mission.items")?;
    let items = items_v
        .iter()
        .enumerate()
        .map(|(n, v)| read_item(v, &format!("mission.items[{n}]")))
        .collect::<Result<Vec<_>, _>>()?;

    let fence = read_fence(get(top, "", "geoFence")?)?;

    let ro = as_obj(get(top, "", "rallyPoints")?, "rallyPoints")?;
    expect_version(ro, "rallyPoints", 2)?;
    let pts = as_arr(get(ro, "rallyPoints", "points")?, "rallyPoints.points")?;
    let rally = pts
        .iter()
        .enumerate()
        .map(|(n, p)| {
            num_array(p, &format!("rallyPoints.points[{n}]"), 3).map(|a| LatLonAlt {
                lat_deg: a[0],
                lon_deg: a[1],
                alt_m: a[2],
            })
        })
        .collect::<Result<Vec<_>, _>>()?;

    // riskroute's own section (optional).
    let mut ceiling_m = DEFAULT_CEILING_M;
    let mut declared_frame: Option<AltFrame> = None;
    if let Some(rv) = top.get("riskroute") {
        let r = as_obj(rv, "riskroute")?;
        if let Some(c) = r.get("ceiling_m") {
            ceiling_m = as_num(c, "riskroute.ceiling_m")?;
        }
        if let Some(f) = r.get("frame") {
            declared_frame = Some(match f.as_str() {
                Some("relative") => AltFrame::Relative,
                Some("terrain") => AltFrame::Terrain,
                Some("amsl") => AltFrame::Amsl,
                _ => {
                    return err(
                        "riskroute.frame",
                        format!("expected \"relative\", \"terrain\" or \"amsl\", got {f}"),
                    )
                }
            });
        }
    }

    let mut frame: Option<AltFrame> = None;
    for (n, it) in items.iter().enumerate().filter(|(_, i)| i.has_position()) {
        let path = format!("mission.items[{n}].frame");
        let Some(f) = AltFrame::from_mav_frame(it.frame) else {
            return err(
                &path,
                format!(
                    "frame {} is not one riskroute flies (3 relative, 10 terrain, 0 AMSL)",
                    it.frame
                ),
            );
        };
        match frame {
            None => frame = Some(f),
            Some(g) if g != f => {
                return err(
                    &path,
                    format!(
                        "frame {} differs from the frame {} of the earlier items",
                        it.frame,
                        g.mav_frame()
                    ),
                )
            }
            _ => {}
        }
    }
    let frame = match (frame, declared_frame) {
        (Some(f), Some(d)) if f != d => {
            return err(
                "riskroute.frame",
                format!("\"{}\" but the items use frame {}", d.name(), f.mav_frame()),
            )
        }
        (Some(f), _) => f,
        (None, Some(d)) => d,
        (None, None) => AltFrame::default(),
    };
    Ok(Mission {
        home,
        items,
        frame,
        ceiling_m,
        cruise_speed_mps: cruise,
        fence,
        rally,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::sample_mission;

    #[test]
    fn round_trip_is_exact() {
        let m = sample_mission();
        let text = to_plan_json(&m);
        let back = read_plan(&text).unwrap();
        assert!(back.same_as(&m), "{back:?}\n{m:?}");
        // And writing again gives the same bytes.
        assert_eq!(to_plan_json(&back), text);
    }

    #[test]
    fn schema_has_qgc_keys_sorted() {
        let m = sample_mission();
        let text = to_plan_json(&m);
        let v: Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        assert_eq!(
            keys,
            [
                "fileType",
                "geoFence",
                "groundStation",
                "mission",
                "rallyPoints",
                "riskroute",
                "version"
            ]
        );
        let mi = &v["mission"];
        assert_eq!(mi["version"], 2);
        assert_eq!(mi["firmwareType"], 3);
        assert_eq!(mi["vehicleType"], 2);
        assert_eq!(mi["globalPlanAltitudeMode"], 1);
        let it = &mi["items"][0];
        assert_eq!(it["type"], "SimpleItem");
        assert_eq!(it["doJumpId"], 1);
        assert_eq!(it["params"].as_array().unwrap().len(), 7);
        assert!(it["params"][3].is_null(), "NaN yaw is written as null");
        assert!(it["AMSLAltAboveTerrain"].is_null());
        assert_eq!(it["AltitudeMode"], 1);
        let speed = &mi["items"][1];
        assert!(
            speed.get("Altitude").is_none(),
            "no altitude keys on DO_CHANGE_SPEED"
        );
        assert_eq!(v["geoFence"]["version"], 2);
        assert_eq!(v["geoFence"]["circles"], json!([]));
        assert_eq!(v["geoFence"]["polygons"][0]["version"], 1);
        assert_eq!(v["rallyPoints"]["version"], 2);
        // Sorted keys inside items too.
        let ik: Vec<&String> = it.as_object().unwrap().keys().collect();
        let mut s = ik.clone();
        s.sort();
        assert_eq!(ik, s);
        assert!(text.contains("\n    \"fileType\""));
    }

    fn broken(edit: impl FnOnce(&mut Value)) -> PlanFileError {
        let mut v: Value = serde_json::from_str(&to_plan_json(&sample_mission())).unwrap();
        edit(&mut v);
        read_plan(&v.to_string()).unwrap_err()
    }

    #[test]
    fn strict_reader_names_the_json_path() {
        let e = broken(|v| {
            v["mission"]["items"][3]["params"]
                .as_array_mut()
                .unwrap()
                .pop();
        });
        assert_eq!(
            e.to_string(),
            "mission.items[3].params: expected 7 values, got 6"
        );
        let e = broken(|v| {
            v.as_object_mut().unwrap().remove("geoFence");
        });
        assert_eq!(e.to_string(), "geoFence: missing required key");
        let e = broken(|v| v["version"] = json!(2));
        assert_eq!(e.to_string(), "version: expected version 1, got 2");
        let e = broken(|v| v["mission"]["items"][0]["params"][0] = json!("x"));
        assert_eq!(
            e.to_string(),
            "mission.items[0].params[0]: expected a number or null, got a string"
        );
        let e = broken(|v| v["mission"]["items"][2]["frame"] = json!(0));
        assert!(
            e.to_string().starts_with("mission.items[2].AltitudeMode")
                || e.to_string().starts_with("mission.items[2].frame"),
            "{e}"
        );
        let e = broken(|v| v["mission"]["items"][2]["Altitude"] = json!(99.0));
        assert!(
            e.to_string()
                .starts_with("mission.items[2].Altitude: 99 disagrees"),
            "{e}"
        );
        let e = broken(|v| v["geoFence"]["polygons"][0]["polygon"] = json!([[1.0, 2.0]]));
        assert_eq!(
            e.to_string(),
            "geoFence.polygons[0].polygon: expected at least 3 vertices, got 1"
        );
        let e = broken(|v| v["fileType"] = json!("Mission"));
        assert!(
            e.to_string().starts_with("fileType: expected \"Plan\""),
            "{e}"
        );
        let e = broken(|v| v["mission"]["items"][0]["type"] = json!("ComplexItem"));
        assert!(
            e.to_string().contains("complex items are not supported"),
            "{e}"
        );
        assert!(matches!(read_plan("{"), Err(PlanFileError::Json(_))));
    }

    #[test]
    fn missing_riskroute_section_assumes_120() {
        let mut v: Value = serde_json::from_str(&to_plan_json(&sample_mission())).unwrap();
        v.as_object_mut().unwrap().remove("riskroute");
        let m = read_plan(&v.to_string()).unwrap();
        assert_eq!(m.ceiling_m, 120.0);
        assert_eq!(m.frame, AltFrame::Relative);
    }
}
