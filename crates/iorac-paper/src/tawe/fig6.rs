//! Paper Fig. 6 (the wrist exoskeleton TAWE, docs/models/tawe.md): the figures of merit of
//! one run, with known wrist kinematics (Fig. 6 a-c) or with the kinematics identified by
//! the filter (Fig. 6 d-f): the tracking windows (ε = θ - r of the true wrist angles), the
//! tremor band of ε (zero-phase ideal band-pass RMS on the last seconds and on the error
//! window, single-sided FFT amplitudes at the tremor frequencies on the half-open error
//! window), the estimator's quality and state errors, the damping and hand-block estimates,
//! the constraint residual; the claims, tables and figure (docs/experiments.md, Fig. 6).

use iorac_control::ParameterBlock;
use iorac_estimation::quaternion::euler_from_quaternion;
use iorac_sim::analysis::{generic_merit, RunView, VariantMerit};
use iorac_sim::metrics::amplitude_spectrum;
use iorac_sim::plot::FigureOut;
use iorac_sim::plot::{Figure, Panel};

use crate::report::{sig4, sig4_row, Claim, ClaimKind, Table};
use iorac_sim::runner::RunOutput;
use iorac_sim::scenario::RunDescription;
use serde::{Deserialize, Serialize};

use crate::common::{end_time, AnalysisError, Context, Result};

const ANALYSIS: &str = "Fig. 6 analysis";

/// The part a scenario plays in the Fig. 6 overview (see [`super::overview`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Identified kinematics without tremor (Fig. 6 d).
    NoTremor,
    /// With tremor, no canceller (Fig. 6 e).
    Tremor,
    /// With the BMFLC canceller (Fig. 6 f).
    Bmflc,
    /// A BMFLC on a grid holding every tremor frequency (a criterion of our own).
    BmflcFineGrid,
    /// The BMFLC with the authors' time-less regressor (departure EST-D1).
    BmflcTimeless,
    /// Fig. 6 e in the authors' configuration.
    TremorAuthors,
    /// Fig. 6 f in the authors' configuration.
    BmflcAuthors,
}

/// `[analysis]` of `kind = "tawe_fig6"`. The tracking and error windows are the scenario's
/// `[metrics] windows` (the last one is the error window of the tremor and estimator
/// figures).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// The scenario's part in the overview.
    pub role: Option<Role>,
    /// Length of the final window of the tremor-band RMS (s).
    #[serde(default = "default_tremor_window")]
    pub tremor_window_s: f64,
    /// Tremor band (Hz).
    #[serde(default = "default_band")]
    pub tremor_band_hz: [f64; 2],
    /// Frequencies of the FFT amplitude table (default: those of the scenario's user-torque
    /// signal).
    pub fft_lines_hz: Option<Vec<f64>>,
    /// Known kinematics: RMS ε on the last window must be below this (rad).
    #[serde(default = "default_converged")]
    pub converged_rms_rad: f64,
    /// The closed chain stays closed: max |r(q)| below this.
    #[serde(default = "default_residual")]
    pub residual_limit: f64,
    /// BMFLC roles: the tremor-band ratio to the tremor run must be below this.
    pub ratio_limit: Option<f64>,
    /// Largest frequency of the spectrum panel (Hz).
    #[serde(default = "default_spectrum")]
    pub spectrum_max_hz: f64,
    /// Fixed y ranges (default: from the data).
    #[serde(default)]
    pub y_ranges: YRanges,
}

/// y ranges of the Fig. 6 panels.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YRanges {
    /// Wrist angles and references (rad).
    pub angles: Option<[f64; 2]>,
    /// Tracking errors (rad).
    pub errors: Option<[f64; 2]>,
}

fn default_tremor_window() -> f64 {
    40.0
}
fn default_band() -> [f64; 2] {
    [2.0, 7.0]
}
fn default_converged() -> f64 {
    5e-3
}
fn default_residual() -> f64 {
    1e-6
}
fn default_spectrum() -> f64 {
    10.0
}

/// The FFT amplitude of ε at one frequency.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TremorLine {
    /// Frequency (Hz).
    pub frequency_hz: f64,
    /// Whether it is an exact DFT bin of the window.
    pub exact_bin: bool,
    /// Amplitude per controlled coordinate (rad).
    pub amplitude_rad: Vec<f64>,
}

/// Tremor-band figures of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TremorBand {
    /// Band (Hz).
    pub band_hz: [f64; 2],
    /// Final window (s).
    pub final_window_s: [f64; 2],
    /// Band RMS of ε on the final window (rad), per coordinate.
    pub final_rms_rad: Vec<f64>,
    /// Band RMS of the coordinates together, `sqrt(mean of squares)` (rad).
    pub final_rms_both_rad: f64,
    /// Band RMS of ε on the error window (rad).
    pub window_rms_rad: Vec<f64>,
    /// Amplitudes at the tremor frequencies on the error window.
    pub lines: Vec<TremorLine>,
}

/// A named estimate with its final value and range over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimateTrace {
    /// Parameter name.
    pub name: String,
    /// Final value.
    pub last: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// The plant's value, where it has one.
    pub truth: Option<f64>,
}

/// The figures of merit of one Fig. 6 scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Merit {
    /// Scenario name.
    pub name: String,
    /// Whether the wrist kinematics were identified.
    pub identified: bool,
    /// Whether the wearer's tremor was on.
    pub tremor: bool,
    /// BMFLC frequencies (Hz), if any.
    pub bmflc_frequencies_hz: Option<Vec<f64>>,
    /// Run length (s).
    pub duration_s: f64,
    /// The generic figures of the run (tracking windows, effort, residual, estimator).
    pub run: VariantMerit,
    /// Tremor-band figures (runs with tremor or identified kinematics).
    pub tremor_band: Option<TremorBand>,
    /// Damping estimates.
    pub damping: Vec<EstimateTrace>,
    /// Hand-block estimates.
    pub hand: Vec<EstimateTrace>,
}

fn traces(
    v: &RunView,
    block: &ParameterBlock,
    offset: usize,
    truth: impl Fn(usize) -> Option<f64>,
) -> Result<Vec<EstimateTrace>> {
    let names = block.parameter_names(&v.description.controller.model);
    names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let column = v.p_hat(name).within(ANALYSIS)?;
            Ok(EstimateTrace {
                name: name.clone(),
                last: v.output.final_estimates[offset + k],
                min: column.iter().copied().fold(f64::INFINITY, f64::min),
                max: column.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                truth: truth(k),
            })
        })
        .collect()
}

/// The figures of merit of the (first) run of `d`.
pub fn measure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<Merit> {
    let run = runs.first().ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "no runs".into(),
    })?;
    let v = RunView::new(d, run);
    let generic = generic_merit(d, std::slice::from_ref(run)).within(ANALYSIS)?;
    let merit = generic
        .variants
        .into_iter()
        .next()
        .ok_or_else(|| AnalysisError::Scenario {
            analysis: ANALYSIS,
            message: "no runs".into(),
        })?;
    let duration = d.timing.duration_s;
    let identified = d.estimator.is_some();
    let tremor = d.signals.user_torque.is_some();
    let m = d.controller.n_controlled();
    let tremor_band = if identified || tremor {
        let [lo, hi] = s.tremor_band_hz;
        let [w0, w1] = *d.metrics.windows.last().unwrap_or(&[0.0, duration]);
        let start = (duration - s.tremor_window_s).max(0.0);
        let eps: Vec<Vec<f64>> = (0..m)
            .map(|k| v.eps(k))
            .collect::<std::result::Result<_, _>>()
            .within(ANALYSIS)?;
        let band = |k: usize, a: f64, b: f64| -> Result<f64> {
            v.signal(&eps[k])
                .and_then(|x| x.window_half_open(a, b))
                .and_then(|x| x.band_rms(lo, hi))
                .within(ANALYSIS)
        };
        let final_rms: Vec<f64> = (0..m)
            .map(|k| band(k, start, duration))
            .collect::<Result<_>>()?;
        let window_rms: Vec<f64> = (0..m).map(|k| band(k, w0, w1)).collect::<Result<_>>()?;
        let freqs = match &s.fft_lines_hz {
            Some(f) => f.clone(),
            None => d
                .signals
                .user_torque
                .as_ref()
                .map(|u| u.frequencies_hz().to_vec())
                .unwrap_or_default(),
        };
        let amplitudes: Vec<Vec<iorac_sim::metrics::SpectralLine>> = (0..m)
            .map(|k| {
                v.signal(&eps[k])
                    .and_then(|x| x.window_half_open(w0, w1))
                    .and_then(|x| x.amplitudes_at(&freqs))
            })
            .collect::<std::result::Result<_, _>>()
            .within(ANALYSIS)?;
        let lines = freqs
            .iter()
            .enumerate()
            .map(|(i, f)| TremorLine {
                frequency_hz: *f,
                exact_bin: amplitudes.iter().all(|a| a[i].exact),
                amplitude_rad: amplitudes.iter().map(|a| a[i].amplitude).collect(),
            })
            .collect();
        let both = (final_rms.iter().map(|x| x * x).sum::<f64>() / m as f64).sqrt();
        Some(TremorBand {
            band_hz: [lo, hi],
            final_window_s: [start, duration],
            final_rms_both_rad: both,
            final_rms_rad: final_rms,
            window_rms_rad: window_rms,
            lines,
        })
    } else {
        None
    };
    let c = &d.controller;
    let plant_damping = d.plant.model.damping();
    let mut damping = Vec::new();
    let mut hand = Vec::new();
    let mut bmflc_frequencies_hz = None;
    let mut offset = 0;
    for b in &c.blocks {
        match b {
            ParameterBlock::JointDamping { coordinates, .. } => {
                damping.extend(traces(&v, b, offset, |k| {
                    plant_damping.get(coordinates[k]).copied()
                })?);
            }
            ParameterBlock::PaperBodyFullInertia { .. } | ParameterBlock::PaperBody { .. } => {
                hand.extend(traces(&v, b, offset, |_| None)?);
            }
            ParameterBlock::Bmflc { frequencies, .. } => {
                bmflc_frequencies_hz = Some(
                    frequencies
                        .iter()
                        .map(|w| w / std::f64::consts::TAU)
                        .collect(),
                );
            }
            ParameterBlock::RigidBody { .. } => {}
        }
        offset += b.len();
    }
    Ok(Merit {
        name: d.name().to_string(),
        identified,
        tremor,
        bmflc_frequencies_hz,
        duration_s: end_time(d),
        run: merit,
        tremor_band,
        damping,
        hand,
    })
}

/// The claims of one Fig. 6 scenario, judged on `m`.
pub fn claims(m: &Merit, s: &Settings) -> Vec<Claim> {
    let mut out = Vec::new();
    if !m.identified {
        if let Some(w) = m.run.tracking.last() {
            out.push(Claim {
                id: format!("{}.errors_converge", m.name),
                kind: ClaimKind::Paper,
                statement: format!(
                    "Fig. 6(c): the tracking errors converge quickly (criterion: RMS ε on [{}, {}] s below {} mrad on every controlled coordinate)",
                    sig4(w.window_s[0]),
                    sig4(w.window_s[1]),
                    sig4(s.converged_rms_rad * 1e3)
                ),
                measured: format!(
                    "RMS ε = {} mrad; max |ε| = {} mrad",
                    crate::report::sig4_list(&w.rms_rad.iter().map(|x| x * 1e3).collect::<Vec<_>>()),
                    crate::report::sig4_list(&w.max_abs_rad.iter().map(|x| x * 1e3).collect::<Vec<_>>())
                ),
                holds: w.rms_rad.iter().all(|r| *r < s.converged_rms_rad),
                note: None,
            });
        }
    }
    if let Some(r) = &m.run.residual {
        out.push(Claim {
            id: format!("{}.constraint_residual", m.name),
            kind: ClaimKind::Sanity,
            statement: format!(
                "the closed chain stays closed (criterion: max |r(q)| over the {} s run below {:e})",
                sig4(m.duration_s),
                s.residual_limit
            ),
            measured: format!(
                "max |r(q)| = {:.3e} (after 1 s: {:.3e})",
                r.max, r.max_after_1s
            ),
            holds: r.max < s.residual_limit,
            note: None,
        });
    }
    out
}

fn mrad(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x * 1e3).collect()
}

/// The tables of one Fig. 6 scenario (`coordinates`: the controlled coordinates' names).
pub fn tables(m: &Merit, d: &RunDescription) -> Vec<Table> {
    let coordinates = d.controlled_names();
    let mut t = Vec::new();
    let mut header = vec!["window (s)".to_string()];
    for what in ["RMS", "max |ε|", "mean"] {
        for c in &coordinates {
            header.push(format!("{what} {c}"));
        }
    }
    t.push(Table {
        title: "Tracking errors ε = θ - r (mrad)".into(),
        header,
        rows: m
            .run
            .tracking
            .iter()
            .map(|w| {
                let mut r = vec![format!(
                    "[{}, {}]",
                    sig4(w.window_s[0]),
                    sig4(w.window_s[1])
                )];
                r.extend(mrad(&w.rms_rad).iter().map(|x| sig4(*x)));
                r.extend(mrad(&w.max_abs_rad).iter().map(|x| sig4(*x)));
                r.extend(mrad(&w.mean_rad).iter().map(|x| sig4(*x)));
                r
            })
            .collect(),
    });
    if let Some(b) = &m.tremor_band {
        let mut rows = vec![
            sig4_row(
                format!(
                    "band RMS on [{}, {}) s",
                    sig4(b.final_window_s[0]),
                    sig4(b.final_window_s[1])
                ),
                &mrad(&b.final_rms_rad),
            ),
            sig4_row("band RMS on the error window", &mrad(&b.window_rms_rad)),
        ];
        for l in &b.lines {
            rows.push(sig4_row(
                format!(
                    "amplitude at {} Hz{}",
                    sig4(l.frequency_hz),
                    if l.exact_bin { "" } else { " (nearest bin)" }
                ),
                &mrad(&l.amplitude_rad),
            ));
        }
        let mut header = vec!["quantity".to_string()];
        header.extend(coordinates.iter().cloned());
        t.push(Table {
            title: format!(
                "Tremor band {}-{} Hz of ε (mrad; ideal zero-phase band-pass, single-sided FFT amplitudes)",
                sig4(b.band_hz[0]),
                sig4(b.band_hz[1])
            ),
            header,
            rows,
        });
    }
    if let (Some(e), Some(desc)) = (&m.run.estimator, &d.estimator) {
        let truth = euler_from_quaternion(&desc.truth.mu0).map(f64::to_degrees);
        let mut rows = Vec::new();
        for (label, q) in [
            ("end of warm-up", &e.after_warmup),
            ("end of run", &e.after_run),
        ] {
            if let Some(q) = q {
                rows.push(vec![
                    label.to_string(),
                    format!(
                        "{} / {} / {}",
                        sig4(q.mu0_euler_error_deg[0]),
                        sig4(q.mu0_euler_error_deg[1]),
                        sig4(q.mu0_euler_error_deg[2])
                    ),
                    sig4(q.mu0_angle_error_deg),
                    sig4(q.d0_error_mm),
                    sig4(q.d1_error_mm),
                    sig4(q.c_w),
                ]);
            }
        }
        t.push(Table {
            title: format!(
                "Wrist kinematic identification against the plant's geometry (true mu0 = Euler [{}, {}, {}] deg)",
                sig4(truth[0]),
                sig4(truth[1]),
                sig4(truth[2])
            ),
            header: [
                "when",
                "mu0 Euler error roll / pitch / yaw (deg)",
                "mu0 angle error (deg)",
                "|d0 error| (mm)",
                "|d1 error| (mm)",
                "c_w",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        });
        let mut header = vec!["quantity".to_string()];
        header.extend(e.coordinates.iter().cloned());
        t.push(Table {
            title: "Controller state from the filter: RMS of q_hat - q on the error window".into(),
            header,
            rows: vec![
                sig4_row("wrist angle (mrad)", &mrad(&e.angle_error_rms_rad)),
                sig4_row("wrist rate (mrad/s)", &mrad(&e.rate_error_rms_rad_s)),
            ],
        });
    }
    let rows = |v: &[EstimateTrace]| -> Vec<Vec<String>> {
        v.iter()
            .map(|e| {
                vec![
                    e.name.clone(),
                    sig4(e.last),
                    sig4(e.min),
                    sig4(e.max),
                    e.truth.map_or("-".into(), sig4),
                ]
            })
            .collect()
    };
    let header: Vec<String> = [
        "parameter",
        "final",
        "min over run",
        "max over run",
        "plant",
    ]
    .map(String::from)
    .to_vec();
    if !m.damping.is_empty() {
        t.push(Table {
            title: "Damping estimates (N m s/rad) against the plant's damping".into(),
            header: header.clone(),
            rows: rows(&m.damping),
        });
    }
    if !m.hand.is_empty() {
        t.push(Table {
            title: "Hand-block estimates (informational: the block cannot represent the simulated hand exactly, departure TAWE-D6)".into(),
            header,
            rows: rows(&m.hand),
        });
    }
    t
}

fn with_range(p: Panel, r: Option<[f64; 2]>) -> Panel {
    match r {
        Some([a, b]) => p.with_y_range(a, b),
        None => p,
    }
}

/// The figure of one Fig. 6 scenario: Fig. 6 (a)-(c) for known kinematics (angles and
/// errors), one of Fig. 6 (d)-(f) (errors, error spectrum, damping estimates) otherwise.
pub fn figure(d: &RunDescription, runs: &[RunOutput], s: &Settings) -> Result<FigureOut> {
    let run = runs.first().ok_or_else(|| AnalysisError::Scenario {
        analysis: ANALYSIS,
        message: "no runs".into(),
    })?;
    let v = RunView::new(d, run);
    let t_column = v.t().within(ANALYSIS)?;
    let t: &[f64] = &t_column;
    let duration = d.timing.duration_s;
    let names = d.controlled_names();
    let title = format!(
        "{}: {}",
        d.name(),
        d.file.description.clone().unwrap_or_default()
    );
    let mut fig = Figure::new(3, 1).within(ANALYSIS)?.with_title(title);
    let errors = |title: &str| -> Result<Panel> {
        let mut p = Panel::new(title)
            .with_x_label("t (s)")
            .with_y_label("rad")
            .with_x_range(0.0, duration);
        for (k, n) in names.iter().enumerate() {
            p.add_line(format!("ε_{n}"), t, &v.eps(k).within(ANALYSIS)?)
                .within(ANALYSIS)?;
        }
        Ok(with_range(p, s.y_ranges.errors))
    };
    if d.estimator.is_none() {
        for (k, n) in names.iter().enumerate().take(2) {
            let p = Panel::new(format!("({}) θ_{n} and r_{n}", ["a", "b"][k]))
                .with_x_label("t (s)")
                .with_y_label("rad")
                .with_x_range(0.0, duration)
                .with_line(
                    format!("θ_{n}"),
                    t,
                    &v.column(&format!("q.{n}")).within(ANALYSIS)?,
                )
                .and_then(|p| {
                    p.with_dashed_line(format!("r_{n}"), t, &v.column(&format!("r.{n}"))?)
                })
                .within(ANALYSIS)?;
            fig.add_panel(with_range(p, s.y_ranges.angles))
                .within(ANALYSIS)?;
        }
        fig.add_panel(errors("(c) tracking errors ε = θ - r")?)
            .within(ANALYSIS)?;
        return Ok(FigureOut {
            stem: d.name().to_string(),
            figure: fig,
            size: (1400, 1200),
        });
    }
    fig.add_panel(errors("tracking errors ε = θ - r (true wrist angles)")?)
        .within(ANALYSIS)?;
    let [w0, w1] = *d.metrics.windows.last().unwrap_or(&[0.0, duration]);
    let fs = d.timing.sim_rate_hz;
    let mut spectrum = Panel::new(format!(
        "single-sided amplitude of ε on [{}, {}) s",
        sig4(w0),
        sig4(w1)
    ))
    .with_x_label("f (Hz)")
    .with_y_label("rad")
    .with_x_range(0.0, s.spectrum_max_hz);
    for (k, n) in names.iter().enumerate() {
        let e = v.eps(k).within(ANALYSIS)?;
        let win = v
            .signal(&e)
            .and_then(|x| x.window_half_open(w0, w1))
            .within(ANALYSIS)?;
        let (f, a) = amplitude_spectrum(win.values(), fs).within(ANALYSIS)?;
        let keep = f.iter().take_while(|x| **x <= s.spectrum_max_hz).count();
        spectrum
            .add_line(format!("|ε_{n}|"), &f[..keep], &a[..keep])
            .within(ANALYSIS)?;
    }
    fig.add_panel(spectrum).within(ANALYSIS)?;
    let mut damping = Panel::new("damping estimates of the estimated coordinates")
        .with_x_label("t (s)")
        .with_y_label("N m s/rad")
        .with_x_range(0.0, duration);
    let coordinate_names = d.plant.model.coordinate_names();
    if let Some(e) = &d.estimator {
        for b in &d.controller.blocks {
            if let ParameterBlock::JointDamping { name, coordinates } = b {
                for &c in &e.coordinates {
                    if coordinates.contains(&c) {
                        let joint = &coordinate_names[c];
                        damping
                            .add_line(
                                format!("b_{joint}"),
                                t,
                                &v.p_hat(&format!("{name}.{joint}")).within(ANALYSIS)?,
                            )
                            .within(ANALYSIS)?;
                    }
                }
            }
        }
    }
    fig.add_panel(damping).within(ANALYSIS)?;
    Ok(FigureOut {
        stem: d.name().to_string(),
        figure: fig,
        size: (1400, 1200),
    })
}
