//! OLC gain K_ss (Eq. 10–12) and MOLC gains K₁, K₂, G₁, G₂ (Eq. 18–31) for the Table 1
//! model: against the SciPy DARE vectors of `tests/reference/scipy_vectors.json` (cases
//! `chung_tendon_3_dt0.01` and `chung_tendon_3_molc_zu`, see
//! `tests/reference/make_vectors.py`), against the paper's own Riccati recursion of
//! Eq. (25)–(26), and for the identities stated in `gains::molc_gains`.

use mpolc_core::control::gains::{GainError, MolcGains, molc_gains, molc_gains_by_recursion, olc_gains};
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::structure::discretize::{Discrete, discretize};
use mpolc_core::structure::model::Model;
use nalgebra::DMatrix;
use serde_json::Value;

use crate::common::*;

fn dare_case(name: &str) -> Value {
    let text = std::fs::read_to_string(VECTORS).unwrap_or_else(|e| panic!("{VECTORS}: {e}"));
    let doc: Value = serde_json::from_str(&text).expect("scipy_vectors.json parses");
    doc["dare"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("dare case {name}"))
        .clone()
}

/// The Table 1 structure (SI).
fn table1() -> Model {
    Model::chung_tendon_3()
}

/// Table 1 discretised at `dt` with its weights Q = diag(K, M), R = 4k_c = 1 488 400.
fn table1_problem(dt: f64) -> (Discrete, DMatrix<f64>, DMatrix<f64>) {
    let model = table1();
    let d = discretize(&model.state_space(), dt).unwrap();
    let mut q = DMatrix::zeros(6, 6);
    q.view_mut((0, 0), (3, 3)).copy_from(model.stiffness());
    q.view_mut((3, 3), (3, 3)).copy_from(model.mass());
    (d, q, DMatrix::from_element(1, 1, 4.0 * 372100.0))
}

/// Eq. (12) for Table 1 at Δt = 0.01 against SciPy's k of dare case `chung_tendon_3_dt0.01`.
#[test]
fn olc_gain_matches_scipy() {
    let (d, q, r) = table1_problem(0.01);
    let case = dare_case("chung_tendon_3_dt0.01");
    // The SciPy case was built from the same model, so its inputs must agree with ours.
    for (what, ours, key) in [("A", &d.a, "a"), ("B", &d.b, "b"), ("Q", &q, "q"), ("R", &r, "r")] {
        let err = rel(ours, &mat(&case[key]));
        assert!(err <= 1e-13, "input {what} differs from the SciPy case by {err:.3e}");
    }
    let olc = olc_gains(&d.a, &d.b, &q, &r).expect("OLC gain exists");
    let (ek, ep) = (rel(&olc.kss, &mat(&case["k"])), rel(&olc.dare.p, &mat(&case["p"])));
    eprintln!("OLC Kss vs SciPy: {ek:.3e}  P: {ep:.3e}  Kss = {:?}", olc.kss.as_slice());
    assert!(ek <= 1e-9, "Kss relative error {ek:.3e}");
    assert!(ep <= 1e-9, "P relative error {ep:.3e}");
    assert_eq!(olc.kss, olc.dare.k);
}

/// (a) the (z, u) Riccati solution inside `molc_gains` against SciPy's `chung_tendon_3_molc_zu`
/// (A_ξ = [[A, B], [0, I]], B_ξ = [0; I], Q_ξ = diag(Q, 0)); (b) K_ξ[:, 2n..] = K₂B;
/// (d) G₁ = K₁ − K₂A and G₂ = K₂ exactly.
#[test]
fn molc_gains_match_scipy_and_identities() {
    let (d, q, r) = table1_problem(0.01);
    let molc = molc_gains(&d.a, &d.b, &q, &r).expect("MOLC gains exist");
    let case = dare_case("chung_tendon_3_molc_zu");
    let (ep, ek) = (rel(&molc.dare.p, &mat(&case["p"])), rel(&molc.dare.k, &mat(&case["k"])));
    eprintln!("MOLC (z,u) DARE vs SciPy: P {ep:.3e}  K {ek:.3e}");
    assert!(ep <= 1e-9, "P relative error {ep:.3e}");
    assert!(ek <= 1e-9, "K relative error {ek:.3e}");
    check_identities(&molc, &d.a, &d.b, "Table 1 dt=0.01");
}

fn check_identities(molc: &MolcGains, a: &DMatrix<f64>, b: &DMatrix<f64>, label: &str) {
    let (n2, nc) = b.shape();
    assert_eq!(molc.k1.shape(), (nc, n2));
    assert_eq!(molc.k2.shape(), (nc, n2));
    assert_eq!(molc.dare.k.columns(0, n2).into_owned(), molc.k1, "{label}: K₁ = K_ξ[:, ..2n]");
    let k_u = molc.dare.k.columns(n2, nc).into_owned();
    let err = rel(&(&molc.k2 * b), &k_u);
    eprintln!("{label}: K_xi[:, 2n..] vs K2·B: {err:.3e}");
    assert!(err <= 1e-9, "{label}: K_ξ[:, 2n..] = K₂B violated by {err:.3e}");
    assert_eq!(molc.g1, &molc.k1 - &molc.k2 * a, "{label}: G₁ = K₁ − K₂A");
    assert_eq!(molc.g2, molc.k2, "{label}: G₂ = K₂");
}

/// (c) the literal recursion of Eq. (25)–(26) on Ã, B̃, Q̃ of Eq. (20), (23) converges to
/// the same K₁, K₂ as the exact `molc_gains` (normwise relative ≤ 1e-8).
fn check_recursion(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, label: &str) {
    let molc = molc_gains(a, b, q, r).unwrap_or_else(|e| panic!("{label}: {e}"));
    check_identities(&molc, a, b, label);
    let (k1, k2) = molc_gains_by_recursion(a, b, q, r, 1e-13, 200_000).unwrap_or_else(|e| panic!("{label}: {e}"));
    let (e1, e2) = (rel(&k1, &molc.k1), rel(&k2, &molc.k2));
    eprintln!("{label}: recursion vs exact  K1 {e1:.3e}  K2 {e2:.3e}");
    assert!(e1 <= 1e-8, "{label}: K₁ from Eq. 25-26 differs by {e1:.3e}");
    assert!(e2 <= 1e-8, "{label}: K₂ from Eq. 25-26 differs by {e2:.3e}");
}

#[test]
fn molc_recursion_table1_dt_0_01() {
    let (d, q, r) = table1_problem(0.01);
    check_recursion(&d.a, &d.b, &q, &r, "Table 1 dt=0.01");
}

#[test]
fn molc_recursion_table1_dt_0_005() {
    let (d, q, r) = table1_problem(0.005);
    check_recursion(&d.a, &d.b, &q, &r, "Table 1 dt=0.005");
}

/// xorshift64* — tiny deterministic generator (no dependency).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.uniform())
    }
}

/// A seeded random 4-state, 1-input system with ρ(A) = 1.05 (open-loop unstable), full B,
/// Q = LLᵀ + 1e-2 I, R = 0.7.
#[test]
fn molc_recursion_random_4_state() {
    let mut rng = Rng(0x0123_4567_89AB_CDEF);
    let g = rng.matrix(4, 4);
    let a = &g * (1.05 / spectral_radius(&g));
    let b = rng.matrix(4, 1);
    let l = rng.matrix(4, 2);
    let q = &l * l.transpose() + DMatrix::identity(4, 4) * 1e-2;
    let r = DMatrix::from_element(1, 1, 0.7);
    check_recursion(&a, &b, &q, &r, "random 4-state");
}

// --- Termination (issue 9, part 2): the MOLC disturbance equation and the Eq. (25)–(26)
// recursion end on degenerate inputs, with an answer or a typed error, under a watchdog.

/// Seconds one degenerate computation may take.
const WATCHDOG: u64 = 30;

fn shift(n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 })
}

/// Degenerate plants for `molc_gains` (the (z, u) DARE and the disturbance equation
/// (I − A_clᵀ) S = A_clᵀPD): a nilpotent Jordan block, a Q with a zero block, an undamped
/// rotation (|λ| = 1), a Jordan block at λ = 1. Each returns within the watchdog with gains
/// that satisfy K_ξ[:, u] = K₂B, or with a typed refusal.
#[test]
fn molc_gains_return_on_degenerate_plants() {
    let (c, s) = (0.2f64.cos(), 0.2f64.sin());
    let mut zero_block_q = DMatrix::identity(4, 4);
    zero_block_q.view_mut((0, 0), (2, 2)).fill(0.0);
    let b2 = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let b4 = DMatrix::from_column_slice(4, 1, &[0.0, 0.0, 0.0, 1.0]);
    // (name, A, B, Q)
    type Case = (&'static str, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);
    let cases: Vec<Case> = vec![
        ("nilpotent 4", shift(4), b4.clone(), DMatrix::identity(4, 4)),
        ("nilpotent 4, zero Q block", shift(4), b4, zero_block_q),
        ("rotation", DMatrix::from_row_slice(2, 2, &[c, -s, s, c]), b2.clone(), DMatrix::identity(2, 2)),
        ("Jordan at 1", DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]), b2, DMatrix::identity(2, 2)),
    ];
    for (label, a, b, q) in cases {
        let (a2, b2, q2) = (a.clone(), b.clone(), q.clone());
        let out = within(WATCHDOG, move || molc_gains(&a2, &b2, &q2, &DMatrix::identity(1, 1)))
            .unwrap_or_else(|| panic!("{label}: molc_gains did not return within {WATCHDOG} s"));
        match out {
            Ok(molc) => {
                eprintln!("{label}: MOLC gains, (z, u) residual {:.3e}", molc.dare.residual);
                check_identities(&molc, &a, &b, label);
            }
            Err(e) => panic!("{label}: {e}: {:?}", std::error::Error::source(&e).map(ToString::to_string)),
        }
    }
}

/// The recursion's progress test: with `tol = 0` it can never succeed, and it must stop
/// with a `GainError::Recursion` long before a cap of 10⁷ iterations, once its relative
/// change has stopped reaching new minima (Table 1, and a nilpotent plant).
#[test]
fn molc_recursion_stops_when_it_stalls() {
    let (d, q, r) = table1_problem(0.01);
    let cases = vec![
        ("Table 1", d.a, d.b, q, r),
        (
            "nilpotent 3",
            shift(3),
            DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
            DMatrix::identity(3, 3),
            DMatrix::identity(1, 1),
        ),
    ];
    for (label, a, b, q, r) in cases {
        let start = std::time::Instant::now();
        let out = within(WATCHDOG, move || molc_gains_by_recursion(&a, &b, &q, &r, 0.0, 10_000_000))
            .unwrap_or_else(|| panic!("{label}: the recursion did not stop within {WATCHDOG} s"));
        match out {
            Err(GainError::Recursion(c)) => {
                eprintln!("{label}: recursion stopped in {:.2} s: {c}", start.elapsed().as_secs_f64());
                assert!(c.iterations < 10_000_000, "{label}: ran to the cap");
            }
            other => panic!("{label}: expected GainError::Recursion, got {other:?}"),
        }
    }
}
