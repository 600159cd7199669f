//! Stationary covariances of linear systems driven by white noise: the discrete Lyapunov
//! (Stein) equation X = A X Aᵀ + Q by Bartels–Stewart on the real Schur form, and the exact
//! sampling of continuous white noise (Van Loan's block exponential) that feeds it.
//!
//! Bartels & Stewart (1972), "Solution of the matrix equation AX + XB = C", CACM 15(9),
//! in the discrete form of Kitagawa (1977): with A = U T Uᵀ (T quasi-upper triangular,
//! U orthogonal), Y = Uᵀ X U solves Y − T Y Tᵀ = Uᵀ Q U, which is solved block column by
//! block column from the last, each block by a system of at most 4 unknowns. The cost is
//! O(N³) (the Schur form and the sweep), and no N²×N² Kronecker system is ever formed.

use nalgebra::{DMatrix, Schur};
use thiserror::Error;

use crate::balance::balance;
use crate::eigen::try_spectral_radius;
use crate::expm::{DiscretizeError, expm};
use crate::linalg::{mul, mul_nt};

/// Why a Lyapunov equation was not solved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LyapunovError {
    /// A (or the continuous system matrix) is not square.
    #[error("{matrix}: expected a square matrix, found {rows}×{cols}")]
    NotSquare {
        /// Which matrix (`a` or `q`).
        matrix: &'static str,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
    },
    /// Q does not have the size of A.
    #[error("q: expected a {expected}×{expected} matrix like a, found {rows}×{cols}")]
    Shape {
        /// Size of A.
        expected: usize,
        /// Rows of Q.
        rows: usize,
        /// Columns of Q.
        cols: usize,
    },
    /// A or Q holds NaN or infinity.
    #[error("{matrix}: entries must be finite")]
    NonFinite {
        /// Which matrix.
        matrix: &'static str,
    },
    /// The real Schur iteration did not converge within its cap.
    #[error("real Schur form of the {dim}×{dim} system matrix did not converge")]
    Schur {
        /// Size of A.
        dim: usize,
    },
    /// ρ(A) ≥ 1: the system has no stationary covariance.
    #[error("unstable: spectral radius {spectral_radius} ≥ 1, there is no stationary covariance")]
    Unstable {
        /// ρ(A).
        spectral_radius: f64,
    },
    /// The block exponential of the noise integral failed.
    #[error("noise integral: {0}")]
    Exponential(#[from] DiscretizeError),
}

/// A stationary covariance and the spectral radius of the system it belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Stationary {
    /// X (symmetric, positive semidefinite for Q ⪰ 0), in the units of the state squared.
    pub covariance: DMatrix<f64>,
    /// ρ(A) < 1 ([`try_spectral_radius`]).
    pub spectral_radius: f64,
}

fn check_square(matrix: &'static str, m: &DMatrix<f64>) -> Result<(), LyapunovError> {
    if !m.is_square() {
        return Err(LyapunovError::NotSquare { matrix, rows: m.nrows(), cols: m.ncols() });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(LyapunovError::NonFinite { matrix });
    }
    Ok(())
}

fn check_pair(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<(), LyapunovError> {
    check_square("a", a)?;
    if q.shape() != a.shape() {
        return Err(LyapunovError::Shape { expected: a.nrows(), rows: q.nrows(), cols: q.ncols() });
    }
    check_square("q", q)
}

/// Real Schur form A = U T Uᵀ with an iteration cap (nalgebra's `Schur::new` has none), and
/// a looser deflation threshold if the strict one does not converge.
fn schur(a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), LyapunovError> {
    let max_iterations = 1000 * a.nrows().max(1);
    [f64::EPSILON, 16.0 * f64::EPSILON, 256.0 * f64::EPSILON]
        .into_iter()
        .find_map(|eps| Schur::try_new(a.clone(), eps, max_iterations))
        .map(Schur::unpack)
        .ok_or(LyapunovError::Schur { dim: a.nrows() })
}

/// The diagonal blocks of a quasi-upper-triangular T as (start, size) with size 1 or 2.
fn diagonal_blocks(t: &DMatrix<f64>) -> Result<Vec<(usize, usize)>, LyapunovError> {
    let n = t.nrows();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        if i + 1 < n && t[(i + 1, i)] != 0.0 {
            // Two consecutive subdiagonal entries would not be a Schur form.
            if i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
                return Err(LyapunovError::Schur { dim: n });
            }
            blocks.push((i, 2));
            i += 2;
        } else {
            blocks.push((i, 1));
            i += 1;
        }
    }
    Ok(blocks)
}

/// Solves X = A X Aᵀ + Q for the stationary covariance X of x_{k+1} = A x_k + w_k with
/// E[w wᵀ] = Q (N×N). X is returned symmetrised.
///
/// A closed loop mixes states of very different units (a force in N beside a displacement
/// in m: entries 10¹⁰ apart), on which the Schur form loses its small eigenvalues' digits:
/// a POLC loop with ρ = 0.977 came out with ρ = 1.74 in N. So A is balanced first,
/// Â = D⁻¹AD (D diagonal of powers of 2, [`balance`], exact), the equation solved for
/// X̂ = D⁻¹XD⁻¹ with Q̂ = D⁻¹QD⁻¹, and X = DX̂D; ρ(A) is that of the crate's own eigenvalues
/// ([`try_spectral_radius`], the number every other path reports for the same matrix).
///
/// # Errors
/// [`LyapunovError`] if the shapes do not match, an entry is not finite, the Schur form does
/// not converge, or ρ(A) ≥ 1 ([`LyapunovError::Unstable`]: no stationary covariance).
pub fn discrete(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<Stationary, LyapunovError> {
    check_pair(a, q)?;
    let n = a.nrows();
    let spectral_radius = try_spectral_radius(a).map_err(|_| LyapunovError::Schur { dim: n })?;
    if spectral_radius >= 1.0 {
        return Err(LyapunovError::Unstable { spectral_radius });
    }
    let (a_hat, d) = balance(a);
    let q = DMatrix::from_fn(n, n, |i, j| q[(i, j)] / (d[i] * d[j]));
    let (u, t) = schur(&a_hat)?;
    let blocks = diagonal_blocks(&t)?;
    let c = u.transpose() * q * &u;
    let mut y = DMatrix::<f64>::zeros(n, n);
    for &(j0, q_size) in blocks.iter().rev() {
        let j1 = j0 + q_size;
        // (T Y Tᵀ)_{:,J} = T (Y_{:,J} T_JJᵀ + Σ_{l>J} Y_{:,l} T_{J,l}ᵀ); the sum is known.
        let known = y.columns(j1, n - j1) * t.view((j0, j1), (q_size, n - j1)).transpose();
        let rhs = c.columns(j0, q_size) + &t * known;
        let t_jj = t.view((j0, j0), (q_size, q_size)).into_owned();
        for &(i0, p_size) in blocks.iter().rev() {
            let i1 = i0 + p_size;
            // Y_IJ − T_II Y_IJ T_JJᵀ = rhs_I + (Σ_{k>I} T_Ik Y_kJ) T_JJᵀ.
            let below = t.view((i0, i1), (p_size, n - i1)) * y.view((i1, j0), (n - i1, q_size));
            let r = rhs.rows(i0, p_size) + below * t_jj.transpose();
            let t_ii = t.view((i0, i0), (p_size, p_size));
            // vec(T_II Y T_JJᵀ) = (T_JJ ⊗ T_II) vec(Y), column-major vec.
            let system = DMatrix::identity(p_size * q_size, p_size * q_size) - t_jj.kronecker(&t_ii);
            let rhs_vec = DMatrix::from_column_slice(p_size * q_size, 1, r.as_slice());
            // |λ_i λ_j| < 1 for ρ(A) < 1, so the block system is nonsingular.
            let block = system.lu().solve(&rhs_vec).ok_or(LyapunovError::Unstable { spectral_radius })?;
            y.view_mut((i0, j0), (p_size, q_size)).copy_from_slice(block.as_slice());
        }
    }
    let x_hat = &u * y * u.transpose();
    let x = DMatrix::from_fn(n, n, |i, j| x_hat[(i, j)] * d[i] * d[j]);
    Ok(Stationary { covariance: (&x + x.transpose()) * 0.5, spectral_radius })
}

/// Exact sampling of ẋ = A x + w(t) with white w of intensity W (E[w(t) w(s)ᵀ] = W δ(t − s)),
/// `qc` = W, over a step `dt` (s): returns (Φ, Q_d) with Φ = e^{AΔt} and
/// Q_d = ∫₀^Δt e^{Aτ} W e^{Aᵀτ} dτ, the covariance of the noise x_{k+1} − Φ x_k, from
/// Van Loan (1978), "Computing integrals involving the matrix exponential", IEEE TAC 23(3):
/// exp([[−A, W], [0, Aᵀ]] h) = [[·, F₁₂], [0, F₂₂]], Φ_h = F₂₂ᵀ, Q_h = Φ_h F₁₂, on a
/// step h = Δt / 2^s with ‖A‖₁ h ≤ 1, then s doublings Q_{2h} = Q_h + Φ_h Q_h Φ_hᵀ,
/// Φ_{2h} = Φ_h². The block's −A holds e^{+|Re λ| h}: on the whole step a stiff mode (a
/// ground filter with ω_g Δt = 100) made it e^{60}, and Q_d the difference of numbers
/// 10²⁶ apart (a response RMS 10⁴ too large, 10²⁶ at ω_g Δt = 300); on h it is at most e,
/// and the doublings add positive semidefinite terms, which lose nothing.
///
/// # Errors
/// [`LyapunovError`] for bad shapes or non-finite entries, or if the exponential fails.
pub fn sampled_noise(
    a: &DMatrix<f64>,
    qc: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), LyapunovError> {
    check_pair(a, qc)?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(DiscretizeError::BadTimeStep { dt }.into());
    }
    let n = a.nrows();
    // s ≤ 1100 for any finite ‖A‖₁Δt (< 2^1024 / 2^-1074).
    let scaled = a.column_iter().map(|c| c.lp_norm(1)).fold(0.0, f64::max) * dt;
    let doublings = if scaled > 1.0 { scaled.log2().ceil() as i32 } else { 0 };
    let h = dt / 2f64.powi(doublings);
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * -h));
    m.view_mut((0, n), (n, n)).copy_from(&(qc * h));
    m.view_mut((n, n), (n, n)).copy_from(&(a.transpose() * h));
    let f = expm(&m)?;
    let mut phi = f.view((n, n), (n, n)).transpose();
    let mut qd = &phi * f.view((0, n), (n, n));
    qd = (&qd + qd.transpose()) * 0.5;
    for _ in 0..doublings {
        qd = &qd + mul_nt(&mul(&phi, &qd), &phi);
        qd = (&qd + qd.transpose()) * 0.5;
        phi = mul(&phi, &phi);
    }
    if phi.iter().chain(qd.iter()).any(|x| !x.is_finite()) {
        return Err(DiscretizeError::Overflow { dt }.into());
    }
    Ok((phi, qd))
}

/// Stationary covariance P of ẋ = A x + w(t), white w of intensity W = `qc`: the solution of
/// A P + P Aᵀ + W = 0. It is computed as the stationary covariance of the exactly sampled
/// process ([`sampled_noise`] then [`discrete`]), which is the same P for any sampling step
/// (P = Φ P Φᵀ + Q_d holds exactly); the step h = 1/‖A‖₁ keeps the exponential well scaled.
///
/// # Errors
/// [`LyapunovError`] as [`discrete`]; [`LyapunovError::Unstable`] when A has an eigenvalue
/// with Re λ ≥ 0 (reported as ρ(e^{Ah}) ≥ 1).
pub fn continuous(a: &DMatrix<f64>, qc: &DMatrix<f64>) -> Result<Stationary, LyapunovError> {
    check_pair(a, qc)?;
    let norm1 = a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    if norm1 == 0.0 {
        return Err(LyapunovError::Unstable { spectral_radius: 1.0 });
    }
    let (phi, qd) = sampled_noise(a, qc, 1.0 / norm1)?;
    discrete(&phi, &qd)
}
