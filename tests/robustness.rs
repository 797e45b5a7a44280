//! Exit codes and messages audit (docs/EXIT_CODES.md): one test per row of the table — exit
//! code, a one-line message, its key words — and no output folder left behind on failure.

use crate::util::*;
use std::path::Path;

/// A small file-input scenario (1 km × 1 km, 100 m cells, 4 layers) over `city.geojson`.
fn files_scenario(d: &Dir, geojson: &str) -> String {
    d.write("city.geojson", geojson);
    let p = d.write(
        "s.toml",
        r#"name = "small"
[grid]
origin = { lat = 1.27, lon = 103.80 }
x_m = 1000.0
y_m = 1000.0
l_xy_m = 100.0
l_z_m = 30.0
[route]
from = { voxel = [0, 0, 0] }
to = { voxel = [9, 9, 3] }
[city]
source = "files"
[city.files]
geojson = ["city.geojson"]
[city.defaults]
population_density = 5000.0
traffic_density = 1000.0
sheltering = 0.5
"#,
    );
    path_str(&p).to_string()
}

/// A GeoJSON polygon feature from local-ish lon/lat offsets (degrees from the origin).
fn polygon(props: &str, lon0: f64, lat0: f64, lon1: f64, lat1: f64) -> String {
    let (a, b, c, e) = (103.80 + lon0, 1.27 + lat0, 103.80 + lon1, 1.27 + lat1);
    format!(
        r#"{{"type":"Feature","properties":{props},"geometry":{{"type":"Polygon","coordinates":[[[{a},{b}],[{c},{b}],[{c},{e}],[{a},{e}],[{a},{b}]]]}}}}"#
    )
}

fn collection(features: &[String]) -> String {
    format!(
        r#"{{"type":"FeatureCollection","features":[{}]}}"#,
        features.join(",")
    )
}

/// Run `plan --out` expecting failure `code`; the output folder must not exist afterwards and
/// nothing (no staging folder) may be left beside it.
fn plan_fails_cleanly(d: &Dir, args: &[&str], code: i32) -> String {
    let out = d.join("out");
    let mut a: Vec<&str> = vec!["plan"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--out", path_str(&out)]);
    let err = fails(&a, code);
    assert!(!out.exists(), "output folder left behind after: {err}");
    let leftovers: Vec<_> = std::fs::read_dir(&d.path)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial") || n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    err
}

fn has_all(err: &str, words: &[&str]) {
    assert!(err.starts_with("riskroute: error: "), "{err}");
    for w in words {
        assert!(err.contains(w), "{w:?} missing from: {err}");
    }
}

fn scenario_variant(d: &Dir, from: &str, to: &str) -> String {
    let text = default_scenario();
    assert!(text.contains(from), "{from}");
    let p = d.write("v.toml", &text.replace(from, to));
    path_str(&p).to_string()
}

#[test]
fn malformed_toml() {
    let d = Dir::new("rb-toml");
    let p = d.write("bad.toml", "name = \"x\"\n[grid\nx_m = 1\n");
    let err = plan_fails_cleanly(&d, &["--scenario", path_str(&p)], 2);
    has_all(&err, &["bad.toml", "at byte"]);
}

#[test]
fn unknown_key() {
    let d = Dir::new("rb-key");
    let p = scenario_variant(&d, "seed = 42", "seed = 42\nbogus = 1");
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["v.toml", "unknown field `bogus`"]);
}

#[test]
fn ceiling_above_120() {
    let d = Dir::new("rb-ceiling");
    let p = scenario_variant(&d, "ceiling_m = 120.0", "ceiling_m = 150.0");
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["grid.ceiling_m = 150", "120"]);
}

#[test]
fn nan_value() {
    let d = Dir::new("rb-nan");
    let p = scenario_variant(&d, "l_xy_m = 100.0", "l_xy_m = nan");
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["[grid]", "cell size", "NaN"]);
}

#[test]
fn extent_not_a_multiple() {
    let d = Dir::new("rb-multiple");
    let p = scenario_variant(&d, "x_m = 6000.0", "x_m = 6050.0");
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["6050", "not a whole multiple", "100"]);
}

#[test]
fn weights_not_summing_to_one() {
    let d = Dir::new("rb-weights");
    let p = scenario_variant(&d, "fatality = 0.5", "fatality = 0.6");
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["risk.weights", "must sum to 1"]);
}

#[test]
fn grid_over_the_memory_budget() {
    let d = Dir::new("rb-budget");
    // From the scenario's [limits]...
    let text = default_scenario().replace("l_xy_m = 100.0", "l_xy_m = 1.0")
        + "\n[limits]\nmemory_budget_mib = 1024\n";
    let p = d.write("big.toml", &text);
    let err = plan_fails_cleanly(&d, &["--scenario", path_str(&p)], 2);
    has_all(
        &err,
        &["6000×6000×4", "bytes", "MiB", "memory budget of 1024 MiB"],
    );
    // ... and from the flag, which replaces it (both ways).
    let err = fails(
        &[
            "risk-map",
            "--memory-budget-mib",
            "0",
            "--out",
            path_str(&d.join("rm")),
        ],
        2,
    );
    has_all(&err, &["60×60×4", "921600 bytes", "budget of 0 MiB"]);
    assert!(!d.join("rm").exists());
    let err = fails(
        &[
            "plan",
            "--scenario",
            path_str(&p),
            "--memory-budget-mib",
            "10",
        ],
        2,
    );
    has_all(&err, &["budget of 10 MiB"]);
}

#[test]
fn cost_grid_header_over_the_budget_is_refused_before_reading() {
    let d = Dir::new("rb-npy");
    // A header claiming 10^15 voxels, followed by no data at all.
    let mut h =
        "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000, 100000), }".to_string();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(h.len() as u16).to_le_bytes());
    bytes.extend_from_slice(h.as_bytes());
    let f = d.join("huge.npy");
    std::fs::write(&f, &bytes).unwrap();
    let err = plan_fails_cleanly(&d, &["--cost-grid", path_str(&f)], 2);
    has_all(
        &err,
        &["huge.npy", "100000×100000×100000", "bytes", "memory budget"],
    );
    // Truncated data within the budget: a clean format error.
    let f = d.join("short.npy");
    let mut b = riskroute::npy::encode_f64(&[1, 2, 2], &[1.0; 4]);
    b.truncate(b.len() - 8);
    std::fs::write(&f, &b).unwrap();
    let err = plan_fails_cleanly(&d, &["--cost-grid", path_str(&f)], 2);
    has_all(&err, &["short.npy", "not a valid .npy"]);
}

#[test]
fn missing_file() {
    let d = Dir::new("rb-missing");
    let err = plan_fails_cleanly(&d, &["--scenario", path_str(&d.join("nope.toml"))], 2);
    has_all(&err, &["nope.toml", "cannot read"]);
    let err = fails(&["check", path_str(&d.join("nope.plan"))], 2);
    has_all(&err, &["nope.plan", "cannot read"]);
    // A city file the scenario names.
    let s = files_scenario(&d, "{}");
    std::fs::remove_file(d.join("city.geojson")).unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(&err, &["city.geojson", "cannot read"]);
}

#[test]
fn malformed_geojson() {
    let d = Dir::new("rb-geojson");
    let s = files_scenario(&d, r#"{"type": "FeatureCollection", "features": [ }"#);
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(&err, &["city.geojson", "malformed JSON at line 1"]);
    // A feature that is valid JSON but not a valid city feature names the feature.
    let s = files_scenario(
        &d,
        &collection(&[polygon(
            r#"{"building": "yes", "height": -3}"#,
            0.001,
            0.001,
            0.002,
            0.002,
        )]),
    );
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(
        &err,
        &["city.geojson", "feature 0", "height -3 is negative"],
    );
}

#[test]
fn oversized_inputs_are_refused_from_their_size() {
    let d = Dir::new("rb-size");
    // Sparse files: refused from the size alone, nothing is read.
    let s = files_scenario(&d, "");
    let f = std::fs::File::create(d.join("city.geojson")).unwrap();
    f.set_len(2 * 1024 * 1024 * 1024 + 1).unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(
        &err,
        &[
            "city.geojson",
            "2147483649 bytes",
            "over the 2 GiB limit",
            "GeoJSON",
        ],
    );
    let big = d.join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(17 * 1024 * 1024)
        .unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", path_str(&big)], 2);
    has_all(&err, &["big.toml", "over the 16 MiB limit", "scenario"]);
    // The mission files `upload` reads (before any connection is made: port 9 is discard).
    for (flag, name, what) in [
        ("--plan", "big.plan", ".plan"),
        ("--mission-json", "big.json", "mission JSON"),
    ] {
        let f = d.join(name);
        std::fs::File::create(&f)
            .unwrap()
            .set_len(256 * 1024 * 1024 + 1)
            .unwrap();
        let err = fails(
            &[
                "upload",
                flag,
                path_str(&f),
                "--connect",
                "udpout:127.0.0.1:9",
            ],
            2,
        );
        has_all(
            &err,
            &[name, "268435457 bytes", "over the 256 MiB limit", what],
        );
    }
}

#[test]
fn malformed_pbf() {
    let d = Dir::new("rb-pbf");
    let s = files_scenario(&d, &collection(&[]));
    let text = std::fs::read_to_string(&s).unwrap().replace(
        "geojson = [\"city.geojson\"]",
        "geojson = [\"city.geojson\"]\nosm_pbf = \"bad.osm.pbf\"",
    );
    std::fs::write(&s, text).unwrap();
    std::fs::write(
        d.join("bad.osm.pbf"),
        b"\x00\x00\x00\x0dthis is not a pbf file at all",
    )
    .unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(&err, &["bad.osm.pbf", "malformed PBF"]);
    // A file that makes the osmpbf decoder panic (fuzz finding): still one line, exit 2.
    let crash =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz-unknown-member-type.osm.pbf");
    std::fs::copy(crash, d.join("bad.osm.pbf")).unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(&err, &["bad.osm.pbf", "malformed PBF: the decoder failed"]);
}

#[test]
fn start_in_a_building() {
    let d = Dir::new("rb-start");
    // A 200 m tall building over the start column (0, 0).
    let s = files_scenario(
        &d,
        &collection(&[polygon(
            r#"{"building": "yes", "height": 200}"#,
            0.0001,
            0.0001,
            0.0008,
            0.0008,
        )]),
    );
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 3);
    has_all(
        &err,
        &[
            "start voxel (0, 0, 0) at lat 1.27",
            "is an obstacle: a building",
            "nearest free column: 1.27",
        ],
    );
}

#[test]
fn unreachable_goal() {
    let d = Dir::new("rb-unreachable");
    // A full-height no-fly wall from south to north between x ≈ 400 m and 500 m.
    let s = files_scenario(
        &d,
        &collection(&[polygon(
            r#"{"riskroute:no_fly": true, "name": "wall"}"#,
            0.0037,
            -0.001,
            0.0044,
            0.01,
        )]),
    );
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 3);
    has_all(
        &err,
        &[
            "no obstacle-free path from (0, 0, 0) to (9, 9, 3)",
            "reachable",
        ],
    );
}

#[test]
fn bad_flag_values() {
    let d = Dir::new("rb-flags");
    let err = plan_fails_cleanly(&d, &["--from", "1,x,0"], 2);
    has_all(&err, &["--from", "three integers I,J,K", "LAT,LON"]);
    let err = plan_fails_cleanly(&d, &["--to", "60,0,0"], 2);
    has_all(&err, &["--to (60, 0, 0) is outside the grid"]);
    let err = plan_fails_cleanly(&d, &["--acceptance-radius=0"], 2);
    has_all(&err, &["--acceptance-radius 0", "positive"]);
    // clap's own usage errors: exit 2, one line.
    let err = fails(&["plan", "--no-such-flag"], 2);
    has_all(&err, &["--no-such-flag"]);
    let err = fails(&["plan", "--planner", "bogus"], 2);
    has_all(&err, &["bogus", "--planner"]);
}

#[test]
fn output_folder_that_is_a_file() {
    let d = Dir::new("rb-out");
    let f = d.write("taken", "x");
    let err = fails(&["plan", "--out", path_str(&f)], 2);
    has_all(&err, &["taken", "not a folder"]);
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "x");
}

fn write_plan(d: &Dir, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/good.plan");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(good).unwrap()).unwrap();
    edit(&mut v);
    path_str(&d.write(name, &v.to_string())).to_string()
}

#[test]
fn broken_plan_on_check() {
    let d = Dir::new("rb-check-broken");
    let p = write_plan(&d, "broken.plan", |v| {
        v["mission"]["items"][3]["params"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    let err = fails(&["check", &p], 2);
    has_all(
        &err,
        &[
            "broken.plan",
            "mission.items[3].params: expected 7 values, got 6",
        ],
    );
    let p = d.write("notjson.plan", "{\"fileType\": ");
    let err = fails(&["check", path_str(&p)], 2);
    has_all(&err, &["notjson.plan", "not valid JSON"]);
}

#[test]
fn ceiling_violation_on_check() {
    let d = Dir::new("rb-check-ceiling");
    let p = write_plan(&d, "high.plan", |v| {
        let it = &mut v["mission"]["items"][4];
        it["params"][6] = serde_json::json!(131.0);
        it["Altitude"] = serde_json::json!(131.0);
    });
    let err = fails(&["check", &p], 4);
    has_all(
        &err,
        &[
            "high.plan",
            "item 5 (NAV_WAYPOINT)",
            "131.0 m",
            "exceeds the 120 m ceiling by 11.0 m",
        ],
    );
    // Several violations still make one line.
    let p = write_plan(&d, "worse.plan", |v| {
        for n in [3, 4] {
            let it = &mut v["mission"]["items"][n];
            it["params"][6] = serde_json::json!(150.0);
            it["Altitude"] = serde_json::json!(150.0);
        }
        v["mission"]["items"][4]["params"][4] = serde_json::json!(10.0);
    });
    let err = fails(&["check", &p], 4);
    has_all(&err, &["item 4", "item 5", "outside inclusion fence", "; "]);
}

#[test]
fn safety_refusal_at_plan_time() {
    let d = Dir::new("rb-safety");
    // Flat terrain with a 40 m pit in a corner of the goal column (9, 9): the goal voxel's
    // centroid is 105 m above the column's centroid ground but 145 m above its lowest ground.
    let n = 48;
    let mut asc = format!(
        "ncols {n}\nnrows {n}\nxllcorner 103.7995\nyllcorner 1.2695\ncellsize 0.00025\nNODATA_value -9999\n"
    );
    for r in 0..n {
        let lat = 1.2695 + n as f64 * 0.00025 - (r as f64 + 0.5) * 0.00025;
        let row: Vec<&str> = (0..n)
            .map(|c| {
                let lon = 103.7995 + (c as f64 + 0.5) * 0.00025;
                if (lat - 1.2789).abs() < 0.00015 && (lon - 103.80885).abs() < 0.00015 {
                    "-40"
                } else {
                    "0"
                }
            })
            .collect();
        asc += &row.join(" ");
        asc.push('\n');
    }
    d.write("pit.asc", &asc);
    let s = files_scenario(&d, &collection(&[]));
    let text = std::fs::read_to_string(&s).unwrap().replace(
        "geojson = [\"city.geojson\"]",
        "geojson = [\"city.geojson\"]\nterrain = \"pit.asc\"",
    );
    std::fs::write(&s, text).unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 4);
    has_all(
        &err,
        &[
            // Item 6: NAV_TAKEOFF, DO_CHANGE_SPEED, then the waypoints.
            "mission refused: item 6 (NAV_WAYPOINT)",
            "145.0 m above",
            "exceeds the 120 m ceiling by 25.0 m",
            "; item",
        ],
    );
}

/// `--moves eq21` plans diagonals past obstacle corners; the checker refuses such legs (closed
/// boxes) and says how to plan instead.
#[test]
fn corner_cutting_refused_at_plan_time() {
    let d = Dir::new("rb-eq21");
    let err = plan_fails_cleanly(&d, &["--moves", "eq21"], 4);
    has_all(
        &err,
        &[
            "mission refused: item 4 (NAV_WAYPOINT): the leg to this item touches obstacle voxel(s) (2, 1, 1) (edges and corners count: zero clearance)",
            "plan with --moves safe",
        ],
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// A mission with more items than `--max-items` is refused (exit 4) with the count and advice,
/// and nothing is written; within the limit it plans.
#[test]
fn too_many_items_at_plan_time() {
    let d = Dir::new("rb-items");
    let err = plan_fails_cleanly(&d, &["--simplify", "collinear", "--max-items", "20"], 4);
    has_all(
        &err,
        &[
            "mission refused: 42 items (39 waypoints, 39 before simplification) are more than the 20 a vehicle holds (--max-items 20;",
            "--max-risk-increase",
            "split the route",
        ],
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // The default simplification fits.
    ok(&["plan", "--max-items", "20"]);
    // Fewer than takeoff + waypoint + end is a bad flag value.
    let err = fails(&["plan", "--max-items", "2"], 2);
    assert!(
        err.contains("--max-items 2") && err.contains("at least 3"),
        "{err}"
    );
    let err = fails(&["plan", "--max-risk-increase=-5"], 2);
    assert!(err.contains("--max-risk-increase -5"), "{err}");
    let err = fails(&["plan", "--risk-tolerance", "NaN"], 2);
    assert!(err.contains("--risk-tolerance NaN"), "{err}");
}

#[test]
fn goal_in_a_building() {
    let d = Dir::new("rb-goal");
    // A 200 m tall building over the goal column (9, 9).
    let s = files_scenario(
        &d,
        &collection(&[polygon(
            r#"{"building": "yes", "height": 200}"#,
            0.0082,
            0.0082,
            0.0089,
            0.0089,
        )]),
    );
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 3);
    has_all(
        &err,
        &[
            "goal voxel (9, 9, 3) at lat 1.27",
            "is an obstacle",
            "m away (--snap-m ",
        ],
    );
    // Ending with RTL there is no landing: the planner refuses the goal voxel itself.
    let err = plan_fails_cleanly(&d, &["--scenario", &s, "--end", "rtl"], 3);
    has_all(
        &err,
        &[
            "goal voxel (9, 9, 3) is an obstacle",
            "(goal (9, 9, 3) at lat 1.27",
        ],
    );
}

#[test]
fn value_out_of_range_endpoint_outside_and_not_utf8() {
    let d = Dir::new("rb-range");
    let p = scenario_variant(&d, "sheltering = 0.5", "sheltering = 1.5");
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["city.synthetic.sheltering = 1.5", "(0, 1]"]);
    let p = scenario_variant(
        &d,
        "to = { voxel = [59, 59, 3] }",
        "to = { voxel = [60, 59, 3] }",
    );
    let err = plan_fails_cleanly(&d, &["--scenario", &p], 2);
    has_all(&err, &["route.to: voxel (60, 59, 3) is outside the grid"]);
    let p = d.join("bin.toml");
    std::fs::write(&p, b"\x00\xff").unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", path_str(&p)], 2);
    has_all(&err, &["bin.toml", "not valid UTF-8"]);
}

#[test]
fn bad_cost_grids() {
    let d = Dir::new("rb-npy-bad");
    let f = d.join("neg.npy");
    std::fs::write(
        &f,
        riskroute::npy::encode_f64(&[1, 2, 2], &[1.0, -1.0, 1.0, 1.0]),
    )
    .unwrap();
    let err = plan_fails_cleanly(&d, &["--cost-grid", path_str(&f)], 2);
    has_all(&err, &["neg.npy", "voxel (1, 0, 0) has negative cost -1"]);
    let f = d.join("two.npy");
    std::fs::write(&f, riskroute::npy::encode_f64(&[2, 2], &[1.0; 4])).unwrap();
    let err = plan_fails_cleanly(&d, &["--cost-grid", path_str(&f)], 2);
    has_all(&err, &["two.npy", "expected a 3-D array"]);
    let err = plan_fails_cleanly(&d, &["--cost-grid", path_str(&d.join("none.npy"))], 2);
    has_all(&err, &["none.npy", "cannot read"]);
}

#[test]
fn missing_pbf() {
    let d = Dir::new("rb-pbf-missing");
    let s = files_scenario(&d, &collection(&[]));
    let text = std::fs::read_to_string(&s).unwrap().replace(
        "geojson = [\"city.geojson\"]",
        "geojson = [\"city.geojson\"]\nosm_pbf = \"none.osm.pbf\"",
    );
    std::fs::write(&s, text).unwrap();
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 2);
    has_all(&err, &["none.osm.pbf", "cannot read"]);
}

#[test]
fn fence_violation_on_check() {
    let d = Dir::new("rb-check-fence");
    let p = write_plan(&d, "outside.plan", |v| {
        let lat = v["mission"]["items"][4]["params"][4].as_f64().unwrap();
        v["mission"]["items"][4]["params"][4] = serde_json::json!(lat + 0.01);
    });
    let err = fails(&["check", &p], 4);
    has_all(
        &err,
        &[
            "outside.plan",
            "item 5 (NAV_WAYPOINT)",
            "outside inclusion fence polygon 0",
        ],
    );
    let p = write_plan(&d, "nofence.plan", |v| {
        v["geoFence"]["polygons"]
            .as_array_mut()
            .unwrap()
            .retain(|p| p["inclusion"] == false);
    });
    let err = fails(&["check", &p], 4);
    has_all(&err, &["nofence.plan", "no inclusion fence"]);
}

#[test]
fn absurd_link_timeouts_and_retries_are_refused_before_connecting() {
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/good.plan");
    let plan = path_str(&good);
    // Port 9 (discard) on loopback: nothing is ever sent, the flags are refused first.
    for (flag, value, want) in [
        (
            "--timeout-ms",
            "18446744073709551615",
            "--timeout-ms 18446744073709551615 is out of range",
        ),
        (
            "--item-timeout-ms",
            "0",
            "--item-timeout-ms 0 is out of range",
        ),
        (
            "--heartbeat-timeout-ms",
            "3600001",
            "--heartbeat-timeout-ms 3600001 is out of range",
        ),
        (
            "--retries",
            "4000000000",
            "--retries 4000000000 is out of range",
        ),
    ] {
        let err = fails(
            &[
                "upload",
                "--plan",
                plan,
                "--connect",
                "udpout:127.0.0.1:9",
                flag,
                value,
            ],
            2,
        );
        has_all(&err, &[want]);
    }
}

/// A run killed while writing leaves its staging folder `.NAME.partial-PID`; the next run into the
/// same parent removes those whose process is gone, and only those (issue 13, debris).
#[cfg(target_os = "linux")]
#[test]
fn staging_folders_of_killed_runs_are_removed() {
    let d = Dir::new("rob-debris");
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    // This test's own process is alive for the whole run.
    let live = std::process::id();
    let stale = d.join(&format!(".out.partial-{dead}"));
    let running = d.join(&format!(".other.partial-{live}"));
    let unrelated = d.join(&format!("out.partial-{dead}"));
    for dir in [&stale, &running, &unrelated] {
        std::fs::create_dir(dir).unwrap();
        std::fs::write(dir.join("risk.npy"), vec![0u8; 4096]).unwrap();
    }
    ok(&["plan", "--out", path_str(&d.join("out"))]);
    assert!(
        !stale.exists(),
        "the dead run's staging folder is still there"
    );
    assert!(
        running.join("risk.npy").is_file(),
        "a live run's staging folder was touched"
    );
    assert!(
        unrelated.exists(),
        "a folder not named like ours was removed"
    );
    assert!(d.join("out").join("paper-6km.plan").is_file());
    // Into an existing folder: a dead run's temporary file goes too.
    let tmp = d.join("out").join(format!(".paper-6km.plan.tmp-{dead}"));
    std::fs::write(&tmp, "half a plan").unwrap();
    ok(&["plan", "--out", path_str(&d.join("out"))]);
    assert!(!tmp.exists());
}

#[test]
fn beyond_endurance_at_plan_time() {
    let d = Dir::new("rb-endurance");
    let s = crate::flight::corridor_scenario(&d);
    let err = plan_fails_cleanly(&d, &["--scenario", &s], 4);
    has_all(
        &err,
        &[
            "mission refused: the goal is out of reach: any flight from the start to it takes at least",
            "more than the usable endurance of 1344 s",
            "m closer at the 10 m/s cruise speed",
            "--allow-beyond-endurance",
        ],
    );
}

/// `upload --plan tests/data/good.plan` against the library's fake vehicle `v`; the one-line
/// error, after checking the exit code (warnings about fields the vehicle drops are allowed
/// before it).
fn upload_fails(v: &crate::fake_udp::UdpVehicle, extra: &[&str], code: i32) -> String {
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/good.plan");
    let mut args = vec!["upload", "--plan", path_str(&good), "--connect"];
    let addr = v.addr();
    args.push(&addr);
    args.extend_from_slice(&["--timeout-ms", "300", "--item-timeout-ms", "60"]);
    args.extend_from_slice(extra);
    let out = riskroute(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
    let errors: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.starts_with("warning: "))
        .collect();
    assert_eq!(errors.len(), 1, "expected a one-line error, got:\n{stderr}");
    errors[0].to_string()
}

#[test]
fn upload_read_back_failure_after_accepted() {
    use riskroute::link::fake::FakeConfig;
    let mut cfg = FakeConfig::new(riskroute::link::Autopilot::Px4);
    cfg.silent_after_accept = true;
    let v = crate::fake_udp::UdpVehicle::start(cfg);
    let err = upload_fails(&v, &[], 16);
    has_all(
        &err,
        &[
            "mission read-back failed",
            "on the vehicle, ACCEPTED, but unverified",
            "timeout: MISSION_COUNT after MISSION_REQUEST_LIST",
        ],
    );
}

#[test]
fn upload_probably_stored_not_verified() {
    use riskroute::link::fake::FakeConfig;
    let mut cfg = FakeConfig::new(riskroute::link::Autopilot::ArduPilot);
    cfg.lose_final_acks = 1;
    let v = crate::fake_udp::UdpVehicle::start(cfg);
    let err = upload_fails(&v, &["--no-verify"], 17);
    has_all(
        &err,
        &[
            "mission probably stored, not verified",
            "answered MAV_MISSION_ERROR instead of ACCEPTED",
            "riskroute download",
        ],
    );
}

#[test]
fn upload_timeout_when_the_vehicle_signs_and_we_do_not() {
    use riskroute::link::fake::FakeConfig;
    let mut cfg = FakeConfig::new(riskroute::link::Autopilot::ArduPilot);
    cfg.silent = true; // it drops our unsigned messages
    let v = crate::fake_udp::UdpVehicle::start_signing(cfg, Some([7; 32]));
    let err = upload_fails(&v, &["--retries", "1"], 11);
    has_all(
        &err,
        &[
            "timeout: first MISSION_REQUEST after MISSION_COUNT",
            "the vehicle signs its messages",
            "probably requires --signing-key",
        ],
    );
}

#[test]
fn upload_no_space_after_the_retry_window() {
    use riskroute::link::fake::FakeConfig;
    let mut cfg = FakeConfig::new(riskroute::link::Autopilot::ArduPilot);
    cfg.boot_no_space_until_ms = 600_000;
    let v = crate::fake_udp::UdpVehicle::start(cfg);
    let err = upload_fails(&v, &["--no-space-retry-ms", "500"], 12);
    has_all(
        &err,
        &[
            "vehicle refused mission: MAV_MISSION_NO_SPACE",
            "still after",
        ],
    );
}

#[test]
fn a_saved_map_with_a_changed_array_is_refused() {
    let d = Dir::new("fleet-map-changed");
    let m = d.join("M");
    ok(&["risk-map", "--out", path_str(&m)]);
    let p = m.join("risk_fatality.npy");
    let mut bytes = std::fs::read(&p).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0x10;
    std::fs::write(&p, &bytes).unwrap();
    let e = fails(&["plan", "--map", path_str(&m)], 2);
    assert!(e.contains("risk_fatality.npy: SHA-256 "), "{e}");
    assert!(
        e.contains("the file changed after the map was written"),
        "{e}"
    );
}

#[test]
fn a_saved_map_without_a_route_needs_from_and_to() {
    let d = Dir::new("fleet-map-noroute");
    let m = d.join("M");
    ok(&["risk-map", "--out", path_str(&m)]);
    let side = m.join("risk.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&side).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("route");
    std::fs::write(&side, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let e = fails(&["plan", "--map", path_str(&m), "--to", "59,59,3"], 2);
    assert!(
        e.contains("--from not given, and the map records no default route: give --from and --to"),
        "{e}"
    );
    let s = ok(&[
        "plan",
        "--map",
        path_str(&m),
        "--from",
        "0,0,0",
        "--to",
        "59,59,3",
    ]);
    assert!(s.contains("optimal"), "{s}");
}

#[test]
fn a_bad_requests_row_refuses_the_batch() {
    let d = Dir::new("rob-requests");
    let m = d.join("M");
    ok(&["risk-map", "--out", path_str(&m)]);
    let req = d.write(
        "flights.csv",
        "id,from_lat,from_lon,to_lat,to_lon\na,1.2704,103.8004,1.3238,103.8534\nb,1.2704,103.8004,1.32,x\n",
    );
    let out = d.join("O");
    let e = fails(
        &[
            "plan",
            "--map",
            path_str(&m),
            "--requests",
            path_str(&req),
            "--out",
            path_str(&out),
        ],
        2,
    );
    has_all(
        &e,
        &[
            "flights.csv: line 3:",
            "to_lon \"x\" is not a finite number",
        ],
    );
    assert!(
        !out.exists(),
        "nothing is written for a refused requests file"
    );
    let dup = d.write(
        "dup.csv",
        "id,from_lat,from_lon,to_lat,to_lon\na,1.2704,103.8004,1.3238,103.8534\na,1.2704,103.8004,1.32,103.85\n",
    );
    let e = fails(
        &[
            "plan",
            "--map",
            path_str(&m),
            "--requests",
            path_str(&dup),
            "--out",
            path_str(&out),
        ],
        2,
    );
    has_all(&e, &["dup.csv: line 3:", "id \"a\" is used on line 2 too"]);
}
