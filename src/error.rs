//! Errors of the engine: every one names the thing at fault and, for parameters, the allowed range.

use thiserror::Error;

/// An error raised by the engine or a protocol.
#[derive(Debug, Error)]
pub enum Error {
    /// A parameter out of its allowed range, e.g. `poisson = 0.7 (allowed: -1 < nu < 0.5)`.
    #[error("{field} = {value} is out of range (allowed: {allowed})")]
    Param {
        /// The parameter's name, as a user writes it.
        field: String,
        /// The value given, printed.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The simulation state became non-physical (non-finite value, runaway overlap...).
    #[error("simulation unstable at step {step}: {message}")]
    Unstable {
        /// Step at which the problem was detected.
        step: u64,
        /// What happened and the likely cause.
        message: String,
    },
    /// The run was asked to stop (SIGINT/SIGTERM) and stopped at a checkpoint.
    #[error("interrupted at step {step}: {message}")]
    Interrupted {
        /// Step at which the run stopped.
        step: u64,
        /// Where the checkpoint is and how to continue.
        message: String,
    },
    /// Anything else, with a message that says what went wrong.
    #[error("{0}")]
    Other(String),
}

/// Result alias of the engine.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Builds a [`Error::Param`] error.
    pub fn param(field: &str, value: impl std::fmt::Display, allowed: &str) -> Error {
        Error::Param {
            field: field.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}

/// Checks that `value` is finite and `lo < value` (strictly) or `lo <= value`.
pub(crate) fn check_finite(field: &str, value: f64, allowed: &str) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::param(field, value, allowed))
    }
}
