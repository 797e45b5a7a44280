//! `riskroute experiment` end to end, on a small variant of the paper scenario (2 km × 2 km,
//! 20×20×4 voxels of 100 m × 100 m × 30 m) with the planners' default budgets. The tests assert
//! on our numbers: the exact planners against each other and against `riskroute plan`, the
//! metaheuristics within a few per cent of the exact optimum (a planner that ignored risk, or
//! searched at random, is 10–70 % off on these maps), the tables' statistics against their own
//! CSV rows, and the experiments against each other where they share a map.

use crate::util::*;
use riskroute::experiment::paper;
use riskroute::experiment::stats::{mean, mitigation_ci, variance, Z95};
use std::collections::BTreeMap;

const START: [i64; 3] = [0, 0, 0];
const GOAL: [i64; 3] = [19, 19, 3];
const L_XY_M: f64 = 100.0;
const L_Z_M: f64 = 30.0;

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

/// `riskroute experiment ARGS --scenario SCENARIO --out D/OUT`; its stdout.
fn run(d: &Dir, scenario: &str, args: &[&str], out: &str) -> String {
    let out = d.join(out);
    let mut a: Vec<&str> = vec!["experiment"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--scenario", scenario, "--out", path_str(&out)]);
    ok(&a)
}

/// A CSV file of the experiment as rows of named fields (no field of ours holds a comma
/// outside quotes except the quoted lists, which the tests do not read).
struct Csv {
    rows: Vec<BTreeMap<String, String>>,
}

impl Csv {
    fn read(d: &Dir, file: &str) -> Csv {
        let text = std::fs::read_to_string(d.join(file)).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| header.iter().cloned().zip(split(l)).collect())
            .collect();
        Csv { rows }
    }

    /// Column `name` as numbers.
    fn col(&self, name: &str) -> Vec<f64> {
        self.rows.iter().map(|r| num(r, name)).collect()
    }

    /// The rows whose `key` is `value`.
    fn select(&self, key: &str, value: &str) -> Vec<&BTreeMap<String, String>> {
        self.rows.iter().filter(|r| r[key] == value).collect()
    }
}

/// One CSV line's fields, quotes removed (commas inside quotes kept).
fn split(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn num(row: &BTreeMap<String, String>, name: &str) -> f64 {
    row[name]
        .parse()
        .unwrap_or_else(|e| panic!("{name} = {:?}: {e}", row[name]))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

/// Planner `p`'s path in a `table1_paths.csv`.
fn planner_path(paths: &Csv, p: &str) -> Vec<[i64; 3]> {
    paths
        .select("planner", p)
        .iter()
        .map(|r| ["i", "j", "k"].map(|c| num(r, c) as i64))
        .collect()
}

/// Length of a voxel path, km, from the grid's cell sizes (the paper's edge length, Eq. 21).
fn length_km(path: &[[i64; 3]]) -> f64 {
    path.windows(2)
        .map(|w| {
            let d = |n: usize| (w[1][n] - w[0][n]) as f64;
            ((d(0) * L_XY_M).powi(2) + (d(1) * L_XY_M).powi(2) + (d(2) * L_Z_M).powi(2)).sqrt()
        })
        .sum::<f64>()
        / 1000.0
}

/// Table 1: on `plan`'s corner-safe graph the exact planner agrees with `riskroute plan` (same
/// map, same path, same risk index), and on the paper's graph (the default) it is no dearer;
/// every path is a chain of neighbour moves from start to goal whose length is the
/// table's, and the metaheuristics with their default budgets land within 1 % (EDA-RA*,
/// EDA-FRA*) and 2 % (ACO) of the optimum on this map. Same seed, same paths.
#[test]
fn table1_against_plan_and_the_optimum() {
    let d = Dir::new("exp-t1");
    let sc = small_scenario(&d);
    let t1 = run(&d, &sc, &["table1", "--seed", "3"], "t1");
    // The paper's graph by default, named on the first line (SPEC §1 revised).
    assert!(t1.starts_with("moves: eq21 "), "{t1}");
    // The paper's columns stand beside ours.
    for c in paper::TABLE1 {
        assert!(t1.contains(&format!("{:.2}", c.risk_index)), "{t1}");
    }
    let table = Csv::read(&d, "t1/table1.csv");
    let paths = Csv::read(&d, "t1/table1_paths.csv");
    let dijkstra = table.select("planner", "Dijkstra")[0];

    // `plan` flies the corner-safe graph (its default): the same experiment on that graph
    // finds plan's path, and the paper's graph (more moves) is never dearer.
    let ts = run(
        &d,
        &sc,
        &["table1", "--seed", "3", "--moves", "safe"],
        "t1s",
    );
    assert!(ts.starts_with("moves: safe "), "{ts}");
    let safe = Csv::read(&d, "t1s/table1.csv");
    let safe_dijkstra = safe.select("planner", "Dijkstra")[0];
    // The default planner (auto) runs Dijkstra on this map.
    ok(&["plan", "--scenario", &sc, "--out", path_str(&d.join("p"))]);
    let pj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("p/path.json")).unwrap()).unwrap();
    let plan_path: Vec<[i64; 3]> = serde_json::from_value(pj["path"].clone()).unwrap();
    assert_eq!(pj["planner"], "auto");
    assert_eq!(pj["planner_ran"], "dijkstra");
    assert_eq!(pj["moves"], "safe");
    assert_eq!(
        planner_path(&Csv::read(&d, "t1s/table1_paths.csv"), "Dijkstra"),
        plan_path
    );
    assert!(close(
        num(safe_dijkstra, "risk_index"),
        pj["metrics"]["risk_index"].as_f64().unwrap(),
        1e-12
    ));
    assert!(close(
        num(safe_dijkstra, "cost"),
        pj["cost"].as_f64().unwrap(),
        1e-12
    ));
    assert!(num(dijkstra, "cost") <= num(safe_dijkstra, "cost") * (1.0 + 1e-12));

    let bound = |p: &str| if p == "ACO" { 1.02 } else { 1.01 };
    for row in &table.rows {
        let p = row["planner"].as_str();
        let path = planner_path(&paths, p);
        assert_eq!(path.first(), Some(&START), "{p}");
        assert_eq!(path.last(), Some(&GOAL), "{p}");
        for w in path.windows(2) {
            let step = (0..3).map(|n| (w[1][n] - w[0][n]).abs());
            assert!(
                step.clone().all(|s| s <= 1) && step.sum::<i64>() > 0,
                "{p}: {w:?}"
            );
        }
        assert_eq!(path.len() as f64, num(row, "voxels"), "{p}");
        assert!(
            close(length_km(&path), num(row, "distance_km"), 1e-9),
            "{p}"
        );
        let ratio = num(row, "cost_ratio");
        assert!(
            ratio >= 1.0 - 1e-12 && ratio <= bound(p),
            "{p}: cost ratio {ratio}"
        );
        assert!(close(
            ratio,
            num(row, "cost") / num(dijkstra, "cost"),
            1e-12
        ));
    }

    run(&d, &sc, &["table1", "--seed", "3"], "t1b");
    assert_eq!(
        std::fs::read(d.join("t1/table1_paths.csv")).unwrap(),
        std::fs::read(d.join("t1b/table1_paths.csv")).unwrap()
    );
    let png = std::fs::read(d.join("t1/fig11_planners.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
}

/// Table 2 and the scaling experiment share table 1's map: Path4 (all three risks) is the
/// optimum table 1's Dijkstra found, and the scaling run at the scenario's own 100 m cells finds
/// it again. Path4 has the least risk, Path1 the least distance, the parts add up, and on this
/// map the full model cuts the shortest path's risk by more than 5 %.
#[test]
fn table2_and_scaling_against_table1() {
    let d = Dir::new("exp-t2");
    let sc = small_scenario(&d);
    run(&d, &sc, &["table1"], "t1");
    let t1 = Csv::read(&d, "t1/table1.csv");
    let dijkstra = t1.select("planner", "Dijkstra")[0];

    let t2 = run(&d, &sc, &["table2"], "t2");
    for c in paper::TABLE2 {
        assert!(t2.contains(&format!("{:.2}", c.risk_index)), "{t2}");
    }
    assert!(d.join("t2/fig12_paths.png").is_file());
    let rows = Csv::read(&d, "t2/table2.csv").rows;
    assert_eq!(rows.len(), 5);
    let (p1, p1_most, p4) = (&rows[0], &rows[1], &rows[4]);
    assert!(close(
        num(p4, "risk_index"),
        num(dijkstra, "risk_index"),
        1e-12
    ));
    assert!(close(
        num(p4, "distance_km"),
        num(dijkstra, "distance_km"),
        1e-12
    ));
    for r in &rows {
        let parts = num(r, "fatality_part") + num(r, "property_part") + num(r, "noise_part");
        assert!(close(parts, num(r, "risk_index"), 1e-9), "{r:?}");
        assert!(num(p4, "risk_index") <= num(r, "risk_index") * (1.0 + 1e-12));
        assert!(num(p1, "distance_km") <= num(r, "distance_km") * (1.0 + 1e-12));
        assert!(close(
            num(r, "risk_ratio"),
            num(r, "risk_index") / num(p1, "risk_index"),
            1e-12
        ));
    }
    assert!(num(p1, "risk_index") <= num(p1_most, "risk_index"));
    assert!(close(
        num(p1, "distance_km"),
        num(p1_most, "distance_km"),
        1e-9
    ));
    assert!(num(p4, "risk_ratio") < 0.95, "{p4:?}");

    // On the corner-safe graph no path is cheaper than on Eq. 21's, and Path4 is still the
    // least risky.
    let t2s = run(&d, &sc, &["table2", "--moves", "safe"], "t2s");
    assert!(t2s.starts_with("moves: safe "), "{t2s}");
    let safe = Csv::read(&d, "t2s/table2.csv").rows;
    assert!(num(&safe[4], "risk_index") >= num(p4, "risk_index") * (1.0 - 1e-12));
    for r in &safe {
        assert!(num(&safe[4], "risk_index") <= num(r, "risk_index") * (1.0 + 1e-12));
    }

    let s = run(&d, &sc, &["scaling", "--cells", "100,50"], "sc");
    assert!(s.contains("40×40×4"), "{s}");
    assert!(d.join("sc/scaling_time.png").is_file());
    let sc_rows = Csv::read(&d, "sc/scaling.csv");
    assert_eq!(sc_rows.rows.len(), 6);
    let d100 = sc_rows
        .rows
        .iter()
        .find(|r| r["cell_m"] == "100" && r["planner"] == "Dijkstra")
        .unwrap();
    assert!(close(num(d100, "cost"), num(dijkstra, "cost"), 1e-12));
    for r in &sc_rows.rows {
        let ratio = num(r, "cost_ratio");
        assert!((1.0 - 1e-12..=1.05).contains(&ratio), "{r:?}");
    }
}

/// Tables 3 and 4 on the same six random patterns: table 4's Dijkstra finds table 3's mitigated
/// path on every pattern, the summaries are the statistics of the per-pattern rows (the
/// interval is `stats::mitigation_ci` of table 3's columns), risk-based routing cuts the risk of
/// the shortest paths (by > 5 % against the least-risk tie, > 30 % against the most-risk tie),
/// and EDA-RA* / EDA-FRA* meet the paper's quality bars with ours within 2 % / 6 % on average.
#[test]
fn tables3_and_4_on_the_same_patterns() {
    let d = Dir::new("exp-t34");
    let sc = small_scenario(&d);
    let patterns = ["--patterns", "6", "--seed", "4"];
    let t3 = run(&d, &sc, &[&["table3"][..], &patterns].concat(), "t3");
    assert!(t3.contains("95% CI"), "{t3}");
    assert!(d.join("t3/fig13_mitigation.png").is_file());
    let t3rows = Csv::read(&d, "t3/table3.csv");
    assert_eq!(t3rows.rows.len(), 6);
    let (m, least, most) = (
        t3rows.col("mitigated"),
        t3rows.col("unmitigated_least_risk_tie"),
        t3rows.col("unmitigated_most_risk_tie"),
    );
    for (n, r) in t3rows.rows.iter().enumerate() {
        assert!(m[n] <= least[n] * (1.0 + 1e-12) && least[n] <= most[n] * (1.0 + 1e-12));
        assert!(num(r, "shortest_km") <= num(r, "mitigated_km") * (1.0 + 1e-12));
        assert!(close(
            num(r, "mitigation_least"),
            1.0 - m[n] / least[n],
            1e-9
        ));
    }
    assert!(mean(&m) < 0.95 * mean(&least), "{t3}");
    assert!(mean(&m) < 0.70 * mean(&most), "{t3}");
    let summary = Csv::read(&d, "t3/table3_summary.csv");
    assert_eq!(summary.col("n"), vec![6.0; 3]);
    for (group, x) in [
        ("mitigated", &m),
        ("unmitigated_least_risk_tie", &least),
        ("unmitigated_most_risk_tie", &most),
    ] {
        let g = summary.select("group", group)[0];
        assert!(close(num(g, "mean"), mean(x), 1e-12), "{group}");
        assert!(close(num(g, "variance"), variance(x), 1e-9), "{group}");
        if group != "mitigated" {
            let ci = mitigation_ci(&m, x, Z95);
            assert!(close(num(g, "ci_low"), ci.low, 1e-9), "{group}");
            assert!(close(num(g, "ci_high"), ci.high, 1e-9), "{group}");
            assert!(ci.contains(1.0 - mean(&m) / mean(x)));
        }
    }

    let t4 = run(&d, &sc, &[&["table4"][..], &patterns].concat(), "t4");
    assert!(!t4.contains("BUG"), "{t4}");
    assert!(
        t4.contains("quality bars") && !t4.contains("NOT met"),
        "{t4}"
    );
    for r in paper::TABLE4 {
        assert!(t4.contains(&format!("{:>11.2}", r.time_s)), "{t4}");
    }
    for f in ["fig14a_cost.png", "fig14b_distance.png"] {
        assert!(d.join("t4").join(f).is_file(), "{f}");
    }
    let t4rows = Csv::read(&d, "t4/table4.csv");
    assert_eq!(t4rows.rows.len(), 18);
    let dijkstra: Vec<f64> = t4rows
        .select("planner", "Dijkstra")
        .iter()
        .map(|r| num(r, "risk_index"))
        .collect();
    assert_eq!(dijkstra.len(), 6);
    for (a, b) in dijkstra.iter().zip(&m) {
        assert!(
            close(*a, *b, 1e-12),
            "table 4's Dijkstra {a}, table 3's {b}"
        );
    }
    let summary = Csv::read(&d, "t4/table4_summary.csv");
    for (planner, mean_bound) in [("Dijkstra", 1.0), ("EDA-RA*", 1.02), ("EDA-FRA*", 1.06)] {
        let ratios: Vec<f64> = t4rows
            .select("planner", planner)
            .iter()
            .map(|r| num(r, "cost_ratio"))
            .collect();
        assert!(ratios.iter().all(|&x| x >= 1.0 - 1e-12), "{planner}");
        let s = summary.select("planner", planner)[0];
        assert!(close(num(s, "cost_ratio_mean"), mean(&ratios), 1e-12));
        assert!(
            num(s, "cost_ratio_mean") <= mean_bound + 1e-12,
            "{planner}: {s:?}"
        );
        assert_eq!(num(s, "below_exact"), 0.0);
    }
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

#[test]
fn an_output_folder_that_is_a_file_is_bad_input() {
    // Exit 2 as for `plan --out` (tests/robustness.rs): the folder is the user's input.
    let d = Dir::new("exp-out-file");
    let sc = small_scenario(&d);
    let f = d.write("taken", "x");
    let err = fails(
        &[
            "experiment",
            "table1",
            "--scenario",
            &sc,
            "--out",
            path_str(&f),
        ],
        2,
    );
    assert!(
        err.contains("taken") && err.contains("not a folder"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "x");
}
