//! A study's design, computed once: the discrete plant, the gains of each algorithm with
//! its weights, the loop's hardware and filter, and the controller of each law; and why a
//! study could not be designed or run ([`SuiteError`]).

use rayon::prelude::*;
use thiserror::Error;

use crate::analysis::metrics::actuator_force_factors;
use crate::analysis::simulate::SimulateError;
use crate::control::compensators::Synthesis;
use crate::control::controller::{Algorithm, Controller, ControllerError, Gains, Law};
use crate::control::gains::{GainError, MolcGains, OlcGains, molc_gains, olc_gains};
use crate::devices::assembly::{Hardware, LoopController};
use crate::devices::estimator::{EstimatedController, Estimator, EstimatorError};
use crate::numerics::expm::DiscretizeError;
use crate::structure::discretize::{Discrete, discretize};
use crate::structure::model::{Model, StateSpace};
use crate::study::config::{Study, Weights};

/// Why a study could not be run.
#[derive(Debug, Error)]
pub enum SuiteError {
    /// Discretisation failed.
    #[error(transparent)]
    Discretize(#[from] DiscretizeError),
    /// A gain could not be computed.
    #[error(transparent)]
    Gains(#[from] GainError),
    /// A controller could not be built.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// An input out of its limits (a record resampled to too many steps).
    #[error(transparent)]
    Input(#[from] crate::limits::Invalid),
    /// A controller does not fit the plant it is run on.
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    /// The Kalman filter could not be designed.
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    /// A map over an actuator lag the laws do not know, asked of a design that knows it.
    #[error(
        "the actuator-lag map (--true-lag) is over a lag the laws do not know: it needs [actuators] design-for-dynamics = false"
    )]
    LagDesignedFor,
    /// A loop could not be put in real Schur form for its frequency response.
    #[error(transparent)]
    Schur(#[from] crate::numerics::schur::SchurError),
}

/// Discrete plant and gains of a study, computed once.
#[derive(Debug, Clone)]
pub struct Design {
    /// Continuous matrices (Eq. 3).
    pub continuous: StateSpace,
    /// Discrete matrices (Eq. 6).
    pub discrete: Discrete,
    /// OLC gains, if the study runs OLC.
    pub olc: Option<OlcGains>,
    /// MOLC gains, if the study runs MOLC.
    pub molc: Option<MolcGains>,
    /// Sensors and actuators of the loop (the paper's ideal ones by default).
    pub hardware: Hardware,
    /// The Kalman filter, when the loop has sensors.
    pub estimator: Option<Estimator>,
    /// The actuators' force limits in units of u, if any.
    pub input_limits: Option<Vec<f64>>,
    /// Each algorithm's weights (Q padded to the design states), which the compensations
    /// `augmented`, `pade` and `thiran` design their own LQR with.
    pub weights: Vec<(Algorithm, Weights)>,
    /// Order of the Padé approximation of `pade` (`[control] pade-order`).
    pub pade_order: usize,
}

impl Design {
    /// Discretises the study's model and computes the gains of each of its algorithms with
    /// that algorithm's weights.
    ///
    /// # Errors
    /// [`SuiteError`] if discretisation or a Riccati equation fails.
    pub fn new(study: &Study) -> Result<Self, SuiteError> {
        Self::built(&study.model, study.dt, &study.algorithms, &study.hardware, study.pade_order)
    }

    /// The design of `algorithms` (with their weights) for `model` sampled with `dt` (s),
    /// run by `hardware` (the plant with the lags when the design accounts for them, the
    /// Kalman filter of its sensors, its force limits), `pade` the order of `pade`.
    ///
    /// # Errors
    /// [`SuiteError`] if discretisation, a Riccati equation or the filter fails.
    pub fn built(
        model: &Model,
        dt: f64,
        algorithms: &[(Algorithm, Weights)],
        hardware: &Hardware,
        pade: usize,
    ) -> Result<Self, SuiteError> {
        let continuous = hardware.design_space(&model.state_space());
        let discrete = discretize(&continuous, dt)?;
        // Lag states the design includes carry no weight: Q penalises the structure only.
        let states = continuous.a.nrows();
        let algorithms: Vec<(Algorithm, Weights)> = algorithms
            .iter()
            .map(|(a, w)| {
                let mut q = nalgebra::DMatrix::zeros(states, states);
                q.view_mut((0, 0), w.q.shape()).copy_from(&w.q);
                (*a, Weights { q, r: w.r.clone() })
            })
            .collect();
        let mut design = Self::with_weights(continuous, discrete, &algorithms)?;
        design.pade_order = pade;
        let estimator = hardware
            .sensors
            .as_ref()
            .map(|s| s.estimator(&design.continuous, &design.discrete, model.dofs()))
            .transpose()?;
        Ok(design.with_hardware(model, hardware.clone(), estimator))
    }

    /// The design run by `hardware`, its law fed by `estimator` (the Kalman filter of
    /// `hardware`'s sensors, designed on this plant) when there are sensors: the actuators'
    /// force limits become [`Design::input_limits`] by `model`'s force factors.
    pub fn with_hardware(self, model: &Model, hardware: Hardware, estimator: Option<Estimator>) -> Self {
        let input_limits = hardware.actuators.input_limits(&actuator_force_factors(model));
        Self { hardware, estimator, input_limits, ..self }
    }

    /// The gains of each algorithm with its weights, for a plant already discretised.
    ///
    /// # Errors
    /// [`SuiteError`] if a Riccati equation fails.
    pub fn with_weights(
        continuous: StateSpace,
        discrete: Discrete,
        algorithms: &[(Algorithm, crate::study::config::Weights)],
    ) -> Result<Self, SuiteError> {
        // The algorithms' Riccati equations are independent: solved in parallel, then taken
        // in order as a loop would (the first error; a repeated algorithm's last gains).
        type Solved = Result<(Option<OlcGains>, Option<MolcGains>), GainError>;
        let solved: Vec<Solved> = algorithms
            .par_iter()
            .map(|(alg, w)| match alg {
                Algorithm::Olc => olc_gains(&discrete.a, &discrete.b, &w.q, &w.r).map(|g| (Some(g), None)),
                Algorithm::Molc => molc_gains(&discrete.a, &discrete.b, &w.q, &w.r).map(|g| (None, Some(g))),
            })
            .collect();
        let (mut olc, mut molc) = (None, None);
        for gains in solved {
            match gains? {
                (Some(g), _) => olc = Some(g),
                (None, g) => molc = g,
            }
        }
        let actuators = discrete.b.ncols();
        Ok(Self {
            continuous,
            discrete,
            olc,
            molc,
            hardware: Hardware::ideal(actuators),
            estimator: None,
            input_limits: None,
            weights: algorithms.to_vec(),
            pade_order: crate::study::config::DEFAULT_PADE_ORDER,
        })
    }

    /// A controller for `law`.
    ///
    /// # Errors
    /// [`SuiteError`] if the design has no gains for the law's algorithm or the predictor
    /// cannot be built.
    pub fn controller(&self, law: Law) -> Result<Controller, SuiteError> {
        let gains = match law.algorithm {
            Algorithm::Olc => self.olc.as_ref().map(Gains::Olc),
            Algorithm::Molc => self.molc.as_ref().map(Gains::Molc),
        };
        let gains = gains.ok_or(ControllerError::AlgorithmMismatch { law: law.algorithm.as_str(), gains: "no" })?;
        let synthesis = self.weights.iter().rev().find(|(a, _)| *a == law.algorithm).map(|(_, w)| Synthesis {
            q: &w.q,
            r: &w.r,
            pade_order: self.pade_order,
        });
        Ok(Controller::designed(&self.continuous, &self.discrete, gains, law, synthesis.as_ref())?)
    }

    /// The controller for `law` as the loop runs it: with the actuators' force limits, and
    /// fed by the Kalman filter when there are sensors (its prediction with the design
    /// delay's fraction of a step, [`Estimator::with_input_fraction`]).
    ///
    /// # Errors
    /// As [`Design::controller`], or [`SuiteError::Discretize`] if the filter's fractional
    /// plant cannot be sampled.
    pub fn loop_controller(&self, law: Law) -> Result<LoopController, SuiteError> {
        let mut c = self.controller(law)?;
        if let Some(l) = &self.input_limits {
            c = c.with_input_limits(l);
        }
        Ok(match &self.estimator {
            Some(e) => {
                let filter = e.with_input_fraction(&self.continuous, law.delay.fraction())?;
                LoopController::Estimated(EstimatedController::new(c, filter))
            }
            None => LoopController::FullState(c),
        })
    }
}
