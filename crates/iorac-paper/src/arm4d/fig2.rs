//! Paper Fig. 2 (the 4-DOF exoskeleton with body 2 unknown, no disturbance): figures of
//! merit, the paper's claims, tables and the figure. Tracking errors ε = q - r at every
//! plant sample; the body is the scenario's first paper-body block; parameter errors
//! p̂ - p, the COM error from paper Eq. 21 (docs/experiments.md, Fig. 2).

use iorac_sim::analysis::RunView;
use iorac_sim::plot::FigureOut;
use iorac_sim::plot::{Figure, Panel};

use crate::report::{sig4, sig4_list, sig4_row, Claim, ClaimKind, Table};
use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::RunDescription;
use serde::{Deserialize, Serialize};

use crate::arm4d::tracking_panels;
use crate::common::{
    com_error, end_time, p_true_of, paper_bodies, paper_body_com, parameter_error,
    rms_per_coordinate, AnalysisError, Context, Result,
};

const ANALYSIS: &str = "Fig. 2 analysis";

/// `[analysis]` of `kind = "arm4d_fig2"`. The RMS windows and the table times are the
/// scenario's `[metrics]` windows and sample times (the first window is the "early" one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// max |ε| is reported after this time (s).
    #[serde(default = "default_settle")]
    pub settle_after_s: f64,
    /// Relative mass tolerance (0.05 = 5 %).
    #[serde(default = "default_mass_tolerance")]
    pub mass_tolerance: f64,
    /// The mass error must stay inside the tolerance from a time at most this (s).
    #[serde(default = "default_mass_deadline")]
    pub mass_deadline_s: f64,
    /// Length of the late RMS window at the end of the run (s).
    #[serde(default = "default_late_window")]
    pub late_window_s: f64,
    /// Tracking converges if late RMS / early RMS is below this on every joint.
    #[serde(default = "default_convergence_ratio")]
    pub convergence_ratio: f64,
    /// ‖φ̃2(T)‖ / ‖φ̃2(0)‖ and ‖d̃2(T)‖ / ‖d2‖ must end below this.
    #[serde(default = "default_parameter_fraction")]
    pub parameter_fraction: f64,
    /// Plotted span of the tracking panels (s from 0).
    #[serde(default = "default_plot_window")]
    pub plot_window_s: f64,
    /// Fixed y ranges of the panels (default: from the data).
    #[serde(default)]
    pub y_ranges: YRanges,
}

/// y ranges of the Fig. 2 panels.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YRanges {
    /// Tracking errors (rad).
    pub tracking: Option<[f64; 2]>,
    /// Mass error (kg).
    pub mass: Option<[f64; 2]>,
    /// Inertia errors (kg m²).
    pub inertia: Option<[f64; 2]>,
    /// COM errors (m).
    pub com: Option<[f64; 2]>,
}

fn default_settle() -> f64 {
    30.0
}
fn default_mass_tolerance() -> f64 {
    0.05
}
fn default_mass_deadline() -> f64 {
    60.0
}
fn default_late_window() -> f64 {
    60.0
}
fn default_convergence_ratio() -> f64 {
    0.1
}
fn default_parameter_fraction() -> f64 {
    0.25
}
fn default_plot_window() -> f64 {
    60.0
}

/// Per-joint RMS ε on one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowRms {
    /// Window (s).
    pub window_s: [f64; 2],
    /// RMS ε per joint (rad).
    pub rms_eps_rad: Vec<f64>,
}

/// Parameter errors at one time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorsAt {
    /// Time (s).
    pub t_s: f64,
    /// m̃2 (kg).
    pub m_error_kg: f64,
    /// φ̃2 (kg m²).
    pub phi_error_kgm2: [f64; 3],
    /// d̃2 (m).
    pub com_error_m: [f64; 3],
}

/// The figures of merit of Fig. 2.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Merit {
    /// End of the run (s).
    pub t_end_s: f64,
    /// RMS ε on the `[metrics]` windows.
    pub windows: Vec<WindowRms>,
    /// The late window and its RMS.
    pub late: WindowRms,
    /// max |ε| after `settle_after_s` (rad).
    pub max_abs_eps_rad: Vec<f64>,
    /// m2 (kg).
    pub m_true_kg: f64,
    /// Mass tolerance (kg).
    pub mass_tolerance_kg: f64,
    /// First time |m̃2| is inside the tolerance (s).
    pub mass_first_below_s: Option<f64>,
    /// Time from which |m̃2| stays inside (s).
    pub mass_below_from_s: Option<f64>,
    /// m̃2 at t = 0 and at the end (kg).
    pub mass_error_start_end_kg: [f64; 2],
    /// Parameter errors at t = 0 and the sample times.
    pub errors_at: Vec<ErrorsAt>,
    /// ‖φ̃2‖ at 0, T/3 and T (kg m²).
    pub phi_error_norm: [f64; 3],
    /// ‖d̃2‖ at T/3 and T (m).
    pub com_error_norm: [f64; 2],
    /// The sample time nearest T/3 (s).
    pub t_mid_s: f64,
    /// ‖d2‖ (m).
    pub com_true_norm_m: f64,
}

/// The per-sample series the figure needs.
struct Series {
    m_err: Vec<f64>,
    phi_err: Vec<Vec<f64>>,
    d_err: [Vec<f64>; 3],
}

fn series(d: &RunDescription, v: &RunView) -> Result<(Series, crate::common::PaperBodyInfo)> {
    let blocks = paper_bodies(d, ANALYSIS)?;
    let body = blocks
        .into_iter()
        .next()
        .ok_or_else(|| AnalysisError::Scenario {
            analysis: ANALYSIS,
            message: "the scenario needs one paper_body block (body 2)".into(),
        })?;
    let b = &body.name;
    let m_err = parameter_error(v, &format!("{b}.m"), ANALYSIS)?;
    let phi_err: Vec<Vec<f64>> = ["phi_xx", "phi_yy", "phi_zz"]
        .iter()
        .map(|n| parameter_error(v, &format!("{b}.{n}"), ANALYSIS))
        .collect::<Result<_>>()?;
    let d_err = com_error(v, &body, &d.controller.p_true)?;
    Ok((
        Series {
            m_err,
            phi_err,
            d_err,
        },
        body,
    ))
}

/// The figures of merit of the first run of `d`.
pub fn measure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<Merit> {
    let run = runs.first().ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "no runs".into(),
    })?;
    let v = RunView::new(d, run);
    let t_column = v.t().within(ANALYSIS)?;
    let t: &[f64] = &t_column;
    let t_end = end_time(d);
    let (sr, body) = series(d, &v)?;
    let m_true = p_true_of(d, &format!("{}.m", body.name));
    let mut windows = Vec::new();
    for w in &d.metrics.windows {
        windows.push(WindowRms {
            window_s: *w,
            rms_eps_rad: rms_per_coordinate(&v, *w)?,
        });
    }
    let late_w = [t_end - s.late_window_s.min(t_end / 2.0), t_end];
    let late = WindowRms {
        window_s: late_w,
        rms_eps_rad: rms_per_coordinate(&v, late_w)?,
    };
    let settle = [s.settle_after_s, t_end];
    let m = d.controller.n_controlled();
    let max_abs_eps_rad: Vec<f64> = (0..m)
        .map(|k| -> Result<f64> {
            let e = v.eps(k).within(ANALYSIS)?;
            v.signal(&e)
                .and_then(|x| x.window(settle[0], settle[1]))
                .and_then(|x| x.max_abs())
                .within(ANALYSIS)
        })
        .collect::<Result<_>>()?;
    let tol = s.mass_tolerance * m_true.abs();
    let first_below = sr.m_err.iter().position(|e| e.abs() < tol).map(|k| t[k]);
    let last_above = sr.m_err.iter().rposition(|e| e.abs() >= tol);
    let below_from = match last_above {
        None => Some(0.0),
        Some(k) if k + 1 < t.len() => Some(t[k + 1]),
        Some(_) => None,
    };
    let mut times = vec![0.0];
    times.extend(d.metrics.sample_times_s.iter().copied());
    let errors_at = times
        .iter()
        .map(|&ts| ErrorsAt {
            t_s: ts,
            m_error_kg: v.at(&sr.m_err, ts),
            phi_error_kgm2: [0, 1, 2].map(|i| v.at(&sr.phi_err[i], ts)),
            com_error_m: [0, 1, 2].map(|i| v.at(&sr.d_err[i], ts)),
        })
        .collect();
    let phi_norm = |k: usize| (0..3).map(|i| sr.phi_err[i][k].powi(2)).sum::<f64>().sqrt();
    let d_norm = |k: usize| (0..3).map(|i| sr.d_err[i][k].powi(2)).sum::<f64>().sqrt();
    let k_end = t.len() - 1;
    let k_mid = ((t_end / 3.0) * v.rate()).round() as usize;
    let com_true_norm_m = paper_body_com(
        &body.vertices,
        &d.controller.p_true[body.offset..body.offset + 7],
    )
    .norm();
    Ok(Merit {
        t_end_s: t_end,
        windows,
        late,
        max_abs_eps_rad,
        m_true_kg: m_true,
        mass_tolerance_kg: tol,
        mass_first_below_s: first_below,
        mass_below_from_s: below_from,
        mass_error_start_end_kg: [sr.m_err[0], *sr.m_err.last().unwrap_or(&f64::NAN)],
        errors_at,
        phi_error_norm: [phi_norm(0), phi_norm(k_mid), phi_norm(k_end)],
        com_error_norm: [d_norm(k_mid), d_norm(k_end)],
        t_mid_s: t[k_mid],
        com_true_norm_m,
    })
}

/// The paper's claims about Fig. 2, judged on `m`.
pub fn claims(m: &Merit, s: &Settings) -> Vec<Claim> {
    let early = m.windows.first();
    let early_w = early.map_or([0.0, 0.0], |w| w.window_s);
    let ratios: Vec<f64> = match early {
        Some(e) => e
            .rms_eps_rad
            .iter()
            .zip(&m.late.rms_eps_rad)
            .map(|(e, l)| l / e)
            .collect(),
        None => vec![f64::NAN],
    };
    let [m_err0, m_err_end] = m.mass_error_start_end_kg;
    let [phi0, phi_mid, phi_end] = m.phi_error_norm;
    let [d_mid, d_end] = m.com_error_norm;
    let pf = s.parameter_fraction;
    vec![
        Claim {
            id: "fig2.tracking_converges".into(),
            kind: ClaimKind::Paper,
            statement: format!(
                "Tracking errors converge: per-joint RMS ε on the last window [{}, {}] s is below {} % of the RMS on [{}, {}] s",
                sig4(m.late.window_s[0]),
                sig4(m.late.window_s[1]),
                sig4(100.0 * s.convergence_ratio),
                sig4(early_w[0]),
                sig4(early_w[1])
            ),
            measured: format!(
                "late/early RMS ratio per joint: {}; max |ε| after {} s: {} rad",
                sig4_list(&ratios),
                sig4(s.settle_after_s),
                sig4_list(&m.max_abs_eps_rad)
            ),
            holds: ratios.iter().all(|r| *r < s.convergence_ratio),
            note: None,
        },
        Claim {
            id: "fig2.mass_within_tolerance".into(),
            kind: ClaimKind::Paper,
            statement: format!(
                "m̃2 converges quickly: |m̂2 - m2| < {} % of m2 ({} kg) from some time ≤ {} s on",
                sig4(100.0 * s.mass_tolerance),
                sig4(m.mass_tolerance_kg),
                sig4(s.mass_deadline_s)
            ),
            measured: format!(
                "first below at {} s, below from {} s on (m̃2(0) = {} kg, m̃2({} s) = {} kg)",
                m.mass_first_below_s.map_or("never".into(), sig4),
                m.mass_below_from_s.map_or("never".into(), sig4),
                sig4(m_err0),
                sig4(m.t_end_s),
                sig4(m_err_end)
            ),
            holds: m.mass_below_from_s.is_some_and(|t| t <= s.mass_deadline_s),
            note: None,
        },
        Claim {
            id: "fig2.phi_com_converge".into(),
            kind: ClaimKind::Paper,
            statement: format!(
                "φ̃2 and d̃2 converge (more slowly): at the end ‖φ̃2‖ < {} % of ‖φ̃2(0)‖ and ‖d̃2‖ < {} % of ‖d2‖, both smaller than at T/3",
                100.0 * pf,
                100.0 * pf
            ),
            measured: format!(
                "‖φ̃2‖: {} (t = 0), {} (t = {} s), {} (t = {} s) kg m²; ‖d̃2‖: {} (t = {} s), {} (t = {} s) m, ‖d2‖ = {} m",
                sig4(phi0),
                sig4(phi_mid),
                sig4(m.t_mid_s),
                sig4(phi_end),
                sig4(m.t_end_s),
                sig4(d_mid),
                sig4(m.t_mid_s),
                sig4(d_end),
                sig4(m.t_end_s),
                sig4(m.com_true_norm_m)
            ),
            holds: phi_end < pf * phi0
                && d_end < pf * m.com_true_norm_m
                && phi_end < phi_mid
                && d_end < d_mid,
            note: None,
        },
    ]
}

/// The tables of Fig. 2.
pub fn tables(m: &Merit, s: &Settings, joints: &[String]) -> Vec<Table> {
    let mut header = vec!["quantity".to_string()];
    header.extend(joints.iter().cloned());
    let mut tracking = Table {
        title: "Fig. 2 tracking: per-joint RMS ε and max |ε| (rad)".into(),
        header,
        rows: Vec::new(),
    };
    for w in &m.windows {
        tracking.rows.push(sig4_row(
            format!(
                "RMS ε on [{}, {}] s",
                sig4(w.window_s[0]),
                sig4(w.window_s[1])
            ),
            &w.rms_eps_rad,
        ));
    }
    tracking.rows.push(sig4_row(
        format!(
            "max |ε| on [{}, {}] s",
            sig4(s.settle_after_s),
            sig4(m.t_end_s)
        ),
        &m.max_abs_eps_rad,
    ));
    let mut params = Table {
        title: "Fig. 2 parameter errors (m̃2 kg, φ̃2 kg m², d̃2 m)".into(),
        header: [
            "t (s)", "m̃2", "φ̃2,xx", "φ̃2,yy", "φ̃2,zz", "d̃2,x", "d̃2,y", "d̃2,z",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    for e in &m.errors_at {
        let mut r = vec![sig4(e.t_s), sig4(e.m_error_kg)];
        r.extend(e.phi_error_kgm2.iter().map(|x| sig4(*x)));
        r.extend(e.com_error_m.iter().map(|x| sig4(*x)));
        params.rows.push(r);
    }
    vec![tracking, params]
}

fn with_range(p: Panel, r: Option<[f64; 2]>) -> Panel {
    match r {
        Some([a, b]) => p.with_y_range(a, b),
        None => p,
    }
}

/// The figure of Fig. 2: tracking of the four joints, the errors, the parameter errors.
pub fn figure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<FigureOut> {
    let run = runs.first().ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "no runs".into(),
    })?;
    let v = RunView::new(d, run);
    let t_column = v.t().within(ANALYSIS)?;
    let t: &[f64] = &t_column;
    let t_end = end_time(d);
    let (sr, _) = series(d, &v)?;
    let w = [0.0, s.plot_window_s.min(t_end)];
    let title = format!(
        "{}: {}",
        d.name(),
        d.file.description.clone().unwrap_or_default()
    );
    let mut figure = Figure::new(4, 2).within(ANALYSIS)?.with_title(title);
    tracking_panels(&v, w, &mut figure)?;
    let mut e = Panel::new("(e) tracking errors")
        .with_x_label("t (s)")
        .with_y_label("ε (rad)")
        .with_x_range(w[0], w[1]);
    for (k, joint) in d.controlled_names().iter().enumerate() {
        e.add_line(format!("ε {joint}"), t, &v.eps(k).within(ANALYSIS)?)
            .within(ANALYSIS)?;
    }
    figure
        .add_panel(with_range(e, s.y_ranges.tracking))
        .within(ANALYSIS)?;
    let f = Panel::new("(f) mass error")
        .with_x_label("t (s)")
        .with_y_label("m2 error (kg)")
        .with_x_range(w[0], w[1])
        .with_line("m2 error", t, &sr.m_err)
        .within(ANALYSIS)?;
    figure
        .add_panel(with_range(f, s.y_ranges.mass))
        .within(ANALYSIS)?;
    let mut g = Panel::new("(g) inertia errors")
        .with_x_label("t (s)")
        .with_y_label("φ2 error (kg m²)")
        .with_x_range(0.0, t_end);
    for (i, n) in ["xx", "yy", "zz"].iter().enumerate() {
        g.add_line(format!("φ2,{n} error"), t, &sr.phi_err[i])
            .within(ANALYSIS)?;
    }
    figure
        .add_panel(with_range(g, s.y_ranges.inertia))
        .within(ANALYSIS)?;
    let mut h = Panel::new("(h) COM errors")
        .with_x_label("t (s)")
        .with_y_label("d2 error (m)")
        .with_x_range(0.0, t_end);
    for (i, n) in ["x", "y", "z"].iter().enumerate() {
        h.add_line(format!("d2,{n} error"), t, &sr.d_err[i])
            .within(ANALYSIS)?;
    }
    figure
        .add_panel(with_range(h, s.y_ranges.com))
        .within(ANALYSIS)?;
    Ok(FigureOut {
        stem: d.name().to_string(),
        figure,
        size: (1600, 2000),
    })
}
