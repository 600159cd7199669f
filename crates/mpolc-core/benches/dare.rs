//! Criterion bench of `riccati::dare` on the random stabilizable systems of
//! `bench/data/dare_n{20,80,160}.json` (issue 5, target 5), the same matrices
//! `bench/peers.py` hands to `scipy.linalg.solve_discrete_are`.
//!
//! Besides the timing (`dare/<n>`), it prints the solver's relative residual
//! ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖_F / ‖P‖_F, its doubling steps and ρ(A − BK), and
//! writes P to `target/mpolc-bench/dare_rust_n<n>.json` (or `$MPOLC_BENCH_OUT`) so that
//! `bench/peers.py` measures both solutions' residuals with one formula.
//!
//! Run: `cargo bench -p mpolc-core --bench dare`. Regenerate the inputs with
//! `python3 bench/make_dare_inputs.py`.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use mpolc_core::linalg::{from_rows, to_rows};
use mpolc_core::riccati::dare;
use nalgebra::DMatrix;

const SIZES: [usize; 3] = [20, 80, 160];

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn out_dir() -> PathBuf {
    std::env::var_os("MPOLC_BENCH_OUT").map_or_else(|| workspace().join("target/mpolc-bench"), PathBuf::from)
}

struct Input {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
}

fn load(n: usize) -> Input {
    let path = workspace().join(format!("bench/data/dare_n{n}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (run `python3 bench/make_dare_inputs.py`)", path.display()));
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let matrix = |key: &str| {
        let rows: Vec<Vec<f64>> =
            serde_json::from_value(doc[key].clone()).unwrap_or_else(|e| panic!("{}: {key}: {e}", path.display()));
        from_rows(&rows).unwrap_or_else(|| panic!("{}: {key}: ragged rows", path.display()))
    };
    Input { a: matrix("A"), b: matrix("B"), q: matrix("Q"), r: matrix("R") }
}

fn bench_dare(c: &mut Criterion) {
    let out = out_dir();
    std::fs::create_dir_all(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    let mut group = c.benchmark_group("dare");
    group.sample_size(10);
    for n in SIZES {
        let input = load(n);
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
        let path = out.join(format!("dare_rust_n{n}.json"));
        std::fs::write(&path, summary.to_string()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| dare(black_box(&input.a), &input.b, &input.q, &input.r).expect("dare").p[(0, 0)])
        });
    }
    group.finish();
}

criterion_group!(benches, bench_dare);
criterion_main!(benches);
