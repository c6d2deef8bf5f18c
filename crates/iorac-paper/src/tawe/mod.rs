//! The wrist exoskeleton TAWE of the paper (Section IV-B, Fig. 6; the model in
//! docs/models/tawe.md): the analysis of one scenario and the overview across them.

pub mod fig6;
pub mod overview;
