//! The nearest point, in the metric of an SPD matrix `W`, of a ten-parameter body set
//! `{x : F(x) = F_0 + sum_k x_k F_k >= 0 (4x4), A x <= b}` (pseudo-inertia or second-moment
//! LMI plus linear constraints), `argmin ½ (x - y)^T W (x - y)`, by the log-barrier
//! path-following method (Boyd & Vandenberghe, "Convex Optimization", 2004, Sec. 11.3, with
//! the matrix barrier `-log det F` of Sec. 11.6): Newton centring of
//! `t ½ |x - y|_W^2 - log det F(x) - sum log(b_i - a_i^T x)` with backtracking, `t` raised
//! geometrically. The result is strictly feasible (`F(x)` positive definite).
//!
//! Every outer step also evaluates the Lagrange dual at `Lambda = F(x)^-1 / t`,
//! `mu_i = 1 / (t s_i)` (dual feasible), so the returned gap `f(x) - g(Lambda, mu)` certifies
//! `½ |x - x*|_W^2 <= gap` and, for every `z` in the set, `(y - x)^T W (z - x) <= gap`-size
//! terms (exact projection: `<= 0`). Iterations are capped (bounded time); allocation-free.

use nalgebra::{Matrix4, SMatrix, SVector};

use crate::polyhedral::ProjectionFailure;

/// Number of parameters of a body block handled here.
pub const BODY_PARAMETERS: usize = 10;

type Vector10 = SVector<f64, BODY_PARAMETERS>;
type Matrix10 = SMatrix<f64, BODY_PARAMETERS, BODY_PARAMETERS>;

/// Relative duality gap at which the path following stops (relative to
/// `½ |y - start|_W^2`, the size of the update).
pub const RELATIVE_GAP: f64 = 1e-8;

/// Fraction of the way from the warm start to the interior point where the path following
/// starts.
const START_TOWARDS_INTERIOR: f64 = 0.1;

/// Growth of the barrier parameter `t` per outer step.
const T_GROWTH: f64 = 20.0;
/// Outer and Newton iteration caps (bounded time).
const MAX_OUTER: usize = 40;
const MAX_NEWTON: usize = 30;

/// What one projection did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrahedralOutcome {
    /// Whether the point was outside (and moved).
    pub moved: bool,
    /// Newton steps taken.
    pub newton_steps: usize,
    /// Certified duality gap of the result (0 if the point was inside).
    pub gap: f64,
    /// The gap aimed at, `RELATIVE_GAP ½ |y - start|_W^2` (the result meets it unless the
    /// path following stalled at round-off).
    pub tolerance: f64,
}

impl SpectrahedralOutcome {
    /// Whether the certified gap meets the tolerance.
    pub fn converged(&self) -> bool {
        self.gap <= self.tolerance
    }
}

/// The barrier projector (module doc).
#[derive(Clone, Debug)]
pub struct SpectrahedralProjector {
    metric: Matrix10,
    metric_inverse: Matrix10,
    constant: Matrix4<f64>,
    basis: [Matrix4<f64>; BODY_PARAMETERS],
    lmi_size: usize,
    rows: Vec<Vector10>,
    bounds: Vec<f64>,
    interior: Vector10,
    slack: Vec<f64>,
}

/// `F(x)`.
fn lmi_value(
    constant: &Matrix4<f64>,
    basis: &[Matrix4<f64>; BODY_PARAMETERS],
    x: &Vector10,
) -> Matrix4<f64> {
    let mut f = *constant;
    for k in 0..BODY_PARAMETERS {
        if x[k] != 0.0 {
            f += basis[k] * x[k];
        }
    }
    f
}

impl SpectrahedralProjector {
    /// A projector for the LMI `constant + sum x_k basis[k]` of effective size `lmi_size`
    /// (3 when `constant` pads a 3x3 inequality with a unit entry, else 4), the rows
    /// `rows x <= bounds`, the metric `W` with inverse `metric_inverse`, and a strictly
    /// feasible point `interior`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        constant: Matrix4<f64>,
        basis: [Matrix4<f64>; BODY_PARAMETERS],
        lmi_size: usize,
        rows: Vec<[f64; BODY_PARAMETERS]>,
        bounds: Vec<f64>,
        metric: Matrix10,
        metric_inverse: Matrix10,
        interior: [f64; BODY_PARAMETERS],
    ) -> Self {
        let m = rows.len();
        Self {
            metric,
            metric_inverse,
            constant,
            basis,
            lmi_size,
            rows: rows
                .iter()
                .map(|r| Vector10::from_column_slice(r))
                .collect(),
            bounds,
            interior: Vector10::from_column_slice(&interior),
            slack: vec![0.0; m],
        }
    }

    /// Replaces the linear rows (same number, from a matrix with ten columns) and the interior
    /// point, e.g. after the geometry changed; no allocation.
    pub fn set_rows_and_interior(&mut self, rows: &nalgebra::DMatrix<f64>, interior: &[f64]) {
        for (i, r) in self.rows.iter_mut().enumerate() {
            for k in 0..BODY_PARAMETERS {
                r[k] = rows[(i, k)];
            }
        }
        self.interior.copy_from_slice(interior);
    }

    /// Whether `x` is strictly feasible: `F(x)` positive definite and every slack `> 0`.
    fn strictly_feasible(&self, x: &Vector10) -> bool {
        lmi_value(&self.constant, &self.basis, x)
            .cholesky()
            .is_some()
            && self
                .rows
                .iter()
                .zip(&self.bounds)
                .all(|(a, b)| b - a.dot(x) > 0.0)
    }

    /// Whether `x` is strictly feasible (public form).
    pub fn contains_strictly(&self, x: &[f64]) -> bool {
        x.len() == BODY_PARAMETERS && self.strictly_feasible(&Vector10::from_column_slice(x))
    }

    /// Barrier objective `t ½ |x - y|_W^2 - log det F(x) - sum log s_i`, `None` outside.
    fn objective(&self, t: f64, x: &Vector10, y: &Vector10) -> Option<f64> {
        let c = lmi_value(&self.constant, &self.basis, x).cholesky()?;
        let mut log_det = 0.0;
        for i in 0..4 {
            log_det += 2.0 * c.l_dirty()[(i, i)].ln();
        }
        let mut barrier = -log_det;
        for (a, b) in self.rows.iter().zip(&self.bounds) {
            let s = b - a.dot(x);
            if s.is_nan() || s <= 0.0 {
                return None;
            }
            barrier -= s.ln();
        }
        let d = x - y;
        Some(t * 0.5 * d.dot(&(self.metric * d)) + barrier)
    }

    /// Replaces `point` (the point `y`) by its projection; `start` must lie in the set (it is
    /// pulled halfway towards the interior point when on the boundary).
    pub fn project(
        &mut self,
        point: &mut [f64],
        start: &[f64],
    ) -> Result<SpectrahedralOutcome, ProjectionFailure> {
        let y = Vector10::from_column_slice(point);
        if self.strictly_feasible(&y) {
            return Ok(SpectrahedralOutcome {
                moved: false,
                newton_steps: 0,
                gap: 0.0,
                tolerance: 0.0,
            });
        }
        // the gap is measured against the size of the update, `½ |y - start|_W^2` (the
        // Euler term of the Lyapunov function is of that size)
        let from = Vector10::from_column_slice(start);
        let tolerance = RELATIVE_GAP * 0.5 * (y - from).dot(&(self.metric * (y - from)));
        // start a tenth of the way to the interior point: the smallest eigenvalue of F and
        // the slacks are then at least a tenth of the interior point's (concavity)
        let mut x = from + (self.interior - from) * START_TOWARDS_INTERIOR;
        if !self.strictly_feasible(&x) {
            x = self.interior;
        }
        let nu = (self.lmi_size + self.rows.len()) as f64;
        let d0 = 0.5 * (y - x).dot(&(self.metric * (y - x)));
        let mut t = nu / d0.max(f64::MIN_POSITIVE);
        let mut newton_steps = 0;
        let mut best = x;
        let mut gap = f64::INFINITY;
        let mut stalled = 0;
        for _ in 0..MAX_OUTER {
            // loose centring on the way, tight once nu / t is at the tolerance
            let last = nu / t <= 0.5 * tolerance;
            // (the decrement's round-off floor is near 1e-11 at large t)
            let centred = if last { 1e-10 } else { 1e-6 };
            for _ in 0..MAX_NEWTON {
                let f = lmi_value(&self.constant, &self.basis, &x);
                let Some(chol) = f.cholesky() else {
                    return Err(ProjectionFailure::Singular);
                };
                let f_inv = chol.inverse();
                for (i, (a, b)) in self.rows.iter().zip(&self.bounds).enumerate() {
                    self.slack[i] = b - a.dot(&x);
                }
                let mut g = self.metric * (x - y) * t;
                let mut h = self.metric * t;
                let mut products = [Matrix4::zeros(); BODY_PARAMETERS];
                for k in 0..BODY_PARAMETERS {
                    products[k] = f_inv * self.basis[k];
                    g[k] -= products[k].trace();
                }
                for k in 0..BODY_PARAMETERS {
                    for l in k..BODY_PARAMETERS {
                        let v = products[k].transpose().component_mul(&products[l]).sum();
                        h[(k, l)] += v;
                        if l != k {
                            h[(l, k)] += v;
                        }
                    }
                }
                for (i, a) in self.rows.iter().enumerate() {
                    let s = self.slack[i];
                    g += a / s;
                    h += a * a.transpose() / (s * s);
                }
                let Some(hc) = h.cholesky() else {
                    return Err(ProjectionFailure::Singular);
                };
                let step = -hc.solve(&g);
                // Newton decrement lambda^2 (affine invariant)
                let decrement = -g.dot(&step);
                if decrement.is_nan() || decrement <= centred {
                    break;
                }
                newton_steps += 1;
                // lambda < 1/4: the full step stays feasible and converges quadratically
                // (self-concordance, Boyd & Vandenberghe Sec. 9.6.4); no objective
                // comparison, whose round-off grows with t
                if decrement < 0.0625 {
                    let trial = x + step;
                    if self.strictly_feasible(&trial) {
                        x = trial;
                        if decrement < centred {
                            break;
                        }
                        continue;
                    }
                }
                let Some(f0) = self.objective(t, &x, &y) else {
                    return Err(ProjectionFailure::Singular);
                };
                let slope = g.dot(&step);
                let mut alpha = 1.0;
                let mut accepted = false;
                for _ in 0..60 {
                    let trial = x + step * alpha;
                    if let Some(f1) = self.objective(t, &trial, &y) {
                        if f1 <= f0 + 0.25 * alpha * slope {
                            x = trial;
                            accepted = true;
                            break;
                        }
                    }
                    alpha *= 0.5;
                }
                if !accepted {
                    break;
                }
            }
            if last {
                let g = self.certified_gap(t, &x, &y);
                if g < gap {
                    gap = g;
                    best = x;
                    stalled = 0;
                } else {
                    stalled += 1;
                }
                if gap <= tolerance || stalled >= 2 {
                    break;
                }
            }
            t *= T_GROWTH;
        }
        let x = best;
        point.copy_from_slice(x.as_slice());
        Ok(SpectrahedralOutcome {
            moved: true,
            newton_steps,
            gap,
            tolerance,
        })
    }

    /// `f(x) - g(Lambda, mu)` at `Lambda = F(x)^-1 / t`, `mu_i = 1 / (t s_i)`.
    fn certified_gap(&self, t: f64, x: &Vector10, y: &Vector10) -> f64 {
        let f = lmi_value(&self.constant, &self.basis, x);
        let Some(chol) = f.cholesky() else {
            return f64::INFINITY;
        };
        let lambda = chol.inverse() / t;
        let mut v = Vector10::zeros();
        for k in 0..BODY_PARAMETERS {
            v[k] = lambda.component_mul(&self.basis[k]).sum();
        }
        let mut mu_b = 0.0;
        for (a, b) in self.rows.iter().zip(&self.bounds) {
            let mu = 1.0 / (t * (b - a.dot(x)));
            v -= a * mu;
            mu_b += mu * b;
        }
        let dual = -0.5 * v.dot(&(self.metric_inverse * v))
            - y.dot(&v)
            - lambda.component_mul(&self.constant).sum()
            - mu_b;
        let d = x - y;
        let primal = 0.5 * d.dot(&(self.metric * d));
        (primal - dual).max(0.0)
    }
}
