//! `iorac run`: simulates one scenario file (the closed loop of spec arm4d.md §7.1 for every
//! feedback variant) and writes `timeseries.csv`, `summary.json` (figures of merit of
//! experiments.md §1 and the paper's claims with verdicts) and the figure panels (PNG, SVG).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use iorac_sim::experiments::{analyse, Analysis};
use iorac_sim::report::write_outputs;
use iorac_sim::runner::run_all;
use iorac_sim::scenario::Scenario;

use crate::error::CliError;

/// The `--help` text of `iorac run`.
pub const LONG_ABOUT: &str = "\
Simulate one scenario (a TOML file, see scenarios/fig2.toml and docs/cli-run.md) and write its
outputs into --out DIR:

  timeseries.csv   every sample (every output.csv_stride-th 500 Hz sample): t, r1.., rdot1..,
                   [w1..], then per feedback variant <name>.q1.., <name>.qdot1..,
                   <name>.p_hat.<block>.<parameter>.., <name>.u1.., <name>.u_b1..
  summary.json     settings, seeds, figures of merit and the paper's claims with verdicts
  <name>.png/.svg  the paper figure's panels

The plant is integrated by RK4 at timing.sim_rate_hz with the input held over each step; the
controller runs at timing.control_rate_hz (at the 1-based samples n = 2, 4, ... for 500/250 Hz)
with zero-order hold; the disturbance sample is added at every step. A progress bar is shown
when stderr is a terminal. Errors are printed as one line 'error: ...' on stderr (exit code 1).";

/// Arguments of `iorac run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Output directory (created if missing; files in it are overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the scenario's seed (reference <- SEED, disturbance <- SEED + 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run up to N feedback variants in parallel (results are identical to N = 1).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A progress bar on stderr if it is a terminal and `quiet` is false.
pub fn progress_bar(label: &str, quiet: bool) -> Option<ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(1);
    if let Ok(style) = ProgressStyle::with_template(
        "{msg:>8} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(label.to_string());
    Some(bar)
}

/// Loads, runs, analyses and writes one scenario into `out`; returns the scenario, its
/// analysis and the wall time (s).
pub fn execute(
    path: &Path,
    seed: Option<u64>,
    out: &Path,
    jobs: usize,
    quiet: bool,
) -> Result<(Scenario, Analysis, f64), CliError> {
    let start = Instant::now();
    let scenario =
        Scenario::load_with_seed(path, seed).map_err(iorac_sim::runner::RunError::from)?;
    let bar = progress_bar(&scenario.file.name, quiet);
    let report = |done: usize, total: usize| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    };
    let runs = run_all(&scenario, jobs, &report)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let analysis = analyse(&scenario, &runs)?;
    write_outputs(&scenario, &runs, &analysis, out)?;
    Ok((scenario, analysis, start.elapsed().as_secs_f64()))
}

/// Runs `iorac run`, printing what was written and the claims' verdicts to `stdout`.
pub fn run(args: &RunArgs, stdout: &mut impl Write) -> Result<(), CliError> {
    if crate::tawe_cmd::is_tawe(&args.scenario) {
        return crate::tawe_cmd::run(args, stdout);
    }
    let (scenario, analysis, wall) =
        execute(&args.scenario, args.seed, &args.out, args.jobs, args.quiet)?;
    let w = |e| CliError::Output(e);
    writeln!(
        stdout,
        "{}: {} run(s), {} s simulated, wall {:.1} s; outputs in {}",
        scenario.file.name,
        scenario.variants.len(),
        scenario.file.timing.duration_s,
        wall,
        args.out.display()
    )
    .map_err(w)?;
    for c in &analysis.claims {
        writeln!(
            stdout,
            "  [{}] {}: {}",
            if c.holds { "holds" } else { "does not hold" },
            c.id,
            c.measured
        )
        .map_err(w)?;
    }
    Ok(())
}
