//! iorac-estimation: state estimation for exoskeleton control, the wrist kinematic
//! identification (WKI) extended Kalman filter (paper Sec. IV-B, supplement Eqs. 25-27;
//! docs/estimators.md).
//!
//! * [`quaternion`]: Hamilton product, product matrices, the unit-form rotation matrix,
//!   z-y-x Euler maps `Q(e)`/`E(p)` and their Jacobian, elementary rotations, the
//!   Euler-rate matrix `T(κ)`;
//! * [`ekf`]: a generic, allocation-free EKF step with input-noise and additive
//!   auxiliary covariances, validated covariances and typed errors;
//! * [`sparse`]: products with mostly-zero Jacobians (the EKF's covariance products);
//! * [`wki`]: the 17-state WKI model with analytic Jacobians, the authors' settings and the
//!   controller outputs;
//! * [`imu`]: simulated relative IMU measurements `u = [q_AB; d_AB]`, also from the frames
//!   of a multibody model;
//! * [`wrist_coupling`]: supplement Eq. 25 as a joint-space constraint of a multibody model.
//!
//! ```
//! use iorac_estimation::imu::{hand_pose, relative_measurement, ImuPose};
//! use iorac_estimation::wki::{WkiFilter, WristGeometry};
//! use nalgebra::{Vector3, Vector4, Vector6};
//!
//! let geometry = WristGeometry::reference_true();
//! let forearm = ImuPose { position: Vector3::zeros(), orientation: Vector4::new(1.0, 0.0, 0.0, 0.0) };
//! let mut filter = WkiFilter::with_reference_settings()?;
//! for k in 0..250 {
//!     let t = k as f64 * 0.004;
//!     let kappa = Vector3::new(0.3 * t.sin(), 0.0, 0.2 * (2.0 * t).sin());
//!     let hand = hand_pose(&forearm, &geometry, &kappa);
//!     let u = relative_measurement(&forearm, &hand, &Vector6::zeros())?;
//!     filter.step(&u)?;
//! }
//! let q1_hat = filter.wrist_angles(); // [RUD, FE, SP]
//! assert!(q1_hat.iter().all(|v| v.is_finite()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod ekf;
pub mod imu;
pub mod quaternion;
pub mod sparse;
pub mod wki;
pub mod wrist_coupling;

pub use ekf::{Ekf, EkfCovariances, EkfError, EkfModel, EkfOptions, JacobianStructure, ModelError};
pub use imu::{ImuError, ImuPose};
pub use wki::{WkiError, WkiFilter, WkiModel, WkiParameters, WkiSettings, WristGeometry};

/// Deterministic pseudo-random numbers for the unit tests.
#[cfg(test)]
pub(crate) mod test_rng {
    /// Deterministic pseudo-random numbers in [-1, 1] (splitmix64).
    pub(crate) struct TestRng(pub(crate) u64);

    impl TestRng {
        /// The next number in [-1, 1].
        pub(crate) fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }
}
