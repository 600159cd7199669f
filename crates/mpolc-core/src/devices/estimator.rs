//! The steady-state Kalman filter that turns measurements ([`crate::devices::sensors`]) into the
//! state estimate x̂_{k|k} every law of the paper reads in place of z_k, and the controller
//! it makes with a law ([`EstimatedController`]).
//!
//! Model: the plant of Eq. (5), x_{k+1} = A x_k + B u_k + E w_k, with the ground
//! acceleration w_k = d_k taken as white noise of variance σ², measured as
//! y_k = C x_k + D u_{k−1} + F w_k + v_k with white v_k ~ N(0, R_v), R_v = diag(noise-rms²)
//! (read before the actuators are updated: [`EstimatedController`]; D u_{k−1} is known).
//! The ground acceleration drives both, so process and measurement noise are correlated:
//! S = E σ² Fᵀ. The a priori covariance P solves
//! P = A P Aᵀ − (A P Cᵀ + S) Σ⁻¹ (A P Cᵀ + S)ᵀ + E σ² Eᵀ,   Σ = C P Cᵀ + F σ² Fᵀ + R_v,
//! and the filter, in current-estimator form, is
//! e_k = y_k − D u_{k−1} − C x̂_{k|k−1},  x̂_{k|k} = x̂_{k|k−1} + M e_k,  ŵ_k = W e_k,
//! x̂_{k+1|k} = A x̂_{k|k} + B u_k + E ŵ_k,   M = P Cᵀ Σ⁻¹,  W = σ² Fᵀ Σ⁻¹,
//! where ŵ_k is the estimate of w_k from the innovation (so that A M + E W is the
//! one-step predictor gain (A P Cᵀ + S) Σ⁻¹ of the correlated problem).
//!
//! A law designed for a delay of L + μ steps (0 < μ < 1) applies u_k from t_k + μΔt
//! ([`crate::structure::delay`]): over [t_k, t_{k+1}) the structure sees u_{k−1} until
//! t_k + μΔt and u_k after, so the plant the filter models is
//! x_{k+1} = A x_k + B₀ u_k + B₁ u_{k−1} + E w_k ([`Estimator::with_input_fraction`]),
//! and at the sampling instant t_k the force acting is u_{k−1}: the sensors read
//! y_k = C x_k + D u_{k−1} + F w_k + v_k, as above. Both u_k and u_{k−1} are known, so the
//! estimation error x_{k+1} − x̂_{k+1|k} = A (x_k − x̂_{k|k}) + E (w_k − ŵ_k) is the one
//! of the whole-step filter: P, M and W do not change, and the prediction gains one term,
//! x̂_{k+1|k} = A x̂_{k|k} + B₀ u_k + B₁ u_{k−1} + E ŵ_k.

use mpolc_kernel::filter::{Filter, FilterMatrices, FilterStorage};
use mpolc_kernel::linalg::dispatched_unless_fixed;
use nalgebra::{Const, DMatrix, DVector, DefaultAllocator, Dim, Dyn};
use thiserror::Error;

use crate::control::controller::{CFilter, CSource, Controller, ControllerStorage, Precision};
use crate::devices::sensors::{Output, OutputMatrices};
use crate::limits;
use crate::numerics::eigen::{try_eigenvalues, unreachable_among};
use crate::numerics::expm::DiscretizeError;
use crate::numerics::kalman_riccati::{KalmanRiccatiError, solve_rank_one};
use crate::numerics::linalg::{mul, mul_nt};
use crate::numerics::riccati::dare;
use crate::structure::discretize::Discrete;
use crate::structure::model::StateSpace;

mod realization;

pub use realization::NoisyRealization;

/// Relative rank threshold of the observability (PBH) test of the sensors (on the balanced
/// pair, so sensor and state units do not matter). Looser than the Riccati solver's own
/// test: a mode the sensors barely see is run nearly open loop by the filter, and is
/// reported as unseen ([`Estimator::unobserved_modes`]).
const OBSERVABILITY_TOL: f64 = 1e-9;

/// Modes with |λ| ≥ 1 − this are not asymptotically stable: unseen, the filter's error
/// would never decay (the Riccati solver's own margin).
const UNIT_CIRCLE_MARGIN: f64 = 1e-10;

/// A mode of the plant the sensors do not see. A Kalman filter needs detectability, not
/// observability: a stable unseen mode is accepted, and its estimation error decays at the
/// mode's own rate, open loop.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct UnobservedMode {
    /// Its frequency |s|/2π, s = ln(λ)/Δt (Hz).
    pub frequency_hz: f64,
    /// Its damping ratio −Re s/|s| (fraction).
    pub damping_ratio: f64,
    /// |λ| of the sampled mode (< 1: stable).
    pub modulus: f64,
}

impl std::fmt::Display for UnobservedMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.4} Hz (damping {:.3} %)", self.frequency_hz, self.damping_ratio * 100.0)
    }
}

/// Why an estimator could not be designed. The message does not name the setting;
/// [`EstimatorError::key`] does.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EstimatorError {
    /// No output to estimate from.
    #[error("lists no sensor")]
    NoSensors,
    /// noise-rms with another length than the outputs.
    #[error("needs one value per output ({outputs}), got {len}")]
    NoiseLength {
        /// Outputs.
        outputs: usize,
        /// Values given.
        len: usize,
    },
    /// A measurement-noise RMS that is negative or not finite.
    #[error("must be a finite number ≥ 0, got {value}")]
    Noise {
        /// 0-based output.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A noiseless sensor that reads the ground acceleration itself (F ≠ 0): the filter
    /// removes the correlation between that reading and the process noise through R_v⁻¹.
    #[error(
        "is 0 for a sensor that reads the ground acceleration directly ({output}): the filter needs \
         its noise to be positive (give it a small RMS)"
    )]
    NoiselessGroundReading {
        /// 0-based output.
        index: usize,
        /// The sensor, as named in `outputs`.
        output: String,
    },
    /// ground-noise-rms that is not positive and finite.
    #[error("must be a positive finite number of m/s², got {value}")]
    GroundNoise {
        /// The value given.
        value: f64,
    },
    /// A positive noise RMS outside [`crate::limits::NOISE_RMS_RANGE`].
    #[error("{error}")]
    NoiseRange {
        /// 0-based output; `None` for the ground noise.
        index: Option<usize>,
        /// What is wrong with it.
        error: crate::limits::InputError,
    },
    /// A mode on or outside the unit circle that the sensors do not see (the lowest in
    /// frequency, if several): (C, A) is not detectable, no filter can estimate it.
    #[error(
        "the sensors do not detect the mode at {frequency_hz:.4} Hz (damping {:.3} %, |λ| = {modulus:.6}): \
         it is not asymptotically stable, so no filter can estimate it: add a sensor that sees it",
        damping_ratio * 100.0
    )]
    Unobservable {
        /// Its frequency (Hz).
        frequency_hz: f64,
        /// Its damping ratio (fraction).
        damping_ratio: f64,
        /// |λ| of the sampled mode (≥ 1 − 1e-10).
        modulus: f64,
    },
    /// The filter's Riccati equation failed (on Ā, C with the scaled noise covariances),
    /// not the OLC's Eq. (10).
    #[error("the Kalman filter's Riccati equation: {0}")]
    Riccati(#[from] KalmanRiccatiError),
    /// An eigenvalue computation failed.
    #[error(transparent)]
    Convergence(#[from] crate::numerics::linalg::ConvergenceError),
    /// Floors that do not fit the design model (2·floors > its states) or a sensor on a
    /// floor beyond them: the output rows would be read from other states.
    #[error("read floors up to {floor}, but the design model was given as {floors} floors ({states} states)")]
    Floors {
        /// The highest floor a sensor reads.
        floor: usize,
        /// The floors given.
        floors: usize,
        /// States of the design model (2n and any lag states).
        states: usize,
    },
}

impl EstimatorError {
    /// The setting the error is about, as named in a `[sensors]` / `[estimator]` section:
    /// `outputs`, `noise-rms`, `noise-rms[i]` or `ground-noise-rms`.
    pub fn key(&self) -> String {
        match self {
            Self::NoiseLength { .. } => "noise-rms".into(),
            Self::Noise { index, .. } | Self::NoiselessGroundReading { index, .. } => format!("noise-rms[{index}]"),
            Self::GroundNoise { .. } | Self::NoiseRange { index: None, .. } => "ground-noise-rms".into(),
            Self::NoiseRange { index: Some(index), .. } => format!("noise-rms[{index}]"),
            Self::NoSensors
            | Self::Unobservable { .. }
            | Self::Riccati(_)
            | Self::Convergence(_)
            | Self::Floors { .. } => "outputs".into(),
        }
    }
}

/// A steady-state Kalman filter in current-estimator form (module docs), designed for one
/// discrete plant and one sensor set.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimator {
    /// The plant it was designed on (Eq. 5).
    pub plant: Discrete,
    /// The sensors.
    pub outputs: Vec<Output>,
    /// C, D, F of the sensors on that plant.
    pub matrices: OutputMatrices,
    /// RMS of each sensor's noise (its output's SI unit).
    pub noise_rms: Vec<f64>,
    /// σ, the RMS of the ground acceleration taken as white noise (m/s²).
    pub ground_noise_rms: f64,
    /// P: steady-state a priori error covariance (states × states).
    pub covariance: DMatrix<f64>,
    /// Σ = C P Cᵀ + F σ² Fᵀ + R_v: covariance of the innovation (p × p).
    pub innovation_covariance: DMatrix<f64>,
    /// P − M Σ Mᵀ (states × states), see [`Estimator::filtered_covariance`].
    filtered_covariance: DMatrix<f64>,
    /// M = P Cᵀ Σ⁻¹ (states × p).
    pub gain: DMatrix<f64>,
    /// W = σ² Fᵀ Σ⁻¹ (1 × p): ŵ_k = W e_k.
    pub ground_gain: DMatrix<f64>,
    /// The first ground-acceleration sensor, whose reading the predictor uses as d_k.
    pub ground_channel: Option<usize>,
    /// The stable modes the sensors do not see, by frequency (one per complex pair).
    pub unobserved_modes: Vec<UnobservedMode>,
}

impl Estimator {
    /// Designs the filter for `plant` measured by `outputs` (matrices `matrices`) with
    /// sensor noise `noise_rms` and the ground acceleration as white noise of RMS
    /// `ground_noise_rms` (module docs). The Riccati equation is the one with the cross
    /// term removed: Ā = A − S R⁻¹ C and E σ̄² Eᵀ with σ̄² = σ² / (1 + σ² Fᵀ R_v⁻¹ F)
    /// (= σ² − σ⁴ Fᵀ R⁻¹ F, R = F σ² Fᵀ + R_v, written without the cancellation),
    /// everything divided by the smallest positive noise variance; it is solved for P − σ̄² E Eᵀ
    /// ([`solve_rank_one`]), started from the crate's [`dare`] where that solves, so that
    /// sensors 10¹² times quieter than the ground motion keep an exact filter, and
    /// noiseless sensors (a zero RMS, R_v singular) get the exact filter too.
    ///
    /// # Errors
    /// [`EstimatorError`] for no sensor, noise of the wrong length or negative (or zero on a
    /// sensor that reads d_k: R_v must be invertible where F is not zero), a mode
    /// on or outside the unit circle that the sensors do not see (stable unseen modes are
    /// accepted and listed in [`Estimator::unobserved_modes`]), or a failed Riccati solve.
    pub fn design(
        plant: &Discrete,
        outputs: &[Output],
        matrices: OutputMatrices,
        noise_rms: &[f64],
        ground_noise_rms: f64,
    ) -> Result<Self, EstimatorError> {
        let p = outputs.len();
        if p == 0 {
            return Err(EstimatorError::NoSensors);
        }
        if noise_rms.len() != p {
            return Err(EstimatorError::NoiseLength { outputs: p, len: noise_rms.len() });
        }
        if let Some((index, &value)) = noise_rms.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
            return Err(EstimatorError::Noise { index, value });
        }
        if let Some(index) = (0..p).find(|&j| noise_rms[j] == 0.0 && matrices.f[(j, 0)] != 0.0) {
            return Err(EstimatorError::NoiselessGroundReading { index, output: outputs[index].to_string() });
        }
        if !(ground_noise_rms.is_finite() && ground_noise_rms > 0.0) {
            return Err(EstimatorError::GroundNoise { value: ground_noise_rms });
        }
        for (index, &value) in noise_rms.iter().enumerate().filter(|(_, v)| **v > 0.0) {
            limits::noise_rms(value).map_err(|error| EstimatorError::NoiseRange { index: Some(index), error })?;
        }
        limits::noise_rms(ground_noise_rms).map_err(|error| EstimatorError::NoiseRange { index: None, error })?;
        let (a, e, c, f) = (&plant.a, &plant.e, &matrices.c, &matrices.f);
        let eigenvalues = try_eigenvalues(a)?;
        let mut unobserved: Vec<UnobservedMode> =
            unreachable_among(&a.transpose(), &c.transpose(), &eigenvalues, OBSERVABILITY_TOL)?
                .into_iter()
                .filter(|lambda| lambda.im >= 0.0)
                .map(|lambda| {
                    let s = lambda.ln() / plant.dt;
                    let frequency_hz = s.norm() / std::f64::consts::TAU;
                    UnobservedMode { frequency_hz, damping_ratio: -s.re / s.norm(), modulus: lambda.norm() }
                })
                .collect();
        unobserved.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
        // Detectability (Anderson & Moore, Optimal Filtering, §4.4): only an unseen mode
        // that does not decay by itself makes the filter impossible.
        if let Some(m) = unobserved.iter().find(|m| m.modulus >= 1.0 - UNIT_CIRCLE_MARGIN) {
            let (frequency_hz, damping_ratio, modulus) = (m.frequency_hz, m.damping_ratio, m.modulus);
            return Err(EstimatorError::Unobservable { frequency_hz, damping_ratio, modulus });
        }

        let variance = ground_noise_rms * ground_noise_rms;
        let noise_var: Vec<f64> = noise_rms.iter().map(|v| v * v).collect();
        // The unit of variance: the quietest noisy sensor's (the ground's when all are
        // noiseless), so that R is of order one.
        let quietest = noise_var.iter().copied().filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min);
        let scale = if quietest.is_finite() { quietest } else { variance };
        // Fᵀ R_v⁻¹ (1 × p) and Fᵀ R_v⁻¹ F, in the scaled units (F_j = 0 where R_v's is 0).
        let f_rv: DMatrix<f64> =
            DMatrix::from_fn(1, p, |_, j| if f[(j, 0)] == 0.0 { 0.0 } else { f[(j, 0)] * scale / noise_var[j] });
        let f_rv_f = (&f_rv * f)[(0, 0)];
        let scaled_var = variance / scale;
        // σ̄² (module docs): Q̄ = σ̄² E Eᵀ, the ground acceleration being the one process noise.
        let q = scaled_var / (1.0 + scaled_var * f_rv_f);
        // S R⁻¹ = E σ² Fᵀ R⁻¹ = E (σ² Fᵀ R_v⁻¹) / (1 + σ² Fᵀ R_v⁻¹ F) by Woodbury (R = F σ² Fᵀ + R_v).
        let a_bar = a - e * (&f_rv * q * c);
        let r_scaled =
            f * f.transpose() * scaled_var + DMatrix::from_diagonal(&DVector::from_fn(p, |j, _| noise_var[j] / scale));
        // Newton's method on S = P − q e eᵀ (numerics::kalman_riccati) starts from the
        // doubling's solution where the doubling solves (sensors up to about 10⁹ times
        // quieter than the ground motion), else from the Riccati recursion.
        let ee = e * e.transpose();
        let start = dare(&a_bar.transpose(), &c.transpose(), &(&ee * q), &r_scaled).ok().map(|d| d.p - &ee * q);
        let filter = solve_rank_one(&a_bar, c, e, q, &r_scaled, start)?;
        let covariance = (&filter.s + &ee * q) * scale;
        let innovation_covariance = mul(c, &mul_nt(&covariance, c))
            + f * f.transpose() * variance
            + DMatrix::from_diagonal(&DVector::from_vec(noise_var));
        let innovation_covariance = (&innovation_covariance + innovation_covariance.transpose()) * 0.5;
        // W = σ² Fᵀ Σ⁻¹, with Σ⁻¹ of the scaled units divided by the scale.
        let ground_gain = f.transpose() * &filter.innovation_inverse * scaled_var;
        Ok(Self {
            plant: plant.clone(),
            outputs: outputs.to_vec(),
            matrices,
            noise_rms: noise_rms.to_vec(),
            ground_noise_rms,
            covariance,
            innovation_covariance,
            filtered_covariance: filter.filtered * scale,
            gain: filter.gain,
            ground_gain,
            ground_channel: outputs.iter().position(|o| *o == Output::GroundAcceleration),
            unobserved_modes: unobserved,
        })
    }

    /// One line per stable mode the sensors do not see, for the caller to warn with.
    pub fn warnings(&self) -> Vec<String> {
        self.unobserved_modes
            .iter()
            .map(|m| {
                format!(
                    "the sensors do not observe the mode at {m}; it is stable (|λ| = {:.6}), so the filter \
                     accepts it and its estimate decays open loop",
                    m.modulus
                )
            })
            .collect()
    }

    /// Number of states estimated.
    pub fn states(&self) -> usize {
        self.plant.a.nrows()
    }

    /// Number of sensors p.
    pub fn sensors(&self) -> usize {
        self.outputs.len()
    }

    /// This filter for a law whose design delay has the fraction `fraction` (0 ≤ μ < 1) of
    /// a step: its plant with B₀, B₁ of `continuous` (the model it was designed on, Eq. 3),
    /// [`Discrete::with_input_fraction`]; P, M and W are unchanged (module docs). μ = 0 is
    /// this filter itself.
    ///
    /// # Errors
    /// [`DiscretizeError`] if the fractional plant cannot be sampled.
    ///
    /// # Panics
    /// If this filter's plant already has an input fraction.
    pub fn with_input_fraction(&self, continuous: &StateSpace, fraction: f64) -> Result<Self, DiscretizeError> {
        Ok(Self { plant: self.plant.with_input_fraction(continuous, fraction)?, ..self.clone() })
    }

    /// Covariance of the error of x̂_{k|k}: P − M Σ Mᵀ, computed without that
    /// subtraction's cancellation (numerics::kalman_riccati).
    pub fn filtered_covariance(&self) -> DMatrix<f64> {
        self.filtered_covariance.clone()
    }

    /// A − (A M + E W) C: the estimation error's dynamics (its eigenvalues are the
    /// estimator's poles, which the closed loop adds to the law's).
    pub fn error_dynamics(&self) -> DMatrix<f64> {
        let predictor_gain = &self.plant.a * &self.gain + &self.plant.e * &self.ground_gain;
        &self.plant.a - predictor_gain * &self.matrices.c
    }
}

/// A law of the paper fed by a Kalman filter: every law uses x̂_{k|k} where it used z_k,
/// and, as d_k, the ground-acceleration sensor's reading when there is one (else ŵ_k).
/// The predictor uses x̂ and its own pending forces. Storage is sized in
/// [`EstimatedController::new`]; a step performs no heap allocation.
///
/// Sampling convention: the sensors are read at t_k before the actuators are updated, so
/// an accelerometer feels the force applied during the previous step, u_{k−1}:
/// y_k = C x_k + D u_{k−1} + F d_k + v_k. The controller knows u_{k−1} (it applied it) and
/// removes D u_{k−1} before the filter; the law's force u_k then never feeds back into its
/// own measurement (no algebraic loop at L = 0), and a first-order actuator lag τ → 0 tends
/// to this loop (its delivered force at t_k is u_{k−1}).
///
/// `EstimatedController` (dynamic sizes) serves any model; [`EstimatedController::fixed`]
/// gives the same controller with `S` states, `C` actuators and `P` sensors fixed at compile
/// time, whose step runs the same code (mpolc-kernel's filter) on stack matrices.
#[derive(Clone)]
pub struct EstimatedController<S: Dim = Dyn, C: Dim = Dyn, P: Dim = Dyn>
where
    DefaultAllocator: ControllerStorage<S, C> + FilterStorage<S, C, P>,
{
    controller: Controller<S, C>,
    estimator: Estimator,
    /// The filter's matrices of `estimator` in these sizes, and its state.
    filter: Filter<S, C, P>,
}

impl<S: Dim, C: Dim, P: Dim> EstimatedController<S, C, P>
where
    DefaultAllocator: ControllerStorage<S, C> + FilterStorage<S, C, P>,
{
    /// The law.
    pub fn controller(&self) -> &Controller<S, C> {
        &self.controller
    }

    /// The filter.
    pub fn estimator(&self) -> &Estimator {
        &self.estimator
    }

    /// x̂_{k|k} of the last step.
    pub fn estimate(&self) -> &[f64] {
        self.filter.estimate()
    }

    /// Back to the state before the first step (x̂_{0|−1} = 0, u_{−1} = 0).
    pub fn reset(&mut self) {
        self.controller.reset();
        self.filter.reset();
    }

    /// One step from the measurement y_k = C x_k + D u_{k−1} + F d_k + v_k as the sensors
    /// give it, read before this step's force is applied (p values, each in its output's
    /// unit; type docs); returns u_k, the force to apply now: the filter's correction
    /// (mpolc-kernel's [`Filter::correct`]), the law's step on x̂_{k|k} and the ground
    /// acceleration, and the filter's prediction with u_k; on dynamic sizes in one dispatch.
    ///
    /// # Panics
    /// If `y.len()` is not the number of sensors.
    // Always inlined: a fixed-size step into its caller, without a dispatch.
    #[inline(always)]
    pub fn step(&mut self, y: &[f64]) -> &[f64] {
        dispatched_unless_fixed::<S, C, P, _>(
            #[inline(always)]
            move || self.step_dispatched(y),
        )
    }

    /// [`EstimatedController::step`] without its dispatch, for the loop as built.
    #[inline(always)]
    pub(crate) fn step_dispatched(&mut self, y: &[f64]) -> &[f64] {
        let ground = self.filter.correct(y);
        let u = self.controller.step_dispatched(self.filter.estimate(), ground);
        self.filter.predict(u)
    }
}

/// The filter matrices of `estimator`, as mpolc-kernel's [`Filter`] takes them.
fn filter_matrices(estimator: &Estimator) -> FilterMatrices<'_> {
    FilterMatrices {
        a: estimator.plant.a.as_slice(),
        b: estimator.plant.b.as_slice(),
        b_previous: estimator.plant.b_previous.as_ref().map(DMatrix::as_slice),
        e: estimator.plant.e.as_slice(),
        c: estimator.matrices.c.as_slice(),
        d: estimator.matrices.d.as_slice(),
        gain: estimator.gain.as_slice(),
        ground_gain: estimator.ground_gain.as_slice(),
        ground_channel: estimator.ground_channel,
    }
}

impl EstimatedController {
    /// `controller` fed by `estimator`.
    ///
    /// # Panics
    /// If they were designed for different numbers of states or actuators.
    pub fn new(controller: Controller, estimator: Estimator) -> Self {
        let (states, nc) = estimator.plant.b.shape();
        assert_eq!((controller.states(), controller.actuators()), (states, nc), "controller and estimator sizes");
        let filter = Filter::new(&filter_matrices(&estimator), Dyn(states), Dyn(nc), Dyn(estimator.sensors()));
        Self { controller, estimator, filter }
    }

    /// This controller as C99 in `precision`, the Kalman filter in front of the law
    /// ([`Controller::c_source_estimated`]: `mpolc_step(state, y, u_out)` with the sensors'
    /// readings y_k, each in its output's SI unit).
    pub fn c_source(&self, about: &str, precision: Precision) -> CSource {
        let est = &self.estimator;
        let filter = CFilter {
            a: &est.plant.a,
            b: &est.plant.b,
            b_previous: est.plant.b_previous.as_ref(),
            e: &est.plant.e,
            c: &est.matrices.c,
            d: &est.matrices.d,
            gain: &est.gain,
            ground_gain: &est.ground_gain,
            ground_channel: est.ground_channel,
        };
        self.controller.c_source_estimated(&filter, about, precision)
    }

    /// The same controller, at rest, with sizes fixed at compile time: `S` states, `C`
    /// actuators and `P` sensors. `None` if the sizes differ from this controller's.
    pub fn fixed<const S: usize, const C: usize, const P: usize>(
        &self,
    ) -> Option<EstimatedController<Const<S>, Const<C>, Const<P>>> {
        if self.estimator.sensors() != P {
            return None;
        }
        let mut controller = self.controller.fixed::<S, C>()?;
        controller.reset();
        let filter = Filter::new(&filter_matrices(&self.estimator), Const::<S>, Const::<C>, Const::<P>);
        Some(EstimatedController { controller, estimator: self.estimator.clone(), filter })
    }
}
