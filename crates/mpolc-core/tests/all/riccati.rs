//! The DARE of Eq. (10) (`riccati::dare`) against `scipy.linalg.solve_discrete_are`
//! (vectors in `tests/reference/scipy_vectors.json`, see `tests/reference/make_vectors.py`),
//! against the published python-control example, on its error cases, on the augmented
//! MOLC system of Eq. (20) (which has no stabilizing solution), and on ~50 seeded random
//! stabilizable systems.

use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::numerics::riccati::{DareError, DareSolution, dare};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use nalgebra::{DMatrix, SymmetricEigen};

use crate::common::*;

fn min_eigenvalue(p: &DMatrix<f64>) -> f64 {
    SymmetricEigen::new((p + p.transpose()) * 0.5).eigenvalues.min()
}

/// The Table 1 structure (SI).
fn table1() -> Model {
    Model::chung_tendon_3()
}

/// Every SciPy `dare` case: P and K normwise ≤ 1e-9, residual ≤ 1e-10 (1e-9 for n = 20),
/// ρ(A − BK) < 1.
#[test]
fn dare_matches_scipy() {
    let doc = vectors();
    let all = doc["dare"].as_array().expect("dare cases");
    assert_eq!(all.len(), 9, "number of dare cases");
    for case in all {
        let name = case["name"].as_str().unwrap();
        let (a, b, q, r) = (mat(&case["a"]), mat(&case["b"]), mat(&case["q"]), mat(&case["r"]));
        let sol = dare(&a, &b, &q, &r).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (ep, ek) = (rel(&sol.p, &mat(&case["p"])), rel(&sol.k, &mat(&case["k"])));
        let own_residual = independent_residual(&a, &b, &q, &r, &sol.p);
        let rho = spectral_radius(&(&a - &b * &sol.k));
        eprintln!(
            "dare {name:24} n={:2} P {ep:.3e}  K {ek:.3e}  residual {:.3e} (recomputed {own_residual:.3e})  rho {:.9} (recomputed {rho:.9})  iterations {}",
            a.nrows(),
            sol.residual,
            sol.closed_loop_spectral_radius,
            sol.iterations
        );
        let max_residual = if a.nrows() >= 20 { 1e-9 } else { 1e-10 };
        assert!(ep <= 1e-9, "{name}: P relative error {ep:.3e} > 1e-9");
        assert!(ek <= 1e-9, "{name}: K relative error {ek:.3e} > 1e-9");
        assert!(sol.residual <= max_residual, "{name}: reported residual {:.3e} > {max_residual:e}", sol.residual);
        assert!(own_residual <= max_residual, "{name}: recomputed residual {own_residual:.3e} > {max_residual:e}");
        assert!(sol.closed_loop_spectral_radius < 1.0, "{name}: reported rho {}", sol.closed_loop_spectral_radius);
        assert!(rho < 1.0, "{name}: recomputed rho {rho}");
        assert!((rho - sol.closed_loop_spectral_radius).abs() <= 1e-9, "{name}: reported rho disagrees");
    }
}

/// python-control's `dare` documentation example: A = [[4, 1.7], [0.9, 38]], B = [8; 21],
/// Q = [10, −1]ᵀ[10, −1], R = 3, with the published P and K: normwise ≤ 1e-8 relative,
/// P also entrywise ≤ 1e-8 relative.
#[test]
fn dare_python_control_published_example() {
    let a = DMatrix::from_row_slice(2, 2, &[4.0, 1.7, 0.9, 38.0]);
    let b = DMatrix::from_column_slice(2, 1, &[8.0, 21.0]);
    let qv = DMatrix::from_row_slice(1, 2, &[10.0, -1.0]);
    let q = qv.transpose() * &qv;
    let r = DMatrix::from_element(1, 1, 3.0);
    let sol = dare(&a, &b, &q, &r).expect("solvable");
    let p_pub = DMatrix::from_row_slice(2, 2, &[1704.70115441, -5616.08146714, -5616.08146714, 19597.56408742]);
    let k_pub = DMatrix::from_row_slice(1, 2, &[-0.01270896, 2.00364254]);
    let (ep, ek) = (rel(&sol.p, &p_pub), rel(&sol.k, &k_pub));
    eprintln!("python-control example: P {ep:.3e}  K {ek:.3e}  P = {:?}  K = {:?}", sol.p.as_slice(), sol.k.as_slice());
    assert!(ep <= 1e-8, "P relative error {ep:.3e}");
    assert!(ek <= 1e-8, "K relative error {ek:.3e}");
    for (got, want) in sol.p.iter().zip(p_pub.iter()) {
        assert!((got - want).abs() <= 1e-8 * want.abs(), "P entry {got} vs published {want}");
    }
    // K is published with 8 decimals (7 significant digits for K₁₁), so entrywise only to
    // half a unit of the last digit.
    for (got, want) in sol.k.iter().zip(k_pub.iter()) {
        assert!((got - want).abs() <= 5e-9, "K entry {got} vs published {want}");
    }
}

fn expect_modes_near(modes: &[mpolc_core::numerics::riccati::Eigenvalue], value: f64) {
    assert!(!modes.is_empty(), "no mode named");
    assert!(
        modes.iter().all(|m| (m.0.re - value).abs() < 1e-12 && m.0.im.abs() < 1e-12),
        "modes {modes:?}, expected {value}"
    );
}

#[test]
fn dare_unstabilizable_names_the_mode() {
    let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.2, 0.5]));
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let err = dare(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap_err();
    eprintln!("unstabilizable: {err}");
    match &err {
        DareError::NotStabilizable { modes } => expect_modes_near(modes, 1.2),
        other => panic!("expected NotStabilizable, got {other:?}"),
    }
    assert!(err.to_string().contains("1.2"), "message should name 1.2: {err}");
}

#[test]
fn dare_undetectable_names_the_mode() {
    let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.2, 0.5]));
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0]));
    let err = dare(&a, &DMatrix::identity(2, 2), &q, &DMatrix::identity(2, 2)).unwrap_err();
    eprintln!("undetectable: {err}");
    match &err {
        DareError::NotDetectable { modes } => expect_modes_near(modes, 1.2),
        other => panic!("expected NotDetectable, got {other:?}"),
    }
}

#[test]
fn dare_rejects_bad_weights() {
    let a = DMatrix::from_row_slice(2, 2, &[1.1, 0.3, 0.0, 0.7]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    for r in [DMatrix::from_element(1, 1, 0.0), DMatrix::from_element(1, 1, -1.0)] {
        let err = dare(&a, &b, &q, &r).unwrap_err();
        assert!(matches!(err, DareError::ControlWeightNotPd { .. }), "R = {}: got {err:?}", r[(0, 0)]);
    }
    // 2×2 indefinite R.
    let b2 = DMatrix::identity(2, 2);
    let r2 = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    assert!(matches!(dare(&a, &b2, &q, &r2), Err(DareError::ControlWeightNotPd { .. })));
    // Indefinite Q.
    let q_bad = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, -1.0]));
    match dare(&a, &b, &q_bad, &DMatrix::identity(1, 1)) {
        Err(DareError::StateWeightNotPsd { min_eigenvalue }) => assert!((min_eigenvalue + 1.0).abs() < 1e-12),
        other => panic!("expected StateWeightNotPsd, got {other:?}"),
    }
}

#[test]
fn dare_rejects_wrong_shapes_and_non_finite_input() {
    let a = DMatrix::from_row_slice(2, 2, &[1.1, 0.3, 0.0, 0.7]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    let shape = |res: Result<DareSolution, DareError>, which: &str| match res {
        Err(DareError::Shape { matrix, .. }) => assert_eq!(matrix, which),
        other => panic!("expected Shape error on {which}, got {other:?}"),
    };
    shape(dare(&DMatrix::zeros(2, 3), &b, &q, &r), "A");
    shape(dare(&a, &DMatrix::zeros(3, 1), &q, &r), "B");
    shape(dare(&a, &b, &DMatrix::identity(3, 3), &r), "Q");
    shape(dare(&a, &b, &q, &DMatrix::identity(2, 2)), "R");
    let nan = |m: &DMatrix<f64>| {
        let mut m = m.clone();
        m[(0, 0)] = f64::NAN;
        m
    };
    let non_finite = |res: Result<DareSolution, DareError>, which: &str| match res {
        Err(DareError::NonFinite { matrix }) => assert_eq!(matrix, which),
        other => panic!("expected NonFinite on {which}, got {other:?}"),
    };
    non_finite(dare(&nan(&a), &b, &q, &r), "A");
    non_finite(dare(&a, &nan(&b), &q, &r), "B");
    non_finite(dare(&a, &b, &nan(&q), &r), "Q");
    non_finite(dare(&a, &b, &q, &nan(&r)), "R");
    let mut inf_a = a.clone();
    inf_a[(1, 0)] = f64::INFINITY;
    non_finite(dare(&inf_a, &b, &q, &r), "A");
}

/// The paper's augmented system of Eq. (20) for Table 1 at Δt = 0.01:
/// Ã = [[A, I], [0, I]], B̃ = [0; B], Q̃ = diag(Q, 0). The y-block is the identity and B̃
/// only reaches range B there, so λ = 1 is uncontrollable and no stabilizing solution
/// exists (SciPy/SLICOT/MATLAB fail on it too); `dare` must say so.
#[test]
fn dare_refuses_paper_augmented_system_eq20() {
    let model = table1();
    let d = discretize(&model.state_space(), 0.01).unwrap();
    let n = d.a.nrows();
    let mut a_t = DMatrix::zeros(2 * n, 2 * n);
    a_t.view_mut((0, 0), (n, n)).copy_from(&d.a);
    a_t.view_mut((0, n), (n, n)).fill_with_identity();
    a_t.view_mut((n, n), (n, n)).fill_with_identity();
    let mut b_t = DMatrix::zeros(2 * n, 1);
    b_t.view_mut((n, 0), (n, 1)).copy_from(&d.b);
    let mut q_t = DMatrix::zeros(2 * n, 2 * n);
    q_t.view_mut((0, 0), (n / 2, n / 2)).copy_from(model.stiffness());
    q_t.view_mut((n / 2, n / 2), (n / 2, n / 2)).copy_from(model.mass());
    let r = DMatrix::from_element(1, 1, 4.0 * 372100.0);
    let err = dare(&a_t, &b_t, &q_t, &r).unwrap_err();
    eprintln!("Eq. 20 augmented system: {err}");
    match &err {
        DareError::NotStabilizable { modes } => {
            assert!(!modes.is_empty());
            for m in modes {
                assert!((m.0 - num_complex::Complex64::new(1.0, 0.0)).norm() < 1e-6, "unexpected mode {m}");
            }
        }
        other => panic!("expected NotStabilizable, got {other:?}"),
    }
}

/// xorshift64* — a tiny deterministic generator so the property test needs no dependency.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [−1, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.uniform())
    }
}

/// 50 random (A, B, Q, R) with ρ(A) in [0.5, 1.5] (often open-loop unstable), full random
/// B (generically controllable), Q = LLᵀ of rank ⌈n/2⌉ (singular but generically
/// detectable) on odd cases and LLᵀ + 1e-3 I on even ones, R = NNᵀ + 0.5 I.
#[test]
fn dare_random_stabilizable_systems() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut worst_res, mut worst_asym, mut worst_psd, mut worst_rho) = (0.0f64, 0.0f64, f64::INFINITY, 0.0f64);
    for case in 0..50 {
        let n = 1 + (rng.next_u64() % 8) as usize;
        let m = 1 + (rng.next_u64() % n.min(3) as u64) as usize;
        let g = rng.matrix(n, n);
        let target_rho = 0.5 + (rng.uniform() + 1.0) * 0.5;
        let a = &g * (target_rho / spectral_radius(&g).max(1e-3));
        let b = rng.matrix(n, m);
        let l = rng.matrix(n, n.div_ceil(2));
        let mut q = &l * l.transpose();
        if case % 2 == 0 {
            q += DMatrix::identity(n, n) * 1e-3;
        }
        let nr = rng.matrix(m, m);
        let r = &nr * nr.transpose() + DMatrix::identity(m, m) * 0.5;
        let sol =
            dare(&a, &b, &q, &r).unwrap_or_else(|e| panic!("case {case} (n={n}, m={m}, rho(A)={target_rho:.3}): {e}"));
        let res = independent_residual(&a, &b, &q, &r, &sol.p);
        let asym = (&sol.p - sol.p.transpose()).amax() / sol.p.amax();
        let psd = min_eigenvalue(&sol.p) / sol.p.norm();
        let rho = spectral_radius(&(&a - &b * &sol.k));
        assert!(sol.residual <= 1e-9 && res <= 1e-9, "case {case}: residual {:.3e} / {res:.3e}", sol.residual);
        assert!(asym <= 1e-12, "case {case}: P asymmetry {asym:.3e}");
        assert!(psd >= -1e-10, "case {case}: P min eigenvalue {psd:.3e}·‖P‖");
        assert!(rho < 1.0, "case {case}: rho(A - BK) = {rho}");
        worst_res = worst_res.max(res.max(sol.residual));
        worst_asym = worst_asym.max(asym);
        worst_psd = worst_psd.min(psd);
        worst_rho = worst_rho.max(rho);
    }
    eprintln!(
        "random DARE (50 cases): worst residual {worst_res:.3e}, asymmetry {worst_asym:.3e}, min eig(P)/‖P‖ {worst_psd:.3e}, rho(A-BK) {worst_rho:.6}"
    );
}

#[test]
fn empty_and_mis_shaped_inputs_are_refused_not_panicking() {
    use mpolc_core::control::gains::{GainError, molc_gains};
    let e = DMatrix::<f64>::zeros(0, 0);
    let one = DMatrix::<f64>::identity(1, 1);
    assert!(matches!(dare(&e, &DMatrix::zeros(0, 1), &e, &one), Err(DareError::Empty { matrix: "A", .. })));
    assert!(matches!(dare(&one, &DMatrix::zeros(1, 0), &one, &e), Err(DareError::Empty { matrix: "B", .. })));
    let a = DMatrix::<f64>::identity(2, 2) * 0.5;
    let bad_b = DMatrix::<f64>::zeros(3, 1);
    assert!(matches!(molc_gains(&a, &bad_b, &a, &one), Err(GainError::Molc(DareError::Shape { matrix: "B", .. }))));
    let bad_q = DMatrix::<f64>::identity(3, 3);
    let b = DMatrix::<f64>::from_element(2, 1, 1.0);
    assert!(matches!(molc_gains(&a, &b, &bad_q, &one), Err(GainError::Molc(DareError::Shape { matrix: "Q", .. }))));
}

#[test]
fn molc_gains_name_the_mode_that_cannot_be_stabilized() {
    // (A, B) with an unreachable unstable mode 1.2: the (z, u) problem behind MOLC inherits it.
    use mpolc_core::control::gains::{GainError, molc_gains};
    let a = DMatrix::from_row_slice(2, 2, &[1.2, 0.0, 0.0, 0.5]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    match molc_gains(&a, &b, &q, &r) {
        Err(e @ GainError::Molc(DareError::NotStabilizable { .. })) => {
            let chain = format!("{e}: {}", std::error::Error::source(&e).unwrap());
            assert!(chain.contains("1.200000"), "{chain}");
        }
        other => panic!("{other:?}"),
    }
}

// --- Termination (issue 9, part 2): every loop of `dare` ends, with an answer or a typed
// error, on degenerate inputs. Each call runs under a watchdog (`common::within`), so a
// loop that spins fails the test instead of hanging the suite.

/// Seconds one degenerate solve may take (each takes milliseconds).
const WATCHDOG: u64 = 20;

fn dare_bounded(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    label: &str,
) -> Result<DareSolution, DareError> {
    let (a2, b2, q2, r2) = (a.clone(), b.clone(), q.clone(), r.clone());
    let start = std::time::Instant::now();
    let out = within(WATCHDOG, move || dare(&a2, &b2, &q2, &r2))
        .unwrap_or_else(|| panic!("{label}: dare did not return within {WATCHDOG} s"));
    match &out {
        Ok(sol) => {
            // P = 0 (Q = 0, A stable) solves it exactly; the relative residual is then 0/0.
            let res = if sol.p.amax() == 0.0 { 0.0 } else { independent_residual(a, b, q, r, &sol.p) };
            eprintln!(
                "{label}: solved in {:.3} s, {} doubling steps, residual {res:.3e}, rho {:.9}",
                start.elapsed().as_secs_f64(),
                sol.iterations,
                sol.closed_loop_spectral_radius
            );
            assert!(res <= 1e-9, "{label}: residual {res:.3e}");
            assert!(sol.closed_loop_spectral_radius < 1.0, "{label}: rho");
        }
        Err(e) => eprintln!(
            "{label}: refused in {:.3} s: {e}: {}",
            start.elapsed().as_secs_f64(),
            std::error::Error::source(e).map_or(String::new(), ToString::to_string)
        ),
    }
    out
}

/// Upper shift (nilpotent Jordan block at 0) of order n.
fn shift(n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 })
}

/// DAREX example 10 (Benner, Laub & Mehrmann 1995), the input that used to spin forever:
/// A = I₂ ⊗ (3×3 upper shift) nilpotent, B = I₂ ⊗ e₃, Q singular with zero rows and
/// columns, R = diag(3, 1). Its solution is exact after two doubling steps (A_k = 0).
#[test]
fn dare_returns_on_darex_10_nilpotent_zero_blocks() {
    let a = DMatrix::identity(2, 2).kronecker(&shift(3));
    let e3 = DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]);
    let b = DMatrix::identity(2, 2).kronecker(&e3);
    #[rustfmt::skip]
    let q = DMatrix::from_row_slice(6, 6, &[
        1.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        1.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 1.0, -1.0, 0.0,
        0.0, 0.0, 0.0, -1.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ]);
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![3.0, 1.0]));
    dare_bounded(&a, &b, &q, &r, "DAREX 10").expect("DAREX 10 is solvable");
}

/// Nilpotent Jordan blocks of order 2, 30 and 120 (the faer eigenvalue path), a zero Q
/// block: solvable; with Q = 0 entirely (every mode stable, so P = 0 is the solution).
#[test]
fn dare_returns_on_nilpotent_jordan_blocks() {
    for n in [2, 30, 120] {
        let a = shift(n);
        let mut b = DMatrix::zeros(n, 1);
        b[(n - 1, 0)] = 1.0;
        let mut q = DMatrix::identity(n, n);
        q.view_mut((0, 0), (n / 2, n / 2)).fill(0.0);
        dare_bounded(&a, &b, &q, &DMatrix::identity(1, 1), &format!("shift n={n}, zero Q block")).expect("solvable");
        let zero_q =
            dare_bounded(&a, &b, &DMatrix::zeros(n, n), &DMatrix::identity(1, 1), &format!("shift n={n}, Q = 0"))
                .expect("P = 0 solves it");
        assert_eq!(zero_q.p.amax(), 0.0, "Q = 0 with a stable A gives P = 0");
    }
}

/// Eigenvalues on the unit circle: a rotation (|λ| = 1, complex pair) and a Jordan block at
/// λ = 1 (the double integrator), each reachable and visible: solvable. Then the same
/// modes invisible to Q or out of B's reach: refused, naming the mode.
#[test]
fn dare_returns_on_unit_circle_and_jordan_at_one() {
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let rotation = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
    let jordan = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let one = DMatrix::identity(1, 1);
    for (name, a) in [("rotation", &rotation), ("Jordan at 1", &jordan)] {
        dare_bounded(a, &b, &DMatrix::identity(2, 2), &one, name).expect("solvable");
        let err = dare_bounded(a, &b, &DMatrix::zeros(2, 2), &one, &format!("{name}, Q = 0")).unwrap_err();
        assert!(matches!(err, DareError::NotDetectable { .. }), "{name}, Q = 0: {err:?}");
        let err = dare_bounded(a, &DMatrix::zeros(2, 1), &DMatrix::identity(2, 2), &one, &format!("{name}, B = 0"))
            .unwrap_err();
        assert!(matches!(err, DareError::NotStabilizable { .. }), "{name}, B = 0: {err:?}");
    }
    // A 3×3 Jordan block at λ = −1 driven at its last state, Q seeing only its first.
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 1.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]);
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.0, 0.0]));
    dare_bounded(&a, &b, &q, &one, "Jordan at -1, Q on the first state").expect("solvable");
}

/// The progress tests on overflow: an eigenvalue of 1e100, so that the doubling's products
/// overflow (P ~ 1e200 before the first squaring). The iterate stops being finite, and
/// `dare` returns a `ConvergenceError` (or `NotStabilizing`) instead of accepting or
/// spinning.
#[test]
fn dare_doubling_stops_on_overflow_with_convergence_error() {
    let a = DMatrix::from_row_slice(2, 2, &[1e100, 1.0, 0.0, 0.5]);
    let b = DMatrix::from_column_slice(2, 1, &[1.0, 1.0]);
    let err = dare_bounded(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1), "overflow").unwrap_err();
    match err {
        DareError::Convergence(c) => assert!(c.iterations <= 100, "{c}"),
        DareError::NotStabilizing { .. } => {}
        other => panic!("expected a convergence refusal, got {other:?}"),
    }
}

/// The Newton refinement's Stein solve on a nilpotent closed loop (exact after a finite
/// number of doubling steps: F^{2^k} = 0) and on a closed loop within 1e-8 of the unit
/// circle (DAREX 14: A has the eigenvalue 1 − 1e-8, B = 1e-8 e₁), where both the doubling
/// and the Stein doubling need ~30 steps.
#[test]
fn dare_refinement_returns_on_nilpotent_and_near_unit_closed_loops() {
    let a = shift(4);
    let b = DMatrix::from_column_slice(4, 1, &[0.0, 0.0, 0.0, 1.0]);
    dare_bounded(&a, &b, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1), "nilpotent closed loop")
        .expect("solvable");
    let mut a = DMatrix::zeros(4, 4);
    a[(0, 0)] = 1.0 - 1e-8;
    for i in 1..4 {
        a[(i, i - 1)] = 1.0;
    }
    let b = DMatrix::from_column_slice(4, 1, &[1e-8, 0.0, 0.0, 0.0]);
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 0.0, 0.0, 1.0]));
    let sol = dare_bounded(&a, &b, &q, &DMatrix::from_element(1, 1, 0.25), "DAREX 14").expect("solvable");
    assert!(sol.iterations <= 60, "{} doubling steps", sol.iterations);
}

/// The eigenvalue and singular-value loops of `linalg` on inputs that make uncapped QR
/// iterations spin (nalgebra issues 611, 1025 and 1528: a zero matrix, a companion matrix,
/// a symmetric tridiagonal with zero diagonal, a matrix with zero rows), on Jordan blocks
/// (orders 5 and 40, at 0 and at 1: eigenvalues only known to ε^{1/n}) and on the unit
/// circle. Each answers within the watchdog with eigenvalues that pass their own checks.
#[test]
fn linalg_iterations_return_on_hard_inputs() {
    use mpolc_core::{
        numerics::eigen::{try_eigenvalues, unreachable_modes},
        numerics::linalg::try_symmetric_eigenvalues,
    };
    let mut companion = DMatrix::zeros(11, 11);
    for i in 1..11 {
        companion[(i, i - 1)] = 1.0;
    }
    companion[(0, 10)] = 1.7748092111017977;
    let legendre = DMatrix::from_row_slice(
        4,
        4,
        &[0.0, 0.58, 0.0, 0.0, 0.58, 0.0, 0.52, 0.0, 0.0, 0.52, 0.0, 0.51, 0.0, 0.0, 0.51, 0.0],
    );
    let mut rotations = DMatrix::zeros(6, 6);
    for (k, theta) in [0.1f64, 1.0, 3.0].iter().enumerate() {
        let (c, s) = (theta.cos(), theta.sin());
        rotations.view_mut((2 * k, 2 * k), (2, 2)).copy_from(&DMatrix::from_row_slice(2, 2, &[c, -s, s, c]));
    }
    let mut general = vec![
        ("zero 3×3", DMatrix::zeros(3, 3), 0.0),
        ("companion 11 (nalgebra #611)", companion, 1.7748092111017977f64.powf(1.0 / 11.0)),
        ("tridiagonal (nalgebra #1528)", legendre.clone(), f64::NAN),
        ("rotations (|λ| = 1)", rotations, 1.0),
    ];
    for n in [5, 40] {
        // Lower (transposed) blocks: Hessenberg with a full subdiagonal, so QR has to work.
        general.push(("Jordan block at 0", shift(n).transpose(), 0.0));
        general.push(("Jordan block at 1", shift(n).transpose() + DMatrix::identity(n, n), 1.0));
    }
    for (label, a, modulus) in general {
        let n = a.nrows();
        let a2 = a.clone();
        let lambda = within(WATCHDOG, move || try_eigenvalues(&a2))
            .unwrap_or_else(|| panic!("{label}: eigenvalues did not return"))
            .unwrap_or_else(|e| panic!("{label}: {e}"));
        assert_eq!(lambda.len(), n, "{label}");
        // Eigenvalues of a Jordan block of order n move by ~ε^{1/n} under rounding.
        let slack = 10.0 * f64::EPSILON.powf(1.0 / n as f64);
        if modulus.is_finite() {
            let centre = if label.contains("at 1") { 1.0 } else { 0.0 };
            for l in &lambda {
                let off = if label.contains("Jordan") { (l - centre).norm() } else { (l.norm() - modulus).abs() };
                assert!(off <= slack.max(1e-12), "{label} n={n}: eigenvalue {l} (off by {off:.3e})");
            }
        }
        eprintln!("{label} n={n}: {} eigenvalues", lambda.len());
    }
    // Symmetric eigenvalues: the tridiagonal above, and the DAREX 10 weight with zero rows.
    for (label, m) in [
        ("tridiagonal", legendre),
        ("zero rows", DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0, 0.0, 0.0, 2.0, 0.0]))),
    ] {
        let m2 = m.clone();
        let eig = within(WATCHDOG, move || try_symmetric_eigenvalues(&m2))
            .unwrap_or_else(|| panic!("{label}: no answer"))
            .expect(label);
        assert!((eig.sum() - m.trace()).abs() <= 1e-12, "{label}: eigenvalues {eig:?}");
    }
    // The rank test (SVD of [A − λI, B]) on a Jordan block at 1 driven only at its top.
    let a = shift(6) + DMatrix::identity(6, 6);
    let mut b = DMatrix::zeros(6, 1);
    b[(0, 0)] = 1.0;
    let modes =
        within(WATCHDOG, move || unreachable_modes(&a, &b, 0.5, 1e-10)).expect("rank test returns").expect("converges");
    assert!(!modes.is_empty() && modes.iter().all(|l| (l - 1.0).norm() < 1e-2), "unreachable {modes:?}");
}
