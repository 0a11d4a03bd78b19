//! The error type of flex-ctrl.

use alloc::string::String;

use flex_dyn::{Cause, DynError};

/// Every way a controller, characteristic or solver of flex-ctrl can fail.
/// A controller returns one of these instead of a torque; it never outputs NaN/inf.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CtrlError {
    /// An input has the wrong size.
    #[error("{what}: expected size {expected}, got {got}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// The size the controller requires.
        expected: usize,
        /// The size that was passed.
        got: usize,
    },
    /// An input (or an intermediate result) contains NaN or ±inf.
    #[error("{what} contains a non-finite value (NaN or inf)")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
    },
    /// A matrix that must be inverted is singular (e.g. the VSA matrix A when θ₁ = θ₂).
    #[error("{what} is singular")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// A Newton iteration did not reach its tolerance within its iteration bound.
    #[error(
        "Newton iteration did not converge after {iterations} iterations (residual {residual:e})"
    )]
    NoConvergence {
        /// Iterations performed.
        iterations: usize,
        /// Final residual norm.
        residual: f64,
    },
    /// A transmission characteristic was evaluated outside its domain.
    #[error(
        "{what} = {value} is outside the domain of the {characteristic} characteristic ({domain})"
    )]
    OutOfDomain {
        /// Which argument (e.g. `"phi"`).
        what: &'static str,
        /// The offending value.
        value: f64,
        /// Which characteristic (e.g. `"VSA-II"`).
        characteristic: &'static str,
        /// The domain, in words.
        domain: &'static str,
    },
    /// A parameter is out of its admissible range (e.g. B ≤ 0, K ≤ 0, D < 0).
    #[error("invalid parameter {what} = {value}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        what: String,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        reason: &'static str,
    },
    /// A law was called without a command it needs (e.g. a tracking law without a
    /// reference sample, see [`crate::Command`]).
    #[error("{law} needs a {what} in its command")]
    MissingCommand {
        /// The law (its snake_case kind).
        law: &'static str,
        /// What is missing.
        what: &'static str,
    },
    /// A file (e.g. a drive file) could not be read.
    #[error("cannot read {what} {path}: {source}")]
    Io {
        /// What the file is (e.g. `"drive file"`).
        what: &'static str,
        /// The path that was opened.
        path: String,
        /// The operating system's error ([`std::io::Error`]), also the error's
        /// [`source`](std::error::Error::source).
        source: Cause,
    },
    /// A file's text (e.g. a TOML drive file) could not be parsed.
    #[error("cannot parse {what}: {reason}")]
    Parse {
        /// What was parsed (e.g. `"TOML drive file assets/drives/ur5.toml"`).
        what: String,
        /// The parser's message, with the line where known.
        reason: String,
        /// The parser's error, also the error's [`source`](std::error::Error::source).
        source: Cause,
    },
    /// An error from the dynamics layer.
    #[error(transparent)]
    Dyn(#[from] DynError),
}

/// Result alias of flex-ctrl.
pub type Result<T> = core::result::Result<T, CtrlError>;
