//! Structures of Eq. (1) built from storeys: the shear building, in which storey i is a
//! spring (and dashpot) joining floor i − 1 (the ground for i = 1) to floor i, each floor is
//! a lumped mass, and actuators act across storeys.
//!
//! A 50-storey model is then a few numbers instead of three 50×50 matrices. The result is
//! an ordinary [`Model`], so everything downstream (discretisation, gains, controllers) is
//! unchanged.

use std::fmt;

use nalgebra::DMatrix;
use thiserror::Error;

use crate::limits::{self, InputError};
use crate::numerics::linalg::try_symmetric_eigenvalues;
use crate::structure::model::{Model, ModelError};

/// Where a [`BuildingError`] points: a key of `[model.shear-building]` / `[[model.actuator]]`
/// in a study file, or an argument of the Python `Model.shear_building`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// Floor masses.
    Mass,
    /// Storey stiffnesses.
    StoreyStiffness,
    /// The Rayleigh damping ratio.
    DampingRatio,
    /// The two modes of the Rayleigh damping.
    DampingModes,
    /// Storey dashpots.
    StoreyDamping,
    /// The number of storeys.
    Storeys,
    /// The list of actuators.
    Actuators,
    /// The storey of actuator `i` (0-based).
    ActuatorStorey(usize),
    /// The gain of actuator `i` (0-based).
    ActuatorGain(usize),
}

impl Key {
    /// The key path inside `[model]` of a study file, e.g. `shear-building.mass` or
    /// `actuator[1].storey`.
    pub fn toml(self) -> String {
        match self {
            Self::Mass => "shear-building.mass".into(),
            Self::StoreyStiffness => "shear-building.storey-stiffness".into(),
            Self::DampingRatio => "shear-building.damping.ratio".into(),
            Self::DampingModes => "shear-building.damping.modes".into(),
            Self::StoreyDamping => "shear-building.storey-damping".into(),
            Self::Storeys => "shear-building.storeys".into(),
            Self::Actuators => "actuator".into(),
            Self::ActuatorStorey(i) => format!("actuator[{i}].storey"),
            Self::ActuatorGain(i) => format!("actuator[{i}].gain"),
        }
    }

    /// The argument of the Python `Model.shear_building`, e.g. `storey_stiffness` or
    /// `actuators[1]`.
    pub fn python(self) -> String {
        match self {
            Self::Mass => "mass".into(),
            Self::StoreyStiffness => "storey_stiffness".into(),
            Self::DampingRatio => "damping_ratio".into(),
            Self::DampingModes => "modes".into(),
            Self::StoreyDamping => "storey_damping".into(),
            Self::Storeys => "storeys".into(),
            Self::Actuators => "actuators".into(),
            Self::ActuatorStorey(i) | Self::ActuatorGain(i) => format!("actuators[{i}]"),
        }
    }
}

/// In plain words, for messages read both in study files and in Python.
impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Mass => f.write_str("mass"),
            Self::StoreyStiffness => f.write_str("storey stiffness"),
            Self::DampingRatio => f.write_str("damping ratio"),
            Self::DampingModes => f.write_str("damping modes"),
            Self::StoreyDamping => f.write_str("storey damping"),
            Self::Storeys => f.write_str("storeys"),
            Self::Actuators => f.write_str("actuators"),
            Self::ActuatorStorey(i) => write!(f, "storey of actuator {i}"),
            Self::ActuatorGain(i) => write!(f, "gain of actuator {i}"),
        }
    }
}

/// Why a shear building was refused. The message does not repeat the key: the config
/// prefixes `model.` + [`Key::toml`], the binding [`Key::python`].
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BuildingError {
    /// A list has neither one value nor one per storey.
    #[error("has {found} values, but {from} gives {expected} storeys; give one value or {expected}")]
    Length {
        /// The list.
        key: Key,
        /// Its length.
        found: usize,
        /// The number of storeys.
        expected: usize,
        /// Where that number comes from (`storeys` or the first list longer than one).
        from: Key,
    },
    /// A list with no value.
    #[error("lists no value; give one value or one per storey")]
    EmptyList {
        /// The list.
        key: Key,
    },
    /// Every list has one value and `storeys` is not given.
    #[error("needed when every list has one value")]
    StoreysUnknown,
    /// `storeys = 0`.
    #[error("must be at least 1")]
    NoStoreys,
    /// A mass or a stiffness that is not a positive finite number.
    #[error("value {index} is {value}; must be a positive finite number")]
    NotPositive {
        /// `mass` or `storey-stiffness`.
        key: Key,
        /// Position in the list (0-based).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A storey dashpot that is negative or not finite.
    #[error("value {index} is {value}; must be a finite number ≥ 0 N·s/m")]
    NegativeDamping {
        /// Position in the list (0-based).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A Rayleigh damping ratio outside [0, 1).
    #[error("{ratio} is outside [0, 1)")]
    DampingRatio {
        /// The ratio.
        ratio: f64,
    },
    /// A Rayleigh mode outside 1…storeys.
    #[error("mode {mode} is outside 1…{storeys}")]
    ModeOutOfRange {
        /// The mode (1-based).
        mode: usize,
        /// The number of storeys (= modes).
        storeys: usize,
    },
    /// The two Rayleigh modes are the same.
    #[error("the two modes are both {mode}; Rayleigh damping needs two different modes")]
    ModesEqual {
        /// The mode (1-based).
        mode: usize,
    },
    /// No actuator.
    #[error("the building needs at least one actuator")]
    NoActuator,
    /// An actuator across a storey that does not exist.
    #[error("storey {storey} is outside 1…{storeys}")]
    ActuatorStorey {
        /// Actuator position in the list (0-based).
        index: usize,
        /// Its storey.
        storey: usize,
        /// The number of storeys.
        storeys: usize,
    },
    /// An actuator gain that is zero or not finite.
    #[error("gain {gain} must be a non-zero finite number of N per unit of control input")]
    ActuatorGain {
        /// Actuator position in the list (0-based).
        index: usize,
        /// The gain.
        gain: f64,
    },
    /// More storeys than [`crate::limits::MAX_STOREYS`], refused before any matrix is made.
    #[error("{error}")]
    TooManyStoreys {
        /// Where the number of storeys comes from (`storeys` or the first list longer than one).
        key: Key,
        /// The refusal, with the number and the cap.
        error: InputError,
    },
    /// The assembled matrices were refused by [`Model::new`] (not expected for valid
    /// storeys; kept so that nothing can panic).
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl BuildingError {
    /// The key the error is about.
    pub fn key(&self) -> Key {
        match self {
            Self::Length { key, .. }
            | Self::EmptyList { key }
            | Self::NotPositive { key, .. }
            | Self::TooManyStoreys { key, .. } => *key,
            Self::StoreysUnknown | Self::NoStoreys => Key::Storeys,
            Self::NegativeDamping { .. } => Key::StoreyDamping,
            Self::DampingRatio { .. } => Key::DampingRatio,
            Self::ModeOutOfRange { .. } | Self::ModesEqual { .. } => Key::DampingModes,
            Self::NoActuator => Key::Actuators,
            Self::ActuatorStorey { index, .. } => Key::ActuatorStorey(*index),
            Self::ActuatorGain { index, .. } => Key::ActuatorGain(*index),
            Self::Model(e) => match e.matrix() {
                "stiffness" => Key::StoreyStiffness,
                "damping" => Key::StoreyDamping,
                "control-location" => Key::Actuators,
                _ => Key::Mass,
            },
        }
    }
}

/// How the building dissipates energy.
#[derive(Debug, Clone, PartialEq)]
pub enum Damping {
    /// Rayleigh damping C = a₀M + a₁K with damping ratio `ratio` (fraction, in [0, 1)) in
    /// the two natural modes `modes` (1-based, ascending frequency, different).
    Rayleigh {
        /// ζ at both modes.
        ratio: f64,
        /// The two modes.
        modes: [usize; 2],
    },
    /// A dashpot per storey (N·s/m), assembled like the storey stiffnesses; one value for
    /// every storey or one per storey.
    Storey(Vec<f64>),
}

/// An actuator across one storey.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// The storey (1-based): storey 1 joins the ground and floor 1.
    pub storey: usize,
    /// Force (N) per unit of control input: +gain on floor `storey`, −gain on floor
    /// `storey − 1` (nothing on the ground). For the paper's tendon, 4k_c cos α.
    pub gain: f64,
}

/// A shear building. Each list holds one value for every floor/storey or one per
/// floor/storey (bottom first); `storeys` is needed only when every list has one value.
#[derive(Debug, Clone, PartialEq)]
pub struct ShearBuilding {
    /// Floor masses (kg).
    pub mass: Vec<f64>,
    /// Storey stiffnesses (N/m); storey i joins floor i − 1 (the ground for i = 1) to floor i.
    pub storey_stiffness: Vec<f64>,
    /// Damping.
    pub damping: Damping,
    /// Number of storeys, if not given by a list.
    pub storeys: Option<usize>,
    /// Actuators, one column of B₁ each.
    pub actuators: Vec<Actuator>,
}

/// Tridiagonal assembly of storey springs (or dashpots) `k` (one per storey, bottom
/// first): storey i adds k_i to the (i, i) entry and, above the ground, k_i to (i−1, i−1)
/// and −k_i to (i−1, i), (i, i−1). Units of `k`.
fn assemble(k: &[f64]) -> DMatrix<f64> {
    let n = k.len();
    let mut m = DMatrix::zeros(n, n);
    for (i, &ki) in k.iter().enumerate() {
        m[(i, i)] += ki;
        if i > 0 {
            m[(i - 1, i - 1)] += ki;
            m[(i - 1, i)] -= ki;
            m[(i, i - 1)] -= ki;
        }
    }
    m
}

impl ShearBuilding {
    /// The number of storeys: `storeys` if given, else the length of the lists longer than
    /// one; every list must then have one value or that many.
    ///
    /// # Errors
    /// [`BuildingError::EmptyList`], [`BuildingError::Length`], [`BuildingError::StoreysUnknown`],
    /// [`BuildingError::NoStoreys`], [`BuildingError::TooManyStoreys`] above
    /// [`limits::MAX_STOREYS`].
    pub fn storeys(&self) -> Result<usize, BuildingError> {
        let mut lists = vec![(Key::Mass, self.mass.len()), (Key::StoreyStiffness, self.storey_stiffness.len())];
        if let Damping::Storey(c) = &self.damping {
            lists.push((Key::StoreyDamping, c.len()));
        }
        if let Some(&(key, _)) = lists.iter().find(|(_, len)| *len == 0) {
            return Err(BuildingError::EmptyList { key });
        }
        let (n, from) = match self.storeys {
            Some(0) => return Err(BuildingError::NoStoreys),
            Some(n) => (n, Key::Storeys),
            None => lists
                .iter()
                .find(|(_, len)| *len != 1)
                .map(|&(key, len)| (len, key))
                .ok_or(BuildingError::StoreysUnknown)?,
        };
        // Before any list is expanded or matrix allocated (n² entries each).
        limits::storeys(n).map_err(|error| BuildingError::TooManyStoreys { key: from, error })?;
        match lists.iter().find(|(_, len)| *len != 1 && *len != n) {
            Some(&(key, found)) => Err(BuildingError::Length { key, found, expected: n, from }),
            None => Ok(n),
        }
    }

    /// The model of Eq. (1): M = diag(m_i) (kg); K (N/m) and, for storey damping, C
    /// (N·s/m) tridiagonal from the storey values; Rayleigh C = a₀M + a₁K with
    /// a₀ = 2ζω_iω_j/(ω_i + ω_j), a₁ = 2ζ/(ω_i + ω_j) (ω from K φ = ω² M φ, rad/s), which
    /// gives exactly ζ in modes i and j; B₁ one column per actuator (+gain on its floor,
    /// −gain on the floor below); E₁ = −M·1 (the inertial load of a ground acceleration).
    ///
    /// # Errors
    /// A [`BuildingError`] naming the key: lists of the wrong length, a non-positive mass
    /// or stiffness, a negative storey dashpot, a damping ratio outside [0, 1), modes out
    /// of range or equal, no actuator, an actuator storey outside 1…storeys, a zero gain.
    pub fn model(&self) -> Result<Model, BuildingError> {
        let n = self.storeys()?;
        let expand = |v: &[f64]| if v.len() == 1 { vec![v[0]; n] } else { v.to_vec() };
        let (mass, stiffness) = (expand(&self.mass), expand(&self.storey_stiffness));
        for (key, values) in [(Key::Mass, &mass), (Key::StoreyStiffness, &stiffness)] {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
                return Err(BuildingError::NotPositive { key, index, value });
            }
        }
        let m = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(mass.clone()));
        let k = assemble(&stiffness);
        let c = match &self.damping {
            Damping::Storey(c) => {
                let c = expand(c);
                if let Some((index, &value)) = c.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
                    return Err(BuildingError::NegativeDamping { index, value });
                }
                assemble(&c)
            }
            &Damping::Rayleigh { ratio, modes } => {
                if !(0.0..1.0).contains(&ratio) {
                    return Err(BuildingError::DampingRatio { ratio });
                }
                if let Some(&mode) = modes.iter().find(|&&mode| !(1..=n).contains(&mode)) {
                    return Err(BuildingError::ModeOutOfRange { mode, storeys: n });
                }
                if modes[0] == modes[1] {
                    return Err(BuildingError::ModesEqual { mode: modes[0] });
                }
                let omega = natural_frequencies(&mass, &k)?;
                let (wi, wj) = (omega[modes[0] - 1], omega[modes[1] - 1]);
                &m * (2.0 * ratio * wi * wj / (wi + wj)) + &k * (2.0 * ratio / (wi + wj))
            }
        };
        if self.actuators.is_empty() {
            return Err(BuildingError::NoActuator);
        }
        let mut b1 = DMatrix::zeros(n, self.actuators.len());
        for (index, a) in self.actuators.iter().enumerate() {
            if !(1..=n).contains(&a.storey) {
                return Err(BuildingError::ActuatorStorey { index, storey: a.storey, storeys: n });
            }
            if !(a.gain.is_finite() && a.gain != 0.0) {
                return Err(BuildingError::ActuatorGain { index, gain: a.gain });
            }
            b1[(a.storey - 1, index)] = a.gain;
            if a.storey > 1 {
                b1[(a.storey - 2, index)] = -a.gain;
            }
        }
        let e1 = DMatrix::from_iterator(n, 1, mass.iter().map(|m| -m));
        Ok(Model::new(m, c, k, b1, e1)?)
    }
}

/// Undamped natural frequencies ω (rad/s, ascending) of K φ = ω² M φ for the diagonal
/// M = diag(`mass`), from the symmetric M^{−1/2} K M^{−1/2}.
///
/// # Errors
/// [`ModelError::Eigenvalues`] (of the stiffness) if they do not converge.
fn natural_frequencies(mass: &[f64], k: &DMatrix<f64>) -> Result<Vec<f64>, ModelError> {
    let scaled = DMatrix::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] / (mass[i] * mass[j]).sqrt());
    let lambda =
        try_symmetric_eigenvalues(&scaled).map_err(|source| ModelError::Eigenvalues { matrix: "stiffness", source })?;
    // A zero eigenvalue rounded below zero counts as ω = 0.
    let mut omega: Vec<f64> = lambda.iter().map(|l| l.max(0.0).sqrt()).collect();
    omega.sort_by(f64::total_cmp);
    Ok(omega)
}
