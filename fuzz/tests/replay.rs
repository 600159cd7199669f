//! Replays the seeds (`seeds/<target>/`) and, when present, the run corpus
//! (`corpus/<target>/`) and crash artifacts (`artifacts/<target>/`) through the fuzz
//! checks on the stable toolchain: `cargo test --manifest-path fuzz/Cargo.toml`.

use std::path::Path;

fn replay(target: &str, check: fn(&[u8])) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut count = 0;
    for dir in ["seeds", "corpus", "artifacts"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir).join(target)) else { continue };
        for entry in entries {
            let path = entry.unwrap().path();
            if path.is_file() {
                let data = std::fs::read(&path).unwrap();
                eprintln!("{}", path.display());
                check(&data);
                count += 1;
            }
        }
    }
    assert!(count > 0, "no inputs for {target}");
    eprintln!("{target}: {count} inputs replayed");
}

#[test]
fn plain_record() {
    replay("plain_record", mpolc_fuzz::plain_record);
}

#[test]
fn at2_record() {
    replay("at2_record", mpolc_fuzz::at2_record);
}

#[test]
fn config() {
    replay("config", mpolc_fuzz::config);
}
