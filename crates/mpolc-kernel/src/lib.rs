//! The real-time step of mpolc's loop as built, in `no_std` (with `alloc`, for storage sized
//! at run time; a step allocates nothing): the step of the control laws with their predictor
//! and of the compensated laws ([`law`]), the steady-state Kalman filter's step ([`filter`]),
//! and the matrix-vector products both are made of ([`linalg`]). mpolc-core designs the laws
//! and the filter (gains, predictors and Riccati equations, in std), puts their matrices in
//! a [`law::LawStep`] and a [`filter::Filter`], and runs every step from here, so the code a
//! target without std would run is the code every simulation and test runs.
//!
//! A step uses only +, −, ×, comparisons (`f64::clamp` for input limits) and copies, all in
//! `core`: no libm function. Everything is f64 and column-major; equations as in
//! mpolc-core's `control::controller` and `devices::estimator`.

#![no_std]

extern crate alloc;

pub mod filter;
pub mod law;
pub mod linalg;
