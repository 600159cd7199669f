//! What a loop does, computed from the loop itself (no study file).
//!
//! - [`simulate`]: the allocation-free simulation of Eq. (5), fixed-size where it can be;
//!   [`hardware_run`]: the loop as built (sensors, filter, limits, lag), fixed-size where it
//!   can be too (its loop in the private `hardware_loop`); [`history`]: how a run ended and
//!   its histories.
//! - [`metrics`]: K_d and K_u (Eq. 46–47) and the peaks and RMS of every response,
//!   accumulated in the loop.
//! - [`criteria`]: the benchmark evaluation criteria of a run, ratios to the uncontrolled
//!   run of its record.
//! - [`frequency`]: frequency responses and spectral radii of closed loops.
//! - [`margins`]: stability against the true delay, and the stable intervals of it.
//! - [`stationary`]: exact stationary RMS under random ground motion (Lyapunov).

pub mod criteria;
pub mod frequency;
mod hardware_loop;
pub mod hardware_run;
pub mod history;
pub mod margins;
pub mod metrics;
pub mod simulate;
pub mod stationary;
