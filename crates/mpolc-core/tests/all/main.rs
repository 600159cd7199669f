//! mpolc-core's integration tests, as modules of one test binary: one link in place of one
//! per file (release links with LTO dominated `scripts/test.sh`, issue 13). Filter by
//! module, e.g. `cargo test -p mpolc-core --test all riccati::`.
//! `no_alloc.rs` stays a binary of its own: its counting `#[global_allocator]` would
//! otherwise be installed for every test here.

mod common;

mod bounded;
mod building;
mod built_kernel;
mod compensation;
mod config;
mod criteria;
mod darex;
mod detect;
mod drift;
mod edges;
mod excitation;
mod export_c;
mod export_property;
mod fe_scale;
mod fractional;
mod frames;
mod frequency;
mod fuzz_replay;
mod gains;
mod hardware;
mod kernel_law;
mod law_stability;
mod layout;
mod limits_table;
mod lyapunov;
mod matrix_files;
mod metrics;
mod nyquist;
mod one_loop;
mod paper;
mod predictor;
mod properties;
mod random;
mod record;
mod reduce;
mod reference;
mod riccati;
mod running_sum;
mod schur;
mod stationary;
mod true_delay;
mod units;
