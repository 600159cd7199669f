//! The loop as built on fixed sizes (issue 28 §3): `hardware_run::run` takes a fixed-size
//! loop for the Table 1 structure with sensors and a Kalman filter, and gives, bit for bit,
//! what the dynamic loop (`run_dynamic`) gives, over El Centro for several laws, sensor sets
//! and options (history, a true delay of its own, a run that ends unstable).

use std::path::Path;

use mpolc_core::analysis::hardware_run::{
    FIXED_ESTIMATED_SIZES, MAX_FIXED_FLOORS_ESTIMATED, run, run_dynamic, runs_on_fixed_sizes,
};
use mpolc_core::analysis::metrics::{ResponseModel, actuator_force_factors};
use mpolc_core::analysis::simulate::RunOptions;
use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains};
use mpolc_core::control::gains::{molc_gains, olc_gains};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::actuator::Actuators;
use mpolc_core::devices::assembly::{Hardware, LoopController, SensorSet, TruePlant};
use mpolc_core::devices::estimator::{EstimatedController, EstimatorError};
use mpolc_core::devices::sensors::Output;
use mpolc_core::ground::record::{read_record, resample};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::energy_weight;
use nalgebra::DMatrix;

use crate::common::law;

fn elcentro() -> Vec<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/earthquakes/elcentro_1940_rsn6_180.txt");
    let rec = read_record(&path).unwrap();
    resample(&rec.acceleration, rec.dt, 0.01, 1.0).unwrap()
}

/// The laws compared: the ideal, delayed and predictive laws and a compensation.
const LAWS: [(Algorithm, usize, Compensation, Predictor); 8] = [
    (Algorithm::Olc, 0, Compensation::None, Predictor::Trapezoid),
    (Algorithm::Molc, 0, Compensation::None, Predictor::Trapezoid),
    (Algorithm::Olc, 10, Compensation::None, Predictor::Trapezoid),
    (Algorithm::Olc, 30, Compensation::Predictive, Predictor::Trapezoid),
    (Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid),
    (Algorithm::Molc, 30, Compensation::Predictive, Predictor::Trapezoid),
    (Algorithm::Molc, 30, Compensation::Predictive, Predictor::Zoh),
    (Algorithm::Olc, 10, Compensation::Smith, Predictor::Trapezoid),
];

#[test]
fn an_estimator_given_floors_that_do_not_fit_the_model_or_its_sensors_is_refused() {
    // The output rows of a floor are read from the model's states by the floors given: the
    // budget bench passed 3 for its 20- and 50-storey buildings, and got a filter of other
    // states without an error (its MOLC loops as built diverged).
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let outputs = ["absolute-acceleration:3", "ground-acceleration"].map(|o| Output::parse(o, 3).unwrap()).to_vec();
    let sensors = SensorSet { outputs, noise_rms: vec![0.05; 2], seed: 3, ground_noise_rms: 1.0 };
    assert!(sensors.estimator(&ss, &plant, 3).is_ok());
    for (floors, states) in [(2, 6), (4, 6)] {
        let e = sensors.estimator(&ss, &plant, floors).expect_err("floors that do not fit");
        assert_eq!(e, EstimatorError::Floors { floor: 3, floors, states }, "{e}");
        assert_eq!(e.key(), "outputs");
        let message = e.to_string();
        assert!(message.contains(&format!("up to 3, but the design model was given as {floors} floors (6 states)")));
    }
}

#[test]
fn the_fixed_size_loop_as_built_is_the_dynamic_one_bit_for_bit() {
    let ground = elcentro();
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let (q, r) = (energy_weight(&model), DMatrix::from_element(1, 1, 1488400.0));
    let (olc, molc) = (olc_gains(&plant.a, &plant.b, &q, &r).unwrap(), molc_gains(&plant.a, &plant.b, &q, &r).unwrap());
    let responses = ResponseModel::new(&model, &ss);
    let accelerometers = ["absolute-acceleration:1", "absolute-acceleration:2", "absolute-acceleration:3"];
    let (mut compared, mut saturated, mut unstable) = (0, 0, 0);
    // With the ground sensor (the law reads its ỹ) and without (the law reads ŵ_k).
    for with_ground in [true, false] {
        let mut names = accelerometers.to_vec();
        names.extend(with_ground.then_some("ground-acceleration"));
        let outputs: Vec<Output> = names.iter().map(|o| Output::parse(o, 3).unwrap()).collect();
        let p = outputs.len();
        assert!(FIXED_ESTIMATED_SIZES.contains(&(3, 1, p)));
        let sensors = SensorSet { outputs, noise_rms: vec![0.05; p], seed: 3, ground_noise_rms: 1.0 };
        let estimator = sensors.estimator(&ss, &plant, 3).unwrap();
        let actuators = Actuators::new(1, Some(vec![2000.0]), None, false).unwrap();
        let limits = actuators.input_limits(&actuator_force_factors(&model)).unwrap();
        let hardware = Hardware { sensors: Some(sensors), actuators };
        let true_plant = TruePlant::new(&model, &hardware, 0.01).unwrap();
        for (algorithm, delay, compensation, predictor) in LAWS {
            let law = law(algorithm, delay, compensation, predictor);
            let gains = match algorithm {
                Algorithm::Olc => Gains::Olc(&olc),
                Algorithm::Molc => Gains::Molc(&molc),
            };
            let c = Controller::new(&ss, &plant, gains, law).unwrap().with_input_limits(&limits);
            let controller = LoopController::Estimated(EstimatedController::new(c, estimator.clone()));
            assert!(runs_on_fixed_sizes(&true_plant, &controller), "{law:?}, {p} sensors");
            // The last options end the run as unstable early (an entry of x above 1 cm or
            // 1 cm/s), so the early exit is compared too.
            for (bound, actual_delay, keep_history) in
                [(1e6, None, false), (1e6, None, true), (1e6, Some(delay + 2), true), (1e-2, None, true)]
            {
                let options = RunOptions { bound, actual_delay, keep_history };
                let fixed = run(&true_plant, &hardware, &responses, &ground, &controller, &options);
                let dynamic = run_dynamic(&true_plant, &hardware, &responses, &ground, &controller, &options);
                // Debug prints every f64 so that it reads back to the same bits (and −0 as −0).
                assert_eq!(format!("{fixed:?}"), format!("{dynamic:?}"), "{law:?}, {p} sensors, {options:?}");
                assert!(fixed.run.steps > 0 && fixed.run.peak_state > 0.0);
                saturated += usize::from(fixed.saturation_percent.as_ref().unwrap()[0] > 0.0);
                unstable += usize::from(fixed.run.steps < ground.len());
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 64);
    assert!(saturated > 0 && unstable >= 16, "{saturated} runs reached the force limit, {unstable} ended unstable");
}

#[test]
fn a_lag_state_or_other_sizes_run_on_dynamic_matrices() {
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let molc = molc_gains(&plant.a, &plant.b, &energy_weight(&model), &DMatrix::from_element(1, 1, 1488400.0)).unwrap();
    let law = law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid);
    let c = Controller::new(&ss, &plant, Gains::Molc(&molc), law).unwrap();
    let outputs: Vec<Output> = ["displacement:3", "velocity:3"].iter().map(|o| Output::parse(o, 3).unwrap()).collect();
    let sensors = SensorSet { outputs, noise_rms: vec![1e-4; 2], seed: 1, ground_noise_rms: 1.0 };
    let estimated = EstimatedController::new(c.clone(), sensors.estimator(&ss, &plant, 3).unwrap());
    // Two sensors on three floors: no fixed size; the fixed controller of other sizes is refused.
    assert!(estimated.fixed::<6, 1, 2>().is_some());
    assert!(estimated.fixed::<6, 1, 3>().is_none() && estimated.fixed::<4, 1, 2>().is_none());
    let controller = LoopController::Estimated(estimated);
    for lag in [None, Some(vec![0.015])] {
        let hardware =
            Hardware { sensors: Some(sensors.clone()), actuators: Actuators::new(1, None, lag, false).unwrap() };
        let true_plant = TruePlant::new(&model, &hardware, 0.01).unwrap();
        assert!(!runs_on_fixed_sizes(&true_plant, &controller));
    }
    let hardware = Hardware { sensors: None, actuators: Actuators::new(1, Some(vec![2000.0]), None, false).unwrap() };
    let full_state = LoopController::FullState(c);
    assert!(!runs_on_fixed_sizes(&TruePlant::new(&model, &hardware, 0.01).unwrap(), &full_state));
}

#[test]
fn the_fixed_sizes_are_one_sensor_per_floor_with_or_without_the_ground_s() {
    let documented: Vec<_> = (1..=MAX_FIXED_FLOORS_ESTIMATED).flat_map(|n| [(n, 1, n), (n, 1, n + 1)]).collect();
    assert_eq!(FIXED_ESTIMATED_SIZES, documented.as_slice());
}

/// Without a bound (∞), a loop as built that grows ends as unstable once a state passes
/// `DIVERGED` (10¹⁵⁰), on fixed sizes and dynamic ones alike (as the paper's loop does,
/// tests/all/metrics.rs).
#[test]
fn a_loop_as_built_without_a_bound_that_grows_ends_unstable_past_the_ceiling() {
    use crate::common::{assert_stopped_past_the_ceiling, growing_table1_olc};
    use mpolc_core::analysis::history::Outcome;

    let ground = elcentro();
    let (model, plant, c) = growing_table1_olc();
    let ss = model.state_space();
    let names =
        ["absolute-acceleration:1", "absolute-acceleration:2", "absolute-acceleration:3", "ground-acceleration"];
    let outputs: Vec<Output> = names.iter().map(|o| Output::parse(o, 3).unwrap()).collect();
    let sensors = SensorSet { outputs, noise_rms: vec![0.05; 4], seed: 3, ground_noise_rms: 1.0 };
    let estimator = sensors.estimator(&ss, &plant, 3).unwrap();
    let controller = LoopController::Estimated(EstimatedController::new(c, estimator));
    // No force limit.
    let hardware = Hardware { sensors: Some(sensors), actuators: Actuators::new(1, None, None, false).unwrap() };
    let true_plant = TruePlant::new(&model, &hardware, 0.01).unwrap();
    assert!(runs_on_fixed_sizes(&true_plant, &controller));
    let responses = ResponseModel::new(&model, &ss);
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: true };
    let fixed = run(&true_plant, &hardware, &responses, &ground, &controller, &options);
    let dynamic = run_dynamic(&true_plant, &hardware, &responses, &ground, &controller, &options);
    assert_eq!(format!("{fixed:?}"), format!("{dynamic:?}"));
    let Outcome::Unstable { step } = fixed.run.outcome else { panic!("{:?}", fixed.run.outcome) };
    assert!(fixed.run.metrics.is_none());
    assert_stopped_past_the_ceiling(&fixed.run.history.unwrap().z, 6, step);
}
