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

pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(ControlError::NonFinite {
            what,
            index,
            value: v[index],
        }),
    }
}

pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(ControlError::Dimension {
            what,
            expected: expected.to_string(),
            got: got.to_string(),
        })
    }
}
