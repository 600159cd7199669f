//! The checks behind the fuzz targets, shared by the libFuzzer binaries in
//! `fuzz_targets/` and by the stable-toolchain replays: `tests/replay.rs` here, and
//! `crates/mpolc-core/tests/all/fuzz_replay.rs`, which includes this file so that the root
//! workspace's `cargo test` replays the seeds without building this separate workspace.
//!
//! Each function must return normally for every input: a panic (including a failed
//! `assert!` on the invariants below) is a finding.

use std::io::Write;
use std::path::{Path, PathBuf};

use mpolc_core::ground::record::read_record;
use mpolc_core::limits;
use mpolc_core::structure::delay::Delay;
use mpolc_core::study::config::Study;
use mpolc_core::study::file_names::{STEM_MAX_BYTES, file_stem};

/// A per-process scratch file with the given extension (`txt`, `AT2`), written for each input.
fn scratch(extension: &str) -> PathBuf {
    std::env::temp_dir().join(format!("mpolc-fuzz-{}.{extension}", std::process::id()))
}

fn record(data: &[u8], extension: &str) {
    let path = scratch(extension);
    {
        let mut file = std::fs::File::create(&path).expect("create scratch record");
        file.write_all(data).expect("write scratch record");
    }
    let read = read_record(&path);
    // One file per process, rewritten for each input and removed after it.
    let _ = std::fs::remove_file(&path);
    match read {
        Ok(rec) => {
            assert!(rec.dt.is_finite() && rec.dt > 0.0, "accepted dt {}", rec.dt);
            assert!(!rec.acceleration.is_empty(), "accepted an empty record");
            assert!(rec.acceleration.iter().all(|a| a.is_finite()), "accepted a non-finite sample");
        }
        Err(e) => {
            let message = e.to_string();
            assert!(!message.is_empty());
        }
    }
}

/// Bytes → `<tmp>/mpolc-fuzz-<pid>.txt` → `read_record` (the plain format).
pub fn plain_record(data: &[u8]) {
    record(data, "txt");
}

/// Bytes → `<tmp>/mpolc-fuzz-<pid>.AT2` → `read_record` (the PEER AT2 format).
pub fn at2_record(data: &[u8]) {
    record(data, "AT2");
}

/// Bytes (if UTF-8) → `Study::from_toml(text, "/nonexistent/fuzz.toml")`. Record paths
/// are resolved against `/nonexistent` (and `$MPOLC_RECORDS_DIR`, unset when fuzzing), so
/// relative record paths are never found; absolute ones are read (`/dev/zero` among the
/// seeds: refused at once). An accepted study is checked against the limits of its
/// sections: `[plant]` true delays, `[sweep]`, `[excitation]` and the records.
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match Study::from_toml(text, Path::new("/nonexistent/fuzz.toml")) {
        Ok(study) => {
            assert!(study.dt.is_finite() && study.dt > 0.0);
            assert!(!study.records.is_empty());
            // [plant]: every true delay is a delay the loop can be built for.
            for (variant, _) in &study.plants {
                for &l in &study.delays {
                    let true_delay = l.plus_steps(variant.delay_offset);
                    assert!(
                        true_delay.is_some_and(|d| d <= Delay::steps(limits::MAX_DELAY_STEPS)),
                        "true delay {l} + {}",
                        variant.delay_offset
                    );
                }
            }
            // [sweep]: factors positive and finite, delays within the limit.
            if let Some(sweep) = &study.sweep {
                assert!(sweep.control_weight_factors.iter().all(|f| f.is_finite() && *f > 0.0));
                assert!(sweep.delays.iter().all(|&l| l <= Delay::steps(limits::MAX_DELAY_STEPS)));
            }
            // [excitation]: an intensity whose covariances are representable.
            if let Some(e) = &study.excitation {
                assert!(mpolc_core::ground::excitation::S0_RANGE.contains(&e.s0), "s0 {}", e.s0);
            }
            // Records: what the simulation takes, within the ground-acceleration cap.
            for r in &study.records {
                let cap = limits::MAX_GROUND_ACCELERATION / r.scale.abs();
                assert!(r.record.acceleration.iter().all(|a| a.abs() <= cap));
            }
        }
        Err(e) => {
            let message = e.to_string();
            assert!(!message.is_empty());
        }
    }
}

/// Runs `check` on every input of `target` under `fuzz_dir` (this crate's folder): the
/// seeds (`seeds/<target>/`) and, when present, the run corpus (`corpus/<target>/`) and
/// crash artifacts (`artifacts/<target>/`). Panics if there is no input at all.
pub fn replay(fuzz_dir: &Path, target: &str, check: fn(&[u8])) {
    let mut count = 0;
    for dir in ["seeds", "corpus", "artifacts"] {
        let Ok(entries) = std::fs::read_dir(fuzz_dir.join(dir).join(target)) else { continue };
        for entry in entries {
            let path = entry.expect("readable directory entry").path();
            if path.is_file() {
                let data = std::fs::read(&path).expect("readable input");
                eprintln!("{}", path.display());
                check(&data);
                count += 1;
            }
        }
    }
    assert!(count > 0, "no inputs for {target}");
    eprintln!("{target}: {count} inputs replayed");
}

/// Bytes (if UTF-8) as a record name → [`file_stem`], the stem of that record's files under
/// `--out`: it must be a single, visible file name inside the directory — non-empty, at most
/// [`STEM_MAX_BYTES`], only letters, digits, `-`, `_` and `.`, not starting with a dot — and
/// the same for the same name.
pub fn file_name(data: &[u8]) {
    let Ok(name) = std::str::from_utf8(data) else { return };
    let stem = file_stem(name);
    assert!(!stem.is_empty(), "empty stem for {name:?}");
    assert!(stem.len() <= STEM_MAX_BYTES, "{} bytes for {name:?}", stem.len());
    assert!(!stem.starts_with('.'), "hidden or parent stem {stem:?}");
    assert!(stem.chars().all(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | '.')), "stem {stem:?}");
    assert_eq!(file_stem(name), stem, "not deterministic");
}
