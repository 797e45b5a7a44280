//! `riskroute experiment` end to end, on a small variant of the paper scenario (2 km × 2 km,
//! 20×20×4 voxels) with small planner budgets, so the whole run stays fast in debug builds.

use crate::util::*;

fn small_scenario(d: &Dir) -> String {
    let text = default_scenario()
        .replace("x_m = 6000.0", "x_m = 2000.0")
        .replace("y_m = 6000.0", "y_m = 2000.0")
        .replace(
            "to = { voxel = [59, 59, 3] }",
            "to = { voxel = [19, 19, 3] }",
        )
        .replace("buildings = 900", "buildings = 100")
        .replace("amenities = 30", "amenities = 6");
    path_str(&d.write("small.toml", &text)).to_string()
}

const SMALL_BUDGET: [&str; 12] = [
    "--eda-population",
    "6",
    "--eda-iterations",
    "3",
    "--fra-population",
    "4",
    "--fra-iterations",
    "2",
    "--aco-ants",
    "4",
    "--aco-iterations",
    "3",
];

fn run(d: &Dir, scenario: &str, args: &[&str], out: &str) -> String {
    let out = d.join(out);
    let mut a: Vec<&str> = vec!["experiment"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--scenario", scenario, "--out", path_str(&out)]);
    a.extend_from_slice(&SMALL_BUDGET);
    ok(&a)
}

fn csv_column(text: &str, name: &str) -> Vec<String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().to_string())
        .collect()
}

#[test]
fn all_experiments_smoke() {
    let d = Dir::new("exp");
    let sc = small_scenario(&d);

    let t1 = run(&d, &sc, &["table1"], "t1");
    assert!(t1.contains("EDA-FRA*") && t1.contains("1102.60"), "{t1}");
    let csv = std::fs::read_to_string(d.join("t1/table1.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    for r in csv_column(&csv, "cost_ratio") {
        assert!(r.parse::<f64>().unwrap() >= 1.0 - 1e-12, "{csv}");
    }
    let png = std::fs::read(d.join("t1/fig11_planners.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));

    // The paper's graph by default, named on the first line (SPEC §1 revised).
    assert!(t1.starts_with("moves: eq21 "), "{t1}");
    let t2 = run(&d, &sc, &["table2"], "t2");
    assert!(t2.contains("Path4") && t2.contains("1698.25"), "{t2}");
    let t2s = run(&d, &sc, &["table2", "--moves", "safe"], "t2s");
    assert!(
        t2s.starts_with("moves: safe ") && t2s.contains("Path4"),
        "{t2s}"
    );
    assert!(d.join("t2/fig12_paths.png").is_file());
    assert_eq!(
        std::fs::read_to_string(d.join("t2/table2.csv"))
            .unwrap()
            .lines()
            .count(),
        6
    );

    let t3 = run(&d, &sc, &["table3", "--patterns", "3", "--seed", "4"], "t3");
    assert!(t3.contains("95% CI") && t3.contains("42.64%"), "{t3}");
    let csv = std::fs::read_to_string(d.join("t3/table3.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    for m in csv_column(&csv, "mitigation_least") {
        assert!(m.parse::<f64>().unwrap() >= 0.0, "{csv}");
    }
    assert!(d.join("t3/fig13_mitigation.png").is_file());

    let t4 = run(
        &d,
        &sc,
        &["table4", "--patterns", "2", "--seed", "4"],
        "t4a",
    );
    assert!(
        t4.contains("quality bars") && t4.contains("105.47%"),
        "{t4}"
    );
    assert!(!t4.contains("BUG"), "{t4}");
    for f in [
        "table4.csv",
        "table4_summary.csv",
        "fig14a_cost.png",
        "fig14b_distance.png",
    ] {
        assert!(d.join("t4a").join(f).is_file(), "{f}");
    }
    // Same seed, same paths (times differ).
    run(
        &d,
        &sc,
        &["table4", "--patterns", "2", "--seed", "4"],
        "t4b",
    );
    let a = std::fs::read_to_string(d.join("t4a/table4.csv")).unwrap();
    let b = std::fs::read_to_string(d.join("t4b/table4.csv")).unwrap();
    assert_eq!(a.lines().count(), 7);
    for col in ["cost", "distance_km", "mean_open_share"] {
        assert_eq!(csv_column(&a, col), csv_column(&b, col), "{col}");
    }

    let s = run(&d, &sc, &["scaling", "--cells", "100,50"], "sc");
    assert!(s.contains("40×40×4"), "{s}");
    assert_eq!(
        std::fs::read_to_string(d.join("sc/scaling.csv"))
            .unwrap()
            .lines()
            .count(),
        7
    );
    assert!(d.join("sc/scaling_time.png").is_file());
}

#[test]
fn bad_arguments_fail_cleanly() {
    let d = Dir::new("exp-bad");
    let err = fails(
        &[
            "experiment",
            "table4",
            "--patterns",
            "0",
            "--out",
            path_str(&d.join("o")),
        ],
        2,
    );
    assert!(err.contains("--patterns"), "{err}");
    assert!(!d.join("o").exists());
    let err = fails(&["experiment", "table1", "--eda-lrate", "1.5"], 2);
    assert!(err.contains("learning rate"), "{err}");
    let err = fails(&["experiment", "scaling", "--cells", "70"], 2);
    assert!(err.contains("--cells 70"), "{err}");
}
