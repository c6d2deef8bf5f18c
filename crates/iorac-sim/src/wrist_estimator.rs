//! The estimator stage of a run: two simulated IMUs on the plant (forearm side A, hand side
//! B) and the wrist-identification filter (supplement Eqs. 25-27; see docs/estimators.md).
//! At a control instant the IMU poses of the true state plus the noise sample form the
//! filter input `u = [q_AB; d_AB]`; after the filter step the estimate hands the
//! controller the wrist angles and rates, the identified geometry (`mu0`, `d0`, `d1`) and
//! the coupling gain `c_w`. Allocation-free after construction.

use iorac_dynamics::{frame_velocity, Data, DynamicsError, Model};
use iorac_estimation::imu::{frame_imu_pose, hand_body_rate, relative_measurement, ImuError};
use iorac_estimation::quaternion::{angle_between, euler_from_quaternion};
use iorac_estimation::wki::{
    WkiCovariance, WkiError, WkiFilter, WkiInput, WkiState, WristGeometry,
};
use nalgebra::{Vector3, Vector6};

use crate::error::SimError;
use crate::scenario::description::EstimatorDescription;
use crate::scenario::file::CouplingGainSpec;
use crate::signals::MultiSine;

/// Errors of the estimator stage.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// The plant's kinematics failed.
    #[error("IMU simulation: {0}")]
    Dynamics(#[from] DynamicsError),
    /// A simulated IMU measurement could not be formed.
    #[error("IMU simulation: {0}")]
    Imu(#[from] ImuError),
    /// The filter failed.
    #[error("wrist-identification filter: {0}")]
    Filter(#[from] WkiError),
    /// A noise signal failed.
    #[error("measurement noise: {0}")]
    Noise(#[from] SimError),
}

/// What the estimator gives the controller at a control instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WristEstimate {
    /// Wrist angles `[rud, fe, sp]` (rad).
    pub angles: [f64; 3],
    /// Wrist rates `[rud, fe, sp]` (rad/s).
    pub rates: [f64; 3],
    /// Identified geometry.
    pub geometry: WristGeometry,
    /// `c_w` for the controller's coupling row (the estimate, or the filter step).
    pub coupling_gain: f64,
}

/// Identification quality against the plant's true geometry.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct IdentificationQuality {
    /// Time of the evaluation (s, in its phase).
    pub t: f64,
    /// `E(mu0_hat) - E(mu0)` (deg; roll, pitch, yaw).
    pub mu0_euler_error_deg: [f64; 3],
    /// Rotation angle between `mu0_hat` and `mu0` (deg).
    pub mu0_angle_error_deg: f64,
    /// `|d0_hat - d0|` (mm).
    pub d0_error_mm: f64,
    /// `|d1_hat - d1|` (mm).
    pub d1_error_mm: f64,
    /// The filter's `c_w`.
    pub c_w: f64,
}

/// A stored filter state (after a warm-up).
#[derive(Clone, Debug)]
pub struct FilterState {
    /// Posterior state.
    pub state: WkiState,
    /// Posterior covariance.
    pub covariance: WkiCovariance,
    /// Quality at that point.
    pub quality: IdentificationQuality,
}

/// The estimator stage (module doc).
#[derive(Clone, Debug)]
pub struct WristEstimator {
    filter: WkiFilter,
    truth: WristGeometry,
    forearm_imu: usize,
    hand_imu: usize,
    coupling_gain: CouplingGainSpec,
    filter_step: f64,
    noise: Vec<MultiSine>,
    noise_rows: [f64; 6],
    data: Data,
}

impl WristEstimator {
    /// The stage of `description` for the plant `plant`, its filter at the initial settings
    /// or at `restored` (a warm-up's end).
    pub fn new(
        description: &EstimatorDescription,
        plant: &Model,
        restored: Option<&FilterState>,
    ) -> Result<Self, EstimatorError> {
        let mut filter = WkiFilter::new(&description.settings)?;
        if let Some(s) = restored {
            filter.set_state(s.state, s.covariance)?;
        }
        Ok(Self {
            filter,
            truth: description.truth,
            forearm_imu: description.forearm_imu,
            hand_imu: description.hand_imu,
            coupling_gain: description.coupling_gain,
            filter_step: description.settings.parameters.dt,
            noise: description.noise.clone(),
            noise_rows: [0.0; 6],
            data: Data::new(plant),
        })
    }

    /// The measurement-noise sample at time `t` (zeros without noise signals).
    pub fn noise_at(&mut self, t: f64) -> Result<Vector6<f64>, EstimatorError> {
        let mut start = 0;
        for s in &self.noise {
            let d = s.dims();
            s.eval_value(t, &mut self.noise_rows[start..start + d])?;
            start += d;
        }
        Ok(Vector6::from_column_slice(&self.noise_rows))
    }

    /// The filter input of the true plant state `(q, qdot)` with the noise sample `noise`,
    /// and the hand IMU's angular velocity in its own frame.
    pub fn measure(
        &mut self,
        plant: &Model,
        q: &[f64],
        qdot: &[f64],
        noise: &Vector6<f64>,
    ) -> Result<(WkiInput, Vector3<f64>), EstimatorError> {
        iorac_dynamics::forward_kinematics(plant, &mut self.data, q)?;
        let forearm = frame_imu_pose(plant, &self.data, q, self.forearm_imu)?;
        let hand = frame_imu_pose(plant, &self.data, q, self.hand_imu)?;
        let u = relative_measurement(&forearm, &hand, noise)?;
        let (_, omega) = frame_velocity(plant, &mut self.data, q, qdot, self.hand_imu)?;
        Ok((u, hand_body_rate(&hand.orientation, &omega)))
    }

    /// One filter step with input `u` (the warm-up uses only this).
    pub fn update(&mut self, u: &WkiInput) -> Result<(), EstimatorError> {
        self.filter.step(u)?;
        Ok(())
    }

    /// The estimate after the last step, with the hand IMU's body rate `body_rate`.
    pub fn estimate(&self, body_rate: &Vector3<f64>) -> Result<WristEstimate, EstimatorError> {
        let f = &self.filter;
        let angles = f.wrist_angles();
        let rates = f.wrist_rates(body_rate)?;
        Ok(WristEstimate {
            angles: [angles[0], angles[1], angles[2]],
            rates: [rates[0], rates[1], rates[2]],
            geometry: self.geometry(),
            coupling_gain: self.coupling_gain(),
        })
    }

    /// The identified geometry.
    pub fn geometry(&self) -> WristGeometry {
        WristGeometry {
            mu0: self.filter.mu0(),
            d0: self.filter.d0(),
            d1: self.filter.d1(),
        }
    }

    /// `c_w` for the controller's coupling row.
    pub fn coupling_gain(&self) -> f64 {
        match self.coupling_gain {
            CouplingGainSpec::Estimate => self.filter.c_w(),
            CouplingGainSpec::FilterStep => self.filter_step,
        }
    }

    /// The quality of the current estimate at time `t` against the plant's geometry.
    pub fn quality(&self, t: f64) -> IdentificationQuality {
        let f = &self.filter;
        let e_hat = euler_from_quaternion(&f.mu0());
        let e_true = euler_from_quaternion(&self.truth.mu0);
        let d = (e_hat - e_true).map(f64::to_degrees);
        IdentificationQuality {
            t,
            mu0_euler_error_deg: [d[0], d[1], d[2]],
            mu0_angle_error_deg: angle_between(&f.mu0(), &self.truth.mu0).to_degrees(),
            d0_error_mm: (f.d0() - self.truth.d0).norm() * 1e3,
            d1_error_mm: (f.d1() - self.truth.d1).norm() * 1e3,
            c_w: f.c_w(),
        }
    }

    /// The filter's state, covariance and quality at time `t` (to restore later).
    pub fn stored(&self, t: f64) -> FilterState {
        FilterState {
            state: *self.filter.state(),
            covariance: *self.filter.covariance(),
            quality: self.quality(t),
        }
    }
}
