//! The predictor's running sum must stay the direct sum it stands for on structures whose
//! modes do not decay: an undamped structure (C = 0, |λ(A)| = 1) and one with a rigid-body
//! mode (K singular, a Jordan block of A at 1). Over 10⁶ steps of seeded white-noise ground
//! motion, the forces of the controller and of a reference that evaluates the sums of
//! Eq. (44)–(45) / the ZOH formula term by term stay within 1e-12 (relative to the largest
//! force), for L = 1, 30, 100, both predictors and both laws. Without the refresh in
//! `Controller::step` the rigid-body case drifts to ~1e-6 within 3·10⁵ steps.

use mpolc_core::config::energy_weight;
use mpolc_core::controller::{Algorithm, Compensation, Controller, Gains, Law};
use mpolc_core::discretize::discretize;
use mpolc_core::gains::{molc_gains, olc_gains};
use mpolc_core::linalg::spectral_radius;
use mpolc_core::model::Model;
use mpolc_core::predictor::{Feedback, Predictor, predictive};
use nalgebra::{DMatrix, SMatrix, SVector};

type V6 = SVector<f64, 6>;
type M6 = SMatrix<f64, 6, 6>;
type Col = SMatrix<f64, 6, 1>;
type Row = SMatrix<f64, 1, 6>;

const STEPS: usize = 1_000_000;

/// Standard normal samples from a fixed-seed xorshift64* and Box–Muller: the same ground
/// motion on every machine.
fn white_noise(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    let mut uniform = || {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        ((s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n).map(|_| (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos()).collect()
}

/// Table 1 without damping.
fn undamped() -> (Model, DMatrix<f64>) {
    let t = Model::chung_tendon_3();
    let m = Model::new(
        t.mass().clone(),
        DMatrix::zeros(3, 3),
        t.stiffness().clone(),
        t.control_location().clone(),
        t.load_location().clone(),
    )
    .unwrap();
    let q = energy_weight(&m);
    (m, q)
}

/// Three floors joined by springs with no spring to the ground (a rigid-body mode), light
/// stiffness-proportional damping. Q = diag(K, M) cannot see the rigid-body displacement,
/// so the weight adds k on every displacement.
fn free_floating() -> (Model, DMatrix<f64>) {
    let k = 1.6416e6;
    #[rustfmt::skip]
    let stiffness = DMatrix::from_row_slice(3, 3, &[k, -k, 0.0, -k, 2.0 * k, -k, 0.0, -k, k]);
    let t = Model::chung_tendon_3();
    let m = Model::new(
        t.mass().clone(),
        &stiffness * 2e-4,
        stiffness,
        t.control_location().clone(),
        t.load_location().clone(),
    )
    .unwrap();
    let mut q = energy_weight(&m);
    for i in 0..3 {
        q[(i, i)] += k;
    }
    (m, q)
}

fn fixed<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    SMatrix::from_iterator(m.iter().copied())
}

/// Largest |u − u_direct| / max |u_direct| over the run, or the law's spectral radius if
/// its loop is unstable.
fn drift(
    model: &Model,
    q: &DMatrix<f64>,
    ground: &[f64],
    algorithm: Algorithm,
    predictor: Predictor,
    delay: usize,
) -> Result<f64, f64> {
    let ss = model.state_space();
    let plant = discretize(&ss, 0.01).unwrap();
    let r = DMatrix::from_element(1, 1, 1488400.0);
    let olc = olc_gains(&plant.a, &plant.b, q, &r).unwrap();
    let molc = molc_gains(&plant.a, &plant.b, q, &r).unwrap();
    let (gains, feedback) = match algorithm {
        Algorithm::Olc => (Gains::Olc(&olc), Feedback::Olc { kss: &olc.kss }),
        Algorithm::Molc => (Gains::Molc(&molc), Feedback::Molc { g1: &molc.g1, g2: &molc.g2 }),
    };
    let law = Law { algorithm, delay_steps: delay, compensation: Compensation::Predictive, predictor };
    let mut controller = Controller::new(&ss, &plant, gains, law).unwrap();
    // Forces can be compared over a whole run only where the law's own loop is stable.
    let rho = spectral_radius(&controller.closed_loop(&plant).0);
    if rho >= 1.0 {
        return Err(rho);
    }
    // The reference: the same prediction, with the sum over the pending forces evaluated
    // term by term, weights W_i = P_r A^{L−1−i} X of the force u_{m+i}.
    let p = predictive(&ss, &plant, feedback, predictor, delay).unwrap();
    let run = p.running.as_ref().unwrap();
    let mut weight = run.input.clone();
    let mut weights = vec![Col::zeros(); delay];
    for i in (0..delay).rev() {
        weights[i] = fixed(&(&run.readout * &weight));
        weight = &run.a * weight;
    }
    let (pz, pd): (M6, Col) = (fixed(&p.pz), fixed(&DMatrix::from_column_slice(6, 1, p.pd.as_slice())));
    let w_oldest: Col = p.w_oldest.as_ref().map_or(Col::zeros(), fixed);
    let w_newest: Col = p.w_newest.as_ref().map_or(Col::zeros(), fixed);
    let ph: M6 = p.ph.as_ref().map_or(M6::zeros(), fixed);
    let (g1, g2, kss): (Row, Row, Row) = (fixed(&molc.g1), fixed(&molc.g2), fixed(&olc.kss));
    let (a, b, e): (M6, Col, Col) = (fixed(&plant.a), fixed(&plant.b), fixed(&plant.e));

    let mut computed = vec![0.0; delay]; // u_0 … u_{L−1} are zero
    computed.reserve(ground.len());
    let (mut z_ref, mut z, mut zhat_prev) = (V6::zeros(), V6::zeros(), V6::zeros());
    let (mut max_u, mut max_diff): (f64, f64) = (0.0, 0.0);
    for (m, &d) in ground.iter().enumerate() {
        let window = &computed[m..m + delay];
        let mut zhat = pz * z_ref + pd * d + w_oldest * window[0] + w_newest * window[delay - 1] + ph * zhat_prev;
        for (w, u) in weights.iter().zip(window) {
            zhat += w * *u;
        }
        let u_new = match algorithm {
            Algorithm::Olc => -(kss * zhat)[0],
            Algorithm::Molc => window[delay - 1] - (g1 * zhat_prev)[0] - (g2 * zhat)[0],
        };
        zhat_prev = zhat;
        computed.push(u_new);
        let applied_ref = computed[m];
        let applied = controller.step(z.as_slice(), d)[0];
        max_u = max_u.max(applied_ref.abs());
        max_diff = max_diff.max((applied - applied_ref).abs());
        // Each closes its own loop: a MOLC controller alone integrates and is not stable.
        z_ref = a * z_ref + b * applied_ref + e * d;
        z = a * z + b * applied + e * d;
    }
    assert!(max_u > 0.0 && max_u.is_finite(), "the loop must move: {max_u}");
    Ok(max_diff / max_u)
}

#[test]
fn running_sum_does_not_drift_on_undamped_or_rigid_body_structures() {
    let ground = white_noise(7, STEPS);
    let mut cases = Vec::new();
    for (name, model) in [("C = 0", undamped()), ("rigid body", free_floating())] {
        for algorithm in [Algorithm::Olc, Algorithm::Molc] {
            for predictor in [Predictor::Zoh, Predictor::Trapezoid] {
                for delay in [1, 30, 100] {
                    cases.push((name, model.clone(), algorithm, predictor, delay));
                }
            }
        }
    }
    // Two cores: split the 24 runs between two threads.
    let results: Vec<(String, Result<f64, f64>)> = std::thread::scope(|s| {
        let (first, second) = cases.split_at(cases.len() / 2);
        let handles: Vec<_> = [first, second]
            .into_iter()
            .map(|part| {
                let ground = &ground;
                s.spawn(move || {
                    part.iter()
                        .map(|(name, (m, q), alg, pred, l)| {
                            (format!("{name} {alg:?} {pred:?} L={l}"), drift(m, q, ground, *alg, *pred, *l))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    for (case, result) in &results {
        match result {
            Ok(rel) => eprintln!("{case}: largest relative force difference {rel:.2e}"),
            Err(rho) => eprintln!("{case}: the law's own loop is unstable (ρ = {rho:.4}); nothing to compare"),
        }
    }
    // The trapezoid predictor cannot hold the rigid-body model at long delays: these four laws
    // are unstable by their own spectral radius (1.0006, 1.0100, 1.0610, 1.0299), so no force
    // history exists to compare. Every other case must be stable and drift-free.
    let unstable = [
        "rigid body Olc Trapezoid L=30",
        "rigid body Olc Trapezoid L=100",
        "rigid body Molc Trapezoid L=30",
        "rigid body Molc Trapezoid L=100",
    ];
    for (case, result) in &results {
        match result {
            Ok(rel) => {
                assert!(!unstable.contains(&case.as_str()), "{case}: expected an unstable law");
                assert!(*rel <= 1e-12, "{case}: the running sum drifted from the direct sums by {rel:.3e}");
            }
            Err(rho) => assert!(unstable.contains(&case.as_str()), "{case}: unexpectedly unstable, ρ = {rho}"),
        }
    }
}
