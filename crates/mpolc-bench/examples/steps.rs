//! The `built` bench's runs for counting instructions per step under callgrind, which is
//! deterministic where the bench's times on a shared machine are not:
//!
//!     cargo build --profile bench -p mpolc-bench --example steps
//!     for n in 10000 20000; do valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!       target/release/examples/steps built olc_L0 $n 2>&1 | grep refs; done
//!
//! The difference of the two counts over 10⁴ is one step's. Arguments: `ideal`, `built`,
//! `built_dynamic` or `sensor_noise`; a law of the bench (`olc_L0`, `molc_L0`,
//! `mpolc_trapezoid_L10`, `mpolc_trapezoid_L30`; ignored by `sensor_noise`); the steps.
//! It prints the top floor's RMS and, on stderr, the wall time per step of the run (the
//! set-up of the case not counted: a quick look on a quiet machine, the bench's figures
//! being the ones to quote) and the law's FLOPs per step in both loops.

#[path = "../benches/common/built_case.rs"]
mod built_case;
#[path = "../benches/common/mod.rs"]
mod common;

use built_case::{BuiltCase, RUNNERS, laws};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, what, name, steps] = &args[..] else {
        panic!("usage: steps ideal|built|built_dynamic|sensor_noise LAW STEPS")
    };
    let case = BuiltCase::new(steps.parse().expect("a number of steps"));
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
