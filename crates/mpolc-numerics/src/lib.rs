//! Dense numerics, offline (they allocate): nothing here knows about buildings. The bottom
//! room of mpolc-core, which re-exports this crate as `mpolc_core::numerics`.
//!
//! - [`linalg`]: products, solves and symmetric eigenproblems, choosing nalgebra or faer by
//!   size; [`faer_adapter`]: views between the two; [`factor`]: Cholesky, triangular solves
//!   and symmetric eigen-decompositions at finite-element sizes (faer).
//! - [`balance`]: diagonal scaling of A or of a system (A, B, C) by powers of 2, which
//!   makes rank decisions and solvers independent of units.
//! - [`schur`]: Hessenberg and real Schur form (Francis QR), the loop's FRF solve;
//!   [`eigen`]: eigenvalues, spectral radius and the Hautus rank tests built on it.
//! - [`expm`]: the matrix exponential; [`riccati`]: the discrete algebraic Riccati equation
//!   (Eq. 10), and [`kalman_riccati`] the Kalman filter's, held apart from its rank-one
//!   process noise so that nearly exact sensors stay solvable; [`lyapunov`]: discrete Lyapunov equations and Van Loan's noise integral.
//! - [`random`]: the seeded generator of the synthetic ground motions and the sensors' noise.

pub mod balance;
pub mod eigen;
pub mod expm;
pub mod factor;
pub mod faer_adapter;
pub mod kalman_riccati;
pub mod linalg;
pub mod lyapunov;
pub mod random;
pub mod riccati;
pub mod schur;
