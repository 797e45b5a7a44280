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
