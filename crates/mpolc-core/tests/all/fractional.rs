//! Delays that are not a whole number of steps (issue 26 §1): τ = (L + μ)Δt given in
//! seconds, the exact plant with such a delay checked against a brute-force fine-step
//! integration of the continuous structure, the exact (ZOH) predictor across τ checked
//! against the ideal law's spectral radius, and μ = 0 checked to change nothing.

use std::path::Path;

use mpolc_core::analysis::metrics::ResponseModel;
use mpolc_core::analysis::simulate::{RunOptions, run, simulate};
use mpolc_core::control::controller::{Algorithm, Compensation, Delay, Law};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{LoopController, TruePlant};
use mpolc_core::limits::{DelayError, InputError};
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::numerics::expm::expm;
use mpolc_core::structure::delay::{DelaySpec, hold};
use mpolc_core::study::config::Study;
use mpolc_core::study::suite::Design;
use nalgebra::{DMatrix, DVector};

fn configs() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// Table 1 with the paper's weights, Δt = 0.01 s.
fn design() -> (Study, Design) {
    let study = Study::load(&configs().join("elcentro.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    (study, design)
}

fn law(algorithm: Algorithm, delay: Delay, compensation: Compensation, predictor: Predictor) -> Law {
    Law { algorithm, delay, compensation, predictor }
}

/// A ground motion with content across the structure's band: a decaying chirp (m/s²).
fn ground(steps: usize, dt: f64) -> Vec<f64> {
    (0..steps)
        .map(|k| {
            let t = k as f64 * dt;
            3.0 * (-0.3 * t).exp() * (2.0 * std::f64::consts::PI * (0.5 + 1.5 * t) * t).sin()
        })
        .collect()
}

#[test]
fn seconds_become_steps_and_a_fraction() {
    let dt = 0.01;
    // 0.03 / 0.01 is 2.9999999999999996 in f64: still three whole steps.
    assert_eq!(Delay::from_seconds(0.03, dt).unwrap(), Delay::steps(3));
    let d = Delay::from_seconds(0.035, dt).unwrap();
    assert_eq!((d.whole_steps(), d.fraction()), (3, 0.5));
    assert!((d.seconds(dt) - 0.035).abs() < 1e-15);
    assert_eq!(d.as_whole(), None);
    assert_eq!(d.to_string(), "3.5");
    let spec = |t: &str| DelaySpec::parse(t).unwrap().delay(dt).unwrap();
    assert_eq!(spec("35 ms"), d);
    assert_eq!(spec("35ms"), d);
    assert_eq!(spec("0.035 s"), d);
    assert_eq!(spec("35000 us"), d);
    assert_eq!(spec("42 ms").fraction(), 0.2);
    assert_eq!(spec("1e-2 s"), Delay::steps(1));
    for bad in ["35 mss", "35", "ms", "3.5 steps", "", "1e3 km"] {
        assert!(matches!(DelaySpec::parse(bad), Err(DelayError::Text { .. })), "{bad:?} must be refused as text");
    }
    for bad in ["-5 ms", "nan ms", "inf s", "10.01 s"] {
        let err = DelaySpec::parse(bad).unwrap().delay(dt).unwrap_err();
        assert!(matches!(err, InputError::DelayValue(DelayError::Time { .. })), "{bad}: {err}");
    }
    assert!(Delay::from_seconds(f64::NAN, dt).is_err());
    // The longest delay is 1000 steps, also when τ/Δt rounds to just above it.
    assert_eq!(Delay::from_seconds(11.0, 0.011).unwrap(), Delay::steps(1000));
    assert!(Delay::in_steps(1000.5, dt).is_err() && Delay::in_steps(1000.0 + 1e-12, dt).is_ok());
}

/// The study's `[control] delays` with its TOML text replaced by `delays`.
fn study_with_delays(delays: &str) -> Result<Study, String> {
    let text = std::fs::read_to_string(configs().join("elcentro.toml")).unwrap();
    let line = text.lines().find(|l| l.starts_with("delays")).expect("elcentro.toml lists delays").to_owned();
    Study::from_toml(&text.replacen(&line, &format!("delays = {delays}"), 1), &configs().join("test.toml"))
        .map_err(|e| e.to_string())
}

#[test]
fn study_files_take_delays_in_seconds() {
    let study = study_with_delays(r#"[0, 10, "35 ms", "0.042 s"]"#).unwrap();
    let want =
        [Delay::steps(0), Delay::steps(10), Delay::in_steps(3.5, 0.01).unwrap(), Delay::in_steps(4.2, 0.01).unwrap()];
    assert_eq!(study.delays, want);
    // "30 ms" is the delay of 3 steps at Δt = 10 ms: listed twice.
    let err = study_with_delays(r#"[3, "30 ms"]"#).unwrap_err();
    assert!(err.contains("control.delays[1]") && err.contains("repeats entry 0"), "{err}");
    let err = study_with_delays(r#"[0, "35 mss"]"#).unwrap_err();
    assert!(err.contains("control.delays") && err.contains("35 mss"), "{err}");
    let err = study_with_delays(r#"[0, "-1 ms"]"#).unwrap_err();
    assert!(err.contains("control.delays[1]") && err.contains("-0.001 s"), "{err}");
    // A fractional design delay one offset short of the longest delay: beyond it.
    let text = std::fs::read_to_string(configs().join("elcentro.toml")).unwrap();
    let line = text.lines().find(|l| l.starts_with("delays")).unwrap().to_owned();
    let text = text.replacen(&line, r#"delays = ["9.995 s"]"#, 1) + "\n[plant]\ndelay-offset = [1]\n";
    let err = Study::from_toml(&text, &configs().join("test.toml")).unwrap_err().to_string();
    assert!(err.contains("plant.delay-offset[0]"), "{err}");
}

#[test]
fn a_whole_fraction_changes_nothing() {
    let (study, d) = design();
    let ss = study.model.state_space();
    assert_eq!(d.discrete.with_input_fraction(&ss, 0.0).unwrap(), d.discrete);
    // Tens of ms given in seconds are exactly the whole-step laws, to the bit.
    let g = ground(1500, study.dt);
    let responses = ResponseModel::new(&study.model, &ss);
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: true };
    for (algorithm, predictor) in [(Algorithm::Olc, Predictor::Zoh), (Algorithm::Molc, Predictor::Trapezoid)] {
        let seconds = Delay::from_seconds(0.2, study.dt).unwrap();
        assert_eq!(seconds, Delay::steps(20));
        let a = d.controller(law(algorithm, seconds, Compensation::Predictive, predictor)).unwrap();
        let b = d.controller(law(algorithm, Delay::steps(20), Compensation::Predictive, predictor)).unwrap();
        let plant = d.discrete.for_delay(&ss, seconds).unwrap();
        let ra = run(&plant, &responses, &g, Some(&a), &options).unwrap();
        let rb = run(&d.discrete, &responses, &g, Some(&b), &options).unwrap();
        assert_eq!(ra.history.unwrap().z, rb.history.unwrap().z);
    }
}

/// Brute force: the continuous structure (Eq. 3) from rest, the ground acceleration taken as
/// the pulse of Eq. (6) at each sample (z ← z + E_cΔt d_k) and the force the controller
/// applied in step k held from t_k + μΔt to t_{k+1} + μΔt, integrated over `substeps` exact
/// sub-steps per step (e^{A_c h} and Γ(h)B_c, h = Δt/substeps). The controller's state is
/// sampled at t_k as in the loop. Returns the top-floor displacements at the samples.
fn brute_force(
    d: &Design,
    study: &Study,
    controller: &Law,
    mu_substeps: usize,
    substeps: usize,
    g: &[f64],
) -> Vec<f64> {
    let ss = study.model.state_space();
    let h = study.dt / substeps as f64;
    let (phi, gamma) = hold(&ss, h).unwrap();
    let mut c = d.controller(*controller).unwrap();
    let n = study.model.dofs();
    let mut z = DVector::zeros(2 * n);
    let mut previous = DVector::zeros(1);
    let mut top = Vec::with_capacity(g.len());
    for &dk in g {
        top.push(z[n - 1]);
        let now = DVector::from_column_slice(c.step(z.as_slice(), dk));
        z += &ss.e * (study.dt * dk);
        for s in 0..substeps {
            let force = if s < mu_substeps { &previous } else { &now };
            z = &phi * &z + &gamma * force;
        }
        previous = now;
    }
    top
}

#[test]
fn the_fractional_plant_is_exact_against_a_fine_step_integration() {
    let (study, d) = design();
    let ss = study.model.state_space();
    let g = ground(2000, study.dt);
    // μ = 0.37 and 0.5 fall on sub-step boundaries of Δt/100.
    for (seconds, mu_substeps) in [(0.035, 50), (0.0137, 37)] {
        let delay = Delay::from_seconds(seconds, study.dt).unwrap();
        assert_eq!((delay.fraction() * 100.0).round() as usize, mu_substeps);
        let plant = d.discrete.for_delay(&ss, delay).unwrap();
        for l in [
            law(Algorithm::Olc, delay, Compensation::None, Predictor::Zoh),
            law(Algorithm::Olc, delay, Compensation::Predictive, Predictor::Zoh),
            law(Algorithm::Molc, delay, Compensation::Predictive, Predictor::Trapezoid),
        ] {
            let mut c = d.controller(l).unwrap();
            let sim = simulate(&plant, &g, Some(&mut c), f64::INFINITY);
            let n = study.model.dofs();
            let exact: Vec<f64> = (0..g.len()).map(|k| sim.z[k * 2 * n + n - 1]).collect();
            let fine = brute_force(&d, &study, &l, mu_substeps, 100, &g);
            let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let worst = exact.iter().zip(&fine).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(peak(&exact) > 1e-3, "{l:?} moves");
            assert!(
                worst <= 1e-6 * peak(&fine),
                "{l:?} at {seconds} s: largest difference {worst:e} against a peak of {:e}",
                peak(&fine)
            );
        }
    }
}

#[test]
fn the_zoh_predictor_across_a_fractional_delay_keeps_the_ideal_poles() {
    let (study, d) = design();
    let ss = study.model.state_space();
    let ideal = |algorithm| {
        let c = d.controller(law(algorithm, Delay::ZERO, Compensation::None, Predictor::Zoh)).unwrap();
        spectral_radius(&c.closed_loop(&d.discrete).0)
    };
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        let want = ideal(algorithm);
        for seconds in [0.0035, 0.035, 0.1237] {
            let delay = Delay::from_seconds(seconds, study.dt).unwrap();
            assert!(!delay.is_whole());
            let c = d.controller(law(algorithm, delay, Compensation::Predictive, Predictor::Zoh)).unwrap();
            let plant = d.discrete.for_delay(&ss, delay).unwrap();
            let rho = spectral_radius(&c.closed_loop(&plant).0);
            assert!((rho - want).abs() <= 1e-9, "{algorithm:?} at {seconds} s: ρ = {rho}, the ideal law's {want}");
            // Without compensation the same delay moves the poles: the check can fail.
            let none = d.controller(law(algorithm, delay, Compensation::None, Predictor::Zoh)).unwrap();
            let moved = spectral_radius(&none.closed_loop(&plant).0);
            assert!((moved - want).abs() > 1e-6, "{algorithm:?} at {seconds} s: uncompensated ρ = {moved}");
        }
    }
}

#[test]
fn the_predictors_are_continuous_in_the_fraction() {
    // As μ → 0 the law of L + μ steps tends to that of L steps, and as μ → 1 to that of
    // L + 1: the first μΔt of the window is the one the whole-step formulas do not have.
    let (study, d) = design();
    let ss = study.model.state_space();
    let rho = |l: Law| {
        let c = d.controller(l).unwrap();
        spectral_radius(&c.closed_loop(&d.discrete.for_delay(&ss, l.delay).unwrap()).0)
    };
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        for predictor in [Predictor::Trapezoid, Predictor::Zoh] {
            for compensation in [Compensation::None, Compensation::Predictive] {
                for steps in [0usize, 4] {
                    let at =
                        |s: f64| rho(law(algorithm, Delay::in_steps(s, study.dt).unwrap(), compensation, predictor));
                    let whole = |l: usize| {
                        let c = if l == 0 { Compensation::None } else { compensation };
                        rho(law(algorithm, Delay::steps(l), c, predictor))
                    };
                    let (lo, hi) = (at(steps as f64 + 1e-6), at(steps as f64 + 1.0 - 1e-6));
                    let label = format!("{algorithm:?} {predictor:?} {compensation:?} L = {steps}");
                    assert!((lo - whole(steps)).abs() < 1e-4, "{label}: {lo} against {}", whole(steps));
                    assert!((hi - whole(steps + 1)).abs() < 1e-4, "{label}: {hi} against {}", whole(steps + 1));
                }
            }
        }
    }
}

#[test]
fn the_split_input_matrices_sum_to_the_zoh_input() {
    // B₀ + B₁ = B, and B₁ = e^{A_c(1−μ)Δt}Γ(μΔt)B_c against the exponential directly.
    let (study, d) = design();
    let ss = study.model.state_space();
    let plant = d.discrete.with_input_fraction(&ss, 0.3).unwrap();
    let b1 = plant.b_previous.clone().unwrap();
    assert!((&plant.b + &b1 - &d.discrete.b).amax() <= 1e-15 * d.discrete.b.amax().max(1.0) * 10.0);
    let n = ss.a.nrows();
    let mut aug = DMatrix::zeros(n + 1, n + 1);
    aug.view_mut((0, 0), (n, n)).copy_from(&(&ss.a * (0.3 * study.dt)));
    aug.view_mut((0, n), (n, 1)).copy_from(&(&ss.b * (0.3 * study.dt)));
    let first = expm(&aug).unwrap().view((0, n), (n, 1)).into_owned();
    let rest = expm(&(&ss.a * (0.7 * study.dt))).unwrap();
    assert!((rest * first - b1).amax() <= 1e-12 * d.discrete.b.amax());
    // And a fractional plant keeps A and E.
    assert_eq!((plant.a.clone(), plant.e.clone()), (d.discrete.a.clone(), d.discrete.e.clone()));
}

#[test]
fn margins_are_the_stable_intervals_of_the_exact_loop() {
    use mpolc_core::analysis::margins::TrueDelayLoop;
    let (study, d) = design();
    let ss = study.model.state_space();
    let grid: Vec<f64> = (0..=200).map(|i| i as f64 * 0.0005).collect();
    let mut boundaries = 0;
    for l in [
        law(Algorithm::Olc, Delay::steps(3), Compensation::Predictive, Predictor::Trapezoid),
        law(Algorithm::Molc, Delay::steps(3), Compensation::Predictive, Predictor::Trapezoid),
        law(Algorithm::Olc, Delay::in_steps(3.5, study.dt).unwrap(), Compensation::Predictive, Predictor::Zoh),
        law(Algorithm::Molc, Delay::steps(3), Compensation::None, Predictor::Zoh),
    ] {
        let c = d.controller(l).unwrap();
        let (built, plant) = (LoopController::FullState(c.clone()), TruePlant::ideal(ss.clone(), d.discrete.clone()));
        let lp = TrueDelayLoop::new(&built, &plant);
        let intervals = lp.scan(&grid, 1e-6).unwrap().stable;
        // Independently: ρ straight from the controller's closed loop on the fractional
        // plant, on a 1 µs grid around each boundary.
        let rho = |t: f64| {
            let delay = Delay::from_seconds(t, study.dt).unwrap();
            let plant = d.discrete.with_input_fraction(&ss, delay.fraction()).unwrap();
            spectral_radius(&c.closed_loop_with_delay(&plant, Some(delay.whole_steps())).0)
        };
        for &[lo, hi] in &intervals {
            assert!(lo < hi, "{l:?}: {intervals:?}");
            assert!(rho(0.5 * (lo + hi)) < 1.0, "{l:?}: inside {lo}…{hi}");
            for (edge, outward) in [(lo, -1.0), (hi, 1.0)] {
                if edge == grid[0] || edge == *grid.last().unwrap() {
                    continue;
                }
                boundaries += 1;
                // The first unstable point of a 1 µs walk outwards from 5 µs inside.
                let crossing = (0..=20)
                    .map(|i| edge - outward * 5e-6 + outward * i as f64 * 1e-6)
                    .find(|&t| rho(t) >= 1.0)
                    .unwrap_or_else(|| panic!("{l:?}: no unstable point within 15 µs outside {edge}"));
                assert!((crossing - edge).abs() <= 2e-6, "{l:?}: boundary {edge} s, ρ crosses 1 at {crossing} s");
            }
        }
        // The ideal-pole predictor at its design delay is stable there.
        if l.predictor == Predictor::Zoh && l.compensation == Compensation::Predictive {
            let t = l.delay.seconds(study.dt);
            assert!(intervals.iter().any(|&[lo, hi]| lo <= t && t <= hi), "{l:?}: {intervals:?}");
        }
    }
    assert!(boundaries >= 3, "the laws chosen cross ρ = 1 in the range: {boundaries} boundaries");
}

#[test]
fn plant_true_delays_are_the_delays_the_loops_run_with() {
    use mpolc_core::study::suite::run;
    let text = std::fs::read_to_string(configs().join("elcentro.toml")).unwrap();
    let line = text.lines().find(|l| l.starts_with("delays")).unwrap().to_owned();
    let with = |delays: &str, plant: &str| {
        let t = text.replacen(&line, &format!("delays = {delays}"), 1) + plant;
        Study::from_toml(&t, &configs().join("test.toml"))
    };
    // A true delay equal to the design delay is the design's own loop, to the bit.
    let nominal = run(&with(r#"[0, "35 ms"]"#, "").unwrap(), false).unwrap();
    let same = run(&with(r#"[0, "35 ms"]"#, "\n[plant]\ndelay = [\"35 ms\"]\n").unwrap(), false).unwrap();
    let key = |r: &mpolc_core::study::suite::RunResult| (r.algorithm, r.delay, r.compensation, r.predictor);
    let fractional: Vec<_> = nominal.results.iter().filter(|r| !r.delay.is_whole()).collect();
    assert!(!fractional.is_empty());
    for r in fractional {
        let s = same.results.iter().find(|s| key(s) == key(r)).unwrap();
        assert_eq!(
            (s.actual_delay, s.kd_percent, s.spectral_radius),
            (r.actual_delay, r.kd_percent, r.spectral_radius)
        );
    }
    // Every law meets each true delay, whatever it was designed for.
    let study = with("[0, 3]", "\n[plant]\ndelay = [\"28 ms\", 5]\n").unwrap();
    assert_eq!(study.plants.len(), 2);
    let report = run(&study, false).unwrap();
    let d28 = Delay::from_seconds(0.028, study.dt).unwrap();
    for r in report.results.iter().filter(|r| r.algorithm != "none") {
        assert!(r.actual_delay == d28 || r.actual_delay == Delay::steps(5), "{:?}", r.actual_delay);
    }
    // ρ of OLC designed for 3 steps at a true delay of 2.8 steps is the margin map's.
    let (_, d) = design();
    let c = d.controller(law(Algorithm::Olc, Delay::steps(3), Compensation::Predictive, Predictor::Trapezoid)).unwrap();
    let ss = study.model.state_space();
    let (built, plant) = (LoopController::FullState(c.clone()), TruePlant::ideal(ss.clone(), d.discrete.clone()));
    let map = mpolc_core::analysis::margins::TrueDelayLoop::new(&built, &plant);
    let r = report
        .results
        .iter()
        .find(|r| {
            r.algorithm == "olc"
                && r.delay == Delay::steps(3)
                && r.compensation == "predictive"
                && r.actual_delay == d28
        })
        .unwrap();
    assert!((r.spectral_radius - map.spectral_radius(d28).unwrap()).abs() < 1e-12);
    // Offsets and true delays are one or the other; true delays need the paper's loop.
    let err = with("[0, 3]", "\n[plant]\ndelay = [\"28 ms\"]\ndelay-offset = [1]\n").unwrap_err().to_string();
    assert!(err.contains("plant.delay") && err.contains("not both"), "{err}");
    let err = with("[0, 3]", "\n[plant]\ndelay = [\"28 mss\"]\n").unwrap_err().to_string();
    assert!(err.contains("plant.delay"), "{err}");
}

#[test]
fn lag_margins_agree_with_the_loop_as_built() {
    use mpolc_core::analysis::margins::TrueLagLoop;
    use mpolc_core::devices::actuator::Actuators;
    use mpolc_core::devices::assembly::Hardware;
    let (study, d) = design();
    let grid: Vec<f64> = (0..=60).map(|i| i as f64 * 0.0005).collect();
    let mut boundaries = 0;
    for l in [
        law(Algorithm::Olc, Delay::ZERO, Compensation::None, Predictor::Zoh),
        law(Algorithm::Molc, Delay::ZERO, Compensation::None, Predictor::Zoh),
        law(Algorithm::Molc, Delay::steps(20), Compensation::Predictive, Predictor::Trapezoid),
    ] {
        let c = d.controller(l).unwrap();
        let (full, ideal) = (LoopController::FullState(c.clone()), Hardware::ideal(1));
        let lp = TrueLagLoop::new(&full, &study.model, &ideal, study.dt);
        // No lag: the law's own loop.
        let own = spectral_radius(&c.closed_loop(&d.discrete).0);
        assert!((lp.spectral_radius_at(0.0).unwrap() - own).abs() < 1e-12);
        // Independently: the loop as built (devices::assembly) with that lag, not designed for.
        let built = |tau: f64| {
            let actuators = Actuators { time_constant_s: vec![tau], ..Actuators::ideal(1) };
            let plant = TruePlant::new(&study.model, &Hardware { sensors: None, actuators }, study.dt).unwrap();
            spectral_radius(&LoopController::FullState(c.clone()).closed_loop(&plant, c.law().delay).unwrap().0)
        };
        for [lo, hi] in lp.scan(&grid, 1e-6).unwrap().stable {
            assert!(built(0.5 * (lo + hi)) < 1.0);
            if hi < *grid.last().unwrap() {
                boundaries += 1;
                assert!(built(hi - 2e-6) < 1.0 && built(hi + 2e-6) >= 1.0, "{l:?}: boundary {hi}");
            }
            assert_eq!(lo, 0.0, "{l:?}: stable from no lag");
        }
    }
    assert!(boundaries >= 2, "{boundaries}");
}

#[test]
fn the_lag_map_of_the_sensor_study_is_its_loop_as_built() {
    use mpolc_core::analysis::margins::TrueLagLoop;
    use mpolc_core::study::scans::lag_margins;
    use mpolc_core::study::suite::laws;
    // configs/kobe-sensors.toml: accelerometers + Kalman filter, a force limit, a 15 ms lag
    // the design does not know.
    let study = Study::load(&configs().join("kobe-sensors.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    assert_eq!(design.hardware.actuators.time_constant_s, vec![0.015]);
    let plant = TruePlant::new(&study.model, &design.hardware, study.dt).unwrap();
    let laws = laws(&study);
    let grid: Vec<f64> = (0..=40).map(|i| i as f64 * 0.001).collect();
    let margins = lag_margins(&design, &laws, &study.model, &grid).unwrap();
    assert_eq!(margins.len(), laws.len());
    let mut unstable_at_15ms = 0;
    for (l, m) in laws.iter().zip(&margins) {
        let c = design.loop_controller(*l).unwrap();
        // At the study's own 15 ms: the study's loop as built (filter, lag) exactly.
        let own = spectral_radius(&c.closed_loop(&plant, l.delay).unwrap().0);
        let at = TrueLagLoop::new(&c, &study.model, &design.hardware, study.dt).spectral_radius_at(0.015).unwrap();
        assert!((at - own).abs() < 1e-12 * own, "{l:?}: {at} vs {own}");
        assert!((m.rho[15] - own).abs() < 1e-12 * own, "{l:?}");
        let inside = m.stable_s.iter().any(|[lo, hi]| *lo <= 0.015 && 0.015 <= *hi);
        assert_eq!(inside, own < 1.0, "{l:?}: {:?} vs ρ = {own}", m.stable_s);
        unstable_at_15ms += usize::from(own >= 1.0);
    }
    // The README: MOLC and MPOLC lose stability under this lag, OLC and POLC keep it.
    assert!(unstable_at_15ms > 0);
    // A design that knows the lag has nothing to map.
    let mut knows = design.clone();
    knows.hardware.actuators.design_for_dynamics = true;
    let err = lag_margins(&knows, &laws, &study.model, &grid).unwrap_err().to_string();
    assert!(err.contains("design-for-dynamics"), "{err}");
}

/// `configs/elcentro.toml` with the sections `extra`.
fn elcentro_with(extra: &str) -> Study {
    let path = configs().join("elcentro.toml");
    Study::from_toml(&format!("{}\n{extra}", std::fs::read_to_string(&path).unwrap()), &path).unwrap()
}

/// A lag the design knows (`design-for-dynamics = true`, the lag state in the model the
/// gains, the predictor and the true plant are sampled on, B₀ and B₁ driving it) keeps the
/// ZOH predictor exact at a fractional design delay: the loop as built, the law reading z
/// and the lag state, has the ideal law's spectral radius (its gains on the lagged plant at
/// no delay), as the paper's loop does without the lag. The check can fail: without
/// compensation the same delays move the poles.
#[test]
fn with_a_lag_designed_for_the_zoh_predictor_keeps_the_ideal_poles() {
    let study = elcentro_with("[actuators]\ntime-constant = [0.015]\ndesign-for-dynamics = true\n");
    let d = Design::new(&study).unwrap();
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap();
    assert_eq!(plant.discrete.a.nrows(), 2 * study.model.dofs() + 1);
    let radius = |l: Law| spectral_radius(&d.loop_controller(l).unwrap().closed_loop(&plant, l.delay).unwrap().0);
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        let want = radius(law(algorithm, Delay::ZERO, Compensation::None, Predictor::Zoh));
        for seconds in [0.0035, 0.035, 0.1237] {
            let delay = Delay::from_seconds(seconds, study.dt).unwrap();
            assert!(!delay.is_whole());
            let rho = radius(law(algorithm, delay, Compensation::Predictive, Predictor::Zoh));
            println!("{algorithm:?} at {seconds} s with the lag: ρ = {rho}, the ideal law's {want}");
            assert!((rho - want).abs() <= 1e-9, "{algorithm:?} at {seconds} s: ρ = {rho}, the ideal law's {want}");
            let moved = radius(law(algorithm, delay, Compensation::None, Predictor::Zoh));
            assert!((moved - want).abs() > 1e-6, "{algorithm:?} at {seconds} s: uncompensated ρ = {moved}");
        }
    }
}

/// A force limit at a fractional design delay: the ZOH predictor reads the force applied in
/// the previous step as the plant received it, clipped (W_a u_a), so once the ground is at
/// rest every computed force is still −K_ss times the true state at t_k + τ, clipped: that
/// state from the run's history, e^{A_c μΔt} z_{k+L} + Γ(μΔt) B_c u_{k+L−1}, with the force
/// acting at t_{k+L} as the run meters it.
#[test]
fn with_a_force_limit_the_fractional_predictor_reads_the_clipped_force() {
    use mpolc_core::analysis::hardware_run;
    let study = elcentro_with("[actuators]\nforce-limit = [600.0]\n");
    let d = Design::new(&study).unwrap();
    let delay = Delay::from_seconds(0.035, study.dt).unwrap();
    let (whole, mu) = (delay.whole_steps(), delay.fraction());
    let c = d.loop_controller(law(Algorithm::Olc, delay, Compensation::Predictive, Predictor::Zoh)).unwrap();
    let limit = d.input_limits.as_ref().unwrap()[0];
    let plant = TruePlant::new(&study.model, &study.hardware, study.dt).unwrap().with_true_delay(delay).unwrap();
    let quiet = 1000;
    let mut ground: Vec<f64> = study.records[0].record.acceleration[..quiet].to_vec();
    ground.resize(quiet + 1500, 0.0);
    let ss = study.model.state_space();
    let responses = ResponseModel::new(&study.model, &ss);
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: true };
    let run = hardware_run::run(&plant, &study.hardware, &responses, &ground, &c, &options);
    assert!(run.saturation_percent.as_ref().unwrap()[0] > 5.0, "{:?}", run.saturation_percent);
    let h = run.run.history.unwrap();
    let (n2, (phi, gamma)) = (h.states, hold(&ss, mu * study.dt).unwrap());
    let kss = &d.olc.as_ref().unwrap().kss;
    let (mut worst, mut clipped, mut free) = (0.0f64, 0, 0);
    for k in quiet..ground.len() - whole - 1 {
        let z = DVector::from_column_slice(&h.z[(k + whole) * n2..(k + whole + 1) * n2]);
        let at_tau = &phi * z + &gamma * h.u[k + whole];
        let want = (-(kss * at_tau)[0]).clamp(-limit, limit);
        let got = h.u[k + whole + 1];
        worst = worst.max((got - want).abs() / limit);
        if want.abs() == limit { clipped += 1 } else { free += 1 }
    }
    println!(
        "35 ms, force limit: {clipped} clipped and {free} free forces after the ground stops, worst {worst:.1e} of the limit"
    );
    assert!(clipped > 10 && free > 10, "{clipped} {free}");
    assert!(worst < 1e-9, "{worst:e}");
}
