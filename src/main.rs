//! The `riskroute` binary: flags and glue over the library. Owns exit codes only.

mod app;
mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    app::init_logging(args.verbose);
    match app::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // One line: the outermost context first, then the causes.
            let msg = format!("{err:#}").replace('\n', " ");
            eprintln!("riskroute: error: {msg}");
            ExitCode::from(app::exit_code(&err))
        }
    }
}
