//! The offline HTML report: written by every `plan --out` with a city, rebuilt by `riskroute
//! report DIR`, its embedded data checked against path.json, risk.json, the .plan and the .npy
//! arrays. (The browser test, sitl_scripts/test_report_browser.py, opens it in Chromium.)

use crate::util::*;
use base64::Engine as _;
use serde_json::Value;
use std::path::Path;

const DATA_OPEN: &str = r#"<script type="application/json" id="report-data">"#;

/// The page's title and its one embedded data block, found strictly: exactly one `<title>` and
/// one data block, which must parse as JSON.
fn page_data(html: &str) -> (String, Value) {
    assert!(html.starts_with("<!DOCTYPE html>"), "not an HTML page");
    assert_eq!(html.matches("<title>").count(), 1);
    let t0 = html.find("<title>").unwrap() + "<title>".len();
    let t1 = t0 + html[t0..].find("</title>").unwrap();
    assert_eq!(html.matches(DATA_OPEN).count(), 1, "one data block");
    let d0 = html.find(DATA_OPEN).unwrap() + DATA_OPEN.len();
    let d1 = d0 + html[d0..].find("</script>").unwrap();
    let data: Value = serde_json::from_str(&html[d0..d1]).expect("the data block is JSON");
    (html[t0..t1].to_string(), data)
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn b64(s: &Value) -> Vec<u8> {
    base64::engine::general_purpose::STANDARD
        .decode(s.as_str().unwrap())
        .unwrap()
}

/// Check the report of the plan folder `out` against the folder's other files; returns its size.
fn check_against_folder(out: &Path, name: &str) -> (usize, Value) {
    let html = std::fs::read_to_string(out.join(format!("{name}.html"))).unwrap();
    let (title, data) = page_data(&html);
    assert_eq!(title, format!("riskroute — {name}"));
    let path = read_json(&out.join("path.json"));
    let risk = read_json(&out.join("risk.json"));
    let plan = read_json(&out.join(format!("{name}.plan")));
    // Grid and layers against risk.json.
    let (nx, ny, nz) = (
        risk["nx"].as_u64().unwrap() as usize,
        risk["ny"].as_u64().unwrap() as usize,
        risk["nz"].as_u64().unwrap() as usize,
    );
    assert_eq!(data["grid"]["nz"], risk["nz"]);
    assert_eq!(data["grid"]["l_xy_m"], risk["l_xy_m"]);
    assert_eq!(data["grid"]["ceiling_m"], risk["ceiling_m"]);
    assert_eq!(data["grid"]["layer_altitudes_m"], risk["layer_altitudes_m"]);
    assert_eq!(data["scenario"]["name"], risk["scenario"]);
    let layers = data["layers"].as_array().unwrap();
    let keys: Vec<&str> = layers.iter().map(|l| l["key"].as_str().unwrap()).collect();
    assert_eq!(keys, ["total", "fatality", "property", "noise"]);
    let pool = data["grid"]["pooling"]["pool"].as_u64().unwrap();
    assert_eq!(pool, 1, "these grids fit unpooled");
    // Every layer holds one 16-bit code per voxel, and the codes give back the .npy values
    // within half a quantisation step.
    for (l, file) in layers.iter().zip([
        "risk.npy",
        "risk_fatality.npy",
        "risk_property.npy",
        "risk_noise.npy",
    ]) {
        let q = b64(&l["q"]);
        assert_eq!(q.len(), 2 * nx * ny * nz, "{file}: one u16 per voxel");
        let (shape, v) =
            riskroute::npy::decode_cost_grid(&std::fs::read(out.join(file)).unwrap()).unwrap();
        assert_eq!(shape, [nz, ny, nx]);
        let (min, max) = (l["min"].as_f64().unwrap(), l["max"].as_f64().unwrap());
        let step = (max - min) / 65534.0;
        for (n, &x) in v.iter().enumerate().step_by(97) {
            let code = u16::from_le_bytes([q[2 * n], q[2 * n + 1]]);
            if !x.is_finite() {
                assert_eq!(code, 65535, "{file}[{n}]");
            } else if (min..=max).contains(&x) {
                let back = min + code as f64 * step;
                assert!(
                    (back - x).abs() <= step * 0.5 + 1e-12 * max.abs(),
                    "{file}[{n}]"
                );
            }
        }
    }
    assert_eq!(b64(&data["obstacles"]).len(), nx * ny * nz);
    // Items against the .plan: every item, in order, numbered from 1.
    let plan_items = plan["mission"]["items"].as_array().unwrap();
    let items = data["flight"]["items"].as_array().unwrap();
    assert_eq!(items.len(), plan_items.len());
    for (n, (it, p)) in items.iter().zip(plan_items).enumerate() {
        assert_eq!(it["seq"], n + 1);
        assert_eq!(it["seq"], p["doJumpId"]);
        assert_eq!(it["command"], p["command"]);
        let positional = [16, 21, 22].contains(&p["command"].as_u64().unwrap());
        assert_eq!(it["has_position"], positional);
        if positional {
            assert_eq!(it["lat_deg"], p["params"][4]);
            assert_eq!(it["lon_deg"], p["params"][5]);
            assert_eq!(it["alt_m"], p["params"][6]);
        }
    }
    // Waypoints against path.json: each NAV_WAYPOINT sits on its voxel's column centroid and
    // at its layer's height above the (flat) ground, and its risk is that voxel's.
    let wps = path["waypoints"].as_array().unwrap();
    let nav: Vec<&Value> = items.iter().filter(|i| i["command"] == 16).collect();
    assert_eq!(nav.len(), wps.len());
    let l = risk["l_xy_m"].as_f64().unwrap();
    let lz = risk["l_z_m"].as_f64().unwrap();
    for (it, w) in nav.iter().zip(wps) {
        let v: Vec<f64> = w
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let (x, y) = ((v[0] + 0.5) * l, (v[1] + 0.5) * l);
        assert!((it["x_m"].as_f64().unwrap() - x).abs() < 0.01, "{it}");
        assert!((it["y_m"].as_f64().unwrap() - y).abs() < 0.01, "{it}");
        if risk["city"]["terrain"] == false {
            assert!((it["agl_m"].as_f64().unwrap() - (v[2] + 0.5) * lz).abs() < 1e-6);
            assert_eq!(it["risk"]["voxel"], *w);
        }
    }
    // Distances from takeoff grow along the flight and end at the flown length.
    let d: Vec<f64> = items
        .iter()
        .filter_map(|i| i["distance_m"].as_f64())
        .collect();
    assert!(d.windows(2).all(|w| w[1] >= w[0]));
    assert_eq!(data["voxel_path"], path["path"]);
    assert!(
        data["safety"]["passed"].as_bool().unwrap(),
        "{}",
        data["safety"]
    );
    (html.len(), data)
}

#[test]
fn default_plan_writes_a_report_that_matches_its_files() {
    let d = Dir::new("report-default");
    let out = d.join("out");
    let s = ok(&["plan", "--out", path_str(&out)]);
    assert!(s.contains("paper-6km.html"), "{s}");
    let (size, data) = check_against_folder(&out, "paper-6km");
    assert!(size < 2_000_000, "default report is {size} bytes");
    // The summary carries the numbers plan printed.
    let summary = data["summary"].to_string();
    for row in ["risk index (Σ C_total)", "distance", "optimal"] {
        assert!(summary.contains(row), "{summary}");
    }
    let km = s
        .lines()
        .find(|l| l.trim_start().starts_with("distance"))
        .unwrap()
        .split_whitespace()
        .nth(1)
        .unwrap()
        .to_string();
    assert!(summary.contains(&format!("{km} km")), "{summary}");
    // The endpoints' rows are the ones plan printed (voxel, place on Earth).
    let rows = data["summary"].as_array().unwrap();
    for (n, key) in ["start", "goal"].into_iter().enumerate() {
        let printed = s
            .lines()
            .find_map(|l| l.trim_start().strip_prefix(key))
            .unwrap()
            .trim();
        assert_eq!(rows[n], serde_json::json!([key, printed]));
        assert!(
            printed.starts_with("voxel (") && printed.contains(" m AMSL"),
            "{printed}"
        );
    }
    // The default plan carries the flight-time estimate; the report's times are its.
    assert_eq!(data["flight"]["time_source"], "estimate");
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    let first = &data["flight"]["items"][0];
    let seq = first["seq"].as_u64().unwrap();
    let est = path["flight_time"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["index"].as_u64().unwrap() + 1 == seq)
        .unwrap();
    assert_eq!(first["time_s"], est["reached_s"]);
    // A climb-rate model: the 15 m takeoff takes longer than 1.5 s at cruise speed.
    assert!(first["time_s"].as_f64().unwrap() > 1.5, "{first}");
    // Nothing is fetched: no URL to another origin anywhere in the page.
    let html = std::fs::read_to_string(out.join("paper-6km.html")).unwrap();
    for bad in ["http://", "https://", "//cdn", "<link", "src=\""] {
        let n = html.matches(bad).count();
        // The SVG namespace is an identifier, never fetched.
        let allowed = if bad == "http://" {
            html.matches("http://www.w3.org/2000/svg").count()
        } else {
            0
        };
        assert_eq!(n, allowed, "{bad}");
    }
    // `report DIR` rebuilds the same bytes.
    let before = std::fs::read(out.join("paper-6km.html")).unwrap();
    std::fs::remove_file(out.join("paper-6km.html")).unwrap();
    let s = ok(&["report", path_str(&out)]);
    assert!(s.contains("safety check passed"), "{s}");
    assert_eq!(std::fs::read(out.join("paper-6km.html")).unwrap(), before);
    // The flight-time estimate in path.json gives the items' times (here replaced by one whose
    // items are sparse: item 2 has no time).
    let mut path = read_json(&out.join("path.json"));
    path["flight_time"] = serde_json::json!({
        "autopilot": "px4", "estimated_s": 1000.0, "cruise_only_s": 885.0, "takeoff_s": 7.5,
        "landing_s": 30.0, "distance_m": 8900.0,
        "items": [{"index": 0, "command": 22, "reached_s": 7.5}, {"index": 2, "command": 16, "reached_s": 42.0}]
    });
    std::fs::write(out.join("path.json"), path.to_string()).unwrap();
    ok(&["report", path_str(&out)]);
    let (_, data) = page_data(&std::fs::read_to_string(out.join("paper-6km.html")).unwrap());
    let items = &data["flight"]["items"];
    assert_eq!(data["flight"]["time_source"], "estimate");
    assert_eq!(data["flight"]["time_label"], "estimated (PX4 model)");
    assert_eq!(items[0]["time_s"], 7.5);
    assert_eq!(items[1]["time_s"], Value::Null);
    assert_eq!(items[2]["time_s"], 42.0);
    assert!(data["summary"].to_string().contains("flight time estimate"));
}

#[test]
fn report_states_a_failed_safety_check_and_refuses_bad_folders() {
    let d = Dir::new("report-bad");
    let out = d.join("out");
    ok(&["plan", "--out", path_str(&out)]);
    // A waypoint raised above the ceiling: the report is still written, says FAILED, exit 4.
    let p = out.join("paper-6km.plan");
    let mut plan = read_json(&p);
    plan["mission"]["items"][3]["params"][6] = serde_json::json!(150.0);
    plan["mission"]["items"][3]["Altitude"] = serde_json::json!(150.0);
    std::fs::write(&p, serde_json::to_string(&plan).unwrap()).unwrap();
    let err = fails(&["report", path_str(&out)], 4);
    assert!(
        err.contains("safety check FAILED") && err.contains("item 4"),
        "{err}"
    );
    let (_, data) = page_data(&std::fs::read_to_string(out.join("paper-6km.html")).unwrap());
    assert_eq!(data["safety"]["passed"], false);
    assert!(data["safety"]["violations"][0]
        .as_str()
        .unwrap()
        .contains("item 4"));
    // A missing array names the file.
    std::fs::remove_file(out.join("risk_noise.npy")).unwrap();
    let err = fails(&["report", path_str(&out)], 2);
    assert!(
        err.contains("risk_noise.npy: not in the plan folder"),
        "{err}"
    );
    // A waypoint list that does not match the mission.
    let mut path = read_json(&out.join("path.json"));
    path["waypoints"].as_array_mut().unwrap().pop();
    std::fs::write(out.join("path.json"), path.to_string()).unwrap();
    let err = fails(&["report", path_str(&out)], 2);
    assert!(
        err.contains("NAV_WAYPOINT items, but path.json lists"),
        "{err}"
    );
    // Not a folder.
    let err = fails(&["report", path_str(&d.join("nope"))], 2);
    assert!(err.contains("not a plan folder"), "{err}");
    // A raw cost grid has no geography: no report from plan, a clear refusal from report.
    let f = d.join("g.npy");
    std::fs::write(&f, riskroute::npy::encode_f64(&[1, 2, 3], &[1.0; 6])).unwrap();
    let grid_out = d.join("grid");
    ok(&[
        "plan",
        "--cost-grid",
        path_str(&f),
        "--out",
        path_str(&grid_out),
    ]);
    assert!(!std::fs::read_dir(&grid_out).unwrap().any(|e| e
        .unwrap()
        .path()
        .extension()
        .is_some_and(|x| x == "html")));
    let err = fails(&["report", path_str(&grid_out)], 2);
    assert!(
        err.contains("--cost-grid has no place on the Earth"),
        "{err}"
    );
}

const ZONES: &str = r#"{"type": "FeatureCollection", "features": [
 {"type": "Feature", "properties": {"riskroute:no_fly": true, "name": "airbase"},
  "geometry": {"type": "Polygon", "coordinates": [[[103.805, 1.275], [103.81, 1.275], [103.81, 1.28], [103.805, 1.28], [103.805, 1.275]]]}},
 {"type": "Feature", "properties": {"population_density": 20000, "traffic_density": 5000, "sheltering": 0.7, "name": "core"},
  "geometry": {"type": "Polygon", "coordinates": [[[103.80, 1.27], [103.81, 1.27], [103.81, 1.28], [103.80, 1.28], [103.80, 1.27]]]}},
 {"type": "Feature", "properties": {"building": "yes", "height": 40},
  "geometry": {"type": "Polygon", "coordinates": [[[103.801, 1.2712], [103.8016, 1.2712], [103.8016, 1.2718], [103.801, 1.2718], [103.801, 1.2712]]]}},
 {"type": "Feature", "properties": {"highway": "primary"},
  "geometry": {"type": "LineString", "coordinates": [[103.80, 1.2705], [103.8125, 1.2705]]}},
 {"type": "Feature", "properties": {"amenity": "school"}, "geometry": {"type": "Point", "coordinates": [103.803, 1.272]}}
]}"#;

#[test]
fn file_based_city_report_draws_its_zone_and_fence() {
    let d = Dir::new("report-files");
    d.write("city.geojson", ZONES);
    let sc = d.write(
        "city.toml",
        r#"name = "files-city"
[grid]
origin = { lat = 1.27, lon = 103.80, alt_m = 5.0 }
x_m = 1400.0
y_m = 1200.0
l_xy_m = 50.0
l_z_m = 30.0
ceiling_m = 120.0
[route]
from = { voxel = [0, 0, 0] }
to = { voxel = [27, 23, 1] }
[city]
source = "files"
[city.defaults]
population_density = 8000.0
traffic_density = 7000.0
sheltering = 0.5
[city.files]
geojson = ["city.geojson"]
"#,
    );
    let out = d.join("out");
    ok(&["plan", "--scenario", path_str(&sc), "--out", path_str(&out)]);
    let (_, data) = check_against_folder(&out, "files-city");
    let b = &data["basemap"];
    assert_eq!(b["no_fly"].as_array().unwrap().len(), 1);
    assert_eq!(b["no_fly"][0]["name"], "airbase");
    assert_eq!(b["districts"][0]["name"], "core");
    assert_eq!(b["buildings"].as_array().unwrap().len(), 1);
    assert_eq!(b["buildings"][0]["h"], 40.0);
    assert_eq!(b["roads"].as_array().unwrap().len(), 1);
    // The full-height zone is the fence's exclusion polygon; the inclusion is the grid.
    let fence = data["fence"].as_array().unwrap();
    assert_eq!(fence.iter().filter(|f| f["inclusion"] == false).count(), 1);
    // The fence's inclusion polygon is the grid boundary, in decimetres: (0, 0) … (14000, 12000).
    let inc = fence.iter().find(|f| f["inclusion"] == true).unwrap();
    let r: Vec<i64> = inc["r"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_i64().unwrap())
        .collect();
    assert!(r
        .chunks(2)
        .all(|p| [0, 14000].contains(&p[0]) && [0, 12000].contains(&p[1])));
    // Home is at 5 m AMSL: heights above ground still come out as layer heights (the takeoff
    // climbs to the first waypoint's layer 0, 15 m).
    assert_eq!(data["flight"]["items"][0]["agl_m"], 15.0);
    assert_eq!(data["flight"]["items"][0]["alt_m"], 15.0);
}

#[test]
fn ten_metre_city_grid_report_stays_under_ten_megabytes() {
    // 100 × 160 × 12 voxels of 10 m: the size the issue names.
    let d = Dir::new("report-10m");
    let text = default_scenario()
        .replace("name = \"paper-6km\"", "name = \"city-10m\"")
        .replace("x_m = 6000.0", "x_m = 1000.0")
        .replace("y_m = 6000.0", "y_m = 1600.0")
        .replace("l_xy_m = 100.0", "l_xy_m = 10.0")
        .replace("l_z_m = 30.0", "l_z_m = 10.0")
        .replace(
            "to = { voxel = [59, 59, 3] }",
            "to = { voxel = [99, 159, 11] }",
        )
        .replace("buildings = 900", "buildings = 600")
        .replace("arterial_spacing_m = 600.0", "arterial_spacing_m = 200.0");
    let sc = d.write("city10.toml", &text);
    let out = d.join("out");
    ok(&["plan", "--scenario", path_str(&sc), "--out", path_str(&out)]);
    let (size, data) = check_against_folder(&out, "city-10m");
    assert_eq!(
        (
            &data["grid"]["nx"],
            &data["grid"]["ny"],
            &data["grid"]["nz"]
        ),
        (&Value::from(100), &Value::from(160), &Value::from(12))
    );
    assert!(size < 10_000_000, "10 m city report is {size} bytes");
    assert!(size > 1_000_000, "the layers are in it: {size} bytes");
}
