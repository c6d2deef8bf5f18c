//! Eq. (15c) and the baselines: the feedback term u_b of IO-RAC (`-c1 R^-1 xi`), of the
//! high-gain PD (`-4 c1 K2 xi`) and of the sliding-mode controller
//! (`-c1 K2 xi - K_S delta(xi)`, supplemental Eqs. 10-12, delta = tanh(c_S z / 2)).

use nalgebra::{DMatrix, DVector};

/// Which feedback term the adaptive controller uses.
#[derive(Clone, Debug, PartialEq)]
pub enum Feedback {
    /// IO-RAC: `u_b = -c1 (J_w^T J_w + K2) xi`.
    IoRac,
    /// PD baseline: `u_b = -4 c1 K2 xi`.
    Pd,
    /// Sliding-mode baseline: `u_b = -c1 K2 xi - K_S delta(xi)`, element-wise smooth sign
    /// `delta(z) = 2 (sigmoid(c_S z) - 1/2) = tanh(c_S z / 2)` (no overflow).
    SlidingMode {
        /// Diagonal of K_S.
        switching_gain: DVector<f64>,
        /// Sharpness c_S of the smooth sign.
        sharpness: f64,
    },
}

impl Feedback {
    /// Writes u_b into `out`. `r_inverse` is J_w^T J_w + K2, `k2` is K2.
    pub(crate) fn apply(
        &self,
        c1: f64,
        r_inverse: &DMatrix<f64>,
        k2: &DMatrix<f64>,
        xi: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        match self {
            Feedback::IoRac => out.gemv(-c1, r_inverse, xi, 0.0),
            Feedback::Pd => out.gemv(-4.0 * c1, k2, xi, 0.0),
            Feedback::SlidingMode {
                switching_gain,
                sharpness,
            } => {
                out.gemv(-c1, k2, xi, 0.0);
                for i in 0..out.len() {
                    out[i] -= switching_gain[i] * (0.5 * sharpness * xi[i]).tanh();
                }
            }
        }
    }

    /// Short name ("iorac", "pd", "smc").
    pub fn name(&self) -> &'static str {
        match self {
            Feedback::IoRac => "iorac",
            Feedback::Pd => "pd",
            Feedback::SlidingMode { .. } => "smc",
        }
    }
}
