//! The real-time step of mpolc's loop as built, in `no_std` (with `alloc`, for storage sized
//! at run time; a step allocates nothing): the matrix-vector products every step is made of
//! ([`linalg`]) and the steady-state Kalman filter's step ([`filter`]). mpolc-core designs
//! the filter (its Riccati equation, in std) and runs its step from here, so the code a
//! target without std would run is the code every simulation runs.
//!
//! Everything is f64 and column-major; equations as in mpolc-core's `devices::estimator`.

#![no_std]

pub mod filter;
pub mod linalg;
