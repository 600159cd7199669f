//! The loop as it can be built, the one definition every path builds from: sensors with
//! noise and a Kalman filter in place of the measured state, actuators that saturate and
//! lag ([`Hardware`]), the true plant they act on with its true delay ([`TruePlant`]) and
//! the controller ([`LoopController`]).
//! [`crate::analysis::hardware_run::run`] simulates it, [`LoopController::closed_loop`]
//! gives its exact linear loop (estimator, actuator and delay-line states included; the
//! unsaturated loop when there is a force limit) for the spectral radius, the frequency
//! response and the margins, and [`crate::analysis::stationary`] its stationary RMS.
//!
//! Sampling convention: every sensor is read at t_k before the actuators are updated, so an
//! accelerometer reads the force applied during the previous step
//! ([`crate::devices::estimator::EstimatedController`]).

use std::borrow::Cow;

use nalgebra::DMatrix;

use crate::control::controller::{ClosedLoop, Controller, Delay, Law};
use crate::devices::actuator::Actuators;
use crate::devices::estimator::{EstimatedController, Estimator, EstimatorError, NoisyRealization};
use crate::devices::sensors::{Output, OutputMatrices, output_matrices};
use crate::numerics::expm::DiscretizeError;
use crate::structure::discretize::{Discrete, discretize};
use crate::structure::model::{Model, StateSpace};

/// The sensors and the filter's noise model.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSet {
    /// What is measured.
    pub outputs: Vec<Output>,
    /// RMS of each sensor's Gaussian white noise (its output's SI unit).
    pub noise_rms: Vec<f64>,
    /// Seed of the noise stream (the same for every run, so laws meet the same noise).
    pub seed: u64,
    /// RMS of the ground acceleration as the filter models it, white noise (m/s²).
    pub ground_noise_rms: f64,
}

impl SensorSet {
    /// The Kalman filter of these sensors for the design model `continuous` (Eq. 3, with
    /// any lag states after z) of a structure with `floors` floors, discretised as `discrete`.
    ///
    /// # Errors
    /// [`EstimatorError::Floors`] if `floors` does not fit `continuous` or the outputs;
    /// otherwise as [`Estimator::design`].
    pub fn estimator(
        &self,
        continuous: &StateSpace,
        discrete: &Discrete,
        floors: usize,
    ) -> Result<Estimator, EstimatorError> {
        let states = continuous.a.nrows();
        let floor = self.outputs.iter().filter_map(Output::floor).max().unwrap_or(0);
        if 2 * floors > states || floor > floors {
            return Err(EstimatorError::Floors { floor, floors, states });
        }
        let matrices = output_matrices(continuous, floors, &self.outputs);
        Estimator::design(discrete, &self.outputs, matrices, &self.noise_rms, self.ground_noise_rms)
    }
}

/// Sensors (`None`: the full state z_k and d_k, exactly, as in the paper) and actuators.
#[derive(Debug, Clone, PartialEq)]
pub struct Hardware {
    /// The sensors, if the state is estimated.
    pub sensors: Option<SensorSet>,
    /// Force limits and lags.
    pub actuators: Actuators,
}

impl Hardware {
    /// The paper's loop: full state, ideal actuators.
    pub fn ideal(actuators: usize) -> Self {
        Self { sensors: None, actuators: Actuators::ideal(actuators) }
    }

    /// Whether this is the paper's loop (then the fixed-size kernel of
    /// [`crate::analysis::simulate::run`] runs it).
    pub fn is_ideal(&self) -> bool {
        self.sensors.is_none() && self.actuators.force_limit_n.is_none() && self.actuators.lagged().is_empty()
    }

    /// The continuous model the gains, predictor and filter are designed on: `ss` with the
    /// actuator lags when the design accounts for them.
    pub fn design_space(&self, ss: &StateSpace) -> StateSpace {
        if self.actuators.design_for_dynamics { self.actuators.with_lag(ss) } else { ss.clone() }
    }
}

/// A true plant as the loop meets it: the structure with the actuator lags (states
/// [z; f of the lagged actuators]), discretised, and what its sensors read.
#[derive(Debug, Clone, PartialEq)]
pub struct TruePlant {
    /// Eq. (3) of the structure with the lags.
    pub continuous: StateSpace,
    /// Eq. (5) of the structure with the lags.
    pub discrete: Discrete,
    /// Floors n (the first 2n states are z).
    pub floors: usize,
    /// C, D, F of the sensors on this plant, when there are sensors.
    pub outputs: Option<OutputMatrices>,
    /// The fraction μ of a step of the true delay this plant is simulated with (a delay of
    /// no whole steps) and `discrete` with the input delayed by it (B₀, B₁,
    /// [`Discrete::with_input_fraction`]); `None` for whole steps ([`TruePlant::with_true_delay`]).
    pub fraction: Option<(Delay, Discrete)>,
}

impl TruePlant {
    /// The paper's loop on `discrete`, the discretisation of `continuous` (no lag, no
    /// sensors).
    pub fn ideal(continuous: StateSpace, discrete: Discrete) -> Self {
        let floors = discrete.a.nrows() / 2;
        Self { continuous, discrete, floors, outputs: None, fraction: None }
    }

    /// `model` with `hardware`'s lags, discretised with step `dt` (s).
    ///
    /// # Errors
    /// [`DiscretizeError`] as [`discretize`].
    pub fn new(model: &Model, hardware: &Hardware, dt: f64) -> Result<Self, DiscretizeError> {
        let ss = hardware.actuators.with_lag(&model.state_space());
        let floors = model.dofs();
        Ok(Self {
            discrete: discretize(&ss, dt)?,
            floors,
            outputs: hardware.sensors.as_ref().map(|s| output_matrices(&ss, floors, &s.outputs)),
            continuous: ss,
            fraction: None,
        })
    }

    /// [`TruePlant::new`], reusing `design`, the discretisation of `design_model` that a
    /// controller was built on, where `new` would compute the same matrices again: the same
    /// model at the same step, with neither lags nor sensors to add.
    ///
    /// # Errors
    /// As [`TruePlant::new`].
    pub fn new_or_reuse(
        model: &Model,
        hardware: &Hardware,
        dt: f64,
        design_model: &Model,
        design: &Discrete,
    ) -> Result<Self, DiscretizeError> {
        if model == design_model
            && dt == design.dt
            && hardware.sensors.is_none()
            && hardware.actuators.lagged().is_empty()
        {
            Ok(Self::ideal(model.state_space(), design.clone()))
        } else {
            Self::new(model, hardware, dt)
        }
    }
}

impl TruePlant {
    /// This plant simulated with the true delay `delay`: with its fraction of a step μ held
    /// in [`TruePlant::fraction`] (the loop's plant is then z_{k+1} = A z_k + B₀ v_k +
    /// B₁ v_{k−1} + E d_k, [`crate::structure::delay`]), the whole steps being the forces in
    /// flight ([`flight`]). A whole delay leaves the plant as it is.
    ///
    /// # Errors
    /// [`DiscretizeError`] if the fractional plant cannot be sampled.
    pub fn with_true_delay(self, delay: Delay) -> Result<Self, DiscretizeError> {
        if self.holds_fraction_of(delay) {
            return Ok(self);
        }
        if delay.is_whole() {
            return Ok(Self { fraction: None, ..self });
        }
        let sampled = self.discrete.with_input_fraction(&self.continuous, delay.fraction())?;
        Ok(Self { fraction: Some((delay.with_whole_steps(0), sampled)), ..self })
    }

    /// This plant simulated with the true delay `delay`: itself when it holds that delay's
    /// fraction of a step ([`TruePlant::holds_fraction_of`]), else a copy with it
    /// ([`TruePlant::with_true_delay`]), as a law with a fractional design delay needs on a
    /// plant that holds the fraction of another.
    ///
    /// # Errors
    /// [`DiscretizeError`] if the fractional plant cannot be sampled.
    pub fn for_true_delay(&self, delay: Delay) -> Result<Cow<'_, Self>, DiscretizeError> {
        if self.holds_fraction_of(delay) {
            Ok(Cow::Borrowed(self))
        } else {
            self.clone().with_true_delay(delay).map(Cow::Owned)
        }
    }

    /// Whether this plant is simulated with the fraction of a step of `delay`
    /// ([`TruePlant::with_true_delay`]; none for a whole delay).
    pub fn holds_fraction_of(&self, delay: Delay) -> bool {
        match &self.fraction {
            None => delay.is_whole(),
            Some((f, _)) => *f == delay.with_whole_steps(0),
        }
    }

    /// The discrete plant a simulation steps ([`TruePlant::with_true_delay`]): `discrete`
    /// with the fraction of a step of the true delay, or `discrete` itself.
    pub fn simulated(&self) -> &Discrete {
        self.fraction.as_ref().map_or(&self.discrete, |(_, d)| d)
    }

    /// `discrete` with the input delayed by the fraction of a step of `delay`
    /// ([`Discrete::for_delay`]): borrowed for a whole delay or the fraction this plant
    /// holds ([`TruePlant::with_true_delay`]), else sampled.
    ///
    /// # Errors
    /// [`DiscretizeError`] if the fractional plant cannot be sampled.
    pub fn sampled(&self, delay: Delay) -> Result<Cow<'_, Discrete>, DiscretizeError> {
        if self.holds_fraction_of(delay) {
            Ok(Cow::Borrowed(self.simulated()))
        } else {
            self.discrete.for_delay(&self.continuous, delay)
        }
    }

    /// Whether the sensors feel the force directly (accelerometers, on an actuator without
    /// lag): then the loop's plant holds the input of the previous step, which they read.
    pub fn holds_input(&self) -> bool {
        self.outputs.as_ref().is_some_and(|o| o.d.amax() > 0.0)
    }

    /// The plant the loop closes around when its true delay is `delay`: [`TruePlant::discrete`]
    /// with the input delayed by the delay's fraction of a step ([`Discrete::for_delay`])
    /// and, where the sensors feel the force ([`TruePlant::holds_input`]), one more state
    /// per actuator, the input applied in the step: [x; u_h]_{k+1} = [A x_k + B u_k + E d_k; u_k].
    /// With it, the sensors on that state: y_k = [C D] [x_k; u_{k−1}] + F d_k (no feedthrough).
    ///
    /// # Errors
    /// [`DiscretizeError`] if the fractional plant cannot be sampled.
    pub fn loop_plant(&self, delay: Delay) -> Result<(Cow<'_, Discrete>, Option<OutputMatrices>), DiscretizeError> {
        let discrete = self.sampled(delay)?;
        if !self.holds_input() {
            return Ok((discrete, self.outputs.clone()));
        }
        let (states, nc) = discrete.b.shape();
        let total = states + nc;
        let mut a = DMatrix::zeros(total, total);
        a.view_mut((0, 0), (states, states)).copy_from(&discrete.a);
        let mut b = DMatrix::zeros(total, nc);
        b.rows_mut(0, states).copy_from(&discrete.b);
        b.view_mut((states, 0), (nc, nc)).fill_with_identity();
        let mut e = DMatrix::zeros(total, 1);
        e.rows_mut(0, states).copy_from(&discrete.e);
        let b_previous = discrete.b_previous.as_ref().map(|b1| {
            let mut padded = DMatrix::zeros(total, nc);
            padded.rows_mut(0, states).copy_from(b1);
            padded
        });
        Ok((Cow::Owned(Discrete { a, b, b_previous, e, dt: discrete.dt }), self.loop_outputs()))
    }

    /// The sensors on the states of the loop plant ([`TruePlant::loop_plant`]): C, D, F
    /// themselves, or [C D], 0, F where the plant holds its previous input.
    pub fn loop_outputs(&self) -> Option<OutputMatrices> {
        let o = self.outputs.as_ref()?;
        if !self.holds_input() {
            return Some(o.clone());
        }
        let (p, (states, nc)) = (o.c.nrows(), self.discrete.b.shape());
        let mut c = DMatrix::zeros(p, states + nc);
        c.columns_mut(0, states).copy_from(&o.c);
        c.columns_mut(states, nc).copy_from(&o.d);
        Some(OutputMatrices { c, d: DMatrix::zeros(p, nc), f: o.f.clone() })
    }

    /// Number of states of the loop plant ([`TruePlant::loop_plant`]).
    pub fn loop_states(&self) -> usize {
        let (states, nc) = self.discrete.b.shape();
        states + if self.holds_input() { nc } else { 0 }
    }
}

/// A law as the loop runs it: on the measured state, or on a Kalman filter's estimate.
// One per loop, built once: the size difference of the variants costs nothing worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
pub enum LoopController {
    /// Reads the first `states` states of the plant exactly (z, and the lag states when
    /// the design includes them) and d_k.
    FullState(Controller),
    /// Reads the sensors.
    Estimated(EstimatedController),
}

impl LoopController {
    /// The law.
    pub fn controller(&self) -> &Controller {
        match self {
            Self::FullState(c) => c,
            Self::Estimated(c) => c.controller(),
        }
    }

    /// The law.
    pub fn law(&self) -> Law {
        self.controller().law()
    }

    /// Back to the state before the first step.
    pub fn reset(&mut self) {
        match self {
            Self::FullState(c) => c.reset(),
            Self::Estimated(c) => c.reset(),
        }
    }

    /// The controller as an LTI system on the states of `plant`'s loop plant
    /// ([`TruePlant::loop_plant`], sensors `outputs` on it) and d_k, and how the sensors'
    /// noise enters it (no columns without sensors).
    pub fn realization_with_noise(&self, outputs: Option<&OutputMatrices>, states: usize) -> NoisyRealization {
        match self {
            Self::Estimated(c) => c.realization_with_noise(outputs.expect("a plant with sensors")),
            Self::FullState(c) => {
                // It reads the first `read` states of the plant; the others (lags the design
                // does not know) it does not see.
                let mut r = c.realization();
                let read = c.states();
                let widen = |m: &DMatrix<f64>| {
                    let mut w = DMatrix::zeros(m.nrows(), states);
                    w.columns_mut(0, read).copy_from(m);
                    w
                };
                r.b_z = widen(&r.b_z);
                r.d_z = widen(&r.d_z);
                let (dim, nc) = (r.a.nrows(), r.c.nrows());
                NoisyRealization { realization: r, noise_b: DMatrix::zeros(dim, 0), noise_d: DMatrix::zeros(nc, 0) }
            }
        }
    }

    /// The loop on `plant` whose true delay is `actual` as x_{k+1} = Φ x_k + Γ d_k, with
    /// x = [loop plant state ([`TruePlant::loop_plant`]); controller state; forces in flight
    /// when `actual` is not the design delay; the force of the previous step with a fraction
    /// of a step]: exact with sensors, filter, lags and a true delay of its own; with a force
    /// limit it is the unsaturated loop.
    ///
    /// # Errors
    /// [`DiscretizeError`] if the fractional plant cannot be sampled.
    pub fn closed_loop(&self, plant: &TruePlant, actual: Delay) -> Result<ClosedLoop, DiscretizeError> {
        let (discrete, outputs) = plant.loop_plant(actual)?;
        let r = self.realization_with_noise(outputs.as_ref(), plant.loop_states()).realization;
        Ok(r.close(&discrete, flight(self.law(), actual)))
    }
}

/// The forces in flight of `law` on a plant whose delay is `actual`: `None` for the design
/// delay (the law's own delay line is the loop's), else the whole steps of the true delay
/// (the fraction is the plant's, [`Discrete::for_delay`]).
pub fn flight(law: Law, actual: Delay) -> Option<usize> {
    (actual != law.delay).then_some(actual.whole_steps())
}
