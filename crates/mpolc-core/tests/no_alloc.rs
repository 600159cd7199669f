//! The real-time step never touches the heap: a counting global allocator watches
//! `Controller::step` for every law over 2·10⁴ steps, and `simulate::run` (controller,
//! plant and metrics, fixed-size and dynamic loops, with and without histories) allocates
//! as often for 10³ steps as for 5·10⁴; so does the loop as built (Kalman estimator, force
//! limit, actuator lag), on its fixed-size loop and on the dynamic one, and the fixed-size
//! estimated controller's step allocates nothing. (Its own test binary, so no other test's allocations are counted.)

// A global allocator can only be written with `unsafe`.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use mpolc_core::control::compensators::Synthesis;
use mpolc_core::control::controller::Delay;
use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains, Law};
use mpolc_core::control::gains::{molc_gains, olc_gains};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::energy_weight;
use nalgebra::DMatrix;

struct Counting;

thread_local! {
    /// Allocations made by this thread (other test threads of the harness allocate too).
    static THREAD_ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Counts an allocation of the calling thread.
fn count() {
    // `try_with`: a thread being torn down has no thread-local left to count in.
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// The allocations of the calling thread so far.
fn allocations() -> usize {
    THREAD_ALLOCATIONS.with(Cell::get)
}

// SAFETY: every call is forwarded unchanged to the system allocator; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_step_does_not_allocate() {
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let q = energy_weight(&model);
    let r = DMatrix::from_element(1, 1, 1488400.0);
    let olc = olc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let molc = molc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let laws = [
        (0, Compensation::None, Predictor::Trapezoid),
        (30, Compensation::None, Predictor::Trapezoid),
        (30, Compensation::Predictive, Predictor::Trapezoid),
        (30, Compensation::Predictive, Predictor::Zoh),
    ];
    // The counter is live: a heap allocation is seen.
    let before = allocations();
    drop(std::hint::black_box(vec![1u8; 16]));
    assert!(allocations() > before, "counting allocator is not installed");
    let mut checked = 0;
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        let gains = match algorithm {
            Algorithm::Olc => Gains::Olc(&olc),
            Algorithm::Molc => Gains::Molc(&molc),
        };
        for (delay_steps, compensation, predictor) in laws {
            let law = Law { algorithm, delay: Delay::steps(delay_steps), compensation, predictor };
            let mut controller = Controller::new(&ss, &plant, gains, law).unwrap();
            let mut z = [0.0; 6];
            let before = allocations();
            let mut sum = 0.0;
            for step in 0..20_000 {
                let d = ((step as f64) * 0.37).sin();
                z[step % 6] = 1e-3 * d;
                sum += controller.step(&z, d)[0];
            }
            let after = allocations();
            assert!(sum.is_finite());
            assert_eq!(after - before, 0, "{law:?} allocated {} times in 20000 steps", after - before);
            // The fixed-size controller, and a sweep's plant update on stack matrices.
            let mut fixed = controller.fixed::<6, 1>().unwrap();
            let a = nalgebra::SMatrix::<f64, 6, 6>::from_iterator(plant.a.iter().copied());
            let b = nalgebra::SVector::<f64, 6>::from_iterator(plant.b.iter().copied());
            let mut zf = nalgebra::SVector::<f64, 6>::zeros();
            let before = allocations();
            for step in 0..20_000 {
                let d = ((step as f64) * 0.37).sin();
                let u = fixed.step(zf.as_slice(), d)[0];
                zf = a * zf * 0.5 + b * (u * 1e-9);
            }
            assert_eq!(allocations() - before, 0, "{law:?} fixed-size step allocated");
            checked += 1;
        }
    }
    assert_eq!(checked, 8);

    // The sweep path, `simulate`: its allocations (history buffers sized up front) do not
    // grow with the number of steps.
    let law = Law {
        algorithm: Algorithm::Molc,
        delay: Delay::steps(30),
        compensation: Compensation::Predictive,
        predictor: Predictor::Trapezoid,
    };
    let mut controller = Controller::new(&ss, &plant, Gains::Molc(&molc), law).unwrap();
    let mut count = |steps: usize| {
        let ground: Vec<f64> = (0..steps).map(|k| (k as f64 * 0.1).sin()).collect();
        controller.reset();
        let before = allocations();
        let sim = mpolc_core::analysis::simulate::simulate(&plant, &ground, Some(&mut controller), f64::INFINITY);
        let n = allocations() - before;
        assert_eq!(sim.steps(), steps);
        n
    };
    let (short, long) = (count(1_000), count(50_000));
    assert_eq!(short, long, "simulate allocates per step ({short} allocations for 1000 steps, {long} for 50000)");
}

#[test]
fn compensated_step_does_not_allocate() {
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let q = energy_weight(&model);
    let r = DMatrix::from_element(1, 1, 1488400.0);
    let olc = olc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let molc = molc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let synthesis = Synthesis { q: &q, r: &r, pade_order: 3 };
    let laws = [
        (Algorithm::Olc, Compensation::Smith),
        (Algorithm::Molc, Compensation::Smith),
        (Algorithm::Olc, Compensation::LatencyGain),
        (Algorithm::Olc, Compensation::Augmented),
        (Algorithm::Olc, Compensation::Pade),
        (Algorithm::Olc, Compensation::Thiran),
    ];
    let mut checked = 0;
    for (algorithm, compensation) in laws {
        let gains = match algorithm {
            Algorithm::Olc => Gains::Olc(&olc),
            Algorithm::Molc => Gains::Molc(&molc),
        };
        for delay in [Delay::steps(30), Delay::in_steps(3.5, 0.01).unwrap(), Delay::in_steps(0.4, 0.01).unwrap()] {
            let law = Law { algorithm, delay, compensation, predictor: Predictor::Trapezoid };
            let controller = Controller::designed(&ss, &plant, gains, law, Some(&synthesis)).unwrap();
            let mut limited = controller.clone().with_input_limits(&[1e-4]);
            let mut fixed = controller.fixed::<6, 1>().unwrap();
            let mut controller = controller;
            let mut z = [0.0; 6];
            let before = allocations();
            let mut sum = 0.0;
            for step in 0..20_000 {
                let d = ((step as f64) * 0.37).sin();
                z[step % 6] = 1e-3 * d;
                sum += controller.step(&z, d)[0] + fixed.step(&z, d)[0] + limited.step(&z, d)[0];
                sum += controller.try_step(&z, d).map_or(0.0, |u| u[0]);
            }
            let after = allocations();
            // Driven open loop, a law with internal dynamics of its own (MOLC's integrator,
            // the Smith predictor's models) may grow without bound: only the count matters.
            std::hint::black_box(sum);
            assert_eq!(after - before, 0, "{law:?} allocated {} times", after - before);
            checked += 1;
        }
    }
    assert_eq!(checked, 18);
}

/// An n-storey shear building with one actuator on the first floor (weights as Table 1).
fn shear_building(n: usize) -> (Model, DMatrix<f64>, DMatrix<f64>) {
    let k = 2e6;
    let stiffness = DMatrix::from_fn(n, n, |i, j| match i.abs_diff(j) {
        0 if i + 1 == n => k,
        0 => 2.0 * k,
        1 => -k,
        _ => 0.0,
    });
    let mass = DMatrix::from_diagonal_element(n, n, 1000.0);
    let damping = &stiffness * 1e-3;
    let b1 = DMatrix::from_fn(n, 1, |i, _| if i == 0 { k } else { 0.0 });
    let e1 = -&mass * DMatrix::from_element(n, 1, 1.0);
    let model = Model::new(mass, damping, stiffness, b1, e1).unwrap();
    let q = energy_weight(&model);
    (model, q, DMatrix::from_element(1, 1, k))
}

#[test]
fn simulate_run_does_not_allocate_per_step() {
    use mpolc_core::analysis::metrics::ResponseModel;
    use mpolc_core::analysis::simulate::{RunOptions, run};
    let table1 = {
        let model = Model::chung_tendon_3();
        let q = energy_weight(&model);
        (model, q, DMatrix::from_element(1, 1, 1488400.0))
    };
    // Table 1 runs on the fixed-size loop (3 floors, 1 actuator), 12 storeys on the dynamic one.
    for (model, q, r) in [table1, shear_building(12)] {
        let ss = model.state_space();
        let plant = discretize(&ss, 0.01).unwrap();
        let responses = ResponseModel::new(&model, &ss);
        let molc = molc_gains(&plant.a, &plant.b, &q, &r).unwrap();
        let law = Law {
            algorithm: Algorithm::Molc,
            delay: Delay::steps(30),
            compensation: Compensation::Predictive,
            predictor: Predictor::Zoh,
        };
        let controller = Controller::new(&ss, &plant, Gains::Molc(&molc), law).unwrap();
        for (controlled, keep_history, actual_delay) in
            [(true, false, None), (false, false, None), (true, true, None), (true, false, Some(30))]
        {
            let count = |steps: usize| {
                let ground: Vec<f64> = (0..steps).map(|k| (k as f64 * 0.1).sin()).collect();
                let options = RunOptions { bound: f64::INFINITY, actual_delay, keep_history };
                let before = allocations();
                let result = run(&plant, &responses, &ground, controlled.then_some(&controller), &options).unwrap();
                let n = allocations() - before;
                assert_eq!(result.steps, steps);
                assert!(result.metrics.is_some());
                n
            };
            let (short, long) = (count(1_000), count(50_000));
            assert_eq!(
                short,
                long,
                "{} dofs, controlled {controlled}, history {keep_history}: {short} allocations for 1000 steps, \
                 {long} for 50000",
                model.dofs()
            );
        }
    }
}

#[test]
fn the_loop_as_built_does_not_allocate_per_step() {
    use mpolc_core::analysis::metrics::{ResponseModel, actuator_force_factors};
    use mpolc_core::analysis::simulate::RunOptions;
    use mpolc_core::devices::actuator::Actuators;
    use mpolc_core::devices::estimator::EstimatedController;
    use mpolc_core::devices::sensors::Output;
    use mpolc_core::{
        analysis::hardware_run::{run, runs_on_fixed_sizes},
        devices::assembly::{Hardware, LoopController, SensorSet, TruePlant},
    };
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let molc = molc_gains(&plant.a, &plant.b, &energy_weight(&model), &DMatrix::from_element(1, 1, 1488400.0)).unwrap();
    let outputs: Vec<Output> =
        ["absolute-acceleration:1", "absolute-acceleration:2", "absolute-acceleration:3", "ground-acceleration"]
            .iter()
            .map(|o| Output::parse(o, 3).unwrap())
            .collect();
    let sensors = SensorSet { outputs, noise_rms: vec![0.05; 4], seed: 3, ground_noise_rms: 1.0 };
    let estimator = sensors.estimator(&ss, &plant, 3).unwrap();
    let actuators = Actuators::new(1, Some(vec![5000.0]), Some(vec![0.015]), false).unwrap();
    let limits = actuators.input_limits(&actuator_force_factors(&model)).unwrap();
    let unlagged = Hardware {
        sensors: Some(sensors.clone()),
        actuators: Actuators::new(1, Some(vec![5000.0]), None, false).unwrap(),
    };
    let hardware = Hardware { sensors: Some(sensors), actuators };
    let true_plant = TruePlant::new(&model, &hardware, 0.01).unwrap();
    let unlagged_plant = TruePlant::new(&model, &unlagged, 0.01).unwrap();
    let responses = ResponseModel::new(&model, &ss);
    for (delay_steps, compensation) in [(0, Compensation::None), (20, Compensation::Predictive)] {
        let law = Law {
            algorithm: Algorithm::Molc,
            delay: Delay::steps(delay_steps),
            compensation,
            predictor: Predictor::Trapezoid,
        };
        let law_controller = Controller::new(&ss, &plant, Gains::Molc(&molc), law).unwrap().with_input_limits(&limits);
        let mut estimated = EstimatedController::new(law_controller, estimator.clone());
        // The controller's own steps, from the sensors' reading.
        let before = allocations();
        let mut sum = 0.0;
        for step in 0..20_000 {
            let y = [1e-3 * (step as f64 * 0.3).sin(), 0.0, 1e-3, ((step as f64) * 0.37).sin()];
            sum += estimated.step(&y)[0];
        }
        assert!(sum.is_finite());
        assert_eq!(allocations() - before, 0, "{law:?}: the estimated controller's step allocated");
        // The same on fixed sizes (6 states, 1 actuator, 4 sensors).
        let mut fixed = estimated.fixed::<6, 1, 4>().unwrap();
        let before = allocations();
        for step in 0..20_000 {
            let y = [1e-3 * (step as f64 * 0.3).sin(), 0.0, 1e-3, ((step as f64) * 0.37).sin()];
            sum += fixed.step(&y)[0];
        }
        assert!(sum.is_finite());
        assert_eq!(allocations() - before, 0, "{law:?}: the fixed-size estimated controller's step allocated");
        // The whole loop, on fixed sizes without the lag and on dynamic ones with it: its
        // allocations do not grow with the number of steps.
        let controller = LoopController::Estimated(estimated);
        for (hardware, true_plant, fixed_sizes) in [(&unlagged, &unlagged_plant, true), (&hardware, &true_plant, false)]
        {
            assert_eq!(runs_on_fixed_sizes(true_plant, &controller), fixed_sizes);
            for (keep_history, actual_delay) in [(false, None), (true, Some(delay_steps + 3))] {
                let count = |steps: usize| {
                    let ground: Vec<f64> = (0..steps).map(|k| (k as f64 * 0.1).sin()).collect();
                    let options = RunOptions { bound: f64::INFINITY, actual_delay, keep_history };
                    let before = allocations();
                    let built = run(true_plant, hardware, &responses, &ground, &controller, &options);
                    let n = allocations() - before;
                    assert_eq!(built.run.steps, steps);
                    n
                };
                let (short, long) = (count(1_000), count(50_000));
                assert_eq!(
                    short, long,
                    "{law:?}, fixed sizes {fixed_sizes}, history {keep_history}: {short} allocations for 1000 steps, \
                     {long} for 50000"
                );
            }
        }
    }
}
