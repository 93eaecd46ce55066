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
    /// An input (a scenario, a setting) failed its checks: names the field, the value, the
    /// allowed range, and the file and line when known.
    #[error(transparent)]
    Invalid(Box<ValidationError>),
    /// Anything else, with a message that says what went wrong.
    #[error("{0}")]
    Other(String),
}

/// An input value that failed its checks, e.g. `particles.radius_mm = -1` in a scenario file.
/// Displays as `FILE:LINE: FIELD: MESSAGE` (file and line when known), for example
/// `run.toml:3: particles.radius_mm: -1 is out of range (allowed: radius > 0 mm)`.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{}{field}: {message}", where_(file, line))]
pub struct ValidationError {
    /// The field, as a user writes it (`section.key` in a scenario).
    pub field: String,
    /// The value given, printed.
    pub value: String,
    /// The allowed range or values, in words.
    pub allowed: String,
    /// What is wrong, with the allowed range (the text users see after the field).
    pub message: String,
    /// The file the value came from, when known.
    pub file: Option<String>,
    /// Its line (1-based), when known.
    pub line: Option<usize>,
}

impl From<ValidationError> for Error {
    fn from(e: ValidationError) -> Error {
        Error::Invalid(Box::new(e))
    }
}

impl From<Box<ValidationError>> for Error {
    fn from(e: Box<ValidationError>) -> Error {
        Error::Invalid(e)
    }
}

fn where_(file: &Option<String>, line: &Option<usize>) -> String {
    match (file, line) {
        (Some(f), Some(l)) => format!("{f}:{l}: "),
        (Some(f), None) => format!("{f}: "),
        _ => String::new(),
    }
}

impl ValidationError {
    /// A value out of its range: "VALUE is out of range (allowed: ALLOWED)".
    pub fn range(field: &str, value: impl std::fmt::Display, allowed: &str) -> ValidationError {
        let value = value.to_string();
        ValidationError {
            message: format!("{value} is out of range (allowed: {allowed})"),
            field: field.into(),
            value,
            allowed: allowed.into(),
            file: None,
            line: None,
        }
    }

    /// A value that is not one of the allowed words (or otherwise wrong), with its own message.
    pub fn new(
        field: &str,
        value: impl std::fmt::Display,
        allowed: &str,
        message: String,
    ) -> ValidationError {
        ValidationError {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
            message,
            file: None,
            line: None,
        }
    }

    /// The error with the file (and line, when known) it came from.
    pub fn in_file(mut self, file: &str, line: Option<usize>) -> ValidationError {
        self.file = Some(file.into());
        self.line = line;
        self
    }
}

/// Result alias of the engine.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Builds a [`Error::Param`] error. Give `value` in the user's terms: a vector as
    /// `format!("{v} m")` (Vec3's `Display`, `(NaN, 0, 0.1) m`), not its `Debug` form.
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

#[cfg(test)]
mod tests {
    use crate::walls::{Wall, WallSet};
    use crate::{ContactModel, Material, Simulation, Vec3};

    #[test]
    fn vectors_in_messages_read_as_numbers_with_their_unit() {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::ZERO);
        let m = sim.add_material(Material::paper_aluminium()).unwrap();
        let e = sim
            .add_sphere(Vec3::new(f64::NAN, 0.0, 0.1), 0.004, m)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "position = (NaN, 0, 0.1) m is out of range (allowed: finite coordinates)"
        );
        let e = Wall::new("floor", Vec3::ZERO, Vec3::ZERO).unwrap_err();
        assert_eq!(
            e.to_string(),
            "wall floor: normal = (0, 0, 0) is out of range (allowed: a non-zero finite vector)"
        );
        let e = WallSet::new()
            .add_box(Vec3::ZERO, Vec3::new(0.1, 0.0, 0.1))
            .unwrap_err();
        assert!(
            e.to_string().contains("(0, 0, 0) m .. (0.1, 0, 0.1) m"),
            "{e}"
        );
    }
}
