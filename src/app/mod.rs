//! The command line's glue over the library: it parses flags, calls the library
//! ([`riskroute::pipeline`] for `plan` and `risk-map`, [`riskroute::link::session`] for `upload`
//! and `download`, [`riskroute::fsio`] for every file it reads or writes), maps errors to exit
//! codes ([`EXIT_CODES`]) and prints (the summaries, the progress bars). It opens no file
//! itself. The only `anyhow` in the crate is here.

pub mod batch;
pub mod check;
pub mod experiment;
pub mod extract;
pub mod plan;
pub mod report;
pub mod risk_map;
pub mod upload;

use crate::cli::{Cli, Command};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use riskroute::pipeline::ErrorKind;
use std::io::IsTerminal;

/// One exit code and what it means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExitCodeRow {
    /// The process exit code.
    pub code: u8,
    /// What it means, as `--help` prints it.
    pub meaning: &'static str,
}

const fn row(code: u8, meaning: &'static str) -> ExitCodeRow {
    ExitCodeRow { code, meaning }
}

/// Every exit code of `riskroute`: the one table `--help` (of the program and of each command)
/// is generated from, and that docs/EXIT_CODES.md describes.
pub const EXIT_CODES: &[ExitCodeRow] = &[
    row(0, "success"),
    row(1, "internal error (a bug: please report it)"),
    row(
        2,
        "bad input: scenario, file, flag or value (the message names it)",
    ),
    row(3, "no plan: start/goal blocked or unreachable"),
    row(
        4,
        "safety refusal: the mission would break the ceiling, a fence or an obstacle, \
         have more items than --max-items, or fly beyond the UAV's endurance less its reserve \
         (--allow-beyond-endurance)",
    ),
    row(
        10,
        "upload/download: no HEARTBEAT from the vehicle within --heartbeat-timeout-ms",
    ),
    row(
        11,
        "upload/download: timeout, the vehicle stopped answering after --retries re-sends",
    ),
    row(
        12,
        "upload/download: the vehicle refused (NACK); its MAV_MISSION_RESULT name is printed",
    ),
    row(
        13,
        "upload: verification failed, read-back differs (first differing item printed)",
    ),
    row(
        14,
        "upload/download: protocol error by the vehicle (e.g. ACCEPTED before the last item)",
    ),
    row(
        15,
        "upload/download: I/O error (socket, a send that sent nothing)",
    ),
    row(
        16,
        "upload: uploaded and ACCEPTED, but the read-back failed (on the vehicle, unverified)",
    ),
    row(
        17,
        "upload: the vehicle answered ERROR instead of ACCEPTED after the last item and no \
         read-back settled it: probably stored, not verified",
    ),
];

/// The "Exit codes:" section of `--help` for the codes `codes` selects.
pub fn exit_codes_help(codes: impl Fn(u8) -> bool) -> String {
    let mut s = String::from("Exit codes:");
    for r in EXIT_CODES.iter().filter(|r| codes(r.code)) {
        s.push_str(&format!("\n  {:<4}{}", r.code, r.meaning));
    }
    s
}

/// The program's `--help` section: every code.
pub fn all_exit_codes_help() -> String {
    exit_codes_help(|_| true)
}

/// Classes of failure, each with its exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitClass {
    /// Bad input (2).
    BadInput,
    /// No path (3).
    NoPlan,
    /// Safety refusal (4).
    Safety,
}

impl ExitClass {
    /// The process exit code (a row of [`EXIT_CODES`]).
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
        if let Some(e) = cause.downcast_ref::<riskroute::pipeline::PipelineError>() {
            return match e.kind() {
                ErrorKind::BadInput => ExitClass::BadInput.code(),
                ErrorKind::NoPlan => ExitClass::NoPlan.code(),
                ErrorKind::Safety => ExitClass::Safety.code(),
                ErrorKind::Internal => 1,
            };
        }
    }
    1
}

/// A progress bar of `len` steps drawn with `template` on stderr, hidden when stderr is not a
/// terminal.
pub fn progress_bar(len: u64, template: &str) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let pb = ProgressBar::with_draw_target(Some(len), target);
    pb.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb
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
        Command::Report(args) => report::run(args),
        Command::Scenario(args) => extract::run(args),
        Command::Check(args) => check::run(args),
        Command::Upload(args) => upload::run_upload(args),
        Command::Download(args) => upload::run_download(args),
        Command::Experiment(args) => experiment::run(args),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The help text has one line per code, and every code the program can exit with is in the
    /// table: the classes here and the link errors' codes.
    #[test]
    fn the_table_covers_every_exit_code() {
        let codes: Vec<u8> = EXIT_CODES.iter().map(|r| r.code).collect();
        assert!(codes.windows(2).all(|w| w[0] < w[1]), "{codes:?}");
        for c in [ExitClass::BadInput, ExitClass::NoPlan, ExitClass::Safety] {
            assert!(codes.contains(&c.code()), "{c:?}");
        }
        for c in 10..=15 {
            assert!(codes.contains(&c), "{c}");
        }
        let help = all_exit_codes_help();
        assert_eq!(help.lines().count(), EXIT_CODES.len() + 1);
        assert!(help.contains("\n  4   safety refusal"), "{help}");
        assert!(
            help.contains("\n  15  upload/download: I/O error"),
            "{help}"
        );
    }
}
