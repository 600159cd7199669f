//! Empty: Cargo resolves build dependencies only for a package with a build script (see
//! Cargo.toml).

fn main() {}
