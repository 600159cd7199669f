//! Matrices as a study file writes them: arrays of rows of numbers.

use std::path::Path;

use nalgebra::DMatrix;

use crate::numerics::linalg::from_rows;
use crate::study::config::error::ConfigError;

/// A matrix as written in the file: its rows, top first.
pub(crate) type Rows = Vec<Vec<f64>>;

/// The matrix of `rows` at `key`.
///
/// # Errors
/// [`ConfigError::Invalid`] at `key` when the rows have different lengths.
pub(crate) fn matrix(path: &Path, key: &str, rows: &Rows) -> Result<DMatrix<f64>, ConfigError> {
    from_rows(rows).ok_or_else(|| ConfigError::invalid(path, key, "rows have different lengths".into()))
}

/// `m` itself when it is `rows`×`cols` with finite entries.
///
/// # Errors
/// [`ConfigError::Invalid`] at `key` for another shape or an infinite or NaN entry.
pub(crate) fn sized_matrix(
    path: &Path,
    key: &str,
    m: DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<DMatrix<f64>, ConfigError> {
    let invalid = |message: String| ConfigError::invalid(path, key, message);
    if m.shape() != (rows, cols) {
        return Err(invalid(format!("expected a {rows}×{cols} matrix, found {}×{}", m.nrows(), m.ncols())));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(invalid("entries must be finite".into()));
    }
    Ok(m)
}
