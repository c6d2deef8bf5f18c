//! iorac-sim: the simulator side of iorac.
//!
//! Model-independent building blocks: multi-harmonic signal generators and the signal
//! catalogue (est. §3), fixed-step RK4 integration (experiments §0), a column-oriented
//! time-series recorder with CSV output, figures of merit over sampled signals
//! (experiments §1-2), and PNG/SVG plotting with an embedded font.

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
