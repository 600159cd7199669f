//! The loop as built around a controller: what measures, what estimates, what pushes.
//!
//! - [`sensors`]: what is measured, with noise; [`estimator`]: the Kalman filter that turns
//!   measurements into the state the laws need.
//! - [`actuator`]: force limits and first-order lag.
//! - [`assembly`]: the hardware of a loop, the true plant it acts on, and the controller the
//!   loop runs (full state or estimated).

pub mod actuator;
pub mod assembly;
pub mod estimator;
pub mod sensors;
