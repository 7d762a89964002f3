//! The one error type of the analysis core. Every variant names what was wrong,
//! so the HTTP layer can answer with the offending field.

/// Result alias for the analysis core.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong, naming the parameter or matrix at fault. Never mentions HTTP.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A parameter is outside its valid range or otherwise unusable.
    #[error("{parameter}: {reason}")]
    InvalidParameter {
        /// The parameter's name, as the caller knows it (e.g. `sample_rate_hz`).
        parameter: String,
        /// Why it was rejected, in words a user understands.
        reason: String,
    },
    /// Too few samples (or points) for the requested computation.
    #[error("{parameter}: needs at least {needed} samples, got {got}")]
    InsufficientData {
        /// The input that is too short.
        parameter: String,
        /// The minimum length required.
        needed: usize,
        /// The length supplied.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("{parameter}: value at index {index} is not finite")]
    NonFinite {
        /// The input holding the value.
        parameter: String,
        /// Where it was found (flattened, row-major for matrices).
        index: usize,
    },
    /// Dimensions of inputs do not agree.
    #[error("{parameter}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// The input with the wrong shape.
        parameter: String,
        /// The expected shape, in words (e.g. `3×3`).
        expected: String,
        /// The shape supplied.
        got: String,
    },
    /// A matrix that must be symmetric is not.
    #[error("{matrix}: not symmetric (entry ({row}, {col}) differs from ({col}, {row}))")]
    NotSymmetric {
        /// Which matrix (`mass`, `stiffness`, `damping`).
        matrix: String,
        /// Row of the first offending entry.
        row: usize,
        /// Column of the first offending entry.
        col: usize,
    },
    /// A matrix that must be positive definite is not.
    #[error("{matrix}: not positive definite ({reason})")]
    NotPositiveDefinite {
        /// Which matrix.
        matrix: String,
        /// Why (e.g. the determinant is negative).
        reason: String,
    },
    /// A record read piece by piece ([`crate::replay::Replay`]) could not be read
    /// (a stored chunk is missing or damaged): a failure of the source, not of
    /// the request.
    #[error("the record could not be read: {reason}")]
    Source {
        /// What failed, as the source reports it.
        reason: String,
    },
    /// A model with negative modal stiffness: it diverges instead of vibrating.
    #[error("model is unstable: {reason}")]
    Unstable {
        /// Which mode and why.
        reason: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(parameter: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            parameter: parameter.into(),
            reason: reason.into(),
        }
    }

    /// The name of the parameter (or matrix) at fault, for the `field` of an API error.
    pub fn field(&self) -> &str {
        match self {
            Self::InvalidParameter { parameter, .. }
            | Self::InsufficientData { parameter, .. }
            | Self::NonFinite { parameter, .. }
            | Self::DimensionMismatch { parameter, .. } => parameter,
            Self::NotSymmetric { matrix, .. } | Self::NotPositiveDefinite { matrix, .. } => matrix,
            Self::Unstable { .. } => "model",
            Self::Source { .. } => "samples",
        }
    }
}
