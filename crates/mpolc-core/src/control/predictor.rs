//! State prediction across the control delay, Eq. (36)–(45).
//!
//! At step m = k − L the controller predicts the state at step k from z_{k−L}, d_{k−L}, the
//! forces u_{k−L}, …, u_{k−1} already computed and waiting in the delay line, and (MPOLC)
//! its previous prediction ẑ_{k−1}. Both predictors are sums over the pending forces with
//! weights that are powers of A = e^{A_cΔt}. Rather than summing L terms per step, the sum
//! is kept as a running state, so the step cost is flat in L:
//!
//! r_m = Σ_{i=0}^{L−1} A^{L−1−i} X u_{m+i},  r_{m+1} = A (r_m − A^{L−1} X u_m) + X u_{m+L},
//!
//! with X = B_c (trapezoid) or X = B (ZOH), rebuilt from additions only every L steps so that
//! its rounding cannot accumulate on modes of A that do not decay
//! ([`crate::control::controller::Controller::step`]). The law itself is the direct sum: its closed
//! loop ([`crate::control::controller::Controller::closed_loop`]) has no state r. The prediction is then
//!
//! ẑ_k = P_z z_{k−L} + p_d d_{k−L} + P_r r_m + W_o u_{k−L} + W_n u_{k−1} + P_h ẑ_{k−1}
//!       + W_a u_{k−L−1}.
//!
//! The last term is there only for a fractional design delay τ = (L + μ)Δt, 0 < μ < 1
//! ([`crate::structure::delay`]): the force u_{k−L−1}, applied in the previous step, still
//! acts for the first μΔt of the prediction window. The prediction is then made across τ
//! (to the time the force being computed starts to act): `docs/delays.md` derives both
//! predictors for it; μ = 0 gives the matrices above, computed by the same operations.
//!
//! Without compensation ẑ_k = z_{k−L} (P_z = I, the rest absent), which is the delayed law
//! of Eq. (32)–(35). This module builds these matrices once (offline, allocating).

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::numerics::expm::DiscretizeError;
use crate::structure::delay::{Delay, hold};
use crate::structure::discretize::Discrete;
use crate::structure::model::StateSpace;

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

/// The running sum r of the module docs and how it enters the prediction.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningSum {
    /// A (2n×2n): propagates r by one step.
    pub a: DMatrix<f64>,
    /// X (2n×n_c): weight of the newest force (the oldest, L − 1 steps older, has A^{L−1} X).
    pub input: DMatrix<f64>,
    /// P_r (2n×2n): weight of r in ẑ.
    pub readout: DMatrix<f64>,
}

/// The matrices of the prediction form in the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionMatrices {
    /// P_z (2n×2n).
    pub pz: DMatrix<f64>,
    /// p_d (2n), per m/s² of measured ground acceleration.
    pub pd: DVector<f64>,
    /// The running sum over pending forces, `None` without compensation.
    pub running: Option<RunningSum>,
    /// W_o (2n×n_c), weight of the oldest pending force u_{k−L}, if any.
    pub w_oldest: Option<DMatrix<f64>>,
    /// W_n (2n×n_c), weight of the newest pending force u_{k−1}, if any.
    pub w_newest: Option<DMatrix<f64>>,
    /// P_h (2n×2n), weight of the previous prediction, if any.
    pub ph: Option<DMatrix<f64>>,
    /// W_a (2n×n_c), weight of the force applied in the previous step, for a fractional
    /// design delay only.
    pub w_applied: Option<DMatrix<f64>>,
}

/// Why prediction matrices could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PredictorError {
    /// I + (Δt/2) B_c G is singular, so Eq. (44)/(45) cannot be solved for ẑ_k.
    #[error("trapezoid predictor: I + (dt/2)·Bc·G is singular (Eq. 44-45)")]
    Singular,
    /// The exponentials over the fraction μΔt of a step failed.
    #[error(transparent)]
    Discretize(#[from] DiscretizeError),
}

/// Without compensation: ẑ_k = z_{k−L}.
pub fn uncompensated(states: usize) -> PredictionMatrices {
    PredictionMatrices {
        pz: DMatrix::identity(states, states),
        pd: DVector::zeros(states),
        running: None,
        w_oldest: None,
        w_newest: None,
        ph: None,
        w_applied: None,
    }
}

/// Prediction matrices for a design delay τ = (L + μ)Δt > 0.
///
/// `Trapezoid` implements Eq. (44) for OLC and Eq. (45) for MOLC with e^{A_c iΔt} = A^i: the
/// bracket ½A^L B_c u_{k−L} + Σ_{i=1}^{L−1} A^{L−i} B_c u_{k−L+i} equals A r − ½A^L B_c u_{k−L}
/// (X = B_c), and the whole is multiplied by M = (I + (Δt/2)B_cG)⁻¹, G = K_ss or G₂. For MOLC
/// the ½B_c u_k term becomes ½B_c(u_{k−1} − G₁ẑ_{k−1}) once G₂ẑ_k moves to the left.
/// `Zoh` is exact for the ZOH plant: ẑ_k = A^L z + r + A^{L−1}E d with X = B (no implicit
/// term, so it is the same for both laws). A fractional μ adds the first μΔt of the window
/// (`fractional`, `docs/delays.md`).
///
/// # Errors
/// [`PredictorError::Singular`] if the trapezoid's I + (Δt/2)B_cG cannot be inverted,
/// [`PredictorError::Discretize`] if the exponentials over μΔt fail.
pub fn predictive(
    continuous: &StateSpace,
    discrete: &Discrete,
    feedback: Feedback<'_>,
    predictor: Predictor,
    delay: Delay,
) -> Result<PredictionMatrices, PredictorError> {
    assert!(delay > Delay::ZERO, "prediction needs a delay");
    if !delay.is_whole() {
        return fractional(continuous, discrete, feedback, predictor, delay);
    }
    let delay = delay.whole_steps();
    let states = discrete.a.nrows();
    let a = &discrete.a;
    let mut a_pow = DMatrix::identity(states, states);
    for _ in 1..delay {
        a_pow = a * &a_pow;
    }
    // a_pow = A^{L−1}; A^L = A·A^{L−1}.
    let a_l = a * &a_pow;
    let dt = discrete.dt;
    match predictor {
        Predictor::Zoh => Ok(PredictionMatrices {
            pz: a_l,
            pd: (&a_pow * &discrete.e).column(0).into_owned(),
            running: Some(RunningSum {
                a: a.clone(),
                input: discrete.b.clone(),
                readout: DMatrix::identity(states, states),
            }),
            w_oldest: None,
            w_newest: None,
            ph: None,
            w_applied: None,
        }),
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
            let (w_newest, ph) = match feedback {
                Feedback::Olc { .. } => (None, None),
                Feedback::Molc { g1, .. } => (Some(&minv * bc * half), Some(-(&minv * bc * g1 * half))),
            };
            Ok(PredictionMatrices {
                pz: &minv * &a_l,
                pd: (&minv * &a_l * &continuous.e * dt).column(0).into_owned(),
                w_oldest: Some(-(&minv * &a_l * bc * half)),
                w_newest,
                ph,
                running: Some(RunningSum { a: a.clone(), input: bc.clone(), readout: &minv * a * dt }),
                w_applied: None,
            })
        }
    }
}

/// [`predictive`] for a fractional design delay τ = (L + μ)Δt, 0 < μ < 1 (`docs/delays.md`).
/// The window [t_m, t_m + τ] holds the L pending forces, each acting a whole step from
/// t_m + (i + μ)Δt, and the first μΔt of the force applied in the previous step, u_a. With
/// Φ_τ = e^{A_c τ} = A^L e^{A_c μΔt}:
///
/// - `Zoh` (exact): ẑ = Φ_τ z + Φ_τ E_cΔt d + r + A^L Γ(μΔt)B_c u_a, r as for whole steps.
/// - `Trapezoid`: the paper's rule over the force as the line through its values at the
///   times they start to act, which at t_m is μ u_a + (1 − μ) u_{k−L}: the whole-step
///   panels are Eq. (41) with Φ_τ for A^L on z and d, and the first μΔt adds
///   (μΔt/2)[Φ_τ B_c (μ u_a + (1 − μ) u_{k−L}) + A^L B_c u_{k−L}]. For L = 0 that panel ends
///   at the force being computed, whose implicit weight is H = (μΔt/2)((1 − μ)e^{A_c μΔt} + I)B_c
///   instead of (Δt/2)B_c.
fn fractional(
    continuous: &StateSpace,
    discrete: &Discrete,
    feedback: Feedback<'_>,
    predictor: Predictor,
    delay: Delay,
) -> Result<PredictionMatrices, PredictorError> {
    let (steps, mu) = (delay.whole_steps(), delay.fraction());
    let states = discrete.a.nrows();
    let dt = discrete.dt;
    let a = &discrete.a;
    let mut a_l = DMatrix::identity(states, states);
    for _ in 0..steps {
        a_l = a * &a_l;
    }
    let (a_mu, b_mu) = hold(continuous, mu * dt)?;
    let phi_tau = &a_l * &a_mu;
    let running = |input: &DMatrix<f64>, readout: DMatrix<f64>| {
        (steps > 0).then(|| RunningSum { a: a.clone(), input: input.clone(), readout })
    };
    match predictor {
        Predictor::Zoh => Ok(PredictionMatrices {
            pz: phi_tau.clone(),
            pd: (&phi_tau * &continuous.e * dt).column(0).into_owned(),
            running: running(&discrete.b, DMatrix::identity(states, states)),
            w_oldest: None,
            w_newest: None,
            ph: None,
            w_applied: Some(&a_l * &b_mu),
        }),
        Predictor::Trapezoid => {
            let bc = &continuous.b;
            let first = 0.5 * mu * dt;
            let implicit = if steps == 0 {
                (&a_mu * (1.0 - mu) + DMatrix::identity(states, states)) * bc * first
            } else {
                bc * (0.5 * dt)
            };
            let implicit_gain = match feedback {
                Feedback::Olc { kss } => kss,
                Feedback::Molc { g2, .. } => g2,
            };
            let minv = (DMatrix::identity(states, states) + &implicit * implicit_gain)
                .try_inverse()
                .ok_or(PredictorError::Singular)?;
            let (w_newest, ph) = match feedback {
                Feedback::Olc { .. } => (None, None),
                Feedback::Molc { g1, .. } => (Some(&minv * &implicit), Some(-(&minv * &implicit * g1))),
            };
            let w_oldest = (steps > 0).then(|| {
                let panel = (&phi_tau * (1.0 - mu) + &a_l) * bc * first;
                &minv * (panel - &a_l * bc * (0.5 * dt))
            });
            Ok(PredictionMatrices {
                pz: &minv * &phi_tau,
                pd: (&minv * &phi_tau * &continuous.e * dt).column(0).into_owned(),
                running: running(bc, &minv * a * dt),
                w_oldest,
                w_newest,
                ph,
                w_applied: Some(&minv * &phi_tau * bc * (first * mu)),
            })
        }
    }
}
