//! The rate of the constraint map of a closed chain, `Tdot = [0; -J_rho^-1 Jdot T]` (paper
//! Eq. 23 differentiated in time), from the constraint Jacobian and map `T` of the same
//! instant: one LU factorisation of `J_rho` with partial pivoting, no allocation.

use iorac_dynamics::{DynamicsError, Model, ReducedData, Reduction};
use nalgebra::DMatrix;

/// Workspace of `Tdot = [0; -J_rho^-1 Jdot T]` after `T` was evaluated: reuses the
/// constraint Jacobian of that evaluation instead of computing it again.
#[derive(Clone, Debug)]
pub struct ClosureRate {
    lu: DMatrix<f64>,
    rhs: DMatrix<f64>,
    pivots: Vec<usize>,
    t_dot: DMatrix<f64>,
}

impl ClosureRate {
    /// Workspace for `n` coordinates, `nd` dependent and `nr` independent ones.
    pub fn new(n: usize, nd: usize, nr: usize) -> Self {
        Self {
            lu: DMatrix::zeros(nd, nd),
            rhs: DMatrix::zeros(nd, nr),
            pivots: vec![0; nd],
            t_dot: DMatrix::zeros(n, nr),
        }
    }

    /// `Tdot` at `(q, qdot)`; `rd` must hold `T(q)` and `J(q)` of `iorac_dynamics::tangent_basis`.
    // Index loops are the natural form of the elimination.
    #[allow(clippy::needless_range_loop)]
    pub fn evaluate(
        &mut self,
        model: &Model,
        reduction: &Reduction,
        rd: &mut ReducedData,
        q: &[f64],
        qdot: &[f64],
    ) -> Result<(), DynamicsError> {
        {
            let (data, cdata) = rd.parts_mut();
            reduction
                .constraints()
                .jacobian_derivative(model, data, cdata, q, qdot)?;
        }
        let dep = reduction.dependent();
        let nd = dep.len();
        let nr = reduction.nr();
        let t = rd.tangent_basis();
        let cd = rd.constraint_data();
        let j = cd.jacobian();
        let jd = cd.jacobian_derivative();
        for row in 0..nd {
            for (col, &c) in dep.iter().enumerate() {
                self.lu[(row, col)] = j[(row, c)];
            }
            for k in 0..nr {
                self.rhs[(row, k)] = (0..model.nq()).map(|c| jd[(row, c)] * t[(c, k)]).sum();
            }
        }
        // LU with partial pivoting of J_rho, then X = J_rho^-1 (Jdot T).
        let scale = self.lu.amax().max(f64::MIN_POSITIVE);
        for col in 0..nd {
            let (mut best, mut pivot) = (0.0, col);
            for row in col..nd {
                if self.lu[(row, col)].abs() > best {
                    best = self.lu[(row, col)].abs();
                    pivot = row;
                }
            }
            if best <= 1e-12 * scale {
                return Err(DynamicsError::SingularConstraintJacobian {
                    column: col,
                    coordinate: model
                        .coordinate_body(dep[col])
                        .map(|b| model.bodies()[b].joint.name.clone())
                        .unwrap_or_default(),
                    value: best,
                });
            }
            self.pivots[col] = pivot;
            if pivot != col {
                self.lu.swap_rows(col, pivot);
                self.rhs.swap_rows(col, pivot);
            }
            for row in col + 1..nd {
                let f = self.lu[(row, col)] / self.lu[(col, col)];
                self.lu[(row, col)] = f;
                for k in col + 1..nd {
                    self.lu[(row, k)] -= f * self.lu[(col, k)];
                }
                for k in 0..nr {
                    self.rhs[(row, k)] -= f * self.rhs[(col, k)];
                }
            }
        }
        for k in 0..nr {
            for row in (0..nd).rev() {
                let mut x = self.rhs[(row, k)];
                for c in row + 1..nd {
                    x -= self.lu[(row, c)] * self.rhs[(c, k)];
                }
                self.rhs[(row, k)] = x / self.lu[(row, row)];
            }
        }
        self.t_dot.fill(0.0);
        for (row, &c) in dep.iter().enumerate() {
            for k in 0..nr {
                self.t_dot[(c, k)] = -self.rhs[(row, k)];
            }
        }
        Ok(())
    }
}

impl ClosureRate {
    /// The last evaluated `Tdot` (n x nr).
    pub fn value(&self) -> &DMatrix<f64> {
        &self.t_dot
    }
}
