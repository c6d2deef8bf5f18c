//! The nearest point of a polyhedron `{x : A x <= b}` in the metric of an SPD matrix `W`,
//! `argmin ½ (x - y)^T W (x - y)`, by the dual active-set method of Goldfarb & Idnani
//! ("A numerically stable dual method for solving strictly convex quadratic programs",
//! Math. Programming 27, 1983): start at the unconstrained minimiser `y`, add the most
//! violated constraint, step in the primal and the dual until it is satisfied, dropping an
//! active constraint whose multiplier would turn negative. Exact after finitely many steps.
//!
//! A point inside the polyhedron (up to the round-off of evaluating a constraint) is
//! returned unchanged (the projection is idempotent). A point outside is projected onto the
//! polyhedron shrunk by a round-off margin `64 eps (|b_i| + |a_i|_1 |y|_inf)` per constraint,
//! so that the result satisfies every constraint in floating point; the margin is far below
//! any physical tolerance (a true parameter within it of the boundary would be the only case
//! where the Lyapunov argument needs the unshrunk set).
//!
//! Only `P = W^-1` is needed (the adaptation gain `Gamma^-1` itself): the iterate is
//! `x = y - P A_act^T lambda`. `P A^T` and `A P A^T` are formed once; an iteration factors
//! the active part of `A P A^T` (at most `n x n`, in a workspace per size). Allocation-free
//! after construction.

use iorac_dynamics::{cholesky_in_place, cholesky_solve_in_place};
use nalgebra::{DMatrix, DVector};

use crate::parameter_set::ROUND_OFF;

/// Why a projection did not finish.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProjectionFailure {
    /// The constraints admit no point (cannot happen for a validated set).
    Infeasible,
    /// The iteration limit was reached (numerical trouble).
    IterationLimit,
    /// A factorisation failed (numerical trouble).
    Singular,
}

/// What one projection did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PolyhedralOutcome {
    /// Whether the point was outside (and moved).
    pub moved: bool,
    /// Constraint additions and removals performed.
    pub iterations: usize,
}

/// The Goldfarb-Idnani projector for fixed `A` and `P = W^-1` (module doc).
#[derive(Clone, Debug)]
pub struct PolyhedralProjector {
    /// The constraint normals `a_i` as columns (n x m: contiguous per constraint).
    normals: DMatrix<f64>,
    /// `A` (m x n), for all of `A x` in one product.
    rows: DMatrix<f64>,
    /// Workspace of `A x`.
    values: DVector<f64>,
    metric_inverse: DMatrix<f64>,
    /// `P A^T` (n x m).
    pa: DMatrix<f64>,
    /// `A P A^T` (m x m).
    gram: DMatrix<f64>,
    active: Vec<usize>,
    is_active: Vec<bool>,
    multipliers: DVector<f64>,
    shrunk: DVector<f64>,
    /// `factors[k - 1]`: workspace for the Cholesky factor of a k-constraint active set.
    factors: Vec<DMatrix<f64>>,
    /// `couplings[k - 1]`: `A_act P a_p`, then `r`, for k active constraints.
    couplings: Vec<DVector<f64>>,
    max_iterations: usize,
}

impl PolyhedralProjector {
    /// A projector onto `{x : rows x <= b}` (b given per call) in the metric `W` with
    /// `W^-1 = metric_inverse` (SPD, checked by the caller).
    pub fn new(rows: DMatrix<f64>, metric_inverse: DMatrix<f64>) -> Self {
        let (m, n) = rows.shape();
        let cap = m.min(n).max(1);
        let mut s = Self {
            pa: DMatrix::zeros(n, m),
            gram: DMatrix::zeros(m, m),
            normals: rows.transpose(),
            values: DVector::zeros(m),
            rows,
            metric_inverse,
            active: Vec::with_capacity(cap),
            is_active: vec![false; m],
            multipliers: DVector::zeros(m),
            shrunk: DVector::zeros(m),
            factors: (1..=cap).map(|k| DMatrix::zeros(k, k)).collect(),
            couplings: (1..=cap).map(DVector::zeros).collect(),
            max_iterations: 8 * (m + n) + 16,
        };
        s.refresh_products();
        s
    }

    /// Replaces the constraint rows by the columns `columns` of `rows` (same shape as at
    /// construction), e.g. after the geometry changed; no allocation.
    pub fn set_rows_from(&mut self, rows: &DMatrix<f64>, columns: &[usize]) {
        for i in 0..self.normals.ncols() {
            for (k, &c) in columns.iter().enumerate() {
                self.normals[(k, i)] = rows[(i, c)];
                self.rows[(i, k)] = rows[(i, c)];
            }
        }
        self.refresh_products();
    }

    fn refresh_products(&mut self) {
        let (n, m) = self.normals.shape();
        for k in 0..n {
            for j in 0..m {
                let mut s = 0.0;
                for l in 0..n {
                    s += self.metric_inverse[(k, l)] * self.normals[(l, j)];
                }
                self.pa[(k, j)] = s;
            }
        }
        for i in 0..m {
            for j in 0..m {
                let mut s = 0.0;
                for k in 0..n {
                    s += self.normals[(k, i)] * self.pa[(k, j)];
                }
                self.gram[(i, j)] = s;
            }
        }
    }

    /// Number of constraints.
    pub fn len(&self) -> usize {
        self.normals.ncols()
    }
    /// Whether there are no constraints.
    pub fn is_empty(&self) -> bool {
        self.normals.ncols() == 0
    }

    /// The multipliers of the last projection (`x = y - P A^T lambda`, `lambda >= 0`, zero
    /// for inactive constraints).
    pub fn multipliers(&self) -> &DVector<f64> {
        &self.multipliers
    }

    fn clear_active(&mut self) {
        self.active.clear();
        self.is_active.iter_mut().for_each(|a| *a = false);
        self.multipliers.fill(0.0);
    }

    /// Excess of constraint `i` at `x` beyond its round-off (`<= 0`: satisfied).
    fn excess(&self, i: usize, x: &[f64], b: &[f64]) -> f64 {
        let n = x.len();
        let a = &self.normals.as_slice()[i * n..(i + 1) * n];
        let mut value = -b[i];
        let mut magnitude = b[i].abs();
        for (ak, xk) in a.iter().zip(x) {
            let t = ak * xk;
            value += t;
            magnitude += t.abs();
        }
        value - ROUND_OFF * magnitude
    }

    /// Replaces `x` (the point `y` on entry) by its projection onto `{x : A x <= b}`
    /// (module doc: unchanged if inside, else onto the set shrunk by the round-off margin).
    pub fn project(
        &mut self,
        x: &mut [f64],
        b: &[f64],
    ) -> Result<PolyhedralOutcome, ProjectionFailure> {
        let m = self.normals.ncols();
        // all of A x in one product (no long chain of dependent additions); the round-off
        // allowance of `excess` only loosens a constraint, so `a_i^T x <= b_i` already means
        // satisfied
        let n = x.len();
        self.values.gemv(
            1.0,
            &self.rows,
            &nalgebra::DVectorView::from_slice(x, n),
            0.0,
        );
        if (0..m).all(|i| self.values[i] <= b[i] || self.excess(i, x, b) <= 0.0) {
            // (the multipliers are zero whenever no constraint is active)
            if !self.active.is_empty() {
                self.clear_active();
            }
            return Ok(PolyhedralOutcome {
                moved: false,
                iterations: 0,
            });
        }
        self.clear_active();
        let size = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for (i, bi) in b.iter().enumerate().take(m) {
            let row: f64 = (0..x.len()).map(|k| self.normals[(k, i)].abs()).sum();
            self.shrunk[i] = bi - 64.0 * f64::EPSILON * (bi.abs() + row * size);
        }
        let mut moved = false;
        let mut iterations = 0;
        loop {
            // the most violated inactive constraint, measured in the metric
            let mut add = None;
            let mut worst = 0.0;
            for i in 0..m {
                if self.is_active[i] {
                    continue;
                }
                let e = self.excess(i, x, self.shrunk.as_slice());
                if e > 0.0 {
                    let scaled = e / self.gram[(i, i)].sqrt().max(f64::MIN_POSITIVE);
                    if scaled > worst {
                        worst = scaled;
                        add = Some(i);
                    }
                }
            }
            let Some(p) = add else {
                return Ok(PolyhedralOutcome { moved, iterations });
            };
            moved = true;
            loop {
                iterations += 1;
                if iterations > self.max_iterations {
                    return Err(ProjectionFailure::IterationLimit);
                }
                let k = self.active.len();
                // r = S^-1 (A_act P a_p), S = A_act P A_act^T
                let mut curvature = self.gram[(p, p)];
                if k > 0 {
                    let (factor, r) = (&mut self.factors[k - 1], &mut self.couplings[k - 1]);
                    for a in 0..k {
                        for c in 0..k {
                            factor[(a, c)] = self.gram[(self.active[a], self.active[c])];
                        }
                        r[a] = self.gram[(self.active[a], p)];
                    }
                    if cholesky_in_place(factor).is_err() {
                        return Err(ProjectionFailure::Singular);
                    }
                    cholesky_solve_in_place(factor, r);
                    for a in 0..k {
                        curvature -= self.gram[(p, self.active[a])] * r[a];
                    }
                }
                let mut violation = -self.shrunk[p];
                for (j, xj) in x.iter().enumerate() {
                    violation += self.normals[(j, p)] * xj;
                }
                let full = if curvature > 1e-12 * self.gram[(p, p)] {
                    violation.max(0.0) / curvature
                } else {
                    f64::INFINITY
                };
                let r = if k > 0 {
                    self.couplings[k - 1].as_slice()
                } else {
                    &[]
                };
                let mut partial = f64::INFINITY;
                let mut blocking = None;
                for (a, &r) in r.iter().enumerate() {
                    if r > 0.0 {
                        let ratio = self.multipliers[self.active[a]] / r;
                        if ratio < partial {
                            partial = ratio;
                            blocking = Some(a);
                        }
                    }
                }
                if full.is_infinite() && partial.is_infinite() {
                    return Err(ProjectionFailure::Infeasible);
                }
                let step = full.min(partial);
                // x <- x - step P (a_p - A_act^T r); lambda_act -= step r; lambda_p += step
                for (j, xj) in x.iter_mut().enumerate() {
                    let mut z = self.pa[(j, p)];
                    for (a, ra) in r.iter().enumerate() {
                        z -= self.pa[(j, self.active[a])] * ra;
                    }
                    *xj -= step * z;
                }
                for (a, ra) in r.iter().enumerate() {
                    let i = self.active[a];
                    self.multipliers[i] = (self.multipliers[i] - step * ra).max(0.0);
                }
                self.multipliers[p] += step;
                if full <= partial {
                    self.active.push(p);
                    self.is_active[p] = true;
                    break;
                }
                let a = blocking.unwrap_or(0);
                let i = self.active.remove(a);
                self.is_active[i] = false;
                self.multipliers[i] = 0.0;
            }
        }
    }
}
