//! Experiments §2: figures of merit of the TAWE runs. Tracking errors are always those of
//! the true wrist angles, `eps = theta - r`.
//!
//! * every run: RMS and max |eps| per joint on windows, the constraint residual;
//! * known kinematics (Fig. 6 a-c): the windows of `analysis.known_windows`, final hand and
//!   damping estimates;
//! * identified kinematics (Fig. 6 d-f): RMS and mean eps on `analysis.error_window`, the
//!   tremor-band (2-7 Hz, zero-phase ideal band-pass) RMS on the last
//!   `analysis.tremor_window_s` seconds and on the error window, the single-sided FFT
//!   amplitude of eps at each tremor frequency on the half-open error window (a 100 s
//!   window at 500 Hz puts 3, 3.5, ..., 6 Hz on exact bins), the WKI quality after the
//!   initialisation and the run, RMS of the wrist-angle and rate estimation errors, and
//!   the damping estimates (final, min and max over the run).

use serde::Serialize;

use super::run::{TaweRecord, WkiQuality};
use super::scenario::TaweScenario;
use crate::error::SimResult;
use crate::metrics::SampledSignal;

/// Joint labels in record order.
pub const JOINTS: [&str; 2] = ["rud", "fe"];

/// RMS and max |eps| of both joints on one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowErrors {
    /// Window (s).
    pub window_s: [f64; 2],
    /// RMS eps (rad), [RUD, FE].
    pub rms_rad: [f64; 2],
    /// max |eps| (rad).
    pub max_abs_rad: [f64; 2],
    /// Mean eps (rad).
    pub mean_rad: [f64; 2],
}

/// The FFT amplitude of eps at one tremor frequency.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TremorLine {
    /// Frequency (Hz).
    pub frequency_hz: f64,
    /// Whether it is an exact DFT bin of the window.
    pub exact_bin: bool,
    /// Amplitude (rad), [RUD, FE].
    pub amplitude_rad: [f64; 2],
}

/// Tremor-band figures of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TremorBand {
    /// Band (Hz).
    pub band_hz: [f64; 2],
    /// Final window (s).
    pub final_window_s: [f64; 2],
    /// Band RMS of eps on the final window (rad), [RUD, FE].
    pub final_rms_rad: [f64; 2],
    /// Band RMS of the two joints together, `sqrt((a^2 + b^2) / 2)` (rad).
    pub final_rms_both_rad: f64,
    /// Band RMS of eps on the error window (rad).
    pub window_rms_rad: [f64; 2],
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
    /// Smallest value over the snapshots.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// The figures of merit of one TAWE scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaweSummary {
    /// Scenario name.
    pub name: String,
    /// Description.
    pub description: String,
    /// "known" or "identified".
    pub kinematics: String,
    /// Whether tremor, disturbance and noise were on, and whether the BMFLC was.
    pub signals: SignalFlags,
    /// The defect switches (as in the file).
    pub defects: super::scenario::DefectsSection,
    /// BMFLC frequencies (Hz), if any.
    pub bmflc_frequencies_hz: Option<Vec<f64>>,
    /// Run length (s).
    pub duration_s: f64,
    /// Error windows.
    pub windows: Vec<WindowErrors>,
    /// Tremor-band figures (runs with tremor or identified kinematics).
    pub tremor: Option<TremorBand>,
    /// WKI quality after the initialisation.
    pub wki_after_warmup: Option<WkiQuality>,
    /// WKI quality after the run.
    pub wki_after_run: Option<WkiQuality>,
    /// RMS of `q_hat - q` over the error window (rad), [RUD, FE, SP].
    pub wrist_angle_error_rms_rad: Option<[f64; 3]>,
    /// RMS of `qdot_hat - qdot` over the error window (rad/s).
    pub wrist_rate_error_rms_rad_s: Option<[f64; 3]>,
    /// Largest constraint residual over the run.
    pub max_constraint_residual: f64,
    /// Largest constraint residual after the first second.
    pub max_constraint_residual_after_1s: f64,
    /// Rebuilds of the controller's model for a new wrist geometry.
    pub geometry_updates: usize,
    /// The hand-block estimates.
    pub hand: Vec<EstimateTrace>,
    /// The damping estimates.
    pub damping: Vec<EstimateTrace>,
    /// RMS of the held servo commands over the run (N m), [servo 1, servo 2].
    pub servo_rms_nm: [f64; 2],
}

/// Which signals a run had.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct SignalFlags {
    /// Tremor torques.
    pub tremor: bool,
    /// Servo disturbance.
    pub disturbance: bool,
    /// IMU noise.
    pub noise: bool,
    /// BMFLC block.
    pub bmflc: bool,
}

fn pair(f: impl Fn(usize) -> SimResult<f64>) -> SimResult<[f64; 2]> {
    Ok([f(0)?, f(1)?])
}

fn traces(record: &TaweRecord, prefix: &str) -> SimResult<Vec<EstimateTrace>> {
    let mut out = Vec::new();
    for name in &record.parameter_names {
        if !name.starts_with(prefix) {
            continue;
        }
        let column = record.estimates.column(&format!("p_hat.{name}"))?;
        let last = *column.last().unwrap_or(&f64::NAN);
        out.push(EstimateTrace {
            name: name.clone(),
            last,
            min: column.iter().copied().fold(f64::INFINITY, f64::min),
            max: column.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        });
    }
    Ok(out)
}

/// The figures of merit of `record` (a run of `sc`).
pub fn summarize(sc: &TaweScenario, record: &TaweRecord) -> SimResult<TaweSummary> {
    let s = &record.samples;
    let fs = sc.file.timing.sim_rate_hz;
    let eps = [s.column("eps_rud")?, s.column("eps_fe")?];
    let sig = |j: usize| SampledSignal::uniform(eps[j], 0.0, fs);
    let duration = sc.file.timing.duration_s;
    let identified = sc.kinematics == super::control::Kinematics::Identified;
    let mut window_list: Vec<[f64; 2]> = if identified {
        vec![sc.file.analysis.error_window]
    } else {
        sc.file.analysis.known_windows.clone()
    };
    window_list.retain(|w| w[0] < duration);
    let mut windows = Vec::new();
    for w in window_list {
        let end = w[1].min(duration);
        windows.push(WindowErrors {
            window_s: [w[0], end],
            rms_rad: pair(|j| sig(j)?.window(w[0], end)?.rms())?,
            max_abs_rad: pair(|j| sig(j)?.window(w[0], end)?.max_abs())?,
            mean_rad: pair(|j| sig(j)?.window(w[0], end)?.mean())?,
        });
    }
    let a = &sc.file.analysis;
    let tremor = if identified || sc.signals.tremor.is_some() {
        let [lo, hi] = a.tremor_band_hz;
        let start = (duration - a.tremor_window_s).max(0.0);
        let final_rms = pair(|j| sig(j)?.window_half_open(start, duration)?.band_rms(lo, hi))?;
        let [w0, w1] = a.error_window;
        let w1 = w1.min(duration);
        let window_rms = pair(|j| sig(j)?.window_half_open(w0, w1)?.band_rms(lo, hi))?;
        let freqs: Vec<f64> = (0..7).map(|k| 3.0 + 0.5 * k as f64).collect();
        let amp = [
            sig(0)?.window_half_open(w0, w1)?.amplitudes_at(&freqs)?,
            sig(1)?.window_half_open(w0, w1)?.amplitudes_at(&freqs)?,
        ];
        let lines = freqs
            .iter()
            .enumerate()
            .map(|(k, f)| TremorLine {
                frequency_hz: *f,
                exact_bin: amp[0][k].exact,
                amplitude_rad: [amp[0][k].amplitude, amp[1][k].amplitude],
            })
            .collect();
        Some(TremorBand {
            band_hz: [lo, hi],
            final_window_s: [start, duration],
            final_rms_rad: final_rms,
            final_rms_both_rad: ((final_rms[0].powi(2) + final_rms[1].powi(2)) / 2.0).sqrt(),
            window_rms_rad: window_rms,
            lines,
        })
    } else {
        None
    };
    let (angle_err, rate_err) = if identified {
        let [w0, w1] = a.error_window;
        let w1 = w1.min(duration);
        let err = |hat: &str, truth: &str| -> SimResult<f64> {
            let h = s.column(hat)?;
            let t = s.column(truth)?;
            let d: Vec<f64> = h.iter().zip(t).map(|(x, y)| x - y).collect();
            SampledSignal::uniform(&d, 0.0, fs)?.window(w0, w1)?.rms()
        };
        (
            Some([
                err("q_hat_rud", "theta_rud")?,
                err("q_hat_fe", "theta_fe")?,
                err("q_hat_sp", "theta_sp")?,
            ]),
            Some([
                err("qdot_hat_rud", "qdot_rud")?,
                err("qdot_hat_fe", "qdot_fe")?,
                err("qdot_hat_sp", "qdot_sp")?,
            ]),
        )
    } else {
        (None, None)
    };
    let servo = [s.column("u_servo1")?, s.column("u_servo2")?];
    Ok(TaweSummary {
        name: sc.file.name.clone(),
        description: sc.file.description.clone().unwrap_or_default(),
        kinematics: if identified { "identified" } else { "known" }.into(),
        signals: SignalFlags {
            tremor: sc.signals.tremor.is_some(),
            disturbance: sc.signals.disturbance.is_some(),
            noise: sc.signals.noise.is_some(),
            bmflc: sc.controller.bmflc.is_some(),
        },
        defects: sc.file.defects.clone(),
        bmflc_frequencies_hz: sc
            .controller
            .bmflc
            .as_ref()
            .map(|b| b.frequencies_hz.clone()),
        duration_s: duration,
        windows,
        tremor,
        wki_after_warmup: record.wki_after_warmup,
        wki_after_run: record.wki_after_run,
        wrist_angle_error_rms_rad: angle_err,
        wrist_rate_error_rms_rad_s: rate_err,
        max_constraint_residual: record.max_residual,
        max_constraint_residual_after_1s: record.max_residual_after_1s,
        geometry_updates: record.geometry_updates,
        hand: traces(record, "hand.")?,
        damping: traces(record, "damping.")?,
        servo_rms_nm: [
            crate::metrics::rms(servo[0])?,
            crate::metrics::rms(servo[1])?,
        ],
    })
}
