//! The building: what is controlled.
//!
//! - [`matrix_check`]: the shape, finiteness and symmetry every structural matrix is checked for.
//! - [`model`]: M, K, C and the control and load locations (Eq. 1–3), in SI units.
//! - [`building`]: the storey-level builder of shear buildings.
//! - [`matrix_file`]: matrices read from `.npy`, MatrixMarket `.mtx` and text files.
//! - [`modal`]: undamped modes and the earthquake's mass participation in them.
//! - [`fe`]: a finite-element model before reduction, Guyan condensation and modal
//!   truncation to a [`model::Model`].
//! - [`delay`]: a delay in seconds, whole steps and a fraction, and the exact plant with it.
//! - [`discretize`]: the zero-order-hold plant of Eq. (4)–(6).

pub mod building;
pub mod delay;
pub mod discretize;
pub mod fe;
pub mod matrix_check;
pub mod matrix_file;
pub mod modal;
pub mod model;
