//! `iorac reproduce`: runs every scenario of a directory (all `*.toml` files in file-name
//! order: fig2, fig3, fig4, then any scenario added later) with `iorac run`'s pipeline and
//! writes `REPORT.md`: per figure the plots, the tables of figures of merit and each claim of
//! the paper next to what was measured (experiments.md §1), plus an optional multi-seed table.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use iorac_sim::report::{report_markdown, ReportSection};

use crate::error::CliError;
use crate::run_cmd::execute;

/// The `--help` text of `iorac reproduce`.
pub const LONG_ABOUT: &str = "\
Run every scenario of --scenarios DIR (all *.toml files, in file-name order) and write, into
--out DIR, one sub-directory per scenario (the outputs of 'iorac run') and REPORT.md: per
figure the plots, the tables of figures of merit, and each claim of the paper next to the
measured numbers with a verdict (holds / does not hold). --seeds 2,3 adds a table of the
claims' verdicts over further seeds (their outputs go to <out>/seeds/<scenario>-<seed>/).
Claims that do not hold do not make the command fail; errors do (one line on stderr, exit 1).";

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
    /// Only the scenarios with these names (comma-separated).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub only: Vec<String>,
    /// Run up to N feedback variants of a scenario in parallel.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub jobs: usize,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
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

/// One line of the multi-seed table: scenario, seed, (claim id, holds) per claim.
type SeedRow = (String, u64, Vec<(String, bool)>);

/// Runs `iorac reproduce`.
pub fn run(args: &ReproduceArgs, stdout: &mut impl Write) -> Result<(), CliError> {
    let files = scenario_files(&args.scenarios)?;
    std::fs::create_dir_all(&args.out).map_err(CliError::Output)?;
    let w = |e| CliError::Output(e);
    let mut sections = Vec::new();
    let mut total_wall = 0.0;
    let mut seed_rows: Vec<SeedRow> = Vec::new();
    let (tawe_files, files): (Vec<PathBuf>, Vec<PathBuf>) =
        files.into_iter().partition(|f| crate::tawe_cmd::is_tawe(f));
    for file in &files {
        let stem = file
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        if !args.only.is_empty() && !args.only.contains(&stem) {
            continue;
        }
        let dir = args.out.join(&stem);
        let (scenario, analysis, wall) = execute(file, args.seed, &dir, args.jobs, args.quiet)?;
        total_wall += wall;
        writeln!(stdout, "{}: wall {wall:.1} s", scenario.file.name).map_err(w)?;
        for c in &analysis.claims {
            writeln!(
                stdout,
                "  [{}] {}",
                if c.holds { "holds" } else { "does not hold" },
                c.id
            )
            .map_err(w)?;
        }
        let base_seed = scenario.file.seed;
        sections.push(ReportSection::new(&scenario, &analysis, &stem, Some(wall)));
        if let Some(s) = base_seed {
            seed_rows.push((
                stem.clone(),
                s,
                analysis
                    .claims
                    .iter()
                    .map(|c| (c.id.clone(), c.holds))
                    .collect(),
            ));
        }
        for &seed in &args.seeds {
            if Some(seed) == base_seed {
                continue;
            }
            let sdir = args.out.join("seeds").join(format!("{stem}-{seed}"));
            let (_, a, wall) = execute(file, Some(seed), &sdir, args.jobs, args.quiet)?;
            total_wall += wall;
            writeln!(stdout, "{stem} seed {seed}: wall {wall:.1} s").map_err(w)?;
            seed_rows.push((
                stem.clone(),
                seed,
                a.claims.iter().map(|c| (c.id.clone(), c.holds)).collect(),
            ));
        }
    }
    // TAWE (Fig. 6) scenarios: run on up to --jobs threads, then the Fig. 6 overview.
    let tawe_files: Vec<PathBuf> = tawe_files
        .into_iter()
        .filter(|f| {
            let stem = f.file_stem().map(|s| s.to_string_lossy().to_string());
            args.only.is_empty() || stem.is_some_and(|s| args.only.contains(&s))
        })
        .collect();
    if !tawe_files.is_empty() {
        let start = std::time::Instant::now();
        let outcomes =
            crate::tawe_cmd::reproduce(&tawe_files, args.seed, &args.out, args.jobs, args.quiet)?;
        let wall = start.elapsed().as_secs_f64();
        total_wall += wall;
        for o in &outcomes {
            writeln!(stdout, "{}: wall {:.1} s", o.name, o.wall_s).map_err(w)?;
            for c in &o.claims {
                let verdict = if c.holds { "holds" } else { "does not hold" };
                writeln!(stdout, "  [{verdict}] {}", c.id).map_err(w)?;
            }
        }
        writeln!(
            stdout,
            "TAWE scenarios: wall {wall:.1} s on {} thread(s)",
            args.jobs.max(1)
        )
        .map_err(w)?;
        let overview = crate::tawe_cmd::overview(&outcomes);
        sections.extend(outcomes.into_iter().map(|o| o.section));
        sections.extend(overview);
    }
    let mut preamble = format!(
        "Generated by `iorac reproduce --scenarios {}` ({} scenario(s), total wall time {total_wall:.1} s). \
         The paper's signal draws are not available (spec arm4d.md 7.3), so every scenario uses its own \
         seeded draw; the seeds are stated per section. Figures of merit follow experiments.md sections 1 (Arm4D) and 2 (TAWE).",
        args.scenarios.display(),
        sections.len()
    );
    if !args.seeds.is_empty() {
        preamble.push_str("\n\n## Verdicts over seeds\n\n| scenario | seed | claims holding | claims not holding |\n|---|---|---|---|\n");
        for (name, seed, claims) in &seed_rows {
            let yes: Vec<&str> = claims
                .iter()
                .filter(|c| c.1)
                .map(|c| c.0.as_str())
                .collect();
            let no: Vec<&str> = claims
                .iter()
                .filter(|c| !c.1)
                .map(|c| c.0.as_str())
                .collect();
            preamble.push_str(&format!(
                "| {name} | {seed} | {} | {} |\n",
                yes.join(", "),
                no.join(", ")
            ));
        }
    }
    let text = report_markdown(&sections, &preamble);
    let path = args.out.join("REPORT.md");
    std::fs::write(&path, text).map_err(CliError::Output)?;
    writeln!(
        stdout,
        "report: {} (total wall {total_wall:.1} s)",
        path.display()
    )
    .map_err(w)?;
    Ok(())
}
