//! A long run of the paper's Fig. 4 setting (both bodies unknown, disturbance, IO-RAC) with
//! several parameter-update laws side by side (the paper's plain law of Eq. 14b, its
//! projection onto the physical parameter set, projection with sigma-modification): per
//! law and per window the distance `‖p̂ - p‖` (mean and end value), the share of samples at
//! which `p̂` is physically impossible (outside the plain physical set of its blocks:
//! negative mass or moments that violate the triangle inequality), the RMS tracking error
//! per joint and its growth against a reference window, and the supervisor's interventions.
//! Not a claim of the paper: it checks the adaptive part over a span the paper does not run
//! (see docs/experiments.md#long-run).

use iorac_control::{ParameterSet, PhysicalSet};
use iorac_sim::analysis::RunView;
use iorac_sim::plot::{Figure, FigureOut, Panel};
use iorac_sim::runner::RunOutput;
use iorac_sim::safety_report::SupervisorCounts;
use iorac_sim::scenario::RunDescription;
use serde::{Deserialize, Serialize};

use crate::common::{end_time, AnalysisError, Context, Result};
use crate::report::{sig4, Claim, ClaimKind, Table};

const ANALYSIS: &str = "long-run analysis";

/// `[analysis]` of `kind = "arm4d_long_run"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Window length (s); the run is cut into consecutive windows of this length.
    #[serde(default = "default_window")]
    pub window_s: f64,
    /// The window the last one's RMS error is compared with (s).
    #[serde(default = "default_reference_window")]
    pub reference_window: [f64; 2],
    /// Largest allowed RMS ε(last window) / RMS ε(reference window), every joint.
    #[serde(default = "default_growth_limit")]
    pub rms_growth_limit: f64,
    /// The variant with the paper's plain law.
    #[serde(default = "default_plain")]
    pub plain: String,
    /// The variant with the projection law.
    #[serde(default = "default_projection")]
    pub projection: String,
    /// The variant with projection and a robust modification.
    #[serde(default = "default_robust")]
    pub robust: String,
}

fn default_window() -> f64 {
    600.0
}
fn default_reference_window() -> [f64; 2] {
    [600.0, 1200.0]
}
fn default_growth_limit() -> f64 {
    1.05
}
fn default_plain() -> String {
    "plain".into()
}
fn default_projection() -> String {
    "projection".into()
}
fn default_robust() -> String {
    "projection_sigma".into()
}

/// The windows of a run of `end` s cut into pieces of `length` s (the last may be shorter).
pub fn windows(end: f64, length: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut a = 0.0;
    while a < end - 1e-9 {
        let b = (a + length).min(end);
        out.push([a, b]);
        a = b;
    }
    out
}

/// The figures of one variant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LawMerit {
    /// Variant name.
    pub controller: String,
    /// Windows (s).
    pub windows: Vec<[f64; 2]>,
    /// Mean of `‖p̂ - p‖` over each window.
    pub parameter_error_mean: Vec<f64>,
    /// `‖p̂ - p‖` at the end of each window.
    pub parameter_error_end: Vec<f64>,
    /// Share of the samples of each window with `p̂` outside the physical set (any block).
    pub invalid_share: Vec<f64>,
    /// The same per block: (block name, share per window).
    pub invalid_share_per_block: Vec<(String, Vec<f64>)>,
    /// Physically invalid samples over the whole run.
    pub invalid_samples: u64,
    /// Samples of the run.
    pub samples: u64,
    /// Time of the first invalid sample (s).
    pub first_invalid_s: Option<f64>,
    /// RMS ε per window (rows) and joint (columns) (rad).
    pub rms_eps_rad: Vec<Vec<f64>>,
    /// RMS ε on the reference window, per joint (rad).
    pub reference_rms_eps_rad: Vec<f64>,
    /// RMS ε(last window) / RMS ε(reference window), per joint.
    pub rms_growth: Vec<f64>,
    /// The final estimates of the masses: (parameter name, p̂, p).
    pub final_masses: Vec<(String, f64, f64)>,
    /// The supervisor's counters, if the scenario has one.
    pub supervisor: Option<SupervisorCounts>,
}

/// `‖p̂ - p‖` sampled once per second: (times, values).
pub type Trace = (Vec<f64>, Vec<f64>);

/// The figures of merit of the long run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Merit {
    /// End of the run (s).
    pub t_end_s: f64,
    /// Per variant, in variant order.
    pub laws: Vec<LawMerit>,
    /// `‖p̂ - p‖` once per second, per variant (time, value) for the figure.
    #[serde(skip)]
    pub error_trace: Vec<Trace>,
}

/// The physical set used to judge the estimates: the plain set of every block.
fn judging_set(d: &RunDescription) -> Result<ParameterSet> {
    let c = &d.controller;
    let plain: Vec<PhysicalSet> = c.blocks.iter().map(PhysicalSet::physical).collect();
    ParameterSet::new(&c.model, &c.blocks, &plain).map_err(|e| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: format!("physical parameter set: {e}"),
    })
}

fn law_merit(v: &RunView, set: &ParameterSet, s: &Settings) -> Result<(LawMerit, Trace)> {
    let d = v.description;
    let c = &d.controller;
    let end = end_time(d);
    let windows = windows(end, s.window_s);
    let np = c.np();
    let names: Vec<String> = c
        .parameter_names
        .iter()
        .map(|n| format!("p_hat.{n}"))
        .collect();
    let known: Vec<usize> = (0..np).filter(|&i| c.p_true[i].is_finite()).collect();
    let offsets = set.offsets().to_vec();
    let blocks = set.blocks();
    let mut merit = LawMerit {
        controller: v.output.name.clone(),
        windows: windows.clone(),
        parameter_error_mean: Vec::new(),
        parameter_error_end: Vec::new(),
        invalid_share: Vec::new(),
        invalid_share_per_block: blocks
            .iter()
            .map(|b| (b.name().to_string(), Vec::new()))
            .collect(),
        invalid_samples: 0,
        samples: 0,
        first_invalid_s: None,
        rms_eps_rad: Vec::new(),
        reference_rms_eps_rad: Vec::new(),
        rms_growth: Vec::new(),
        final_masses: Vec::new(),
        supervisor: v.output.supervisor.clone(),
    };
    let (mut trace_t, mut trace_e) = (Vec::new(), Vec::new());
    let every = (d.timing.sim_rate_hz.round() as usize).max(1);
    let mut p = vec![0.0; np];
    let mut done = 0usize;
    for &[a, b] in &windows {
        // Rows [a, b) (the last window includes its end).
        let mut rows = v.rows_within(a, b);
        if b < end {
            rows.end = rows.end.min(v.rows_within(b, b).start);
        }
        rows.start = rows.start.max(done);
        let columns = names
            .iter()
            .map(|n| v.column_range(n, rows.clone()))
            .collect::<std::result::Result<Vec<_>, _>>()
            .within(ANALYSIS)?;
        let len = columns.first().map_or(0, |col| col.len());
        let (mut sum, mut invalid) = (0.0, 0u64);
        let mut per_block = vec![0u64; blocks.len()];
        let mut last = f64::NAN;
        for k in 0..len {
            for (i, col) in columns.iter().enumerate() {
                p[i] = col[k];
            }
            let error = known
                .iter()
                .map(|&i| (p[i] - c.p_true[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            sum += error;
            last = error;
            let row = rows.start + k;
            if row.is_multiple_of(every) {
                trace_t.push(row as f64 / d.timing.sim_rate_hz);
                trace_e.push(error);
            }
            let mut any = false;
            for (j, block) in blocks.iter().enumerate() {
                if !block.contains(&p[offsets[j]..offsets[j] + block.len()]) {
                    per_block[j] += 1;
                    any = true;
                }
            }
            if any {
                invalid += 1;
                merit
                    .first_invalid_s
                    .get_or_insert(row as f64 / d.timing.sim_rate_hz);
            }
        }
        done = rows.end;
        let n = len.max(1) as f64;
        merit.parameter_error_mean.push(sum / n);
        merit.parameter_error_end.push(last);
        merit.invalid_share.push(invalid as f64 / n);
        for (j, count) in per_block.iter().enumerate() {
            merit.invalid_share_per_block[j].1.push(*count as f64 / n);
        }
        merit.invalid_samples += invalid;
        merit.samples += len as u64;
    }
    let m = c.n_controlled();
    // per_joint[k][w]: joint k, window w.
    let mut per_joint = Vec::with_capacity(m);
    for k in 0..m {
        let eps = v.eps(k).within(ANALYSIS)?;
        let signal = v.signal(&eps).within(ANALYSIS)?;
        per_joint.push(
            windows
                .iter()
                .map(|&[a, b]| signal.window(a, b).and_then(|x| x.rms()))
                .collect::<std::result::Result<Vec<f64>, _>>()
                .within(ANALYSIS)?,
        );
        let [a, b] = s.reference_window;
        merit
            .reference_rms_eps_rad
            .push(signal.window(a, b).and_then(|x| x.rms()).within(ANALYSIS)?);
    }
    let rms: Vec<Vec<f64>> = (0..windows.len())
        .map(|w| per_joint.iter().map(|j| j[w]).collect())
        .collect();
    if let Some(last) = rms.last() {
        merit.rms_growth = last
            .iter()
            .zip(&merit.reference_rms_eps_rad)
            .map(|(x, r)| x / r)
            .collect();
    }
    merit.rms_eps_rad = rms;
    merit.final_masses = c
        .parameter_names
        .iter()
        .enumerate()
        .filter(|(_, n)| n.ends_with(".m"))
        .map(|(i, n)| (n.clone(), v.output.final_estimates[i], c.p_true[i]))
        .collect();
    Ok((merit, (trace_t, trace_e)))
}

/// The figures of merit of the runs of `d`.
pub fn measure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<Merit> {
    for name in [&s.plain, &s.projection, &s.robust] {
        if !runs.iter().any(|r| &r.name == name) {
            return Err(AnalysisError::Scenario {
                analysis: ANALYSIS,
                message: format!("the scenario has no [[feedback]] named '{name}'"),
            });
        }
    }
    let set = judging_set(d)?;
    let mut laws = Vec::new();
    let mut error_trace = Vec::new();
    for r in runs {
        let (m, trace) = law_merit(&RunView::new(d, r), &set, s)?;
        laws.push(m);
        error_trace.push(trace);
    }
    Ok(Merit {
        t_end_s: end_time(d),
        laws,
        error_trace,
    })
}

fn law<'m>(m: &'m Merit, name: &str) -> Option<&'m LawMerit> {
    m.laws.iter().find(|l| l.controller == name)
}

fn percent(x: f64) -> String {
    format!("{} %", sig4(100.0 * x))
}

/// The long run's criteria (our own; module doc), judged on `m`.
pub fn claims(m: &Merit, s: &Settings) -> Vec<Claim> {
    let mut out = Vec::new();
    let share = |l: &LawMerit| l.invalid_samples as f64 / (l.samples.max(1) as f64);
    if let Some(l) = law(m, &s.plain) {
        out.push(Claim {
            id: "long_run.plain_law_leaves_the_physical_set".into(),
            kind: ClaimKind::Own,
            statement: format!(
                "with the paper's plain update law ('{}') the estimate becomes physically impossible during the run (the problem the projection removes)",
                l.controller
            ),
            measured: format!(
                "invalid samples {} of {} ({}), first at {} s; per window {}",
                l.invalid_samples,
                l.samples,
                percent(share(l)),
                l.first_invalid_s.map_or("-".into(), sig4),
                l.invalid_share.iter().map(|x| percent(*x)).collect::<Vec<_>>().join(", ")
            ),
            holds: l.invalid_samples > 0,
            note: None,
        });
    }
    for name in [&s.projection, &s.robust] {
        if let Some(l) = law(m, name) {
            out.push(Claim {
                id: format!("long_run.{name}_always_physical"),
                kind: ClaimKind::Own,
                statement: format!(
                    "with '{name}' the estimate is physically valid at every sample of the run"
                ),
                measured: format!("invalid samples {} of {}", l.invalid_samples, l.samples),
                holds: l.invalid_samples == 0 && l.samples > 0,
                note: None,
            });
        }
    }
    if let Some(l) = law(m, &s.robust) {
        let worst = l.rms_growth.iter().cloned().fold(f64::NAN, f64::max);
        let [a, b] = s.reference_window;
        let last = l.windows.last().copied().unwrap_or([0.0, 0.0]);
        out.push(Claim {
            id: format!("long_run.{}_tracking_holds", s.robust),
            kind: ClaimKind::Own,
            statement: format!(
                "with '{}' the RMS tracking error of the last window [{}, {}] s is at most {} times that of [{}, {}] s on every joint",
                s.robust,
                sig4(last[0]),
                sig4(last[1]),
                sig4(s.rms_growth_limit),
                sig4(a),
                sig4(b)
            ),
            measured: format!(
                "ratios {}",
                l.rms_growth.iter().map(|x| sig4(*x)).collect::<Vec<_>>().join(", ")
            ),
            holds: !l.rms_growth.is_empty()
                && l.rms_growth.iter().all(|g| g.is_finite() && *g <= s.rms_growth_limit)
                && worst.is_finite(),
            note: None,
        });
    }
    out
}

/// Tables: per law and window the parameter error, the invalid share and the RMS errors;
/// the growth against the reference window; the final masses; the supervisor's counters.
pub fn tables(m: &Merit, joints: &[String]) -> Vec<Table> {
    let mut out = Vec::new();
    let mut header = vec![
        "law".to_string(),
        "window (s)".to_string(),
        "mean ‖p̂ - p‖".to_string(),
        "invalid samples".to_string(),
    ];
    header.extend(joints.iter().map(|j| format!("RMS ε {j} (mrad)")));
    let mut rows = Vec::new();
    for l in &m.laws {
        for (w, window) in l.windows.iter().enumerate() {
            let mut row = vec![
                l.controller.clone(),
                format!("{}-{}", sig4(window[0]), sig4(window[1])),
                sig4(l.parameter_error_mean[w]),
                percent(l.invalid_share[w]),
            ];
            row.extend(l.rms_eps_rad[w].iter().map(|x| sig4(1e3 * x)));
            rows.push(row);
        }
    }
    out.push(Table {
        title: "Per window: mean parameter error, share of physically invalid samples, RMS tracking error".into(),
        header,
        rows,
    });
    let mut header = vec!["law".to_string()];
    header.extend(joints.iter().map(|j| format!("{j}: last / reference")));
    out.push(Table {
        title: "RMS tracking error of the last window relative to the reference window".into(),
        header,
        rows: m
            .laws
            .iter()
            .map(|l| {
                let mut r = vec![l.controller.clone()];
                r.extend(l.rms_growth.iter().map(|x| sig4(*x)));
                r
            })
            .collect(),
    });
    if let Some(first) = m.laws.first() {
        let mut header = vec!["law".to_string()];
        header.extend(
            first
                .final_masses
                .iter()
                .map(|(n, _, p)| format!("{n} (true {})", sig4(*p))),
        );
        header.push("sum".into());
        out.push(Table {
            title: "Final mass estimates (kg)".into(),
            header,
            rows: m
                .laws
                .iter()
                .map(|l| {
                    let mut r = vec![l.controller.clone()];
                    r.extend(l.final_masses.iter().map(|(_, x, _)| sig4(*x)));
                    r.push(sig4(l.final_masses.iter().map(|(_, x, _)| x).sum()));
                    r
                })
                .collect(),
        });
    }
    let supervised: Vec<&LawMerit> = m.laws.iter().filter(|l| l.supervisor.is_some()).collect();
    if let Some(first) = supervised.first().and_then(|l| l.supervisor.as_ref()) {
        let kinds: Vec<String> = first.interventions.keys().cloned().collect();
        let mut header = vec![
            "law".to_string(),
            "periods".to_string(),
            "safe-state periods".to_string(),
        ];
        header.extend(kinds.iter().map(|k| format!("{k} (per motor)")));
        out.push(Table {
            title: "Supervisor interventions (control periods)".into(),
            header,
            rows: supervised
                .iter()
                .filter_map(|l| l.supervisor.as_ref().map(|c| (l, c)))
                .map(|(l, c)| {
                    let mut r = vec![
                        l.controller.clone(),
                        c.periods.to_string(),
                        c.safe_state_periods.to_string(),
                    ];
                    r.extend(kinds.iter().map(|k| {
                        c.interventions
                            .get(k)
                            .map(|v| {
                                v.iter()
                                    .map(|x| x.to_string())
                                    .collect::<Vec<_>>()
                                    .join(" / ")
                            })
                            .unwrap_or_default()
                    }));
                    r
                })
                .collect(),
        });
    }
    out
}

/// The figure: `‖p̂ - p‖` over time, the invalid share per window, and the RMS error per
/// window of every joint, one line per law.
pub fn figure(d: &RunDescription, m: &Merit) -> Result<FigureOut> {
    let joints = d.controlled_names();
    let panels = 2 + joints.len();
    let rows = panels.div_ceil(2);
    let title = format!(
        "{}: {}",
        d.name(),
        d.file.description.clone().unwrap_or_default()
    );
    let mut figure = Figure::new(rows, 2).within(ANALYSIS)?.with_title(title);
    let mut error = Panel::new("(a) parameter error ‖p̂ - p‖")
        .with_x_label("t (s)")
        .with_x_range(0.0, m.t_end_s);
    for (l, (t, e)) in m.laws.iter().zip(&m.error_trace) {
        error
            .add_line(l.controller.clone(), t, e)
            .within(ANALYSIS)?;
    }
    figure.add_panel(error).within(ANALYSIS)?;
    let mids =
        |l: &LawMerit| -> Vec<f64> { l.windows.iter().map(|w| 0.5 * (w[0] + w[1])).collect() };
    let mut invalid = Panel::new("(b) physically invalid samples per window")
        .with_x_label("window centre (s)")
        .with_y_label("share (%)")
        .with_x_range(0.0, m.t_end_s);
    for l in &m.laws {
        let y: Vec<f64> = l.invalid_share.iter().map(|x| 100.0 * x).collect();
        invalid
            .add_line(l.controller.clone(), &mids(l), &y)
            .within(ANALYSIS)?;
    }
    figure.add_panel(invalid).within(ANALYSIS)?;
    for (k, joint) in joints.iter().enumerate() {
        let mut p = Panel::new(format!(
            "({}) RMS ε {joint} per window",
            (b'c' + k as u8) as char
        ))
        .with_x_label("window centre (s)")
        .with_y_label("mrad")
        .with_x_range(0.0, m.t_end_s);
        for l in &m.laws {
            let y: Vec<f64> = l.rms_eps_rad.iter().map(|w| 1e3 * w[k]).collect();
            p.add_line(l.controller.clone(), &mids(l), &y)
                .within(ANALYSIS)?;
        }
        figure.add_panel(p).within(ANALYSIS)?;
    }
    Ok(FigureOut {
        stem: d.name().to_string(),
        figure,
        size: (1600, 380 * rows as u32 + 80),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cover_the_run() {
        assert_eq!(
            windows(3600.0, 600.0),
            (0..6)
                .map(|k| [600.0 * k as f64, 600.0 * (k + 1) as f64])
                .collect::<Vec<_>>()
        );
        assert_eq!(windows(1000.0, 600.0), vec![[0.0, 600.0], [600.0, 1000.0]]);
    }
}
