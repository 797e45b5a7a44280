//! `riskroute experiment <table1|table2|table3|table4|scaling>`: the paper's experiments. Tables
//! (ours beside the paper's) on stdout, CSV and PNG plots into `--out`, progress bars on stderr
//! (hidden when stderr is not a terminal).

use super::io::OutputSet;
use super::scenario_input::{self, Loaded};
use super::{ClassExt, ExitClass};
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use riskroute::city::synthetic::SyntheticParams;
use riskroute::experiment::plot::{line_plot, Scale, Series};
use riskroute::experiment::run::{
    mitigation, run_all, run_planner, summarise, table2, Planner, PlannerConfig, Run, PAPER_MOVES,
};
use riskroute::experiment::stats::{mean, mitigation_ci, variance, Z95};
use riskroute::experiment::{paper, patterns};
use riskroute::grid::{GridSpec, Voxel};
use riskroute::planner::aco::AcoParams;
use riskroute::planner::eda::EdaParams;
use riskroute::planner::fra::FraParams;
use riskroute::planner::Moves;
use riskroute::render::{render_paths, LabelledPath, LayerView};
use riskroute::risk::build::build_risk_map;
use riskroute::risk::RiskMap;
use riskroute::scenario::CitySource;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Which experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExperimentName {
    /// Table 1: Dijkstra, ACO, EDA-RA*, EDA-FRA* on the scenario's city.
    Table1,
    /// Table 2 / Fig. 12: paths planned on partial risk models, evaluated on the full map.
    Table2,
    /// Table 3 / Fig. 13: risk-based vs distance-only Dijkstra on random urban patterns.
    Table3,
    /// Table 4 / Fig. 14: Dijkstra, EDA-RA*, EDA-FRA* on the random patterns.
    Table4,
    /// Time and cost ratio of the planners at 100, 50, 25 and 10 m cells.
    Scaling,
}

/// Flags of `experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment.
    #[arg(value_enum)]
    pub name: ExperimentName,
    /// Random urban patterns (table3, table4).
    #[arg(long, default_value_t = 100)]
    pub patterns: usize,
    /// Master seed: the patterns and the stochastic planners derive from it.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder for CSV and PNG files (created; files in it are replaced atomically).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Base scenario (default: the embedded paper case). table3/table4/scaling need a
    /// synthetic city.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Cell sizes for `scaling`, metres (must divide the scenario's extent).
    #[arg(long, value_delimiter = ',', default_values_t = vec![100.0, 50.0, 25.0, 10.0])]
    pub cells: Vec<f64>,
    /// Planner parameters.
    #[command(flatten)]
    pub planner: PlannerFlags,
}

/// Planner parameters (defaults: the library's, see `src/experiment/README.md`).
#[derive(Debug, Args, Clone, Default)]
pub struct PlannerFlags {
    /// Move set of every planner: eq21 = the paper's Eq. 21 graph (corner cutting allowed), as
    /// the paper's experiments use it; safe = a move only when its whole bounding box is free
    /// (the default of `plan`) [default eq21].
    #[arg(long, value_parser = super::plan::choice::<Moves>())]
    pub moves: Option<Moves>,
    /// EDA-RA*: masks per generation [default 30].
    #[arg(long)]
    pub eda_population: Option<usize>,
    /// EDA-RA*: generations [default 12].
    #[arg(long)]
    pub eda_iterations: Option<usize>,
    /// EDA (both): dominant fraction of the population [default 0.2].
    #[arg(long)]
    pub eda_dominant: Option<f64>,
    /// EDA (both): learning rate of Eq. 23 [default 0.3].
    #[arg(long)]
    pub eda_lrate: Option<f64>,
    /// EDA (both): initial p of the most promising voxels [default 0.95].
    #[arg(long)]
    pub eda_p_max: Option<f64>,
    /// EDA (both): initial p floor [default 0.02].
    #[arg(long)]
    pub eda_p_min: Option<f64>,
    /// EDA (both): exponent on the risk-rank score of the initial p [default 1].
    #[arg(long)]
    pub eda_risk_exponent: Option<f64>,
    /// EDA (both): corridor half-width of the initial p, × OD length (0 = off) [default 0.5].
    #[arg(long)]
    pub eda_corridor: Option<f64>,
    /// EDA-FRA*: masks per generation of its EDA stage [default 10].
    #[arg(long)]
    pub fra_population: Option<usize>,
    /// EDA-FRA*: generations of its EDA stage [default 3].
    #[arg(long)]
    pub fra_iterations: Option<usize>,
    /// EDA-FRA*: clusters k [default 2].
    #[arg(long)]
    pub fra_k: Option<usize>,
    /// EDA-FRA*: deviation threshold ε [default 0.2].
    #[arg(long)]
    pub fra_epsilon: Option<f64>,
    /// EDA-FRA*: weight w on the heuristic distance of Eq. 25, h = w·f·d [default 0.25].
    #[arg(long)]
    pub fra_weight: Option<f64>,
    /// ACO: ants per iteration [default 40].
    #[arg(long)]
    pub aco_ants: Option<usize>,
    /// ACO: iterations [default 60].
    #[arg(long)]
    pub aco_iterations: Option<usize>,
    /// ACO: evaporation rate ρ [default 0.1].
    #[arg(long)]
    pub aco_evaporation: Option<f64>,
    /// ACO: pheromone exponent α [default 1].
    #[arg(long)]
    pub aco_alpha: Option<f64>,
    /// ACO: risk-desirability exponent β [default 2].
    #[arg(long)]
    pub aco_beta: Option<f64>,
}

impl PlannerFlags {
    /// The planner configuration with the flags applied over the defaults.
    pub fn config(&self, seed: u64) -> Result<PlannerConfig> {
        let mut eda = EdaParams::default();
        let mut fra = FraParams::default();
        let mut aco = AcoParams::default();
        macro_rules! set {
            ($flag:expr => $($target:expr),+) => {
                if let Some(v) = $flag {
                    $($target = v;)+
                }
            };
        }
        set!(self.eda_population => eda.population);
        set!(self.eda_iterations => eda.iterations);
        set!(self.eda_dominant => eda.dominant_fraction, fra.eda.dominant_fraction);
        set!(self.eda_lrate => eda.learning_rate, fra.eda.learning_rate);
        set!(self.eda_p_max => eda.p_max, fra.eda.p_max);
        set!(self.eda_p_min => eda.p_min, fra.eda.p_min);
        set!(self.eda_risk_exponent => eda.risk_exponent, fra.eda.risk_exponent);
        set!(self.eda_corridor => eda.corridor_width, fra.eda.corridor_width);
        set!(self.fra_population => fra.eda.population);
        set!(self.fra_iterations => fra.eda.iterations);
        set!(self.fra_k => fra.k);
        set!(self.fra_epsilon => fra.epsilon);
        set!(self.fra_weight => fra.heuristic_weight);
        set!(self.aco_ants => aco.ants);
        set!(self.aco_iterations => aco.iterations);
        set!(self.aco_evaporation => aco.evaporation);
        set!(self.aco_alpha => aco.alpha);
        set!(self.aco_beta => aco.beta);
        eda.validate().class(ExitClass::BadInput)?;
        fra.validate().class(ExitClass::BadInput)?;
        aco.validate().class(ExitClass::BadInput)?;
        Ok(PlannerConfig {
            eda,
            fra,
            aco,
            seed,
            moves: self.moves.unwrap_or(PAPER_MOVES),
        })
    }
}

/// Run `experiment`.
pub fn run(args: ExperimentArgs) -> Result<()> {
    let cfg = args.planner.config(args.seed)?;
    let loaded = scenario_input::load(args.scenario.as_deref(), None)?;
    let mut out = OutputSet::new();
    let moves = match cfg.moves {
        Moves::Eq21 => "moves: eq21 (the paper's Eq. 21 graph, corner cutting allowed; --moves safe for the corner-safe graph)",
        Moves::Safe => "moves: safe (a move only when its whole bounding box is free; the paper's graph is --moves eq21)",
    };
    let text = match args.name {
        ExperimentName::Table1 => table1(&loaded, &cfg, &mut out)?,
        ExperimentName::Table2 => table2_cmd(&loaded, cfg.moves, &mut out)?,
        ExperimentName::Table3 => table3(&loaded, &args, cfg.moves, &mut out)?,
        ExperimentName::Table4 => table4(&loaded, &args, &cfg, &mut out)?,
        ExperimentName::Scaling => scaling(&loaded, &args, &cfg, &mut out)?,
    };
    print!("{moves}\n{text}");
    if let Some(dir) = &args.out {
        out.commit(dir)?;
        println!(
            "wrote {} files to {}: {}",
            out.names().count(),
            dir.display(),
            out.names().collect::<Vec<_>>().join(", ")
        );
    }
    Ok(())
}

fn bar(len: usize, what: &str) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let pb = ProgressBar::with_draw_target(Some(len as u64), target);
    pb.set_style(
        ProgressStyle::with_template(
            "{msg:>10} [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

fn synthetic_base(loaded: &Loaded) -> Result<SyntheticParams> {
    match &loaded.scenario.city {
        CitySource::Synthetic(p) => Ok(p.clone()),
        CitySource::Files(_) => Err(anyhow::anyhow!(
            "{}: this experiment generates random urban patterns and needs a synthetic city ([city] source = \"synthetic\")",
            loaded.source_name
        ))
        .class(ExitClass::BadInput),
    }
}

fn polyline(grid: &GridSpec, path: &[Voxel]) -> Vec<(f64, f64)> {
    path.iter()
        .map(|v| grid.column_centroid(v.i, v.j))
        .collect()
}

fn pct(x: f64) -> String {
    format!("{:.2}%", 100.0 * x)
}

fn note_list(runs: &[Run]) -> String {
    let mut s = String::new();
    for r in runs {
        if let Some(st) = &r.stats {
            for n in &st.notes {
                let _ = writeln!(s, "note ({}): {n}", r.planner.label());
            }
        }
    }
    s
}

const TABLE1_PLANNERS: [Planner; 4] = [
    Planner::Dijkstra,
    Planner::Aco,
    Planner::EdaRa,
    Planner::EdaFra,
];
const TABLE4_PLANNERS: [Planner; 3] = [Planner::Dijkstra, Planner::EdaRa, Planner::EdaFra];

fn table1(loaded: &Loaded, cfg: &PlannerConfig, out: &mut OutputSet) -> Result<String> {
    let map = build_risk_map(&loaded.airspace, &loaded.city, &loaded.scenario.risk);
    let (start, goal) = loaded.scenario.route();
    let q = cfg.query(start, goal);
    let pb = bar(TABLE1_PLANNERS.len(), "table1");
    let mut runs = Vec::new();
    for p in TABLE1_PLANNERS {
        pb.set_message(p.label());
        runs.push(run_planner(p, &map.grid, &map.total, &q, cfg).class(ExitClass::NoPlan)?);
        pb.inc(1);
    }
    pb.finish_and_clear();
    let d = &runs[0];
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 1 — {} ({}×{}×{}), {start} → {goal}, seed {}; ours vs paper (MATLAB)",
        loaded.scenario.name, map.grid.nx, map.grid.ny, map.grid.nz, cfg.seed
    );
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
    let pap = |i: usize| {
        let t = paper::TABLE1;
        let g = |r: (&str, f64, f64, f64)| [r.1, r.2, r.3][i];
        [g(t[0]), g(t[1]), g(t[2]), g(t[3])]
    };
    row(&mut s, "risk index (ours)", ours(&|r| r.risk_index), &|x| {
        format!("{x:.3}")
    });
    row(&mut s, "risk index (paper)", pap(0), &|x| format!("{x:.2}"));
    row(
        &mut s,
        "distance km (ours)",
        ours(&|r| r.distance_km),
        &|x| format!("{x:.2}"),
    );
    row(&mut s, "distance km (paper)", pap(1), &|x| {
        format!("{x:.2}")
    });
    row(&mut s, "time s (ours)", ours(&|r| r.time_s), &|x| {
        format!("{x:.4}")
    });
    row(&mut s, "time s (paper)", pap(2), &|x| format!("{x:.2}"));
    row(
        &mut s,
        "voxels expanded (ours)",
        ours(&|r| r.expanded as f64),
        &|x| format!("{x:.0}"),
    );
    let _ = writeln!(
        s,
        "EDA-RA* final masks: mean open share {:.3}; EDA-FRA* best mask open share {:.3}; expanded by Dijkstra {}",
        runs[2].stats.as_ref().map_or(0.0, |s| s.mean_open_share),
        runs[3].stats.as_ref().map_or(0.0, |s| s.best_open_share),
        d.expanded
    );
    s.push_str(&note_list(&runs));
    let mut csv = String::from(
        "planner,risk_index,cost,distance_km,time_s,expanded,cost_ratio,distance_ratio,time_ratio,mean_open_share,voxels\n",
    );
    for r in &runs {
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
            r.stats.as_ref().map_or(0.0, |s| s.mean_open_share),
            r.path.len()
        );
    }
    out.add("table1.csv", csv);
    let paths: Vec<LabelledPath> = runs
        .iter()
        .enumerate()
        .map(|(n, r)| (r.planner.label(), polyline(&map.grid, &r.path), n))
        .collect();
    out.add(
        "fig11_planners.png",
        render_paths(
            &map,
            &map.total,
            LayerView::MaxProjection,
            "Table 1: paths of the four planners (top view)",
            &loaded.city,
            &paths,
            "C_total (max over layers)",
        )?,
    );
    Ok(s)
}

fn table2_cmd(loaded: &Loaded, moves: Moves, out: &mut OutputSet) -> Result<String> {
    let map = build_risk_map(&loaded.airspace, &loaded.city, &loaded.scenario.risk);
    let (start, goal) = loaded.scenario.route();
    let rows = table2(&map, start, goal, moves).class(ExitClass::NoPlan)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 2 — {}: paths planned (exact Dijkstra) on partial risk models, evaluated on the full map",
        loaded.scenario.name
    );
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
        let pap = paper::TABLE2[n.saturating_sub(1)];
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
            pap.1,
            pap.2,
            format!("{:?}", r.per_layer)
        );
    }
    let _ = writeln!(
        s,
        "paper ratios to Path1: Path2 76.32% / 122.32%, Path3 70.38% / 119.88%, Path4 67.90% / 114.08% (risk / distance)"
    );
    let mut csv = String::from(
        "path,fatality_weight,property_weight,noise_weight,risk_index,distance_km,risk_ratio,distance_ratio,fatality_part,property_part,noise_part,voxels_per_layer\n",
    );
    for r in &rows {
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
    out.add("table2.csv", csv);
    let labels = [
        "Path1 distance",
        "Path1 most-risk tie",
        "Path2 fatality",
        "Path3 fat.+prop.",
        "Path4 all",
    ];
    let paths: Vec<LabelledPath> = rows
        .iter()
        .enumerate()
        .filter(|(n, _)| *n != 1)
        .map(|(n, r)| (labels[n], polyline(&map.grid, &r.path), n))
        .collect();
    out.add(
        "fig12_paths.png",
        render_paths(
            &map,
            &map.total,
            LayerView::MaxProjection,
            "Fig. 12: paths for the four risk models (top view)",
            &loaded.city,
            &paths,
            "C_total (max over layers)",
        )?,
    );
    Ok(s)
}

struct PatternMap {
    map: RiskMap,
    start: Voxel,
    goal: Voxel,
    params: SyntheticParams,
}

fn pattern_map(loaded: &Loaded, base: &SyntheticParams, seed: u64, i: usize) -> PatternMap {
    let (start, goal) = loaded.scenario.route();
    let params = patterns::pattern(base, seed, i);
    let (_, map) = patterns::build_map(
        &loaded.scenario,
        &loaded.scenario.grid,
        &params,
        &loaded.scenario.risk,
        &[(start.i, start.j), (goal.i, goal.j)],
    );
    PatternMap {
        map,
        start,
        goal,
        params,
    }
}

fn check_patterns(n: usize) -> Result<()> {
    if n == 0 {
        bail!(super::classify(
            anyhow::anyhow!("--patterns 0: need at least one pattern"),
            ExitClass::BadInput
        ));
    }
    Ok(())
}

fn table3(
    loaded: &Loaded,
    args: &ExperimentArgs,
    moves: Moves,
    out: &mut OutputSet,
) -> Result<String> {
    check_patterns(args.patterns)?;
    let base = synthetic_base(loaded)?;
    let pb = bar(args.patterns, "table3");
    let mut csv = String::from(
        "pattern,synthetic_seed,west_density,east_density,mitigated,unmitigated_least_risk_tie,unmitigated_most_risk_tie,mitigation_least,mitigation_most,mitigated_km,shortest_km\n",
    );
    let mut samples = Vec::new();
    for i in 0..args.patterns {
        let pm = pattern_map(loaded, &base, args.seed, i);
        let m = mitigation(&pm.map.grid, &pm.map.total, pm.start, pm.goal, moves)
            .class(ExitClass::NoPlan)?;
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
        pb.inc(1);
    }
    pb.finish_and_clear();
    let g1: Vec<f64> = samples.iter().map(|m| m.mitigated).collect();
    let gl: Vec<f64> = samples.iter().map(|m| m.unmitigated_least).collect();
    let gm: Vec<f64> = samples.iter().map(|m| m.unmitigated_most).collect();
    let (ll, lh) = mitigation_ci(&g1, &gl, Z95);
    let (ml, mh) = mitigation_ci(&g1, &gm, Z95);
    let n = samples.len();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 3 — {n} random urban patterns (seed {}), risk-based vs distance-only Dijkstra, risk index on each pattern's map",
        args.seed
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
        "sample mean",
        mean(&g1),
        mean(&gl),
        mean(&gm)
    );
    let _ = writeln!(
        s,
        "| {:<26} | {:>16.4} | {:>28.4} | {:>28.4} |",
        "sample variance",
        variance(&g1),
        variance(&gl),
        variance(&gm)
    );
    let _ = writeln!(
        s,
        "| {:<26} | {:>16} | {:>28} | {:>28} |",
        "95% CI of mitigation",
        "",
        format!("[{}, {}]", pct(ll), pct(lh)),
        format!("[{}, {}]", pct(ml), pct(mh))
    );
    let _ = writeln!(
        s,
        "mitigation 95% CI over both tie rules: [{}, {}]; paper: [{}, {}] (x̄1 = {}, s1² = {}, x̄2 = {}, s2² = {}; its risk index is on a different scale)",
        pct(ll.min(ml)),
        pct(lh.max(mh)),
        pct(paper::TABLE3_CI.0),
        pct(paper::TABLE3_CI.1),
        paper::TABLE3_MITIGATED.0,
        paper::TABLE3_MITIGATED.1,
        paper::TABLE3_UNMITIGATED.0,
        paper::TABLE3_UNMITIGATED.1
    );
    out.add("table3.csv", csv);
    let mut sum = String::from("group,n,mean,variance,ci_low,ci_high\n");
    let _ = writeln!(sum, "mitigated,{n},{},{},,", mean(&g1), variance(&g1));
    let _ = writeln!(
        sum,
        "unmitigated_least_risk_tie,{n},{},{},{ll},{lh}",
        mean(&gl),
        variance(&gl)
    );
    let _ = writeln!(
        sum,
        "unmitigated_most_risk_tie,{n},{},{},{ml},{mh}",
        mean(&gm),
        variance(&gm)
    );
    out.add("table3_summary.csv", sum);
    let series = |v: &[f64], name: &str| -> Series {
        (
            name.to_string(),
            v.iter()
                .enumerate()
                .map(|(i, &x)| ((i + 1) as f64, x))
                .collect(),
        )
    };
    out.add(
        "fig13_mitigation.png",
        line_plot(
            "Fig. 13: risk index, risk-based vs distance-only paths",
            "urban pattern",
            "risk index",
            &[
                series(&g1, "risk-based (mitigated)"),
                series(&gl, "distance-only, least-risk tie"),
                series(&gm, "distance-only, most-risk tie"),
            ],
            Scale::Linear,
            Scale::Linear,
        )?,
    );
    Ok(s)
}

fn summary_table(s: &mut String, runs: &[Vec<Run>]) {
    let sums = summarise(runs);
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
}

fn table4(
    loaded: &Loaded,
    args: &ExperimentArgs,
    cfg: &PlannerConfig,
    out: &mut OutputSet,
) -> Result<String> {
    check_patterns(args.patterns)?;
    let base = synthetic_base(loaded)?;
    let pb = bar(args.patterns, "table4");
    let mut all: Vec<Vec<Run>> = Vec::new();
    let mut csv = String::from(
        "pattern,planner,cost,risk_index,distance_km,time_s,expanded,cost_ratio,distance_ratio,mean_open_share,best_open_share,infeasible_masks,notes\n",
    );
    for i in 0..args.patterns {
        let pm = pattern_map(loaded, &base, args.seed, i);
        let q = cfg.query(pm.start, pm.goal);
        let c = PlannerConfig {
            seed: args.seed.wrapping_add(i as u64),
            ..*cfg
        };
        let runs = run_all(&TABLE4_PLANNERS, &pm.map.grid, &pm.map.total, &q, &c)
            .class(ExitClass::NoPlan)?;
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
        pb.inc(1);
    }
    pb.finish_and_clear();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 4 — {} random urban patterns (seed {}), ratios to risk-based Dijkstra on each pattern",
        all.len(),
        args.seed
    );
    summary_table(&mut s, &all);
    let _ = writeln!(s, "paper (MATLAB):");
    for (name, c, csd, d, dsd, t, tr) in paper::TABLE4 {
        let _ = writeln!(
            s,
            "| {:<9} | {:>10} | {:>8} | {:>10} | {:>8} | {:>11.2} | {:>9} |",
            name,
            pct(c),
            pct(csd),
            pct(d),
            pct(dsd),
            t,
            pct(tr)
        );
    }
    let sums = summarise(&all);
    let _ = writeln!(
        s,
        "quality bars: EDA-RA* mean cost ratio {} ≤ 102.76%: {}; EDA-FRA* {} ≤ 105.47%: {}; EDA-RA* final-mask open share {:.3} (max {:.3}) ≤ 0.5: {}",
        pct(sums[1].cost_ratio_mean),
        if sums[1].cost_ratio_mean <= 1.0276 { "met" } else { "NOT met" },
        pct(sums[2].cost_ratio_mean),
        if sums[2].cost_ratio_mean <= 1.0547 { "met" } else { "NOT met" },
        sums[1].open_share_mean,
        sums[1].open_share_max,
        if sums[1].open_share_max <= 0.5 { "met" } else { "NOT met" },
    );
    out.add("table4.csv", csv);
    let mut sc = String::from(
        "planner,cost_ratio_mean,cost_ratio_sd,cost_ratio_max,distance_ratio_mean,distance_ratio_sd,time_mean_s,time_ratio,expanded_mean,open_share_mean,open_share_max,noted_runs,below_exact\n",
    );
    for x in &sums {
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
    out.add("table4_summary.csv", sc);
    let series = |f: &dyn Fn(&Run) -> f64| -> Vec<Series> {
        (0..TABLE4_PLANNERS.len())
            .map(|p| {
                (
                    TABLE4_PLANNERS[p].label().to_string(),
                    all.iter()
                        .enumerate()
                        .map(|(i, r)| ((i + 1) as f64, f(&r[p])))
                        .collect(),
                )
            })
            .collect()
    };
    out.add(
        "fig14a_cost.png",
        line_plot(
            "Fig. 14(a): total risk cost per urban pattern",
            "urban pattern",
            "total risk cost (Eq. 24)",
            &series(&|r| r.cost),
            Scale::Linear,
            Scale::Linear,
        )?,
    );
    out.add(
        "fig14b_distance.png",
        line_plot(
            "Fig. 14(b): total distance per urban pattern",
            "urban pattern",
            "distance (km)",
            &series(&|r| r.distance_km),
            Scale::Linear,
            Scale::Linear,
        )?,
    );
    Ok(s)
}

fn scaling(
    loaded: &Loaded,
    args: &ExperimentArgs,
    cfg: &PlannerConfig,
    out: &mut OutputSet,
) -> Result<String> {
    let base = synthetic_base(loaded)?;
    let sc = &loaded.scenario;
    let (s0, g0) = sc.route();
    let pb = bar(args.cells.len(), "scaling");
    let mut rows: Vec<(f64, GridSpec, Vec<Run>)> = Vec::new();
    for &cell in &args.cells {
        pb.set_message(format!("{cell} m"));
        let grid = GridSpec::from_extent(
            sc.grid.x_m(),
            sc.grid.y_m(),
            cell,
            sc.grid.l_z_m,
            sc.ceiling_m,
            sc.memory_budget_mib,
        )
        .map_err(|e| anyhow::anyhow!("--cells {cell}: {e}"))
        .class(ExitClass::BadInput)?;
        let scale = |v: Voxel| {
            let (x, y) = sc.grid.column_centroid(v.i, v.j);
            Voxel::new(
                ((x / cell) as usize).min(grid.nx - 1),
                ((y / cell) as usize).min(grid.ny - 1),
                v.k.min(grid.nz - 1),
            )
        };
        let (start, goal) = (scale(s0), scale(g0));
        let (_, map) = patterns::build_map(
            sc,
            &grid,
            &base,
            &sc.risk,
            &[(start.i, start.j), (goal.i, goal.j)],
        );
        let q = cfg.query(start, goal);
        let runs =
            run_all(&TABLE4_PLANNERS, &grid, &map.total, &q, cfg).class(ExitClass::NoPlan)?;
        rows.push((cell, grid, runs));
        pb.inc(1);
    }
    pb.finish_and_clear();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Scaling — {} area, default synthetic city, seed {}: time and cost ratio against grid size",
        sc.name, args.seed
    );
    let _ = writeln!(
        s,
        "| {:>6} | {:>14} | {:>10} | {:>11} | {:>11} | {:>11} | {:>10} | {:>10} | {:>10} | {:>10} |",
        "cell m", "grid", "voxels", "Dijkstra s", "EDA-RA* s", "EDA-FRA* s", "RA* cost", "FRA* cost", "RA* open", "FRA* open"
    );
    let _ = writeln!(s, "|{}|", "-".repeat(134));
    let mut csv = String::from(
        "cell_m,nx,ny,nz,voxels,planner,cost,cost_ratio,distance_km,time_s,time_ratio,expanded,mean_open_share,notes\n",
    );
    for (cell, g, runs) in &rows {
        let d = &runs[0];
        let open = |r: &Run| r.stats.as_ref().map_or(0.0, |s| s.mean_open_share);
        let _ = writeln!(
            s,
            "| {:>6} | {:>14} | {:>10} | {:>11.4} | {:>11.4} | {:>11.4} | {:>10} | {:>10} | {:>10.3} | {:>10.3} |",
            cell,
            format!("{}×{}×{}", g.nx, g.ny, g.nz),
            g.len(),
            d.time_s,
            runs[1].time_s,
            runs[2].time_s,
            pct(runs[1].cost / d.cost),
            pct(runs[2].cost / d.cost),
            open(&runs[1]),
            open(&runs[2])
        );
        for r in runs {
            let _ = writeln!(
                csv,
                "{cell},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
                g.nx,
                g.ny,
                g.nz,
                g.len(),
                r.planner.label(),
                r.cost,
                r.cost / d.cost,
                r.distance_km,
                r.time_s,
                r.time_s / d.time_s,
                r.expanded,
                open(r),
                r.stats
                    .as_ref()
                    .map(|s| s.notes.join("; "))
                    .unwrap_or_default()
            );
        }
        s.push_str(&note_list(runs));
    }
    let faster: Vec<String> = rows
        .iter()
        .flat_map(|(cell, _, runs)| {
            runs[1..]
                .iter()
                .filter(|r| r.time_s < runs[0].time_s)
                .map(move |r| format!("{} at {cell} m", r.planner.label()))
        })
        .collect();
    let _ = writeln!(
        s,
        "metaheuristics faster than exact Dijkstra: {}",
        if faster.is_empty() {
            "none at these sizes".to_string()
        } else {
            faster.join(", ")
        }
    );
    out.add("scaling.csv", csv);
    let series = |f: &dyn Fn(&Run, &Run) -> f64| -> Vec<Series> {
        (0..TABLE4_PLANNERS.len())
            .map(|p| {
                (
                    TABLE4_PLANNERS[p].label().to_string(),
                    rows.iter()
                        .map(|(_, g, r)| (g.len() as f64, f(&r[p], &r[0])))
                        .collect(),
                )
            })
            .collect()
    };
    let pos = rows
        .iter()
        .all(|(_, _, r)| r.iter().all(|x| x.time_s > 0.0));
    if pos && !rows.is_empty() {
        out.add(
            "scaling_time.png",
            line_plot(
                "Planner time against grid size",
                "voxels",
                "time (s)",
                &series(&|r, _| r.time_s),
                Scale::Log,
                Scale::Log,
            )?,
        );
        out.add(
            "scaling_cost.png",
            line_plot(
                "Cost ratio to Dijkstra against grid size",
                "voxels",
                "cost / Dijkstra cost",
                &series(&|r, d| r.cost / d.cost),
                Scale::Log,
                Scale::Linear,
            )?,
        );
    }
    Ok(s)
}
