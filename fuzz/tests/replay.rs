//! Replays the seeds (`seeds/<target>/`) and, when present, the run corpus
//! (`corpus/<target>/`) and crash artifacts (`artifacts/<target>/`) through the fuzz
//! checks on the stable toolchain: `cargo test --manifest-path fuzz/Cargo.toml`.

use std::path::Path;

use mpolc_fuzz::replay;

fn here() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn plain_record() {
    replay(here(), "plain_record", mpolc_fuzz::plain_record);
}

#[test]
fn at2_record() {
    replay(here(), "at2_record", mpolc_fuzz::at2_record);
}

#[test]
fn config() {
    replay(here(), "config", mpolc_fuzz::config);
}

#[test]
fn file_name() {
    replay(here(), "file_name", mpolc_fuzz::file_name);
}
