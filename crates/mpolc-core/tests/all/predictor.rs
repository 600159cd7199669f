//! `controller::Controller` (delayed, predictive and ideal laws) against an independent,
//! deliberately literal implementation of the paper's formulas written here:
//! Eq. (32)/(33) for the uncompensated delayed laws, Eq. (41) + (44) (trapezoid POLC),
//! Eq. (43) + (45) (trapezoid MPOLC) and the exact ZOH predictor
//! ẑ_k = A^L z_{k−L} + Σ_{i=0}^{L−1} A^{L−1−i} B u_{k−L+i} + A^{L−1} E d_{k−L},
//! with every e^{A_c iΔt} (and A^i = e^{A_c iΔt}) from `discretize::expm(A_c·iΔt)` and the
//! sums taken explicitly over the stored force history.
//!
//! Conventions (Eq. 32 and the controller docs): the force computed at step m from z_m is
//! u_{m+L}, applied at step m + L; u_j = 0 and ẑ_j = 0 for j < L; z_{−1} = 0, u_{−1} = 0.
//! The plant is Eq. (5), z_{k+1} = A z_k + B u_k + E d_k, for the Table 1 model at
//! Δt = 0.01 s with Q = diag(K, M), R = 4k_c.

use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains, Law};
use mpolc_core::control::gains::{MolcGains, OlcGains, molc_gains, olc_gains};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::numerics::expm::expm;
use mpolc_core::structure::discretize::{Discrete, discretize};
use mpolc_core::structure::model::{Model, StateSpace};
use nalgebra::{DMatrix, DVector};

use crate::common::law;

const DT: f64 = 0.01;
const STEPS: usize = 2000;
const DELAYS: [usize; 5] = [1, 2, 5, 10, 30];

struct Setup {
    ss: StateSpace,
    d: Discrete,
    olc: OlcGains,
    molc: MolcGains,
    /// e^{A_c iΔt} for i = 0..=30, each from its own `expm` call.
    phi: Vec<DMatrix<f64>>,
}

fn setup() -> Setup {
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let d = discretize(&ss, DT).unwrap();
    let mut q = DMatrix::zeros(6, 6);
    q.view_mut((0, 0), (3, 3)).copy_from(model.stiffness());
    q.view_mut((3, 3), (3, 3)).copy_from(model.mass());
    let r = DMatrix::from_element(1, 1, 4.0 * 372100.0);
    let olc = olc_gains(&d.a, &d.b, &q, &r).unwrap();
    let molc = molc_gains(&d.a, &d.b, &q, &r).unwrap();
    let phi = (0..=30).map(|i| expm(&(&ss.a * (i as f64 * DT))).unwrap()).collect();
    Setup { ss, d, olc, molc, phi }
}

/// Deterministic pseudo-random ground acceleration (m/s²): xorshift64* white noise through
/// a first-order low-pass, a few m/s² peak.
fn ground_motion(steps: usize) -> Vec<f64> {
    let mut s: u64 = 0xD1B5_4A32_D192_ED03;
    let mut g = 0.0;
    (0..steps)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let w = (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            g = 0.8 * g + w;
            g
        })
        .collect()
}

/// One plant step of Eq. (5).
fn plant(d: &Discrete, z: &DVector<f64>, u: &DVector<f64>, ground: f64) -> DVector<f64> {
    &d.a * z + &d.b * u + d.e.column(0) * ground
}

/// Applied forces u_0..u_{N−1} and states z_0..z_{N−1} of a closed-loop run.
struct Run {
    u: Vec<DVector<f64>>,
    z: Vec<DVector<f64>>,
}

fn run_controller(s: &Setup, law: Law, ground: &[f64]) -> Run {
    let gains = match law.algorithm {
        Algorithm::Olc => Gains::Olc(&s.olc),
        Algorithm::Molc => Gains::Molc(&s.molc),
    };
    let mut c = Controller::new(&s.ss, &s.d, gains, law).expect("controller builds");
    let mut z = DVector::zeros(6);
    let mut run = Run { u: Vec::new(), z: Vec::new() };
    for &dg in ground {
        let u = DVector::from_column_slice(c.step(z.as_slice(), dg));
        let next = plant(&s.d, &z, &u, dg);
        run.z.push(std::mem::replace(&mut z, next));
        run.u.push(u);
    }
    run
}

/// The paper's formulas, written out step by step. `predictor = None` is the
/// uncompensated law of Eq. (32)/(33) (and the ideal law of Eq. 11/31 when L = 0).
fn run_direct(s: &Setup, algorithm: Algorithm, predictor: Option<Predictor>, delay: usize, ground: &[f64]) -> Run {
    let (bc, ec, a, b, e) = (&s.ss.b, &s.ss.e, &s.d.a, &s.d.b, &s.d.e);
    let phi = &s.phi;
    let n2 = a.nrows();
    let ident = DMatrix::<f64>::identity(n2, n2);
    let (kss, g1, g2) = (&s.olc.kss, &s.molc.g1, &s.molc.g2);
    let total = ground.len() + delay + 1;
    // u[j] = force applied at step j, ẑ[j] = predicted state for step j (zero until computed).
    let mut u = vec![DVector::<f64>::zeros(1); total];
    let mut zhat = vec![DVector::<f64>::zeros(n2); total];
    let mut z = DVector::<f64>::zeros(n2);
    let mut run = Run { u: Vec::new(), z: Vec::new() };
    for (m, &dm) in ground.iter().enumerate() {
        let k = m + delay;
        // u_{k−1} and ẑ_{k−1} (u_{−1} = 0; ẑ_{k−1} = 0 for k − 1 < L; without compensation
        // ẑ_{k−1} holds z_{m−1}, with z_{−1} = 0).
        let u_km1 = if k == 0 { DVector::zeros(1) } else { u[k - 1].clone() };
        let zhat_km1 = if k == 0 { DVector::zeros(n2) } else { zhat[k - 1].clone() };
        let zh: DVector<f64> = match predictor {
            None => z.clone(),
            Some(Predictor::Zoh) => {
                // A^L z_{k−L} + Σ_{i=0}^{L−1} A^{L−1−i} B u_{k−L+i} + A^{L−1} E d_{k−L}
                let mut x = &phi[delay] * &z + &phi[delay - 1] * e * dm;
                for i in 0..delay {
                    x += &phi[delay - 1 - i] * b * &u[m + i];
                }
                x
            }
            Some(Predictor::Trapezoid) => {
                // Braces of Eq. (44)/(45):
                // e^{A_c LΔt}(z_{k−L} + E_cΔt d_{k−L})
                //   + Δt[½ e^{A_c LΔt} B_c u_{k−L} + Σ_{i=1}^{L−1} e^{A_c(L−i)Δt} B_c u_{k−L+i}]
                let mut rhs = &phi[delay] * (&z + ec * (DT * dm));
                rhs += &phi[delay] * bc * &u[m] * (0.5 * DT);
                for i in 1..delay {
                    rhs += &phi[delay - i] * bc * &u[m + i] * DT;
                }
                let implicit = match algorithm {
                    // Eq. (44): [I + Δt/2 B_c K_ss] ẑ_k = {…}
                    Algorithm::Olc => &ident + bc * kss * (0.5 * DT),
                    // Eq. (45): … + Δt·½ B_c(u_{k−1} − G₁ẑ_{k−1}), and [I + Δt/2 B_c G₂] ẑ_k = {…}
                    Algorithm::Molc => {
                        rhs += bc * (&u_km1 - g1 * &zhat_km1) * (0.5 * DT);
                        &ident + bc * g2 * (0.5 * DT)
                    }
                };
                implicit.lu().solve(&rhs).expect("I + Δt/2 B_c G invertible")
            }
        };
        u[k] = match algorithm {
            // Eq. (32)/(42): u_k = −K_ss ẑ_k
            Algorithm::Olc => -(kss * &zh),
            // Eq. (33)/(43): u_k = u_{k−1} − G₁ẑ_{k−1} − G₂ẑ_k
            Algorithm::Molc => &u_km1 - g1 * &zhat_km1 - g2 * &zh,
        };
        zhat[k] = zh;
        let next = plant(&s.d, &z, &u[m], dm);
        run.z.push(std::mem::replace(&mut z, next));
        run.u.push(u[m].clone());
    }
    run
}

fn max_abs(v: &[DVector<f64>]) -> f64 {
    v.iter().map(|x| x.amax()).fold(0.0, f64::max)
}

/// max_k |x_k − y_k|_∞ / max_{j≤k} |y_j|_∞: the error at each step relative to the size
/// of the reference so far. This is stricter than dividing by the overall max|y|, and stays
/// meaningful for the uncompensated laws, whose closed loops diverge (ρ ≈ 1.03–1.10 per
/// step for OLC with L ≥ 2). A step where the reference is still all zero must match exactly.
fn max_running_rel_diff(x: &[DVector<f64>], y: &[DVector<f64>]) -> f64 {
    assert_eq!(x.len(), y.len());
    let mut scale = 0.0f64;
    let mut worst = 0.0f64;
    for (a, b) in x.iter().zip(y) {
        scale = scale.max(b.amax());
        let diff = (a - b).amax();
        worst = worst.max(if scale > 0.0 {
            diff / scale
        } else if diff == 0.0 {
            0.0
        } else {
            f64::INFINITY
        });
    }
    worst
}

/// Runs the controller and the direct version and returns the largest force difference
/// relative to the force magnitude so far (≤ 1e-9 required; this implies
/// max|Δu| ≤ 1e-9·max|u|). Also checks the state histories the same way, and u_j = 0 for j < L.
fn compare(s: &Setup, law: Law, direct_predictor: Option<Predictor>, ground: &[f64]) -> f64 {
    let ctrl = run_controller(s, law, ground);
    let direct = run_direct(s, law.algorithm, direct_predictor, law.delay.whole_steps(), ground);
    let scale_u = max_abs(&direct.u);
    assert!(scale_u.is_finite() && scale_u > 0.0, "{law:?}: max|u| = {scale_u}");
    let eu = max_running_rel_diff(&ctrl.u, &direct.u);
    let ez = max_running_rel_diff(&ctrl.z, &direct.z);
    let label = match direct_predictor {
        Some(p) => p.as_str(),
        None => "none",
    };
    eprintln!(
        "{:4} {:9} L={:2}: max|u| = {scale_u:.4e}  rel |du| = {eu:.3e}  rel |dz| = {ez:.3e}",
        law.algorithm.as_str(),
        label,
        law.delay.whole_steps()
    );
    for (j, u) in ctrl.u.iter().take(law.delay.whole_steps()).enumerate() {
        assert_eq!(u.amax(), 0.0, "{law:?}: force at step {j} < L is not zero");
    }
    assert!(eu <= 1e-9, "{law:?}: controller force differs from Eq. formulas by {eu:.3e} of max|u|");
    assert!(ez <= 1e-9, "{law:?}: state history differs by {ez:.3e} of max|z|");
    eu
}

/// (a) POLC / MPOLC with both predictors against Eq. (41)+(44), (43)+(45) and the ZOH formula.
#[test]
fn predictive_laws_match_paper_formulas() {
    let s = setup();
    let ground = ground_motion(STEPS);
    let mut worst = 0.0f64;
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        for predictor in [Predictor::Zoh, Predictor::Trapezoid] {
            for delay in DELAYS {
                let l = law(algorithm, delay, Compensation::Predictive, predictor);
                worst = worst.max(compare(&s, l, Some(predictor), &ground));
            }
        }
    }
    eprintln!("predictive laws: worst rel |du| = {worst:.3e}");
}

/// (b) the uncompensated delayed laws against Eq. (32) and (33) (the predictor field is
/// ignored without compensation, so both values are tried).
#[test]
fn delayed_laws_match_eq_32_33() {
    let s = setup();
    let ground = ground_motion(STEPS);
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        for delay in DELAYS {
            compare(&s, law(algorithm, delay, Compensation::None, Predictor::Trapezoid), None, &ground);
            let a = run_controller(&s, law(algorithm, delay, Compensation::None, Predictor::Trapezoid), &ground);
            let b = run_controller(&s, law(algorithm, delay, Compensation::None, Predictor::Zoh), &ground);
            assert_eq!(a.u, b.u, "{algorithm:?} L={delay}: predictor choice changed an uncompensated law");
        }
    }
}

/// (c) L = 0 with predictive compensation is the ideal law of Eq. (11) / (31), whatever the
/// predictor, and equals u_k = −K_ss z_k, u_k = u_{k−1} − G₂z_k − G₁z_{k−1} directly.
#[test]
fn zero_delay_predictive_is_ideal() {
    let s = setup();
    let ground = ground_motion(STEPS);
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        let ideal = run_controller(&s, law(algorithm, 0, Compensation::None, Predictor::Zoh), &ground);
        for predictor in [Predictor::Zoh, Predictor::Trapezoid] {
            let l = law(algorithm, 0, Compensation::Predictive, predictor);
            assert_eq!(l.effective_predictor(), None);
            let pred = run_controller(&s, l, &ground);
            assert_eq!(pred.u, ideal.u, "{algorithm:?} {predictor:?}: L = 0 predictive is not the ideal law");
            compare(&s, l, None, &ground);
        }
    }
}

/// With the ZOH predictor and no ground motion after step 0, every prediction made from
/// step 1 on is exact, so the forces are those of the ideal law on the true state:
/// OLC u_k = −K_ss z_k for k ≥ L, MOLC u_k − u_{k−1} = −G₂z_k − G₁z_{k−1} for k ≥ L + 1.
#[test]
fn zoh_prediction_is_exact_without_later_ground_motion() {
    let s = setup();
    let mut ground = vec![0.0; 600];
    ground[0] = 3.0;
    for delay in DELAYS {
        let olc = run_controller(&s, law(Algorithm::Olc, delay, Compensation::Predictive, Predictor::Zoh), &ground);
        let scale = max_abs(&olc.u);
        let err =
            (delay..ground.len()).map(|k| (&olc.u[k] + &s.olc.kss * &olc.z[k]).amax()).fold(0.0, f64::max) / scale;
        let molc = run_controller(&s, law(Algorithm::Molc, delay, Compensation::Predictive, Predictor::Zoh), &ground);
        let scale_m = max_abs(&molc.u);
        let err_m = (delay + 1..ground.len())
            .map(|k| (&molc.u[k] - &molc.u[k - 1] + &s.molc.g2 * &molc.z[k] + &s.molc.g1 * &molc.z[k - 1]).amax())
            .fold(0.0, f64::max)
            / scale_m;
        eprintln!("zoh exactness L={delay:2}: OLC {err:.3e}  MOLC {err_m:.3e}");
        assert!(scale > 0.0 && err <= 1e-9, "OLC L={delay}: u_k ≠ −K_ss z_k by {err:.3e}");
        assert!(scale_m > 0.0 && err_m <= 1e-9, "MOLC L={delay}: Eq. 31 on true states violated by {err_m:.3e}");
    }
}

/// `reset` returns the controller to its initial state: a second run repeats the first.
#[test]
fn reset_repeats_the_run() {
    let s = setup();
    let ground = ground_motion(300);
    let l = law(Algorithm::Molc, 5, Compensation::Predictive, Predictor::Trapezoid);
    let mut c = Controller::new(&s.ss, &s.d, Gains::Molc(&s.molc), l).unwrap();
    let mut runs = Vec::new();
    for _ in 0..2 {
        let mut z = DVector::zeros(6);
        let mut us = Vec::new();
        for &dg in &ground {
            let u = DVector::from_column_slice(c.step(z.as_slice(), dg));
            z = plant(&s.d, &z, &u, dg);
            us.push(u);
        }
        runs.push(us);
        c.reset();
    }
    assert_eq!(runs[0], runs[1]);
}
