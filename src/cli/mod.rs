//! Command-line front end: parse, dispatch, print. Errors are printed as one message and a
//! non-zero exit status; nothing here panics on bad input.

mod bench;
mod calibrate;
mod contact;
mod figures;
mod impact;
mod packing;
mod posterior;
mod progress;
mod render;
mod restitution;
mod scenario;
mod study;
mod sweep;
mod validate;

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
    /// A single impact of a sphere on a plate or a sphere: normal, oblique or spinning (no gravity).
    Impact(impact::ImpactArgs),
    /// Restitution against beta for sphere-plate and sphere-sphere impacts (Fig. 8).
    Restitution(restitution::RestitutionArgs),
    /// Scenario files: `init` writes a complete, commented one; `check` validates one and prints
    /// its resolved settings.
    Scenario(scenario::ScenarioArgs),
    /// Prepare a sample (spec section 4, phases 1-2) and write it to a sample file.
    Prepare(study::PrepareArgs),
    /// Drop a prepared sample from a height and measure the final height.
    Drop(study::DropArgs),
    /// Prepare and drop in one go: a scenario file or a paper test (paper:TA3b).
    Run(study::RunArgs),
    /// The built-in default: a 1500-sphere drop test writing every output (a few minutes).
    Demo(study::DemoArgs),
    /// Many drops: every sample x beta x h0 of a sweep file, resumable, in parallel.
    Sweep(sweep::SweepArgs),
    /// Merge the finished cases of a sweep folder into results.csv.
    Collect(sweep::CollectArgs),
    /// The paper's figures (PNG and SVG) from a sweep folder.
    Figures(figures::FiguresArgs),
    /// One self-contained HTML page with a sweep's tables and figures.
    Report(figures::ReportArgs),
    /// Calibrate beta: which simulated betas reproduce measured final heights.
    Calibrate(calibrate::CalibrateArgs),
    /// Chung & Ooi's (2011) eight impact benchmarks: CSV, plots, validation.json, an HTML page.
    Validate(validate::ValidateArgs),
    /// Make a sample file of a packing from another code: CSV, LAMMPS data or dump file.
    Import(packing::ImportArgs),
    /// Write a sample's spheres as CSV or a LAMMPS data file.
    Export(packing::ExportArgs),
    /// Throughput benchmark in particle-steps per second on a settled pile or a fall.
    Bench(bench::BenchArgs),
    /// Pictures of a run's spheres from its VTK snapshots: PNG frames and an animated GIF.
    Render(render::RenderArgs),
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
        Command::Restitution(a) => restitution::restitution_cmd(a),
        Command::Scenario(a) => scenario::scenario_cmd(a),
        Command::Prepare(a) => study::prepare_cmd(a),
        Command::Drop(a) => study::drop_cmd(a),
        Command::Run(a) => study::run_cmd(a),
        Command::Demo(a) => study::demo_cmd(a),
        Command::Sweep(a) => sweep::sweep_cmd(a),
        Command::Collect(a) => sweep::collect_cmd(a),
        Command::Figures(a) => figures::figures_cmd(a),
        Command::Report(a) => figures::report_cmd(a),
        Command::Calibrate(a) => calibrate::calibrate_cmd(a),
        Command::Validate(a) => validate::validate_cmd(a),
        Command::Import(a) => packing::import_cmd(a),
        Command::Export(a) => packing::export_cmd(a),
        Command::Bench(a) => bench::run(a),
        Command::Render(a) => render::render_cmd(a),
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
