//! Table 2 (Fig. 12): paths planned on partial risk models, evaluated on the full map.

use super::run::{self, AblationRow};
use super::{paper, pct, top_view_figure, ExperimentError, Progress, Report};
use crate::pipeline::{Geography, NamedFile};
use crate::planner::Moves;
use crate::risk::build::build_risk_map;
use std::fmt::Write as _;

/// Short names of [`run::table2`]'s rows in the figure's legend.
const LEGEND: [&str; 5] = [
    "Path1 distance",
    "Path1 most-risk tie",
    "Path2 fatality",
    "Path3 fat.+prop.",
    "Path4 all",
];

/// Table 2 on `geo`'s map and route: the table, `table2.csv` and `fig12_paths.png` (without the
/// most-risk-tie Path1, as in the paper's figure). One step, so `progress` hears only `Begin`
/// and `End`.
pub fn table2(
    geo: &Geography,
    moves: Moves,
    progress: &mut dyn FnMut(Progress),
) -> Result<Report, ExperimentError> {
    progress(Progress::Begin {
        experiment: "table2",
        steps: 1,
    });
    let map = build_risk_map(&geo.airspace, &geo.city, &geo.scenario.risk);
    let (start, goal) = geo.scenario.route();
    let rows = run::table2(&map, start, goal, moves)?;
    progress(Progress::Done);
    progress(Progress::End);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 2 — {}: paths planned (exact Dijkstra) on partial risk models, evaluated on the full map",
        geo.scenario.name
    );
    s.push_str(&text(&rows));
    let figure = top_view_figure(
        geo,
        &map,
        "Fig. 12: paths for the four risk models (top view)",
        rows.iter()
            .enumerate()
            .filter(|(n, _)| *n != 1)
            .map(|(n, r)| (n, LEGEND[n], &r.path[..])),
        "fig12_paths.png",
    )?;
    Ok(Report {
        text: s,
        files: vec![
            NamedFile::new("table2.csv", csv(&rows)),
            NamedFile::new("fig12_paths.png", figure),
        ],
    })
}

/// The table below the title: ours per path beside the paper's, and the paper's ratios.
fn text(rows: &[AblationRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| {:<38} | {:>10} | {:>8} | {:>9} | {:>9} | {:>27} | {:>9} | {:>8} | {:>14} |",
        "path",
        "risk index",
        "km",
        "risk/P1",
        "km/P1",
        "fatality/property/noise",
        "paper",
        "paper km",
        "voxels per layer"
    );
    let _ = writeln!(s, "|{}|", "-".repeat(160));
    let p1 = &rows[0];
    for (n, r) in rows.iter().enumerate() {
        // Both Path1 rows (the two tie rules) stand beside the paper's Path1.
        let theirs = paper::TABLE2[n.saturating_sub(1)];
        let _ = writeln!(
            s,
            "| {:<38} | {:>10.3} | {:>8.2} | {:>9} | {:>9} | {:>8.2} {:>8.2} {:>8.2} | {:>9.2} | {:>8.2} | {:>14} |",
            r.label,
            r.risk_index,
            r.distance_km,
            pct(r.risk_index / p1.risk_index),
            pct(r.distance_km / p1.distance_km),
            r.parts[0],
            r.parts[1],
            r.parts[2],
            theirs.risk_index,
            theirs.distance_km,
            format!("{:?}", r.per_layer)
        );
    }
    let ratios: Vec<String> = paper::TABLE2[1..]
        .iter()
        .map(|c| {
            format!(
                "{} {} / {}",
                c.path,
                pct(c.risk_ratio),
                pct(c.distance_ratio)
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "paper ratios to Path1: {} (risk / distance)",
        ratios.join(", ")
    );
    s
}

/// `table2.csv`: one row per path, with the weights it was planned on (NaN: distance only).
fn csv(rows: &[AblationRow]) -> String {
    let p1 = &rows[0];
    let mut csv = String::from(
        "path,fatality_weight,property_weight,noise_weight,risk_index,distance_km,risk_ratio,distance_ratio,fatality_part,property_part,noise_part,voxels_per_layer\n",
    );
    for r in rows {
        let w = r.weights.map_or([f64::NAN; 3], |w| w.as_array());
        let _ = writeln!(
            csv,
            "\"{}\",{},{},{},{},{},{},{},{},{},{},\"{:?}\"",
            r.label,
            w[0],
            w[1],
            w[2],
            r.risk_index,
            r.distance_km,
            r.risk_index / p1.risk_index,
            r.distance_km / p1.distance_km,
            r.parts[0],
            r.parts[1],
            r.parts[2],
            r.per_layer
        );
    }
    csv
}
