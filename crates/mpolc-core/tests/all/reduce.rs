//! Reduction of finite-element models (issue 27 §2, §4): Guyan condensation and modal
//! truncation on the frames of `frames.rs`, checked against the full model's own modes and
//! against identities computed here (T built column by column with nalgebra's LU, which the
//! library does not use); their bad inputs; and the time of the sizes §4 names.

use std::time::Instant;

use mpolc_core::structure::fe::{FeError, FeModel, Reduction};
use mpolc_core::structure::matrix_check::MatrixError;
use mpolc_core::structure::modal::{participation, undamped_modes};
use nalgebra::DMatrix;

use crate::frames::{fe_frame, lumped_mass};

fn fe(storeys: usize, bays: usize) -> FeModel {
    let (k, m) = fe_frame(storeys, bays);
    let c = &k * 1e-3;
    FeModel::new(m, c, k).unwrap()
}

fn floors(storeys: usize) -> Vec<i64> {
    (0..storeys as i64).collect()
}

/// T = [I; −K_ss⁻¹K_sr] for kept DOFs 0…r−1, by nalgebra's LU (the library uses faer's
/// Cholesky).
fn guyan_t(k: &DMatrix<f64>, r: usize) -> DMatrix<f64> {
    let n = k.nrows();
    let k_ss = k.view((r, r), (n - r, n - r)).into_owned();
    let k_sr = k.view((r, 0), (n - r, r)).into_owned();
    let mut t = DMatrix::zeros(n, r);
    t.view_mut((0, 0), (r, r)).fill_with_identity();
    t.view_mut((r, 0), (n - r, r)).copy_from(&-k_ss.lu().solve(&k_sr).unwrap());
    t
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn guyan_matches_an_independent_t_and_is_exactly_symmetric() {
    let model = fe(6, 2);
    let reduced = model.reduce(&Reduction::Keep(floors(6))).unwrap();
    let t = guyan_t(model.stiffness(), 6);
    assert!(rel(&reduced.basis, &t) < 1e-12, "{}", rel(&reduced.basis, &t));
    for (name, full, red) in [
        ("M", model.mass(), &reduced.mass),
        ("K", model.stiffness(), &reduced.stiffness),
        ("C", model.damping(), &reduced.damping),
    ] {
        let expected = t.transpose() * full * &t;
        assert!(rel(red, &expected) < 1e-12, "{name}: {}", rel(red, &expected));
        assert_eq!(red, &red.transpose(), "{name} is exactly symmetric");
    }
}

#[test]
fn keep_order_is_the_reduced_order() {
    let model = fe(4, 2);
    let a = model.reduce(&Reduction::Keep(vec![0, 1, 2, 3])).unwrap();
    let b = model.reduce(&Reduction::Keep(vec![3, 1, 0, 2])).unwrap();
    let perm = [3, 1, 0, 2];
    let permuted = DMatrix::from_fn(4, 4, |i, j| a.stiffness[(perm[i], perm[j])]);
    assert!(rel(&b.stiffness, &permuted) < 1e-13);
}

#[test]
fn guyan_onto_floors_keeps_the_lowest_frequencies_of_the_full_frame() {
    // 10 storeys, 3 bays: 90 DOFs condensed onto 10.
    let model = fe(10, 3);
    let full = model.frequencies_hz().unwrap();
    let reduced = model.reduce(&Reduction::Keep(floors(10))).unwrap();
    let f = undamped_modes(&reduced.mass, &reduced.stiffness, None, false).unwrap().frequencies_hz();
    for i in 0..3 {
        let err = (f[i] - full[i]).abs() / full[i];
        // Condensation stiffens: the reduced frequencies are upper bounds (Rayleigh–Ritz).
        assert!(f[i] >= full[i] * (1.0 - 1e-12), "mode {}: {} < {}", i + 1, f[i], full[i]);
        assert!(err < 1e-3, "mode {}: reduced {} Hz, full {} Hz, {err:.2e}", i + 1, f[i], full[i]);
        println!(
            "10 storeys, 3 bays, 90 DOFs onto 10 floors: mode {} {:.5} Hz against {:.5} Hz ({err:.2e})",
            i + 1,
            f[i],
            full[i]
        );
    }
}

/// Largest |(a − b)_i / b_i| and ‖a − b‖/‖b‖.
fn differences(a: &DMatrix<f64>, b: &DMatrix<f64>) -> (f64, f64) {
    ((0..b.nrows()).map(|i| ((a[i] - b[i]) / b[i]).abs()).fold(0.0, f64::max), rel(a, b))
}

#[test]
fn consistent_earthquake_load_is_not_m_reduced_times_one() {
    // Rigid floors (frames.rs): the two differ only through the condensed DOFs' static
    // motion under a floor translation.
    let model = fe(10, 3);
    let n = model.dofs();
    let r = DMatrix::from_fn(n, 1, |i, _| if i < 10 { 1.0 } else { 0.0 });
    let reduced = model.reduce(&Reduction::Keep(floors(10))).unwrap();
    let e1 = reduced.project("ground-influence", &model.ground_load(&r).unwrap()).unwrap();
    let t = guyan_t(model.stiffness(), 10);
    assert!(rel(&e1, &(-(t.transpose() * model.mass() * &r))) < 1e-12);
    let naive = -(&reduced.mass * DMatrix::from_element(10, 1, 1.0));
    let (rigid_worst, rigid_norm) = differences(&naive, &e1);
    assert!(rigid_worst > 1e-5, "{rigid_worst:e}");
    // The 60-DOF frame of configs/frame.toml, floors not rigid, condensed onto one node a
    // floor: the other nodes' horizontal masses are condensed, and −M_r·1 is far off.
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/models");
    let read = |name: &str| mpolc_core::structure::matrix_file::read_matrix(&data.join(name)).unwrap();
    let model =
        FeModel::new(read("frame5x3_mass.npy"), read("frame5x3_damping.txt"), read("frame5x3_stiffness.mtx")).unwrap();
    let reduced = model.reduce(&Reduction::Keep(vec![0, 12, 24, 36, 48])).unwrap();
    let e1 = reduced.project("ground-influence", &model.ground_load(&read("frame5x3_ground.txt")).unwrap()).unwrap();
    let naive = -(&reduced.mass * DMatrix::from_element(5, 1, 1.0));
    let (worst, norm) = differences(&naive, &e1);
    println!(
        "−M_r·1 against TᵀE₁: rigid floors (10 storeys, 3 bays) worst floor {:.3} %, norm {:.3} %; \
         configs/frame.toml worst floor {:.1} %, norm {:.1} %",
        100.0 * rigid_worst,
        100.0 * rigid_norm,
        100.0 * worst,
        100.0 * norm
    );
    assert!(worst > 0.1, "TᵀE₁ and −M_r·1 differ by {worst:.3e} at most");
}

#[test]
fn guyan_is_exact_for_massless_rotations() {
    // Lumped mass: nothing at the rotations, so condensing them is exact.
    let (storeys, bays) = (5, 2);
    let (k, _) = fe_frame(storeys, bays);
    let m = lumped_mass(storeys, bays);
    let n = k.nrows();
    let model = FeModel::new(m.clone(), DMatrix::zeros(n, n), k.clone()).unwrap();
    let massive: Vec<i64> = (0..n as i64).filter(|&i| m[(i as usize, i as usize)] > 0.0).collect();
    let reduced = model.reduce(&Reduction::Keep(massive.clone())).unwrap();
    // M is singular: the full model's modes come from K = LLᵀ (massless DOFs have none).
    let full = undamped_modes(&m, &k, None, false).unwrap().frequencies_hz();
    let f = undamped_modes(&reduced.mass, &reduced.stiffness, None, false).unwrap().frequencies_hz();
    assert_eq!(full.len(), massive.len());
    for (a, b) in f.iter().zip(&full) {
        assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
    }
}

#[test]
fn modal_truncation_keeps_the_lowest_modes_exactly() {
    let model = fe(8, 2);
    let full = undamped_modes(model.mass(), model.stiffness(), None, true).unwrap();
    let reduced = model.reduce(&Reduction::Modes(4)).unwrap();
    assert!(rel(&reduced.mass, &DMatrix::identity(4, 4)) < 1e-12);
    for i in 0..4 {
        let w2 = full.omega_squared[i];
        assert!((reduced.stiffness[(i, i)] - w2).abs() < 1e-10 * w2, "mode {}", i + 1);
    }
    // Φ is M-orthonormal and K-orthogonal, computed here from the shapes.
    let phi = &full.shapes;
    let ptmp = phi.transpose() * model.mass() * phi;
    assert!(rel(&ptmp, &DMatrix::identity(phi.ncols(), phi.ncols())) < 1e-10);
    // The truncated model carries the first 4 modes' share of the earthquake.
    let n = model.dofs();
    let r = DMatrix::from_fn(n, 1, |i, _| if i < 8 { 1.0 } else { 0.0 });
    let e1 = model.ground_load(&r).unwrap();
    let p_full = participation(model.mass(), model.stiffness(), &e1).unwrap();
    let total_mass = (r.transpose() * model.mass() * &r)[0];
    let e1r = reduced.project("load-location", &e1).unwrap();
    let captured = e1r.norm_squared() / total_mass;
    let expected: f64 = p_full[..4].iter().sum();
    assert!((captured - expected).abs() < 1e-10, "{captured} vs {expected}");
    let sum: f64 = p_full.iter().sum();
    assert!((sum - 1.0).abs() < 1e-10, "participation sums to {sum}");
}

#[test]
fn a_mechanism_names_its_dofs() {
    // DOFs 1 and 2 are tied to each other but not to DOF 0 or the ground.
    let k = DMatrix::from_row_slice(
        4,
        4,
        &[
            2.0, 0.0, 0.0, -1.0, //
            0.0, 1.0, -1.0, 0.0, //
            0.0, -1.0, 1.0, 0.0, //
            -1.0, 0.0, 0.0, 1.0,
        ],
    );
    let model = FeModel::new(DMatrix::identity(4, 4), DMatrix::zeros(4, 4), k).unwrap();
    let err = model.reduce(&Reduction::Keep(vec![0, 3])).unwrap_err();
    assert_eq!(err, FeError::Mechanism { dof: 2, mechanism: vec![1, 2] });
    assert!(err.to_string().contains("moves DOFs 1, 2"), "{err}");
    assert_eq!(err.key(), "reduce.keep");
}

#[test]
fn bad_keep_and_modes_are_refused_with_their_index() {
    let model = fe(3, 1);
    let n = model.dofs();
    let cases = [
        (Reduction::Keep(vec![0, n as i64]), "reduce.keep[1]", "out of range"),
        (Reduction::Keep(vec![0, -1]), "reduce.keep[1]", "out of range"),
        (Reduction::Keep(vec![2, 1, 2]), "reduce.keep[2]", "already kept at reduce.keep[0]"),
        (Reduction::Keep(vec![]), "reduce.keep", "lists no DOF"),
        (Reduction::Modes(0), "reduce.modes", "not in 1…"),
        (Reduction::Modes(n as i64 + 1), "reduce.modes", "not in 1…"),
    ];
    for (how, key, text) in cases {
        let err = model.reduce(&how).unwrap_err();
        assert_eq!(err.key(), key, "{how:?}");
        assert!(err.to_string().starts_with(key) && err.to_string().contains(text), "{how:?}: {err}");
    }
}

#[test]
fn asymmetric_stiffness_is_refused() {
    let mut k = DMatrix::identity(3, 3);
    k[(0, 1)] = 0.5;
    let err = FeModel::new(DMatrix::identity(3, 3), DMatrix::zeros(3, 3), k).unwrap_err();
    assert!(matches!(err, FeError::Matrix(MatrixError::NotSymmetric { matrix: "stiffness", .. })), "{err}");
}

/// §4's sizes, timed here (the test fails if they take 10× longer than asked, so that a
/// loaded machine does not make it flaky; the measured times are printed).
#[test]
fn three_hundred_dofs_to_twenty_floors_in_well_under_a_second() {
    // 20 storeys, 6 bays: 20 + 2·20·7 = 300 DOFs.
    let model = fe(20, 6);
    assert_eq!(model.dofs(), 300);
    let start = Instant::now();
    let reduced = model.reduce(&Reduction::Keep(floors(20))).unwrap();
    let guyan = start.elapsed().as_secs_f64();
    assert_eq!(reduced.dofs(), 20);
    let start = Instant::now();
    let _ = model.reduce(&Reduction::Modes(20)).unwrap();
    let modal = start.elapsed().as_secs_f64();
    println!("300 DOFs → 20: Guyan {guyan:.3} s, 20 modes {modal:.3} s");
    assert!(guyan < 5.0 && modal < 5.0, "Guyan {guyan} s, modal {modal} s");
}

#[test]
fn ground_influence_of_ones_is_today_s_load_of_shear_buildings_and_table_1() {
    use mpolc_core::structure::building::{Actuator, Damping, ShearBuilding};
    use mpolc_core::structure::model::Model;
    let building = ShearBuilding {
        mass: vec![2.0e5, 1.5e5, 1.0e5],
        storey_stiffness: vec![3.0e8, 2.0e8, 1.0e8],
        damping: Damping::Rayleigh { ratio: 0.02, modes: [1, 2] },
        storeys: None,
        actuators: vec![Actuator { storey: 1, gain: 1.0e6 }],
    }
    .model()
    .unwrap();
    for model in [building, Model::chung_tendon_3()] {
        let n = model.dofs();
        let fe = FeModel::new(model.mass().clone(), model.damping().clone(), model.stiffness().clone()).unwrap();
        let e1 = fe.ground_load(&DMatrix::from_element(n, 1, 1.0)).unwrap();
        assert_eq!(&e1, model.load_location(), "E₁ = −M·1");
        // Keeping every DOF changes nothing.
        let all = fe.reduce(&Reduction::Keep((0..n as i64).collect())).unwrap();
        assert_eq!(&all.stiffness, model.stiffness());
        assert_eq!(&all.project("load-location", &e1).unwrap(), model.load_location());
    }
}
