//! The `iorac` command-line tool: one subcommand per module, one place that reports errors.
//!
//! Every subcommand is a variant of [`Command`] whose arguments live in its own module,
//! together with its `run` function. `main` dispatches and prints any error as a single
//! line `error: ...` on stderr with exit code 1; clap itself reports usage errors (code 2).

mod dynamics_cmd;
mod error;
mod pipeline;
mod reproduce_cmd;
mod run_cmd;
mod states;
mod view_cmd;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::error::CliError;

/// Command line of the `iorac` binary.
#[derive(Debug, Parser)]
#[command(
    name = "iorac",
    version,
    about = "Robust adaptive control (IO-RAC) of exoskeletons: models, simulation and reproduction"
)]
struct Cli {
    /// What to do.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands, one module each.
#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate M, C, g, Slotine-Li torques and the regressor of a URDF model at given states.
    #[command(long_about = dynamics_cmd::LONG_ABOUT)]
    Dynamics(dynamics_cmd::DynamicsArgs),
    /// Simulate one scenario file: time series CSV, figures of merit (summary.json), plots.
    #[command(long_about = run_cmd::LONG_ABOUT)]
    Run(run_cmd::RunArgs),
    /// Run all scenarios of a directory and write REPORT.md (claims of the paper vs measured).
    #[command(long_about = reproduce_cmd::LONG_ABOUT)]
    Reproduce(reproduce_cmd::ReproduceArgs),
    /// Write a 3D replay (replay.html, opens in a browser) of the outputs of an earlier run.
    #[command(long_about = view_cmd::LONG_ABOUT)]
    View(view_cmd::ViewArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), CliError> = match &cli.command {
        Command::Dynamics(args) => dynamics_cmd::run(args, &mut std::io::stdout().lock()),
        Command::Run(args) => run_cmd::run(args, &mut std::io::stdout().lock()),
        Command::Reproduce(args) => {
            reproduce_cmd::run_reproduce(args, &mut std::io::stdout().lock())
        }
        Command::View(args) => view_cmd::run(args, &mut std::io::stdout().lock()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let line = iorac_dynamics::input::one_line(&e.to_string());
            let _ = writeln!(std::io::stderr(), "error: {line}");
            ExitCode::from(1)
        }
    }
}
