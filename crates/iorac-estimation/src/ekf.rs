//! Generic extended Kalman filter step with input-noise covariances and additive
//! auxiliary covariances (docs/estimators.md#step, reference `CommonFunction/ekfStep.m`).
//!
//! The model ([`EkfModel`]) has a state `x ∈ R^N`, an input `u ∈ R^M` (the measurements
//! enter as inputs) and a residual `y ∈ R^K` whose target value is 0. One step
//! ([`Ekf::step`]) with the previous posterior `(x, P)` and the new input `u` is:
//!
//! 1. `x⁻ = f(x, u)`, `F_x`, `F_v` at `(x, u)`;
//! 2. `y = h(x⁻, u)`, `H_x`, `H_w` at `(x⁻, u)`;
//! 3. `P⁻ = F_x P F_xᵀ + F_v Q F_vᵀ + Q_base`;
//! 4. `S = H_x P⁻ H_xᵀ + H_w R H_wᵀ + R_base`, `P_xy = P⁻ H_xᵀ`, `K = P_xy S⁻¹`
//!    (Cholesky solve, no inverse);
//! 5. `x⁺ = post(x⁻ - K y)`;
//! 6. `P⁺ = P⁻ - K S Kᵀ` (plain form; optional symmetrisation `(P⁺ + P⁺ᵀ)/2`).
//!
//! `Q` and `R` (both `M×M`) are covariances of the input noise, mapped into the state by
//! `F_v` and into the residual by `H_w`. All matrices are fixed-size nalgebra types and
//! the step works in a preallocated workspace: it never allocates. The products with the
//! Jacobians skip their zero entries ([`crate::sparse`]; the result is the dense product's). Any non-finite input
//! or intermediate result returns an error and leaves the filter state unchanged.

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, SMatrix, SVector};
use thiserror::Error;

use crate::sparse::{dense_times_sparse_transpose, sparse_times_dense, RowPattern};

/// Relative tolerance of the symmetry check of the covariances: `|A_ij - A_ji|` must not
/// exceed this times the largest absolute entry of `A`.
pub const SYMMETRY_TOLERANCE: f64 = 1e-12;

/// Failure of a model function (outside its domain, e.g. at an Euler singularity).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("{function}: {quantity} = {value:e} is outside the model's domain; {allowed}")]
pub struct ModelError {
    /// The model function that failed (e.g. "WKI prediction f").
    pub function: &'static str,
    /// The quantity that left the domain.
    pub quantity: &'static str,
    /// Its value.
    pub value: f64,
    /// What is allowed.
    pub allowed: &'static str,
}

/// Which covariance matrix a validation error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CovarianceKind {
    /// Initial (or restored) state covariance `P0` / `P` (N×N), symmetric positive definite.
    P0,
    /// Input-noise covariance `Q` mapped into the state by `F_v` (M×M), positive semidefinite.
    Q,
    /// Input-noise covariance `R` mapped into the residual by `H_w` (M×M), positive semidefinite.
    R,
    /// Additive process covariance `Q_base` (N×N), positive semidefinite.
    QBase,
    /// Additive residual covariance `R_base` (K×K), positive semidefinite.
    RBase,
}

impl CovarianceKind {
    /// Name as used in docs/estimators.md.
    pub fn name(self) -> &'static str {
        match self {
            CovarianceKind::P0 => "P0",
            CovarianceKind::Q => "Q",
            CovarianceKind::R => "R",
            CovarianceKind::QBase => "Q_base",
            CovarianceKind::RBase => "R_base",
        }
    }

    /// What the matrix must be.
    pub fn requirement(self) -> &'static str {
        match self {
            CovarianceKind::P0 => "symmetric positive definite",
            _ => "symmetric positive semidefinite",
        }
    }

    fn must_be_definite(self) -> bool {
        matches!(self, CovarianceKind::P0)
    }
}

impl std::fmt::Display for CovarianceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Errors of the EKF (construction and step).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EkfError {
    /// A covariance matrix has a NaN or infinite entry.
    #[error(
        "EKF covariance {matrix} has a non-finite entry {value} at ({row}, {col}); \
         it must be {requirement} with finite entries",
        requirement = matrix.requirement()
    )]
    CovarianceNotFinite {
        /// The matrix.
        matrix: CovarianceKind,
        /// Row of the offending entry (0-based).
        row: usize,
        /// Column of the offending entry (0-based).
        col: usize,
        /// The entry.
        value: f64,
    },
    /// A covariance matrix is not symmetric.
    #[error(
        "EKF covariance {matrix} is not symmetric (|A_ij - A_ji| = {asymmetry:e} at \
         ({row}, {col})); it must be {requirement}",
        requirement = matrix.requirement()
    )]
    CovarianceNotSymmetric {
        /// The matrix.
        matrix: CovarianceKind,
        /// Row of the largest asymmetry (0-based).
        row: usize,
        /// Column of the largest asymmetry (0-based).
        col: usize,
        /// Largest `|A_ij - A_ji|`.
        asymmetry: f64,
    },
    /// A covariance matrix has an eigenvalue that is too small.
    #[error(
        "EKF covariance {matrix} is not positive {kind} (smallest eigenvalue {smallest_eigenvalue:e}); \
         it must be {requirement}",
        kind = if matrix.must_be_definite() { "definite" } else { "semidefinite" },
        requirement = matrix.requirement()
    )]
    CovarianceNotPositive {
        /// The matrix.
        matrix: CovarianceKind,
        /// Its smallest eigenvalue.
        smallest_eigenvalue: f64,
    },
    /// A matrix or vector given with run-time dimensions has the wrong size.
    #[error("EKF {what} has dimensions {rows}×{cols}; it must be {expected_rows}×{expected_cols}")]
    DimensionMismatch {
        /// Which matrix or vector.
        what: &'static str,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// Rows required.
        expected_rows: usize,
        /// Columns required.
        expected_cols: usize,
    },
    /// A state (initial or restored) has a non-finite entry.
    #[error("EKF state entry {index} is {value}; every state entry must be finite")]
    StateNotFinite {
        /// Index of the entry (0-based).
        index: usize,
        /// The entry.
        value: f64,
    },
    /// The input of a step has a non-finite entry; the filter state was not changed.
    #[error(
        "EKF input entry {index} is {value}; every input entry must be finite \
         (the filter state was not changed)"
    )]
    InputNotFinite {
        /// Index of the entry (0-based).
        index: usize,
        /// The entry.
        value: f64,
    },
    /// A model function failed; the filter state was not changed.
    #[error("EKF model evaluation failed (the filter state was not changed): {0}")]
    Model(#[from] ModelError),
    /// An intermediate result of the step is not finite; the filter state was not changed.
    #[error(
        "EKF step produced a non-finite {quantity} (the filter state was not changed); \
         the model functions and covariances must stay finite"
    )]
    NotFinite {
        /// Which intermediate result.
        quantity: &'static str,
    },
    /// The innovation covariance `S` is not positive definite (Cholesky failed).
    #[error(
        "EKF innovation covariance S = H_x P⁻ H_xᵀ + H_w R H_wᵀ + R_base is not positive \
         definite (Cholesky failed; the filter state was not changed); R_base must make S \
         positive definite"
    )]
    InnovationNotPositiveDefinite,
}

/// The entries of the four Jacobians of an [`EkfModel`] that can be non-zero at some state
/// and input (a superset is allowed): the filter clears and reads only these.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JacobianStructure<const N: usize, const M: usize, const K: usize> {
    /// Entries of `F_x` (N×N).
    pub f_x: RowPattern<N, N>,
    /// Entries of `F_v` (N×M).
    pub f_v: RowPattern<N, M>,
    /// Entries of `H_x` (K×N).
    pub h_x: RowPattern<K, N>,
    /// Entries of `H_w` (K×M).
    pub h_w: RowPattern<K, M>,
}

impl<const N: usize, const M: usize, const K: usize> JacobianStructure<N, M, K> {
    /// Every entry of every Jacobian.
    pub fn dense() -> Self {
        Self {
            f_x: RowPattern::full(),
            f_v: RowPattern::full(),
            h_x: RowPattern::full(),
            h_w: RowPattern::full(),
        }
    }
}

/// A model for [`Ekf`]: prediction `f`, residual `h` (target 0), their Jacobians and an
/// optional post-processing of the posterior state. Fixed parameters live in the model.
///
/// The Jacobian outputs arrive zero-filled; implementations write the non-zero entries, all
/// of them inside [`EkfModel::jacobian_structure`] (the filter clears only those entries and
/// reads no others). Implementations must not allocate if the filter step is to stay
/// allocation-free.
pub trait EkfModel<const N: usize, const M: usize, const K: usize> {
    /// Prediction `x⁻ = f(x, u)` from the previous posterior `x` and the current input `u`.
    fn predict(
        &self,
        x: &SVector<f64, N>,
        u: &SVector<f64, M>,
    ) -> Result<SVector<f64, N>, ModelError>;

    /// Jacobians `F_x = ∂f/∂x` (N×N) and `F_v = ∂f/∂u` (N×M) at `(x, u)`.
    fn predict_jacobians(
        &self,
        x: &SVector<f64, N>,
        u: &SVector<f64, M>,
        f_x: &mut SMatrix<f64, N, N>,
        f_v: &mut SMatrix<f64, N, M>,
    ) -> Result<(), ModelError>;

    /// Residual `y = h(x⁻, u)` (target value 0) at the prior `x⁻`.
    fn observe(
        &self,
        x: &SVector<f64, N>,
        u: &SVector<f64, M>,
    ) -> Result<SVector<f64, K>, ModelError>;

    /// Jacobians `H_x = ∂h/∂x` (K×N) and `H_w = ∂h/∂u` (K×M) at `(x⁻, u)`.
    fn observe_jacobians(
        &self,
        x: &SVector<f64, N>,
        u: &SVector<f64, M>,
        h_x: &mut SMatrix<f64, K, N>,
        h_w: &mut SMatrix<f64, K, M>,
    ) -> Result<(), ModelError>;

    /// The entries of the Jacobians that can be non-zero (default: every entry); read once,
    /// when the filter is built.
    fn jacobian_structure(&self) -> JacobianStructure<N, M, K> {
        JacobianStructure::dense()
    }

    /// Post-processing of the posterior state (default: none).
    fn post_process(&self, x: &mut SVector<f64, N>) -> Result<(), ModelError> {
        let _ = x;
        Ok(())
    }
}

/// Covariances of an [`Ekf`] (docs/estimators.md#covariances/1.8 names).
#[derive(Debug, Clone, PartialEq)]
pub struct EkfCovariances<const N: usize, const M: usize, const K: usize> {
    /// Initial state covariance `P0` (symmetric positive definite).
    pub p0: SMatrix<f64, N, N>,
    /// Input-noise covariance `Q` mapped into the state by `F_v` (positive semidefinite).
    pub q: SMatrix<f64, M, M>,
    /// Input-noise covariance `R` mapped into the residual by `H_w` (positive semidefinite).
    pub r: SMatrix<f64, M, M>,
    /// Additive process covariance `Q_base` (positive semidefinite).
    pub q_base: SMatrix<f64, N, N>,
    /// Additive residual covariance `R_base` (positive semidefinite).
    pub r_base: SMatrix<f64, K, K>,
}

impl<const N: usize, const M: usize, const K: usize> EkfCovariances<N, M, K> {
    /// Builds the covariances from run-time sized matrices, checking their dimensions
    /// (the values are checked by [`EkfCovariances::validate`] / [`Ekf::new`]).
    pub fn from_dynamic(
        p0: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        q_base: &DMatrix<f64>,
        r_base: &DMatrix<f64>,
    ) -> Result<Self, EkfError> {
        Ok(Self {
            p0: fixed_from_dynamic("covariance P0", p0)?,
            q: fixed_from_dynamic("covariance Q", q)?,
            r: fixed_from_dynamic("covariance R", r)?,
            q_base: fixed_from_dynamic("covariance Q_base", q_base)?,
            r_base: fixed_from_dynamic("covariance R_base", r_base)?,
        })
    }

    /// Checks that every matrix is finite, symmetric and positive (semi)definite as
    /// [`CovarianceKind::requirement`] says.
    pub fn validate(&self) -> Result<(), EkfError> {
        validate_covariance(CovarianceKind::P0, &self.p0)?;
        validate_covariance(CovarianceKind::Q, &self.q)?;
        validate_covariance(CovarianceKind::R, &self.r)?;
        validate_covariance(CovarianceKind::QBase, &self.q_base)?;
        validate_covariance(CovarianceKind::RBase, &self.r_base)?;
        Ok(())
    }
}

/// Options of an [`Ekf`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EkfOptions {
    /// Replace `P⁺` by `(P⁺ + P⁺ᵀ)/2` after each step (off by default: the reference
    /// does not symmetrise, and bit-level agreement with it needs the plain form).
    pub symmetrize_covariance: bool,
}

/// Preallocated intermediate results of one step.
#[derive(Debug, Clone)]
struct Workspace<const N: usize, const M: usize, const K: usize> {
    x_prior: SVector<f64, N>,
    f_x: SMatrix<f64, N, N>,
    f_v: SMatrix<f64, N, M>,
    h_x: SMatrix<f64, K, N>,
    h_w: SMatrix<f64, K, M>,
    /// The entries of the Jacobians that can be non-zero ([`EkfModel::jacobian_structure`]);
    /// the Jacobians above are zero outside them at all times.
    structure: JacobianStructure<N, M, K>,
    /// Non-zero patterns of the four Jacobians (found at every step, within `structure`).
    f_x_pattern: RowPattern<N, N>,
    f_v_pattern: RowPattern<N, M>,
    h_x_pattern: RowPattern<K, N>,
    h_w_pattern: RowPattern<K, M>,
    /// `F_x P`, then `F_v Q` and `F_v Q F_vᵀ`.
    f_x_p: SMatrix<f64, N, N>,
    f_v_q: SMatrix<f64, N, M>,
    input_process: SMatrix<f64, N, N>,
    /// `H_x P⁻`, then `H_w R` and `H_w R H_wᵀ`.
    h_x_p: SMatrix<f64, K, N>,
    h_w_r: SMatrix<f64, K, M>,
    input_residual: SMatrix<f64, K, K>,
    p_prior: SMatrix<f64, N, N>,
    /// `P_xy = P⁻ H_xᵀ`.
    p_xy: SMatrix<f64, N, K>,
    /// `P_xyᵀ`, overwritten in place by `Kᵀ = S⁻¹ P_xyᵀ`.
    gain_transpose: SMatrix<f64, K, N>,
    /// `K`, then `K S` and `K S Kᵀ`.
    gain: SMatrix<f64, N, K>,
    gain_s: SMatrix<f64, N, K>,
    correction: SMatrix<f64, N, N>,
    s: SMatrix<f64, K, K>,
    x_post: SVector<f64, N>,
    p_post: SMatrix<f64, N, N>,
}

impl<const N: usize, const M: usize, const K: usize> Workspace<N, M, K> {
    fn zeros(structure: JacobianStructure<N, M, K>) -> Self {
        Self {
            x_prior: SVector::zeros(),
            f_x: SMatrix::zeros(),
            f_v: SMatrix::zeros(),
            h_x: SMatrix::zeros(),
            h_w: SMatrix::zeros(),
            structure,
            f_x_pattern: RowPattern::default(),
            f_v_pattern: RowPattern::default(),
            h_x_pattern: RowPattern::default(),
            h_w_pattern: RowPattern::default(),
            f_x_p: SMatrix::zeros(),
            f_v_q: SMatrix::zeros(),
            input_process: SMatrix::zeros(),
            h_x_p: SMatrix::zeros(),
            h_w_r: SMatrix::zeros(),
            input_residual: SMatrix::zeros(),
            p_prior: SMatrix::zeros(),
            p_xy: SMatrix::zeros(),
            gain_transpose: SMatrix::zeros(),
            gain: SMatrix::zeros(),
            gain_s: SMatrix::zeros(),
            correction: SMatrix::zeros(),
            s: SMatrix::zeros(),
            x_post: SVector::zeros(),
            p_post: SMatrix::zeros(),
        }
    }
}

/// Extended Kalman filter of docs/estimators.md#step for a model with `N` states, `M` inputs and `K`
/// residual rows.
#[derive(Debug, Clone)]
pub struct Ekf<Model, const N: usize, const M: usize, const K: usize> {
    model: Model,
    x: SVector<f64, N>,
    p: SMatrix<f64, N, N>,
    q: SMatrix<f64, M, M>,
    r: SMatrix<f64, M, M>,
    q_base: SMatrix<f64, N, N>,
    r_base: SMatrix<f64, K, K>,
    options: EkfOptions,
    residual: SVector<f64, K>,
    steps: u64,
    work: Workspace<N, M, K>,
}

impl<Model, const N: usize, const M: usize, const K: usize> Ekf<Model, N, M, K>
where
    Model: EkfModel<N, M, K>,
{
    /// Creates a filter with initial state `x0` and the given covariances, validating
    /// both (finite state; covariances as [`EkfCovariances::validate`]).
    pub fn new(
        model: Model,
        x0: SVector<f64, N>,
        covariances: EkfCovariances<N, M, K>,
        options: EkfOptions,
    ) -> Result<Self, EkfError> {
        check_state(&x0)?;
        covariances.validate()?;
        let structure = model.jacobian_structure();
        Ok(Self {
            model,
            x: x0,
            p: covariances.p0,
            q: covariances.q,
            r: covariances.r,
            q_base: covariances.q_base,
            r_base: covariances.r_base,
            options,
            residual: SVector::zeros(),
            steps: 0,
            work: Workspace::zeros(structure),
        })
    }

    /// One filter step of docs/estimators.md#step with the new input `u`; returns the prior residual
    /// `y = h(x⁻, u)` (also kept, see [`Ekf::residual`]). Allocation-free. On error the
    /// state, covariance and residual are unchanged.
    pub fn step(&mut self, u: &SVector<f64, M>) -> Result<&SVector<f64, K>, EkfError> {
        if let Some((index, &value)) = u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EkfError::InputNotFinite { index, value });
        }
        let work = &mut self.work;

        // 1. Prediction and its Jacobians at the previous posterior.
        // The Jacobians are zero outside their structure: clearing it zero-fills them.
        work.x_prior = self.model.predict(&self.x, u)?;
        work.structure.f_x.clear_entries(&mut work.f_x);
        work.structure.f_v.clear_entries(&mut work.f_v);
        self.model
            .predict_jacobians(&self.x, u, &mut work.f_x, &mut work.f_v)?;

        // 2. Residual and its Jacobians at the prior.
        let residual = self.model.observe(&work.x_prior, u)?;
        work.structure.h_x.clear_entries(&mut work.h_x);
        work.structure.h_w.clear_entries(&mut work.h_w);
        self.model
            .observe_jacobians(&work.x_prior, u, &mut work.h_x, &mut work.h_w)?;
        if !all_finite(work.x_prior.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "prior state x⁻",
            });
        }
        if !all_finite(residual.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "residual y",
            });
        }

        // 3. Prior covariance, with the Jacobians' non-zero patterns (constant states are
        // identity rows of F_x; see crate::sparse).
        let structure = &work.structure;
        work.f_x_pattern.update_within(&work.f_x, &structure.f_x);
        work.f_v_pattern.update_within(&work.f_v, &structure.f_v);
        work.h_x_pattern.update_within(&work.h_x, &structure.h_x);
        work.h_w_pattern.update_within(&work.h_w, &structure.h_w);
        sparse_times_dense(&work.f_x, &work.f_x_pattern, &self.p, &mut work.f_x_p);
        dense_times_sparse_transpose(&work.f_x_p, &work.f_x, &work.f_x_pattern, &mut work.p_prior);
        sparse_times_dense(&work.f_v, &work.f_v_pattern, &self.q, &mut work.f_v_q);
        dense_times_sparse_transpose(
            &work.f_v_q,
            &work.f_v,
            &work.f_v_pattern,
            &mut work.input_process,
        );
        work.p_prior += &work.input_process;
        work.p_prior += &self.q_base;
        if !all_finite(work.p_prior.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "prior covariance P⁻",
            });
        }

        // 4. Innovation covariance and gain, Kᵀ = S⁻¹ P_xyᵀ (S is symmetric).
        sparse_times_dense(&work.h_x, &work.h_x_pattern, &work.p_prior, &mut work.h_x_p);
        dense_times_sparse_transpose(&work.h_x_p, &work.h_x, &work.h_x_pattern, &mut work.s);
        sparse_times_dense(&work.h_w, &work.h_w_pattern, &self.r, &mut work.h_w_r);
        dense_times_sparse_transpose(
            &work.h_w_r,
            &work.h_w,
            &work.h_w_pattern,
            &mut work.input_residual,
        );
        work.s += &work.input_residual;
        work.s += &self.r_base;
        dense_times_sparse_transpose(&work.p_prior, &work.h_x, &work.h_x_pattern, &mut work.p_xy);
        work.p_xy.transpose_to(&mut work.gain_transpose);
        if !all_finite(work.s.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "innovation covariance S",
            });
        }
        let cholesky = work
            .s
            .cholesky()
            .ok_or(EkfError::InnovationNotPositiveDefinite)?;
        cholesky.solve_mut(&mut work.gain_transpose);
        if !all_finite(work.gain_transpose.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "Kalman gain K",
            });
        }

        // 5. Posterior state (innovation 0 - y).
        work.gain_transpose.transpose_to(&mut work.gain);
        work.x_post = work.x_prior;
        for i in 0..N {
            let mut correction = 0.0;
            for k in 0..K {
                correction += work.gain[(i, k)] * residual[k];
            }
            work.x_post[i] -= correction;
        }
        self.model.post_process(&mut work.x_post)?;
        if !all_finite(work.x_post.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "posterior state x⁺",
            });
        }

        // 6. Posterior covariance, plain form P⁺ = P⁻ - K S Kᵀ.
        work.gain.mul_to(&work.s, &mut work.gain_s);
        work.gain_s
            .mul_to(&work.gain_transpose, &mut work.correction);
        work.p_prior.sub_to(&work.correction, &mut work.p_post);
        if self.options.symmetrize_covariance {
            for i in 0..N {
                for j in (i + 1)..N {
                    let mean = 0.5 * (work.p_post[(i, j)] + work.p_post[(j, i)]);
                    work.p_post[(i, j)] = mean;
                    work.p_post[(j, i)] = mean;
                }
            }
        }
        if !all_finite(work.p_post.as_slice()) {
            return Err(EkfError::NotFinite {
                quantity: "posterior covariance P⁺",
            });
        }

        self.x = work.x_post;
        self.p = work.p_post;
        self.residual = residual;
        self.steps += 1;
        Ok(&self.residual)
    }

    /// Replaces the state and covariance (e.g. to restart from a stored posterior),
    /// validating both (`P` must be symmetric positive definite).
    pub fn set_state(&mut self, x: SVector<f64, N>, p: SMatrix<f64, N, N>) -> Result<(), EkfError> {
        check_state(&x)?;
        validate_covariance(CovarianceKind::P0, &p)?;
        self.x = x;
        self.p = p;
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Posterior state `x⁺` of the last step (the initial state before the first step).
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }

    /// Posterior covariance `P⁺` of the last step (`P0` before the first step).
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// Prior residual `y = h(x⁻, u)` of the last step (zero before the first step; the
    /// reference's `yyHat`).
    pub fn residual(&self) -> &SVector<f64, K> {
        &self.residual
    }

    /// Number of successful steps.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The options.
    pub fn options(&self) -> EkfOptions {
        self.options
    }

    /// The input-noise covariances `(Q, R)`.
    pub fn input_noise_covariances(&self) -> (&SMatrix<f64, M, M>, &SMatrix<f64, M, M>) {
        (&self.q, &self.r)
    }

    /// The additive auxiliary covariances `(Q_base, R_base)`.
    pub fn auxiliary_covariances(&self) -> (&SMatrix<f64, N, N>, &SMatrix<f64, K, K>) {
        (&self.q_base, &self.r_base)
    }
}

fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn check_state<const N: usize>(x: &SVector<f64, N>) -> Result<(), EkfError> {
    match x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(EkfError::StateNotFinite { index, value }),
        None => Ok(()),
    }
}

/// Converts a run-time sized state vector (e.g. read from a file) to the fixed size `N`,
/// checking its length (its values are checked by [`Ekf::new`]).
pub fn state_from_dynamic<const N: usize>(x: &DVector<f64>) -> Result<SVector<f64, N>, EkfError> {
    fixed_from_dynamic("initial state x0", x)
}

fn fixed_from_dynamic<const R: usize, const C: usize, RD: Dim, CD: Dim, S>(
    what: &'static str,
    matrix: &Matrix<f64, RD, CD, S>,
) -> Result<SMatrix<f64, R, C>, EkfError>
where
    S: RawStorage<f64, RD, CD>,
{
    if matrix.nrows() != R || matrix.ncols() != C {
        return Err(EkfError::DimensionMismatch {
            what,
            rows: matrix.nrows(),
            cols: matrix.ncols(),
            expected_rows: R,
            expected_cols: C,
        });
    }
    Ok(SMatrix::from_fn(|i, j| matrix[(i, j)]))
}

/// Checks that a covariance is finite, symmetric (to [`SYMMETRY_TOLERANCE`]) and positive
/// definite (`P0`: smallest eigenvalue above `n ε λ_max`) or semidefinite (others:
/// smallest eigenvalue at least `-n ε λ_max`), with `ε` the machine epsilon.
pub fn validate_covariance<const D: usize>(
    kind: CovarianceKind,
    matrix: &SMatrix<f64, D, D>,
) -> Result<(), EkfError> {
    for j in 0..D {
        for i in 0..D {
            let value = matrix[(i, j)];
            if !value.is_finite() {
                return Err(EkfError::CovarianceNotFinite {
                    matrix: kind,
                    row: i,
                    col: j,
                    value,
                });
            }
        }
    }
    let scale = matrix.amax();
    let mut worst = (0, 0, 0.0);
    for i in 0..D {
        for j in (i + 1)..D {
            let asymmetry = (matrix[(i, j)] - matrix[(j, i)]).abs();
            if asymmetry > worst.2 {
                worst = (i, j, asymmetry);
            }
        }
    }
    if worst.2 > SYMMETRY_TOLERANCE * scale {
        return Err(EkfError::CovarianceNotSymmetric {
            matrix: kind,
            row: worst.0,
            col: worst.1,
            asymmetry: worst.2,
        });
    }
    if D == 0 {
        return Ok(());
    }
    // Construction-time only: a dynamic symmetric eigen-decomposition of the symmetric part.
    let symmetric = DMatrix::from_fn(D, D, |i, j| 0.5 * (matrix[(i, j)] + matrix[(j, i)]));
    let eigenvalues = symmetric.symmetric_eigenvalues();
    let smallest = eigenvalues.min();
    let largest_magnitude = eigenvalues.amax();
    let threshold = D as f64 * f64::EPSILON * largest_magnitude;
    let acceptable = if kind.must_be_definite() {
        smallest > threshold
    } else {
        smallest >= -threshold
    };
    if acceptable {
        Ok(())
    } else {
        Err(EkfError::CovarianceNotPositive {
            matrix: kind,
            smallest_eigenvalue: smallest,
        })
    }
}
