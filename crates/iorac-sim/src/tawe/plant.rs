//! Spec tawe.md §8 and est. §1.3: the true TAWE plant of the Fig. 6 runs, the 9-coordinate
//! closed chain (forearm fixed) simulated by constrained forward dynamics with Lagrange
//! multipliers and the soft constraint term (Baumgarte, `c (r + rdot)`), driven by the user
//! (tremor) torques and the servo torques through the input map of §7.2; the simulated IMU
//! measurements of the WKI filter; and the 30 s warm-up "user", a computed-torque law on the
//! true reduced model (est. §1.9).
//!
//! Everything after construction is allocation-free.

use iorac_dynamics::model_file::ConstrainedModel;
use iorac_dynamics::{
    consistent_state, constrained_forward_dynamics, frame_pose, frame_quaternion, frame_velocity,
    reduced_dynamics, ConstrainedDynamicsSettings, ConstraintData, ConstraintSet, Data,
    DynamicsError, Factorisation, Model, NewtonSettings, ReducedData, Reduction,
};
use iorac_estimation::imu::{hand_body_rate, relative_measurement, ImuError, ImuPose};
use iorac_estimation::wki::WkiInput;
use nalgebra::{DMatrix, Vector3, Vector4, Vector6};

use super::input_map::InputMap;

/// Errors of the plant side.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The multibody model failed (singular constraints, non-finite state, ...).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A simulated IMU measurement could not be formed.
    #[error(transparent)]
    Imu(#[from] ImuError),
    /// The warm-up user law met a singular reduced user-input Jacobian.
    #[error("the reduced user-input Jacobian T^T J_user^T is singular at the current state")]
    SingularUserInput,
}

/// Indices of the wrist coordinates in the model's `q`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WristCoordinates {
    /// Radial-ulnar deviation.
    pub rud: usize,
    /// Supination-pronation (constrained).
    pub sp: usize,
    /// Flexion-extension.
    pub fe: usize,
}

impl WristCoordinates {
    /// The coordinates of joints `rud`, `sp`, `fe` of a TAWE model.
    pub fn of_tawe_model(model: &Model) -> Result<Self, DynamicsError> {
        Ok(Self {
            rud: model.coordinate_index("rud")?,
            sp: model.coordinate_index("sp")?,
            fe: model.coordinate_index("fe")?,
        })
    }
}

/// The true plant (module doc).
#[derive(Clone, Debug)]
pub struct TawePlant {
    model: Model,
    constraints: ConstraintSet,
    reduction: Reduction,
    settings: ConstrainedDynamicsSettings,
    inputs: InputMap,
    wrist: WristCoordinates,
    forearm_imu: usize,
    hand_imu: usize,
    data: Data,
    cdata: ConstraintData,
    rd: ReducedData,
    user_jacobian: DMatrix<f64>,
    reduced_user: DMatrix<f64>,
    tau: Vec<f64>,
}

impl TawePlant {
    /// The plant of a constrained TAWE model file (needs its `[reduction]`), with the given
    /// constrained-dynamics settings (stabilisation and velocity-product term).
    pub fn new(
        cm: ConstrainedModel,
        settings: ConstrainedDynamicsSettings,
    ) -> Result<Self, DynamicsError> {
        let reduction = cm.reduction()?;
        let model = cm.model;
        let n = model.nq();
        Ok(Self {
            inputs: InputMap::of_tawe_model(&model)?,
            wrist: WristCoordinates::of_tawe_model(&model)?,
            forearm_imu: model.frame_index("ArmIMU1Frame")?,
            hand_imu: model.frame_index("ArmIMU2Frame")?,
            data: Data::new(&model),
            cdata: ConstraintData::new(&model, &cm.constraints),
            rd: ReducedData::new(&model, &reduction),
            user_jacobian: DMatrix::zeros(2, n),
            reduced_user: DMatrix::zeros(2, 2),
            tau: vec![0.0; n],
            constraints: cm.constraints,
            reduction,
            settings,
            model,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Number of coordinates.
    pub fn nq(&self) -> usize {
        self.model.nq()
    }
    /// The reduction (independent coordinates RUD, FE).
    pub fn reduction(&self) -> &Reduction {
        &self.reduction
    }
    /// The wrist coordinates.
    pub fn wrist(&self) -> WristCoordinates {
        self.wrist
    }
    /// The input map.
    pub fn inputs(&self) -> &InputMap {
        &self.inputs
    }

    /// A consistent state with independent coordinates `q_r` and rates `qdot_r` (dependent
    /// coordinates by Newton from zero).
    pub fn consistent_state(
        &mut self,
        q_r: &[f64],
        qdot_r: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), DynamicsError> {
        let n = self.nq();
        let mut q = vec![0.0; n];
        for (k, &c) in self.reduction.independent().iter().enumerate() {
            q[c] = q_r[k];
        }
        let mut qdot = vec![0.0; n];
        consistent_state(
            &self.model,
            &self.reduction,
            &mut self.rd,
            &mut q,
            qdot_r,
            &mut qdot,
            &NewtonSettings::default(),
        )?;
        Ok((q, qdot))
    }

    /// `xdot = (qdot, qddot)` of the state `x = (q, qdot)` with user torques `user`
    /// (u1, u2) and servo torques `servo` (u3, u4) held.
    pub fn derivative(
        &mut self,
        x: &[f64],
        user: [f64; 2],
        servo: [f64; 2],
        out: &mut [f64],
    ) -> Result<(), DynamicsError> {
        let n = self.nq();
        let (q, qdot) = x.split_at(n);
        self.inputs
            .user_jacobian(&self.model, &mut self.data, q, &mut self.user_jacobian)?;
        for c in 0..n {
            self.tau[c] =
                self.user_jacobian[(0, c)] * user[0] + self.user_jacobian[(1, c)] * user[1];
        }
        self.tau[self.inputs.servo1] += servo[0];
        self.tau[self.inputs.servo2] += servo[1];
        let qddot = constrained_forward_dynamics(
            &self.model,
            &self.constraints,
            &mut self.data,
            &mut self.cdata,
            q,
            qdot,
            &self.tau,
            &self.settings,
        )?;
        out[..n].copy_from_slice(qdot);
        out[n..].copy_from_slice(qddot.as_slice());
        Ok(())
    }

    /// Max-norm of the constraint residual `r(q)`.
    pub fn residual_norm(&mut self, q: &[f64]) -> Result<f64, DynamicsError> {
        self.constraints
            .residual_norm(&self.model, &mut self.data, &mut self.cdata, q)
    }

    /// World poses of the forearm IMU (ArmIMU1Frame) and the hand IMU (ArmIMU2Frame, with
    /// the chain-propagated quaternion of spec §1.2).
    pub fn imu_poses(&mut self, q: &[f64]) -> Result<(ImuPose, ImuPose), DynamicsError> {
        iorac_dynamics::forward_kinematics(&self.model, &mut self.data, q)?;
        let pose = |frame: usize, data: &Data, model: &Model| -> Result<ImuPose, DynamicsError> {
            let p = frame_pose(model, data, frame)?;
            let mu = frame_quaternion(model, q, frame)?;
            Ok(ImuPose {
                position: p.translation,
                orientation: Vector4::new(mu[0], mu[1], mu[2], mu[3]),
            })
        };
        Ok((
            pose(self.forearm_imu, &self.data, &self.model)?,
            pose(self.hand_imu, &self.data, &self.model)?,
        ))
    }

    /// The WKI filter input `u = [q_AB; d_AB]` of est. §1.3 with the noise sample
    /// `noise = [n_d (m); n_e (rad)]`, and the hand IMU's body angular velocity `omega_B`
    /// (noise-free, est. §1.11).
    pub fn imu_measurement(
        &mut self,
        q: &[f64],
        qdot: &[f64],
        noise: &Vector6<f64>,
    ) -> Result<(WkiInput, Vector3<f64>), PlantError> {
        let (forearm, hand) = self.imu_poses(q)?;
        let u = relative_measurement(&forearm, &hand, noise)?;
        let (_, omega) = frame_velocity(&self.model, &mut self.data, q, qdot, self.hand_imu)?;
        Ok((u, hand_body_rate(&hand.orientation, &omega)))
    }

    /// The warm-up user's torques (est. §1.9): the computed-torque law with unit gains on the
    /// true reduced model, `u = (T^T J_user^T)^-1 [M_r (rddot + (r - q_r) + (rdot - qdot_r)) +
    /// C_r qdot_r + h_r]` (left-hand-side `h_r = T^T (g + D qdot)`).
    pub fn warmup_user_torque(
        &mut self,
        q: &[f64],
        qdot: &[f64],
        r: &[f64],
        rdot: &[f64],
        rddot: &[f64],
    ) -> Result<[f64; 2], PlantError> {
        let n = self.model.nq();
        let ind = [
            self.reduction.independent()[0],
            self.reduction.independent()[1],
        ];
        self.inputs
            .user_jacobian(&self.model, &mut self.data, q, &mut self.user_jacobian)?;
        let rd = reduced_dynamics(
            &self.model,
            &self.reduction,
            &mut self.rd,
            q,
            qdot,
            Factorisation::Christoffel,
        )?;
        let mut a = [0.0; 2];
        for k in 0..2 {
            a[k] = rddot[k] + (r[k] - q[ind[k]]) + (rdot[k] - qdot[ind[k]]);
        }
        let rhs: [f64; 2] = std::array::from_fn(|i| {
            rd.mass()[(i, 0)] * a[0] + rd.mass()[(i, 1)] * a[1] + rd.coriolis_qdot()[i] + rd.h()[i]
        });
        // G = T^T J_user^T (2 x 2): G[i][k] = sum_c T[c][i] J_user[k][c]
        let t = rd.tangent_basis();
        for i in 0..2 {
            for k in 0..2 {
                self.reduced_user[(i, k)] =
                    (0..n).map(|c| t[(c, i)] * self.user_jacobian[(k, c)]).sum();
            }
        }
        let g = &self.reduced_user;
        let det = g[(0, 0)] * g[(1, 1)] - g[(0, 1)] * g[(1, 0)];
        if det.abs() <= 1e-12 || !det.is_finite() {
            return Err(PlantError::SingularUserInput);
        }
        Ok([
            (g[(1, 1)] * rhs[0] - g[(0, 1)] * rhs[1]) / det,
            (-g[(1, 0)] * rhs[0] + g[(0, 0)] * rhs[1]) / det,
        ])
    }
}
