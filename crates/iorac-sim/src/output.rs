//! The files of a scenario run: `timeseries.csv`, the figures (PNG and SVG) and
//! `summary.json`.
//!
//! # CSV layout (`timeseries.csv`)
//! A header line, then one line per written sample (every `output.csv_stride`-th plant
//! sample): the shared columns `t, r.<c>.., rdot.<c>.., [w.<motor>..], [u_user.<name>..]`,
//! then for each feedback variant its columns prefixed with `<variant>.`: `q.<joint>..,
//! qdot.<joint>.., [q_hat.<c>.., qdot_hat.<c>..], p_hat.<block>.<parameter>..,
//! u.<motor>.., u_b.<motor>.., [u_cmd.<motor>.., supervisor.flags.<motor>.., supervisor.safe_state,
//! supervisor.fault], [residual], [est.<quantity>..]` (see [`crate::runner`] for
//! the meaning at a sample). Numbers use the shortest round-trip formatting, so the file is
//! bit-reproducible. A run that ended early (a diverging loop) has `NaN` after its last
//! sample, and `summary.json` lists it under `failed_runs`.
//!
//! # A directory is complete when `summary.json` is there
//! [`begin_outputs`] removes the outputs of an earlier run (`summary.json` first, then the
//! files it lists) and leaves a file `INCOMPLETE` before anything is simulated; every file is
//! written under a temporary name (`<stem>.partial.<ext>`) and renamed into place when
//! complete; `summary.json` comes last, and then `INCOMPLETE` is removed. A run that fails,
//! is killed or meets a full disk therefore leaves `INCOMPLETE` and no `summary.json`, never
//! a mix of old and new files that looks valid.

use std::io::{BufWriter, Write};
use std::path::Path;

use serde_json::{json, Value};

use crate::error::SimError;
use crate::plot::FigureOut;
use crate::runner::{RecordLayout, RunOutput};
use crate::scenario::description::RunDescription;

/// The marker of a directory being written (module doc).
pub const INCOMPLETE_MARKER: &str = "INCOMPLETE";

/// The temporary name of `name` while it is written: `<stem>.partial.<ext>`.
fn partial_name(name: &str) -> String {
    match name.rsplit_once('.') {
        Some((stem, ext)) => format!("{stem}.partial.{ext}"),
        None => format!("{name}.partial"),
    }
}

/// Writes `dir/name` through its temporary name: `write(path)` writes the temporary file,
/// which is then renamed into place.
pub fn write_atomically(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&Path) -> Result<(), SimError>,
) -> Result<(), SimError> {
    let partial = dir.join(partial_name(name));
    let result = write(&partial);
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
        return result;
    }
    let target = dir.join(name);
    std::fs::rename(&partial, &target).map_err(|e| io(&target, e))
}

/// Prepares `dir` for a new run's outputs (module doc): creates it, removes the earlier
/// run's `summary.json` and the files it lists, and leaves the `INCOMPLETE` marker.
pub fn begin_outputs(dir: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let summary = dir.join("summary.json");
    let listed: Vec<String> = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|text| serde_json::from_str::<Value>(&text).ok())
        .and_then(|v| {
            v.get("outputs").and_then(Value::as_array).map(|files| {
                files
                    .iter()
                    .filter_map(|f| f.as_str().map(String::from))
                    .collect()
            })
        })
        .unwrap_or_default();
    let marker = dir.join(INCOMPLETE_MARKER);
    std::fs::write(
        &marker,
        "iorac is writing this directory, or a run writing it failed or was killed: its files are not a complete result (a complete one has summary.json and no INCOMPLETE file).\n",
    )
    .map_err(|e| io(&marker, e))?;
    if summary.exists() {
        std::fs::remove_file(&summary).map_err(|e| io(&summary, e))?;
    }
    for name in listed {
        // Only plain file names of this directory (never a path elsewhere).
        let plain = !name.is_empty()
            && !name.contains(['/', '\\'])
            && name != ".."
            && name != "."
            && name != INCOMPLETE_MARKER;
        let path = dir.join(&name);
        if plain && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| io(&path, e))?;
        }
    }
    Ok(())
}

fn io(path: &Path, source: std::io::Error) -> SimError {
    SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The CSV text of `x`: the shortest decimal that parses back to the same bits (zmij's
/// Schubfach-style conversion, several times faster than `{:?}`), `NaN`, `inf`, `-inf`.
fn number(digits: &mut zmij::Buffer, x: f64) -> &[u8] {
    digits.format(x).as_bytes()
}

/// Rows read per block when writing the CSV (one block of every column at a time).
const CSV_BLOCK_ROWS: usize = 8192;

/// Writes the merged CSV of `runs` (module doc) to `writer`, block by block (memory
/// independent of the run's length).
pub fn write_timeseries<W: Write>(
    d: &RunDescription,
    runs: &[RunOutput],
    writer: W,
) -> Result<(), SimError> {
    let io = |source| SimError::Io {
        path: "timeseries.csv".into(),
        source,
    };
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
    writeln!(w, "{}", header.join(",")).map_err(io)?;
    // (run, column) of every CSV column.
    let sources: Vec<(&RunOutput, usize)> = (0..shared)
        .map(|c| (first, c))
        .chain(
            runs.iter()
                .flat_map(|r| (shared..r.recorder.column_count()).map(move |c| (r, c))),
        )
        .collect();
    // A run that ended early (see `RunOutput::failure`) has NaN after its last sample.
    let rows = first.recorder.len();
    let stride = d.output.csv_stride.max(1);
    let mut start = 0;
    while start < rows {
        let end = (start + CSV_BLOCK_ROWS).min(rows);
        let block = sources
            .iter()
            .map(|(r, c)| {
                let name = &r.recorder.column_names()[*c];
                r.recorder.column_range(name, start..end)
            })
            .collect::<Result<Vec<_>, _>>()?;
        // The first written row of the block: rows 0, stride, 2 stride, ...
        let mut k = start.div_ceil(stride) * stride;
        let mut digits = zmij::Buffer::new();
        while k < end {
            for (c, col) in block.iter().enumerate() {
                if c > 0 {
                    w.write_all(b",").map_err(io)?;
                }
                match col.get(k - start) {
                    Some(x) => w.write_all(number(&mut digits, *x)).map_err(io)?,
                    None => w.write_all(b"NaN").map_err(io)?,
                }
            }
            w.write_all(b"\n").map_err(io)?;
            k += stride;
        }
        start = end;
    }
    w.flush().map_err(io)
}

/// The `summary.json` document: the scenario's settings, the generic figures of merit, a
/// case-study analysis's own figures of merit (if any), the claims, the runs that ended
/// early, the safety layer's counters (supervisor interventions and faults, update
/// counters) per run and the output files.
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
        "csv_stride": d.output.csv_stride,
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
        "safety": runs.iter().filter(|r| r.supervisor.is_some() || r.adaptation.is_some()).map(|r| json!({"controller": r.name, "supervisor": r.supervisor, "adaptation": r.adaptation})).collect::<Vec<_>>(),
        "supervisor_fault_codes": d.controller.supervisor.as_ref().map(|_| crate::runner::fault_names()),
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
    let mut files = vec!["timeseries.csv".to_string()];
    for fig in figures {
        files.push(format!("{}.png", fig.stem));
        files.push(format!("{}.svg", fig.stem));
    }
    // The figures are drawn on a second thread while the CSV is written (a scenario that
    // finishes last then uses both cores); the files are the same either way.
    let draw = || -> Result<(), SimError> {
        for fig in figures {
            write_atomically(dir, &format!("{}.png", fig.stem), |path| {
                fig.figure.save_png(path, fig.size.0, fig.size.1)
            })?;
            write_atomically(dir, &format!("{}.svg", fig.stem), |path| {
                fig.figure.save_svg(path, fig.size.0, fig.size.1)
            })?;
        }
        Ok(())
    };
    let (csv, drawn) = std::thread::scope(|s| {
        let drawing = s.spawn(draw);
        let csv = write_atomically(dir, "timeseries.csv", |path| {
            let file = std::fs::File::create(path).map_err(|e| io(path, e))?;
            write_timeseries(d, runs, file).map_err(|e| match e {
                SimError::Io { source, .. } => io(path, source),
                other => other,
            })
        });
        let drawn = drawing
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (csv, drawn)
    });
    csv?;
    drawn?;
    files.push("summary.json".to_string());
    Ok(files)
}

/// Writes `document` as `dir/summary.json` (pretty-printed), the last file of a complete
/// directory, and removes the `INCOMPLETE` marker (module doc).
pub fn write_summary(document: &Value, dir: &Path) -> Result<(), SimError> {
    let text = serde_json::to_string_pretty(document).map_err(|e| {
        io(
            &dir.join("summary.json"),
            std::io::Error::other(e.to_string()),
        )
    })?;
    write_atomically(dir, "summary.json", |path| {
        std::fs::write(path, text + "\n").map_err(|e| io(path, e))
    })?;
    let marker = dir.join(INCOMPLETE_MARKER);
    if marker.exists() {
        std::fs::remove_file(&marker).map_err(|e| io(&marker, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::number;

    /// Every number parses back to the same bits (NaN to a NaN), over special values and
    /// pseudo-random bit patterns of every exponent.
    #[test]
    fn csv_numbers_round_trip_bit_exactly() {
        let mut digits = zmij::Buffer::new();
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.5,
            0.1,
            1e-300,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            f64::from_bits(1),
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            123456789012345680.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push(f64::from_bits(state));
        }
        for x in values {
            let text = std::str::from_utf8(number(&mut digits, x))
                .unwrap()
                .to_string();
            let back: f64 = text.parse().unwrap();
            if x.is_nan() {
                assert!(back.is_nan(), "{text}");
            } else {
                assert_eq!(back.to_bits(), x.to_bits(), "{x:?} written as {text}");
            }
        }
        assert_eq!(number(&mut digits, f64::NAN), b"NaN");
    }
}
