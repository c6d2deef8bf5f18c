//! What can be wrong with a scenario: every error names the file, the line and the key, and
//! says what is allowed (numbers shown short: `1e300`, not 300 digits).

use std::path::PathBuf;

use iorac_control::ControlError;
use iorac_dynamics::input::shorten_numbers;
use iorac_dynamics::DynamicsError;

/// An error of reading, parsing or compiling a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("{path}: cannot read the scenario file: {source}")]
    Read {
        /// The scenario file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The TOML text is malformed, has an unknown key or a value of the wrong type.
    #[error("{location}: {}", shorten_numbers(.message))]
    Parse {
        /// File and line.
        location: String,
        /// The parser's message (names the key).
        message: String,
    },
    /// A value is out of range or inconsistent with another value or with the models.
    #[error("{location}: {key}: {}", shorten_numbers(.message))]
    Invalid {
        /// File and line (`path, line N`).
        location: String,
        /// The key (e.g. `initial.q[2]`, `controller.c1`, `blocks[0] 'body2'`).
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A model file is missing or invalid.
    #[error("{location}: {key}: {}", shorten_numbers(&.source.to_string()))]
    Model {
        /// File and line of the key.
        location: String,
        /// `models.plant` or `models.controller`, or the key that names a model item.
        key: String,
        /// The dynamics crate's error (names the model file).
        #[source]
        source: DynamicsError,
    },
    /// The controller rejected the gains, blocks or model.
    #[error("{location}: {key}: {}", shorten_numbers(&.source.to_string()))]
    Control {
        /// File and line of the key.
        location: String,
        /// The section.
        key: String,
        /// The control crate's error.
        #[source]
        source: ControlError,
    },
}
