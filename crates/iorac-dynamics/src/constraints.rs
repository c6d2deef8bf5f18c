//! Holonomic constraints `r(q) = 0` of closed kinematic loops and coupled joints
//! (supplemental Eqs. 21-22; spec tawe.md §7.3): residual `r(q)`, Jacobian `J(q)` with
//! `rdot = J qdot`, its time derivative `Jdot(q, qdot)` and the velocity product
//! `kappa = Jdot qdot` (`rddot = J qddot + kappa`), and constrained forward dynamics with
//! Lagrange multipliers and Baumgarte stabilisation (spec tawe.md §8).
//!
//! Two constraint kinds are provided, both generic:
//!
//! * [`FrameCoincidence`]: two frames on different branches coincide in position
//!   (`r = d_a - d_b`, world axes) and/or orientation (`r = vec(mu_a ⊗ mu_b*)` with
//!   chain-propagated unit quaternions, see [`frame_quaternion`]);
//! * [`JointConstraint`]: a scalar joint-space constraint `phi(q) = 0` given by a
//!   [`JointSpaceFunction`] with its analytic gradient and gradient rate, e.g.
//!   [`LinearCoupling`] or [`HalfRotationCoupling`] (the supination-pronation coupling of a
//!   wrist modelled as two identical joints in series).
//!
//! Any other constraint implements the [`Constraint`] trait. A [`ConstraintSet`] stacks
//! constraints; [`ConstraintData`] is its preallocated workspace: once it exists, no function
//! of this module allocates.
//!
//! Convention (paper Eq. 1, generalized forces on the left-hand side): the constrained
//! dynamics is `M qddot + C qdot + g + D qdot = tau + J^T lambda`.

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::Arc;

use nalgebra::{DMatrix, DMatrixViewMut, DVector, Matrix3, Vector3};

use crate::data::Data;
use crate::dynamics::{bias_force, cholesky_in_place, cholesky_solve_in_place, inertia_matrix};
use crate::error::{check_len, check_vector, DynamicsError, Result};
use crate::kinematics::{update_placements, update_velocities};
use crate::model::{JointKind, Model};
use crate::spatial::skew;

/// A unit quaternion `[w, x, y, z]` (scalar first, Hamilton product; spec tawe.md §1.2).
pub type Quaternion = [f64; 4];

// ---------------------------------------------------------------------------------------
// Scalars with derivatives (exact first and second derivatives of joint-space functions).

/// Real-number operations needed by the joint-space formulas; implemented by `f64` and by
/// forward-mode dual numbers, so that one generic formula yields the value, the gradient and
/// the gradient rate exactly.
trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn constant(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
}

impl Real for f64 {
    fn constant(x: f64) -> Self {
        x
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
}

/// `re + eps * e` with `e^2 = 0`.
#[derive(Clone, Copy, Debug)]
struct Dual<T> {
    re: T,
    eps: T,
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual {
            re: self.re + o.re,
            eps: self.eps + o.eps,
        }
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual {
            re: self.re - o.re,
            eps: self.eps - o.eps,
        }
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Dual {
            re: self.re * o.re,
            eps: self.re * o.eps + self.eps * o.re,
        }
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let re = self.re / o.re;
        Dual {
            re,
            eps: (self.eps - re * o.eps) / o.re,
        }
    }
}
impl<T: Real> Neg for Dual<T> {
    type Output = Self;
    fn neg(self) -> Self {
        Dual {
            re: -self.re,
            eps: -self.eps,
        }
    }
}
impl<T: Real> Real for Dual<T> {
    fn constant(x: f64) -> Self {
        Dual {
            re: T::constant(x),
            eps: T::constant(0.0),
        }
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Dual {
            re: s,
            eps: self.eps / (s + s),
        }
    }
    fn sin(self) -> Self {
        Dual {
            re: self.re.sin(),
            eps: self.re.cos() * self.eps,
        }
    }
    fn cos(self) -> Self {
        Dual {
            re: self.re.cos(),
            eps: -(self.re.sin() * self.eps),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Quaternions.

fn quat_mul<T: Real>(a: [T; 4], b: [T; 4]) -> [T; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn quat_constant<T: Real>(a: &Quaternion) -> [T; 4] {
    a.map(T::constant)
}

/// Quaternion of the rotation by `angle` about the unit `axis`: `[cos a/2, sin a/2 axis]`.
fn quat_axis_angle<T: Real>(axis: &Vector3<f64>, angle: T) -> [T; 4] {
    let half = angle * T::constant(0.5);
    let (s, c) = (half.sin(), half.cos());
    [
        c,
        s * T::constant(axis.x),
        s * T::constant(axis.y),
        s * T::constant(axis.z),
    ]
}

fn quat_normalize(a: Quaternion) -> Quaternion {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]).sqrt();
    if n > 0.0 {
        a.map(|x| x / n)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// The quaternion of a rotation matrix with non-negative scalar part (Shepperd's method).
pub fn quaternion_from_rotation(r: &Matrix3<f64>) -> Quaternion {
    let tr = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if r[(0, 0)] > r[(1, 1)] && r[(0, 0)] > r[(2, 2)] {
        let s = (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if r[(1, 1)] > r[(2, 2)] {
        let s = (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt() * 2.0;
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    let q = if q[0] < 0.0 { q.map(|x| -x) } else { q };
    quat_normalize(q)
}

/// Quaternion of the link of body `i` (placement rotation, then joint rotation).
fn link_quaternion(model: &Model, i: usize, q: &[f64]) -> Quaternion {
    let body = &model.bodies[i];
    let p = quaternion_from_rotation(&body.placement.rotation);
    match (&body.joint.kind, body.joint.coordinate) {
        (JointKind::Revolute { axis }, Some(c)) => quat_mul(p, quat_axis_angle(axis, q[c])),
        _ => p,
    }
}

/// World orientation of frame `frame` as a unit quaternion **propagated along the kinematic
/// chain** (spec tawe.md §1.2): `mu_child = mu_parent ⊗ mu_link`, where the quaternion of a
/// fixed rotation (body or frame placement) is the one with non-negative scalar part and that
/// of a revolute joint of angle `q` about the unit axis `a` is `[cos q/2, sin q/2 a]`.
/// Unlike a quaternion extracted from the rotation matrix, its sign is a continuous function
/// of `q`; the orientation rows of a [`FrameCoincidence`] depend on it.
pub fn frame_quaternion(model: &Model, q: &[f64], frame: usize) -> Result<Quaternion> {
    check_vector("q", q, model.nq())?;
    let f = model
        .frames
        .get(frame)
        .ok_or(DynamicsError::DimensionMismatch {
            what: "frame index",
            expected: model.frames.len(),
            got: frame,
        })?;
    Ok(chain_quaternion(model, q, f.body, &f.placement.rotation))
}

fn chain_quaternion(
    model: &Model,
    q: &[f64],
    body: Option<usize>,
    placement: &Matrix3<f64>,
) -> Quaternion {
    let mut mu = quaternion_from_rotation(placement);
    let mut b = body;
    while let Some(i) = b {
        mu = quat_mul(link_quaternion(model, i, q), mu);
        b = model.bodies[i].parent;
    }
    quat_normalize(mu)
}

// ---------------------------------------------------------------------------------------
// The constraint trait and the constraint set.

/// A vector constraint `r(q) = 0` of `rows()` scalar equations on the coordinates of a
/// [`Model`] (supplemental Eq. 21). Implementations must be allocation-free and must not
/// assume that `data` holds anything on entry (every method may recompute kinematics).
///
/// All matrices have `rows()` rows and `model.nq()` columns; [`ConstraintSet`] checks the
/// arguments (length and finiteness of `q`, `qdot`) before calling.
pub trait Constraint: fmt::Debug + Send + Sync {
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
    /// The velocity-product term of the authors' reference code (spec tawe.md §7.3, defect
    /// D1), given the exact `jdot_qdot`; only for reproducing reference trajectories. The
    /// default is the reference's doubled term `2 Jdot qdot`.
    fn reference_velocity_product(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        jdot_qdot: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        let _ = (model, data, q, qdot);
        check_len("reference velocity product", out.len(), jdot_qdot.len())?;
        for (o, k) in out.iter_mut().zip(jdot_qdot) {
            *o = 2.0 * k;
        }
        Ok(())
    }
}

/// Which velocity-product term `kappa` the constrained dynamics uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VelocityProduct {
    /// The exact `kappa = Jdot qdot` (so that `rddot = J qddot + kappa`).
    #[default]
    Exact,
    /// The authors' term (spec tawe.md §7.3, defect D1): doubled on position and scalar
    /// rows, plus the derivative of the orientation map on orientation rows. Use it only to
    /// reproduce the reference trajectories.
    Reference,
}

/// A stack of constraints on one model: rows are the constraints' rows in insertion order.
/// Cheap to clone (the constraints are shared).
#[derive(Clone)]
pub struct ConstraintSet {
    nq: usize,
    items: Vec<Arc<dyn Constraint>>,
    offsets: Vec<usize>,
    rows: usize,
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
        check_vector("q", q, self.nq)?;
        if let Some(qd) = qdot {
            check_vector("qdot", qd, self.nq)?;
        }
        Ok(())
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
        for i in 0..self.rows {
            cdata.velocity_product[i] = (0..self.nq)
                .map(|k| cdata.jacobian_dot[(i, k)] * qdot[k])
                .sum();
        }
        Ok(&cdata.jacobian_dot)
    }

    /// The velocity-product term `kappa` of the chosen kind (exact `Jdot qdot`, or the
    /// reference's term of spec tawe.md §7.3 / D1), stored in `cdata`.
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
        match kind {
            VelocityProduct::Exact => Ok(&cdata.velocity_product),
            VelocityProduct::Reference => {
                for (c, &o) in self.items.iter().zip(&self.offsets) {
                    let n = c.rows();
                    let exact = &cdata.velocity_product.as_slice()[o..o + n];
                    let out = &mut cdata.reference_velocity_product.as_mut_slice()[o..o + n];
                    c.reference_velocity_product(model, data, q, qdot, exact, out)?;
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

fn finite(what: &'static str, values: &[f64]) -> Result<()> {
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
    mass_factor: DMatrix<f64>,
    minv_jt: DMatrix<f64>,
    column: DVector<f64>,
    delassus: DMatrix<f64>,
    multipliers: DVector<f64>,
    qddot: DVector<f64>,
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
            minv_jt: DMatrix::zeros(n, m),
            column: DVector::zeros(n),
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

// ---------------------------------------------------------------------------------------
// Frame coincidence.

/// Which parts of two frames a [`FrameCoincidence`] makes coincide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Coincidence {
    /// Position (3 rows) and orientation (3 rows).
    #[default]
    Full,
    /// Origins only (3 rows).
    Position,
    /// Orientations only (3 rows).
    Orientation,
}

impl Coincidence {
    fn position(self) -> bool {
        matches!(self, Coincidence::Full | Coincidence::Position)
    }
    fn orientation(self) -> bool {
        matches!(self, Coincidence::Full | Coincidence::Orientation)
    }
}

/// Loop closure: frame `a` and frame `b`, fixed on bodies of different branches, coincide
/// (spec tawe.md §7.3, rows 1-6).
///
/// * Position rows: `r = d_a - d_b` (world), `J = J_v,a - J_v,b`.
/// * Orientation rows: `e = mu_a ⊗ mu_b*` with the chain-propagated quaternions of
///   [`frame_quaternion`], `r = e_v` (vector part), `J = A_a J_w,a + A_b J_w,b` with
///   `A_a = 1/2 (e_w I - [e_v]x)`, `A_b = -1/2 (e_w I + [e_v]x)`. The quaternion sign matters
///   only for the sign of these rows (at closure `e = +1` or `-1`); it is continuous in `q`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCoincidence {
    name: String,
    frame_a: usize,
    frame_b: usize,
    kind: Coincidence,
}

/// One column of a frame Jacobian and of its time derivative (world axes).
struct FrameColumn {
    linear: Vector3<f64>,
    angular: Vector3<f64>,
    linear_dot: Vector3<f64>,
    angular_dot: Vector3<f64>,
}

/// World position, rotation, linear and angular velocity of a frame (placements and, for
/// the velocities, body twists current).
struct FrameState {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    angular_velocity: Vector3<f64>,
}

fn frame_state(model: &Model, data: &Data, frame: usize, rates: bool) -> FrameState {
    let f = &model.frames[frame];
    let position = crate::kinematics::frame_origin(data, f);
    let (velocity, angular_velocity) = match (f.body, rates) {
        (Some(b), true) => {
            let pose = &data.body_in_world[b];
            let local = f.placement.translation;
            let v = &data.velocity[b];
            (
                pose.rotation * (v.v + v.w.cross(&local)),
                pose.rotation * v.w,
            )
        }
        _ => (Vector3::zeros(), Vector3::zeros()),
    };
    FrameState {
        position,
        velocity,
        angular_velocity,
    }
}

/// Visits the non-zero columns of the Jacobian of frame `frame` and, with `rates`, of its
/// derivative: for a revolute coordinate `c` with world axis `a` through `o`,
/// `J_w = a`, `J_v = a x (p - o)`, `Jdot_w = w_c x a`, `Jdot_v = Jdot_w x (p - o) + a x (pdot - odot)`;
/// for a prismatic coordinate `J_w = 0`, `J_v = a`, `Jdot_w = 0`, `Jdot_v = w_c x a`.
fn frame_columns(
    model: &Model,
    data: &Data,
    frame: usize,
    rates: bool,
    mut visit: impl FnMut(usize, &FrameColumn),
) {
    let Some(body) = model.frames[frame].body else {
        return;
    };
    let s = frame_state(model, data, frame, rates);
    for &c in &model.support[body] {
        let bc = model.coordinate_body[c];
        let (axis, prismatic) = match model.bodies[bc].joint.kind {
            JointKind::Revolute { axis } => (axis, false),
            JointKind::Prismatic { axis } => (axis, true),
            JointKind::Fixed => continue,
        };
        let pose = &data.body_in_world[bc];
        let a = pose.rotation * axis;
        let d = s.position - pose.translation;
        let (linear_dot, angular_dot) = if rates {
            let v = &data.velocity[bc];
            let w = pose.rotation * v.w;
            let ad = w.cross(&a);
            if prismatic {
                (ad, Vector3::zeros())
            } else {
                let odot = pose.rotation * v.v;
                (ad.cross(&d) + a.cross(&(s.velocity - odot)), ad)
            }
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let column = if prismatic {
            FrameColumn {
                linear: a,
                angular: Vector3::zeros(),
                linear_dot,
                angular_dot,
            }
        } else {
            FrameColumn {
                linear: a.cross(&d),
                angular: a,
                linear_dot,
                angular_dot,
            }
        };
        visit(c, &column);
    }
}

/// Orientation error `e = mu_a ⊗ mu_b*` and its maps `A_a`, `A_b`.
struct OrientationError {
    e: Quaternion,
    a_a: Matrix3<f64>,
    a_b: Matrix3<f64>,
}

fn orientation_maps(e: Quaternion) -> (Matrix3<f64>, Matrix3<f64>) {
    let ev = Vector3::new(e[1], e[2], e[3]);
    let s = skew(&ev);
    let i = Matrix3::identity() * e[0];
    ((i - s) * 0.5, -(i + s) * 0.5)
}

impl FrameCoincidence {
    /// The closure `name` between the frames called `frame_a` and `frame_b` of `model`.
    /// Frames fixed on the same body are an error ([`DynamicsError::ClosureOnOneBody`]).
    pub fn new(
        model: &Model,
        name: &str,
        frame_a: &str,
        frame_b: &str,
        kind: Coincidence,
    ) -> Result<Self> {
        let a = model.frame_index(frame_a)?;
        let b = model.frame_index(frame_b)?;
        Self::from_indices(model, name, a, b, kind)
    }

    /// [`FrameCoincidence::new`] with frame indices.
    pub fn from_indices(
        model: &Model,
        name: &str,
        frame_a: usize,
        frame_b: usize,
        kind: Coincidence,
    ) -> Result<Self> {
        let n = model.frames.len();
        for f in [frame_a, frame_b] {
            if f >= n {
                return Err(DynamicsError::DimensionMismatch {
                    what: "frame index",
                    expected: n,
                    got: f,
                });
            }
        }
        let (fa, fb) = (&model.frames[frame_a], &model.frames[frame_b]);
        if fa.body == fb.body {
            return Err(DynamicsError::ClosureOnOneBody {
                constraint: name.to_string(),
                frame_a: fa.name.clone(),
                frame_b: fb.name.clone(),
                body: fa
                    .body
                    .map_or_else(|| "the world".to_string(), |b| model.bodies[b].name.clone()),
            });
        }
        Ok(Self {
            name: name.to_string(),
            frame_a,
            frame_b,
            kind,
        })
    }

    /// The two frames (indices).
    pub fn frames(&self) -> (usize, usize) {
        (self.frame_a, self.frame_b)
    }

    /// The coincidence kind.
    pub fn kind(&self) -> Coincidence {
        self.kind
    }

    fn check_model(&self, model: &Model, q: &[f64]) -> Result<()> {
        check_vector("q", q, model.nq())?;
        let n = model.frames.len();
        if self.frame_a.max(self.frame_b) >= n {
            return Err(DynamicsError::InvalidConstraint {
                constraint: self.name.clone(),
                reason: format!(
                    "frame indices {} and {} do not exist in this model ({n} frames); \
                     use the model the closure was made for",
                    self.frame_a, self.frame_b
                ),
            });
        }
        Ok(())
    }

    fn orientation_error(&self, model: &Model, q: &[f64]) -> OrientationError {
        let fa = &model.frames[self.frame_a];
        let fb = &model.frames[self.frame_b];
        let mu_a = chain_quaternion(model, q, fa.body, &fa.placement.rotation);
        let mu_b = chain_quaternion(model, q, fb.body, &fb.placement.rotation);
        let e = quat_mul(mu_a, [mu_b[0], -mu_b[1], -mu_b[2], -mu_b[3]]);
        let (a_a, a_b) = orientation_maps(e);
        OrientationError { e, a_a, a_b }
    }

    /// `edot = 1/2 (w_a ⊗ e - e ⊗ w_b)` and the derivatives of `A_a`, `A_b`.
    fn orientation_rates(
        err: &OrientationError,
        w_a: &Vector3<f64>,
        w_b: &Vector3<f64>,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let e = err.e;
        let ev = Vector3::new(e[1], e[2], e[3]);
        let ew_dot = 0.5 * ev.dot(&(w_b - w_a));
        let ev_dot = err.a_a * w_a + err.a_b * w_b;
        orientation_maps([ew_dot, ev_dot.x, ev_dot.y, ev_dot.z])
    }
}

impl Constraint for FrameCoincidence {
    fn name(&self) -> &str {
        &self.name
    }

    fn rows(&self) -> usize {
        match self.kind {
            Coincidence::Full => 6,
            Coincidence::Position | Coincidence::Orientation => 3,
        }
    }

    fn residual(&self, model: &Model, data: &mut Data, q: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_model(model, q)?;
        check_len("closure residual", out.len(), self.rows())?;
        let mut row = 0;
        if self.kind.position() {
            update_placements(model, data, q);
            let pa = frame_state(model, data, self.frame_a, false).position;
            let pb = frame_state(model, data, self.frame_b, false).position;
            let d = pa - pb;
            out[..3].copy_from_slice(d.as_slice());
            row = 3;
        }
        if self.kind.orientation() {
            let e = self.orientation_error(model, q).e;
            out[row..row + 3].copy_from_slice(&e[1..4]);
        }
        Ok(())
    }

    fn jacobian(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        mut out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check_model(model, q)?;
        check_len("closure Jacobian rows", out.nrows(), self.rows())?;
        check_len("closure Jacobian columns", out.ncols(), model.nq())?;
        update_placements(model, data, q);
        out.fill(0.0);
        let err = self
            .kind
            .orientation()
            .then(|| self.orientation_error(model, q));
        let orow = if self.kind.position() { 3 } else { 0 };
        for (frame, sign) in [(self.frame_a, 1.0), (self.frame_b, -1.0)] {
            let map = err.as_ref().map(|e| if sign > 0.0 { e.a_a } else { e.a_b });
            frame_columns(model, data, frame, false, |c, col| {
                if self.kind.position() {
                    for k in 0..3 {
                        out[(k, c)] += sign * col.linear[k];
                    }
                }
                if let Some(a) = &map {
                    let w = a * col.angular;
                    for k in 0..3 {
                        out[(orow + k, c)] += w[k];
                    }
                }
            });
        }
        Ok(())
    }

    fn jacobian_derivative(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        mut out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check_model(model, q)?;
        check_vector("qdot", qdot, model.nq())?;
        check_len("closure Jacobian derivative rows", out.nrows(), self.rows())?;
        check_len(
            "closure Jacobian derivative columns",
            out.ncols(),
            model.nq(),
        )?;
        update_placements(model, data, q);
        update_velocities(model, data, qdot);
        out.fill(0.0);
        let orow = if self.kind.position() { 3 } else { 0 };
        let maps = if self.kind.orientation() {
            let err = self.orientation_error(model, q);
            let w_a = frame_state(model, data, self.frame_a, true).angular_velocity;
            let w_b = frame_state(model, data, self.frame_b, true).angular_velocity;
            let (ad_a, ad_b) = Self::orientation_rates(&err, &w_a, &w_b);
            Some([(err.a_a, ad_a), (err.a_b, ad_b)])
        } else {
            None
        };
        for (side, (frame, sign)) in [(self.frame_a, 1.0), (self.frame_b, -1.0)]
            .into_iter()
            .enumerate()
        {
            let map = maps.map(|m| m[side]);
            frame_columns(model, data, frame, true, |c, col| {
                if self.kind.position() {
                    for k in 0..3 {
                        out[(k, c)] += sign * col.linear_dot[k];
                    }
                }
                if let Some((a, ad)) = &map {
                    let w = ad * col.angular + a * col.angular_dot;
                    for k in 0..3 {
                        out[(orow + k, c)] += w[k];
                    }
                }
            });
        }
        Ok(())
    }

    /// Position rows `2 (Jdot qdot)`, orientation rows `Jdot qdot + Adot_a w_a + Adot_b w_b`
    /// (the reference's `CorCons`, spec tawe.md §7.3 and defect D1).
    fn reference_velocity_product(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        jdot_qdot: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        self.check_model(model, q)?;
        check_vector("qdot", qdot, model.nq())?;
        check_len("reference velocity product", out.len(), self.rows())?;
        check_len("exact velocity product", jdot_qdot.len(), self.rows())?;
        let mut row = 0;
        if self.kind.position() {
            for k in 0..3 {
                out[k] = 2.0 * jdot_qdot[k];
            }
            row = 3;
        }
        if self.kind.orientation() {
            update_placements(model, data, q);
            update_velocities(model, data, qdot);
            let err = self.orientation_error(model, q);
            let w_a = frame_state(model, data, self.frame_a, true).angular_velocity;
            let w_b = frame_state(model, data, self.frame_b, true).angular_velocity;
            let (ad_a, ad_b) = Self::orientation_rates(&err, &w_a, &w_b);
            let extra = ad_a * w_a + ad_b * w_b;
            for k in 0..3 {
                out[row + k] = jdot_qdot[row + k] + extra[k];
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Scalar joint-space constraints.

/// A scalar function `phi(q)` of the joint coordinates with its analytic first derivatives
/// and the time derivative of its gradient; wrapped in a [`JointConstraint`] it is the
/// constraint `phi(q) = 0` (one row, `J = dphi/dq`, `Jdot = (H(q) qdot)^T`).
pub trait JointSpaceFunction: fmt::Debug + Send + Sync {
    /// The coordinates `phi` depends on (all other partial derivatives are zero).
    fn coordinates(&self) -> &[usize];
    /// `phi(q)`.
    fn value(&self, q: &[f64]) -> f64;
    /// `dphi/dq_k` for a coordinate `k` of [`JointSpaceFunction::coordinates`].
    fn partial(&self, q: &[f64], k: usize) -> f64;
    /// `d/dt (dphi/dq_k) = sum_j d2phi/(dq_k dq_j) qdot_j`.
    fn partial_rate(&self, q: &[f64], qdot: &[f64], k: usize) -> f64;
}

/// The one-row constraint `phi(q) = 0` of a [`JointSpaceFunction`] (spec tawe.md §7.3,
/// row 7, for the wrist coupling).
#[derive(Clone, Debug)]
pub struct JointConstraint<F> {
    name: String,
    function: F,
}

impl<F: JointSpaceFunction> JointConstraint<F> {
    /// The constraint `name`: `function(q) = 0`. The function's coordinates must exist in
    /// `model`.
    pub fn new(model: &Model, name: &str, function: F) -> Result<Self> {
        if let Some(&c) = function.coordinates().iter().find(|&&c| c >= model.nq()) {
            return Err(DynamicsError::InvalidConstraint {
                constraint: name.to_string(),
                reason: format!(
                    "coordinate index {c} does not exist (the model has {} coordinates)",
                    model.nq()
                ),
            });
        }
        Ok(Self {
            name: name.to_string(),
            function,
        })
    }
    /// The function `phi`.
    pub fn function(&self) -> &F {
        &self.function
    }
    fn check(&self, model: &Model, q: &[f64]) -> Result<()> {
        check_vector("q", q, model.nq())?;
        if self.function.coordinates().iter().any(|&c| c >= model.nq()) {
            return Err(DynamicsError::InvalidConstraint {
                constraint: self.name.clone(),
                reason: "its coordinates do not exist in this model; use the model the \
                         constraint was made for"
                    .into(),
            });
        }
        Ok(())
    }
}

impl<F: JointSpaceFunction> Constraint for JointConstraint<F> {
    fn name(&self) -> &str {
        &self.name
    }
    fn rows(&self) -> usize {
        1
    }
    fn residual(&self, model: &Model, _data: &mut Data, q: &[f64], out: &mut [f64]) -> Result<()> {
        self.check(model, q)?;
        check_len("joint constraint residual", out.len(), 1)?;
        out[0] = self.function.value(q);
        Ok(())
    }
    fn jacobian(
        &self,
        model: &Model,
        _data: &mut Data,
        q: &[f64],
        mut out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check(model, q)?;
        check_len("joint constraint Jacobian rows", out.nrows(), 1)?;
        check_len("joint constraint Jacobian columns", out.ncols(), model.nq())?;
        out.fill(0.0);
        for &c in self.function.coordinates() {
            out[(0, c)] = self.function.partial(q, c);
        }
        Ok(())
    }
    fn jacobian_derivative(
        &self,
        model: &Model,
        _data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        mut out: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        self.check(model, q)?;
        check_vector("qdot", qdot, model.nq())?;
        check_len("joint constraint derivative rows", out.nrows(), 1)?;
        check_len(
            "joint constraint derivative columns",
            out.ncols(),
            model.nq(),
        )?;
        out.fill(0.0);
        for &c in self.function.coordinates() {
            out[(0, c)] = self.function.partial_rate(q, qdot, c);
        }
        Ok(())
    }
}

/// Linear coupling `phi(q) = sum_k c_k q_k - offset` (e.g. a gear or tendon coupling).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearCoupling {
    coordinates: Vec<usize>,
    coefficients: Vec<f64>,
    offset: f64,
}

impl LinearCoupling {
    /// The coupling `sum_k coefficients[k] q[coordinates[k]] = offset`.
    pub fn new(coordinates: &[usize], coefficients: &[f64], offset: f64) -> Result<Self> {
        check_len(
            "linear coupling coefficients",
            coefficients.len(),
            coordinates.len(),
        )?;
        crate::error::check_finite("linear coupling coefficients", coefficients)?;
        crate::error::check_finite("linear coupling offset", &[offset])?;
        Ok(Self {
            coordinates: coordinates.to_vec(),
            coefficients: coefficients.to_vec(),
            offset,
        })
    }
}

impl JointSpaceFunction for LinearCoupling {
    fn coordinates(&self) -> &[usize] {
        &self.coordinates
    }
    fn value(&self, q: &[f64]) -> f64 {
        self.coordinates
            .iter()
            .zip(&self.coefficients)
            .map(|(&c, k)| k * q[c])
            .sum::<f64>()
            - self.offset
    }
    fn partial(&self, _q: &[f64], k: usize) -> f64 {
        self.coordinates
            .iter()
            .zip(&self.coefficients)
            .filter(|(&c, _)| c == k)
            .map(|(_, v)| v)
            .sum()
    }
    fn partial_rate(&self, _q: &[f64], _qdot: &[f64], _k: usize) -> f64 {
        0.0
    }
}

/// Coupling of a multi-axis joint modelled as two identical joints in series (spec tawe.md
/// §7.3, row 7; supplemental Eq. 25): with `mu` the quaternion of the joint group's rotation
/// (the product of its placement and joint rotations, the first placement excluded) and
/// `(x, y, z)` the roll, pitch, yaw (`R = Rz(z) Ry(y) Rx(x)`) of its principal square root
/// `sqrt(mu)` (the half rotation),
///
/// `phi(q) = gain sin(x) sin(z) - mu_y`.
///
/// For `R = (Rz(a) Rx(b))^2`, `sqrt(mu) = qz(a) ⊗ qx(b)`, `(x, y, z) = (b, 0, a)` and
/// `mu_y = 1/2 sin a sin b`: with `gain = 1/2` the constraint holds. The reference's
/// nonholonomic signal is `s = 2 (x, y, z)`; here it is computed from `q` directly.
/// Derivatives are exact (forward-mode dual numbers).
#[derive(Clone, Debug, PartialEq)]
pub struct HalfRotationCoupling {
    coordinates: Vec<usize>,
    axes: Vec<Vector3<f64>>,
    /// Placement rotation of each joint after the first, as a quaternion.
    placements: Vec<Quaternion>,
    gain: f64,
}

impl HalfRotationCoupling {
    /// The coupling of the consecutive revolute joints `joints` (each joint's body is the
    /// child of the previous joint's body), e.g. the wrist `[RUD (z), SP (y), FE (x)]` of
    /// spec tawe.md §2, with gain `gain` (1/2 for two identical joints in series).
    pub fn new(model: &Model, joints: &[&str], gain: f64) -> Result<Self> {
        let bad = |reason: String| DynamicsError::InvalidConstraint {
            constraint: format!("half-rotation coupling of {joints:?}"),
            reason,
        };
        if joints.is_empty() {
            return Err(bad("it needs at least one joint".into()));
        }
        if !gain.is_finite() {
            return Err(bad(format!("gain {gain} is not finite")));
        }
        let mut coordinates = Vec::with_capacity(joints.len());
        let mut axes = Vec::with_capacity(joints.len());
        let mut placements = Vec::with_capacity(joints.len());
        let mut previous: Option<usize> = None;
        for (k, name) in joints.iter().enumerate() {
            let b = model
                .bodies
                .iter()
                .position(|b| b.joint.name == *name)
                .ok_or_else(|| bad(format!("joint '{name}' does not exist")))?;
            let body = &model.bodies[b];
            let (JointKind::Revolute { axis }, Some(c)) = (&body.joint.kind, body.joint.coordinate)
            else {
                return Err(bad(format!(
                    "joint '{name}' is {}; all joints must be revolute",
                    body.joint.kind.name()
                )));
            };
            if let Some(p) = previous {
                if body.parent != Some(p) {
                    return Err(bad(format!(
                        "joint '{name}' does not follow joint '{}' directly (its body's parent \
                         must be the previous joint's body)",
                        joints[k - 1]
                    )));
                }
                placements.push(quaternion_from_rotation(&body.placement.rotation));
            }
            coordinates.push(c);
            axes.push(*axis);
            previous = Some(b);
        }
        Ok(Self {
            coordinates,
            axes,
            placements,
            gain,
        })
    }

    /// The gain `c_w`.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// `phi` for coordinates given as generic scalars (in the order of `coordinates`).
    fn evaluate<T: Real>(&self, angle: impl Fn(usize) -> T) -> T {
        let mut mu = quat_axis_angle(&self.axes[0], angle(0));
        for k in 1..self.axes.len() {
            mu = quat_mul(mu, quat_constant(&self.placements[k - 1]));
            mu = quat_mul(mu, quat_axis_angle(&self.axes[k], angle(k)));
        }
        // Principal square root of mu.
        let half = T::constant(0.5);
        let w = ((T::constant(1.0) + mu[0]) * half).sqrt();
        let d = w + w;
        let r = [w, mu[1] / d, mu[2] / d, mu[3] / d];
        // sin(roll) and sin(yaw) of the zyx angles of r (sin atan2(a, b) = a / hypot(a, b)).
        let two = T::constant(2.0);
        let ax = two * (r[2] * r[3] + r[0] * r[1]);
        let bx = r[0] * r[0] - r[1] * r[1] - r[2] * r[2] + r[3] * r[3];
        let az = two * (r[1] * r[2] + r[0] * r[3]);
        let bz = r[0] * r[0] + r[1] * r[1] - r[2] * r[2] - r[3] * r[3];
        let sin_x = ax / (ax * ax + bx * bx).sqrt();
        let sin_z = az / (az * az + bz * bz).sqrt();
        T::constant(self.gain) * sin_x * sin_z - mu[2]
    }
}

impl JointSpaceFunction for HalfRotationCoupling {
    fn coordinates(&self) -> &[usize] {
        &self.coordinates
    }
    fn value(&self, q: &[f64]) -> f64 {
        self.evaluate(|k| q[self.coordinates[k]])
    }
    fn partial(&self, q: &[f64], k: usize) -> f64 {
        self.evaluate(|j| {
            let c = self.coordinates[j];
            Dual {
                re: q[c],
                eps: if c == k { 1.0 } else { 0.0 },
            }
        })
        .eps
    }
    fn partial_rate(&self, q: &[f64], qdot: &[f64], k: usize) -> f64 {
        self.evaluate(|j| {
            let c = self.coordinates[j];
            Dual {
                re: Dual {
                    re: q[c],
                    eps: qdot[c],
                },
                eps: Dual {
                    re: if c == k { 1.0 } else { 0.0 },
                    eps: 0.0,
                },
            }
        })
        .eps
        .eps
    }
}

// ---------------------------------------------------------------------------------------
// Allocation-free products (nalgebra hands large dynamic products to a packing GEMM that
// allocates).

/// `out = a b` (shapes must agree).
pub(crate) fn mul_into(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    debug_assert!(a.ncols() == b.nrows() && out.nrows() == a.nrows() && out.ncols() == b.ncols());
    out.fill(0.0);
    for j in 0..b.ncols() {
        for k in 0..a.ncols() {
            let bkj = b[(k, j)];
            if bkj != 0.0 {
                for i in 0..a.nrows() {
                    out[(i, j)] += a[(i, k)] * bkj;
                }
            }
        }
    }
}

/// `out = a^T b` (shapes must agree); `b` and `out` may be column vectors.
pub(crate) fn tr_mul_into<C1, C2>(
    a: &DMatrix<f64>,
    b: &nalgebra::Matrix<f64, nalgebra::Dyn, C1, nalgebra::VecStorage<f64, nalgebra::Dyn, C1>>,
    out: &mut nalgebra::Matrix<
        f64,
        nalgebra::Dyn,
        C2,
        nalgebra::VecStorage<f64, nalgebra::Dyn, C2>,
    >,
) where
    C1: nalgebra::Dim,
    C2: nalgebra::Dim,
{
    debug_assert!(a.nrows() == b.nrows() && out.nrows() == a.ncols() && out.ncols() == b.ncols());
    for j in 0..b.ncols() {
        for i in 0..a.ncols() {
            out[(i, j)] = a.column(i).dot(&b.column(j));
        }
    }
}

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
    /// The reference's "soft constraint" `c (r + rdot)` (spec tawe.md §8):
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

/// Constrained forward dynamics with Lagrange multipliers (spec tawe.md §8):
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
    constraints.residual(model, data, cdata, q)?;
    constraints.jacobian(model, data, cdata, q)?;
    constraints.velocity_product(model, data, cdata, q, qdot, settings.velocity_product)?;
    let m = constraints.rows();
    // f = tau - (C qdot + g) - D qdot
    let bias = bias_force(model, data, q, qdot)?;
    for i in 0..n {
        cdata.qddot[i] = tau[i] - bias[i] - model.damping[i] * qdot[i];
    }
    let mass = inertia_matrix(model, data, q)?;
    cdata.mass_factor.copy_from(mass);
    cholesky_in_place(&mut cdata.mass_factor)?;
    // y = M^-1 f (in qddot), X = M^-1 J^T.
    cholesky_solve_in_place(&cdata.mass_factor, &mut cdata.qddot);
    for j in 0..m {
        for i in 0..n {
            cdata.column[i] = cdata.jacobian[(j, i)];
        }
        cholesky_solve_in_place(&cdata.mass_factor, &mut cdata.column);
        cdata.minv_jt.set_column(j, &cdata.column);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_numbers_differentiate_exactly() {
        // f(x) = sin(x) sqrt(x) / cos(x); compare with the analytic derivatives.
        let f = |x: Dual<Dual<f64>>| x.sin() * x.sqrt() / x.cos();
        let x0 = 0.7_f64;
        let x = Dual {
            re: Dual { re: x0, eps: 1.0 },
            eps: Dual { re: 1.0, eps: 0.0 },
        };
        let y = f(x);
        let g = |x: f64| x.sin() * x.sqrt() / x.cos();
        let d1 = |x: f64| {
            (x.cos() * x.sqrt() + x.sin() / (2.0 * x.sqrt())) / x.cos()
                + x.sin() * x.sqrt() * x.sin() / (x.cos() * x.cos())
        };
        let h = 1e-5;
        let d2 = (d1(x0 + h) - d1(x0 - h)) / (2.0 * h);
        assert!((y.re.re - g(x0)).abs() < 1e-15);
        assert!((y.eps.re - d1(x0)).abs() < 1e-14);
        assert!((y.re.eps - d1(x0)).abs() < 1e-14);
        assert!((y.eps.eps - d2).abs() < 1e-8 * d2.abs());
    }

    #[test]
    fn quaternion_of_rotation_round_trips_with_positive_scalar() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for angle in [0.0, 0.4, -2.0, 3.0, -3.1] {
            let r = crate::spatial::axis_angle_rotation(&axis, angle);
            let q = quaternion_from_rotation(&r);
            let expect: Quaternion = quat_axis_angle(&axis, angle);
            let sign = if expect[0] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                assert!((q[k] - sign * expect[k]).abs() < 1e-15, "{angle}: {q:?}");
            }
            assert!(q[0] >= 0.0);
        }
    }

    #[test]
    fn half_rotation_coupling_vanishes_on_squared_rotations() {
        // R = (Rz(a) Rx(b))^2 expressed as Rz(q1) Ry(q3) Rx(q2): extract the zyx angles.
        let (a, b) = (0.3_f64, -0.5_f64);
        let half = quat_mul(
            quat_axis_angle(&Vector3::z(), a),
            quat_axis_angle(&Vector3::x(), b),
        );
        let mu = quat_mul(half, half);
        let (w, x, y, z) = (mu[0], mu[1], mu[2], mu[3]);
        let roll = (2.0 * (y * z + w * x)).atan2(w * w - x * x - y * y + z * z);
        let pitch = (-2.0 * (x * z - w * y)).asin();
        let yaw = (2.0 * (x * y + w * z)).atan2(w * w + x * x - y * y - z * z);
        let coupling = HalfRotationCoupling {
            coordinates: vec![0, 1, 2],
            axes: vec![Vector3::z(), Vector3::y(), Vector3::x()],
            placements: vec![[1.0, 0.0, 0.0, 0.0]; 2],
            gain: 0.5,
        };
        // Coordinates in chain order z, y, x.
        let q = [yaw, pitch, roll];
        assert!(coupling.value(&q).abs() < 1e-15, "{}", coupling.value(&q));
        // Not zero off the constraint.
        assert!(coupling.value(&[yaw, pitch + 0.1, roll]).abs() > 1e-3);
    }
}
