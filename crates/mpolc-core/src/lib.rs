//! Numerical engine of **mpolc**: modified predictive optimal linear control (MPOLC) of
//! structures under earthquakes when the control loop has a time delay.
//!
//! Equation numbers refer to the paper in `shared/paper/mpolc-paper.txt` ("Modified
//! predictive optimal linear control of structures in seismic region"). All quantities are
//! SI: kg, N/m, N·s/m, s, m, m/s².
//!
//! The crate is laid out in rooms that read as the pipeline, each importing only from the
//! rooms before it (checked by `tests/all/layout.rs`):
//!
//! 1. [`limits`] — the checks and caps of every input value, which every room applies;
//! 2. [`numerics`] — dense linear algebra, eigenvalues, matrix exponential, Riccati and
//!    Lyapunov solvers (the crate `mpolc-numerics`: its faer code compiles beside the rest);
//! 3. [`structure`] — the building: [`structure::model::Model`] (Eq. 1–3), shear buildings,
//!    ZOH discretisation (Eq. 4–6);
//! 4. [`ground`] — ground motion: records and stochastic excitation;
//! 5. [`control`] — the gains (OLC Eq. 10–12, MOLC Eq. 18–31), the predictor (Eq. 41–45) and
//!    the controller of the six laws (Eq. 11, 31–35);
//! 6. [`devices`] — the loop as built: sensors, Kalman filter, actuators, the true plant;
//! 7. [`analysis`] — what a loop does: simulation (Eq. 5), metrics (Eq. 46–47), frequency
//!    response, stationary RMS;
//! 8. [`study`] — a study file and what runs it: config, suite, sweep, criteria.

pub mod limits;

/// The crate `mpolc-numerics`, the bottom room: apart so that Cargo compiles its faer code
/// beside the rooms above it, not all of it before them (issue 30 §4).
pub use mpolc_numerics as numerics;

pub mod structure;

pub mod ground;

pub mod control;

pub mod devices;

pub mod analysis;

pub mod study;

/// Standard gravity (m/s²), used for records in units of g and for K_u (Eq. 47).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The modules of the flat layout before issue 30, each re-exporting what it held from its
/// new place, so that code written against the old paths still builds (with a warning).
macro_rules! moved {
    ($($old:ident => $($new:path),+;)*) => {$(
        #[deprecated(note = "mpolc-core is laid out in rooms (issue 30): import from the new module")]
        #[doc(hidden)]
        pub mod $old {
            $(pub use $new::*;)+
        }
    )*};
}

moved! {
    faer_adapter => crate::numerics::faer_adapter;
    linalg => crate::numerics::linalg, crate::numerics::eigen;
    schur => crate::numerics::schur;
    riccati => crate::numerics::riccati;
    lyapunov => crate::numerics::lyapunov;
    model => crate::structure::model;
    building => crate::structure::building;
    discretize => crate::structure::discretize, crate::numerics::expm;
    record => crate::ground::record, crate::limits;
    excitation => crate::ground::excitation;
    gains => crate::control::gains;
    predictor => crate::control::predictor;
    controller => crate::control::controller;
    sensors => crate::devices::sensors;
    actuator => crate::devices::actuator;
    estimator => crate::devices::estimator;
    hardware => crate::devices::assembly, crate::analysis::hardware_run;
    simulate => crate::analysis::simulate, crate::analysis::history;
    metrics => crate::analysis::metrics;
    frequency => crate::analysis::frequency, crate::study::scans;
    stationary => crate::analysis::stationary, crate::study::rms;
    config => crate::study::config;
    suite => crate::study::suite;
    sweep => crate::study::sweep;
    criteria => crate::study::criteria;
}
