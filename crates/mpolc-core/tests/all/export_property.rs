//! Property test of the exported C (issue 28 §2): for random stable shear buildings (2–6
//! floors, random masses and storey stiffnesses, Rayleigh damping, 1–2 actuators at random
//! floors), random sampling periods, weights, delays (0–30 steps, a third of them
//! fractional) and laws (OLC / MOLC, delayed or predictive with either predictor; every fourth
//! with a force limit that clips), the exported step equals [`Controller::step`] to the bit
//! over 10⁴ steps of random states and ground accelerations; and, for more such laws fed by
//! a Kalman filter on 1–4 random sensors (displacements, velocities, drifts, absolute
//! accelerations, the ground acceleration; every other with a force limit), the exported
//! filter-and-law step equals [`EstimatedController::step`] to the bit over 10⁴ steps of
//! random sensor readings (at a fractional design delay the filter predicts with B₁ u_{k−1}
//! as well, `FILTER_B_PREVIOUS`); and for laws with a compensation run as an LTI law
//! (`control::compensators`), with the measured state or fed by a filter, alike. The
//! inputs come from the same
//! SplitMix64 stream in Rust and in C (so only the engine's forces are stored), and all the
//! controllers are compiled into one program (each in its own translation unit, its
//! functions renamed by the preprocessor).

use std::fmt::Write as _;
use std::process::Command;

use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Delay, Law, Precision};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::LoopController;
use mpolc_core::devices::estimator::{EstimatedController, Estimator};
use mpolc_core::devices::sensors::{Output, output_matrices};
use mpolc_core::ground::excitation::SplitMix64;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::{Weights, energy_weight};
use mpolc_core::study::suite::Design;
use nalgebra::DMatrix;

/// Full-state controllers in the program.
const CASES: u64 = 12;
/// Controllers fed by a Kalman filter, after them.
const ESTIMATED_CASES: u64 = 6;
/// Controllers with a compensation run as an LTI law, after those (every third fed by a
/// Kalman filter, every other with a force limit): [`COMPENSATIONS`] in turn.
const LTI_CASES: u64 = 10;
/// The compensations run as LTI laws, the last four defined for OLC only.
const COMPENSATIONS: [Compensation; 5] =
    [Compensation::Smith, Compensation::LatencyGain, Compensation::Augmented, Compensation::Pade, Compensation::Thiran];
/// The amplitude of the random sensor readings (each in its unit): uniform in ±this.
const READING: f64 = 0.1;
/// Steps replayed per controller.
const STEPS: usize = 10_000;
/// The amplitude of the random displacements (m), velocities (m/s) and ground acceleration
/// (m/s²): uniform in ±amplitude.
const AMPLITUDES: [f64; 3] = [0.01, 0.1, 2.0];

/// A number in [lo, hi).
fn between(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

/// A random integer in 0..n.
fn below(rng: &mut SplitMix64, n: u64) -> usize {
    (rng.next_u64() % n) as usize
}

/// A random shear building and law (see the module doc), designed by the core; with a
/// force limit if `limited`; with the compensation `lti` (one run as an LTI law) at a delay
/// of 1–30 steps, the algorithm OLC for those defined for OLC only; with the design and the
/// number of floors.
fn random_controller(rng: &mut SplitMix64, limited: bool, lti: Option<Compensation>) -> (Controller, Design, usize) {
    let n = 2 + below(rng, 5);
    let actuators = 1 + below(rng, 2);
    let masses: Vec<f64> = (0..n).map(|_| between(rng, 500.0, 2000.0)).collect();
    let k: Vec<f64> = (0..n).map(|_| between(rng, 1e6, 5e6)).collect();
    let stiffness = DMatrix::from_fn(n, n, |i, j| match (i, j) {
        _ if i == j => k[i] + if i + 1 < n { k[i + 1] } else { 0.0 },
        _ if j == i + 1 => -k[j],
        _ if i == j + 1 => -k[i],
        _ => 0.0,
    });
    let mass = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(masses.clone()));
    let damping = &mass * 0.5 + &stiffness * 0.002;
    // Actuators at distinct floors, each a gain of 1e5–1e6 N per unit of u.
    let mut floors: Vec<usize> = (0..n).collect();
    let mut b = DMatrix::zeros(n, actuators);
    for j in 0..actuators {
        let f = floors.remove(below(rng, floors.len() as u64));
        b[(f, j)] = between(rng, 1e5, 1e6);
    }
    let e = DMatrix::from_fn(n, 1, |i, _| -masses[i]);
    let model = Model::new(mass, damping, stiffness, b.clone(), e).unwrap();
    let dt = between(rng, 0.005, 0.02);
    let drawn = if below(rng, 2) == 0 { Algorithm::Olc } else { Algorithm::Molc };
    let algorithm = if lti.is_some_and(|c| c != Compensation::Smith) { Algorithm::Olc } else { drawn };
    // R around b²/k, over three decades.
    let r = 10f64.powf(between(rng, -1.5, 1.5)) * b.amax().powi(2) / k[0];
    let weights = Weights { q: energy_weight(&model), r: DMatrix::identity(actuators, actuators) * r };
    let ss = model.state_space();
    let discrete = discretize(&ss, dt).unwrap();
    let design = Design::with_weights(ss, discrete, &[(algorithm, weights)]).unwrap();
    let whole = if lti.is_some() { 1 + below(rng, 30) } else { below(rng, 31) };
    let steps = if below(rng, 3) == 0 { whole as f64 + (1 + below(rng, 999)) as f64 / 1000.0 } else { whole as f64 };
    let delay = Delay::from_seconds(steps * dt, dt).unwrap();
    let compensation = lti.unwrap_or_else(|| [Compensation::None, Compensation::Predictive][below(rng, 2)]);
    let predictor = if below(rng, 2) == 0 { Predictor::Trapezoid } else { Predictor::Zoh };
    let c = design.controller(Law { algorithm, delay, compensation, predictor }).unwrap();
    if !limited {
        return (c, design, n);
    }
    // A limit at a third of the largest force of a dry run: it clips often.
    let mut dry = c.clone();
    let mut inputs = SplitMix64::new(1);
    let largest = (0..1000).map(|_| input_step(&mut inputs, &mut dry).iter().fold(0.0_f64, |m, u| m.max(u.abs())));
    let limit = largest.fold(0.0, f64::max) / 3.0;
    (c.with_input_limits(&vec![limit.max(1e-12); actuators]), design, n)
}

/// [`random_controller`] fed by a Kalman filter on 1–4 random sensors of its building
/// (noise RMS 1e-4–1e-2 in each sensor's unit, the ground as white noise of 1 m/s²), with
/// the design delay's fraction of a step in its prediction.
fn random_estimated(rng: &mut SplitMix64, limited: bool, lti: Option<Compensation>) -> EstimatedController {
    let (c, design, n) = random_controller(rng, limited, lti);
    let sensors = 1 + below(rng, 4);
    let outputs: Vec<Output> = (0..sensors)
        .map(|_| {
            let floor = 1 + below(rng, n as u64);
            match below(rng, 5) {
                0 => Output::Displacement(floor),
                1 => Output::Velocity(floor),
                2 => Output::Drift(floor),
                3 => Output::AbsoluteAcceleration(floor),
                _ => Output::GroundAcceleration,
            }
        })
        .collect();
    let noise: Vec<f64> = outputs.iter().map(|_| 10f64.powf(between(rng, -4.0, -2.0))).collect();
    let matrices = output_matrices(&design.continuous, n, &outputs);
    let estimator = Estimator::design(&design.discrete, &outputs, matrices, &noise, 1.0).unwrap();
    // A fractional design delay's filter predicts with B₁ u_{k−1} too (`FILTER_B_PREVIOUS`).
    let estimator = estimator.with_input_fraction(&design.continuous, c.law().delay.fraction()).unwrap();
    EstimatedController::new(c, estimator)
}

/// One step of `c` on the next random state and ground acceleration of `rng` (the states
/// in order, then the ground acceleration: the C program draws them alike).
fn input_step(rng: &mut SplitMix64, c: &mut Controller) -> Vec<f64> {
    let s = c.states();
    let z: Vec<f64> = (0..s).map(|i| AMPLITUDES[usize::from(i >= s / 2)] * (2.0 * rng.uniform() - 1.0)).collect();
    let d = AMPLITUDES[2] * (2.0 * rng.uniform() - 1.0);
    c.step(&z, d).to_vec()
}

/// One step of `c` on the next random inputs of `rng` (the C program draws them alike):
/// the states in order, then the ground acceleration; or the sensor readings in order.
fn random_step(c: &mut LoopController, rng: &mut SplitMix64) -> Vec<f64> {
    match c {
        LoopController::FullState(c) => input_step(rng, c),
        LoopController::Estimated(c) => {
            let p = c.estimator().sensors();
            let y: Vec<f64> = (0..p).map(|_| READING * (2.0 * rng.uniform() - 1.0)).collect();
            c.step(&y).to_vec()
        }
    }
}

/// `case_I.c`: controller I (its functions renamed), its forces, and `run_I`, which
/// replays STEPS random steps and returns the forces that differ from the engine's in any bit.
fn case_source(i: u64, seed: u64, c: &LoopController) -> String {
    let mut forces = Vec::with_capacity(STEPS * c.controller().actuators());
    let mut engine = c.clone();
    let mut rng = SplitMix64::new(seed);
    for _ in 0..STEPS {
        forces.extend(random_step(&mut engine, &mut rng));
    }
    let mut out = format!(
        "#include <string.h>\n#define mpolc_init case{i}_init\n#define mpolc_reset case{i}_reset\n\
         #define mpolc_step case{i}_step\n#include \"case{i}/mpolc_controller.c\"\n#include \"rng.h\"\n\n"
    );
    // The forces' bits, compared with the step's by memcmp. Bits, not the export's decimal
    // constants (`c_array`): driven in open loop by random states, some laws' forces pass
    // f64::MAX (an integrating MOLC with a Smith predictor: ±∞, then NaN), which have no C
    // literal, and their bits must agree too.
    let _ = write!(out, "static const unsigned long long FORCES[{}] = {{", forces.len());
    for (k, f) in forces.iter().enumerate() {
        let _ = write!(out, "{}{:#x}ULL,", if k % 4 == 0 { "\n    " } else { " " }, f.to_bits());
    }
    out.push_str("\n};\n\n");
    let [zd, zv, d] = AMPLITUDES;
    let (inputs, draw) = match c {
        LoopController::FullState(_) => (
            "mpolc_real z[MPOLC_STATES], u[MPOLC_INPUTS];",
            format!(
                "for (i = 0; i < MPOLC_STATES; ++i)\n            \
                 z[i] = (i >= MPOLC_STATES / 2 ? {zv:e} : {zd:e}) * (2.0 * uniform(&rng) - 1.0);\n        \
                 mpolc_step(&state, z, {d:e} * (2.0 * uniform(&rng) - 1.0), u);"
            ),
        ),
        LoopController::Estimated(_) => (
            "mpolc_real y[MPOLC_SENSORS], u[MPOLC_INPUTS];",
            format!(
                "for (i = 0; i < MPOLC_SENSORS; ++i) y[i] = {READING:e} * (2.0 * uniform(&rng) - 1.0);\n        \
                 mpolc_step(&state, y, u);"
            ),
        ),
    };
    let _ = write!(
        out,
        "long run_{i}(void);\n\
         long run_{i}(void) {{\n    \
         static mpolc_state state;\n    \
         {inputs}\n    \
         unsigned long long rng = {seed}ULL;\n    \
         long k, differ = 0;\n    \
         int i;\n    \
         mpolc_init(&state);\n    \
         for (k = 0; k < {STEPS}; ++k) {{\n        \
         {draw}\n        \
         for (i = 0; i < MPOLC_INPUTS; ++i)\n            \
         if (memcmp(&u[i], &FORCES[k * MPOLC_INPUTS + i], sizeof u[i]) != 0) ++differ;\n    }}\n    \
         return differ;\n}}\n"
    );
    out
}

/// SplitMix64 and its uniform deviate, as `mpolc_core::ground::excitation::SplitMix64`.
const RNG_H: &str = "static double uniform(unsigned long long *state) {\n    \
    unsigned long long z = (*state += 0x9E3779B97F4A7C15ULL);\n    \
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;\n    \
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;\n    \
    z ^= z >> 31;\n    \
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);\n}\n";

#[test]
fn the_exported_step_equals_the_engine_s_on_random_buildings_delays_and_laws() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = SplitMix64::new(28);
    let mut main = String::from("#include <stdio.h>\n");
    let mut calls = String::new();
    let mut sources = Vec::new();
    let (mut fractional, mut limited, mut molc, mut predictive) = (0, 0, 0, 0);
    let (mut sensed, mut previous_force) = (0, 0);
    let mut compensations = Vec::new();
    for i in 0..CASES + ESTIMATED_CASES + LTI_CASES {
        // Every fourth full-state law with a force limit, every other estimated one.
        let case = if i < CASES {
            LoopController::FullState(random_controller(&mut rng, i % 4 == 3, None).0)
        } else if i < CASES + ESTIMATED_CASES {
            LoopController::Estimated(random_estimated(&mut rng, i % 2 == 1, None))
        } else {
            let lti = Some(COMPENSATIONS[(i - CASES - ESTIMATED_CASES) as usize % COMPENSATIONS.len()]);
            if i % 3 == 2 {
                LoopController::Estimated(random_estimated(&mut rng, i % 2 == 1, lti))
            } else {
                LoopController::FullState(random_controller(&mut rng, i % 2 == 1, lti).0)
            }
        };
        let (c, code) = match &case {
            LoopController::FullState(c) => (c, c.c_source(&format!("case {i}: {:?}", c.law()), Precision::Double)),
            LoopController::Estimated(e) => {
                let f = e.estimator();
                sensed += usize::from(f.ground_channel.is_some());
                let about = format!("case {i}: {:?} on {:?}", e.controller().law(), f.outputs);
                (e.controller(), e.c_source(&about, Precision::Double))
            }
        };
        let law = c.law();
        println!("case {i}: {} states, {} actuator(s), {law:?}", c.states(), c.actuators());
        fractional += usize::from(!law.delay.is_whole());
        limited += usize::from(code.source.contains("LIMITS"));
        previous_force += usize::from(code.source.contains("FILTER_B_PREVIOUS"));
        molc += usize::from(law.algorithm == Algorithm::Molc);
        predictive += usize::from(law.compensation == Compensation::Predictive && law.delay != Delay::ZERO);
        if code.source.contains("LTI_D") {
            compensations.push(law.compensation);
        }
        let folder = dir.path().join(format!("case{i}"));
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("mpolc_controller.h"), &code.header).unwrap();
        std::fs::write(folder.join("mpolc_controller.c"), &code.source).unwrap();
        let file = format!("case_{i}.c");
        std::fs::write(dir.path().join(&file), case_source(i, 1000 + i, &case)).unwrap();
        sources.push(file);
        let _ = writeln!(main, "long run_{i}(void);");
        let _ = writeln!(calls, "    differ = run_{i}(); total += differ; printf(\"case {i}: %ld\\n\", differ);");
    }
    // The draw covers what it should.
    assert!(
        fractional >= 2
            && limited >= 1
            && molc >= 3
            && predictive >= 3
            && (1..6).contains(&sensed)
            && previous_force >= 1,
        "{fractional} {limited} {molc} {predictive} {sensed} {previous_force}"
    );
    compensations.sort_by_key(|c| c.as_str());
    compensations.dedup();
    assert_eq!(compensations.len(), COMPENSATIONS.len(), "{compensations:?}");
    let _ = write!(main, "int main(void) {{\n    long differ, total = 0;\n{calls}    return total == 0 ? 0 : 1;\n}}\n");
    std::fs::write(dir.path().join("main.c"), main).unwrap();
    std::fs::write(dir.path().join("rng.h"), RNG_H).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let flags = ["-std=c99", "-ffp-contract=off", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"];
    let built = Command::new(&cc)
        .args(flags)
        .args(&sources)
        .args(["main.c", "-o", "property"])
        .current_dir(dir.path())
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc:?} (set CC) could not be run: {e}"));
    assert!(built.status.success(), "{cc} failed:\n{}", String::from_utf8_lossy(&built.stderr));
    let run = Command::new(dir.path().join("property")).output().unwrap();
    let text = String::from_utf8_lossy(&run.stdout).into_owned();
    assert_eq!(text.lines().count(), (CASES + ESTIMATED_CASES + LTI_CASES) as usize, "{text}");
    assert!(run.status.success() && text.lines().all(|l| l.ends_with(": 0")), "{text}");
}
