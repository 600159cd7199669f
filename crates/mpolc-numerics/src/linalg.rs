//! Small dense linear-algebra helpers shared by the offline computations (allocating), and
//! the one place that decides, per operation and by size, whether nalgebra or faer does
//! the work (the crossovers are measured by `crates/mpolc-bench/benches/dare.rs`, group
//! `crossover`).
//!
//! Every iterative decomposition here has an iteration cap and ends with an answer or a
//! [`ConvergenceError`]; nalgebra's `complex_eigenvalues`, `symmetric_eigenvalues` and
//! `singular_values` iterate without limit and are not used.

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Par, Side};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use thiserror::Error;

use crate::faer_adapter::{view, view_mut};

/// A matrix from row-major nested rows, as written in configs and JSON; `None` if ragged.
pub fn from_rows(rows: &[Vec<f64>]) -> Option<DMatrix<f64>> {
    let ncols = rows.first().map_or(0, Vec::len);
    if rows.iter().any(|r| r.len() != ncols) {
        return None;
    }
    Some(DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j]))
}

/// Row-major nested rows of a matrix (the inverse of [`from_rows`]).
pub fn to_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// An iteration that was stopped before it converged: which one, after how many
/// iterations, and how far from converged it was when stopped.
#[derive(Debug, Error, Clone, Copy, PartialEq)]
#[error("{what} did not converge in {iterations} iterations (last residual {residual:.3e})")]
pub struct ConvergenceError {
    /// The iteration (names the paper equation where there is one).
    pub what: &'static str,
    /// Iterations done before stopping.
    pub iterations: usize,
    /// The iteration's own convergence measure when it stopped (relative; NaN where the
    /// library that ran it does not report one).
    pub residual: f64,
}

/// Output size (rows × inner × columns, cubed root) from which faer's products beat
/// nalgebra's (measured, n×n: nalgebra/faer time 0.31 at 8, 0.96 at 16, 2.4–3.1 at 32–64).
const FAER_PRODUCT_FROM: usize = 24;
/// Order from which faer's LU solves beat nalgebra's (0.53 at 16, 1.5 at 24, 2.6 at 64).
const FAER_SOLVE_FROM: usize = 24;

fn use_faer(rows: usize, inner: usize, cols: usize, from: usize) -> bool {
    (rows as f64) * (inner as f64) * (cols as f64) >= (from as f64).powi(3)
}

fn faer_product(lhs: faer::MatRef<'_, f64>, rhs: faer::MatRef<'_, f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(lhs.nrows(), rhs.ncols());
    matmul(view_mut(&mut out), Accum::Replace, lhs, rhs, 1.0, Par::Seq);
    out
}

/// The product a·b (nalgebra for small sizes, faer from `FAER_PRODUCT_FROM`).
pub fn mul(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    if use_faer(a.nrows(), a.ncols(), b.ncols(), FAER_PRODUCT_FROM) { faer_product(view(a), view(b)) } else { a * b }
}

/// The product aᵀ·b without forming aᵀ.
pub fn mul_tn(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    if use_faer(a.ncols(), a.nrows(), b.ncols(), FAER_PRODUCT_FROM) {
        faer_product(view(a).transpose(), view(b))
    } else {
        a.tr_mul(b)
    }
}

/// The product a·bᵀ without forming bᵀ.
pub fn mul_nt(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    if use_faer(a.nrows(), a.ncols(), b.nrows(), FAER_PRODUCT_FROM) {
        faer_product(view(a), view(b).transpose())
    } else {
        a * b.transpose()
    }
}

/// X solving a·X = b by LU with partial pivoting; `None` if a is (numerically) singular,
/// i.e. the solution is not finite. nalgebra below `FAER_SOLVE_FROM`, faer from there.
pub fn solve(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let x = if a.nrows() >= FAER_SOLVE_FROM {
        let mut x = b.clone();
        view(a).partial_piv_lu().solve_in_place(view_mut(&mut x));
        x
    } else {
        a.clone().lu().solve(b)?
    };
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// LAPACK's cap on the QR iterations of an order-n eigenvalue or singular value problem,
/// 30·max(10, n), used for every such iteration here (and reported when it is hit).
pub(crate) fn qr_iteration_cap(n: usize) -> usize {
    30 * n.max(10)
}

/// max |λ| over `lambda` (0 for none): the spectral radius of a matrix with these
/// eigenvalues.
pub(crate) fn largest_modulus(lambda: &[Complex64]) -> f64 {
    lambda.iter().map(|l| l.norm()).fold(0.0, f64::max)
}

/// Eigenvalues of the symmetric part (m + mᵀ)/2, ascending (faer's tridiagonal QR, which
/// caps its sweeps and reports hitting the cap).
///
/// # Errors
/// [`ConvergenceError`] (residual NaN: faer does not report one).
pub fn try_symmetric_eigenvalues(m: &DMatrix<f64>) -> Result<DVector<f64>, ConvergenceError> {
    let sym = (m + m.transpose()) * 0.5;
    view(&sym).self_adjoint_eigenvalues(Side::Lower).map(DVector::from_vec).map_err(|_| ConvergenceError {
        what: "symmetric eigenvalues (tridiagonal QR)",
        iterations: qr_iteration_cap(m.nrows()),
        residual: f64::NAN,
    })
}

/// Eigenvalues and orthonormal eigenvectors (the columns, in the same order) of a
/// symmetric `m`, read from its lower triangle: nalgebra's symmetric QR, the algorithm of
/// its `SymmetricEigen::new`, with LAPACK's cap of 30·max(10, n) iterations (the results
/// are `new`'s whenever it converges within the cap, so synthesised records keep their
/// values for a given seed).
///
/// # Errors
/// [`ConvergenceError`] when the cap is reached.
pub fn try_symmetric_eigen(m: &DMatrix<f64>) -> Result<(DVector<f64>, DMatrix<f64>), ConvergenceError> {
    let cap = qr_iteration_cap(m.nrows());
    nalgebra::SymmetricEigen::try_new(m.clone(), f64::EPSILON, cap)
        .map(|e| (e.eigenvalues, e.eigenvectors))
        .ok_or(ConvergenceError { what: "symmetric eigen-decomposition (QR)", iterations: cap, residual: f64::NAN })
}

/// Block matrix `[[a, b], [c, d]]`.
pub fn block2(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, d: &DMatrix<f64>) -> DMatrix<f64> {
    let (r1, c1) = a.shape();
    let (r2, c2) = d.shape();
    let mut m = DMatrix::zeros(r1 + r2, c1 + c2);
    m.view_mut((0, 0), (r1, c1)).copy_from(a);
    m.view_mut((0, c1), (r1, c2)).copy_from(b);
    m.view_mut((r1, 0), (r2, c1)).copy_from(c);
    m.view_mut((r1, c1), (r2, c2)).copy_from(d);
    m
}

/// Largest |m − mᵀ| entry relative to the largest |m| entry (0 for a zero matrix).
pub fn relative_asymmetry(m: &DMatrix<f64>) -> f64 {
    let scale = m.amax();
    if scale == 0.0 { 0.0 } else { (m - m.transpose()).amax() / scale }
}
