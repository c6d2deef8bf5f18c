//! Paper Fig. 4 (both bodies unknown, disturbance, SMC vs PD vs IO-RAC sharing the adaptive
//! part): per controller and joint the RMS ε, the RMS of u_b, its chattering (total-variation
//! rate of the part above a cutoff, on the control samples), the raw total-variation rate and
//! the variance share above the cutoff; the ratios the paper's claims are about; the final
//! parameter errors; tables and the figure (docs/experiments.md, Fig. 4).

use iorac_control::Feedback;
use iorac_sim::analysis::RunView;
use iorac_sim::metrics::SampledSignal;
use iorac_sim::plot::FigureOut;
use iorac_sim::plot::{Figure, Panel};

use crate::report::{sig4, sig4_list, Claim, ClaimKind, Table};
use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::RunDescription;
use serde::{Deserialize, Serialize};

use crate::common::{end_time, rms_per_coordinate, AnalysisError, Context, Result};

const ANALYSIS: &str = "Fig. 4 analysis";

/// `[analysis]` of `kind = "arm4d_fig4"`; the chattering cutoff is the scenario's
/// `[metrics] chatter_cutoff_hz` (required).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// The plotted window first, then further comparison windows (s).
    #[serde(default = "default_windows")]
    pub comparison_windows: Vec<[f64; 2]>,
    /// SMC's chattering must be at least this multiple of PD's and IO-RAC's.
    #[serde(default = "default_chatter_ratio")]
    pub chatter_ratio: f64,
    /// Allowed range of RMS ε(IO-RAC) / RMS ε(PD).
    #[serde(default = "default_error_ratio_range")]
    pub error_ratio_range: [f64; 2],
    /// max / min RMS ε over the three controllers must not exceed this.
    #[serde(default = "default_spread")]
    pub error_spread: f64,
    /// The joints on which IO-RAC's feedback exceeds PD's (1-based; the others: below).
    #[serde(default = "default_larger_joints")]
    pub larger_feedback_joints: Vec<usize>,
    /// Fixed y ranges of the ε panels, one per joint (default: from the data).
    pub eps_y_ranges: Option<Vec<[f64; 2]>>,
    /// Fixed y ranges of the u_b panels, one per joint (default: from the data).
    pub feedback_y_ranges: Option<Vec<[f64; 2]>>,
}

fn default_windows() -> Vec<[f64; 2]> {
    vec![[120.0, 150.0], [120.0, 240.0]]
}
fn default_chatter_ratio() -> f64 {
    10.0
}
fn default_error_ratio_range() -> [f64; 2] {
    [0.67, 1.5]
}
fn default_spread() -> f64 {
    3.0
}
fn default_larger_joints() -> Vec<usize> {
    vec![1, 3]
}

/// Per-joint metrics of one controller on one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerMetrics {
    /// Variant name.
    pub controller: String,
    /// RMS ε (rad).
    pub rms_eps_rad: Vec<f64>,
    /// RMS u_b (N m).
    pub rms_u_b_nm: Vec<f64>,
    /// TV rate of u_b above the cutoff (N m/s).
    pub chattering_nm_per_s: Vec<f64>,
    /// Raw TV rate of u_b (N m/s).
    pub tv_rate_nm_per_s: Vec<f64>,
    /// Variance share of u_b above the cutoff.
    pub variance_share_above_cutoff: Vec<f64>,
}

/// The ratios of one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ratios {
    /// RMS u_b IO-RAC / PD.
    pub rms_u_b_iorac_over_pd: Vec<f64>,
    /// Chattering SMC / PD.
    pub chattering_smc_over_pd: Vec<f64>,
    /// Chattering SMC / IO-RAC.
    pub chattering_smc_over_iorac: Vec<f64>,
    /// Raw TV SMC / PD.
    pub raw_tv_smc_over_pd: Vec<f64>,
    /// Raw TV SMC / IO-RAC.
    pub raw_tv_smc_over_iorac: Vec<f64>,
    /// RMS ε IO-RAC / PD.
    pub rms_eps_iorac_over_pd: Vec<f64>,
    /// RMS ε SMC / PD.
    pub rms_eps_smc_over_pd: Vec<f64>,
    /// RMS ε SMC / IO-RAC.
    pub rms_eps_smc_over_iorac: Vec<f64>,
    /// max / min RMS ε over the three.
    pub rms_eps_max_over_min: Vec<f64>,
}

/// The figures of one comparison window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowMerit {
    /// Window (s).
    pub window_s: [f64; 2],
    /// Per controller (variant order).
    pub controllers: Vec<ControllerMetrics>,
    /// Ratios.
    pub ratios: Ratios,
}

/// The figures of merit of Fig. 4.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Merit {
    /// End of the run (s).
    pub t_end_s: f64,
    /// Control rate (Hz).
    pub control_rate_hz: f64,
    /// Cutoff (Hz).
    pub chatter_cutoff_hz: f64,
    /// Windows.
    pub windows: Vec<WindowMerit>,
    /// Parameter names.
    pub parameter_names: Vec<String>,
    /// Final p̂ - p per controller.
    pub final_parameter_errors: Vec<(String, Vec<f64>)>,
}

/// Indices of the PD, SMC and IO-RAC variants.
fn roles(d: &RunDescription) -> Result<[usize; 3]> {
    let find = |pred: fn(&Feedback) -> bool, label: &str| -> Result<usize> {
        d.controller
            .variants
            .iter()
            .position(|x| pred(&x.feedback))
            .ok_or_else(|| AnalysisError::Scenario {
                analysis: ANALYSIS,
                message: format!("the scenario needs a [[feedback]] of kind {label}"),
            })
    };
    Ok([
        find(|f| matches!(f, Feedback::Pd), "pd")?,
        find(|f| matches!(f, Feedback::SlidingMode { .. }), "smc")?,
        find(|f| matches!(f, Feedback::IoRac), "iorac")?,
    ])
}

fn controller_metrics(v: &RunView, w: [f64; 2], cutoff: f64) -> Result<ControllerMetrics> {
    let mut m = ControllerMetrics {
        controller: v.output.name.clone(),
        rms_eps_rad: rms_per_coordinate(v, w)?,
        rms_u_b_nm: Vec::new(),
        chattering_nm_per_s: Vec::new(),
        tv_rate_nm_per_s: Vec::new(),
        variance_share_above_cutoff: Vec::new(),
    };
    for motor in &v.description.plant.motor_names {
        let ub = v.column(&format!("u_b.{motor}")).within(ANALYSIS)?;
        let (samples, start, rate) = v.control_samples(&ub);
        let s = SampledSignal::uniform(&samples, start, rate)
            .and_then(|s| s.window(w[0], w[1]))
            .within(ANALYSIS)?;
        m.rms_u_b_nm.push(s.rms().within(ANALYSIS)?);
        m.chattering_nm_per_s.push(
            s.high_passed_total_variation_rate(cutoff)
                .within(ANALYSIS)?,
        );
        m.tv_rate_nm_per_s
            .push(s.total_variation_rate().within(ANALYSIS)?);
        m.variance_share_above_cutoff
            .push(s.variance_share_above(cutoff).within(ANALYSIS)?);
    }
    Ok(m)
}

fn ratio(x: &[f64], y: &[f64]) -> Vec<f64> {
    x.iter().zip(y).map(|(a, b)| a / b).collect()
}

/// The figures of merit of the runs of `d` (one per feedback variant).
pub fn measure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<Merit> {
    let [pd, smc, io] = roles(d)?;
    let cutoff = d
        .metrics
        .chatter_cutoff_hz
        .ok_or_else(|| AnalysisError::Scenario {
            analysis: ANALYSIS,
            message: "needs [metrics] chatter_cutoff_hz".into(),
        })?;
    let views: Vec<RunView> = runs.iter().map(|r| RunView::new(d, r)).collect();
    let nq = d.controller.n_controlled();
    let mut windows = Vec::new();
    for w in &s.comparison_windows {
        let m: Vec<ControllerMetrics> = views
            .iter()
            .map(|v| controller_metrics(v, *w, cutoff))
            .collect::<Result<_>>()?;
        let spread = (0..nq)
            .map(|j| {
                let e: Vec<f64> = m.iter().map(|x| x.rms_eps_rad[j]).collect();
                e.iter().cloned().fold(f64::MIN, f64::max)
                    / e.iter().cloned().fold(f64::MAX, f64::min)
            })
            .collect();
        let ratios = Ratios {
            rms_u_b_iorac_over_pd: ratio(&m[io].rms_u_b_nm, &m[pd].rms_u_b_nm),
            chattering_smc_over_pd: ratio(&m[smc].chattering_nm_per_s, &m[pd].chattering_nm_per_s),
            chattering_smc_over_iorac: ratio(
                &m[smc].chattering_nm_per_s,
                &m[io].chattering_nm_per_s,
            ),
            raw_tv_smc_over_pd: ratio(&m[smc].tv_rate_nm_per_s, &m[pd].tv_rate_nm_per_s),
            raw_tv_smc_over_iorac: ratio(&m[smc].tv_rate_nm_per_s, &m[io].tv_rate_nm_per_s),
            rms_eps_iorac_over_pd: ratio(&m[io].rms_eps_rad, &m[pd].rms_eps_rad),
            rms_eps_smc_over_pd: ratio(&m[smc].rms_eps_rad, &m[pd].rms_eps_rad),
            rms_eps_smc_over_iorac: ratio(&m[smc].rms_eps_rad, &m[io].rms_eps_rad),
            rms_eps_max_over_min: spread,
        };
        windows.push(WindowMerit {
            window_s: *w,
            controllers: m,
            ratios,
        });
    }
    let c = &d.controller;
    let final_parameter_errors = runs
        .iter()
        .map(|r| {
            let e = r
                .final_estimates
                .iter()
                .zip(&c.p_true)
                .map(|(p, t)| p - t)
                .collect();
            (r.name.clone(), e)
        })
        .collect();
    Ok(Merit {
        t_end_s: end_time(d),
        control_rate_hz: d.timing.control_rate_hz,
        chatter_cutoff_hz: cutoff,
        windows,
        parameter_names: c.parameter_names.clone(),
        final_parameter_errors,
    })
}

/// The paper's claims about Fig. 4 on every comparison window, judged on `m`.
pub fn claims(m: &Merit, s: &Settings) -> Vec<Claim> {
    let mut out = Vec::new();
    for (wi, w) in m.windows.iter().enumerate() {
        let r = &w.ratios;
        let wtxt = format!("[{}, {}] s", sig4(w.window_s[0]), sig4(w.window_s[1]));
        let suffix = if wi == 0 {
            String::new()
        } else {
            format!("@{}-{}", sig4(w.window_s[0]), sig4(w.window_s[1]))
        };
        let min_raw = r
            .raw_tv_smc_over_pd
            .iter()
            .chain(&r.raw_tv_smc_over_iorac)
            .copied()
            .fold(f64::INFINITY, f64::min);
        out.push(Claim {
            id: format!("fig4.smc_chatters{suffix}"),
            kind: ClaimKind::Paper,
            statement: format!(
                "SMC's feedback chatters, PD's and IO-RAC's much less: on {wtxt} the total-variation rate of u_b above {} Hz of SMC is ≥ {}× PD's and ≥ {}× IO-RAC's on every joint",
                sig4(m.chatter_cutoff_hz),
                sig4(s.chatter_ratio),
                sig4(s.chatter_ratio)
            ),
            measured: format!(
                "SMC/PD {}, SMC/IO-RAC {} (raw TV, unfiltered: SMC/PD {}, SMC/IO-RAC {})",
                sig4_list(&r.chattering_smc_over_pd),
                sig4_list(&r.chattering_smc_over_iorac),
                sig4_list(&r.raw_tv_smc_over_pd),
                sig4_list(&r.raw_tv_smc_over_iorac)
            ),
            holds: r
                .chattering_smc_over_pd
                .iter()
                .chain(&r.chattering_smc_over_iorac)
                .all(|x| *x >= s.chatter_ratio),
            note: (min_raw < s.chatter_ratio).then(|| {
                format!(
                    "the ≥ {}× separation exists only above {} Hz: in the raw (unfiltered) total variation SMC exceeds the others by as little as {}×",
                    sig4(s.chatter_ratio),
                    sig4(m.chatter_cutoff_hz),
                    sig4(min_raw)
                )
            }),
        });
        let larger = &s.larger_feedback_joints;
        let pattern = (0..r.rms_u_b_iorac_over_pd.len()).all(|j| {
            if larger.contains(&(j + 1)) {
                r.rms_u_b_iorac_over_pd[j] > 1.0
            } else {
                r.rms_u_b_iorac_over_pd[j] < 1.0
            }
        });
        let joints = |set: bool| {
            (1..=r.rms_u_b_iorac_over_pd.len())
                .filter(|j| larger.contains(j) == set)
                .map(|j| j.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        };
        out.push(Claim {
            id: format!("fig4.iorac_effort_pattern{suffix}"),
            kind: ClaimKind::Paper,
            statement: format!(
                "On {wtxt}, compared with PD, IO-RAC uses larger feedback on joints {} and smaller on joints {} (RMS u_b ratio IO-RAC/PD > 1 on {}, < 1 on {})",
                joints(true),
                joints(false),
                joints(true),
                joints(false)
            ),
            measured: format!("RMS u_b IO-RAC/PD = {}", sig4_list(&r.rms_u_b_iorac_over_pd)),
            holds: pattern,
            note: None,
        });
        let [lo, hi] = s.error_ratio_range;
        let max_spread = r
            .rms_eps_max_over_min
            .iter()
            .copied()
            .fold(f64::MIN, f64::max);
        let smc_better = r.rms_eps_smc_over_iorac.iter().all(|x| *x < 1.0)
            && r.rms_eps_smc_over_pd.iter().all(|x| *x < 1.0);
        out.push(Claim {
            id: format!("fig4.similar_tracking{suffix}"),
            kind: ClaimKind::Paper,
            statement: format!(
                "The three give similar tracking errors on {wtxt}: RMS ε IO-RAC/PD in [{}, {}] on every joint and max/min over the three ≤ {}",
                sig4(lo),
                sig4(hi),
                sig4(s.error_spread)
            ),
            measured: format!(
                "IO-RAC/PD {}, SMC/PD {}, max/min {}",
                sig4_list(&r.rms_eps_iorac_over_pd),
                sig4_list(&r.rms_eps_smc_over_pd),
                sig4_list(&r.rms_eps_max_over_min)
            ),
            holds: r.rms_eps_iorac_over_pd.iter().all(|x| *x >= lo && *x <= hi)
                && r.rms_eps_max_over_min.iter().all(|x| *x <= s.error_spread),
            note: (smc_better && max_spread > 1.5).then(|| {
                format!(
                    "\"similar\" is the paper's word; the data show SMC tracking better on every joint (RMS ε SMC/IO-RAC {}, SMC/PD {}; up to {}× between the best and the worst)",
                    sig4_list(&r.rms_eps_smc_over_iorac),
                    sig4_list(&r.rms_eps_smc_over_pd),
                    sig4(max_spread)
                )
            }),
        });
    }
    out
}

/// The tables of Fig. 4.
pub fn tables(m: &Merit) -> Vec<Table> {
    let mut tables = Vec::new();
    for w in &m.windows {
        let nq = w.ratios.rms_eps_iorac_over_pd.len();
        let mut header = vec!["quantity".to_string(), "controller".to_string()];
        header.extend((1..=nq).map(|j| format!("joint {j}")));
        let mut tbl = Table {
            title: format!(
                "Fig. 4 on [{}, {}] s: per controller and joint (u_b metrics on the {} Hz control samples; chattering = total-variation rate of the part above {} Hz)",
                sig4(w.window_s[0]),
                sig4(w.window_s[1]),
                sig4(m.control_rate_hz),
                sig4(m.chatter_cutoff_hz)
            ),
            header,
            rows: Vec::new(),
        };
        type Pick = fn(&ControllerMetrics) -> &Vec<f64>;
        let picks: [(&str, Pick); 5] = [
            ("RMS ε (rad)", |c| &c.rms_eps_rad),
            ("RMS u_b (N m)", |c| &c.rms_u_b_nm),
            ("chattering: TV rate above cutoff (N m/s)", |c| {
                &c.chattering_nm_per_s
            }),
            ("raw TV rate of u_b (N m/s)", |c| &c.tv_rate_nm_per_s),
            ("variance share of u_b above cutoff", |c| {
                &c.variance_share_above_cutoff
            }),
        ];
        for (label, pick) in picks {
            for c in &w.controllers {
                let mut row = vec![label.to_string(), c.controller.clone()];
                row.extend(pick(c).iter().map(|x| sig4(*x)));
                tbl.rows.push(row);
            }
        }
        let r = &w.ratios;
        for (label, vals) in [
            ("ratio RMS u_b IO-RAC/PD", &r.rms_u_b_iorac_over_pd),
            ("ratio chattering SMC/PD", &r.chattering_smc_over_pd),
            ("ratio chattering SMC/IO-RAC", &r.chattering_smc_over_iorac),
            ("ratio raw TV SMC/PD", &r.raw_tv_smc_over_pd),
            ("ratio raw TV SMC/IO-RAC", &r.raw_tv_smc_over_iorac),
            ("ratio RMS ε IO-RAC/PD", &r.rms_eps_iorac_over_pd),
            ("ratio RMS ε SMC/PD", &r.rms_eps_smc_over_pd),
            ("max/min RMS ε over the three", &r.rms_eps_max_over_min),
        ] {
            let mut row = vec![label.to_string(), "-".into()];
            row.extend(vals.iter().map(|x| sig4(*x)));
            tbl.rows.push(row);
        }
        tables.push(tbl);
    }
    let mut header = vec!["controller".to_string()];
    header.extend(m.parameter_names.iter().cloned());
    tables.push(Table {
        title: format!(
            "Fig. 4 final parameter errors p̂ - p at t = {} s",
            sig4(m.t_end_s)
        ),
        header,
        rows: m
            .final_parameter_errors
            .iter()
            .map(|(name, e)| {
                let mut row = vec![name.clone()];
                row.extend(e.iter().map(|x| sig4(*x)));
                row
            })
            .collect(),
    });
    tables
}

/// The figure of Fig. 4: ε and u_b of PD, SMC and IO-RAC on the plotted window.
pub fn figure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<FigureOut> {
    let [pd, smc, io] = roles(d)?;
    let views: Vec<RunView> = runs.iter().map(|r| RunView::new(d, r)).collect();
    let t_end = end_time(d);
    let w = s
        .comparison_windows
        .first()
        .copied()
        .unwrap_or([0.0, t_end]);
    let nq = d.controller.n_controlled();
    let order = [pd, smc, io];
    let labels = ["PD", "SMC", "IO-RAC"];
    let title = format!(
        "{}: {}",
        d.name(),
        d.file.description.clone().unwrap_or_default()
    );
    let mut figure = Figure::new(2, nq).within(ANALYSIS)?.with_title(title);
    let joints = d.controlled_names();
    let motors = &d.plant.motor_names;
    for (j, joint) in joints.iter().enumerate() {
        let mut p = Panel::new(format!("({}) ε {joint}", (b'a' + j as u8) as char))
            .with_x_label("t (s)")
            .with_y_label("ε (rad)")
            .with_x_range(w[0], w[1]);
        if let Some([a, b]) = s.eps_y_ranges.as_ref().and_then(|r| r.get(j)).copied() {
            p = p.with_y_range(a, b);
        }
        for (&i, l) in order.iter().zip(labels) {
            let v = &views[i];
            p.add_line(l, &v.t().within(ANALYSIS)?, &v.eps(j).within(ANALYSIS)?)
                .within(ANALYSIS)?;
        }
        figure.add_panel(p).within(ANALYSIS)?;
    }
    for (j, motor) in motors.iter().enumerate().take(nq) {
        let mut p = Panel::new(format!("({}) u_b {motor}", (b'a' + (nq + j) as u8) as char))
            .with_x_label("t (s)")
            .with_y_label("u_b (N m)")
            .with_x_range(w[0], w[1]);
        if let Some([a, b]) = s.feedback_y_ranges.as_ref().and_then(|r| r.get(j)).copied() {
            p = p.with_y_range(a, b);
        }
        for (&i, l) in order.iter().zip(labels) {
            let v = &views[i];
            p.add_line(
                l,
                &v.t().within(ANALYSIS)?,
                &v.column(&format!("u_b.{motor}")).within(ANALYSIS)?,
            )
            .within(ANALYSIS)?;
        }
        figure.add_panel(p).within(ANALYSIS)?;
    }
    Ok(FigureOut {
        stem: d.name().to_string(),
        figure,
        size: (2400, 1100),
    })
}
