//! `riccati::dare` on every real case of SciPy's own DARE test (the DAREX collection of
//! Benner, Laub & Mehrmann 1995 plus gh-2251): `scipy/linalg/tests/test_solvers.py`,
//! `TestSolveDiscreteAre.cases` and `max_tol`, stored with SciPy's solutions in
//! `tests/reference/darex_vectors.json` by `tests/reference/make_darex.py`.
//!
//! Each case inside `dare`'s documented domain (R symmetric positive definite, Q symmetric
//! positive semidefinite) must be solved to SciPy's own check: every entry of
//! AᵀXA − X + Q − AᵀXB (R + BᵀXB)⁻¹BᵀXA at most `max_tol` in absolute value, computed
//! term by term as SciPy's test does. A case outside the domain (judged here from R and Q
//! directly) must be refused with the typed error that names the weight. Every case runs
//! under a watchdog: before the iteration caps, example 10 (index 13) never returned.

use std::time::Instant;

use mpolc_core::numerics::riccati::{DareError, DareSolution, dare};
use nalgebra::DMatrix;
use serde_json::Value;

use crate::common::*;

const DAREX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/reference/darex_vectors.json");

/// Seconds one case may take (they take milliseconds; the old solver spun forever).
const WATCHDOG_SECONDS: u64 = 30;

/// SciPy's residual of `test_solve_discrete_are`, as a matrix.
fn scipy_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (xa, xb) = (x * a, x * b);
    let solved = (r + b.transpose() * &xb).lu().solve(&b.transpose()).expect("R + BᵀXB invertible");
    a.transpose() * &xa - x + q - a.transpose() * xb * (solved * xa)
}

fn min_symmetric_eigenvalue(m: &DMatrix<f64>) -> f64 {
    ((m + m.transpose()) * 0.5).symmetric_eigenvalues().min()
}

/// `dare` under the watchdog; `None` if it has not returned in time.
fn dare_within(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<Result<DareSolution, DareError>> {
    let (a, b, q, r) = (a.clone(), b.clone(), q.clone(), r.clone());
    within(WATCHDOG_SECONDS, move || dare(&a, &b, &q, &r))
}

#[test]
fn darex_real_cases_solved_to_scipy_tolerance_or_refused() {
    let text = std::fs::read_to_string(DAREX).unwrap_or_else(|e| panic!("{DAREX}: {e}"));
    let doc: Value = serde_json::from_str(&text).expect("darex_vectors.json parses");
    let cases = doc["cases"].as_array().expect("cases");
    // SciPy 1.17 ships 19 cases, 16 of them real.
    assert_eq!(cases.len(), 16, "number of real DAREX cases");
    let mut refused = Vec::new();
    let mut failures = Vec::new();
    for case in cases {
        let index = case["index"].as_u64().unwrap();
        let label = format!("case {index} ({})", case["label"].as_str().unwrap());
        let (a, b, q, r) = (mat(&case["a"]), mat(&case["b"]), mat(&case["q"]), mat(&case["r"]));
        let tol = case["max_tol"].as_f64().unwrap();
        let scipy_rel = case["scipy_relative_residual"].as_f64().unwrap();
        let q_min = min_symmetric_eigenvalue(&q);
        let r_min = min_symmetric_eigenvalue(&r);
        let start = Instant::now();
        let Some(outcome) = dare_within(&a, &b, &q, &r) else {
            failures.push(format!("{label}: no answer within {WATCHDOG_SECONDS} s"));
            continue;
        };
        let elapsed = start.elapsed().as_secs_f64();
        // `dare` checks Q before R (darex #4 fails both).
        if q_min < -1e-12 * q.amax() {
            match outcome {
                Err(DareError::StateWeightNotPsd { min_eigenvalue }) => {
                    assert!((min_eigenvalue - q_min).abs() <= 1e-12 * q.amax(), "{label}: reported λ_min(Q)");
                }
                other => {
                    failures.push(format!("{label}: Q has eigenvalue {q_min:e}, expected a refusal, got {other:?}"))
                }
            }
            eprintln!("{label:55} n={:3} refused: Q indefinite (λ_min(Q) = {q_min:.6e})", a.nrows());
            refused.push(index);
            continue;
        }
        if r_min <= 0.0 {
            match outcome {
                Err(DareError::ControlWeightNotPd { .. }) => {}
                other => {
                    failures.push(format!("{label}: R has eigenvalue {r_min:e}, expected a refusal, got {other:?}"))
                }
            }
            eprintln!("{label:55} n={:3} refused: R not positive definite (λ_min(R) = {r_min:e})", a.nrows());
            refused.push(index);
            continue;
        }
        let sol = match outcome {
            Ok(sol) => sol,
            Err(e) => {
                failures.push(format!("{label}: {e}"));
                continue;
            }
        };
        let max_abs = scipy_residual(&a, &b, &q, &r, &sol.p).amax();
        let own_rel = independent_residual(&a, &b, &q, &r, &sol.p);
        let x_err = rel(&sol.p, &mat(&case["x"]));
        eprintln!(
            "{label:55} n={:3} max|res| {max_abs:.3e} (tol {tol:.1e})  relative residual {own_rel:.3e} (SciPy {scipy_rel:.3e})  \
             X vs SciPy {x_err:.1e}  {elapsed:.3} s",
            a.nrows()
        );
        if !at_most(max_abs, tol) {
            failures.push(format!("{label}: max|res| {max_abs:.3e} > SciPy's tolerance {tol:.1e}"));
        }
        // Keep beating SciPy: no worse than its relative residual, up to roundoff (4ε).
        if !at_most(own_rel, scipy_rel.max(4.0 * f64::EPSILON)) {
            failures.push(format!("{label}: relative residual {own_rel:.3e} worse than SciPy's {scipy_rel:.3e}"));
        }
        if sol.closed_loop_spectral_radius.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less) {
            failures.push(format!("{label}: rho(A - BK) = {}", sol.closed_loop_spectral_radius));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Outside the domain: darex #3 (R = 0) and darex #4 (Q indefinite), and nothing else.
    assert_eq!(refused, [6, 7], "refused cases");
}
