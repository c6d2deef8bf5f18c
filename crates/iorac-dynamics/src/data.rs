//! The per-call workspace (`Data`) of a [`Model`]: every buffer the algorithms need,
//! allocated once so that the algorithms themselves never touch the heap.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

use crate::model::Model;
use crate::spatial::{Force, Motion, Pose, SpatialInertia, PARAMETERS_PER_BODY};

/// Workspace of a [`Model`]. Create it once with [`Data::new`]; the algorithms overwrite
/// its buffers and return references into it.
#[derive(Clone, Debug)]
pub struct Data {
    /// Pose of each body frame in its parent frame at the last configuration.
    pub(crate) body_in_parent: Vec<Pose>,
    /// Pose of each body frame in the world.
    pub(crate) body_in_world: Vec<Pose>,
    /// Kinematics stamp of the model the poses were computed for (0: none yet).
    pub(crate) placed_stamp: u64,
    /// Whether the world poses are current too (not only the poses in the parents).
    pub(crate) placed_in_world: bool,
    /// The configuration the poses were computed for.
    pub(crate) placed_q: Vec<f64>,
    /// The sine and cosine of each revolute coordinate at the angle they were computed
    /// for (`[angle, sin, cos]`): the placements of an unchanged coordinate reuse them.
    pub(crate) joint_trigonometry: Vec<[f64; 3]>,
    /// `[angle, sin, cos]` of half each revolute coordinate (chain-propagated quaternions).
    pub(crate) half_angle_trigonometry: Vec<[f64; 3]>,
    /// Body twists in world coordinates (about the world origin; Coriolis matrix).
    pub(crate) world_velocity: Vec<Motion>,
    /// Motion subspace of each coordinate in world coordinates (CRBA, Coriolis matrix).
    pub(crate) world_motion: Vec<Motion>,
    /// Time derivative of `world_motion` (Coriolis matrix).
    pub(crate) world_motion_rate: Vec<Motion>,
    /// Composite momenta in world coordinates (Coriolis matrix).
    pub(crate) momentum: Vec<Force>,
    /// Composite angular block of the Coriolis factorisation, world coordinates.
    pub(crate) coriolis_block: Vec<Matrix3<f64>>,
    /// Articulated inertias, world coordinates (forward dynamics).
    pub(crate) articulated: Vec<Matrix6<f64>>,
    /// Articulated bias forces, world coordinates (forward dynamics).
    pub(crate) articulated_bias: Vec<Vector6<f64>>,
    /// `IA S` of each coordinate (forward dynamics).
    pub(crate) joint_force: Vec<Vector6<f64>>,
    /// `S^T IA S` of each coordinate (forward dynamics).
    pub(crate) joint_inertia: Vec<f64>,
    /// `tau - D qdot - S^T pA` of each coordinate (forward dynamics).
    pub(crate) joint_bias: Vec<f64>,
    /// Body twists (body coordinates) for `qdot`.
    pub(crate) velocity: Vec<Motion>,
    /// Body "reference" twists for the Slotine-Li vector `v` (not written by a pass with
    /// `v = qdot` and the Christoffel factorisation, where they are the twists).
    pub(crate) reference_velocity: Vec<Motion>,
    /// Body spatial accelerations `J a + Jdot v`.
    pub(crate) acceleration: Vec<Motion>,
    /// Body wrenches of the backward pass.
    pub(crate) force: Vec<Force>,
    /// Composite inertias (CRBA).
    pub(crate) composite: Vec<SpatialInertia>,
    /// Of a body whose parent is a root with a coordinate: the root's motion subspace `S`
    /// in the body's axes (body-frame CRBA; the other entries are not read), n_bodies.
    pub(crate) root_motion_in_child: Vec<Motion>,
    /// Per-body wrench of each unit inertial parameter (regressor).
    pub(crate) parameter_force: Vec<[Force; PARAMETERS_PER_BODY]>,
    /// The regressor columns of each body that hold values (the others are zero).
    pub(crate) regressor_written: Vec<crate::regressor::ParameterColumns>,
    /// Gravity in each body's axes (body-frame recursions).
    pub(crate) gravity_in_body: Vec<Vector3<f64>>,
    /// Joint-space inertia matrix M(q).
    pub(crate) inertia_matrix: DMatrix<f64>,
    /// Coriolis matrix C(q, qdot).
    pub(crate) coriolis_matrix: DMatrix<f64>,
    /// Joint torques of the last inverse-dynamics call.
    pub(crate) tau: DVector<f64>,
    /// Generalized gravity g(q).
    pub(crate) gravity: DVector<f64>,
    /// Inertial regressor (M a + C v part), nq x 10 nbodies.
    pub(crate) regressor_inertial: DMatrix<f64>,
    /// Gravity regressor (g part), nq x 10 nbodies.
    pub(crate) regressor_gravity: DMatrix<f64>,
    /// Full regressor, nq x 10 nbodies.
    pub(crate) regressor: DMatrix<f64>,
    /// Frame Jacobian, 6 x nq (rows: linear x, y, z, angular x, y, z; world axes).
    pub(crate) jacobian: DMatrix<f64>,
    /// Joint accelerations of forward dynamics.
    pub(crate) qddot: DVector<f64>,
}

impl Data {
    /// Allocates the workspace of `model`.
    pub fn new(model: &Model) -> Self {
        let nb = model.nbodies();
        let nq = model.nq();
        let np = nb * PARAMETERS_PER_BODY;
        Self {
            body_in_parent: vec![Pose::identity(); nb],
            body_in_world: vec![Pose::identity(); nb],
            placed_stamp: 0,
            placed_in_world: false,
            placed_q: vec![0.0; nq],
            joint_trigonometry: vec![[f64::NAN; 3]; nq],
            half_angle_trigonometry: vec![[f64::NAN; 3]; nq],
            world_velocity: vec![Motion::zero(); nb],
            world_motion: vec![Motion::zero(); nq],
            world_motion_rate: vec![Motion::zero(); nq],
            momentum: vec![Force::zero(); nb],
            coriolis_block: vec![Matrix3::zeros(); nb],
            articulated: vec![Matrix6::zeros(); nb],
            articulated_bias: vec![Vector6::zeros(); nb],
            joint_force: vec![Vector6::zeros(); nq],
            joint_inertia: vec![0.0; nq],
            joint_bias: vec![0.0; nq],
            velocity: vec![Motion::zero(); nb],
            reference_velocity: vec![Motion::zero(); nb],
            acceleration: vec![Motion::zero(); nb],
            force: vec![Force::zero(); nb],
            composite: vec![SpatialInertia::zero(); nb],
            root_motion_in_child: vec![Motion::zero(); nb],
            parameter_force: vec![[Force::zero(); PARAMETERS_PER_BODY]; nb],
            gravity_in_body: vec![Vector3::zeros(); nb],
            regressor_written: vec![crate::regressor::ParameterColumns::NONE; nb],
            inertia_matrix: DMatrix::zeros(nq, nq),
            coriolis_matrix: DMatrix::zeros(nq, nq),
            tau: DVector::zeros(nq),
            gravity: DVector::zeros(nq),
            regressor_inertial: DMatrix::zeros(nq, np),
            regressor_gravity: DMatrix::zeros(nq, np),
            regressor: DMatrix::zeros(nq, np),
            jacobian: DMatrix::zeros(6, nq),
            qddot: DVector::zeros(nq),
        }
    }

    /// Checks that this workspace was made for `model` (same numbers of bodies and
    /// coordinates); a workspace of another model is an error, not a panic.
    pub fn check_matches(&self, model: &Model) -> crate::error::Result<()> {
        if self.body_in_parent.len() != model.nbodies() || self.tau.len() != model.nq() {
            return Err(crate::error::DynamicsError::DimensionMismatch {
                what: "Data workspace (bodies; made for another model? use Data::new(&model))",
                expected: model.nbodies(),
                got: self.body_in_parent.len(),
            });
        }
        Ok(())
    }

    /// Pose of body `body` in the world at the configuration of the last call that needs
    /// world poses ([`crate::forward_kinematics`], Jacobians, frame kinematics, regressor).
    pub fn body_pose(&self, body: usize) -> Option<&Pose> {
        self.body_in_world.get(body)
    }
    /// Twist of body `body` (body coordinates) at the last velocity evaluation.
    pub fn body_velocity(&self, body: usize) -> Option<&Motion> {
        self.velocity.get(body)
    }
    /// The last inertia matrix computed.
    pub fn inertia_matrix(&self) -> &DMatrix<f64> {
        &self.inertia_matrix
    }
    /// The last Coriolis matrix computed.
    pub fn coriolis_matrix(&self) -> &DMatrix<f64> {
        &self.coriolis_matrix
    }
    /// The last joint torques computed by inverse dynamics.
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }
    /// The last generalized gravity computed.
    pub fn gravity(&self) -> &DVector<f64> {
        &self.gravity
    }
    /// The last full regressor computed.
    pub fn regressor(&self) -> &DMatrix<f64> {
        &self.regressor
    }
    /// The inertial part of the last regressor computed.
    pub fn regressor_inertial(&self) -> &DMatrix<f64> {
        &self.regressor_inertial
    }
    /// The gravity part of the last regressor computed.
    pub fn regressor_gravity(&self) -> &DMatrix<f64> {
        &self.regressor_gravity
    }
    /// The last frame Jacobian computed (6 x nq, linear rows first, world axes).
    pub fn jacobian(&self) -> &DMatrix<f64> {
        &self.jacobian
    }
    /// The last joint accelerations of forward dynamics.
    pub fn qddot(&self) -> &DVector<f64> {
        &self.qddot
    }
}
