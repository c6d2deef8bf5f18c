//! The reproduction report as text: claims with verdicts, tables, figure references, the
//! settings line of a scenario, the tables of the generic figures of merit, and the Markdown
//! of `REPORT.md`. Only formatting: every number comes from an analysis.

use std::path::PathBuf;

use serde::Serialize;

use iorac_sim::analysis::GenericMerit;
use iorac_sim::scenario::description::{CoriolisForm, RunDescription};

/// What a claim is measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// A claim of the paper.
    Paper,
    /// A criterion of our own (e.g. a variant the paper does not run).
    Own,
    /// A sanity check of the simulation itself (e.g. a closed chain stays closed).
    Sanity,
}

/// One claim next to what was measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Claim {
    /// Short identifier (e.g. `fig2.mass_within_tolerance`).
    pub id: String,
    /// Paper claim, own criterion or sanity check.
    pub kind: ClaimKind,
    /// The claim in words, with the criterion used.
    pub statement: String,
    /// The measured numbers.
    pub measured: String,
    /// Whether the criterion holds.
    pub holds: bool,
    /// Where the data and the paper's wording differ (shown next to the verdict).
    pub note: Option<String>,
}

/// A table (Markdown).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table {
    /// Caption.
    pub title: String,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// One scenario's part of `REPORT.md`.
#[derive(Clone, Debug)]
pub struct ReportSection {
    /// Scenario name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The scenario file (or a pattern for sections over several scenarios).
    pub scenario_file: PathBuf,
    /// Directory of its outputs, relative to the report (empty: none).
    pub output_dir: String,
    /// Figure stems (PNG shown, SVG linked).
    pub figures: Vec<String>,
    /// Settings line.
    pub settings: String,
    /// Claims.
    pub claims: Vec<Claim>,
    /// Tables.
    pub tables: Vec<Table>,
    /// Wall time (s), if measured.
    pub wall_time_s: Option<f64>,
    /// File name of its 3D replay in `output_dir`, if one was written.
    pub replay: Option<String>,
}

/// A number with 4 significant digits (scientific outside 1e-3 .. 1e5; "inf", "-inf", "NaN").
pub fn sig4(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    }
}

/// `[a, b, ...]` with [`sig4`] numbers.
pub fn sig4_list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| sig4(*x)).collect::<Vec<_>>().join(", ")
    )
}

/// A table row: a label, then [`sig4`] numbers.
pub fn sig4_row(label: impl Into<String>, v: &[f64]) -> Vec<String> {
    let mut r = vec![label.into()];
    r.extend(v.iter().map(|x| sig4(*x)));
    r
}

/// The settings line of a scenario: span, rates, seeds, factorisation, variants, stages.
pub fn settings_line(d: &RunDescription) -> String {
    let seeds: Vec<String> = d
        .signals
        .seeds
        .iter()
        .map(|(name, s)| match s {
            Some(s) => format!("{name} seed {s}"),
            None => format!("{name} explicit"),
        })
        .collect();
    let coriolis = match d.controller.coriolis {
        CoriolisForm::Exact(iorac_dynamics::Factorisation::Christoffel) => {
            "Christoffel (skew-consistent)".to_string()
        }
        CoriolisForm::Exact(iorac_dynamics::Factorisation::BodyJacobian) => {
            "body Jacobian (skew-consistent)".to_string()
        }
        CoriolisForm::Reference { fd_step } => {
            format!("the authors' forward-difference form (step {fd_step} s)")
        }
    };
    let mut stages = Vec::new();
    if d.plant.closure.is_some() {
        stages.push(
            "closed-chain plant (constrained dynamics), IO-RAC on the independent coordinates"
                .to_string(),
        );
    }
    if let Some(w) = &d.warmup {
        stages.push(format!(
            "{} s warm-up of the estimator",
            sig4(d.timing.time_of(w.samples))
        ));
    }
    if d.estimator.is_some() {
        stages.push("wrist identification (EKF) before the controller".into());
    }
    let variants: Vec<&str> = d
        .controller
        .variants
        .iter()
        .map(|v| v.name.as_str())
        .collect();
    let mut line = format!(
        "{} s at {} Hz (plant RK4) / {} Hz (controller); {}; Coriolis factorisation: {coriolis}; controllers: {}",
        sig4(d.timing.duration_s),
        sig4(d.timing.sim_rate_hz),
        sig4(d.timing.control_rate_hz),
        seeds.join(", "),
        variants.join(", ")
    );
    if !stages.is_empty() {
        line.push_str("; ");
        line.push_str(&stages.join("; "));
    }
    line
}

/// The tables of the generic figures of merit.
pub fn generic_tables(m: &GenericMerit) -> Vec<Table> {
    let mut out = Vec::new();
    let mut header = vec!["controller".to_string(), "quantity".to_string()];
    header.extend(m.coordinates.iter().cloned());
    let mut rows = Vec::new();
    for v in &m.variants {
        for w in &v.tracking {
            let label = format!("[{}, {}] s", sig4(w.window_s[0]), sig4(w.window_s[1]));
            let mut r = vec![v.name.clone(), format!("RMS ε {label}")];
            r.extend(w.rms_rad.iter().map(|x| sig4(*x)));
            rows.push(r);
            let mut r = vec![v.name.clone(), format!("max |ε| {label}")];
            r.extend(w.max_abs_rad.iter().map(|x| sig4(*x)));
            rows.push(r);
        }
    }
    out.push(Table {
        title: "Tracking errors ε = q - r per controlled coordinate (rad)".into(),
        header,
        rows,
    });
    let mut header = vec!["controller".to_string(), "quantity".to_string()];
    header.extend(m.motors.iter().cloned());
    let mut rows = Vec::new();
    for v in &m.variants {
        let mut push = |label: &str, values: &[f64]| {
            let mut r = vec![v.name.clone(), label.to_string()];
            r.extend(values.iter().map(|x| sig4(*x)));
            rows.push(r);
        };
        push("RMS u (N m)", &v.effort.rms_u);
        push("RMS u_b (N m)", &v.effort.rms_u_b);
        push("max |u| (N m)", &v.effort.max_abs_u);
        if let Some(c) = &v.chatter {
            push(
                &format!("u_b TV rate above {} Hz (N m/s)", sig4(c.cutoff_hz)),
                &c.tv_rate_above_cutoff,
            );
            push("u_b raw TV rate (N m/s)", &c.tv_rate);
        }
    }
    out.push(Table {
        title: "Effort and chattering per motor (chattering on the control samples of the last metrics window)".into(),
        header,
        rows,
    });
    let with_parameters: Vec<_> = m
        .variants
        .iter()
        .filter_map(|v| v.parameters.as_ref().map(|p| (v, p)))
        .collect();
    if let Some((_, first)) = with_parameters.first() {
        let mut header = vec!["controller".to_string(), "‖p̂(0) - p‖".to_string()];
        header.extend(
            first
                .norm_at
                .iter()
                .map(|(t, _)| format!("‖p̂ - p‖ at {} s", sig4(*t))),
        );
        let rows = with_parameters
            .iter()
            .map(|(v, p)| {
                let mut r = vec![v.name.clone(), sig4(p.initial_norm)];
                r.extend(p.norm_at.iter().map(|(_, e)| sig4(*e)));
                r
            })
            .collect();
        out.push(Table {
            title: format!(
                "Parameter errors over the {} parameters with a given true value",
                first.names.len()
            ),
            header,
            rows,
        });
    }
    for v in &m.variants {
        if let Some(e) = &v.estimator {
            let mut header = vec!["quantity".to_string()];
            header.extend(e.coordinates.iter().cloned());
            out.push(Table {
                title: format!(
                    "{}: controller state from the estimator, RMS error on the last metrics window",
                    v.name
                ),
                header,
                rows: vec![
                    sig4_row(
                        "angle (mrad)",
                        &e.angle_error_rms_rad
                            .iter()
                            .map(|x| x * 1e3)
                            .collect::<Vec<_>>(),
                    ),
                    sig4_row(
                        "rate (mrad/s)",
                        &e.rate_error_rms_rad_s
                            .iter()
                            .map(|x| x * 1e3)
                            .collect::<Vec<_>>(),
                    ),
                ],
            });
        }
    }
    out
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

fn verdict(holds: bool) -> &'static str {
    if holds {
        "holds"
    } else {
        "does not hold"
    }
}

fn claims_table(title: &str, header: &str, claims: &[&Claim], out: &mut String) {
    if claims.is_empty() {
        return;
    }
    out.push_str(&format!(
        "**{title}**\n\n| {header} | measured | verdict |\n|---|---|---|\n"
    ));
    for c in claims {
        let mut v = format!("**{}**", verdict(c.holds));
        if let Some(note) = &c.note {
            v.push_str(&format!(" — note: {note}"));
        }
        out.push_str(&format!(
            "| {} | {} | {} |\n",
            cell(&c.statement),
            cell(&c.measured),
            cell(&v)
        ));
    }
    out.push('\n');
}

/// The Markdown text of `REPORT.md` for `sections` (`preamble` goes after the title).
pub fn report_markdown(sections: &[ReportSection], preamble: &str) -> String {
    let mut out = String::from("# iorac reproduction report\n\n");
    out.push_str(preamble);
    out.push_str(
        "\n\n## Claims at a glance\n\n| scenario | claim | kind | verdict |\n|---|---|---|---|\n",
    );
    for s in sections {
        for c in &s.claims {
            let kind = match c.kind {
                ClaimKind::Paper => "paper",
                ClaimKind::Own => "own criterion",
                ClaimKind::Sanity => "sanity check",
            };
            out.push_str(&format!(
                "| {} | {} | {kind} | {} |\n",
                cell(&s.name),
                cell(&c.id),
                verdict(c.holds)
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
        if let Some(r) = &s.replay {
            out.push_str(&format!(
                " 3D replay: [{dir}/{r}]({dir}/{r}) (open in a browser).",
                dir = s.output_dir
            ));
        }
        out.push_str("\n\n");
        for f in &s.figures {
            out.push_str(&format!(
                "![{f}]({dir}/{f}.png)\n\n[SVG]({dir}/{f}.svg) · data: [{dir}/timeseries.csv]({dir}/timeseries.csv), [{dir}/summary.json]({dir}/summary.json)\n\n",
                dir = s.output_dir
            ));
        }
        let of = |k: ClaimKind| s.claims.iter().filter(|c| c.kind == k).collect::<Vec<_>>();
        claims_table(
            "Claims of the paper",
            "claim (criterion)",
            &of(ClaimKind::Paper),
            &mut out,
        );
        claims_table(
            "Criteria of our own",
            "criterion",
            &of(ClaimKind::Own),
            &mut out,
        );
        claims_table(
            "Simulator sanity checks",
            "check",
            &of(ClaimKind::Sanity),
            &mut out,
        );
        for t in &s.tables {
            markdown_table(t, &mut out);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig4_keeps_four_significant_digits_and_names_non_finite_values() {
        assert_eq!(sig4(0.012345), "0.01235");
        assert_eq!(sig4(1234.6), "1235");
        assert_eq!(sig4(2.5e-7), "2.500e-7");
        assert_eq!(sig4(f64::INFINITY), "inf");
        assert_eq!(sig4(f64::NEG_INFINITY), "-inf");
        assert_eq!(sig4(f64::NAN), "NaN");
        assert_eq!(sig4(0.0), "0");
    }

    #[test]
    fn claims_are_grouped_by_kind_and_notes_follow_the_verdict() {
        let claim = |kind, holds, note: Option<&str>| Claim {
            id: format!("x.{kind:?}"),
            kind,
            statement: "s".into(),
            measured: "m".into(),
            holds,
            note: note.map(String::from),
        };
        let section = ReportSection {
            name: "x".into(),
            description: "d".into(),
            scenario_file: PathBuf::from("x.toml"),
            output_dir: "x".into(),
            figures: vec![],
            settings: "s".into(),
            claims: vec![
                claim(ClaimKind::Paper, true, Some("the paper says similar")),
                claim(ClaimKind::Own, false, None),
                claim(ClaimKind::Sanity, true, None),
            ],
            tables: vec![],
            wall_time_s: None,
            replay: None,
        };
        let md = report_markdown(&[section], "p");
        let paper = md.find("**Claims of the paper**").expect("paper section");
        let own = md.find("**Criteria of our own**").expect("own section");
        let sanity = md
            .find("**Simulator sanity checks**")
            .expect("sanity section");
        assert!(paper < own && own < sanity);
        assert!(md.contains("**holds** — note: the paper says similar"));
        assert!(md.contains("| x | x.Own | own criterion | does not hold |"));
    }
}
