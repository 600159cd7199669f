//! The structural model of Eq. (1) and its continuous state space, Eq. (2)–(3).

use nalgebra::DMatrix;
use thiserror::Error;

use crate::numerics::linalg::{ConvergenceError, block2, try_symmetric_eigenvalues};
pub use crate::structure::matrix_check::SYMMETRY_TOL;
use crate::structure::matrix_check::{MatrixError, shaped, symmetric};
use crate::structure::modal::ModalError;

/// Why a model was refused. `matrix` names the matrix as in the config
/// (`mass`, `stiffness`, `damping`, `control-location`, `load-location`).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// The mass matrix is empty.
    #[error("mass: the model needs at least one degree of freedom")]
    Empty,
    /// More degrees of freedom than [`crate::limits::MAX_DOFS`].
    #[error("mass: {dofs} degrees of freedom is more than the {} supported", crate::limits::MAX_DOFS)]
    TooManyDofs {
        /// n.
        dofs: usize,
    },
    /// A matrix of the wrong shape, with a non-finite entry, or (M, K) not symmetric.
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// M is not positive definite.
    #[error("mass: not positive definite (smallest eigenvalue {min_eigenvalue:.6e} kg)")]
    MassNotPositiveDefinite {
        /// Smallest eigenvalue of M.
        min_eigenvalue: f64,
    },
    /// K has a clearly negative eigenvalue.
    #[error("stiffness: not positive semidefinite (smallest eigenvalue {min_eigenvalue:.6e} N/m)")]
    StiffnessNotPositiveSemidefinite {
        /// Smallest eigenvalue of K.
        min_eigenvalue: f64,
    },
    /// An entry of M⁻¹E₁ above [`crate::limits::MAX_GROUND_GAIN`] in magnitude.
    #[error(
        "load-location: row {row} of M⁻¹E₁ is {}, above the {} (m/s² per m/s² of ground acceleration) whose \
         responses to ground accelerations up to {} m/s² stay within f64",
        crate::limits::number(*.gain), crate::limits::number(crate::limits::MAX_GROUND_GAIN),
        crate::limits::number(crate::limits::MAX_GROUND_ACCELERATION)
    )]
    GroundGain {
        /// Row (0-based degree of freedom).
        row: usize,
        /// (M⁻¹E₁)_row (dimensionless).
        gain: f64,
    },
    /// The eigenvalues of M or K (for the checks above) did not converge.
    #[error("{matrix}: {source}")]
    Eigenvalues {
        /// Matrix name.
        matrix: &'static str,
        /// The capped iteration that stopped.
        source: ConvergenceError,
    },
}

impl ModelError {
    /// True for a mass that is positive semidefinite but singular (its smallest eigenvalue
    /// within −[`SYMMETRY_TOL`]·`mass_scale` of 0, `mass_scale` the largest |M_ij|): massless
    /// DOFs, as in a finite-element model that static condensation makes a model
    /// ([`crate::structure::fe`]). A clearly negative eigenvalue is not.
    pub fn is_singular_mass(&self, mass_scale: f64) -> bool {
        matches!(self, Self::MassNotPositiveDefinite { min_eigenvalue } if *min_eigenvalue >= -SYMMETRY_TOL * mass_scale)
    }

    /// The matrix the error is about, as named in configs.
    pub fn matrix(&self) -> &'static str {
        match self {
            Self::Empty | Self::TooManyDofs { .. } | Self::MassNotPositiveDefinite { .. } => "mass",
            Self::StiffnessNotPositiveSemidefinite { .. } => "stiffness",
            Self::GroundGain { .. } => "load-location",
            Self::Matrix(e) => e.matrix(),
            Self::Eigenvalues { matrix, .. } => matrix,
        }
    }
}

/// Structure of Eq. (1): M Ẍ + C Ẋ + K X = E₁ ẍ_g + B₁ u, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    mass: DMatrix<f64>,
    damping: DMatrix<f64>,
    stiffness: DMatrix<f64>,
    control_location: DMatrix<f64>,
    load_location: DMatrix<f64>,
}

/// Continuous state space of Eq. (2)–(3) with z = [X; Ẋ].
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// A_c (2n×2n, 1/s).
    pub a: DMatrix<f64>,
    /// B_c (2n×n_c).
    pub b: DMatrix<f64>,
    /// E_c (2n×1).
    pub e: DMatrix<f64>,
}

/// One mode of the uncontrolled structure.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Mode {
    /// Natural frequency |λ|/2π (Hz).
    pub frequency_hz: f64,
    /// Damping ratio −Re λ / |λ| (dimensionless, not percent).
    pub damping_ratio: f64,
}

/// Tendon stiffness k_c of Table 1 (3721 N/cm) in N/m; the paper's control weight is R = 4k_c.
pub const TABLE1_TENDON_STIFFNESS: f64 = 372_100.0;

impl Model {
    /// The 3-storey tendon structure of Table 1 in SI units: M = 981·I kg, K and C of the
    /// table × 100 (N/cm → N/m, N·s/cm → N·s/m), B₁ = [4k_c cos 36°; 0; 0] (tendon force on the
    /// first floor per m of actuator displacement), E₁ = −M·1. Natural frequencies 2.2367,
    /// 6.8044, 11.4874 Hz.
    pub fn chung_tendon_3() -> Self {
        #[rustfmt::skip]
        let k = DMatrix::from_row_slice(3, 3, &[
            27417.0, -16416.0, 3691.0,
            -16416.0, 30222.0, -16248.0,
            3691.0, -16248.0, 13336.0,
        ]) * 100.0;
        #[rustfmt::skip]
        let c = DMatrix::from_row_slice(3, 3, &[
            3.828, -0.573, 0.617,
            -0.573, 4.569, -0.026,
            0.617, -0.026, 4.375,
        ]) * 100.0;
        let m = DMatrix::identity(3, 3) * 981.0;
        let b1 =
            DMatrix::from_column_slice(3, 1, &[4.0 * TABLE1_TENDON_STIFFNESS * 36f64.to_radians().cos(), 0.0, 0.0]);
        let e1 = DMatrix::from_element(3, 1, -981.0);
        Self::new(m, c, k, b1, e1).expect("Table 1 is a valid model")
    }

    /// Validates and builds the model of Eq. (1) from M (kg), C (N·s/m), K (N/m),
    /// B₁ (n×n_c, N per unit control) and E₁ (n×1, N per m/s² of ground acceleration).
    ///
    /// # Errors
    /// A [`ModelError`] if a matrix has the wrong shape or a non-finite entry, if M or K is
    /// not symmetric (relative tolerance [`SYMMETRY_TOL`]), if M is not positive definite
    /// or if K is not positive semidefinite, or if an entry of M⁻¹E₁ exceeds
    /// [`crate::limits::MAX_GROUND_GAIN`].
    pub fn new(
        mass: DMatrix<f64>,
        damping: DMatrix<f64>,
        stiffness: DMatrix<f64>,
        control_location: DMatrix<f64>,
        load_location: DMatrix<f64>,
    ) -> Result<Self, ModelError> {
        let n = mass.nrows();
        if n == 0 {
            return Err(ModelError::Empty);
        }
        if n > crate::limits::MAX_DOFS {
            return Err(ModelError::TooManyDofs { dofs: n });
        }
        let nc = control_location.ncols().max(1);
        for (matrix, m, cols) in [
            ("mass", &mass, n),
            ("damping", &damping, n),
            ("stiffness", &stiffness, n),
            ("control-location", &control_location, nc),
            ("load-location", &load_location, 1),
        ] {
            shaped(matrix, m, n, cols)?;
        }
        symmetric("mass", &mass)?;
        symmetric("stiffness", &stiffness)?;
        let min_eig = |matrix, m: &DMatrix<f64>| {
            try_symmetric_eigenvalues(m).map(|l| l.min()).map_err(|source| ModelError::Eigenvalues { matrix, source })
        };
        let min_mass = min_eig("mass", &mass)?;
        if min_mass <= 0.0 || mass.clone().cholesky().is_none() {
            return Err(ModelError::MassNotPositiveDefinite { min_eigenvalue: min_mass });
        }
        let min_stiffness = min_eig("stiffness", &stiffness)?;
        if min_stiffness < -SYMMETRY_TOL * stiffness.amax() {
            return Err(ModelError::StiffnessNotPositiveSemidefinite { min_eigenvalue: min_stiffness });
        }
        // Refused here, with the key, rather than run: the loop of such a model is stable,
        // only its numbers do not fit f64, so a run could neither be called unstable nor
        // report metrics (they came out ±∞ and NaN), and every run of the study would be
        // spent before the user learnt that the model was mistyped.
        let gain = mass.clone().cholesky().expect("checked positive definite").solve(&load_location);
        if let Some(row) = gain.iter().position(|g| g.is_nan() || g.abs() > crate::limits::MAX_GROUND_GAIN) {
            return Err(ModelError::GroundGain { row, gain: gain[row] });
        }
        Ok(Self { mass, damping, stiffness, control_location, load_location })
    }

    /// Number of degrees of freedom n.
    pub fn dofs(&self) -> usize {
        self.mass.nrows()
    }

    /// Number of actuators n_c.
    pub fn actuators(&self) -> usize {
        self.control_location.ncols()
    }

    /// M (kg).
    pub fn mass(&self) -> &DMatrix<f64> {
        &self.mass
    }

    /// C (N·s/m).
    pub fn damping(&self) -> &DMatrix<f64> {
        &self.damping
    }

    /// K (N/m).
    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.stiffness
    }

    /// B₁ (n×n_c).
    pub fn control_location(&self) -> &DMatrix<f64> {
        &self.control_location
    }

    /// E₁ (n×1).
    pub fn load_location(&self) -> &DMatrix<f64> {
        &self.load_location
    }

    /// The earthquake's participation in each undamped mode (ascending frequency), as
    /// fractions of the total: (φ_iᵀE₁)² / Σ_j (φ_jᵀE₁)² for M-orthonormal φ, which is the
    /// effective modal mass fraction (φ_iᵀMr)²/(rᵀMr) when E₁ = −M r
    /// ([`crate::structure::modal::participation`]; Chopra, *Dynamics of Structures*, §13.2).
    ///
    /// # Errors
    /// [`ModalError`] if the eigen-decomposition does not converge.
    pub fn participation(&self) -> Result<Vec<f64>, ModalError> {
        crate::structure::modal::participation(&self.mass, &self.stiffness, &self.load_location)
    }

    /// Continuous state space of Eq. (3): A_c = [[0, I], [−M⁻¹K, −M⁻¹C]],
    /// B_c = [0; M⁻¹B₁], E_c = [0; M⁻¹E₁].
    pub fn state_space(&self) -> StateSpace {
        let n = self.dofs();
        // M was checked positive definite in `new`, so the factorisation exists.
        let chol = self.mass.clone().cholesky().expect("mass checked positive definite");
        let zero_n = DMatrix::zeros(n, n);
        let a = block2(&zero_n, &DMatrix::identity(n, n), &-chol.solve(&self.stiffness), &-chol.solve(&self.damping));
        let stack = |lower: DMatrix<f64>| {
            let mut m = DMatrix::zeros(2 * n, lower.ncols());
            m.rows_mut(n, n).copy_from(&lower);
            m
        };
        StateSpace { a, b: stack(chol.solve(&self.control_location)), e: stack(chol.solve(&self.load_location)) }
    }

    /// Modes of the uncontrolled structure from the eigenvalues λ of A_c (one per complex
    /// pair, sorted by frequency): f = |λ|/2π and ζ = −Re λ/|λ|. An overdamped mode (a
    /// pair of real eigenvalues) is reported with f = √(λ₁λ₂)/2π and ζ = −(λ₁+λ₂)/(2√(λ₁λ₂)),
    /// which is the same formula written for the pair. Rigid-body pairs (λ = 0, a singular K)
    /// have no frequency and are not reported.
    pub fn modes(&self) -> Vec<Mode> {
        let mut complex = Vec::new();
        let mut real = Vec::new();
        for l in crate::numerics::eigen::eigenvalues(&self.state_space().a) {
            if l.im > 0.0 {
                complex.push(Mode { frequency_hz: l.norm() / std::f64::consts::TAU, damping_ratio: -l.re / l.norm() });
            } else if l.im == 0.0 {
                real.push(l.re);
            }
        }
        real.sort_by(f64::total_cmp);
        for pair in real.chunks(2) {
            if let [l1, l2] = *pair
                && l1 * l2 != 0.0
            {
                let w = (l1 * l2).abs().sqrt();
                complex.push(Mode { frequency_hz: w / std::f64::consts::TAU, damping_ratio: -(l1 + l2) / (2.0 * w) });
            }
        }
        complex.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        complex
    }
}
