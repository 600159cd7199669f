//! Criterion bench of the loop as built against the paper's loop (issue 28 §3): one
//! iteration is one whole run over El Centro repeated to [`STEPS`] steps, no history, for the
//! same law on the Table 1 structure (6 states, 1 actuator, Δt = 0.01 s):
//!
//! - `loop_as_built_table1/<law>/ideal`: `simulate::run`, the full state and ideal actuators
//!   (its fixed-size loop);
//! - `…/built`: `hardware_run::run` with an accelerometer on each floor and one on the ground
//!   (seeded noise), the Kalman filter and a force limit of 5 kN (its fixed-size loop);
//! - `…/built_dynamic`: the same loop as built on dynamic matrices (`hardware_run::run_dynamic`,
//!   what any other size, or an actuator lag, runs).
//!
//! - `loop_as_built_table1/sensor_noise`: the sensors' seeded noise alone (`Noise::add_to`
//!   on the 4 readings, Box–Muller), the part of `built` that simulates the sensors rather
//!   than runs the controller.
//!
//! Criterion's throughput is in steps (elements): ns per step = 1 / (elements per ns).
//! Laws: ideal OLC and MOLC (L = 0) and MPOLC (trapezoid) at L = 10 and 30.
//!
//! Run: `cargo bench -p mpolc-bench --bench built` (add `-- --measurement-time 2
//! --warm-up-time 1` for a quick run).

use std::hint::black_box;

use common::{DT, Design, controller, design, elcentro, law, mpolc, table1};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mpolc_core::analysis::hardware_run::{self, HardwareRun};
use mpolc_core::analysis::metrics::{ResponseModel, actuator_force_factors};
use mpolc_core::analysis::simulate::{self, RunOptions};
use mpolc_core::control::controller::{Algorithm, Compensation, Law};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::actuator::Actuators;
use mpolc_core::devices::assembly::{Hardware, LoopController, SensorSet, TruePlant};
use mpolc_core::devices::estimator::{EstimatedController, Estimator};
use mpolc_core::devices::sensors::{Noise, Output};
use mpolc_core::structure::model::Model;

mod common;

/// Steps of one run.
const STEPS: usize = 100_000;

/// The accelerometers, the force limit, their Kalman filter designed on `d` and the limit in
/// units of u, on `model`.
fn hardware(model: &Model, d: &Design) -> (Hardware, Estimator, Vec<f64>) {
    let names =
        ["absolute-acceleration:1", "absolute-acceleration:2", "absolute-acceleration:3", "ground-acceleration"];
    let outputs = names.iter().map(|o| Output::parse(o, 3).expect("an output")).collect();
    let sensors = SensorSet { outputs, noise_rms: vec![0.05, 0.05, 0.05, 0.02], seed: 3, ground_noise_rms: 1.0 };
    let estimator = sensors.estimator(&d.continuous, &d.discrete, 3).expect("a Kalman filter");
    let actuators = Actuators::new(1, Some(vec![5000.0]), None, false).expect("actuators");
    let limits = actuators.input_limits(&actuator_force_factors(model)).expect("a force limit");
    (Hardware { sensors: Some(sensors), actuators }, estimator, limits)
}

fn bench_built(c: &mut Criterion) {
    let ground: Vec<f64> = elcentro().into_iter().cycle().take(STEPS).collect();
    let (model, q, r) = table1();
    let d = design(&model, &q, &r);
    let responses = ResponseModel::new(&model, &d.continuous);
    let (hardware, estimator, limits) = hardware(&model, &d);
    let plant = TruePlant::new(&model, &hardware, DT).expect("the true plant");
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
    let laws: [(&str, Law); 4] = [
        ("olc_L0", law(Algorithm::Olc, 0, Compensation::None, Predictor::Trapezoid)),
        ("molc_L0", law(Algorithm::Molc, 0, Compensation::None, Predictor::Trapezoid)),
        ("mpolc_trapezoid_L10", mpolc(10)),
        ("mpolc_trapezoid_L30", mpolc(30)),
    ];
    let mut group = c.benchmark_group("loop_as_built_table1");
    group.sample_size(10);
    group.throughput(Throughput::Elements(STEPS as u64));
    for (id, law) in laws {
        let ideal = controller(&d, law);
        group.bench_function(format!("{id}/ideal"), |b| {
            b.iter(|| {
                let run = simulate::run(&d.discrete, &responses, black_box(&ground), Some(&ideal), &options);
                run.expect("sizes fit").metrics.map(|m| m.rms_top_displacement_m())
            })
        });
        let estimated = EstimatedController::new(ideal.with_input_limits(&limits), estimator.clone());
        let built = LoopController::Estimated(estimated);
        type Runner = fn(&TruePlant, &Hardware, &ResponseModel, &[f64], &LoopController, &RunOptions) -> HardwareRun;
        let runners: [(&str, Runner); 2] = [("built", hardware_run::run), ("built_dynamic", hardware_run::run_dynamic)];
        for (name, runner) in runners {
            group.bench_function(format!("{id}/{name}"), |b| {
                b.iter(|| {
                    let run = runner(&plant, &hardware, &responses, black_box(&ground), &built, &options);
                    assert_eq!(run.run.steps, STEPS, "{id}: the loop as built diverged");
                    run.run.metrics.map(|m| m.rms_top_displacement_m())
                })
            });
        }
    }
    let rms = &hardware.sensors.as_ref().expect("sensors").noise_rms;
    group.bench_function("sensor_noise", |b| {
        b.iter(|| {
            let mut noise = Noise::new(rms, 3);
            let mut y = [0.0; 4];
            for _ in 0..STEPS {
                noise.add_to(black_box(&mut y));
            }
            y[0]
        })
    });
    group.finish();
}

criterion_group!(benches, bench_built);
criterion_main!(benches);
