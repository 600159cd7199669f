//! The ground motion that drives the building.
//!
//! - [`record`]: recorded accelerograms (plain and PEER AT2 files) and their resampling.
//! - [`excitation`]: Kanai–Tajimi and Clough–Penzien random ground motion, synthetic records.

pub mod excitation;
pub mod record;
