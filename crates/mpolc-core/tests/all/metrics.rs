//! Metrics of Eq. (46)–(47) and the response quantities, checked on hand-made histories.

use mpolc_core::analysis::history::{Outcome, Simulation};
use mpolc_core::analysis::metrics::{actuator_force_factors, kd_percent, metrics};
use mpolc_core::control::controller::Delay;
use mpolc_core::structure::model::Model;
use nalgebra::DMatrix;

fn two_storey() -> Model {
    let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
    let k = DMatrix::from_row_slice(2, 2, &[300.0, -100.0, -100.0, 100.0]);
    let c = DMatrix::from_row_slice(2, 2, &[3.0, -1.0, -1.0, 1.0]);
    // One actuator pulling floor 1 forward and floor 2 back, the largest entry on floor 2.
    let b1 = DMatrix::from_column_slice(2, 1, &[5.0, -8.0]);
    let e1 = -&m * DMatrix::from_element(2, 1, 1.0);
    Model::new(m, c, k, b1, e1).unwrap()
}

#[test]
fn responses_match_hand_computation() {
    let model = two_storey();
    let ss = model.state_space();
    // Two steps: z = [x1, x2, v1, v2], u, ground acceleration d.
    let z = vec![0.01, 0.03, 0.1, -0.2, -0.02, 0.01, 0.0, 0.4];
    let u = vec![0.5, -1.0];
    let ground = vec![1.0, -2.0];
    let sim = Simulation {
        dt: 0.01,
        states: 4,
        actuators: 1,
        z: z.clone(),
        u: u.clone(),
        ground: ground.clone(),
        outcome: Outcome::Stable,
    };
    let m = metrics(&model, &ss, &sim).unwrap();
    let rms = |a: f64, b: f64| ((a * a + b * b) / 2.0).sqrt();
    assert!((m.rms_displacement_m[1] - rms(0.03, 0.01)).abs() < 1e-15);
    assert_eq!(m.peak_displacement_m, vec![0.02, 0.03]);
    // Drift of storey 2 is x2 − x1: 0.02 then 0.03.
    assert!((m.peak_drift_m[1] - 0.03).abs() < 1e-15 && (m.rms_drift_m[1] - rms(0.02, 0.03)).abs() < 1e-15);
    // Absolute acceleration = M⁻¹(B1 u − C v − K x) when E1 = −M·1.
    let abs_acc = |k: usize| {
        let x = DMatrix::from_column_slice(2, 1, &z[4 * k..4 * k + 2]);
        let v = DMatrix::from_column_slice(2, 1, &z[4 * k + 2..4 * k + 4]);
        let f = model.control_location() * u[k] - model.damping() * v - model.stiffness() * x;
        model.mass().clone().try_inverse().unwrap() * f
    };
    let (a0, a1) = (abs_acc(0), abs_acc(1));
    for floor in 0..2 {
        let want = rms(a0[floor], a1[floor]);
        assert!((m.rms_absolute_acceleration_m_s2[floor] - want).abs() < 1e-12 * want, "floor {floor}");
    }
    // Base shear Σ mᵢ aᵢ (M = diag(2, 1)).
    let shear = |a: &DMatrix<f64>| 2.0 * a[0] + a[1];
    let want = rms(shear(&a0), shear(&a1));
    assert!((m.rms_base_shear_n - want).abs() < 1e-12 * want, "{} vs {want}", m.rms_base_shear_n);
    assert!((m.peak_base_shear_n - shear(&a0).abs().max(shear(&a1).abs())).abs() < 1e-12 * want);
    // Stroke: u itself.
    assert_eq!(m.peak_actuator_stroke, vec![1.0]);
    assert!((m.rms_actuator_stroke[0] - rms(0.5, 1.0)).abs() < 1e-15);
    // Actuator force = −8 u (largest |entry| of B1, with its sign); K_u = RMS / (tr M · g).
    assert_eq!(actuator_force_factors(&model), vec![-8.0]);
    assert_eq!(m.peak_control_force_n, vec![8.0]);
    let rms_force = rms(4.0, 8.0);
    assert!((m.rms_control_force_n[0] - rms_force).abs() < 1e-12);
    assert!((m.ku_percent[0] - rms_force / (3.0 * 9.80665) * 100.0).abs() < 1e-12);
    assert_eq!(kd_percent(2.0, 0.5), 75.0);
}

#[test]
fn unstable_or_empty_runs_have_no_metrics() {
    let model = two_storey();
    let ss = model.state_space();
    let sim = Simulation {
        dt: 0.01,
        states: 4,
        actuators: 1,
        z: vec![0.0; 4],
        u: vec![0.0],
        ground: vec![0.0],
        outcome: Outcome::Unstable { step: 1 },
    };
    assert!(metrics(&model, &ss, &sim).is_none());
    let empty = Simulation { z: vec![], u: vec![], ground: vec![], outcome: Outcome::Stable, ..sim };
    assert!(metrics(&model, &ss, &empty).is_none());
}

/// The one-pass metrics of `simulate::run` (fixed-size loop for Table 1, dynamic for a
/// 12-storey building) equal the metrics of its recorded history, and its history equals
/// the dynamic `simulate` of the same controller, bit for bit.
#[test]
fn one_pass_metrics_equal_the_history_metrics() {
    use mpolc_core::analysis::metrics::ResponseModel;
    use mpolc_core::analysis::simulate::{RunOptions, run, simulate};
    use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains, Law};
    use mpolc_core::control::gains::olc_gains;
    use mpolc_core::control::predictor::Predictor;
    use mpolc_core::structure::discretize::discretize;
    use mpolc_core::study::config::energy_weight;

    let twelve = {
        let n = 12;
        let k = 2e6;
        let stiffness = DMatrix::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 if i + 1 == n => k,
            0 => 2.0 * k,
            1 => -k,
            _ => 0.0,
        });
        let mass = DMatrix::from_diagonal_element(n, n, 1000.0);
        let b1 = DMatrix::from_fn(n, 1, |i, _| if i == 0 { k } else { 0.0 });
        let e1 = -&mass * DMatrix::from_element(n, 1, 1.0);
        Model::new(mass, &stiffness * 1e-3, stiffness, b1, e1).unwrap()
    };
    for model in [Model::chung_tendon_3(), twelve] {
        let ss = model.state_space();
        let plant = discretize(&ss, 0.01).unwrap();
        let responses = ResponseModel::new(&model, &ss);
        let r = DMatrix::from_element(1, 1, model.control_location().amax());
        let gains = olc_gains(&plant.a, &plant.b, &energy_weight(&model), &r).unwrap();
        let law = Law {
            algorithm: Algorithm::Olc,
            delay: Delay::steps(5),
            compensation: Compensation::Predictive,
            predictor: Predictor::Zoh,
        };
        let mut controller = Controller::new(&ss, &plant, Gains::Olc(&gains), law).unwrap();
        let ground: Vec<f64> = (0..3000).map(|k| (k as f64 * 0.05).sin() * (k as f64 * 0.0021).cos()).collect();
        let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: true };
        for c in [None, Some(&controller)] {
            let result = run(&plant, &responses, &ground, c, &options).unwrap();
            let history = result.history.as_ref().unwrap();
            assert_eq!(result.metrics, metrics(&model, &ss, history), "{} dofs", model.dofs());
            let peak = history.z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert_eq!(result.peak_state, peak);
        }
        let fast = run(&plant, &responses, &ground, Some(&controller), &options).unwrap().history.unwrap();
        controller.reset();
        let reference = simulate(&plant, &ground, Some(&mut controller), f64::INFINITY);
        assert_eq!(fast, reference, "{} dofs", model.dofs());
    }
}

/// The accumulator sums a block of steps at a time, four partial sums per response: its
/// RMS values agree with plain sums over the history to rounding, and its peaks exactly,
/// for runs that end inside, at and just after a block (64 steps).
#[test]
fn blocked_sums_match_plain_sums_of_the_history() {
    let model = two_storey();
    let ss = model.state_space();
    let factor = actuator_force_factors(&model)[0];
    for steps in [1, 3, 63, 64, 65, 1000, 3001] {
        let wave = |k: usize, f: f64| (k as f64 * f).sin() + 0.3 * (k as f64 * f * 2.7).cos();
        let z: Vec<f64> = (0..steps * 4).map(|i| wave(i, 0.37) * 0.01).collect();
        let u: Vec<f64> = (0..steps).map(|k| wave(k, 0.11)).collect();
        let ground: Vec<f64> = (0..steps).map(|k| wave(k, 0.05)).collect();
        let sim = Simulation { dt: 0.01, states: 4, actuators: 1, z, u, ground, outcome: Outcome::Stable };
        let m = metrics(&model, &ss, &sim).unwrap();
        // Plain sums in step order.
        let (mut sq, mut peak) = ([0.0f64; 4], [0.0f64; 4]);
        let mut add = |i: usize, v: f64| {
            sq[i] += v * v;
            peak[i] = peak[i].max(v.abs());
        };
        for k in 0..steps {
            let (x1, x2) = (sim.z[4 * k], sim.z[4 * k + 1]);
            add(0, x2);
            add(1, x2 - x1);
            add(2, sim.u[k]);
            add(3, sim.u[k] * factor);
        }
        let rms = |s: f64| (s / steps as f64).sqrt();
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-14 * want;
        assert!(close(m.rms_displacement_m[1], rms(sq[0])), "{steps} steps");
        assert!(close(m.rms_drift_m[1], rms(sq[1])), "{steps} steps");
        assert!(close(m.rms_actuator_stroke[0], rms(sq[2])), "{steps} steps");
        assert!(close(m.rms_control_force_n[0], rms(sq[3])), "{steps} steps");
        assert_eq!(
            [m.peak_displacement_m[1], m.peak_drift_m[1], m.peak_actuator_stroke[0], m.peak_control_force_n[0]],
            peak,
            "{steps} steps"
        );
    }
}

/// A step added without an input (uncontrolled) counts as u = 0, also inside a block whose
/// other steps have one: the metrics equal those of the same steps with explicit zeros.
#[test]
fn steps_without_input_count_as_zero_input() {
    use mpolc_core::analysis::metrics::{Accumulator, ResponseModel};
    use nalgebra::DVector;

    let model = two_storey();
    let responses = ResponseModel::new(&model, &model.state_space());
    let (mut mixed, mut zeros) = (Accumulator::dynamic(&responses), Accumulator::dynamic(&responses));
    let zero = DVector::from_element(1, 0.0);
    for k in 0..150 {
        let t = k as f64;
        let z = DVector::from_fn(4, |i, _| (t * 0.1 + i as f64).sin() * 0.01);
        let u = DVector::from_element(1, (t * 0.07).cos());
        let d = (t * 0.03).sin();
        // Inputs on a third of the steps, in blocks with and without any.
        let input = (k % 3 == 0 && k < 100).then_some(&u);
        mixed.add(z.as_slice(), input, d);
        zeros.add(z.as_slice(), Some(input.unwrap_or(&zero)), d);
    }
    mixed.flush();
    zeros.flush();
    let (mixed, zeros) = (mixed.finish().unwrap(), zeros.finish().unwrap());
    assert!(mixed.peak_actuator_stroke[0] > 0.0);
    assert_eq!(mixed, zeros);
}

/// A run without a bound (∞) of a loop that grows ends as unstable once a state passes
/// `DIVERGED` (10¹⁵⁰), on the fixed-size and the dynamic loop alike: not at the overflow
/// to ∞ some steps later, nor as a stable run whose metrics' squares overflowed.
#[test]
fn a_run_without_a_bound_that_grows_ends_unstable_past_the_ceiling() {
    use crate::common::{assert_stopped_past_the_ceiling, growing_table1_olc};
    use mpolc_core::analysis::metrics::ResponseModel;
    use mpolc_core::analysis::simulate::{RunOptions, run, simulate};

    let (model, plant, mut controller) = growing_table1_olc();
    let ground: Vec<f64> = (0..20_000).map(|k| (k as f64 * 0.05).sin()).collect();
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: true };
    let responses = ResponseModel::new(&model, &model.state_space());
    let fixed = run(&plant, &responses, &ground, Some(&controller), &options).unwrap();
    let Outcome::Unstable { step } = fixed.outcome else { panic!("{:?}", fixed.outcome) };
    assert!(fixed.metrics.is_none());
    let history = fixed.history.unwrap();
    assert_stopped_past_the_ceiling(&history.z, 6, step);
    controller.reset();
    let dynamic = simulate(&plant, &ground, Some(&mut controller), f64::INFINITY);
    assert_eq!(dynamic.outcome, Outcome::Unstable { step });
    assert_eq!(dynamic.z, history.z);
}
