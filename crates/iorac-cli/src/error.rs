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
    /// A scenario file is invalid.
    #[error(transparent)]
    Scenario(Box<iorac_sim::scenario::ScenarioError>),
    /// A scenario's run failed.
    #[error("{scenario}: {source}")]
    Run {
        /// The scenario file.
        scenario: String,
        /// What failed.
        #[source]
        source: iorac_sim::runner::RunError,
    },
    /// A scenario's analysis could not be computed.
    #[error("{scenario}: {source}")]
    Analysis {
        /// The scenario file.
        scenario: String,
        /// What failed.
        #[source]
        source: iorac_paper::AnalysisError,
    },
    /// A scenario's outputs could not be written (or its figures of merit computed).
    #[error("{scenario}: {}", .source.user_message())]
    Write {
        /// The scenario file.
        scenario: String,
        /// What failed.
        #[source]
        source: iorac_sim::error::SimError,
    },
    /// Runs ended early (diverging loops); their outputs up to the failure are written.
    #[error("{first}{more}")]
    Failed {
        /// The first failure, one line.
        first: String,
        /// How many more.
        more: String,
    },
    /// Writing the results failed.
    #[error("cannot write the output: {0}")]
    Output(#[source] std::io::Error),
}

impl From<iorac_sim::scenario::ScenarioError> for CliError {
    fn from(e: iorac_sim::scenario::ScenarioError) -> Self {
        CliError::Scenario(Box::new(e))
    }
}

impl CliError {
    /// The error of a command whose runs listed in `failures` ended early (`None` if none did).
    pub fn failed(failures: &[String]) -> Option<Self> {
        let first = failures.first()?.clone();
        let more = match failures.len() {
            1 => String::new(),
            n => format!(" (and {} more failed run(s))", n - 1),
        };
        Some(CliError::Failed { first, more })
    }

    /// An input error at `location`.
    pub fn input(location: impl Into<String>, message: impl Into<String>) -> Self {
        CliError::Input {
            location: location.into(),
            message: message.into(),
        }
    }
}
