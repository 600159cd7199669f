//! Criterion benches of the real-time step and of the offline setup (issue 5, targets 1, 2, 6).
//!
//! One measured iteration is one step of the closed loop exactly as `simulate::simulate`
//! runs it, without the history recording: `Controller::step(z_k, d_k)` and then the plant
//! update z_{k+1} = A z_k + B u_k + E d_k (nalgebra `gemv`/`axpy` into preallocated vectors).
//! The ground acceleration d_k walks through the El Centro record (RSN6 180, 5372 steps at
//! 0.01 s); at the end of the record, and whenever a check made every 64 steps finds the
//! state beyond 10³ (the delayed laws at L = 30 diverge), state and controller are reset,
//! so the arithmetic always runs on ordinary finite numbers.
//!
//! Groups (criterion ids, read back by `bench/peers.py`):
//! - `step_table1/<law>`: the Table 1 tendon structure (6 states, 1 actuator), every law:
//!   OLC/MOLC × {ideal L=0, delayed L=30, predictive trapezoid L=30, predictive zoh L=30}.
//! - `step_mpolc_trapezoid_vs_L/<L>`: MPOLC trapezoid on Table 1 at L = 1, 10, 30, 100.
//! - `reference_table1/plant_update_only`: the plant update alone (u = 0), for reference.
//! - `step_shear_mpolc_trapezoid_L10/<n>`: n-storey shear buildings, n = 3 … 100.
//! - `setup_table1/state_space_discretize_olc_molc` and `setup_shear/<n>`: the offline
//!   design, `Model::state_space` + `discretize` + `olc_gains` + `molc_gains`.
//! - `simulate_run_table1_1e6/<case>` (issue 13): `simulate::run`, the loop behind `mpolc
//!   run`, `mpolc sweep` and Python's `simulate` — controller, plant and every metric in one
//!   pass, no history — over 10⁶ steps (El Centro repeated), MPOLC trapezoid L = 30 and
//!   uncontrolled; one iteration is the whole run, so ns per step = time / 10⁶.
//!
//! - The exported C controller's budget (issue 28 §4; not criterion): POLC and MPOLC
//!   (trapezoid) on shear buildings of 3, 20 and 50 storeys at L = 10 and 30, each exported
//!   (`Controller::c_source`) in double and single precision for its FLOPs and bytes, its
//!   double step compiled with `cc -O2 -std=c99 -ffp-contract=off` and timed beside
//!   `Controller::step` in the same process, over the same 4096 closed-loop states (El
//!   Centro), best of 5 repetitions of ≥ 0.2 s each; written to
//!   `$MPOLC_BENCH_OUT/export.json` (default target/mpolc-bench) for bench/report.py; then
//!   the same laws fed by the Kalman filter of an accelerometer on every floor and one on
//!   the ground (`EstimatedController::c_source`), timed over the loop as built's readings. Under
//!   `cargo test --benches` one case is compiled and run briefly, and nothing is written.
//!
//! Run: `cargo bench -p mpolc-bench --bench step` (add `-- --measurement-time 2
//! --warm-up-time 1` for a quick run). `MPOLC_BENCH_SETUP_MAX_N` (default 100) limits the
//! setup group's largest n.

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use common::{DT, Design, accelerometers, controller, design, designed, elcentro, law, mpolc, table1};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use mpolc_core::analysis::hardware_run;
use mpolc_core::analysis::metrics::ResponseModel;
use mpolc_core::analysis::simulate::RunOptions;
use mpolc_core::control::compensators::Synthesis;
use mpolc_core::control::controller::{Algorithm, CSource, Compensation, Controller, Law, Precision, c_array};
use mpolc_core::control::gains::{molc_gains, olc_gains};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{Hardware, LoopController, TruePlant};
use mpolc_core::devices::estimator::{EstimatedController, Estimator};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::{DEFAULT_PADE_ORDER, energy_weight};
use nalgebra::{Const, DMatrix, DVector, DVectorView, SMatrix, SVector, SymmetricEigen};
use output::write_json;

mod common;
#[path = "common/mode.rs"]
mod mode;
#[path = "common/output.rs"]
mod output;

/// A state entry beyond this (m or m/s) resets the loop (checked every 64 steps).
const RESET_BOUND: f64 = 1e3;

/// Storey mass (kg), storey stiffness (N/m) and damping ratio of the generated buildings.
const SHEAR_MASS: f64 = 1000.0;
const SHEAR_STIFFNESS: f64 = 2e6;
const SHEAR_ZETA: f64 = 0.02;

/// An n-storey shear building: M = 1000·I kg, storey stiffness 2e6 N/m (tridiagonal K),
/// Rayleigh damping C = a₀M + a₁K with 2 % in modes 1 and 2 (stiffness-proportional 2 % in
/// mode 1 for n = 1), one actuator between the ground and floor 1 with B₁ = k_s e₁
/// (u in m of actuator stroke, like the tendon's), E₁ = −M·1. Weights as Table 1:
/// Q = diag(K, M), R = k_s.
fn shear_building(n: usize) -> (Model, DMatrix<f64>, DMatrix<f64>) {
    let k = SHEAR_STIFFNESS;
    let mass = DMatrix::from_diagonal_element(n, n, SHEAR_MASS);
    let stiffness = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            if i + 1 == n { k } else { 2.0 * k }
        } else if i.abs_diff(j) == 1 {
            -k
        } else {
            0.0
        }
    });
    let mut omega: Vec<f64> =
        SymmetricEigen::new(&stiffness / SHEAR_MASS).eigenvalues.iter().map(|l| l.max(0.0).sqrt()).collect();
    omega.sort_by(f64::total_cmp);
    let damping = if n >= 2 {
        let (w1, w2) = (omega[0], omega[1]);
        let a0 = 2.0 * SHEAR_ZETA * w1 * w2 / (w1 + w2);
        let a1 = 2.0 * SHEAR_ZETA / (w1 + w2);
        &mass * a0 + &stiffness * a1
    } else {
        &stiffness * (2.0 * SHEAR_ZETA / omega[0])
    };
    let mut b1 = DMatrix::zeros(n, 1);
    b1[(0, 0)] = k;
    let e1 = DMatrix::from_element(n, 1, -SHEAR_MASS);
    let model = Model::new(mass, damping, stiffness, b1, e1).expect("shear building");
    let q = energy_weight(&model);
    let r = DMatrix::from_element(1, 1, k);
    (model, q, r)
}

/// The closed loop of `simulate::simulate` minus the history vectors.
struct Loop {
    controller: Controller,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    e: DVector<f64>,
    z: DVector<f64>,
    next: DVector<f64>,
    ground: Vec<f64>,
    k: usize,
}

impl Loop {
    fn new(d: &Design, controller: Controller, ground: &[f64]) -> Self {
        let states = d.discrete.a.nrows();
        Self {
            controller,
            a: d.discrete.a.clone(),
            b: d.discrete.b.clone(),
            e: d.discrete.e.column(0).into_owned(),
            z: DVector::zeros(states),
            next: DVector::zeros(states),
            ground: ground.to_vec(),
            k: 0,
        }
    }

    /// Not inlined, so every bench runs one and the same machine code for the loop (a copy
    /// inlined into each bench closure was seen to time differently for the same law).
    #[inline(never)]
    fn step(&mut self) {
        let d = self.ground[self.k];
        let u = self.controller.step(self.z.as_slice(), d);
        let u = DVectorView::from_slice(u, u.len());
        self.next.gemv(1.0, &self.a, &self.z, 0.0);
        self.next.gemv(1.0, &self.b, &u, 1.0);
        self.next.axpy(d, &self.e, 1.0);
        std::mem::swap(&mut self.z, &mut self.next);
        self.k += 1;
        if self.k == self.ground.len()
            || (self.k.is_multiple_of(64) && self.z.iter().any(|x| x.is_nan() || x.abs() > RESET_BOUND))
        {
            self.k = 0;
            self.z.fill(0.0);
            self.controller.reset();
        }
    }
}

/// The same loop with sizes fixed at compile time: `Controller<Const<6>, Const<1>>` and a
/// stack-allocated plant.
struct FixedLoop {
    controller: Controller<Const<6>, Const<1>>,
    a: SMatrix<f64, 6, 6>,
    b: SVector<f64, 6>,
    e: SVector<f64, 6>,
    z: SVector<f64, 6>,
    ground: Vec<f64>,
    k: usize,
}

impl FixedLoop {
    fn new(d: &Design, law: Law, ground: &[f64]) -> Self {
        Self {
            controller: controller(d, law).fixed::<6, 1>().expect("Table 1 has 6 states, 1 actuator"),
            a: SMatrix::from_iterator(d.discrete.a.iter().copied()),
            b: SVector::from_iterator(d.discrete.b.iter().copied()),
            e: SVector::from_iterator(d.discrete.e.iter().copied()),
            z: SVector::zeros(),
            ground: ground.to_vec(),
            k: 0,
        }
    }

    #[inline(never)]
    fn step(&mut self) {
        let d = self.ground[self.k];
        let u = self.controller.step(self.z.as_slice(), d)[0];
        self.z = self.a * self.z + self.b * u + self.e * d;
        self.k += 1;
        if self.k == self.ground.len()
            || (self.k.is_multiple_of(64) && self.z.iter().any(|x| x.is_nan() || x.abs() > RESET_BOUND))
        {
            self.k = 0;
            self.z.fill(0.0);
            self.controller.reset();
        }
    }
}

/// The eight laws of the table benches, with their criterion ids.
fn table1_laws() -> Vec<(String, Law)> {
    let mut laws = Vec::new();
    for alg in [Algorithm::Olc, Algorithm::Molc] {
        let name = alg.as_str();
        laws.extend([
            (format!("{name}_ideal_L0"), law(alg, 0, Compensation::None, Predictor::Trapezoid)),
            (format!("{name}_delayed_L30"), law(alg, 30, Compensation::None, Predictor::Trapezoid)),
            (format!("{name}_predictive_trapezoid_L30"), law(alg, 30, Compensation::Predictive, Predictor::Trapezoid)),
            (format!("{name}_predictive_zoh_L30"), law(alg, 30, Compensation::Predictive, Predictor::Zoh)),
        ]);
    }
    laws
}

const DELAYS_VS_L: [usize; 4] = [1, 10, 30, 100];

/// A closed loop that criterion can step: the dynamic [`Loop`] or the [`FixedLoop`].
trait Stepper {
    fn new(d: &Design, law: Law, ground: &[f64]) -> Self;
    fn step(&mut self);
    fn top(&self) -> f64;
}

impl Stepper for Loop {
    fn new(d: &Design, law: Law, ground: &[f64]) -> Self {
        Loop::new(d, controller(d, law), ground)
    }
    fn step(&mut self) {
        Loop::step(self)
    }
    fn top(&self) -> f64 {
        self.z[0]
    }
}

impl Stepper for FixedLoop {
    fn new(d: &Design, law: Law, ground: &[f64]) -> Self {
        FixedLoop::new(d, law, ground)
    }
    fn step(&mut self) {
        FixedLoop::step(self)
    }
    fn top(&self) -> f64 {
        self.z[0]
    }
}

/// The eight laws in group `table`, and MPOLC against L in group `vs_l`, with loop type `S`.
fn bench_laws<S: Stepper>(c: &mut Criterion, d: &Design, ground: &[f64], table: &str, vs_l: &str) {
    let mut group = c.benchmark_group(table);
    for (id, law) in table1_laws() {
        let mut lp = S::new(d, law, ground);
        group.bench_function(id, |b| b.iter(|| lp.step()));
        black_box(lp.top());
    }
    group.finish();
    let mut group = c.benchmark_group(vs_l);
    for delay in DELAYS_VS_L {
        let mut lp = S::new(d, mpolc(delay), ground);
        group.bench_function(BenchmarkId::from_parameter(delay), |b| b.iter(|| lp.step()));
        black_box(lp.top());
    }
    group.finish();
}

fn bench_table1_fixed(c: &mut Criterion) {
    let (model, q, r) = table1();
    bench_laws::<FixedLoop>(
        c,
        &design(&model, &q, &r),
        &elcentro(),
        "step_table1_fixed",
        "step_fixed_mpolc_trapezoid_vs_L",
    );
}

fn bench_table1(c: &mut Criterion) {
    let ground = elcentro();
    let (model, q, r) = table1();
    let d = design(&model, &q, &r);
    bench_laws::<Loop>(c, &d, &ground, "step_table1", "step_mpolc_trapezoid_vs_L");

    // Reference: the plant update alone (u = 0, no controller), the part of every step above
    // that no control law can remove.
    let mut group = c.benchmark_group("reference_table1");
    {
        let (a, b, e) = (&d.discrete.a, &d.discrete.b, d.discrete.e.column(0).into_owned());
        let (mut z, mut next) = (DVector::zeros(a.nrows()), DVector::zeros(a.nrows()));
        let u = DVector::zeros(b.ncols());
        let mut k = 0;
        group.bench_function("plant_update_only", |bch| {
            bch.iter(|| {
                let dk = ground[k];
                next.gemv(1.0, a, &z, 0.0);
                next.gemv(1.0, b, &u, 1.0);
                next.axpy(dk, &e, 1.0);
                std::mem::swap(&mut z, &mut next);
                k += 1;
                if k == ground.len() {
                    k = 0;
                    z.fill(0.0);
                }
            })
        });
        black_box(z[0]);
    }
    group.finish();

    let mut group = c.benchmark_group("setup_table1");
    group.bench_function("state_space_discretize_olc_molc", |b| {
        b.iter(|| {
            let d = design(black_box(&model), &q, &r);
            (d.olc.kss[0], d.molc.g2[0])
        })
    });
    group.finish();
}

const SHEAR_SIZES: [usize; 5] = [3, 10, 20, 50, 100];

fn bench_shear(c: &mut Criterion) {
    let sizes = mode::sizes(&SHEAR_SIZES);
    let ground = elcentro();
    let mut group = c.benchmark_group("step_shear_mpolc_trapezoid_L10");
    for &n in sizes {
        let (model, q, r) = shear_building(n);
        let d = design(&model, &q, &r);
        let mpolc = law(Algorithm::Molc, 10, Compensation::Predictive, Predictor::Trapezoid);
        let mut lp = Loop::new(&d, controller(&d, mpolc), &ground);
        group.bench_function(BenchmarkId::from_parameter(n), |b| b.iter(|| lp.step()));
        black_box(lp.z[0]);
    }
    group.finish();

    let max_n: usize = std::env::var("MPOLC_BENCH_SETUP_MAX_N").ok().and_then(|s| s.parse().ok()).unwrap_or(100);
    let mut group = c.benchmark_group("setup_shear");
    group.sample_size(10);
    for &n in sizes.iter().filter(|&&n| n <= max_n) {
        let (model, q, r) = shear_building(n);
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| {
                let continuous = black_box(&model).state_space();
                let discrete = discretize(&continuous, DT).expect("discretize");
                let olc = olc_gains(&discrete.a, &discrete.b, &q, &r).expect("OLC gains");
                let molc = molc_gains(&discrete.a, &discrete.b, &q, &r).expect("MOLC gains");
                (olc.kss[0], molc.g2[0])
            })
        });
    }
    group.finish();
}

/// Steps of the `simulate_run` group's record.
const RUN_STEPS: usize = 1_000_000;

fn bench_simulate_run(c: &mut Criterion) {
    use mpolc_core::analysis::simulate::run;
    let ground: Vec<f64> = elcentro().into_iter().cycle().take(RUN_STEPS).collect();
    let (model, q, r) = table1();
    let d = design(&model, &q, &r);
    let responses = ResponseModel::new(&model, &d.continuous);
    let mpolc_l30 = controller(&d, mpolc(30));
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
    let mut group = c.benchmark_group("simulate_run_table1_1e6");
    group.sample_size(10);
    for (id, ctrl) in [("mpolc_trapezoid_L30", Some(&mpolc_l30)), ("uncontrolled", None)] {
        group.bench_function(id, |b| {
            b.iter(|| {
                let result = run(&d.discrete, &responses, black_box(&ground), ctrl, &options).expect("sizes fit");
                assert_eq!(result.steps, RUN_STEPS);
                result.metrics.map(|m| m.rms_top_displacement_m())
            })
        });
    }
    group.finish();
}

/// Storeys and delays of the exported controllers' budget.
const BUDGET_SIZES: [usize; 3] = [3, 20, 50];
/// The laws of the budget, each with the measured state and fed by the Kalman filter: POLC
/// and MPOLC (trapezoid) and the compensations run as LTI laws (OLC with each, MOLC with the
/// Smith predictor).
const BUDGET_LAWS: [(&str, Algorithm, Compensation); 8] = [
    ("POLC (trapezoid)", Algorithm::Olc, Compensation::Predictive),
    ("MPOLC (trapezoid)", Algorithm::Molc, Compensation::Predictive),
    ("OLC (smith)", Algorithm::Olc, Compensation::Smith),
    ("MOLC (smith)", Algorithm::Molc, Compensation::Smith),
    ("OLC (latency-gain)", Algorithm::Olc, Compensation::LatencyGain),
    ("OLC (augmented)", Algorithm::Olc, Compensation::Augmented),
    ("OLC (pade)", Algorithm::Olc, Compensation::Pade),
    ("OLC (thiran)", Algorithm::Olc, Compensation::Thiran),
];
const BUDGET_DELAYS: [usize; 2] = [10, 30];
/// Closed-loop states each step timing cycles through.
const BUDGET_INPUTS: usize = 4096;
/// Repetitions of a timing (the best counts) and the least time of one (s).
const BUDGET_REPS: usize = 5;
const BUDGET_MIN_SECONDS: f64 = 0.2;
/// The sizes of the 3-storey rows (6 states, 4 accelerometers), whose Rust step is also
/// timed in fixed sizes (`Controller::fixed`, `EstimatedController::fixed`): the kernel a
/// real-time target runs. The other buildings have no fixed-size instantiation here.
const TABLE1_STATES: usize = 6;
const TABLE1_SENSORS: usize = 4;

/// The exported controllers' budget (see the module doc). Not a criterion bench: the C
/// step is timed by its own program, and the Rust step the same way beside it.
fn bench_export(_: &mut Criterion) {
    // Timed, or in test mode one brief case.
    let full = mode::timed();
    let ground = elcentro();
    let dir = std::env::temp_dir().join(format!("mpolc-export-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    // The laws with the measured state, then the same laws fed by the Kalman filter of an
    // accelerometer on every floor and one on the ground (`EstimatedController::c_source`),
    // each law designed once for both.
    let (mut rows, mut estimated_rows) = (Vec::new(), Vec::new());
    for n in BUDGET_SIZES {
        let (model, q, r) = shear_building(n);
        let d = design(&model, &q, &r);
        let built = full.then(|| BuiltShear::new(&model, &d));
        for delay in BUDGET_DELAYS {
            for (name, algorithm, compensation) in BUDGET_LAWS {
                let law = law(algorithm, delay, compensation, Predictor::Trapezoid);
                let ctrl = designed(&d, law, Some(&Synthesis { q: &q, r: &r, pade_order: DEFAULT_PADE_ORDER }));
                // Realistic inputs: the states of the loop's own run.
                let mut lp = Loop::new(&d, ctrl.clone(), &ground);
                let mut inputs = (Vec::new(), Vec::new());
                for _ in 0..BUDGET_INPUTS {
                    inputs.0.extend_from_slice(lp.z.as_slice());
                    inputs.1.push(lp.ground[lp.k]);
                    lp.step();
                }
                let double = ctrl.c_source("budget", Precision::Double);
                let single = ctrl.c_source("budget", Precision::Single);
                let min_seconds = if full { BUDGET_MIN_SECONDS } else { 1e-3 };
                let c_ns = c_ns_per_step(&dir, &double, &inputs, min_seconds);
                let mut stepped = ctrl.clone();
                let rust_ns = rust_ns_per_step(ctrl.states(), &inputs, min_seconds, |z, d| stepped.step(z, d)[0]);
                let fixed_ns = ctrl
                    .fixed::<TABLE1_STATES, 1>()
                    .map(|mut fixed| rust_ns_per_step(ctrl.states(), &inputs, min_seconds, |z, d| fixed.step(z, d)[0]));
                rows.push(budget_row(name, n, delay, None, [&double, &single], c_ns, (rust_ns, fixed_ns)));
                let Some(built) = &built else {
                    let _ = std::fs::remove_dir_all(&dir);
                    return;
                };
                // Timed over the readings of the loop as built (hardware_run::run, seeded noise).
                let estimated = EstimatedController::new(ctrl, built.estimator.clone());
                let inputs = built.readings(&estimated, &ground);
                let double = estimated.c_source("budget", Precision::Double);
                let single = estimated.c_source("budget", Precision::Single);
                let c_ns = c_ns_per_step(&dir, &double, &inputs, BUDGET_MIN_SECONDS);
                let mut stepped = estimated.clone();
                let rust_ns = rust_ns_per_step(n + 1, &inputs, BUDGET_MIN_SECONDS, |y, _| stepped.step(y)[0]);
                let fixed_ns = estimated
                    .fixed::<TABLE1_STATES, 1, TABLE1_SENSORS>()
                    .map(|mut fixed| rust_ns_per_step(n + 1, &inputs, BUDGET_MIN_SECONDS, |y, _| fixed.step(y)[0]));
                let mut row = budget_row(name, n, delay, Some(n + 1), [&double, &single], c_ns, (rust_ns, fixed_ns));
                if inputs.1.len() < BUDGET_INPUTS {
                    row["diverged_after"] = inputs.1.len().into();
                }
                estimated_rows.push(row);
            }
        }
    }
    rows.extend(estimated_rows);
    let _ = std::fs::remove_dir_all(&dir);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let version = std::process::Command::new(&cc)
        .arg("--version")
        .output()
        .map_or_else(|_| "?".into(), |o| String::from_utf8_lossy(&o.stdout).lines().next().unwrap_or("?").to_owned());
    let json = serde_json::json!({ "compiler": version, "flags": "-O2 -std=c99 -ffp-contract=off", "rows": rows });
    write_json("export.json", &json);
}

/// One row of export.json: the law, its FLOPs and bytes ([double, single]) and the
/// timings: C, Rust on dynamic matrices and, where the sizes have one, Rust in fixed sizes;
/// `sensors` for a law fed by the Kalman filter.
fn budget_row(
    name: &str,
    n: usize,
    delay: usize,
    sensors: Option<usize>,
    [double, single]: [&CSource; 2],
    c_ns: f64,
    (rust_ns, fixed_ns): (f64, Option<f64>),
) -> serde_json::Value {
    println!(
        "export budget: {name}, {n} storeys, L = {delay}, sensors {sensors:?}: C {c_ns:.1} ns/step, Rust {rust_ns:.1} ns/step (fixed sizes {fixed_ns:.1?})"
    );
    serde_json::json!({
        "law": name, "storeys": n, "delay_steps": delay, "sensors": sensors,
        "flops_per_step": double.flops_per_step,
        "constant_bytes_double": double.constant_bytes, "state_bytes_double": double.state_bytes,
        "constant_bytes_single": single.constant_bytes, "state_bytes_single": single.state_bytes,
        "c_ns_per_step": c_ns, "rust_ns_per_step": rust_ns, "rust_fixed_ns_per_step": fixed_ns,
    })
}

/// A shear building's loop as built for the estimated budget rows: an accelerometer on each
/// floor and one on the ground (noise 0.05 and 0.02 m/s²), their Kalman filter.
struct BuiltShear {
    plant: TruePlant,
    hardware: Hardware,
    responses: ResponseModel,
    estimator: Estimator,
}

impl BuiltShear {
    fn new(model: &Model, d: &Design) -> Self {
        let (hardware, estimator, plant) = accelerometers(model, d, None);
        Self { plant, hardware, responses: ResponseModel::new(model, &d.continuous), estimator }
    }

    /// The readings y_k and ground accelerations of `BUDGET_INPUTS` steps of the loop as
    /// built of `controller` over `ground` (repeated), the inputs the timings cycle through:
    /// of fewer steps when the loop diverges (a compensation at 0.3 s may not hold it), up
    /// to a state beyond 10³, so that the step is timed on ordinary finite numbers.
    fn readings(&self, controller: &EstimatedController, ground: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut ground: Vec<f64> = ground.iter().copied().cycle().take(BUDGET_INPUTS).collect();
        let options = RunOptions { bound: 1e3, actual_delay: None, keep_history: true };
        let run = hardware_run::run(
            &self.plant,
            &self.hardware,
            &self.responses,
            &ground,
            &LoopController::Estimated(controller.clone()),
            &options,
        );
        ground.truncate(run.run.steps);
        (run.readings.expect("the readings").y, ground)
    }
}

/// The best ns per step of `step` (a Rust controller's step: its input, `width` values per
/// step, and d_k; returns u_k's first entry) over the `inputs`, cycled for at least
/// `min_seconds` per repetition.
fn rust_ns_per_step(
    width: usize,
    inputs: &(Vec<f64>, Vec<f64>),
    min_seconds: f64,
    mut step: impl FnMut(&[f64], f64) -> f64,
) -> f64 {
    let s = width;
    let mut sink = 0.0;
    let mut best = f64::INFINITY;
    for _ in 0..BUDGET_REPS {
        let (start, mut steps) = (Instant::now(), 0usize);
        while steps == 0 || start.elapsed().as_secs_f64() < min_seconds {
            for (k, &d) in inputs.1.iter().enumerate() {
                sink += step(black_box(&inputs.0[k * s..(k + 1) * s]), d);
            }
            steps += inputs.1.len();
        }
        best = best.min(start.elapsed().as_secs_f64() * 1e9 / steps as f64);
    }
    black_box(sink);
    best
}

/// The best ns per step of the exported step compiled at -O2, timed by a C program of its
/// own (clock_gettime) over the same inputs as [`rust_ns_per_step`].
fn c_ns_per_step(dir: &Path, code: &CSource, inputs: &(Vec<f64>, Vec<f64>), min_seconds: f64) -> f64 {
    std::fs::write(dir.join("mpolc_controller.h"), &code.header).expect("write");
    std::fs::write(dir.join("mpolc_controller.c"), &code.source).expect("write");
    let mut main = String::from(
        "#define _POSIX_C_SOURCE 199309L\n#include <stdio.h>\n#include <time.h>\n#include \"mpolc_controller.h\"\n\n",
    );
    // An estimated export reads the sensors (Z: their readings) and no ground acceleration.
    let estimated = code.header.contains("#define MPOLC_SENSORS");
    c_array(&mut main, "double", "Z", &inputs.0);
    let call = if estimated {
        "mpolc_step(&state, Z + k * MPOLC_SENSORS, u);"
    } else {
        c_array(&mut main, "double", "D", &inputs.1);
        "mpolc_step(&state, Z + k * MPOLC_STATES, D[k], u);"
    };
    let _ = write!(
        main,
        "static double now(void) {{\n    struct timespec t;\n    clock_gettime(CLOCK_MONOTONIC, &t);\n    \
         return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;\n}}\n\n\
         int main(void) {{\n    static mpolc_state state;\n    double u[MPOLC_INPUTS], sink = 0.0, best = 1e300;\n    \
         long k, steps;\n    int rep;\n    mpolc_init(&state);\n    \
         for (rep = 0; rep < {BUDGET_REPS}; ++rep) {{\n        const double start = now();\n        \
         for (steps = 0; steps == 0 || now() - start < {min_seconds:e}; steps += {n}) {{\n            \
         for (k = 0; k < {n}; ++k) {{\n                \
         {call}\n                sink += u[0];\n            }}\n        }}\n        \
         if ((now() - start) * 1e9 / (double)steps < best) best = (now() - start) * 1e9 / (double)steps;\n    }}\n    \
         printf(\"%.3f %g\\n\", best, sink);\n    return 0;\n}}\n",
        n = inputs.1.len(),
    );
    std::fs::write(dir.join("budget_main.c"), main).expect("write");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = std::process::Command::new(&cc)
        .args(["-std=c99", "-ffp-contract=off", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"])
        .args(["mpolc_controller.c", "budget_main.c", "-o", "budget"])
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc:?} (set CC) could not be run: {e}"));
    assert!(built.status.success(), "{cc}: {}", String::from_utf8_lossy(&built.stderr));
    let run = std::process::Command::new(dir.join("budget")).output().expect("run the budget program");
    let text = String::from_utf8_lossy(&run.stdout).into_owned();
    text.split_whitespace().next().and_then(|t| t.parse().ok()).unwrap_or_else(|| panic!("budget: {text}"))
}

criterion_group!(benches, bench_table1, bench_table1_fixed, bench_shear, bench_simulate_run, bench_export);
criterion_main!(benches);
