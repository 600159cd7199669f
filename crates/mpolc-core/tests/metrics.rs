//! Metrics of Eq. (46)–(47) and the response quantities, checked on hand-made histories.

use mpolc_core::metrics::{actuator_force_factors, kd_percent, metrics};
use mpolc_core::model::Model;
use mpolc_core::simulate::{Outcome, Simulation};
use nalgebra::DMatrix;

fn two_storey() -> Model {
    let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
    let k = DMatrix::from_row_slice(2, 2, &[300.0, -100.0, -100.0, 100.0]);
    let c = DMatrix::from_row_slice(2, 2, &[3.0, -1.0, -1.0, 1.0]);
    // One actuator pulling floor 1 forward and floor 2 back, the largest entry on floor 2.
    let b1 = DMatrix::from_column_slice(2, 1, &[5.0, -8.0]);
    let e1 = -&m * DMatrix::from_element(2, 1, 1.0);
    Model::new(m, c, k, b1, e1).unwrap()
}

#[test]
fn responses_match_hand_computation() {
    let model = two_storey();
    let ss = model.state_space();
    // Two steps: z = [x1, x2, v1, v2], u, ground acceleration d.
    let z = vec![0.01, 0.03, 0.1, -0.2, -0.02, 0.01, 0.0, 0.4];
    let u = vec![0.5, -1.0];
    let ground = vec![1.0, -2.0];
    let sim = Simulation {
        dt: 0.01,
        states: 4,
        actuators: 1,
        z: z.clone(),
        u: u.clone(),
        ground: ground.clone(),
        outcome: Outcome::Stable,
    };
    let m = metrics(&model, &ss, &sim).unwrap();
    let rms = |a: f64, b: f64| ((a * a + b * b) / 2.0).sqrt();
    assert!((m.rms_displacement_m[1] - rms(0.03, 0.01)).abs() < 1e-15);
    assert_eq!(m.peak_displacement_m, vec![0.02, 0.03]);
    // Drift of storey 2 is x2 − x1: 0.02 then 0.03.
    assert!((m.peak_drift_m[1] - 0.03).abs() < 1e-15 && (m.rms_drift_m[1] - rms(0.02, 0.03)).abs() < 1e-15);
    // Absolute acceleration = M⁻¹(B1 u − C v − K x) when E1 = −M·1.
    let abs_acc = |k: usize| {
        let x = DMatrix::from_column_slice(2, 1, &z[4 * k..4 * k + 2]);
        let v = DMatrix::from_column_slice(2, 1, &z[4 * k + 2..4 * k + 4]);
        let f = model.control_location() * u[k] - model.damping() * v - model.stiffness() * x;
        model.mass().clone().try_inverse().unwrap() * f
    };
    let (a0, a1) = (abs_acc(0), abs_acc(1));
    for floor in 0..2 {
        let want = rms(a0[floor], a1[floor]);
        assert!((m.rms_absolute_acceleration_m_s2[floor] - want).abs() < 1e-12 * want, "floor {floor}");
    }
    // Actuator force = −8 u (largest |entry| of B1, with its sign); K_u = RMS / (tr M · g).
    assert_eq!(actuator_force_factors(&model), vec![-8.0]);
    assert_eq!(m.peak_control_force_n, vec![8.0]);
    let rms_force = rms(4.0, 8.0);
    assert!((m.rms_control_force_n[0] - rms_force).abs() < 1e-12);
    assert!((m.ku_percent[0] - rms_force / (3.0 * 9.80665) * 100.0).abs() < 1e-12);
    assert_eq!(kd_percent(2.0, 0.5), 75.0);
}

#[test]
fn unstable_or_empty_runs_have_no_metrics() {
    let model = two_storey();
    let ss = model.state_space();
    let sim = Simulation {
        dt: 0.01,
        states: 4,
        actuators: 1,
        z: vec![0.0; 4],
        u: vec![0.0],
        ground: vec![0.0],
        outcome: Outcome::Unstable { step: 1 },
    };
    assert!(metrics(&model, &ss, &sim).is_none());
    let empty = Simulation { z: vec![], u: vec![], ground: vec![], outcome: Outcome::Stable, ..sim };
    assert!(metrics(&model, &ss, &empty).is_none());
}
