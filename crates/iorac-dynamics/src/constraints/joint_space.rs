//! Scalar joint-space constraints `phi(q) = 0` with analytic gradient and gradient rate:
//! linear couplings and the half-rotation coupling of two identical joints in series.

use super::*;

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
    /// [`JointSpaceFunction::partial`] for every coordinate of
    /// [`JointSpaceFunction::coordinates`], in that order, into `out`; by default one call
    /// each (a function may compute them together).
    fn gradient(&self, q: &[f64], out: &mut [f64]) {
        for (o, &c) in out.iter_mut().zip(self.coordinates()) {
            *o = self.partial(q, c);
        }
    }
    /// [`JointSpaceFunction::partial_rate`] for every coordinate, like
    /// [`JointSpaceFunction::gradient`].
    fn gradient_rate(&self, q: &[f64], qdot: &[f64], out: &mut [f64]) {
        for (o, &c) in out.iter_mut().zip(self.coordinates()) {
            *o = self.partial_rate(q, qdot, c);
        }
    }
    /// [`JointSpaceFunction::value`] (returned), [`JointSpaceFunction::gradient`] into
    /// `gradient` and [`JointSpaceFunction::gradient_rate`] into `rate` with the same
    /// numbers; by default the three calls (a function may compute them together).
    fn value_gradient_rate(
        &self,
        q: &[f64],
        qdot: &[f64],
        gradient: &mut [f64],
        rate: &mut [f64],
    ) -> f64 {
        self.gradient(q, gradient);
        self.gradient_rate(q, qdot, rate);
        self.value(q)
    }
}

/// Most coordinates a function's gradient is computed for in one evaluation
/// ([`JointConstraint`] asks for the gradient of longer ones coordinate by coordinate).
const BATCH: usize = 4;

/// The one-row constraint `phi(q) = 0` of a [`JointSpaceFunction`] (docs/models/tawe.md#constraints,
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

impl<F: JointSpaceFunction + 'static> Constraint for JointConstraint<F> {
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
        zero_rows(&mut out);
        let coordinates = self.function.coordinates();
        if coordinates.len() <= BATCH {
            let mut gradient = [0.0; BATCH];
            self.function
                .gradient(q, &mut gradient[..coordinates.len()]);
            for (&c, g) in coordinates.iter().zip(gradient) {
                out[(0, c)] = g;
            }
        } else {
            for &c in coordinates {
                out[(0, c)] = self.function.partial(q, c);
            }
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
        zero_rows(&mut out);
        let coordinates = self.function.coordinates();
        if coordinates.len() <= BATCH {
            let mut rate = [0.0; BATCH];
            self.function
                .gradient_rate(q, qdot, &mut rate[..coordinates.len()]);
            for (&c, r) in coordinates.iter().zip(rate) {
                out[(0, c)] = r;
            }
        } else {
            for &c in coordinates {
                out[(0, c)] = self.function.partial_rate(q, qdot, c);
            }
        }
        Ok(())
    }
    /// Value, gradient and gradient rate from one
    /// [`JointSpaceFunction::value_gradient_rate`] (up to `BATCH` coordinates).
    fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        qdot: &[f64],
        residual: &mut [f64],
        mut jacobian: DMatrixViewMut<'_, f64>,
        mut jacobian_dot: DMatrixViewMut<'_, f64>,
    ) -> Result<()> {
        let coordinates = self.function.coordinates();
        if coordinates.len() > BATCH {
            self.residual(model, data, q, residual)?;
            self.jacobian(model, data, q, jacobian)?;
            return self.jacobian_derivative(model, data, q, qdot, jacobian_dot);
        }
        self.check(model, q)?;
        check_vector("qdot", qdot, model.nq())?;
        check_len("joint constraint residual", residual.len(), 1)?;
        check_len("joint constraint Jacobian rows", jacobian.nrows(), 1)?;
        check_len(
            "joint constraint Jacobian columns",
            jacobian.ncols(),
            model.nq(),
        )?;
        check_len("joint constraint derivative rows", jacobian_dot.nrows(), 1)?;
        check_len(
            "joint constraint derivative columns",
            jacobian_dot.ncols(),
            model.nq(),
        )?;
        let (mut gradient, mut rate) = ([0.0; BATCH], [0.0; BATCH]);
        let n = coordinates.len();
        residual[0] =
            self.function
                .value_gradient_rate(q, qdot, &mut gradient[..n], &mut rate[..n]);
        zero_rows(&mut jacobian);
        zero_rows(&mut jacobian_dot);
        for ((&c, g), r) in coordinates.iter().zip(gradient).zip(rate) {
            jacobian[(0, c)] = g;
            jacobian_dot[(0, c)] = r;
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

/// Coupling of a multi-axis joint modelled as two identical joints in series (docs/models/tawe.md#wrist-coupling;
/// supplement Eq. 25): with `mu` the quaternion of the joint group's rotation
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
    pub(crate) coordinates: Vec<usize>,
    pub(crate) axes: Vec<Vector3<f64>>,
    /// Placement rotation of each joint after the first, as a quaternion.
    pub(crate) placements: Vec<Quaternion>,
    pub(crate) gain: f64,
}

impl HalfRotationCoupling {
    /// The coupling of the consecutive revolute joints `joints` (each joint's body is the
    /// child of the previous joint's body), e.g. the wrist `[RUD (z), SP (y), FE (x)]` of
    /// docs/models/tawe.md#coordinates, with gain `gain` (1/2 for two identical joints in series).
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
            mu = quat_mul_constant(mu, &self.placements[k - 1]);
            let (s, c) = angle(k).scale(0.5).sin_cos();
            mu = quat_mul_axis(mu, &self.axes[k], s, c);
        }
        // Principal square root of mu (products with constants as `scale`, squares as
        // `square`: the numbers of the plain products, with less work for the
        // derivative scalars).
        let w = (T::constant(1.0) + mu[0]).scale(0.5).sqrt();
        let d = w + w;
        let r = [w, mu[1] / d, mu[2] / d, mu[3] / d];
        let squares = r.map(T::square);
        // sin(roll) and sin(yaw) of the zyx angles of r (sin atan2(a, b) = a / hypot(a, b)).
        let ax = (r[2] * r[3] + r[0] * r[1]).scale(2.0);
        let bx = squares[0] - squares[1] - squares[2] + squares[3];
        let az = (r[1] * r[2] + r[0] * r[3]).scale(2.0);
        let bz = squares[0] + squares[1] - squares[2] - squares[3];
        let sin_x = ax / (ax.square() + bx.square()).sqrt();
        let sin_z = az / (az.square() + bz.square()).sqrt();
        sin_x.scale(self.gain) * sin_z - mu[2]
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
    fn gradient(&self, q: &[f64], out: &mut [f64]) {
        match self.coordinates.len() {
            1 => self.gradient_of::<1>(q, out),
            2 => self.gradient_of::<2>(q, out),
            3 => self.gradient_of::<3>(q, out),
            4 => self.gradient_of::<4>(q, out),
            _ => {
                for (o, &c) in out.iter_mut().zip(&self.coordinates) {
                    *o = self.partial(q, c);
                }
            }
        }
    }
    fn gradient_rate(&self, q: &[f64], qdot: &[f64], out: &mut [f64]) {
        match self.coordinates.len() {
            1 => self.gradient_rate_of::<1>(q, qdot, out),
            2 => self.gradient_rate_of::<2>(q, qdot, out),
            3 => self.gradient_rate_of::<3>(q, qdot, out),
            4 => self.gradient_rate_of::<4>(q, qdot, out),
            _ => {
                for (o, &c) in out.iter_mut().zip(&self.coordinates) {
                    *o = self.partial_rate(q, qdot, c);
                }
            }
        }
    }
    fn value_gradient_rate(
        &self,
        q: &[f64],
        qdot: &[f64],
        gradient: &mut [f64],
        rate: &mut [f64],
    ) -> f64 {
        match self.coordinates.len() {
            1 => self.value_gradient_rate_of::<1>(q, qdot, gradient, rate),
            2 => self.value_gradient_rate_of::<2>(q, qdot, gradient, rate),
            3 => self.value_gradient_rate_of::<3>(q, qdot, gradient, rate),
            4 => self.value_gradient_rate_of::<4>(q, qdot, gradient, rate),
            _ => {
                self.gradient(q, gradient);
                self.gradient_rate(q, qdot, rate);
                self.value(q)
            }
        }
    }
}

impl HalfRotationCoupling {
    /// The gradient from one evaluation seeded with `e_j` for the j-th of the `N`
    /// coordinates (per direction the arithmetic of `partial`).
    fn gradient_of<const N: usize>(&self, q: &[f64], out: &mut [f64]) {
        let jet: Jet<f64, N> = self.evaluate(|j| Jet {
            re: q[self.coordinates[j]],
            grad: std::array::from_fn(|k| if k == j { 1.0 } else { 0.0 }),
        });
        for (o, g) in out.iter_mut().zip(jet.grad) {
            *o = g;
        }
    }
    /// The gradient rate from one evaluation (per direction the arithmetic of
    /// `partial_rate`).
    fn gradient_rate_of<const N: usize>(&self, q: &[f64], qdot: &[f64], out: &mut [f64]) {
        let jet = self.rate_jet::<N>(q, qdot);
        for (o, g) in out.iter_mut().zip(jet.grad) {
            *o = g.eps;
        }
    }
    /// Value, gradient and gradient rate from the one evaluation of `gradient_rate_of`:
    /// its real parts are the arithmetic of `value` (`re.re`) and of `gradient_of`
    /// (`grad[k].re`) operation for operation, so the numbers are theirs.
    fn value_gradient_rate_of<const N: usize>(
        &self,
        q: &[f64],
        qdot: &[f64],
        gradient: &mut [f64],
        rate: &mut [f64],
    ) -> f64 {
        let jet = self.rate_jet::<N>(q, qdot);
        for ((g, r), d) in gradient.iter_mut().zip(rate.iter_mut()).zip(jet.grad) {
            *g = d.re;
            *r = d.eps;
        }
        jet.re.re
    }
    /// `phi` with each coordinate seeded as `(q + qdot t) + e_j`: value in `re.re`,
    /// gradient in `grad[j].re`, gradient rate in `grad[j].eps`.
    fn rate_jet<const N: usize>(&self, q: &[f64], qdot: &[f64]) -> Jet<Dual<f64>, N> {
        self.evaluate(|j| {
            let c = self.coordinates[j];
            Jet {
                re: Dual {
                    re: q[c],
                    eps: qdot[c],
                },
                grad: std::array::from_fn(|k| Dual {
                    re: if k == j { 1.0 } else { 0.0 },
                    eps: 0.0,
                }),
            }
        })
    }
}
