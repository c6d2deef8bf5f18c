//! Errors as Python exceptions carrying the library's messages.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::PyErr;

create_exception!(
    iorac,
    IoracError,
    PyException,
    "An error of the iorac library (an invalid model or scenario, a failed step); the message is the library's."
);

/// An `IoracError` with `message`.
pub fn new_err(message: impl Into<String>) -> PyErr {
    IoracError::new_err(message.into())
}

/// A dynamics error as an `IoracError`.
pub fn dynamics(e: iorac_dynamics::DynamicsError) -> PyErr {
    new_err(e.to_string())
}

/// Any library error as an `IoracError`.
pub fn library(e: impl std::fmt::Display) -> PyErr {
    new_err(e.to_string())
}
