//! Small dense linear-algebra helpers shared by the offline computations (allocating).

use nalgebra::DMatrix;
use num_complex::Complex64;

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

/// Eigenvalues of a real square matrix (real Schur form), as complex numbers; all NaN for a
/// matrix with a non-finite entry or on which the Schur iteration does not converge.
///
/// nalgebra's `complex_eigenvalues` iterates without limit and was seen to cycle forever on
/// some augmented MOLC matrices, so the Schur form is computed with an iteration cap, and
/// with a looser deflation threshold if that fails.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex64> {
    let nan = || vec![Complex64::new(f64::NAN, f64::NAN); a.nrows()];
    if a.iter().any(|x| !x.is_finite()) {
        return nan();
    }
    let max_iterations = 1000 * a.nrows().max(1);
    for eps in [f64::EPSILON, 16.0 * f64::EPSILON, 256.0 * f64::EPSILON] {
        if let Some(schur) = nalgebra::Schur::try_new(a.clone(), eps, max_iterations) {
            return schur.complex_eigenvalues().iter().copied().collect();
        }
    }
    nan()
}

/// Largest eigenvalue modulus of a real square matrix; infinite (unstable) for a matrix with
/// a non-finite entry.
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    if a.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    eigenvalues(a).iter().map(|l| l.norm()).fold(0.0, f64::max)
}

/// The eigenvalues λ of `a` with |λ| ≥ `min_modulus` at which the PBH matrix
/// `[a − λI, b]` loses rank, i.e. the modes that `b` cannot move (Hautus test).
///
/// Rank is judged by the smallest singular value relative to ‖[a, b]‖_F, after scaling b to
/// the norm of a, with the relative threshold `rel_tol`. Pass `b = cᵀ` and `a = aᵀ` for observability.
pub fn unreachable_modes(a: &DMatrix<f64>, b: &DMatrix<f64>, min_modulus: f64, rel_tol: f64) -> Vec<Complex64> {
    let n = a.nrows();
    // Rank does not change when B is scaled, but a B (or Q) far larger or smaller than A
    // would swamp the threshold: bring it to A's norm first, so units do not matter.
    let (a_norm, b_norm) = (a.norm(), b.norm());
    let b = if b_norm > 0.0 && a_norm > 0.0 { b * (a_norm / b_norm) } else { b.clone() };
    let b = &b;
    let scale = (a.norm_squared() + b.norm_squared()).sqrt().max(f64::MIN_POSITIVE);
    let mut found: Vec<Complex64> = Vec::new();
    for lambda in eigenvalues(a) {
        if lambda.norm() < min_modulus || found.iter().any(|f| (f - lambda).norm() < 1e-9) {
            continue;
        }
        let pbh = DMatrix::<Complex64>::from_fn(n, n + b.ncols(), |i, j| {
            if j < n {
                let diag = if i == j { lambda } else { Complex64::new(0.0, 0.0) };
                Complex64::new(a[(i, j)], 0.0) - diag
            } else {
                Complex64::new(b[(i, j - n)], 0.0)
            }
        });
        let sigma_min = pbh.singular_values().iter().copied().fold(f64::INFINITY, f64::min);
        if sigma_min <= rel_tol * scale {
            found.push(lambda);
        }
    }
    found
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
