//! The loop as built (issue 11). The Kalman estimator and the laws fed by it: the
//! full-state limit, the separation of the law's and the estimator's eigenvalues, the
//! filter against SciPy's `solve_discrete_are` (vectors from
//! `tests/reference/make_kalman_vectors.py`) and the predicted error covariance against a
//! long noisy run. The actuators: force limits and lags.

use std::path::{Path, PathBuf};

use mpolc_core::control::controller::Delay;
use mpolc_core::control::controller::{Algorithm, Compensation, Law};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{LoopController, TruePlant};
use mpolc_core::devices::estimator::EstimatedController;
use mpolc_core::devices::sensors::{Noise, Output, output_matrices};
use mpolc_core::ground::excitation::SplitMix64;
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::Study;
use mpolc_core::study::suite::{Design, RunResult, run};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::common;

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/elcentro.toml")
}

/// The bundled El Centro study with `delays`, both predictors, and `extra` sections.
fn study(delays: &str, extra: &str) -> Study {
    let text = std::fs::read_to_string(config_path()).unwrap();
    let text = text
        .replace("delays = [0, 10, 20, 30]", &format!("delays = {delays}"))
        .replace("predictor = \"trapezoid\"", "predictor = [\"trapezoid\", \"zoh\"]");
    Study::from_toml(&format!("{text}\n{extra}"), &config_path()).unwrap()
}

const ACCELEROMETERS: &str = r#"
[sensors]
outputs = ["absolute-acceleration:1", "absolute-acceleration:2", "absolute-acceleration:3", "ground-acceleration"]
noise-rms = [0.05, 0.05, 0.05, 0.02]
[estimator]
ground-noise-rms = 1.0
"#;

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// The largest relative K_d difference of `other` from `reference` (the same laws, row by
/// row) over the rows `compared` keeps, each law stable in both or in neither (`label` names
/// the run in a failure).
fn worst_kd_gap(
    reference: &[RunResult],
    other: &[RunResult],
    compared: impl Fn(&RunResult) -> bool,
    label: &str,
) -> f64 {
    let mut worst: f64 = 0.0;
    for (e, m) in reference.iter().zip(other) {
        assert_eq!((e.algorithm, e.delay, e.compensation), (m.algorithm, m.delay, m.compensation));
        assert_eq!(e.stable, m.stable, "{label}: {} L={} {}", e.algorithm, e.delay, e.compensation);
        if let (Some(a), Some(b)) = (e.kd_percent, m.kd_percent)
            && compared(e)
        {
            worst = worst.max(relative(b, a));
        }
    }
    worst
}

#[test]
fn nearly_exact_full_state_sensors_give_the_full_state_law() {
    let sensors = r#"
[sensors]
outputs = ["displacement:1", "displacement:2", "displacement:3", "velocity:1", "velocity:2", "velocity:3", "ground-acceleration"]
noise-rms = [1e-9, 1e-9, 1e-9, 1e-9, 1e-9, 1e-9, 1e-9]
[estimator]
ground-noise-rms = 1.0
"#;
    let exact = run(&study("[0, 20]", ""), false).unwrap();
    let measured = run(&study("[0, 20]", sensors), false).unwrap();
    assert_eq!(exact.results.len(), measured.results.len());
    let mut compared = 0;
    for (e, m) in exact.results.iter().zip(&measured.results) {
        assert_eq!(
            (e.algorithm, e.delay, e.compensation, e.predictor),
            (m.algorithm, m.delay, m.compensation, m.predictor)
        );
        assert_eq!(e.stable, m.stable, "{} L={} {}", e.algorithm, e.delay, e.compensation);
        if let (Some(a), Some(b)) = (e.kd_percent, m.kd_percent) {
            assert!(relative(b, a) < 1e-6, "K_d {b} vs {a}: {} L={} {:?}", e.algorithm, e.delay, e.predictor);
            let (ku_a, ku_b) = (e.ku_percent.as_ref().unwrap()[0], m.ku_percent.as_ref().unwrap()[0]);
            assert!(ku_a == 0.0 || relative(ku_b, ku_a) < 1e-6, "K_u {ku_b} vs {ku_a}");
            println!(
                "{} L={} {:?}: K_d {a} / {b} ({:.1e}), K_u {ku_a} / {ku_b}",
                e.algorithm,
                e.delay,
                e.predictor,
                relative(b, a)
            );
            compared += 1;
        }
    }
    // The uncontrolled run, both ideal laws and the four predictive laws at L = 20 are
    // stable and compared; the uncompensated laws at L = 20 are unstable in both.
    assert_eq!(compared, 7);
}

/// det(λI − m) by LU, complex.
fn char_poly(m: &DMatrix<f64>, lambda: Complex64) -> Complex64 {
    let n = m.nrows();
    let a = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let diag = if i == j { lambda } else { Complex64::new(0.0, 0.0) };
        diag - Complex64::new(m[(i, j)], 0.0)
    });
    a.lu().determinant()
}

/// The estimated loop has the eigenvalues of the full-state law's loop and those of the
/// estimator's error dynamics (the separation principle), at whole design delays and at
/// fractional ones (0.4, 3.5, 2.3 and 6.7 steps), where the filter predicts with
/// B₀ u_k + B₁ u_{k−1} on the plant with B₀, B₁: its error does not depend on the known
/// inputs (this fails with B₁ left out of the realization).
#[test]
fn the_loop_has_the_law_s_eigenvalues_and_the_estimator_s() {
    let study = study("[0, 10]", ACCELEROMETERS);
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let ideal_plant = TruePlant::ideal(design.continuous.clone(), design.discrete.clone());
    let estimator = design.estimator.as_ref().unwrap();
    let err = estimator.error_dynamics();
    let laws = [
        (Algorithm::Olc, 0.0, Compensation::None, Predictor::Trapezoid),
        (Algorithm::Molc, 0.0, Compensation::None, Predictor::Trapezoid),
        (Algorithm::Olc, 10.0, Compensation::Predictive, Predictor::Zoh),
        (Algorithm::Molc, 10.0, Compensation::Predictive, Predictor::Zoh),
        (Algorithm::Molc, 10.0, Compensation::Predictive, Predictor::Trapezoid),
        (Algorithm::Olc, 0.4, Compensation::None, Predictor::Trapezoid),
        (Algorithm::Olc, 3.5, Compensation::Predictive, Predictor::Zoh),
        (Algorithm::Molc, 2.3, Compensation::Predictive, Predictor::Zoh),
        (Algorithm::Molc, 6.7, Compensation::Predictive, Predictor::Trapezoid),
    ];
    for (algorithm, steps, compensation, predictor) in laws {
        let law = Law { algorithm, delay: Delay::in_steps(steps, study.dt).unwrap(), compensation, predictor };
        let built = design.loop_controller(law).unwrap().closed_loop(&plant, law.delay).unwrap().0;
        let full = LoopController::FullState(design.controller(law).unwrap());
        let ideal = full.closed_loop(&ideal_plant, law.delay).unwrap().0;
        // The accelerometers read the previous step's force: the plant holds it and so does
        // the controller (one state each per actuator), equal at every step, so their
        // difference and the held force itself add two eigenvalues at 0 per actuator.
        let held = 2 * study.model.actuators();
        assert_eq!(built.nrows(), ideal.nrows() + err.nrows() + held);
        // Equal characteristic polynomials: equal eigenvalues with their multiplicities,
        // also the delay line's defective zeros, which an eigenvalue routine cannot resolve.
        for theta in [0.0, 0.7, 1.9, 2.8] {
            let lambda = Complex64::from_polar(1.05, theta);
            let whole = char_poly(&built, lambda);
            let parts = char_poly(&ideal, lambda) * char_poly(&err, lambda) * lambda.powi(held as i32);
            assert!((whole / parts - 1.0).norm() < 1e-8, "{law:?} at θ = {theta}: {whole} vs {parts}");
        }
        let (rho, rho_law, rho_err) = (spectral_radius(&built), spectral_radius(&ideal), spectral_radius(&err));
        assert!((rho - rho_law.max(rho_err)).abs() < 1e-8, "{law:?}: ρ {rho} vs {rho_law}, {rho_err}");
    }
}

#[test]
fn the_filter_matches_scipy_solve_discrete_are() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/reference/kalman_vectors.json");
    let reference: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let discrete = discretize(&ss, reference["dt"].as_f64().unwrap()).unwrap();
    let outputs: Vec<Output> = reference["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| Output::parse(o.as_str().unwrap(), 3).unwrap())
        .collect();
    let noise: Vec<f64> = serde_json::from_value(reference["noise_rms"].clone()).unwrap();
    let est = mpolc_core::devices::estimator::Estimator::design(
        &discrete,
        &outputs,
        output_matrices(&ss, 3, &outputs),
        &noise,
        reference["ground_noise_rms"].as_f64().unwrap(),
    )
    .unwrap();
    let (p, m) = (common::mat(&reference["covariance"]), common::mat(&reference["gain"]));
    let p_err = (&est.covariance - &p).norm() / p.norm();
    let m_err = (&est.gain - &m).norm() / m.norm();
    println!("P: {p_err:.2e} relative to SciPy, M: {m_err:.2e}");
    assert!(p_err < 1e-8 && m_err < 1e-8, "P {p_err:.2e}, M {m_err:.2e}");
    // M is the formula P Cᵀ Σ⁻¹ with Σ = C P Cᵀ + F σ² Fᵀ + R_v.
    let c = &est.matrices.c;
    let sigma = c * &est.covariance * c.transpose()
        + &est.matrices.f * est.matrices.f.transpose()
        + DMatrix::from_diagonal(&DVector::from_iterator(noise.len(), noise.iter().map(|v| v * v)));
    let formula = &est.covariance * c.transpose() * sigma.try_inverse().unwrap();
    assert!((&est.gain - &formula).norm() / formula.norm() < 1e-10);
}

/// The filter of the whole state measured with noise 10⁶ to 10¹² times quieter than the
/// ground motion and no ground sensor (issue 27: the doubling failed from 10⁹), against
/// 100-digit references (`tests/reference/make_quiet_kalman_vectors.py`); SciPy's gain is
/// 17 % off at 10⁹ and SciPy refuses 10¹².
#[test]
fn the_filter_of_nearly_exact_sensors_matches_a_100_digit_reference() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/reference/quiet_kalman_vectors.json");
    let reference: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let ss = Model::chung_tendon_3().state_space();
    let discrete = discretize(&ss, reference["dt"].as_f64().unwrap()).unwrap();
    let outputs: Vec<Output> = reference["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| Output::parse(o.as_str().unwrap(), 3).unwrap())
        .collect();
    for case in reference["cases"].as_array().unwrap() {
        let nu = case["noise_rms"].as_f64().unwrap();
        let est = mpolc_core::devices::estimator::Estimator::design(
            &discrete,
            &outputs,
            output_matrices(&ss, 3, &outputs),
            &[nu; 6],
            reference["ground_noise_rms"].as_f64().unwrap(),
        )
        .unwrap_or_else(|e| panic!("noise {nu:e}: {e}"));
        let m = common::mat(&case["gain"]);
        let m_err = (&est.gain - &m).norm() / m.norm();
        let rho = spectral_radius(&est.error_dynamics());
        let rho_ref = case["error_spectral_radius"].as_f64().unwrap();
        println!("noise {nu:e}: M {m_err:.2e} relative to the reference, ρ {rho} ({rho_ref})");
        assert!(m_err < 1e-8, "noise {nu:e}: M {m_err:.2e}");
        assert!((rho - rho_ref).abs() < 1e-10, "noise {nu:e}: ρ {rho} vs {rho_ref}");
    }
}

/// Noiseless sensors (R singular, issue 27) against SciPy's `solve_discrete_are`
/// (`tests/reference/make_exact_sensor_vectors.py`): a noiseless accelerometer; a noiseless
/// displacement, with which the filter knows all but the last ground acceleration (S = 0);
/// a noiseless velocity. Two noiseless sensors of one displacement make C P Cᵀ + R
/// singular: a typed error, and a noiseless ground sensor is refused naming its key.
#[test]
fn the_filter_of_noiseless_sensors_matches_scipy() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/reference/exact_sensor_vectors.json");
    let reference: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let ss = Model::chung_tendon_3().state_space();
    let discrete = discretize(&ss, reference["dt"].as_f64().unwrap()).unwrap();
    let sigma = reference["ground_noise_rms"].as_f64().unwrap();
    let parse = |names: &[&str]| -> Vec<Output> { names.iter().map(|o| Output::parse(o, 3).unwrap()).collect() };
    let design = |outputs: &[Output], noise: &[f64]| {
        mpolc_core::devices::estimator::Estimator::design(
            &discrete,
            outputs,
            output_matrices(&ss, 3, outputs),
            noise,
            sigma,
        )
    };
    for case in reference["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let names: Vec<&str> = case["outputs"].as_array().unwrap().iter().map(|o| o.as_str().unwrap()).collect();
        let noise: Vec<f64> = serde_json::from_value(case["noise_rms"].clone()).unwrap();
        let est = design(&parse(&names), &noise).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (p, m) = (common::mat(&case["covariance"]), common::mat(&case["gain"]));
        let p_err = (&est.covariance - &p).norm() / p.norm();
        let m_err = (&est.gain - &m).norm() / m.norm();
        let rho = spectral_radius(&est.error_dynamics());
        let rho_ref = case["error_spectral_radius"].as_f64().unwrap();
        println!("{name}: P {p_err:.2e}, M {m_err:.2e} relative to SciPy, ρ {rho} ({rho_ref})");
        assert!(p_err < 1e-10 && m_err < 1e-10, "{name}: P {p_err:.2e}, M {m_err:.2e}");
        assert!((rho - rho_ref).abs() < 1e-10, "{name}: ρ {rho} vs {rho_ref}");
    }
    let twice = parse(&["absolute-acceleration:1", "displacement:1", "displacement:1"]);
    let error = design(&twice, &[0.05, 0.0, 0.0]).map(|e| e.gain).unwrap_err();
    assert!(error.to_string().contains("innovation covariance"), "{error}");
    let ground = parse(&["absolute-acceleration:1", "ground-acceleration"]);
    let error = design(&ground, &[0.05, 0.0]).unwrap_err();
    assert_eq!(error.key(), "noise-rms[1]", "{error}");
    assert!(error.to_string().contains("ground acceleration directly"), "{error}");
}

/// A study with a noiseless sensor runs every law, and its results are the limit of the
/// same sensor ever quieter: K_d at a displacement noise of 10⁻⁹ m … 10⁻¹⁵ m approaches the
/// noiseless loop's (issue 27: the noiseless filter is not a special case that jumps).
#[test]
fn a_noiseless_sensor_is_the_limit_of_quieter_ones() {
    let sensors = |nu: f64| {
        format!(
            "[sensors]\noutputs = [\"absolute-acceleration:1\", \"absolute-acceleration:2\", \"absolute-acceleration:3\", \
             \"displacement:1\", \"ground-acceleration\"]\nnoise-rms = [0.05, 0.05, 0.05, {nu:e}, 0.02]\n\
             [estimator]\nground-noise-rms = 1.0\n"
        )
    };
    let exact = run(&study("[0, 20]", &sensors(0.0)), false).unwrap();
    let stable = exact.results.iter().filter(|r| r.stable).count();
    assert!(stable >= exact.results.len() - 2, "{stable} of {} stable", exact.results.len());
    let noises = [1e-9, 1e-11, 1e-13, 1e-15];
    let last = shrinking_kd_gap(&exact.results, "[0, 20]", &noises, &sensors, &|_| true, "displacement noise (m)");
    assert!(last < 1e-13, "at 1e-15 m: {last:e}");
}

/// Full-state sensors: as their noise vanishes the loop becomes the law on the measured
/// state (issue 27 §1, down to 10⁻¹² m and m/s). With a ground sensor every law does;
/// without one, the laws that read the ground acceleration d_k (MOLC's K₂d_k, the
/// predictors) get the filter's ŵ_k, which no sensor of the state can know at step k
/// (it shows in z_{k+1}): there the OLC laws without a predictor are compared.
#[test]
fn full_state_sensors_converge_to_the_full_state_law_as_their_noise_vanishes() {
    let exact = run(&study("[0, 20]", ""), false).unwrap();
    for ground_sensor in [true, false] {
        let reads_ground = |e: &RunResult| e.algorithm == "molc" || e.compensation != "none";
        let compared = |e: &RunResult| ground_sensor || !reads_ground(e);
        let sensors = |nu| full_state_sensors(ground_sensor, nu);
        let label = format!("ground sensor {ground_sensor}");
        let last = shrinking_kd_gap(&exact.results, "[0, 20]", &[1e-3, 1e-6, 1e-9, 1e-12], &sensors, &compared, &label);
        assert!(last < 1e-12, "{label}, at 1e-12: {last:e}");
    }
}

/// `[sensors]` of every floor's displacement and velocity (and the ground acceleration with
/// `ground_sensor`), each with noise RMS `nu`.
fn full_state_sensors(ground_sensor: bool, nu: f64) -> String {
    let mut outputs: Vec<String> =
        (1..=3).flat_map(|i| [format!("\"displacement:{i}\""), format!("\"velocity:{i}\"")]).collect();
    if ground_sensor {
        outputs.push("\"ground-acceleration\"".into());
    }
    let noise = vec![format!("{nu:e}"); outputs.len()];
    format!(
        "[sensors]\noutputs = [{}]\nnoise-rms = [{}]\n[estimator]\nground-noise-rms = 1.0\n",
        outputs.join(", "),
        noise.join(", ")
    )
}

/// The K_d gap to `reference` (on the rows `compared` keeps) of the study with `delays` and
/// the sensors `sensors(ν)`, at each noise ν of `noises`, asserted to shrink with the noise;
/// the gap at the last (`label` names the runs).
fn shrinking_kd_gap(
    reference: &[RunResult],
    delays: &str,
    noises: &[f64],
    sensors: &dyn Fn(f64) -> String,
    compared: &dyn Fn(&RunResult) -> bool,
    label: &str,
) -> f64 {
    let mut previous = f64::INFINITY;
    for &nu in noises {
        let measured = run(&study(delays, &sensors(nu)), false).unwrap_or_else(|e| panic!("{label}, {nu:e}: {e}"));
        let worst = worst_kd_gap(reference, &measured.results, compared, &format!("{label}, noise {nu:e}"));
        println!("{label}, noise {nu:e}: K_d within {worst:.2e} of the reference's");
        assert!(worst < previous, "{label}, noise {nu:e}: {worst:e}, not below {previous:e}");
        previous = worst;
    }
    previous
}

/// At fractional design delays (2.5 and 3.5 steps, the filter predicting with B₀ u_k +
/// B₁ u_{k−1}) full-state sensors with a ground sensor converge to the full-state law as
/// their noise vanishes, as at whole delays: the K_d gap shrinks with the noise.
#[test]
fn at_a_fractional_design_delay_sensors_converge_to_the_full_state_law() {
    let delays = r#"["25 ms", "35 ms"]"#;
    let exact = run(&study(delays, ""), false).unwrap();
    let stable = exact.results.iter().filter(|e| e.algorithm != "none" && e.kd_percent.is_some()).count();
    assert!(stable >= 4, "{stable}");
    let sensors = |nu| full_state_sensors(true, nu);
    let noises = [1e-3, 1e-6, 1e-9, 1e-12];
    let last = shrinking_kd_gap(&exact.results, delays, &noises, &sensors, &|_| true, "fractional design delays");
    assert!(last < 1e-9, "at 1e-12: {last:e}");
}

#[test]
fn the_estimation_error_has_the_predicted_covariance() {
    let study = study("[20]", ACCELEROMETERS);
    let design = Design::new(&study).unwrap();
    let law = Law {
        algorithm: Algorithm::Molc,
        delay: Delay::steps(20),
        compensation: Compensation::Predictive,
        predictor: Predictor::Zoh,
    };
    let LoopController::Estimated(mut controller) = design.loop_controller(law).unwrap() else { panic!("sensors") };
    let est = controller.estimator().clone();
    let (plant, o) = (&design.discrete, &est.matrices);
    let sensors = study.hardware.sensors.as_ref().unwrap();
    let mut noise = Noise::new(&sensors.noise_rms, 7);
    let mut ground = SplitMix64::new(11);
    let states = plant.a.nrows();
    let (mut z, mut sum_sq) = (DVector::zeros(states), DVector::<f64>::zeros(states));
    let mut u = DVector::zeros(plant.b.ncols());
    let steps = 1 << 18;
    for _ in 0..steps {
        let d = ground.normal_pair().0 * sensors.ground_noise_rms;
        // Read before the update: the accelerometers feel the previous step's force.
        let mut y = &o.c * &z + &o.d * &u + &o.f * d;
        noise.add_to(y.as_mut_slice());
        u = DVector::from_column_slice(EstimatedController::step(&mut controller, y.as_slice()));
        let error = DVector::from_column_slice(controller.estimate()) - &z;
        sum_sq += error.component_mul(&error);
        z = &plant.a * &z + &plant.b * &u + &plant.e * d;
    }
    let predicted = est.filtered_covariance();
    for i in 0..states {
        let (measured, expected) = ((sum_sq[i] / steps as f64).sqrt(), predicted[(i, i)].sqrt());
        println!(
            "state {i}: RMS error {measured:.4e}, predicted {expected:.4e} ({:+.2} %)",
            (measured / expected - 1.0) * 100.0
        );
        assert!(relative(measured, expected) < 0.03, "state {i}: {measured} vs {expected}");
    }
}

/// One law's study: MPOLC with the trapezoid predictor at L = 20 on El Centro.
fn mpolc_study(extra: &str) -> Study {
    let text = std::fs::read_to_string(config_path()).unwrap();
    let text = text
        .replace("algorithms = [\"olc\", \"molc\"]", "algorithms = [\"molc\"]")
        .replace("delays = [0, 10, 20, 30]", "delays = [20]")
        .replace("compensation = [\"none\", \"predictive\"]", "compensation = [\"predictive\"]");
    Study::from_toml(&format!("{text}\n{extra}"), &config_path()).unwrap()
}

/// The controlled run of a one-law report.
fn controlled(report: &mpolc_core::study::suite::Report) -> &mpolc_core::study::suite::RunResult {
    let runs: Vec<_> = report.results.iter().filter(|r| r.algorithm != "none").collect();
    assert_eq!(runs.len(), 1);
    runs[0]
}

#[test]
fn a_force_limit_above_the_peak_changes_nothing() {
    let exact = run(&study("[0, 20]", ""), false).unwrap();
    let peak =
        exact.results.iter().filter_map(|r| r.metrics.as_ref().map(|m| m.peak_control_force_n[0])).fold(0.0, f64::max);
    assert!(peak > 0.0);
    let limited = run(&study("[0, 20]", &format!("[actuators]\nforce-limit = [{}]\n", 1.5 * peak)), false).unwrap();
    for (e, l) in exact.results.iter().zip(&limited.results) {
        assert_eq!(e.stable, l.stable);
        let (Some(a), Some(b)) = (e.metrics.as_ref(), l.metrics.as_ref()) else { continue };
        if e.algorithm == "none" {
            continue;
        }
        assert_eq!(l.saturation_percent.as_deref(), Some(&[0.0][..]));
        assert!(relative(b.rms_top_displacement_m(), a.rms_top_displacement_m()) < 1e-12);
        assert!(relative(b.peak_control_force_n[0], a.peak_control_force_n[0]) < 1e-12);
        assert!(relative(b.rms_control_force_n[0], a.rms_control_force_n[0]) < 1e-12);
    }
}

#[test]
fn a_force_limit_at_half_the_peak_is_kept_and_the_loop_stays_stable() {
    let exact = run(&mpolc_study(""), false).unwrap();
    let peak = controlled(&exact).metrics.as_ref().unwrap().peak_control_force_n[0];
    let limit = 0.5 * peak;
    let limited = run(&mpolc_study(&format!("[actuators]\nforce-limit = [{limit}]\n")), false).unwrap();
    let r = controlled(&limited);
    assert!(r.stable, "MPOLC L = 20 with a force limit at half its peak");
    let m = r.metrics.as_ref().unwrap();
    assert!(m.peak_control_force_n[0] <= limit * (1.0 + 1e-12), "{} > {limit}", m.peak_control_force_n[0]);
    let saturation = r.saturation_percent.as_ref().unwrap()[0];
    assert!(saturation > 0.0);
    println!(
        "limit {limit:.0} N: saturated {saturation:.2} % of steps, K_d {:.2} % (unlimited {:.2} %)",
        r.kd_percent.unwrap(),
        controlled(&exact).kd_percent.unwrap()
    );
}

#[test]
fn a_lag_of_zero_is_no_lag() {
    let limit = "force-limit = [1e9]\n";
    let without = run(&mpolc_study(&format!("[actuators]\n{limit}")), false).unwrap();
    let zero = run(&mpolc_study(&format!("[actuators]\n{limit}time-constant = [0.0]\n")), false).unwrap();
    let (a, b) = (controlled(&without), controlled(&zero));
    assert_eq!(a.metrics, b.metrics);
    assert_eq!(a.spectral_radius, b.spectral_radius);
}

#[test]
fn a_lag_moves_the_critical_delay_where_the_spectral_radius_says() {
    let family = Law {
        algorithm: Algorithm::Olc,
        delay: Delay::steps(0),
        compensation: Compensation::None,
        predictor: Predictor::Trapezoid,
    };
    let critical = |extra: &str| {
        let study = study("[0]", extra);
        let design = Design::new(&study).unwrap();
        let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
        mpolc_core::study::scans::scan_delays(
            &design,
            family,
            10,
            &plant,
            mpolc_core::study::config::TrueDelay::Offset(0),
            false,
        )
        .unwrap()
        .critical_delay
    };
    let lag = "[actuators]\ntime-constant = [0.01]\n";
    // Uncompensated OLC on Table 1: unstable from L = 2 with ideal actuators, from L = 1
    // with a 10 ms lag the design does not know, and from L = 2 again when it does.
    assert_eq!(critical(""), Some(2));
    assert_eq!(critical(lag), Some(1));
    assert_eq!(critical(&format!("{lag}design-for-dynamics = true\n")), Some(2));
    // The simulated loop agrees: bounded at L = 0, diverging at L = 1.
    let text = std::fs::read_to_string(config_path())
        .unwrap()
        .replace("algorithms = [\"olc\", \"molc\"]", "algorithms = [\"olc\"]");
    let text = text
        .replace("delays = [0, 10, 20, 30]", "delays = [0, 1]")
        .replace("compensation = [\"none\", \"predictive\"]", "compensation = [\"none\"]");
    let report = run(&Study::from_toml(&format!("{text}\n{lag}"), &config_path()).unwrap(), false).unwrap();
    let by_delay =
        |l: usize| report.results.iter().find(|r| r.algorithm == "olc" && r.delay == Delay::steps(l)).unwrap();
    assert!(by_delay(0).stable && by_delay(0).unstable_step.is_none());
    assert!(by_delay(1).spectral_radius >= 1.0 && by_delay(1).unstable_step.is_some());
}

#[test]
fn the_ideal_true_plant_is_the_design_discretisation_bit_for_bit() {
    // Python's loop analyses reuse a controller's own discretisation when it is run on its
    // design model without sensors or lags (TruePlant::new_or_reuse), instead of building
    // this TruePlant again; elsewhere they must get exactly what TruePlant::new builds.
    let model = Model::chung_tendon_3();
    let ideal = mpolc_core::devices::assembly::Hardware::ideal(model.actuators());
    let design = discretize(&model.state_space(), 0.01).unwrap();
    let plant = TruePlant::new(&model, &ideal, 0.01).unwrap();
    assert_eq!(plant, TruePlant::ideal(model.state_space(), design.clone()));
    assert_eq!(TruePlant::new_or_reuse(&model, &ideal, 0.01, &model, &design).unwrap(), plant);
    let mut lagged = ideal.clone();
    lagged.actuators.time_constant_s = vec![0.02];
    let softer = Model::new(
        model.mass().clone(),
        model.damping().clone(),
        model.stiffness() * 0.9,
        model.control_location().clone(),
        model.load_location().clone(),
    )
    .unwrap();
    for (m, hardware, dt) in [(&model, &lagged, 0.01), (&model, &ideal, 0.005), (&softer, &ideal, 0.01)] {
        let reused = TruePlant::new_or_reuse(m, hardware, dt, &model, &design).unwrap();
        assert_eq!(reused, TruePlant::new(m, hardware, dt).unwrap());
        assert_ne!(reused.discrete, design, "a plant other than the design's must not be the design's");
    }
}
