//! Bounded work (issue 31 §3): sizes and amounts of work refused before anything is
//! allocated or started, with the key and the cap in the message; and the delay scan's
//! progress, whose radii must be those of one closed loop per delay.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use mpolc_core::control::controller::Delay;
use mpolc_core::control::controller::{Algorithm, Compensation, Law};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::TruePlant;
use mpolc_core::limits::{self, DEFAULT_MAX_RUNS, InputError, MAX_RUNS_CEILING, MAX_SCAN_DELAY, MAX_STOREYS};
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::structure::building::{Actuator, BuildingError, Damping, Key, ShearBuilding};
use mpolc_core::study::config::Study;
use mpolc_core::study::scans::{scan_delays_with_progress, scan_work};
use mpolc_core::study::suite::Design;
use mpolc_core::study::sweep::{Grid, GroundMotion, SweepError, run_grid, run_sweep};

use crate::common::within;

fn configs() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn uniform(storeys: Option<usize>, stiffness: Vec<f64>) -> ShearBuilding {
    ShearBuilding {
        mass: vec![1.0e5],
        storey_stiffness: stiffness,
        damping: Damping::Rayleigh { ratio: 0.02, modes: [1, 2] },
        storeys,
        actuators: vec![Actuator { storey: 1, gain: 3.2e7 }],
    }
}

#[test]
fn too_many_storeys_are_refused_before_any_matrix() {
    // 100 000 storeys would be an 80 GB matrix: the refusal must come at once (a helper
    // thread with a deadline: an allocation attempt would abort or take minutes).
    let refused = within(10, || uniform(Some(100_000), vec![2.0e8]).model().unwrap_err()).expect("refused at once");
    assert_eq!(refused.key(), Key::Storeys);
    assert_eq!(refused.to_string(), format!("100000 storeys is more than the {MAX_STOREYS} supported"));
    // Counted from a list, the list is the key.
    let from_list = uniform(None, vec![2.0e8; MAX_STOREYS + 1]).model().unwrap_err();
    assert!(matches!(from_list, BuildingError::TooManyStoreys { key: Key::StoreyStiffness, .. }), "{from_list:?}");
    // The cap itself is built.
    let model = uniform(Some(MAX_STOREYS), vec![2.0e8]).model().unwrap();
    assert_eq!(model.dofs(), MAX_STOREYS);
}

#[test]
fn too_many_storeys_in_a_study_name_the_key() {
    let text = std::fs::read_to_string(configs().join("tall50.toml")).unwrap();
    let text = text.replacen("damping = { ratio", "storeys = 100000\ndamping = { ratio", 1);
    // With a list of 50 values, `storeys = 100000` is the count, refused as too many
    // before the lengths are compared.
    let err = Study::from_toml(&text, &configs().join("test.toml")).unwrap_err().to_string();
    assert!(
        err.ends_with(&format!(
            "model.shear-building.storeys: 100000 storeys is more than the {MAX_STOREYS} supported"
        )),
        "{err}"
    );
}

#[test]
fn an_absurd_factor_count_is_refused_before_the_list() {
    let text = std::fs::read_to_string(configs().join("sweep.toml")).unwrap();
    let text = text.replacen("count = 13", "count = 10000000", 1);
    let err = within(10, move || Study::from_toml(&text, &configs().join("test.toml")).unwrap_err().to_string())
        .expect("refused at once");
    assert!(
        err.ends_with(&format!(
            "sweep.control-weight-factor.count: 10000000 factors is more than the {} supported",
            limits::MAX_SWEEP_FACTORS
        )),
        "{err}"
    );
}

#[test]
fn the_runs_cap_and_its_bounds() {
    assert_eq!(limits::runs_cap(None), Ok(DEFAULT_MAX_RUNS));
    assert_eq!(limits::runs_cap(Some(7)), Ok(7));
    assert_eq!(limits::runs_cap(Some(MAX_RUNS_CEILING as i64)), Ok(MAX_RUNS_CEILING));
    for bad in [0, -3, MAX_RUNS_CEILING as i64 + 1] {
        assert_eq!(limits::runs_cap(Some(bad)), Err(InputError::RunsCap { cap: bad }));
    }
    assert_eq!(
        limits::sweep_runs(11, 10).unwrap_err().at("--max-runs").to_string(),
        "--max-runs: the sweep would make 11 runs, more than the cap of 10; raise the cap to run it"
    );
    assert_eq!(limits::sweep_runs(10, 10), Ok(10));
}

#[test]
fn a_sweep_over_its_cap_does_no_work() {
    let study = Study::load(&configs().join("sweep.toml")).unwrap();
    // 3 records × 13 factors × 2 algorithms × (1 ideal + 40 delays × 2 compensations).
    let planned = 3 * 13 * 2 * (1 + 40 * 2);
    let started = AtomicU64::new(0);
    let progress = |done: u64| {
        started.fetch_max(done, Ordering::Relaxed);
    };
    let never = AtomicBool::new(false);
    let err = run_sweep(&study, planned - 1, &progress, &never).unwrap_err();
    assert!(
        matches!(err, SweepError::TooManyRuns(InputError::Runs { runs, cap }) if runs == planned && cap == planned - 1)
    );
    assert_eq!(started.load(Ordering::Relaxed), 0, "no run may start");

    // The grid of Python's simulate_many: the same rule, one run over.
    let nominal = Grid::nominal(&study.model);
    let grid = Grid {
        model: &study.model,
        plants: &nominal,
        dt: study.dt,
        algorithms: &study.algorithms,
        laws: vec![Law {
            algorithm: Algorithm::Olc,
            delay: Delay::steps(0),
            compensation: Compensation::None,
            predictor: Predictor::Trapezoid,
        }],
        control_weight_factors: &[1.0, 2.0],
        devices: vec![(Default::default(), study.hardware.clone())],
        pade_order: study.pade_order,
    };
    let ground = vec![GroundMotion { name: "pulse".into(), acceleration: vec![1.0; 50] }; 2];
    let err = run_grid(&grid, &ground, 3, &progress, &never).unwrap_err();
    assert!(matches!(err, SweepError::TooManyRuns(InputError::Runs { runs: 4, cap: 3 })), "{err:?}");
    let report = run_grid(&grid, &ground, 4, &progress, &never).unwrap();
    assert_eq!(report.rows.len(), 4);
    assert_eq!(started.load(Ordering::Relaxed), 4);
}

#[test]
fn the_scan_delay_cap() {
    assert_eq!(limits::scan_delay(MAX_SCAN_DELAY as i64), Ok(MAX_SCAN_DELAY));
    assert_eq!(limits::scan_delay(0), Ok(0));
    for bad in [-1, MAX_SCAN_DELAY as i64 + 1, 1000] {
        let message = limits::scan_delay(bad).unwrap_err().at("--max-delay").to_string();
        assert_eq!(
            message,
            format!(
                "--max-delay: must be from 0 to {MAX_SCAN_DELAY} steps for a stability scan (its cost grows as the \
                 fourth power of the delay), got {bad}"
            )
        );
    }
}

#[test]
fn the_scan_with_progress_gives_one_loop_per_delay_and_all_its_work() {
    // Today's method, delay by delay: the spectral radius of the law's closed loop
    // (`Controller::closed_loop`, as Python's critical_delay computes it), for L ≤ 60.
    let study = Study::load(&configs().join("elcentro.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::ideal(design.continuous.clone(), design.discrete.clone());
    let max = 60;
    for (algorithm, compensation, predictor) in [
        (Algorithm::Olc, Compensation::None, Predictor::Trapezoid),
        (Algorithm::Molc, Compensation::None, Predictor::Trapezoid),
        (Algorithm::Olc, Compensation::Predictive, Predictor::Trapezoid),
        (Algorithm::Molc, Compensation::Predictive, Predictor::Zoh),
    ] {
        let template = Law { algorithm, delay: Delay::steps(0), compensation, predictor };
        let work = AtomicU64::new(0);
        let scan = scan_delays_with_progress(
            &design,
            template,
            max,
            &plant,
            mpolc_core::study::config::TrueDelay::Offset(0),
            false,
            &|w| {
                work.fetch_add(w, Ordering::Relaxed);
            },
        )
        .unwrap();
        assert_eq!(work.load(Ordering::Relaxed), scan_work(max), "{template:?}");
        assert_eq!(scan.spectral_radius.len(), max + 1);
        for (l, rho) in scan.spectral_radius.iter().enumerate() {
            let c = design.controller(Law { delay: Delay::steps(l), ..template }).unwrap();
            let direct = spectral_radius(&c.closed_loop(&design.discrete).0);
            let rho = rho.expect("no delay offset");
            assert!((rho - direct).abs() <= 1e-12, "{template:?} L={l}: {rho} vs {direct}");
        }
        let first_unstable = scan.spectral_radius.iter().position(|r| r.is_some_and(|r| r >= 1.0));
        assert_eq!(scan.critical_delay, first_unstable);
    }
    // Σ (L + 1)³ for L = 0…3 = 1 + 8 + 27 + 64.
    assert_eq!(scan_work(3), 100);
}

#[test]
fn the_responses_with_progress_count_every_curve() {
    let study = Study::load(&configs().join("elcentro.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::ideal(design.continuous.clone(), design.discrete.clone());
    let laws = mpolc_core::study::suite::laws(&study);
    let grid = mpolc_core::analysis::frequency::linear_grid(0.0, 25.0, 40);
    let modes: Vec<f64> = study.model.modes().iter().map(|m| m.frequency_hz).collect();
    let steps = AtomicU64::new(0);
    // A delay offset of −15 leaves out the laws with L < 15: they still count as done.
    for offset in [0, -15] {
        steps.store(0, Ordering::Relaxed);
        let with = mpolc_core::study::scans::responses_with_progress(
            &design,
            &laws,
            &plant,
            mpolc_core::study::config::TrueDelay::Offset(offset),
            &grid,
            &modes,
            &|| {
                steps.fetch_add(1, Ordering::Relaxed);
            },
        )
        .unwrap();
        assert_eq!(steps.load(Ordering::Relaxed), laws.len() as u64 + 1);
        let without = mpolc_core::study::scans::responses(
            &design,
            &laws,
            &plant,
            mpolc_core::study::config::TrueDelay::Offset(offset),
            &grid,
            &modes,
        )
        .unwrap();
        assert_eq!(with, without);
        assert_eq!(with.len() < laws.len() + 1, offset != 0);
    }
}

#[test]
fn a_model_of_more_degrees_of_freedom_than_the_cap_is_refused() {
    use mpolc_core::structure::model::{Model, ModelError};
    use nalgebra::DMatrix;
    let model = |n: usize| {
        let k = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                2.0e6
            } else if i.abs_diff(j) == 1 {
                -1.0e6
            } else {
                0.0
            }
        });
        Model::new(
            DMatrix::identity(n, n) * 1.0e3,
            &k * 1e-3,
            k,
            DMatrix::from_element(n, 1, 1.0),
            DMatrix::from_element(n, 1, -1.0e3),
        )
    };
    assert!(model(limits::MAX_DOFS).is_ok());
    let err = model(limits::MAX_DOFS + 1).unwrap_err();
    assert_eq!(err, ModelError::TooManyDofs { dofs: limits::MAX_DOFS + 1 });
    assert!(err.to_string().contains(&format!("more than the {} supported", limits::MAX_DOFS)), "{err}");
}
