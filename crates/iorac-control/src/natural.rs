//! The natural (log-det Bregman, mirror-descent) adaptation law of a rigid body's ten
//! inertial parameters (Lee, Kwon & Park, IROS 2018; Wensing & Slotine 2020): with the
//! potential `phi(pi) = -log det J(pi)` on the pseudo-inertia ([`crate::pseudo_inertia`]),
//! paper Eq. (14b) becomes `d/dt grad phi(p_hat) = -gamma J_p xi`, i.e.
//! `d/dt J(p_hat)^-1 = gamma S(J_p xi)` with `S` the inverse adjoint of the pseudo-inertia map.
//! Its explicit-Euler step `J_{k+1}^-1 = J_k^-1 + T gamma S` keeps `J` positive definite
//! whenever the right side is (the step is halved until it is: a physically consistent
//! estimate by construction). The Lyapunov term of the block is the Bregman divergence
//! `D(p | p_hat) / gamma = (tr(J(p_hat)^-1 J(p)) - log det(J(p_hat)^-1 J(p)) - 4) / gamma`,
//! whose change over a step is `-T gamma p_tilde^T J_p xi / gamma + D(p_hat_k | p_hat_{k+1}) /
//! gamma` — the same cancellation as paper Eq. (17), with the Euler term in the Bregman form.
//! Leakage (sigma/e-modification) acts in the mirror coordinates:
//! `d/dt J^-1 = gamma S - sigma (J^-1 - J(p_0)^-1)`.

use nalgebra::Matrix4;

use crate::pseudo_inertia::{
    parameters_of_pseudo_inertia, pseudo_inertia, pseudo_inertia_adjoint_inverse,
    RIGID_BODY_PARAMETERS,
};

/// Halvings of a natural step tried before the step is skipped.
pub const MAX_STEP_HALVINGS: u32 = 40;

/// Counters of one natural block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NaturalStatistics {
    /// Steps whose length had to be halved to keep `J` positive definite.
    pub reduced_steps: u64,
    /// Steps skipped (the estimate kept) because no halving gave a positive definite `J`
    /// or the estimate itself was not strictly physical.
    pub skipped_steps: u64,
}

/// `J(p)^-1` if `J(p)` is positive definite.
pub fn pseudo_inertia_inverse(p: &[f64; RIGID_BODY_PARAMETERS]) -> Option<Matrix4<f64>> {
    pseudo_inertia(p).cholesky().map(|c| c.inverse())
}

/// The log-det Bregman divergence `D(p | p_hat) = tr(J_hat^-1 J) - log det(J_hat^-1 J) - 4`
/// (`None` unless both pseudo-inertias are positive definite).
pub fn bregman_divergence(
    p: &[f64; RIGID_BODY_PARAMETERS],
    p_hat: &[f64; RIGID_BODY_PARAMETERS],
) -> Option<f64> {
    let j = pseudo_inertia(p);
    let c = j.cholesky()?;
    let c_hat = pseudo_inertia(p_hat).cholesky()?;
    let ratio = c_hat.inverse() * j;
    let log_det = |l: &Matrix4<f64>| (0..4).map(|i| 2.0 * l[(i, i)].ln()).sum::<f64>();
    Some(ratio.trace() - (log_det(&c.l()) - log_det(&c_hat.l())) - 4.0)
}

/// One explicit-Euler step of the natural law on a block's parameters `p` (in place):
/// gradient `g = (J_p xi)` of the block, `gain` gamma, `leak` the leakage rate sigma (1/s)
/// towards `prior_inverse = J(p_0)^-1` (ignored when 0). Returns whether the step was
/// reduced, or `None` if it was skipped (estimate kept).
pub fn natural_step(
    p: &mut [f64; RIGID_BODY_PARAMETERS],
    gradient: &[f64; RIGID_BODY_PARAMETERS],
    gain: f64,
    period: f64,
    leak: f64,
    prior_inverse: Option<&Matrix4<f64>>,
) -> Option<bool> {
    let j_inverse = pseudo_inertia_inverse(p)?;
    let mut rate = pseudo_inertia_adjoint_inverse(gradient) * gain;
    if leak != 0.0 {
        if let Some(prior) = prior_inverse {
            rate -= (j_inverse - prior) * leak;
        }
    }
    let mut h = period;
    for halving in 0..=MAX_STEP_HALVINGS {
        let next = j_inverse + rate * h;
        if let Some(c) = next.cholesky() {
            let j = c.inverse();
            let q = parameters_of_pseudo_inertia(&j);
            // the stored parameters themselves must give a positive definite J (round-off
            // of the inversion near singular J)
            if q.iter().all(|v| v.is_finite()) && pseudo_inertia(&q).cholesky().is_some() {
                *p = q;
                return Some(halving > 0);
            }
        }
        h *= 0.5;
    }
    None
}
