//! Criterion bench of the loop as built against the paper's loop (issue 28 §3): one
//! iteration is one whole run over El Centro repeated to [`STEPS`] steps, no history, for the
//! same law on the Table 1 structure (6 states, 1 actuator, Δt = 0.01 s):
//!
//! - `loop_as_built_table1/<law>/ideal`: `simulate::run`, the full state and ideal actuators
//!   (its fixed-size loop);
//! - `…/built`: `hardware_run::run` with an accelerometer on each floor and one on the ground
//!   (seeded noise), the Kalman filter and a force limit of 5 kN (its fixed-size loop);
//! - `…/built_dynamic`: the same loop as built on dynamic matrices (`hardware_run::run_dynamic`,
//!   what any other size, or an actuator lag, runs).
//!
//! - `loop_as_built_table1/sensor_noise`: the sensors' seeded noise alone (`Noise::add_to`
//!   on the 4 readings, the ziggurat), the part of `built` that simulates the sensors rather
//!   than runs the controller.
//!
//! Criterion's throughput is in steps (elements): ns per step = 1 / (elements per ns). The
//! bench also writes each law's FLOPs per step in both loops (`BuiltCase::flops`) to
//! `$MPOLC_BENCH_OUT/built.json` (default target/mpolc-bench) for bench/report.py.
//! Laws: ideal OLC and MOLC (L = 0) and MPOLC (trapezoid) at L = 10 and 30.
//!
//! Run: `cargo bench -p mpolc-bench --bench built` (add `-- --measurement-time 2
//! --warm-up-time 1` for a quick run).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

#[path = "common/built_case.rs"]
mod built_case;
mod common;
#[path = "common/output.rs"]
mod output;

use built_case::{BuiltCase, RUNNERS, laws};
use output::write_json;

/// Steps of one run.
const STEPS: usize = 100_000;

fn bench_built(c: &mut Criterion) {
    let case = BuiltCase::new(STEPS);
    let mut group = c.benchmark_group("loop_as_built_table1");
    group.sample_size(10);
    group.throughput(Throughput::Elements(STEPS as u64));
    for (id, law) in laws() {
        group.bench_function(format!("{id}/ideal"), |b| b.iter(|| case.ideal(law, black_box(&case.ground))));
        let built = case.built_controller(law);
        for (name, runner) in RUNNERS {
            group.bench_function(format!("{id}/{name}"), |b| {
                b.iter(|| case.built(runner, &built, black_box(&case.ground)))
            });
        }
    }
    group.bench_function("sensor_noise", |b| b.iter(|| case.noise(STEPS)));
    group.finish();
    let rows: Vec<_> = laws()
        .into_iter()
        .map(|(id, law)| {
            let (ideal, built) = case.flops(law);
            serde_json::json!({ "law": id, "ideal_flops_per_step": ideal, "built_flops_per_step": built })
        })
        .collect();
    write_json("built.json", &serde_json::json!({ "rows": rows }));
}

criterion_group!(benches, bench_built);
criterion_main!(benches);
