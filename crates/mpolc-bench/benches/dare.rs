//! Criterion benches of the offline dense numerics (issues 5 and 10):
//!
//! * `dare/<n>`: `riccati::dare` on the random stabilizable systems of
//!   `bench/data/dare_n{20,80,160}.json` and, for n = 400 (m = 8, too large to commit),
//!   `target/mpolc-bench/dare_n400.json` — all written by `bench/make_dare_inputs.py`, the
//!   same matrices `bench/peers.py` hands to `scipy.linalg.solve_discrete_are`. Besides the
//!   timing, it prints the solver's relative residual
//!   ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖_F / ‖P‖_F, its doubling steps and ρ(A − BK), and
//!   writes P to `target/mpolc-bench/dare_rust_n<n>.json` (or `$MPOLC_BENCH_OUT`) so that
//!   `bench/peers.py` measures both solutions' residuals with one formula.
//! * `crossover/<op>_<library>/<n>`: the same operation by nalgebra and by faer on n×n
//!   seeded random matrices (product, LU solve with n right-hand sides, eigenvalues), the
//!   measurement behind the size thresholds in `linalg`; for eigenvalues also mpolc's own
//!   (`schur::eigenvalues`, which `linalg` uses below 300 states).
//! * `spectral_radius/<n>`: `linalg::spectral_radius` of random closed-loop-sized matrices
//!   (up to 700, the tall-building loops of a delay scan).
//! * `setup_shear100`: discretisation + OLC + MOLC gains of a 100-storey shear building
//!   (200 states, 2 actuators; see [`shear_building_100`]).
//!
//! Run: `cargo bench -p mpolc-bench --bench dare` (a filter such as `-- crossover` runs one
//! group). Regenerate the inputs with `python3 bench/make_dare_inputs.py`.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::linalg::solvers::Solve;
use mpolc_core::control::gains::{molc_gains, olc_gains};
use mpolc_core::numerics::eigen::spectral_radius;
use mpolc_core::numerics::faer_adapter::{view, view_mut};
use mpolc_core::numerics::linalg::{from_rows, to_rows};
use mpolc_core::numerics::riccati::dare;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use nalgebra::DMatrix;
use output::{out_dir, write_json};

#[path = "common/mode.rs"]
mod mode;
#[path = "common/output.rs"]
mod output;

use mode::sizes;

const SIZES: [usize; 4] = [20, 80, 160, 400];

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Input {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
}

/// The input of size n: committed under bench/data, or (n = 400) written to the output
/// directory by `bench/make_dare_inputs.py`; `None` (with a message) when it is missing.
fn load(n: usize) -> Option<Input> {
    let committed = workspace().join(format!("bench/data/dare_n{n}.json"));
    let path = if committed.exists() { committed } else { out_dir().join(format!("dare_n{n}.json")) };
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("dare n = {n}: {} missing (run `python3 bench/make_dare_inputs.py`); not timed", path.display());
        return None;
    };
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let matrix = |key: &str| {
        let rows: Vec<Vec<f64>> =
            serde_json::from_value(doc[key].clone()).unwrap_or_else(|e| panic!("{}: {key}: {e}", path.display()));
        from_rows(&rows).unwrap_or_else(|| panic!("{}: {key}: ragged rows", path.display()))
    };
    Some(Input { a: matrix("A"), b: matrix("B"), q: matrix("Q"), r: matrix("R") })
}

fn bench_dare(c: &mut Criterion) {
    let mut group = c.benchmark_group("dare");
    group.sample_size(10);
    for &n in sizes(&SIZES) {
        let Some(input) = load(n) else { continue };
        let sol = dare(&input.a, &input.b, &input.q, &input.r).unwrap_or_else(|e| panic!("dare n = {n}: {e}"));
        eprintln!(
            "dare n = {n} (m = {}): relative residual {:.3e}, {} doubling steps, rho(A - BK) = {:.6}",
            input.b.ncols(),
            sol.residual,
            sol.iterations,
            sol.closed_loop_spectral_radius
        );
        let summary = serde_json::json!({
            "n": n,
            "m": input.b.ncols(),
            "residual": sol.residual,
            "iterations": sol.iterations,
            "closed_loop_spectral_radius": sol.closed_loop_spectral_radius,
            "P": to_rows(&sol.p),
        });
        write_json(&format!("dare_rust_n{n}.json"), &summary);
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| dare(black_box(&input.a), &input.b, &input.q, &input.r).expect("dare").p[(0, 0)])
        });
    }
    group.finish();
}

/// A seeded n×n matrix with entries uniform in [−1, 1) (xorshift64*), plus n·I when
/// `shifted` (well conditioned for the solves).
fn random(n: usize, seed: u64, shifted: bool) -> DMatrix<f64> {
    let mut state = seed.max(1);
    DMatrix::from_fn(n, n, |i, j| {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        if shifted && i == j { u + n as f64 } else { u }
    })
}

const CROSSOVER_SIZES: [usize; 8] = [4, 8, 16, 24, 32, 48, 64, 128];

fn bench_crossover(c: &mut Criterion) {
    let mut group = c.benchmark_group("crossover");
    group.sample_size(20);
    group.warm_up_time(std::time::Duration::from_millis(300));
    group.measurement_time(std::time::Duration::from_secs(1));
    for &n in sizes(&CROSSOVER_SIZES) {
        let (x, y) = (random(n, 7 + n as u64, true), random(n, 11 + n as u64, false));
        group.bench_function(BenchmarkId::new("product_nalgebra", n), |b| b.iter(|| (black_box(&x) * &y)[(0, 0)]));
        group.bench_function(BenchmarkId::new("product_faer", n), |b| {
            b.iter(|| {
                let mut out = DMatrix::zeros(n, n);
                faer::linalg::matmul::matmul(
                    view_mut(&mut out),
                    faer::Accum::Replace,
                    view(black_box(&x)),
                    view(&y),
                    1.0,
                    faer::Par::Seq,
                );
                out[(0, 0)]
            })
        });
        group.bench_function(BenchmarkId::new("solve_nalgebra", n), |b| {
            b.iter(|| black_box(&x).clone().lu().solve(&y).expect("nonsingular")[(0, 0)])
        });
        group.bench_function(BenchmarkId::new("solve_faer", n), |b| {
            b.iter(|| {
                let mut out = y.clone();
                view(black_box(&x)).partial_piv_lu().solve_in_place(view_mut(&mut out));
                out[(0, 0)]
            })
        });
        group.bench_function(BenchmarkId::new("eigenvalues_nalgebra", n), |b| {
            b.iter(|| {
                nalgebra::Schur::try_new(black_box(&y).clone(), f64::EPSILON, 30 * n.max(10))
                    .expect("converges")
                    .complex_eigenvalues()[0]
            })
        });
        group.bench_function(BenchmarkId::new("eigenvalues_faer", n), |b| {
            b.iter(|| view(black_box(&y)).eigenvalues().expect("converges")[0])
        });
        group.bench_function(BenchmarkId::new("eigenvalues_mpolc", n), |b| {
            b.iter(|| mpolc_core::numerics::schur::eigenvalues(black_box(&y)).expect("converges")[0])
        });
    }
    group.finish();
}

fn bench_spectral_radius(c: &mut Criterion) {
    let mut group = c.benchmark_group("spectral_radius");
    group.sample_size(10);
    for &n in sizes(&[100, 300, 700]) {
        let a = random(n, 3 + n as u64, false) * (0.9 / (n as f64).sqrt());
        group.bench_function(BenchmarkId::from_parameter(n), |b| b.iter(|| spectral_radius(black_box(&a))));
    }
    group.finish();
}

/// The 100-storey shear building of issue 10: storey mass 1e5 kg, storey stiffness from
/// 2e8 N/m (storey 1) linearly down to 1e8 N/m (storey 100), stiffness-proportional damping
/// C = (2ζ/ω₁)K with ζ = 2 % in mode 1, two actuators across storeys 1 and 2 with gain
/// 1e6 N per unit input (+gain on the floor above, −gain on the floor below, none on the
/// ground), E₁ = −M·1. Weights: Q = diag(K, M) (twice the energy) and R = 1e6·I, the
/// actuator gain, as Table 1 weighs its tendon input with R = 4k_c (its gain in N/m).
fn shear_building_100() -> (Model, DMatrix<f64>, DMatrix<f64>) {
    let n = 100;
    let k: Vec<f64> = (0..n).map(|i| 2e8 - 1e8 * i as f64 / (n - 1) as f64).collect();
    let mass = DMatrix::from_diagonal_element(n, n, 1e5);
    let stiffness = DMatrix::from_fn(n, n, |i, j| match (i, j) {
        _ if i == j => k[i] + if i + 1 < n { k[i + 1] } else { 0.0 },
        _ if j == i + 1 => -k[j],
        _ if i == j + 1 => -k[i],
        _ => 0.0,
    });
    let omega1 =
        mpolc_core::numerics::linalg::try_symmetric_eigenvalues(&(&stiffness / 1e5)).expect("eigenvalues").min().sqrt();
    let damping = &stiffness * (2.0 * 0.02 / omega1);
    let gain = 1e6;
    let mut b1 = DMatrix::zeros(n, 2);
    b1[(0, 0)] = gain;
    b1[(1, 1)] = gain;
    b1[(0, 1)] = -gain;
    let e1 = DMatrix::from_element(n, 1, -1e5);
    let mut q = DMatrix::zeros(2 * n, 2 * n);
    q.view_mut((0, 0), (n, n)).copy_from(&stiffness);
    q.view_mut((n, n), (n, n)).copy_from(&mass);
    let model = Model::new(mass, damping, stiffness, b1, e1).expect("shear building");
    (model, q, DMatrix::identity(2, 2) * gain)
}

fn bench_setup(c: &mut Criterion) {
    let (model, q, r) = shear_building_100();
    let ss = model.state_space();
    let setup = || {
        let d = discretize(black_box(&ss), 0.01).expect("discretize");
        let olc = olc_gains(&d.a, &d.b, &q, &r).expect("OLC");
        let molc = molc_gains(&d.a, &d.b, &q, &r).expect("MOLC");
        (olc, molc)
    };
    let (olc, molc) = setup();
    eprintln!(
        "setup_shear100: OLC residual {:.3e} ({} doubling steps, rho {:.6}), MOLC (z, u) residual {:.3e} ({} steps, rho {:.6})",
        olc.dare.residual,
        olc.dare.iterations,
        olc.dare.closed_loop_spectral_radius,
        molc.dare.residual,
        molc.dare.iterations,
        molc.dare.closed_loop_spectral_radius
    );
    let mut group = c.benchmark_group("setup_shear100");
    group.sample_size(10);
    group.bench_function("discretize_olc_molc", |b| b.iter(|| setup().1.g2[(0, 0)]));
    group.finish();
}

criterion_group!(benches, bench_dare, bench_crossover, bench_spectral_radius, bench_setup);
criterion_main!(benches);
