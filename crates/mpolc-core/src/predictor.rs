//! State prediction across the control delay, Eq. (36)–(45).
//!
//! Every prediction the controller makes has one linear form: at step m = k − L it
//! predicts the state at step k as
//!
//! ẑ_k = P_z z_{k−L} + p_d d_{k−L} + Σ_{i=0}^{L−1} W_i u_{k−L+i} + P_h ẑ_{k−1},
//!
//! where u_{k−L}, …, u_{k−1} are the forces already computed and waiting in the delay line.
//! This module builds the matrices of that form once (offline, allocating); the controller
//! only multiplies. Without compensation ẑ_k = z_{k−L} (P_z = I, the rest zero), which is
//! the delayed law of Eq. (32)–(35).

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::discretize::Discrete;
use crate::model::StateSpace;

/// How the delayed state is predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Predictor {
    /// The paper's Eq. (41)–(45): trapezoid rule over the pending forces, with the force
    /// being computed included implicitly (hence the inverse in Eq. 44–45).
    Trapezoid,
    /// Exact for the ZOH plant of Eq. (5): ẑ_k = A^L z_{k−L} + Σ A^{L−1−i} B u_{k−L+i}
    /// + A^{L−1} E d_{k−L}, with later ground accelerations taken as zero.
    Zoh,
}

impl Predictor {
    /// Name used in configs and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Trapezoid => "trapezoid",
            Self::Zoh => "zoh",
        }
    }
}

/// The feedback the prediction is made for; the trapezoid rule of Eq. (44)–(45) needs it
/// because the force being computed appears in its own prediction.
#[derive(Debug, Clone, Copy)]
pub enum Feedback<'a> {
    /// u_k = −K_ss ẑ_k (Eq. 42).
    Olc {
        /// K_ss.
        kss: &'a DMatrix<f64>,
    },
    /// u_k = u_{k−1} − G₁ ẑ_{k−1} − G₂ ẑ_k (Eq. 43).
    Molc {
        /// G₁.
        g1: &'a DMatrix<f64>,
        /// G₂.
        g2: &'a DMatrix<f64>,
    },
}

/// The matrices of the prediction form in the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionMatrices {
    /// P_z (2n×2n).
    pub pz: DMatrix<f64>,
    /// p_d (2n), per m/s² of measured ground acceleration.
    pub pd: DVector<f64>,
    /// [W_0 … W_{L−1}] (2n × L·n_c); no columns when there is nothing to add.
    pub w: DMatrix<f64>,
    /// P_h (2n×2n), or `None` when zero.
    pub ph: Option<DMatrix<f64>>,
}

/// Why prediction matrices could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PredictorError {
    /// I + (Δt/2) B_c G is singular, so Eq. (44)/(45) cannot be solved for ẑ_k.
    #[error("trapezoid predictor: I + (dt/2)·Bc·G is singular (Eq. 44-45)")]
    Singular,
}

/// Without compensation: ẑ_k = z_{k−L}.
pub fn uncompensated(states: usize) -> PredictionMatrices {
    PredictionMatrices {
        pz: DMatrix::identity(states, states),
        pd: DVector::zeros(states),
        w: DMatrix::zeros(states, 0),
        ph: None,
    }
}

/// A^0 … A^L.
fn powers(a: &DMatrix<f64>, max: usize) -> Vec<DMatrix<f64>> {
    let mut out = vec![DMatrix::identity(a.nrows(), a.ncols())];
    for i in 1..=max {
        out.push(a * &out[i - 1]);
    }
    out
}

/// Prediction matrices for a delay of `delay ≥ 1` steps.
///
/// `Trapezoid` implements Eq. (44) for OLC and Eq. (45) for MOLC with e^{A_c iΔt} = A^i;
/// `Zoh` the exact ZOH form (no implicit term, so it is the same for both laws).
///
/// # Errors
/// [`PredictorError::Singular`] if the trapezoid's I + (Δt/2)B_cG cannot be inverted.
pub fn predictive(
    continuous: &StateSpace,
    discrete: &Discrete,
    feedback: Feedback<'_>,
    predictor: Predictor,
    delay: usize,
) -> Result<PredictionMatrices, PredictorError> {
    assert!(delay >= 1, "prediction needs a delay of at least one step");
    let (states, nc) = discrete.b.shape();
    let a_pow = powers(&discrete.a, delay);
    let dt = discrete.dt;
    let mut w = DMatrix::zeros(states, delay * nc);
    match predictor {
        Predictor::Zoh => {
            for i in 0..delay {
                w.columns_mut(i * nc, nc).copy_from(&(&a_pow[delay - 1 - i] * &discrete.b));
            }
            let pd = (&a_pow[delay - 1] * &discrete.e).column(0).into_owned();
            Ok(PredictionMatrices { pz: a_pow[delay].clone(), pd, w, ph: None })
        }
        Predictor::Trapezoid => {
            let bc = &continuous.b;
            let half = 0.5 * dt;
            let implicit_gain = match feedback {
                Feedback::Olc { kss } => kss,
                Feedback::Molc { g2, .. } => g2,
            };
            let minv = (DMatrix::identity(states, states) + bc * implicit_gain * half)
                .try_inverse()
                .ok_or(PredictorError::Singular)?;
            // Bracket of Eq. (41): ½A^L B_c u_{k−L} + Σ_{i=1}^{L−1} A^{L−i} B_c u_{k−L+i}.
            for i in 0..delay {
                let weight = if i == 0 { half } else { dt };
                w.columns_mut(i * nc, nc).copy_from(&(&minv * &a_pow[delay - i] * bc * weight));
            }
            let ph = match feedback {
                Feedback::Olc { .. } => None,
                // Eq. (45): the ½B_c u_k term becomes ½B_c(u_{k−1} − G₁ẑ_{k−1}) once G₂ẑ_k
                // is moved to the left; u_{k−1} is the newest pending force.
                Feedback::Molc { g1, .. } => {
                    let mut newest = w.columns_mut((delay - 1) * nc, nc);
                    newest += &minv * bc * half;
                    Some(-(&minv * bc * g1 * half))
                }
            };
            let a_l = &minv * &a_pow[delay];
            let pd = (&a_l * &continuous.e * dt).column(0).into_owned();
            Ok(PredictionMatrices { pz: a_l, pd, w, ph })
        }
    }
}
