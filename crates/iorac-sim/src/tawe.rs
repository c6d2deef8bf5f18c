//! Paper Sec. IV-B, Eq. (23), Fig. 6 (spec tawe.md §8-12, est. §1-3, experiments §2): the
//! TAWE wrist-exoskeleton experiments, IO-RAC on the reduced 2-DOF model of the 9-coordinate
//! closed chain, with known wrist kinematics (Fig. 6 a-c) or with the kinematics identified
//! by the WKI filter (Fig. 6 d-f), with disturbance, tremor and the BMFLC tremor canceller.
//!
//! * [`scenario`]: the TOML schema and its validation;
//! * [`plant`]: the true plant (constrained forward dynamics), IMU measurements, the
//!   initialisation user;
//! * [`input_map`]: generalized input forces of the user and servo torques;
//! * [`sp_coupling`]: supplemental Eq. 25 as a constraint with the filter's `c_w`;
//! * [`control`]: the reduced IO-RAC controller with the WKI estimates;
//! * [`instant`]: one control instant (filter step, controller state, controller step);
//! * [`run`]: the multi-rate loop (initialisation, run, record);
//! * [`analysis`]: figures of merit (experiments §2);
//! * [`report`]: CSV, plots, summary and the report section.

pub mod analysis;
pub mod control;
pub mod input_map;
pub mod instant;
pub mod plant;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sp_coupling;

pub use run::{run_scenario, TaweError, TaweRecord};
pub use scenario::{is_tawe_scenario, TaweScenario};
