//! The fuzz targets' checks (`fuzz/src/lib.rs`, included as a module) replayed over their
//! seeds, corpus and artifacts by the workspace's own `cargo test`, so that
//! `scripts/test.sh` need not build the separate fuzz workspace (issue 13, part 5).

#[path = "../../../../fuzz/src/lib.rs"]
mod mpolc_fuzz;

use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

#[test]
fn plain_record() {
    mpolc_fuzz::replay(&fuzz_dir(), "plain_record", mpolc_fuzz::plain_record);
}

#[test]
fn at2_record() {
    mpolc_fuzz::replay(&fuzz_dir(), "at2_record", mpolc_fuzz::at2_record);
}

#[test]
fn config() {
    mpolc_fuzz::replay(&fuzz_dir(), "config", mpolc_fuzz::config);
}

#[test]
fn file_name() {
    mpolc_fuzz::replay(&fuzz_dir(), "file_name", mpolc_fuzz::file_name);
}
