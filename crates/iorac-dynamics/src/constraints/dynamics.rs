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
/// J M^-1 f)`, `qddot = M^-1 (f + J^T lambda)`, `f = tau - C qdot - g - D qdot`: one sparse
/// factorisation of `M` ([`tree_factor_in_place`]), `M^-1 J^T` and `M^-1 f` in one solve
/// with `m + 1` right-hand sides ([`tree_solve_many_in_place`]), a Cholesky factorisation
/// of the `m x m` matrix `Lambda`. With the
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
    // The right-hand sides by coordinate: column c of `solves` is (J[:, c], f_c) with
    // f = tau - (C qdot + g) - D qdot.
    let width = m + 1;
    let bias = bias_force(model, data, q, qdot)?;
    {
        let solves = cdata.solves.as_mut_slice();
        let jacobian = cdata.jacobian.as_slice();
        for c in 0..n {
            let column = &mut solves[c * width..(c + 1) * width];
            column[..m].copy_from_slice(&jacobian[c * m..(c + 1) * m]);
            column[m] = tau[c] - bias[c] - model.damping[c] * qdot[c];
        }
    }
    let mass = inertia_matrix(model, data, q)?;
    cdata.mass_factor.copy_from(mass);
    tree_factor_in_place(model, &mut cdata.mass_factor)?;
    // All m + 1 solves in one: column c of `solves` becomes ((J M^-1)[:, c], y_c) with
    // y = M^-1 f (J M^-1 is X^T, X = M^-1 J^T).
    tree_solve_many_in_place(
        model,
        &cdata.mass_factor,
        cdata.solves.as_mut_slice(),
        width,
    )?;
    // By constraint row: J^T (column i is row i of J) and [X y] (column j is X[:, j], the
    // last one y), so that each entry below is a dot product of contiguous slices, its sum
    // over the coordinates k in ascending order.
    cdata.jacobian.transpose_to(&mut cdata.jacobian_rows);
    cdata.solves.transpose_to(&mut cdata.solution_columns);
    let jacobian_rows = cdata.jacobian_rows.as_slice();
    let solution_columns = cdata.solution_columns.as_slice();
    let row_of_j = |i: usize| &jacobian_rows[i * n..(i + 1) * n];
    let column_of_x = |j: usize| &solution_columns[j * n..(j + 1) * n];
    let dot = |a: &[f64], b: &[f64]| {
        let mut sum = 0.0;
        for (x, y) in a.iter().zip(b) {
            sum += x * y;
        }
        sum
    };
    // Lambda = J X: the lower triangle, all that the Cholesky factorisation reads (the
    // upper one is left as it is).
    for j in 0..m {
        for i in j..m {
            cdata.delassus[(i, j)] = dot(row_of_j(i), column_of_x(j));
        }
    }
    // rhs = -kappa - alpha J qdot - beta r - J y
    let kappa = match settings.velocity_product {
        VelocityProduct::Exact => &cdata.velocity_product,
        VelocityProduct::Reference => &cdata.reference_velocity_product,
    };
    for i in 0..m {
        let jqd = dot(row_of_j(i), qdot);
        let jy = dot(row_of_j(i), column_of_x(m));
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
    // qddot = y + X lambda (the columns of X added in order)
    let solves = cdata.solves.as_slice();
    for (c, qddot) in cdata.qddot.iter_mut().enumerate() {
        let column = &solves[c * width..(c + 1) * width];
        let mut a = column[m];
        for (x, lambda) in column[..m].iter().zip(cdata.multipliers.iter()) {
            a += x * lambda;
        }
        *qddot = a;
    }
    Ok(&cdata.qddot)
}
