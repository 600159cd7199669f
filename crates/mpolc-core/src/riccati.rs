//! The discrete algebraic Riccati equation of Eq. (10),
//! P = Aᵀ P (I + B R⁻¹ Bᵀ P)⁻¹ A + Q, i.e. AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0.

use nalgebra::DMatrix;
use num_complex::Complex64;
use thiserror::Error;

use crate::linalg::{relative_asymmetry, spectral_radius, unreachable_modes};

/// Rank threshold of the Hautus tests, relative to ‖[A, B]‖_F.
const PBH_TOL: f64 = 1e-10;
/// Modes with |λ| ≥ 1 − this count as not asymptotically stable.
const UNIT_CIRCLE_MARGIN: f64 = 1e-10;
/// Largest relative residual accepted as a solution.
const MAX_RESIDUAL: f64 = 1e-8;
/// Doubling steps before giving up (each squares the convergence factor).
const MAX_ITERATIONS: usize = 200;

/// An eigenvalue reported in an error (discrete-time, so |λ| ≥ 1 is not stable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigenvalue(pub Complex64);

impl std::fmt::Display for Eigenvalue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.6}{:+.6}i (|λ| = {:.6})", self.0.re, self.0.im, self.0.norm())
    }
}

fn list(modes: &[Eigenvalue]) -> String {
    modes.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
}

/// Why the DARE has no stabilizing solution, or why the solver could not find it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DareError {
    /// Shapes of A, B, Q, R do not fit.
    #[error("{matrix}: expected {expected_rows}×{expected_cols}, found {rows}×{cols}")]
    Shape {
        /// Which matrix (`A`, `B`, `Q`, `R`).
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
    /// A or B has no states or no inputs.
    #[error("{matrix}: needs at least one {what} (found 0 {dimension})")]
    Empty {
        /// `A` or `B`.
        matrix: &'static str,
        /// `state` or `input`.
        what: &'static str,
        /// `rows` or `columns`.
        dimension: &'static str,
    },
    /// An input holds NaN or infinity.
    #[error("{matrix}: not finite")]
    NonFinite {
        /// Which matrix.
        matrix: &'static str,
    },
    /// Q is not symmetric positive semidefinite.
    #[error("Q: not symmetric positive semidefinite (smallest eigenvalue {min_eigenvalue:.6e})")]
    StateWeightNotPsd {
        /// Smallest eigenvalue of (Q + Qᵀ)/2.
        min_eigenvalue: f64,
    },
    /// R is not symmetric positive definite.
    #[error("R: not symmetric positive definite (smallest eigenvalue {min_eigenvalue:.6e})")]
    ControlWeightNotPd {
        /// Smallest eigenvalue of (R + Rᵀ)/2.
        min_eigenvalue: f64,
    },
    /// Some mode with |λ| ≥ 1 cannot be moved by B.
    #[error("(A, B) is not stabilizable: B cannot reach the mode(s) {}", list(modes))]
    NotStabilizable {
        /// The unreachable modes.
        modes: Vec<Eigenvalue>,
    },
    /// Some mode with |λ| ≥ 1 is invisible to Q.
    #[error("(Q, A) is not detectable: Q does not see the mode(s) {}", list(modes))]
    NotDetectable {
        /// The unobservable modes.
        modes: Vec<Eigenvalue>,
    },
    /// The doubling iteration did not settle, or settled on a non-stabilizing matrix.
    #[error(
        "DARE did not converge after {iterations} iterations (relative change {relative_change:.3e}, \
         relative residual {residual:.3e}, closed-loop spectral radius {spectral_radius:.9})"
    )]
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// Last relative change of the iterate.
        relative_change: f64,
        /// Relative residual of the last iterate.
        residual: f64,
        /// ρ(A − BK) of the last iterate.
        spectral_radius: f64,
    },
}

/// The stabilizing solution of the DARE with its quality measures.
#[derive(Debug, Clone, PartialEq)]
pub struct DareSolution {
    /// P (symmetric positive semidefinite).
    pub p: DMatrix<f64>,
    /// Feedback gain K = (R + BᵀPB)⁻¹BᵀPA (Eq. 12).
    pub k: DMatrix<f64>,
    /// ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖_F / ‖P‖_F.
    pub residual: f64,
    /// ρ(A − BK) < 1.
    pub closed_loop_spectral_radius: f64,
    /// Doubling steps taken.
    pub iterations: usize,
}

/// Relative residual of Eq. (10) at `p`, and the gain K it implies.
pub fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> (f64, DMatrix<f64>) {
    let pa = p * a;
    let bt = b.transpose();
    let k = (r + &bt * p * b)
        .lu()
        .solve(&(&bt * &pa))
        .unwrap_or_else(|| DMatrix::from_element(b.ncols(), a.ncols(), f64::NAN));
    let res = a.transpose() * &pa - p - (a.transpose() * p * b) * &k + q;
    (res.norm() / p.norm().max(f64::MIN_POSITIVE), k)
}

fn check_shape(matrix: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<(), DareError> {
    if m.shape() != (rows, cols) {
        return Err(DareError::Shape {
            matrix,
            expected_rows: rows,
            expected_cols: cols,
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(DareError::NonFinite { matrix });
    }
    Ok(())
}

fn min_symmetric_eigenvalue(m: &DMatrix<f64>) -> f64 {
    ((m + m.transpose()) * 0.5).symmetric_eigenvalues().min()
}

/// Checks that A is n×n, B n×m, Q n×n and R m×m with n, m ≥ 1, all finite.
///
///
/// # Errors
/// [`DareError::Empty`], [`DareError::Shape`] or [`DareError::NonFinite`] naming the matrix.
pub fn check_shapes(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<(), DareError> {
    let (n, m) = (a.nrows(), b.ncols());
    if n == 0 {
        return Err(DareError::Empty { matrix: "A", what: "state", dimension: "rows" });
    }
    if m == 0 {
        return Err(DareError::Empty { matrix: "B", what: "input", dimension: "columns" });
    }
    check_shape("A", a, n, n)?;
    check_shape("B", b, n, m)?;
    check_shape("Q", q, n, n)?;
    check_shape("R", r, m, m)
}

/// X solving the Stein equation X = Fᵀ X F + W for ρ(F) < 1, by doubling
/// (X = Σ_j (F^j)ᵀ W F^j, summed 2^k terms at a time).
fn stein(f: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut x = w.clone();
    let mut fk = f.clone();
    for _ in 0..64 {
        let increment = fk.transpose() * &x * &fk;
        x += &increment;
        fk = &fk * &fk;
        if increment.norm() <= f64::EPSILON * x.norm() || fk.amax() == 0.0 {
            return Some((&x + x.transpose()) * 0.5);
        }
    }
    None
}

/// One Newton step for Eq. (10) at P with its gain K: P + ΔP where ΔP = A_clᵀ ΔP A_cl + 𝓡(P),
/// A_cl = A − BK and 𝓡 the residual matrix.
fn newton_step(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let a_cl = a - b * k;
    if spectral_radius(&a_cl) >= 1.0 {
        return None;
    }
    let res = a.transpose() * p * a - p - (a.transpose() * p * b) * k + q;
    Some(p + stein(&a_cl, &((&res + res.transpose()) * 0.5))?)
}

/// Checks that Q is symmetric positive semidefinite and R symmetric positive definite
/// (relative tolerance 1e-9), as Eq. (8) requires.
///
/// # Errors
/// [`DareError::StateWeightNotPsd`] or [`DareError::ControlWeightNotPd`].
pub fn check_weights(q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<(), DareError> {
    let q_min = min_symmetric_eigenvalue(q);
    if relative_asymmetry(q) > 1e-9 || q_min < -1e-9 * q.amax() {
        return Err(DareError::StateWeightNotPsd { min_eigenvalue: q_min });
    }
    let r_min = min_symmetric_eigenvalue(r);
    if relative_asymmetry(r) > 1e-9 || r_min <= 0.0 {
        return Err(DareError::ControlWeightNotPd { min_eigenvalue: r_min });
    }
    Ok(())
}

/// Solves the DARE of Eq. (10) for its stabilizing solution.
///
/// Checks first, with Hautus tests, that every mode with |λ| ≥ 1 is reachable through B
/// and visible to Q (otherwise no stabilizing solution exists and the mode is named in the
/// error). Then runs the structured doubling algorithm (Chu, Fan, Lin 2005; Anderson
/// 1978): with G₀ = BR⁻¹Bᵀ, H₀ = Q, A₀ = A and W = I + G_kH_k,
/// A_{k+1} = A_k W⁻¹ A_k, G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ, H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k,
/// where H_k → P quadratically; up to two Newton steps (each a Stein equation solved by
/// doubling) then remove the doubling's rounding. The result is accepted only if its
/// relative residual is below 1e-8 and ρ(A − BK) < 1.
///
/// # Errors
/// [`DareError`] for wrong shapes, non-finite input, Q not PSD, R not PD, a mode that
/// cannot be stabilized or detected, or an iteration that does not converge.
pub fn dare(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DareSolution, DareError> {
    check_shapes(a, b, q, r)?;
    check_weights(q, r)?;
    let n = a.nrows();
    let to_modes = |v: Vec<Complex64>| v.into_iter().map(Eigenvalue).collect::<Vec<_>>();
    let unreachable = unreachable_modes(a, b, 1.0 - UNIT_CIRCLE_MARGIN, PBH_TOL);
    if !unreachable.is_empty() {
        return Err(DareError::NotStabilizable { modes: to_modes(unreachable) });
    }
    let unobservable = unreachable_modes(&a.transpose(), q, 1.0 - UNIT_CIRCLE_MARGIN, PBH_TOL);
    if !unobservable.is_empty() {
        return Err(DareError::NotDetectable { modes: to_modes(unobservable) });
    }

    let ident = DMatrix::<f64>::identity(n, n);
    let r_inv_bt = r.clone().lu().solve(&b.transpose()).expect("R checked positive definite");
    let mut g = b * r_inv_bt;
    let mut h = q.clone();
    let mut ak = a.clone();
    let mut relative_change = f64::INFINITY;
    let mut iterations = 0;
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let Some(w) = (&ident + &g * &h).lu().try_inverse() else {
            break;
        };
        let w_a = &w * &ak;
        let h_next = &h + ak.transpose() * &h * &w_a;
        let g_next = &g + &ak * &w * &g * ak.transpose();
        ak = &ak * w_a;
        // Symmetrise: the exact iterates are symmetric and drift would otherwise grow.
        let h_next = (&h_next + h_next.transpose()) * 0.5;
        g = (&g_next + g_next.transpose()) * 0.5;
        let previous_change = relative_change;
        relative_change = (&h_next - &h).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        h = h_next;
        // Converged at roundoff level, or stagnating there (rounding keeps the change ~ε).
        let stagnant = relative_change < 1e-12 && relative_change >= previous_change;
        if !relative_change.is_finite() || relative_change <= 4.0 * f64::EPSILON || stagnant {
            break;
        }
    }
    let (mut residual, mut k) = self::residual(a, b, q, r, &h);
    // Newton (Hewer) refinement from the doubling result: the doubling's rounding grows with
    // n, one or two Newton steps bring the residual back to the roundoff of P itself.
    for _ in 0..2 {
        let Some(p_next) = newton_step(a, b, q, &h, &k) else { break };
        let (res_next, k_next) = self::residual(a, b, q, r, &p_next);
        if res_next.is_nan() || res_next >= residual {
            break;
        }
        (h, residual, k) = (p_next, res_next, k_next);
    }
    let rho = spectral_radius(&(a - b * &k));
    if !(residual <= MAX_RESIDUAL && rho < 1.0) {
        return Err(DareError::NoConvergence { iterations, relative_change, residual, spectral_radius: rho });
    }
    Ok(DareSolution { p: h, k, residual, closed_loop_spectral_radius: rho, iterations })
}
