//! Where the benches leave their results for bench/report.py, and how they write them.

use std::path::{Path, PathBuf};

/// `$MPOLC_BENCH_OUT`, or the workspace's target/mpolc-bench.
pub fn out_dir() -> PathBuf {
    std::env::var_os("MPOLC_BENCH_OUT")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/mpolc-bench"), PathBuf::from)
}

/// Writes `value` as the file `name` of [`out_dir`] (created if missing) through a temporary
/// file and a rename, so that a bench stopped midway leaves no half-written result.
///
/// # Panics
/// If the folder or the file cannot be written (the message names the path).
pub fn write_json(name: &str, value: &serde_json::Value) {
    let out = out_dir();
    std::fs::create_dir_all(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    let (path, temp) = (out.join(name), out.join(format!("{name}.tmp")));
    let text = serde_json::to_string_pretty(value).expect("JSON");
    std::fs::write(&temp, text).unwrap_or_else(|e| panic!("{}: {e}", temp.display()));
    std::fs::rename(&temp, &path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}
