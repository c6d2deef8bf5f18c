//! `iorac run` and `iorac reproduce` for the TAWE scenarios (`experiment = "tawe"`, paper
//! Fig. 6, experiments.md §2): one scenario runs the WKI initialisation (identified
//! kinematics) and the closed loop, then writes `timeseries.csv`, `estimates.csv`,
//! `summary.json` and the figure; `reproduce` runs the TAWE scenarios of a directory on up
//! to `--jobs` threads (results do not depend on the thread count) and adds the Fig. 6
//! overview (tremor-band ratios) to the report.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use iorac_sim::experiments::Claim;
use iorac_sim::report::ReportSection;
use iorac_sim::tawe::analysis::TaweSummary;
use iorac_sim::tawe::report::{execute, fig6_overview, report_section};
use iorac_sim::tawe::run::WarmupCache;

use crate::error::CliError;
use crate::run_cmd::{progress_bar, RunArgs};

/// Whether `path` is a TAWE scenario file (unreadable files are not: the caller's own
/// loader reports them).
pub fn is_tawe(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .map(|t| iorac_sim::tawe::is_tawe_scenario(&t))
        .unwrap_or(false)
}

/// The result of one TAWE scenario.
#[derive(Debug)]
pub struct TaweOutcome {
    /// Scenario name.
    pub name: String,
    /// Its report section.
    pub section: ReportSection,
    /// Its figures of merit.
    pub summary: TaweSummary,
    /// Its claims.
    pub claims: Vec<Claim>,
    /// Wall time (s).
    pub wall_s: f64,
}

fn one(
    path: &Path,
    seed: Option<u64>,
    out: &Path,
    output_dir: &str,
    quiet: bool,
    cache: &WarmupCache,
) -> Result<TaweOutcome, CliError> {
    let start = Instant::now();
    let label = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let bar = progress_bar(&label, quiet);
    let mut report = |done: usize, total: usize| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    };
    let (sc, summary, analysis) = execute(path, seed, out, cache, &mut report)
        .map_err(|message| CliError::input(path.display().to_string(), message))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let wall_s = start.elapsed().as_secs_f64();
    Ok(TaweOutcome {
        name: sc.file.name.clone(),
        section: report_section(&sc, &analysis, output_dir, Some(wall_s)),
        summary,
        claims: analysis.claims,
        wall_s,
    })
}

/// `iorac run` of a TAWE scenario.
pub fn run(args: &RunArgs, stdout: &mut impl Write) -> Result<(), CliError> {
    let o = one(
        &args.scenario,
        args.seed,
        &args.out,
        ".",
        args.quiet,
        &WarmupCache::new(),
    )?;
    let w = CliError::Output;
    writeln!(
        stdout,
        "{}: {} s simulated, wall {:.1} s; outputs in {}",
        o.name,
        o.summary.duration_s,
        o.wall_s,
        args.out.display()
    )
    .map_err(w)?;
    for c in &o.claims {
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

/// Runs the TAWE scenario files `files` (outputs in `out/<file stem>`) on up to `jobs`
/// threads; results in file order.
pub fn reproduce(
    files: &[PathBuf],
    seed: Option<u64>,
    out: &Path,
    jobs: usize,
    quiet: bool,
) -> Result<Vec<TaweOutcome>, CliError> {
    let count = files.len();
    let cache = WarmupCache::new();
    let jobs = jobs.clamp(1, count.max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: std::sync::Mutex<Vec<Option<Result<TaweOutcome, CliError>>>> =
        std::sync::Mutex::new((0..count).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= count {
                    break;
                }
                let stem = files[i]
                    .file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default();
                // One progress bar per thread would interleave; only sequential runs show one.
                let r = one(
                    &files[i],
                    seed,
                    &out.join(&stem),
                    &stem,
                    quiet || jobs > 1,
                    &cache,
                );
                if let Ok(mut guard) = slots.lock() {
                    guard[i] = Some(r);
                }
            });
        }
    });
    let results = slots.into_inner().unwrap_or_default();
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.unwrap_or_else(|| {
                Err(CliError::input(
                    files[i].display().to_string(),
                    "the worker thread did not finish",
                ))
            })
        })
        .collect()
}

/// The Fig. 6 overview section of the TAWE outcomes (needs fig6d and fig6e).
pub fn overview(outcomes: &[TaweOutcome]) -> Option<ReportSection> {
    let summaries: Vec<TaweSummary> = outcomes.iter().map(|o| o.summary.clone()).collect();
    fig6_overview(&summaries)
}
