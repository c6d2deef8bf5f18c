//! iorac-paper: the case studies of the IO-RAC paper (Wang and Barry, "Inverse Optimal
//! Robust Adaptive Controller for Upper Limb Rehabilitation Exoskeletons With Inertia and
//! Load Uncertainties") on top of the generic engine `iorac-sim`: one analysis per figure
//! (figures of merit as data, the paper's claims with verdicts, tables and figures) and the
//! Fig. 6 overview across scenarios. A scenario selects its analysis with
//! `[analysis] kind = "..."`; [`compile`] checks its keys before the run.
//!
//! * [`arm4d`]: Figs. 2, 3 (with numerical identifiability, paper Eq. 22) and 4, and a long
//!   run of the Fig. 4 setting comparing update laws;
//! * [`tawe`]: Fig. 6 per scenario and the overview;
//! * [`common`]: the paper body's centre of mass (paper Eq. 21) and shared helpers;
//! * [`report`]: claims, tables and the Markdown of `REPORT.md`.

#![deny(missing_docs)]
// `ScenarioError` is returned once per load (never in a loop).
#![allow(clippy::result_large_err)]

pub mod arm4d;
pub mod common;
pub mod report;
pub mod tawe;

use iorac_sim::plot::FigureOut;

use crate::report::{Claim, Table};
use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::{RunDescription, ScenarioError};
use serde::Deserialize;
use serde_json::Value;

pub use common::{AnalysisError, Result};

/// The analysis a scenario selects, with its checked settings.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Analysis {
    /// Paper Fig. 2.
    Arm4dFig2(arm4d::fig2::Settings),
    /// Paper Fig. 3.
    Arm4dFig3(arm4d::fig3::Settings),
    /// Paper Fig. 4.
    Arm4dFig4(arm4d::fig4::Settings),
    /// The Fig. 4 setting over a long run, update laws side by side.
    Arm4dLongRun(arm4d::long_run::Settings),
    /// Paper Fig. 6.
    TaweFig6(tawe::fig6::Settings),
}

/// The kinds of [`Analysis`], as written in scenario files.
pub const KINDS: [&str; 5] = [
    "arm4d_fig2",
    "arm4d_fig3",
    "arm4d_fig4",
    "arm4d_long_run",
    "tawe_fig6",
];

fn invalid(d: &RunDescription, key: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        location: d.source.location(key),
        key: key.to_string(),
        message: message.into(),
    }
}

fn check_window(
    d: &RunDescription,
    key: &str,
    w: [f64; 2],
) -> std::result::Result<(), ScenarioError> {
    let end = common::end_time(d);
    let [a, b] = w;
    if a.is_finite() && b.is_finite() && a >= 0.0 && a < b && b <= end + 1e-9 {
        Ok(())
    } else {
        Err(invalid(
            d,
            key,
            format!("[{a}, {b}] must satisfy 0 <= start < end <= {end} s (the run)"),
        ))
    }
}

fn check_range(
    d: &RunDescription,
    key: &str,
    r: Option<[f64; 2]>,
) -> std::result::Result<(), ScenarioError> {
    match r {
        Some([a, b]) if !(a.is_finite() && b.is_finite() && a < b) => Err(invalid(
            d,
            key,
            format!("[{a}, {b}] must be finite with low < high"),
        )),
        _ => Ok(()),
    }
}

fn check_fraction(
    d: &RunDescription,
    key: &str,
    v: f64,
    low: f64,
    high: f64,
) -> std::result::Result<(), ScenarioError> {
    if v.is_finite() && v > low && v < high {
        Ok(())
    } else {
        Err(invalid(d, key, format!("{v} must lie in ({low}, {high})")))
    }
}

fn check_positive(d: &RunDescription, key: &str, v: f64) -> std::result::Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(d, key, format!("{v} must be finite and > 0")))
    }
}

fn validate(d: &RunDescription, a: &Analysis) -> std::result::Result<(), ScenarioError> {
    let end = common::end_time(d);
    match a {
        Analysis::Arm4dFig2(s) => {
            check_fraction(d, "analysis.mass_tolerance", s.mass_tolerance, 0.0, 1.0)?;
            check_fraction(
                d,
                "analysis.convergence_ratio",
                s.convergence_ratio,
                0.0,
                1.0,
            )?;
            check_fraction(
                d,
                "analysis.parameter_fraction",
                s.parameter_fraction,
                0.0,
                1.0,
            )?;
            check_window(d, "analysis.settle_after_s", [s.settle_after_s, end])?;
            check_window(d, "analysis.mass_deadline_s", [0.0, s.mass_deadline_s])?;
            check_positive(d, "analysis.late_window_s", s.late_window_s)?;
            check_positive(d, "analysis.plot_window_s", s.plot_window_s)?;
            let y = &s.y_ranges;
            check_range(d, "analysis.y_ranges.tracking", y.tracking)?;
            check_range(d, "analysis.y_ranges.mass", y.mass)?;
            check_range(d, "analysis.y_ranges.inertia", y.inertia)?;
            check_range(d, "analysis.y_ranges.com", y.com)?;
        }
        Analysis::Arm4dFig3(s) => {
            check_fraction(d, "analysis.c_phi_tolerance", s.c_phi_tolerance, 0.0, 1.0)?;
            check_fraction(
                d,
                "analysis.phi_zz_stall_fraction",
                s.phi_zz_stall_fraction,
                0.0,
                1.0,
            )?;
            check_fraction(
                d,
                "analysis.singular_value_threshold",
                s.singular_value_threshold,
                0.0,
                1.0,
            )?;
            check_positive(
                d,
                "analysis.tracking_rms_limit_rad",
                s.tracking_rms_limit_rad,
            )?;
            if d.output.snapshot_every == 0 {
                return Err(invalid(
                    d,
                    "output.regressor_every_s",
                    "the Fig. 3 identifiability analysis needs J_p snapshots: set regressor_every_s > 0",
                ));
            }
            let y = &s.y_ranges;
            check_range(d, "analysis.y_ranges.mass", y.mass)?;
            check_range(d, "analysis.y_ranges.inertia", y.inertia)?;
            check_range(d, "analysis.y_ranges.c_phi", y.c_phi)?;
            check_range(d, "analysis.y_ranges.com", y.com)?;
        }
        Analysis::Arm4dFig4(s) => {
            if s.comparison_windows.is_empty() {
                return Err(invalid(
                    d,
                    "analysis.comparison_windows",
                    "needs at least one window",
                ));
            }
            for (k, w) in s.comparison_windows.iter().enumerate() {
                check_window(d, &format!("analysis.comparison_windows[{k}]"), *w)?;
            }
            if d.metrics.chatter_cutoff_hz.is_none() {
                return Err(invalid(
                    d,
                    "metrics.chatter_cutoff_hz",
                    "the Fig. 4 analysis needs the chattering cutoff (Hz)",
                ));
            }
            check_positive(d, "analysis.chatter_ratio", s.chatter_ratio)?;
            check_positive(d, "analysis.error_spread", s.error_spread)?;
            let [lo, hi] = s.error_ratio_range;
            if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
                return Err(invalid(
                    d,
                    "analysis.error_ratio_range",
                    format!("[{lo}, {hi}] must satisfy 0 < low < high"),
                ));
            }
            let m = d.controller.n_controlled();
            if let Some(j) = s
                .larger_feedback_joints
                .iter()
                .find(|j| **j == 0 || **j > m)
            {
                return Err(invalid(
                    d,
                    "analysis.larger_feedback_joints",
                    format!("joint {j} does not exist; joints are numbered 1 ..= {m}"),
                ));
            }
            for (key, ranges) in [
                ("analysis.eps_y_ranges", &s.eps_y_ranges),
                ("analysis.feedback_y_ranges", &s.feedback_y_ranges),
            ] {
                if let Some(r) = ranges {
                    for (k, x) in r.iter().enumerate() {
                        check_range(d, &format!("{key}[{k}]"), Some(*x))?;
                    }
                }
            }
        }
        Analysis::Arm4dLongRun(s) => {
            check_window(d, "analysis.window_s", [0.0, s.window_s])?;
            check_window(d, "analysis.reference_window", s.reference_window)?;
            if !(s.rms_growth_limit.is_finite() && s.rms_growth_limit >= 1.0) {
                return Err(invalid(
                    d,
                    "analysis.rms_growth_limit",
                    format!("{} must be finite and >= 1", s.rms_growth_limit),
                ));
            }
            for (key, name) in [
                ("analysis.plain", &s.plain),
                ("analysis.projection", &s.projection),
                ("analysis.robust", &s.robust),
            ] {
                if !d.controller.variants.iter().any(|v| &v.name == name) {
                    let names: Vec<&str> = d
                        .controller
                        .variants
                        .iter()
                        .map(|v| v.name.as_str())
                        .collect();
                    return Err(invalid(
                        d,
                        key,
                        format!(
                            "'{name}' is not a [[feedback]] of this scenario; they are: {}",
                            names.join(", ")
                        ),
                    ));
                }
            }
        }
        Analysis::TaweFig6(s) => {
            check_positive(d, "analysis.tremor_window_s", s.tremor_window_s)?;
            if s.tremor_window_s > end {
                return Err(invalid(
                    d,
                    "analysis.tremor_window_s",
                    format!("{} s is longer than the run ({end} s)", s.tremor_window_s),
                ));
            }
            let [lo, hi] = s.tremor_band_hz;
            let nyquist = d.timing.sim_rate_hz / 2.0;
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi < nyquist) {
                return Err(invalid(
                    d,
                    "analysis.tremor_band_hz",
                    format!("[{lo}, {hi}] must satisfy 0 <= low < high < {nyquist} Hz"),
                ));
            }
            if let Some(f) = &s.fft_lines_hz {
                if let Some(x) = f
                    .iter()
                    .find(|x| !(x.is_finite() && **x > 0.0 && **x < nyquist))
                {
                    return Err(invalid(
                        d,
                        "analysis.fft_lines_hz",
                        format!("{x} Hz must lie in (0, {nyquist}) Hz"),
                    ));
                }
            }
            check_positive(d, "analysis.converged_rms_rad", s.converged_rms_rad)?;
            check_positive(d, "analysis.residual_limit", s.residual_limit)?;
            check_positive(d, "analysis.spectrum_max_hz", s.spectrum_max_hz)?;
            if let Some(r) = s.ratio_limit {
                check_positive(d, "analysis.ratio_limit", r)?;
            }
            check_range(d, "analysis.y_ranges.angles", s.y_ranges.angles)?;
            check_range(d, "analysis.y_ranges.errors", s.y_ranges.errors)?;
        }
    }
    Ok(())
}

/// The analysis of a compiled scenario (`None` without an `[analysis]` table), its keys
/// read from the scenario's `[analysis]` table (errors name the file, the line and the key)
/// and its values checked against the scenario (windows inside the run, thresholds in range).
pub fn compile(d: &RunDescription) -> std::result::Result<Option<Analysis>, ScenarioError> {
    let Some(table) = &d.file.analysis else {
        return Ok(None);
    };
    let kind = table.get("kind").and_then(|k| k.as_str()).unwrap_or("");
    if !KINDS.contains(&kind) {
        return Err(invalid(
            d,
            "analysis.kind",
            format!("'{kind}' is not an analysis; allowed: {}", KINDS.join(", ")),
        ));
    }
    let analysis = Analysis::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
        let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
        // serde names the offending field in backquotes: locate it in the file.
        let key = message
            .split('`')
            .nth(1)
            .filter(|k| table.contains_key(*k))
            .map_or("analysis".to_string(), |k| format!("analysis.{k}"));
        ScenarioError::Parse {
            location: d.source.location(&key),
            message: format!("[analysis] {message}"),
        }
    })?;
    validate(d, &analysis)?;
    Ok(Some(analysis))
}

/// What an analysis gives the report.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Its figures of merit (summary.json `analysis`).
    pub merit: Value,
    /// Claims with verdicts.
    pub claims: Vec<Claim>,
    /// Tables.
    pub tables: Vec<Table>,
    /// Figures.
    pub figures: Vec<FigureOut>,
    /// The Fig. 6 entry of the overview (Fig. 6 scenarios).
    pub overview: Option<tawe::overview::Entry>,
}

fn json(analysis: &'static str, v: &impl serde::Serialize) -> Result<Value> {
    serde_json::to_value(v).map_err(|e| AnalysisError::Scenario {
        analysis,
        message: format!("figures of merit cannot be written: {e}"),
    })
}

/// Runs analysis `a` on the runs of `d`.
pub fn analyse(d: &RunDescription, runs: &[RunOutput], a: &Analysis) -> Result<Outcome> {
    use arm4d::{fig2, fig3, fig4};
    use tawe::fig6;
    Ok(match a {
        Analysis::Arm4dFig2(s) => {
            let m = fig2::measure(d, runs, s)?;
            Outcome {
                merit: json("Fig. 2", &m)?,
                claims: fig2::claims(&m, s),
                tables: fig2::tables(&m, s, &d.controlled_names()),
                figures: vec![fig2::figure(d, runs, s)?],
                overview: None,
            }
        }
        Analysis::Arm4dFig3(s) => {
            let m = fig3::measure(d, runs, s)?;
            let period = d.file.output.regressor_every_s;
            Outcome {
                merit: json("Fig. 3", &m)?,
                claims: fig3::claims(&m, s),
                tables: fig3::tables(&m, period),
                figures: vec![fig3::figure(d, runs, s)?],
                overview: None,
            }
        }
        Analysis::Arm4dFig4(s) => {
            let m = fig4::measure(d, runs, s)?;
            Outcome {
                merit: json("Fig. 4", &m)?,
                claims: fig4::claims(&m, s),
                tables: fig4::tables(&m),
                figures: vec![fig4::figure(d, runs, s)?],
                overview: None,
            }
        }
        Analysis::Arm4dLongRun(s) => {
            let m = arm4d::long_run::measure(d, runs, s)?;
            Outcome {
                merit: json("long run", &m)?,
                claims: arm4d::long_run::claims(&m, s),
                tables: arm4d::long_run::tables(&m, &d.controlled_names()),
                figures: vec![arm4d::long_run::figure(d, &m)?],
                overview: None,
            }
        }
        Analysis::TaweFig6(s) => {
            let m = fig6::measure(d, runs, s)?;
            Outcome {
                merit: json("Fig. 6", &m)?,
                claims: fig6::claims(&m, s),
                tables: fig6::tables(&m, d),
                figures: vec![fig6::figure(d, runs, s)?],
                overview: Some(tawe::overview::Entry {
                    settings: s.clone(),
                    merit: m,
                }),
            }
        }
    })
}
