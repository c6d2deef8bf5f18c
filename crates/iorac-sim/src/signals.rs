//! Multi-harmonic signals `s_j(t) = Σ_k A_jk sin(ω_k t) + B_jk cos(ω_k t)` with analytic
//! first and second derivatives and per-dimension scale and offset `r_j = σ_j s_j + o_j`:
//! the references, disturbances, tremor and noise of every scenario (see
//! docs/experiments.md for the paper's).
//!
//! # Amplitudes
//! Either explicit (`A`, `B`: dims × frequencies) or drawn from a uniform stream as
//! `A_jk, B_jk = a_base · (U − 1/2)`, i.e. uniform on \[−a_base/2, a_base/2). **Draw order**
//! (the reference's, MATLAB column-major `rand`): for each dimension `j = 0, 1, …` in turn,
//! first the `m` sine amplitudes `A_j0 … A_j(m−1)`, then the `m` cosine amplitudes
//! `B_j0 … B_j(m−1)`. The default stream is [`SeededUniform`] (ChaCha8 from a `u64` seed);
//! [`MatlabDefaultStream`] reproduces MATLAB's start-up stream as a convenience.
//!
//! # Derivatives
//! `ṡ_j = Σ_k ω_k (A_jk cos ω_k t − B_jk sin ω_k t)`,
//! `s̈_j = −Σ_k ω_k² (A_jk sin ω_k t + B_jk cos ω_k t)`, with `ω_k = 2π f_k`. The scale
//! multiplies the value and both derivatives; the offset is added to the value only.
//!
//! The expected mean square of a drawn row is `a_base² m / 12` (RMS ≈ `a_base √(m/12)`).
//!
//! # Limits
//! At most [`MAX_FREQUENCIES`] frequencies per signal and at most [`MAX_AMPLITUDES`]
//! entries (dimensions times frequencies, computed with checked arithmetic) per amplitude
//! matrix, at most [`MAX_SKIPPED_DRAWS`] skipped draws of the MATLAB stream; larger counts
//! are errors, checked before anything is allocated. Scenarios also bound the rows of a
//! signal ([`MAX_SIGNAL_ROWS`]).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::error::{SimError, SimResult};
use crate::uniform::{MatlabDefaultStream, SeededUniform, UniformSource};

/// `n` equally spaced values from `lo` to `hi` inclusive (MATLAB `linspace`): the first
/// value is `lo`, the last exactly `hi`, the others `lo + k (hi − lo)/(n − 1)`.
/// `n = 1` gives `[hi]` (as MATLAB does), `n = 0` an empty list.
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![hi],
        _ => {
            let step = (hi - lo) / (n - 1) as f64;
            let mut values: Vec<f64> = (0..n).map(|k| lo + k as f64 * step).collect();
            values[n - 1] = hi;
            values
        }
    }
}

/// Multi-harmonic signal of `dims` dimensions over `m` frequencies (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct MultiSine {
    frequencies_hz: Vec<f64>,
    angular_frequencies: Vec<f64>,
    sine_amplitudes: DMatrix<f64>,
    cosine_amplitudes: DMatrix<f64>,
    scale: Vec<f64>,
    offset: Vec<f64>,
}

/// Most frequencies of one signal: the paper's signals have 7 to 20, a BMFLC bank tens;
/// evaluating a signal costs one sine and cosine per frequency at every step.
pub const MAX_FREQUENCIES: usize = 1000;

/// Most dimensions (rows) of one signal in a scenario: one per joint, motor or noise
/// channel.
pub const MAX_SIGNAL_ROWS: usize = 1000;

/// Most entries of one amplitude matrix (dimensions times frequencies): 8 MB each.
pub const MAX_AMPLITUDES: usize = MAX_SIGNAL_ROWS * MAX_FREQUENCIES;

/// `rows x frequencies` amplitudes fit in [`MAX_AMPLITUDES`] (checked multiplication).
fn check_amplitude_count(context: &'static str, rows: usize, frequencies: usize) -> SimResult<()> {
    match rows.checked_mul(frequencies) {
        Some(n) if n <= MAX_AMPLITUDES => Ok(()),
        _ => Err(SimError::InvalidParameter {
            context,
            name: "number of amplitudes (dimensions x frequencies)",
            value: format!("{rows} x {frequencies}"),
            allowed: "at most 1e6 entries",
        }),
    }
}

/// Most draws of the MATLAB stream skipped before a signal's amplitudes (about a second).
pub const MAX_SKIPPED_DRAWS: u64 = 100_000_000;

const CONTEXT_NEW: &str = "MultiSine::new";

fn check_count(
    context: &'static str,
    name: &'static str,
    count: usize,
    limit: usize,
    allowed: &'static str,
) -> SimResult<()> {
    if count > limit {
        return Err(SimError::InvalidParameter {
            context,
            name,
            value: count.to_string(),
            allowed,
        });
    }
    Ok(())
}

fn check_finite(context: &'static str, name: &'static str, values: &[f64]) -> SimResult<()> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(bad) => Err(SimError::InvalidParameter {
            context,
            name,
            value: bad.to_string(),
            allowed: "finite values",
        }),
        None => Ok(()),
    }
}

fn check_frequencies(context: &'static str, frequencies_hz: &[f64]) -> SimResult<()> {
    check_count(
        context,
        "number of frequencies",
        frequencies_hz.len(),
        MAX_FREQUENCIES,
        "at most 1000",
    )?;
    if frequencies_hz.is_empty() {
        return Err(SimError::InvalidParameter {
            context,
            name: "frequency list",
            value: "[]".to_string(),
            allowed: "at least one frequency",
        });
    }
    match frequencies_hz
        .iter()
        .find(|f| !(f.is_finite() && **f >= 0.0))
    {
        Some(bad) => Err(SimError::InvalidParameter {
            context,
            name: "frequency (Hz)",
            value: bad.to_string(),
            allowed: "finite and >= 0",
        }),
        None => Ok(()),
    }
}

impl MultiSine {
    /// Signal with explicit amplitudes: `sine_amplitudes` (A) and `cosine_amplitudes` (B)
    /// are dims × frequencies. Scale 1 and offset 0 in every dimension.
    ///
    /// Errors: no frequency, a negative or non-finite frequency, a non-finite amplitude,
    /// or A/B with a column count different from the number of frequencies or with
    /// different shapes.
    pub fn new(
        frequencies_hz: Vec<f64>,
        sine_amplitudes: DMatrix<f64>,
        cosine_amplitudes: DMatrix<f64>,
    ) -> SimResult<Self> {
        check_frequencies(CONTEXT_NEW, &frequencies_hz)?;
        let m = frequencies_hz.len();
        if sine_amplitudes.ncols() != m {
            return Err(SimError::DimensionMismatch {
                context: CONTEXT_NEW,
                what: "sine amplitude matrix column count",
                expected: m,
                actual: sine_amplitudes.ncols(),
            });
        }
        if cosine_amplitudes.ncols() != m {
            return Err(SimError::DimensionMismatch {
                context: CONTEXT_NEW,
                what: "cosine amplitude matrix column count",
                expected: m,
                actual: cosine_amplitudes.ncols(),
            });
        }
        if cosine_amplitudes.nrows() != sine_amplitudes.nrows() {
            return Err(SimError::DimensionMismatch {
                context: CONTEXT_NEW,
                what: "cosine amplitude matrix row count (dims)",
                expected: sine_amplitudes.nrows(),
                actual: cosine_amplitudes.nrows(),
            });
        }
        check_finite(CONTEXT_NEW, "sine amplitude", sine_amplitudes.as_slice())?;
        check_finite(
            CONTEXT_NEW,
            "cosine amplitude",
            cosine_amplitudes.as_slice(),
        )?;
        let dims = sine_amplitudes.nrows();
        let angular_frequencies = frequencies_hz.iter().map(|f| 2.0 * PI * f).collect();
        Ok(Self {
            frequencies_hz,
            angular_frequencies,
            sine_amplitudes,
            cosine_amplitudes,
            scale: vec![1.0; dims],
            offset: vec![0.0; dims],
        })
    }

    /// Signal with amplitudes drawn from `source` as `a_base · (U − 1/2)` in the draw order
    /// of the module doc (per dimension: m sine amplitudes, then m cosine amplitudes).
    ///
    /// Errors: `a_base` negative or not finite, and the errors of [`MultiSine::new`].
    pub fn from_uniform_source(
        dims: usize,
        frequencies_hz: Vec<f64>,
        amplitude_base: f64,
        source: &mut impl UniformSource,
    ) -> SimResult<Self> {
        if !(amplitude_base.is_finite() && amplitude_base >= 0.0) {
            return Err(SimError::InvalidParameter {
                context: "MultiSine::from_uniform_source",
                name: "amplitude base",
                value: amplitude_base.to_string(),
                allowed: "finite and >= 0",
            });
        }
        check_frequencies("MultiSine::from_uniform_source", &frequencies_hz)?;
        let m = frequencies_hz.len();
        check_amplitude_count("MultiSine::from_uniform_source", dims, m)?;
        let mut sine = DMatrix::zeros(dims, m);
        let mut cosine = DMatrix::zeros(dims, m);
        for j in 0..dims {
            for k in 0..m {
                sine[(j, k)] = amplitude_base * (source.next_unit() - 0.5);
            }
            for k in 0..m {
                cosine[(j, k)] = amplitude_base * (source.next_unit() - 0.5);
            }
        }
        Self::new(frequencies_hz, sine, cosine)
    }

    /// Signal with amplitudes drawn from [`SeededUniform::new`]`(seed)` (ChaCha8).
    pub fn seeded(
        dims: usize,
        frequencies_hz: Vec<f64>,
        amplitude_base: f64,
        seed: u64,
    ) -> SimResult<Self> {
        Self::from_uniform_source(
            dims,
            frequencies_hz,
            amplitude_base,
            &mut SeededUniform::new(seed),
        )
    }

    /// Set the per-dimension scale σ (multiplies value, rate and acceleration).
    /// Errors: length different from [`dims`](Self::dims), or a non-finite entry.
    pub fn with_scale(mut self, scale: Vec<f64>) -> SimResult<Self> {
        if scale.len() != self.dims() {
            return Err(SimError::DimensionMismatch {
                context: "MultiSine::with_scale",
                what: "scale",
                expected: self.dims(),
                actual: scale.len(),
            });
        }
        check_finite("MultiSine::with_scale", "scale", &scale)?;
        self.scale = scale;
        Ok(self)
    }

    /// Set the per-dimension offset added to the value (not to the derivatives).
    /// Errors: length different from [`dims`](Self::dims), or a non-finite entry.
    pub fn with_offset(mut self, offset: Vec<f64>) -> SimResult<Self> {
        if offset.len() != self.dims() {
            return Err(SimError::DimensionMismatch {
                context: "MultiSine::with_offset",
                what: "offset",
                expected: self.dims(),
                actual: offset.len(),
            });
        }
        check_finite("MultiSine::with_offset", "offset", &offset)?;
        self.offset = offset;
        Ok(self)
    }

    /// Build the signal a [`SignalConfig`] describes.
    pub fn from_config(config: &SignalConfig) -> SimResult<Self> {
        check_count(
            "SignalConfig",
            "number of frequencies",
            config.frequencies.count(),
            MAX_FREQUENCIES,
            "at most 1000",
        )?;
        let frequencies_hz = config.frequencies.values();
        let signal = match &config.amplitudes {
            AmplitudeConfig::Seeded { dims, base, seed } => {
                Self::seeded(*dims, frequencies_hz, *base, *seed)?
            }
            AmplitudeConfig::MatlabStream { dims, base, skip } => {
                if *skip > MAX_SKIPPED_DRAWS {
                    return Err(SimError::InvalidParameter {
                        context: "SignalConfig",
                        name: "skipped draws",
                        value: skip.to_string(),
                        allowed: "at most 1e8",
                    });
                }
                let mut stream = MatlabDefaultStream::new();
                stream.skip_draws(*skip);
                Self::from_uniform_source(*dims, frequencies_hz, *base, &mut stream)?
            }
            AmplitudeConfig::Explicit { sine, cosine } => {
                for rows in [sine, cosine] {
                    check_amplitude_count(
                        "SignalConfig explicit amplitudes",
                        rows.len(),
                        frequencies_hz.len(),
                    )?;
                }
                let sine = rows_to_matrix("sine", sine, frequencies_hz.len())?;
                let cosine = rows_to_matrix("cosine", cosine, frequencies_hz.len())?;
                Self::new(frequencies_hz, sine, cosine)?
            }
        };
        let signal = match &config.scale {
            Some(scale) => signal.with_scale(scale.clone())?,
            None => signal,
        };
        match &config.offset {
            Some(offset) => signal.with_offset(offset.clone()),
            None => Ok(signal),
        }
    }

    /// Number of output dimensions (rows).
    pub fn dims(&self) -> usize {
        self.sine_amplitudes.nrows()
    }

    /// The frequencies `f_k` (Hz).
    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// Sine amplitudes `A` (dims × frequencies), before scaling.
    pub fn sine_amplitudes(&self) -> &DMatrix<f64> {
        &self.sine_amplitudes
    }

    /// Cosine amplitudes `B` (dims × frequencies), before scaling.
    pub fn cosine_amplitudes(&self) -> &DMatrix<f64> {
        &self.cosine_amplitudes
    }

    /// Per-dimension scale σ.
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    /// Per-dimension offset added to the value.
    pub fn offset(&self) -> &[f64] {
        &self.offset
    }

    /// Long-run RMS of dimension `dim` about its offset,
    /// `|σ_j| √(Σ_k (A_jk² + B_jk²)/2)`: the RMS over any whole number of common periods
    /// when the frequencies are distinct and non-zero. `None` if `dim >= dims`.
    pub fn long_run_rms(&self, dim: usize) -> Option<f64> {
        if dim >= self.dims() {
            return None;
        }
        let mean_square: f64 = (0..self.frequencies_hz.len())
            .map(|k| {
                let (a, b) = (
                    self.sine_amplitudes[(dim, k)],
                    self.cosine_amplitudes[(dim, k)],
                );
                0.5 * (a * a + b * b)
            })
            .sum();
        Some(self.scale[dim].abs() * mean_square.sqrt())
    }

    fn check_output(&self, what: &'static str, out: &[f64]) -> SimResult<()> {
        if out.len() != self.dims() {
            return Err(SimError::DimensionMismatch {
                context: "MultiSine::eval",
                what,
                expected: self.dims(),
                actual: out.len(),
            });
        }
        Ok(())
    }

    /// Value, rate and acceleration at time `t` (s) into the given slices (each of length
    /// [`dims`](Self::dims)). Allocates nothing.
    pub fn eval(
        &self,
        t: f64,
        value: &mut [f64],
        rate: &mut [f64],
        acceleration: &mut [f64],
    ) -> SimResult<()> {
        self.check_output("value output", value)?;
        self.check_output("rate output", rate)?;
        self.check_output("acceleration output", acceleration)?;
        value.fill(0.0);
        rate.fill(0.0);
        acceleration.fill(0.0);
        for (k, &omega) in self.angular_frequencies.iter().enumerate() {
            let (sin, cos) = (omega * t).sin_cos();
            let sine_column = self.sine_amplitudes.column(k);
            let cosine_column = self.cosine_amplitudes.column(k);
            for j in 0..value.len() {
                let (a, b) = (sine_column[j], cosine_column[j]);
                let harmonic = a * sin + b * cos;
                value[j] += harmonic;
                rate[j] += omega * (a * cos - b * sin);
                acceleration[j] -= omega * omega * harmonic;
            }
        }
        for j in 0..value.len() {
            value[j] = self.scale[j] * value[j] + self.offset[j];
            rate[j] *= self.scale[j];
            acceleration[j] *= self.scale[j];
        }
        Ok(())
    }

    /// Value only at time `t` (s) (for signals whose derivatives are not used: tremor,
    /// disturbance, noise). Allocates nothing.
    pub fn eval_value(&self, t: f64, value: &mut [f64]) -> SimResult<()> {
        self.check_output("value output", value)?;
        value.fill(0.0);
        for (k, &omega) in self.angular_frequencies.iter().enumerate() {
            let (sin, cos) = (omega * t).sin_cos();
            let sine_column = self.sine_amplitudes.column(k);
            let cosine_column = self.cosine_amplitudes.column(k);
            for (j, out) in value.iter_mut().enumerate() {
                *out += sine_column[j] * sin + cosine_column[j] * cos;
            }
        }
        for (j, out) in value.iter_mut().enumerate() {
            *out = self.scale[j] * *out + self.offset[j];
        }
        Ok(())
    }
}

fn rows_to_matrix(which: &'static str, rows: &[Vec<f64>], m: usize) -> SimResult<DMatrix<f64>> {
    for row in rows {
        if row.len() != m {
            return Err(SimError::DimensionMismatch {
                context: "SignalConfig explicit amplitudes",
                what: if which == "sine" {
                    "a row of `sine`"
                } else {
                    "a row of `cosine`"
                },
                expected: m,
                actual: row.len(),
            });
        }
    }
    Ok(DMatrix::from_fn(rows.len(), m, |j, k| rows[j][k]))
}

/// Frequency list of a [`SignalConfig`].
///
/// TOML: `frequencies = { kind = "linspace", lo_hz = 0.2, hi_hz = 0.4, n = 10 }` or
/// `frequencies = { kind = "list", hz = [3.0, 3.5, 4.0] }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FrequencyConfig {
    /// Explicit list of frequencies (Hz).
    List {
        /// The frequencies (Hz).
        hz: Vec<f64>,
    },
    /// [`linspace`]`(lo_hz, hi_hz, n)`.
    Linspace {
        /// First frequency (Hz).
        lo_hz: f64,
        /// Last frequency (Hz).
        hi_hz: f64,
        /// Number of frequencies.
        n: usize,
    },
}

impl FrequencyConfig {
    /// The number of frequencies this entry describes (without making the list).
    pub fn count(&self) -> usize {
        match self {
            FrequencyConfig::List { hz } => hz.len(),
            FrequencyConfig::Linspace { n, .. } => *n,
        }
    }

    /// The frequencies (Hz) this entry describes; a list of [`count`](Self::count)
    /// values, so check that first for an entry read from a file.
    pub fn values(&self) -> Vec<f64> {
        match self {
            FrequencyConfig::List { hz } => hz.clone(),
            FrequencyConfig::Linspace { lo_hz, hi_hz, n } => linspace(*lo_hz, *hi_hz, *n),
        }
    }
}

/// Amplitudes of a [`SignalConfig`].
///
/// TOML: `amplitudes = { kind = "seeded", dims = 2, base = 0.4, seed = 1 }`,
/// `amplitudes = { kind = "matlab_stream", dims = 2, base = 0.4, skip = 0 }` or
/// `amplitudes = { kind = "explicit", sine = [[…], …], cosine = [[…], …] }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AmplitudeConfig {
    /// Drawn from [`SeededUniform`] (ChaCha8) as `base · (U − 1/2)`.
    Seeded {
        /// Number of dimensions (rows).
        dims: usize,
        /// Amplitude base `a_base`: amplitudes are uniform on \[−base/2, base/2).
        base: f64,
        /// Seed of the stream.
        seed: u64,
    },
    /// Drawn from [`MatlabDefaultStream`] after skipping `skip` draws (the draws that
    /// earlier generator calls of the reference script consumed).
    MatlabStream {
        /// Number of dimensions (rows).
        dims: usize,
        /// Amplitude base `a_base`.
        base: f64,
        /// Number of unit draws to skip first.
        #[serde(default)]
        skip: u64,
    },
    /// Explicit amplitudes: one row per dimension, one entry per frequency.
    Explicit {
        /// Sine amplitudes `A` (rows = dimensions).
        sine: Vec<Vec<f64>>,
        /// Cosine amplitudes `B` (rows = dimensions).
        cosine: Vec<Vec<f64>>,
    },
}

/// Serde description of a [`MultiSine`] (scenario TOML), `deny_unknown_fields`.
///
/// ```toml
/// frequencies = { kind = "linspace", lo_hz = 0.2, hi_hz = 0.4, n = 10 }
/// amplitudes = { kind = "seeded", dims = 2, base = 0.4, seed = 1 }
/// scale = [0.5, 1.0]      # optional, default 1
/// offset = [0.0, 0.0]     # optional, default 0
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalConfig {
    /// The frequency list.
    pub frequencies: FrequencyConfig,
    /// How the amplitudes are obtained.
    pub amplitudes: AmplitudeConfig,
    /// Per-dimension scale σ (default 1), applied to value and derivatives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Vec<f64>>,
    /// Per-dimension offset added to the value (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<Vec<f64>>,
}

impl SignalConfig {
    /// Build the described [`MultiSine`] (same as [`MultiSine::from_config`]).
    pub fn build(&self) -> SimResult<MultiSine> {
        MultiSine::from_config(self)
    }

    /// Same configuration with seeded amplitudes re-drawn from `seed` (no change for
    /// explicit or MATLAB-stream amplitudes); for runs over several seeds.
    pub fn with_seed(mut self, seed: u64) -> Self {
        if let AmplitudeConfig::Seeded { seed: current, .. } = &mut self.amplitudes {
            *current = seed;
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn explicit_example() -> MultiSine {
        // 2 dims, 3 frequencies, hand-picked amplitudes.
        let sine = DMatrix::from_row_slice(2, 3, &[0.3, -0.1, 0.05, 0.0, 0.2, -0.4]);
        let cosine = DMatrix::from_row_slice(2, 3, &[0.1, 0.0, -0.2, 0.25, -0.15, 0.05]);
        MultiSine::new(vec![0.2, 0.7, 1.9], sine, cosine)
            .and_then(|s| s.with_scale(vec![0.5, -2.0]))
            .and_then(|s| s.with_offset(vec![0.3, -1.0]))
            .expect("valid example")
    }

    #[test]
    fn linspace_matches_matlab_conventions() {
        let v = linspace(0.2, 0.4, 10);
        assert_eq!(v.len(), 10);
        assert_eq!(v[0], 0.2);
        assert_eq!(v[9], 0.4);
        for pair in v.windows(2) {
            assert!(((pair[1] - pair[0]) - 0.2 / 9.0).abs() < 1e-15);
        }
        assert_eq!(linspace(1.0, 2.0, 1), vec![2.0]);
        assert!(linspace(1.0, 2.0, 0).is_empty());
    }

    #[test]
    fn eval_matches_the_closed_form_at_a_point() {
        let s = explicit_example();
        let t = 1.37;
        let (mut v, mut r, mut a) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        s.eval(t, &mut v, &mut r, &mut a).expect("eval");
        // Dimension 0 written out by hand.
        let w: Vec<f64> = [0.2, 0.7, 1.9].iter().map(|f| 2.0 * PI * f).collect();
        let (a0, b0) = ([0.3, -0.1, 0.05], [0.1, 0.0, -0.2]);
        let mut value = 0.0;
        let mut rate = 0.0;
        let mut accel = 0.0;
        for k in 0..3 {
            value += a0[k] * (w[k] * t).sin() + b0[k] * (w[k] * t).cos();
            rate += w[k] * (a0[k] * (w[k] * t).cos() - b0[k] * (w[k] * t).sin());
            accel -= w[k] * w[k] * (a0[k] * (w[k] * t).sin() + b0[k] * (w[k] * t).cos());
        }
        assert!((v[0] - (0.5 * value + 0.3)).abs() < 1e-14);
        assert!((r[0] - 0.5 * rate).abs() < 1e-14);
        assert!((a[0] - 0.5 * accel).abs() < 1e-13);
        let mut value_only = [0.0; 2];
        s.eval_value(t, &mut value_only).expect("eval_value");
        assert_eq!(value_only[0].to_bits(), v[0].to_bits());
        assert_eq!(value_only[1].to_bits(), v[1].to_bits());
    }

    #[test]
    fn derivatives_match_central_differences() {
        let s = explicit_example();
        let h = 1e-5;
        // Central-difference truncation bound h²/6 · max|f'''|, with
        // max|d³s_j/dt³| <= |σ_j| Σ_k ω_k³ (|A_jk| + |B_jk|) (and ω⁴ for the rate's
        // derivative), plus a round-off allowance.
        let bound = |j: usize, power: i32| {
            let sum: f64 = (0..3)
                .map(|k| {
                    let w = 2.0 * PI * s.frequencies_hz()[k];
                    w.powi(power)
                        * (s.sine_amplitudes()[(j, k)].abs() + s.cosine_amplitudes()[(j, k)].abs())
                })
                .sum();
            h * h / 6.0 * s.scale()[j].abs() * sum + 1e-9
        };
        for &t in &[0.0, 0.4, 3.3, 17.25] {
            let (mut v, mut r, mut a) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let (mut vp, mut rp, mut ap) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let (mut vm, mut rm, mut am) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            s.eval(t, &mut v, &mut r, &mut a).expect("eval");
            s.eval(t + h, &mut vp, &mut rp, &mut ap).expect("eval");
            s.eval(t - h, &mut vm, &mut rm, &mut am).expect("eval");
            for j in 0..2 {
                let rate_fd = (vp[j] - vm[j]) / (2.0 * h);
                let accel_fd = (rp[j] - rm[j]) / (2.0 * h);
                assert!((rate_fd - r[j]).abs() < bound(j, 3), "rate t={t} j={j}");
                assert!((accel_fd - a[j]).abs() < bound(j, 4), "accel t={t} j={j}");
            }
        }
    }

    #[test]
    fn seeded_draw_order_is_rows_then_sine_then_cosine() {
        let freqs = vec![1.0, 2.0, 3.0];
        let s = MultiSine::seeded(2, freqs, 0.4, 99).expect("seeded");
        let mut source = SeededUniform::new(99);
        for j in 0..2 {
            for k in 0..3 {
                let expected = 0.4 * (source.next_unit() - 0.5);
                assert_eq!(s.sine_amplitudes()[(j, k)].to_bits(), expected.to_bits());
            }
            for k in 0..3 {
                let expected = 0.4 * (source.next_unit() - 0.5);
                assert_eq!(s.cosine_amplitudes()[(j, k)].to_bits(), expected.to_bits());
            }
        }
    }

    #[test]
    fn seeded_amplitudes_are_in_range_and_seed_dependent() {
        let a = MultiSine::seeded(3, linspace(20.0, 44.7, 20), 2e-3, 1).expect("seeded");
        let b = MultiSine::seeded(3, linspace(20.0, 44.7, 20), 2e-3, 2).expect("seeded");
        let c = MultiSine::seeded(3, linspace(20.0, 44.7, 20), 2e-3, 1).expect("seeded");
        assert_eq!(a, c);
        assert_ne!(a.sine_amplitudes(), b.sine_amplitudes());
        for x in a
            .sine_amplitudes()
            .iter()
            .chain(a.cosine_amplitudes().iter())
        {
            assert!((-1e-3..1e-3).contains(x));
        }
    }

    #[test]
    fn expected_mean_square_over_many_draws() {
        // E[s²] = a_base² m / 12 over draws.
        let m = 10;
        let base = 0.4;
        let mut total = 0.0;
        let rows = 2000;
        let s = MultiSine::seeded(rows, linspace(0.2, 0.4, m), base, 5).expect("seeded");
        for j in 0..rows {
            total += s.long_run_rms(j).expect("dim").powi(2);
        }
        let mean_square = total / rows as f64;
        let expected = base * base * m as f64 / 12.0;
        // One row's mean square has a relative standard deviation of 3·sqrt(2/(45 m))
        // = 0.2 for m = 10; over 2000 rows 0.0045, so 0.02 is a 4.5-sigma bound.
        assert!(
            (mean_square / expected - 1.0).abs() < 0.02,
            "{mean_square} vs {expected}"
        );
    }

    #[test]
    fn invalid_inputs_are_rejected() {
        let ok = || (DMatrix::zeros(2, 3), DMatrix::zeros(2, 3));
        let (a, b) = ok();
        assert!(matches!(
            MultiSine::new(vec![], DMatrix::zeros(2, 0), DMatrix::zeros(2, 0)),
            Err(SimError::InvalidParameter { .. })
        ));
        assert!(matches!(
            MultiSine::new(vec![1.0, -2.0, 3.0], a, b),
            Err(SimError::InvalidParameter { .. })
        ));
        let (a, _) = ok();
        assert!(matches!(
            MultiSine::new(vec![1.0, 2.0, 3.0], a, DMatrix::zeros(3, 3)),
            Err(SimError::DimensionMismatch { .. })
        ));
        assert!(MultiSine::seeded(2, vec![1.0], f64::NAN, 0).is_err());
        let s = explicit_example();
        assert!(s.clone().with_scale(vec![1.0]).is_err());
        assert!(s.clone().with_offset(vec![1.0, f64::INFINITY]).is_err());
        let mut short = [0.0; 1];
        let mut ok_out = [0.0; 2];
        let mut ok_out2 = [0.0; 2];
        assert!(matches!(
            s.eval(0.0, &mut ok_out, &mut short, &mut ok_out2),
            Err(SimError::DimensionMismatch { .. })
        ));
        assert!(s.eval_value(0.0, &mut short).is_err());
    }

    #[test]
    fn counts_beyond_the_limits_are_errors_before_any_allocation() {
        let config = |frequencies, amplitudes| SignalConfig {
            frequencies,
            amplitudes,
            scale: None,
            offset: None,
        };
        let seeded = |dims| AmplitudeConfig::Seeded {
            dims,
            base: 0.4,
            seed: 1,
        };
        let linspace = |n| FrequencyConfig::Linspace {
            lo_hz: 1.0,
            hi_hz: 2.0,
            n,
        };
        for (frequencies, amplitudes) in [
            (linspace(1 << 62), seeded(1)),
            (linspace(MAX_FREQUENCIES + 1), seeded(1)),
            (linspace(3), seeded(1 << 62)),
            (linspace(4), seeded(usize::MAX / 2)),
            (linspace(3), seeded(MAX_AMPLITUDES / 3 + 1)),
            (
                linspace(3),
                AmplitudeConfig::MatlabStream {
                    dims: 1,
                    base: 0.4,
                    skip: u64::MAX,
                },
            ),
        ] {
            let e = config(frequencies, amplitudes).build().unwrap_err();
            assert!(e.to_string().contains("at most"), "{e}");
        }
        assert_eq!(linspace(1 << 62).count(), 1 << 62);
        let full = config(linspace(MAX_FREQUENCIES), seeded(MAX_SIGNAL_ROWS)).build();
        assert_eq!(full.expect("at the limits").dims(), MAX_SIGNAL_ROWS);
    }

    #[test]
    fn config_from_toml_builds_the_same_signal() {
        let text = r#"
            frequencies = { kind = "linspace", lo_hz = 0.2, hi_hz = 0.4, n = 10 }
            amplitudes = { kind = "seeded", dims = 2, base = 0.4, seed = 11 }
            scale = [0.5, 1.0]
        "#;
        let config: SignalConfig = toml::from_str(text).expect("parse");
        assert_eq!(config.scale, Some(vec![0.5, 1.0]));
        let built = config.build().expect("build");
        let direct = MultiSine::seeded(2, linspace(0.2, 0.4, 10), 0.4, 11)
            .and_then(|s| s.with_scale(vec![0.5, 1.0]))
            .expect("direct");
        assert_eq!(built, direct);
        // Round trip through TOML text.
        let written = toml::to_string(&config).expect("serialize");
        let reread: SignalConfig = toml::from_str(&written).expect("reparse");
        assert_eq!(reread, config);
    }

    #[test]
    fn config_explicit_and_list_forms() {
        let text = r#"
            frequencies = { kind = "list", hz = [1.0, 2.5] }
            amplitudes = { kind = "explicit", sine = [[0.1, 0.2]], cosine = [[0.0, -0.3]] }
            offset = [2.0]
        "#;
        let config: SignalConfig = toml::from_str(text).expect("parse");
        let s = config.build().expect("build");
        assert_eq!(s.dims(), 1);
        let mut v = [0.0];
        s.eval_value(0.0, &mut v).expect("eval");
        assert!((v[0] - (2.0 + 0.0 - 0.3)).abs() < 1e-15);
        let bad_row = r#"
            frequencies = { kind = "list", hz = [1.0, 2.5] }
            amplitudes = { kind = "explicit", sine = [[0.1]], cosine = [[0.0, -0.3]] }
        "#;
        let config: SignalConfig = toml::from_str(bad_row).expect("parse");
        assert!(matches!(
            config.build(),
            Err(SimError::DimensionMismatch { .. })
        ));
    }

    #[test]
    fn config_rejects_unknown_fields() {
        let top = r#"
            frequencies = { kind = "list", hz = [1.0] }
            amplitudes = { kind = "seeded", dims = 1, base = 0.4, seed = 1 }
            sclae = [1.0]
        "#;
        assert!(toml::from_str::<SignalConfig>(top).is_err());
        let inner = r#"
            frequencies = { kind = "list", hz = [1.0], n = 3 }
            amplitudes = { kind = "seeded", dims = 1, base = 0.4, seed = 1 }
        "#;
        assert!(toml::from_str::<SignalConfig>(inner).is_err());
        let inner_amp = r#"
            frequencies = { kind = "list", hz = [1.0] }
            amplitudes = { kind = "seeded", dims = 1, base = 0.4, seed = 1, extra = 2 }
        "#;
        assert!(toml::from_str::<SignalConfig>(inner_amp).is_err());
    }

    #[test]
    fn matlab_stream_config_uses_the_documented_stream() {
        let config = SignalConfig {
            frequencies: FrequencyConfig::List { hz: vec![1.0] },
            amplitudes: AmplitudeConfig::MatlabStream {
                dims: 1,
                base: 1.0,
                skip: 2,
            },
            scale: None,
            offset: None,
        };
        let s = config.build().expect("build");
        // Draws 3 and 4 of MATLAB's default stream: 0.1270, 0.9134.
        assert!((s.sine_amplitudes()[(0, 0)] - (0.1270 - 0.5)).abs() < 5e-5);
        assert!((s.cosine_amplitudes()[(0, 0)] - (0.9134 - 0.5)).abs() < 5e-5);
    }

    #[test]
    fn with_seed_changes_only_seeded_amplitudes() {
        let seeded = |seed| SignalConfig {
            frequencies: FrequencyConfig::Linspace {
                lo_hz: 3.0,
                hi_hz: 6.0,
                n: 7,
            },
            amplitudes: AmplitudeConfig::Seeded {
                dims: 2,
                base: 0.2,
                seed,
            },
            scale: None,
            offset: None,
        };
        assert_eq!(seeded(1).with_seed(9), seeded(9));
        let explicit = SignalConfig {
            frequencies: FrequencyConfig::List { hz: vec![1.0] },
            amplitudes: AmplitudeConfig::Explicit {
                sine: vec![vec![1.0]],
                cosine: vec![vec![0.0]],
            },
            scale: None,
            offset: None,
        };
        assert_eq!(explicit.clone().with_seed(5), explicit);
    }
}
