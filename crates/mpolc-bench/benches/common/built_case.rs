//! The case of the `built` bench and of `examples/steps.rs`: the Table 1 structure with an
//! accelerometer on each floor and one on the ground (seeded noise), their Kalman filter and
//! a force limit of 5 kN, over El Centro repeated to a number of steps.

use mpolc_core::analysis::hardware_run::{self, HardwareRun};
use mpolc_core::analysis::metrics::{ResponseModel, actuator_force_factors};
use mpolc_core::analysis::simulate::{self, RunOptions};
use mpolc_core::control::controller::{Algorithm, Compensation, Law, Precision};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{Hardware, LoopController, TruePlant};
use mpolc_core::devices::estimator::{EstimatedController, Estimator};
use mpolc_core::devices::sensors::Noise;

use crate::common::{Design, accelerometers, controller, design, elcentro, law, mpolc, table1};

/// The laws timed: ideal OLC and MOLC (L = 0) and MPOLC (trapezoid) at L = 10 and 30.
pub fn laws() -> [(&'static str, Law); 4] {
    [
        ("olc_L0", law(Algorithm::Olc, 0, Compensation::None, Predictor::Trapezoid)),
        ("molc_L0", law(Algorithm::Molc, 0, Compensation::None, Predictor::Trapezoid)),
        ("mpolc_trapezoid_L10", mpolc(10)),
        ("mpolc_trapezoid_L30", mpolc(30)),
    ]
}

/// Everything a run of the case needs (module docs).
pub struct BuiltCase {
    pub ground: Vec<f64>,
    design: Design,
    responses: ResponseModel,
    hardware: Hardware,
    plant: TruePlant,
    estimator: Estimator,
    limits: Vec<f64>,
    options: RunOptions,
}

impl BuiltCase {
    /// The case over `steps` steps of El Centro, repeated.
    pub fn new(steps: usize) -> Self {
        let ground: Vec<f64> = elcentro().into_iter().cycle().take(steps).collect();
        let (model, q, r) = table1();
        let design = design(&model, &q, &r);
        let responses = ResponseModel::new(&model, &design.continuous);
        let (hardware, estimator, plant) = accelerometers(&model, &design, Some(5000.0));
        let limits = hardware.actuators.input_limits(&actuator_force_factors(&model)).expect("a force limit");
        let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
        Self { ground, design, responses, hardware, plant, estimator, limits, options }
    }

    /// The loop as built's controller of `law`: the Kalman filter in front of it, clipped.
    pub fn built_controller(&self, law: Law) -> LoopController {
        let ideal = controller(&self.design, law);
        LoopController::Estimated(EstimatedController::new(
            ideal.with_input_limits(&self.limits),
            self.estimator.clone(),
        ))
    }

    /// The ideal loop's run of `law` (`simulate::run`, full state): the top floor's RMS.
    pub fn ideal(&self, law: Law, ground: &[f64]) -> Option<f64> {
        let ideal = controller(&self.design, law);
        let run = simulate::run(&self.design.discrete, &self.responses, ground, Some(&ideal), &self.options);
        run.expect("sizes fit").metrics.map(|m| m.rms_top_displacement_m())
    }

    /// A run of the loop as built with `runner` (`hardware_run::run` or `run_dynamic`).
    pub fn built(&self, runner: Runner, built: &LoopController, ground: &[f64]) -> Option<f64> {
        let run = runner(&self.plant, &self.hardware, &self.responses, ground, built, &self.options);
        assert_eq!(run.run.steps, ground.len(), "the loop as built diverged");
        run.run.metrics.map(|m| m.rms_top_displacement_m())
    }

    /// FLOPs per step of the ideal loop of `law` and of its loop as built, counted as the C
    /// export counts them (a multiplication and an addition per matrix entry): the law
    /// (`Controller::c_source`), or the law behind its Kalman filter
    /// (`EstimatedController::c_source`), and the plant x_{k+1} = A x + B u + E d; as built also
    /// the sensors y = C x + D u_{k−1} + F d + v. The metrics, the same in both loops, are
    /// not counted.
    pub fn flops(&self, law: Law) -> (usize, usize) {
        let (s, c) = self.design.discrete.b.shape();
        let p = self.hardware.sensors.as_ref().expect("sensors").noise_rms.len();
        let plant = 2 * (s * s + s * c + s);
        let sensors = 2 * (p * s + p * c + p) + p;
        let ideal = controller(&self.design, law).c_source("flops", Precision::Double).flops_per_step;
        let LoopController::Estimated(built) = self.built_controller(law) else { unreachable!("estimated") };
        (ideal + plant, built.c_source("flops", Precision::Double).flops_per_step + plant + sensors)
    }

    /// The sensors' seeded noise alone over `steps` steps: `Noise::add_to` on the 4 readings.
    pub fn noise(&self, steps: usize) -> f64 {
        let rms = &self.hardware.sensors.as_ref().expect("sensors").noise_rms;
        let mut noise = Noise::new(rms, 3);
        let mut y = [0.0; 4];
        for _ in 0..steps {
            noise.add_to(std::hint::black_box(&mut y));
        }
        y[0]
    }
}

/// `hardware_run::run` or `hardware_run::run_dynamic`.
pub type Runner = fn(&TruePlant, &Hardware, &ResponseModel, &[f64], &LoopController, &RunOptions) -> HardwareRun;

/// The fixed-size loop as built and the dynamic one, by name.
pub const RUNNERS: [(&str, Runner); 2] = [("built", hardware_run::run), ("built_dynamic", hardware_run::run_dynamic)];
