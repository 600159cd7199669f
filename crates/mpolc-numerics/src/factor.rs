//! Dense factorisations at finite-element sizes (hundreds to thousands of DOFs), all by faer
//! (its blocked kernels, sequential): the Cholesky factor with the index of a failing
//! pivot, triangular solves with it, and the symmetric eigen-decomposition with vectors.
//! Golub & Van Loan, *Matrix Computations*, 4th ed., §4.2 (Cholesky), §3.1 (triangular
//! systems), §8.3 (symmetric QR).

use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Par, Side};
use nalgebra::DMatrix;

use crate::faer_adapter::{view, view_mut};
use crate::linalg::{ConvergenceError, qr_iteration_cap};

/// Smallest pivot accepted by [`cholesky`], relative to its diagonal entry: d_j / a_jj
/// below 10⁻¹² means that column j is, to 12 digits, a combination of the ones before it.
pub const PIVOT_TOL: f64 = 1e-12;

/// The lower Cholesky factor L of a symmetric positive definite `a` (a = L Lᵀ, read from
/// its lower triangle), Eq. (4.2.2) of Golub & Van Loan.
///
/// # Errors
/// The 0-based index j of the first pivot that is not positive, or whose square d_j = L_jj²
/// is below [`PIVOT_TOL`]·a_jj (a column that is numerically a combination of the ones
/// before it: a singular matrix).
pub fn cholesky(a: &DMatrix<f64>) -> Result<DMatrix<f64>, usize> {
    let llt = view(a).llt(Side::Lower).map_err(|e| match e {
        faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } => index,
    })?;
    let n = a.nrows();
    let mut l = DMatrix::zeros(n, n);
    view_mut(&mut l).copy_from(llt.L());
    // A NaN pivot compares as neither: not Greater, so refused.
    match (0..n).find(|&j| {
        (l[(j, j)] * l[(j, j)]).partial_cmp(&(PIVOT_TOL * a[(j, j)].abs())) != Some(std::cmp::Ordering::Greater)
    }) {
        Some(j) => Err(j),
        None => Ok(l),
    }
}

/// L⁻¹·b for a lower triangular `l` (forward substitution).
pub fn solve_lower(l: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut x = b.clone();
    solve_lower_triangular_in_place(view(l), view_mut(&mut x), Par::Seq);
    x
}

/// L⁻ᵀ·b for a lower triangular `l` (back substitution with Lᵀ).
pub fn solve_lower_transpose(l: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut x = b.clone();
    solve_upper_triangular_in_place(view(l).transpose(), view_mut(&mut x), Par::Seq);
    x
}

/// (a + aᵀ)/2, exactly symmetric: entries (i, j) and (j, i) are the same number (floating
/// addition commutes).
pub fn symmetrize(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    DMatrix::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]))
}

/// Eigenvalues (ascending) of a symmetric `a` read from its lower triangle, with the
/// orthonormal eigenvectors as columns when `vectors` (else a 0-column matrix): faer's
/// tridiagonalisation and implicit QR (Golub & Van Loan §8.3), capped by faer.
///
/// # Errors
/// [`ConvergenceError`] when the QR sweeps hit faer's cap.
pub fn symmetric_eigen(a: &DMatrix<f64>, vectors: bool) -> Result<(Vec<f64>, DMatrix<f64>), ConvergenceError> {
    let n = a.nrows();
    let failed = |_| ConvergenceError {
        what: "symmetric eigen-decomposition (tridiagonal QR)",
        iterations: qr_iteration_cap(n),
        residual: f64::NAN,
    };
    if !vectors {
        return Ok((view(a).self_adjoint_eigenvalues(Side::Lower).map_err(failed)?, DMatrix::zeros(n, 0)));
    }
    let evd = view(a).self_adjoint_eigen(Side::Lower).map_err(failed)?;
    let values = (0..n).map(|i| evd.S().column_vector()[i]).collect();
    let mut u = DMatrix::zeros(n, n);
    view_mut(&mut u).copy_from(evd.U());
    Ok((values, u))
}
