//! The `riskroute` binary: flags and glue over the library. Owns exit codes only.

mod app;
mod cli;

use clap::error::ErrorKind;
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => return usage_error(e),
    };
    app::init_logging(args.verbose);
    // A panic is a bug: one line, exit 1 (not Rust's 101). Panics the OSM reader catches inside
    // its decoder (reported as a malformed file) stay quiet.
    std::panic::set_hook(Box::new(|info| {
        if !riskroute::city::osm::in_guarded_decode() {
            let msg = info.to_string().replace('\n', " ");
            eprintln!("riskroute: error: internal error (a bug, please report it): {msg}");
        }
    }));
    let result = match std::panic::catch_unwind(|| app::run(args)) {
        Ok(r) => r,
        Err(_) => return ExitCode::from(1),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // One line: the outermost context first, then the causes.
            let msg = format!("{err:#}").replace('\n', " ");
            eprintln!("riskroute: error: {msg}");
            ExitCode::from(app::exit_code(&err))
        }
    }
}

/// clap's errors on one line like every other error (exit 2); help and version print as usual.
fn usage_error(e: clap::Error) -> ExitCode {
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.to_string();
    let msg: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .map(|l| l.strip_prefix("error: ").unwrap_or(l))
        .collect();
    eprintln!("riskroute: error: {} (see riskroute --help)", msg.join(" "));
    ExitCode::from(2)
}
