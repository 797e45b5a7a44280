//! Table 3 (Fig. 13): risk-based against distance-only Dijkstra on random urban patterns, and
//! the paper's confidence interval of the mitigation.

use super::patterns::pattern_map;
use super::plot::{line_plot, Scale, Series};
use super::run::{mitigation, MitigationSample};
use super::stats::{mitigation_interval, Interval, SampleSummary, Z95};
use super::{begin_patterns, drawing, paper, pct, ExperimentError, Progress, Report};
use crate::pipeline::{Geography, NamedFile};
use crate::planner::Moves;
use std::fmt::Write as _;

/// The statistics of Table 3 over the samples of all patterns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitigationStats {
    /// The risk-based (mitigated) risk indices.
    pub mitigated: SampleSummary,
    /// The distance-only risk indices, least-risk tie.
    pub unmitigated_least: SampleSummary,
    /// The distance-only risk indices, most-risk tie.
    pub unmitigated_most: SampleSummary,
    /// 95 % interval of the mitigation against the least-risk tie.
    pub ci_least: Interval,
    /// 95 % interval of the mitigation against the most-risk tie.
    pub ci_most: Interval,
}

impl MitigationStats {
    /// The statistics of `samples`.
    pub fn of(samples: &[MitigationSample]) -> MitigationStats {
        let group = |f: fn(&MitigationSample) -> f64| {
            SampleSummary::of(&samples.iter().map(f).collect::<Vec<_>>())
        };
        let mitigated = group(|m| m.mitigated);
        let unmitigated_least = group(|m| m.unmitigated_least);
        let unmitigated_most = group(|m| m.unmitigated_most);
        MitigationStats {
            mitigated,
            unmitigated_least,
            unmitigated_most,
            ci_least: mitigation_interval(&mitigated, &unmitigated_least, Z95),
            ci_most: mitigation_interval(&mitigated, &unmitigated_most, Z95),
        }
    }
}

/// Table 3 on `patterns` random patterns of master seed `seed` (the scenario's synthetic city
/// varied): the table, `table3.csv` (one row per pattern), `table3_summary.csv` and
/// `fig13_mitigation.png`. One progress step per pattern.
pub fn table3(
    geo: &Geography,
    patterns: usize,
    seed: u64,
    moves: Moves,
    progress: &mut dyn FnMut(Progress),
) -> Result<Report, ExperimentError> {
    let base = begin_patterns(geo, "table3", patterns, progress)?;
    let mut csv = String::from(
        "pattern,synthetic_seed,west_density,east_density,mitigated,unmitigated_least_risk_tie,unmitigated_most_risk_tie,mitigation_least,mitigation_most,mitigated_km,shortest_km\n",
    );
    let mut samples = Vec::new();
    for i in 0..patterns {
        let pm = pattern_map(geo, &base, seed, i);
        let m = mitigation(&pm.map.grid, &pm.map.total, pm.start, pm.goal, moves)?;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            i + 1,
            pm.params.seed,
            pm.params.west_population_density,
            pm.params.east_population_density,
            m.mitigated,
            m.unmitigated_least,
            m.unmitigated_most,
            1.0 - m.mitigated / m.unmitigated_least,
            1.0 - m.mitigated / m.unmitigated_most,
            m.mitigated_km,
            m.shortest_km
        );
        samples.push(m);
        progress(Progress::Done);
    }
    progress(Progress::End);
    let st = MitigationStats::of(&samples);
    let figure = figure(&samples).map_err(drawing("fig13_mitigation.png"))?;
    Ok(Report {
        text: text(&st, seed),
        files: vec![
            NamedFile::new("table3.csv", csv),
            NamedFile::new("table3_summary.csv", summary_csv(&st)),
            NamedFile::new("fig13_mitigation.png", figure),
        ],
    })
}

fn text(st: &MitigationStats, seed: u64) -> String {
    let (g1, gl, gm) = (st.mitigated, st.unmitigated_least, st.unmitigated_most);
    let (cl, cm) = (st.ci_least, st.ci_most);
    let n = g1.n;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 3 — {n} random urban patterns (seed {seed}), risk-based vs distance-only Dijkstra, risk index on each pattern's map",
    );
    let _ = writeln!(
        s,
        "| {:<26} | {:>16} | {:>28} | {:>28} |",
        "", "mitigated (G1)", "unmitigated, least-risk tie", "unmitigated, most-risk tie"
    );
    let _ = writeln!(s, "|{}|", "-".repeat(109));
    let _ = writeln!(
        s,
        "| {:<26} | {:>16} | {:>28} | {:>28} |",
        "sample size", n, n, n
    );
    let _ = writeln!(
        s,
        "| {:<26} | {:>16.4} | {:>28.4} | {:>28.4} |",
        "sample mean", g1.mean, gl.mean, gm.mean
    );
    let _ = writeln!(
        s,
        "| {:<26} | {:>16.4} | {:>28.4} | {:>28.4} |",
        "sample variance", g1.variance, gl.variance, gm.variance
    );
    let ci = |c: Interval| format!("[{}, {}]", pct(c.low), pct(c.high));
    let _ = writeln!(
        s,
        "| {:<26} | {:>16} | {:>28} | {:>28} |",
        "95% CI of mitigation",
        "",
        ci(cl),
        ci(cm)
    );
    let p = paper::TABLE3;
    let _ = writeln!(
        s,
        "mitigation 95% CI over both tie rules: {}; paper: {} (x̄1 = {}, s1² = {}, x̄2 = {}, s2² = {}; its risk index is on a different scale)",
        ci(Interval {
            low: cl.low.min(cm.low),
            high: cl.high.max(cm.high)
        }),
        ci(p.ci),
        p.mitigated.mean,
        p.mitigated.variance,
        p.unmitigated.mean,
        p.unmitigated.variance
    );
    s
}

/// `table3_summary.csv`: one row per group, the intervals on the unmitigated groups' rows.
fn summary_csv(st: &MitigationStats) -> String {
    let mut sum = String::from("group,n,mean,variance,ci_low,ci_high\n");
    let g = st.mitigated;
    let _ = writeln!(sum, "mitigated,{},{},{},,", g.n, g.mean, g.variance);
    for (name, g, ci) in [
        (
            "unmitigated_least_risk_tie",
            st.unmitigated_least,
            st.ci_least,
        ),
        ("unmitigated_most_risk_tie", st.unmitigated_most, st.ci_most),
    ] {
        let _ = writeln!(
            sum,
            "{name},{},{},{},{},{}",
            g.n, g.mean, g.variance, ci.low, ci.high
        );
    }
    sum
}

/// Fig. 13: the three risk indices per pattern.
fn figure(samples: &[MitigationSample]) -> Result<Vec<u8>, crate::render::RenderError> {
    let series = |name: &str, f: fn(&MitigationSample) -> f64| Series {
        label: name.to_string(),
        points: samples
            .iter()
            .enumerate()
            .map(|(i, m)| ((i + 1) as f64, f(m)))
            .collect(),
    };
    line_plot(
        "Fig. 13: risk index, risk-based vs distance-only paths",
        "urban pattern",
        "risk index",
        &[
            series("risk-based (mitigated)", |m| m.mitigated),
            series("distance-only, least-risk tie", |m| m.unmitigated_least),
            series("distance-only, most-risk tie", |m| m.unmitigated_most),
        ],
        Scale::Linear,
        Scale::Linear,
    )
}
