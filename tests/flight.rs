//! The flight-time estimate and the endurance refusal of `riskroute plan` (issue 11 points 4–5).

use crate::util::*;

/// A 30 km × 1 km corridor at 500 m cells (60 × 2 × 4 voxels), corner to corner: cheap to plan,
/// and a path of about 30 km, far beyond a Phantom 4's 28 minutes.
pub fn corridor_scenario(d: &Dir) -> String {
    let mut text = default_scenario();
    for (from, to) in [
        ("name = \"paper-6km\"", "name = \"corridor-30km\""),
        ("x_m = 6000.0", "x_m = 30000.0"),
        ("y_m = 6000.0", "y_m = 1000.0"),
        ("l_xy_m = 100.0", "l_xy_m = 500.0"),
        (
            "to = { voxel = [59, 59, 3] }",
            "to = { voxel = [59, 1, 3] }",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    path_str(&d.write("corridor.toml", &text)).to_string()
}

#[test]
fn default_plan_reports_the_flight_time_and_the_endurance_margin() {
    let d = Dir::new("flight-default");
    let out = d.join("out");
    let stdout = ok(&["plan", "--out", path_str(&out)]);
    let line = |key: &str| {
        stdout
            .lines()
            .find(|l| l.trim_start().starts_with(key))
            .unwrap_or_else(|| panic!("no {key:?} line in:\n{stdout}"))
            .to_string()
    };
    let ft = line("flight time (ArduPilot)");
    assert!(ft.contains("s at cruise speed alone"), "{ft}");
    let margin = line("endurance margin");
    assert!(
        margin.contains("s to spare; usable 1344 s = 1680 s less 20 % reserve"),
        "{margin}"
    );
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    let f = &path["flight_time"];
    assert_eq!(f["autopilot"], "ardupilot");
    let est = f["estimated_s"].as_f64().unwrap();
    let cruise = f["cruise_only_s"].as_f64().unwrap();
    // The old pure-cruise number is kept, and the estimate is longer: the takeoff climb (not
    // in the voxel path), acceleration, corners and the landing.
    assert_eq!(cruise, path["metrics"]["flight_time_s"].as_f64().unwrap());
    let takeoff = f["takeoff_s"].as_f64().unwrap();
    assert!(
        takeoff > 0.0 && est > cruise + takeoff,
        "{est} vs {cruise} + {takeoff}"
    );
    let items = f["items"].as_array().unwrap();
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("paper-6km.plan")).unwrap())
            .unwrap();
    // One time per positional item: every item but the DO_CHANGE_SPEED (178).
    let positional = plan["mission"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["command"] != 178)
        .count();
    assert_eq!(items.len(), positional);
    assert_eq!(items.last().unwrap()["reached_s"].as_f64().unwrap(), est);
    let e = &path["endurance"];
    assert_eq!(e["usable_s"], 1344.0);
    assert!((e["margin_s"].as_f64().unwrap() - (1344.0 - est)).abs() < 1e-9);
}

#[test]
fn beyond_endurance_is_refused_and_nothing_written() {
    // 30 km away: refused before the search, on the flight-time lower bound
    // (src/flight/bound.rs), which says that no path helps.
    let d = Dir::new("flight-corridor");
    let s = corridor_scenario(&d);
    let out = d.join("out");
    let err = fails(&["plan", "--scenario", &s, "--out", path_str(&out)], 4);
    assert!(!out.exists(), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for want in [
        "mission refused: the goal is out of reach: any flight from the start to it takes at least ",
        "(flown straight, before any path is searched), more than the usable endurance of 1344 s (22.4 min: 1680 s less the 20 % reserve) by at least ",
        "m closer at the 10 m/s cruise speed (ArduPilot model, DJI Phantom 4)",
        "--allow-beyond-endurance writes it anyway",
    ] {
        assert!(err.contains(want), "{want:?} missing from {err}");
    }
    // The numbers add up: bound − usable = excess, excess × 10 m/s = metres to save; and the
    // bound is at least the straight line at 10 m/s (29.5 km between the end columns' centres).
    let num_after = |key: &str| -> f64 {
        let i = err.find(key).unwrap() + key.len();
        err[i..].split_whitespace().next().unwrap().parse().unwrap()
    };
    let bound = num_after("takes at least ");
    let excess = num_after("reserve) by at least ");
    let closer = num_after("must be about ");
    assert!(bound > 2950.0, "{err}");
    assert!((bound - 1344.0 - excess).abs() <= 1.0, "{err}");
    assert!((excess * 10.0 - closer).abs() <= 10.0, "{err}");

    // With the flag it is written, and the summary says by how much it is beyond.
    let stdout = ok(&[
        "plan",
        "--scenario",
        &s,
        "--out",
        path_str(&out),
        "--allow-beyond-endurance",
    ]);
    assert!(
        stdout.contains("s BEYOND it (written with --allow-beyond-endurance)"),
        "{stdout}"
    );
    assert!(out.join("corridor-30km.plan").is_file());
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert!(path["endurance"]["margin_s"].as_f64().unwrap() < 0.0);
}

#[test]
fn a_longer_endurance_in_the_scenario_lets_it_fly() {
    let d = Dir::new("flight-endurance-key");
    let s = corridor_scenario(&d);
    let text = std::fs::read_to_string(&s).unwrap().replace(
        "profile = \"phantom4\"",
        "profile = \"phantom4\"\nendurance_s = 36000.0\nreserve = 0.0",
    );
    std::fs::write(&s, text).unwrap();
    let stdout = ok(&["plan", "--scenario", &s]);
    assert!(
        stdout.contains("s to spare; usable 36000 s = 36000 s less 0 % reserve"),
        "{stdout}"
    );
}

#[test]
fn px4_flight_time_model_from_the_scenario() {
    let d = Dir::new("flight-px4");
    let text = default_scenario().replace(
        "profile = \"phantom4\"",
        "profile = \"phantom4\"\nflight_time_autopilot = \"px4\"",
    );
    let s = d.write("px4.toml", &text);
    // Without DO_CHANGE_SPEED PX4 flies the mission at its 5 m/s MPC_XY_CRUISE: beyond the
    // Phantom's usable 1344 s.
    let err = fails(
        &["plan", "--scenario", path_str(&s), "--no-change-speed"],
        4,
    );
    assert!(err.contains("(PX4 model, DJI Phantom 4)"), "{err}");
    // With the default DO_CHANGE_SPEED to the 10 m/s cruise speed it fits.
    let stdout = ok(&["plan", "--scenario", path_str(&s)]);
    assert!(stdout.contains("flight time (PX4)"), "{stdout}");
    assert!(stdout.contains("s to spare"), "{stdout}");
}

#[test]
fn beyond_endurance_after_the_waypoints_is_refused_on_the_estimate() {
    // The default mission: lower bound 927 s, estimate 947 s (ArduPilot model). With 937.5 s
    // usable (1171.875 s less 20 %) the bound lets it through and the estimate refuses it.
    let d = Dir::new("flight-between");
    let text = default_scenario().replace(
        "profile = \"phantom4\"",
        "profile = \"phantom4\"\nendurance_s = 1171.875",
    );
    let s = d.write("between.toml", &text);
    let out = d.join("out");
    let err = fails(
        &["plan", "--scenario", path_str(&s), "--out", path_str(&out)],
        4,
    );
    assert!(!out.exists(), "{err}");
    for want in [
        "mission refused: estimated flight time 947 s (15.8 min) exceeds the usable endurance of 938 s (15.6 min: 1172 s less the 20 % reserve) by 9 s: the path must be about 95 m shorter",
        "m shorter at the 10 m/s cruise speed (ArduPilot model, DJI Phantom 4)",
    ] {
        assert!(err.contains(want), "{want:?} missing from {err}");
    }
    // 100 s less: the bound refuses it before the search.
    let text = text.replace("endurance_s = 1171.875", "endurance_s = 1046.875");
    let s = d.write("short.toml", &text);
    let err = fails(&["plan", "--scenario", path_str(&s)], 4);
    assert!(
        err.contains("the goal is out of reach: any flight from the start to it takes at least 927 s (15.4 min)"),
        "{err}"
    );
}
