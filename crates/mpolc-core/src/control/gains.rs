//! Feedback gains: OLC K_ss (Eq. 10–12) and MOLC K₁, K₂, G₁, G₂ (Eq. 18–31).

use nalgebra::DMatrix;
use thiserror::Error;

use crate::numerics::linalg::{ConvergenceError, block2, mul, mul_tn, solve};
use crate::numerics::riccati::{DareError, DareSolution, check_shapes, dare};

/// Why a gain could not be computed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GainError {
    /// The OLC Riccati equation (Eq. 10) failed.
    #[error("OLC gain (Eq. 10-12)")]
    Olc(#[source] DareError),
    /// The Riccati equation of the (z, u) system behind MOLC failed.
    #[error("MOLC gains (Eq. 18-28): Riccati equation of the (z, u) system driven by Δu")]
    Molc(#[source] DareError),
    /// The disturbance equation (I − A_clᵀ) S = A_clᵀ P D is singular.
    #[error("MOLC gains: the closed loop has an eigenvalue at 1, the disturbance gain is undefined")]
    SingularDisturbanceEquation,
    /// The literal Riccati recursion of Eq. (25)–(26) did not settle (its residual is the
    /// last relative change of the gain).
    #[error("Riccati recursion (Eq. 25-26)")]
    Recursion(#[source] ConvergenceError),
}

/// Iterations of the Eq. (25)–(26) recursion without a new smallest relative change after
/// which it counts as stalled. It converges linearly, like ρ(closed loop)^k, so a new
/// smallest change comes at least every oscillation period of the slowest closed-loop mode
/// (a few hundred steps for a structure sampled at 100 Hz); a recursion that drifts instead
/// (see `molc_gains_by_recursion`) never makes one.
const RECURSION_STALL_WINDOW: usize = 10_000;

/// OLC gain of Eq. (12) with its Riccati solution.
#[derive(Debug, Clone, PartialEq)]
pub struct OlcGains {
    /// K_ss = (R + BᵀPB)⁻¹BᵀPA (n_c×2n).
    pub kss: DMatrix<f64>,
    /// Solution of Eq. (10).
    pub dare: DareSolution,
}

/// MOLC gains of Eq. (28) and (31).
#[derive(Debug, Clone, PartialEq)]
pub struct MolcGains {
    /// K₁: gain of Δu_k on z_k (n_c×2n).
    pub k1: DMatrix<f64>,
    /// K₂: gain of Δu_k on y_k = B u_k + E d_k (n_c×2n).
    pub k2: DMatrix<f64>,
    /// G₁ = K₁ − K₂A, the gain on z_{k−1} in Eq. (31).
    pub g1: DMatrix<f64>,
    /// G₂ = K₂, the gain on z_k in Eq. (31).
    pub g2: DMatrix<f64>,
    /// Riccati solution of the (z, u) system, of size (2n+n_c)².
    pub dare: DareSolution,
}

/// OLC gain K_ss of Eq. (11)–(12) from the discrete A, B and the weights Q (2n×2n), R (n_c×n_c).
///
/// # Errors
/// [`GainError::Olc`] when Eq. (10) has no stabilizing solution.
pub fn olc_gains(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<OlcGains, GainError> {
    let dare = dare(a, b, q, r).map_err(GainError::Olc)?;
    Ok(OlcGains { kss: dare.k.clone(), dare })
}

/// Steady-state gains of the augmented problem of Eq. (18)–(27), computed exactly.
///
/// The augmented pair (Ã, B̃) of Eq. (20) has 2n − n_c uncontrollable modes at λ = 1 (y can
/// only move along range B), so its DARE has no stabilizing solution. Write instead
/// y_k = B u_k + w with a constant w (Eq. 16 says y changes only through BΔu). Then
/// ξ = (z, u) obeys ξ_{k+1} = A_ξ ξ_k + B_ξ Δu_k + D w with A_ξ = [[A, B], [0, I]],
/// B_ξ = [0; I], D = [I; 0], and the cost of Eq. (22) weighs z with Q. The optimal
/// Δu_k = −K_ξ ξ_k − K_w w, where K_ξ comes from the (stabilizable) DARE of (A_ξ, B_ξ)
/// and, with A_cl = A_ξ − B_ξK_ξ, the cross term S of the value function solves
/// (I − A_clᵀ) S = A_clᵀ P D, so K_w = (R + B_ξᵀPB_ξ)⁻¹B_ξᵀ(PD + S). Since only y = Bu + w
/// matters, K₁ = K_ξ[:, z], K₂ = K_w (and K_ξ[:, u] = K₂B, checked in the tests).
///
/// # Errors
/// [`GainError::Molc`] when the (z, u) DARE fails, and
/// [`GainError::SingularDisturbanceEquation`] if A_cl has an eigenvalue at 1 (excluded for
/// a stabilizing K; kept for rounding).
pub fn molc_gains(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<MolcGains, GainError> {
    // The blocks below need consistent shapes; refuse others with the DARE's messages.
    check_shapes(a, b, q, r).map_err(GainError::Molc)?;
    let (n, m) = b.shape();
    let zeros_mn = DMatrix::zeros(m, n);
    let a_xi = block2(a, b, &zeros_mn, &DMatrix::identity(m, m));
    let mut b_xi = DMatrix::zeros(n + m, m);
    b_xi.rows_mut(n, m).fill_with_identity();
    let mut q_xi = DMatrix::zeros(n + m, n + m);
    q_xi.view_mut((0, 0), (n, n)).copy_from(q);
    let dare = dare(&a_xi, &b_xi, &q_xi, r).map_err(GainError::Molc)?;
    let p = &dare.p;
    // A direct solve (LU, faer at large sizes): bounded, and singular exactly when A_cl has
    // an eigenvalue at 1, which a stabilizing K excludes.
    let a_cl = &a_xi - mul(&b_xi, &dare.k);
    let p_d = p.columns(0, n).into_owned();
    let s = solve(&(DMatrix::identity(n + m, n + m) - a_cl.transpose()), &mul_tn(&a_cl, &p_d))
        .ok_or(GainError::SingularDisturbanceEquation)?;
    // B_ξ = [0; I] selects the last m rows: B_ξᵀX = X[n.., ..], B_ξᵀPB_ξ = P[n.., n..].
    let p_d_s = p_d + s;
    let k2 = solve(&(r + p.view((n, n), (m, m))), &p_d_s.rows(n, m).into_owned())
        .ok_or(GainError::SingularDisturbanceEquation)?;
    let k1 = dare.k.columns(0, n).into_owned();
    Ok(MolcGains { g1: &k1 - mul(&k2, a), g2: k2.clone(), k1, k2, dare })
}

/// K₁, K₂ by iterating the paper's Riccati recursion of Eq. (25)–(26) on the augmented
/// system of Eq. (20) from P = Q̃ until the gain K̃ changes by less than `tol` (relative).
/// Slow and only linearly convergent; it exists to cross-check [`molc_gains`].
///
/// Stops after `max_iterations`, or earlier when the relative change has not reached a new
/// minimum for `RECURSION_STALL_WINDOW` iterations or the gain stops being finite: on some systems
/// the literal recursion gets to ~1e-12 and then drifts, its P growing along the 2n − n_c
/// uncontrollable λ = 1 modes of Eq. (20).
///
/// # Errors
/// [`GainError::Molc`] for inconsistent shapes, [`GainError::Recursion`] with the
/// iterations done and the last relative change.
pub fn molc_gains_by_recursion(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    tol: f64,
    max_iterations: usize,
) -> Result<(DMatrix<f64>, DMatrix<f64>), GainError> {
    check_shapes(a, b, q, r).map_err(GainError::Molc)?;
    let n = a.nrows();
    let ident = DMatrix::identity(n, n);
    let a_t = block2(a, &ident, &DMatrix::zeros(n, n), &ident);
    let mut b_t = DMatrix::zeros(2 * n, b.ncols());
    b_t.rows_mut(n, n).copy_from(b);
    let mut q_t = DMatrix::zeros(2 * n, 2 * n);
    q_t.view_mut((0, 0), (n, n)).copy_from(q);
    let mut p = q_t.clone();
    let mut k = DMatrix::zeros(b.ncols(), 2 * n);
    let mut relative_change = f64::INFINITY;
    let (mut best, mut best_at) = (f64::INFINITY, 0);
    let stop = |iterations, residual| {
        GainError::Recursion(ConvergenceError { what: "Riccati recursion (Eq. 25-26)", iterations, residual })
    };
    for iteration in 1..=max_iterations {
        let pa = mul(&p, &a_t);
        let pb = mul(&p, &b_t);
        let k_next = solve(&(r + mul_tn(&b_t, &pb)), &mul_tn(&b_t, &pa)).ok_or(stop(iteration, relative_change))?;
        p = mul_tn(&a_t, &pa) - mul(&mul_tn(&a_t, &pb), &k_next) + &q_t;
        p = (&p + p.transpose()) * 0.5;
        let k_norm = k_next.norm();
        if !k_norm.is_finite() {
            return Err(stop(iteration, f64::INFINITY));
        }
        // The first gains are 0 (P = Q̃ does not reach B̃): no measure of change yet.
        relative_change = if k_norm > 0.0 { (&k_next - &k).norm() / k_norm } else { f64::INFINITY };
        k = k_next;
        if relative_change < tol {
            return Ok((k.columns(0, n).into_owned(), k.columns(n, n).into_owned()));
        }
        if relative_change < best {
            (best, best_at) = (relative_change, iteration);
        }
        if iteration - best_at >= RECURSION_STALL_WINDOW {
            return Err(stop(iteration, relative_change));
        }
    }
    Err(stop(max_iterations, relative_change))
}
