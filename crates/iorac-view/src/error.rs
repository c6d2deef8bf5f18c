//! Errors of the replay writer: which file or quantity, what is wrong and what is allowed.

use std::path::PathBuf;

use thiserror::Error;

/// Every error of this crate.
#[derive(Debug, Error)]
pub enum ViewError {
    /// An input file (run outputs, model description, mesh) is missing, unreadable or malformed.
    #[error("{}: {message}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong (with a line number where there is one) and what is allowed.
        message: String,
    },
    /// A URDF `<visual>` mesh cannot be shown.
    #[error("{}: link '{link}': mesh '{filename}': {message}", urdf.display())]
    Mesh {
        /// The URDF file.
        urdf: PathBuf,
        /// The link whose visual names the mesh.
        link: String,
        /// The `filename` attribute as written.
        filename: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The scenario named by a run's `summary.json` could not be loaded.
    #[error(transparent)]
    Scenario(Box<iorac_sim::scenario::ScenarioError>),
    /// The time series lacks a column the replay needs, or its times are unusable.
    #[error("{what}: {message}")]
    Data {
        /// The quantity (e.g. `timeseries.csv column 'iorac.q.q1'`).
        what: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The kinematics of the model failed on a recorded state.
    #[error("forward kinematics: {0}")]
    Kinematics(#[from] iorac_dynamics::DynamicsError),
    /// The replay file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

impl From<iorac_sim::scenario::ScenarioError> for ViewError {
    fn from(e: iorac_sim::scenario::ScenarioError) -> Self {
        ViewError::Scenario(Box::new(e))
    }
}

impl ViewError {
    /// An input error about `path`.
    pub fn input(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        ViewError::Input {
            path: path.into(),
            message: message.into(),
        }
    }

    /// A data error about `what`.
    pub fn data(what: impl Into<String>, message: impl Into<String>) -> Self {
        ViewError::Data {
            what: what.into(),
            message: message.into(),
        }
    }
}

/// Results of this crate.
pub type Result<T> = std::result::Result<T, ViewError>;
