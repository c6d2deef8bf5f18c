//! Errors of the control crate: which condition failed, where, and what is allowed.

use thiserror::Error;

/// Every error the control crate reports.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// A gain violates a condition of the stability proof (paper Appendix A).
    #[error("gain check failed: {condition} ({detail})")]
    Gain {
        /// The violated condition, e.g. "c1 >= 2".
        condition: &'static str,
        /// Values found.
        detail: String,
    },
    /// A vector or matrix has the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Required size.
        expected: String,
        /// Given size.
        got: String,
    },
    /// A measurement or reference holds NaN or an infinity.
    #[error("{what}[{index}] is not finite ({value}); the controller refuses to compute a torque")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first offending entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A parameter block is inconsistent with the model.
    #[error("parameter block '{block}': {message}")]
    Block {
        /// Block name.
        block: String,
        /// What is wrong.
        message: String,
    },
    /// The input Jacobian J_u does not have full rank n_q (Assumption 1).
    #[error("input Jacobian J_u does not have rank n_q = {nq} (Assumption 1: the system must be fully actuated)")]
    InputRank {
        /// Number of coordinates.
        nq: usize,
    },
    /// A physical parameter set does not fit its block or holds invalid bounds.
    #[error("physical set of block '{block}': {message}")]
    Set {
        /// Block name.
        block: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// An adaptation option (law, robust modification, dead zone, anti-windup) is invalid
    /// for this controller.
    #[error("adaptation option '{option}': {message}")]
    Adaptation {
        /// The option, e.g. "sigma".
        option: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A safety-supervisor setting is invalid.
    #[error("supervisor setting '{setting}': {message}")]
    Supervisor {
        /// The setting, e.g. "joint 2 torque_limit".
        setting: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A call came in the wrong order (e.g. `adapt` without a preceding `command`).
    #[error("{0}")]
    Sequence(&'static str),
    /// An error of the dynamics model.
    #[error(transparent)]
    Dynamics(#[from] iorac_dynamics::DynamicsError),
}

/// Result alias of the control crate.
pub type Result<T> = std::result::Result<T, ControlError>;

#[inline]
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<()> {
    match iorac_dynamics::first_non_finite(v) {
        None => Ok(()),
        Some(index) => Err(ControlError::NonFinite {
            what,
            index,
            value: v[index],
        }),
    }
}

#[inline]
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(length_error(what, got, expected))
    }
}

#[cold]
#[inline(never)]
fn length_error(what: &'static str, got: usize, expected: usize) -> ControlError {
    ControlError::Dimension {
        what,
        expected: expected.to_string(),
        got: got.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-pass finiteness check accepts finite slices (also empty, extreme and signed
    /// zero entries) and reports the first NaN or infinity with its index.
    #[test]
    fn check_finite_finds_the_first_non_finite_entry() {
        assert!(check_finite("x", &[]).is_ok());
        assert!(check_finite("x", &[0.0, -0.0, f64::MAX, -f64::MAX, f64::MIN_POSITIVE]).is_ok());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in 0..3 {
                let mut v = [1.0, 2.0, 3.0];
                v[at] = bad;
                v[2] = if at == 2 { bad } else { f64::NAN };
                match check_finite("x", &v) {
                    Err(ControlError::NonFinite { what, index, value }) => {
                        assert_eq!((what, index), ("x", at));
                        assert_eq!(value.to_bits(), v[at].to_bits());
                    }
                    other => panic!("{bad} at {at}: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn check_len_names_both_lengths() {
        assert!(check_len("q", 4, 4).is_ok());
        match check_len("q", 3, 4) {
            Err(ControlError::Dimension {
                what,
                expected,
                got,
            }) => {
                assert_eq!((what, expected.as_str(), got.as_str()), ("q", "4", "3"));
            }
            other => panic!("{other:?}"),
        }
    }
}
