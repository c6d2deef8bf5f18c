//! Constrained forward dynamics with Lagrange multipliers and Baumgarte stabilisation.

use super::*;

// ---------------------------------------------------------------------------------------
// Constrained forward dynamics.

/// Baumgarte stabilisation `rddot + alpha rdot + beta r = 0` of the constraint drift.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stabilisation {
    /// Velocity gain `alpha` (1/s).
    pub velocity_gain: f64,
    /// Position gain `beta` (1/s^2).
    pub position_gain: f64,
}

impl Stabilisation {
    /// No stabilisation (`rddot = 0`).
    pub fn none() -> Self {
        Self {
            velocity_gain: 0.0,
            position_gain: 0.0,
        }
    }
    /// The reference's "soft constraint" `c (r + rdot)` (docs/models/tawe.md#plant):
    /// `alpha = beta = stiffness`; the reference uses 100 (poles -1.01 and -98.99 1/s).
    pub fn soft(stiffness: f64) -> Self {
        Self {
            velocity_gain: stiffness,
            position_gain: stiffness,
        }
    }
}

impl Default for Stabilisation {
    /// [`Stabilisation::soft`] with the reference stiffness 100.
    fn default() -> Self {
        Self::soft(100.0)
    }
}

/// Settings of [`constrained_forward_dynamics`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConstrainedDynamicsSettings {
    /// Drift stabilisation.
    pub stabilisation: Stabilisation,
    /// Velocity-product term (exact, or the reference's for reproduction).
    pub velocity_product: VelocityProduct,
}

/// Constrained forward dynamics with Lagrange multipliers (docs/models/tawe.md#plant):
///
/// `M qddot + C qdot + g + D qdot = tau + J^T lambda`,
/// `J qddot = -kappa - alpha J qdot - beta r`,
///
/// solved as `Lambda = J M^-1 J^T`, `lambda = Lambda^-1 (-kappa - alpha J qdot - beta r -
/// J M^-1 f)`, `qddot = M^-1 (f + J^T lambda)`, `f = tau - C qdot - g - D qdot`. With the
/// exact `kappa = Jdot qdot` the residual obeys `rddot + alpha rdot + beta r = 0`. The
/// multipliers are stored in `cdata` ([`ConstraintData::multipliers`]). Allocation-free.
#[allow(clippy::too_many_arguments)]
pub fn constrained_forward_dynamics<'a>(
    model: &Model,
    constraints: &ConstraintSet,
    data: &mut Data,
    cdata: &'a mut ConstraintData,
    q: &[f64],
    qdot: &[f64],
    tau: &[f64],
    settings: &ConstrainedDynamicsSettings,
) -> Result<&'a DVector<f64>> {
    let n = model.nq();
    check_vector("tau", tau, n)?;
    let s = &settings.stabilisation;
    crate::error::check_finite("stabilisation gains", &[s.velocity_gain, s.position_gain])?;
    constraints.evaluate(model, data, cdata, q, qdot, settings.velocity_product)?;
    let m = constraints.rows();
    // f = tau - (C qdot + g) - D qdot
    let bias = bias_force(model, data, q, qdot)?;
    for i in 0..n {
        cdata.qddot[i] = tau[i] - bias[i] - model.damping[i] * qdot[i];
    }
    let mass = inertia_matrix(model, data, q)?;
    cdata.mass_factor.copy_from(mass);
    tree_factor_in_place(model, &mut cdata.mass_factor)?;
    // y = M^-1 f (in qddot), X = M^-1 J^T.
    tree_solve_in_place(model, &cdata.mass_factor, cdata.qddot.as_mut_slice());
    for j in 0..m {
        let column = &mut cdata.minv_jt.as_mut_slice()[j * n..(j + 1) * n];
        for (i, x) in column.iter_mut().enumerate() {
            *x = cdata.jacobian[(j, i)];
        }
        tree_solve_in_place(model, &cdata.mass_factor, column);
    }
    mul_into(&cdata.jacobian, &cdata.minv_jt, &mut cdata.delassus);
    // rhs = -kappa - alpha J qdot - beta r - J y
    let kappa = match settings.velocity_product {
        VelocityProduct::Exact => &cdata.velocity_product,
        VelocityProduct::Reference => &cdata.reference_velocity_product,
    };
    for i in 0..m {
        let mut jqd = 0.0;
        let mut jy = 0.0;
        for (k, qd) in qdot.iter().enumerate() {
            jqd += cdata.jacobian[(i, k)] * qd;
            jy += cdata.jacobian[(i, k)] * cdata.qddot[k];
        }
        cdata.multipliers[i] =
            -kappa[i] - s.velocity_gain * jqd - s.position_gain * cdata.residual[i] - jy;
    }
    cholesky_in_place(&mut cdata.delassus).map_err(|e| match e {
        DynamicsError::SingularInertia { pivot, value } => {
            DynamicsError::DependentConstraints { pivot, value }
        }
        other => other,
    })?;
    cholesky_solve_in_place(&cdata.delassus, &mut cdata.multipliers);
    // qddot = y + X lambda
    cdata
        .qddot
        .gemv(1.0, &cdata.minv_jt, &cdata.multipliers, 1.0);
    Ok(&cdata.qddot)
}
