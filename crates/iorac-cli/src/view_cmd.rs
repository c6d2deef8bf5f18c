//! `iorac view`: the 3D replay (`replay.html`) of the outputs of an earlier `iorac run`, and
//! the replay that `iorac run --view` writes after its outputs.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use iorac_view::{ReplayOptions, ViewError};

use crate::error::CliError;

/// The `--help` text of `iorac view`.
pub const LONG_ABOUT: &str = "\
Write OUT_DIR/replay.html, a 3D replay of the run whose outputs are in OUT_DIR (summary.json,
timeseries.csv, and events.json if present): one HTML file that opens in a browser with no
network (three.js is inside it). It shows every body of the plant (URDF visual meshes, STL or
OBJ, where the description has them; capsules between the joints otherwise), the frames, the
loop closures, the load tetrahedrons and the centres of mass moving as recorded; for every
uncertain block the estimated mass, centre of mass and inertia ellipsoid next to the true
ones, changing with p_hat; play, pause, speed and a time slider; the tracking error and the
torque of the selected joint in a plot kept in step; marks on the time line for columns
<variant>.supervisor.* (faults when named supervisor.fault*), events.json entries and runs that
ended early. The scenario is the file summary.json names (relative to the current directory,
as the run was given it), or --scenario FILE. Frames are every sample nearest to --frame-rate
per simulated second, fewer if the file would pass 19 MB. 'iorac run --view' writes the same
page right after a run.";

/// Arguments of `iorac view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Output directory of an `iorac run` (holds summary.json and timeseries.csv).
    #[arg(value_name = "OUT_DIR")]
    pub out_dir: PathBuf,
    /// The scenario file of the run, if summary.json's path does not lead to it from here.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Frames per second of simulated time.
    #[arg(long, default_value_t = 25.0, value_name = "HZ")]
    pub frame_rate: f64,
}

/// A replay error as the CLI reports it.
fn view_error(e: ViewError) -> CliError {
    CliError::input("replay", e.to_string())
}

/// Prints the path and size of the replay page at `path`.
pub fn report(path: &Path, stdout: &mut impl Write) -> Result<(), CliError> {
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    writeln!(
        stdout,
        "replay: {} ({:.1} MB)",
        path.display(),
        bytes as f64 / 1e6
    )
    .map_err(CliError::Output)
}

/// Runs `iorac view`, printing the page written.
pub fn run(args: &ViewArgs, stdout: &mut impl Write) -> Result<(), CliError> {
    if !(args.frame_rate.is_finite() && args.frame_rate > 0.0) {
        return Err(CliError::input(
            "--frame-rate",
            format!(
                "{} is not allowed; give a number > 0 (frames per simulated second)",
                args.frame_rate
            ),
        ));
    }
    let options = ReplayOptions {
        frame_rate_hz: args.frame_rate,
        ..ReplayOptions::default()
    };
    let path =
        iorac_view::write_replay_of_outputs(&args.out_dir, args.scenario.as_deref(), &options)
            .map_err(view_error)?;
    report(&path, stdout)
}
