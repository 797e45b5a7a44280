//! `riskroute plan` and `riskroute check` end to end.

use crate::util::*;

#[test]
fn default_plan_writes_a_checked_mission() {
    let d = Dir::new("plan-default");
    let out = d.join("out");
    let stdout = ok(&["plan", "--out", path_str(&out)]);
    for want in [
        "risk index",
        "distance",
        "expected fatalities",
        "optimal",
        "yes",
    ] {
        assert!(stdout.contains(want), "{want} missing from:\n{stdout}");
    }
    for f in [
        "paper-6km.plan",
        "paper-6km.waypoints",
        "paper-6km.geojson",
        "path.json",
        "path_top.png",
        "path_profile.png",
        "risk.npy",
        "risk_layer0.png",
        "city.geojson",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("paper-6km.plan")).unwrap())
            .unwrap();
    assert_eq!(plan["fileType"], "Plan");
    assert_eq!(plan["mission"]["items"][0]["command"], 22, "takeoff first");
    let items = plan["mission"]["items"].as_array().unwrap();
    assert_eq!(items.last().unwrap()["command"], 21, "land last");
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(path["path"][0], serde_json::json!([0, 0, 0]));
    assert_eq!(
        path["path"].as_array().unwrap().last().unwrap(),
        &serde_json::json!([59, 59, 3])
    );
    assert_eq!(path["optimal"], true);
    let checked = ok(&["check", path_str(&out.join("paper-6km.plan"))]);
    assert!(checked.contains("OK"), "{checked}");
}

#[test]
fn astar_matches_dijkstra_cost() {
    let d = Dir::new("plan-astar");
    let cost = |planner: &str| -> f64 {
        let out = d.join(planner);
        ok(&["plan", "--planner", planner, "--out", path_str(&out)]);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
        v["cost"].as_f64().unwrap()
    };
    let (a, b) = (cost("dijkstra"), cost("astar"));
    assert!((a - b).abs() <= 1e-9 * a.abs(), "{a} vs {b}");
}

#[test]
fn distance_objective_tie_rules_bracket_the_risk() {
    let risk = |tie: &str| -> f64 {
        let s = ok(&["plan", "--objective", "distance", "--tie", tie]);
        let line = s.lines().find(|l| l.contains("risk index")).unwrap();
        line.split_whitespace().last().unwrap().parse().unwrap()
    };
    let (lo, hi) = (risk("least-risk"), risk("most-risk"));
    assert!(lo <= hi, "{lo} > {hi}");
    let risk_based = {
        let s = ok(&["plan"]);
        let line = s.lines().find(|l| l.contains("risk index")).unwrap();
        line.split_whitespace()
            .last()
            .unwrap()
            .parse::<f64>()
            .unwrap()
    };
    assert!(
        risk_based < lo,
        "risk-based {risk_based} not below distance-only {lo}"
    );
}

#[test]
fn blocked_and_bad_endpoints_fail_cleanly() {
    let d = Dir::new("plan-bad");
    // A voxel inside a building: find one from the obstacle mask of the default map.
    let rm = d.join("rm");
    ok(&["risk-map", "--out", path_str(&rm)]);
    let bytes = std::fs::read(rm.join("obstacles.npy")).unwrap();
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let data = &bytes[10 + header_len..];
    let idx = data.iter().position(|&b| b == 1).expect("some obstacle");
    let (i, j, k) = (idx % 60, (idx / 60) % 60, idx / 3600);
    let out = d.join("o");
    let err = fails(
        &[
            "plan",
            "--from",
            &format!("{i},{j},{k}"),
            "--out",
            path_str(&out),
        ],
        3,
    );
    assert!(
        err.contains("start voxel") && err.contains("obstacle") && err.contains("lat "),
        "{err}"
    );
    assert!(!out.exists());
    let err = fails(&["plan", "--to", "60,0,0"], 2);
    assert!(err.contains("outside the grid"), "{err}");
    let err = fails(&["plan", "--to", "1,2,x"], 2);
    assert!(err.contains("three integers"), "{err}");
    let err = fails(&["plan", "--risks", "fatality,weather"], 2);
    assert!(err.contains("weather"), "{err}");
    let err = fails(&["plan", "--distance-weight", "NaN"], 2);
    assert!(err.contains("distance-weight"), "{err}");
}

#[test]
fn unreachable_goal_reports_reachable_share() {
    let d = Dir::new("plan-walled");
    // A 5×5×1 cost grid with a full wall at i = 2.
    let (nx, ny, nz) = (5u64, 5u64, 1u64);
    let mut costs = vec![0.1f64; 25];
    for j in 0..5 {
        costs[j * 5 + 2] = f64::INFINITY;
    }
    let f = d.join("walled.npy");
    std::fs::write(&f, riskroute::npy::encode_f64(&[nz, ny, nx], &costs)).unwrap();
    let err = fails(&["plan", "--cost-grid", path_str(&f)], 3);
    assert!(
        err.contains("no obstacle-free path") && err.contains("reachable"),
        "{err}"
    );
}

#[test]
fn cost_grid_input_with_sidecar() {
    let d = Dir::new("plan-grid");
    let mut costs = vec![1.0f64; 4 * 6 * 8];
    costs[(6 + 3) * 8 + 4] = f64::NAN; // an obstacle
    let f = d.join("g.npy");
    std::fs::write(&f, riskroute::npy::encode_f64(&[1, 6, 8], &costs[..48])).unwrap();
    d.write("g.json", r#"{"l_xy_m": 10, "l_z_m": 5}"#);
    let out = d.join("o");
    let s = ok(&["plan", "--cost-grid", path_str(&f), "--out", path_str(&out)]);
    assert!(s.contains("optimal"), "{s}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(
        v["path"].as_array().unwrap().last().unwrap(),
        &serde_json::json!([7, 5, 0])
    );
    // Diagonal moves of 10 m cells: 5 diagonals + 2 straight = 5·√200 + 20 m.
    let km = v["metrics"]["distance_km"].as_f64().unwrap();
    assert!(
        (km * 1000.0 - (5.0 * 200f64.sqrt() + 20.0)).abs() < 1e-9,
        "{km}"
    );
    d.write("bad.npy", "garbage");
    let err = fails(&["plan", "--cost-grid", path_str(&d.join("bad.npy"))], 2);
    assert!(err.contains("bad.npy"), "{err}");
    let neg = d.join("neg.npy");
    std::fs::write(&neg, riskroute::npy::encode_f64(&[1, 1, 2], &[1.0, -1.0])).unwrap();
    let err = fails(&["plan", "--cost-grid", path_str(&neg)], 2);
    assert!(err.contains("negative"), "{err}");
}

#[test]
fn check_refuses_broken_plans() {
    let d = Dir::new("check-bad");
    let out = d.join("out");
    ok(&["plan", "--out", path_str(&out)]);
    let text = std::fs::read_to_string(out.join("paper-6km.plan")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["mission"]["items"][5]["params"][6] = serde_json::json!(131.0);
    v["mission"]["items"][5]["Altitude"] = serde_json::json!(131.0);
    let high = d.write("high.plan", &serde_json::to_string(&v).unwrap());
    let err = fails(&["check", path_str(&high)], 4);
    assert!(err.contains("item 6") && err.contains("ceiling"), "{err}");
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("geoFence");
    let nofence = d.write("nofence.plan", &serde_json::to_string(&v).unwrap());
    let err = fails(&["check", path_str(&nofence)], 2);
    assert!(err.contains("geoFence"), "{err}");
    let junk = d.write("junk.plan", "{not json");
    fails(&["check", path_str(&junk)], 2);
}

#[test]
fn help_lists_every_flag_with_units() {
    let h = ok(&["plan", "--help"]);
    for flag in [
        "--scenario",
        "--cost-grid",
        "--planner",
        "--objective",
        "--tie",
        "--distance-weight",
        "--risks",
        "--from",
        "--to",
        "--out",
        "--name",
        "--simplify",
        "--risk-tolerance",
        "--frame",
        "--acceptance-radius",
        "--end",
        "--change-speed",
        "--upload",
        "--from-layer",
        "--to-layer",
        "--snap-m",
        "--osm-pbf",
        "--cell-m",
        "--layer-m",
        "--margin-m",
        "--population-density",
        "--traffic-density",
        "--sheltering",
        "--building-height-m",
    ] {
        assert!(h.contains(flag), "plan --help lacks {flag}");
    }
    for unit in [
        "<PER_METRE>",
        "<METRES>",
        "m/s",
        "metres",
        "<PER_KM2>",
        "people per km²",
        "<I,J,K|LAT,LON>",
    ] {
        assert!(h.contains(unit), "plan --help lacks the unit {unit}");
    }
    let h = ok(&["--help"]);
    assert!(
        h.contains("Exit codes") && h.contains("safety refusal"),
        "{h}"
    );
    let h = ok(&["risk-map", "--help"]);
    assert!(h.contains("--scenario") && h.contains("--out"));
}

#[test]
fn stochastic_planners_are_seeded_legal_and_never_beat_dijkstra() {
    let d = Dir::new("plan-meta");
    let cost_of = |planner: &str, seed: &str, tag: &str| -> (f64, serde_json::Value) {
        let out = d.join(&format!("{planner}-{tag}"));
        ok(&[
            "plan",
            "--planner",
            planner,
            "--seed",
            seed,
            "--out",
            path_str(&out),
        ]);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
        (v["cost"].as_f64().unwrap(), v["path"].clone())
    };
    let (best, _) = cost_of("dijkstra", "1", "a");
    for planner in ["eda-fra", "aco"] {
        let (c1, p1) = cost_of(planner, "7", "a");
        let (c2, p2) = cost_of(planner, "7", "b");
        assert_eq!(p1, p2, "{planner}: same seed, different path");
        assert_eq!(c1, c2);
        assert!(
            c1 >= best - 1e-9 * best,
            "{planner} cost {c1} below the optimum {best}"
        );
        // The mission built from it passed the safety checker (plan writes nothing otherwise).
        let out = d.join(&format!("{planner}-a"));
        ok(&["check", path_str(&out.join("paper-6km.plan"))]);
    }
}

/// The golden fingerprint of the default plan's mission files and risk map, so that a refactoring
/// that changes a byte shows here. A deliberate change (a new default, a fixed bug) updates it
/// with one command, and the commit says why:
///
///     RISKROUTE_BLESS=1 cargo test --test integration golden
#[test]
fn default_plan_matches_its_golden_fingerprint() {
    use sha2::{Digest, Sha256};
    let golden = fixture("golden/default-plan.sha256");
    let d = Dir::new("plan-golden");
    let out = d.join("out");
    ok(&["plan", "--out", path_str(&out)]);
    let mut now = String::new();
    for f in [
        "paper-6km.plan",
        "paper-6km.waypoints",
        "paper-6km.geojson",
        "risk.npy",
    ] {
        let hash = Sha256::digest(std::fs::read(out.join(f)).unwrap());
        let hex: String = hash.iter().map(|b| format!("{b:02x}")).collect();
        now.push_str(&format!("{hex}  {f}\n"));
    }
    if std::env::var_os("RISKROUTE_BLESS").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, &now).unwrap();
    }
    let want = std::fs::read_to_string(&golden).unwrap_or_default();
    assert_eq!(
        now, want,
        "the default plan's files changed; if that is deliberate, run \
         RISKROUTE_BLESS=1 cargo test --test integration golden and say why in the commit"
    );
}

/// The README's example output is what `plan --out out/` prints today (the planning time
/// masked; the README shortens the list of files with "…").
#[test]
fn readme_example_output_is_what_plan_prints() {
    let readme =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
            .unwrap();
    let section = readme
        .split("### Output of `riskroute plan --out out/`")
        .nth(1)
        .expect("the README has its Output of riskroute plan section");
    let block = section
        .split("```")
        .nth(1)
        .expect("a code block")
        .trim_start_matches('\n');
    let d = Dir::new("plan-readme");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_riskroute"))
        .args(["plan", "--out", "out/"])
        .current_dir(&d.path)
        .output()
        .unwrap();
    assert!(run.status.success());
    let printed = String::from_utf8(run.stdout).unwrap();
    let mask = |l: &str| {
        if l.trim_start().starts_with("planning time") {
            "  planning time <masked>".to_string()
        } else {
            l.to_string()
        }
    };
    let want: Vec<String> = block.lines().map(mask).collect();
    let got: Vec<String> = printed.lines().map(mask).collect();
    assert_eq!(
        want.len(),
        got.len(),
        "README:\n{block}\nprinted:\n{printed}"
    );
    for (w, g) in want.iter().zip(&got) {
        match w.strip_suffix('…') {
            Some(prefix) => assert!(g.starts_with(prefix), "README: {w}\nprinted: {g}"),
            None => assert_eq!(w, g, "README:\n{block}\nprinted:\n{printed}"),
        }
    }
}
