//! `iorac reproduce`: runs every scenario of a directory (all `*.toml` files, in file-name
//! order) through the pipeline of `iorac run`, all variants of all scenarios on one pool of
//! threads, and writes `REPORT.md`: per scenario the figures, the tables and every claim next
//! to what was measured, the Fig. 6 overview across scenarios, and an optional table of
//! verdicts over further seeds.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use iorac_paper::report::report_markdown;
use iorac_paper::tawe::overview::{overview, Entry};

use crate::error::CliError;
use crate::pipeline::{begin, check_output_dir, prepare, run_and_finish};

/// The `--help` text of `iorac reproduce`.
pub const LONG_ABOUT: &str = "\
Run every scenario of --scenarios DIR (all *.toml files, in file-name order) and write, into
--out DIR, one sub-directory per scenario (the outputs of 'iorac run') and REPORT.md: per
scenario the figures, the tables of figures of merit and each claim of the paper next to the
measured numbers with a verdict (holds / does not hold), criteria of our own and simulator
sanity checks listed apart, and the Fig. 6 overview across the wrist-exoskeleton runs.
--seeds 2,3 adds a table of the verdicts over further seeds (their outputs go to
<out>/seeds/<scenario>-<seed>/). Every scenario is loaded and checked before the first run;
all runs share a pool of --jobs threads (results do not depend on it), and each scenario is
analysed and written as soon as its runs are done. Each timeseries.csv is decimated to about
3 MB (--full-csv writes every sample; the figures of merit always use every sample), and
each scenario gets a 3D replay, replay.html of 3 MB at most, linked from REPORT.md
(--no-replay: none; 'iorac view' writes a larger one from the outputs). While a
scenario directory is written it holds a file INCOMPLETE; a complete one has summary.json and
no INCOMPLETE (REPORT.md is written last). Claims that do not hold do not make the command
fail; errors do (one line on stderr, exit 1).";

/// Arguments of `iorac reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Directory of the scenario files.
    #[arg(long, value_name = "DIR", default_value = "scenarios")]
    pub scenarios: PathBuf,
    /// Replace every scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Further seeds for the multi-seed verdict table (comma-separated).
    #[arg(long, value_delimiter = ',', value_name = "SEEDS")]
    pub seeds: Vec<u64>,
    /// Only the scenarios with these file stems (comma-separated).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub only: Vec<String>,
    /// Threads for the runs.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Write every sample to each timeseries.csv (by default each is decimated to about 3 MB,
    /// keeping the whole output under 100 MB; the figures of merit always use every sample).
    #[arg(long)]
    pub full_csv: bool,
    /// Write no 3D replay (by default each scenario gets replay.html, see `iorac view`).
    #[arg(long)]
    pub no_replay: bool,
}

/// The scenario files of `dir`: every `*.toml`, sorted by file name.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let entries = std::fs::read_dir(dir).map_err(|e| {
        CliError::input(
            dir.display().to_string(),
            format!("cannot list the scenario directory: {e}"),
        )
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    if files.is_empty() {
        return Err(CliError::input(
            dir.display().to_string(),
            "holds no *.toml scenario files",
        ));
    }
    Ok(files)
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default()
}

/// CSV bytes per scenario `iorac reproduce` aims at by default (`--full-csv`: no limit).
pub const CSV_BUDGET_BYTES: f64 = 3e6;

/// Characters per CSV value, for the budget (a full-precision number and its comma).
const CSV_BYTES_PER_VALUE: f64 = 20.0;

/// The CSV stride that keeps `d`'s `timeseries.csv` near [`CSV_BUDGET_BYTES`] (at least the
/// scenario's own stride).
pub fn budget_stride(d: &iorac_sim::scenario::RunDescription) -> usize {
    let layout = iorac_sim::runner::RecordLayout::of(d);
    let per_variant = layout.names.len() - layout.shared;
    let columns = layout.shared + per_variant * d.controller.variants.len();
    let bytes = d.timing.samples as f64 * columns as f64 * CSV_BYTES_PER_VALUE;
    let stride = (bytes / CSV_BUDGET_BYTES).ceil().max(1.0) as usize;
    stride.max(d.output.csv_stride)
}

/// Largest replay file per scenario `iorac reproduce` writes (bytes; the frame rate is
/// lowered until the replay fits).
pub const REPLAY_BUDGET_BYTES: usize = 3_000_000;

/// One line of the multi-seed table: scenario, seed, (claim id, holds) per claim.
type SeedRow = (String, u64, Vec<(String, bool)>);

/// Runs `iorac reproduce`.
pub fn run_reproduce(args: &ReproduceArgs, stdout: &mut impl Write) -> Result<(), CliError> {
    let start = std::time::Instant::now();
    let mut files = scenario_files(&args.scenarios)?;
    if !args.only.is_empty() {
        let known: Vec<String> = files.iter().map(|f| stem(f)).collect();
        if let Some(unknown) = args.only.iter().find(|n| !known.contains(n)) {
            return Err(CliError::input(
                "--only",
                format!(
                    "no scenario '{unknown}' in {}; scenarios: {}",
                    args.scenarios.display(),
                    known.join(", ")
                ),
            ));
        }
        files.retain(|f| args.only.contains(&stem(f)));
    }
    check_output_dir(&args.out)?;
    // Load every scenario (and every extra seed) before the first run.
    let mut prepared = Vec::new();
    for file in &files {
        let s = stem(file);
        prepared.push(prepare(file, args.seed, args.out.join(&s), s.clone())?);
    }
    let base = prepared.len();
    for file in &files {
        let s = stem(file);
        let own = prepared
            .iter()
            .find(|p| p.report_dir == s)
            .map(|p| p.description.seed);
        for &seed in &args.seeds {
            if Some(seed) == own {
                continue;
            }
            let dir = format!("seeds/{s}-{seed}");
            prepared.push(prepare(file, Some(seed), args.out.join(&dir), dir)?);
        }
    }
    if !args.full_csv {
        for p in &mut prepared {
            p.description.output.csv_stride = budget_stride(&p.description);
        }
    }
    if !args.no_replay {
        for p in prepared.iter_mut().take(base) {
            p.replay = Some(iorac_view::ReplayOptions {
                max_bytes: REPLAY_BUDGET_BYTES,
                ..iorac_view::ReplayOptions::default()
            });
        }
    }
    let report_path = args.out.join("REPORT.md");
    if report_path.exists() {
        std::fs::remove_file(&report_path).map_err(CliError::Output)?;
    }
    begin(&prepared)?;
    let finished = run_and_finish(&prepared, args.jobs, args.quiet)?;
    let w = CliError::Output;
    let mut sections = Vec::new();
    let mut entries: Vec<Entry> = Vec::new();
    let mut seed_rows: Vec<SeedRow> = Vec::new();
    let mut failures = Vec::new();
    for (i, (p, f)) in prepared.iter().zip(finished).enumerate() {
        let name = if i < base {
            p.report_dir.clone()
        } else {
            p.report_dir.trim_start_matches("seeds/").to_string()
        };
        writeln!(
            stdout,
            "{name}: run time {:.1} s",
            f.section.wall_time_s.unwrap_or(0.0)
        )
        .map_err(w)?;
        for c in &f.claims {
            let verdict = if c.holds { "holds" } else { "does not hold" };
            writeln!(stdout, "  [{verdict}] {}", c.id).map_err(w)?;
        }
        failures.extend(f.failures.iter().cloned());
        if !args.seeds.is_empty() {
            seed_rows.push((
                p.description.name().to_string(),
                p.description.seed,
                f.claims.iter().map(|c| (c.id.clone(), c.holds)).collect(),
            ));
        }
        if i < base {
            entries.extend(f.overview);
            sections.push(f.section);
        }
    }
    sections.extend(overview(&entries));
    let wall = start.elapsed().as_secs_f64();
    let mut preamble = format!(
        "Generated by `iorac reproduce --scenarios {}` ({} scenario(s), wall time {wall:.1} s on {} thread(s); the run time of a section is the sum of its variants' run times). \
         The paper's signal draws are not available (docs/departures.md, EXP-D4), so every scenario uses its own seeded draw; the seeds are stated per section. \
         The experiments, figures of merit and criteria are described in docs/experiments.md. {}",
        args.scenarios.display(),
        base,
        args.jobs.max(1),
        if args.full_csv {
            "Every timeseries.csv holds every sample (--full-csv)."
        } else {
            "Each timeseries.csv is decimated to about 3 MB (its stride is in its summary.json; --full-csv writes every sample); every figure of merit uses every sample."
        }
    );
    if !args.no_replay {
        preamble.push_str(&format!(
            " Each section links a 3D replay of its runs (replay.html, at most {} MB, opens in a browser with no network; `iorac view <dir>` writes one of up to 19 MB from the written outputs).",
            REPLAY_BUDGET_BYTES as f64 / 1e6
        ));
    }
    if !args.seeds.is_empty() {
        preamble.push_str("\n\n## Verdicts over seeds\n\n| scenario | seed | claims holding | claims not holding |\n|---|---|---|---|\n");
        for (name, seed, claims) in &seed_rows {
            let pick = |holds: bool| {
                claims
                    .iter()
                    .filter(|c| c.1 == holds)
                    .map(|c| c.0.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            preamble.push_str(&format!(
                "| {name} | {seed} | {} | {} |\n",
                pick(true),
                pick(false)
            ));
        }
    }
    let text = report_markdown(&sections, &preamble);
    let path = report_path;
    iorac_sim::output::write_atomically(&args.out, "REPORT.md", |partial| {
        std::fs::write(partial, &text).map_err(|source| iorac_sim::error::SimError::Io {
            path: partial.to_path_buf(),
            source,
        })
    })
    .map_err(|source| CliError::Write {
        scenario: args.scenarios.display().to_string(),
        source,
    })?;
    writeln!(stdout, "report: {} (wall {wall:.1} s)", path.display()).map_err(w)?;
    match CliError::failed(&failures) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn help_states_the_budgets_in_force() {
        let csv = format!("about {} MB", CSV_BUDGET_BYTES / 1e6);
        let replay = format!("{} MB at most", REPLAY_BUDGET_BYTES as f64 / 1e6);
        let help = LONG_ABOUT.replace('\n', " ");
        assert!(help.contains(&csv), "help lacks '{csv}'");
        assert!(help.contains(&replay), "help lacks '{replay}'");
    }
}
