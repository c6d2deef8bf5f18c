//! Errors of the `iorac` binary: what was wrong and where, printed by `main` as one line.

use iorac_dynamics::DynamicsError;
use thiserror::Error;

/// Every error a subcommand reports.
#[derive(Debug, Error)]
pub enum CliError {
    /// An input file is missing, unreadable or holds a wrong value.
    #[error("{location}: {message}")]
    Input {
        /// The file, and where in it (e.g. `states.json: state 2`).
        location: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The dynamics library rejected the model or a computation.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A scenario could not be loaded, simulated, analysed or written.
    #[error(transparent)]
    Run(#[from] iorac_sim::runner::RunError),
    /// Writing the results failed.
    #[error("cannot write the output: {0}")]
    Output(#[source] std::io::Error),
}

impl CliError {
    /// An input error at `location`.
    pub fn input(location: impl Into<String>, message: impl Into<String>) -> Self {
        CliError::Input {
            location: location.into(),
            message: message.into(),
        }
    }
}
