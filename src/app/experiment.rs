//! `riskroute experiment <table1|table2|table3|table4|scaling>`: the paper's experiments. The
//! library ([`riskroute::experiment`]) runs them and assembles the tables and files; this glue
//! parses the flags, draws the progress bars on stderr (hidden when stderr is not a terminal),
//! prints the tables and writes the files into `--out`.

use super::{classify, ClassExt, ExitClass};
use anyhow::Result;
use clap::{Args, ValueEnum};
use indicatif::ProgressBar;
use riskroute::experiment::run::{PlannerConfig, PAPER_MOVES};
use riskroute::experiment::{self, ExperimentError, Progress};
use riskroute::fsio::{self, OutputSet};
use riskroute::pipeline::ErrorKind;
use riskroute::planner::aco::AcoParams;
use riskroute::planner::eda::EdaParams;
use riskroute::planner::fra::FraParams;
use riskroute::planner::kind::PlannerParams;
use riskroute::planner::Moves;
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
    /// Time and cost ratio of Dijkstra, EDA-RA*, EDA-FRA* at several cell sizes (--cells).
    Scaling,
}

/// Flags of `experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment.
    #[arg(value_enum)]
    pub name: ExperimentName,
    /// Random urban patterns (table3, table4).
    #[arg(long, default_value_t = experiment::PAPER_PATTERNS)]
    pub patterns: usize,
    /// Master seed: the patterns and the stochastic planners derive from it.
    #[arg(long, default_value_t = experiment::DEFAULT_SEED)]
    pub seed: u64,
    /// Output folder for CSV and PNG files (created; files in it are replaced atomically).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Base scenario (default: the embedded paper case). table3/table4/scaling need a
    /// synthetic city.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Cell sizes for `scaling`, metres (must divide the scenario's extent).
    #[arg(long, value_delimiter = ',', default_values_t = experiment::SCALING_CELLS_M)]
    pub cells: Vec<f64>,
    /// Planner parameters.
    #[command(flatten)]
    pub planner: PlannerFlags,
}

/// Planner parameters; the defaults shown by `--help` are the library's `Default`s (see
/// `src/experiment/README.md`). The "EDA (both)" flags set EDA-RA* and EDA-FRA*'s EDA stage.
#[derive(Debug, Args, Clone)]
pub struct PlannerFlags {
    /// Move set of every planner: eq21 = the paper's Eq. 21 graph (corner cutting allowed), as
    /// the paper's experiments use it; safe = a move only when its whole bounding box is free
    /// (the default of `plan`).
    #[arg(long, value_parser = super::plan::choice::<Moves>(), default_value = PAPER_MOVES.name())]
    pub moves: Moves,
    /// EDA-RA*: masks per generation.
    #[arg(long, default_value_t = EdaParams::default().population)]
    pub eda_population: usize,
    /// EDA-RA*: generations.
    #[arg(long, default_value_t = EdaParams::default().iterations)]
    pub eda_iterations: usize,
    /// EDA (both): dominant fraction of the population.
    #[arg(long, default_value_t = EdaParams::default().dominant_fraction)]
    pub eda_dominant: f64,
    /// EDA (both): learning rate of Eq. 23.
    #[arg(long, default_value_t = EdaParams::default().learning_rate)]
    pub eda_lrate: f64,
    /// EDA (both): initial p of the most promising voxels.
    #[arg(long, default_value_t = EdaParams::default().p_max)]
    pub eda_p_max: f64,
    /// EDA (both): initial p floor.
    #[arg(long, default_value_t = EdaParams::default().p_min)]
    pub eda_p_min: f64,
    /// EDA (both): exponent on the risk-rank score of the initial p.
    #[arg(long, default_value_t = EdaParams::default().risk_exponent)]
    pub eda_risk_exponent: f64,
    /// EDA (both): corridor half-width of the initial p, × OD length (0 = off).
    #[arg(long, default_value_t = EdaParams::default().corridor_width)]
    pub eda_corridor: f64,
    /// EDA-FRA*: masks per generation of its EDA stage.
    #[arg(long, default_value_t = FraParams::default().eda.population)]
    pub fra_population: usize,
    /// EDA-FRA*: generations of its EDA stage.
    #[arg(long, default_value_t = FraParams::default().eda.iterations)]
    pub fra_iterations: usize,
    /// EDA-FRA*: clusters k.
    #[arg(long, default_value_t = FraParams::default().k)]
    pub fra_k: usize,
    /// EDA-FRA*: deviation threshold ε.
    #[arg(long, default_value_t = FraParams::default().epsilon)]
    pub fra_epsilon: f64,
    /// EDA-FRA*: weight w on the heuristic distance of Eq. 25, h = w·f·d.
    #[arg(long, default_value_t = FraParams::default().heuristic_weight)]
    pub fra_weight: f64,
    /// ACO: ants per iteration.
    #[arg(long, default_value_t = AcoParams::default().ants)]
    pub aco_ants: usize,
    /// ACO: iterations.
    #[arg(long, default_value_t = AcoParams::default().iterations)]
    pub aco_iterations: usize,
    /// ACO: evaporation rate ρ.
    #[arg(long, default_value_t = AcoParams::default().evaporation)]
    pub aco_evaporation: f64,
    /// ACO: pheromone exponent α.
    #[arg(long, default_value_t = AcoParams::default().alpha)]
    pub aco_alpha: f64,
    /// ACO: risk-desirability exponent β.
    #[arg(long, default_value_t = AcoParams::default().beta)]
    pub aco_beta: f64,
}

impl PlannerFlags {
    /// The planner configuration the flags give, checked.
    pub fn config(&self, seed: u64) -> Result<PlannerConfig> {
        let mut p = PlannerParams::default();
        p.eda.population = self.eda_population;
        p.eda.iterations = self.eda_iterations;
        p.fra.eda.population = self.fra_population;
        p.fra.eda.iterations = self.fra_iterations;
        for eda in [&mut p.eda, &mut p.fra.eda] {
            eda.dominant_fraction = self.eda_dominant;
            eda.learning_rate = self.eda_lrate;
            eda.p_max = self.eda_p_max;
            eda.p_min = self.eda_p_min;
            eda.risk_exponent = self.eda_risk_exponent;
            eda.corridor_width = self.eda_corridor;
        }
        p.fra.k = self.fra_k;
        p.fra.epsilon = self.fra_epsilon;
        p.fra.heuristic_weight = self.fra_weight;
        p.aco.ants = self.aco_ants;
        p.aco.iterations = self.aco_iterations;
        p.aco.evaporation = self.aco_evaporation;
        p.aco.alpha = self.aco_alpha;
        p.aco.beta = self.aco_beta;
        let cfg = PlannerConfig {
            params: p,
            seed,
            moves: self.moves,
        };
        cfg.validate()
            .map_err(|e| classify(e, ExitClass::BadInput))?;
        Ok(cfg)
    }
}

/// Run `experiment`.
pub fn run(args: ExperimentArgs) -> Result<()> {
    let cfg = args.planner.config(args.seed)?;
    let geo = fsio::load_scenario(args.scenario.as_deref(), None).class(ExitClass::BadInput)?;
    let mut bars = Bars::default();
    let mut progress = |p: Progress| bars.show(p);
    let report = match args.name {
        ExperimentName::Table1 => experiment::table1(&geo, &cfg, &mut progress),
        ExperimentName::Table2 => experiment::table2(&geo, cfg.moves, &mut progress),
        ExperimentName::Table3 => {
            experiment::table3(&geo, args.patterns, args.seed, cfg.moves, &mut progress)
        }
        ExperimentName::Table4 => experiment::table4(&geo, args.patterns, &cfg, &mut progress),
        ExperimentName::Scaling => experiment::scaling(&geo, &args.cells, &cfg, &mut progress),
    }
    .map_err(|e| with_flags(e, &args))?;
    print!("{}\n{}", experiment::moves_line(cfg.moves), report.text);
    if let Some(dir) = &args.out {
        let out: OutputSet = report.files.into_iter().collect();
        out.commit(dir).class(ExitClass::BadInput)?;
        println!(
            "wrote {} files to {}: {}",
            out.names().count(),
            dir.display(),
            out.names().collect::<Vec<_>>().join(", ")
        );
    }
    Ok(())
}

/// The library's error with the flag that caused it named, classed for the exit code.
fn with_flags(e: ExperimentError, args: &ExperimentArgs) -> anyhow::Error {
    let class = match e.kind() {
        ErrorKind::BadInput => ExitClass::BadInput,
        ErrorKind::NoPlan => ExitClass::NoPlan,
        ErrorKind::Safety => ExitClass::Safety,
        ErrorKind::Internal => return e.into(),
    };
    match e {
        ExperimentError::NoPatterns => {
            classify(anyhow::anyhow!("--patterns {}: {e}", args.patterns), class)
        }
        ExperimentError::Cells { cell_m, source } => {
            classify(anyhow::anyhow!("--cells {cell_m}: {source}"), class)
        }
        e => classify(e, class),
    }
}

/// The progress bar of the running experiment, drawn on stderr when it is a terminal.
#[derive(Default)]
struct Bars {
    bar: Option<ProgressBar>,
}

impl Bars {
    fn show(&mut self, p: Progress) {
        match p {
            Progress::Begin { experiment, steps } => {
                let pb = super::progress_bar(
                    steps as u64,
                    "{msg:>10} [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})",
                );
                pb.set_message(experiment.to_string());
                self.bar = Some(pb);
            }
            Progress::Step { label } => {
                if let Some(b) = &self.bar {
                    b.set_message(label.to_string());
                }
            }
            Progress::Done => {
                if let Some(b) = &self.bar {
                    b.inc(1);
                }
            }
            Progress::End => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        planner: PlannerFlags,
    }

    /// No flags give the library's defaults: the "EDA (both)" flags' one default is right for
    /// EDA-FRA*'s EDA stage too.
    #[test]
    fn no_flags_give_the_library_defaults() {
        let cli = Cli::try_parse_from(["x"]).unwrap();
        let cfg = cli.planner.config(7).unwrap();
        assert_eq!(
            cfg,
            PlannerConfig {
                seed: 7,
                ..PlannerConfig::default()
            }
        );
        assert_eq!(cfg.moves, Moves::Eq21);
        let cli = Cli::try_parse_from(["x", "--eda-lrate", "0.5", "--fra-k", "3"]).unwrap();
        let p = cli.planner.config(7).unwrap().params;
        assert_eq!((p.eda.learning_rate, p.fra.eda.learning_rate), (0.5, 0.5));
        assert_eq!(p.fra.k, 3);
        assert_eq!(p.eda.population, EdaParams::default().population);
    }
}
