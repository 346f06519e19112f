//! Errors of the linear analysis and the small helpers that build them.

use faer::Mat;

use crate::case::validation::ValidationError;

/// Failure of the linear analysis.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// A refused input: parameters, gains or weights (field path, value, reason).
    #[error("invalid input: {0}")]
    Invalid(#[from] ValidationError),
    /// Matrices of incompatible shapes were passed.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A factorization or eigen/singular value computation failed or produced non-finite numbers.
    #[error("numerical failure in {what}: {reason}")]
    Numerical {
        /// Which computation.
        what: String,
        /// What went wrong.
        reason: String,
    },
}

pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl Into<String>,
    reason: impl Into<String>,
) -> ValidationError {
    ValidationError {
        field: field.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

/// Why an iterative eigenvalue or singular value computation fails.
pub(crate) const NO_CONVERGENCE: &str =
    "the iteration did not converge (matrix entries spanning too many orders of magnitude)";

pub(crate) fn numerical(what: &str, reason: impl Into<String>) -> LinearError {
    LinearError::Numerical {
        what: what.into(),
        reason: reason.into(),
    }
}

/// Refuses a matrix with a non-finite entry, naming it.
pub(crate) fn finite(m: &Mat<f64>, what: &str) -> Result<(), LinearError> {
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            if !m[(r, c)].is_finite() {
                return Err(numerical(what, format!("non-finite entry at ({r}, {c})")));
            }
        }
    }
    Ok(())
}
