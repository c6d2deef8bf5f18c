//! Paper Fig. 3 (both bodies of the 4-DOF exoskeleton unknown, no disturbance): the
//! estimation errors, the convergence of the identifiable combinations c_φ (paper Eq. 22),
//! the stall of φ2,zz, numerical identifiability, tracking, tables and the figure
//! (docs/experiments.md, Fig. 3). The bodies are the scenario's first two paper-body blocks.

use iorac_sim::analysis::RunView;
use iorac_sim::plot::FigureOut;
use iorac_sim::plot::{Figure, Panel};

use crate::report::{sig4, sig4_list, Claim, ClaimKind, Table};
use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::RunDescription;
use serde::{Deserialize, Serialize};

use super::identifiability;
use crate::common::{
    com_error, end_time, p_true_of, paper_bodies, parameter_error, rms_per_coordinate,
    AnalysisError, Context, PaperBodyInfo, Result,
};

const ANALYSIS: &str = "Fig. 3 analysis";

/// `[analysis]` of `kind = "arm4d_fig3"`; the table times are `[metrics] sample_times_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// |c̃φ,k(T)| must end below this fraction of |cφ,k| ...
    #[serde(default = "default_c_phi_tolerance")]
    pub c_phi_tolerance: f64,
    /// ... while |φ̃2,zz(T)| stays above this fraction of φ2,zz.
    #[serde(default = "default_stall_fraction")]
    pub phi_zz_stall_fraction: f64,
    /// Singular values below this times the largest count as zero.
    #[serde(default = "default_sv_threshold")]
    pub singular_value_threshold: f64,
    /// Tracking stays good: RMS ε on the second half below this on every joint (rad).
    #[serde(default = "default_tracking_limit")]
    pub tracking_rms_limit_rad: f64,
    /// Fixed y ranges of the panels (default: from the data).
    #[serde(default)]
    pub y_ranges: YRanges,
}

/// y ranges of the Fig. 3 panels.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YRanges {
    /// Mass errors (kg).
    pub mass: Option<[f64; 2]>,
    /// Inertia errors (kg m²).
    pub inertia: Option<[f64; 2]>,
    /// c_φ errors (kg m²).
    pub c_phi: Option<[f64; 2]>,
    /// COM error norms (m).
    pub com: Option<[f64; 2]>,
}

fn default_c_phi_tolerance() -> f64 {
    0.05
}
fn default_stall_fraction() -> f64 {
    0.1
}
fn default_sv_threshold() -> f64 {
    1e-9
}
fn default_tracking_limit() -> f64 {
    0.05
}

/// Estimation errors at one time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorsAt {
    /// Time (s).
    pub t_s: f64,
    /// m̃1, m̃2 (kg).
    pub mass_error_kg: [f64; 2],
    /// φ̃1 (xx, yy, zz) then φ̃2 (kg m²).
    pub phi_error_kgm2: [f64; 6],
    /// c̃φ (kg m²).
    pub c_phi_error_kgm2: [f64; 3],
    /// ‖d̃1‖, ‖d̃2‖ (m).
    pub com_error_norm_m: [f64; 2],
}

/// The figures of merit of Fig. 3.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Merit {
    /// End of the run (s).
    pub t_end_s: f64,
    /// The second half of the run (s).
    pub late_window_s: [f64; 2],
    /// RMS ε on it (rad).
    pub late_rms_eps_rad: Vec<f64>,
    /// cφ (kg m²).
    pub c_phi_true_kgm2: [f64; 3],
    /// φ2,zz (kg m²).
    pub phi2_zz_true_kgm2: f64,
    /// Errors at t = 0, the sample times and the end.
    pub errors_at: Vec<ErrorsAt>,
    /// c̃φ at 0 and at the end.
    pub c_phi_error_start_end: [[f64; 3]; 2],
    /// φ̃2,zz at 0 and at the end.
    pub phi2_zz_error_start_end: [f64; 2],
    /// Identifiability.
    pub identifiability: identifiability::Merit,
}

struct Series {
    m: [Vec<f64>; 2],
    phi: Vec<Vec<f64>>,
    c_phi: [Vec<f64>; 3],
    d_norm: [Vec<f64>; 2],
}

fn two_bodies(d: &RunDescription) -> Result<Vec<PaperBodyInfo>> {
    let blocks = paper_bodies(d, ANALYSIS)?;
    if blocks.len() < 2 {
        return Err(AnalysisError::Scenario {
            analysis: ANALYSIS,
            message: "the scenario needs two paper_body blocks [body 1, body 2]".into(),
        });
    }
    Ok(blocks)
}

fn series(d: &RunDescription, v: &RunView, blocks: &[PaperBodyInfo]) -> Result<Series> {
    let (b1, b2) = (&blocks[0].name, &blocks[1].name);
    let pe = |n: &str| parameter_error(v, n, ANALYSIS);
    let m = [pe(&format!("{b1}.m"))?, pe(&format!("{b2}.m"))?];
    let phi: Vec<Vec<f64>> = [b1, b2]
        .iter()
        .flat_map(|b| {
            ["phi_xx", "phi_yy", "phi_zz"]
                .iter()
                .map(move |n| format!("{b}.{n}"))
        })
        .map(|n| pe(&n))
        .collect::<Result<_>>()?;
    // phi = [1xx, 1yy, 1zz, 2xx, 2yy, 2zz]
    let c_phi = [
        phi[4].iter().zip(&phi[5]).map(|(a, b)| a - b).collect(),
        phi[1].iter().zip(&phi[5]).map(|(a, b)| a + b).collect(),
        phi[2].iter().zip(&phi[5]).map(|(a, b)| a + b).collect(),
    ];
    let norm3 = |e: &[Vec<f64>; 3]| -> Vec<f64> {
        (0..e[0].len())
            .map(|k| (e[0][k].powi(2) + e[1][k].powi(2) + e[2][k].powi(2)).sqrt())
            .collect()
    };
    let d1 = com_error(v, &blocks[0], &d.controller.p_true)?;
    let d2 = com_error(v, &blocks[1], &d.controller.p_true)?;
    Ok(Series {
        m,
        phi,
        c_phi,
        d_norm: [norm3(&d1), norm3(&d2)],
    })
}

/// The figures of merit of the first run of `d`.
pub fn measure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<Merit> {
    let run = runs.first().ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "no runs".into(),
    })?;
    let v = RunView::new(d, run);
    let t_end = end_time(d);
    let blocks = two_bodies(d)?;
    let sr = series(d, &v, &blocks)?;
    let (b1, b2) = (&blocks[0].name, &blocks[1].name);
    let phi_true: Vec<f64> = [b1, b2]
        .iter()
        .flat_map(|b| {
            ["phi_xx", "phi_yy", "phi_zz"]
                .iter()
                .map(move |n| format!("{b}.{n}"))
        })
        .map(|n| p_true_of(d, &n))
        .collect();
    let c_phi_true = [
        phi_true[4] - phi_true[5],
        phi_true[1] + phi_true[5],
        phi_true[2] + phi_true[5],
    ];
    let late_w = [t_end / 2.0, t_end];
    let late_rms = rms_per_coordinate(&v, late_w)?;
    let mut times = vec![0.0];
    times.extend(d.metrics.sample_times_s.iter().copied());
    let errors_at = times
        .iter()
        .map(|&ts| ErrorsAt {
            t_s: ts,
            mass_error_kg: [v.at(&sr.m[0], ts), v.at(&sr.m[1], ts)],
            phi_error_kgm2: [0, 1, 2, 3, 4, 5].map(|i| v.at(&sr.phi[i], ts)),
            c_phi_error_kgm2: [0, 1, 2].map(|i| v.at(&sr.c_phi[i], ts)),
            com_error_norm_m: [v.at(&sr.d_norm[0], ts), v.at(&sr.d_norm[1], ts)],
        })
        .collect();
    let last = |x: &[f64]| *x.last().unwrap_or(&f64::NAN);
    Ok(Merit {
        t_end_s: t_end,
        late_window_s: late_w,
        late_rms_eps_rad: late_rms,
        c_phi_true_kgm2: c_phi_true,
        phi2_zz_true_kgm2: phi_true[5],
        errors_at,
        c_phi_error_start_end: [
            [0, 1, 2].map(|i| sr.c_phi[i][0]),
            [0, 1, 2].map(|i| last(&sr.c_phi[i])),
        ],
        phi2_zz_error_start_end: [sr.phi[5][0], last(&sr.phi[5])],
        identifiability: identifiability::measure(d, run, &blocks, s.singular_value_threshold)?,
    })
}

/// The paper's claims about Fig. 3, judged on `m`.
pub fn claims(m: &Merit, s: &Settings) -> Vec<Claim> {
    let end = &m.c_phi_error_start_end[1];
    let rel: Vec<f64> = end
        .iter()
        .zip(&m.c_phi_true_kgm2)
        .map(|(e, c)| e.abs() / c.abs())
        .collect();
    let [zz0, zz_end] = m.phi2_zz_error_start_end;
    let zz_true = m.phi2_zz_true_kgm2;
    vec![
        Claim {
            id: "fig3.c_phi_converges".into(),
            kind: ClaimKind::Paper,
            statement: format!(
                "c̃φ (Eq. 22) converges: |c̃φ,k(T)| < {} % of |cφ,k| for k = 1, 2, 3",
                sig4(100.0 * s.c_phi_tolerance)
            ),
            measured: format!(
                "c̃φ(T = {} s) = {} kg m² (cφ = {}), relative {}; c̃φ(0) = {}",
                sig4(m.t_end_s),
                sig4_list(end),
                sig4_list(&m.c_phi_true_kgm2),
                sig4_list(&rel),
                sig4_list(&m.c_phi_error_start_end[0])
            ),
            holds: rel.iter().all(|r| *r < s.c_phi_tolerance),
            note: None,
        },
        Claim {
            id: "fig3.phi2zz_does_not_converge".into(),
            kind: ClaimKind::Paper,
            statement: format!(
                "φ̃2,zz does not converge to zero: |φ̃2,zz(T)| > {} % of φ2,zz",
                sig4(100.0 * s.phi_zz_stall_fraction)
            ),
            measured: format!(
                "φ̃2,zz(T) = {} kg m² (φ2,zz = {}, φ̃2,zz(0) = {}; {} % of φ2,zz)",
                sig4(zz_end),
                sig4(zz_true),
                sig4(zz0),
                sig4(100.0 * zz_end.abs() / zz_true)
            ),
            holds: zz_end.abs() > s.phi_zz_stall_fraction * zz_true.abs(),
            note: None,
        },
        identifiability::claim(&m.identifiability),
        Claim {
            id: "fig3.tracking_good".into(),
            kind: ClaimKind::Paper,
            statement: format!(
                "Tracking stays good without parameter convergence: per-joint RMS ε on the second half below {} rad",
                sig4(s.tracking_rms_limit_rad)
            ),
            measured: format!(
                "RMS ε on [{}, {}] s: {} rad",
                sig4(m.late_window_s[0]),
                sig4(m.late_window_s[1]),
                sig4_list(&m.late_rms_eps_rad)
            ),
            holds: m
                .late_rms_eps_rad
                .iter()
                .all(|r| *r < s.tracking_rms_limit_rad),
            note: None,
        },
    ]
}

/// The tables of Fig. 3 (`period_s`: the J_p snapshot period).
pub fn tables(m: &Merit, period_s: f64) -> Vec<Table> {
    let mut header: Vec<String> = ["t (s)", "m̃1", "m̃2"].map(String::from).to_vec();
    header.extend(
        [
            "φ̃1,xx",
            "φ̃1,yy",
            "φ̃1,zz",
            "φ̃2,xx",
            "φ̃2,yy",
            "φ̃2,zz",
            "c̃φ,1",
            "c̃φ,2",
            "c̃φ,3",
            "‖d̃1‖",
            "‖d̃2‖",
        ]
        .map(String::from),
    );
    let rows = m
        .errors_at
        .iter()
        .map(|e| {
            let mut r = vec![sig4(e.t_s)];
            r.extend(e.mass_error_kg.iter().map(|x| sig4(*x)));
            r.extend(e.phi_error_kgm2.iter().map(|x| sig4(*x)));
            r.extend(e.c_phi_error_kgm2.iter().map(|x| sig4(*x)));
            r.extend(e.com_error_norm_m.iter().map(|x| sig4(*x)));
            r
        })
        .collect();
    let mut out = vec![Table {
        title: "Fig. 3 estimation errors (kg, kg m², m)".into(),
        header,
        rows,
    }];
    out.extend(identifiability::tables(&m.identifiability, period_s));
    out
}

fn with_range(p: Panel, r: Option<[f64; 2]>) -> Panel {
    match r {
        Some([a, b]) => p.with_y_range(a, b),
        None => p,
    }
}

/// The figure of Fig. 3: mass, moment, c_φ and COM errors over the run.
pub fn figure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<FigureOut> {
    let run = runs.first().ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "no runs".into(),
    })?;
    let v = RunView::new(d, run);
    let t_column = v.t().within(ANALYSIS)?;
    let t: &[f64] = &t_column;
    let t_end = end_time(d);
    let blocks = two_bodies(d)?;
    let sr = series(d, &v, &blocks)?;
    let title = format!(
        "{}: {}",
        d.name(),
        d.file.description.clone().unwrap_or_default()
    );
    let mut figure = Figure::new(2, 2).within(ANALYSIS)?.with_title(title);
    let panel = |title: &str, y: &str| {
        Panel::new(title)
            .with_x_label("t (s)")
            .with_y_label(y)
            .with_x_range(0.0, t_end)
    };
    let a = panel("(a) mass errors", "m error (kg)")
        .with_line("m1 error", t, &sr.m[0])
        .and_then(|p| p.with_line("m2 error", t, &sr.m[1]))
        .within(ANALYSIS)?;
    figure
        .add_panel(with_range(a, s.y_ranges.mass))
        .within(ANALYSIS)?;
    let b = panel("(b) inertia errors (φ entries)", "φ error (kg m²)")
        .with_line("φ1,xx error", t, &sr.phi[0])
        .and_then(|p| p.with_line("φ2,xx error", t, &sr.phi[3]))
        .and_then(|p| p.with_line("φ2,zz error", t, &sr.phi[5]))
        .within(ANALYSIS)?;
    figure
        .add_panel(with_range(b, s.y_ranges.inertia))
        .within(ANALYSIS)?;
    let c = panel("(c) cφ errors (Eq. 22)", "cφ error (kg m²)")
        .with_line("cφ,1 error", t, &sr.c_phi[0])
        .and_then(|p| p.with_line("cφ,2 error", t, &sr.c_phi[1]))
        .and_then(|p| p.with_line("cφ,3 error", t, &sr.c_phi[2]))
        .within(ANALYSIS)?;
    figure
        .add_panel(with_range(c, s.y_ranges.c_phi))
        .within(ANALYSIS)?;
    let dp = panel("(d) COM error norms", "|d error| (m)")
        .with_line("|d1 error|", t, &sr.d_norm[0])
        .and_then(|p| p.with_line("|d2 error|", t, &sr.d_norm[1]))
        .within(ANALYSIS)?;
    figure
        .add_panel(with_range(dp, s.y_ranges.com))
        .within(ANALYSIS)?;
    Ok(FigureOut {
        stem: d.name().to_string(),
        figure,
        size: (1600, 1200),
    })
}
