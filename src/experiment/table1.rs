//! Table 1 (Fig. 11): Dijkstra, ACO, EDA-RA* and EDA-FRA* on the scenario's own map.

use super::run::{run_planner, PlannerConfig, Run, TABLE1_PLANNERS};
use super::{note_lines, paper, pct, top_view_figure, ExperimentError, Progress, Report};
use crate::pipeline::{Geography, NamedFile};
use crate::risk::build::build_risk_map;
use std::fmt::Write as _;

/// Table 1 on `geo`'s map and route with `cfg`: the table, `table1.csv` (one row per planner),
/// `table1_paths.csv` (every planner's path, one voxel per row) and `fig11_planners.png`.
pub fn table1(
    geo: &Geography,
    cfg: &PlannerConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<Report, ExperimentError> {
    let map = build_risk_map(&geo.airspace, &geo.city, &geo.scenario.risk);
    let (start, goal) = geo.scenario.route();
    let q = cfg.query(start, goal);
    progress(Progress::Begin {
        experiment: "table1",
        steps: TABLE1_PLANNERS.len(),
    });
    let mut runs = Vec::new();
    for p in TABLE1_PLANNERS {
        progress(Progress::Step { label: p.label() });
        runs.push(run_planner(p, &map.grid, &map.total, &q, cfg)?);
        progress(Progress::Done);
    }
    progress(Progress::End);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 1 — {} ({}×{}×{}), {start} → {goal}, seed {}; ours vs paper (MATLAB)",
        geo.scenario.name, map.grid.nx, map.grid.ny, map.grid.nz, cfg.seed
    );
    s.push_str(&text(&runs));
    let figure = top_view_figure(
        geo,
        &map,
        "Table 1: paths of the four planners (top view)",
        runs.iter()
            .enumerate()
            .map(|(n, r)| (n, r.planner.label(), &r.path[..])),
        "fig11_planners.png",
    )?;
    Ok(Report {
        text: s,
        files: vec![
            NamedFile::new("table1.csv", csv(&runs)),
            NamedFile::new("table1_paths.csv", paths_csv(&runs)),
            NamedFile::new("fig11_planners.png", figure),
        ],
    })
}

/// The table below the title: ours and the paper's per planner, and the ratios to Dijkstra.
fn text(runs: &[Run]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| {:<24} | {:>12} | {:>12} | {:>12} | {:>12} | {:>9} | {:>9} | {:>9} |",
        "", "Dijkstra", "ACO", "EDA-RA*", "EDA-FRA*", "ACO/D", "EDA-RA*/D", "FRA*/D"
    );
    let _ = writeln!(s, "|{}|", "-".repeat(128));
    let row = |s: &mut String, name: &str, v: [f64; 4], fmt: &dyn Fn(f64) -> String| {
        let _ = writeln!(
            s,
            "| {:<24} | {:>12} | {:>12} | {:>12} | {:>12} | {:>9} | {:>9} | {:>9} |",
            name,
            fmt(v[0]),
            fmt(v[1]),
            fmt(v[2]),
            fmt(v[3]),
            pct(v[1] / v[0]),
            pct(v[2] / v[0]),
            pct(v[3] / v[0])
        );
    };
    let ours = |f: &dyn Fn(&Run) -> f64| [f(&runs[0]), f(&runs[1]), f(&runs[2]), f(&runs[3])];
    let theirs = |f: fn(&paper::Table1Column) -> f64| paper::TABLE1.map(|c| f(&c));
    let f2 = |x: f64| format!("{x:.2}");
    row(&mut s, "risk index (ours)", ours(&|r| r.risk_index), &|x| {
        format!("{x:.3}")
    });
    row(&mut s, "risk index (paper)", theirs(|c| c.risk_index), &f2);
    row(&mut s, "distance km (ours)", ours(&|r| r.distance_km), &f2);
    row(
        &mut s,
        "distance km (paper)",
        theirs(|c| c.distance_km),
        &f2,
    );
    row(&mut s, "time s (ours)", ours(&|r| r.time_s), &|x| {
        format!("{x:.4}")
    });
    row(&mut s, "time s (paper)", theirs(|c| c.time_s), &f2);
    row(
        &mut s,
        "voxels expanded (ours)",
        ours(&|r| r.expanded as f64),
        &|x| format!("{x:.0}"),
    );
    let _ = writeln!(
        s,
        "EDA-RA* final masks: mean open share {:.3}; EDA-FRA* best mask open share {:.3}; expanded by Dijkstra {}",
        runs[2].mean_open_share(),
        runs[3].stats.as_ref().map_or(0.0, |s| s.best_open_share),
        runs[0].expanded
    );
    s.push_str(&note_lines(runs));
    s
}

/// `table1.csv`: one row per planner, ratios to Dijkstra (the first run).
fn csv(runs: &[Run]) -> String {
    let d = &runs[0];
    let mut csv = String::from(
        "planner,risk_index,cost,distance_km,time_s,expanded,cost_ratio,distance_ratio,time_ratio,mean_open_share,voxels\n",
    );
    for r in runs {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.planner.label(),
            r.risk_index,
            r.cost,
            r.distance_km,
            r.time_s,
            r.expanded,
            r.cost / d.cost,
            r.distance_km / d.distance_km,
            r.time_s / d.time_s,
            r.mean_open_share(),
            r.path.len()
        );
    }
    csv
}

/// `table1_paths.csv`: every planner's path, start to goal, one voxel (grid indices) per row.
fn paths_csv(runs: &[Run]) -> String {
    let mut csv = String::from("planner,step,i,j,k\n");
    for r in runs {
        for (n, v) in r.path.iter().enumerate() {
            let _ = writeln!(csv, "{},{n},{},{},{}", r.planner.label(), v.i, v.j, v.k);
        }
    }
    csv
}
