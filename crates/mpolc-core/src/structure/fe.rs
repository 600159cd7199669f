//! A finite-element model before reduction, and its reduction to the model of Eq. (1).
//!
//! An engineer's model has hundreds or thousands of DOFs, rotations and massless nodes; the
//! controlled [`Model`] has at most [`crate::limits::MAX_DOFS`]. [`FeModel`] holds the full
//! M, C and K (up to [`crate::limits::MAX_FE_DOFS`] DOFs, M only semidefinite), and
//! [`FeModel::reduce`] makes them small by one of two textbook reductions:
//!
//! - **Static (Guyan) condensation** onto kept DOFs (Guyan, "Reduction of stiffness and mass
//!   matrices", AIAA J. 3(2), 1965; Craig & Kurdila, *Fundamentals of Structural Dynamics*,
//!   2nd ed., §17.3): with x = [x_r; x_s] (kept, condensed), the condensed DOFs follow the
//!   kept ones statically, x_s = −K_ss⁻¹K_sr x_r, so x = T x_r with T = [I; −K_ss⁻¹K_sr]
//!   (rows in the full DOF order, columns in the order of `keep`), and M_r = TᵀMT,
//!   C_r = TᵀCT, K_r = TᵀKT, B₁ᵣ = TᵀB₁, E₁ᵣ = TᵀE₁. K_r is exact for static loads on the
//!   kept DOFs; the condensed DOFs' inertia is kept only as far as they move statically.
//!   For massless, undamped condensed DOFs (rotations of a frame with lumped masses) the
//!   condensation is exact.
//! - **Modal truncation** to the m lowest undamped modes (Craig & Kurdila §11.5): x = Φq
//!   with Φ the M-orthonormal shapes (n×m), so M_r = I, K_r = diag(ω²), C_r = ΦᵀCΦ,
//!   B₁ᵣ = ΦᵀB₁, E₁ᵣ = ΦᵀE₁. The reduced DOFs are the modal coordinates q (m·√kg), not
//!   floors. No static correction is added: the truncated modes' quasi-static response,
//!   (K⁻¹ − ΦΩ⁻²Φᵀ)(B₁u + E₁ẍ_g), is a feedthrough from the inputs to the displacements,
//!   and Eq. (1) has no place for one. What the truncation leaves out of the earthquake load
//!   is the truncated modes' share of the effective mass, 1 − Σ_{i≤m} participation_i
//!   ([`crate::structure::modal::participation`] of the full model, `mpolc model`).
//!
//! Both transform every matrix with the same basis T (Φ), products symmetrised exactly.

use nalgebra::DMatrix;
use thiserror::Error;

use crate::numerics::factor::{cholesky, solve_lower, solve_lower_transpose, symmetrize};
use crate::numerics::linalg::{mul, mul_tn, relative_asymmetry};
use crate::structure::matrix_check::{MatrixError, SYMMETRY_TOL, shaped, symmetric};
use crate::structure::modal::{ModalError, undamped_modes};
use crate::structure::model::{Model, ModelError};

/// Why a finite-element model or its reduction was refused. `matrix` names the matrix as in
/// the config (`mass`, `stiffness`, `damping`, `ground-influence`, …).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FeError {
    /// The mass matrix is empty.
    #[error("mass: the model needs at least one degree of freedom")]
    Empty,
    /// More DOFs than [`crate::limits::MAX_FE_DOFS`].
    #[error(
        "mass: {dofs} degrees of freedom is more than the {} supported before reduction",
        crate::limits::MAX_FE_DOFS
    )]
    TooManyDofs {
        /// n.
        dofs: usize,
    },
    /// A matrix of the wrong shape, with a non-finite entry, or (M, K) not symmetric.
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// `keep` lists no DOF.
    #[error("reduce.keep: lists no DOF")]
    KeepEmpty,
    /// A kept DOF beyond the model.
    #[error("reduce.keep[{index}]: DOF {dof} is out of range: the model has DOFs 0…{}", .dofs - 1)]
    KeepOutOfRange {
        /// Position in `keep`.
        index: usize,
        /// The DOF given.
        dof: i64,
        /// n.
        dofs: usize,
    },
    /// A kept DOF listed twice.
    #[error("reduce.keep[{index}]: DOF {dof} is already kept at reduce.keep[{first}]")]
    KeepRepeated {
        /// Position in `keep`.
        index: usize,
        /// The DOF.
        dof: usize,
        /// Its first position.
        first: usize,
    },
    /// K_ss, the stiffness of the condensed DOFs held at the kept ones, is singular or
    /// indefinite: they form a mechanism.
    #[error(
        "reduce.keep: the condensed DOFs are a mechanism (K_ss is not positive definite: DOF {dof} has no positive \
         stiffness of its own against the other condensed DOFs); the mechanism moves DOFs {}; keep one of them or \
         restrain it",
        list(.mechanism)
    )]
    Mechanism {
        /// The full-model DOF at which K_ss's Cholesky pivot failed.
        dof: usize,
        /// The full-model DOFs that move in the mechanism (its null vector's support, at most 20).
        mechanism: Vec<usize>,
    },
    /// `modes` is 0 or more than the model's modes.
    #[error("reduce.modes: {modes} is not in 1…{available}, the modes of the model")]
    ModesOutOfRange {
        /// The count given.
        modes: i64,
        /// Modes available.
        available: usize,
    },
    /// `keep` and `modes` both or neither.
    #[error("reduce: give exactly one of keep = [DOFs] and modes = m")]
    Ambiguous,
    /// The modes could not be computed.
    #[error(transparent)]
    Modes(#[from] ModalError),
    /// The reduced model was refused.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl FeError {
    /// The key the error is about, as a config names it below `model.` (`mass`,
    /// `reduce.keep[3]`, `reduce.modes`, …); its message starts with the same key.
    pub fn key(&self) -> String {
        match self {
            Self::Empty | Self::TooManyDofs { .. } => "mass".into(),
            Self::Matrix(e) => e.matrix().into(),
            Self::KeepEmpty | Self::Mechanism { .. } => "reduce.keep".into(),
            Self::KeepOutOfRange { index, .. } | Self::KeepRepeated { index, .. } => format!("reduce.keep[{index}]"),
            Self::ModesOutOfRange { .. } => "reduce.modes".into(),
            Self::Ambiguous | Self::Modes(_) => "reduce".into(),
            Self::Model(e) => e.matrix().into(),
        }
    }

    /// The message without the key in front of it.
    pub fn message(&self) -> String {
        let full = self.to_string();
        let key = self.key();
        full.strip_prefix(&format!("{key}: ")).map_or(full.clone(), str::to_owned)
    }
}

fn list(dofs: &[usize]) -> String {
    dofs.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
}

/// How to reduce: Guyan condensation onto `Keep` (0-based DOFs of the full model, in the
/// reduced model's order) or truncation to the `Modes` lowest modes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reduction {
    /// Static condensation onto these DOFs.
    Keep(Vec<i64>),
    /// Modal truncation to this many modes.
    Modes(i64),
}

/// The full M (kg), C (N·s/m) and K (N/m) of a finite-element model.
#[derive(Debug, Clone, PartialEq)]
pub struct FeModel {
    mass: DMatrix<f64>,
    damping: DMatrix<f64>,
    stiffness: DMatrix<f64>,
}

/// A reduced M, C, K and the basis T (n×r) they were reduced with, x ≈ T x_r.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// M_r = TᵀMT (r×r, exactly symmetric).
    pub mass: DMatrix<f64>,
    /// C_r = TᵀCT (r×r; exactly symmetric when C is symmetric).
    pub damping: DMatrix<f64>,
    /// K_r = TᵀKT (r×r, exactly symmetric).
    pub stiffness: DMatrix<f64>,
    /// T (n×r): [I; −K_ss⁻¹K_sr] in the full DOF order, or Φ.
    pub basis: DMatrix<f64>,
}

impl FeModel {
    /// Checks and holds a finite-element model's M (kg), C (N·s/m) and K (N/m), Eq. (1).
    /// M and K must be symmetric (relative [`SYMMETRY_TOL`]); M may be singular (massless
    /// DOFs). Definiteness is decided where it is used: K_ss
    /// when condensing, the pencil when computing modes, and the reduced model by
    /// [`Model::new`].
    ///
    /// # Errors
    /// [`FeError`] for an empty or too large model, a wrong shape, a non-finite entry, an
    /// asymmetric M or K.
    pub fn new(mass: DMatrix<f64>, damping: DMatrix<f64>, stiffness: DMatrix<f64>) -> Result<Self, FeError> {
        let n = mass.nrows();
        if n == 0 {
            return Err(FeError::Empty);
        }
        if n > crate::limits::MAX_FE_DOFS {
            return Err(FeError::TooManyDofs { dofs: n });
        }
        for (matrix, m) in [("mass", &mass), ("damping", &damping), ("stiffness", &stiffness)] {
            shaped(matrix, m, n, n)?;
        }
        symmetric("mass", &mass)?;
        symmetric("stiffness", &stiffness)?;
        Ok(Self { mass, damping, stiffness })
    }

    /// Number of DOFs n.
    pub fn dofs(&self) -> usize {
        self.mass.nrows()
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

    /// The earthquake load E₁ = −M r (N per m/s² of ground acceleration) of the ground
    /// influence vector r (n, dimensionless: each DOF's displacement per unit ground
    /// displacement; 1 for horizontal DOFs in the ground motion's direction, 0 for others),
    /// as Eq. (1) writes it: the load of Table 1's model is −M·1.
    ///
    /// # Errors
    /// [`FeError::Matrix`] (as `ground-influence`).
    pub fn ground_load(&self, influence: &DMatrix<f64>) -> Result<DMatrix<f64>, FeError> {
        shaped("ground-influence", influence, self.dofs(), 1)?;
        Ok(-mul(&self.mass, influence))
    }

    /// Checks B₁ (n×n_c) and E₁ (n×1) of the full model: shapes and finite entries.
    ///
    /// # Errors
    /// [`FeError::Matrix`] as `control-location` / `load-location`.
    pub fn check_loads(&self, control_location: &DMatrix<f64>, load_location: &DMatrix<f64>) -> Result<(), FeError> {
        shaped("control-location", control_location, self.dofs(), control_location.ncols().max(1))?;
        Ok(shaped("load-location", load_location, self.dofs(), 1)?)
    }

    /// Undamped natural frequencies of the full model, ascending (Hz), Craig & Kurdila
    /// Eq. (10.10); massless DOFs have none.
    ///
    /// # Errors
    /// [`FeError::Modes`].
    pub fn frequencies_hz(&self) -> Result<Vec<f64>, FeError> {
        Ok(undamped_modes(&self.mass, &self.stiffness, None, false)?.frequencies_hz())
    }

    /// The reduced M, C, K and basis (module docs: Guyan 1965, Craig & Kurdila §17.3, §11.5).
    ///
    /// # Errors
    /// [`FeError::KeepEmpty`], [`FeError::KeepOutOfRange`], [`FeError::KeepRepeated`],
    /// [`FeError::Mechanism`] (singular K_ss), [`FeError::ModesOutOfRange`] or
    /// [`FeError::Modes`].
    pub fn reduce(&self, how: &Reduction) -> Result<Reduced, FeError> {
        let basis = match how {
            Reduction::Keep(keep) => self.guyan_basis(&self.kept(keep)?)?,
            Reduction::Modes(m) => {
                let available = self.dofs();
                let count = usize::try_from(*m)
                    .ok()
                    .filter(|c| (1..=available).contains(c))
                    .ok_or(FeError::ModesOutOfRange { modes: *m, available })?;
                let modes = undamped_modes(&self.mass, &self.stiffness, Some(count), true)?;
                if modes.omega_squared.len() < count {
                    return Err(FeError::ModesOutOfRange { modes: *m, available: modes.omega_squared.len() });
                }
                modes.shapes
            }
        };
        let project = |a: &DMatrix<f64>| mul_tn(&basis, &mul(a, &basis));
        let damping = project(&self.damping);
        let damping = if relative_asymmetry(&self.damping) <= SYMMETRY_TOL { symmetrize(&damping) } else { damping };
        Ok(Reduced {
            mass: symmetrize(&project(&self.mass)),
            damping,
            stiffness: symmetrize(&project(&self.stiffness)),
            basis,
        })
    }

    /// `keep` as DOF indices, checked.
    fn kept(&self, keep: &[i64]) -> Result<Vec<usize>, FeError> {
        let dofs = self.dofs();
        if keep.is_empty() {
            return Err(FeError::KeepEmpty);
        }
        let mut first = vec![None; dofs];
        keep.iter()
            .enumerate()
            .map(|(index, &dof)| {
                let d = usize::try_from(dof).ok().filter(|&d| d < dofs).ok_or(FeError::KeepOutOfRange {
                    index,
                    dof,
                    dofs,
                })?;
                if let Some(first) = first[d] {
                    return Err(FeError::KeepRepeated { index, dof: d, first });
                }
                first[d] = Some(index);
                Ok(d)
            })
            .collect()
    }

    /// T = [I; −K_ss⁻¹K_sr] with rows in the full DOF order: row keep[j] is e_j, the rows of
    /// the condensed DOFs are −K_ss⁻¹K_sr (K_ss by Cholesky, so a mechanism is found at its
    /// pivot).
    fn guyan_basis(&self, keep: &[usize]) -> Result<DMatrix<f64>, FeError> {
        let n = self.dofs();
        let mut is_kept = vec![false; n];
        keep.iter().for_each(|&d| is_kept[d] = true);
        let slave: Vec<usize> = (0..n).filter(|&d| !is_kept[d]).collect();
        let k = &self.stiffness;
        let mut t = DMatrix::zeros(n, keep.len());
        for (j, &d) in keep.iter().enumerate() {
            t[(d, j)] = 1.0;
        }
        if slave.is_empty() {
            return Ok(t);
        }
        let k_ss = DMatrix::from_fn(slave.len(), slave.len(), |i, j| k[(slave[i], slave[j])]);
        let k_sr = DMatrix::from_fn(slave.len(), keep.len(), |i, j| k[(slave[i], keep[j])]);
        let l = cholesky(&k_ss).map_err(|pivot| mechanism(&k_ss, pivot, &slave))?;
        let x = solve_lower_transpose(&l, &solve_lower(&l, &k_sr));
        for (i, &s) in slave.iter().enumerate() {
            for j in 0..keep.len() {
                t[(s, j)] = -x[(i, j)];
            }
        }
        Ok(t)
    }
}

/// The mechanism found at K_ss's failing pivot p: the leading p×p block is positive
/// definite, so the null vector of the leading (p+1)×(p+1) block is [−K_pp⁻¹k_p; 1]; its
/// support (entries above 10⁻⁶ of the largest) names the DOFs that move.
fn mechanism(k_ss: &DMatrix<f64>, pivot: usize, slave: &[usize]) -> FeError {
    let mut v = vec![0.0; pivot + 1];
    v[pivot] = 1.0;
    if pivot > 0
        && let Ok(l) = cholesky(&k_ss.view((0, 0), (pivot, pivot)).into_owned())
    {
        let x = solve_lower_transpose(&l, &solve_lower(&l, &k_ss.view((0, pivot), (pivot, 1)).into_owned()));
        v[..pivot].iter_mut().zip(x.iter()).for_each(|(v, x)| *v = -x);
    }
    let top = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let mechanism = (0..=pivot).filter(|&i| v[i].abs() > 1e-6 * top).map(|i| slave[i]).take(20).collect();
    FeError::Mechanism { dof: slave[pivot], mechanism }
}

impl Reduced {
    /// Number of reduced DOFs r.
    pub fn dofs(&self) -> usize {
        self.basis.ncols()
    }

    /// Tᵀ·a: a load matrix of the full model (B₁, n×n_c, or E₁, n×1) on the reduced DOFs.
    ///
    /// # Errors
    /// [`FeError::Matrix`] when `a` does not have n rows (named
    /// `matrix`) or has a non-finite entry.
    pub fn project(&self, matrix: &'static str, a: &DMatrix<f64>) -> Result<DMatrix<f64>, FeError> {
        shaped(matrix, a, self.basis.nrows(), a.ncols())?;
        Ok(mul_tn(&self.basis, a))
    }

    /// The reduced model of Eq. (1) with B₁ and E₁ on the reduced DOFs.
    ///
    /// # Errors
    /// [`ModelError`] from [`Model::new`] (e.g. a reduced M that is not positive definite:
    /// the kept DOFs carry no mass).
    pub fn model(&self, control_location: DMatrix<f64>, load_location: DMatrix<f64>) -> Result<Model, ModelError> {
        Model::new(self.mass.clone(), self.damping.clone(), self.stiffness.clone(), control_location, load_location)
    }
}
