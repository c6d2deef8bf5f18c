//! The simulated true system of a run: `M qddot + C qdot + g + D qdot = J_u^T u +
//! J_user(q)^T u_user` (paper Eq. 1 with the plant's true parameters) for a tree by forward
//! dynamics, for a closed chain by constrained forward dynamics (Lagrange multipliers with
//! drift stabilisation). `u` is the held motor command plus the disturbance; `u_user` are the
//! wearer's torques, each about an axis fixed in a frame and acting on the body of another
//! frame (`J_user` row k = `axis_k^T J_w(body frame k)`). Also the constraint residual and
//! the warm-up driver: a computed-torque wearer tracking the reference through the user
//! torques on the true model. Allocation-free after construction.

use iorac_dynamics::{
    consistent_state, constrained_forward_dynamics, forward_dynamics, frame_angular_jacobian_along,
    frame_pose, inverse_dynamics, reduced_dynamics, ConstrainedDynamicsSettings, ConstraintData,
    ConstraintSet, Data, DynamicsError, Factorisation, Model, NewtonSettings, ReducedData,
    Reduction,
};
use nalgebra::{DMatrix, Vector3};

use crate::scenario::description::{PlantDescription, UserTorque};

/// Errors of the simulated plant.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The multibody model failed (singular constraints, non-finite state, ...).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The computed-torque wearer met a singular reduced user-input map.
    #[error("the reduced user-input map T^T J_user^T is singular at the current state (the user torques cannot move the controlled coordinates)")]
    SingularUserInput,
}

#[derive(Clone, Debug)]
struct ChainPart {
    constraints: ConstraintSet,
    cdata: ConstraintData,
    reduction: Reduction,
    rd: ReducedData,
    settings: ConstrainedDynamicsSettings,
}

/// The simulated plant (module doc).
#[derive(Clone, Debug)]
pub struct SimulatedPlant {
    model: Model,
    chain: Option<ChainPart>,
    data: Data,
    motor_jacobian: DMatrix<f64>,
    motor_identity: bool,
    user: Vec<UserTorque>,
    user_jacobian: DMatrix<f64>,
    /// One row of `user_jacobian` (`axis_k^T J_w`).
    user_row: Vec<f64>,
    reduced_user: DMatrix<f64>,
    tau: Vec<f64>,
    accel: Vec<f64>,
    rhs: Vec<f64>,
    controlled: Vec<usize>,
}

impl SimulatedPlant {
    /// The plant of `description`; `controlled` are the controlled coordinates (for the
    /// warm-up driver).
    pub fn new(description: &PlantDescription, controlled: &[usize]) -> Self {
        let model = description.model.clone();
        let n = model.nq();
        let m = controlled.len();
        let chain = description.closure.as_ref().map(|c| ChainPart {
            cdata: ConstraintData::new(&model, &c.constraints),
            rd: ReducedData::new(&model, &c.reduction),
            constraints: c.constraints.clone(),
            reduction: c.reduction.clone(),
            settings: description.settings,
        });
        let ju = &description.motor_jacobian;
        let motor_identity = ju.is_square() && *ju == DMatrix::identity(n, n);
        let nu_user = description.user_torques.len();
        Self {
            data: Data::new(&model),
            chain,
            motor_jacobian: ju.clone(),
            motor_identity,
            user: description.user_torques.clone(),
            user_jacobian: DMatrix::zeros(nu_user, n),
            user_row: vec![0.0; n],
            reduced_user: DMatrix::zeros(m, nu_user.max(m)),
            tau: vec![0.0; n],
            accel: vec![0.0; m],
            rhs: vec![0.0; m],
            controlled: controlled.to_vec(),
            model,
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Number of coordinates.
    pub fn nq(&self) -> usize {
        self.model.nq()
    }

    /// `J_user(q)` (user torques x coordinates) into the workspace.
    fn update_user_jacobian(&mut self, q: &[f64]) -> Result<(), DynamicsError> {
        if self.user.is_empty() {
            return Ok(());
        }
        iorac_dynamics::forward_kinematics(&self.model, &mut self.data, q)?;
        for k in 0..self.user.len() {
            let u = &self.user[k];
            let axis: Vector3<f64> =
                frame_pose(&self.model, &self.data, u.axis_frame)?.rotation * u.axis;
            frame_angular_jacobian_along(
                &self.model,
                &mut self.data,
                q,
                u.body_frame,
                &axis,
                &mut self.user_row,
            )?;
            for (c, &j) in self.user_row.iter().enumerate() {
                self.user_jacobian[(k, c)] = j;
            }
        }
        Ok(())
    }

    /// `xdot = (qdot, qddot)` of the state `x = (q, qdot)` with the motor torques `motor`
    /// (command plus disturbance, held) and the user torques `user` into `out`.
    pub fn derivative(
        &mut self,
        x: &[f64],
        motor: &[f64],
        user: &[f64],
        out: &mut [f64],
    ) -> Result<(), DynamicsError> {
        let n = self.model.nq();
        let (q, qdot) = x.split_at(n);
        if self.user.is_empty() {
            self.tau.fill(0.0);
        } else {
            self.update_user_jacobian(q)?;
            for c in 0..n {
                let mut s = 0.0;
                for (k, uk) in user.iter().enumerate() {
                    s += self.user_jacobian[(k, c)] * uk;
                }
                self.tau[c] = s;
            }
        }
        if self.motor_identity {
            if self.user.is_empty() {
                self.tau.copy_from_slice(motor);
            } else {
                for (tau, m) in self.tau.iter_mut().zip(motor) {
                    *tau += m;
                }
            }
        } else {
            let ju = &self.motor_jacobian;
            for c in 0..n {
                let mut s = 0.0;
                for i in 0..ju.nrows() {
                    s += ju[(i, c)] * motor[i];
                }
                if self.user.is_empty() {
                    self.tau[c] = s;
                } else {
                    self.tau[c] += s;
                }
            }
        }
        let qddot = match &mut self.chain {
            None => forward_dynamics(&self.model, &mut self.data, q, qdot, &self.tau)?,
            Some(ch) => constrained_forward_dynamics(
                &self.model,
                &ch.constraints,
                &mut self.data,
                &mut ch.cdata,
                q,
                qdot,
                &self.tau,
                &ch.settings,
            )?,
        };
        out[..n].copy_from_slice(qdot);
        out[n..].copy_from_slice(qddot.as_slice());
        Ok(())
    }

    /// A closed state with controlled coordinates `q_c` and rates `qdot_c` (a closed chain:
    /// the dependent coordinates by Newton from zero; a tree: the coordinates themselves).
    pub fn consistent_state(
        &mut self,
        q_c: &[f64],
        qdot_c: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), DynamicsError> {
        let n = self.model.nq();
        let mut q = vec![0.0; n];
        let mut qdot = vec![0.0; n];
        for (k, &c) in self.controlled.iter().enumerate() {
            q[c] = q_c[k];
            qdot[c] = qdot_c[k];
        }
        if let Some(ch) = &mut self.chain {
            consistent_state(
                &self.model,
                &ch.reduction,
                &mut ch.rd,
                &mut q,
                qdot_c,
                &mut qdot,
                &NewtonSettings::default(),
            )?;
        }
        Ok((q, qdot))
    }

    /// Max-norm of the constraint residual `r(q)` (0 for a tree).
    pub fn residual_norm(&mut self, q: &[f64]) -> Result<f64, DynamicsError> {
        match &mut self.chain {
            None => Ok(0.0),
            Some(ch) => ch
                .constraints
                .residual_norm(&self.model, &mut self.data, &mut ch.cdata, q),
        }
    }

    /// The warm-up wearer's torques: the computed-torque law with unit gains on the true
    /// (reduced) model, `u = (T^T J_user^T)^-1 [M_r (rddot + (r - q_r) + (rdot - qdot_r)) +
    /// C_r qdot_r + h_r]`, into `out` (one per user torque).
    pub fn computed_torque_user(
        &mut self,
        q: &[f64],
        qdot: &[f64],
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
        out: &mut [f64],
    ) -> Result<(), PlantError> {
        let n = self.model.nq();
        let m = self.controlled.len();
        self.update_user_jacobian(q)?;
        for k in 0..m {
            let c = self.controlled[k];
            self.accel[k] = rddot[k] + (r[k] - q[c]) + (rdot[k] - qdot[c]);
        }
        match &mut self.chain {
            Some(ch) => {
                let rd = reduced_dynamics(
                    &self.model,
                    &ch.reduction,
                    &mut ch.rd,
                    q,
                    qdot,
                    Factorisation::Christoffel,
                )?;
                for i in 0..m {
                    let mut s = 0.0;
                    for k in 0..m {
                        s += rd.mass()[(i, k)] * self.accel[k];
                    }
                    self.rhs[i] = s + rd.coriolis_qdot()[i] + rd.h()[i];
                }
                let t = rd.tangent_basis();
                for i in 0..m {
                    for k in 0..self.user.len() {
                        let mut s = 0.0;
                        for c in 0..n {
                            s += t[(c, i)] * self.user_jacobian[(k, c)];
                        }
                        self.reduced_user[(i, k)] = s;
                    }
                }
            }
            None => {
                let tau = inverse_dynamics(
                    &self.model,
                    &mut self.data,
                    q,
                    qdot,
                    qdot,
                    &self.accel,
                    Factorisation::Christoffel,
                )?;
                for i in 0..m {
                    self.rhs[i] = tau[i] + self.model.damping()[i] * qdot[i];
                }
                for i in 0..m {
                    for k in 0..self.user.len() {
                        self.reduced_user[(i, k)] = self.user_jacobian[(k, i)];
                    }
                }
            }
        }
        solve_square(&mut self.reduced_user, &mut self.rhs, out)
    }
}

/// Solves `G x = b` for a square `G` (m x m, m = `b.len()`) in place: Cramer's rule for
/// m <= 2, Gaussian elimination with partial pivoting otherwise. Singular (relative pivot
/// below 1e-12) is an error.
fn solve_square(g: &mut DMatrix<f64>, b: &mut [f64], x: &mut [f64]) -> Result<(), PlantError> {
    let m = b.len();
    match m {
        0 => Ok(()),
        1 => {
            let d = g[(0, 0)];
            if d.abs() <= 1e-12 || !d.is_finite() {
                return Err(PlantError::SingularUserInput);
            }
            x[0] = b[0] / d;
            Ok(())
        }
        2 => {
            let det = g[(0, 0)] * g[(1, 1)] - g[(0, 1)] * g[(1, 0)];
            if det.abs() <= 1e-12 || !det.is_finite() {
                return Err(PlantError::SingularUserInput);
            }
            x[0] = (g[(1, 1)] * b[0] - g[(0, 1)] * b[1]) / det;
            x[1] = (-g[(1, 0)] * b[0] + g[(0, 0)] * b[1]) / det;
            Ok(())
        }
        _ => {
            let scale = (0..m)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .map(|(i, j)| g[(i, j)].abs())
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE);
            for col in 0..m {
                let (mut best, mut pivot) = (0.0, col);
                for row in col..m {
                    if g[(row, col)].abs() > best {
                        best = g[(row, col)].abs();
                        pivot = row;
                    }
                }
                if best <= 1e-12 * scale || !best.is_finite() {
                    return Err(PlantError::SingularUserInput);
                }
                if pivot != col {
                    for k in 0..m {
                        let tmp = g[(col, k)];
                        g[(col, k)] = g[(pivot, k)];
                        g[(pivot, k)] = tmp;
                    }
                    b.swap(col, pivot);
                }
                for row in col + 1..m {
                    let f = g[(row, col)] / g[(col, col)];
                    for k in col..m {
                        g[(row, k)] -= f * g[(col, k)];
                    }
                    b[row] -= f * b[col];
                }
            }
            for row in (0..m).rev() {
                let mut s = b[row];
                for k in row + 1..m {
                    s -= g[(row, k)] * x[k];
                }
                x[row] = s / g[(row, row)];
            }
            Ok(())
        }
    }
}
