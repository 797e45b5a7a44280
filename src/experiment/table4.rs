//! Table 4 (Fig. 14): Dijkstra, EDA-RA* and EDA-FRA* on the random urban patterns, ratios to
//! Dijkstra on each, and the paper's quality bars.

use super::patterns::pattern_map;
use super::plot::{line_plot, Scale, Series};
use super::run::{run_all, summarise, PlannerConfig, PlannerSummary, Run, TABLE4_PLANNERS};
use super::{begin_patterns, drawing, paper, pct, ExperimentError, Progress, Report};
use crate::pipeline::{Geography, NamedFile};
use std::fmt::Write as _;

/// Table 4 on `patterns` random patterns of master seed `cfg.seed`; the stochastic planners on
/// pattern i use seed `cfg.seed + i`. The table, `table4.csv` (one row per pattern and
/// planner), `table4_summary.csv`, `fig14a_cost.png` and `fig14b_distance.png`. One progress
/// step per pattern.
pub fn table4(
    geo: &Geography,
    patterns: usize,
    cfg: &PlannerConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<Report, ExperimentError> {
    let base = begin_patterns(geo, "table4", patterns, progress)?;
    let mut all: Vec<Vec<Run>> = Vec::new();
    let mut csv = String::from(
        "pattern,planner,cost,risk_index,distance_km,time_s,expanded,cost_ratio,distance_ratio,mean_open_share,best_open_share,infeasible_masks,notes\n",
    );
    for i in 0..patterns {
        let pm = pattern_map(geo, &base, cfg.seed, i);
        let q = cfg.query(pm.start, pm.goal);
        let c = PlannerConfig {
            seed: cfg.seed.wrapping_add(i as u64),
            ..*cfg
        };
        let runs = run_all(&TABLE4_PLANNERS, &pm.map.grid, &pm.map.total, &q, &c)?;
        for r in &runs {
            let st = r.stats.clone().unwrap_or_default();
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
                i + 1,
                r.planner.label(),
                r.cost,
                r.risk_index,
                r.distance_km,
                r.time_s,
                r.expanded,
                r.cost / runs[0].cost,
                r.distance_km / runs[0].distance_km,
                st.mean_open_share,
                st.best_open_share,
                st.infeasible,
                st.notes.join("; ")
            );
        }
        all.push(runs);
        progress(Progress::Done);
    }
    progress(Progress::End);
    let sums = summarise(&all);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 4 — {} random urban patterns (seed {}), ratios to risk-based Dijkstra on each pattern",
        all.len(),
        cfg.seed
    );
    s.push_str(&summary_text(&sums));
    s.push_str(&paper_text());
    s.push_str(&quality_bars(&sums));
    let series = |f: fn(&Run) -> f64| -> Vec<Series> {
        (0..TABLE4_PLANNERS.len())
            .map(|p| Series {
                label: TABLE4_PLANNERS[p].label().to_string(),
                points: all
                    .iter()
                    .enumerate()
                    .map(|(i, r)| ((i + 1) as f64, f(&r[p])))
                    .collect(),
            })
            .collect()
    };
    let cost = line_plot(
        "Fig. 14(a): total risk cost per urban pattern",
        "urban pattern",
        "total risk cost (Eq. 24)",
        &series(|r| r.cost),
        Scale::Linear,
        Scale::Linear,
    )
    .map_err(drawing("fig14a_cost.png"))?;
    let distance = line_plot(
        "Fig. 14(b): total distance per urban pattern",
        "urban pattern",
        "distance (km)",
        &series(|r| r.distance_km),
        Scale::Linear,
        Scale::Linear,
    )
    .map_err(drawing("fig14b_distance.png"))?;
    Ok(Report {
        text: s,
        files: vec![
            NamedFile::new("table4.csv", csv),
            NamedFile::new("table4_summary.csv", summary_csv(&sums)),
            NamedFile::new("fig14a_cost.png", cost),
            NamedFile::new("fig14b_distance.png", distance),
        ],
    })
}

/// The summary rows (one per planner, Dijkstra first), with a BUG line for any planner that
/// beat the exact optimum.
fn summary_text(sums: &[PlannerSummary]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| {:<9} | {:>10} | {:>8} | {:>10} | {:>8} | {:>11} | {:>9} | {:>10} | {:>10} | {:>10} | {:>6} |",
        "", "cost ratio", "sd", "dist ratio", "sd", "time s", "time/D", "max ratio", "expanded", "open share", "notes"
    );
    let _ = writeln!(s, "|{}|", "-".repeat(138));
    for (n, x) in sums.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {:<9} | {:>10} | {:>8} | {:>10} | {:>8} | {:>11.4} | {:>9} | {:>10} | {:>10.0} | {:>10} | {:>6} |",
            x.planner.label(),
            pct(x.cost_ratio_mean),
            pct(x.cost_ratio_sd),
            pct(x.distance_ratio_mean),
            pct(x.distance_ratio_sd),
            x.time_mean_s,
            pct(x.time_ratio),
            pct(x.cost_ratio_max),
            x.expanded_mean,
            if n == 0 { "-".to_string() } else { format!("{:.3}", x.open_share_mean) },
            x.noted_runs
        );
        if x.below_exact > 0 {
            let _ = writeln!(
                s,
                "BUG: {} beat the exact optimum on {} maps",
                x.planner.label(),
                x.below_exact
            );
        }
    }
    s
}

/// The paper's Table 4 in the same columns.
fn paper_text() -> String {
    let mut s = String::from("paper (MATLAB):\n");
    for r in paper::TABLE4 {
        let _ = writeln!(
            s,
            "| {:<9} | {:>10} | {:>8} | {:>10} | {:>8} | {:>11.2} | {:>9} |",
            r.planner,
            pct(r.cost_ratio),
            pct(r.cost_ratio_sd),
            pct(r.distance_ratio),
            pct(r.distance_ratio_sd),
            r.time_s,
            pct(r.time_ratio)
        );
    }
    s
}

/// Our means against the paper's: EDA-RA*'s and EDA-FRA*'s mean cost ratios at most the
/// paper's, EDA-RA*'s final masks open on at most half the free voxels.
fn quality_bars(sums: &[PlannerSummary]) -> String {
    const MAX_OPEN_SHARE: f64 = 0.5;
    let verdict = |met: bool| if met { "met" } else { "NOT met" };
    let (ra, fra) = (&sums[1], &sums[2]);
    let (ra_bar, fra_bar) = (
        paper::TABLE4_EDA_RA.cost_ratio,
        paper::TABLE4_EDA_FRA.cost_ratio,
    );
    format!(
        "quality bars: EDA-RA* mean cost ratio {} ≤ {}: {}; EDA-FRA* {} ≤ {}: {}; EDA-RA* final-mask open share {:.3} (max {:.3}) ≤ {MAX_OPEN_SHARE}: {}\n",
        pct(ra.cost_ratio_mean),
        pct(ra_bar),
        verdict(ra.cost_ratio_mean <= ra_bar),
        pct(fra.cost_ratio_mean),
        pct(fra_bar),
        verdict(fra.cost_ratio_mean <= fra_bar),
        ra.open_share_mean,
        ra.open_share_max,
        verdict(ra.open_share_max <= MAX_OPEN_SHARE),
    )
}

/// `table4_summary.csv`: one row per planner.
fn summary_csv(sums: &[PlannerSummary]) -> String {
    let mut sc = String::from(
        "planner,cost_ratio_mean,cost_ratio_sd,cost_ratio_max,distance_ratio_mean,distance_ratio_sd,time_mean_s,time_ratio,expanded_mean,open_share_mean,open_share_max,noted_runs,below_exact\n",
    );
    for x in sums {
        let _ = writeln!(
            sc,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            x.planner.label(),
            x.cost_ratio_mean,
            x.cost_ratio_sd,
            x.cost_ratio_max,
            x.distance_ratio_mean,
            x.distance_ratio_sd,
            x.time_mean_s,
            x.time_ratio,
            x.expanded_mean,
            x.open_share_mean,
            x.open_share_max,
            x.noted_runs,
            x.below_exact
        );
    }
    sc
}
