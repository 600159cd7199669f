//! The real Schur form of `mpolc_core::numerics::schur` (used by `frequency::response`): its
//! O(N²)-per-frequency transfer function against direct dense complex LU solves of
//! (zI − Φ) x = Γ on the closed loops of the Table 1 structure and of a 25-storey building,
//! and against transfer functions known in closed form; its eigenvalues against the
//! general eigenvalue solver of `linalg`.

use std::f64::consts::TAU;
use std::path::Path;

use mpolc_core::analysis::frequency::{linear_grid, response};
use mpolc_core::control::controller::{Algorithm, Compensation};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::numerics::schur::{SchurError, SchurSystem, Workspace, eigenvalues};
use mpolc_core::structure::building::{Actuator, Damping, ShearBuilding};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::study::config::{Study, Weights, energy_weight};
use mpolc_core::study::suite::Design;
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::common::law;

/// c (zI − Φ)⁻¹ Γ by nalgebra's dense complex LU, O(N³) per frequency.
fn dense(phi: &DMatrix<f64>, gamma: &DMatrix<f64>, output: usize, z: Complex64) -> Complex64 {
    let n = phi.nrows();
    let m = DMatrix::<Complex64>::identity(n, n) * z - phi.map(|x| Complex64::new(x, 0.0));
    m.lu().solve(&gamma.map(|x| Complex64::new(x, 0.0))).expect("zI − Φ invertible")[(output, 0)]
}

fn unit(n: usize, i: usize) -> Vec<f64> {
    (0..n).map(|j| if j == i { 1.0 } else { 0.0 }).collect()
}

/// Over `grid` (Hz) with step `dt`: the largest |H_hess − H_dense| relative to the peak
/// |H_dense| of the curve, and the largest relative to |H_dense| at the same frequency.
fn differences(phi: &DMatrix<f64>, gamma: &DMatrix<f64>, output: usize, dt: f64, grid: &[f64]) -> (f64, f64) {
    let system = SchurSystem::new(phi, gamma.column(0).as_slice(), &unit(phi.nrows(), output)).unwrap();
    let mut work = Workspace::new(system.dim());
    let pairs: Vec<(Complex64, Complex64)> = grid
        .iter()
        .map(|f| {
            let z = Complex64::from_polar(1.0, TAU * f * dt);
            (system.transfer(z, &mut work).expect("not singular"), dense(phi, gamma, output, z))
        })
        .collect();
    let peak = pairs.iter().map(|(_, r)| r.norm()).fold(0.0, f64::max);
    let of_peak = pairs.iter().map(|(h, r)| (h - r).norm() / peak).fold(0.0, f64::max);
    let pointwise = pairs.iter().map(|(h, r)| (h - r).norm() / r.norm()).fold(0.0, f64::max);
    (of_peak, pointwise)
}

/// Checks one loop: 1e-10 of the local |H| at every frequency (so also of the peak).
fn check(name: &str, phi: &DMatrix<f64>, gamma: &DMatrix<f64>, output: usize, grid: &[f64]) {
    let (of_peak, pointwise) = differences(phi, gamma, output, 0.01, grid);
    eprintln!(
        "{name} ({} states): largest difference {of_peak:.2e} of the peak, {pointwise:.2e} pointwise",
        phi.nrows()
    );
    assert!(of_peak <= 1e-10 && pointwise <= 1e-10, "{name}: {of_peak:e} of the peak, {pointwise:e} pointwise");
}

#[test]
fn table1_loops_match_dense_solves() {
    let study = Study::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/elcentro.toml")).unwrap();
    let d = Design::new(&study).unwrap();
    let grid = linear_grid(0.0, 25.0, 2001);
    let mut loops = vec![("plant".to_owned(), (d.discrete.a.clone(), d.discrete.e.clone()))];
    for l in [
        law(Algorithm::Molc, 0, Compensation::None, Predictor::Trapezoid),
        law(Algorithm::Olc, 3, Compensation::None, Predictor::Trapezoid),
        law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid),
        law(Algorithm::Olc, 30, Compensation::Predictive, Predictor::Zoh),
        law(Algorithm::Molc, 30, Compensation::Predictive, Predictor::Zoh),
    ] {
        loops.push((format!("{l:?}"), d.controller(l).unwrap().closed_loop(&d.discrete)));
    }
    for (name, (phi, gamma)) in loops {
        check(&format!("3 storeys, {name}"), &phi, &gamma, 2, &grid);
    }
}

/// 25 storeys of 1e5 kg, storey stiffness 2e8 → 1e8 N/m, 2 % Rayleigh in modes 1–2, two
/// actuators at the bottom (as `configs/tall50.toml`, half the height).
fn tall25() -> ShearBuilding {
    let gain = 4.0e7 * 36f64.to_radians().cos();
    ShearBuilding {
        mass: vec![1.0e5],
        storey_stiffness: (0..25).map(|i| 2.0e8 - 1.0e8 * i as f64 / 24.0).collect(),
        damping: Damping::Rayleigh { ratio: 0.02, modes: [1, 2] },
        storeys: None,
        actuators: vec![Actuator { storey: 1, gain }, Actuator { storey: 2, gain }],
    }
}

#[test]
fn twenty_five_storey_loops_match_dense_solves() {
    let model = tall25().model().unwrap();
    let continuous = model.state_space();
    let discrete = discretize(&continuous, 0.01).unwrap();
    let weights = Weights { q: energy_weight(&model), r: DMatrix::identity(2, 2) * 4.0e7 };
    let d = Design::with_weights(continuous, discrete, &[(Algorithm::Molc, weights)]).unwrap();
    // Resonances and a coarse grid: each dense solve is O(N³).
    let mut grid: Vec<f64> = model.modes().iter().take(8).map(|m| m.frequency_hz).collect();
    grid.extend(linear_grid(0.0, 25.0, 51));
    let top = 24;
    let (phi, gamma) = d
        .controller(law(Algorithm::Molc, 30, Compensation::Predictive, Predictor::Zoh))
        .unwrap()
        .closed_loop(&d.discrete);
    for (name, (phi, gamma)) in
        [("plant", (d.discrete.a.clone(), d.discrete.e.clone())), ("MPOLC ZOH L = 30", (phi, gamma))]
    {
        check(&format!("25 storeys, {name}"), &phi, &gamma, top, &grid);
    }
}

/// Deterministic xorshift numbers in [−0.5, 0.5).
fn noise(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// A random orthogonal matrix (Q of the QR of a random matrix).
fn orthogonal(n: usize, seed: u64) -> DMatrix<f64> {
    let mut r = noise(seed);
    DMatrix::from_fn(n, n, |_, _| r()).qr().q()
}

#[test]
fn a_rotated_delay_line_is_a_pure_delay() {
    // x_{k+1} = S x_k + e₁ d_k with S the down-shift: x_i is d delayed by i steps, so
    // H(z) = z^{−i} exactly. Rotated by a random orthogonal Q, so the reduction has work to
    // do and every pivot of the elimination meets the nilpotent Jordan block.
    let n = 40;
    let shift = DMatrix::from_fn(n, n, |i, j| if i == j + 1 { 1.0 } else { 0.0 });
    let q = orthogonal(n, 7);
    let phi = &q * shift * q.transpose();
    let gamma = q.column(0).into_owned();
    for i in [0, 1, 17, n - 1] {
        let c: Vec<f64> = q.column(i).iter().copied().collect();
        let system = SchurSystem::new(&phi, gamma.as_slice(), &c).unwrap();
        let mut work = Workspace::new(n);
        for f in [0.0, 0.37, 3.3, 12.5, 24.9] {
            let z = Complex64::from_polar(1.0, TAU * f * 0.01);
            let h = system.transfer(z, &mut work).unwrap();
            let expected = z.powi(-(i as i32 + 1));
            assert!((h - expected).norm() <= 1e-12, "output {i}, {f} Hz: {h} vs {expected}");
        }
    }
}

#[test]
fn random_systems_match_dense_solves_inside_and_outside_the_unit_circle() {
    let mut r = noise(42);
    for (n, scale) in [(1, 0.7), (2, 3.0), (7, 0.2), (60, 1.0), (60, 40.0)] {
        let phi = DMatrix::from_fn(n, n, |_, _| scale * r());
        let gamma = DMatrix::from_fn(n, 1, |_, _| r());
        let output = n / 2;
        let system = SchurSystem::new(&phi, gamma.as_slice(), &unit(n, output)).unwrap();
        let mut work = Workspace::new(n);
        for z in
            [Complex64::new(0.3, 0.8), Complex64::new(-2.0, 0.1), Complex64::new(50.0, -3.0), Complex64::new(0.0, 0.0)]
        {
            let reference = dense(&phi, &gamma, output, z);
            let h = system.transfer(z, &mut work).unwrap();
            assert!((h - reference).norm() <= 1e-10 * reference.norm(), "n = {n}, z = {z}: {h} vs {reference}");
        }
    }
}

#[test]
fn an_eigenvalue_on_the_unit_circle_gives_an_infinite_magnitude() {
    // Φ = diag(0.5, 1, −0.2) has the eigenvalue 1 = e^{i·0} exactly: zI − Φ is singular
    // at 0 Hz. Rotated, Φ = Q diag Qᵀ, the response elsewhere is the modal sum.
    let lambda = [0.5, 1.0, -0.2];
    let diagonal = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&lambda));
    let gamma = DMatrix::from_column_slice(3, 1, &[1.0, 2.0, 3.0]);
    assert_eq!(response(&diagonal, &gamma, 1, 0.01, &[0.0, 5.0]).unwrap().magnitude[0], f64::INFINITY);
    let q = orthogonal(3, 11);
    let phi = &q * diagonal * q.transpose();
    let h = response(&phi, &gamma, 1, 0.01, &[5.0]).unwrap().magnitude[0];
    let z = Complex64::from_polar(1.0, TAU * 5.0 * 0.01);
    let (qg, qc) = (q.transpose() * &gamma, q.row(1).transpose());
    let modal: Complex64 = (0..3).map(|k| qc[k] * qg[k] / (z - lambda[k])).sum();
    assert!((h - modal.norm()).abs() <= 1e-12 * modal.norm(), "{h} vs {}", modal.norm());
}

/// Φ's eigenvalues from the Schur form, and from `schur::eigenvalues` (the active block
/// only, behind `linalg::eigenvalues`), against nalgebra's real Schur form (independent
/// code): the same spectral radius to 1e-12 and the same Σλ = tr Φ; and each eigenvalue of
/// modulus ≥ ρ/2 within 1e-9·‖Φ‖ of one of nalgebra's. (A delay line is a nilpotent
/// Jordan block: its eigenvalues, near 0, are determined only to about ε^{1/L} by any
/// solver, and are left out.)
fn check_eigenvalues(name: &str, phi: &DMatrix<f64>) {
    let n = phi.nrows();
    let system = SchurSystem::new(phi, &vec![1.0; n], &vec![1.0; n]).unwrap();
    let reference: Vec<Complex64> = nalgebra::Schur::try_new(phi.clone(), f64::EPSILON, 30 * n.max(10))
        .expect("nalgebra's Schur form converges")
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect();
    let rho = reference.iter().map(|l| l.norm()).fold(0.0, f64::max);
    let scale = phi.norm();
    for (how, ours) in [("Schur form", system.eigenvalues().to_vec()), ("active block", eigenvalues(phi).unwrap())] {
        assert_eq!(ours.len(), n, "{name}, {how}");
        let radius = ours.iter().map(|l| l.norm()).fold(0.0, f64::max);
        assert!((radius - rho).abs() <= 1e-12 * rho.max(1.0), "{name}, {how}: ρ {radius} vs {rho}");
        let worst = ours
            .iter()
            .filter(|l| l.norm() >= 0.5 * rho)
            .map(|l| reference.iter().map(|r| (l - r).norm()).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max);
        eprintln!("{name} ({n} states), {how}: ρ {rho:.15}, farthest eigenvalue ≥ ρ/2 {:.1e} of ‖Φ‖", worst / scale);
        assert!(worst <= 1e-9 * scale, "{name}, {how}: an eigenvalue {worst:e} from nalgebra's");
        let trace: Complex64 = ours.iter().sum();
        let tol = 1e-12 * scale * n as f64;
        assert!(
            (trace.re - phi.trace()).abs() <= tol && trace.im.abs() <= tol,
            "{name}, {how}: Σλ = {trace}, tr Φ = {}",
            phi.trace()
        );
    }
    assert_eq!(system.spectral_radius(), system.eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max));
}

#[test]
fn eigenvalues_match_nalgebra_s_schur_form() {
    let mut r = noise(3);
    for (n, scale) in [(1, 2.0), (2, 0.5), (5, 1.0), (30, 1.0), (80, 10.0), (150, 0.1)] {
        check_eigenvalues(&format!("random {n}×{n}"), &DMatrix::from_fn(n, n, |_, _| scale * r()));
    }
    let study = Study::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/elcentro.toml")).unwrap();
    let d = Design::new(&study).unwrap();
    for l in [
        law(Algorithm::Olc, 3, Compensation::None, Predictor::Trapezoid),
        law(Algorithm::Molc, 30, Compensation::Predictive, Predictor::Zoh),
        law(Algorithm::Molc, 30, Compensation::Predictive, Predictor::Trapezoid),
    ] {
        check_eigenvalues(&format!("3 storeys, {l:?}"), &d.controller(l).unwrap().closed_loop(&d.discrete).0);
    }
    let model = tall25().model().unwrap();
    let continuous = model.state_space();
    let discrete = discretize(&continuous, 0.01).unwrap();
    let weights = Weights { q: energy_weight(&model), r: DMatrix::identity(2, 2) * 4.0e7 };
    let d = Design::with_weights(continuous, discrete, &[(Algorithm::Molc, weights)]).unwrap();
    let l = law(Algorithm::Molc, 30, Compensation::Predictive, Predictor::Zoh);
    check_eigenvalues("25 storeys, MPOLC ZOH L = 30", &d.controller(l).unwrap().closed_loop(&d.discrete).0);
}

#[test]
fn a_cyclic_permutation_converges_by_the_exceptional_shifts() {
    // The cyclic shift is orthogonal with eigenvalues the n-th roots of unity, all of
    // modulus 1: the standard shifts give QR sweeps that change nothing, and only the ad
    // hoc shifts make progress. Its transfer function is checked against dense solves.
    let n = 12;
    let phi = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
    let system = SchurSystem::new(&phi, &unit(n, 0), &unit(n, 5)).unwrap();
    let mut moduli: Vec<f64> = system.eigenvalues().iter().map(|l| l.norm()).collect();
    moduli.sort_by(f64::total_cmp);
    assert!(moduli.iter().all(|m| (m - 1.0).abs() <= 1e-13), "moduli {moduli:?}");
    let mut angles: Vec<f64> = system.eigenvalues().iter().map(|l| l.arg().rem_euclid(TAU)).collect();
    angles.sort_by(f64::total_cmp);
    for (k, a) in angles.iter().enumerate() {
        let expected = TAU * k as f64 / n as f64;
        assert!((a - expected).abs() <= 1e-12 || (k == 0 && (a - TAU).abs() <= 1e-12), "angle {k}: {a} vs {expected}");
    }
    let mut work = Workspace::new(n);
    let gamma = DMatrix::from_column_slice(n, 1, &unit(n, 0));
    for z in [Complex64::new(0.3, 0.8), Complex64::from_polar(1.0, 0.1)] {
        let h = system.transfer(z, &mut work).unwrap();
        let reference = dense(&phi, &gamma, 5, z);
        assert!((h - reference).norm() <= 1e-12 * reference.norm(), "{z}: {h} vs {reference}");
    }
}

#[test]
fn a_non_finite_entry_is_an_error_naming_it() {
    let mut phi = DMatrix::from_element(3, 3, 0.1);
    phi[(2, 1)] = f64::NAN;
    let err = SchurSystem::new(&phi, &[1.0; 3], &[1.0; 3]).unwrap_err();
    assert_eq!(err, SchurError::NonFinite { row: 2, column: 1 });
    let err = SchurSystem::new(&DMatrix::identity(3, 3), &[1.0, f64::INFINITY, 0.0], &[1.0; 3]).unwrap_err();
    assert_eq!(err, SchurError::NonFinite { row: 1, column: 3 });
    assert!(err.to_string().contains("non-finite"), "{err}");
}

#[test]
fn from_300_states_linalg_switches_to_faer_with_the_same_spectrum() {
    // linalg::eigenvalues hands orders ≥ 300 to faer's multishift QR; on either side of the
    // switch the two solvers give the same spectral radius and Σλ = tr A.
    let mut r = noise(17);
    for n in [299, 320] {
        let a = DMatrix::from_fn(n, n, |_, _| r() * (1.8 / (n as f64).sqrt()));
        let ours = eigenvalues(&a).unwrap();
        let general = mpolc_core::numerics::eigen::eigenvalues(&a);
        let radius = |l: &[Complex64]| l.iter().map(|x| x.norm()).fold(0.0, f64::max);
        assert!(
            (radius(&ours) - radius(&general)).abs() <= 1e-12,
            "n = {n}: ρ {} vs {}",
            radius(&ours),
            radius(&general)
        );
        for l in [&ours, &general] {
            let trace: Complex64 = l.iter().sum();
            assert!(
                (trace.re - a.trace()).abs() <= 1e-10 && trace.im.abs() <= 1e-10,
                "n = {n}: Σλ = {trace}, tr A = {}",
                a.trace()
            );
        }
    }
}
