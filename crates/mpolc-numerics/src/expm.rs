//! The matrix exponential (Higham's scaling and squaring) and the errors of sampling a
//! continuous system with it, which `mpolc_core::structure::discretize` (Eq. 4–6) and
//! [`crate::lyapunov`] (Van Loan's noise integral) share.

use nalgebra::DMatrix;
use thiserror::Error;

use crate::balance::balance;
use crate::linalg::{mul, solve};

/// Why a discretisation was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DiscretizeError {
    /// Δt is not a positive finite number.
    #[error("dt: must be a positive finite number of seconds, got {dt}")]
    BadTimeStep {
        /// The offending Δt (s).
        dt: f64,
    },
    /// The matrix to exponentiate holds NaN or infinity.
    #[error("matrix exponential: input is not finite")]
    NonFinite,
    /// e^{A_cΔt} overflows.
    #[error("dt: e^(Ac·dt) overflows for dt = {dt:e} s; the step is far too long for this model")]
    Overflow {
        /// The offending Δt (s).
        dt: f64,
    },
}

/// Padé numerator coefficients b_0..b_m for m = 3, 5, 7, 9, 13 (Higham 2005, Table 2.3
/// gives the θ_m; the b_m are the [m/m] Padé coefficients of eˣ).
const PADE3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const PADE5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const PADE7: [f64; 8] = [17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0];
const PADE9: [f64; 10] =
    [17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0];
const PADE13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];
// The θ_m as published, more digits than an f64 holds.
#[allow(clippy::excessive_precision)]
/// Largest 1-norms for which the Padé approximant of degree 3, 5, 7, 9, 13 is accurate to
/// unit roundoff (Higham 2005, Table 2.3).
const THETA: [f64; 5] =
    [1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1, 2.097847961257068, 5.371920351148152];

/// Matrix exponential e^M by scaling and squaring with a [m/m] Padé approximant,
/// Higham (2005), "The scaling and squaring method for the matrix exponential revisited",
/// Algorithm 2.3, on M balanced first (e^M = D e^{D⁻¹MD} D⁻¹, D diagonal of powers of 2,
/// [`balance`]) when that lowers its 1-norm, as Al-Mohy & Higham (2009, §6) advise. Without
/// it, a model written in other units (a floor in mm next to one in km: M → TMT⁻¹) had a
/// ZOH matrix off by 2e-5 relative in its small entries, and so every law on it.
///
/// # Errors
/// [`DiscretizeError::NonFinite`] if `m` holds NaN or infinity.
pub fn expm(m: &DMatrix<f64>) -> Result<DMatrix<f64>, DiscretizeError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(DiscretizeError::NonFinite);
    }
    let (balanced, d) = balance(m);
    if one_norm(&balanced) < one_norm(m) {
        let e = expm_unbalanced(&balanced);
        return Ok(DMatrix::from_fn(e.nrows(), e.ncols(), |i, j| e[(i, j)] * d[i] / d[j]));
    }
    Ok(expm_unbalanced(m))
}

fn one_norm(m: &DMatrix<f64>) -> f64 {
    m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max)
}

/// The scaling and squaring of [`expm`] on a finite M.
fn expm_unbalanced(m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows();
    let ident = DMatrix::<f64>::identity(n, n);
    let norm1 = one_norm(m);
    let m2 = mul(m, m);
    // Low degrees need no scaling: U = M Σ b_{2i+1} M^{2i}, V = Σ b_{2i} M^{2i}.
    for (coeffs, theta) in
        [(&PADE3[..], THETA[0]), (&PADE5[..], THETA[1]), (&PADE7[..], THETA[2]), (&PADE9[..], THETA[3])]
    {
        if norm1 <= theta {
            let mut power = ident.clone();
            let mut u = DMatrix::zeros(n, n);
            let mut v = DMatrix::zeros(n, n);
            for pair in coeffs.chunks(2) {
                v += &power * pair[0];
                u += &power * pair[1];
                power = mul(&power, &m2);
            }
            return pade_solve(&mul(m, &u), &v);
        }
    }
    let s = (norm1 / THETA[4]).log2().ceil().max(0.0) as i32;
    let scale = 2f64.powi(-s);
    let a1 = m * scale;
    let a2 = &m2 * (scale * scale);
    let a4 = mul(&a2, &a2);
    let a6 = mul(&a4, &a2);
    let b = &PADE13;
    let u_inner =
        mul(&a6, &(&a6 * b[13] + &a4 * b[11] + &a2 * b[9])) + &a6 * b[7] + &a4 * b[5] + &a2 * b[3] + &ident * b[1];
    let u = mul(&a1, &u_inner);
    let v = mul(&a6, &(&a6 * b[12] + &a4 * b[10] + &a2 * b[8])) + &a6 * b[6] + &a4 * b[4] + &a2 * b[2] + &ident * b[0];
    let mut r = pade_solve(&u, &v);
    // s is finite (the 1-norm is), so the squaring ends.
    for _ in 0..s {
        r = mul(&r, &r);
    }
    r
}

/// r = (V − U)⁻¹ (V + U); V − U is well conditioned for the norms the θ_m allow.
/// Within the θ_m bounds the denominator is nonsingular; only an input whose powers
/// overflowed (an absurd step) fails here, and its non-finite result is refused by the
/// caller ([`discretize`] reports [`DiscretizeError::Overflow`]).
fn pade_solve(u: &DMatrix<f64>, v: &DMatrix<f64>) -> DMatrix<f64> {
    solve(&(v - u), &(v + u)).unwrap_or_else(|| DMatrix::from_element(u.nrows(), u.ncols(), f64::NAN))
}
