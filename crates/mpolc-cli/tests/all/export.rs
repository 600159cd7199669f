//! `mpolc export` (issue 28 §1): the files it writes compile with the machine's C compiler
//! (warnings as errors) and replay the engine's forces, with the measured state or a
//! Kalman filter's estimate, for the paper's laws and the compensations run as LTI laws;
//! what it cannot export is refused with one line naming it, nothing written.

use std::path::Path;
use std::process::Command;

use super::common::{mpolc, stderr};

/// Compiles the export in `out` with the machine's C compiler (`CC`, warnings as errors)
/// and runs its replay: whether the replay passed, and what it printed.
fn build_and_replay(out: &Path) -> (bool, String) {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let flags = ["-std=c99", "-ffp-contract=off", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"];
    let built = Command::new(&cc)
        .args(flags)
        .args(["mpolc_controller.c", "test_main.c", "-o", "replay"])
        .current_dir(out)
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc:?} (set CC) could not be run: {e}"));
    assert!(built.status.success(), "{}", stderr(&built));
    // In the export's directory, where the replay finds test_vectors.bin.
    let replay = Command::new(out.join("replay")).current_dir(out).output().unwrap();
    (replay.status.success(), String::from_utf8_lossy(&replay.stdout).into_owned())
}

#[test]
fn the_exported_controller_compiles_and_replays_the_engine_to_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let o = mpolc(&[
        "export",
        "configs/elcentro.toml",
        "--algorithm",
        "molc",
        "--delay",
        "35ms",
        "--compensation",
        "predictive",
        "--predictor",
        "zoh",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("MPOLC (zoh) L=3.5") && readme.contains("dt = 0.01 s"), "{readme}");
    let (passed, text) = build_and_replay(&out);
    assert!(passed, "{text}");
    // The whole record (El Centro at 0.01 s), every force equal, open and closed loop.
    assert!(text.starts_with("steps 5372, worst relative error 0.000e+00"), "{text}");
    assert!(
        text.contains(
            "closed loop: steps 5372, worst relative error of the force 0.000e+00, of the top displacement 0.000e+00"
        ),
        "{text}"
    );
}

#[test]
fn a_single_precision_export_states_its_bound_and_keeps_it_in_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let args = ["export", "configs/elcentro.toml", "--algorithm", "olc", "--delay", "20", "--compensation"];
    let o = mpolc(&[&args[..], &["predictive", "--precision", "single", "--out", out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("`mpolc_real` is `float`") && readme.contains("Exit 1 above 1e-4"), "{readme}");
    let (passed, text) = build_and_replay(&out);
    assert!(passed && text.starts_with("closed loop: steps 5372,") && text.contains("(bound 1.0e-04)"), "{text}");
}

/// At 20 steps and at 35 ms (3.5 steps, which `mpolc export` used to refuse with sensors:
/// the filter's prediction then has B₁ u_{k−1}, `FILTER_B_PREVIOUS`).
#[test]
fn a_law_with_sensors_exports_its_kalman_filter_and_replays_the_loop_as_built_to_the_bit() {
    for delay in ["20", "35ms"] {
        exports_its_filter_at(delay);
    }
}

fn exports_its_filter_at(delay: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let args = ["export", "configs/kobe-sensors.toml", "--algorithm", "olc", "--delay", delay];
    let o = mpolc(&[&args[..], &["--compensation", "predictive", "--out", out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let source = std::fs::read_to_string(out.join("mpolc_controller.c")).unwrap();
    assert_eq!(source.contains("FILTER_B_PREVIOUS"), delay == "35ms", "{delay}");
    let header = std::fs::read_to_string(out.join("mpolc_controller.h")).unwrap();
    assert!(header.contains("#define MPOLC_SENSORS 4") && header.contains("const mpolc_real *y, mpolc_real *u_out"));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let sensors = "absolute-acceleration:1 (m/s^2), absolute-acceleration:2 (m/s^2), absolute-acceleration:3 (m/s^2), \
                   ground-acceleration (m/s^2)";
    assert!(readme.contains(sensors) && readme.contains("Kalman filter's A, B, E, C, D, M, W included"), "{readme}");
    let (passed, text) = build_and_replay(&out);
    // The study's Kobe record at 0.01 s, its sensors' noise, lag and force limit: every force equal.
    assert!(passed && text.starts_with("steps 4096, worst relative error 0.000e+00"), "{text}");
    assert!(text.contains("of the force 0.000e+00, of the top displacement 0.000e+00"), "{text}");
}

#[test]
fn a_compensation_run_as_an_lti_law_is_exported_and_replays_the_engine_to_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let args = ["--algorithm", "olc", "--delay", "25ms", "--compensation", "pade", "--out", out.to_str().unwrap()];
    let o = mpolc(&[&["export", "configs/compare.toml"][..], &args].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let header = std::fs::read_to_string(out.join("mpolc_controller.h")).unwrap();
    assert!(header.contains("#define MPOLC_LTI_STATES"), "{header}");
    // The law reads z_k only, and both the header and README.md say so of `ground_acc`.
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    for text in [&header, &readme] {
        assert!(text.contains("`ground_acc` not read") || text.contains("ground_acc = not read"), "{text}");
    }
    let (passed, text) = build_and_replay(&out);
    assert!(passed && text.starts_with("steps "), "{text}");
    assert!(text.contains("worst relative error 0.000e+00"), "{text}");
    assert!(text.contains("of the force 0.000e+00, of the top displacement 0.000e+00"), "{text}");
}

#[test]
fn what_cannot_be_exported_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for (config, args, says) in [
        ("configs/elcentro.toml", &["--algorithm", "pid"][..], "--algorithm: unknown variant `pid`"),
        ("configs/elcentro.toml", &["--algorithm", "olc", "--delay", "35 mss"], "--delay"),
        ("configs/elcentro.toml", &["--algorithm", "olc", "--delay", "-2"], "--delay"),
        (
            "configs/compare.toml",
            &["--algorithm", "molc", "--delay", "3", "--compensation", "pade"],
            "defined for OLC only",
        ),
        (
            "configs/elcentro.toml",
            &["--algorithm", "olc", "--precision", "half"],
            "--precision: unknown variant `half`",
        ),
        ("configs/missing.toml", &["--algorithm", "olc"], "configs/missing.toml: No such file"),
    ] {
        let out = dir.path().join("c");
        let o = mpolc(&[&["export", config][..], args, &["--out", out.to_str().unwrap()]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert_eq!(stderr(&o).trim().lines().count(), 1, "{}", stderr(&o));
        assert!(stderr(&o).matches(config).count() <= 1, "the file named once: {}", stderr(&o));
        assert!(!out.exists(), "{args:?}: nothing written");
    }
}
