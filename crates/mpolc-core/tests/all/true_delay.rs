//! True delays of any fraction of a step on the loop as built (issue 29 §1): accelerometers
//! read at t_k with a Kalman filter, an actuator lag the design does not know, a force
//! limit. The simulation (`hardware_run::run` on `TruePlant::with_true_delay`) is the exact
//! linear loop (`LoopController::closed_loop`) step by step, its fraction path at μ = 0 and
//! at μ → 0⁺, 1⁻ is the whole-step path, ρ is the growth of a long run, and the margins of
//! `delay_margins` are boundaries of an independently closed loop.

use std::path::{Path, PathBuf};

use mpolc_core::analysis::hardware_run;
use mpolc_core::analysis::metrics::ResponseModel;
use mpolc_core::analysis::simulate::RunOptions;
use mpolc_core::control::controller::{Algorithm, Compensation, Delay};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{LoopController, TruePlant, flight};
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::numerics::expm::expm;
use mpolc_core::structure::discretize::Discrete;
use mpolc_core::study::config::Study;
use mpolc_core::study::scans::delay_margins;
use mpolc_core::study::suite::{Design, laws};
use nalgebra::{DMatrix, DVector};

use crate::common::{assert_sweep_row_is_run, kobe_sensors, law};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The bundled El Centro study with `delays` and `extra` sections.
fn study(delays: &str, extra: &str) -> Study {
    let path = configs().join("elcentro.toml");
    let text =
        std::fs::read_to_string(&path).unwrap().replace("delays = [0, 10, 20, 30]", &format!("delays = {delays}"));
    Study::from_toml(&format!("{text}\n{extra}"), &path).unwrap()
}

/// Accelerometers on the three floors and the ground (they feel the force directly), or
/// displacement sensors (they do not), each with noise `noise` (their unit).
fn sensors(kind: &str, noise: &str) -> String {
    let outputs = match kind {
        "acceleration" => {
            "\"absolute-acceleration:1\", \"absolute-acceleration:2\", \"absolute-acceleration:3\", \"ground-acceleration\""
        }
        _ => "\"displacement:1\", \"displacement:2\", \"displacement:3\", \"ground-acceleration\"",
    };
    format!(
        "[sensors]\noutputs = [{outputs}]\nnoise-rms = [{noise}, {noise}, {noise}, {noise}]\n[estimator]\nground-noise-rms = 1.0\n"
    )
}

const LAG: &str = "[actuators]\ntime-constant = [0.004]\n";

/// The studies of the checks: accelerometers, accelerometers with a lag, a lag alone.
fn loops() -> Vec<String> {
    vec![sensors("acceleration", "1e-9"), format!("{}{LAG}", sensors("acceleration", "1e-9")), LAG.to_owned()]
}

/// The structure's states of a noiseless run of `c` on `plant` (its true delay `actual`).
fn run_states(study: &Study, plant: &TruePlant, c: &LoopController, actual: Delay, ground: &[f64]) -> Vec<f64> {
    let mut hardware = study.hardware.clone();
    if let Some(s) = hardware.sensors.as_mut() {
        s.noise_rms.fill(0.0);
    }
    let responses = ResponseModel::new(&study.model, &study.model.state_space());
    let options = RunOptions { bound: f64::INFINITY, actual_delay: flight(c.law(), actual), keep_history: true };
    hardware_run::run(plant, &hardware, &responses, ground, c, &options).run.history.unwrap().z
}

/// The largest entry of |a − b| over the largest |b|, over the common length.
fn relative_gap(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let gap = a[..n].iter().zip(&b[..n]).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    gap / b[..n].iter().fold(0.0f64, |m, y| m.max(y.abs()))
}

/// With sensors, lags or both, a run at a true delay with a fraction of a step is the exact
/// linear loop driven by the record, step by step (an unstable one until it overflows).
#[test]
fn the_fractional_simulation_of_the_built_loop_is_its_linear_loop() {
    let record = &study("[0, 10]", "").records[0].record.acceleration[..1500];
    let mut checked = 0;
    for extra in loops() {
        let study = study("[0, 10]", &extra);
        let design = Design::new(&study).unwrap();
        let whole = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
        let n2 = 2 * study.model.dofs();
        for l in [
            law(Algorithm::Olc, 0, Compensation::None, Predictor::Trapezoid),
            law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid),
            law(Algorithm::Olc, 10, Compensation::Predictive, Predictor::Zoh),
        ] {
            let c = design.loop_controller(l).unwrap();
            for steps in [0.3, 2.8, 9.5, 10.25, 12.7] {
                let actual = Delay::in_steps(steps, study.dt).unwrap();
                let plant = whole.clone().with_true_delay(actual).unwrap();
                let z = run_states(&study, &plant, &c, actual, record);
                let (phi, gamma) = c.closed_loop(&whole, actual).unwrap();
                let mut x: DVector<f64> = DVector::zeros(phi.nrows());
                let mut linear = Vec::new();
                for &d in record.iter().take(z.len() / n2) {
                    linear.extend_from_slice(&x.as_slice()[..n2]);
                    x = &phi * &x + &gamma * d;
                }
                let gap = relative_gap(&z, &linear);
                let label = format!("{extra:?} {l:?} true delay {actual}");
                eprintln!("{label}: {} steps, ρ {:.5}, gap {gap:.1e}", z.len() / n2, spectral_radius(&phi));
                assert!(z.len() >= 10 * n2, "{label}: the run must last");
                assert!(gap <= 1e-8, "{label}: {gap:e}");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 45);
}

/// The fraction path at μ = 0 (B₀ = B, B₁ = 0, the plant holding the previous force) is
/// the whole-step path, bit for bit in the states; μ → 0⁺ is it within 1e-7, and μ → 1⁻ is
/// one more whole step within 1e-7 (displacement sensors: accelerometers read the force at
/// t_k, which at μ → 1⁻ is the previous step's, at one more whole step the one before).
#[test]
fn a_whole_delay_through_the_fraction_path_is_the_whole_delay() {
    let record = &study("[10]", "").records[0].record.acceleration[..2000];
    for extra in [sensors("acceleration", "1e-3"), format!("{}{LAG}", sensors("displacement", "1e-4"))] {
        let study = study("[10]", &extra);
        let design = Design::new(&study).unwrap();
        let whole = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
        let c =
            design.loop_controller(law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid)).unwrap();
        for steps in [8usize, 12] {
            let l = Delay::steps(steps);
            let reference = run_states(&study, &whole, &c, l, record);
            // μ = 0 through B₀ and B₁.
            let (b, zero) =
                (whole.discrete.b.clone(), DMatrix::zeros(whole.discrete.b.nrows(), whole.discrete.b.ncols()));
            let held = Discrete { b, b_previous: Some(zero), ..whole.discrete.clone() };
            let mut at_zero = whole.clone();
            at_zero.fraction = Some((Delay::ZERO, held));
            let z = run_states(&study, &at_zero, &c, l, record);
            assert_eq!(z.len(), reference.len());
            assert!(z.iter().zip(&reference).all(|(a, b)| a == b), "{extra:?} L {steps}: μ = 0 is the whole delay");
            // Just after the whole delay.
            let after = Delay::in_steps(steps as f64 + 1e-9, study.dt).unwrap();
            assert!(!after.is_whole());
            let z = run_states(&study, &whole.clone().with_true_delay(after).unwrap(), &c, after, record);
            let gap = relative_gap(&z, &reference);
            eprintln!("{extra:?} L {steps}: μ = 1e-9 within {gap:.1e}");
            assert!(gap <= 1e-7, "{extra:?} L {steps}: μ = 1e-9 within {gap:e}");
            // Just before one more whole step, without feedthrough.
            if extra.contains("displacement") {
                let before = Delay::in_steps(steps as f64 + 1.0 - 1e-9, study.dt).unwrap();
                let next = run_states(&study, &whole, &c, Delay::steps(steps + 1), record);
                let z = run_states(&study, &whole.clone().with_true_delay(before).unwrap(), &c, before, record);
                let gap = relative_gap(&z, &next);
                eprintln!("{extra:?} L {steps}: μ = 1 − 1e-9 within {gap:.1e}");
                assert!(gap <= 1e-7, "{extra:?} L {steps}: μ = 1 − 1e-9 within {gap:e}");
            }
        }
    }
}

/// B₀ and B₁ of `plant` for a fraction `mu` of a step, from the Van Loan block exponential
/// exp([[A_c, B_c], [0, 0]] h) of Åström & Wittenmark §2.6, computed here.
fn split(plant: &TruePlant, mu: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (a, b, dt) = (&plant.continuous.a, &plant.continuous.b, plant.discrete.dt);
    let (n, nc) = b.shape();
    let block = |h: f64| {
        let mut m = DMatrix::zeros(n + nc, n + nc);
        m.view_mut((0, 0), (n, n)).copy_from(&(a * h));
        m.view_mut((0, n), (n, nc)).copy_from(&(b * h));
        let e = expm(&m).unwrap();
        (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, nc)).into_owned())
    };
    let ((rest_a, rest_b), (_, first_b)) = (block((1.0 - mu) * dt), block(mu * dt));
    (rest_b, rest_a * first_b)
}

/// ρ of `c` on `plant` with the true delay `actual`, the loop assembled here from the
/// controller's realization: states [x; u_h (the applied force of the last step, which
/// accelerometers read); the controller's; the forces in flight, oldest first; the force
/// applied in the last step (B₁'s)], every computed force passing the flight line.
fn independent_radius(c: &LoopController, plant: &TruePlant, actual: Delay) -> f64 {
    let o = plant.outputs.as_ref().unwrap();
    let (n, nc) = plant.discrete.b.shape();
    let (b0, b1) = if actual.is_whole() {
        (plant.discrete.b.clone(), DMatrix::zeros(n, nc))
    } else {
        split(plant, actual.fraction())
    };
    let s = n + nc;
    let mut c_loop = DMatrix::zeros(o.c.nrows(), s);
    c_loop.columns_mut(0, n).copy_from(&o.c);
    c_loop.columns_mut(n, nc).copy_from(&o.d);
    let outputs =
        mpolc_core::devices::sensors::OutputMatrices { c: c_loop, d: DMatrix::zeros(o.d.nrows(), nc), f: o.f.clone() };
    let r = c.realization_with_noise(Some(&outputs), s).realization;
    let (dim, a) = (r.a.nrows(), actual.whole_steps());
    let total = s + dim + a * nc + nc;
    let (xc, ring, prev) = (s, s + dim, s + dim + a * nc);
    // The force computed at step k from [x; u_h] and the controller's state.
    let (f_p, f_c) = match &r.computed {
        None => (r.d_z.clone(), r.c.clone()),
        Some(rows) => (r.b_z.rows(rows.start, nc).into_owned(), r.a.rows(rows.start, nc).into_owned()),
    };
    // The force applied at step k, as a row block over the loop's state.
    let mut g = DMatrix::zeros(nc, total);
    if a == 0 {
        g.columns_mut(0, s).copy_from(&f_p);
        g.columns_mut(xc, dim).copy_from(&f_c);
    } else {
        g.columns_mut(ring, nc).fill_with_identity();
    }
    let mut phi = DMatrix::zeros(total, total);
    phi.view_mut((0, 0), (n, n)).copy_from(&plant.discrete.a);
    phi.view_mut((0, prev), (n, nc)).copy_from(&b1);
    let pushed = &b0 * &g;
    let mut plant_rows = phi.rows_mut(0, n);
    plant_rows += pushed;
    phi.rows_mut(n, nc).copy_from(&g);
    phi.view_mut((xc, 0), (dim, s)).copy_from(&r.b_z);
    phi.view_mut((xc, xc), (dim, dim)).copy_from(&r.a);
    for i in 0..a.saturating_sub(1) * nc {
        phi[(ring + i, ring + i + nc)] = 1.0;
    }
    if a > 0 {
        let newest = ring + (a - 1) * nc;
        phi.view_mut((newest, 0), (nc, s)).copy_from(&f_p);
        phi.view_mut((newest, xc), (nc, dim)).copy_from(&f_c);
    }
    phi.rows_mut(prev, nc).copy_from(&g);
    spectral_radius(&phi)
}

/// ρ of the loop as built at true delays with a fraction of a step (`closed_loop`, as the
/// stability map, frf and `delay_margin` use it) is that of the loop assembled here.
#[test]
fn the_built_loop_radius_at_a_fractional_true_delay_is_an_independent_loop_s() {
    let mut checked = 0;
    for extra in [sensors("acceleration", "0.05"), format!("{}{LAG}", sensors("acceleration", "0.05"))] {
        let study = study("[0, 10]", &extra);
        let design = Design::new(&study).unwrap();
        let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
        for l in laws(&study) {
            let c = design.loop_controller(l).unwrap();
            for steps in [0.5, 3.3, 9.9, 10.0, 11.75] {
                let actual = Delay::in_steps(steps, study.dt).unwrap();
                let built = spectral_radius(&c.closed_loop(&plant, actual).unwrap().0);
                let own = independent_radius(&c, &plant, actual);
                assert!((built - own).abs() <= 1e-9 * own.max(1.0), "{extra:?} {l:?} at {actual}: {built} vs {own}");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 2 * 6 * 5);
}

/// ρ of the built loop (accelerometers, filter, lag) at a fractional true delay is the
/// growth, or the decay, of a long run of it after a pulse.
#[test]
fn the_built_loop_radius_is_the_growth_of_a_long_run() {
    let study = study("[0, 10]", &format!("{}{LAG}", sensors("acceleration", "0.05")));
    let design = Design::new(&study).unwrap();
    let whole = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let n2 = 2 * study.model.dofs();
    let (mut grew, mut decayed) = (0, 0);
    for l in laws(&study) {
        let c = design.loop_controller(l).unwrap();
        // The first fractional true delays whose loop grows or decays slowly.
        for ms in (0..60).map(|i| i as f64 + 0.5) {
            let actual = Delay::from_seconds(ms * 1e-3, study.dt).unwrap();
            let rho = spectral_radius(&c.closed_loop(&whole, actual).unwrap().0);
            let growing = (1.003..1.05).contains(&rho);
            if !(growing && grew < 2 || (0.95..0.997).contains(&rho) && decayed < 2) {
                continue;
            }
            let steps = 4000;
            let mut ground = vec![0.0; steps];
            ground[0] = 1.0;
            let plant = whole.clone().with_true_delay(actual).unwrap();
            let z = run_states(&study, &plant, &c, actual, &ground);
            assert_eq!(z.len(), steps * n2, "{l:?} at {actual}: ρ {rho}");
            // The largest state over a window of 300 steps, late and later.
            let peak = |end: usize| z[(end - 300) * n2..end * n2].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (k1, k2) = (2000, steps);
            let measured = (peak(k2) / peak(k1)).powf(1.0 / (k2 - k1) as f64);
            eprintln!("{l:?} at {ms} ms: ρ {rho:.6}, from the run {measured:.6}");
            assert!((measured - rho).abs() <= 1e-3, "{l:?} at {ms} ms: ρ {rho}, the run {measured}");
            if growing {
                grew += 1;
            } else {
                decayed += 1;
            }
        }
    }
    assert!(grew >= 1 && decayed >= 1, "grew {grew}, decayed {decayed}");
}

/// The stable intervals of true delay of configs/kobe-sensors.toml (accelerometers, filter,
/// a 15 ms lag the design does not know; the unsaturated loop) are bounded where the loop
/// assembled here is stable 2 µs inside and unstable 2 µs outside.
#[test]
fn delay_margins_of_the_sensor_study_are_boundaries_of_an_independent_loop() {
    let study = Study::load(&configs().join("kobe-sensors.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let laws = laws(&study);
    // Past the longest design delay, 300 ms.
    let grid: Vec<f64> = (0..=200).map(|i| i as f64 * 2e-3).collect();
    let margins = delay_margins(&design, &laws, &plant, &grid).unwrap();
    let mut boundaries = 0;
    for (l, m) in laws.iter().zip(&margins) {
        let c = design.loop_controller(*l).unwrap();
        let rho = |t: f64| independent_radius(&c, &plant, Delay::from_seconds(t, study.dt).unwrap());
        eprintln!("{l:?}: stable over {:?} s", m.stable_s);
        for (&t, &r) in grid.iter().zip(&m.rho).step_by(17) {
            assert!((rho(t) - r).abs() <= 1e-9 * r.max(1.0), "{l:?} at {t}: {r}");
        }
        for &[lo, hi] in &m.stable_s {
            assert!(rho(0.5 * (lo + hi)) < 1.0, "{l:?}: inside {lo}…{hi}");
            for (edge, outward) in [(lo, -1.0), (hi, 1.0)] {
                if edge == grid[0] || edge == *grid.last().unwrap() {
                    continue;
                }
                boundaries += 1;
                assert!(rho(edge - outward * 2e-6) < 1.0, "{l:?}: stable just inside {edge}");
                assert!(rho(edge + outward * 2e-6) >= 1.0, "{l:?}: unstable just outside {edge}");
            }
        }
    }
    assert!(boundaries >= 3, "{boundaries} boundaries");
}

/// `sweep` runs the study's `[plant]` (true delays with a fraction of a step, delay
/// offsets, a stiffer structure) on the loop as built, each row `run`'s numbers bit for bit.
#[test]
fn sweep_rows_run_the_study_s_true_plants() {
    use mpolc_core::study::sweep::run_sweep;
    let axes = "[sweep]\ncontrol-weight-factor = { from = 1.0, to = 1.0, count = 1 }\nnoise-rms-factor = [1.0, 2.0]\n";
    let mut compared = 0;
    for plant in [
        "[plant]\ndelay = [\"28 ms\", \"95.5 ms\"]\nstiffness-scale = [1.0, 1.1]\n",
        "[plant]\ndelay-offset = [0, 2]\n",
    ] {
        let swept = kobe_sensors(&[], &format!("{plant}{axes}"));
        let never = std::sync::atomic::AtomicBool::new(false);
        let report = run_sweep(&swept, 1_000_000, &|_| {}, &never).unwrap();
        for (noise, text) in [(1.0, "0.05, 0.05, 0.05, 0.05"), (2.0, "0.1, 0.1, 0.1, 0.1")] {
            let study =
                kobe_sensors(&[("noise-rms = [0.05, 0.05, 0.05, 0.05]", &format!("noise-rms = [{text}]"))], plant);
            let run = mpolc_core::study::suite::run(&study, false).unwrap();
            let controlled: Vec<_> = run.results.iter().filter(|r| r.algorithm != "none").collect();
            let rows: Vec<_> = report.rows.iter().filter(|r| r.devices.noise_rms_factor == Some(noise)).collect();
            assert_eq!(rows.len(), controlled.len(), "{plant}");
            for (row, r) in rows.iter().zip(&controlled) {
                assert_eq!((row.actual_delay, row.stiffness_scale), (r.actual_delay, r.stiffness_scale));
                assert_eq!(row.actual_delay_s, r.actual_delay_s);
                assert_sweep_row_is_run(row, r);
                compared += 1;
            }
        }
        // The true delays are the plant's: 28 and 95.5 ms whatever the design delay, or offsets.
        let fractional = report.rows.iter().filter(|r| !r.actual_delay.is_whole()).count();
        assert_eq!(fractional > 0, plant.contains("28 ms"), "{plant}");
        assert!(report.rows.iter().any(|r| r.stable), "{plant}: some law keeps the loop stable");
    }
    // Every law on 4 true plants, then on 2, each at 2 noise levels.
    let laws = laws(&kobe_sensors(&[], "")).len();
    assert_eq!(compared, 2 * laws * (4 + 2));
}

/// `frf` (the study's [`responses`](mpolc_core::study::scans::responses)) on a true plant
/// whose delay has a fraction of a step closes the loop as built: each law's ρ is the
/// independently assembled loop's.
#[test]
fn the_frequency_response_at_a_fractional_true_delay_is_of_the_built_loop() {
    use mpolc_core::study::scans::responses;
    let study = kobe_sensors(&[], "[plant]\ndelay = [\"28 ms\"]\n");
    let design = Design::new(&study).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    let laws = laws(&study);
    let curves = responses(&design, &laws, &plant, study.plants[0].0.true_delay(), &[0.5, 2.0], &[]).unwrap();
    assert_eq!(curves.len(), 1 + laws.len());
    let d28 = Delay::from_seconds(0.028, study.dt).unwrap();
    for (l, curve) in laws.iter().zip(&curves[1..]) {
        let own = independent_radius(&design.loop_controller(*l).unwrap(), &plant, d28);
        assert!((curve.spectral_radius - own).abs() <= 1e-9 * own, "{l:?}: {} vs {own}", curve.spectral_radius);
    }
}

/// A sweep's delays meet the study's delay offsets: a true delay beyond the longest is
/// refused at the offset, as for `control.delays`.
#[test]
fn sweep_delays_with_plant_offsets_must_be_delays() {
    let path = configs().join("elcentro.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let sweep =
        "[sweep]\ncontrol-weight-factor = { from = 1.0, to = 1.0, count = 1 }\ndelays = { from = 995, to = 999 }\n";
    let with = |offsets: &str| Study::from_toml(&format!("{text}\n[plant]\ndelay-offset = {offsets}\n{sweep}"), &path);
    let err = with("[0, 2]").unwrap_err().to_string();
    assert!(err.contains("plant.delay-offset[1]") && err.contains("999 + offset 2"), "{err}");
    assert_eq!(with("[0, 1]").unwrap().sweep.unwrap().delays.len(), 5);
}
