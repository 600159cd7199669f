//! The DARE of Eq. (10) (`riccati::dare`) against `scipy.linalg.solve_discrete_are`
//! (vectors in `tests/reference/scipy_vectors.json`, see `tests/reference/make_vectors.py`),
//! against the published python-control example, on its error cases, on the augmented
//! MOLC system of Eq. (20) (which has no stabilizing solution), and on ~50 seeded random
//! stabilizable systems.

use mpolc_core::discretize::discretize;
use mpolc_core::linalg::spectral_radius;
use mpolc_core::model::Model;
use mpolc_core::riccati::{DareError, DareSolution, dare};
use nalgebra::{DMatrix, SymmetricEigen};

mod common;
use common::*;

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

fn expect_modes_near(modes: &[mpolc_core::riccati::Eigenvalue], value: f64) {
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
    use mpolc_core::gains::{GainError, molc_gains};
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
    use mpolc_core::gains::{GainError, molc_gains};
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
