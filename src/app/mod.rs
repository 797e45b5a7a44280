//! Glue between the CLI and the library: the only place that uses `anyhow` and does file I/O
//! for the pipeline's inputs and outputs.

pub mod check;
pub mod city_files;
pub mod experiment;
pub mod io;
pub mod plan;
pub mod risk_map;
pub mod scenario_input;
pub mod upload;

use crate::cli::{Cli, Command};

/// Exit codes, documented in `--help` and the README.
pub const EXIT_CODES_HELP: &str = "Exit codes:
  0   success
  1   internal error (a bug: please report it)
  2   bad input: scenario, file, flag or value (the message names it)
  3   no plan: start/goal blocked or unreachable
  4   safety refusal: the mission would break the ceiling, a fence or an obstacle
  10  upload/download: no HEARTBEAT from the vehicle within --heartbeat-timeout-ms
  11  upload/download: timeout, the vehicle stopped answering after --retries re-sends
  12  upload/download: the vehicle refused (NACK); its MAV_MISSION_RESULT name is printed
  13  upload: verification failed, read-back differs (first differing item printed)
  14  upload/download: protocol error by the vehicle (e.g. ACCEPTED before the last item)
  15  upload/download: I/O error (socket, a send that sent nothing)
  16  upload: uploaded and ACCEPTED, but the read-back failed (on the vehicle, unverified)
  17  upload: the vehicle answered ERROR instead of ACCEPTED after the last item and no
      read-back settled it: probably stored, not verified";

/// Classes of failure, each with its exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(dead_code)]
pub enum ExitClass {
    /// Bad input (2).
    BadInput,
    /// No path (3).
    NoPlan,
    /// Safety refusal (4).
    Safety,
}

impl ExitClass {
    /// The process exit code.
    pub fn code(self) -> u8 {
        match self {
            ExitClass::BadInput => 2,
            ExitClass::NoPlan => 3,
            ExitClass::Safety => 4,
        }
    }
}

/// An error tagged with its exit class. Its message is the wrapped error's whole chain on one
/// line, so further context added outside it still prints naturally.
#[derive(Debug)]
pub struct Classified {
    /// The class.
    pub class: ExitClass,
    msg: String,
}

impl std::fmt::Display for Classified {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.msg)
    }
}

impl std::error::Error for Classified {}

/// Tag an error with an exit class without changing its message.
pub fn classify(err: impl Into<anyhow::Error>, class: ExitClass) -> anyhow::Error {
    let err: anyhow::Error = err.into();
    anyhow::Error::new(Classified {
        class,
        msg: format!("{err:#}"),
    })
}

/// `result.class(ExitClass::BadInput)?` tags an error with its exit class.
pub trait ClassExt<T> {
    /// Tag the error, if any.
    fn class(self, class: ExitClass) -> anyhow::Result<T>;
}

impl<T, E: Into<anyhow::Error>> ClassExt<T> for Result<T, E> {
    fn class(self, class: ExitClass) -> anyhow::Result<T> {
        self.map_err(|e| classify(e, class))
    }
}

/// The exit code of an error chain: the first class found, else 1.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    for cause in err.chain() {
        if let Some(c) = cause.downcast_ref::<Classified>() {
            return c.class.code();
        }
        if let Some(e) = cause.downcast_ref::<riskroute::link::LinkError>() {
            return e.exit_code();
        }
    }
    1
}

/// Logging to stderr, controlled by -v and RUST_LOG.
pub fn init_logging(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::RiskMap(args) => risk_map::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Check(args) => check::run(args),
        Command::Upload(args) => upload::run_upload(args),
        Command::Download(args) => upload::run_download(args),
        Command::Experiment(args) => experiment::run(args),
    }
}
