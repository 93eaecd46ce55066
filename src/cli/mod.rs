//! Command-line front end: parse, dispatch, print. Errors are printed as one message and a
//! non-zero exit status; nothing here panics on bad input.

mod bench;
mod impact;
mod study;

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
    /// Prepare a sample (spec section 4, phases 1-2) and write it to a sample file.
    Prepare(study::PrepareArgs),
    /// Drop a prepared sample from a height and measure the final height.
    Drop(study::DropArgs),
    /// Prepare and drop in one go: a scenario file or a paper test (paper:TA3b).
    Run(study::RunArgs),
    /// The built-in default: a 1500-sphere drop test writing every output (a few minutes).
    Demo(study::DemoArgs),
    /// Throughput benchmark in particle-steps per second on a settled pile or a fall.
    Bench(bench::BenchArgs),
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
        Command::Prepare(a) => study::prepare_cmd(a),
        Command::Drop(a) => study::drop_cmd(a),
        Command::Run(a) => study::run_cmd(a),
        Command::Demo(a) => study::demo_cmd(a),
        Command::Bench(a) => bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            match e.downcast_ref::<grainfall::Error>() {
                Some(grainfall::Error::Interrupted { .. }) => ExitCode::from(130),
                _ => ExitCode::from(1),
            }
        }
    }
}
