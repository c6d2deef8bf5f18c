//! Figures of merit over sampled signals: RMS, max |·| and mean on
//! a time window, total-variation rate, share of variance above a cutoff, zero-phase FFT
//! high-/band-pass filters, band-limited RMS and single-sided FFT amplitudes.
//!
//! # Signals and windows
//! A [`SampledSignal`] is a slice of values with either a uniform time axis (start time and
//! sample rate) or an explicit, strictly increasing time vector. [`SampledSignal::window`]
//! selects the samples with `t0 <= t <= t1` (closed), [`SampledSignal::window_half_open`]
//! those with `t0 <= t < t1`. Sample times are compared with a tolerance of 10⁻⁶ sample
//! period on a uniform axis and 10⁻⁹ s on a time vector, so that round-off in `k·h` does
//! not drop a sample that lies on a window edge.
//!
//! # Spectral method
//! Every spectral metric uses the discrete Fourier transform `X_k` of the whole window of
//! `N` samples (no zero padding, no taper: the window is treated as one period). Bin `k`
//! has frequency `f_k = min(k, N − k) · f_s / N`.
//! * **Filters** ([`high_pass`], [`band_pass`]) are ideal and zero-phase: bins outside
//!   the band are set to zero, the others kept unchanged, and the inverse transform's real
//!   part is returned. High-pass keeps the bins with `f_k > cutoff` (so the mean, bin 0,
//!   is always removed); band-pass keeps `lo <= f_k <= hi`. A bin within 10⁻⁹ bin of an
//!   edge counts as on the edge.
//! * **Variance share above a cutoff** ([`variance_share_above`]) is, by Parseval,
//!   `Σ_{f_k > cutoff} |X_k|² / Σ_{k ≠ 0} |X_k|²`, i.e. the variance of the high-passed
//!   signal over the variance of the signal (0 for a constant signal).
//! * **Amplitudes** ([`amplitudes_at`]) are single-sided: `2 |X_k| / N`, or `|X_k| / N` at
//!   DC and at the Nyquist bin, so a sinusoid `a sin(2π f t + φ)` on a bin reads `a`. A
//!   requested frequency uses its exact bin when `f N / f_s` is within 10⁻⁶ of an integer
//!   (e.g. a 100 s half-open window at 500 Hz puts 3, 3.5, …, 6 Hz on bins), otherwise the
//!   nearest bin; [`SpectralLine::exact`] tells which.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

use crate::error::{SimError, SimResult};

/// Tolerance (in samples) when mapping times to indices on a uniform axis.
const UNIFORM_INDEX_TOLERANCE: f64 = 1e-6;
/// Tolerance (s) when comparing times of an explicit time vector with window edges.
const TIME_VECTOR_TOLERANCE_S: f64 = 1e-9;
/// Relative tolerance on sample intervals for a time vector to count as uniform.
const UNIFORM_SPACING_TOLERANCE: f64 = 1e-6;
/// Tolerance (in bins) for band edges and exact-bin detection.
const BIN_EDGE_TOLERANCE: f64 = 1e-9;
const EXACT_BIN_TOLERANCE: f64 = 1e-6;

/// Time axis of a [`SampledSignal`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeAxis<'a> {
    /// Sample `k` is at `start + k / sample_rate_hz`.
    Uniform {
        /// Time of sample 0 (s).
        start: f64,
        /// Sample rate (Hz).
        sample_rate_hz: f64,
    },
    /// Sample `k` is at `times[k]` (strictly increasing).
    Samples(&'a [f64]),
}

/// A sampled scalar signal: values with their time axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledSignal<'a> {
    values: &'a [f64],
    axis: TimeAxis<'a>,
}

fn empty_error(context: &'static str, needed: usize, found: usize) -> SimError {
    SimError::WindowTooShort {
        context,
        start: f64::NAN,
        end: f64::NAN,
        found,
        needed,
        signal_start: f64::NAN,
        signal_end: f64::NAN,
    }
}

fn check_rate(context: &'static str, sample_rate_hz: f64) -> SimResult<()> {
    if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            context,
            name: "sample rate (Hz)",
            value: sample_rate_hz.to_string(),
            allowed: "finite and > 0",
        })
    }
}

impl<'a> SampledSignal<'a> {
    /// Signal whose sample `k` is at `start + k / sample_rate_hz` (s).
    ///
    /// Errors: `sample_rate_hz` not finite and positive, or `start` not finite.
    pub fn uniform(values: &'a [f64], start: f64, sample_rate_hz: f64) -> SimResult<Self> {
        check_rate("SampledSignal::uniform", sample_rate_hz)?;
        if !start.is_finite() {
            return Err(SimError::InvalidParameter {
                context: "SampledSignal::uniform",
                name: "start time (s)",
                value: start.to_string(),
                allowed: "finite",
            });
        }
        Ok(Self {
            values,
            axis: TimeAxis::Uniform {
                start,
                sample_rate_hz,
            },
        })
    }

    /// Signal whose sample `k` is at `times[k]` (s).
    ///
    /// Errors: lengths differ, or `times` is not finite and strictly increasing.
    pub fn with_times(values: &'a [f64], times: &'a [f64]) -> SimResult<Self> {
        if times.len() != values.len() {
            return Err(SimError::DimensionMismatch {
                context: "SampledSignal::with_times",
                what: "time vector",
                expected: values.len(),
                actual: times.len(),
            });
        }
        if let Some(index) = times.iter().position(|t| !t.is_finite()) {
            return Err(SimError::BadTimeVector {
                context: "SampledSignal::with_times",
                problem: "is not finite",
                index,
                allowed: "times must be finite",
            });
        }
        if let Some(index) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(SimError::BadTimeVector {
                context: "SampledSignal::with_times",
                problem: "is not strictly increasing",
                index: index + 1,
                allowed: "each time must be larger than the previous one",
            });
        }
        Ok(Self {
            values,
            axis: TimeAxis::Samples(times),
        })
    }

    /// The sample values.
    pub fn values(&self) -> &'a [f64] {
        self.values
    }

    /// The time axis.
    pub fn axis(&self) -> TimeAxis<'a> {
        self.axis
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// True if there is no sample.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Time of sample `k` (s); for `k` past the end on a time vector, NaN.
    pub fn time(&self, k: usize) -> f64 {
        match self.axis {
            TimeAxis::Uniform {
                start,
                sample_rate_hz,
            } => start + k as f64 / sample_rate_hz,
            TimeAxis::Samples(times) => times.get(k).copied().unwrap_or(f64::NAN),
        }
    }

    /// Time span `t_last − t_first` (s); 0 for fewer than two samples.
    pub fn duration(&self) -> f64 {
        if self.len() < 2 {
            0.0
        } else {
            self.time(self.len() - 1) - self.time(0)
        }
    }

    fn first_last(&self) -> (f64, f64) {
        if self.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            (self.time(0), self.time(self.len() - 1))
        }
    }

    fn sub(&self, range: std::ops::Range<usize>) -> Self {
        let axis = match self.axis {
            TimeAxis::Uniform {
                start,
                sample_rate_hz,
            } => TimeAxis::Uniform {
                start: start + range.start as f64 / sample_rate_hz,
                sample_rate_hz,
            },
            TimeAxis::Samples(times) => TimeAxis::Samples(&times[range.clone()]),
        };
        Self {
            values: &self.values[range],
            axis,
        }
    }

    /// Index range of the samples with `start <= t` and `t <= end` (closed) or `t < end`
    /// (half-open), with the module's tolerances.
    fn window_range(&self, start: f64, end: f64, closed: bool) -> std::ops::Range<usize> {
        let n = self.len();
        match self.axis {
            TimeAxis::Uniform {
                start: t0,
                sample_rate_hz,
            } => {
                let first = ((start - t0) * sample_rate_hz - UNIFORM_INDEX_TOLERANCE).ceil();
                let last_position = (end - t0) * sample_rate_hz;
                // Exclusive upper index.
                let stop = if closed {
                    (last_position + UNIFORM_INDEX_TOLERANCE).floor() + 1.0
                } else {
                    (last_position - UNIFORM_INDEX_TOLERANCE).ceil()
                };
                let clamp = |x: f64| {
                    if x.is_nan() || x <= 0.0 {
                        0
                    } else if x >= n as f64 {
                        n
                    } else {
                        x as usize
                    }
                };
                let (first, stop) = (clamp(first), clamp(stop));
                first..stop.max(first)
            }
            TimeAxis::Samples(times) => {
                let first = times.partition_point(|&t| t < start - TIME_VECTOR_TOLERANCE_S);
                let stop = if closed {
                    times.partition_point(|&t| t <= end + TIME_VECTOR_TOLERANCE_S)
                } else {
                    times.partition_point(|&t| t < end - TIME_VECTOR_TOLERANCE_S)
                };
                first..stop.max(first)
            }
        }
    }

    fn checked_window(
        &self,
        context: &'static str,
        start: f64,
        end: f64,
        closed: bool,
    ) -> SimResult<Self> {
        if !(start.is_finite() && end.is_finite() && start <= end) {
            return Err(SimError::InvalidParameter {
                context,
                name: "window [start, end]",
                value: format!("[{start}, {end}]"),
                allowed: "finite times with start <= end",
            });
        }
        let range = self.window_range(start, end, closed);
        if range.is_empty() {
            let (signal_start, signal_end) = self.first_last();
            return Err(SimError::WindowTooShort {
                context,
                start,
                end,
                found: 0,
                needed: 1,
                signal_start,
                signal_end,
            });
        }
        Ok(self.sub(range))
    }

    /// The samples with `start <= t <= end` (closed window).
    ///
    /// Errors: bad window (not finite, start > end) or no sample inside.
    pub fn window(&self, start: f64, end: f64) -> SimResult<Self> {
        self.checked_window("SampledSignal::window", start, end, true)
    }

    /// The samples with `start <= t < end` (half-open window: `T · f_s` samples for a
    /// window of length `T` on a uniform axis, as exact-bin FFT amplitudes need).
    ///
    /// Errors: bad window (not finite, start > end) or no sample inside.
    pub fn window_half_open(&self, start: f64, end: f64) -> SimResult<Self> {
        self.checked_window("SampledSignal::window_half_open", start, end, false)
    }

    /// Sample rate (Hz): given on a uniform axis; on a time vector `(N − 1)/duration`
    /// after checking that every interval is within a relative 10⁻⁶ of the mean one.
    ///
    /// Errors: fewer than two samples on a time vector, or non-uniform spacing.
    pub fn sample_rate_hz(&self) -> SimResult<f64> {
        match self.axis {
            TimeAxis::Uniform { sample_rate_hz, .. } => Ok(sample_rate_hz),
            TimeAxis::Samples(times) => {
                if times.len() < 2 {
                    return Err(empty_error("SampledSignal::sample_rate_hz", 2, times.len()));
                }
                let mean_interval = self.duration() / (times.len() - 1) as f64;
                if let Some(index) = times.windows(2).position(|w| {
                    ((w[1] - w[0]) - mean_interval).abs()
                        > UNIFORM_SPACING_TOLERANCE * mean_interval
                }) {
                    return Err(SimError::BadTimeVector {
                        context: "SampledSignal::sample_rate_hz",
                        problem: "is not uniformly spaced",
                        index: index + 1,
                        allowed: "spectral metrics need uniform sampling \
                                  (intervals equal within a relative 1e-6)",
                    });
                }
                Ok(1.0 / mean_interval)
            }
        }
    }

    /// Mean of the values. Errors: no sample.
    pub fn mean(&self) -> SimResult<f64> {
        mean(self.values)
    }

    /// Root mean square of the values. Errors: no sample.
    pub fn rms(&self) -> SimResult<f64> {
        rms(self.values)
    }

    /// Largest absolute value (NaN if any value is NaN). Errors: no sample.
    pub fn max_abs(&self) -> SimResult<f64> {
        max_abs(self.values)
    }

    /// Total-variation rate `Σ_k |x_{k+1} − x_k| / (t_last − t_first)` (units of x per s).
    ///
    /// Errors: fewer than two samples.
    pub fn total_variation_rate(&self) -> SimResult<f64> {
        if self.len() < 2 {
            return Err(empty_error(
                "SampledSignal::total_variation_rate",
                2,
                self.len(),
            ));
        }
        Ok(total_variation(self.values) / self.duration())
    }

    /// [`high_pass`] of the values at this signal's sample rate.
    pub fn high_pass(&self, cutoff_hz: f64) -> SimResult<Vec<f64>> {
        high_pass(self.values, self.sample_rate_hz()?, cutoff_hz)
    }

    /// [`band_pass`] of the values at this signal's sample rate.
    pub fn band_pass(&self, low_hz: f64, high_hz: f64) -> SimResult<Vec<f64>> {
        band_pass(self.values, self.sample_rate_hz()?, low_hz, high_hz)
    }

    /// Total-variation rate of the part above `cutoff_hz` (the chattering measure of
    /// docs/experiments.md#fig4-metrics, with a 20 Hz cutoff): [`high_pass`], then
    /// [`total_variation_rate`](Self::total_variation_rate) over this signal's span.
    pub fn high_passed_total_variation_rate(&self, cutoff_hz: f64) -> SimResult<f64> {
        if self.len() < 2 {
            return Err(empty_error(
                "SampledSignal::high_passed_total_variation_rate",
                2,
                self.len(),
            ));
        }
        let filtered = self.high_pass(cutoff_hz)?;
        Ok(total_variation(&filtered) / self.duration())
    }

    /// RMS of the band-passed values (e.g. the 2-7 Hz tremor band).
    pub fn band_rms(&self, low_hz: f64, high_hz: f64) -> SimResult<f64> {
        rms(&self.band_pass(low_hz, high_hz)?)
    }

    /// [`variance_share_above`] at this signal's sample rate.
    pub fn variance_share_above(&self, cutoff_hz: f64) -> SimResult<f64> {
        variance_share_above(self.values, self.sample_rate_hz()?, cutoff_hz)
    }

    /// [`amplitudes_at`] at this signal's sample rate.
    pub fn amplitudes_at(&self, frequencies_hz: &[f64]) -> SimResult<Vec<SpectralLine>> {
        amplitudes_at(self.values, self.sample_rate_hz()?, frequencies_hz)
    }
}

/// Mean of `values`. Errors: empty slice.
pub fn mean(values: &[f64]) -> SimResult<f64> {
    if values.is_empty() {
        return Err(empty_error("metrics::mean", 1, 0));
    }
    Ok(values.iter().sum::<f64>() / values.len() as f64)
}

/// Root mean square `sqrt(Σ x² / N)`. Errors: empty slice.
pub fn rms(values: &[f64]) -> SimResult<f64> {
    if values.is_empty() {
        return Err(empty_error("metrics::rms", 1, 0));
    }
    Ok((values.iter().map(|x| x * x).sum::<f64>() / values.len() as f64).sqrt())
}

/// Largest `|x|` (NaN if any value is NaN). Errors: empty slice.
pub fn max_abs(values: &[f64]) -> SimResult<f64> {
    if values.is_empty() {
        return Err(empty_error("metrics::max_abs", 1, 0));
    }
    let mut largest: f64 = 0.0;
    for x in values {
        if x.is_nan() {
            return Ok(f64::NAN);
        }
        largest = largest.max(x.abs());
    }
    Ok(largest)
}

/// Total variation `Σ_k |x_{k+1} − x_k|` (0 for fewer than two samples).
pub fn total_variation(values: &[f64]) -> f64 {
    values.windows(2).map(|w| (w[1] - w[0]).abs()).sum()
}

fn check_frequency(context: &'static str, name: &'static str, value: f64) -> SimResult<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            context,
            name,
            value: value.to_string(),
            allowed: "finite and >= 0 Hz",
        })
    }
}

/// Forward DFT of real values.
fn spectrum(values: &[f64]) -> Vec<Complex<f64>> {
    let mut buffer: Vec<Complex<f64>> = values.iter().map(|&x| Complex::new(x, 0.0)).collect();
    if !buffer.is_empty() {
        FftPlanner::new()
            .plan_fft_forward(buffer.len())
            .process(&mut buffer);
    }
    buffer
}

/// |k| of bin k in bins (distance to DC, wrapping negative frequencies).
fn bin_magnitude(k: usize, n: usize) -> f64 {
    k.min(n - k) as f64
}

/// Keep the bins `keep(|k| in bins)`, zero the others, and return the real inverse DFT.
fn masked_inverse(values: &[f64], keep: impl Fn(f64) -> bool) -> Vec<f64> {
    let n = values.len();
    let mut buffer = spectrum(values);
    for (k, bin) in buffer.iter_mut().enumerate() {
        if !keep(bin_magnitude(k, n)) {
            *bin = Complex::new(0.0, 0.0);
        }
    }
    FftPlanner::new().plan_fft_inverse(n).process(&mut buffer);
    let scale = 1.0 / n as f64;
    buffer.iter().map(|c| c.re * scale).collect()
}

/// Zero-phase ideal high-pass: keeps the DFT bins with frequency `> cutoff_hz` (module
/// doc). Returns as many samples as given.
///
/// Errors: empty input, bad sample rate, or cutoff not finite and >= 0.
pub fn high_pass(values: &[f64], sample_rate_hz: f64, cutoff_hz: f64) -> SimResult<Vec<f64>> {
    check_rate("metrics::high_pass", sample_rate_hz)?;
    check_frequency("metrics::high_pass", "cutoff (Hz)", cutoff_hz)?;
    if values.is_empty() {
        return Err(empty_error("metrics::high_pass", 1, 0));
    }
    let cutoff_bin = cutoff_hz * values.len() as f64 / sample_rate_hz;
    Ok(masked_inverse(values, |k| {
        k > cutoff_bin + BIN_EDGE_TOLERANCE
    }))
}

/// Zero-phase ideal band-pass: keeps the DFT bins with `low_hz <= f <= high_hz` (module
/// doc). Returns as many samples as given.
///
/// Errors: empty input, bad sample rate, or edges not finite, negative or `low > high`.
pub fn band_pass(
    values: &[f64],
    sample_rate_hz: f64,
    low_hz: f64,
    high_hz: f64,
) -> SimResult<Vec<f64>> {
    check_rate("metrics::band_pass", sample_rate_hz)?;
    check_frequency("metrics::band_pass", "low edge (Hz)", low_hz)?;
    check_frequency("metrics::band_pass", "high edge (Hz)", high_hz)?;
    if low_hz > high_hz {
        return Err(SimError::InvalidParameter {
            context: "metrics::band_pass",
            name: "band [low, high] (Hz)",
            value: format!("[{low_hz}, {high_hz}]"),
            allowed: "low <= high",
        });
    }
    if values.is_empty() {
        return Err(empty_error("metrics::band_pass", 1, 0));
    }
    let bins_per_hz = values.len() as f64 / sample_rate_hz;
    let (low_bin, high_bin) = (low_hz * bins_per_hz, high_hz * bins_per_hz);
    Ok(masked_inverse(values, |k| {
        k >= low_bin - BIN_EDGE_TOLERANCE && k <= high_bin + BIN_EDGE_TOLERANCE
    }))
}

/// Share of the variance in the DFT bins above `cutoff_hz`:
/// `Σ_{f_k > cutoff} |X_k|² / Σ_{k ≠ 0} |X_k|²` (0 for a constant signal).
///
/// Errors: empty input, bad sample rate, or cutoff not finite and >= 0.
pub fn variance_share_above(values: &[f64], sample_rate_hz: f64, cutoff_hz: f64) -> SimResult<f64> {
    check_rate("metrics::variance_share_above", sample_rate_hz)?;
    check_frequency("metrics::variance_share_above", "cutoff (Hz)", cutoff_hz)?;
    if values.is_empty() {
        return Err(empty_error("metrics::variance_share_above", 1, 0));
    }
    let n = values.len();
    let cutoff_bin = cutoff_hz * n as f64 / sample_rate_hz;
    let buffer = spectrum(values);
    let mut above = 0.0;
    let mut total = 0.0;
    for (k, bin) in buffer.iter().enumerate().skip(1) {
        let power = bin.norm_sqr();
        total += power;
        if bin_magnitude(k, n) > cutoff_bin + BIN_EDGE_TOLERANCE {
            above += power;
        }
    }
    Ok(if total > 0.0 { above / total } else { 0.0 })
}

/// Single-sided amplitude of one DFT bin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralLine {
    /// The frequency asked for (Hz).
    pub requested_hz: f64,
    /// The bin used (0-based DFT index).
    pub bin: usize,
    /// The bin's frequency `bin · f_s / N` (Hz).
    pub bin_hz: f64,
    /// True if the requested frequency lies on the bin (within 10⁻⁶ bin).
    pub exact: bool,
    /// Single-sided amplitude (`2|X_k|/N`, or `|X_k|/N` at DC and Nyquist).
    pub amplitude: f64,
}

fn single_sided(bin: usize, n: usize, x: Complex<f64>) -> f64 {
    let factor = if bin == 0 || 2 * bin == n { 1.0 } else { 2.0 };
    factor * x.norm() / n as f64
}

/// Single-sided FFT amplitudes at the given frequencies (exact bin when the window fits,
/// else the nearest bin; module doc).
///
/// Errors: empty input, bad sample rate, or a frequency negative, not finite or above
/// the Nyquist frequency `f_s/2`.
pub fn amplitudes_at(
    values: &[f64],
    sample_rate_hz: f64,
    frequencies_hz: &[f64],
) -> SimResult<Vec<SpectralLine>> {
    check_rate("metrics::amplitudes_at", sample_rate_hz)?;
    if values.is_empty() {
        return Err(empty_error("metrics::amplitudes_at", 1, 0));
    }
    for &f in frequencies_hz {
        check_frequency("metrics::amplitudes_at", "frequency (Hz)", f)?;
        if f > 0.5 * sample_rate_hz {
            return Err(SimError::InvalidParameter {
                context: "metrics::amplitudes_at",
                name: "frequency (Hz)",
                value: f.to_string(),
                allowed: "at most the Nyquist frequency (half the sample rate)",
            });
        }
    }
    let n = values.len();
    let buffer = spectrum(values);
    let bins_per_hz = n as f64 / sample_rate_hz;
    Ok(frequencies_hz
        .iter()
        .map(|&f| {
            let position = f * bins_per_hz;
            let bin = (position.round() as usize).min(n / 2);
            SpectralLine {
                requested_hz: f,
                bin,
                bin_hz: bin as f64 / bins_per_hz,
                exact: (position - bin as f64).abs() <= EXACT_BIN_TOLERANCE,
                amplitude: single_sided(bin, n, buffer[bin]),
            }
        })
        .collect())
}

/// Single-sided amplitude spectrum: bin frequencies `k f_s / N` and amplitudes for
/// `k = 0 ..= N/2`.
///
/// Errors: empty input or bad sample rate.
pub fn amplitude_spectrum(values: &[f64], sample_rate_hz: f64) -> SimResult<(Vec<f64>, Vec<f64>)> {
    check_rate("metrics::amplitude_spectrum", sample_rate_hz)?;
    if values.is_empty() {
        return Err(empty_error("metrics::amplitude_spectrum", 1, 0));
    }
    let n = values.len();
    let buffer = spectrum(values);
    let bins = n / 2 + 1;
    let frequencies = (0..bins)
        .map(|k| k as f64 * sample_rate_hz / n as f64)
        .collect();
    let amplitudes = (0..bins).map(|k| single_sided(k, n, buffer[k])).collect();
    Ok((frequencies, amplitudes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn sampled(n: usize, fs: f64, f: impl Fn(f64) -> f64) -> Vec<f64> {
        (0..n).map(|k| f(k as f64 / fs)).collect()
    }

    #[test]
    fn rms_of_a_sinusoid_over_whole_periods_is_amplitude_over_sqrt2() {
        let a = 1.7;
        let values = sampled(1000, 500.0, |t| a * (2.0 * PI * 3.0 * t + 0.4).sin());
        let expected = a / 2f64.sqrt();
        assert!((rms(&values).expect("rms") - expected).abs() < 1e-12);
        assert!(mean(&values).expect("mean").abs() < 1e-13);
        let peak = max_abs(&values).expect("max");
        assert!(peak <= a && peak > a * (1.0 - 1e-3));
    }

    #[test]
    fn max_abs_propagates_nan_and_empty_inputs_error() {
        assert!(max_abs(&[1.0, f64::NAN, 3.0]).expect("max").is_nan());
        assert_eq!(max_abs(&[-4.0, 3.0]).expect("max"), 4.0);
        assert!(matches!(rms(&[]), Err(SimError::WindowTooShort { .. })));
        assert!(mean(&[]).is_err());
        assert!(max_abs(&[]).is_err());
    }

    #[test]
    fn total_variation_rate_of_a_sampled_sinusoid() {
        // Peaks fall on samples (fs = 1000 Hz, f = 1 Hz), so TV over one period is 4a.
        let a = 2.0;
        let values = sampled(1001, 1000.0, |t| a * (2.0 * PI * t).sin());
        let signal = SampledSignal::uniform(&values, 0.0, 1000.0).expect("signal");
        let rate = signal.total_variation_rate().expect("tv");
        assert!((rate - 4.0 * a).abs() < 1e-9, "{rate}");
        let one = SampledSignal::uniform(&values[..1], 0.0, 1000.0).expect("signal");
        assert!(one.total_variation_rate().is_err());
    }

    #[test]
    fn windows_select_the_right_samples() {
        let fs = 500.0;
        let values: Vec<f64> = (0..5001).map(|k| k as f64).collect();
        let signal = SampledSignal::uniform(&values, 0.0, fs).expect("signal");
        let closed = signal.window(2.0, 4.0).expect("window");
        assert_eq!(closed.len(), 1001);
        assert_eq!(closed.values()[0], 1000.0);
        assert_eq!(closed.time(0), 2.0);
        let half = signal.window_half_open(2.0, 4.0).expect("window");
        assert_eq!(half.len(), 1000);
        // Same windows on an explicit time vector built as k·h (with round-off).
        let times: Vec<f64> = (0..5001).map(|k| k as f64 * 0.002).collect();
        let with_times = SampledSignal::with_times(&values, &times).expect("signal");
        assert_eq!(with_times.window(2.0, 4.0).expect("w").len(), 1001);
        assert_eq!(
            with_times.window_half_open(2.0, 4.0).expect("w").len(),
            1000
        );
        assert!((with_times.sample_rate_hz().expect("rate") - fs).abs() < 1e-9);
        // Windows partly outside are clipped; wholly outside is an error.
        assert_eq!(signal.window(9.0, 20.0).expect("w").len(), 501);
        assert!(matches!(
            signal.window(11.0, 12.0),
            Err(SimError::WindowTooShort { found: 0, .. })
        ));
        assert!(signal.window(3.0, 2.0).is_err());
        assert!(signal.window(f64::NAN, 2.0).is_err());
    }

    #[test]
    fn window_metrics_only_see_the_window() {
        // Zero before 1 s, then a 2 Hz sinusoid of amplitude 0.5.
        let fs = 200.0;
        let values = sampled(601, fs, |t| {
            if t < 1.0 {
                0.0
            } else {
                0.5 * (2.0 * PI * 2.0 * t).sin()
            }
        });
        let signal = SampledSignal::uniform(&values, 0.0, fs).expect("signal");
        let quiet = signal.window(0.0, 0.99).expect("w");
        assert_eq!(quiet.rms().expect("rms"), 0.0);
        let loud = signal.window_half_open(1.0, 3.0).expect("w");
        assert!((loud.rms().expect("rms") - 0.5 / 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bad_time_vectors_are_rejected() {
        let values = [1.0, 2.0, 3.0];
        assert!(matches!(
            SampledSignal::with_times(&values, &[0.0, 0.0, 1.0]),
            Err(SimError::BadTimeVector { index: 1, .. })
        ));
        assert!(SampledSignal::with_times(&values, &[0.0, 1.0]).is_err());
        let uneven = SampledSignal::with_times(&values, &[0.0, 1.0, 3.0]).expect("signal");
        assert!(matches!(
            uneven.sample_rate_hz(),
            Err(SimError::BadTimeVector { .. })
        ));
        assert!(uneven.high_pass(0.1).is_err());
        assert!(SampledSignal::uniform(&values, 0.0, 0.0).is_err());
    }

    /// 3 Hz (amplitude 1) + 40 Hz (amplitude 0.2) + offset 5, 100 s at 500 Hz, half-open.
    fn two_tone() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let fs = 500.0;
        let n = 50_000;
        let low = sampled(n, fs, |t| (2.0 * PI * 3.0 * t).sin());
        let high = sampled(n, fs, |t| 0.2 * (2.0 * PI * 40.0 * t + 1.0).sin());
        let total = low.iter().zip(&high).map(|(a, b)| 5.0 + a + b).collect();
        (total, low, high)
    }

    #[test]
    fn high_and_band_pass_separate_two_tones() {
        let (total, low, high) = two_tone();
        let fs = 500.0;
        let hp = high_pass(&total, fs, 20.0).expect("hp");
        let bp = band_pass(&total, fs, 2.0, 7.0).expect("bp");
        assert_eq!(hp.len(), total.len());
        for k in 0..total.len() {
            assert!((hp[k] - high[k]).abs() < 1e-10, "hp sample {k}");
            assert!((bp[k] - low[k]).abs() < 1e-10, "bp sample {k}");
        }
        let signal = SampledSignal::uniform(&total, 0.0, fs).expect("signal");
        assert!((signal.band_rms(2.0, 7.0).expect("band rms") - 0.5f64.sqrt()).abs() < 1e-10);
        // Variance share above 20 Hz: 0.2²/2 over (1 + 0.2²)/2.
        let share = signal.variance_share_above(20.0).expect("share");
        assert!((share - 0.04 / 1.04).abs() < 1e-12, "{share}");
        // TV rate of the high-passed part equals that of the 40 Hz tone itself.
        let hp_tv = signal.high_passed_total_variation_rate(20.0).expect("tv");
        let tone = SampledSignal::uniform(&high, 0.0, fs).expect("tone");
        let tone_tv = tone.total_variation_rate().expect("tv");
        assert!((hp_tv / tone_tv - 1.0).abs() < 1e-9, "{hp_tv} vs {tone_tv}");
        // A sampled 40 Hz tone at 500 Hz has TV rate close to 4 a f = 32.
        assert!((tone_tv - 32.0).abs() < 1.0);
    }

    #[test]
    fn filters_are_zero_phase_and_remove_the_mean() {
        let fs = 250.0;
        let values = sampled(2500, fs, |t| 1.0 + (2.0 * PI * 30.0 * t).cos());
        let hp = high_pass(&values, fs, 20.0).expect("hp");
        // Zero phase: the peak of the cosine stays at t = 0.
        assert!((hp[0] - 1.0).abs() < 1e-12);
        assert!(mean(&hp).expect("mean").abs() < 1e-12);
        // A band that holds only the mean keeps it.
        let dc = band_pass(&values, fs, 0.0, 1.0).expect("bp");
        assert!(dc.iter().all(|x| (x - 1.0).abs() < 1e-12));
    }

    #[test]
    fn exact_bin_amplitudes_of_tremor_frequencies() {
        // docs/experiments.md#signal-catalogue tremor frequencies 3, 3.5, …, 6 Hz on a 100 s window at 500 Hz.
        let fs = 500.0;
        let freqs: Vec<f64> = (0..7).map(|k| 3.0 + 0.5 * k as f64).collect();
        let amps: Vec<f64> = (0..7).map(|k| 0.01 * (k + 1) as f64).collect();
        let values = sampled(50_000, fs, |t| {
            freqs
                .iter()
                .zip(&amps)
                .enumerate()
                .map(|(k, (f, a))| a * (2.0 * PI * f * t + k as f64).sin())
                .sum::<f64>()
                + 0.3
        });
        let lines = amplitudes_at(&values, fs, &freqs).expect("lines");
        for (line, a) in lines.iter().zip(&amps) {
            assert!(line.exact);
            assert_eq!(line.bin_hz, line.requested_hz);
            assert!((line.amplitude - a).abs() < 1e-12, "{line:?}");
        }
        let dc = amplitudes_at(&values, fs, &[0.0]).expect("dc");
        assert!((dc[0].amplitude - 0.3).abs() < 1e-12);
    }

    #[test]
    fn nearest_bin_when_the_window_does_not_fit() {
        // 50 001 samples (closed [0, 100] s window): 3 Hz sits at bin 300.006.
        let fs = 500.0;
        let values = sampled(50_001, fs, |t| (2.0 * PI * 3.0 * t).sin());
        let line = amplitudes_at(&values, fs, &[3.0]).expect("line")[0];
        assert!(!line.exact);
        assert_eq!(line.bin, 300);
        assert!((line.bin_hz - 300.0 * fs / 50_001.0).abs() < 1e-12);
        // Off-bin by 0.006 bin: the leakage loss is sinc(0.006) ≈ 1 - 6e-5.
        assert!((line.amplitude - 1.0).abs() < 1e-3, "{line:?}");
    }

    #[test]
    fn nyquist_and_odd_lengths() {
        let fs = 100.0;
        // Alternating ±1 is the Nyquist tone cos(π k), amplitude 1.
        let alternating: Vec<f64> = (0..64)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let line = amplitudes_at(&alternating, fs, &[50.0]).expect("nyq")[0];
        assert_eq!(line.bin, 32);
        assert!((line.amplitude - 1.0).abs() < 1e-12);
        assert!(amplitudes_at(&alternating, fs, &[50.1]).is_err());
        // Odd N: a 10 Hz tone over 101 samples at 101 Hz is on bin 10.
        let odd = sampled(101, 101.0, |t| 0.7 * (2.0 * PI * 10.0 * t).cos());
        let line = amplitudes_at(&odd, 101.0, &[10.0]).expect("odd")[0];
        assert!(line.exact);
        assert!((line.amplitude - 0.7).abs() < 1e-12);
        let (f, a) = amplitude_spectrum(&odd, 101.0).expect("spectrum");
        assert_eq!(f.len(), 51);
        assert_eq!(a.len(), 51);
        let peak = a.iter().enumerate().fold(
            (0, 0.0),
            |best, (k, &x)| if x > best.1 { (k, x) } else { best },
        );
        assert_eq!(peak.0, 10);
        assert!((f[10] - 10.0).abs() < 1e-12);
    }

    #[test]
    fn spectral_argument_errors() {
        let values = [1.0, 2.0, 3.0, 4.0];
        assert!(high_pass(&values, 10.0, -1.0).is_err());
        assert!(high_pass(&values, f64::NAN, 1.0).is_err());
        assert!(band_pass(&values, 10.0, 3.0, 2.0).is_err());
        assert!(high_pass(&[], 10.0, 1.0).is_err());
        assert!(variance_share_above(&[], 10.0, 1.0).is_err());
        assert_eq!(
            variance_share_above(&[2.0; 8], 10.0, 1.0).expect("share"),
            0.0
        );
    }
}
