//! The constraint trait, the stacked constraint set and its preallocated workspace.

use std::any::Any;

use super::*;

// ---------------------------------------------------------------------------------------
// The constraint trait and the constraint set.

/// A vector constraint `r(q) = 0` of `rows()` scalar equations on the coordinates of a
/// [`Model`] (supplemental Eq. 21). Implementations must be allocation-free and must not
/// assume that `data` holds anything on entry (every method may recompute kinematics).
///
/// All matrices have `rows()` rows and `model.nq()` columns; [`ConstraintSet`] checks the
/// arguments (length and finiteness of `q`, `qdot`) before calling.
pub trait Constraint: Any + fmt::Debug + Send + Sync {
    /// Name of the constraint (unique in a [`ConstraintSet`]).
    fn name(&self) -> &str;
    /// Number of scalar equations.
    fn rows(&self) -> usize;
    /// Residual `r(q)` into `out` (length `rows()`).
    fn residual(&self, model: &Model, data: &mut Data, q: &[f64], out: &mut [f64]) -> Result<()>;
    /// Jacobian `J(q) = dr/dq` (`rdot = J qdot`) into `out` (`rows() x nq`).
    fn jacobian(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        out: DMatrixViewMut<'_, f64>,
    ) -> Result<()>;
    /// Exact time derivative `Jdot(q, qdot) = sum_k dJ/dq_k qdot_k` into `out`
    /// (`rows() x nq`); `Jdot qdot` is the velocity product of `rddot = J qddot + Jdot qdot`.
    fn jacobian_derivative(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        out: DMatrixViewMut<'_, f64>,
    ) -> Result<()>;
    /// [`Constraint::residual`], [`Constraint::jacobian`] and
    /// [`Constraint::jacobian_derivative`] at `(q, qdot)` in one call, with the same numbers:
    /// an implementation may share the work of the three (kinematics, orientation error,
    /// Jacobian columns). By default the three calls.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        residual: &mut [f64],
        jacobian: DMatrixViewMut<'_, f64>,
        jacobian_dot: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.residual(model, data, q, residual)?;
        self.jacobian(model, data, q, jacobian)?;
        self.jacobian_derivative(model, data, q, qdot, jacobian_dot)
    }
}

/// Which velocity-product term `kappa` the constrained dynamics uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VelocityProduct {
    /// The exact `kappa = Jdot qdot` (so that `rddot = J qddot + kappa`).
    #[default]
    Exact,
    /// The authors' term (docs/departures.md#tawe-d1): doubled on position and scalar
    /// rows, plus the derivative of the orientation map on orientation rows. Use it only to
    /// reproduce the reference trajectories.
    Reference,
}

/// A stack of constraints on one model: rows are the constraints' rows in insertion order.
/// Cheap to clone (the constraints are shared).
#[derive(Clone)]
pub struct ConstraintSet {
    pub(crate) nq: usize,
    pub(crate) items: Vec<Arc<dyn Constraint>>,
    pub(crate) offsets: Vec<usize>,
    pub(crate) rows: usize,
}

impl fmt::Debug for ConstraintSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ConstraintSet")
            .field("nq", &self.nq)
            .field("rows", &self.rows)
            .field("constraints", &self.items)
            .finish()
    }
}

impl ConstraintSet {
    /// An empty set for the coordinates of `model`.
    pub fn new(model: &Model) -> Self {
        Self {
            nq: model.nq(),
            items: Vec::new(),
            offsets: Vec::new(),
            rows: 0,
        }
    }

    /// Appends a constraint; returns the index of its first row. Names must be unique and a
    /// constraint must have at least one row.
    pub fn push<C: Constraint + 'static>(&mut self, constraint: C) -> Result<usize> {
        self.push_shared(Arc::new(constraint))
    }

    /// [`ConstraintSet::push`] for a shared constraint.
    pub fn push_shared(&mut self, constraint: Arc<dyn Constraint>) -> Result<usize> {
        if self.items.iter().any(|c| c.name() == constraint.name()) {
            return Err(DynamicsError::DuplicateName {
                kind: "constraint",
                name: constraint.name().to_string(),
            });
        }
        if constraint.rows() == 0 {
            return Err(DynamicsError::InvalidConstraint {
                constraint: constraint.name().to_string(),
                reason: "it has no rows; a constraint needs at least one equation".into(),
            });
        }
        let offset = self.rows;
        self.rows += constraint.rows();
        self.offsets.push(offset);
        self.items.push(constraint);
        Ok(offset)
    }

    /// Total number of scalar constraint equations `m`.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of coordinates of the model the set was made for.
    pub fn nq(&self) -> usize {
        self.nq
    }
    /// Whether the set has no constraint.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    /// The constraints, in row order.
    pub fn constraints(&self) -> impl Iterator<Item = &dyn Constraint> {
        self.items.iter().map(|c| c.as_ref())
    }
    /// First row and number of rows of the constraint called `name`.
    pub fn rows_of(&self, name: &str) -> Result<(usize, usize)> {
        self.items
            .iter()
            .zip(&self.offsets)
            .find(|(c, _)| c.name() == name)
            .map(|(c, &o)| (o, c.rows()))
            .ok_or_else(|| DynamicsError::UnknownName {
                kind: "constraint",
                name: name.to_string(),
            })
    }

    fn check(&self, model: &Model, q: &[f64], qdot: Option<&[f64]>) -> Result<()> {
        check_len(
            "model coordinates of the constraint set",
            model.nq(),
            self.nq,
        )?;
        match qdot {
            Some(qdot) => check_vectors([("q", q), ("qdot", qdot)], self.nq),
            None => check_vector("q", q, self.nq),
        }
    }

    /// Residual `r(q)` of all constraints (supplemental Eq. 21), stored in `cdata`.
    pub fn residual<'a>(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &'a mut ConstraintData,
        q: &[f64],
    ) -> Result<&'a DVector<f64>> {
        self.check(model, q, None)?;
        cdata.check(self)?;
        for (c, &o) in self.items.iter().zip(&self.offsets) {
            let out = &mut cdata.residual.as_mut_slice()[o..o + c.rows()];
            c.residual(model, data, q, out)?;
        }
        finite("constraint residual", cdata.residual.as_slice())?;
        Ok(&cdata.residual)
    }

    /// Max-norm `max_i |r_i(q)|` of the residual (the consistency report of a state).
    pub fn residual_norm(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &mut ConstraintData,
        q: &[f64],
    ) -> Result<f64> {
        let r = self.residual(model, data, cdata, q)?;
        Ok(r.amax())
    }

    /// Jacobian `J(q)` (`m x nq`, supplemental Eq. 22), stored in `cdata`.
    pub fn jacobian<'a>(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &'a mut ConstraintData,
        q: &[f64],
    ) -> Result<&'a DMatrix<f64>> {
        self.check(model, q, None)?;
        cdata.check(self)?;
        for (c, &o) in self.items.iter().zip(&self.offsets) {
            let out = cdata.jacobian.rows_mut(o, c.rows());
            c.jacobian(model, data, q, out)?;
        }
        finite("constraint Jacobian", cdata.jacobian.as_slice())?;
        Ok(&cdata.jacobian)
    }

    /// Time derivative `Jdot(q, qdot)` (`m x nq`) and the velocity product
    /// `kappa = Jdot qdot` (read it with [`ConstraintData::velocity_product`]), stored in
    /// `cdata`; returns `Jdot`.
    pub fn jacobian_derivative<'a>(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &'a mut ConstraintData,
        q: &[f64],
        qdot: &[f64],
    ) -> Result<&'a DMatrix<f64>> {
        self.check(model, q, Some(qdot))?;
        cdata.check(self)?;
        for (c, &o) in self.items.iter().zip(&self.offsets) {
            let out = cdata.jacobian_dot.rows_mut(o, c.rows());
            c.jacobian_derivative(model, data, q, qdot, out)?;
        }
        finite(
            "constraint Jacobian derivative",
            cdata.jacobian_dot.as_slice(),
        )?;
        self.exact_velocity_product(cdata, qdot);
        Ok(&cdata.jacobian_dot)
    }

    /// `kappa = Jdot qdot` from the Jacobian derivative in `cdata`.
    fn exact_velocity_product(&self, cdata: &mut ConstraintData, qdot: &[f64]) {
        for i in 0..self.rows {
            cdata.velocity_product[i] = (0..self.nq)
                .map(|k| cdata.jacobian_dot[(i, k)] * qdot[k])
                .sum();
        }
    }

    /// Everything the constrained dynamics needs at `(q, qdot)` in one pass over the
    /// constraints ([`Constraint::evaluate`]): the residual, the Jacobian, its derivative
    /// and the velocity product of kind `kind`, stored in `cdata` (the numbers of
    /// [`ConstraintSet::residual`], [`ConstraintSet::jacobian`] and
    /// [`ConstraintSet::velocity_product`], and their errors, in that order); returns the
    /// velocity product.
    pub fn evaluate<'a>(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &'a mut ConstraintData,
        q: &[f64],
        qdot: &[f64],
        kind: VelocityProduct,
    ) -> Result<&'a DVector<f64>> {
        self.check(model, q, Some(qdot))?;
        cdata.check(self)?;
        for (c, &o) in self.items.iter().zip(&self.offsets) {
            let rows = c.rows();
            c.evaluate(
                model,
                data,
                q,
                qdot,
                &mut cdata.residual.as_mut_slice()[o..o + rows],
                cdata.jacobian.rows_mut(o, rows),
                cdata.jacobian_dot.rows_mut(o, rows),
            )?;
        }
        finite("constraint residual", cdata.residual.as_slice())?;
        finite("constraint Jacobian", cdata.jacobian.as_slice())?;
        finite(
            "constraint Jacobian derivative",
            cdata.jacobian_dot.as_slice(),
        )?;
        self.exact_velocity_product(cdata, qdot);
        self.chosen_velocity_product(model, data, cdata, q, qdot, kind)
    }

    /// The velocity-product term `kappa` of the chosen kind (exact `Jdot qdot`, or the
    /// reference's term of docs/departures.md#tawe-d1), stored in `cdata`.
    pub fn velocity_product<'a>(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &'a mut ConstraintData,
        q: &[f64],
        qdot: &[f64],
        kind: VelocityProduct,
    ) -> Result<&'a DVector<f64>> {
        self.jacobian_derivative(model, data, cdata, q, qdot)?;
        self.chosen_velocity_product(model, data, cdata, q, qdot, kind)
    }

    /// The velocity product of kind `kind` after the exact one is in `cdata`.
    fn chosen_velocity_product<'a>(
        &self,
        model: &Model,
        data: &mut Data,
        cdata: &'a mut ConstraintData,
        q: &[f64],
        qdot: &[f64],
        kind: VelocityProduct,
    ) -> Result<&'a DVector<f64>> {
        match kind {
            VelocityProduct::Exact => Ok(&cdata.velocity_product),
            VelocityProduct::Reference => {
                for (c, &o) in self.items.iter().zip(&self.offsets) {
                    let n = c.rows();
                    let exact = &cdata.velocity_product.as_slice()[o..o + n];
                    let out = &mut cdata.reference_velocity_product.as_mut_slice()[o..o + n];
                    super::authors::velocity_product(c.as_ref(), model, data, q, qdot, exact, out)?;
                }
                finite(
                    "reference velocity product",
                    cdata.reference_velocity_product.as_slice(),
                )?;
                Ok(&cdata.reference_velocity_product)
            }
        }
    }
}

/// Zeroes a block of rows of a column-major matrix column by column: each column of the
/// view is contiguous, so this is a slice fill where a fill of the whole view walks its
/// strides element by element.
pub(crate) fn zero_rows(view: &mut DMatrixViewMut<'_, f64>) {
    for c in 0..view.ncols() {
        view.column_mut(c).as_mut_slice().fill(0.0);
    }
}

pub(crate) fn finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(DynamicsError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}

/// Preallocated workspace of a [`ConstraintSet`] (residual, Jacobian, its derivative,
/// velocity products and the buffers of [`constrained_forward_dynamics`]).
#[derive(Clone, Debug)]
pub struct ConstraintData {
    pub(crate) residual: DVector<f64>,
    pub(crate) jacobian: DMatrix<f64>,
    pub(crate) jacobian_dot: DMatrix<f64>,
    pub(crate) velocity_product: DVector<f64>,
    pub(crate) reference_velocity_product: DVector<f64>,
    pub(crate) mass_factor: DMatrix<f64>,
    /// By coordinate (column c): `J[:, c]` and `f_c`, then after the solve `X^T[:, c]`
    /// (`X = M^-1 J^T`) and `(M^-1 f)_c` ([`constrained_forward_dynamics`]).
    pub(crate) solves: DMatrix<f64>,
    /// `J^T` (n x m) and `solves^T` (n x (m + 1)): the same numbers by constraint row.
    pub(crate) jacobian_rows: DMatrix<f64>,
    pub(crate) solution_columns: DMatrix<f64>,
    pub(crate) delassus: DMatrix<f64>,
    pub(crate) multipliers: DVector<f64>,
    pub(crate) qddot: DVector<f64>,
}

impl ConstraintData {
    /// Allocates the workspace of `constraints` on `model`.
    pub fn new(model: &Model, constraints: &ConstraintSet) -> Self {
        let (m, n) = (constraints.rows(), model.nq());
        Self {
            residual: DVector::zeros(m),
            jacobian: DMatrix::zeros(m, n),
            jacobian_dot: DMatrix::zeros(m, n),
            velocity_product: DVector::zeros(m),
            reference_velocity_product: DVector::zeros(m),
            mass_factor: DMatrix::zeros(n, n),
            solves: DMatrix::zeros(m + 1, n),
            jacobian_rows: DMatrix::zeros(n, m),
            solution_columns: DMatrix::zeros(n, m + 1),
            delassus: DMatrix::zeros(m, m),
            multipliers: DVector::zeros(m),
            qddot: DVector::zeros(n),
        }
    }
    fn check(&self, set: &ConstraintSet) -> Result<()> {
        check_len("constraint workspace rows", self.residual.len(), set.rows)?;
        check_len("constraint workspace columns", self.qddot.len(), set.nq)
    }
    /// The last residual `r(q)`.
    pub fn residual(&self) -> &DVector<f64> {
        &self.residual
    }
    /// The last Jacobian `J(q)`.
    pub fn jacobian(&self) -> &DMatrix<f64> {
        &self.jacobian
    }
    /// The last Jacobian derivative `Jdot(q, qdot)`.
    pub fn jacobian_derivative(&self) -> &DMatrix<f64> {
        &self.jacobian_dot
    }
    /// The last exact velocity product `Jdot qdot`.
    pub fn velocity_product(&self) -> &DVector<f64> {
        &self.velocity_product
    }
    /// The last Lagrange multipliers `lambda` of [`constrained_forward_dynamics`]
    /// (generalized constraint force `J^T lambda`, left-hand-side convention).
    pub fn multipliers(&self) -> &DVector<f64> {
        &self.multipliers
    }
    /// The last joint accelerations of [`constrained_forward_dynamics`].
    pub fn qddot(&self) -> &DVector<f64> {
        &self.qddot
    }
}
