//! The TOML study file shared by the CLI and Python: model, control design, laws and records.
//!
//! Keys are kebab-case and unknown keys are refused. Loading validates everything (model,
//! weights, delays, records) before any run, and every error names the file and key path.

use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::DMatrix;
use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use thiserror::Error;

use crate::control::controller::{Algorithm, Compensation};
use crate::control::predictor::Predictor;
use crate::devices::actuator::Actuators;
use crate::devices::assembly::{Hardware, SensorSet};
use crate::devices::estimator::EstimatorError;
use crate::devices::sensors::Output;
use crate::ground::excitation::{CloughPenzien, KanaiTajimi};
use crate::ground::record::{Record, glob, read_records};
use crate::limits;
use crate::numerics::linalg::{block2, from_rows};
use crate::numerics::riccati::{DareError, check_weights};
use crate::structure::building::{Actuator, Damping, ShearBuilding};
use crate::structure::discretize::discretize;
use crate::structure::model::Model;

/// Environment variable naming a directory where record paths are also looked up.
pub const RECORDS_DIR_VAR: &str = "MPOLC_RECORDS_DIR";

/// Why a study file was refused.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// TOML syntax, an unknown or missing key, or a wrong type.
    #[error("{}:{line}: {key}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 if unknown).
        line: usize,
        /// Key path, e.g. `control.dt` (`.` for the top level).
        key: String,
        /// What was wrong.
        message: String,
    },
    /// A value that parsed but is not acceptable.
    #[error("{}: {key}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Key path, e.g. `model.mass` or `record[1].path`.
        key: String,
        /// What was wrong.
        message: String,
    },
}

type Rows = Vec<Vec<f64>>;

/// Units of the model matrices in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum Units {
    /// kg, N/m, N·s/m.
    #[default]
    #[serde(rename = "SI")]
    Si,
    /// kg, N/cm, N·s/cm, as Table 1 prints them (stiffness and damping are multiplied by 100).
    #[serde(rename = "N-cm")]
    NewtonCentimetre,
}

/// `state-weight`: `"energy"` (Q = diag(K, M), Table 1) or an explicit 2n×2n matrix.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum StateWeight {
    /// Q = [[K, 0], [0, M]].
    #[default]
    Energy,
    /// An explicit Q.
    Matrix(Rows),
}

impl<'de> Deserialize<'de> for StateWeight {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = StateWeight;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"energy\" or a 2n×2n matrix (array of arrays of numbers)")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<StateWeight, E> {
                if v == "energy" {
                    Ok(StateWeight::Energy)
                } else {
                    Err(E::invalid_value(de::Unexpected::Str(v), &self))
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<StateWeight, A::Error> {
                Rows::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(StateWeight::Matrix)
            }
        }
        deserializer.deserialize_any(V)
    }
}

/// `predictor = "trapezoid"` or `predictor = ["trapezoid", "zoh"]`.
fn one_or_many<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<Predictor>, D::Error> {
    struct V;
    impl<'de> Visitor<'de> for V {
        type Value = Vec<Predictor>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("\"trapezoid\", \"zoh\" or a list of them")
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
            Predictor::deserialize(de::value::StrDeserializer::new(v)).map(|p| vec![p])
        }
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
            Vec::<Predictor>::deserialize(de::value::SeqAccessDeserializer::new(seq))
        }
    }
    deserializer.deserialize_any(V)
}

/// A struct given as a TOML table only. Serde would also fill a struct from an array, by
/// position (`[0.1, 10.0, 5]` as from, to, count), which then fails with a message about a
/// field the file never named, or silently succeeds.
fn table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(deserializer: D) -> Result<T, D::Error> {
    struct V<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a table such as { from = …, to = … }")
        }
        fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(de::value::MapAccessDeserializer::new(map))
        }
    }
    deserializer.deserialize_any(V(std::marker::PhantomData))
}

fn optional_table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(deserializer: D) -> Result<Option<T>, D::Error> {
    table(deserializer).map(Some)
}

/// `[model]`: either the five matrices of Eq. (1), or `[model.shear-building]` with
/// `[[model.actuator]]` entries (see [`crate::structure::building`]); never both.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ModelConfig {
    /// Units of mass, stiffness and damping (default `"SI"`); for a shear building, of
    /// the storey stiffnesses and dashpots.
    #[serde(default)]
    pub units: Units,
    /// M (kg).
    pub mass: Option<Rows>,
    /// K (N/m, or N/cm with `units = "N-cm"`).
    pub stiffness: Option<Rows>,
    /// C (N·s/m, or N·s/cm).
    pub damping: Option<Rows>,
    /// B₁ (n×n_c).
    pub control_location: Option<Rows>,
    /// E₁ (n×1).
    pub load_location: Option<Rows>,
    /// `[model.shear-building]`.
    pub shear_building: Option<ShearBuildingConfig>,
    /// `[[model.actuator]]`: actuators across storeys of the shear building.
    #[serde(default, rename = "actuator")]
    pub actuators: Vec<ActuatorConfig>,
}

/// `[model.shear-building]`: lists hold one value for all floors/storeys or one per
/// floor/storey, bottom first.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ShearBuildingConfig {
    /// Floor masses (kg).
    pub mass: Vec<f64>,
    /// Storey stiffnesses (N/m); storey i joins floor i − 1 (the ground for i = 1) and floor i.
    pub storey_stiffness: Vec<f64>,
    /// Rayleigh damping `{ ratio = 0.02, modes = [1, 2] }`.
    pub damping: Option<RayleighConfig>,
    /// Storey dashpots (N·s/m), instead of `damping`.
    pub storey_damping: Option<Vec<f64>>,
    /// Number of storeys, needed when every list has one value.
    pub storeys: Option<usize>,
}

/// `damping = { ratio = 0.02, modes = [1, 2] }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RayleighConfig {
    /// Damping ratio in both modes (fraction, in [0, 1)).
    pub ratio: f64,
    /// The two modes (1-based, default `[1, 2]`).
    #[serde(default = "first_two_modes")]
    pub modes: [usize; 2],
}

fn first_two_modes() -> [usize; 2] {
    [1, 2]
}

/// `[[model.actuator]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ActuatorConfig {
    /// The storey it acts across (1-based; storey 1 is between the ground and floor 1).
    pub storey: usize,
    /// N per unit of control input (+ on floor `storey`, − on the floor below).
    pub gain: f64,
}

impl ModelConfig {
    /// The structure in SI units, from whichever form the file uses.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] with the key path (`model.…`): both forms or neither, a
    /// missing matrix, or a model that [`Model::new`] or
    /// [`crate::structure::building::ShearBuilding::model`] refuses.
    pub fn model(&self, path: &Path) -> Result<Model, ConfigError> {
        let invalid =
            |key: &str, message: String| ConfigError::Invalid { path: path.to_owned(), key: key.to_owned(), message };
        let factor = match self.units {
            Units::Si => 1.0,
            Units::NewtonCentimetre => 100.0,
        };
        let matrices = [
            ("mass", &self.mass),
            ("stiffness", &self.stiffness),
            ("damping", &self.damping),
            ("control-location", &self.control_location),
            ("load-location", &self.load_location),
        ];
        let given = matrices.iter().find(|(_, m)| m.is_some()).map(|(name, _)| *name);
        if let Some(sb) = &self.shear_building {
            if let Some(name) = given {
                return Err(invalid(
                    "model.shear-building",
                    format!("given together with model.{name}: use either [model.shear-building] or the matrices"),
                ));
            }
            let damping = match (&sb.damping, &sb.storey_damping) {
                (Some(r), None) => Damping::Rayleigh { ratio: r.ratio, modes: r.modes },
                (None, Some(c)) => Damping::Storey(c.iter().map(|c| c * factor).collect()),
                (Some(_), Some(_)) => {
                    return Err(invalid(
                        "model.shear-building.storey-damping",
                        "given together with damping: give one of them".into(),
                    ));
                }
                (None, None) => {
                    return Err(invalid(
                        "model.shear-building.damping",
                        "missing: give damping = { ratio, modes } or storey-damping".into(),
                    ));
                }
            };
            let building = ShearBuilding {
                mass: sb.mass.clone(),
                storey_stiffness: sb.storey_stiffness.iter().map(|k| k * factor).collect(),
                damping,
                storeys: sb.storeys,
                actuators: self.actuators.iter().map(|a| Actuator { storey: a.storey, gain: a.gain }).collect(),
            };
            return building.model().map_err(|e| invalid(&format!("model.{}", e.key().toml()), e.to_string()));
        }
        if !self.actuators.is_empty() {
            return Err(invalid(
                "model.actuator",
                "only with [model.shear-building]; the matrix form gives control-location".into(),
            ));
        }
        let matrix = |name: &str, rows: &Option<Rows>| {
            let key = format!("model.{name}");
            let rows = rows.as_ref().ok_or_else(|| {
                invalid(&key, "missing: give the five matrices of [model], or [model.shear-building]".into())
            })?;
            from_rows(rows).ok_or_else(|| invalid(&key, "rows have different lengths".into()))
        };
        Model::new(
            matrix("mass", &self.mass)?,
            matrix("damping", &self.damping)? * factor,
            matrix("stiffness", &self.stiffness)? * factor,
            matrix("control-location", &self.control_location)?,
            matrix("load-location", &self.load_location)?,
        )
        .map_err(|e| {
            let full = e.to_string();
            let message = full.split_once(": ").map_or(full.as_str(), |(_, msg)| msg).to_owned();
            invalid(&format!("model.{}", e.matrix()), message)
        })
    }
}

/// `[control.olc]` / `[control.molc]`: weights for one algorithm only.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct WeightOverride {
    /// Q for this algorithm.
    pub state_weight: Option<StateWeight>,
    /// R for this algorithm.
    pub control_weight: Option<Rows>,
}

fn default_algorithms() -> Vec<Algorithm> {
    vec![Algorithm::Olc, Algorithm::Molc]
}
fn default_delays() -> Vec<i64> {
    vec![0]
}
fn default_compensation() -> Vec<Compensation> {
    vec![Compensation::None, Compensation::Predictive]
}
fn default_predictor() -> Vec<Predictor> {
    vec![Predictor::Trapezoid]
}
fn default_scale() -> f64 {
    1.0
}

/// `[control]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ControlConfig {
    /// Control (and simulation) step Δt (s).
    pub dt: f64,
    /// Q (default `"energy"`).
    #[serde(default)]
    pub state_weight: StateWeight,
    /// R (n_c×n_c).
    pub control_weight: Rows,
    /// Algorithms to run (default both).
    #[serde(default = "default_algorithms")]
    pub algorithms: Vec<Algorithm>,
    /// Delays L in steps (default `[0]`).
    #[serde(default = "default_delays")]
    pub delays: Vec<i64>,
    /// Compensations to run for L ≥ 1 (default both).
    #[serde(default = "default_compensation")]
    pub compensation: Vec<Compensation>,
    /// Predictor(s) for predictive compensation (default `"trapezoid"`).
    #[serde(default = "default_predictor", deserialize_with = "one_or_many")]
    pub predictor: Vec<Predictor>,
    /// OLC-only weights.
    #[serde(default)]
    pub olc: WeightOverride,
    /// MOLC-only weights.
    #[serde(default)]
    pub molc: WeightOverride,
}

fn one() -> Vec<f64> {
    vec![1.0]
}
fn zero() -> Vec<i64> {
    vec![0]
}

/// `[plant]`: how the true structure and loop differ from the design model of `[model]`,
/// which the gains and the predictor use. Every combination is run.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PlantConfig {
    /// True K = factor × design K (default `[1.0]`).
    #[serde(default = "one")]
    pub stiffness_scale: Vec<f64>,
    /// True C = factor × design C (default `[1.0]`).
    #[serde(default = "one")]
    pub damping_scale: Vec<f64>,
    /// True delay = design delay + offset, in steps (default `[0]`); every design delay of
    /// `control.delays` plus every offset must be a delay of 0…[`limits::MAX_DELAY_STEPS`].
    #[serde(default = "zero")]
    pub delay_offset: Vec<i64>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self { stiffness_scale: one(), damping_scale: one(), delay_offset: zero() }
    }
}

/// Spacing of a [`FactorRange`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Spacing {
    /// Evenly spaced.
    #[default]
    Linear,
    /// Evenly spaced logarithms.
    Log,
}

/// `{ from = 0.1, to = 100.0, count = 31, spacing = "log" }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct FactorRange {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (≥ 1).
    pub count: usize,
    /// `"linear"` (default) or `"log"`.
    #[serde(default)]
    pub spacing: Spacing,
}

/// `{ from = 0, to = 60, step = 1 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct DelayRange {
    /// First delay (steps).
    pub from: usize,
    /// Last delay (steps, inclusive).
    pub to: usize,
    /// Step (default 1).
    #[serde(default = "one_step")]
    pub step: usize,
}

fn one_step() -> usize {
    1
}

/// `[sweep]`: `mpolc sweep` runs records × algorithms × delays × compensations ×
/// control-weight factors.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct SweepConfig {
    /// Factors multiplying each algorithm's control weight R.
    #[serde(deserialize_with = "table")]
    pub control_weight_factor: FactorRange,
    /// Delays; default `control.delays`.
    #[serde(default, deserialize_with = "optional_table")]
    pub delays: Option<DelayRange>,
}

/// A validated `[sweep]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Factors on R.
    pub control_weight_factors: Vec<f64>,
    /// Delays (steps).
    pub delays: Vec<usize>,
}

/// One true plant of a study.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlantVariant {
    /// True K / design K.
    pub stiffness_scale: f64,
    /// True C / design C.
    pub damping_scale: f64,
    /// True delay − design delay (steps).
    pub delay_offset: i64,
}

impl PlantVariant {
    /// The design model itself.
    pub const NOMINAL: Self = Self { stiffness_scale: 1.0, damping_scale: 1.0, delay_offset: 0 };
}

/// `[[record]]`: one file (`path`) or every file matching a pattern (`glob`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RecordConfig {
    /// Record file, relative to the study file (then to `$MPOLC_RECORDS_DIR`).
    pub path: Option<PathBuf>,
    /// Record files, relative to the study file: a path whose file name may hold `*` and
    /// `?` (`"records/*.AT2"`), taken in sorted order, each named by its file stem.
    pub glob: Option<String>,
    /// Factor applied to the accelerations (default 1).
    #[serde(default = "default_scale")]
    pub scale: f64,
    /// Name in outputs (default the file stem); not with `glob`.
    pub name: Option<String>,
}

/// How a study file is loaded.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Skip record files that cannot be read (listed in [`Study::skipped_records`])
    /// instead of refusing the study.
    pub keep_going: bool,
    /// Read and check only these of the study's record files (0-based, in the order of
    /// `[[record]]` entries with each glob's files sorted; [`Study::record_files`] counts
    /// them), for one part of a study split across machines. `None`: all of them, and a
    /// study must have at least one.
    pub records: Option<std::ops::Range<usize>>,
}

/// A record file left out under [`LoadOptions::keep_going`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SkippedRecord {
    /// The file.
    pub path: PathBuf,
    /// Why it was skipped (the record error).
    pub reason: String,
}

/// `clough-penzien = { omega-f = 1.5, zeta-f = 0.6 }`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct CloughPenzienConfig {
    /// ω_f (rad/s).
    pub omega_f: f64,
    /// ζ_f.
    pub zeta_f: f64,
}

/// `[excitation.kanai-tajimi]`: the Kanai–Tajimi ground filter ([`crate::ground::excitation`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct KanaiTajimiConfig {
    /// ω_g (rad/s).
    pub omega_g: f64,
    /// ζ_g in (0, 1].
    pub zeta_g: f64,
    /// Stationary RMS ground acceleration (m/s²); or `s0`.
    pub rms: Option<f64>,
    /// Two-sided PSD of the driving white noise (m²/s³); or `rms`.
    pub s0: Option<f64>,
    /// Optional Clough–Penzien second filter.
    pub clough_penzien: Option<CloughPenzienConfig>,
}

/// `[excitation]`: random ground motion, used by `mpolc rms`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ExcitationConfig {
    /// `[excitation.kanai-tajimi]`.
    pub kanai_tajimi: KanaiTajimiConfig,
}

/// The validated `[excitation]`, with the key path of errors.
fn excitation(path: &Path, config: &ExcitationConfig) -> Result<KanaiTajimi, ConfigError> {
    let k = &config.kanai_tajimi;
    let cp = k.clough_penzien.map(|c| CloughPenzien { omega_f: c.omega_f, zeta_f: c.zeta_f });
    KanaiTajimi::new(k.omega_g, k.zeta_g, k.rms, k.s0, cp).map_err(|e| ConfigError::Invalid {
        path: path.to_owned(),
        key: format!("excitation.kanai-tajimi.{}", e.key()),
        message: e.message(),
    })
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ConfigFile {
    /// `[model]`.
    pub model: ModelConfig,
    /// `[control]`.
    pub control: ControlConfig,
    /// `[plant]`: the true structure, when it differs from the design model.
    #[serde(default)]
    pub plant: PlantConfig,
    /// `[sweep]`: the grid of `mpolc sweep`.
    pub sweep: Option<SweepConfig>,
    /// `[[record]]` entries.
    #[serde(default, rename = "record")]
    pub records: Vec<RecordConfig>,
    /// `[excitation]`: random ground motion for `mpolc rms`.
    pub excitation: Option<ExcitationConfig>,
    /// `[sensors]`: what the controller measures (absent: the full state, exactly).
    pub sensors: Option<SensorsConfig>,
    /// `[estimator]`: the Kalman filter's noise model, needed with `[sensors]`.
    pub estimator: Option<EstimatorConfig>,
    /// `[actuators]`: force limits and lags (absent: the paper's ideal actuators).
    pub actuators: Option<ActuatorsConfig>,
}

/// `[sensors]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct SensorsConfig {
    /// `displacement:i`, `velocity:i`, `drift:i`, `absolute-acceleration:i`, `ground-acceleration`.
    pub outputs: Vec<String>,
    /// RMS of each sensor's Gaussian white noise, in its output's SI unit.
    pub noise_rms: Vec<f64>,
    /// Seed of the noise (default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_seed() -> u64 {
    1
}

/// `[estimator]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct EstimatorConfig {
    /// RMS of the ground acceleration as white noise (m/s²).
    pub ground_noise_rms: f64,
}

/// `[actuators]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ActuatorsConfig {
    /// Largest |force| per actuator (N); omitted: unlimited.
    pub force_limit: Option<Vec<f64>>,
    /// First-order lag of each actuator (s); 0 or omitted: none.
    pub time_constant: Option<Vec<f64>>,
    /// Design the gains, predictor and filter on the plant with the lags (default false).
    #[serde(default)]
    pub design_for_dynamics: bool,
}

/// Weights of one algorithm.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// Q (2n×2n).
    pub q: DMatrix<f64>,
    /// R (n_c×n_c).
    pub r: DMatrix<f64>,
}

/// A record as the study uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRecord {
    /// Name in outputs.
    pub name: String,
    /// Where it was found.
    pub path: PathBuf,
    /// Scale factor.
    pub scale: f64,
    /// The record as read (unscaled).
    pub record: Record,
}

/// A validated study: everything a run needs.
#[derive(Debug, Clone)]
pub struct Study {
    /// The study file.
    pub source: PathBuf,
    /// The structure (SI).
    pub model: Model,
    /// Δt (s).
    pub dt: f64,
    /// Algorithms with their weights.
    pub algorithms: Vec<(Algorithm, Weights)>,
    /// Delays L (steps).
    pub delays: Vec<usize>,
    /// Compensations for L ≥ 1.
    pub compensation: Vec<Compensation>,
    /// Predictors for predictive compensation.
    pub predictors: Vec<Predictor>,
    /// True plants to run (the nominal one when `[plant]` is absent).
    pub plants: Vec<(PlantVariant, Model)>,
    /// The `[sweep]` grid, if given.
    pub sweep: Option<Sweep>,
    /// Records.
    pub records: Vec<StudyRecord>,
    /// Record files skipped because they could not be read ([`LoadOptions::keep_going`]).
    pub skipped_records: Vec<SkippedRecord>,
    /// Number of record files the study names, also those not loaded
    /// ([`LoadOptions::records`]).
    pub record_files: usize,
    /// The `[excitation]` ground-motion model, if given.
    pub excitation: Option<KanaiTajimi>,
    /// Sensors and actuators of the loop (`[sensors]`, `[estimator]`, `[actuators]`).
    pub hardware: Hardware,
}

/// Line (1-based) of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

impl Study {
    /// Reads and validates a study file; record paths are resolved against the file's
    /// folder, then against `$MPOLC_RECORDS_DIR`.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, the key path and the problem.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::load_with(path, &LoadOptions::default())
    }

    /// [`Study::load`] with `options`.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, the key path and the problem.
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Self, ConfigError> {
        let io = |error| ConfigError::Io { path: path.to_owned(), error };
        let bytes = limits::read_regular_file(path, limits::MAX_STUDY_BYTES).map_err(io)?;
        let text = String::from_utf8(bytes)
            .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not UTF-8 text: {e}"))))?;
        Self::from_toml_with(&text, path, options)
    }

    /// Parses and validates study text; `path` is used in messages and to resolve records.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, the key path and the problem.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        Self::from_toml_with(text, path, &LoadOptions::default())
    }

    /// [`Study::from_toml`] with `options`.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, the key path and the problem.
    pub fn from_toml_with(text: &str, path: &Path, options: &LoadOptions) -> Result<Self, ConfigError> {
        let parse_error = |err: toml::de::Error, key: String| ConfigError::Parse {
            path: path.to_owned(),
            line: err.span().map_or(0, |s| line_of(text, s.start)),
            key,
            message: err.message().to_owned(),
        };
        let deserializer = toml::Deserializer::parse(text).map_err(|e| parse_error(e, ".".into()))?;
        let file: ConfigFile = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let key = e.path().to_string();
            parse_error(e.into_inner(), key)
        })?;
        Self::from_file(file, path, options)
    }

    fn from_file(file: ConfigFile, path: &Path, options: &LoadOptions) -> Result<Self, ConfigError> {
        let invalid =
            |key: &str, message: String| ConfigError::Invalid { path: path.to_owned(), key: key.to_owned(), message };
        let matrix =
            |key: &str, rows: &Rows| from_rows(rows).ok_or_else(|| invalid(key, "rows have different lengths".into()));
        let model = file.model.model(path)?;

        let c = &file.control;
        limits::time_step(c.dt).map_err(|e| invalid("control.dt", e.to_string()))?;
        let (states, nc) = (2 * model.dofs(), model.actuators());
        let sized = |key: &str, mat: DMatrix<f64>, r: usize, cols: usize| sized_matrix(path, key, mat, r, cols);
        let state_weight = |key: &str, w: &StateWeight| -> Result<DMatrix<f64>, ConfigError> {
            match w {
                StateWeight::Energy => Ok(energy_weight(&model)),
                StateWeight::Matrix(rows) => sized(key, matrix(key, rows)?, states, states),
            }
        };
        if c.algorithms.is_empty() {
            return Err(invalid("control.algorithms", "lists no algorithm".into()));
        }
        let mut algorithms = Vec::new();
        for (i, &alg) in c.algorithms.iter().enumerate() {
            if c.algorithms[..i].contains(&alg) {
                return Err(invalid(
                    &format!("control.algorithms[{i}]"),
                    format!("`{}` is listed twice", alg.as_str()),
                ));
            }
            let over = match alg {
                Algorithm::Olc => &c.olc,
                Algorithm::Molc => &c.molc,
            };
            let name = alg.as_str();
            let q = match &over.state_weight {
                Some(w) => state_weight(&format!("control.{name}.state-weight"), w)?,
                None => state_weight("control.state-weight", &c.state_weight)?,
            };
            let (r_key, r_rows) = match &over.control_weight {
                Some(rows) => (format!("control.{name}.control-weight"), rows),
                None => ("control.control-weight".to_owned(), &c.control_weight),
            };
            let r = sized(&r_key, matrix(&r_key, r_rows)?, nc, nc)?;
            check_weights(&q, &r).map_err(|e| {
                let key = match e {
                    DareError::StateWeightNotPsd { .. } if over.state_weight.is_some() => {
                        format!("control.{name}.state-weight")
                    }
                    DareError::StateWeightNotPsd { .. } => "control.state-weight".to_owned(),
                    _ => r_key.clone(),
                };
                invalid(&key, e.to_string())
            })?;
            algorithms.push((alg, Weights { q, r }));
        }
        let delays = limits::delays(&c.delays).map_err(|e| {
            let e = e.at("control.delays");
            invalid(&e.key, e.error.to_string())
        })?;
        if c.compensation.is_empty() && delays.iter().any(|&l| l > 0) {
            return Err(invalid("control.compensation", "lists no compensation but there are delays ≥ 1".into()));
        }
        if c.predictor.is_empty() && c.compensation.contains(&Compensation::Predictive) {
            return Err(invalid(
                "control.predictor",
                "lists no predictor but predictive compensation is asked for".into(),
            ));
        }

        let p = &file.plant;
        let mut plants = Vec::new();
        for (key, values) in [("plant.stiffness-scale", &p.stiffness_scale), ("plant.damping-scale", &p.damping_scale)]
        {
            if values.is_empty() {
                return Err(invalid(key, "lists no value".into()));
            }
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(invalid(key, format!("factors must be positive numbers, got {v}")));
            }
        }
        if p.delay_offset.is_empty() {
            return Err(invalid("plant.delay-offset", "lists no value".into()));
        }
        // Checked here, before any delay line or closed loop of the true delay's size exists.
        for (j, &offset) in p.delay_offset.iter().enumerate() {
            for &l in &delays {
                limits::true_delay(l, offset)
                    .map_err(|e| invalid(&format!("plant.delay-offset[{j}]"), e.to_string()))?;
            }
        }
        for &stiffness_scale in &p.stiffness_scale {
            for &damping_scale in &p.damping_scale {
                let true_model = Model::new(
                    model.mass().clone(),
                    model.damping() * damping_scale,
                    model.stiffness() * stiffness_scale,
                    model.control_location().clone(),
                    model.load_location().clone(),
                )
                .expect("positive multiples of a valid model are valid");
                for &delay_offset in &p.delay_offset {
                    plants.push((PlantVariant { stiffness_scale, damping_scale, delay_offset }, true_model.clone()));
                }
            }
        }

        let sweep = match &file.sweep {
            None => None,
            Some(sw) => {
                let f = &sw.control_weight_factor;
                let key = "sweep.control-weight-factor";
                if f.count == 0 || !(f.from.is_finite() && f.to.is_finite() && f.from > 0.0 && f.to > 0.0) {
                    return Err(invalid(key, format!("needs count ≥ 1 and positive finite from/to, got {f:?}")));
                }
                // Before the list of factors is made.
                limits::sweep_factors(f.count).map_err(|e| invalid(&format!("{key}.count"), e.to_string()))?;
                let t = |i: usize| if f.count == 1 { 0.0 } else { i as f64 / (f.count - 1) as f64 };
                let control_weight_factors = (0..f.count)
                    .map(|i| match (i, f.spacing) {
                        // The end points exactly as written.
                        (0, _) => f.from,
                        (i, _) if i + 1 == f.count => f.to,
                        (i, Spacing::Linear) => f.from + (f.to - f.from) * t(i),
                        (i, Spacing::Log) => (f.from.ln() + (f.to.ln() - f.from.ln()) * t(i)).exp(),
                    })
                    .collect();
                let delays = match &sw.delays {
                    None => delays.clone(),
                    Some(r) if r.step == 0 || r.from > r.to => {
                        return Err(invalid("sweep.delays", format!("needs from ≤ to and step ≥ 1, got {r:?}")));
                    }
                    Some(r) => {
                        limits::delay(i64::try_from(r.to).unwrap_or(i64::MAX))
                            .map_err(|e| invalid("sweep.delays.to", e.to_string()))?;
                        (r.from..=r.to).step_by(r.step).collect()
                    }
                };
                Some(Sweep { control_weight_factors, delays })
            }
        };

        let excitation = file.excitation.as_ref().map(|e| excitation(path, e)).transpose()?;
        let hardware = hardware(path, &file, &model, c.dt)?;

        let base = path.parent().unwrap_or(Path::new("."));
        let records_dir = std::env::var_os(RECORDS_DIR_VAR).map(PathBuf::from);
        // Every file first (key, file, scale, name), then all of them read in parallel.
        let mut files: Vec<(String, PathBuf, f64, Option<String>)> = Vec::new();
        for (i, rc) in file.records.iter().enumerate() {
            let key = format!("record[{i}]");
            limits::finite(rc.scale).map_err(|e| invalid(&format!("{key}.scale"), e.to_string()))?;
            match (&rc.path, &rc.glob) {
                (Some(p), None) => {
                    let candidates: Vec<PathBuf> =
                        std::iter::once(base.join(p)).chain(records_dir.iter().map(|d| d.join(p))).collect();
                    let found = candidates.iter().find(|p| p.exists()).ok_or_else(|| {
                        let tried = candidates.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
                        let hint = if records_dir.is_none() {
                            format!("; set {RECORDS_DIR_VAR} to a folder holding it")
                        } else {
                            String::new()
                        };
                        invalid(&format!("{key}.path"), format!("record not found (looked for {tried}){hint}"))
                    })?;
                    files.push((format!("{key}.path"), found.clone(), rc.scale, rc.name.clone()));
                }
                (None, Some(pattern)) => {
                    if rc.name.is_some() {
                        return Err(invalid(
                            &format!("{key}.name"),
                            "not with `glob`: each file is named by its stem".into(),
                        ));
                    }
                    let matched = glob(base, pattern).map_err(|e| {
                        invalid(&format!("{key}.glob"), format!("{}: {e}", base.join(pattern).display()))
                    })?;
                    if matched.is_empty() {
                        return Err(invalid(
                            &format!("{key}.glob"),
                            format!("no file matches {}", base.join(pattern).display()),
                        ));
                    }
                    files.extend(matched.into_iter().map(|f| (format!("{key}.glob"), f, rc.scale, None)));
                }
                _ => return Err(invalid(&key, "give one of `path` or `glob`".into())),
            }
        }
        let record_files = files.len();
        if let Some(range) = &options.records {
            files = files.into_iter().skip(range.start).take(range.end.saturating_sub(range.start)).collect();
        }
        let paths: Vec<PathBuf> = files.iter().map(|f| f.1.clone()).collect();
        let mut records: Vec<StudyRecord> = Vec::new();
        let mut skipped_records = Vec::new();
        for ((key, found, scale, name), read) in files.into_iter().zip(read_records(&paths)) {
            let record = match read {
                Ok(r) => r,
                Err(e) if options.keep_going => {
                    skipped_records.push(SkippedRecord { path: found, reason: e.to_string() });
                    continue;
                }
                Err(e) => return Err(invalid(&key, e.to_string())),
            };
            let name = name.unwrap_or_else(|| record.name.clone());
            if records.iter().any(|r| r.name == name) {
                let name_key = key.replace(".path", ".name");
                return Err(invalid(&name_key, format!("two records are named `{name}`; give one a `name`")));
            }
            limits::ground_within_cap(&record.acceleration, scale).map_err(|e| {
                invalid(&key, format!("record `{name}` times its scale {}: {e}", limits::number(scale)))
            })?;
            let steps = limits::resampled_steps(record.acceleration.len(), record.dt, c.dt)
                .map_err(|e| invalid("control.dt", format!("record `{name}`: {e}")))?;
            let longest = sweep.iter().flat_map(|s| s.delays.iter()).max().copied().unwrap_or(0);
            if longest >= steps {
                return Err(invalid(
                    "sweep.delays",
                    format!("delay of {longest} steps is not shorter than record `{name}`"),
                ));
            }
            if let Some((j, &l)) = c.delays.iter().enumerate().find(|&(_, &l)| l as usize >= steps) {
                return Err(invalid(
                    &format!("control.delays[{j}]"),
                    format!("delay of {l} steps is not shorter than record `{name}` ({steps} steps of {} s)", c.dt),
                ));
            }
            records.push(StudyRecord { name, path: found, scale, record });
        }
        if records.is_empty() && options.records.is_none() {
            return Err(invalid("record", "no [[record]] given".into()));
        }
        Ok(Self {
            source: path.to_owned(),
            model,
            dt: c.dt,
            algorithms,
            delays,
            compensation: c.compensation.clone(),
            predictors: c.predictor.clone(),
            plants,
            sweep,
            records,
            skipped_records,
            record_files,
            excitation,
            hardware,
        })
    }
}

impl Study {
    /// For the commands that analyse the paper's loop only (`sweep`, `rms`): refuses a study
    /// with `[sensors]` or `[actuators]`, naming the section, rather than ignoring it.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] when the study's loop is not the paper's.
    pub fn require_paper_loop(&self, command: &str) -> Result<(), ConfigError> {
        if self.hardware.is_ideal() {
            return Ok(());
        }
        let key = if self.hardware.sensors.is_some() { "sensors" } else { "actuators" };
        Err(ConfigError::Invalid {
            path: self.source.clone(),
            key: key.into(),
            message: format!(
                "`{command}` runs the paper's loop (full state, ideal actuators); [sensors], [estimator] and \
                 [actuators] are used by `mpolc run`, `frf` and `stability`"
            ),
        })
    }
}

/// The loop's sensors and actuators from `[sensors]`, `[estimator]` and `[actuators]`,
/// validated (the filter is designed once here so that a sensor set that cannot estimate
/// the structure is refused with its key).
fn hardware(path: &Path, file: &ConfigFile, model: &Model, dt: f64) -> Result<Hardware, ConfigError> {
    let invalid = |key: String, message: String| ConfigError::Invalid { path: path.to_owned(), key, message };
    let actuators = match &file.actuators {
        None => Actuators::ideal(model.actuators()),
        Some(a) => {
            Actuators::new(model.actuators(), a.force_limit.clone(), a.time_constant.clone(), a.design_for_dynamics)
                .map_err(|e| invalid(format!("actuators.{}", e.key()), e.to_string()))?
        }
    };
    let sensors = match (&file.sensors, &file.estimator) {
        (None, None) => None,
        (None, Some(_)) => return Err(invalid("estimator".into(), "there are no [sensors] to estimate from".into())),
        (Some(_), None) => {
            return Err(invalid("estimator".into(), "[sensors] need an [estimator] with ground-noise-rms".into()));
        }
        (Some(s), Some(e)) => {
            let mut outputs = Vec::new();
            for (i, name) in s.outputs.iter().enumerate() {
                let o = Output::parse(name, model.dofs())
                    .map_err(|err| invalid(format!("sensors.outputs[{i}]"), err.to_string()))?;
                outputs.push(o);
            }
            Some(SensorSet {
                outputs,
                noise_rms: s.noise_rms.clone(),
                seed: s.seed,
                ground_noise_rms: e.ground_noise_rms,
            })
        }
    };
    let hardware = Hardware { sensors, actuators };
    if !hardware.is_ideal() && file.plant.delay_offset.iter().any(|&o| o != 0) {
        return Err(invalid(
            "plant.delay-offset".into(),
            "a true delay other than the design delay is not supported with [sensors] or [actuators]".into(),
        ));
    }
    if let Some(s) = &hardware.sensors {
        let continuous = hardware.design_space(&model.state_space());
        let discrete = discretize(&continuous, dt).map_err(|e| invalid("control.dt".into(), e.to_string()))?;
        s.estimator(&continuous, &discrete, model.dofs()).map_err(|e| {
            let section = if matches!(e, EstimatorError::GroundNoise { .. }) { "estimator" } else { "sensors" };
            invalid(format!("{section}.{}", e.key()), e.to_string())
        })?;
    }
    Ok(hardware)
}

/// The state weight of Table 1, Q = diag(K, M): twice the strain plus kinetic energy.
pub fn energy_weight(model: &Model) -> DMatrix<f64> {
    let zeros = DMatrix::zeros(model.dofs(), model.dofs());
    block2(model.stiffness(), &zeros, &zeros, model.mass())
}

fn sized_matrix(
    path: &Path,
    key: &str,
    m: DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<DMatrix<f64>, ConfigError> {
    let invalid = |message: String| ConfigError::Invalid { path: path.to_owned(), key: key.to_owned(), message };
    if m.shape() != (rows, cols) {
        return Err(invalid(format!("expected a {rows}×{cols} matrix, found {}×{}", m.nrows(), m.ncols())));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(invalid("entries must be finite".into()));
    }
    Ok(m)
}
