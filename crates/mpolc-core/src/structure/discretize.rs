//! Zero-order-hold discretisation of Eq. (4)–(6), with the matrix exponential of
//! [`crate::numerics::expm`].

use nalgebra::DMatrix;

use crate::numerics::expm::{DiscretizeError, expm};
use crate::numerics::linalg::mul;
use crate::structure::model::StateSpace;

/// Discrete state space of Eq. (5): z_{k+1} = A z_k + B u_k + E d_k.
#[derive(Debug, Clone, PartialEq)]
pub struct Discrete {
    /// A = e^{A_c Δt} (2n×2n).
    pub a: DMatrix<f64>,
    /// B = ∫₀^Δt e^{A_c s} ds B_c (2n×n_c), the ZOH input matrix.
    pub b: DMatrix<f64>,
    /// E = A E_c Δt (2n×1): the ground acceleration taken as a pulse, as in Eq. (6).
    pub e: DMatrix<f64>,
    /// Δt (s).
    pub dt: f64,
}

/// Discretises the continuous system with step `dt` (s), Eq. (6).
///
/// B is the ZOH integral, computed as the upper-right block of
/// exp([[A_c, B_c], [0, 0]] Δt) rather than as A_c⁻¹(A − I)B_c, so that a singular A_c
/// (a structure with a rigid-body mode) works too.
///
/// # Errors
/// [`DiscretizeError::BadTimeStep`] if `dt` is not positive and finite,
/// [`DiscretizeError::NonFinite`] if the matrices hold NaN or infinity.
pub fn discretize(ss: &StateSpace, dt: f64) -> Result<Discrete, DiscretizeError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(DiscretizeError::BadTimeStep { dt });
    }
    let (n, nc) = (ss.a.nrows(), ss.b.ncols());
    let mut augmented = DMatrix::zeros(n + nc, n + nc);
    augmented.view_mut((0, 0), (n, n)).copy_from(&(&ss.a * dt));
    augmented.view_mut((0, n), (n, nc)).copy_from(&(&ss.b * dt));
    let phi = expm(&augmented)?;
    let a = phi.view((0, 0), (n, n)).into_owned();
    let b = phi.view((0, n), (n, nc)).into_owned();
    let e = mul(&a, &ss.e) * dt;
    // An exponential that overflows (absurd Δt·‖A_c‖) is refused, not passed on.
    if a.iter().chain(b.iter()).chain(e.iter()).any(|x| !x.is_finite()) {
        return Err(DiscretizeError::Overflow { dt });
    }
    Ok(Discrete { a, b, e, dt })
}
