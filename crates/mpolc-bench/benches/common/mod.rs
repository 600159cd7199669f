//! What the step benches share: the Table 1 structure, the El Centro record, the design of
//! a structure's gains and the controllers of its laws.

use std::path::Path;

use mpolc_core::control::compensators::Synthesis;
use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Delay, Gains, Law};
use mpolc_core::control::gains::{MolcGains, OlcGains, molc_gains, olc_gains};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::actuator::Actuators;
use mpolc_core::devices::assembly::{Hardware, SensorSet, TruePlant};
use mpolc_core::devices::estimator::Estimator;
use mpolc_core::devices::sensors::Output;
use mpolc_core::ground::record::{read_record, resample};
use mpolc_core::structure::discretize::{Discrete, discretize};
use mpolc_core::structure::model::{Model, StateSpace, TABLE1_TENDON_STIFFNESS};
use mpolc_core::study::config::energy_weight;
use nalgebra::DMatrix;

/// The control step (s).
pub const DT: f64 = 0.01;

/// The Table 1 structure in SI units (K, C of the paper ×100), one tendon actuator.
pub fn table1() -> (Model, DMatrix<f64>, DMatrix<f64>) {
    let model = Model::chung_tendon_3();
    let q = energy_weight(&model);
    let r = DMatrix::from_element(1, 1, 4.0 * TABLE1_TENDON_STIFFNESS);
    (model, q, r)
}

/// El Centro 1940 RSN6 180 resampled to Δt (m/s²).
pub fn elcentro() -> Vec<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/earthquakes/elcentro_1940_rsn6_180.txt");
    let rec = read_record(&path).unwrap_or_else(|e| panic!("{e}"));
    resample(&rec.acceleration, rec.dt, DT, 1.0).expect("El Centro at 0.01 s")
}

/// Everything a law needs: model pieces and both gains.
pub struct Design {
    /// Eq. (3).
    pub continuous: StateSpace,
    /// Eq. (5) at [`DT`].
    pub discrete: Discrete,
    /// K_ss (Eq. 10–12).
    pub olc: OlcGains,
    /// G₁, G₂ (Eq. 18–31).
    pub molc: MolcGains,
}

/// The discretisation at [`DT`] and both gains of `model` with weights `q`, `r`.
pub fn design(model: &Model, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Design {
    let continuous = model.state_space();
    let discrete = discretize(&continuous, DT).expect("discretize");
    let olc = olc_gains(&discrete.a, &discrete.b, q, r).expect("OLC gains");
    let molc = molc_gains(&discrete.a, &discrete.b, q, r).expect("MOLC gains");
    Design { continuous, discrete, olc, molc }
}

/// The controller of `law` on `d`.
pub fn controller(d: &Design, law: Law) -> Controller {
    designed(d, law, None)
}

/// The controller of `law` on `d`, with the weights (`synthesis`) that the compensations
/// `augmented`, `pade` and `thiran` design their LQR with.
pub fn designed(d: &Design, law: Law, synthesis: Option<&Synthesis<'_>>) -> Controller {
    let gains = match law.algorithm {
        Algorithm::Olc => Gains::Olc(&d.olc),
        Algorithm::Molc => Gains::Molc(&d.molc),
    };
    Controller::designed(&d.continuous, &d.discrete, gains, law, synthesis).expect("controller")
}

/// MPOLC (trapezoid) at `delay`, for the step-against-L groups.
pub fn mpolc(delay: usize) -> Law {
    law(Algorithm::Molc, delay, Compensation::Predictive, Predictor::Trapezoid)
}

/// A law with a whole-step delay.
pub fn law(algorithm: Algorithm, delay_steps: usize, compensation: Compensation, predictor: Predictor) -> Law {
    Law { algorithm, delay: Delay::steps(delay_steps), compensation, predictor }
}

/// The loop as built of the benches on `model`: an accelerometer on each floor and one on
/// the ground (noise RMS 0.05 and 0.02 m/s², seed 3), their Kalman filter designed on `d`,
/// one actuator limited to `force_limit` (N; `None`: unlimited) and the true plant at [`DT`].
pub fn accelerometers(model: &Model, d: &Design, force_limit: Option<f64>) -> (Hardware, Estimator, TruePlant) {
    let n = model.dofs();
    let mut names: Vec<String> = (1..=n).map(|i| format!("absolute-acceleration:{i}")).collect();
    names.push("ground-acceleration".into());
    let outputs = names.iter().map(|o| Output::parse(o, n).expect("an output")).collect();
    let mut noise_rms = vec![0.05; n];
    noise_rms.push(0.02);
    let sensors = SensorSet { outputs, noise_rms, seed: 3, ground_noise_rms: 1.0 };
    let estimator = sensors.estimator(&d.continuous, &d.discrete, n).expect("a Kalman filter");
    let actuators = Actuators::new(1, force_limit.map(|f| vec![f]), None, false).expect("actuators");
    let hardware = Hardware { sensors: Some(sensors), actuators };
    let plant = TruePlant::new(model, &hardware, DT).expect("the true plant");
    (hardware, estimator, plant)
}
