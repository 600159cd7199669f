//! The discrete algebraic Riccati equation of Eq. (10),
//! P = Aᵀ P (I + B R⁻¹ Bᵀ P)⁻¹ A + Q, i.e. AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0.

use nalgebra::DMatrix;
use num_complex::Complex64;
use thiserror::Error;

use crate::balance::balance_system;
use crate::eigen::{try_eigenvalues, try_spectral_radius, unreachable_among};
use crate::linalg::{
    ConvergenceError, mul, mul_nt, mul_tn, relative_asymmetry, solve, try_symmetric_eigen, try_symmetric_eigenvalues,
};

/// Rank threshold of the Hautus tests, relative to ‖[A, B]‖_F.
const PBH_TOL: f64 = 1e-10;
/// Modes with |λ| ≥ 1 − this count as not asymptotically stable.
const UNIT_CIRCLE_MARGIN: f64 = 1e-10;
/// Largest relative residual accepted as a solution.
const MAX_RESIDUAL: f64 = 1e-8;
/// Doubling steps before giving up. Step k covers a horizon of 2^k steps, and the iterate
/// is within ε once ρ(A − BK)^(2^k) < ε, i.e. k ≈ log₂(36 / (1 − ρ)) ≤ 60 for any
/// ρ ≤ 1 − ε: 100 steps only run out on a problem without a stabilizing solution.
const MAX_DOUBLING_STEPS: usize = 100;
/// Newton steps of the refinement (each must lower the residual, or the refinement stops).
const MAX_NEWTON_STEPS: usize = 2;
/// Relative residual (4ε) below which the Newton refinement has nothing left to do.
const REFINED: f64 = 4.0 * f64::EPSILON;
/// Doubling steps of one Stein solve (the same horizon argument as [`MAX_DOUBLING_STEPS`]).
const MAX_STEIN_STEPS: usize = 64;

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
    /// An iteration inside the solver (the eigenvalues or singular values of the Hautus
    /// tests and weight checks, the doubling) stopped before it converged.
    #[error("Riccati equation (Eq. 10)")]
    Convergence(#[from] ConvergenceError),
    /// The iterations settled, but not on the stabilizing solution.
    #[error("Riccati equation (Eq. 10): {}", not_stabilizing(*.iterations, *.residual, *.spectral_radius))]
    NotStabilizing {
        /// Doubling steps done.
        iterations: usize,
        /// Relative residual of the last iterate (after refinement).
        residual: f64,
        /// ρ(A − BK) of the last iterate.
        spectral_radius: f64,
    },
}

impl DareError {
    /// What went wrong, in words that fit any DARE: the message without the OLC's equation
    /// (Eq. 10) that [`DareError::Convergence`] and [`DareError::NotStabilizing`] name, and
    /// with the iteration that stopped, for a caller that solves another DARE (the Kalman
    /// filter's) and names it itself.
    pub fn failure(&self) -> String {
        match self {
            Self::Convergence(e) => e.to_string(),
            Self::NotStabilizing { iterations, residual, spectral_radius } => {
                not_stabilizing(*iterations, *residual, *spectral_radius)
            }
            other => other.to_string(),
        }
    }
}

/// The message of [`DareError::NotStabilizing`] after the equation's name.
fn not_stabilizing(iterations: usize, residual: f64, spectral_radius: f64) -> String {
    format!(
        "the doubling settled after {iterations} steps on a matrix that is not the stabilizing solution \
         (relative residual {residual:.3e}, at most 1e-8 accepted; closed-loop spectral radius {spectral_radius:.9})"
    )
}

/// The stabilizing solution of the DARE with its quality measures.
#[derive(Debug, Clone, PartialEq)]
pub struct DareSolution {
    /// P (symmetric positive semidefinite).
    pub p: DMatrix<f64>,
    /// Feedback gain K = (R + BᵀPB)⁻¹BᵀPA (Eq. 12).
    pub k: DMatrix<f64>,
    /// ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖_F / ‖P‖_F of the balanced equation that
    /// [`dare`] solves (the same whatever the units; [`residual`] gives it in the caller's).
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
    let (res, k) = residual_matrix(a, b, q, r, p);
    (res.norm() / p.norm().max(f64::MIN_POSITIVE), k)
}

/// 𝓡(P) = AᵀPA − P − AᵀPB K + Q with K = (R + BᵀPB)⁻¹BᵀPA (NaN if R + BᵀPB is singular).
fn residual_matrix(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let pa = mul(p, a);
    let pb = mul(p, b);
    let k = solve(&(r + mul_tn(b, &pb)), &mul_tn(b, &pa))
        .unwrap_or_else(|| DMatrix::from_element(b.ncols(), a.ncols(), f64::NAN));
    let res = mul_tn(a, &pa) - p - mul(&mul_tn(a, &pb), &k) + q;
    (res, k)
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

fn min_symmetric_eigenvalue(m: &DMatrix<f64>) -> Result<f64, ConvergenceError> {
    Ok(try_symmetric_eigenvalues(m)?.min())
}

/// Checks that A is n×n, B n×m, Q n×n and R m×m with n, m ≥ 1, all finite.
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
/// (X = Σ_j (F^j)ᵀ W F^j, summed 2^k terms at a time), at most [`MAX_STEIN_STEPS`] steps.
///
/// # Errors
/// [`ConvergenceError`] with the last relative increment, when the cap is reached or the
/// sum stops being finite.
pub(crate) fn stein(f: &DMatrix<f64>, w: &DMatrix<f64>) -> Result<DMatrix<f64>, ConvergenceError> {
    let mut x = w.clone();
    let mut fk = f.clone();
    let mut relative_increment = f64::INFINITY;
    for step in 1..=MAX_STEIN_STEPS {
        let increment = mul(&mul_tn(&fk, &x), &fk);
        x += &increment;
        fk = mul(&fk, &fk);
        relative_increment = increment.norm() / x.norm().max(f64::MIN_POSITIVE);
        if !relative_increment.is_finite() {
            return Err(ConvergenceError {
                what: "Stein equation of the Newton step",
                iterations: step,
                residual: relative_increment,
            });
        }
        if relative_increment <= f64::EPSILON || fk.amax() == 0.0 {
            return Ok((&x + x.transpose()) * 0.5);
        }
    }
    Err(ConvergenceError {
        what: "Stein equation of the Newton step",
        iterations: MAX_STEIN_STEPS,
        residual: relative_increment,
    })
}

/// One Newton step for Eq. (10) at P with its gain K and residual matrix 𝓡(P):
/// P + ΔP where ΔP = A_clᵀ ΔP A_cl + 𝓡(P), A_cl = A − BK; `None` where the Stein solve
/// does not converge (as it cannot when ρ(A_cl) ≥ 1: its sum then grows or stalls), and the
/// refinement keeps P.
fn newton_step(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    p: &DMatrix<f64>,
    k: &DMatrix<f64>,
    res: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let a_cl = a - mul(b, k);
    stein(&a_cl, &((res + res.transpose()) * 0.5)).ok().map(|dp| p + dp)
}

/// Checks that Q is symmetric positive semidefinite and R symmetric positive definite
/// (relative tolerance 1e-9), as Eq. (8) requires. R is judged by its Cholesky
/// factorisation, which a diagonal scaling of R (a change of force units, R' = S R S)
/// leaves as it is, not by its smallest eigenvalue against its largest: R = diag(1e7,
/// 1e-17) is as positive definite as the identity. The error still reports the smallest
/// eigenvalue.
///
/// # Errors
/// [`DareError::StateWeightNotPsd`] or [`DareError::ControlWeightNotPd`], or
/// [`DareError::Convergence`] if their eigenvalues do not converge.
pub fn check_weights(q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<(), DareError> {
    let q_min = min_symmetric_eigenvalue(q)?;
    if relative_asymmetry(q) > 1e-9 || q_min < -1e-9 * q.amax() {
        return Err(DareError::StateWeightNotPsd { min_eigenvalue: q_min });
    }
    let r_sym = (r + r.transpose()) * 0.5;
    if relative_asymmetry(r) > 1e-9 || r_sym.cholesky().is_none() {
        return Err(DareError::ControlWeightNotPd { min_eigenvalue: min_symmetric_eigenvalue(r)? });
    }
    Ok(())
}

/// Eigenvalues of Q scaled to a unit diagonal below this fraction of the largest count as
/// zero: the rank of the state weight.
const WEIGHT_RANK_TOL: f64 = 1e-10;

/// Rows C whose row space is the range of the PSD weight Q, for the detectability test
/// (rank [A − λI; C] = rank [A − λI; Q], and C is as well scaled as Q is ill scaled).
/// Q is first scaled to a unit diagonal, Q̃ = SQS with S = diag(q_ii^{−1/2}) (an unweighted
/// state, q_ii = 0, has a zero row and column in a PSD Q), which a change of the states'
/// units or the weights' scale leaves as it is; its eigenvectors v with eigenvalue above
/// [`WEIGHT_RANK_TOL`] of the largest give the rows of C = VᵀS (in x). Squaring a weight's
/// conditioning into a PBH rank test (Q = diag(K, M) of a storey 10⁸ stiffer than the next
/// looked singular at 1e-10) is what this avoids.
///
/// # Errors
/// [`ConvergenceError`] from the symmetric eigen-decomposition.
fn weight_rows(q: &DMatrix<f64>) -> Result<DMatrix<f64>, ConvergenceError> {
    let n = q.nrows();
    let s: Vec<f64> = (0..n).map(|i| if q[(i, i)] > 0.0 { 1.0 / q[(i, i)].sqrt() } else { 0.0 }).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| q[(i, j)] * s[i] * s[j]);
    let (lambda, v) = try_symmetric_eigen(&((&scaled + scaled.transpose()) * 0.5))?;
    let largest = lambda.iter().copied().fold(0.0, f64::max);
    let kept: Vec<usize> = (0..n).filter(|&k| lambda[k] > WEIGHT_RANK_TOL * largest).collect();
    Ok(DMatrix::from_fn(kept.len(), n, |r, j| v[(j, kept[r])] * s[j]))
}

/// How the doubling loop ended.
enum Doubling {
    /// The change fell to roundoff, or stagnated there.
    Settled,
    /// I + G_kH_k was singular, the iterate stopped being finite, or the cap was reached.
    Stopped,
}

/// Solves the DARE of Eq. (10) for its stabilizing solution.
///
/// **Domain**: R symmetric positive definite, Q symmetric positive semidefinite (both to a
/// relative 1e-9), (A, B) stabilizable and (Q, A) detectable; the inputs are checked
/// against each in turn and refused with the error that names the failed condition.
/// Stabilizability and detectability are checked with Hautus tests on every mode with
/// |λ| ≥ 1 − 1e-10 (such a mode out of reach of B, or invisible to Q, is named in the
/// error). The Hautus tests run on the system balanced by diagonal scalings of the states
/// and of the inputs (or of Q's rows) ([`unreachable_among`]), so a change of units of
/// states, inputs or weights changes no decision; the equation is solved balanced as well
/// (below) and its P, K returned in the caller's units. Then runs the structured doubling algorithm (Chu, Fan, Lin 2005; Anderson
/// 1978): with G₀ = BR⁻¹Bᵀ, H₀ = Q, A₀ = A and W = I + G_kH_k,
/// A_{k+1} = A_k W⁻¹ A_k, G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ, H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k,
/// where H_k → P quadratically (W⁻¹A_k and W⁻¹G_k from one LU of W, at most
/// `MAX_DOUBLING_STEPS` steps); up to two Newton steps (each a Stein equation solved by
/// doubling, each kept only if it lowers the residual) then remove the doubling's
/// rounding, unless the relative residual is already below 4ε. The result is accepted only
/// if its relative residual is below 1e-8 and ρ(A − BK) < 1. Every iteration is capped, so
/// the call always returns.
///
/// # Errors
/// [`DareError`] for wrong shapes, non-finite input, Q not PSD, R not PD, a mode that
/// cannot be stabilized or detected, an iteration that stopped before converging
/// ([`DareError::Convergence`], carrying the iteration and its last residual), or one that
/// settled on a non-stabilizing matrix ([`DareError::NotStabilizing`]).
pub fn dare(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DareSolution, DareError> {
    check_shapes(a, b, q, r)?;
    check_weights(q, r)?;
    let n = a.nrows();
    let to_modes = |v: Vec<Complex64>| v.into_iter().map(Eigenvalue).collect::<Vec<_>>();
    let candidates: Vec<Complex64> =
        try_eigenvalues(a)?.into_iter().filter(|l| l.norm() >= 1.0 - UNIT_CIRCLE_MARGIN).collect();
    let unreachable = unreachable_among(a, b, &candidates, PBH_TOL)?;
    if !unreachable.is_empty() {
        return Err(DareError::NotStabilizable { modes: to_modes(unreachable) });
    }
    let seen = weight_rows(q)?;
    let unobservable = if seen.nrows() == n {
        Vec::new()
    } else {
        unreachable_among(&a.transpose(), &seen.transpose(), &candidates, PBH_TOL)?
    };
    if !unobservable.is_empty() {
        return Err(DareError::NotDetectable { modes: to_modes(unobservable) });
    }
    // Solved on the equation balanced by diagonal scalings of the states and inputs (powers
    // of 2, exact): x̂ = D⁻¹x, û = E⁻¹u, Â = D⁻¹AD, B̂ = D⁻¹BE, Q̂ = DQD, R̂ = ERE, and back
    // by P = D⁻¹P̂D⁻¹, K = EK̂D⁻¹. The doubling's rounding is then that of the same equation
    // whatever the units (a floor in mm next to one in km moved MPOLC's forces by 2e-9).
    let balanced = balance_system(a, b, q);
    let (d, e) = (&balanced.states, &balanced.inputs);
    let q_hat = DMatrix::from_fn(n, n, |i, j| q[(i, j)] * d[i] * d[j]);
    let r_hat = DMatrix::from_fn(r.nrows(), r.ncols(), |i, j| r[(i, j)] * e[i] * e[j]);
    let mut solution = solve_checked(&balanced.a, &balanced.b, &q_hat, &r_hat)?;
    solution.p = DMatrix::from_fn(n, n, |i, j| solution.p[(i, j)] / (d[i] * d[j]));
    solution.k = DMatrix::from_fn(solution.k.nrows(), n, |i, j| solution.k[(i, j)] * e[i] / d[j]);
    Ok(solution)
}

/// The structured doubling and Newton refinement of [`dare`] on its checked equation.
fn solve_checked(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DareSolution, DareError> {
    let n = a.nrows();
    let ident = DMatrix::<f64>::identity(n, n);
    let r_inv_bt = solve(r, &b.transpose())
        .ok_or(DareError::ControlWeightNotPd { min_eigenvalue: min_symmetric_eigenvalue(r)? })?;
    let mut g = mul(b, &r_inv_bt);
    let mut h = q.clone();
    let mut ak = a.clone();
    let mut relative_change = f64::INFINITY;
    let mut iterations = 0;
    let mut ending = Doubling::Stopped;
    let mut rhs = DMatrix::zeros(n, 2 * n);
    while iterations < MAX_DOUBLING_STEPS {
        iterations += 1;
        rhs.columns_mut(0, n).copy_from(&ak);
        rhs.columns_mut(n, n).copy_from(&g);
        let Some(x) = solve(&(&ident + mul(&g, &h)), &rhs) else { break };
        let (w_a, w_g) = (x.columns(0, n).into_owned(), x.columns(n, n).into_owned());
        let h_next = &h + mul(&mul_tn(&ak, &h), &w_a);
        let g_next = &g + mul_nt(&mul(&ak, &w_g), &ak);
        ak = mul(&ak, &w_a);
        // Symmetrise: the exact iterates are symmetric and drift would otherwise grow.
        let h_next = (&h_next + h_next.transpose()) * 0.5;
        g = (&g_next + g_next.transpose()) * 0.5;
        let previous_change = relative_change;
        relative_change = (&h_next - &h).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        h = h_next;
        if !relative_change.is_finite() {
            break;
        }
        // Converged at roundoff level, or stagnating there (rounding keeps the change ~ε).
        let stagnant = relative_change < 1e-12 && relative_change >= previous_change;
        if relative_change <= 4.0 * f64::EPSILON || stagnant || ak.amax() == 0.0 {
            ending = Doubling::Settled;
            break;
        }
    }
    let (mut res, mut k) = residual_matrix(a, b, q, r, &h);
    let mut residual = res.norm() / h.norm().max(f64::MIN_POSITIVE);
    // Newton (Hewer) refinement from the doubling result: the doubling's rounding grows with
    // n, one or two Newton steps bring the residual back to the roundoff of P itself. A
    // residual already at that roundoff ([`REFINED`]) is left alone: at 200 states a step
    // took about 50 ms to go from 6.2e-16 to 3.1e-16.
    if residual.is_finite() {
        for _ in 0..MAX_NEWTON_STEPS {
            if residual <= REFINED {
                break;
            }
            let Some(p_next) = newton_step(a, b, &h, &k, &res) else { break };
            let (res_next, k_next) = residual_matrix(a, b, q, r, &p_next);
            let residual_next = res_next.norm() / p_next.norm().max(f64::MIN_POSITIVE);
            // Kept only if strictly lower (a NaN residual is not).
            if residual_next.partial_cmp(&residual) != Some(std::cmp::Ordering::Less) {
                break;
            }
            (h, res, residual, k) = (p_next, res_next, residual_next, k_next);
        }
    }
    let rho = if residual.is_finite() { try_spectral_radius(&(a - mul(b, &k)))? } else { f64::NAN };
    if residual <= MAX_RESIDUAL && rho < 1.0 {
        return Ok(DareSolution { p: h, k, residual, closed_loop_spectral_radius: rho, iterations });
    }
    Err(match ending {
        Doubling::Settled => DareError::NotStabilizing { iterations, residual, spectral_radius: rho },
        Doubling::Stopped => DareError::Convergence(ConvergenceError {
            what: "structured doubling of the Riccati equation",
            iterations,
            residual: relative_change,
        }),
    })
}
