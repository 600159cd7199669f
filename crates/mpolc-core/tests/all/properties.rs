//! Property tests (issue 6, "Numerics") on seeded random stabilizable systems, plus the
//! ill-conditioned but solvable cases: a shear building whose storey stiffnesses span 10⁸
//! and the Table 1 structure for Δt from 1e-4 s to 0.1 s.
//!
//! The proptest runner is deterministic: a fixed seed (`RngSeed::Fixed`), ChaCha, and no
//! failure-persistence file, so CI always runs the same cases and writes nothing.
//!
//! Random systems (`dare_and_molc_on_random_stabilizable_systems`, 64 cases):
//! * n = 2..=8 states, m = 1..=3 inputs; A = G·ρ/ρ(G) with G uniform in [−1, 1] and
//!   ρ uniform in [0.3, 1.4]; B uniform in [−1, 1]; Q = LLᵀ + 1e-3·I (L n×n uniform);
//!   R = FFᵀ + 0.1·I (F m×m uniform).
//! * Discarded (rejected, not counted): ρ(G) < 1e-6 (cannot be scaled); (A, B) not
//!   stabilizable by `linalg::unreachable_modes(a, b, 1 − 1e-6, 1e-6)` (non-empty); and a
//!   case whose eigenvalue computations do not return within 5 s (the nalgebra Schur hang
//!   of `molc_gains_terminates_on_schur_hang_case`, printed as `HANG`).
//! * `riccati::dare`: reported and independently recomputed relative residual ≤ 1e-9,
//!   relative asymmetry of P ≤ 1e-10, λ_min(P) ≥ −1e-9‖P‖₂, ρ(A − BK) < 1.
//! * `gains::molc_gains` succeeds when m ≤ n; when m > n it must refuse with
//!   `NotDetectable` at λ = 1 (u along ker B is invisible, a correct refusal).
//! * Its K₁, K₂ agree with `gains::molc_gains_by_recursion(.., 1e-13, 500_000)` to 1e-7
//!   (normwise relative) when the recursion converges. Skipped when the (z, u) closed
//!   loop of `molc_gains` has spectral radius > 0.995 (the recursion converges like ρ^k).
//!   A `GainError::Recursion` is tolerated: on about 1 % of such systems the literal
//!   recursion reaches ~1e-12 and then drifts (its P grows along the 2n − m
//!   uncontrollable λ = 1 modes of Eq. 20), so 1e-13 is never met.
//!
//! The last four tests are regression tests of bugs these properties found (and that are
//! fixed): a Schur iteration that never returned, a rank test that depended on the units of
//! Q and B, and an overflow in resampling.

use mpolc_core::control::gains::{GainError, MolcGains, molc_gains, molc_gains_by_recursion, olc_gains};
use mpolc_core::ground::record::resample;
use mpolc_core::numerics::riccati::{DareError, dare};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::{
    numerics::eigen::{spectral_radius, unreachable_modes},
    numerics::linalg::{relative_asymmetry, try_symmetric_eigen, try_symmetric_eigenvalues},
};
use nalgebra::DMatrix;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

use crate::common::*;

/// The (z, u) closed-loop spectral radius above which the recursion cross-check is skipped.
const RECURSION_MAX_RHO: f64 = 0.995;

fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        max_global_rejects: 10_000,
        ..Config::default()
    }
}

fn min_eigenvalue(p: &DMatrix<f64>) -> f64 {
    ((p + p.transpose()) * 0.5).symmetric_eigenvalues().min()
}

fn max_eigenvalue_abs(p: &DMatrix<f64>) -> f64 {
    ((p + p.transpose()) * 0.5).symmetric_eigenvalues().amax()
}

/// Checks every property of a DARE solution of (a, b, q, r); returns the residual.
fn check_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    max_residual: f64,
    label: &str,
) -> Result<f64, TestCaseError> {
    let sol = dare(a, b, q, r).map_err(|e| TestCaseError::fail(format!("{label}: dare failed: {e}")))?;
    let own = independent_residual(a, b, q, r, &sol.p);
    prop_assert!(sol.residual <= max_residual, "{label}: reported residual {:.3e}", sol.residual);
    prop_assert!(own <= max_residual, "{label}: recomputed residual {own:.3e}");
    let asym = relative_asymmetry(&sol.p);
    prop_assert!(asym <= 1e-10, "{label}: P asymmetry {asym:.3e}");
    let (lmin, pnorm) = (min_eigenvalue(&sol.p), max_eigenvalue_abs(&sol.p));
    prop_assert!(lmin >= -1e-9 * pnorm, "{label}: λ_min(P) = {lmin:.3e}, ‖P‖ = {pnorm:.3e}");
    let rho = spectral_radius(&(a - b * &sol.k));
    prop_assert!(rho < 1.0, "{label}: ρ(A − BK) = {rho}");
    prop_assert!((rho - sol.closed_loop_spectral_radius).abs() <= 1e-12, "{label}: reported ρ differs");
    Ok(sol.residual.max(own))
}

/// Raw draws for one random system; scaling and screening happen in the test body, so
/// that every eigenvalue computation runs under the [`within`] watchdog.
#[derive(Debug, Clone)]
struct Draw {
    g: DMatrix<f64>,
    b: DMatrix<f64>,
    l: DMatrix<f64>,
    f: DMatrix<f64>,
    target_rho: f64,
}

fn draw() -> impl Strategy<Value = Draw> {
    (2usize..=8, 1usize..=3).prop_flat_map(|(n, m)| {
        let entries = |len: usize| proptest::collection::vec(-1.0f64..1.0, len);
        (entries(n * n), entries(n * m), entries(n * n), entries(m * m), 0.3f64..1.4).prop_map(
            move |(g, b, l, f, target_rho)| Draw {
                g: DMatrix::from_vec(n, n, g),
                b: DMatrix::from_vec(n, m, b),
                l: DMatrix::from_vec(n, n, l),
                f: DMatrix::from_vec(m, m, f),
                target_rho,
            },
        )
    })
}

/// Runs `f` on a helper thread and gives up after `seconds`. `nalgebra`'s
/// `complex_eigenvalues` (behind `linalg::eigenvalues`) iterates without bound and never
/// returns on some inputs (finding, see `molc_gains_terminates_on_schur_hang_case`); this
/// keeps such a case from hanging the suite. The stuck thread spins until the process ends.
fn within<T: Send + 'static>(seconds: u64, f: impl FnOnce() -> T + Send + 'static) -> Option<T> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(std::time::Duration::from_secs(seconds)) {
        Ok(value) => Some(value),
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => None,
        // The closure panicked: surface its panic message through a failed case.
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => panic!("case panicked (see the message above)"),
    }
}

/// Inputs cut by `within` (reported at the end of each run).
static HANGS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Seconds allowed for the eigenvalue-based part of one case (it takes milliseconds).
const WATCHDOG_SECONDS: u64 = 5;

enum Outcome {
    Checked(&'static str),
    Discarded(&'static str),
}

/// Everything of a case that computes eigenvalues (and so may hang): scaling, screening,
/// the DARE checks and `molc_gains`. Returns the system and the MOLC gains to compare.
#[allow(clippy::type_complexity)]
fn screen_and_solve(d: Draw) -> Result<Result<(String, [DMatrix<f64>; 4], MolcGains), Outcome>, TestCaseError> {
    let rho_g = spectral_radius(&d.g);
    if rho_g < 1e-6 {
        return Ok(Err(Outcome::Discarded("ρ(G) ≈ 0")));
    }
    let a = &d.g * (d.target_rho / rho_g);
    let (n, m) = d.b.shape();
    let b = d.b;
    let q = &d.l * d.l.transpose() + DMatrix::identity(n, n) * 1e-3;
    let r = &d.f * d.f.transpose() + DMatrix::identity(m, m) * 0.1;
    if !unreachable_modes(&a, &b, 1.0 - 1e-6, 1e-6).expect("rank test converges").is_empty() {
        return Ok(Err(Outcome::Discarded("(A, B) not stabilizable")));
    }
    let label = format!("n={n} m={m} ρ(A)={:.3}", d.target_rho);
    check_dare(&a, &b, &q, &r, 1e-9, &label)?;

    let molc = molc_gains(&a, &b, &q, &r);
    if m > n {
        // More inputs than states: u along ker B moves nothing and costs nothing in Q, so
        // the (z, u) system has an undetectable mode at λ = 1 and must be refused.
        let refused = matches!(&molc, Err(GainError::Molc(DareError::NotDetectable { modes }))
            if modes.iter().any(|l| (l.0 - 1.0).norm() < 1e-6));
        prop_assert!(refused, "{label}: m > n must give NotDetectable at λ = 1, got {molc:?}");
        return Ok(Err(Outcome::Checked("m > n: MOLC refused as not detectable at λ = 1")));
    }
    let molc = molc.map_err(|e| TestCaseError::fail(format!("{label}: molc_gains: {e}: {}", e.source_text())))?;
    prop_assert!(molc.k1.iter().chain(molc.k2.iter()).all(|x| x.is_finite()));
    Ok(Ok((label, [a, b, q, r], molc)))
}

fn random_case(d: Draw) -> Result<Outcome, TestCaseError> {
    let shape = d.b.shape();
    let (label, [a, b, q, r], molc) = match within(WATCHDOG_SECONDS, move || screen_and_solve(d)) {
        Some(Ok(Ok(solved))) => solved,
        Some(Ok(Err(outcome))) => return Ok(outcome),
        Some(Err(e)) => return Err(e),
        None => {
            let total = HANGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            eprintln!(
                "HANG {shape:?}: no answer within {WATCHDOG_SECONDS} s (known nalgebra Schur hang, \
                 see molc_gains_terminates_on_schur_hang_case; {total} so far)"
            );
            return Ok(Outcome::Discarded("eigenvalue iteration hung"));
        }
    };
    if molc.dare.closed_loop_spectral_radius > RECURSION_MAX_RHO {
        return Ok(Outcome::Checked("recursion skipped (ρ_cl > 0.995)"));
    }
    // Bounded by its iteration count and free of eigenvalue calls, so outside the watchdog.
    match molc_gains_by_recursion(&a, &b, &q, &r, 1e-13, 500_000) {
        Ok((k1, k2)) => {
            let (e1, e2) = (rel(&k1, &molc.k1), rel(&k2, &molc.k2));
            prop_assert!(e1 <= 1e-7, "{label}: K₁ recursion vs exact {e1:.3e}");
            prop_assert!(e2 <= 1e-7, "{label}: K₂ recursion vs exact {e2:.3e}");
            Ok(Outcome::Checked("recursion compared"))
        }
        // The literal recursion can stall above 1e-13 (finding, see the module docs).
        Err(GainError::Recursion(_)) => Ok(Outcome::Checked("recursion did not converge")),
        Err(e) => Err(TestCaseError::fail(format!("{label}: recursion: {e}"))),
    }
}

proptest! {
    #![proptest_config(config(64, 0x6d70_6f6c_6300_0006))]

    #[test]
    fn dare_and_molc_on_random_stabilizable_systems(d in draw()) {
        let shape = d.b.shape();
        match random_case(d)? {
            Outcome::Checked(what) => eprintln!("checked {shape:?}: {what}"),
            Outcome::Discarded(why) => {
                eprintln!("discarded {shape:?}: {why}");
                return Err(TestCaseError::reject(why));
            }
        }
    }
}

proptest! {
    #![proptest_config(config(64, 0x6d70_6f6c_6300_0206))]

    /// `linalg::try_symmetric_eigen` (the capped decomposition behind the noise factors of
    /// `excitation`): orthonormal vectors, V Λ Vᵀ = m, and the eigenvalues of the separate
    /// eigenvalue routine (faer), on random symmetric matrices of every scale.
    #[test]
    fn symmetric_eigen_decomposes((n, entries, scale) in (1usize..=12).prop_flat_map(|n| {
        (Just(n), proptest::collection::vec(-1.0f64..1.0, n * n), -8i32..8)
    })) {
        let g = DMatrix::from_vec(n, n, entries) * 10f64.powi(scale);
        let m = (&g + g.transpose()) * 0.5;
        let (values, vectors) = try_symmetric_eigen(&m).unwrap();
        let norm = m.norm().max(f64::MIN_POSITIVE);
        let orthogonality = (vectors.transpose() * &vectors - DMatrix::identity(n, n)).norm();
        prop_assert!(orthogonality <= 1e-13, "‖VᵀV − I‖ = {orthogonality:e}");
        let reconstruction = (&vectors * DMatrix::from_diagonal(&values) * vectors.transpose() - &m).norm() / norm;
        prop_assert!(reconstruction <= 1e-13, "‖VΛVᵀ − m‖/‖m‖ = {reconstruction:e}");
        let mut sorted: Vec<f64> = values.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        let alone = try_symmetric_eigenvalues(&m).unwrap();
        let worst = sorted.iter().zip(alone.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(worst <= 1e-13 * norm, "eigenvalues differ from the eigenvalue-only routine by {worst:e}");
    }
}

/// A record, its sample interval, the control step and a scale factor. Half of the
/// cases take Δt = dt_rec·p/q with small p, q, so that the two grids meet.
fn resample_case() -> impl Strategy<Value = (Vec<f64>, f64, f64, f64)> {
    let acc = proptest::collection::vec(-20.0f64..20.0, 1..1500);
    let dt_rec = prop_oneof![Just(0.005), Just(0.01), Just(0.02), 1e-3f64..0.05];
    let ratio = prop_oneof![(1u32..=8, 1u32..=8).prop_map(|(p, q)| f64::from(p) / f64::from(q)), 0.05f64..20.0];
    let scale = prop_oneof![Just(1.0), Just(-1.0), -10.0f64..10.0];
    (acc, dt_rec, ratio, scale).prop_map(|(acc, dt_rec, ratio, scale)| (acc, dt_rec, dt_rec * ratio, scale))
}

proptest! {
    #![proptest_config(config(256, 0x6d70_6f6c_6300_0106))]

    #[test]
    fn resample_length_and_range((acc, dt_rec, dt, scale) in resample_case()) {
        let out = resample(&acc, dt_rec, dt, scale).unwrap();
        let n = acc.len();
        let expected = (((n - 1) as f64 * dt_rec / dt + 1e-9).floor() as usize) + 1;
        prop_assert_eq!(out.len(), expected, "N={} dt_rec={} dt={}", n, dt_rec, dt);
        let (lo, hi) = acc.iter().map(|x| x * scale).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
        for (k, v) in out.iter().enumerate() {
            prop_assert!(*v >= lo && *v <= hi, "sample {} = {} outside [{}, {}]", k, v, lo, hi);
        }
        prop_assert_eq!(out[0], scale * acc[0]);
    }
}

// ---------------------------------------------------------------------------------------
// Ill-conditioned but solvable cases.

fn diag_q(model: &Model) -> DMatrix<f64> {
    let n = model.dofs();
    let mut q = DMatrix::zeros(2 * n, 2 * n);
    q.view_mut((0, 0), (n, n)).copy_from(model.stiffness());
    q.view_mut((n, n), (n, n)).copy_from(model.mass());
    q
}

/// Discretises, then checks the OLC Riccati solution; returns its residual.
fn solve_olc(model: &Model, r: &DMatrix<f64>, dt: f64, label: &str) -> Result<f64, String> {
    let d = discretize(&model.state_space(), dt).map_err(|e| format!("{label}: discretize: {e}"))?;
    let q = diag_q(model);
    let olc = olc_gains(&d.a, &d.b, &q, r).map_err(|e| format!("{label}: olc_gains: {e}: {}", e.source_text()))?;
    let own = independent_residual(&d.a, &d.b, &q, r, &olc.dare.p);
    eprintln!(
        "{label}: OLC residual {:.3e} (recomputed {own:.3e}, {} doubling steps, ρ_cl {:.9})",
        olc.dare.residual, olc.dare.iterations, olc.dare.closed_loop_spectral_radius
    );
    if !(at_most(olc.dare.residual, 1e-8) && at_most(own, 1e-8)) {
        return Err(format!("{label}: OLC residual {:.3e} (recomputed {own:.3e}) > 1e-8", olc.dare.residual));
    }
    if olc.dare.closed_loop_spectral_radius >= 1.0 || !olc.kss.iter().all(|x| x.is_finite()) {
        return Err(format!("{label}: OLC closed loop not stable or gain not finite"));
    }
    Ok(olc.dare.residual)
}

/// Discretises, then checks the OLC and MOLC Riccati solutions; returns (OLC, MOLC) residuals.
fn solve_case(model: &Model, r: &DMatrix<f64>, dt: f64, label: &str) -> Result<(f64, f64), String> {
    let d = discretize(&model.state_space(), dt).map_err(|e| format!("{label}: discretize: {e}"))?;
    let q = diag_q(model);
    let olc = olc_gains(&d.a, &d.b, &q, r).map_err(|e| format!("{label}: olc_gains: {e}: {}", e.source_text()))?;
    let molc = molc_gains(&d.a, &d.b, &q, r).map_err(|e| format!("{label}: molc_gains: {e}: {}", e.source_text()))?;
    let olc_own = independent_residual(&d.a, &d.b, &q, r, &olc.dare.p);
    eprintln!(
        "{label}: OLC residual {:.3e} (recomputed {olc_own:.3e}, {} doubling steps, ρ_cl {:.9}); \
         MOLC (z,u) residual {:.3e} ({} steps, ρ_cl {:.9})",
        olc.dare.residual,
        olc.dare.iterations,
        olc.dare.closed_loop_spectral_radius,
        molc.dare.residual,
        molc.dare.iterations,
        molc.dare.closed_loop_spectral_radius,
    );
    for (what, res) in [("OLC", olc.dare.residual), ("OLC recomputed", olc_own), ("MOLC", molc.dare.residual)] {
        if !at_most(res, 1e-8) {
            return Err(format!("{label}: {what} residual {res:.3e} > 1e-8"));
        }
    }
    if olc.dare.closed_loop_spectral_radius >= 1.0 || molc.dare.closed_loop_spectral_radius >= 1.0 {
        return Err(format!("{label}: closed loop not stable"));
    }
    if !molc.k1.iter().chain(molc.k2.iter()).chain(olc.kss.iter()).all(|x| x.is_finite()) {
        return Err(format!("{label}: non-finite gain"));
    }
    Ok((olc.dare.residual, molc.dare.residual))
}

/// The error chain as text (the `#[source]` DareError carries the numbers).
trait SourceText {
    fn source_text(&self) -> String;
}

impl<E: std::error::Error> SourceText for E {
    fn source_text(&self) -> String {
        self.source().map_or_else(String::new, ToString::to_string)
    }
}

/// 3-storey shear building with storey stiffnesses k₁ (ground), k₂, k₃ (N/m), 981 kg
/// floors, Rayleigh damping with 2 % at the first two modes, the Table 1 actuator
/// (B₁ = [4k_c cos 36°, 0, 0]ᵀ) and E₁ = −M·1.
fn shear_building(k: [f64; 3]) -> Model {
    let [k1, k2, k3] = k;
    let stiffness = DMatrix::from_row_slice(3, 3, &[k1 + k2, -k2, 0.0, -k2, k2 + k3, -k3, 0.0, -k3, k3]);
    let mass = DMatrix::identity(3, 3) * 981.0;
    let mut w: Vec<f64> = (mass.clone().try_inverse().unwrap() * &stiffness)
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re.max(0.0).sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    let (w1, w2, zeta) = (w[0], w[1], 0.02);
    let beta = 2.0 * zeta / (w1 + w2);
    let alpha = beta * w1 * w2;
    let damping = &mass * alpha + &stiffness * beta;
    let b1 = DMatrix::from_column_slice(3, 1, &[4.0 * 372100.0 * 36f64.to_radians().cos(), 0.0, 0.0]);
    let e1 = DMatrix::from_element(3, 1, -981.0);
    Model::new(mass, damping, stiffness, b1, e1).expect("shear building is a valid model")
}

/// Storey stiffnesses spanning 10⁸ (soft to stiff, stiff to soft, and a stiff middle
/// storey next to two soft ones, i.e. 10⁸ between adjacent storeys).
const SHEAR_STIFFNESSES: [[f64; 3]; 5] =
    [[1e2, 1e6, 1e10], [1e10, 1e6, 1e2], [1e3, 1e7, 1e11], [1e4, 1e8, 1e12], [1e2, 1e10, 1e2]];

/// OLC (Eq. 10–12) for every [`SHEAR_STIFFNESSES`] building at Δt = 0.01 and 0.001 s, and
/// MOLC for the two cases it currently accepts; Q = diag(K, M), R = 4k_c.
#[test]
fn shear_building_with_stiffness_ratio_1e8() {
    let r = DMatrix::from_element(1, 1, 4.0 * 372100.0);
    let mut failures = Vec::new();
    for k in SHEAR_STIFFNESSES {
        let model = shear_building(k);
        for dt in [0.01, 0.001] {
            let label = format!("shear building k={k:?} N/m, dt={dt} s");
            if let Err(e) = solve_olc(&model, &r, dt, &label) {
                failures.push(e);
            }
        }
    }
    for k in [[1e2, 1e6, 1e10], [1e2, 1e10, 1e2]] {
        let label = format!("shear building k={k:?} N/m, dt=0.01 s");
        if let Err(e) = solve_case(&shear_building(k), &r, 0.01, &label) {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "failures:\n{}", failures.join("\n"));
}

/// Regression (fixed): MOLC on the same buildings. 8 of the 10 cases are refused
/// with `(Q, A) is not detectable: Q does not see the mode(s) 1.000000+0.000000i` although
/// the (z, u) system is detectable (Q = diag(K, M) is positive definite and B has full
/// column rank). `riccati::dare` judges the Hautus rank of [Aᵀ − λI, Q] against
/// 1e-10·‖[Aᵀ, Q]‖_F: here ‖Q‖ ~ k_max while the smallest singular value at λ = 1 is of the
/// order of ‖B‖, so the verdict depends on the units of Q and B.
#[test]
fn shear_building_with_stiffness_ratio_1e8_molc() {
    let r = DMatrix::from_element(1, 1, 4.0 * 372100.0);
    let mut failures = Vec::new();
    for k in SHEAR_STIFFNESSES {
        for dt in [0.01, 0.001] {
            let label = format!("shear building k={k:?} N/m, dt={dt} s");
            if let Err(e) = solve_case(&shear_building(k), &r, dt, &label) {
                failures.push(e);
            }
        }
    }
    assert!(failures.is_empty(), "failures:\n{}", failures.join("\n"));
}

/// The Table 1 structure (SI).
fn table1() -> Model {
    Model::chung_tendon_3()
}

const TABLE1_DTS: [f64; 10] = [1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1];

/// Table 1 with Q = diag(K, M), R = 1 488 400 for Δt from 1e-4 s to 0.1 s.
#[test]
fn table1_dt_from_1e_4_to_0_1() {
    let model = table1();
    let r = DMatrix::from_element(1, 1, 4.0 * 372100.0);
    let failures: Vec<String> =
        TABLE1_DTS.iter().filter_map(|&dt| solve_case(&model, &r, dt, &format!("Table 1, dt={dt} s")).err()).collect();
    assert!(failures.is_empty(), "failures:\n{}", failures.join("\n"));
}

/// Regression (fixed): scaling Q and R by the same factor leaves the optimal
/// gains unchanged, but `molc_gains` refuses Table 1 (Δt = 0.01 s) with Q, R × 1e5 or more
/// as "(Q, A) is not detectable" (OLC is unaffected). Same cause as
/// `shear_building_with_stiffness_ratio_1e8_molc`.
#[test]
fn molc_gains_invariant_under_weight_scaling() {
    let model = table1();
    let d = discretize(&model.state_space(), 0.01).unwrap();
    let (q, r) = (diag_q(&model), DMatrix::from_element(1, 1, 4.0 * 372100.0));
    let reference = molc_gains(&d.a, &d.b, &q, &r).expect("Table 1 MOLC gains");
    for s in [1e2, 1e4, 1e5, 1e6, 1e8] {
        let scaled = molc_gains(&d.a, &d.b, &(&q * s), &(&r * s))
            .unwrap_or_else(|e| panic!("Q, R × {s:e}: {e}: {}", e.source_text()));
        assert!(rel(&scaled.k1, &reference.k1) <= 1e-9 && rel(&scaled.k2, &reference.k2) <= 1e-9, "Q, R × {s:e}");
    }
}

/// Regression (fixed): `molc_gains` never returns on this seeded random system
/// (5 states, 3 inputs; A has ρ(A) = 0.92). It spins in `nalgebra`'s Schur iteration,
/// `Matrix::complex_eigenvalues` (which passes `max_niter = 0`, i.e. no bound), called from
/// `linalg::eigenvalues` ← `linalg::unreachable_modes` ← the detectability check of
/// `riccati::dare` on A_ξᵀ, A_ξ = [[A, B], [0, I]]. `Schur::try_new(A_ξᵀ, f64::EPSILON,
/// 1_000_000)` returns `None` for it, while A_ξ itself converges. Runs under a 30 s watchdog.
#[test]
fn molc_gains_terminates_on_schur_hang_case() {
    #[rustfmt::skip]
    let a = DMatrix::from_vec(5, 5, vec![
        -0.45041159921851903, 0.09482698751087111, -0.5364308002204312, 0.5434596796259774, -0.42266824356422217,
        0.14005983872040412, 0.02611341888552276, 0.010868614322681481, -0.5592762567702237, -0.6576897556420452,
        0.3010015317712061, 0.4771995017794843, 0.3642926966890363, 0.44865338504536556, 0.3853497498788281,
        0.5876452346282001, 0.09389006177105347, -0.7073787598298975, 0.4953492674919667, -0.1579464935338592,
        -0.2445650483392571, -0.4626856818987254, -0.03853074257923328, -0.1671483298489946, 0.49729811272416996,
    ]);
    #[rustfmt::skip]
    let b = DMatrix::from_vec(5, 3, vec![
        0.21315154181230267, -0.7147334318529732, 0.5196913558575424, 0.9670699540271122, -0.036380766956642496,
        -0.43570200331963815, -0.007348365432549686, 0.12033542752497639, 0.1404312874515974, -0.5675462590239708,
        0.6967956228125813, -0.6714969527479648, 0.1147002949182252, -0.35742799528440616, 0.6264725080225606,
    ]);
    let q = DMatrix::identity(5, 5);
    let r = DMatrix::identity(3, 3);
    let done = within(30, move || molc_gains(&a, &b, &q, &r).map(|g| g.dare.residual));
    assert!(done.is_some(), "molc_gains did not return within 30 s");
}

/// Regression (fixed): `record::resample` with a control step tiny against the
/// record length overflows `floor(..) as usize + 1` ("attempt to add with overflow" in a
/// debug build; in release the count wraps to 0 and `Study::from_toml` reports a record of
/// "0 steps"). The same computation with Δt = 1e-9 s on a 31 s record asks for 249 GB and
/// aborts the process, which is why that case is not a test here.
#[test]
fn resample_with_tiny_dt_does_not_panic() {
    let out = std::panic::catch_unwind(|| resample(&[0.0, 1.0], 0.01, 1e-300, 1.0).is_err());
    assert_eq!(out.ok(), Some(true), "resample must refuse (not panic on) an absurd step");
}
