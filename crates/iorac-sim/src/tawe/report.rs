//! The TAWE outputs: CSV, plots, summary and report section.
