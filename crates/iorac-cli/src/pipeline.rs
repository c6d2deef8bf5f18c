//! The one pipeline of `iorac run` and `iorac reproduce`, stage by stage: **load** (parse
//! and compile each scenario, compile its case-study analysis: every error before any run),
//! **run** (every feedback variant of every scenario on a pool of threads, the longest
//! first, warm-ups shared), **analyse** (the generic figures of merit and the case study's,
//! with claims), **write** (CSV, figures, summary.json) and the report section.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use iorac_view::ReplayOptions;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use iorac_paper::report::{generic_tables, settings_line, Claim, ReportSection};
use iorac_paper::tawe::overview::Entry;
use iorac_paper::Analysis;
use iorac_sim::analysis::generic_merit;
use iorac_sim::figures::generic_figure;
use iorac_sim::output::{summary_document, write_data, write_summary};
use iorac_sim::runner::{run_tasks_with, RunOutput, Task};
use iorac_sim::scenario::{self, RunDescription};
use iorac_sim::warmup::WarmupCache;

use crate::error::CliError;

/// A loaded scenario with its analysis and where its outputs go.
#[derive(Debug)]
pub struct Prepared {
    /// The compiled scenario.
    pub description: RunDescription,
    /// Its case-study analysis, if it selects one.
    pub analysis: Option<Analysis>,
    /// Output directory.
    pub out_dir: PathBuf,
    /// The output directory relative to the report.
    pub report_dir: String,
    /// How to write the 3D replay (`replay.html`) next to the outputs; `None`: no replay.
    pub replay: Option<ReplayOptions>,
}

/// Loads and compiles the scenario at `path` (with `seed` replacing its seed) and its
/// analysis; the outputs go to `out_dir` (`report_dir` relative to a report).
pub fn prepare(
    path: &Path,
    seed: Option<u64>,
    out_dir: PathBuf,
    report_dir: String,
) -> Result<Prepared, CliError> {
    let description = scenario::load(path, seed)?;
    for w in &description.warnings {
        eprintln!("warning: {w}");
    }
    let analysis = iorac_paper::compile(&description)?;
    Ok(Prepared {
        description,
        analysis,
        out_dir,
        report_dir,
        replay: None,
    })
}

/// Checks that `dir` can hold outputs: it is a directory or does not exist yet (it is
/// created), before any simulation starts.
pub fn check_output_dir(dir: &Path) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(
            dir.display().to_string(),
            "--out must be a directory (this is a file)",
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        CliError::input(
            dir.display().to_string(),
            format!("cannot create the output directory: {e}"),
        )
    })
}

/// A progress bar on stderr if it is a terminal and `quiet` is false.
fn progress_bar(total: u64, quiet: bool) -> Option<ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(total);
    if let Ok(style) =
        ProgressStyle::with_template("[{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}

/// Removes the earlier outputs of every scenario and marks each directory as being written
/// (`iorac_sim::output::begin_outputs`), before any simulation.
pub fn begin(prepared: &[Prepared]) -> Result<(), CliError> {
    for p in prepared {
        iorac_sim::output::begin_outputs(&p.out_dir).map_err(|source| CliError::Write {
            scenario: p.description.path.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// Runs every variant of every scenario on up to `jobs` threads (the longest first) and
/// analyses and writes each scenario as soon as its last variant has finished, so that only
/// the runs of unfinished scenarios are held in memory. Results (one per scenario, in
/// order) do not depend on the number of threads.
pub fn run_and_finish(
    prepared: &[Prepared],
    jobs: usize,
    quiet: bool,
) -> Result<Vec<Finished>, CliError> {
    let mut tasks: Vec<(usize, Task)> = Vec::new();
    for (i, p) in prepared.iter().enumerate() {
        for variant in 0..p.description.controller.variants.len() {
            tasks.push((
                i,
                Task {
                    description: &p.description,
                    variant,
                },
            ));
        }
    }
    // Longest first (measured costs per sample: a closed chain about 7 times a tree, twice
    // that with the wrist filter), so that the short runs fill both threads at the end.
    let cost = |t: &Task| {
        let d = t.description;
        let per_sample = match (d.plant.closure.is_some(), d.estimator.is_some()) {
            (true, true) => 14.0,
            (true, false) => 7.0,
            (false, _) => 1.0,
        };
        d.timing.samples as f64 * per_sample
    };
    tasks.sort_by(|a, b| cost(&b.1).total_cmp(&cost(&a.1)));
    let total: usize = tasks
        .iter()
        .map(|(_, t)| t.description.timing.samples)
        .sum();
    let bar = progress_bar(total as u64, quiet);
    let seen: Vec<AtomicUsize> = tasks.iter().map(|_| AtomicUsize::new(0)).collect();
    let done = AtomicUsize::new(0);
    let report = |task: usize, n: usize, _total: usize| {
        let before = seen[task].swap(n, Ordering::SeqCst);
        let all = done.fetch_add(n.saturating_sub(before), Ordering::SeqCst) + n - before;
        if let Some(b) = &bar {
            b.set_position(all as u64);
        }
    };
    // Per scenario: its runs so far (by variant), their summed wall time, the first set-up
    // error, and how many variants have reported.
    struct Pending {
        runs: Vec<Option<RunOutput>>,
        wall_s: f64,
        error: Option<CliError>,
        reported: usize,
    }
    let pending: Vec<Mutex<Pending>> = prepared
        .iter()
        .map(|p| {
            let n = p.description.controller.variants.len();
            Mutex::new(Pending {
                runs: (0..n).map(|_| None).collect(),
                wall_s: 0.0,
                error: None,
                reported: 0,
            })
        })
        .collect();
    let finished: Vec<Mutex<Option<Result<Finished, CliError>>>> =
        prepared.iter().map(|_| Mutex::new(None)).collect();
    let only: Vec<Task> = tasks.iter().map(|(_, t)| *t).collect();
    let cache = WarmupCache::new();
    let on_done = |k: usize, result: iorac_sim::runner::TaskResult| {
        let (i, task) = &tasks[k];
        let complete = {
            let Ok(mut slot) = pending[*i].lock() else {
                return;
            };
            match result.output {
                Ok(output) => slot.runs[task.variant] = Some(output),
                Err(source) => {
                    let scenario = prepared[*i].description.path.display().to_string();
                    slot.error.get_or_insert(CliError::Run { scenario, source });
                }
            }
            slot.wall_s += result.seconds;
            slot.reported += 1;
            (slot.reported == slot.runs.len()).then(|| {
                (
                    std::mem::take(&mut slot.runs),
                    slot.wall_s,
                    slot.error.take(),
                )
            })
        };
        if let Some((runs, wall, error)) = complete {
            let outcome = match error {
                Some(e) => Err(e),
                None => {
                    let runs: Vec<RunOutput> = runs.into_iter().flatten().collect();
                    finish(&prepared[*i], &runs, Some(wall))
                }
            };
            if let Ok(mut slot) = finished[*i].lock() {
                *slot = Some(outcome);
            }
        }
    };
    run_tasks_with(&only, jobs, &cache, &report, &on_done);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    finished
        .into_iter()
        .map(|m| {
            m.into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| Err(CliError::input("run", "a worker thread did not finish")))
        })
        .collect()
}

/// Writes the replay of `runs` into the outputs of `p` if `p.replay` asks for one, and lists
/// it in `files` (before `summary.json`, which comes last); returns its file name.
fn write_replay(
    p: &Prepared,
    runs: &[RunOutput],
    files: &mut Vec<String>,
) -> Result<Option<String>, CliError> {
    let Some(options) = &p.replay else {
        return Ok(None);
    };
    iorac_view::write_replay_with(&p.description, runs, &p.out_dir, options)
        .map_err(|e| CliError::input("replay", e.to_string()))?;
    let name = iorac_view::REPLAY_FILE.to_string();
    files.insert(files.len().saturating_sub(1), name.clone());
    Ok(Some(name))
}

/// A scenario's analysed and written results.
#[derive(Debug)]
pub struct Finished {
    /// Its report section.
    pub section: ReportSection,
    /// Its claims.
    pub claims: Vec<Claim>,
    /// Its entry of the Fig. 6 overview, if any.
    pub overview: Option<Entry>,
    /// One line per run that ended early (its samples before the failure are written).
    pub failures: Vec<String>,
}

/// The one-line description of a run that ended early.
fn failure_line(d: &RunDescription, r: &RunOutput, out_dir: &Path) -> Option<String> {
    let f = r.failure.as_ref()?;
    let mut line = format!("{}: {}", d.path.display(), f.message);
    if let Some(h) = &f.hint {
        line.push_str(&format!(" ({h})"));
    }
    line.push_str(&format!(
        "; the {} samples before the failure are in {}",
        f.samples,
        out_dir.join("timeseries.csv").display()
    ));
    Some(line)
}

/// Writes the outputs of a scenario with a run that ended early: the CSV of every run (NaN
/// after a failure) and a summary naming the failure; no figures of merit or claims.
fn finish_failed(
    p: &Prepared,
    runs: &[RunOutput],
    wall_s: Option<f64>,
) -> Result<Finished, CliError> {
    let d = &p.description;
    let write = |source| CliError::Write {
        scenario: d.path.display().to_string(),
        source,
    };
    let mut files = write_data(d, runs, &[], &p.out_dir).map_err(write)?;
    let replay = write_replay(p, runs, &mut files)?;
    let document = summary_document(
        d,
        runs,
        &serde_json::Value::Null,
        None,
        &serde_json::Value::Array(Vec::new()),
        &files,
    );
    write_summary(&document, &p.out_dir).map_err(write)?;
    let failures: Vec<String> = runs
        .iter()
        .filter_map(|r| failure_line(d, r, &p.out_dir))
        .collect();
    Ok(Finished {
        section: ReportSection {
            name: d.name().to_string(),
            description: d.file.description.clone().unwrap_or_default(),
            scenario_file: d.path.clone(),
            output_dir: p.report_dir.clone(),
            figures: Vec::new(),
            settings: settings_line(d),
            claims: Vec::new(),
            tables: vec![iorac_paper::report::Table {
                title: "Runs that ended early (no figures of merit or claims for this scenario)"
                    .into(),
                header: vec!["controller".into(), "what failed".into()],
                rows: runs
                    .iter()
                    .filter_map(|r| {
                        r.failure
                            .as_ref()
                            .map(|f| vec![r.name.clone(), f.message.clone()])
                    })
                    .collect(),
            }],
            wall_time_s: wall_s,
            replay: replay.clone(),
        },
        claims: Vec::new(),
        overview: None,
        failures,
    })
}

/// Analyses `runs` of `p` (generic and case-study figures of merit) and writes its outputs;
/// a scenario with a run that ended early gets its data and a summary naming the failure.
pub fn finish(p: &Prepared, runs: &[RunOutput], wall_s: Option<f64>) -> Result<Finished, CliError> {
    if runs.iter().any(|r| r.failure.is_some()) {
        return finish_failed(p, runs, wall_s);
    }
    let d = &p.description;
    let scenario = d.path.display().to_string();
    let write = |source| CliError::Write {
        scenario: scenario.clone(),
        source,
    };
    let generic = generic_merit(d, runs).map_err(write)?;
    let mut figures = vec![generic_figure(d, runs).map_err(write)?];
    let mut tables = Vec::new();
    let mut claims = Vec::new();
    let mut merit = None;
    let mut overview = None;
    if let Some(a) = &p.analysis {
        let outcome = iorac_paper::analyse(d, runs, a).map_err(|source| CliError::Analysis {
            scenario: scenario.clone(),
            source,
        })?;
        figures.splice(0..0, outcome.figures);
        tables.extend(outcome.tables);
        claims = outcome.claims;
        merit = Some(outcome.merit);
        overview = outcome.overview;
    }
    tables.extend(generic_tables(&generic));
    let mut files = write_data(d, runs, &figures, &p.out_dir).map_err(write)?;
    let replay = write_replay(p, runs, &mut files)?;
    let json = |v: serde_json::Result<serde_json::Value>| {
        v.map_err(|e| CliError::Write {
            scenario: scenario.clone(),
            source: iorac_sim::error::SimError::Io {
                path: p.out_dir.join("summary.json"),
                source: std::io::Error::other(e.to_string()),
            },
        })
    };
    let generic_json = json(serde_json::to_value(&generic))?;
    let claims_json = json(serde_json::to_value(&claims))?;
    let document = summary_document(d, runs, &generic_json, merit.as_ref(), &claims_json, &files);
    write_summary(&document, &p.out_dir).map_err(write)?;
    Ok(Finished {
        section: ReportSection {
            name: d.name().to_string(),
            description: d.file.description.clone().unwrap_or_default(),
            scenario_file: d.path.clone(),
            output_dir: p.report_dir.clone(),
            figures: figures.iter().map(|f| f.stem.clone()).collect(),
            settings: settings_line(d),
            claims: claims.clone(),
            tables,
            wall_time_s: wall_s,
            replay: replay.clone(),
        },
        claims,
        overview,
        failures: Vec::new(),
    })
}
