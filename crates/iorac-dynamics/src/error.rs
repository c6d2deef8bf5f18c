//! Errors of the dynamics crate: what was wrong, where, and what is allowed.

use thiserror::Error;

/// Every error the dynamics crate reports.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DynamicsError {
    /// A vector or matrix argument has the wrong size.
    #[error("{what} has length {got}, expected {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// An argument holds NaN or an infinity.
    #[error("{what}[{index}] is not finite ({value}); all entries must be finite numbers")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the first offending entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Two bodies, joints or frames share a name.
    #[error("duplicate {kind} name '{name}': names must be unique")]
    DuplicateName {
        /// "body", "joint" or "frame".
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A name does not refer to anything in the model.
    #[error("unknown {kind} '{name}'")]
    UnknownName {
        /// "body", "joint" or "frame".
        kind: &'static str,
        /// The name looked up.
        name: String,
    },
    /// A joint axis is zero or not finite.
    #[error("joint '{joint}': axis {axis:?} is invalid; it must be a finite non-zero vector")]
    InvalidAxis {
        /// Joint name.
        joint: String,
        /// The given axis.
        axis: [f64; 3],
    },
    /// A body's inertial data is not physically consistent.
    #[error("body '{body}': {reason}")]
    InvalidInertia {
        /// Body name.
        body: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// A scalar model setting is out of range.
    #[error("{what} = {} is invalid: {allowed}", crate::input::number(*.value))]
    InvalidValue {
        /// Which setting.
        what: String,
        /// The given value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The inertia matrix is not positive definite at this configuration.
    #[error("inertia matrix is not positive definite (pivot {pivot} = {}); forward dynamics needs M > 0", crate::input::number(*.value))]
    SingularInertia {
        /// Pivot index of the Cholesky factorisation that failed.
        pivot: usize,
        /// Value of the failing pivot.
        value: f64,
    },
    /// A URDF document could not be read or uses an unsupported feature.
    #[error("URDF {location}: {}", crate::input::shorten_numbers(.message))]
    Urdf {
        /// File or element the problem is in.
        location: String,
        /// What is wrong and what is supported.
        message: String,
    },
    /// A TOML model description could not be read or is inconsistent.
    #[error("model file {location}: {}", crate::input::shorten_numbers(.message))]
    ModelFile {
        /// File, and the key or entry the problem is in.
        location: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A loop closure joins two frames fixed on the same body (it would constrain nothing).
    #[error("closure '{constraint}': frames '{frame_a}' and '{frame_b}' are both fixed on body '{body}'; a loop closure must join frames on different bodies (branches)")]
    ClosureOnOneBody {
        /// Constraint name.
        constraint: String,
        /// First frame.
        frame_a: String,
        /// Second frame.
        frame_b: String,
        /// The common body.
        body: String,
    },
    /// A constraint or a reduction to independent coordinates is ill-formed.
    #[error("constraint '{constraint}': {reason}")]
    InvalidConstraint {
        /// Constraint (or constraint set / reduction) name.
        constraint: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// The constraint Jacobian block of the dependent coordinates is singular (Eq. 23).
    #[error("constraint Jacobian J_rho of the dependent coordinates is singular at this configuration (elimination breaks down at dependent coordinate {column} '{coordinate}', |pivot| = {value:e}); choose other independent coordinates or a configuration away from the singularity")]
    SingularConstraintJacobian {
        /// Column of J_rho (index among the dependent coordinates) where elimination failed.
        column: usize,
        /// Joint name of that dependent coordinate.
        coordinate: String,
        /// Magnitude of the failing pivot.
        value: f64,
    },
    /// The constraint rows are linearly dependent: `J M^-1 J^T` is singular.
    #[error("constraint rows are linearly dependent at this configuration (pivot {pivot} of J M^-1 J^T = {value:e}); remove redundant constraint rows")]
    DependentConstraints {
        /// Pivot index of the failing Cholesky step.
        pivot: usize,
        /// Value of the failing pivot.
        value: f64,
    },
    /// Newton's method did not bring the constraint residual below the tolerance.
    #[error("constraints not satisfied after {iterations} Newton iterations: max |r| = {residual:e} > tolerance {tolerance:e}; start closer to a closed configuration")]
    ConstraintNotSatisfied {
        /// Iterations performed.
        iterations: usize,
        /// Final max-norm of the residual.
        residual: f64,
        /// Requested tolerance.
        tolerance: f64,
    },
}

/// Result alias of the dynamics crate.
pub type Result<T> = std::result::Result<T, DynamicsError>;

/// Checks the length of an argument.
#[inline]
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(DynamicsError::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

/// Index of the first entry of `values` that is NaN or infinite, `None` if all are finite.
/// The common all-finite case is one pass without a branch per entry (the sum of `x - x`
/// is 0 for finite entries and NaN as soon as one is not).
#[inline]
pub fn first_non_finite(values: &[f64]) -> Option<usize> {
    if all_finite_of_length([values], values.len()) {
        None
    } else {
        values.iter().position(|x| !x.is_finite())
    }
}

/// Checks that every entry of an argument is finite.
#[inline]
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match first_non_finite(values) {
        None => Ok(()),
        Some(index) => Err(DynamicsError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}

/// Checks length and finiteness of a joint-space vector.
#[inline]
pub(crate) fn check_vector(what: &'static str, values: &[f64], expected: usize) -> Result<()> {
    check_len(what, values.len(), expected)?;
    check_finite(what, values)
}

/// Checks length and finiteness of several vectors of one length `expected`, named as the
/// caller's arguments, in the order given: the error is that of the first bad argument.
///
/// The common case (every length right, every entry finite) is one loop over the entries
/// of all the vectors ([`all_finite_of_length`]); any other input is checked vector by
/// vector ([`check_each_vector`]).
#[inline(always)] // (the loop in the caller: a call costs as much as the loop at small n)
pub(crate) fn check_vectors<const K: usize>(
    vectors: [(&'static str, &[f64]); K],
    expected: usize,
) -> Result<()> {
    if all_finite_of_length(vectors.map(|(_, values)| values), expected) {
        Ok(())
    } else {
        check_each_vector(vectors, expected)
    }
}

/// Every slice is of length `expected` and every entry finite: one loop over the entries of
/// all the slices (the sum of `x - x` is 0 for finite entries, NaN otherwise).
#[inline(always)]
#[allow(clippy::eq_op)] // x - x is the point: 0 for a finite x, NaN for an infinite or NaN x
pub(crate) fn all_finite_of_length<const K: usize>(slices: [&[f64]; K], expected: usize) -> bool {
    if slices.iter().any(|values| values.len() != expected) {
        return false;
    }
    // (each of length `expected` exactly: no bounds check in the loop)
    let slices = slices.map(|values| &values[..expected]);
    let mut sum = 0.0;
    for index in 0..expected {
        for values in slices {
            let x = values[index];
            sum += x - x;
        }
    }
    sum == 0.0
}

/// Checks each of several vectors of length `expected` with [`check_vector`], in the order
/// given (the slow path of [`check_vectors`]).
#[cold]
#[inline(never)]
pub(crate) fn check_each_vector<const K: usize>(
    vectors: [(&'static str, &[f64]); K],
    expected: usize,
) -> Result<()> {
    for (what, values) in vectors {
        check_vector(what, values, expected)?;
    }
    Ok(())
}

#[cfg(test)]
mod finiteness_tests {
    use super::{check_vectors, first_non_finite, DynamicsError};

    /// The one-pass check accepts finite slices (also empty, extreme and signed zeros) and
    /// finds the first NaN or infinity.
    #[test]
    fn first_non_finite_finds_the_first_bad_entry() {
        assert_eq!(first_non_finite(&[]), None);
        let extreme = [0.0, -0.0, f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 1e-310];
        assert_eq!(first_non_finite(&extreme), None);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in 0..4 {
                let mut v = [1.0, -2.0, 3.0, f64::MAX];
                v[at] = bad;
                assert_eq!(first_non_finite(&v), Some(at), "{bad} at {at}");
                v[3] = f64::NAN;
                assert_eq!(
                    first_non_finite(&v),
                    Some(at.min(3)),
                    "{bad} at {at} and NaN last"
                );
            }
        }
    }

    /// Several vectors: accepted when all are right (also of length 0); otherwise the error
    /// names the first bad vector in the order given, with its first bad entry.
    #[test]
    fn check_vectors_reports_the_first_bad_argument() {
        let error = |x: &[f64], y: &[f64], z: &[f64]| match check_vectors(
            [("x", x), ("y", y), ("z", z)],
            3,
        ) {
            Ok(()) => "ok".to_string(),
            Err(DynamicsError::DimensionMismatch { what, got, .. }) => {
                format!("length {what} {got}")
            }
            Err(DynamicsError::NonFinite { what, index, .. }) => format!("{what}[{index}]"),
            Err(other) => format!("{other:?}"),
        };
        let good = [1.0, -0.0, f64::MAX];
        let extreme = [-f64::MAX, 1e-310, 0.0];
        assert_eq!(error(&good, &extreme, &good), "ok");
        assert!(check_vectors([("x", &[][..]), ("y", &[][..])], 0).is_ok());
        let nan = [1.0, f64::NAN, 2.0];
        let infinite = [f64::NEG_INFINITY, 1.0, 2.0];
        let short = [1.0, 2.0];
        assert_eq!(error(&nan, &good, &good), "x[1]");
        assert_eq!(error(&good, &infinite, &good), "y[0]");
        assert_eq!(error(&good, &good, &short), "length z 2");
        assert_eq!(error(&good, &short, &nan), "length y 2");
        assert_eq!(error(&good, &nan, &short), "y[1]");
        assert_eq!(error(&infinite, &nan, &good), "x[0]");
    }
}
