//! Eqs. (17)-(19): the Lyapunov function V and the integrand of the cost function J.

use nalgebra::{DMatrix, DVector};

use crate::gains::Gains;

/// Eq. (17) in the form: `V = (xi^T M xi + eps^T K3 eps + p_tilde^T Gamma p_tilde) / 2`
/// with `M` the true inertia matrix and `p_tilde = p_hat - p` (Gamma = (Gamma^-1)^-1).
pub fn lyapunov(
    gains: &Gains,
    inertia: &DMatrix<f64>,
    eps: &DVector<f64>,
    xi: &DVector<f64>,
    p_tilde: &DVector<f64>,
) -> Option<f64> {
    let gamma = gains.gamma_inv.clone().try_inverse()?;
    let v = xi.dot(&(inertia * xi)) + eps.dot(&(&gains.k3 * eps)) + p_tilde.dot(&(gamma * p_tilde));
    Some(0.5 * v)
}

/// Integrand of Eq. (18) with gamma(s) = s^2 (Eq. 13):
/// `z_J1 - c1 c2 |w / c2|^2 + u_b^T R u_b` with
/// `z_J1 = -2 c1 eps^T K3 eps_dot - c1 c2 |J_w xi|^2 + c1^2 xi^T R^-1 xi` (Eq. 19).
pub fn cost_integrand(
    gains: &Gains,
    eps: &DVector<f64>,
    eps_dot: &DVector<f64>,
    xi: &DVector<f64>,
    u_b: &DVector<f64>,
    w: &DVector<f64>,
) -> Option<f64> {
    let (c1, c2) = (gains.c1, gains.c2);
    let r_inv = gains.r_inverse();
    let r = r_inv.clone().try_inverse()?;
    let jw_xi = &gains.jw * xi;
    let z_j2 = eps.dot(&(&gains.k3 * eps_dot));
    let z_j1 = -2.0 * c1 * z_j2 - c1 * c2 * jw_xi.norm_squared() + c1 * c1 * xi.dot(&(&r_inv * xi));
    Some(z_j1 - c1 * c2 * (w.norm() / c2).powi(2) + u_b.dot(&(r * u_b)))
}
