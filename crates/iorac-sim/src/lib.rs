//! iorac-sim: the simulation engine of iorac, for any model (an open tree or a closed
//! chain) and any scenario; it knows nothing of a particular robot or paper.
//!
//! The pipeline, stage by stage:
//! * [`scenario`]: parse a scenario file, then compile it into an immutable
//!   [`scenario::RunDescription`] (every check before the run);
//! * [`sim_plant`] (the simulated true system), [`wrist_estimator`] (the estimator
//!   stage), [`control_stage`] (the controller on a tree or a reduced closed chain),
//!   [`warmup`] (an estimator-only phase before the run), [`runner`] (the multi-rate
//!   loop and the recorder layout), [`safety_report`] (the supervisor's and the update's
//!   counters);
//! * [`analysis`] (generic figures of merit as data), [`figures`] (the generic figure),
//!   [`output`] (CSV, figures, summary.json);
//! * building blocks: [`signals`] (multi-harmonic generators), [`integrate`] (RK4),
//!   [`recorder`], [`metrics`] (figures of merit over sampled signals), [`plot`] (PNG/SVG
//!   with an embedded font).

pub mod analysis;
pub mod control_stage;
pub mod error;
pub mod figures;
pub mod integrate;
pub mod metrics;
pub mod output;
pub mod plot;
pub mod recorder;
pub mod runner;
pub mod safety_report;
pub mod scenario;
pub mod signals;
pub mod sim_plant;
pub mod uniform;
pub mod warmup;
pub mod wrist_estimator;
