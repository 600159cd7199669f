//! The checks every matrix of a structure passes, whichever way it comes in (a
//! [`crate::structure::model::Model`] or a [`crate::structure::fe::FeModel`]): its shape,
//! finite entries and, for M and K, symmetry. One definition, so that both refuse a matrix
//! with the same words.

use nalgebra::DMatrix;
use thiserror::Error;

use crate::numerics::linalg::relative_asymmetry;

/// Relative tolerance for the symmetry of M and K and the semidefiniteness of K.
pub const SYMMETRY_TOL: f64 = 1e-9;

/// What is wrong with one matrix; `matrix` names it as in the config (`mass`, `damping`,
/// `stiffness`, `control-location`, `load-location`, `ground-influence`, …).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MatrixError {
    /// The wrong shape.
    #[error("{matrix}: expected a {expected_rows}×{expected_cols} matrix, found {rows}×{cols}")]
    Shape {
        /// Matrix name.
        matrix: &'static str,
        /// Rows required.
        expected_rows: usize,
        /// Columns required.
        expected_cols: usize,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
    },
    /// A NaN or infinite entry.
    #[error("{matrix}: entry ({row}, {col}) is not finite")]
    NonFinite {
        /// Matrix name.
        matrix: &'static str,
        /// Row (0-based).
        row: usize,
        /// Column (0-based).
        col: usize,
    },
    /// M or K is not symmetric.
    #[error("{matrix}: not symmetric (largest |a_ij − a_ji| is {asymmetry:.3e} of the largest entry)")]
    NotSymmetric {
        /// Matrix name.
        matrix: &'static str,
        /// max|a − aᵀ| / max|a|.
        asymmetry: f64,
    },
}

impl MatrixError {
    /// The matrix it is about, as named in the config.
    pub fn matrix(&self) -> &'static str {
        match self {
            Self::Shape { matrix, .. } | Self::NonFinite { matrix, .. } | Self::NotSymmetric { matrix, .. } => matrix,
        }
    }
}

/// `m` is rows×cols with finite entries.
///
/// # Errors
/// [`MatrixError::Shape`] or [`MatrixError::NonFinite`], named `matrix`.
pub fn shaped(matrix: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<(), MatrixError> {
    if m.shape() != (rows, cols) {
        return Err(MatrixError::Shape {
            matrix,
            expected_rows: rows,
            expected_cols: cols,
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    match m.iter().position(|x| !x.is_finite()) {
        Some(idx) => Err(MatrixError::NonFinite { matrix, row: idx % rows, col: idx / rows }),
        None => Ok(()),
    }
}

/// `m` is symmetric within the relative [`SYMMETRY_TOL`].
///
/// # Errors
/// [`MatrixError::NotSymmetric`], named `matrix`.
pub fn symmetric(matrix: &'static str, m: &DMatrix<f64>) -> Result<(), MatrixError> {
    let asymmetry = relative_asymmetry(m);
    if asymmetry > SYMMETRY_TOL { Err(MatrixError::NotSymmetric { matrix, asymmetry }) } else { Ok(()) }
}
