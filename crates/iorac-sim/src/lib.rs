//! iorac-sim: the simulator side of iorac.
//!
//! Model-independent building blocks: multi-harmonic signal generators and the signal
//! catalogue (est. §3), fixed-step RK4 integration (experiments §0), a column-oriented
//! time-series recorder with CSV output, figures of merit over sampled signals
//! (experiments §1-2), and PNG/SVG plotting with an embedded font.
//!
//! Closed-loop experiments: [`scenario`] (TOML scenario files), [`runner`] (the multi-rate
//! loop of spec arm4d.md §7.1), [`experiments`] (figures of merit, claims and panels of the
//! Arm4D Figs. 2-4), [`report`] (CSV, summary.json, REPORT.md); [`tawe`] for Fig. 6.

pub mod error;
pub mod experiments;
pub mod integrate;
pub mod metrics;
pub mod plot;
pub mod recorder;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod signals;
pub mod tawe;
pub mod uniform;
