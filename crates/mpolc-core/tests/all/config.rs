//! Study files: every bad input is refused with one line naming the file, the key path and
//! what was wrong.

use std::path::{Path, PathBuf};

use mpolc_core::control::controller::Delay;
use mpolc_core::study::config::Study;

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn base() -> String {
    std::fs::read_to_string(configs().join("elcentro.toml")).unwrap()
}

/// Loads `text` as if it were `configs/test.toml` and returns the error message.
fn error(text: &str) -> String {
    let err = Study::from_toml(text, &configs().join("test.toml")).expect_err("must be refused").to_string();
    assert!(!err.contains('\n'), "one line: {err}");
    assert!(err.contains("test.toml"), "names the file: {err}");
    err
}

fn replaced(from: &str, to: &str) -> String {
    let text = base();
    assert!(text.contains(from), "template lacks {from}");
    text.replacen(from, to, 1)
}

#[test]
fn shipped_configs_load() {
    for name in ["elcentro.toml", "kobe.toml", "kobe-sensors.toml", "northridge.toml", "paper.toml"] {
        let study = Study::load(&configs().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(study.delays, [0, 10, 20, 30].map(Delay::steps));
    }
}

#[test]
fn units_n_cm_is_table_1_as_printed() {
    // Table 1 prints K in N/cm and C in N·s/cm; with units = "N-cm" the model equals SI.
    let table1 = replaced("units = \"SI\"", "units = \"N-cm\"")
        .replace("[[2741700.0, -1641600.0, 369100.0], [-1641600.0, 3022200.0, -1624800.0], [369100.0, -1624800.0, 1333600.0]]",
            "[[27417, -16416, 3691], [-16416, 30222, -16248], [3691, -16248, 13336]]")
        .replace("[[382.8, -57.3, 61.7], [-57.3, 456.9, -2.6], [61.7, -2.6, 437.5]]",
            "[[3.828, -0.573, 0.617], [-0.573, 4.569, -0.026], [0.617, -0.026, 4.375]]");
    let a = Study::from_toml(&table1, &configs().join("t.toml")).unwrap();
    let b = Study::from_toml(&base(), &configs().join("t.toml")).unwrap();
    assert!((a.model.stiffness() - b.model.stiffness()).amax() < 1e-6);
    assert!((a.model.damping() - b.model.damping()).amax() < 1e-9);
}

/// The base study with `[sensors]` of `outputs` and `noise` and an `[estimator]`.
fn sensors(outputs: &[&str], noise: &[f64]) -> String {
    let quoted: Vec<String> = outputs.iter().map(|o| format!("\"{o}\"")).collect();
    let noise: Vec<String> = noise.iter().map(|v| format!("{v:?}")).collect();
    format!(
        "{}\n[sensors]\noutputs = [{}]\nnoise-rms = [{}]\n[estimator]\nground-noise-rms = 1.0\n",
        base(),
        quoted.join(", "),
        noise.join(", ")
    )
}

/// The base study with `[actuators]` holding `line`.
fn actuators(line: &str) -> String {
    format!("{}\n[actuators]\n{line}\n", base())
}

#[test]
fn bad_inputs_name_the_key() {
    let cases: Vec<(String, &str, &str)> = vec![
        (replaced("dt = 0.01", "dt = 0.01\ncolour = 1"), "control.colour", "unknown field `colour`"),
        (replaced("dt = 0.01 ", "# "), "control", "missing field `dt`"),
        (replaced("dt = 0.01", "dt = \"fast\""), "control.dt", "invalid type"),
        (replaced("dt = 0.01", "dt = 0.0"), "control.dt", "must be a positive finite number of seconds"),
        (replaced("dt = 0.01", "dt = -1.0"), "control.dt", "must be a positive finite number of seconds"),
        (
            replaced("delays = [0, 10, 20, 30]", "delays = [0, -3]"),
            "control.delays[1]",
            "must be a whole number of steps from 0 to 1000, got -3",
        ),
        (
            replaced("delays = [0, 10, 20, 30]", "delays = [0, 1000]").replace("dt = 0.01 ", "dt = 1.0 "),
            "control.delays[1]",
            "not shorter than record",
        ),
        (replaced("delays = [0, 10, 20, 30]", "delays = [10, 10]"), "control.delays[1]", "repeats entry 0"),
        (
            replaced("algorithms = [\"olc\", \"molc\"]", "algorithms = [\"lqr\"]"),
            "control.algorithms[0]",
            "unknown variant `lqr`",
        ),
        (
            replaced("predictor = \"trapezoid\"", "predictor = \"euler\""),
            "control.predictor",
            "unknown variant `euler`",
        ),
        (replaced("[0.0, 0.0, 981.0]]", "[0.0, 981.0]]"), "model.mass", "rows have different lengths"),
        (
            replaced("[[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]", "[[981.0, 0.0], [0.0, 981.0]]"),
            "model.damping",
            "expected a 2×2 matrix, found 3×3",
        ),
        (
            replaced(
                "[[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]",
                "[[981.0, 0.0, 0.0], [0.0, -981.0, 0.0], [0.0, 0.0, 981.0]]",
            ),
            "model.mass",
            "not positive definite",
        ),
        (
            replaced(
                "[[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]",
                "[[981.0, 5.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]",
            ),
            "model.mass",
            "not symmetric",
        ),
        (replaced("[-1641600.0, 3022200.0", "[-1641601.0, 3022200.0"), "model.stiffness", "not symmetric"),
        (
            replaced("[[2741700.0, -1641600.0, 369100.0]", "[[-2741700.0, -1641600.0, 369100.0]"),
            "model.stiffness",
            "not positive semidefinite",
        ),
        (
            replaced("load-location = [[-981.0], [-981.0], [-981.0]]", "load-location = [[-981.0], [-981.0]]"),
            "model.load-location",
            "expected a 3×1 matrix",
        ),
        (
            replaced("control-weight = [[1488400.0]]", "control-weight = [[1488400.0, 0.0]]"),
            "control.control-weight",
            "expected a 1×1 matrix",
        ),
        (
            replaced("control-weight = [[1488400.0]]", "control-weight = [[-1.0]]"),
            "control.control-weight",
            "R: not symmetric positive definite",
        ),
        (replaced("state-weight = \"energy\"", "state-weight = \"kinetic\""), "control.state-weight", "invalid value"),
        (
            replaced("state-weight = \"energy\"", "state-weight = [[1.0]]"),
            "control.state-weight",
            "expected a 6×6 matrix",
        ),
        (
            replaced(
                "state-weight = \"energy\"",
                "state-weight = [[-1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0], [0, 0, 1.0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0], [0, 0, 0, 0, 1.0, 0], [0, 0, 0, 0, 0, 1.0]]",
            ),
            "control.state-weight",
            "Q: not symmetric positive semidefinite",
        ),
        (
            replaced("path = \"../data/earthquakes/elcentro_1940_rsn6_180.txt\"", "path = \"nowhere.txt\""),
            "record[0].path",
            "record not found",
        ),
        (
            replaced("path = \"../data/earthquakes/elcentro_1940_rsn6_180.txt\"", "path = \"../data\""),
            "record[0].path",
            "is a directory",
        ),
        (
            replaced(
                "scale = 1.0",
                "scale = 1.0\n[[record]]\npath = \"../data/earthquakes/elcentro_1940_rsn6_180.txt\"",
            ),
            "record[1].name",
            "two records are named `elcentro_1940_rsn6_180`",
        ),
        (
            replaced("[control]", "[control.olc]\ncontrol-weight = [[-5.0]]\n[control]"),
            "control.olc.control-weight",
            "R: not symmetric positive definite",
        ),
        (replaced("[control]\n", "[control]\n[control.x]\n"), "control.x", "unknown field `x`"),
        (format!("{}\n[plant]\nstiffness-scale = [0.0]\n", base()), "plant.stiffness-scale", "must be positive"),
        (format!("{}\n[plant]\ndamping-scale = []\n", base()), "plant.damping-scale", "lists no value"),
        (format!("{}\n[plant]\nmass-scale = [1.0]\n", base()), "plant.mass-scale", "unknown field `mass-scale`"),
        // The loop as built: [sensors], [estimator], [actuators].
        (sensors(&["speed:1"], &[0.1]), "sensors.outputs[0]", "`speed:1` is not an output"),
        (sensors(&["velocity:0"], &[0.1]), "sensors.outputs[0]", "floor 0 is outside 1…3"),
        (sensors(&["drift:4"], &[0.1]), "sensors.outputs[0]", "floor 4 is outside 1…3"),
        (
            sensors(&["displacement:3", "velocity:3"], &[0.1]),
            "sensors.noise-rms",
            "needs one value per output (2), got 1",
        ),
        (sensors(&["displacement:3"], &[-0.1]), "sensors.noise-rms[0]", "must be a finite number ≥ 0, got -0.1"),
        (
            sensors(&["displacement:3", "ground-acceleration"], &[0.1, 0.0]),
            "sensors.noise-rms[1]",
            "is 0 for a sensor that reads the ground acceleration directly (ground-acceleration)",
        ),
        (sensors(&[], &[]), "sensors.outputs", "lists no sensor"),
        (
            format!("{}\n[sensors]\noutputs = [\"displacement:3\"]\nnoise-rms = [0.1]\n", base()),
            "estimator",
            "[sensors] need an [estimator]",
        ),
        (format!("{}\n[estimator]\nground-noise-rms = 1.0\n", base()), "estimator", "no [sensors]"),
        (
            sensors(&["displacement:3"], &[0.1]).replace("ground-noise-rms = 1.0", "ground-noise-rms = -1.0"),
            "estimator.ground-noise-rms",
            "must be a positive finite number",
        ),
        (
            sensors(&["displacement:3"], &[0.1]).replace("ground-noise-rms = 1.0", "ground-noise-rms = 1.0\ngain = 2"),
            "estimator.gain",
            "unknown field `gain`",
        ),
        (actuators("force-limit = [0.0]"), "actuators.force-limit[0]", "must be a positive number of newtons"),
        (actuators("force-limit = [1.0, 2.0]"), "actuators.force-limit", "needs one value per actuator (1), got 2"),
        (actuators("time-constant = [-0.01]"), "actuators.time-constant[0]", "must be a finite number of seconds ≥ 0"),
        (actuators("time-constant = []"), "actuators.time-constant", "needs one value per actuator (1), got 0"),
    ];
    let mut failures = Vec::new();
    for (text, key, message) in &cases {
        let err = error(text);
        if !(err.contains(&format!(": {key}: ")) && err.contains(message)) {
            failures.push(format!("want `{key}` / `{message}`, got: {err}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn syntax_errors_give_the_line() {
    let err = error(&replaced("dt = 0.01", "dt = = 0.01"));
    let line = base().lines().position(|l| l.starts_with("dt = 0.01")).unwrap() + 1;
    assert!(err.contains(&format!("test.toml:{line}:")), "{err}");
}

#[test]
fn plant_variants_are_the_cartesian_product() {
    // Every design delay is ≥ 10, so an offset of −1 leaves every true delay ≥ 0.
    let text = format!(
        "{}\n[plant]\nstiffness-scale = [0.9, 1.1]\ndelay-offset = [0, 2, -1]\n",
        replaced("delays = [0, 10, 20, 30]", "delays = [10, 20, 30]")
    );
    let study = Study::from_toml(&text, &configs().join("t.toml")).unwrap();
    assert_eq!(study.plants.len(), 6);
    let (v, model) = &study.plants[5];
    assert_eq!((v.stiffness_scale, v.damping_scale, v.delay_offset), (1.1, 1.0, -1));
    assert!((model.stiffness() - study.model.stiffness() * 1.1).amax() < 1e-6);
}

#[test]
fn per_algorithm_control_weight_override() {
    let study = Study::load(&configs().join("paper.toml")).unwrap();
    let r = |i: usize| study.algorithms[i].1.r[(0, 0)];
    assert_eq!(r(0), 132.0 * 1488400.0);
    assert_eq!(r(1), 1488400.0);
}

/// The limits of `mpolc_core::limits` reach study files with the message Python gives for
/// the same value (tests/python/test_limits.py asserts the Python side of each pair).
#[test]
fn limits_are_the_shared_ones() {
    use mpolc_core::limits::{self, InputError, MAX_DELAY_STEPS};
    let cases = [
        (replaced("delays = [0, 10, 20, 30]", "delays = [0, 1001]"), "control.delays[1]", limits::delay(1001)),
        (replaced("dt = 0.01", "dt = -0.5"), "control.dt", limits::time_step(-0.5).map(|_| 0)),
    ];
    for (text, key, expected) in cases {
        let expected = expected.expect_err("out of the limits").to_string();
        assert!(error(&text).ends_with(&format!(": {key}: {expected}")), "{} vs {expected}", error(&text));
    }
    assert_eq!(
        limits::delay(MAX_DELAY_STEPS as i64 + 1).unwrap_err().at("delay_steps").to_string(),
        "delay_steps: must be a whole number of steps from 0 to 1000, got 1001"
    );
    assert_eq!(limits::delay(MAX_DELAY_STEPS as i64), Ok(MAX_DELAY_STEPS));
    let sweep = base()
        + "\n[sweep]\ncontrol-weight-factor = { from = 1.0, to = 1.0, count = 1 }\ndelays = { from = 0, to = 1001 }\n";
    assert!(error(&sweep).contains("sweep.delays.to: must be a whole number of steps from 0 to 1000, got 1001"));
    let too_many = limits::resampled_steps(2, 10.0, 1e-300).unwrap_err();
    assert!(matches!(too_many, InputError::TooManySteps { samples: 2, .. }), "{too_many:?}");
    assert!(too_many.to_string().ends_with("at most 100000000 are simulated"), "{too_many}");
    assert_eq!(limits::samples(&[]).unwrap_err().to_string(), "no acceleration samples");
    assert_eq!(limits::samples(&[0.0, f64::NAN]).unwrap_err().to_string(), "entry 1 is not finite (NaN)");
    assert_eq!(limits::finite(f64::INFINITY).unwrap_err().to_string(), "must be a finite number, got inf");
}

/// `[[record]] glob`: matching files in sorted order, named by their stems, relative to the
/// study file; an unreadable one refuses the study naming it, or is skipped and listed with
/// `keep_going`.
#[test]
fn record_globs() {
    use mpolc_core::study::config::LoadOptions;
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("recs")).unwrap();
    let data = configs().join("../data/earthquakes");
    for name in ["kobe_1995_nishi_akashi_000.txt", "elcentro_1940_rsn6_180.txt"] {
        std::fs::copy(data.join(name), dir.path().join("recs").join(name)).unwrap();
    }
    std::fs::write(dir.path().join("recs/zz_broken.txt"), "# dt_s: 0.01\n1.0\nabc\n").unwrap();
    std::fs::write(dir.path().join("recs/notes.md"), "not a record").unwrap();
    let text = replaced(
        "path = \"../data/earthquakes/elcentro_1940_rsn6_180.txt\"\nscale = 1.0",
        "glob = \"recs/*.txt\"\nscale = 0.5",
    );
    let study_path = dir.path().join("study.toml");
    std::fs::write(&study_path, &text).unwrap();
    let err = Study::load(&study_path).unwrap_err().to_string();
    assert!(err.contains("record[0].glob: ") && err.contains("zz_broken.txt: line 3"), "{err}");
    let study = Study::load_with(&study_path, &LoadOptions { keep_going: true, records: None }).unwrap();
    let names: Vec<&str> = study.records.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["elcentro_1940_rsn6_180", "kobe_1995_nishi_akashi_000"]);
    assert!(study.records.iter().all(|r| r.scale == 0.5));
    assert_eq!(study.skipped_records.len(), 1);
    assert!(study.skipped_records[0].path.ends_with("recs/zz_broken.txt"));
    assert!(study.skipped_records[0].reason.contains("expected one acceleration value"));
    assert_eq!(study.record_files, 3);
    // One part of the study: only the second file is read; none at all is allowed.
    let part = Study::load_with(&study_path, &LoadOptions { keep_going: false, records: Some(1..2) }).unwrap();
    assert_eq!(part.records.len(), 1);
    assert_eq!(part.records[0].name, "kobe_1995_nishi_akashi_000");
    let none = Study::load_with(&study_path, &LoadOptions { keep_going: false, records: Some(0..0) }).unwrap();
    assert!(none.records.is_empty() && none.record_files == 3);
    for (edit, key, message) in [
        ("glob = \"recs/*.AT2\"", "record[0].glob", "no file matches"),
        ("glob = \"none/*.txt\"", "record[0].glob", "none"),
        ("glob = \"recs/*.txt\"\nname = \"x\"", "record[0].name", "not with `glob`"),
        (
            "path = \"recs/kobe_1995_nishi_akashi_000.txt\"\nglob = \"recs/*.txt\"",
            "record[0]",
            "one of `path` or `glob`",
        ),
    ] {
        let t = text.replace("glob = \"recs/*.txt\"", edit);
        let e = Study::from_toml(&t, &study_path).unwrap_err().to_string();
        assert!(e.contains(&format!("{key}: ")) && e.contains(message), "{edit}: {e}");
    }
}
