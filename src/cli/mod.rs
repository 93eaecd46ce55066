//! Command-line front end: parse, dispatch, print. Errors are printed as one message and a
//! non-zero exit status; nothing here panics on bad input.

mod impact;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// grainfall: a discrete element method simulator for granular materials (Hertz–Mindlin
/// contacts, the mass-proportional damping model of the drop-test study).
#[derive(Parser)]
#[command(name = "grainfall", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// A single normal impact of a sphere on a plate or on an identical sphere (no gravity).
    Impact(impact::ImpactArgs),
}

/// Parses the arguments and runs the command; returns the process exit status.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Impact(a) => impact::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
