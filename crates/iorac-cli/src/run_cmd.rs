//! `iorac run`: simulates one scenario file (every feedback variant, after the warm-up if it
//! has one) and writes `timeseries.csv`, `summary.json` (settings, the generic figures of
//! merit, the case study's figures and claims) and the figures (PNG, SVG).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::error::CliError;
use crate::pipeline::{begin, check_output_dir, prepare, run_and_finish};

/// The `--help` text of `iorac run`.
pub const LONG_ABOUT: &str = "\
Simulate one scenario (a TOML file; the schema is in the README, section 'Scenario files',
and every scenario of scenarios/ is an example) and write its outputs into --out DIR:

  timeseries.csv   every output.csv_stride-th plant sample: shared columns t, r.<joint>..,
                   rdot.<joint>.., [w.<motor>..], [u_user.<name>..], then per feedback variant
                   <variant>.q.<joint>.., <variant>.qdot.<joint>.., [<variant>.q_hat..],
                   <variant>.p_hat.<block>.<parameter>.., <variant>.u.<motor>..,
                   <variant>.u_b.<motor>.., [<variant>.residual], [<variant>.est.<quantity>..]
  summary.json     settings, seeds, generic figures of merit, the case study's figures of
                   merit and claims with verdicts
  <name>.png/.svg  the case study's figure (if the scenario has an [analysis]) and
                   <name>_overview: every variant overlaid (errors, parameters, commands)

The plant is integrated by RK4 at timing.sim_rate_hz with its inputs held over each step; the
controller runs at timing.control_rate_hz (on the 1-based samples n = k, 2k, ...) with a
zero-order hold; the disturbance is added to the motor command at every step. Closed chains
([[closures]] models) are simulated by constrained dynamics and controlled on their independent
coordinates. Every check of the scenario happens before the simulation starts. A progress bar
is shown when stderr is a terminal. Errors are one line 'error: ...' on stderr (exit code 1).";

/// Arguments of `iorac run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Output directory (created if missing; files in it are overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the scenario's base seed (each seeded signal draws from seed + its seed_offset).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run up to N feedback variants in parallel (results are identical to N = 1).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `iorac run`, printing what was written and the claims' verdicts to `stdout`.
pub fn run(args: &RunArgs, stdout: &mut impl Write) -> Result<(), CliError> {
    let start = std::time::Instant::now();
    let prepared = prepare(&args.scenario, args.seed, args.out.clone(), ".".into())?;
    check_output_dir(&args.out)?;
    let prepared = [prepared];
    begin(&prepared)?;
    let finished = run_and_finish(&prepared, args.jobs, args.quiet)?
        .into_iter()
        .next()
        .ok_or_else(|| CliError::input("run", "no result"))?;
    let prepared = &prepared[0];
    if let Some(e) = CliError::failed(&finished.failures) {
        return Err(e);
    }
    let d = &prepared.description;
    let w = CliError::Output;
    writeln!(
        stdout,
        "{}: {} run(s), {} s simulated, wall {:.1} s; outputs in {}",
        d.name(),
        d.controller.variants.len(),
        d.timing.duration_s,
        start.elapsed().as_secs_f64(),
        args.out.display()
    )
    .map_err(w)?;
    for c in &finished.claims {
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
