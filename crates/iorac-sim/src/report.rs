//! Outputs of a scenario run: the time-series CSV (one column set per feedback variant),
//! `summary.json` (figures of merit of experiments.md §1 and the paper's claims with their
//! verdicts), the figure files, and the Markdown report `REPORT.md` of `iorac reproduce`.
//!
//! # CSV layout (`timeseries.csv`)
//! Header line, then one line per written sample (every `output.csv_stride`-th 500 Hz
//! sample): shared columns `t, r1.., rdot1.., [w1..]`, then for each feedback variant
//! `<name>.q1.., <name>.qdot1.., <name>.p_hat.<block>.<parameter>.., <name>.u1..,
//! <name>.u_b1..` (see [`crate::runner`] for the meaning of each column at a sample).
//! Numbers use the shortest round-trip formatting, so the file is bit-reproducible.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::experiments::{Analysis, Claim, Table};
use crate::runner::{RunError, RunOutput};
use crate::scenario::{FactorisationSpec, Scenario};

fn io_err(path: &Path, e: impl std::fmt::Display) -> RunError {
    RunError::Output {
        what: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Number of shared leading columns of a run's recorder (`t`, r, rdot, [w]).
fn shared_columns(scenario: &Scenario) -> usize {
    1 + scenario.nq() * if scenario.disturbance.is_some() { 3 } else { 2 }
}

/// Writes the merged CSV of `runs` (see the module documentation) to `writer`.
pub fn write_timeseries<W: Write>(
    scenario: &Scenario,
    runs: &[RunOutput],
    writer: W,
) -> std::io::Result<()> {
    let mut w = BufWriter::with_capacity(1 << 20, writer);
    let shared = shared_columns(scenario);
    let Some(first) = runs.first() else {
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
    let rows = runs.iter().map(|r| r.recorder.len()).min().unwrap_or(0);
    let stride = scenario.file.output.csv_stride.max(1);
    for k in (0..rows).step_by(stride) {
        for (c, col) in columns.iter().enumerate() {
            if c > 0 {
                w.write_all(b",")?;
            }
            write!(w, "{:?}", col[k])?;
        }
        w.write_all(b"\n")?;
    }
    w.flush()
}

/// The `summary.json` document of a scenario.
pub fn summary(scenario: &Scenario, analysis: &Analysis, outputs: &[String]) -> Value {
    let (ref_seed, dist_seed) = scenario.seeds();
    let f = &scenario.file;
    json!({
        "scenario": f.name,
        "description": f.description,
        "file": scenario.path.display().to_string(),
        "experiment": f.experiment,
        "seed": f.seed,
        "signal_seeds": {"reference": ref_seed, "disturbance": dist_seed},
        "duration_s": f.timing.duration_s,
        "sim_rate_hz": f.timing.sim_rate_hz,
        "control_rate_hz": f.timing.control_rate_hz,
        "factorisation": f.controller.factorisation,
        "controllers": scenario.variants.iter().map(|v| v.name.clone()).collect::<Vec<_>>(),
        "joint_names": scenario.plant.coordinate_names(),
        "parameter_names": scenario.parameter_names,
        "figures_of_merit": analysis.merit,
        "claims": analysis.claims,
        "outputs": outputs,
    })
}

/// Writes `timeseries.csv`, the figures (`<stem>.png`, `<stem>.svg`) and `summary.json`
/// into `dir` (created if needed). Returns the summary and the names of the files written.
pub fn write_outputs(
    scenario: &Scenario,
    runs: &[RunOutput],
    analysis: &Analysis,
    dir: &Path,
) -> Result<(Value, Vec<String>), RunError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let mut files = Vec::new();
    let csv = dir.join("timeseries.csv");
    let file = std::fs::File::create(&csv).map_err(|e| io_err(&csv, e))?;
    write_timeseries(scenario, runs, file).map_err(|e| io_err(&csv, e))?;
    files.push("timeseries.csv".to_string());
    for fig in &analysis.figures {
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
    let doc = summary(scenario, analysis, &files);
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&doc).map_err(|e| io_err(&path, e))?;
    std::fs::write(&path, text + "\n").map_err(|e| io_err(&path, e))?;
    Ok((doc, files))
}

/// One scenario's part of `REPORT.md`.
#[derive(Clone, Debug)]
pub struct ReportSection {
    /// Scenario name.
    pub name: String,
    /// Scenario description.
    pub description: String,
    /// The scenario file.
    pub scenario_file: PathBuf,
    /// Directory of its outputs, relative to the report.
    pub output_dir: String,
    /// Figure stems (PNG shown, SVG linked).
    pub figures: Vec<String>,
    /// Settings line (seeds, span, factorisation, controllers).
    pub settings: String,
    /// Claims.
    pub claims: Vec<Claim>,
    /// Tables.
    pub tables: Vec<Table>,
    /// Wall time of the scenario (s), if measured by the caller.
    pub wall_time_s: Option<f64>,
}

impl ReportSection {
    /// The section of `scenario` with outputs in `output_dir` (relative to the report).
    pub fn new(
        scenario: &Scenario,
        analysis: &Analysis,
        output_dir: &str,
        wall_time_s: Option<f64>,
    ) -> Self {
        let f = &scenario.file;
        let (rs, ds) = scenario.seeds();
        let seeds = match (rs, ds) {
            (Some(r), Some(d)) => format!("reference seed {r}, disturbance seed {d}"),
            (Some(r), None) => format!("reference seed {r}"),
            (None, Some(d)) => format!("explicit reference amplitudes, disturbance seed {d}"),
            (None, None) => "explicit signal amplitudes".into(),
        };
        let fact = match f.controller.factorisation {
            FactorisationSpec::Christoffel => "Christoffel (skew-consistent)",
            FactorisationSpec::BodyJacobian => "body Jacobian (skew-consistent)",
            FactorisationSpec::Reference => "reference (authors' forward-difference form)",
        };
        let settings = format!(
            "{} s at {} Hz (plant RK4) / {} Hz (controller); {seeds}; Coriolis factorisation: {fact}; controllers: {}",
            f.timing.duration_s,
            f.timing.sim_rate_hz,
            f.timing.control_rate_hz,
            scenario.variants.iter().map(|v| v.name.as_str()).collect::<Vec<_>>().join(", ")
        );
        Self {
            name: f.name.clone(),
            description: f.description.clone().unwrap_or_default(),
            scenario_file: scenario.path.clone(),
            output_dir: output_dir.to_string(),
            figures: analysis.figures.iter().map(|x| x.stem.clone()).collect(),
            settings,
            claims: analysis.claims.clone(),
            tables: analysis.tables.clone(),
            wall_time_s,
        }
    }
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn markdown_table(t: &Table, out: &mut String) {
    out.push_str(&format!("**{}**\n\n", t.title));
    out.push_str(&format!(
        "| {} |\n",
        t.header
            .iter()
            .map(|h| cell(h))
            .collect::<Vec<_>>()
            .join(" | ")
    ));
    out.push_str(&format!("|{}\n", "---|".repeat(t.header.len())));
    for r in &t.rows {
        out.push_str(&format!(
            "| {} |\n",
            r.iter().map(|c| cell(c)).collect::<Vec<_>>().join(" | ")
        ));
    }
    out.push('\n');
}

/// The Markdown text of `REPORT.md` for the given sections (`preamble` goes after the title).
pub fn report_markdown(sections: &[ReportSection], preamble: &str) -> String {
    let mut out = String::from("# iorac reproduction report\n\n");
    out.push_str(preamble);
    out.push_str("\n\n## Claims at a glance\n\n| figure | claim | verdict |\n|---|---|---|\n");
    for s in sections {
        for c in &s.claims {
            out.push_str(&format!(
                "| {} | {} | {} |\n",
                cell(&s.name),
                cell(&c.id),
                if c.holds { "holds" } else { "does not hold" }
            ));
        }
    }
    out.push('\n');
    for s in sections {
        out.push_str(&format!("## {}: {}\n\n", s.name, s.description));
        out.push_str(&format!(
            "Scenario `{}`; {}.",
            s.scenario_file.display(),
            s.settings
        ));
        if let Some(w) = s.wall_time_s {
            out.push_str(&format!(" Wall time {w:.1} s."));
        }
        out.push_str("\n\n");
        for f in &s.figures {
            out.push_str(&format!(
                "![{f}]({dir}/{f}.png)\n\n[SVG]({dir}/{f}.svg) · data: [{dir}/timeseries.csv]({dir}/timeseries.csv), [{dir}/summary.json]({dir}/summary.json)\n\n",
                dir = s.output_dir
            ));
        }
        if !s.claims.is_empty() {
            out.push_str(
                "| claim of the paper (criterion) | measured | verdict |\n|---|---|---|\n",
            );
            for c in &s.claims {
                out.push_str(&format!(
                    "| {} | {} | **{}** |\n",
                    cell(&c.statement),
                    cell(&c.measured),
                    if c.holds { "holds" } else { "does not hold" }
                ));
            }
            out.push('\n');
        }
        for t in &s.tables {
            markdown_table(t, &mut out);
        }
    }
    out
}
