//! Frequency response and exact stability of the closed loops, checked independently:
//! against the plant's impulse-response series, against a zero-gain loop, against spectra
//! of long simulations through the same controller code, and against time-domain runs on
//! each side of the critical delay.

use std::path::Path;

use mpolc_core::analysis::frequency::response;
use mpolc_core::analysis::history::Outcome;
use mpolc_core::analysis::simulate::simulate;
use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains};
use mpolc_core::control::gains::OlcGains;
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::TruePlant;
use mpolc_core::study::config::Study;
use mpolc_core::study::scans::scan_delays;
use mpolc_core::study::suite::Design;
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::common::law;

fn design() -> (Study, Design) {
    let study = Study::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/elcentro.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    (study, design)
}

#[test]
fn plant_response_equals_its_impulse_response_series() {
    // H(e^{iθ}) = Σ_{k≥0} c A^k E e^{−iθ(k+1)}; ρ(A) = 0.9983, so 40000 terms leave < 1e-25.
    let (_, d) = design();
    let plant = &d.discrete;
    for f in [0.5, 2.2367, 6.8044, 11.4874, 20.0] {
        let theta = std::f64::consts::TAU * f * plant.dt;
        let mut x = plant.e.clone();
        let mut sum = Complex64::new(0.0, 0.0);
        for k in 0..40_000 {
            sum += x[(2, 0)] * Complex64::from_polar(1.0, -theta * (k + 1) as f64);
            x = &plant.a * x;
        }
        let h = response(&plant.a, &plant.e, 2, plant.dt, &[f]).unwrap().magnitude[0];
        assert!((h - sum.norm()).abs() <= 1e-9 * h, "{f} Hz: {h} vs series {}", sum.norm());
    }
}

#[test]
fn zero_gain_loop_has_the_plant_response() {
    // The closed loop of a zero gain with a 5-step delay line still has the plant's |H|.
    let (_, d) = design();
    let mut zero = d.olc.clone().unwrap();
    zero.kss = DMatrix::zeros(1, 6);
    let zero: OlcGains = zero;
    let c = Controller::new(
        &d.continuous,
        &d.discrete,
        Gains::Olc(&zero),
        law(Algorithm::Olc, 5, Compensation::None, Predictor::Zoh),
    )
    .unwrap();
    let (phi, gamma) = c.closed_loop(&d.discrete);
    // The law's loop: the plant and the five pending forces (OLC reads no other history).
    assert_eq!(phi.nrows(), 6 + 5);
    let grid = [0.3, 2.2, 2.2367, 7.0, 11.4874, 24.0];
    let a = response(&phi, &gamma, 2, 0.01, &grid).unwrap().magnitude;
    let b = response(&d.discrete.a, &d.discrete.e, 2, 0.01, &grid).unwrap().magnitude;
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-10 * y, "{a:?} vs {b:?}");
    }
}

/// H1 estimate Σ Y D̄ / Σ |D|² at `f` over Hann-windowed segments of a simulation.
fn spectral_ratio(input: &[f64], output: &[f64], f: f64, dt: f64, segment: usize) -> f64 {
    let (mut cross, mut power) = (Complex64::new(0.0, 0.0), 0.0);
    for start in (0..input.len() - segment).step_by(segment / 2) {
        let (mut yf, mut df) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
        for j in 0..segment {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * j as f64 / segment as f64).cos();
            let e = Complex64::from_polar(w, -std::f64::consts::TAU * f * j as f64 * dt);
            yf += e * output[start + j];
            df += e * input[start + j];
        }
        cross += yf * df.conj();
        power += df.norm_sqr();
    }
    (cross / power).norm()
}

#[test]
fn responses_match_spectra_of_long_simulations() {
    let (_, d) = design();
    // Broadband excitation: deterministic xorshift white noise, 2^18 steps (43 min at 0.01 s).
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let noise: Vec<f64> = (0..1 << 18)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    let laws = [
        law(Algorithm::Molc, 0, Compensation::None, Predictor::Trapezoid),
        law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid),
        law(Algorithm::Olc, 30, Compensation::Predictive, Predictor::Zoh),
    ];
    for l in laws {
        let mut c = d.controller(l).unwrap();
        let (phi, gamma) = c.closed_loop(&d.discrete);
        let grid: Vec<f64> = (0..=2500).map(|i| i as f64 * 0.01).collect();
        let h = response(&phi, &gamma, 2, 0.01, &grid).unwrap().magnitude;
        let (peak, _) = h.iter().enumerate().fold((0, 0.0), |b, (i, &m)| if m > b.1 { (i, m) } else { b });
        let sim = simulate(&d.discrete, &noise, Some(&mut c), f64::INFINITY);
        assert_eq!(sim.outcome, Outcome::Stable);
        let top: Vec<f64> = (0..sim.steps()).map(|k| sim.state(k)[2]).collect();
        for f in [grid[peak], 6.8044] {
            let predicted = response(&phi, &gamma, 2, 0.01, &[f]).unwrap().magnitude[0];
            let measured = spectral_ratio(&noise, &top, f, 0.01, 8192);
            let err = (measured - predicted).abs() / predicted;
            eprintln!("{l:?} at {f:.3} Hz: |H| = {predicted:.5e}, simulated {measured:.5e} ({:.2} %)", err * 100.0);
            assert!(err < 0.03, "{l:?} at {f} Hz: FRF {predicted} vs spectra {measured}");
        }
    }
}

#[test]
fn critical_delays_match_time_domain_runs() {
    let (_, d) = design();
    let ground: Vec<f64> = (0..6000).map(|k| (k as f64 * 0.137).sin() + (k as f64 * 0.0123).cos()).collect();
    let free = simulate(&d.discrete, &ground, None, f64::INFINITY);
    let bound = 1e6 * free.z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        let scan = scan_delays(
            &d,
            law(algorithm, 0, Compensation::None, Predictor::Trapezoid),
            40,
            &TruePlant::ideal(d.continuous.clone(), d.discrete.clone()),
            mpolc_core::study::config::TrueDelay::Offset(0),
            true,
        )
        .unwrap();
        let critical = scan.critical_delay.expect("uncompensated delay destabilises");
        assert!((1..=10).contains(&critical), "{algorithm:?}: {critical}");
        for (delay, should_diverge) in [(critical - 1, false), (critical, true)] {
            let mut c = d.controller(law(algorithm, delay, Compensation::None, Predictor::Trapezoid)).unwrap();
            let sim = simulate(&d.discrete, &ground, Some(&mut c), bound);
            let diverged = matches!(sim.outcome, Outcome::Unstable { .. });
            assert_eq!(diverged, should_diverge, "{algorithm:?} L={delay}: ρ = {:?}", scan.spectral_radius[delay]);
        }
        // With prediction the nominal loop stays stable at every delay checked.
        for p in [Predictor::Trapezoid, Predictor::Zoh] {
            let scan = scan_delays(
                &d,
                law(algorithm, 0, Compensation::Predictive, p),
                40,
                &TruePlant::ideal(d.continuous.clone(), d.discrete.clone()),
                mpolc_core::study::config::TrueDelay::Offset(0),
                true,
            )
            .unwrap();
            assert_eq!(scan.critical_delay, None, "{algorithm:?} {p:?}");
        }
    }
}

#[test]
fn in_flight_forces_at_the_design_delay_change_nothing() {
    // Modelling the design delay explicitly only adds shift-register states (eigenvalue 0).
    let (_, d) = design();
    for l in [
        law(Algorithm::Molc, 7, Compensation::Predictive, Predictor::Trapezoid),
        law(Algorithm::Olc, 3, Compensation::None, Predictor::Zoh),
    ] {
        let c = d.controller(l).unwrap();
        let (phi, gamma) = c.closed_loop(&d.discrete);
        let (phi2, gamma2) = c.closed_loop_with_delay(&d.discrete, Some(l.delay.whole_steps()));
        assert!(
            (mpolc_core::numerics::eigen::spectral_radius(&phi) - mpolc_core::numerics::eigen::spectral_radius(&phi2))
                .abs()
                < 1e-9
        );
        let grid = [1.0, 2.5, 6.8];
        let a = response(&phi, &gamma, 2, 0.01, &grid).unwrap().magnitude;
        let b = response(&phi2, &gamma2, 2, 0.01, &grid).unwrap().magnitude;
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-9 * x, "{l:?}");
        }
    }
}

#[test]
fn unmodelled_delay_matches_time_domain() {
    // A predictive loop designed for L = 10 on a plant whose true delay is 10 + offset: the
    // spectral radius of the mismatched loop predicts whether the simulation diverges.
    use mpolc_core::analysis::simulate::{ActuatorDelay, simulate_with_delay};
    let (_, d) = design();
    let ground: Vec<f64> = (0..40_000).map(|k| (k as f64 * 0.137).sin() + (k as f64 * 0.0123).cos()).collect();
    let free = simulate(&d.discrete, &ground, None, f64::INFINITY);
    let bound = 1e6 * free.z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut seen = [false, false];
    for offset in [-2i64, -1, 0, 1, 2, 5] {
        for algorithm in [Algorithm::Olc, Algorithm::Molc] {
            let l = law(algorithm, 10, Compensation::Predictive, Predictor::Trapezoid);
            let actual = (10 + offset) as usize;
            // Offset 0 goes through the in-flight model too (`true_loop` would use the design loop).
            let c0 = d.controller(l).unwrap();
            let (phi, _) = c0.closed_loop_with_delay(&d.discrete, Some(actual));
            let rho = mpolc_core::numerics::eigen::spectral_radius(&phi);
            let mut c = d.controller(l).unwrap();
            let sim =
                simulate_with_delay(&d.discrete, &ground, Some(&mut c), Some(ActuatorDelay::new(actual, 1)), bound);
            let diverged = matches!(sim.outcome, Outcome::Unstable { .. });
            if (rho - 1.0).abs() > 1e-3 {
                assert_eq!(diverged, rho > 1.0, "{algorithm:?} offset {offset}: ρ = {rho}");
                seen[usize::from(diverged)] = true;
            }
        }
    }
    assert_eq!(seen, [true, true], "both outcomes occur among the cases");
}
