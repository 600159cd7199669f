//! Eigenvalues of real square matrices, the spectral radius, and the Hautus (PBH) rank tests
//! at eigenvalues: [`crate::schur`] below `FAER_EIGENVALUES_FROM`, faer's
//! multishift QR above it, each iteration capped and ending with an answer or a
//! [`ConvergenceError`].

use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::balance::balance_system;
use crate::faer_adapter::view;
use crate::linalg::{ConvergenceError, largest_modulus, qr_iteration_cap};
use crate::schur::SchurError;

/// Order from which faer's eigenvalues (multishift QR with aggressive early deflation) are
/// used instead of [`crate::schur::eigenvalues`] (one bulge at a time): measured on random
/// matrices, ours took 0.75× faer's time at 200, the same at 300, 1.4× at 500 and 1.5× at
/// 700; from 16 to 128, 0.5–0.9× the time of the faster of nalgebra and faer
/// (`crossover/eigenvalues_*`).
const FAER_EIGENVALUES_FROM: usize = 300;

/// Relative mismatch of Σλ against tr A (and Σλ² against tr A²) above which faer's
/// eigenvalues are taken as not converged (faer does not report hitting its cap). A
/// backward-stable Schur form misses by ~n^{3/2}·ε, far below this; an unfinished one
/// misses by the unconverged eigenvalues.
const EIGENVALUE_TRACE_TOL: f64 = 1e-8;

/// Σλ and Σλ² against tr A and tr A² = Σ_ij a_ij a_ji, relative to ‖A‖_F and ‖A‖²_F: the
/// convergence measure of faer's eigenvalue computation.
fn trace_mismatch(a: &DMatrix<f64>, lambda: &[Complex64]) -> f64 {
    let scale = a.norm().max(f64::MIN_POSITIVE);
    let n = a.nrows();
    let trace = a.trace();
    let trace_sq: f64 = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| a[(i, j)] * a[(j, i)]).sum();
    let sum: Complex64 = lambda.iter().sum();
    let sum_sq: Complex64 = lambda.iter().map(|l| l * l).sum();
    let first = (sum - trace).norm() / scale;
    let second = (sum_sq - trace_sq).norm() / (scale * scale);
    if first.is_nan() || second.is_nan() { f64::INFINITY } else { first.max(second) }
}

/// Eigenvalues of a real square matrix, as complex numbers, or the reason they could not
/// be computed. Below `FAER_EIGENVALUES_FROM` [`crate::schur::eigenvalues`] (balancing,
/// faer's Hessenberg reduction, Francis double-shift QR with LAPACK's cap of 30·max(10, n)
/// sweeps); from there faer's multishift QR (capped the same way inside faer), whose
/// result is accepted only if Σλ = tr A and Σλ² = tr A² to `EIGENVALUE_TRACE_TOL`
/// relative, since faer does not report hitting its cap. A matrix with a non-finite entry
/// has NaN eigenvalues.
///
/// # Errors
/// [`ConvergenceError`] if the QR sweeps hit their cap (for faer's, with the relative
/// trace mismatch as residual).
pub fn try_eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex64>, ConvergenceError> {
    let n = a.nrows();
    let not_finite = || vec![Complex64::new(f64::NAN, f64::NAN); n];
    if n < FAER_EIGENVALUES_FROM {
        return match crate::schur::eigenvalues(a) {
            Ok(lambda) => Ok(lambda),
            Err(SchurError::NonFinite { .. }) => Ok(not_finite()),
            Err(SchurError::Convergence(e)) => Err(e),
        };
    }
    if a.iter().any(|x| !x.is_finite()) {
        return Ok(not_finite());
    }
    let lambda = view(a).eigenvalues().unwrap_or_else(|_| not_finite());
    let residual = trace_mismatch(a, &lambda);
    if residual <= EIGENVALUE_TRACE_TOL {
        Ok(lambda)
    } else {
        Err(ConvergenceError { what: "eigenvalues (faer's multishift QR)", iterations: qr_iteration_cap(n), residual })
    }
}

/// Eigenvalues as [`try_eigenvalues`], all NaN where that fails (never hangs).
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex64> {
    try_eigenvalues(a).unwrap_or_else(|_| vec![Complex64::new(f64::NAN, f64::NAN); a.nrows()])
}

/// Largest eigenvalue modulus of a real square matrix; infinite (unstable) for a matrix
/// with a non-finite entry.
///
/// # Errors
/// [`ConvergenceError`] from [`try_eigenvalues`].
pub fn try_spectral_radius(a: &DMatrix<f64>) -> Result<f64, ConvergenceError> {
    if a.iter().any(|x| !x.is_finite()) {
        return Ok(f64::INFINITY);
    }
    Ok(largest_modulus(&try_eigenvalues(a)?))
}

/// Spectral radius as [`try_spectral_radius`]; NaN (neither stable nor unstable: unknown)
/// where the eigenvalues do not converge. Never hangs.
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    try_spectral_radius(a).unwrap_or(f64::NAN)
}

/// The eigenvalues λ of `a` with |λ| ≥ `min_modulus` at which the PBH matrix
/// `[a − λI, b]` loses rank, i.e. the modes that `b` cannot move (Hautus test).
/// See [`unreachable_among`] for the rank test.
///
/// # Errors
/// [`ConvergenceError`] from the eigenvalues or the singular values.
pub fn unreachable_modes(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    min_modulus: f64,
    rel_tol: f64,
) -> Result<Vec<Complex64>, ConvergenceError> {
    let candidates: Vec<Complex64> = try_eigenvalues(a)?.into_iter().filter(|l| l.norm() >= min_modulus).collect();
    unreachable_among(a, b, &candidates, rel_tol)
}

/// The `candidates` (eigenvalues of `a`) at which `[a − λI, b]` loses rank.
///
/// The pair is first balanced ([`balance_system`]: a diagonal state scaling and a scaling
/// of b's columns, powers of 2), so that the decision does not depend on the units of the
/// states or of the inputs; rank is then judged by the smallest singular value of
/// `[â − λI, b̂]` relative to ‖[â, b̂]‖_F, with the relative threshold `rel_tol`. Pass
/// `b = cᵀ` and `a = aᵀ` for observability (the rows of c are then scaled: output units
/// do not matter either). Since σ_min([X, b]) ≥ σ_min(b) for a wide b, a b̂ of full row
/// rank by that threshold settles every candidate at once (e.g. a positive definite Q);
/// otherwise each candidate costs one SVD, and a candidate equal (within 1e-9) to one
/// already tested or to its conjugate (same rank, a is real) reuses that result. The singular values are faer's (bidiagonal QR, capped).
///
/// # Errors
/// [`ConvergenceError`] when the singular values do not converge (residual NaN).
pub fn unreachable_among(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    candidates: &[Complex64],
    rel_tol: f64,
) -> Result<Vec<Complex64>, ConvergenceError> {
    let n = a.nrows();
    let balanced = balance_system(a, b, &DMatrix::zeros(0, n));
    let (a, b) = (&balanced.a, &balanced.b);
    let scale = (a.norm_squared() + b.norm_squared()).sqrt().max(f64::MIN_POSITIVE);
    let svd_error = || ConvergenceError {
        what: "singular values of the PBH matrix (bidiagonal QR)",
        iterations: qr_iteration_cap(n),
        residual: f64::NAN,
    };
    let smallest = |sigma: Vec<f64>| sigma.into_iter().fold(f64::INFINITY, f64::min);
    if candidates.is_empty() {
        return Ok(Vec::new());
    }
    if b.ncols() >= n && smallest(view(b).singular_values().map_err(|_| svd_error())?) > rel_tol * scale {
        return Ok(Vec::new());
    }
    let same = |x: Complex64, y: Complex64| (x - y).norm() < 1e-9 || (x.conj() - y).norm() < 1e-9;
    let mut tested: Vec<(Complex64, bool)> = Vec::new();
    let mut found: Vec<Complex64> = Vec::new();
    for &lambda in candidates {
        let lost = match tested.iter().find(|(t, _)| same(*t, lambda)) {
            Some(&(_, lost)) => lost,
            None => {
                let pbh = DMatrix::<Complex64>::from_fn(n, n + b.ncols(), |i, j| {
                    if j < n {
                        let diag = if i == j { lambda } else { Complex64::new(0.0, 0.0) };
                        Complex64::new(a[(i, j)], 0.0) - diag
                    } else {
                        Complex64::new(b[(i, j - n)], 0.0)
                    }
                });
                let lost = smallest(view(&pbh).singular_values().map_err(|_| svd_error())?) <= rel_tol * scale;
                tested.push((lambda, lost));
                lost
            }
        };
        if lost && !found.iter().any(|f| (f - lambda).norm() < 1e-9) {
            found.push(lambda);
        }
    }
    Ok(found)
}
