//! The generic figures of merit of any scenario, computed from its runs as data (no text):
//! per feedback variant and controlled coordinate the RMS, mean and max |ε| on the
//! `[metrics]` windows (ε = q - r), the effort (RMS of u and u_b per motor), the
//! chattering of u_b (total-variation rate above a cutoff, on the control samples) when a
//! cutoff is set, the parameter errors p̂ - p where the scenario gives p, the constraint
//! residual of a closed chain, and the estimator's identification quality and state errors.

use std::borrow::Cow;
use std::ops::Range;

use serde::Serialize;

use crate::error::{SimError, SimResult};
use crate::metrics::SampledSignal;
use crate::runner::RunOutput;
use crate::scenario::description::RunDescription;
use crate::wrist_estimator::IdentificationQuality;

/// Column access to one run of a scenario, by the model's names.
#[derive(Clone, Copy)]
pub struct RunView<'a> {
    /// The scenario.
    pub description: &'a RunDescription,
    /// The run.
    pub output: &'a RunOutput,
}

impl<'a> RunView<'a> {
    /// The view of `output`, a run of `description`.
    pub fn new(description: &'a RunDescription, output: &'a RunOutput) -> Self {
        Self {
            description,
            output,
        }
    }
    /// The column called `name` (borrowed when the run's rows are all in memory, see
    /// [`crate::recorder`]).
    pub fn column(&self, name: &str) -> SimResult<Cow<'a, [f64]>> {
        self.output.recorder.column(name)
    }
    /// Rows `rows` of the column called `name`.
    pub fn column_range(&self, name: &str, rows: Range<usize>) -> SimResult<Cow<'a, [f64]>> {
        self.output.recorder.column_range(name, rows)
    }
    /// Sample times (s).
    pub fn t(&self) -> SimResult<Cow<'a, [f64]>> {
        self.column("t")
    }
    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.output.recorder.len()
    }
    /// Whether no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.output.recorder.is_empty()
    }
    /// Plant rate (Hz).
    pub fn rate(&self) -> f64 {
        self.description.timing.sim_rate_hz
    }
    /// The rows of the samples with `a <= t <= b` (the sample grid's `t_k = k / rate`).
    pub fn rows_within(&self, a: f64, b: f64) -> Range<usize> {
        let rate = self.rate();
        let start = (a * rate - 1e-9).ceil().max(0.0) as usize;
        let end = ((b * rate + 1e-9).floor().max(-1.0) + 1.0) as usize;
        start.min(self.len())..end.min(self.len()).max(start.min(self.len()))
    }
    /// Names of the controlled coordinates.
    pub fn controlled_names(&self) -> Vec<String> {
        self.description.controlled_names()
    }
    /// Tracking error `ε_k = q - r` of controlled coordinate `k`, per sample.
    pub fn eps(&self, k: usize) -> SimResult<Vec<f64>> {
        self.eps_range(k, 0..self.len())
    }
    /// Tracking error `ε_k` on rows `rows`.
    pub fn eps_range(&self, k: usize, rows: Range<usize>) -> SimResult<Vec<f64>> {
        let names = self.controlled_names();
        let name = names.get(k).ok_or_else(|| SimError::UnknownColumn {
            name: format!("controlled coordinate {k}"),
            available: names.join(", "),
        })?;
        let q = self.column_range(&format!("q.{name}"), rows.clone())?;
        let r = self.column_range(&format!("r.{name}"), rows)?;
        Ok(q.iter().zip(r.iter()).map(|(a, b)| a - b).collect())
    }
    /// The estimate of parameter `name`, per sample (the value used at that sample).
    pub fn p_hat(&self, name: &str) -> SimResult<Cow<'a, [f64]>> {
        self.column(&format!("p_hat.{name}"))
    }
    /// A uniform signal of `values` on the plant's sample grid.
    pub fn signal<'s>(&self, values: &'s [f64]) -> SimResult<SampledSignal<'s>> {
        SampledSignal::uniform(values, 0.0, self.rate())
    }
    /// The control-update samples of a held column (one per control instant), with their
    /// first time and rate: the held value changes only at the instants n = k, 2k, ...
    pub fn control_samples(&self, values: &[f64]) -> (Vec<f64>, f64, f64) {
        let timing = &self.description.timing;
        let every = timing.control_every;
        let samples = values
            .iter()
            .skip(every - 1)
            .step_by(every)
            .copied()
            .collect();
        (samples, timing.time_of(every), timing.control_rate_hz)
    }
    /// The row of the sample nearest to time `t`.
    pub fn row_at(&self, t: f64) -> usize {
        ((t * self.rate()).round().max(0.0) as usize).min(self.len().saturating_sub(1))
    }
    /// Value of column `name` at the sample nearest to time `t` (NaN if nothing recorded).
    pub fn value_at(&self, name: &str, t: f64) -> SimResult<f64> {
        let k = self.row_at(t);
        Ok(self
            .column_range(name, k..k + 1)?
            .first()
            .copied()
            .unwrap_or(f64::NAN))
    }
    /// Value of `values` at the sample nearest to time `t`.
    pub fn at(&self, values: &[f64], t: f64) -> f64 {
        let k = ((t * self.rate()).round().max(0.0) as usize).min(values.len().saturating_sub(1));
        values.get(k).copied().unwrap_or(f64::NAN)
    }
}

/// RMS, mean and max |ε| per controlled coordinate on one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowErrors {
    /// Window (s).
    pub window_s: [f64; 2],
    /// RMS ε (rad), one per controlled coordinate.
    pub rms_rad: Vec<f64>,
    /// Mean ε (rad).
    pub mean_rad: Vec<f64>,
    /// max |ε| (rad).
    pub max_abs_rad: Vec<f64>,
}

/// Effort per motor over the whole run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Effort {
    /// RMS of the motor command u (N m).
    pub rms_u: Vec<f64>,
    /// RMS of its feedback part u_b (N m).
    pub rms_u_b: Vec<f64>,
    /// max |u| (N m).
    pub max_abs_u: Vec<f64>,
}

/// Chattering of u_b per motor on one window (control samples).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Chatter {
    /// Window (s).
    pub window_s: [f64; 2],
    /// Cutoff (Hz).
    pub cutoff_hz: f64,
    /// Total-variation rate of the part of u_b above the cutoff (N m/s).
    pub tv_rate_above_cutoff: Vec<f64>,
    /// Raw total-variation rate of u_b (N m/s).
    pub tv_rate: Vec<f64>,
}

/// Parameter errors p̂ - p of the parameters with a given p.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterErrors {
    /// Names of the parameters with a true value.
    pub names: Vec<String>,
    /// `‖p̂ - p‖` at the sample times.
    pub norm_at: Vec<(f64, f64)>,
    /// `‖p̂(0) - p‖`.
    pub initial_norm: f64,
    /// Final errors (after the last update), one per name.
    pub final_errors: Vec<f64>,
    /// `‖p̂ - p‖` at the end.
    pub final_norm: f64,
}

/// A closed chain's constraint residual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Residual {
    /// max |r(q)| over the run.
    pub max: f64,
    /// max |r(q)| after the first second (a start that is not closed decays first).
    pub max_after_1s: f64,
}

/// The estimator's quality and the controller's state errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimatorMerit {
    /// Quality at the end of the warm-up.
    pub after_warmup: Option<IdentificationQuality>,
    /// Quality at the end of the run.
    pub after_run: Option<IdentificationQuality>,
    /// RMS of `q_hat - q` per estimated coordinate on the last metrics window (rad).
    pub angle_error_rms_rad: Vec<f64>,
    /// RMS of `qdot_hat - qdot` (rad/s).
    pub rate_error_rms_rad_s: Vec<f64>,
    /// Names of the estimated coordinates.
    pub coordinates: Vec<String>,
    /// How often the controller's model followed a new identified geometry.
    pub geometry_updates: usize,
}

/// The generic figures of merit of one feedback variant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VariantMerit {
    /// Variant name.
    pub name: String,
    /// Tracking per window.
    pub tracking: Vec<WindowErrors>,
    /// Effort.
    pub effort: Effort,
    /// Chattering (with `metrics.chatter_cutoff_hz`).
    pub chatter: Option<Chatter>,
    /// Parameter errors (where p is given).
    pub parameters: Option<ParameterErrors>,
    /// Residual (closed chains).
    pub residual: Option<Residual>,
    /// Estimator (with one).
    pub estimator: Option<EstimatorMerit>,
}

/// The generic figures of merit of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GenericMerit {
    /// Names of the controlled coordinates.
    pub coordinates: Vec<String>,
    /// Names of the motors.
    pub motors: Vec<String>,
    /// One entry per feedback variant.
    pub variants: Vec<VariantMerit>,
}

fn per<T>(n: usize, f: impl Fn(usize) -> SimResult<T>) -> SimResult<Vec<T>> {
    (0..n).map(f).collect()
}

/// Window statistics of one controlled coordinate: (rms, mean, max |ε|) per window.
fn coordinate_windows(v: &RunView, k: usize) -> SimResult<Vec<[f64; 3]>> {
    let eps = v.eps(k)?;
    let signal = v.signal(&eps)?;
    v.description
        .metrics
        .windows
        .iter()
        .map(|&[a, b]| {
            let w = signal.window(a, b)?;
            Ok([w.rms()?, w.mean()?, w.max_abs()?])
        })
        .collect()
}

/// The last metrics window (the whole run if there is none).
fn last_window(d: &RunDescription) -> [f64; 2] {
    *d.metrics
        .windows
        .last()
        .unwrap_or(&[0.0, d.timing.duration_s])
}

// One column at a time is read (and dropped) so that a long, spilled run is never held in
// memory whole.
fn variant_merit(v: &RunView) -> SimResult<VariantMerit> {
    let d = v.description;
    let m = d.controller.n_controlled();
    let per_coordinate: Vec<Vec<[f64; 3]>> = per(m, |k| coordinate_windows(v, k))?;
    let tracking = d
        .metrics
        .windows
        .iter()
        .enumerate()
        .map(|(w, &window_s)| WindowErrors {
            window_s,
            rms_rad: per_coordinate.iter().map(|c| c[w][0]).collect(),
            mean_rad: per_coordinate.iter().map(|c| c[w][1]).collect(),
            max_abs_rad: per_coordinate.iter().map(|c| c[w][2]).collect(),
        })
        .collect();
    let motors = &d.plant.motor_names;
    let mut effort = Effort {
        rms_u: Vec::new(),
        rms_u_b: Vec::new(),
        max_abs_u: Vec::new(),
    };
    let [a, b] = last_window(d);
    let (mut above, mut raw) = (Vec::new(), Vec::new());
    for motor in motors {
        let u = v.column(&format!("u.{motor}"))?;
        effort.rms_u.push(crate::metrics::rms(&u)?);
        effort.max_abs_u.push(crate::metrics::max_abs(&u)?);
        drop(u);
        let u_b = v.column(&format!("u_b.{motor}"))?;
        effort.rms_u_b.push(crate::metrics::rms(&u_b)?);
        if let Some(cutoff) = d.metrics.chatter_cutoff_hz {
            let (samples, start, rate) = v.control_samples(&u_b);
            let s = SampledSignal::uniform(&samples, start, rate)?.window(a, b)?;
            above.push(s.high_passed_total_variation_rate(cutoff)?);
            raw.push(s.total_variation_rate()?);
        }
    }
    let chatter = d.metrics.chatter_cutoff_hz.map(|cutoff| Chatter {
        window_s: [a, b],
        cutoff_hz: cutoff,
        tv_rate_above_cutoff: above,
        tv_rate: raw,
    });
    let c = &d.controller;
    let known: Vec<usize> = (0..c.np()).filter(|&i| c.p_true[i].is_finite()).collect();
    let parameters = if known.is_empty() {
        None
    } else {
        let norm_at = |t: f64| -> SimResult<f64> {
            let mut sum = 0.0;
            for &i in &known {
                let p = v.value_at(&format!("p_hat.{}", c.parameter_names[i]), t)?;
                sum += (p - c.p_true[i]).powi(2);
            }
            Ok(sum.sqrt())
        };
        let final_errors: Vec<f64> = known
            .iter()
            .map(|&i| v.output.final_estimates[i] - c.p_true[i])
            .collect();
        Some(ParameterErrors {
            names: known
                .iter()
                .map(|&i| c.parameter_names[i].clone())
                .collect(),
            norm_at: d
                .metrics
                .sample_times_s
                .iter()
                .map(|&t| Ok((t, norm_at(t)?)))
                .collect::<SimResult<_>>()?,
            initial_norm: norm_at(0.0)?,
            final_norm: final_errors.iter().map(|e| e * e).sum::<f64>().sqrt(),
            final_errors,
        })
    };
    let residual = if d.plant.closure.is_some() {
        let r = v.column("residual")?;
        let after_1s = v.rows_within(1.0, f64::INFINITY).start;
        Some(Residual {
            max: r.iter().copied().fold(0.0, f64::max),
            max_after_1s: r
                .get(after_1s..)
                .unwrap_or(&[])
                .iter()
                .copied()
                .fold(0.0, f64::max),
        })
    } else {
        None
    };
    let estimator = match &d.estimator {
        Some(e) => {
            let names = d.plant.model.coordinate_names();
            let coordinates: Vec<String> =
                e.coordinates.iter().map(|&k| names[k].clone()).collect();
            let error = |hat: &str, truth: &str| -> SimResult<f64> {
                let h = v.column(hat)?;
                let t = v.column(truth)?;
                let diff: Vec<f64> = h.iter().zip(t.iter()).map(|(x, y)| x - y).collect();
                v.signal(&diff)?.window(a, b)?.rms()
            };
            Some(EstimatorMerit {
                after_warmup: v.output.quality_after_warmup,
                after_run: v.output.quality_after_run,
                angle_error_rms_rad: coordinates
                    .iter()
                    .map(|c| error(&format!("q_hat.{c}"), &format!("q.{c}")))
                    .collect::<SimResult<_>>()?,
                rate_error_rms_rad_s: coordinates
                    .iter()
                    .map(|c| error(&format!("qdot_hat.{c}"), &format!("qdot.{c}")))
                    .collect::<SimResult<_>>()?,
                coordinates,
                geometry_updates: v.output.geometry_updates,
            })
        }
        None => None,
    };
    Ok(VariantMerit {
        name: v.output.name.clone(),
        tracking,
        effort,
        chatter,
        parameters,
        residual,
        estimator,
    })
}

/// The generic figures of merit of the runs of `d` (module doc).
pub fn generic_merit(d: &RunDescription, runs: &[RunOutput]) -> SimResult<GenericMerit> {
    Ok(GenericMerit {
        coordinates: d.controlled_names(),
        motors: d.plant.motor_names.clone(),
        variants: runs
            .iter()
            .map(|r| variant_merit(&RunView::new(d, r)))
            .collect::<SimResult<_>>()?,
    })
}
