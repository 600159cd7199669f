//! One loop on every path (issue 29 §1): the loop as built (sensors read before the
//! actuator update, Kalman filter, lags, a true delay of its own) is one definition
//! (`devices::assembly`), and its exact linear loop, its simulation and its stationary RMS
//! agree with each other.

use std::path::{Path, PathBuf};

use mpolc_core::analysis::hardware_run;
use mpolc_core::analysis::metrics::{ResponseModel, actuator_force_factors};
use mpolc_core::analysis::simulate::RunOptions;
use mpolc_core::analysis::stationary::{SampledPlant, StationaryError, built_response, response};
use mpolc_core::control::controller::{Algorithm, Compensation, Delay, Law};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{LoopController, TruePlant, flight};
use mpolc_core::devices::sensors::Noise;
use mpolc_core::ground::excitation::{Amplitude, KanaiTajimi, SplitMix64, SynthSpec, synthesize};
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::study::config::Study;
use mpolc_core::study::rms::{RmsError, analyse};
use mpolc_core::study::suite::Design;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::common::{assert_sweep_row_is_run, kobe_sensors, law};

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/elcentro.toml")
}

/// The bundled El Centro study with `delays` and `extra` sections.
fn study(delays: &str, extra: &str) -> Study {
    let text = std::fs::read_to_string(config_path())
        .unwrap()
        .replace("delays = [0, 10, 20, 30]", &format!("delays = {delays}"));
    Study::from_toml(&format!("{text}\n{extra}"), &config_path()).unwrap()
}

fn sensors(noise: &str) -> String {
    format!(
        "[sensors]\noutputs = [\"absolute-acceleration:1\", \"absolute-acceleration:2\", \"absolute-acceleration:3\", \
         \"ground-acceleration\"]\nnoise-rms = [{noise}]\n[estimator]\nground-noise-rms = 1.0\n"
    )
}

const LAG: &str = "[actuators]\ntime-constant = [0.004]\n";

/// Four laws of the study's delays and one designed for 10.5 steps.
fn laws() -> [Law; 5] {
    [
        law(Algorithm::Olc, 0, Compensation::None, Predictor::Trapezoid),
        law(Algorithm::Molc, 0, Compensation::None, Predictor::Trapezoid),
        law(Algorithm::Olc, 10, Compensation::Predictive, Predictor::Zoh),
        law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid),
        Law {
            delay: Delay::in_steps(10.5, 0.01).unwrap(),
            ..law(Algorithm::Molc, 0, Compensation::Predictive, Predictor::Trapezoid)
        },
    ]
}

/// The simulation of the loop as built (`hardware_run::run`, noiseless sensors) is its
/// exact linear loop (`LoopController::closed_loop`) step by step: with accelerometers read
/// before the update, an unmodelled lag, and true delays other than the design delay, at
/// whole and fractional design delays.
#[test]
fn the_simulation_of_the_built_loop_is_its_linear_loop() {
    let record = &study("[0, 10]", "").records[0].record.acceleration[..1500];
    let mut checked = 0;
    for extra in
        [sensors("1e-9, 1e-9, 1e-9, 1e-9"), format!("{}{LAG}", sensors("1e-9, 1e-9, 1e-9, 1e-9")), LAG.to_owned()]
    {
        let study = study("[0, 10]", &extra);
        let design = Design::new(&study).unwrap();
        // The filter designed for small noise, the run without any.
        let mut hardware = study.hardware.clone();
        if let Some(s) = hardware.sensors.as_mut() {
            s.noise_rms.fill(0.0);
        }
        let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
        let responses = ResponseModel::new(&study.model, &study.model.state_space());
        let n2 = 2 * study.model.dofs();
        for law in laws() {
            let c = design.loop_controller(law).unwrap();
            for offset in [0i64, 2, -1] {
                let Some(actual) = law.delay.plus_steps(offset) else { continue };
                // The plant as built with the fraction of the true delay (10.5-step law).
                let plant = plant.for_true_delay(actual).unwrap();
                let options =
                    RunOptions { bound: f64::INFINITY, actual_delay: flight(law, actual), keep_history: true };
                let run = hardware_run::run(&plant, &hardware, &responses, record, &c, &options);
                let z = run.run.history.unwrap().z;
                let (phi, gamma) = c.closed_loop(&plant, actual).unwrap();
                let mut x: DVector<f64> = DVector::zeros(phi.nrows());
                let (mut worst, mut peak) = (0.0f64, 0.0f64);
                // An unstable loop's run stops at the bound (here: at overflow).
                for (k, &d) in record.iter().enumerate().take(z.len() / n2) {
                    for i in 0..n2 {
                        worst = worst.max((x[i] - z[k * n2 + i]).abs());
                        peak = peak.max(x[i].abs());
                    }
                    x = &phi * &x + &gamma * d;
                }
                let label = format!("{extra:?} {law:?} true delay {actual}");
                eprintln!(
                    "{label}: {} steps, ρ {:.5}, worst {:.1e} of the peak",
                    z.len() / n2,
                    spectral_radius(&phi),
                    worst / peak
                );
                assert!(worst <= 1e-8 * peak, "{label}: {worst:e} of {peak:e}");
                checked += 1;
            }
        }
    }
    assert!(checked >= 30, "{checked}");
}

/// A matrix S with S Sᵀ = cov.
fn factor(cov: &DMatrix<f64>) -> DMatrix<f64> {
    let e = SymmetricEigen::new(cov.clone());
    &e.eigenvectors * DMatrix::from_diagonal(&e.eigenvalues.map(|l| l.max(0.0).sqrt()))
}

/// RMS top displacement and RMS force (N) of a long run of `c` on `sampled` (the loop
/// plant of `plant` with the ground filter, exactly sampled) driven by white noise and the
/// sensors' own noise, the computed forces reaching the plant after `actual`: its whole
/// steps in a line of forces in flight, its fraction μ as s_{k+1} = Φ s_k + Γ₀ u_k +
/// Γ₁ u_{k−1} + η_k, the force metered at t_k being the one acting then (u_{k−1} for μ > 0).
/// The sensors are read at t_k from the held input, the force acting then.
fn long_run(
    plant: &TruePlant,
    sampled: &SampledPlant,
    c: &LoopController,
    actual: Delay,
    noise_rms: &[f64],
    force_factor: f64,
) -> (f64, f64) {
    let (steps, warmup) = (1usize << 19, 1usize << 12);
    let mut c = c.clone();
    c.reset();
    let dim = sampled.phi.nrows();
    let (s, nf) = (sampled.states, sampled.ground.ncols());
    let noise = factor(&sampled.noise);
    let outputs = plant.loop_outputs();
    let mut sensor_noise = Noise::new(noise_rms, 5);
    let mut rng = SplitMix64::new(2029);
    let nc = sampled.gamma.ncols();
    let mut ring = vec![0.0; flight(c.law(), actual).unwrap_or(0) * nc];
    let mut head = 0;
    let (mut x, mut xi) = (DVector::zeros(dim), DVector::zeros(dim));
    let (mut top2, mut force2) = (0.0, 0.0);
    let mut previous = DVector::zeros(nc);
    for k in 0..warmup + steps {
        let d = (&sampled.ground * x.rows(s, nf))[(0, 0)];
        let (applied, computed): (Vec<f64>, Vec<f64>) = match &mut c {
            LoopController::FullState(f) => {
                let applied = f.step(&x.as_slice()[..f.states()], d).to_vec();
                (applied, f.computed().to_vec())
            }
            LoopController::Estimated(e) => {
                let o = outputs.as_ref().unwrap();
                // The loop plant's state: [x; held input], after the filter's states.
                let mut loop_state: Vec<f64> = x.as_slice()[..s].to_vec();
                loop_state.extend_from_slice(&x.as_slice()[s + nf..]);
                let mut y = &o.c * DVector::from_vec(loop_state) + &o.f * d;
                sensor_noise.add_to(y.as_mut_slice());
                let applied = e.step(y.as_slice()).to_vec();
                (applied, e.controller().computed().to_vec())
            }
        };
        let u = if flight(c.law(), actual).is_none() {
            applied
        } else if ring.is_empty() {
            computed
        } else {
            let out = ring[head..head + nc].to_vec();
            ring[head..head + nc].copy_from_slice(&computed);
            head = (head + nc) % ring.len();
            out
        };
        let u = DVector::from_vec(u);
        let acting = if sampled.gamma_previous.is_some() { &previous } else { &u };
        if k >= warmup {
            top2 += x[plant.floors - 1].powi(2);
            force2 += (force_factor * acting[0]).powi(2);
        }
        for pair in xi.as_mut_slice().chunks_mut(2) {
            let (a, b) = rng.normal_pair();
            pair[0] = a;
            if pair.len() > 1 {
                pair[1] = b;
            }
        }
        x = &sampled.phi * &x + &sampled.gamma * &u + &noise * &xi;
        if let Some(g1) = &sampled.gamma_previous {
            x += g1 * &previous;
        }
        previous = u;
    }
    ((top2 / steps as f64).sqrt(), (force2 / steps as f64).sqrt())
}

/// The stationary RMS of the estimated loop (ground filter, structure, held input, delay
/// line, predictor and Kalman filter in one Lyapunov equation, the sensor noise a second
/// white input) is a long simulation of it, within 3 %: at the design delay and at a true
/// delay of its own.
#[test]
fn the_estimated_loop_rms_is_a_long_simulation() {
    let study = study("[0, 10]", &sensors("0.05, 0.05, 0.05, 0.02"));
    let design = Design::new(&study).unwrap();
    let kt = KanaiTajimi::new(15.6, 0.6, Some(1.0), None, None).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let structure = study.model.state_space();
    let free = response(
        &study.model,
        &structure,
        &SampledPlant::new(&structure, &kt.filter(), study.dt).unwrap(),
        None,
        None,
        f64::NAN,
    )
    .unwrap();
    let rms_free = free.rms_top_displacement_m().unwrap();
    let noise_rms = &study.hardware.sensors.as_ref().unwrap().noise_rms;
    let b = actuator_force_factors(&study.model)[0];
    let mut compared = 0;
    for (law, offset) in [(laws()[0], 0), (laws()[2], 0), (laws()[2], 1), (laws()[3], 0)] {
        let c = design.loop_controller(law).unwrap();
        let actual = law.delay.plus_steps(offset).unwrap();
        let sampled = SampledPlant::of_loop(&plant, &kt.filter(), actual).unwrap();
        let exact = built_response(&study.model, &plant, &sampled, &c, actual, noise_rms, &[], rms_free).unwrap();
        let rho = spectral_radius(&c.closed_loop(&plant, actual).unwrap().0);
        let label = format!("{law:?} true delay {actual}");
        assert!(exact.stable, "{label}: ρ {rho}");
        assert!((exact.spectral_radius - rho.max((-0.6f64 * 15.6 * study.dt).exp())).abs() < 1e-6, "{label}");
        let (top, force) = (exact.rms_top_displacement_m().unwrap(), exact.rms_control_force_n.as_ref().unwrap()[0]);
        let (sim_top, sim_force) = long_run(&plant, &sampled, &c, actual, noise_rms, b);
        let (e_top, e_force) = (sim_top / top - 1.0, sim_force / force - 1.0);
        eprintln!(
            "{label}: RMS top {top:.5e} m (sim {:+.2} %), force {force:.5e} N (sim {:+.2} %)",
            e_top * 100.0,
            e_force * 100.0
        );
        assert!(e_top.abs() < 0.03 && e_force.abs() < 0.03, "{label}: {e_top:+.4} {e_force:+.4}");
        compared += 1;
    }
    assert_eq!(compared, 4);
}

/// The uncontrolled structure's stationary RMS top displacement under the Kanai–Tajimi
/// filter `kt`, sampled with the study's step.
fn uncontrolled_rms(study: &Study, kt: &KanaiTajimi) -> f64 {
    let structure = study.model.state_space();
    let sampled = SampledPlant::new(&structure, &kt.filter(), study.dt).unwrap();
    response(&study.model, &structure, &sampled, None, None, f64::NAN).unwrap().rms_top_displacement_m().unwrap()
}

/// Asserts that the stationary RMS (top displacement, force) of each law of `cases` on the
/// true delay given with it, in the El Centro study with `extra` and design delays
/// `delays`, is a long simulation of the same loop within 3 % (2¹⁹ steps after 2¹² of
/// warm-up); returns the number of cases.
fn rms_is_a_long_run(delays: &str, extra: &str, cases: &[(Law, Delay)]) -> usize {
    let kt = KanaiTajimi::new(15.6, 0.6, Some(1.0), None, None).unwrap();
    let study = study(delays, extra);
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let rms_free = uncontrolled_rms(&study, &kt);
    let noise_rms = study.hardware.sensors.as_ref().map_or_else(Vec::new, |s| s.noise_rms.clone());
    let b = actuator_force_factors(&study.model)[0];
    for &(law, actual) in cases {
        let c = design.loop_controller(law).unwrap();
        let sampled = SampledPlant::of_loop(&plant, &kt.filter(), actual).unwrap();
        assert!(sampled.gamma_previous.is_some());
        let exact = built_response(&study.model, &plant, &sampled, &c, actual, &noise_rms, &[], rms_free).unwrap();
        let label = format!("sensors {} {law:?} true delay {} steps", !extra.is_empty(), actual.total_steps());
        assert!(exact.stable, "{label}: ρ {}", exact.spectral_radius);
        let top = exact.rms_top_displacement_m().unwrap();
        let force = exact.rms_control_force_n.as_ref().unwrap()[0];
        let (sim_top, sim_force) = long_run(&plant, &sampled, &c, actual, &noise_rms, b);
        let (e_top, e_force) = (sim_top / top - 1.0, sim_force / force - 1.0);
        eprintln!(
            "{label}: ρ {:.5}, RMS top {top:.5e} m (sim {:+.2} %), force {force:.5e} N (sim {:+.2} %)",
            exact.spectral_radius,
            e_top * 100.0,
            e_force * 100.0
        );
        assert!(e_top.abs() < 0.03 && e_force.abs() < 0.03, "{label}: {e_top:+.4} {e_force:+.4}");
    }
    cases.len()
}

/// The stationary RMS at a fractional true delay (the plant's Γ₁ u_{k−1}, the force
/// metered at t_k the previous one, accelerometers reading it) is a long simulation of the
/// same loop, within 3 %: laws of Table 1's structure designed for 2 steps on true plants
/// of 2.4 and 1.6 steps, on the paper's loop and on the estimated loop (measured: top
/// displacement −0.32 to −0.43 %, force −0.19 to −0.55 %).
#[test]
fn the_rms_at_a_fractional_true_delay_is_a_long_simulation() {
    let designed = [
        law(Algorithm::Olc, 2, Compensation::Predictive, Predictor::Zoh),
        law(Algorithm::Olc, 2, Compensation::Predictive, Predictor::Trapezoid),
    ];
    let cases: Vec<(Law, Delay)> =
        designed.into_iter().flat_map(|l| [2.4, 1.6].map(|steps| (l, Delay::in_steps(steps, 0.01).unwrap()))).collect();
    let compared: usize =
        [String::new(), sensors("0.05, 0.05, 0.05, 0.02")].iter().map(|e| rms_is_a_long_run("[0, 2]", e, &cases)).sum();
    assert_eq!(compared, 8);
}

/// The stationary RMS of the estimated loop at a fractional design delay (the filter
/// predicting with B₀ u_k + B₁ u_{k−1}, accelerometers reading the force acting at t_k) is a
/// long simulation of it within 3 %, at its design delay and at a true delay a step longer.
#[test]
fn the_estimated_rms_at_a_fractional_design_delay_is_a_long_simulation() {
    let (d25, d35) = (Delay::in_steps(2.5, 0.01).unwrap(), Delay::in_steps(3.5, 0.01).unwrap());
    let at = |algorithm, delay, predictor| Law { algorithm, delay, compensation: Compensation::Predictive, predictor };
    let cases = [
        (at(Algorithm::Olc, d25, Predictor::Zoh), d25),
        (at(Algorithm::Olc, d25, Predictor::Trapezoid), d35),
        (at(Algorithm::Molc, d25, Predictor::Trapezoid), d25),
    ];
    assert_eq!(rms_is_a_long_run(r#"["25 ms"]"#, &sensors("0.05, 0.05, 0.05, 0.02"), &cases), 3);
}

/// `mpolc rms` runs the loop as built and the `[plant]` true plants, and refuses a force
/// limit naming the key.
#[test]
fn rms_of_a_study_runs_the_loop_as_built() {
    let extra = format!(
        "{}[plant]\ndelay-offset = [0, 1]\n[excitation.kanai-tajimi]\nomega-g = 15.6\nzeta-g = 0.6\nrms = 1.0\n",
        sensors("0.05, 0.05, 0.05, 0.02")
    );
    let study = study("[0, 10]", &extra);
    let kt = study.excitation.unwrap();
    let report = analyse(&study, &kt).unwrap();
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let laws = mpolc_core::study::suite::laws(&study);
    // Two true plants: each the uncontrolled structure, then every law whose true delay exists.
    assert_eq!(report.results.iter().filter(|r| r.algorithm == "none").count(), 2);
    for r in report.results.iter().filter(|r| r.algorithm != "none") {
        let law = *laws
            .iter()
            .find(|l| {
                l.delay == r.delay && l.algorithm.as_str() == r.algorithm && l.compensation.as_str() == r.compensation
            })
            .unwrap();
        let rho = spectral_radius(&design.loop_controller(law).unwrap().closed_loop(&plant, r.actual_delay).unwrap().0);
        assert!((r.spectral_radius - rho.max((-0.6f64 * 15.6 * study.dt).exp())).abs() < 1e-9, "{r:?} vs {rho}");
    }
    let limited = self::study("[0, 10]", &format!("{extra}[actuators]\nforce-limit = [1000.0]\n"));
    let err = analyse(&limited, &kt).unwrap_err();
    assert!(matches!(err, RmsError::Stationary(StationaryError::ForceLimit)), "{err}");
    assert!(err.to_string().contains("actuators.force-limit"), "{err}");
}

/// The loop as `mpolc run` runs it, over a long synthetic Kanai–Tajimi record
/// (ground/excitation.rs; the ground acceleration held over each step, the stationary
/// analysis's acting continuously between samples), has the stationary RMS within 3 %.
#[test]
fn a_long_synthetic_record_through_the_built_loop_has_the_stationary_rms() {
    let study = study("[0, 10]", &sensors("0.05, 0.05, 0.05, 0.02"));
    let design = Design::new(&study).unwrap();
    let kt = KanaiTajimi::new(15.6, 0.6, Some(1.0), None, None).unwrap();
    let spec = SynthSpec { duration: 4000.0, dt: study.dt, seed: 17, envelope: None, amplitude: Amplitude::Model };
    let ground = synthesize(&kt, &spec).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let structure = study.model.state_space();
    let responses = ResponseModel::new(&study.model, &structure);
    let noise_rms = &study.hardware.sensors.as_ref().unwrap().noise_rms;
    for law in [laws()[0], laws()[2]] {
        let c = design.loop_controller(law).unwrap();
        let sampled = SampledPlant::of_loop(&plant, &kt.filter(), law.delay).unwrap();
        let exact = built_response(&study.model, &plant, &sampled, &c, law.delay, noise_rms, &[], 1.0).unwrap();
        let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
        let run = hardware_run::run(&plant, &study.hardware, &responses, &ground, &c, &options);
        let m = run.run.metrics.unwrap();
        let (top, force) = (exact.rms_top_displacement_m().unwrap(), exact.rms_control_force_n.as_ref().unwrap()[0]);
        let (e_top, e_force) = (m.rms_top_displacement_m() / top - 1.0, m.rms_control_force_n[0] / force - 1.0);
        eprintln!("{law:?}: record vs stationary: top {:+.2} %, force {:+.2} %", e_top * 100.0, e_force * 100.0);
        assert!(e_top.abs() < 0.03 && e_force.abs() < 0.03, "{law:?}: {e_top:+.4} {e_force:+.4}");
    }
}

/// `sweep` on the loop as built (accelerometers, filter, force limit, an unmodelled lag)
/// gives `run`'s numbers bit for bit, on every point of its device axes: each point is the
/// run of the study with those devices.
#[test]
fn sweep_of_the_built_loop_is_run() {
    use mpolc_core::study::sweep::run_sweep;
    let axes = "[sweep]\ncontrol-weight-factor = { from = 1.0, to = 1.0, count = 1 }\n\
                noise-rms-factor = [1.0, 2.0]\ntime-constant = [0.0, 0.015]\n";
    let swept = kobe_sensors(&[], axes);
    let never = std::sync::atomic::AtomicBool::new(false);
    let report = run_sweep(&swept, 1_000_000, &|_| {}, &never).unwrap();
    let laws = mpolc_core::study::suite::laws(&swept).len();
    assert_eq!(report.rows.len(), 4 * laws);
    let mut compared = 0;
    for (noise, noise_text) in [(1.0, "0.05, 0.05, 0.05, 0.05"), (2.0, "0.1, 0.1, 0.1, 0.1")] {
        for (lag, lag_text) in [(0.0, "0.0"), (0.015, "0.015")] {
            let study = kobe_sensors(
                &[
                    ("noise-rms = [0.05, 0.05, 0.05, 0.05]", &format!("noise-rms = [{noise_text}]")),
                    ("time-constant = [0.015]", &format!("time-constant = [{lag_text}]")),
                ],
                "",
            );
            let run = mpolc_core::study::suite::run(&study, false).unwrap();
            let controlled: Vec<_> = run.results.iter().filter(|r| r.algorithm != "none").collect();
            let rows: Vec<_> = report
                .rows
                .iter()
                .filter(|r| r.devices.noise_rms_factor == Some(noise) && r.devices.time_constant_s == Some(lag))
                .collect();
            assert_eq!(rows.len(), controlled.len());
            for (row, r) in rows.iter().zip(&controlled) {
                assert_sweep_row_is_run(row, r);
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 4 * laws);
}

/// The device axes are validated with their keys.
#[test]
fn sweep_device_axes_name_their_keys() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/elcentro.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let sweep = "[sweep]\ncontrol-weight-factor = { from = 1.0, to = 1.0, count = 1 }\n";
    for (extra, key, message) in [
        ("noise-rms-factor = [1.0]\n", "sweep.noise-rms-factor", "needs [sensors]"),
        ("force-limit = [1000.0, 0.0]\n", "sweep.force-limit[1]", "positive"),
        ("time-constant = [-0.01]\n", "sweep.time-constant[0]", ""),
        ("time-constant = []\n", "sweep.time-constant", "lists no value"),
        ("lag = [0.01]\n", "sweep", "unknown field"),
    ] {
        let err = Study::from_toml(&format!("{text}\n{sweep}{extra}"), &path).unwrap_err().to_string();
        assert!(err.contains(key) && err.contains(message), "{extra}: {err}");
    }
}
