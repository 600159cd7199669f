//! The loop as it can be built: sensors with noise and a Kalman filter in place of the
//! measured state, actuators that saturate and lag. [`run`] simulates it, and
//! [`LoopController::closed_loop`] gives its exact linear loop (estimator and actuator
//! states included; the unsaturated loop when there is a force limit).

use nalgebra::{DMatrix, DVector};

use crate::actuator::Actuators;
use crate::controller::{ClosedLoop, Controller, Law, Realization};
use crate::discretize::{Discrete, DiscretizeError, discretize};
use crate::estimator::{EstimatedController, Estimator, EstimatorError};
use crate::metrics::{Accumulator, ResponseModel};
use crate::model::{Model, StateSpace};
use crate::sensors::{Noise, Output, OutputMatrices, output_matrices};
use crate::simulate::{Outcome, Run, RunOptions, Simulation};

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
    /// [`EstimatorError`] as [`Estimator::design`].
    pub fn estimator(
        &self,
        continuous: &StateSpace,
        discrete: &Discrete,
        floors: usize,
    ) -> Result<Estimator, EstimatorError> {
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
    /// [`crate::simulate::run`] runs it).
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
    /// Eq. (5) of the structure with the lags.
    pub discrete: Discrete,
    /// Floors n (the first 2n states are z).
    pub floors: usize,
    /// C, D, F of the sensors on this plant, when there are sensors.
    pub outputs: Option<OutputMatrices>,
}

impl TruePlant {
    /// The paper's loop on `discrete` (no lag, no sensors).
    pub fn ideal(discrete: Discrete) -> Self {
        let floors = discrete.a.nrows() / 2;
        Self { discrete, floors, outputs: None }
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
            Ok(Self::ideal(design.clone()))
        } else {
            Self::new(model, hardware, dt)
        }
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

    /// The controller as an LTI system on the states x and ground acceleration d of `plant`.
    pub fn realization(&self, plant: &TruePlant) -> Realization {
        match self {
            Self::Estimated(c) => c.realization(plant.outputs.as_ref().expect("a plant with sensors")),
            Self::FullState(c) => {
                // It reads the first `read` states of the plant; the others (lags the design
                // does not know) it does not see.
                let mut r = c.realization();
                let (read, states) = (c.states(), plant.discrete.a.nrows());
                let widen = |m: &DMatrix<f64>| {
                    let mut w = DMatrix::zeros(m.nrows(), states);
                    w.columns_mut(0, read).copy_from(m);
                    w
                };
                r.b_z = widen(&r.b_z);
                r.d_z = widen(&r.d_z);
                r
            }
        }
    }

    /// The loop on `plant` at the design delay as x_{k+1} = Φ x_k + Γ d_k, with
    /// x = [plant state; controller state]: exact with sensors, filter and lags; with a
    /// force limit it is the unsaturated loop.
    pub fn closed_loop(&self, plant: &TruePlant) -> ClosedLoop {
        self.realization(plant).close(&plant.discrete, None)
    }
}

/// The result of [`run`]: the run and, with force limits, the share of steps each
/// actuator spent at its limit (%).
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareRun {
    /// As [`crate::simulate::run`] gives it; metrics from the structure's states and the
    /// force each actuator delivers.
    pub run: Run,
    /// Per actuator, % of the simulated steps whose applied force is at the limit.
    pub saturation_percent: Option<Vec<f64>>,
}

/// Runs the loop of `controller` on `plant` over `ground` (m/s² per control step) from
/// rest: at every step the sensors' reading (with seeded noise) or the state, the
/// controller's force (clipped to the limits), the lags, and the metrics of `responses`
/// accumulated in the loop. Dynamic sizes; `options.actual_delay` must be `None`.
pub fn run(
    plant: &TruePlant,
    hardware: &Hardware,
    responses: &ResponseModel,
    ground: &[f64],
    controller: &LoopController,
    options: &RunOptions,
) -> HardwareRun {
    assert!(options.actual_delay.is_none(), "a delay offset is not supported with sensors or actuator dynamics");
    let (states, nc) = plant.discrete.b.shape();
    let structure = 2 * plant.floors;
    let mut controller = controller.clone();
    match &mut controller {
        LoopController::FullState(c) => c.reset(),
        LoopController::Estimated(c) => c.reset(),
    }
    let mut noise = hardware.sensors.as_ref().map(|s| Noise::new(&s.noise_rms, s.seed));
    let p = plant.outputs.as_ref().map_or(0, |o| o.c.nrows());
    let limits = controller.controller().input_limits().map(<[f64]>::to_vec);
    // Whether the filter's D is the sensors' true D (no unmodelled lag), so that the
    // measurement less the force's feedthrough is what the filter removes itself.
    let same_feedthrough = match (&controller, &plant.outputs) {
        (LoopController::Estimated(c), Some(o)) => c.estimator().matrices.d == o.d,
        _ => true,
    };
    let (mut x, mut next) = (DVector::zeros(states), DVector::zeros(states));
    let (mut u, mut delivered) = (DVector::zeros(nc), DVector::zeros(nc));
    let mut z = DVector::zeros(structure);
    let mut y = DVector::zeros(p);
    let mut at_limit = vec![0usize; nc];
    let mut acc = Accumulator::dynamic(responses);
    let mut history = options.keep_history.then(|| Simulation {
        dt: plant.discrete.dt,
        states: structure,
        actuators: nc,
        z: Vec::with_capacity(ground.len() * structure),
        u: Vec::with_capacity(ground.len() * nc),
        ground: Vec::new(),
        outcome: Outcome::Stable,
    });
    let limit = options.bound.min(f64::MAX);
    let (mut peak, mut current) = (0.0f64, 0.0f64);
    let mut outcome = Outcome::Stable;
    let mut steps = ground.len();
    for (k, &d) in ground.iter().enumerate() {
        match &mut controller {
            LoopController::FullState(c) => u.copy_from_slice(c.step(&x.as_slice()[..c.states()], d)),
            LoopController::Estimated(c) => {
                let o = plant.outputs.as_ref().expect("a plant with sensors");
                // ỹ = C x + F d + v: the reading less the force's own feedthrough.
                y.gemv(1.0, &o.c, &x, 0.0);
                y.axpy(d, &o.f.column(0), 1.0);
                if let Some(n) = noise.as_mut() {
                    n.add_to(y.as_mut_slice());
                }
                let applied = if let Some(up) = c.controller().upcoming() {
                    u.copy_from_slice(up);
                    y.gemv(1.0, &o.d, &u, 1.0);
                    c.step(y.as_slice())
                } else if same_feedthrough {
                    c.step_corrected(y.as_slice())
                } else {
                    // An unmodelled lag: the true D is zero (the force is a state), so ỹ is y.
                    c.step(y.as_slice())
                };
                u.copy_from_slice(applied);
            }
        }
        if let Some(l) = &limits {
            for j in 0..nc {
                at_limit[j] += usize::from(u[j].abs() >= l[j] * (1.0 - 1e-12));
            }
        }
        hardware.actuators.delivered(structure, x.as_slice(), u.as_slice(), delivered.as_mut_slice());
        z.copy_from(&x.rows(0, structure));
        peak = peak.max(current);
        acc.add(&z, Some(&delivered), d);
        if let Some(h) = history.as_mut() {
            h.z.extend_from_slice(z.as_slice());
            h.u.extend_from_slice(delivered.as_slice());
        }
        next.gemv(1.0, &plant.discrete.a, &x, 0.0);
        next.gemv(1.0, &plant.discrete.b, &u, 1.0);
        next.axpy(d, &plant.discrete.e.column(0), 1.0);
        std::mem::swap(&mut x, &mut next);
        let mut inside = true;
        current = 0.0;
        for &v in x.iter() {
            inside &= v.abs() <= limit;
            current = current.max(v.abs());
        }
        if !inside {
            outcome = Outcome::Unstable { step: k + 1 };
            steps = k + 1;
            break;
        }
    }
    if let Some(h) = history.as_mut() {
        h.outcome = outcome;
        h.ground = ground[..steps].to_vec();
    }
    acc.flush();
    let metrics = if outcome == Outcome::Stable { acc.finish() } else { None };
    let saturation_percent = limits.map(|_| at_limit.iter().map(|&n| 100.0 * n as f64 / steps.max(1) as f64).collect());
    HardwareRun { run: Run { outcome, steps, peak_state: peak, metrics, history }, saturation_percent }
}
