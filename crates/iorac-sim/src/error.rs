//! Crate error type: every fallible operation of the simulator returns [`SimError`].
//!
//! Messages say what was wrong, where (the operation, given as `context`), and what is
//! allowed, so that a user reading a scenario error can fix the input without the source.

use std::path::PathBuf;

/// Errors of the simulator crate (signals, integration, metrics, recorder, plots).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A vector, slice or matrix has the wrong length or shape.
    #[error("{context}: {what} has length {actual}, expected {expected}")]
    DimensionMismatch {
        /// The operation that detected the mismatch (e.g. `"MultiSine::eval"`).
        context: &'static str,
        /// Which argument or field has the wrong length (e.g. `"value output"`).
        what: &'static str,
        /// The length that is required.
        expected: usize,
        /// The length that was given.
        actual: usize,
    },

    /// A numeric parameter is out of its allowed range (or not finite).
    #[error("{context}: invalid {name} = {value}; allowed: {allowed}")]
    InvalidParameter {
        /// The operation that rejected the parameter.
        context: &'static str,
        /// The parameter's name.
        name: &'static str,
        /// The value given, as text (so that NaN and lists print faithfully).
        value: String,
        /// What is allowed, in words (e.g. `"finite and > 0"`).
        allowed: &'static str,
    },

    /// A time window selects fewer samples than the operation needs.
    #[error(
        "{context}: time window [{start}, {end}] s holds {found} samples, at least {needed} \
         needed (signal spans [{signal_start}, {signal_end}] s)"
    )]
    WindowTooShort {
        /// The operation that needed the samples.
        context: &'static str,
        /// Requested window start (s).
        start: f64,
        /// Requested window end (s).
        end: f64,
        /// Samples found in the window.
        found: usize,
        /// Samples the operation needs.
        needed: usize,
        /// Time of the signal's first sample (s), or NaN for an empty signal.
        signal_start: f64,
        /// Time of the signal's last sample (s), or NaN for an empty signal.
        signal_end: f64,
    },

    /// A time vector is not strictly increasing, or not uniform where uniform sampling
    /// is required (spectral metrics).
    #[error("{context}: time vector {problem} at sample {index}; {allowed}")]
    BadTimeVector {
        /// The operation that inspected the time vector.
        context: &'static str,
        /// What is wrong (e.g. `"is not strictly increasing"`).
        problem: &'static str,
        /// 0-based index of the first offending sample.
        index: usize,
        /// What is required.
        allowed: &'static str,
    },

    /// A recorder column name was not found.
    #[error("no column named `{name}`; available columns: {available}")]
    UnknownColumn {
        /// The name asked for.
        name: String,
        /// Comma-separated list of the recorder's column names.
        available: String,
    },

    /// A column name is empty, repeated, or contains characters that would break CSV.
    #[error("invalid column name `{name}` (column {index}): {problem}")]
    InvalidColumnName {
        /// The offending name.
        name: String,
        /// 0-based position of the column.
        index: usize,
        /// What is wrong and what is allowed.
        problem: &'static str,
    },

    /// A figure has more panels than grid cells, or a panel is otherwise malformed.
    #[error("figure layout: {problem}")]
    FigureLayout {
        /// What is wrong, with the numbers involved.
        problem: String,
    },

    /// Reading or writing a file failed.
    #[error("I/O error on `{path}`: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// The plotting backend failed while drawing or encoding an image.
    #[error("plotting `{path}` failed: {message}")]
    Plot {
        /// The output file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

impl SimError {
    /// The message without the operation that detected the problem (`context`), for a
    /// user of a data file who knows the key but not the library's functions: `scale has
    /// length 4, expected 3` rather than `MultiSine::with_scale: scale has ...`; numbers
    /// shown short (`1e300`, `inf`).
    pub fn user_message(&self) -> String {
        use iorac_dynamics::input::{number, shorten_numbers};
        match self {
            SimError::DimensionMismatch {
                what,
                expected,
                actual,
                ..
            } => format!("{what} has length {actual}, expected {expected}"),
            SimError::InvalidParameter {
                name,
                value,
                allowed,
                ..
            } => shorten_numbers(&format!("invalid {name} = {value}; allowed: {allowed}")),
            SimError::WindowTooShort {
                start,
                end,
                found,
                needed,
                signal_start,
                signal_end,
                ..
            } => format!(
                "time window [{}, {}] s holds {found} samples, at least {needed} needed \
                 (the signal spans [{}, {}] s)",
                number(*start),
                number(*end),
                number(*signal_start),
                number(*signal_end)
            ),
            SimError::BadTimeVector {
                problem,
                index,
                allowed,
                ..
            } => format!("time vector {problem} at sample {index}; {allowed}"),
            other => shorten_numbers(&other.to_string()),
        }
    }
}

/// Result type of this crate.
pub type SimResult<T> = Result<T, SimError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_messages_name_no_internal_function() {
        let e = SimError::DimensionMismatch {
            context: "MultiSine::with_scale",
            what: "scale",
            expected: 3,
            actual: 4,
        };
        assert_eq!(e.user_message(), "scale has length 4, expected 3");
        let e = SimError::InvalidParameter {
            context: "SampledSignal::window",
            name: "window",
            value: format!("[{}, 1]", f64::INFINITY),
            allowed: "finite start < end",
        };
        assert_eq!(
            e.user_message(),
            "invalid window = [inf, 1]; allowed: finite start < end"
        );
        let e = SimError::WindowTooShort {
            context: "metrics::rms",
            start: 1e300,
            end: f64::INFINITY,
            found: 0,
            needed: 1,
            signal_start: 0.0,
            signal_end: 2.5,
        };
        assert_eq!(
            e.user_message(),
            "time window [1e300, inf] s holds 0 samples, at least 1 needed (the signal spans \
             [0, 2.5] s)"
        );
    }
}
