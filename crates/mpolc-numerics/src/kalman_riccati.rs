//! The Kalman filter's Riccati equation when the process noise enters along one direction
//! e (the ground acceleration, issue 27):
//!
//! P = A (P − P Cᵀ (C P Cᵀ + R)⁻¹ C P) Aᵀ + q e eᵀ,
//!
//! the a priori error covariance P of the filter (Anderson & Moore, *Optimal Filtering*,
//! §3.3 and §4.4). For sensors much quieter than the ground motion, q (in units of the
//! sensor noise) is huge: at a noise ratio of 10⁹, P's entries along e are 10¹⁸ times the
//! others, and a solver that holds P as one matrix loses those others to rounding (the
//! crate's doubling settled there on a matrix whose filter had ρ = 1.009; SciPy's
//! `solve_discrete_are` returns a gain 17 % off, and refuses 10¹²). Here P is held as
//! S + q e eᵀ and only S is stored. With N = C S Cᵀ + R and g = C e, the innovation
//! covariance is Σ = N + q g gᵀ; it is inverted in coordinates where g is the first axis
//! (a Householder reflection H with H g = α e₁): there only Σ's (1,1) entry holds q, and
//! with N's blocks a, b, D in those coordinates, c = D⁻¹ b, t = a − bᵀ c ≥ 0 (N's Schur
//! complement) and s = t + q α²,
//!
//! - H Σ⁻¹ H = [[1/s, −cᵀ/s], [−c/s, D⁻¹ + c cᵀ/s]] (block inversion),
//! - q Σ⁻¹ g = (q α / s) H [1; −c], bounded as q → ∞,
//! - the gain M = P Cᵀ Σ⁻¹ = S Cᵀ Σ⁻¹ + e (q Σ⁻¹ g)ᵀ,
//! - the filtered covariance, in Joseph's form, Y = (I − MC) S (I − MC)ᵀ +
//!   (q/s)(1/s) w wᵀ + M R Mᵀ with w = s (I − MC) e = t e − α S Cᵀ H [1; −c],
//!
//! in which q appears only through q/s and 1/s. R may be singular (noiseless sensors):
//! only D, N on the directions orthogonal to g, must be invertible, which it is exactly
//! when Σ is. The equation is then S = A Y(S) Aᵀ, solved by Newton's method: the
//! derivative of Y at the optimal gain is Δ ↦ (I − MC) Δ (I − MC)ᵀ, so each step solves the
//! Stein equation Δ = F Δ Fᵀ + (A Y(S) Aᵀ − S) with F = A (I − MC), the filter's error
//! dynamics (Hewer 1971, in the dual form).
//!
//! The residual is measured against the size of the terms that make up A Y Aᵀ
//! (‖A‖²(‖I − MC‖²‖S‖ + ‖M‖²‖R‖ + (q/s²)‖w‖²), Frobenius norms), not against ‖A Y Aᵀ‖
//! itself: with a noiseless sensor the filter may know the whole state but the last ground
//! acceleration (S = 0, P = q e eᵀ), and ‖A Y Aᵀ‖ is then rounding.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::eigen::try_spectral_radius;
use crate::linalg::{ConvergenceError, mul, mul_nt};
use crate::riccati::stein;

/// Steps of the Riccati recursion from S = 0 before its filter must be stable, at most,
/// when no starting point is given (the recursion is looked at every 16 steps).
const MAX_RECURSION_STEPS: usize = 4096;
/// Newton steps, at most (each must lower the residual, or the iteration stops).
const MAX_NEWTON_STEPS: usize = 60;
/// Newton step, relative to S, at which the method has nothing left to do (4ε).
const SOLVED: f64 = 4.0 * f64::EPSILON;
/// A sensor combination whose variance, on the directions the ground acceleration does
/// not reach, is at most this share of its sensors' is known exactly by other noiseless
/// sensors: C P Cᵀ + R is then singular.
const REDUNDANT: f64 = 1e-12;
/// Largest relative residual accepted as a solution (as [`crate::riccati::dare`]).
const MAX_RESIDUAL: f64 = 1e-8;

/// Why the filter's Riccati equation was not solved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KalmanRiccatiError {
    /// C P Cᵀ + R was singular: noiseless sensors read a combination of the state that the
    /// filter already knows exactly.
    #[error(
        "the innovation covariance C P Cᵀ + R is singular after {iterations} steps: noiseless sensors read \
         a combination of the state the filter already knows exactly (give one of them a small noise RMS)"
    )]
    Singular {
        /// Steps of the recursion done.
        iterations: usize,
    },
    /// No stable filter was reached, or the residual stayed too large.
    #[error(
        "no stabilizing solution after {iterations} steps of the recursion and Newton's method (relative residual \
         {residual:.3e}, at most 1e-8 accepted; error dynamics' spectral radius {spectral_radius:.9})"
    )]
    NotStabilizing {
        /// Steps of the recursion done.
        iterations: usize,
        /// Relative residual of the last iterate.
        residual: f64,
        /// ρ(A (I − M C)) of the last iterate.
        spectral_radius: f64,
    },
    /// An eigenvalue computation did not converge.
    #[error(transparent)]
    Convergence(#[from] ConvergenceError),
}

/// The filter of the stabilizing solution, every part computed from S.
#[derive(Debug, Clone)]
pub struct RankOneFilter {
    /// S = P − q e eᵀ (n × n).
    pub s: DMatrix<f64>,
    /// M = P Cᵀ Σ⁻¹ (n × p).
    pub gain: DMatrix<f64>,
    /// Σ⁻¹ = (C P Cᵀ + R)⁻¹ (p × p).
    pub innovation_inverse: DMatrix<f64>,
    /// Y = P − M Σ Mᵀ, the covariance of the filtered error (n × n).
    pub filtered: DMatrix<f64>,
    /// ρ(A (I − M C)).
    pub spectral_radius: f64,
    /// Relative residual ‖A Y Aᵀ − S‖ / ‖A Y Aᵀ‖.
    pub residual: f64,
}

/// Everything the equation needs at one S.
struct Parts {
    gain: DMatrix<f64>,
    innovation_inverse: DMatrix<f64>,
    filtered: DMatrix<f64>,
    /// A Y Aᵀ, the next S of the recursion.
    next: DMatrix<f64>,
    /// F = A (I − M C).
    error_dynamics: DMatrix<f64>,
    /// The size of the terms that make up `next` (module docs), the residual's scale.
    scale: f64,
}

fn symmetric(m: DMatrix<f64>) -> DMatrix<f64> {
    (&m + m.transpose()) * 0.5
}

/// The reflection H = I − 2 v vᵀ with H g = α e₁ (|α| = ‖g‖; H = I and α = 0 for g = 0).
fn reflection(g: &DVector<f64>) -> (DMatrix<f64>, f64) {
    let p = g.len();
    let norm = g.norm();
    if norm == 0.0 {
        return (DMatrix::identity(p, p), 0.0);
    }
    // α of the opposite sign to g₀, so that forming v = g − α e₁ does not cancel.
    let alpha = -norm.copysign(g[0]);
    let mut v = g.clone();
    v[0] -= alpha;
    let v = &v / v.norm();
    (DMatrix::identity(p, p) - &v * v.transpose() * 2.0, alpha)
}

/// D⁻¹ of a symmetric positive definite D, by Cholesky on D scaled to unit diagonal;
/// `None` when a pivot of the scaled D is at most [`REDUNDANT`] (the decision is the same
/// in any units of the sensors).
fn positive_definite_inverse(d: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let diagonal = d.diagonal();
    if diagonal.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
        return None;
    }
    let w = diagonal.map(|v| 1.0 / v.sqrt());
    let scaled = DMatrix::from_fn(d.nrows(), d.ncols(), |i, j| d[(i, j)] * w[i] * w[j]);
    let cholesky = scaled.cholesky()?;
    if cholesky.l_dirty().diagonal().iter().any(|&l| l * l <= REDUNDANT) {
        return None;
    }
    let inverse = cholesky.inverse();
    Some(symmetric(DMatrix::from_fn(d.nrows(), d.ncols(), |i, j| inverse[(i, j)] * w[i] * w[j])))
}

/// The parts at S (module docs); `None` if Σ = C S Cᵀ + R + q g gᵀ is singular.
fn parts(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    e: &DMatrix<f64>,
    q: f64,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Option<Parts> {
    let (n, p) = (a.nrows(), c.nrows());
    let sct = mul_nt(s, c);
    let (h, alpha) = reflection(&(c * e).column(0).into_owned());
    let rotated = symmetric(mul(&h, &mul(&symmetric(mul(c, &sct) + r), &h)));
    let (b, d) = (rotated.view((1, 0), (p - 1, 1)), rotated.view((1, 1), (p - 1, p - 1)));
    let d_inv = positive_definite_inverse(&d.into_owned())?;
    let cb = &d_inv * b;
    // N's Schur complement is a variance: rounding may not make it negative.
    let t = (rotated[(0, 0)] - (b.transpose() * &cb)[(0, 0)]).max(0.0);
    let sum = t + q * alpha * alpha;
    if sum.is_nan() || sum <= 0.0 {
        return None;
    }
    let mut inverse = DMatrix::zeros(p, p);
    inverse[(0, 0)] = 1.0 / sum;
    for i in 1..p {
        inverse[(i, 0)] = -cb[i - 1] / sum;
        inverse[(0, i)] = -cb[i - 1] / sum;
        for j in 1..p {
            inverse[(i, j)] = d_inv[(i - 1, j - 1)] + cb[i - 1] * cb[j - 1] / sum;
        }
    }
    let innovation_inverse = symmetric(mul(&h, &mul(&inverse, &h)));
    // H [1; −c], and q Σ⁻¹ g = (q α / s) H [1; −c].
    let mut axis = DMatrix::zeros(p, 1);
    axis[0] = 1.0;
    axis.view_mut((1, 0), (p - 1, 1)).copy_from(&(-&cb));
    let axis = &h * axis;
    let gain = mul(&sct, &innovation_inverse) + e * axis.transpose() * (q / sum * alpha);
    let i_mc = DMatrix::identity(n, n) - mul(&gain, c);
    let w = e * t - &sct * &axis * alpha;
    let weight = q / sum / sum;
    let filtered =
        symmetric(mul_nt(&mul(&i_mc, s), &i_mc) + &w * w.transpose() * weight + mul_nt(&mul(&gain, r), &gain));
    let next = symmetric(mul_nt(&mul(a, &filtered), a));
    let error_dynamics = mul(a, &i_mc);
    let scale = a.norm_squared()
        * (i_mc.norm_squared() * s.norm() + gain.norm_squared() * r.norm() + weight * w.norm_squared());
    Some(Parts { gain, innovation_inverse, filtered, next, error_dynamics, scale })
}

fn relative_residual(s: &DMatrix<f64>, p: &Parts) -> f64 {
    (&p.next - s).norm() / p.scale.max(f64::MIN_POSITIVE)
}

/// The stabilizing solution of the filter's Riccati equation with process noise q e eᵀ
/// (module docs): A n×n, C p×n, e n×1, q ≥ 0, R p×p positive semidefinite (a zero
/// variance for a noiseless sensor) with C P Cᵀ + R positive definite at the solution, all
/// in one consistent set of units (the caller scales R to order one). Newton's method starts from
/// `start` (an S whose filter is stable, e.g. from [`crate::riccati::dare`]) or,
/// without one or when its filter is not stable, from the Riccati recursion run from S = 0
/// until its filter is stable (at most 4096 steps, and while S stays finite); at most 60 Newton steps, until a step is
/// rounding of S. Accepted if the relative residual is at most 1e-8 and the
/// filter is stable.
///
/// # Errors
/// [`KalmanRiccatiError::NotStabilizing`] when no stable filter is reached or the residual
/// stays above 1e-8, [`KalmanRiccatiError::Singular`] for a singular C P Cᵀ + R,
/// [`KalmanRiccatiError::Convergence`] when eigenvalues do not converge.
pub fn solve_rank_one(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    e: &DMatrix<f64>,
    q: f64,
    r: &DMatrix<f64>,
    start: Option<DMatrix<f64>>,
) -> Result<RankOneFilter, KalmanRiccatiError> {
    let n = a.nrows();
    let singular = |iterations| KalmanRiccatiError::Singular { iterations };
    let stable = |p: &Parts| try_spectral_radius(&p.error_dynamics).map(|rho| rho < 1.0);
    let mut s = DMatrix::zeros(n, n);
    let mut at = None;
    if let Some(start) = start {
        let p = parts(a, c, e, q, r, &start).ok_or(singular(0))?;
        if stable(&p)? {
            (s, at) = (start, Some(p));
        }
    }
    let mut steps = 0;
    while at.is_none() {
        let p = parts(a, c, e, q, r, &s).ok_or(singular(steps))?;
        if steps % 16 == 0 && stable(&p)? {
            at = Some(p);
        } else if steps >= MAX_RECURSION_STEPS || p.next.iter().any(|x| !x.is_finite()) {
            let spectral_radius = try_spectral_radius(&p.error_dynamics)?;
            return Err(KalmanRiccatiError::NotStabilizing {
                iterations: steps,
                residual: relative_residual(&s, &p),
                spectral_radius,
            });
        } else {
            s = p.next;
            steps += 1;
        }
    }
    let mut p = at.expect("the loop above ends with parts");
    let mut residual = relative_residual(&s, &p);
    let mut last_step = f64::INFINITY;
    for _ in 0..MAX_NEWTON_STEPS {
        // stein solves X = Fᵀ X F + W: here F's transpose, for Δ = F Δ Fᵀ + 𝓡.
        let Ok(delta) = stein(&p.error_dynamics.transpose(), &(&p.next - &s)) else { break };
        // Converged when the step is rounding of S; near the solution (residual below
        // 1e-10) a step no smaller than the last is rounding too. Far from it a Newton step
        // may grow on its way. The step, not the residual, decides: with noiseless sensors
        // the residual's scale overstates S's (module docs).
        let step = delta.norm();
        if step <= SOLVED * s.norm() || residual <= 1e-10 && step >= last_step {
            break;
        }
        let s_next = symmetric(&s + delta);
        let Some(p_next) = parts(a, c, e, q, r, &s_next) else { break };
        let residual_next = relative_residual(&s_next, &p_next);
        if !residual_next.is_finite() {
            break;
        }
        (s, p, residual, last_step) = (s_next, p_next, residual_next, step);
    }
    let spectral_radius = try_spectral_radius(&p.error_dynamics)?;
    if !(residual <= MAX_RESIDUAL && spectral_radius < 1.0) {
        return Err(KalmanRiccatiError::NotStabilizing { iterations: steps, residual, spectral_radius });
    }
    Ok(RankOneFilter {
        s,
        gain: p.gain,
        innovation_inverse: p.innovation_inverse,
        filtered: p.filtered,
        spectral_radius,
        residual,
    })
}
