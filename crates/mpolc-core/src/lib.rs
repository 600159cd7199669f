//! Numerical engine of **mpolc**: modified predictive optimal linear control (MPOLC) of
//! structures under earthquakes when the control loop has a time delay.
//!
//! Equation numbers refer to the paper in `shared/paper/mpolc-paper.txt` ("Modified
//! predictive optimal linear control of structures in seismic region"). All quantities are
//! SI: kg, N/m, N·s/m, s, m, m/s².
//!
//! The pipeline is: [`model::Model`] (Eq. 1–3) → [`discretize::discretize`] (Eq. 4–6) →
//! [`gains`] (OLC Eq. 10–12, MOLC Eq. 18–31, both through [`riccati::dare`]) →
//! [`controller::Controller`] (Eq. 11, 31–35, 41–45) → [`simulate::simulate`] (Eq. 5) →
//! [`metrics`] (Eq. 46–47). [`config`] and [`suite`] drive that pipeline from a TOML file.

pub mod actuator;
pub mod building;
pub mod config;
pub mod controller;
pub mod criteria;
pub mod discretize;
pub mod estimator;
pub mod excitation;
pub mod faer_adapter;
pub mod frequency;
pub mod gains;
pub mod hardware;
pub mod limits;
pub mod linalg;
pub mod lyapunov;
pub mod metrics;
pub mod model;
pub mod predictor;
pub mod record;
pub mod riccati;
pub mod schur;
pub mod sensors;
pub mod simulate;
pub mod stationary;
pub mod suite;
pub mod sweep;

/// Standard gravity (m/s²), used for records in units of g and for K_u (Eq. 47).
pub const STANDARD_GRAVITY: f64 = 9.80665;
