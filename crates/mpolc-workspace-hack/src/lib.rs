//! No code: this crate only fixes the features of dependencies so that every build of the
//! workspace compiles them once (Cargo.toml).
