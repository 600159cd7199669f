//! The control laws.
//!
//! - [`gains`]: the OLC gain (Eq. 10–12) and the MOLC gains of the augmented problem
//!   (Eq. 18–31).
//! - [`predictor`]: the prediction of the state across the delay (Eq. 41–45).
//! - [`controller`]: the six laws as one allocation-free step (Eq. 11, 31–35, 41–45), their
//!   realisation and closed loop.

pub mod controller;
pub mod gains;
pub mod predictor;
