//! How a bench binary was started.

/// Whether criterion times the benches: `cargo bench` passes `--bench`. `cargo test
/// --benches` (the test command) does not, and criterion then runs each bench once so that
/// it cannot rot; the benches then take their smallest sizes only, whose code paths are
/// the larger ones' (in test mode the large sizes' set-up took most of the benches' 7 s).
pub fn timed() -> bool {
    std::env::args().any(|a| a == "--bench")
}

/// All of `sizes` when timed, the first in test mode ([`timed`]).
pub fn sizes(sizes: &[usize]) -> &[usize] {
    if timed() { sizes } else { &sizes[..1] }
}
