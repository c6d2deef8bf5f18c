//! Reduction of a constrained model to independent coordinates (paper Eq. 23;
//! supplemental Eqs. 21-24; docs/models/tawe.md#reduction): with the constraint Jacobian partitioned as
//! `J = [J_q J_rho]` (independent coordinates `q_r`, dependent `rho`),
//!
//! * `qdot = T qdot_r`, `T = [I; -J_rho^-1 J_q]` (rows in model coordinate order), and its
//!   exact derivative `Tdot = [0; -J_rho^-1 Jdot T]`;
//! * `M_r = T^T M T`, `C_r = T^T C T + T^T M Tdot`, `h_r = T^T (g + D qdot)`, reduced input
//!   Jacobians `T^T J_u^T` (supplemental Eqs. 23-24, paper Eq. 23);
//! * the reduced regressor `Y_r = T^T Y(q, qdot, T v_r, T a_r + Tdot v_r)` with
//!   `Y_r pi = M_r a_r + C_r v_r + T^T g` (paper Eq. 16 on the reduced model);
//! * consistent states: Newton's method on `r(q) = 0` for the dependent coordinates, and
//!   `qdot = T qdot_r`.
//!
//! `Mdot_r - 2 C_r` is skew whenever `Mdot - 2 C` is (the Christoffel factorisation of
//! [`crate::coriolis_matrix`]), so the passivity argument of the paper carries over.
//! Everything is allocation-free once the [`ReducedData`] workspace exists.

use nalgebra::{DMatrix, DVector};

use crate::constraints::{mul_into, tr_mul_into, ConstraintData, ConstraintSet};
use crate::data::Data;
use crate::dynamics::{coriolis_matrix, generalized_gravity, inertia_matrix, inverse_dynamics};
use crate::error::{check_len, check_vector, check_vectors, DynamicsError, Result};
use crate::model::Model;
use crate::regressor::regressor;
use crate::spatial::{Factorisation, PARAMETERS_PER_BODY};

/// Pivots of `J_rho` smaller than this times its largest entry mark it singular.
pub const SINGULAR_PIVOT_RATIO: f64 = 1e-12;

/// A constraint set with a choice of independent coordinates `q_r` (paper Eq. 23). The
/// number of constraint rows must equal the number of dependent coordinates.
#[derive(Clone, Debug)]
pub struct Reduction {
    constraints: ConstraintSet,
    independent: Vec<usize>,
    dependent: Vec<usize>,
}

impl Reduction {
    /// The reduction of `constraints` to the coordinates `independent` (indices into `q`, in
    /// the order of `q_r`); the other coordinates, in model order, are the dependent `rho`.
    pub fn new(model: &Model, constraints: ConstraintSet, independent: &[usize]) -> Result<Self> {
        let n = model.nq();
        let bad = |reason: String| DynamicsError::InvalidConstraint {
            constraint: "reduction".into(),
            reason,
        };
        check_len(
            "model coordinates of the constraint set",
            n,
            constraints.nq(),
        )?;
        let names = model.coordinate_names();
        let mut seen = vec![false; n];
        for &c in independent {
            if c >= n {
                return Err(bad(format!(
                    "independent coordinate index {c} does not exist (the model has {n})"
                )));
            }
            if seen[c] {
                return Err(bad(format!(
                    "independent coordinate '{}' is listed twice",
                    names[c]
                )));
            }
            seen[c] = true;
        }
        let dependent: Vec<usize> = (0..n).filter(|&c| !seen[c]).collect();
        if dependent.len() != constraints.rows() {
            return Err(bad(format!(
                "{} constraint rows but {} dependent coordinates ({} coordinates, {} independent); \
                 the rows must equal the dependent coordinates",
                constraints.rows(),
                dependent.len(),
                n,
                independent.len()
            )));
        }
        Ok(Self {
            constraints,
            independent: independent.to_vec(),
            dependent,
        })
    }

    /// [`Reduction::new`] with the independent coordinates given by joint name.
    pub fn from_joint_names(
        model: &Model,
        constraints: ConstraintSet,
        joints: &[&str],
    ) -> Result<Self> {
        let idx = joints
            .iter()
            .map(|j| model.coordinate_index(j))
            .collect::<Result<Vec<_>>>()?;
        Self::new(model, constraints, &idx)
    }

    /// The constraints.
    pub fn constraints(&self) -> &ConstraintSet {
        &self.constraints
    }
    /// Independent coordinates (indices into `q`, in `q_r` order).
    pub fn independent(&self) -> &[usize] {
        &self.independent
    }
    /// Dependent coordinates `rho` (indices into `q`, model order).
    pub fn dependent(&self) -> &[usize] {
        &self.dependent
    }
    /// Number of independent coordinates `n_r`.
    pub fn nr(&self) -> usize {
        self.independent.len()
    }
    /// Number of model coordinates.
    pub fn nq(&self) -> usize {
        self.constraints.nq()
    }
}

/// Workspace of a [`Reduction`]: a [`Data`] and a [`ConstraintData`] for the model, and
/// every buffer of the reduced quantities.
#[derive(Clone, Debug)]
pub struct ReducedData {
    data: Data,
    constraint: ConstraintData,
    lu: DMatrix<f64>,
    pivots: Vec<usize>,
    rhs: DMatrix<f64>,
    step: DMatrix<f64>,
    t: DMatrix<f64>,
    /// The configuration of the last [`tangent_basis`] (`T` and the LU factors of `J_rho`
    /// in `t`, `lu`, `pivots` belong to it while `basis_valid`).
    basis_q: Vec<f64>,
    basis_valid: bool,
    tdot: DMatrix<f64>,
    product: DMatrix<f64>,
    product2: DMatrix<f64>,
    mass: DMatrix<f64>,
    coriolis: DMatrix<f64>,
    coriolis_qdot: DVector<f64>,
    h: DVector<f64>,
    full: DVector<f64>,
    v_full: DVector<f64>,
    a_full: DVector<f64>,
    regressor: DMatrix<f64>,
    tau: DVector<f64>,
}

impl ReducedData {
    /// Allocates the workspace of `reduction` on `model`.
    pub fn new(model: &Model, reduction: &Reduction) -> Self {
        let (n, nr, nd) = (model.nq(), reduction.nr(), reduction.dependent.len());
        let np = model.nbodies() * PARAMETERS_PER_BODY;
        Self {
            data: Data::new(model),
            constraint: ConstraintData::new(model, &reduction.constraints),
            lu: DMatrix::zeros(nd, nd),
            pivots: vec![0; nd],
            rhs: DMatrix::zeros(nd, nr),
            step: DMatrix::zeros(nd, 1),
            t: DMatrix::zeros(n, nr),
            basis_q: vec![0.0; n],
            basis_valid: false,
            tdot: DMatrix::zeros(n, nr),
            product: DMatrix::zeros(n, nr),
            product2: DMatrix::zeros(n, nr),
            mass: DMatrix::zeros(nr, nr),
            coriolis: DMatrix::zeros(nr, nr),
            coriolis_qdot: DVector::zeros(nr),
            h: DVector::zeros(nr),
            full: DVector::zeros(n),
            v_full: DVector::zeros(n),
            a_full: DVector::zeros(n),
            regressor: DMatrix::zeros(nr, np),
            tau: DVector::zeros(nr),
        }
    }

    /// The model workspace (e.g. for frame poses at the last configuration).
    pub fn data(&self) -> &Data {
        &self.data
    }
    /// The model and constraint workspaces, for direct calls of [`ConstraintSet`] methods
    /// and [`crate::constrained_forward_dynamics`].
    pub fn parts_mut(&mut self) -> (&mut Data, &mut ConstraintData) {
        (&mut self.data, &mut self.constraint)
    }
    /// The constraint workspace (last `J`, `Jdot`, residual).
    pub fn constraint_data(&self) -> &ConstraintData {
        &self.constraint
    }
    /// `T` of the last evaluation (`nq x n_r`).
    pub fn tangent_basis(&self) -> &DMatrix<f64> {
        &self.t
    }
    /// `Tdot` of the last evaluation (`nq x n_r`).
    pub fn tangent_basis_derivative(&self) -> &DMatrix<f64> {
        &self.tdot
    }
    /// Reduced inertia matrix `M_r = T^T M T`.
    pub fn mass(&self) -> &DMatrix<f64> {
        &self.mass
    }
    /// Reduced Coriolis matrix `C_r = T^T C T + T^T M Tdot`.
    pub fn coriolis(&self) -> &DMatrix<f64> {
        &self.coriolis
    }
    /// `C_r qdot_r` with `qdot_r = qdot[independent]`.
    pub fn coriolis_qdot(&self) -> &DVector<f64> {
        &self.coriolis_qdot
    }
    /// Reduced gravity and damping force `h_r = T^T (g + D qdot)` (left-hand side; point
    /// weights included).
    pub fn h(&self) -> &DVector<f64> {
        &self.h
    }
    /// The last reduced regressor `Y_r` (`n_r x 10 nbodies`).
    pub fn regressor(&self) -> &DMatrix<f64> {
        &self.regressor
    }
    /// The last reduced inverse dynamics `tau_r`.
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }
}

fn check_workspace(model: &Model, reduction: &Reduction, rd: &ReducedData) -> Result<()> {
    check_len("reduction coordinates", reduction.nq(), model.nq())?;
    check_len("reduced workspace rows", rd.t.nrows(), model.nq())?;
    check_len("reduced workspace columns", rd.t.ncols(), reduction.nr())
}

/// In-place LU factorisation with partial pivoting; `Err((column, |pivot|))` if singular.
fn lu_factor(a: &mut DMatrix<f64>, pivots: &mut [usize]) -> std::result::Result<(), (usize, f64)> {
    let n = a.nrows();
    let scale = a.amax();
    let threshold = SINGULAR_PIVOT_RATIO * scale;
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in (k + 1)..n {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        pivots[k] = p;
        // Also catches NaN pivots.
        if best.partial_cmp(&threshold) != Some(std::cmp::Ordering::Greater) {
            return Err((k, best));
        }
        if p != k {
            a.swap_rows(k, p);
        }
        let d = a[(k, k)];
        for i in (k + 1)..n {
            let l = a[(i, k)] / d;
            a[(i, k)] = l;
            for j in (k + 1)..n {
                a[(i, j)] -= l * a[(k, j)];
            }
        }
    }
    Ok(())
}

/// Solves `A X = B` in place (`B` is `n x r`) with the factors of [`lu_factor`].
fn lu_solve(a: &DMatrix<f64>, pivots: &[usize], b: &mut DMatrix<f64>) {
    let n = a.nrows();
    for (k, &p) in pivots.iter().enumerate() {
        if p != k {
            b.swap_rows(k, p);
        }
    }
    for c in 0..b.ncols() {
        for i in 0..n {
            let mut s = b[(i, c)];
            for k in 0..i {
                s -= a[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[(i, c)];
            for k in (i + 1)..n {
                s -= a[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = s / a[(i, i)];
        }
    }
}

/// Factorises `J_rho` of the Jacobian held in `rd.constraint`.
fn factor_dependent_block(
    model: &Model,
    reduction: &Reduction,
    rd: &mut ReducedData,
) -> Result<()> {
    rd.basis_valid = false;
    let j = &rd.constraint.jacobian;
    for (col, &c) in reduction.dependent.iter().enumerate() {
        for row in 0..j.nrows() {
            rd.lu[(row, col)] = j[(row, c)];
        }
    }
    lu_factor(&mut rd.lu, &mut rd.pivots).map_err(|(column, value)| {
        let c = reduction.dependent[column];
        DynamicsError::SingularConstraintJacobian {
            column,
            coordinate: model
                .coordinate_body(c)
                .map(|b| model.bodies()[b].joint.name.clone())
                .unwrap_or_default(),
            value,
        }
    })
}

/// Tangent basis `T(q) = [I; -J_rho^-1 J_q]` (`nq x n_r`, rows in model order, paper Eq. 23
/// / supplemental Eq. 22), with `qdot = T qdot_r` on the constraint manifold. A singular
/// `J_rho` is a [`DynamicsError::SingularConstraintJacobian`].
pub fn tangent_basis<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
) -> Result<&'a DMatrix<f64>> {
    check_workspace(model, reduction, rd)?;
    reduction
        .constraints
        .jacobian(model, &mut rd.data, &mut rd.constraint, q)?;
    factor_dependent_block(model, reduction, rd)?;
    let j = &rd.constraint.jacobian;
    for (col, &c) in reduction.independent.iter().enumerate() {
        for row in 0..j.nrows() {
            rd.rhs[(row, col)] = j[(row, c)];
        }
    }
    lu_solve(&rd.lu, &rd.pivots, &mut rd.rhs);
    rd.t.fill(0.0);
    for (col, &c) in reduction.independent.iter().enumerate() {
        rd.t[(c, col)] = 1.0;
    }
    for (row, &c) in reduction.dependent.iter().enumerate() {
        for col in 0..reduction.nr() {
            rd.t[(c, col)] = -rd.rhs[(row, col)];
        }
    }
    rd.basis_q.copy_from_slice(q);
    rd.basis_valid = true;
    Ok(&rd.t)
}

/// `T(q)` and its exact time derivative `Tdot = [0; -J_rho^-1 Jdot(q, qdot) T]`
/// (docs/models/tawe.md#reduction, from `d/dt (J T) = 0`); returns `Tdot` (`T` is in
/// [`ReducedData::tangent_basis`]).
pub fn tangent_basis_derivative<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
    qdot: &[f64],
) -> Result<&'a DMatrix<f64>> {
    check_vector("qdot", qdot, model.nq())?;
    tangent_basis(model, reduction, rd, q)?;
    rate_of_current_basis(model, reduction, rd, q, qdot)
}

/// `Tdot = [0; -J_rho^-1 Jdot(q, qdot) T]` like [`tangent_basis_derivative`], reusing `T`
/// and the factors of `J_rho` of the last [`tangent_basis`] on `rd` when it was evaluated
/// at this `q` (bit for bit; on the same model), else evaluating it first. Returns `Tdot`.
pub fn tangent_basis_rate<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
    qdot: &[f64],
) -> Result<&'a DMatrix<f64>> {
    check_vector("qdot", qdot, model.nq())?;
    let current = rd.basis_valid
        && rd.basis_q.len() == q.len()
        && rd
            .basis_q
            .iter()
            .zip(q)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    if !current {
        tangent_basis(model, reduction, rd, q)?;
    }
    rate_of_current_basis(model, reduction, rd, q, qdot)
}

/// `Tdot` from `T` and the LU factors of `J_rho` held in `rd` (evaluated at `q`).
fn rate_of_current_basis<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
    qdot: &[f64],
) -> Result<&'a DMatrix<f64>> {
    reduction
        .constraints
        .jacobian_derivative(model, &mut rd.data, &mut rd.constraint, q, qdot)?;
    mul_into(&rd.constraint.jacobian_dot, &rd.t, &mut rd.rhs);
    lu_solve(&rd.lu, &rd.pivots, &mut rd.rhs);
    rd.tdot.fill(0.0);
    for (row, &c) in reduction.dependent.iter().enumerate() {
        for col in 0..reduction.nr() {
            rd.tdot[(c, col)] = -rd.rhs[(row, col)];
        }
    }
    Ok(&rd.tdot)
}

/// The reduced model of paper Eq. 23 (supplemental Eqs. 23-24) at a consistent state
/// `(q, qdot)`: `T`, `Tdot`, `M_r = T^T M T`, `C_r = T^T C T + T^T M Tdot` (with the chosen
/// factorisation of `C`), `C_r qdot_r` and `h_r = T^T (g + D qdot)`, read from the returned
/// workspace. The reduced dynamics is `M_r qddot_r + C_r qdot_r + h_r = T^T tau`.
pub fn reduced_dynamics<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
    qdot: &[f64],
    factorisation: Factorisation,
) -> Result<&'a ReducedData> {
    tangent_basis_derivative(model, reduction, rd, q, qdot)?;
    let m = inertia_matrix(model, &mut rd.data, q)?;
    mul_into(m, &rd.t, &mut rd.product);
    tr_mul_into(&rd.t, &rd.product, &mut rd.mass);
    mul_into(m, &rd.tdot, &mut rd.product2);
    let c = coriolis_matrix(model, &mut rd.data, q, qdot, factorisation)?;
    mul_into(c, &rd.t, &mut rd.product);
    rd.product += &rd.product2;
    tr_mul_into(&rd.t, &rd.product, &mut rd.coriolis);
    for i in 0..reduction.nr() {
        rd.coriolis_qdot[i] = reduction
            .independent
            .iter()
            .enumerate()
            .map(|(k, &c)| rd.coriolis[(i, k)] * qdot[c])
            .sum();
    }
    let g = generalized_gravity(model, &mut rd.data, q)?;
    rd.full.copy_from(g);
    for (i, d) in model.damping().iter().enumerate() {
        rd.full[i] += d * qdot[i];
    }
    tr_mul_into(&rd.t, &rd.full, &mut rd.h);
    Ok(rd)
}

/// Reduced input Jacobian `T^T B` (`n_r x n_u`) of a generalized input map `B` (`nq x n_u`,
/// generalized force `B u`), with `T` of the last evaluation in `rd` (docs/models/tawe.md#reduction,
/// `J_u,r^T = T^T J_u^T`).
pub fn reduced_input_jacobian(
    rd: &ReducedData,
    input: &DMatrix<f64>,
    out: &mut DMatrix<f64>,
) -> Result<()> {
    check_len("input Jacobian rows", input.nrows(), rd.t.nrows())?;
    check_len("reduced input Jacobian rows", out.nrows(), rd.t.ncols())?;
    check_len("reduced input Jacobian columns", out.ncols(), input.ncols())?;
    tr_mul_into(&rd.t, input, out);
    Ok(())
}

/// Full-space Slotine-Li arguments `v = T v_r`, `a = T a_r + Tdot v_r` (after `T`, `Tdot`).
fn lift(rd: &mut ReducedData, v_r: &[f64], a_r: &[f64]) {
    let n = rd.t.nrows();
    for i in 0..n {
        let mut v = 0.0;
        let mut a = 0.0;
        for k in 0..v_r.len() {
            v += rd.t[(i, k)] * v_r[k];
            a += rd.t[(i, k)] * a_r[k] + rd.tdot[(i, k)] * v_r[k];
        }
        rd.v_full[i] = v;
        rd.a_full[i] = a;
    }
}

/// Checks `v_r`, `a_r`, evaluates `T`, `Tdot` and lifts them to the full coordinates
/// (`v = T v_r`, `a = T a_r + Tdot v_r`, in `rd.v_full`, `rd.a_full`).
#[allow(clippy::too_many_arguments)]
fn lift_state(
    model: &Model,
    reduction: &Reduction,
    rd: &mut ReducedData,
    q: &[f64],
    qdot: &[f64],
    v_r: &[f64],
    a_r: &[f64],
) -> Result<()> {
    check_vectors([("v_r", v_r), ("a_r", a_r)], reduction.nr())?;
    tangent_basis_derivative(model, reduction, rd, q, qdot)?;
    lift(rd, v_r, a_r);
    Ok(())
}

/// Reduced regressor `Y_r = T^T Y(q, qdot, T v_r, T a_r + Tdot v_r)` (`n_r x 10 nbodies`,
/// paper Eq. 16 on the reduced model): `Y_r pi = M_r a_r + C_r v_r + T^T g` (point weights
/// and damping excluded, as in [`crate::regressor()`]).
#[allow(clippy::too_many_arguments)]
pub fn reduced_regressor<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
    qdot: &[f64],
    v_r: &[f64],
    a_r: &[f64],
    factorisation: Factorisation,
) -> Result<&'a DMatrix<f64>> {
    lift_state(model, reduction, rd, q, qdot, v_r, a_r)?;
    let y = regressor(
        model,
        &mut rd.data,
        q,
        qdot,
        rd.v_full.as_slice(),
        rd.a_full.as_slice(),
        factorisation,
    )?;
    tr_mul_into(&rd.t, y, &mut rd.regressor);
    Ok(&rd.regressor)
}

/// Reduced Slotine-Li inverse dynamics `tau_r = T^T (M (T a_r + Tdot v_r) + C T v_r + g)
/// = M_r a_r + C_r v_r + T^T g` in O(n) (damping excluded).
#[allow(clippy::too_many_arguments)]
pub fn reduced_inverse_dynamics<'a>(
    model: &Model,
    reduction: &Reduction,
    rd: &'a mut ReducedData,
    q: &[f64],
    qdot: &[f64],
    v_r: &[f64],
    a_r: &[f64],
    factorisation: Factorisation,
) -> Result<&'a DVector<f64>> {
    lift_state(model, reduction, rd, q, qdot, v_r, a_r)?;
    let tau = inverse_dynamics(
        model,
        &mut rd.data,
        q,
        qdot,
        rd.v_full.as_slice(),
        rd.a_full.as_slice(),
        factorisation,
    )?;
    tr_mul_into(&rd.t, tau, &mut rd.tau);
    Ok(&rd.tau)
}

/// Settings of the Newton solver for consistent configurations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonSettings {
    /// Stop when `max_i |r_i(q)|` is at most this.
    pub tolerance: f64,
    /// Maximum number of Newton steps.
    pub max_iterations: usize,
}

impl Default for NewtonSettings {
    /// Tolerance 1e-14, at most 50 iterations.
    fn default() -> Self {
        Self {
            tolerance: 1e-14,
            max_iterations: 50,
        }
    }
}

/// Outcome of a successful Newton solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonReport {
    /// Newton steps taken.
    pub iterations: usize,
    /// Final `max_i |r_i(q)|`.
    pub residual: f64,
}

/// Solves `r(q) = 0` for the dependent coordinates by Newton's method
/// (`rho <- rho - J_rho^-1 r(q)`), keeping the independent coordinates of `q` fixed; `q` is
/// updated in place. Errors: singular `J_rho`, or no convergence
/// ([`DynamicsError::ConstraintNotSatisfied`]).
pub fn solve_dependent_coordinates(
    model: &Model,
    reduction: &Reduction,
    rd: &mut ReducedData,
    q: &mut [f64],
    settings: &NewtonSettings,
) -> Result<NewtonReport> {
    check_workspace(model, reduction, rd)?;
    crate::error::check_finite("Newton tolerance", &[settings.tolerance])?;
    let set = &reduction.constraints;
    let mut iterations = 0;
    loop {
        let r = set.residual(model, &mut rd.data, &mut rd.constraint, q)?;
        let norm = r.amax();
        if norm <= settings.tolerance {
            return Ok(NewtonReport {
                iterations,
                residual: norm,
            });
        }
        if iterations == settings.max_iterations {
            return Err(DynamicsError::ConstraintNotSatisfied {
                iterations,
                residual: norm,
                tolerance: settings.tolerance,
            });
        }
        for (i, x) in r.iter().enumerate() {
            rd.step[(i, 0)] = *x;
        }
        set.jacobian(model, &mut rd.data, &mut rd.constraint, q)?;
        factor_dependent_block(model, reduction, rd)?;
        lu_solve(&rd.lu, &rd.pivots, &mut rd.step);
        for (i, &c) in reduction.dependent.iter().enumerate() {
            q[c] -= rd.step[(i, 0)];
        }
        iterations += 1;
    }
}

/// A consistent state from the independent coordinates: solves the dependent coordinates
/// of `q` (in place, starting from the given values) with
/// [`solve_dependent_coordinates`], then sets `qdot = T(q) qdot_r`.
pub fn consistent_state(
    model: &Model,
    reduction: &Reduction,
    rd: &mut ReducedData,
    q: &mut [f64],
    qdot_r: &[f64],
    qdot: &mut [f64],
    settings: &NewtonSettings,
) -> Result<NewtonReport> {
    check_vector("qdot_r", qdot_r, reduction.nr())?;
    check_len("qdot", qdot.len(), model.nq())?;
    let report = solve_dependent_coordinates(model, reduction, rd, q, settings)?;
    let t = tangent_basis(model, reduction, rd, q)?;
    for (i, out) in qdot.iter_mut().enumerate() {
        *out = (0..qdot_r.len()).map(|k| t[(i, k)] * qdot_r[k]).sum();
    }
    Ok(report)
}
