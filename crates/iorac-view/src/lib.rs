//! A replay of a scenario run in the browser: one self-contained HTML file (`replay.html`,
//! no network when viewed; three.js inlined) that shows the plant in 3D as it moved (every
//! body, its URDF visual meshes where the description has them, the frames, the loop
//! closures, the load tetrahedrons, the centres of mass), what the controller believed
//! (per uncertain block the estimated mass, centre of mass and inertia ellipsoid next to the
//! true ones, changing with `p_hat`), the tracking error and torque of a chosen joint in a
//! plot kept in step with the 3D view, and marks on the time line (safety-supervisor
//! columns, an `events.json`, runs that ended early).
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use std::path::Path;
//! let d = iorac_sim::scenario::load(Path::new("scenarios/fig2.toml"), None)?;
//! // ... run it (iorac_sim::runner) and write its outputs into out/fig2, then:
//! # let runs: Vec<iorac_sim::runner::RunOutput> = Vec::new();
//! let page = iorac_view::write_replay(&d, &runs, Path::new("out/fig2"))?;
//! // or later, from the written outputs alone:
//! let page = iorac_view::write_replay_of_outputs(Path::new("out/fig2"), None, &Default::default())?;
//! # Ok(()) }
//! ```
//!
//! Modules: [`time_series`] (the recorded columns, from memory or `timeseries.csv`),
//! [`frames`] (decimation to a frame rate, envelopes for the plots), [`scene`] (the plant's
//! tree, frames and shapes), [`visuals`] and [`mesh`] (URDF visuals, STL and OBJ meshes),
//! [`belief`] and [`inertia_ellipsoid`] (what the controller believes), [`markers`] (the
//! time line), [`buffer`] and [`document`] (the JSON the page reads), [`html`] (the page).
#![deny(missing_docs)]

pub mod belief;
pub mod buffer;
pub mod document;
pub mod error;
pub mod frames;
pub mod html;
pub mod inertia_ellipsoid;
pub mod markers;
pub mod mesh;
pub mod scene;
pub mod time_series;
pub mod visuals;

use std::path::{Path, PathBuf};

use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::RunDescription;

pub use document::{replay_document, EndedEarly, ReplayOptions};
pub use error::{Result, ViewError};
pub use time_series::TimeSeries;

/// File name of the replay in an output directory.
pub const REPLAY_FILE: &str = "replay.html";

/// File name of the optional list of time-line events beside the time series
/// ([`markers`]).
pub const EVENTS_FILE: &str = "events.json";

/// The replay page of `series` (the time series of the runs of `d`).
pub fn replay_html(
    d: &RunDescription,
    series: &TimeSeries,
    ended_early: &[EndedEarly],
    events: &[markers::Marker],
    options: &ReplayOptions,
) -> Result<String> {
    let document = replay_document(d, series, ended_early, events, options)?;
    let json = serde_json::to_string(&document)
        .map_err(|e| ViewError::data("replay document", e.to_string()))?;
    Ok(html::replay_page(
        &format!("iorac replay: {}", d.name()),
        &json,
    ))
}

/// Writes `page` to `out_dir/replay.html` through a temporary name (renamed into place
/// when complete, as every output of a run).
fn write_page(out_dir: &Path, page: &str) -> Result<PathBuf> {
    let path = out_dir.join(REPLAY_FILE);
    iorac_sim::output::write_atomically(out_dir, REPLAY_FILE, |partial| {
        std::fs::write(partial, page).map_err(|source| iorac_sim::error::SimError::Io {
            path: partial.to_path_buf(),
            source,
        })
    })
    .map_err(|e| match e {
        iorac_sim::error::SimError::Io { source, .. } => ViewError::Write {
            path: path.clone(),
            source,
        },
        other => ViewError::data("replay page", other.to_string()),
    })?;
    Ok(path)
}

/// Writes `out_dir/replay.html` for the runs of `d` just simulated (the samples
/// `timeseries.csv` holds, every `output.csv_stride`-th), with the marks of
/// `out_dir/events.json` if there is one; returns its path. `iorac run --view` calls this
/// after writing the outputs; the page equals the one [`write_replay_of_outputs`] makes
/// from them, byte for byte.
pub fn write_replay(d: &RunDescription, runs: &[RunOutput], out_dir: &Path) -> Result<PathBuf> {
    write_replay_with(d, runs, out_dir, &ReplayOptions::default())
}

/// [`write_replay`] with `options`.
pub fn write_replay_with(
    d: &RunDescription,
    runs: &[RunOutput],
    out_dir: &Path,
    options: &ReplayOptions,
) -> Result<PathBuf> {
    let series = TimeSeries::from_runs(d, runs)?;
    let ended_early: Vec<EndedEarly> = runs
        .iter()
        .filter_map(|r| {
            r.failure.as_ref().map(|f| EndedEarly {
                variant: r.name.clone(),
                t_s: f.t_s,
                message: f.message.clone(),
            })
        })
        .collect();
    let events = markers::read_events(&out_dir.join(EVENTS_FILE))?;
    let page = replay_html(d, &series, &ended_early, &events, options)?;
    write_page(out_dir, &page)
}

/// What a run's `summary.json` says that the replay needs.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// The scenario file, as the run named it.
    pub scenario: PathBuf,
    /// The base seed of the run.
    pub seed: u64,
    /// Runs that ended early.
    pub ended_early: Vec<EndedEarly>,
}

/// Reads the `summary.json` at `path` (written by `iorac run`).
pub fn read_summary(path: &Path) -> Result<RunSummary> {
    let text = iorac_dynamics::input::read_text_file(path, 64 * 1024 * 1024)
        .map_err(|m| ViewError::input(path, m))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| ViewError::input(path, format!("not JSON: {e}")))?;
    let bad = |what: &str| {
        ViewError::input(
            path,
            format!("has no {what}; is it the summary.json of an `iorac run`?"),
        )
    };
    let scenario = v
        .get("file")
        .and_then(|f| f.as_str())
        .ok_or_else(|| bad("scenario file name ('file')"))?;
    let seed = v
        .get("seed")
        .and_then(|s| s.as_u64())
        .ok_or_else(|| bad("seed ('seed')"))?;
    let ended_early = v
        .get("failed_runs")
        .and_then(|f| f.as_array())
        .map(|runs| {
            runs.iter()
                .filter_map(|r| {
                    Some(EndedEarly {
                        variant: r.get("controller")?.as_str()?.to_string(),
                        t_s: r.get("failure")?.get("t_s").and_then(|t| t.as_f64()),
                        message: r.get("failure")?.get("message")?.as_str()?.to_string(),
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(RunSummary {
        scenario: PathBuf::from(scenario),
        seed,
        ended_early,
    })
}

/// Writes `out_dir/replay.html` from the outputs of an earlier `iorac run` in `out_dir`
/// (`summary.json`, `timeseries.csv`, optional `events.json`); the scenario is the one
/// `summary.json` names (relative to the current directory, as the run was given it) unless
/// `scenario` says another, loaded with the run's seed. Returns the page's path.
pub fn write_replay_of_outputs(
    out_dir: &Path,
    scenario: Option<&Path>,
    options: &ReplayOptions,
) -> Result<PathBuf> {
    let summary = read_summary(&out_dir.join("summary.json"))?;
    let file = scenario.map_or(summary.scenario.clone(), Path::to_path_buf);
    if !file.is_file() {
        return Err(ViewError::input(
            &file,
            format!(
                "the scenario of this run does not exist{}; name it with --scenario FILE",
                if scenario.is_none() {
                    " from the current directory (summary.json names it as the run was given it)"
                } else {
                    ""
                }
            ),
        ));
    }
    let d = iorac_sim::scenario::load(&file, Some(summary.seed))?;
    let series = TimeSeries::read_csv(&out_dir.join("timeseries.csv"))?;
    let events = markers::read_events(&out_dir.join(EVENTS_FILE))?;
    let page = replay_html(&d, &series, &summary.ended_early, &events, options)?;
    write_page(out_dir, &page)
}
