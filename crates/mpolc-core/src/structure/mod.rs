//! The building: what is controlled.
//!
//! - [`model`]: M, K, C and the control and load locations (Eq. 1–3), in SI units.
//! - [`building`]: the storey-level builder of shear buildings.
//! - [`discretize`]: the zero-order-hold plant of Eq. (4)–(6).

pub mod building;
pub mod discretize;
pub mod model;
