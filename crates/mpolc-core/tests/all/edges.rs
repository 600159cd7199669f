//! Issue 31 §2 and §4: sizes that would reach an allocation, files that are not records,
//! and numbers at the edges of f64 are refused at load time with the key (or file and line)
//! they are about; nothing panics, aborts or hangs.

use std::path::{Path, PathBuf};

use mpolc_core::control::controller::Delay;
use mpolc_core::control::controller::{Algorithm, Compensation, Controller, Gains, Law, StepError};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::estimator::EstimatorError;
use mpolc_core::ground::excitation::{Amplitude, KanaiTajimi, SynthSpec, synthesize};
use mpolc_core::ground::record::read_record;
use mpolc_core::limits;
use mpolc_core::numerics::kalman_riccati::{KalmanRiccatiError, solve_rank_one};
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::Study;
use nalgebra::DMatrix;

/// A scratch folder of its own per test (tests run in parallel), removed when dropped.
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("mpolc-edges-{name}-")).tempdir().unwrap()
}

const MODEL: &str = r#"[model]
mass = [[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]
stiffness = [[2741700.0, -1641600.0, 369100.0], [-1641600.0, 3022200.0, -1624800.0], [369100.0, -1624800.0, 1333600.0]]
damping = [[382.8, -57.3, 61.7], [-57.3, 456.9, -2.6], [61.7, -2.6, 437.5]]
control-location = [[1204140.8944], [0.0], [0.0]]
load-location = [[-981.0], [-981.0], [-981.0]]
[control]
dt = 0.01
control-weight = [[1488400.0]]
delays = [0, 10]
"#;

/// A study of [`MODEL`] plus `extra`, on the record `record` (relative to `dir`).
fn study(_dir: &Path, extra: &str, record: &str) -> String {
    format!("{MODEL}{extra}\n[[record]]\npath = \"{record}\"\n")
}

fn write_record(dir: &Path, name: &str, values: &[f64]) {
    let mut text = String::from("# dt_s: 0.01\n");
    for v in values {
        text.push_str(&format!("{v:e}\n"));
    }
    std::fs::write(dir.join(name), text).unwrap();
}

fn wave() -> Vec<f64> {
    (0..200).map(|k| (0.3 * k as f64).sin()).collect()
}

fn load_error(dir: &Path, text: &str) -> String {
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    let e = Study::load(&path).expect_err("must be refused").to_string();
    assert!(!e.contains('\n'), "one line: {e}");
    e
}

#[test]
fn delay_offsets_that_overflow_or_make_a_negative_delay_are_refused_with_their_key() {
    let folder = scratch("offsets");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    for (offset, expect) in [
        ("9223372036854775807", "plant.delay-offset[0]: design delay 0 + offset 9223372036854775807"),
        ("-9223372036854775808", "plant.delay-offset[0]: design delay 0 + offset -9223372036854775808"),
        ("100000", "plant.delay-offset[0]: design delay 0 + offset 100000 gives a true delay of 100000"),
        ("1000000000", "gives a true delay of 1000000000 steps; it must be from 0 to 1000"),
        ("991", "plant.delay-offset[0]: design delay 10 + offset 991 gives a true delay of 1001"),
        ("-1", "plant.delay-offset[0]: design delay 0 + offset -1 gives a true delay of -1"),
        ("-100", "design delay 0 + offset -100"),
    ] {
        let e = load_error(dir, &study(dir, &format!("[plant]\ndelay-offset = [{offset}]\n"), "r.txt"));
        assert!(e.contains(expect), "{offset}: {e}");
    }
    // The second offset is named, and an offset that fits every delay loads.
    let e = load_error(dir, &study(dir, "[plant]\ndelay-offset = [0, -11]\n", "r.txt"));
    assert!(e.contains("plant.delay-offset[1]: design delay 0 + offset -11"), "{e}");
    let path = dir.join("ok.toml");
    std::fs::write(&path, study(dir, "[plant]\ndelay-offset = [0, 990]\n", "r.txt")).unwrap();
    assert_eq!(Study::load(&path).unwrap().plants.len(), 2);
    assert_eq!(limits::true_delay(10, 990), Ok(1000));
    assert!(limits::true_delay(usize::MAX, 1).is_err());
}

#[test]
fn records_are_read_only_from_regular_files_within_the_cap() {
    let folder = scratch("special");
    let dir = folder.path();
    // /dev/zero never ends: refused before it is read, with no allocation.
    let e = read_record(Path::new("/dev/zero")).unwrap_err().to_string();
    assert!(e.contains("/dev/zero") && e.contains("not a regular file"), "{e}");
    let fifo = dir.join("fifo.txt");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    // Opening a FIFO blocks until a writer comes: this must return at once.
    let e = read_record(&fifo).unwrap_err().to_string();
    assert!(e.contains("fifo.txt") && e.contains("not a regular file"), "{e}");
    let e = read_record(dir).unwrap_err().to_string();
    assert!(e.contains("is a directory"), "{e}");
    // A file larger than the cap (sparse: no disk space) is refused with its size and the cap.
    let big = dir.join("big.txt");
    std::fs::File::create(&big).unwrap().set_len(limits::MAX_RECORD_BYTES + 1).unwrap();
    let e = read_record(&big).unwrap_err().to_string();
    assert!(e.contains(&format!("{} bytes", limits::MAX_RECORD_BYTES + 1)), "{e}");
    assert!(e.contains(&format!("at most {} bytes", limits::MAX_RECORD_BYTES)), "{e}");
    // The study file itself too.
    let e = Study::load(Path::new("/dev/zero")).unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
    let e = Study::load(&fifo).unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
}

#[test]
fn errors_name_the_line_without_quoting_the_file() {
    let folder = scratch("quote");
    let dir = folder.path();
    let secret = "root:x:0:0:root:/root:/bin/bash";
    for (name, text, line) in [
        ("passwd", format!("{secret}\nmore\n"), 1),
        ("dt.txt", format!("# dt_s: {secret}\n1.0\n"), 1),
        ("value.txt", format!("# dt_s: 0.01\n1.0\n{secret}\n"), 3),
        ("inf.txt", format!("# dt_s: 0.01\n1.0\ninf\n{secret}\n"), 3),
    ] {
        std::fs::write(dir.join(name), &text).unwrap();
        let e = read_record(&dir.join(name)).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(&format!("line {line}:")), "{e}");
        assert!(!e.contains("root:x") && !e.contains('`'), "quotes the file: {e}");
    }
    // No `# dt_s` at all (/etc/passwd-like): the line of the first value that is not one.
    std::fs::write(dir.join("two.txt"), "# dt_s: 0.01\n# dt_s: 0.02\n1.0\n").unwrap();
    let e = read_record(&dir.join("two.txt")).unwrap_err().to_string();
    assert!(e.contains("line 2: second `# dt_s:` header (the first is on line 1)"), "{e}");
    std::fs::write(dir.join("npts.txt"), "# dt_s: 0.01\n# npts: 1\n# npts: 1\n1.0\n").unwrap();
    let e = read_record(&dir.join("npts.txt")).unwrap_err().to_string();
    assert!(e.contains("line 3: second `# npts:` header"), "{e}");
}

#[test]
fn a_glob_works_from_the_study_s_own_folder() {
    // A study given as `g_top.toml` has the empty path as its folder. Cargo runs the tests
    // in the crate's folder, which holds `Cargo.toml`: the pattern is matched there, and the
    // match stays relative, as a `path` would.
    assert_eq!(
        mpolc_core::ground::record::glob(Path::new(""), "Cargo.tom?").unwrap(),
        vec![PathBuf::from("Cargo.toml")]
    );
    assert_eq!(mpolc_core::ground::record::glob(Path::new(""), "no_such_*.zzz").unwrap(), Vec::<PathBuf>::new());
    let folder = scratch("glob");
    let dir = folder.path();
    write_record(dir, "top_1.txt", &wave());
    write_record(dir, "top_2.txt", &wave());
    std::fs::write(dir.join("g_top.toml"), format!("{MODEL}\n[[record]]\nglob = \"top_*.txt\"\n")).unwrap();
    assert_eq!(Study::load(&dir.join("g_top.toml")).unwrap().records.len(), 2);
}

#[test]
fn range_tables_given_as_lists_name_the_key() {
    let folder = scratch("sweep");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    let e = load_error(dir, &study(dir, "[sweep]\ncontrol-weight-factor = [1.0, 2.0, 3]\n", "r.txt"));
    assert!(e.contains("sweep.control-weight-factor") && e.contains("a table"), "{e}");
    assert!(!e.contains("usize"), "{e}");
    let e = load_error(
        dir,
        &study(dir, "[sweep]\ncontrol-weight-factor = { from = 1.0, to = 2.0, count = 2 }\ndelays = [0, 3]\n", "r.txt"),
    );
    assert!(e.contains("sweep.delays") && e.contains("a table"), "{e}");
}

#[test]
fn ground_accelerations_beyond_the_cap_are_refused() {
    let folder = scratch("ground");
    let dir = folder.path();
    let mut values = wave();
    values[20] = 1e308;
    write_record(dir, "huge.txt", &values);
    let e = load_error(dir, &study(dir, "", "huge.txt"));
    assert!(e.contains("record[0].path") && e.contains("entry 20 is 1e308"), "{e}");
    write_record(dir, "r.txt", &wave());
    let e = load_error(dir, &format!("{MODEL}\n[[record]]\npath = \"r.txt\"\nscale = 1e300\n"));
    assert!(e.contains("record[0].path") && e.contains("scale 1e300: entry 1 is 2.955"), "{e}");
    assert!(limits::samples(&[1.0, -2e100]).is_err());
    assert!(limits::samples(&[1.0, -1e100]).is_ok());
}

#[test]
fn a_zero_uncontrolled_peak_does_not_make_a_law_diverge() {
    let folder = scratch("zero-peak");
    let dir = folder.path();
    write_record(dir, "one.txt", &[1.0]);
    let mut end = vec![0.0; 199];
    end.push(1.0);
    write_record(dir, "end.txt", &end);
    for name in ["one.txt", "end.txt"] {
        let path = dir.join("s.toml");
        let delays = if name == "one.txt" { "delays = [0]" } else { "delays = [0, 10]" };
        std::fs::write(&path, study(dir, "", name).replace("delays = [0, 10]", delays)).unwrap();
        let report = mpolc_core::study::suite::run(&Study::load(&path).unwrap(), false).unwrap();
        for r in report.results.iter().filter(|r| r.spectral_radius < 1.0) {
            assert!(r.stable, "{name}: {} L = {} ρ = {} called unstable", r.algorithm, r.delay, r.spectral_radius);
        }
    }
    assert_eq!(mpolc_core::study::suite::divergence_bound(0.0), f64::INFINITY);
    assert_eq!(mpolc_core::study::suite::divergence_bound(2.0), 2e6);
}

#[test]
fn synthetic_records_that_cannot_be_represented_are_refused() {
    let model = KanaiTajimi::new(15.6, 0.6, Some(1.0), None, None).unwrap();
    let spec = |amplitude| SynthSpec { duration: 2.0, dt: 0.01, seed: 1, envelope: None, amplitude };
    // An RMS near f64::MAX makes the peak samples overflow (a PGA target cannot: every
    // sample is at most the PGA).
    let e = synthesize(&model, &spec(Amplitude::Rms(1e308))).unwrap_err();
    assert_eq!(e.key(), "target-rms", "{e}");
    let acc = synthesize(&model, &spec(Amplitude::Pga(1.7e308))).unwrap();
    assert!(acc.iter().all(|a| a.is_finite()));
    // 1e300 is representable: the samples, their peak and RMS are finite.
    let acc = synthesize(&model, &spec(Amplitude::Rms(1e300))).unwrap();
    assert!(acc.iter().all(|a| a.is_finite()));
    let mut text = Vec::new();
    mpolc_core::ground::excitation::write_record(&mut text, &model, &spec(Amplitude::Rms(1e300)), &acc).unwrap();
    let text = String::from_utf8(text).unwrap();
    assert!(!text.contains("inf") && !text.contains("NaN"), "{}", &text[..600]);
    let rms_line = text.lines().find(|l| l.starts_with("# rms_m_s2:")).unwrap();
    let rms: f64 = rms_line.trim_start_matches("# rms_m_s2:").trim().parse().unwrap();
    assert!((rms / 1e300 - 1.0).abs() < 1e-9, "{rms}");
    // Kanai–Tajimi values whose numbers overflow or vanish name their own key.
    for (args, key) in [
        ((1e300, Some(1.0), None), "omega-g"),
        ((15.6, Some(1e300), None), "rms"),
        ((15.6, Some(1e-300), None), "rms"),
        ((15.6, None, Some(1e-300)), "s0"),
    ] {
        let ((w, rms, s0), key) = (args, key);
        let e = KanaiTajimi::new(w, 0.6, rms, s0, None).unwrap_err();
        assert_eq!(e.key(), key, "{e}");
    }
}

#[test]
fn a_controller_step_that_overflows_is_an_error_and_changes_nothing() {
    let model = Model::chung_tendon_3();
    let ss = model.state_space();
    let plant = mpolc_core::structure::discretize::discretize(&ss, 0.01).unwrap();
    let q = mpolc_core::study::config::energy_weight(&model);
    let r = nalgebra::DMatrix::from_element(1, 1, 1488400.0);
    let molc = mpolc_core::control::gains::molc_gains(&plant.a, &plant.b, &q, &r).unwrap();
    let law = Law {
        algorithm: Algorithm::Molc,
        delay: Delay::steps(10),
        compensation: Compensation::Predictive,
        predictor: Predictor::Trapezoid,
    };
    let mut c = Controller::new(&ss, &plant, Gains::Molc(&molc), law).unwrap();
    let mut twin = c.clone();
    let z = [1e-3, 0.0, 0.0, 0.0, 0.0, 0.0];
    for _ in 0..5 {
        c.try_step(&z, 0.1).unwrap();
        twin.step(&z, 0.1);
    }
    assert_eq!(c.try_step(&[1e308; 6], 0.0), Err(StepError::Overflow));
    // The refused step left it as it was: it goes on exactly like its twin.
    for k in 0..30 {
        let d = (0.2 * k as f64).sin();
        assert_eq!(c.try_step(&z, d).unwrap(), twin.step(&z, d));
    }
}

/// `[sensors]` of the three floors' absolute accelerations and the ground's, with sensor
/// noise `noise` (m/s²) and ground noise `ground` (m/s²) for the estimator.
fn sensor_sections(noise: [f64; 4], ground: f64) -> String {
    let noise: Vec<String> = noise.iter().map(|v| format!("{v:e}")).collect();
    format!(
        "[sensors]\noutputs = [\"absolute-acceleration:1\", \"absolute-acceleration:2\", \
         \"absolute-acceleration:3\", \"ground-acceleration\"]\nnoise-rms = [{}]\n\
         [estimator]\nground-noise-rms = {ground:e}\n",
        noise.join(", ")
    )
}

#[test]
fn noise_beyond_what_the_filter_design_can_square_names_its_key() {
    let folder = scratch("noise");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    for (noise, ground, expect) in [
        ([0.05, 1e300, 0.05, 0.05], 1.0, "sensors.noise-rms[1]: is 1e300, outside 1e-75…1e75"),
        ([0.05, 0.05, 0.05, 1e-200], 1.0, "sensors.noise-rms[3]: is 1e-200, outside 1e-75…1e75"),
        ([0.05; 4], 1e300, "estimator.ground-noise-rms: is 1e300, outside 1e-75…1e75"),
        ([0.05; 4], 1e-300, "estimator.ground-noise-rms: is 1e-300, outside 1e-75…1e75"),
    ] {
        let e = load_error(dir, &study(dir, &sensor_sections(noise, ground), "r.txt"));
        assert!(e.contains(expect), "{noise:?} {ground}: {e}");
        assert!(e.contains("the Kalman filter is designed with the variances"), "{e}");
    }
    // At the ends of the range the filter's Riccati equation gets finite matrices: it may
    // still fail for so wide a spread of noises, but not on an overflow. Inside, it works.
    let path = dir.join("ends.toml");
    std::fs::write(&path, study(dir, &sensor_sections([0.05, 1e-75, 0.05, 0.05], 1e75), "r.txt")).unwrap();
    if let Err(e) = Study::load(&path) {
        assert!(!e.to_string().contains("not finite"), "{e}");
    }
    let path = dir.join("ok.toml");
    std::fs::write(&path, study(dir, &sensor_sections([0.05, 1e-3, 0.05, 0.05], 10.0), "r.txt")).unwrap();
    assert!(Study::load(&path).unwrap().hardware.sensors.is_some());
}

#[test]
fn nearly_exact_full_state_sensors_are_accepted_and_a_failed_filter_riccati_is_named_as_the_filter_s() {
    let folder = scratch("filter-dare");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    // Every displacement and velocity measured nearly exactly: the filter's DARE failed
    // here before issue 27 ("the doubling settled … not the stabilizing solution").
    let outputs = (1..=3).flat_map(|i| [format!("\"displacement:{i}\""), format!("\"velocity:{i}\"")]);
    let sensors = format!(
        "[sensors]\noutputs = [{}]\nnoise-rms = [1e-12, 1e-12, 1e-12, 1e-12, 1e-12, 1e-12]\n\
         [estimator]\nground-noise-rms = 1.0\n",
        outputs.collect::<Vec<_>>().join(", ")
    );
    let path = dir.join("s.toml");
    std::fs::write(&path, study(dir, &sensors, "r.txt")).unwrap();
    Study::load(&path).unwrap();
    // An unstable mode no sensor sees (the estimator refuses it before this solve): the
    // recursion never reaches a stable filter, and the error says which equation failed.
    let a = DMatrix::from_element(1, 1, 1.1);
    let e = solve_rank_one(
        &a,
        &DMatrix::zeros(1, 1),
        &DMatrix::from_element(1, 1, 1.0),
        1.0,
        &DMatrix::identity(1, 1),
        None,
    )
    .expect_err("no stabilizing solution");
    assert!(matches!(e, KalmanRiccatiError::NotStabilizing { .. }), "{e:?}");
    let message = EstimatorError::from(e).to_string();
    assert!(message.starts_with("the Kalman filter's Riccati equation: no stabilizing solution after "), "{message}");
    assert!(!message.contains("Eq. 10"), "the OLC's equation is not the filter's: {message}");
}

#[test]
fn a_load_location_whose_responses_overflow_is_refused_and_one_at_the_cap_runs_finite() {
    let folder = scratch("load-location");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    let with_load = |load: &str| study(dir, "", "r.txt").replace("[[-981.0], [-981.0], [-981.0]]", load);
    let e = load_error(dir, &with_load("[[-1e300], [-981.0], [-981.0]]"));
    assert!(e.contains("model.load-location: row 0 of M⁻¹E₁ is -1.019") && e.contains("above the 1e40"), "{e}");
    // At the cap, M⁻¹E₁ = −10⁴⁰·1, on a record scaled to its largest |a_g| ≈ 10¹⁰⁰: every
    // metric of every run is finite.
    let text =
        with_load("[[-981e40], [-981e40], [-981e40]]").replace("path = \"r.txt\"", "path = \"r.txt\"\nscale = 9e99");
    let path = dir.join("cap.toml");
    std::fs::write(&path, text).unwrap();
    let report = mpolc_core::study::suite::run(&Study::load(&path).unwrap(), false).unwrap();
    let mut checked = 0;
    for m in report.results.iter().filter_map(|r| r.metrics.as_ref()) {
        let all = [&m.rms_displacement_m, &m.peak_displacement_m, &m.rms_drift_m, &m.rms_absolute_acceleration_m_s2];
        assert!(all.iter().all(|v| v.iter().all(|x| x.is_finite())), "{m:?}");
        assert!(m.rms_base_shear_n.is_finite() && m.rms_control_force_n.iter().all(|f| f.is_finite()), "{m:?}");
        assert!(m.peak_top_displacement_m() > 1e90, "the ground moved the structure: {m:?}");
        checked += 1;
    }
    assert!(checked >= 2, "the uncontrolled run and a controlled one have metrics");
}

#[test]
fn an_actuator_lag_far_below_the_step_names_its_key() {
    let folder = scratch("lag");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    let e = load_error(dir, &study(dir, "[actuators]\ntime-constant = [1e-300]\n", "r.txt"));
    assert!(
        e.contains("actuators.time-constant[0]: dt/τ (write 0 for no lag) is 1e298 at dt = 0.01 s, above 1e6"),
        "{e}"
    );
    assert!(!e.contains("overflows"), "{e}");
    assert_eq!(limits::lag_time_constant(1e-8, 0.01), Ok(1e-8));
    assert_eq!(limits::lag_time_constant(0.0, 0.01), Ok(0.0));
}

#[test]
fn a_mass_too_small_for_the_step_names_the_mass() {
    let folder = scratch("mass");
    let dir = folder.path();
    write_record(dir, "r.txt", &wave());
    let text = study(dir, "", "r.txt")
        .replace("[[981.0, 0.0, 0.0]", "[[1e-300, 0.0, 0.0]")
        .replace("[[-981.0], [-981.0]", "[[-1e-300], [-981.0]");
    let e = load_error(dir, &text);
    assert!(e.contains("model.mass: row 0 of M⁻¹K·dt² is 2.7417"), "{e}");
    assert!(!e.contains("control.dt") && !e.contains("overflows for dt"), "{e}");
}
