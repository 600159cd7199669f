//! The `built` bench's runs for counting instructions per step under callgrind, which is
//! deterministic where the bench's times on a shared machine are not:
//!
//!     cargo build --profile bench -p mpolc-bench --example steps
//!     for n in 10000 20000; do valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!       target/release/examples/steps built olc_L0 $n 2>&1 | grep refs; done
//!
//! The difference of the two counts over 10⁴ is one step's. Arguments: `ideal`, `built`,
//! `built_dynamic`, `sensor_noise` or `compensated`; a law of the bench (`olc_L0`, `molc_L0`,
//! `mpolc_trapezoid_L10`, `mpolc_trapezoid_L30`; ignored by `sensor_noise`), or for
//! `compensated` (the ideal loop of OLC with a compensation run as an LTI law, Table 1's
//! weights) the compensation and the delay in steps (`pade_L10`, `latency-gain_L30`); the steps.
//! It prints the top floor's RMS and, on stderr, the wall time per step of the run (the
//! set-up of the case not counted: a quick look on a quiet machine, the bench's figures
//! being the ones to quote) and the law's FLOPs per step in both loops.

#[path = "../benches/common/built_case.rs"]
mod built_case;
#[path = "../benches/common/mod.rs"]
mod common;

use built_case::{BuiltCase, RUNNERS, laws};
use common::{design, designed, law, table1};
use mpolc_core::analysis::metrics::ResponseModel;
use mpolc_core::analysis::simulate::{self, RunOptions};
use mpolc_core::control::compensators::Synthesis;
use mpolc_core::control::controller::{Algorithm, Compensation};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::study::config::DEFAULT_PADE_ORDER;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, what, name, steps] = &args[..] else {
        panic!("usage: steps ideal|built|built_dynamic|sensor_noise LAW STEPS")
    };
    let case = BuiltCase::new(steps.parse().expect("a number of steps"));
    if what == "compensated" {
        let start = std::time::Instant::now();
        println!("{:?}", compensated(name, &case.ground));
        eprintln!("{:.1} ns/step", start.elapsed().as_secs_f64() * 1e9 / case.ground.len() as f64);
        return;
    }
    let found = laws().into_iter().find(|(id, _)| id == name).map(|(_, law)| law);
    let law = || found.unwrap_or_else(|| panic!("{name}: not a law of the bench"));
    let start = std::time::Instant::now();
    let rms = match what.as_str() {
        "ideal" => case.ideal(law(), &case.ground),
        "sensor_noise" => Some(case.noise(case.ground.len())),
        runner => {
            let (_, runner) =
                RUNNERS.iter().find(|(id, _)| *id == runner).unwrap_or_else(|| panic!("{runner}: unknown"));
            case.built(*runner, &case.built_controller(law()), &case.ground)
        }
    };
    let per_step = start.elapsed().as_secs_f64() * 1e9 / case.ground.len() as f64;
    println!("{rms:?}");
    eprintln!("{per_step:.1} ns/step");
    if let Some(law) = found {
        let (ideal, built) = case.flops(law);
        eprintln!("FLOPs/step: ideal {ideal}, as built {built} (BuiltCase::flops)");
    }
}

/// The ideal loop (`simulate::run`) of OLC on Table 1 with the compensation and delay of
/// `name` (`pade_L10`): the top floor's RMS.
fn compensated(name: &str, ground: &[f64]) -> Option<f64> {
    let (compensation, delay) = name.split_once("_L").unwrap_or_else(|| panic!("{name}: not COMPENSATION_LSTEPS"));
    let compensation: Compensation = serde_json::from_value(compensation.into()).expect("a compensation");
    let (model, q, r) = table1();
    let d = design(&model, &q, &r);
    let synthesis = Synthesis { q: &q, r: &r, pade_order: DEFAULT_PADE_ORDER };
    let law = law(Algorithm::Olc, delay.parse().expect("steps of delay"), compensation, Predictor::Trapezoid);
    let controller = designed(&d, law, Some(&synthesis));
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
    let run =
        simulate::run(&d.discrete, &ResponseModel::new(&model, &d.continuous), ground, Some(&controller), &options);
    let run = run.expect("sizes fit");
    assert_eq!(run.steps, ground.len(), "{name}: the loop diverged ({:?})", run.outcome);
    run.metrics.map(|m| m.rms_top_displacement_m())
}
