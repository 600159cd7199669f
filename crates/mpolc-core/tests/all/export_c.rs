//! The controller exported as C (issue 28 §1–2): every law of the paper, both predictors,
//! the compensations run as LTI laws, a fractional delay and a force limit, with the
//! measured state or fed by a Kalman filter (`configs/kobe-sensors.toml` and variants of
//! it: with and without the force limit and the actuator lag, with and without the ground
//! sensor), compiled with the machine's C
//! compiler (warnings are errors) and replayed against the engine: in double precision to
//! the bit, open loop and closed loop, over a bundled record; in single precision in closed
//! loop within the export's stated bound over the bundled records (every twelfth; all of
//! them with `MPOLC_EXPORT_ALL_RECORDS=1`, how the bound was measured).

use std::path::{Path, PathBuf};
use std::process::Command;

use mpolc_core::control::controller::{Algorithm, Compensation, Delay, Law, Precision};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::LoopController;
use mpolc_core::devices::sensors::Output;
use mpolc_core::ground::record::{read_record, resample};
use mpolc_core::study::config::Study;
use mpolc_core::study::export::{CExport, FILES, Replay, Request, SINGLE_PRECISION_BOUND, export_c};
use mpolc_core::study::suite::{Design, laws};

/// How the replay is built and run: the compiler, its flags beyond the common ones, and
/// the program that runs the binary (none: run it directly).
struct Target<'a> {
    cc: String,
    flags: &'a [&'a str],
    runner: Option<&'a str>,
}

/// The machine's own C compiler (`CC`, default `cc`).
fn host() -> Target<'static> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    Target { cc, flags: &[], runner: None }
}

/// Writes `export` into `dir`, compiles it for `target` and runs the replay: its output,
/// and whether it passed its own bound.
fn compile_and_replay(dir: &Path, export: &CExport, target: &Target) -> (String, bool) {
    for file in FILES {
        let _ = std::fs::remove_file(dir.join(file));
    }
    export.write_into(dir).unwrap();
    let cc = &target.cc;
    let flags = ["-std=c99", "-ffp-contract=off", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"];
    let out = Command::new(cc)
        .args(flags)
        .args(target.flags)
        .args(["mpolc_controller.c", "test_main.c", "-o", "replay"])
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc:?} (set CC) could not be run: {e}"));
    assert!(out.status.success(), "{cc} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    // Run in `dir`, where the replay finds test_vectors.bin.
    let replay = dir.join("replay");
    let out = match target.runner {
        Some(runner) => Command::new(runner).arg(&replay).current_dir(dir).output(),
        None => Command::new(&replay).current_dir(dir).output(),
    }
    .unwrap_or_else(|e| panic!("{:?} could not be run: {e}", target.runner));
    (String::from_utf8_lossy(&out.stdout).into_owned(), out.status.success())
}

/// The closed loop's two errors as the replay prints them (force, top displacement).
fn closed_loop_errors(text: &str) -> (f64, f64) {
    let line = text.lines().find(|l| l.starts_with("closed loop:")).unwrap_or_else(|| panic!("{text}"));
    let number = |after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap_or_else(|| panic!("{line}")) + after.len()..];
        rest.split([',', ' ']).next().unwrap().parse().unwrap()
    };
    (number("of the force "), number("of the top displacement "))
}

/// The file `name` of `export`.
fn contents<'a>(export: &'a CExport, name: &str) -> &'a [u8] {
    let (_, contents) = export.files.iter().find(|(f, _)| *f == name).unwrap_or_else(|| panic!("no {name}"));
    contents
}

/// The text file `name` of `export`.
fn text<'a>(export: &'a CExport, name: &str) -> &'a str {
    std::str::from_utf8(contents(export, name)).unwrap()
}

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The 18 laws: the 14 of `configs/elcentro.toml` (Table 1 at L = 0, 10, 20, 30) and the
/// ZOH predictor at 20 steps and at 35 ms (3.5 steps), for OLC and MOLC; the fourth with
/// a force limit (units of u).
fn eighteen_laws(design: &Design, study: &Study) -> Vec<LoopController> {
    let mut all = laws(study);
    for algorithm in [Algorithm::Olc, Algorithm::Molc] {
        for delay in [Delay::steps(20), Delay::from_seconds(0.035, study.dt).unwrap()] {
            all.push(Law { algorithm, delay, compensation: Compensation::Predictive, predictor: Predictor::Zoh });
        }
    }
    assert_eq!(all.len(), 14 + 4);
    let limited =
        |i, c: mpolc_core::control::controller::Controller| if i == 3 { c.with_input_limits(&[0.002]) } else { c };
    all.iter()
        .enumerate()
        .map(|(i, law)| LoopController::FullState(limited(i, design.controller(*law).unwrap())))
        .collect()
}

/// The export of each of the 18 laws over `records` in `precision`, built for `target` and
/// replayed: the replays' outputs (each must pass its own check).
fn every_law_on(target: &Target, precision: Precision, records: &[(String, Vec<f64>)]) -> Vec<String> {
    let study = Study::load(&configs().join("elcentro.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let laws: Vec<(&Design, &Study, LoopController)> =
        eighteen_laws(&design, &study).into_iter().map(|c| (&design, &study, c)).collect();
    replay_each(&laws, target, precision, records, true)
}

/// The export of each `(design, study, law)` over `records` in `precision`, built for
/// `target` and replayed: the replays' outputs (each must pass its own check).
fn replay_each(
    laws: &[(&Design, &Study, LoopController)],
    target: &Target,
    precision: Precision,
    records: &[(String, Vec<f64>)],
    must_pass: bool,
) -> Vec<String> {
    replay_exports(&export_each(laws, precision, records), target, must_pass)
}

/// The export of each `(design, study, law)` over `records` in `precision` (named `law i`).
fn export_each(
    laws: &[(&Design, &Study, LoopController)],
    precision: Precision,
    records: &[(String, Vec<f64>)],
) -> Vec<CExport> {
    let replays: Vec<Replay> = records.iter().map(|(name, ground)| Replay { name, ground }).collect();
    let export = |(i, (design, study, controller)): (usize, &(&Design, &Study, LoopController))| {
        let name = format!("law {i}");
        let request = Request { name: &name, origin: "test", records: &replays, precision };
        export_c(design, &study.model, controller, &request).unwrap()
    };
    laws.iter().enumerate().map(export).collect()
}

/// Each export built for `target` and replayed: the replays' outputs (with `must_pass`,
/// each must pass its own check).
fn replay_exports(exports: &[CExport], target: &Target, must_pass: bool) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let replay = |(i, export): (usize, &CExport)| {
        let (text, passed) = compile_and_replay(dir.path(), export, target);
        assert!(passed || !must_pass, "law {i}: {text}");
        text
    };
    exports.iter().enumerate().map(replay).collect()
}

/// `configs/kobe-sensors.toml` (three accelerometers and the ground sensor, a force limit,
/// a 15 ms lag the design does not know) and three variants: neither limit nor lag (the
/// accelerometers then feel the force of the previous step, D ≠ 0); the lag designed for
/// (the filter estimates the lag state too); floor displacements and velocities without a
/// ground sensor (d_k is the filter's ŵ_k), with the limit and no lag.
fn sensor_studies() -> Vec<Study> {
    let base = Study::load(&configs().join("kobe-sensors.toml")).unwrap();
    assert!(base.hardware.actuators.force_limit_n.is_some() && base.hardware.sensors.is_some());
    let mut bare = base.clone();
    bare.hardware.actuators.force_limit_n = None;
    bare.hardware.actuators.time_constant_s = vec![0.0];
    let mut designed = base.clone();
    designed.hardware.actuators.design_for_dynamics = true;
    let mut motion = base.clone();
    motion.hardware.actuators.time_constant_s = vec![0.0];
    let sensors = motion.hardware.sensors.as_mut().unwrap();
    sensors.outputs = vec![Output::Displacement(1), Output::Displacement(3), Output::Velocity(2), Output::Velocity(3)];
    sensors.noise_rms = vec![1e-4, 1e-4, 1e-3, 1e-3];
    vec![base, bare, designed, motion]
}

/// The estimated laws of [`sensor_studies`]: per study OLC and MOLC at L = 0 and 20 steps
/// without compensation and predictive (the study's trapezoid) at 10 and 30 steps.
fn estimated_laws(studies: &[(Study, Design)]) -> Vec<(&Design, &Study, LoopController)> {
    let mut all = Vec::new();
    for (study, design) in studies {
        for law in laws(study) {
            let whole = law.delay.whole_steps();
            let none = law.compensation == Compensation::None && (whole == 0 || whole == 20);
            let predictive = law.compensation == Compensation::Predictive && (whole == 10 || whole == 30);
            if none || predictive {
                let controller = design.loop_controller(law).unwrap();
                assert!(matches!(controller, LoopController::Estimated(_)));
                all.push((design, study, controller));
            }
        }
    }
    assert_eq!(all.len(), 4 * 8);
    all
}

fn designed(studies: Vec<Study>) -> Vec<(Study, Design)> {
    studies.into_iter().map(|s| (Design::new(&s).unwrap(), s)).map(|(d, s)| (s, d)).collect()
}

/// The Kobe record of `configs/kobe-sensors.toml` at its dt.
fn kobe() -> Vec<(String, Vec<f64>)> {
    let study = Study::load(&configs().join("kobe-sensors.toml")).unwrap();
    let r = &study.records[0];
    vec![(r.name.clone(), resample(&r.record.acceleration, r.record.dt, study.dt, r.scale).unwrap())]
}

#[test]
fn every_estimated_law_exported_to_c_gives_the_engine_s_forces() {
    let studies = designed(sensor_studies());
    let outputs = replay_each(&estimated_laws(&studies), &host(), Precision::Double, &kobe(), true);
    assert_bit_exact(&outputs);
}

/// The single-precision exports of `laws` over `records`, split by whether they are of a
/// loop that is unstable and held by the force limit ([`CExport::held_unstable`]): (the
/// others, those). Each is exported once, for the split and the replay.
fn split_held(
    laws: &[(&Design, &Study, LoopController)],
    records: &[(String, Vec<f64>)],
) -> (Vec<CExport>, Vec<CExport>) {
    let exports = export_each(laws, Precision::Single, records);
    for (export, (_, _, c)) in exports.iter().zip(laws) {
        let held = export.held_unstable;
        assert!(held.is_none_or(|rho| rho >= 1.0 && c.controller().input_limits().is_some()), "{held:?}");
    }
    exports.into_iter().partition(|e| e.held_unstable.is_none())
}

#[test]
fn in_single_precision_every_estimated_law_stays_within_the_stated_bound_on_the_bundled_records() {
    let records = single_precision_records();
    let studies = designed(sensor_studies());
    let (laws, held) = split_held(&estimated_laws(&studies), &records);
    // kobe-sensors.toml's MOLC at every delay and OLC at L = 20 are unstable with the lag
    // they do not know (mpolc run: "unstable"), and the force limit holds them.
    assert!(held.len() >= 5 && laws.len() >= 20, "{} held, {} others", held.len(), laws.len());
    let outputs = replay_exports(&laws, &host(), true);
    for (i, text) in outputs.iter().enumerate() {
        println!("estimated law {i}: {}", text.trim());
    }
    let worst = outputs.iter().map(|t| closed_loop_errors(t)).fold(0.0_f64, |w, (f, z)| w.max(f).max(z));
    println!(
        "single precision, {} estimated laws × {} records: worst relative error {worst:.2e}",
        laws.len(),
        records.len()
    );
    assert!(worst <= SINGLE_PRECISION_BOUND, "{worst}");
    assert!(worst > 1e-9, "{worst}");
    // The held loops' limit cycles amplify float rounding past the bound, which is why their
    // README warns (the replay is run, not required to pass).
    // Three of them show it (each replay is a C build of the records' vectors).
    let outputs = replay_exports(&held[..3], &host(), false);
    let worst = outputs.iter().map(|t| closed_loop_errors(t)).fold(0.0_f64, |w, (f, z)| w.max(f).max(z));
    println!("single precision, {} held unstable loops (3 replayed): worst relative error {worst:.2e}", held.len());
    assert!(worst > SINGLE_PRECISION_BOUND, "{worst}");
}

#[test]
fn the_estimated_export_holds_the_engine_s_loop_as_built() {
    let study = Study::load(&configs().join("kobe-sensors.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let law = laws(&study)[0];
    let controller = design.loop_controller(law).unwrap();
    let records = kobe();
    let replays = [Replay { name: &records[0].0, ground: &records[0].1 }];
    let request = Request { name: "OLC", origin: "test", records: &replays, precision: Precision::Double };
    let export = export_c(&design, &study.model, &controller, &request).unwrap();
    let header = text(&export, "mpolc_controller.h");
    assert!(header.contains("#define MPOLC_SENSORS 4") && header.contains("const mpolc_real *y, mpolc_real *u_out"));
    let readme = text(&export, "README.md");
    assert!(readme.contains("absolute-acceleration:1 (m/s^2)") && readme.contains("Kalman filter"), "{readme}");
    let vectors = text(&export, "test_vectors.h");
    assert!(vectors.contains("PLANT_C[") && vectors.contains("TEST_V[") && vectors.contains("#define TEST_STATES 7"));
    // The binary file holds the values the header lists: noise, ground, force, top
    // displacement and sensor readings of every step (4 sensors, 1 actuator).
    let steps = export.steps;
    assert!(vectors.contains(&format!("#define TEST_FILE_VALUES {}L", steps * (4 + 1 + 1 + 1 + 4))), "{vectors}");
    assert_eq!(contents(&export, "test_vectors.bin").len(), 8 * steps * 11);
    // The filter's work is counted: more FLOPs and bytes than the same law on z.
    let full =
        export_c(&design, &study.model, &LoopController::FullState(controller.controller().clone()), &request).unwrap();
    assert!(export.code.flops_per_step > full.code.flops_per_step + 2 * 4 * 6, "{:?}", export.code);
    assert!(export.code.state_bytes > full.code.state_bytes && export.code.constant_bytes > full.code.constant_bytes);
    // MOLC with the lag it does not know is unstable (mpolc run: "unstable") and the force
    // limit holds it: in single precision its README says the bound may not hold.
    let molc = laws(&study).into_iter().find(|l| l.algorithm == Algorithm::Molc && l.delay == Delay::ZERO).unwrap();
    let single = Request { precision: Precision::Single, ..request };
    let held = export_c(&design, &study.model, &design.loop_controller(molc).unwrap(), &single).unwrap();
    assert!(held.held_unstable.is_some_and(|rho| rho >= 1.0), "{:?}", held.held_unstable);
    let readme = text(&held, "README.md");
    assert!(readme.contains("loop is unstable (spectral radius"), "{readme}");
    assert_eq!(export_c(&design, &study.model, &controller, &single).unwrap().held_unstable, None);
}

/// A law fed by a Kalman filter at a fractional design delay (35 ms and 137 ms at 10 ms)
/// exports its filter's B₁ u_{k−1} (`FILTER_B_PREVIOUS`) and replays the engine's loop as
/// built (the plant with B₀, B₁) to the bit, on the four sensor studies: with the force
/// limit and the unmodelled lag, bare accelerometers, the lag designed for, motion sensors.
#[test]
fn an_estimated_law_at_a_fractional_delay_exported_to_c_gives_the_engine_s_forces() {
    let studies = designed(sensor_studies());
    let mut all = Vec::new();
    for (study, design) in &studies {
        for (algorithm, seconds, predictor) in
            [(Algorithm::Olc, 0.035, Predictor::Zoh), (Algorithm::Molc, 0.137, Predictor::Trapezoid)]
        {
            let delay = Delay::from_seconds(seconds, study.dt).unwrap();
            assert!(!delay.is_whole());
            let law = Law { algorithm, delay, compensation: Compensation::Predictive, predictor };
            all.push((design, study, design.loop_controller(law).unwrap()));
        }
    }
    let replays = [Replay { name: "kobe", ground: &kobe()[0].1 }];
    let request = Request { name: "fractional", origin: "test", records: &replays, precision: Precision::Double };
    let source = export_c(all[0].0, &all[0].1.model, &all[0].2, &request).unwrap().code.source;
    assert!(source.contains("FILTER_B_PREVIOUS"), "{source}");
    let outputs = replay_each(&all, &host(), Precision::Double, &kobe(), true);
    assert_eq!(outputs.len(), 8);
    assert_bit_exact(&outputs);
}

/// The study's El Centro record at its dt.
fn el_centro() -> Vec<(String, Vec<f64>)> {
    let study = Study::load(&configs().join("elcentro.toml")).unwrap();
    let r = &study.records[0];
    vec![(r.name.clone(), resample(&r.record.acceleration, r.record.dt, study.dt, 1.0).unwrap())]
}

/// In double precision the replay is the engine's to the bit, open loop and closed loop.
fn assert_bit_exact(outputs: &[String]) {
    for text in outputs {
        assert!(text.contains("worst relative error 0.000e+00"), "{text}");
        assert_eq!(closed_loop_errors(text), (0.0, 0.0), "{text}");
    }
}

#[test]
fn every_law_of_the_paper_exported_to_c_gives_the_engine_s_forces() {
    assert_bit_exact(&every_law_on(&host(), Precision::Double, &el_centro()));
}

/// Every record of `data/earthquakes` (plain text and AT2), resampled to 0.01 s.
fn bundled_records() -> Vec<(String, Vec<f64>)> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/earthquakes");
    let mut paths: Vec<PathBuf> = Vec::new();
    for folder in [data.clone(), data.join("at2")] {
        for entry in std::fs::read_dir(folder).unwrap() {
            let path = entry.unwrap().path();
            let ext = path.extension().map(|e| e.to_ascii_lowercase());
            if ext.as_deref().is_some_and(|e| e == "txt" || e == "at2") {
                paths.push(path);
            }
        }
    }
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let r = read_record(p).unwrap();
            (p.file_name().unwrap().to_string_lossy().into_owned(), resample(&r.acceleration, r.dt, 0.01, 1.0).unwrap())
        })
        .collect()
}

/// The records the single-precision bound is checked on: every bundled record (37) with
/// `MPOLC_EXPORT_ALL_RECORDS=1`, which is how the bound was measured (README: the worst
/// errors over all of them); else every twelfth of them in name order (4), which the test
/// command checks. All of them add 6 CPU-seconds to the two single-precision tests (mostly
/// the engine's runs of 37 records per law: the vectors are a binary file, which the C
/// compiler does not read); the bound has four times the measured worst error as margin.
fn single_precision_records() -> Vec<(String, Vec<f64>)> {
    let all = std::env::var("MPOLC_EXPORT_ALL_RECORDS").is_ok_and(|v| v == "1");
    let records = bundled_records();
    assert!(records.len() >= 30, "{} records", records.len());
    let step = if all { 1 } else { 12 };
    records.into_iter().step_by(step).collect()
}

#[test]
fn in_single_precision_every_law_stays_within_the_stated_bound_on_the_bundled_records() {
    let records = single_precision_records();
    let outputs = every_law_on(&host(), Precision::Single, &records);
    for (i, text) in outputs.iter().enumerate() {
        println!("law {i}: {}", text.trim());
    }
    let worst = outputs.iter().map(|t| closed_loop_errors(t)).fold(0.0_f64, |w, (f, z)| w.max(f).max(z));
    println!("single precision, 18 laws × {} records: worst relative error {worst:.2e}", records.len());
    assert!(worst <= SINGLE_PRECISION_BOUND, "{worst}");
    // Not zero: float rounding is there, and the check could fail.
    assert!(worst > 1e-9, "{worst}");
}

#[test]
#[ignore = "cross-compiles for 32-bit ARM (hard float) and runs under QEMU: needs arm-linux-gnueabihf-gcc \
            and qemu-arm, which scripts/test.sh installs (scripts/arm-tools.sh) and runs this test with"]
fn on_32_bit_arm_every_law_exported_to_c_gives_the_engine_s_forces() {
    // ARMv7-A with VFPv3 (no fused multiply-add instructions to contract into), linked
    // statically so that QEMU's user-mode emulator needs no ARM root file system.
    let flags = ["-march=armv7-a", "-mfpu=vfpv3-d16", "-mfloat-abi=hard", "-static"];
    let arm = Target { cc: "arm-linux-gnueabihf-gcc".into(), flags: &flags, runner: Some("qemu-arm") };
    assert_bit_exact(&every_law_on(&arm, Precision::Double, &el_centro()));
    // Single precision: within the bound, which each replay checks (exits 1 beyond it).
    every_law_on(&arm, Precision::Single, &el_centro());
    // The laws fed by a Kalman filter alike, every other one (the host's tests build them
    // all; the cross builds of all 32, twice, took half a minute of the test command).
    let studies = designed(sensor_studies());
    let estimated: Vec<_> = estimated_laws(&studies).into_iter().step_by(2).collect();
    assert_bit_exact(&replay_each(&estimated, &arm, Precision::Double, &kobe(), true));
    replay_exports(&split_held(&estimated, &kobe()).0, &arm, true);
    // The compensations run as LTI laws, with the measured state: each at 25 ms (every
    // other law of `compensated`; the host builds them all).
    let [(study, design, full), _] = compensated();
    let full: Vec<_> = full.into_iter().step_by(2).map(|c| (&design, &study, c)).collect();
    assert_bit_exact(&replay_each(&full, &arm, Precision::Double, &el_centro(), true));
}

/// The compensations that run as LTI laws (`control::compensators`), each where it is
/// defined: OLC with all five, MOLC with the Smith predictor.
fn lti_laws(delays: [Delay; 2]) -> Vec<Law> {
    use Compensation::{Augmented, LatencyGain, Pade, Smith, Thiran};
    let mut all = Vec::new();
    for (algorithm, compensations) in
        [(Algorithm::Olc, &[Smith, LatencyGain, Augmented, Pade, Thiran][..]), (Algorithm::Molc, &[Smith])]
    {
        for &compensation in compensations {
            for delay in delays {
                all.push(Law { algorithm, delay, compensation, predictor: Predictor::Trapezoid });
            }
        }
    }
    all
}

/// [`lti_laws`] on `configs/compare.toml`'s Table 1 structure at 25 ms (2.5 steps) and
/// 6 steps, the first with a force limit (units of u); and on `configs/kobe-sensors.toml`
/// (fed by its Kalman filter, with its force limit and the lag it does not know) at 35 ms
/// and 20 steps.
fn compensated() -> [(Study, Design, Vec<LoopController>); 2] {
    let study = Study::load(&configs().join("compare.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let delays = [Delay::from_seconds(0.025, study.dt).unwrap(), Delay::steps(6)];
    let full: Vec<LoopController> = lti_laws(delays)
        .into_iter()
        .enumerate()
        .map(|(i, law)| {
            let c = design.controller(law).unwrap();
            LoopController::FullState(if i == 0 { c.with_input_limits(&[0.002]) } else { c })
        })
        .collect();
    let sensed = Study::load(&configs().join("kobe-sensors.toml")).unwrap();
    let sensed_design = Design::new(&sensed).unwrap();
    let delays = [Delay::from_seconds(0.035, sensed.dt).unwrap(), Delay::steps(20)];
    let estimated: Vec<LoopController> =
        lti_laws(delays).into_iter().map(|law| sensed_design.loop_controller(law).unwrap()).collect();
    assert!(estimated.iter().all(|c| matches!(c, LoopController::Estimated(_))));
    [(study, design, full), (sensed, sensed_design, estimated)]
}

#[test]
fn every_compensation_exported_to_c_gives_the_engine_s_forces() {
    let [(study, design, full), (sensed, sensed_design, estimated)] = compensated();
    assert_eq!((full.len(), estimated.len()), (12, 12));
    let code = full[0].controller().c_source("", Precision::Double);
    assert!(code.source.contains("LTI_F") && code.source.contains("LIMITS"), "{}", code.source);
    // A compensation's law reads z_k only; the paper's laws read d_k too.
    assert!(!code.reads_ground_acc && code.source.contains("(void)ground_acc;"));
    let predictive = Law { compensation: Compensation::Predictive, ..full[0].law() };
    let paper = design.controller(predictive).unwrap().c_source("", Precision::Double);
    assert!(paper.reads_ground_acc && paper.header.contains("ground_acc = d_k (m/s^2)"), "{}", paper.header);
    // And a law without any state: OLC's latency gain at half a step (no whole step to hold
    // in a line), whose v = D z is a product added to nalgebra's 0 over no column.
    let half = Law {
        algorithm: Algorithm::Olc,
        delay: Delay::from_seconds(0.005, study.dt).unwrap(),
        compensation: Compensation::LatencyGain,
        predictor: Predictor::Trapezoid,
    };
    let stateless = design.controller(half).unwrap();
    let source = stateless.c_source("", Precision::Double).source;
    assert!(!source.contains("lti_x") && source.contains("state->u_new[i] = 0.0"), "{source}");
    let full: Vec<_> =
        full.into_iter().chain([LoopController::FullState(stateless)]).map(|c| (&design, &study, c)).collect();
    assert_bit_exact(&replay_each(&full, &host(), Precision::Double, &el_centro(), true));
    let estimated: Vec<_> = estimated.into_iter().map(|c| (&sensed_design, &sensed, c)).collect();
    assert_bit_exact(&replay_each(&estimated, &host(), Precision::Double, &kobe(), true));
}

#[test]
fn in_single_precision_every_compensation_stays_within_the_stated_bound() {
    let [(study, design, full), (sensed, sensed_design, estimated)] = compensated();
    let full: Vec<_> = full.into_iter().map(|c| (&design, &study, c)).collect();
    let outputs = replay_each(&full, &host(), Precision::Single, &single_precision_records(), true);
    let estimated: Vec<_> = estimated.into_iter().map(|c| (&sensed_design, &sensed, c)).collect();
    let (estimated, held) = split_held(&estimated, &kobe());
    let count = estimated.len() + held.len();
    println!("{count} estimated compensated laws, {} of them held unstable (not replayed)", held.len());
    let outputs = [outputs, replay_exports(&estimated, &host(), true)].concat();
    let worst = outputs.iter().map(|t| closed_loop_errors(t)).fold(0.0_f64, |w, (f, z)| w.max(f).max(z));
    println!("single precision, {} compensated laws: worst relative error {worst:.2e}", outputs.len());
    assert!(worst > 1e-9 && worst <= SINGLE_PRECISION_BOUND, "{worst}");
}

#[test]
fn write_dir_writes_a_new_directory_and_replaces_only_an_export() {
    let study = Study::load(&configs().join("elcentro.toml")).unwrap();
    let design = Design::new(&study).unwrap();
    let records = el_centro();
    let replays = [Replay { name: &records[0].0, ground: &records[0].1[..100] }];
    let request = Request { name: "OLC", origin: "test", records: &replays, precision: Precision::Double };
    let controller = design.loop_controller(laws(&study)[0]).unwrap();
    let export = export_c(&design, &study.model, &controller, &request).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    export.write_dir(&out, false).unwrap();
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let mut expected: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    expected.sort();
    assert_eq!(names, expected);
    let err = export.write_dir(&out, false).unwrap_err().to_string();
    assert!(err.contains("already exists"), "{err}");
    export.write_dir(&out, true).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let err = export.write_dir(&out, true).unwrap_err().to_string();
    assert!(err.contains("notes.txt") && err.contains("not replaced"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    // Nothing left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}
