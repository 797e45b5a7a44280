//! `riskroute risk-map` end to end.

use crate::util::*;

fn read_npy_header(bytes: &[u8]) -> String {
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    String::from_utf8_lossy(&bytes[10..10 + len]).into_owned()
}

#[test]
fn default_scenario_end_to_end() {
    let d = Dir::new("rm-default");
    let out = d.join("out");
    let stdout = ok(&["risk-map", "--out", path_str(&out)]);
    assert!(stdout.contains("60×60×4"), "{stdout}");
    for f in MAP_DATA_FILES {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let h = read_npy_header(&std::fs::read(out.join("risk.npy")).unwrap());
    assert!(
        h.contains("'descr': '<f8'") && h.contains("(4, 60, 60"),
        "{h}"
    );
    let h = read_npy_header(&std::fs::read(out.join("obstacles.npy")).unwrap());
    assert!(h.contains("'|u1'"), "{h}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("risk.json")).unwrap()).unwrap();
    assert_eq!(json["nx"], 60);
    assert_eq!(json["layer_altitudes_m"][0], 15.0);
    assert_eq!(json["weights"]["fatality"], 0.5);
}

#[test]
fn same_seed_same_bytes() {
    let d = Dir::new("rm-seed");
    ok(&["risk-map", "--out", path_str(&d.join("a"))]);
    ok(&["risk-map", "--out", path_str(&d.join("b"))]);
    for f in ["risk.npy", "obstacles.npy"] {
        assert_eq!(
            std::fs::read(d.join("a").join(f)).unwrap(),
            std::fs::read(d.join("b").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn bad_scenarios_fail_cleanly_without_output() {
    let d = Dir::new("rm-bad");
    let base = default_scenario();
    let cases: &[(&str, &str, &str)] = &[
        ("ceiling_m = 120.0", "ceiling_m = 150.0", "ceiling_m = 150"),
        ("x_m = 6000.0", "x_m = 6050.0", "whole multiple"),
        ("fatality = 0.5", "fatality = 0.7", "sum to 1"),
        ("sheltering = 0.5", "sheltering = 0.0", "sheltering"),
        (
            "traffic_density = 7120.0",
            "traffic_density = -3.0",
            "traffic_density",
        ),
        ("l_z_m = 30.0", "l_z_m = nan", "layer thickness"),
        ("l_xy_m = 100.0", "l_xy_m = 0.1", "MiB"),
        (
            "from = { voxel = [0, 0, 0] }",
            "from = { voxel = [0, 0, 9] }",
            "route.from",
        ),
        (
            "name = \"paper-6km\"",
            "name = \"paper-6km\"\nwhat = 3",
            "unknown field `what`",
        ),
        ("[grid]", "[grid", "t.toml"),
    ];
    for (i, (a, b, want)) in cases.iter().enumerate() {
        let text = base.replace(a, b);
        assert_ne!(text, base);
        let f = d.write("t.toml", &text);
        let out = d.join(&format!("out{i}"));
        let err = fails(
            &[
                "risk-map",
                "--scenario",
                path_str(&f),
                "--out",
                path_str(&out),
            ],
            2,
        );
        assert!(err.contains(want), "case {b:?}: {err}");
        assert!(!out.exists(), "case {b:?} left an output folder");
    }
    let err = fails(
        &[
            "risk-map",
            "--scenario",
            path_str(&d.join("missing.toml")),
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(err.contains("missing.toml"), "{err}");
}

/// Every voxel of every category of the map in `out`, recomputed from its `risk.json` and
/// `city.geojson` alone (SPEC §8), equals the written arrays.
fn recompute_from_sidecar(out: &std::path::Path) {
    use riskroute::airspace::Airspace;
    use riskroute::city::geojson_in::load_geojson;
    use riskroute::geo::GeoFrame;
    use riskroute::risk::build::build_risk_map;
    use riskroute::risk::sidecar::RiskSidecar;
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let sidecar = RiskSidecar::from_json(&read("risk.json")).unwrap();
    assert!(
        !sidecar.city.terrain,
        "terrain is not in risk.json + city.geojson"
    );
    let frame = GeoFrame::new(sidecar.origin());
    let parts = load_geojson(
        &read("city.geojson"),
        &frame,
        sidecar.default_building_height_m,
        "city.geojson",
    )
    .unwrap();
    let city = parts.into_city(sidecar.defaults.into(), None);
    assert_eq!(city.buildings.len(), sidecar.city.buildings);
    assert_eq!(city.districts.len(), sidecar.city.districts);
    let air = Airspace {
        grid: sidecar.grid(),
        frame,
        ceiling_m: sidecar.ceiling_m,
        terrain: None,
    };
    let map = build_risk_map(&air, &city, &sidecar.params());
    // city.geojson holds lon/lat: positions come back to well under 1 mm, not bit for bit, so
    // values agree to rounding, not exactly (measured: at most ~1e-10 relative, in the property
    // fit over the footprints, ~1e-12 in the gravity model's amenity distances; noise exact).
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    let m = sidecar.normalisation_maxima;
    for (a, b) in map.maxima.iter().zip([m.fatality, m.property, m.noise]) {
        assert!(
            close(*a, b),
            "normalisation maximum {a} recomputed, {b} in risk.json"
        );
    }
    let g = map.grid;
    for (file, values) in [
        ("risk.npy", &map.total),
        ("risk_fatality.npy", &map.fatality),
        ("risk_property.npy", &map.property),
        ("risk_noise.npy", &map.noise),
    ] {
        let f = std::fs::File::open(out.join(file)).unwrap();
        let (shape, saved) = riskroute::npy::read_cost_grid(f, u64::MAX).unwrap();
        assert_eq!(shape, [g.nz, g.ny, g.nx], "{file}");
        let mut worst = 0.0f64;
        for (idx, (a, b)) in saved.iter().zip(values.iter()).enumerate() {
            if a != b {
                worst = worst.max((a - b).abs() / a.abs().max(b.abs()));
            }
            assert!(
                close(*a, *b),
                "{file}: voxel {} is {a} in the file, {b} recomputed",
                g.voxel(idx)
            );
        }
        eprintln!("{file}: largest relative difference {worst:e}");
    }
    let obstacles = std::fs::read(out.join("obstacles.npy")).unwrap();
    let header = 10 + u16::from_le_bytes([obstacles[8], obstacles[9]]) as usize;
    let recomputed: Vec<u8> = map.obstacle.iter().map(|&o| o as u8).collect();
    assert_eq!(&obstacles[header..], &recomputed[..], "obstacles.npy");
}

/// SPEC §8 (revised): `risk.json` records the values used outside every district and the height
/// of untagged buildings, and with `city.geojson` they recompute the whole map: for a file-based
/// city (OSM + GeoJSON, `[city.defaults]`) and for the synthetic default.
#[test]
fn risk_json_and_city_geojson_recompute_the_map() {
    let d = Dir::new("rm-recompute");
    let sc = files_city_scenario(&d, "default_building_height_m = 12.5");
    let out = d.join("files");
    ok(&[
        "risk-map",
        "--scenario",
        path_str(&sc),
        "--out",
        path_str(&out),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("risk.json")).unwrap()).unwrap();
    assert_eq!(
        json["defaults"],
        serde_json::json!({"population_density": 8000.0, "traffic_density": 7000.0, "sheltering": 0.5})
    );
    assert_eq!(json["default_building_height_m"], 12.5);
    recompute_from_sidecar(&out);

    let out = d.join("synthetic");
    ok(&["risk-map", "--out", path_str(&out)]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("risk.json")).unwrap()).unwrap();
    // The generator's values outside its districts (missions/paper-6km.toml).
    assert_eq!(json["defaults"]["traffic_density"], 7120.0);
    assert_eq!(json["default_building_height_m"], 10.0);
    recompute_from_sidecar(&out);
}

/// `plan --cost-grid risk.npy` reads the `risk.json` beside it as its sidecar (cell sizes and
/// shape), and plans the same path as on the scenario.
#[test]
fn a_written_map_plans_as_a_cost_grid() {
    let d = Dir::new("rm-costgrid");
    let out = d.join("map");
    ok(&["risk-map", "--out", path_str(&out)]);
    let on_grid = d.join("grid");
    ok(&[
        "plan",
        "--cost-grid",
        path_str(&out.join("risk.npy")),
        "--out",
        path_str(&on_grid),
    ]);
    let on_scenario = d.join("scenario");
    ok(&["plan", "--out", path_str(&on_scenario)]);
    let path = |dir: &std::path::Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("path.json")).unwrap()).unwrap();
        (
            v["path"].clone(),
            v["cost"].clone(),
            v["metrics"]["distance_km"].clone(),
        )
    };
    assert_eq!(path(&on_grid), path(&on_scenario));
    // A sidecar whose shape disagrees with the array is refused.
    let text = std::fs::read_to_string(out.join("risk.json")).unwrap();
    std::fs::write(
        out.join("risk.json"),
        text.replace("\"nx\": 60", "\"nx\": 61"),
    )
    .unwrap();
    let err = fails(&["plan", "--cost-grid", path_str(&out.join("risk.npy"))], 2);
    assert!(
        err.contains("risk.json") && err.contains("disagrees"),
        "{err}"
    );
}

/// Regression (issue 12): a file city whose buildings all have the default height. σ_ln of
/// equal heights is 0, so the density is that of σ_min = 0.1 (SPEC §3, revised): at 35 m over
/// 30 m buildings it is f(35)/f(30) = (30/35)·exp(−ln²(35/30) / (2·0.1²)) = 0.2612… of the mode
/// cap at 5–25 m. Before, σ_ln of equal heights came out either ≈ 1e-6 through cancellation (a
/// 10⁴–10⁵ spike, as on real OSM data) or exactly 0, which fell back to the paper's μ = 3.0467,
/// σ = 0.5 (this city got that: caps at 5 and 15 m only, ratio 0.36).
#[test]
fn equal_heights_use_the_sigma_floor() {
    let d = Dir::new("rm-equal-heights");
    // Six untagged 20 m × 20 m buildings around the middle of a 600 m grid.
    let feats: Vec<String> = (0..6)
        .map(|k| {
            let (lon, lat) = (103.8024 + 0.0003 * k as f64, 1.2725);
            format!(
                r#"{{"type":"Feature","properties":{{"building":"yes"}},"geometry":{{"type":"Polygon","coordinates":[[[{lon},{lat}],[{},{lat}],[{},{}],[{lon},{}],[{lon},{lat}]]]}}}}"#,
                lon + 0.00018,
                lon + 0.00018,
                lat + 0.00018,
                lat + 0.00018
            )
        })
        .collect();
    d.write(
        "b.geojson",
        &format!(
            r#"{{"type":"FeatureCollection","features":[{}]}}"#,
            feats.join(",")
        ),
    );
    let sc = d.write(
        "eq.toml",
        r#"name = "equal-heights"
[grid]
origin = { lat = 1.27, lon = 103.8 }
x_m = 600.0
y_m = 600.0
l_xy_m = 100.0
l_z_m = 10.0
[route]
from = { voxel = [0, 0, 5] }
to = { voxel = [5, 5, 5] }
[city]
source = "files"
[city.defaults]
population_density = 1000.0
traffic_density = 0.0
[city.files]
geojson = ["b.geojson"]
default_building_height_m = 30.0
"#,
    );
    let out = d.join("out");
    ok(&[
        "risk-map",
        "--scenario",
        path_str(&sc),
        "--out",
        path_str(&out),
    ]);
    let b = std::fs::read(out.join("risk_property.npy")).unwrap();
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    let v: Vec<f64> = b[10 + len..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let nc = 36;
    let want = 30.0 / 35.0 * (-(35.0f64 / 30.0).ln().powi(2) / (2.0 * 0.01)).exp();
    let mut checked = 0;
    for col in 0..nc {
        let (cap, at35) = (v[col], v[3 * nc + col]);
        assert!(cap.is_finite() && cap < 10.0, "column {col}: {cap}");
        if cap > 0.0 {
            // Layers 0–2 (5, 15, 25 m) are at or below e^μ = 30 m: the mode cap, equal.
            assert_eq!((v[nc + col], v[2 * nc + col]), (cap, cap), "column {col}");
            assert!(
                (at35 / cap - want).abs() < 1e-9,
                "column {col}: {}",
                at35 / cap
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked} columns near the buildings");
}
