//! Matrix exponential, ZOH discretisation (Eq. 4–6) and the Table 1 model (Eq. 1–3)
//! against the SciPy reference vectors of `tests/reference/scipy_vectors.json`
//! (written by `tests/reference/make_vectors.py`: `scipy.linalg.expm`,
//! `scipy.signal.cont2discrete(method="zoh")` with e = A·Ec·dt, all cross-checked there
//! against a 60-digit Taylor evaluation) and the paper's Section 6 modal values.

use mpolc_core::numerics::expm::expm;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::{Model, StateSpace};
use nalgebra::DMatrix;
use serde_json::Value;

use crate::common::*;

/// The cases of one kind (`expm`, `cont2discrete`, `dare`).
fn cases<'a>(doc: &'a Value, kind: &str) -> &'a [Value] {
    doc[kind].as_array().unwrap_or_else(|| panic!("{kind}: array")).as_slice()
}

fn name(case: &Value) -> &str {
    case["name"].as_str().expect("case name")
}

/// Table 1 of the paper in SI units (K in N/cm and C in N·s/cm times 100; k_c = 3721 N/cm).
fn table1() -> Model {
    let k = DMatrix::from_row_slice(
        3,
        3,
        &[27417.0, -16416.0, 3691.0, -16416.0, 30222.0, -16248.0, 3691.0, -16248.0, 13336.0],
    ) * 100.0;
    let c = DMatrix::from_row_slice(3, 3, &[3.828, -0.573, 0.617, -0.573, 4.569, -0.026, 0.617, -0.026, 4.375]) * 100.0;
    let m = DMatrix::identity(3, 3) * 981.0;
    let b1 = DMatrix::from_column_slice(3, 1, &[4.0 * 372100.0 * 36f64.to_radians().cos(), 0.0, 0.0]);
    let e1 = DMatrix::from_element(3, 1, -981.0);
    Model::new(m, c, k, b1, e1).expect("Table 1 model is valid")
}

/// Every `expm` case: normwise relative error ≤ 1e-12 against `scipy.linalg.expm`.
/// (Normwise because the `chung_tendon_3_ac_x1` and `illscaled_4x4` entries are only
/// accurate to ~1e-12 relative each, see the generator's self-check.)
#[test]
fn expm_matches_scipy() {
    let doc = vectors();
    let all = cases(&doc, "expm");
    assert_eq!(all.len(), 8, "number of expm cases");
    let mut worst = 0.0f64;
    for case in all {
        let got = expm(&mat(&case["a"])).expect("finite input");
        let err = rel(&got, &mat(&case["expm"]));
        eprintln!("expm {:28} rel_fro = {err:.3e}", name(case));
        assert!(err <= 1e-12, "expm {}: relative error {err:.3e} > 1e-12", name(case));
        worst = worst.max(err);
    }
    eprintln!("expm worst rel_fro = {worst:.3e}");
}

#[test]
fn expm_rejects_non_finite_input() {
    let m = DMatrix::from_row_slice(2, 2, &[0.0, f64::NAN, 0.0, 0.0]);
    assert!(expm(&m).is_err());
}

/// Every `cont2discrete` case: A, B and E = A·Ec·Δt normwise ≤ 1e-12 against SciPy's ZOH.
/// `double_integrator_dt0.05` has a singular A_c, so Eq. (6)'s A_c⁻¹(A − I)B_c is unusable.
#[test]
fn discretize_matches_scipy_cont2discrete() {
    let doc = vectors();
    let all = cases(&doc, "cont2discrete");
    assert_eq!(all.len(), 5, "number of cont2discrete cases");
    for case in all {
        let ss = StateSpace { a: mat(&case["ac"]), b: mat(&case["bc"]), e: mat(&case["ec"]) };
        let dt = case["dt"].as_f64().expect("dt");
        let d = discretize(&ss, dt).expect("valid dt");
        let (ea, eb, ee) = (rel(&d.a, &mat(&case["a"])), rel(&d.b, &mat(&case["b"])), rel(&d.e, &mat(&case["e"])));
        eprintln!("c2d  {:28} A {ea:.3e}  B {eb:.3e}  E {ee:.3e}", name(case));
        assert_eq!(d.dt, dt);
        for (what, err) in [("A", ea), ("B", eb), ("E", ee)] {
            assert!(err <= 1e-12, "cont2discrete {}: {what} relative error {err:.3e} > 1e-12", name(case));
        }
    }
}

/// The double integrator written out by hand (exact ZOH values), independent of SciPy.
#[test]
fn double_integrator_closed_form() {
    let ss = StateSpace {
        a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
        b: DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
        e: DMatrix::from_column_slice(2, 1, &[0.0, -1.0]),
    };
    let h = 0.05;
    let d = discretize(&ss, h).unwrap();
    let a = DMatrix::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]);
    let b = DMatrix::from_column_slice(2, 1, &[h * h / 2.0, h]);
    let e = &a * &ss.e * h;
    for (what, got, want) in [("A", &d.a, &a), ("B", &d.b, &b), ("E", &d.e, &e)] {
        let err = rel(got, want);
        assert!(err <= 1e-14, "double integrator {what}: {err:.3e}");
    }
}

#[test]
fn discretize_rejects_bad_time_steps() {
    let ss = table1().state_space();
    for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert!(discretize(&ss, dt).is_err(), "dt = {dt} accepted");
    }
}

/// Eq. (3) for Table 1 equals the A_c, B_c, E_c that make_vectors.py built with NumPy
/// (case `chung_tendon_3_dt0.01`), to 1e-13 relative.
#[test]
fn table1_state_space_matches_reference() {
    let doc = vectors();
    let case = cases(&doc, "cont2discrete").iter().find(|c| name(c) == "chung_tendon_3_dt0.01").expect("case present");
    let ss = table1().state_space();
    for (what, got, key) in [("Ac", &ss.a, "ac"), ("Bc", &ss.b, "bc"), ("Ec", &ss.e, "ec")] {
        let err = rel(got, &mat(&case[key]));
        eprintln!("table1 {what} rel_fro = {err:.3e}");
        assert!(err <= 1e-13, "Table 1 {what}: relative error {err:.3e} > 1e-13");
    }
}

/// Section 6 of the paper: 2.24, 6.80, 11.49 Hz and 1.61, 0.39, 0.36 % damping. The
/// four-digit values below are those figures computed from Table 1 (NumPy eigvals of A_c
/// gives 2.236701, 6.804442, 11.487407 Hz and 1.6134, 0.3895, 0.3570 %).
#[test]
fn table1_modes_match_paper() {
    let modes = table1().modes();
    assert_eq!(modes.len(), 3, "three modes");
    let freq = [2.2367, 6.8044, 11.4874];
    let damping_percent = [1.613, 0.390, 0.357];
    for (i, mode) in modes.iter().enumerate() {
        let zeta = mode.damping_ratio * 100.0;
        eprintln!("mode {i}: f = {:.7} Hz  zeta = {zeta:.6} %", mode.frequency_hz);
        assert!(
            (mode.frequency_hz - freq[i]).abs() <= 5e-5,
            "mode {i}: f = {} Hz, want {} ± 5e-5",
            mode.frequency_hz,
            freq[i]
        );
        assert!(
            (zeta - damping_percent[i]).abs() <= 5e-4,
            "mode {i}: ζ = {zeta} %, want {} ± 5e-4",
            damping_percent[i]
        );
    }
}

#[test]
fn absurd_time_step_overflows_cleanly() {
    // e^(Ac·dt) for dt = 1e300 overflows; discretize says so instead of returning inf/NaN.
    let ss = mpolc_core::structure::model::StateSpace {
        a: nalgebra::DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -100.0, 0.5]),
        b: nalgebra::DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
        e: nalgebra::DMatrix::from_column_slice(2, 1, &[0.0, -1.0]),
    };
    let err = mpolc_core::structure::discretize::discretize(&ss, 1e300).unwrap_err();
    assert!(matches!(err, mpolc_core::numerics::expm::DiscretizeError::Overflow { .. }), "{err}");
    assert_eq!(
        mpolc_core::numerics::eigen::spectral_radius(&nalgebra::DMatrix::from_element(2, 2, f64::NAN)),
        f64::INFINITY
    );
}
