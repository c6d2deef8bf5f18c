//! The files of a scenario run: `timeseries.csv`, the figures (PNG and SVG) and
//! `summary.json`.
//!
//! # CSV layout (`timeseries.csv`)
//! A header line, then one line per written sample (every `output.csv_stride`-th plant
//! sample): the shared columns `t, r.<c>.., rdot.<c>.., [w.<motor>..], [u_user.<name>..]`,
//! then for each feedback variant its columns prefixed with `<variant>.`: `q.<joint>..,
//! qdot.<joint>.., [q_hat.<c>.., qdot_hat.<c>..], p_hat.<block>.<parameter>..,
//! u.<motor>.., u_b.<motor>.., [residual], [est.<quantity>..]` (see [`crate::runner`] for
//! the meaning at a sample). Numbers use the shortest round-trip formatting, so the file is
//! bit-reproducible. A run that ended early (a diverging loop) has `NaN` after its last
//! sample, and `summary.json` lists it under `failed_runs`.

use std::io::{BufWriter, Write};
use std::path::Path;

use serde_json::{json, Value};

use crate::error::SimError;
use crate::plot::FigureOut;
use crate::runner::{RecordLayout, RunOutput};
use crate::scenario::description::RunDescription;

fn io(path: &Path, source: std::io::Error) -> SimError {
    SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes the merged CSV of `runs` (module doc) to `writer`.
pub fn write_timeseries<W: Write>(
    d: &RunDescription,
    runs: &[RunOutput],
    writer: W,
) -> std::io::Result<()> {
    let mut w = BufWriter::with_capacity(1 << 20, writer);
    let shared = RecordLayout::of(d).shared;
    // The shared columns come from the longest run (a run may have ended early).
    let Some(first) = runs.iter().max_by_key(|r| r.recorder.len()) else {
        return Ok(());
    };
    let mut header: Vec<String> = first.recorder.column_names()[..shared].to_vec();
    for r in runs {
        for n in &r.recorder.column_names()[shared..] {
            header.push(format!("{}.{n}", r.name));
        }
    }
    writeln!(w, "{}", header.join(","))?;
    let columns: Vec<&[f64]> = (0..shared)
        .filter_map(|c| first.recorder.column_at(c))
        .chain(runs.iter().flat_map(|r| {
            (shared..r.recorder.column_count()).filter_map(move |c| r.recorder.column_at(c))
        }))
        .collect();
    // A run that ended early (see `RunOutput::failure`) has NaN after its last sample.
    let rows = runs.iter().map(|r| r.recorder.len()).max().unwrap_or(0);
    for k in (0..rows).step_by(d.output.csv_stride.max(1)) {
        for (c, col) in columns.iter().enumerate() {
            if c > 0 {
                w.write_all(b",")?;
            }
            match col.get(k) {
                Some(x) => write!(w, "{x:?}")?,
                None => w.write_all(b"NaN")?,
            }
        }
        w.write_all(b"\n")?;
    }
    w.flush()
}

/// The `summary.json` document: the scenario's settings, the generic figures of merit, a
/// case-study analysis's own figures of merit (if any), the claims, the runs that ended
/// early and the output files.
pub fn summary_document(
    d: &RunDescription,
    runs: &[RunOutput],
    generic: &Value,
    analysis: Option<&Value>,
    claims: &Value,
    outputs: &[String],
) -> Value {
    let seeds: serde_json::Map<String, Value> = d
        .signals
        .seeds
        .iter()
        .map(|(name, s)| (name.clone(), json!(s)))
        .collect();
    json!({
        "scenario": d.name(),
        "description": d.file.description,
        "file": d.path.display().to_string(),
        "seed": d.seed,
        "signal_seeds": seeds,
        "duration_s": d.timing.duration_s,
        "sim_rate_hz": d.timing.sim_rate_hz,
        "control_rate_hz": d.timing.control_rate_hz,
        "factorisation": d.file.controller.factorisation,
        "controllers": d.controller.variants.iter().map(|v| v.name.clone()).collect::<Vec<_>>(),
        "joint_names": d.plant.model.coordinate_names(),
        "controlled_coordinates": d.controlled_names(),
        "motors": d.plant.motor_names,
        "parameter_names": d.controller.parameter_names,
        "final_estimates": runs.iter().map(|r| json!({"controller": r.name, "p_hat": r.final_estimates})).collect::<Vec<_>>(),
        "figures_of_merit": generic,
        "analysis": analysis,
        "claims": claims,
        "failed_runs": runs.iter().filter_map(|r| r.failure.as_ref().map(|f| json!({"controller": r.name, "failure": f}))).collect::<Vec<_>>(),
        "outputs": outputs,
    })
}

/// Writes `timeseries.csv` and the figures into `dir` (created if needed); returns the
/// names of the files written (`summary.json` is written by [`write_summary`]).
pub fn write_data(
    d: &RunDescription,
    runs: &[RunOutput],
    figures: &[FigureOut],
    dir: &Path,
) -> Result<Vec<String>, SimError> {
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut files = Vec::new();
    let csv = dir.join("timeseries.csv");
    let file = std::fs::File::create(&csv).map_err(|e| io(&csv, e))?;
    write_timeseries(d, runs, file).map_err(|e| io(&csv, e))?;
    files.push("timeseries.csv".to_string());
    for fig in figures {
        let png = format!("{}.png", fig.stem);
        let svg = format!("{}.svg", fig.stem);
        fig.figure
            .save_png(dir.join(&png), fig.size.0, fig.size.1)?;
        fig.figure
            .save_svg(dir.join(&svg), fig.size.0, fig.size.1)?;
        files.push(png);
        files.push(svg);
    }
    files.push("summary.json".to_string());
    Ok(files)
}

/// Writes `document` as `dir/summary.json` (pretty-printed).
pub fn write_summary(document: &Value, dir: &Path) -> Result<(), SimError> {
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(document)
        .map_err(|e| io(&path, std::io::Error::other(e.to_string())))?;
    std::fs::write(&path, text + "\n").map_err(|e| io(&path, e))
}
