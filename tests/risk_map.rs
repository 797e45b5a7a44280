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
    for f in [
        "risk.npy",
        "risk_fatality.npy",
        "risk_property.npy",
        "risk_noise.npy",
        "obstacles.npy",
        "risk.json",
    ] {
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
