//! Experiments §2: figures of merit of the TAWE runs.
