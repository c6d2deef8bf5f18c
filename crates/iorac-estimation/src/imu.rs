//! Simulated relative IMU measurements `u = [q_AB; d_AB]` of the WKI filter
//! (docs/estimators.md#imu) and the hand IMU's body angular velocity (docs/estimators.md#controller-outputs).
//!
//! From the true world poses of the forearm IMU A (`p_A`, `q_A`) and the hand IMU B
//! (`p_B`, `q_B`) and a noise sample `n = [n_d; n_e]`:
//!
//! * `d_AB = Rq(q_A)ᵀ (p_B - p_A) + n_d` (m, frame A);
//! * `q_AB = Q(E(q_A* ⊗ q_B) + n_e)` (the noise is added to the Euler angles, rad).

use nalgebra::{SVector, Vector3, Vector4, Vector6};
use thiserror::Error;

use crate::quaternion::{
    conjugate, euler_from_quaternion, hamilton_product, quaternion_from_euler, rotation_matrix,
};
use crate::wki::WristGeometry;

/// Largest accepted deviation `| |q| - 1 |` of a pose quaternion.
pub const UNIT_NORM_TOLERANCE: f64 = 1e-6;

/// Errors of the measurement simulation.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ImuError {
    /// A pose, noise or rate entry is NaN or infinite.
    #[error("IMU {what} entry {index} is {value}; it must be finite")]
    NotFinite {
        /// Which quantity.
        what: &'static str,
        /// Index of the entry (0-based).
        index: usize,
        /// The entry.
        value: f64,
    },
    /// A pose quaternion is not of unit norm.
    #[error(
        "IMU {what} has norm {norm}; a pose orientation must be a unit quaternion \
         (| |q| - 1 | <= {UNIT_NORM_TOLERANCE:e})"
    )]
    NotUnit {
        /// Which quaternion.
        what: &'static str,
        /// Its norm.
        norm: f64,
    },
}

/// World pose of an IMU frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuPose {
    /// Position of the frame origin in the world frame (m).
    pub position: Vector3<f64>,
    /// Orientation as a unit quaternion `[w, x, y, z]` (frame → world).
    pub orientation: Vector4<f64>,
}

impl ImuPose {
    /// Checks that the position is finite and the orientation a finite unit quaternion.
    pub fn validate(&self, name: &'static str) -> Result<(), ImuError> {
        check_finite(name, self.position.as_slice())?;
        check_finite(name, self.orientation.as_slice())?;
        let norm = self.orientation.norm();
        if (norm - 1.0).abs() > UNIT_NORM_TOLERANCE {
            return Err(ImuError::NotUnit { what: name, norm });
        }
        Ok(())
    }
}

fn check_finite(what: &'static str, values: &[f64]) -> Result<(), ImuError> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(ImuError::NotFinite { what, index, value }),
        None => Ok(()),
    }
}

/// Measurement `u = [q_AB; d_AB]` of docs/estimators.md#imu from the true poses of the forearm IMU
/// (`forearm`, A) and the hand IMU (`hand`, B) and the noise sample
/// `noise = [n_d (m, 3); n_e (rad, 3)]`.
pub fn relative_measurement(
    forearm: &ImuPose,
    hand: &ImuPose,
    noise: &Vector6<f64>,
) -> Result<SVector<f64, 7>, ImuError> {
    forearm.validate("forearm pose")?;
    hand.validate("hand pose")?;
    check_finite("noise sample", noise.as_slice())?;
    let displacement = rotation_matrix(&forearm.orientation).transpose()
        * (hand.position - forearm.position)
        + Vector3::new(noise[0], noise[1], noise[2]);
    let relative = hamilton_product(&conjugate(&forearm.orientation), &hand.orientation);
    let euler = euler_from_quaternion(&relative) + Vector3::new(noise[3], noise[4], noise[5]);
    let rotation = quaternion_from_euler(&euler);
    Ok(SVector::<f64, 7>::from_column_slice(&[
        rotation[0],
        rotation[1],
        rotation[2],
        rotation[3],
        displacement[0],
        displacement[1],
        displacement[2],
    ]))
}

/// True world pose of the hand IMU for a forearm IMU pose, wrist geometry and wrist
/// angles `κ = [FE, SP, RUD]`: `q_B = q_A ⊗ μ0 ⊗ Q(κ)`,
/// `p_B = p_A + Rq(q_A) (d0 + Rq(μ0) R(κ) d1)` (supplement Eqs. 26-27).
pub fn hand_pose(forearm: &ImuPose, geometry: &WristGeometry, kappa: &Vector3<f64>) -> ImuPose {
    ImuPose {
        position: forearm.position
            + rotation_matrix(&forearm.orientation) * geometry.relative_displacement(kappa),
        orientation: hamilton_product(&forearm.orientation, &geometry.relative_rotation(kappa)),
    }
}

/// Hand IMU angular velocity in its own frame, `ω_B = Rq(q_B)ᵀ ω_B,world` (docs/estimators.md#controller-outputs).
pub fn hand_body_rate(
    hand_orientation: &Vector4<f64>,
    angular_velocity_world: &Vector3<f64>,
) -> Vector3<f64> {
    rotation_matrix(hand_orientation).transpose() * angular_velocity_world
}

/// The world pose of the IMU at frame `frame` of a multibody model at configuration `q`:
/// the frame's position (from `data`, whose placements must be current for `q`, e.g. after
/// [`iorac_dynamics::forward_kinematics`]) and its chain-propagated orientation quaternion.
pub fn frame_imu_pose(
    model: &iorac_dynamics::Model,
    data: &iorac_dynamics::Data,
    q: &[f64],
    frame: usize,
) -> Result<ImuPose, iorac_dynamics::DynamicsError> {
    let p = iorac_dynamics::frame_pose(model, data, frame)?;
    let mu = iorac_dynamics::frame_quaternion(model, q, frame)?;
    Ok(ImuPose {
        position: p.translation,
        orientation: Vector4::new(mu[0], mu[1], mu[2], mu[3]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quaternion::{angle_between, euler_rate_matrix};

    fn forearm() -> ImuPose {
        ImuPose {
            position: Vector3::new(0.12, -0.3, 0.85),
            orientation: quaternion_from_euler(&Vector3::new(0.4, -0.2, 1.1)),
        }
    }

    #[test]
    fn noise_free_measurement_equals_the_model_structure() {
        let geometry = WristGeometry::reference_true();
        let kappa = Vector3::new(0.35, -0.04, -0.25);
        let hand = hand_pose(&forearm(), &geometry, &kappa);
        let u = relative_measurement(&forearm(), &hand, &Vector6::zeros()).unwrap();
        let q_ab = Vector4::new(u[0], u[1], u[2], u[3]);
        let d_ab = Vector3::new(u[4], u[5], u[6]);
        assert!(angle_between(&q_ab, &geometry.relative_rotation(&kappa)) < 1e-7);
        assert!((q_ab.norm() - 1.0).abs() < 1e-15);
        assert!((d_ab - geometry.relative_displacement(&kappa)).norm() < 1e-15);
    }

    #[test]
    fn noise_enters_displacement_additively_and_euler_angles_additively() {
        let geometry = WristGeometry::reference_true();
        let kappa = Vector3::new(0.1, 0.02, 0.3);
        let hand = hand_pose(&forearm(), &geometry, &kappa);
        let noise = Vector6::new(1e-4, -2e-4, 3e-4, 1e-3, -2e-3, 0.5e-3);
        let clean = relative_measurement(&forearm(), &hand, &Vector6::zeros()).unwrap();
        let noisy = relative_measurement(&forearm(), &hand, &noise).unwrap();
        for i in 0..3 {
            assert!((noisy[4 + i] - clean[4 + i] - noise[i]).abs() < 1e-15);
        }
        let euler_clean =
            euler_from_quaternion(&Vector4::new(clean[0], clean[1], clean[2], clean[3]));
        let euler_noisy =
            euler_from_quaternion(&Vector4::new(noisy[0], noisy[1], noisy[2], noisy[3]));
        assert!(
            (euler_noisy - euler_clean - Vector3::new(noise[3], noise[4], noise[5])).norm() < 1e-14
        );
    }

    #[test]
    fn invalid_poses_are_rejected() {
        let mut bad = forearm();
        bad.orientation *= 1.01;
        let error = relative_measurement(&bad, &forearm(), &Vector6::zeros()).unwrap_err();
        assert!(matches!(error, ImuError::NotUnit { .. }), "{error}");
        let mut nan = forearm();
        nan.position[1] = f64::NAN;
        assert!(relative_measurement(&forearm(), &nan, &Vector6::zeros()).is_err());
        let noise = Vector6::new(0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0);
        assert!(relative_measurement(&forearm(), &forearm(), &noise).is_err());
    }

    #[test]
    fn body_rate_through_euler_rate_matrix_gives_wrist_angle_rates() {
        // With a fixed forearm the hand's body rate is the wrist's relative body rate, and
        // T(κ) ω_B = κ̇ (docs/estimators.md#controller-outputs).
        let geometry = WristGeometry::reference_true();
        let kappa = Vector3::new(0.3, -0.1, 0.2);
        let kappa_rate = Vector3::new(0.7, -0.3, 1.1);
        let h = 1e-6;
        let q_plus = hand_pose(&forearm(), &geometry, &(kappa + kappa_rate * h)).orientation;
        let q_minus = hand_pose(&forearm(), &geometry, &(kappa - kappa_rate * h)).orientation;
        let r_dot = (rotation_matrix(&q_plus) - rotation_matrix(&q_minus)) / (2.0 * h);
        let q_b = hand_pose(&forearm(), &geometry, &kappa).orientation;
        let omega_world_skew = r_dot * rotation_matrix(&q_b).transpose();
        let omega_world = Vector3::new(
            omega_world_skew[(2, 1)],
            omega_world_skew[(0, 2)],
            omega_world_skew[(1, 0)],
        );
        let omega_body = hand_body_rate(&q_b, &omega_world);
        let recovered = euler_rate_matrix(&kappa).unwrap() * omega_body;
        assert!((recovered - kappa_rate).norm() < 1e-8);
    }
}
