//! IO-RAC, the inverse optimal robust adaptive controller of the paper (Eqs. 14-19), with
//! the PD and sliding-mode baselines that share its adaptive part.
//!
//! * [`plant`]: the controller's view of a model (Eqs. 1-3): feed-forward
//!   `J_p^T p_hat + u_f` and the parameter Jacobian `J_p` (Eq. 15b) from
//!   [`blocks::ParameterBlock`]s, in a skew-consistent factorisation (or the authors' form
//!   for comparison);
//! * [`controller::Controller`]: xi, zeta (Eq. 15a), u_b (Eq. 15c), adaptation (Eq. 14b),
//!   motor command (Eq. 2); allocation-free `step`;
//! * [`gains::Gains`]: the proof's conditions checked at construction;
//! * [`monitor`]: Lyapunov function (Eq. 17) and cost integrand (Eqs. 18-19);
//! * [`reduced::ReducedPlant`]: the plant view of a closed chain on independent coordinates
//!   (Eq. 23, Eq. 16 through the constraint map `T`);
//! * [`adaptation`]: the update law's options — per block the paper's gradient law, its
//!   Gamma-metric projection onto the block's physical set ([`parameter_set`],
//!   [`projection`], [`polyhedral`], [`spectrahedral`]) or the natural log-det law of a rigid
//!   body ([`natural`], [`pseudo_inertia`]); sigma/e-modification, dead zone, anti-windup;
//! * [`supervisor::Supervisor`]: the safety layer between controller and actuators (torque
//!   and rate limits, soft joint range and velocity, watchdog, safe state on faults, counted
//!   interventions), and [`supervised::supervised_step`] wiring it to the controller.
#![deny(missing_docs)]

pub mod adaptation;
pub mod any_plant;
pub mod blocks;
pub mod controller;
pub mod error;
pub mod feedback;
pub mod gains;
mod jacobian_pattern;
pub mod linalg;
pub mod monitor;
pub mod natural;
pub mod parameter_set;
pub mod plant;
pub mod polyhedral;
pub mod projection;
pub mod pseudo_inertia;
pub mod reduced;
pub mod reference_plant;
pub mod spectrahedral;
pub mod supervised;
pub mod supervisor;

pub use adaptation::{Adaptation, AdaptationConfig, AntiWindup, BlockLaw, Leakage};
pub use any_plant::AnyPlant;
pub use blocks::{blocks_from_entries, controller_from_entries, ParameterBlock};
pub use controller::{ControlOutput, Controller};
pub use error::{ControlError, Result};
pub use feedback::Feedback;
pub use gains::Gains;
pub use parameter_set::{AxisBox, Ellipsoid, MassRegion, ParameterSet, PhysicalSet};
pub use plant::{CoriolisMode, PlantModel, TreePlant};
pub use reduced::{DampingVelocity, ReducedPlant};
pub use reference_plant::ReferencePlant;
pub use supervised::{supervised_step, Reference};
pub use supervisor::{
    Fault, JointIntervention, JointLimits, Measurement, Recovery, SafeState, SoftRange, Supervisor,
    SupervisorConfig, SupervisorStatus, Watchdog,
};
