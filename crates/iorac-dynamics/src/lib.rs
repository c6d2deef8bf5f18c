//! Rigid multibody dynamics for robust adaptive control (paper Eqs. 1-3, 15b, 16).
//!
//! An immutable [`Model`] (kinematic tree of revolute, prismatic and fixed joints, bodies,
//! named frames, gravity-only point weights, joint damping and limits; links on fixed joints
//! merged into their bodies by the URDF importer, [`model_from_urdf_file`]) and a
//! preallocated [`Data`] workspace; the algorithms are free functions over the two and
//! never allocate once `Data` exists:
//!
//! * [`inertia_matrix`] M(q) (composite-rigid-body algorithm);
//! * [`coriolis_matrix`] C(q, qdot), Christoffel-consistent by default
//!   ([`Factorisation::Christoffel`]), or the body-Jacobian factorisation
//!   ([`Factorisation::BodyJacobian`]); both make `Mdot - 2C` skew;
//! * [`generalized_gravity`] g(q), [`damping_force`];
//! * [`inverse_dynamics`]: Slotine-Li `tau = M(q) a + C(q, qdot) v + g(q)` in O(n);
//! * [`regressor()`]: `Y(q, qdot, v, a)` with `Y pi = tau`, split into inertial and gravity
//!   parts; `*_subset` variants give the known part (M0, C0, h0 of Eq. 3) of a body subset;
//!   [`link_regressor`] the columns of every URDF link, merged ones included;
//! * kinematics of frames ([`frame_pose`], [`frame_velocity`], [`frame_jacobian`],
//!   [`frame_jdot_qdot`]) and generalized forces of loads ([`point_force_generalized`]).
//! * closed chains ([`constraints`]): loop closures [`FrameCoincidence`] and scalar joint-space
//!   constraints [`JointConstraint`] (residual, `J`, `Jdot`), constrained forward dynamics
//!   with Lagrange multipliers and Baumgarte stabilisation ([`constrained_forward_dynamics`]);
//! * reduction to independent coordinates ([`reduction`], paper Eq. 23): [`tangent_basis`] T,
//!   [`reduced_dynamics`] (M_r, C_r, h_r), [`reduced_regressor`], consistent states by Newton
//!   ([`consistent_state`]).
//!
//! Convention: generalized forces on the left-hand side, `M qddot + C qdot + g = tau`.
//!
//! ```
//! use iorac_dynamics::{inertia_matrix, BodySpec, Data, ModelBuilder, Pose, SpatialInertia};
//! use nalgebra::{Matrix3, Vector3};
//!
//! // A 2-link planar arm: two 1 kg links of 0.5 m, joints about z.
//! let link = SpatialInertia::from_com(1.0, Vector3::new(0.25, 0.0, 0.0), Matrix3::identity() * 0.02);
//! let mut b = ModelBuilder::new();
//! b.add_body(BodySpec::revolute("link1", None, Pose::identity(), Vector3::z(), link))?;
//! let elbow = Pose::from_translation(Vector3::new(0.5, 0.0, 0.0));
//! b.add_body(BodySpec::revolute("link2", Some("link1"), elbow, Vector3::z(), link))?;
//! let model = b.build();
//! let mut data = Data::new(&model);
//! let m = inertia_matrix(&model, &mut data, &[0.3, 0.7])?;
//! println!("M(q) = {m}");
//! assert!((m[(0, 1)] - m[(1, 0)]).abs() < 1e-15);
//! # Ok::<(), iorac_dynamics::DynamicsError>(())
//! ```
#![deny(missing_docs)]

pub mod articulated;
pub mod constraints;
pub mod coriolis;
pub mod data;
pub mod dynamics;
pub mod error;
pub mod forces;
pub mod input;
mod joint_motion;
pub mod kinematics;
pub mod model;
pub mod model_file;
pub mod reduction;
pub mod regressor;
pub mod spatial;
pub mod tree_factor;
pub mod urdf;

pub use constraints::{
    constrained_forward_dynamics, frame_quaternion, Coincidence, ConstrainedDynamicsSettings,
    Constraint, ConstraintData, ConstraintSet, FrameCoincidence, HalfRotationCoupling,
    JointConstraint, JointSpaceFunction, LinearCoupling, Quaternion, Stabilisation,
    VelocityProduct,
};
pub use data::Data;
pub use dynamics::{
    bias_force, cholesky_in_place, cholesky_solve_in_place, coriolis_matrix,
    coriolis_matrix_subset, damping_force, forward_dynamics, generalized_gravity,
    generalized_gravity_subset, inertia_matrix, inertia_matrix_subset, inverse_dynamics,
    inverse_dynamics_subset, kinetic_energy, potential_energy,
};
pub use error::{first_non_finite, DynamicsError, Result};
pub use forces::{joint_torque_generalized, point_force_generalized};
pub use kinematics::{
    body_origin_jacobian, forward_kinematics, frame_angular_jacobian_along, frame_jacobian,
    frame_jdot_qdot, frame_pose, frame_velocity,
};
pub use model::{
    check_physical_inertia, Body, BodySpec, Frame, Joint, JointKind, JointLimits, MergedLink,
    Model, ModelBuilder, PointWeight,
};
pub use model_file::{load_constrained_model_file, load_model_file};
pub use reduction::{
    consistent_state, reduced_dynamics, reduced_input_jacobian, reduced_inverse_dynamics,
    reduced_regressor, solve_dependent_coordinates, tangent_basis, tangent_basis_derivative,
    tangent_basis_rate, NewtonReport, NewtonSettings, ReducedData, Reduction,
};
pub use regressor::{
    inverse_dynamics_and_regressor, inverse_dynamics_and_regressor_columns, link_regressor,
    regressor, regressor_subset, ParameterColumns,
};
pub use spatial::{
    parameter_map, Factorisation, Force, Motion, Pose, SpatialInertia, PARAMETERS_PER_BODY,
    PARAMETER_SUFFIXES,
};
pub use tree_factor::{tree_factor_in_place, tree_solve_in_place, tree_solve_many_in_place};
pub use urdf::{
    load_urdf_file, load_urdf_str, model_from_urdf_file, model_from_urdf_str, UrdfModel,
    UrdfOptions,
};
