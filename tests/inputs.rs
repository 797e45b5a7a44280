//! File inputs end to end: OSM PBF, GeoJSON districts and no-fly zones, terrain rasters.

use crate::util::*;
use std::path::Path;

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
        .display()
        .to_string()
}

fn scenario(d: &Dir, extra_files: &str) -> std::path::PathBuf {
    files_city_scenario(d, extra_files)
}

#[test]
fn osm_and_geojson_city_plans_around_the_zone() {
    let d = Dir::new("inputs-files");
    let sc = scenario(&d, "");
    let out = d.join("out");
    ok(&["plan", "--scenario", path_str(&sc), "--out", path_str(&out)]);
    let city: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("city.geojson")).unwrap()).unwrap();
    let kinds: Vec<&str> = city["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["properties"]["kind"].as_str().unwrap())
        .collect();
    let count = |k: &str| kinds.iter().filter(|&&x| x == k).count();
    assert!(count("building") >= 5, "{kinds:?}");
    assert!(count("amenity") >= 4, "{kinds:?}");
    assert_eq!(count("no_fly"), 1);
    assert_eq!(count("district"), 1);
    assert!(count("road") >= 2);
    // The full-height zone is an exclusion polygon of the fence, and the checker passes.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("files-city.plan")).unwrap())
            .unwrap();
    let polys = plan["geoFence"]["polygons"].as_array().unwrap();
    assert_eq!(polys.iter().filter(|p| p["inclusion"] == false).count(), 1);
    ok(&["check", path_str(&out.join("files-city.plan"))]);
    // The home position carries the origin's ground altitude.
    assert_eq!(plan["mission"]["plannedHomePosition"][2], 5.0);
}

#[test]
fn terrain_raster_is_used() {
    let d = Dir::new("inputs-terrain");
    // 0.1° × 0.1° ESRI grid rising from 5 m (west) to 65 m (east).
    let mut asc = String::from(
        "ncols 11\nnrows 11\nxllcorner 103.79\nyllcorner 1.26\ncellsize 0.01\nNODATA_value -9999\n",
    );
    for _ in 0..11 {
        let row: Vec<String> = (0..11).map(|c| format!("{}", 5 + 6 * c)).collect();
        asc.push_str(&row.join(" "));
        asc.push('\n');
    }
    d.write("dem.asc", &asc);
    let sc = scenario(&d, "terrain = \"dem.asc\"");
    let out = d.join("out");
    ok(&[
        "plan",
        "--scenario",
        path_str(&sc),
        "--frame",
        "terrain",
        "--out",
        path_str(&out),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("risk.json")).unwrap()).unwrap();
    assert_eq!(json["city"]["terrain"], true);
    // Terrain frame: every positional altitude is a layer centroid height above ground.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("files-city.plan")).unwrap())
            .unwrap();
    for it in plan["mission"]["items"].as_array().unwrap() {
        if it["command"] == 16 {
            assert_eq!(it["frame"], 10);
            let alt = it["params"][6].as_f64().unwrap();
            assert!([15.0, 45.0, 75.0, 105.0].contains(&alt), "{alt}");
        }
    }
    // A raster that does not cover the grid is refused, naming the file.
    d.write(
        "small.asc",
        "ncols 2\nnrows 2\nxllcorner 103.80\nyllcorner 1.27\ncellsize 0.001\n1 2\n3 4\n",
    );
    let sc = scenario(&d, "terrain = \"small.asc\"");
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&d.join("o2")),
        ],
        2,
    );
    assert!(err.contains("small.asc"), "{err}");
}

#[test]
fn malformed_inputs_name_the_file() {
    let d = Dir::new("inputs-bad");
    let sc = scenario(&d, "");
    // Malformed GeoJSON.
    d.write(
        "zones.geojson",
        "{\"type\": \"FeatureCollection\", \"features\": [",
    );
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(err.contains("zones.geojson"), "{err}");
    // NaN coordinates are not JSON; a negative density is.
    d.write(
        "zones.geojson",
        &ZONES.replace(
            "\"population_density\": 20000",
            "\"population_density\": -5",
        ),
    );
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(
        err.contains("zones.geojson") && err.contains("population_density"),
        "{err}"
    );
    // Malformed PBF.
    let text = std::fs::read_to_string(&sc).unwrap().replace(
        &fixture("small.osm.pbf"),
        &d.join("bad.osm.pbf").display().to_string(),
    );
    d.write("bad.osm.pbf", "this is not a protobuf");
    let sc2 = d.write("bad.toml", &text);
    d.write("zones.geojson", ZONES);
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&sc2),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(err.contains("bad.osm.pbf"), "{err}");
    assert!(!d.join("o").exists());
}
