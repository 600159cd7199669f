//! Helpers shared by the integration tests: the SciPy reference vectors
//! (`tests/reference/scipy_vectors.json`, made by `tests/reference/make_vectors.py`) and
//! error measures computed here, independently of the library.

// Each test module uses a different subset.
#![allow(dead_code)]

use mpolc_core::numerics::linalg::from_rows;
use nalgebra::DMatrix;
use serde_json::Value;

/// The SciPy reference vectors.
pub const VECTORS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/reference/scipy_vectors.json");

/// The parsed reference vectors.
pub fn vectors() -> Value {
    let text = std::fs::read_to_string(VECTORS).unwrap_or_else(|e| panic!("{VECTORS}: {e}"));
    serde_json::from_str(&text).expect("scipy_vectors.json parses")
}

/// A row-major nested JSON list as a matrix.
pub fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("matrix is a list of lists of numbers");
    from_rows(&rows).expect("matrix is not ragged")
}

/// ‖x − reference‖_F / ‖reference‖_F.
pub fn rel(x: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    assert_eq!(x.shape(), reference.shape(), "shape");
    (x - reference).norm() / reference.norm()
}

/// ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖_F / ‖P‖_F, computed here independently of src.
pub fn independent_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let s = r + b.transpose() * p * b;
    let k = s.lu().solve(&(b.transpose() * p * a)).expect("R + BᵀPB invertible");
    let res = a.transpose() * p * a - p - a.transpose() * p * b * k + q;
    res.norm() / p.norm()
}

/// Runs `f` on a helper thread and gives up after `seconds` (`None`): a loop that does not
/// end fails its test instead of hanging the suite (the stuck thread spins until exit).
pub fn within<T: Send + 'static>(seconds: u64, f: impl FnOnce() -> T + Send + 'static) -> Option<T> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(std::time::Duration::from_secs(seconds)).ok()
}

/// `x ≤ tol`, false for NaN (a NaN measure fails the check).
pub fn at_most(x: f64, tol: f64) -> bool {
    x <= tol
}

/// configs/kobe-sensors.toml (accelerometers, filter, force limit, lag) with `replace`d
/// text and `extra` sections.
pub fn kobe_sensors(replace: &[(&str, &str)], extra: &str) -> mpolc_core::study::config::Study {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/kobe-sensors.toml");
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (from, to) in replace {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    mpolc_core::study::config::Study::from_toml(&format!("{text}\n{extra}"), &path).unwrap()
}

/// A sweep row and the suite's run of the same law: the same law, ρ and K_d to the bit, and
/// the same K_u, peak and criteria.
pub fn assert_sweep_row_is_run(row: &mpolc_core::study::sweep::SweepRow, r: &mpolc_core::study::suite::RunResult) {
    assert_eq!((row.algorithm, row.delay, row.compensation), (r.algorithm, r.delay, r.compensation));
    assert_eq!(row.spectral_radius.to_bits(), r.spectral_radius.to_bits(), "{row:?}");
    assert_eq!(row.stable, r.stable);
    assert_eq!(row.kd_percent.map(f64::to_bits), r.kd_percent.map(f64::to_bits), "{row:?}");
    assert_eq!(row.ku_percent, r.ku_percent);
    assert_eq!(row.peak_top_displacement_m, r.peak_top_displacement_m);
    assert_eq!(row.criteria, r.criteria);
}

/// The law of `algorithm` designed for a delay of `delay_steps` whole steps.
pub fn law(
    algorithm: mpolc_core::control::controller::Algorithm,
    delay_steps: usize,
    compensation: mpolc_core::control::controller::Compensation,
    predictor: mpolc_core::control::predictor::Predictor,
) -> mpolc_core::control::controller::Law {
    use mpolc_core::control::controller::{Delay, Law};
    Law { algorithm, delay: Delay::steps(delay_steps), compensation, predictor }
}

/// Table 1 (SI, Δt = 0.01 s) and an OLC law at L = 0 whose gain is 20 times the designed one
/// (R = 1488400) with its sign turned: positive feedback, a loop that grows by orders of
/// magnitude a second (the divergence tests).
pub fn growing_table1_olc() -> (
    mpolc_core::structure::model::Model,
    mpolc_core::structure::discretize::Discrete,
    mpolc_core::control::controller::Controller,
) {
    use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains};
    use mpolc_core::control::predictor::Predictor;

    let model = mpolc_core::structure::model::Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = mpolc_core::structure::discretize::discretize(&ss, 0.01).unwrap();
    let q = mpolc_core::study::config::energy_weight(&model);
    let r = DMatrix::from_element(1, 1, 1488400.0);
    let mut gains = mpolc_core::control::gains::olc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    gains.kss *= -20.0;
    let law = law(Algorithm::Olc, 0, Compensation::None, Predictor::Zoh);
    let controller = Controller::new(&ss, &plant, Gains::Olc(&gains), law).unwrap();
    (model, plant, controller)
}

/// That `z`, the history of a run that ended unstable at `step` (`states` entries a step),
/// stops at the first state past `DIVERGED`: it holds the steps before, its largest entry is
/// at most `DIVERGED` and, growing by less than 10⁶ a step, above 10⁻⁶ of it.
pub fn assert_stopped_past_the_ceiling(z: &[f64], states: usize, step: usize) {
    use mpolc_core::analysis::simulate::DIVERGED;
    assert_eq!(z.len(), states * step);
    let largest = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(largest <= DIVERGED && largest > DIVERGED * 1e-6, "{largest:e} at step {step}");
}
