//! The error type of flex-dyn.

use alloc::string::String;

/// Every way a flex-dyn call can fail. Library code returns these instead of panicking.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynError {
    /// An input vector or matrix has the wrong size.
    #[error("{what}: expected size {expected}, got {got}")]
    DimensionMismatch {
        /// Which argument (e.g. `"q"`).
        what: &'static str,
        /// The size the model requires.
        expected: usize,
        /// The size that was passed.
        got: usize,
    },
    /// An input contains NaN or ±inf.
    #[error("{what} contains a non-finite value (NaN or inf)")]
    NonFinite {
        /// Which argument.
        what: &'static str,
    },
    /// A frame index is out of range of the model's frames ([`crate::Model::frames`]).
    #[error("frame index {index} is out of range (the model has {nframes} frames)")]
    UnknownFrame {
        /// The frame index that was passed.
        index: usize,
        /// The number of frames of the model.
        nframes: usize,
    },
    /// A matrix that must be invertible (e.g. the mass matrix) is singular or not positive definite.
    #[error("{what} is singular or not positive definite")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// The URDF uses a joint type flex-dyn does not model (floating, planar, spherical, …).
    #[error(
        "joint `{name}` has unsupported type `{kind}` (supported: revolute, continuous, prismatic, fixed)"
    )]
    UnsupportedJoint {
        /// The joint's name in the URDF.
        name: String,
        /// The URDF joint type.
        kind: String,
    },
    /// The URDF text could not be read or parsed.
    #[error("cannot parse URDF: {reason}")]
    UrdfParse {
        /// The parser's message (with the line and column where known).
        reason: String,
        /// The XML parser's error, when the text is not well-formed XML (also the error's
        /// [`source`](std::error::Error::source)).
        source: Option<Cause>,
    },
    /// The URDF does not describe a tree rooted at a single link.
    #[error("invalid URDF kinematic tree: {reason}")]
    InvalidTree {
        /// What is wrong, naming the offending links/joints.
        reason: String,
    },
    /// A body's inertial parameters are not physical.
    #[error("link `{link}` has invalid inertia: {reason}")]
    InvalidInertia {
        /// The link (body) name.
        link: String,
        /// What is wrong (negative mass, inertia not positive semi-definite, …).
        reason: String,
    },
    /// A model-building parameter is invalid (zero axis, unknown parent, non-finite value, …).
    #[error("invalid model parameter {what}: {reason}")]
    InvalidModel {
        /// Which parameter.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The path that was opened.
        path: String,
        /// The operating system's error ([`std::io::Error`]), also the error's
        /// [`source`](std::error::Error::source).
        source: Cause,
    },
}

/// The underlying error (an I/O or a parser error) that another error wraps, kept for
/// [`std::error::Error::source`]: the wrapping error's `source()` is this inner error itself
/// (so `source().and_then(|e| e.downcast_ref::<std::io::Error>())` works). Shared, so that the
/// error enums stay `Clone`; two causes compare equal when their messages do.
#[derive(Clone)]
pub struct Cause(alloc::sync::Arc<dyn core::error::Error + Send + Sync + 'static>);

impl Cause {
    /// Wraps `error`.
    pub fn new(error: impl core::error::Error + Send + Sync + 'static) -> Self {
        Self(alloc::sync::Arc::new(error))
    }

    /// The inner error, if it is an `E`.
    pub fn downcast_ref<E: core::error::Error + 'static>(&self) -> Option<&E> {
        self.0.downcast_ref()
    }
}

impl core::ops::Deref for Cause {
    type Target = dyn core::error::Error + Send + Sync + 'static;
    fn deref(&self) -> &Self::Target {
        &*self.0
    }
}

impl core::fmt::Display for Cause {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Display::fmt(&self.0, f)
    }
}

impl core::fmt::Debug for Cause {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(&self.0, f)
    }
}

impl PartialEq for Cause {
    fn eq(&self, other: &Self) -> bool {
        alloc::sync::Arc::ptr_eq(&self.0, &other.0)
            || alloc::string::ToString::to_string(&self.0)
                == alloc::string::ToString::to_string(&other.0)
    }
}

/// Result alias of flex-dyn.
pub type Result<T> = core::result::Result<T, DynError>;
