//! Wrist kinematic identification (WKI) model and filter: prediction, residual and their
//! analytic Jacobians (docs/estimators.md#state, supplement Eqs. 25-27), the
//! covariance settings of 1.7 and the controller outputs of 1.11.
//!
//! State `x ∈ R^17` (0-based ranges): `μ0` 0..4 (alignment quaternion of the wrist base in
//! the forearm-IMU frame A), `c_w` 4 (parameter of the rotational constraint, Eq. 25),
//! `d0` 5..8 (A → wrist centre, frame A, m), `d1` 8..11 (wrist centre → hand IMU, hand
//! frame, m), `κ` 11..14 (wrist angles [FE, SP, RUD], rad), `K` 14..17 (running integral
//! of κ, rad·s).
//! Input `u ∈ R^7`: `[q_AB (4); d_AB (3)]`, the measured relative rotation A → B and the
//! displacement A → B in frame A (see [`crate::imu`]).
//! Parameters: `pp = [s1, s2, s3, t, Δt]` ([`WkiParameters`]).
//! Residual `y ∈ R^8` (target 0): Eq. 25 constraint, the displacement model of
//! Eqs. 26-27 (3), the unit norm of `μ0`, and the anti-drift rows `s ⊙ K` (3).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector4};
use thiserror::Error;

use crate::ekf::{
    Ekf, EkfCovariances, EkfError, EkfModel, EkfOptions, JacobianStructure, ModelError,
};
use crate::quaternion::{
    conjugate, euler_from_quaternion, euler_jacobian, euler_rate_matrix, euler_rotation_matrix,
    hamilton_product, left_product_matrix, quaternion_from_euler, right_product_matrix,
    rotation_matrix, rotation_matrix_derivatives, rotation_x, rotation_x_derivative, rotation_y,
    rotation_y_derivative, rotation_z, rotation_z_derivative, EulerSingularityError,
};
use crate::sparse::RowPattern;

/// Number of WKI states.
pub const STATE_DIM: usize = 17;
/// Number of WKI inputs (`q_AB`, `d_AB`).
pub const INPUT_DIM: usize = 7;
/// Number of WKI residual rows.
pub const RESIDUAL_DIM: usize = 8;

/// WKI state vector.
pub type WkiState = SVector<f64, STATE_DIM>;
/// WKI input vector `[q_AB (4); d_AB (3)]`.
pub type WkiInput = SVector<f64, INPUT_DIM>;
/// WKI residual vector.
pub type WkiResidual = SVector<f64, RESIDUAL_DIM>;
/// WKI state covariance.
pub type WkiCovariance = SMatrix<f64, STATE_DIM, STATE_DIM>;
/// Generic EKF specialised to the WKI model.
pub type WkiEkf = Ekf<WkiModel, STATE_DIM, INPUT_DIM, RESIDUAL_DIM>;

/// Index of the first entry of `μ0` in the state.
pub const MU0: usize = 0;
/// Index of `c_w` in the state.
pub const C_W: usize = 4;
/// Index of the first entry of `d0` in the state.
pub const D0: usize = 5;
/// Index of the first entry of `d1` in the state.
pub const D1: usize = 8;
/// Index of the first entry of `κ` in the state.
pub const KAPPA: usize = 11;
/// Index of the first entry of the κ integral `K` in the state.
pub const KAPPA_INTEGRAL: usize = 14;

/// Filter step of the reference, `Δt = 1/250 s` (docs/estimators.md#state, 1.9).
pub const REFERENCE_DT: f64 = 0.004;

/// Errors of the WKI model and filter.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WkiError {
    /// A model parameter is outside its allowed range.
    #[error("WKI parameter {name} = {value} is invalid; {allowed}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The filter failed (construction or step).
    #[error(transparent)]
    Ekf(#[from] EkfError),
    /// An output map hit the Euler singularity.
    #[error("WKI output: {0}")]
    Singularity(#[from] EulerSingularityError),
    /// The angular velocity given to [`WkiFilter::wrist_rates`] is not finite.
    #[error("WKI wrist rates: hand angular velocity entry {index} is {value}; it must be finite")]
    RateNotFinite {
        /// Index of the entry (0-based).
        index: usize,
        /// The entry.
        value: f64,
    },
}

/// Fixed parameters `pp = [s1, s2, s3, t, Δt]` of the WKI model (docs/estimators.md#state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WkiParameters {
    /// Anti-drift weights `[s1, s2, s3]` (1 in the reference; 0 switches the rows off).
    pub anti_drift_weights: [f64; 3],
    /// Time slot `t` that no function uses (0 in the reference).
    pub time: f64,
    /// Filter step `Δt` in s (0.004 in the reference).
    pub dt: f64,
}

impl Default for WkiParameters {
    /// The reference values `[1, 1, 1, 0, 0.004]`.
    fn default() -> Self {
        Self {
            anti_drift_weights: [1.0; 3],
            time: 0.0,
            dt: REFERENCE_DT,
        }
    }
}

impl WkiParameters {
    /// Parameters from the reference vector `pp = [s1, s2, s3, t, Δt]`.
    pub fn from_vector(pp: [f64; 5]) -> Self {
        Self {
            anti_drift_weights: [pp[0], pp[1], pp[2]],
            time: pp[3],
            dt: pp[4],
        }
    }

    /// The reference vector `pp = [s1, s2, s3, t, Δt]`.
    pub fn to_vector(&self) -> [f64; 5] {
        let [s1, s2, s3] = self.anti_drift_weights;
        [s1, s2, s3, self.time, self.dt]
    }

    /// Checks `Δt > 0` and that all entries are finite.
    pub fn validate(&self) -> Result<(), WkiError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(WkiError::InvalidParameter {
                name: "dt",
                value: self.dt,
                allowed: "the filter step must be finite and positive (s)",
            });
        }
        for (weight, name) in self.anti_drift_weights.iter().zip(["s1", "s2", "s3"]) {
            if !weight.is_finite() {
                return Err(WkiError::InvalidParameter {
                    name,
                    value: *weight,
                    allowed: "anti-drift weights must be finite (1 in the reference, 0 = off)",
                });
            }
        }
        if !self.time.is_finite() {
            return Err(WkiError::InvalidParameter {
                name: "t",
                value: self.time,
                allowed: "the (unused) time slot must be finite",
            });
        }
        Ok(())
    }
}

/// The WKI model of docs/estimators.md (prediction, residual, step) as an [`EkfModel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WkiModel {
    parameters: WkiParameters,
}

impl WkiModel {
    /// Model with validated parameters.
    pub fn new(parameters: WkiParameters) -> Result<Self, WkiError> {
        parameters.validate()?;
        Ok(Self { parameters })
    }

    /// The parameters.
    pub fn parameters(&self) -> &WkiParameters {
        &self.parameters
    }
}

fn mu0_of(x: &WkiState) -> Vector4<f64> {
    Vector4::new(x[MU0], x[MU0 + 1], x[MU0 + 2], x[MU0 + 3])
}

fn vector3_at(x: &WkiState, start: usize) -> Vector3<f64> {
    Vector3::new(x[start], x[start + 1], x[start + 2])
}

fn measured_quaternion(u: &WkiInput) -> Vector4<f64> {
    Vector4::new(u[0], u[1], u[2], u[3])
}

fn measured_displacement(u: &WkiInput) -> Vector3<f64> {
    Vector3::new(u[4], u[5], u[6])
}

fn prediction_singularity(error: EulerSingularityError) -> ModelError {
    ModelError {
        function: "WKI prediction f (κ⁻ = E(μ0* ⊗ q_AB))",
        quantity: "cos of the SP angle",
        value: error.cos_pitch,
        allowed: "the wrist SP angle must stay below about 89.99994 deg (Euler singularity)",
    }
}

/// Value of the rotational constraint of supplement Eq. 25 (residual row 1, docs/estimators.md#residual),
/// `r_w(κ) = -μ_y(κ) + c_w sin(FE/2) sin(RUD/2)` for `κ = [FE, SP, RUD]`.
pub fn sp_constraint(kappa: &Vector3<f64>, c_w: f64) -> f64 {
    let (sin_a, cos_a) = (0.5 * kappa[0]).sin_cos();
    let (sin_b, cos_b) = (0.5 * kappa[1]).sin_cos();
    let (sin_g, cos_g) = (0.5 * kappa[2]).sin_cos();
    let mu_y = cos_a * sin_b * cos_g + sin_a * cos_b * sin_g;
    -mu_y + c_w * sin_a * sin_g
}

/// Gradient `∂r_w/∂κ` of [`sp_constraint`] in κ order [FE, SP, RUD] (docs/estimators.md#residual, row 1).
pub fn sp_constraint_gradient(kappa: &Vector3<f64>, c_w: f64) -> Vector3<f64> {
    let (sin_a, cos_a) = (0.5 * kappa[0]).sin_cos();
    let (sin_b, cos_b) = (0.5 * kappa[1]).sin_cos();
    let (sin_g, cos_g) = (0.5 * kappa[2]).sin_cos();
    Vector3::new(
        0.5 * (sin_a * sin_b * cos_g - cos_a * cos_b * sin_g + c_w * cos_a * sin_g),
        0.5 * (sin_a * sin_b * sin_g - cos_a * cos_b * cos_g),
        0.5 * (cos_a * sin_b * sin_g - sin_a * cos_b * cos_g + c_w * sin_a * cos_g),
    )
}

/// Gradient of Eq. 25 reordered to the multibody order `q1 = [θ_RUD, θ_FE, θ_SP]`
/// (docs/estimators.md#controller-outputs: the row the controller writes into its constraint Jacobian), evaluated at
/// wrist angles given in q1 order.
pub fn sp_constraint_gradient_q1(q1: &Vector3<f64>, c_w: f64) -> Vector3<f64> {
    kappa_to_q1(&sp_constraint_gradient(&q1_to_kappa(q1), c_w))
}

/// Reorders κ = [FE, SP, RUD] to q1 = [RUD, FE, SP] (`q1 = κ[[3, 1, 2]]`, docs/estimators.md#conventions).
pub fn kappa_to_q1(kappa: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(kappa[2], kappa[0], kappa[1])
}

/// Reorders q1 = [RUD, FE, SP] to κ = [FE, SP, RUD] (`κ = q1[[2, 3, 1]]`, docs/estimators.md#conventions).
pub fn q1_to_kappa(q1: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(q1[1], q1[2], q1[0])
}

impl EkfModel<STATE_DIM, INPUT_DIM, RESIDUAL_DIM> for WkiModel {
    /// docs/estimators.md#prediction: constant `μ0, c_w, d0, d1`; `κ⁻ = E(μ0* ⊗ q_AB)`; `K⁻ = K + Δt κ⁻`.
    fn predict(&self, x: &WkiState, u: &WkiInput) -> Result<WkiState, ModelError> {
        let p = hamilton_product(&conjugate(&mu0_of(x)), &measured_quaternion(u));
        let kappa = euler_from_quaternion(&p);
        let mut prior = *x;
        for i in 0..3 {
            prior[KAPPA + i] = kappa[i];
            prior[KAPPA_INTEGRAL + i] = x[KAPPA_INTEGRAL + i] + self.parameters.dt * kappa[i];
        }
        Ok(prior)
    }

    /// docs/estimators.md#prediction: `F_x` identity except the κ and K rows, `F_v` on the quaternion input.
    fn predict_jacobians(
        &self,
        x: &WkiState,
        u: &WkiInput,
        f_x: &mut SMatrix<f64, STATE_DIM, STATE_DIM>,
        f_v: &mut SMatrix<f64, STATE_DIM, INPUT_DIM>,
    ) -> Result<(), ModelError> {
        let mu0 = mu0_of(x);
        let q_ab = measured_quaternion(u);
        let mu0_conjugate = conjugate(&mu0);
        let p = hamilton_product(&mu0_conjugate, &q_ab);
        let j_e = euler_jacobian(&p).map_err(prediction_singularity)?;
        let mut dp_dmu0 = right_product_matrix(&q_ab);
        for column in 1..4 {
            for row in 0..4 {
                dp_dmu0[(row, column)] = -dp_dmu0[(row, column)];
            }
        }
        let dkappa_dmu0 = j_e * dp_dmu0;
        let dkappa_dq = j_e * left_product_matrix(&mu0_conjugate);
        let dt = self.parameters.dt;

        // Identity except the κ rows (f_x arrives zero-filled).
        for i in (0..KAPPA).chain(KAPPA_INTEGRAL..STATE_DIM) {
            f_x[(i, i)] = 1.0;
        }
        f_x.fixed_view_mut::<3, 4>(KAPPA, MU0)
            .copy_from(&dkappa_dmu0);
        f_x.fixed_view_mut::<3, 4>(KAPPA_INTEGRAL, MU0)
            .copy_from(&(dkappa_dmu0 * dt));
        f_v.fixed_view_mut::<3, 4>(KAPPA, 0).copy_from(&dkappa_dq);
        f_v.fixed_view_mut::<3, 4>(KAPPA_INTEGRAL, 0)
            .copy_from(&(dkappa_dq * dt));
        Ok(())
    }

    /// docs/estimators.md#residual: Eq. 25 constraint, displacement model, unit norm of μ0, anti-drift rows.
    fn observe(&self, x: &WkiState, u: &WkiInput) -> Result<WkiResidual, ModelError> {
        let mu0 = mu0_of(x);
        let kappa = vector3_at(x, KAPPA);
        let displacement = vector3_at(x, D0)
            + rotation_matrix(&mu0) * (euler_rotation_matrix(&kappa) * vector3_at(x, D1))
            - measured_displacement(u);
        let s = self.parameters.anti_drift_weights;
        Ok(WkiResidual::from_column_slice(&[
            sp_constraint(&kappa, x[C_W]),
            displacement[0],
            displacement[1],
            displacement[2],
            mu0.dot(&mu0) - 1.0,
            s[0] * x[KAPPA_INTEGRAL],
            s[1] * x[KAPPA_INTEGRAL + 1],
            s[2] * x[KAPPA_INTEGRAL + 2],
        ]))
    }

    /// docs/estimators.md#residual: `H_x` (44 structural non-zeros) and `H_w = -I3` on the displacement input.
    fn observe_jacobians(
        &self,
        x: &WkiState,
        _u: &WkiInput,
        h_x: &mut SMatrix<f64, RESIDUAL_DIM, STATE_DIM>,
        h_w: &mut SMatrix<f64, RESIDUAL_DIM, INPUT_DIM>,
    ) -> Result<(), ModelError> {
        let mu0 = mu0_of(x);
        let kappa = vector3_at(x, KAPPA);
        let d1 = vector3_at(x, D1);
        let c_w = x[C_W];

        // Row 1: Eq. 25.
        let sin_a = (0.5 * kappa[0]).sin();
        let sin_g = (0.5 * kappa[2]).sin();
        h_x[(0, C_W)] = sin_a * sin_g;
        let gradient = sp_constraint_gradient(&kappa, c_w);
        for i in 0..3 {
            h_x[(0, KAPPA + i)] = gradient[i];
        }

        // Rows 2-4: d0 + Rq(μ0) R(κ) d1 - d_AB.
        let (rx, ry, rz) = (
            rotation_x(kappa[0]),
            rotation_y(kappa[1]),
            rotation_z(kappa[2]),
        );
        let r_kappa = rz * ry * rx;
        let r_mu0 = rotation_matrix(&mu0);
        let v = r_kappa * d1;
        let derivatives = rotation_matrix_derivatives(&mu0);
        for (k, derivative) in derivatives.iter().enumerate() {
            h_x.fixed_view_mut::<3, 1>(1, MU0 + k)
                .copy_from(&(derivative * v));
        }
        h_x.fixed_view_mut::<3, 3>(1, D0)
            .copy_from(&Matrix3::identity());
        h_x.fixed_view_mut::<3, 3>(1, D1)
            .copy_from(&(r_mu0 * r_kappa));
        let d_fe = r_mu0 * (rz * ry * rotation_x_derivative(kappa[0]) * d1);
        let d_sp = r_mu0 * (rz * rotation_y_derivative(kappa[1]) * rx * d1);
        let d_rud = r_mu0 * (rotation_z_derivative(kappa[2]) * ry * rx * d1);
        h_x.fixed_view_mut::<3, 1>(1, KAPPA).copy_from(&d_fe);
        h_x.fixed_view_mut::<3, 1>(1, KAPPA + 1).copy_from(&d_sp);
        h_x.fixed_view_mut::<3, 1>(1, KAPPA + 2).copy_from(&d_rud);

        // Row 5: unit norm.
        for k in 0..4 {
            h_x[(4, MU0 + k)] = 2.0 * mu0[k];
        }

        // Rows 6-8: anti-drift.
        for i in 0..3 {
            h_x[(5 + i, KAPPA_INTEGRAL + i)] = self.parameters.anti_drift_weights[i];
        }

        for i in 0..3 {
            h_w[(1 + i, 4 + i)] = -1.0;
        }
        Ok(())
    }

    /// The entries [`WkiModel::predict_jacobians`] and [`WkiModel::observe_jacobians`]
    /// write: `F_x` the identity on the constant states and on `K`, the κ and `K` rows on
    /// `μ0`; `F_v` the κ and `K` rows on `q_AB`; `H_x` the 44 structural non-zeros; `H_w`
    /// `-I3` on `d_AB`.
    fn jacobian_structure(&self) -> JacobianStructure<STATE_DIM, INPUT_DIM, RESIDUAL_DIM> {
        let mut f_x = SMatrix::<f64, STATE_DIM, STATE_DIM>::zeros();
        let mut f_v = SMatrix::<f64, STATE_DIM, INPUT_DIM>::zeros();
        for i in (0..KAPPA).chain(KAPPA_INTEGRAL..STATE_DIM) {
            f_x[(i, i)] = 1.0;
        }
        for row in (KAPPA..KAPPA + 3).chain(KAPPA_INTEGRAL..KAPPA_INTEGRAL + 3) {
            for k in 0..4 {
                f_x[(row, MU0 + k)] = 1.0;
                f_v[(row, k)] = 1.0;
            }
        }
        let mut h_x = SMatrix::<f64, RESIDUAL_DIM, STATE_DIM>::zeros();
        let mut h_w = SMatrix::<f64, RESIDUAL_DIM, INPUT_DIM>::zeros();
        h_x[(0, C_W)] = 1.0;
        for i in 0..3 {
            h_x[(0, KAPPA + i)] = 1.0;
            for j in 0..3 {
                h_x[(1 + i, D1 + j)] = 1.0;
                h_x[(1 + i, KAPPA + j)] = 1.0;
            }
            h_x[(1 + i, D0 + i)] = 1.0;
            h_x[(5 + i, KAPPA_INTEGRAL + i)] = 1.0;
            h_w[(1 + i, 4 + i)] = 1.0;
        }
        for row in 1..5 {
            for k in 0..4 {
                h_x[(row, MU0 + k)] = 1.0;
            }
        }
        JacobianStructure {
            f_x: RowPattern::of(&f_x),
            f_v: RowPattern::of(&f_v),
            h_x: RowPattern::of(&h_x),
            h_w: RowPattern::of(&h_w),
        }
    }

    /// docs/estimators.md#step: `μ0 ← μ0 / |μ0|`.
    fn post_process(&self, x: &mut WkiState) -> Result<(), ModelError> {
        let norm = mu0_of(x).norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(ModelError {
                function: "WKI post-processing (normalise μ0)",
                quantity: "|μ0|",
                value: norm,
                allowed: "the alignment quaternion must have a finite, non-zero norm",
            });
        }
        for k in 0..4 {
            x[MU0 + k] /= norm;
        }
        Ok(())
    }
}

/// Wrist geometry of the model `q_AB = μ0 ⊗ Q(κ)`, `d_AB = d0 + Rq(μ0) R(κ) d1`
/// (supplement Eqs. 26-27, docs/estimators.md#conventions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristGeometry {
    /// Alignment quaternion `μ0` of the wrist base in frame A.
    pub mu0: Vector4<f64>,
    /// Displacement `d0` from the forearm IMU to the wrist centre, frame A (m).
    pub d0: Vector3<f64>,
    /// Displacement `d1` from the wrist centre to the hand IMU, hand frame (m).
    pub d1: Vector3<f64>,
}

impl WristGeometry {
    /// True geometry of the reference simulation (docs/estimators.md#wrist-model): `μ0 = Q([-10°, 15°, 5°])`,
    /// `d0 = [-6.28, 70, -41] mm`, `d1 = -R([0, 0, -10°]) [11.76, -60.87, -27.98] mm`.
    pub fn reference_true() -> Self {
        let mu0 = quaternion_from_euler(&Vector3::new(
            (-10.0f64).to_radians(),
            15.0f64.to_radians(),
            5.0f64.to_radians(),
        ));
        let d0 = Vector3::new(-6.28e-3, 70e-3, -41e-3);
        let d1 = -(euler_rotation_matrix(&Vector3::new(0.0, 0.0, (-10.0f64).to_radians()))
            * Vector3::new(11.76e-3, -60.87e-3, -27.98e-3));
        Self { mu0, d0, d1 }
    }

    /// Relative rotation `q_AB = μ0 ⊗ Q(κ)` of the hand IMU in frame A.
    pub fn relative_rotation(&self, kappa: &Vector3<f64>) -> Vector4<f64> {
        hamilton_product(&self.mu0, &quaternion_from_euler(kappa))
    }

    /// Displacement `d_AB = d0 + Rq(μ0) R(κ) d1` of the hand IMU in frame A (m).
    pub fn relative_displacement(&self, kappa: &Vector3<f64>) -> Vector3<f64> {
        self.d0 + rotation_matrix(&self.mu0) * (euler_rotation_matrix(kappa) * self.d1)
    }
}

/// Initial state, covariances, parameters and options of a [`WkiFilter`].
#[derive(Debug, Clone, PartialEq)]
pub struct WkiSettings {
    /// Fixed parameters `pp`.
    pub parameters: WkiParameters,
    /// Initial state `x0`.
    pub initial_state: WkiState,
    /// Covariances `P0, Q, R, Q_base, R_base`.
    pub covariances: EkfCovariances<STATE_DIM, INPUT_DIM, RESIDUAL_DIM>,
    /// EKF options.
    pub options: EkfOptions,
}

impl Default for WkiSettings {
    /// The reference settings of docs/estimators.md#state and 1.7 (`TAWE_EKFParam.m`):
    ///
    /// * `x0`: `μ0 = [1, 0, 0, 0]`, every other state 0; `pp = [1, 1, 1, 0, 0.004]`;
    /// * `P0 = 1e-6 I17`;
    /// * `Q = 1e-6 I7` (input noise mapped by `F_v`), `R = 1e-6 I7` (mapped by `H_w`);
    /// * `Q_base = 1e-10 I17` with 1e-8 on states 1-5 (μ0 and c_w);
    /// * `R_base = 1e-6 I8` with 1 on the anti-drift rows 6-8;
    /// * plain (non-symmetrised) covariance update.
    fn default() -> Self {
        let mut initial_state = WkiState::zeros();
        initial_state[MU0] = 1.0;
        let mut q_base = WkiCovariance::identity() * 1e-10;
        for i in 0..5 {
            q_base[(i, i)] = 1e-8;
        }
        let mut r_base = SMatrix::<f64, RESIDUAL_DIM, RESIDUAL_DIM>::identity() * 1e-6;
        for i in 5..8 {
            r_base[(i, i)] = 1.0;
        }
        Self {
            parameters: WkiParameters::default(),
            initial_state,
            covariances: EkfCovariances {
                p0: WkiCovariance::identity() * 1e-6,
                q: SMatrix::identity() * 1e-6,
                r: SMatrix::identity() * 1e-6,
                q_base,
                r_base,
            },
            options: EkfOptions::default(),
        }
    }
}

/// The WKI extended Kalman filter with the accessors and controller outputs of docs/estimators.md#controller-outputs.
#[derive(Debug, Clone)]
pub struct WkiFilter {
    ekf: WkiEkf,
}

impl WkiFilter {
    /// Filter from validated settings.
    pub fn new(settings: &WkiSettings) -> Result<Self, WkiError> {
        let model = WkiModel::new(settings.parameters)?;
        let ekf = Ekf::new(
            model,
            settings.initial_state,
            settings.covariances.clone(),
            settings.options,
        )?;
        Ok(Self { ekf })
    }

    /// Filter with the reference settings of docs/estimators.md#covariances ([`WkiSettings::default`]).
    pub fn with_reference_settings() -> Result<Self, WkiError> {
        Self::new(&WkiSettings::default())
    }

    /// One EKF step (docs/estimators.md#step) with the measurement `u = [q_AB; d_AB]`; returns the prior
    /// residual. Allocation-free; on error the filter is unchanged.
    pub fn step(&mut self, u: &WkiInput) -> Result<&WkiResidual, WkiError> {
        Ok(self.ekf.step(u)?)
    }

    /// Restores a stored posterior state and covariance (docs/estimators.md#warm-up control runs).
    pub fn set_state(&mut self, x: WkiState, p: WkiCovariance) -> Result<(), WkiError> {
        Ok(self.ekf.set_state(x, p)?)
    }

    /// The underlying generic filter.
    pub fn ekf(&self) -> &WkiEkf {
        &self.ekf
    }

    /// Posterior state `x⁺`.
    pub fn state(&self) -> &WkiState {
        self.ekf.state()
    }

    /// Posterior covariance `P⁺`.
    pub fn covariance(&self) -> &WkiCovariance {
        self.ekf.covariance()
    }

    /// Prior residual of the last step.
    pub fn residual(&self) -> &WkiResidual {
        self.ekf.residual()
    }

    /// Alignment quaternion `μ0` (states 1-4).
    pub fn mu0(&self) -> Vector4<f64> {
        mu0_of(self.state())
    }

    /// `E(μ0)`: the Euler vector [roll, pitch, yaw] of the alignment, written into the
    /// controller's wrist base-orientation slots (docs/estimators.md#controller-outputs).
    pub fn alignment_euler(&self) -> Vector3<f64> {
        euler_from_quaternion(&self.mu0())
    }

    /// Constraint parameter `c_w` (state 5).
    pub fn c_w(&self) -> f64 {
        self.state()[C_W]
    }

    /// Displacement `d0` forearm IMU → wrist centre, frame A, m (states 6-8).
    pub fn d0(&self) -> Vector3<f64> {
        vector3_at(self.state(), D0)
    }

    /// Displacement `d1` wrist centre → hand IMU, hand frame, m (states 9-11).
    pub fn d1(&self) -> Vector3<f64> {
        vector3_at(self.state(), D1)
    }

    /// Wrist angles `κ = [FE, SP, RUD]`, rad (states 12-14).
    pub fn kappa(&self) -> Vector3<f64> {
        vector3_at(self.state(), KAPPA)
    }

    /// Running integral `K` of κ, rad·s (states 15-17).
    pub fn kappa_integral(&self) -> Vector3<f64> {
        vector3_at(self.state(), KAPPA_INTEGRAL)
    }

    /// Estimated wrist angles in multibody order, `q̂1 = [θ_RUD, θ_FE, θ_SP] = [κ3, κ1, κ2]`
    /// (docs/estimators.md#controller-outputs).
    pub fn wrist_angles(&self) -> Vector3<f64> {
        kappa_to_q1(&self.kappa())
    }

    /// Estimated wrist rates in multibody order, `q̂̇1 = [κ̇3, κ̇1, κ̇2]` with
    /// `κ̇ = T(κ̂) ω_B` (docs/estimators.md#controller-outputs), from the hand IMU's angular velocity `ω_B` expressed
    /// in its own frame (see [`crate::imu::hand_body_rate`]).
    pub fn wrist_rates(
        &self,
        hand_angular_velocity: &Vector3<f64>,
    ) -> Result<Vector3<f64>, WkiError> {
        if let Some((index, &value)) = hand_angular_velocity
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(WkiError::RateNotFinite { index, value });
        }
        let kappa_rate = euler_rate_matrix(&self.kappa())? * hand_angular_velocity;
        Ok(kappa_to_q1(&kappa_rate))
    }

    /// Gradient of Eq. 25 at the estimate in q1 order, `[∂r_w/∂θ_RUD, ∂r_w/∂θ_FE,
    /// ∂r_w/∂θ_SP]`, with the given `c_w` (docs/estimators.md#controller-outputs: pass [`WkiFilter::c_w`] for the
    /// paper's intent, or `Δt` to reproduce departure EST-D3).
    pub fn sp_constraint_gradient_q1(&self, c_w: f64) -> Vector3<f64> {
        kappa_to_q1(&sp_constraint_gradient(&self.kappa(), c_w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_rng::TestRng;

    /// A random state with a non-unit μ0 near the wrist's working range.
    fn random_state(rng: &mut TestRng) -> WkiState {
        let mut x = WkiState::zeros();
        let mu0 = Vector4::new(
            1.0 + 0.2 * rng.next(),
            rng.next() * 0.3,
            rng.next() * 0.3,
            rng.next() * 0.3,
        );
        x.fixed_rows_mut::<4>(MU0).copy_from(&mu0);
        x[C_W] = 0.5 + 0.3 * rng.next();
        for i in 0..6 {
            x[D0 + i] = 0.07 * rng.next();
        }
        for i in 0..3 {
            x[KAPPA + i] = 0.6 * rng.next();
            x[KAPPA_INTEGRAL + i] = 0.2 * rng.next();
        }
        x
    }

    fn random_input(rng: &mut TestRng) -> WkiInput {
        let q = Vector4::new(1.0, rng.next() * 0.4, rng.next() * 0.4, rng.next() * 0.4).normalize();
        let mut u = WkiInput::zeros();
        u.fixed_rows_mut::<4>(0).copy_from(&q);
        for i in 0..3 {
            u[4 + i] = 0.08 * rng.next();
        }
        u
    }

    fn model() -> WkiModel {
        WkiModel::new(WkiParameters {
            anti_drift_weights: [1.0, 0.7, 1.3],
            time: 0.0,
            dt: 0.004,
        })
        .unwrap()
    }

    #[test]
    fn jacobians_are_zero_outside_the_declared_structure() {
        let model = model();
        let structure = model.jacobian_structure();
        assert_eq!(structure.f_x.count(), 11 + 3 + 6 * 4);
        assert_eq!(structure.f_v.count(), 6 * 4);
        assert_eq!(structure.h_x.count(), 44);
        assert_eq!(structure.h_w.count(), 3);
        let mut rng = TestRng(13);
        // Entries written by the model (NaN-filled outputs: every written entry is finite).
        let mut f_x = SMatrix::from_element(f64::NAN);
        let mut f_v = SMatrix::from_element(f64::NAN);
        let mut h_x = SMatrix::from_element(f64::NAN);
        let mut h_w = SMatrix::from_element(f64::NAN);
        let x = random_state(&mut rng);
        let u = random_input(&mut rng);
        model.predict_jacobians(&x, &u, &mut f_x, &mut f_v).unwrap();
        model.observe_jacobians(&x, &u, &mut h_x, &mut h_w).unwrap();
        let inside = |pattern: &[usize], j: usize| pattern.contains(&j);
        for i in 0..STATE_DIM {
            for j in 0..STATE_DIM {
                let written = !f_x[(i, j)].is_nan();
                assert_eq!(written, inside(structure.f_x.row(i), j), "F_x({i},{j})");
            }
            for j in 0..INPUT_DIM {
                assert_eq!(
                    !f_v[(i, j)].is_nan(),
                    inside(structure.f_v.row(i), j),
                    "F_v({i},{j})"
                );
            }
        }
        for i in 0..RESIDUAL_DIM {
            for j in 0..STATE_DIM {
                // The identity block on d0 is written whole, its off-diagonal zeros included.
                let d0_block = (1..4).contains(&i) && (D0..D0 + 3).contains(&j);
                let written = !h_x[(i, j)].is_nan();
                assert_eq!(
                    written,
                    inside(structure.h_x.row(i), j) || d0_block,
                    "H_x({i},{j})"
                );
                if d0_block && !inside(structure.h_x.row(i), j) {
                    assert_eq!(h_x[(i, j)], 0.0);
                }
            }
            for j in 0..INPUT_DIM {
                assert_eq!(
                    !h_w[(i, j)].is_nan(),
                    inside(structure.h_w.row(i), j),
                    "H_w({i},{j})"
                );
            }
        }
        // Over many states and inputs, from zero-filled outputs: no non-zero outside (the
        // prediction Jacobians fail at the Euler singularity; such draws are left out).
        let mut checked = 0;
        for _ in 0..200 {
            let x = random_state(&mut rng);
            let u = random_input(&mut rng);
            let (mut f_x, mut f_v) = (SMatrix::zeros(), SMatrix::zeros());
            let (mut h_x, mut h_w) = (SMatrix::zeros(), SMatrix::zeros());
            if model.predict_jacobians(&x, &u, &mut f_x, &mut f_v).is_err() {
                continue;
            }
            checked += 1;
            model.observe_jacobians(&x, &u, &mut h_x, &mut h_w).unwrap();
            let mut within = structure.clone();
            within.f_x.update_within(&f_x, &structure.f_x);
            within.f_v.update_within(&f_v, &structure.f_v);
            within.h_x.update_within(&h_x, &structure.h_x);
            within.h_w.update_within(&h_w, &structure.h_w);
            assert_eq!(within.f_x, RowPattern::of(&f_x));
            assert_eq!(within.f_v, RowPattern::of(&f_v));
            assert_eq!(within.h_x, RowPattern::of(&h_x));
            assert_eq!(within.h_w, RowPattern::of(&h_w));
        }
        assert!(checked > 150, "{checked} draws checked");
    }

    #[test]
    fn prediction_jacobians_match_central_differences() {
        let model = model();
        let mut rng = TestRng(11);
        let h = 1e-6;
        for _ in 0..30 {
            let x = random_state(&mut rng);
            let u = random_input(&mut rng);
            let mut f_x = SMatrix::zeros();
            let mut f_v = SMatrix::zeros();
            model.predict_jacobians(&x, &u, &mut f_x, &mut f_v).unwrap();
            for j in 0..STATE_DIM {
                let mut plus = x;
                let mut minus = x;
                plus[j] += h;
                minus[j] -= h;
                let numeric = (model.predict(&plus, &u).unwrap()
                    - model.predict(&minus, &u).unwrap())
                    / (2.0 * h);
                for i in 0..STATE_DIM {
                    assert!(
                        (numeric[i] - f_x[(i, j)]).abs() < 1e-8 * (1.0 + f_x[(i, j)].abs()),
                        "F_x({i},{j}): {} vs {}",
                        numeric[i],
                        f_x[(i, j)]
                    );
                }
            }
            for j in 0..INPUT_DIM {
                let mut plus = u;
                let mut minus = u;
                plus[j] += h;
                minus[j] -= h;
                let numeric = (model.predict(&x, &plus).unwrap()
                    - model.predict(&x, &minus).unwrap())
                    / (2.0 * h);
                for i in 0..STATE_DIM {
                    assert!(
                        (numeric[i] - f_v[(i, j)]).abs() < 1e-8 * (1.0 + f_v[(i, j)].abs()),
                        "F_v({i},{j})"
                    );
                }
            }
        }
    }

    #[test]
    fn observation_jacobians_match_central_differences() {
        let model = model();
        let mut rng = TestRng(12);
        let h = 1e-6;
        for _ in 0..30 {
            let x = random_state(&mut rng);
            let u = random_input(&mut rng);
            let mut h_x = SMatrix::zeros();
            let mut h_w = SMatrix::zeros();
            model.observe_jacobians(&x, &u, &mut h_x, &mut h_w).unwrap();
            for j in 0..STATE_DIM {
                let mut plus = x;
                let mut minus = x;
                plus[j] += h;
                minus[j] -= h;
                let numeric = (model.observe(&plus, &u).unwrap()
                    - model.observe(&minus, &u).unwrap())
                    / (2.0 * h);
                for i in 0..RESIDUAL_DIM {
                    assert!(
                        (numeric[i] - h_x[(i, j)]).abs() < 1e-8 * (1.0 + h_x[(i, j)].abs()),
                        "H_x({i},{j}): {} vs {}",
                        numeric[i],
                        h_x[(i, j)]
                    );
                }
            }
            for j in 0..INPUT_DIM {
                let mut plus = u;
                let mut minus = u;
                plus[j] += h;
                minus[j] -= h;
                let numeric = (model.observe(&x, &plus).unwrap()
                    - model.observe(&x, &minus).unwrap())
                    / (2.0 * h);
                for i in 0..RESIDUAL_DIM {
                    assert!((numeric[i] - h_w[(i, j)]).abs() < 1e-8, "H_w({i},{j})");
                }
            }
        }
    }

    #[test]
    fn jacobian_sparsity_matches_the_recovered_functions() {
        let model = model();
        let mut rng = TestRng(13);
        let x = random_state(&mut rng);
        let u = random_input(&mut rng);
        let mut f_x = SMatrix::zeros();
        let mut f_v = SMatrix::zeros();
        let mut h_x = SMatrix::zeros();
        let mut h_w = SMatrix::zeros();
        model.predict_jacobians(&x, &u, &mut f_x, &mut f_v).unwrap();
        model.observe_jacobians(&x, &u, &mut h_x, &mut h_w).unwrap();
        let count = |values: &[f64]| values.iter().filter(|v| **v != 0.0).count();
        assert_eq!(count(f_x.as_slice()), 38);
        assert_eq!(count(h_x.as_slice()), 44);
        assert_eq!(count(h_w.as_slice()), 3);
        assert_eq!(count(f_v.as_slice()), 24);
    }

    #[test]
    fn model_reproduces_true_geometry_with_zero_residual() {
        // With the true geometry and a measurement generated from it, the prediction
        // recovers κ and the displacement/norm residuals vanish.
        let geometry = WristGeometry::reference_true();
        let kappa = Vector3::new(0.3, -0.05, -0.2);
        let mut u = WkiInput::zeros();
        u.fixed_rows_mut::<4>(0)
            .copy_from(&geometry.relative_rotation(&kappa));
        u.fixed_rows_mut::<3>(4)
            .copy_from(&geometry.relative_displacement(&kappa));
        let mut x = WkiState::zeros();
        x.fixed_rows_mut::<4>(MU0).copy_from(&geometry.mu0);
        x.fixed_rows_mut::<3>(D0).copy_from(&geometry.d0);
        x.fixed_rows_mut::<3>(D1).copy_from(&geometry.d1);
        let model = WkiModel::new(WkiParameters::default()).unwrap();
        let prior = model.predict(&x, &u).unwrap();
        assert!((vector3_at(&prior, KAPPA) - kappa).norm() < 1e-14);
        assert!((vector3_at(&prior, KAPPA_INTEGRAL) - kappa * 0.004).norm() < 1e-16);
        let y = model.observe(&prior, &u).unwrap();
        for i in 1..5 {
            assert!(y[i].abs() < 1e-15, "row {i}: {}", y[i]);
        }
    }

    #[test]
    fn true_geometry_matches_spec_numbers() {
        let geometry = WristGeometry::reference_true();
        let d1_mm = geometry.d1 * 1e3;
        assert!((d1_mm - Vector3::new(-1.01, 61.99, 27.98)).amax() < 0.005);
        let euler = euler_from_quaternion(&geometry.mu0);
        let expected = Vector3::new(-10.0f64, 15.0, 5.0).map(f64::to_radians);
        assert!((euler - expected).norm() < 1e-14);
    }

    #[test]
    fn post_processing_normalises_mu0_only() {
        let model = model();
        let mut rng = TestRng(14);
        let x = random_state(&mut rng);
        let mut processed = x;
        model.post_process(&mut processed).unwrap();
        assert!((mu0_of(&processed).norm() - 1.0).abs() < 1e-15);
        assert!((mu0_of(&processed) - mu0_of(&x).normalize()).norm() < 1e-15);
        assert_eq!(processed.rows(4, 13), x.rows(4, 13));
        let mut zero = WkiState::zeros();
        assert!(model.post_process(&mut zero).is_err());
    }

    #[test]
    fn sp_constraint_is_minus_y_component_plus_coupling() {
        let mut rng = TestRng(15);
        for _ in 0..20 {
            let kappa = Vector3::new(rng.next(), rng.next(), rng.next()) * 0.8;
            let c_w = rng.next();
            let q = quaternion_from_euler(&kappa);
            let expected = -q[2] + c_w * (0.5 * kappa[0]).sin() * (0.5 * kappa[2]).sin();
            assert!((sp_constraint(&kappa, c_w) - expected).abs() < 1e-15);
            let q1 = kappa_to_q1(&kappa);
            assert_eq!(q1_to_kappa(&q1), kappa);
            let g = sp_constraint_gradient(&kappa, c_w);
            let g_q1 = sp_constraint_gradient_q1(&q1, c_w);
            assert_eq!(g_q1, Vector3::new(g[2], g[0], g[1]));
        }
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let mut parameters = WkiParameters {
            dt: 0.0,
            ..WkiParameters::default()
        };
        let error = WkiModel::new(parameters).unwrap_err();
        assert!(error.to_string().contains("dt"), "{error}");
        parameters.dt = 0.004;
        parameters.anti_drift_weights[1] = f64::NAN;
        assert!(WkiModel::new(parameters).is_err());
        assert_eq!(
            WkiParameters::from_vector([1.0, 1.0, 1.0, 0.0, 0.004]),
            WkiParameters::default()
        );
        assert_eq!(
            WkiParameters::default().to_vector(),
            [1.0, 1.0, 1.0, 0.0, 0.004]
        );
    }

    #[test]
    fn wrist_outputs_are_reordered_and_rates_use_the_euler_rate_matrix() {
        let mut filter = WkiFilter::with_reference_settings().unwrap();
        let mut x = *filter.state();
        x[KAPPA] = 0.2;
        x[KAPPA + 1] = -0.1;
        x[KAPPA + 2] = 0.3;
        let p = *filter.covariance();
        filter.set_state(x, p).unwrap();
        assert_eq!(filter.wrist_angles(), Vector3::new(0.3, 0.2, -0.1));
        let omega = Vector3::new(0.5, -0.4, 0.9);
        let rates = filter.wrist_rates(&omega).unwrap();
        let expected = euler_rate_matrix(&filter.kappa()).unwrap() * omega;
        assert_eq!(rates, Vector3::new(expected[2], expected[0], expected[1]));
        assert!(filter
            .wrist_rates(&Vector3::new(f64::NAN, 0.0, 0.0))
            .is_err());
        // Near SP = 90°: an error, not NaN.
        x[KAPPA + 1] = std::f64::consts::FRAC_PI_2;
        filter.set_state(x, p).unwrap();
        assert!(matches!(
            filter.wrist_rates(&omega),
            Err(WkiError::Singularity(_))
        ));
    }
}
