//! The TOML study file shared by the CLI and Python: model, control design, laws and records.
//!
//! Keys are kebab-case and unknown keys are refused. Loading validates everything (model,
//! weights, delays, records) before any run, and every error names the file and key path.
//! Each section of the file is a file here, whose struct validates itself and builds its
//! part of the [`Study`]:
//!
//! - `model.rs`: `[model]`, `[model.shear-building]`, `[[model.actuator]]`.
//! - `control.rs`: `[control]` with the weights of each algorithm and the delays.
//! - `plant.rs`: `[plant]`, the true structures and delays.
//! - `sweep.rs`: `[sweep]`, the grid of `mpolc sweep`.
//! - `excitation.rs`: `[excitation]`, random ground motion.
//! - `hardware.rs`: `[sensors]`, `[estimator]`, `[actuators]`.
//! - `records.rs`: `[[record]]`, with [`LoadOptions`].
//! - `error.rs` and `rows.rs`: the error with its key path, and matrices as rows.

mod control;
mod device_axes;
mod error;
mod excitation;
mod hardware;
mod model;
mod plant;
mod records;
mod rows;
mod sweep;

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::control::controller::{Algorithm, Compensation};
use crate::control::predictor::Predictor;
use crate::devices::assembly::Hardware;
use crate::ground::excitation::KanaiTajimi;
use crate::limits;
use crate::structure::delay::Delay;
use crate::structure::model::Model;

pub use self::control::{ControlConfig, DEFAULT_PADE_ORDER, StateWeight, WeightOverride, Weights, energy_weight};
pub use self::device_axes::{Axis, AxisError, DeviceAxes, SweepDevices};
pub use self::error::ConfigError;
pub use self::excitation::{CloughPenzienConfig, ExcitationConfig, KanaiTajimiConfig};
pub use self::hardware::{ActuatorsConfig, EstimatorConfig, SensorsConfig};
pub use self::model::{
    ActuatorConfig, BuiltModel, ModelConfig, RayleighConfig, ReduceConfig, ShearBuildingConfig, Units,
};
pub use self::plant::{PlantConfig, PlantVariant, TrueDelay};
pub use self::records::{LoadOptions, RECORDS_DIR_VAR, RecordConfig, SkippedRecord, StudyRecord};
pub use self::sweep::{DelayRange, FactorRange, Spacing, Sweep, SweepConfig};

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
    /// Design delays.
    pub delays: Vec<Delay>,
    /// Compensations for L ≥ 1.
    pub compensation: Vec<Compensation>,
    /// Predictors for predictive compensation.
    pub predictors: Vec<Predictor>,
    /// Order of the Padé approximation of the `pade` compensation.
    pub pade_order: usize,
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
    /// What was accepted but deserves a look, one line each naming the file and key (the
    /// stable modes the sensors do not see); the CLI prints them on stderr.
    pub warnings: Vec<String>,
}

impl ConfigFile {
    /// Reads and parses a study file (at most [`limits::MAX_STUDY_BYTES`]), without
    /// validating its values.
    ///
    /// # Errors
    /// [`ConfigError::Io`] or [`ConfigError::Parse`] naming the file (and the key path).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let io = |error| ConfigError::Io { path: path.to_owned(), error };
        let bytes = limits::read_regular_file(path, limits::MAX_STUDY_BYTES).map_err(io)?;
        let text = String::from_utf8(bytes)
            .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not UTF-8 text: {e}"))))?;
        Self::parse(&text, path)
    }

    /// Parses study text; `path` is used in messages.
    ///
    /// # Errors
    /// [`ConfigError::Parse`] naming the file, the line and the key path.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let parse_error = |err: toml::de::Error, key: String| ConfigError::Parse {
            path: path.to_owned(),
            line: err.span().map_or(0, |s| line_of(text, s.start)),
            key,
            message: err.message().to_owned(),
        };
        let deserializer = toml::Deserializer::parse(text).map_err(|e| parse_error(e, ".".into()))?;
        serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let key = e.path().to_string();
            parse_error(e.into_inner(), key)
        })
    }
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
        Self::from_file(ConfigFile::load(path)?, path, options)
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
        Self::from_file(ConfigFile::parse(text, path)?, path, options)
    }

    /// The study of `file`, each section validated in the order of the file's parts that
    /// later ones depend on: the model, the control design, the plants, the sweep, the
    /// excitation, the devices, then the records (checked against the step and delays).
    fn from_file(file: ConfigFile, path: &Path, options: &LoadOptions) -> Result<Self, ConfigError> {
        let model = file.model.model(path)?;
        let control = file.control.validate(path, &model)?;
        // Refused at the mass, the value that makes M⁻¹K and M⁻¹C absurd when it is tiny.
        limits::step_rate(&model.state_space().a, control.dt).map_err(|e| {
            let mass = if file.model.shear_building.is_some() { "model.shear-building.mass" } else { "model.mass" };
            ConfigError::invalid(path, mass, e.to_string())
        })?;
        let plants = file.plant.plants(path, &model, &control.delays, control.dt)?;
        let excitation = file.excitation.as_ref().map(|e| e.kanai_tajimi(path)).transpose()?;
        let (hardware, warnings) = hardware::hardware(
            path,
            file.sensors.as_ref(),
            file.estimator.as_ref(),
            file.actuators.as_ref(),
            &model,
            control.dt,
        )?;
        let sweep = file.sweep.as_ref().map(|s| s.sweep(path, &control.delays, &hardware, control.dt)).transpose()?;
        // The sweep runs its delays on the study's true plants: each with every offset must
        // be a delay too.
        if let Some(s) = &sweep {
            file.plant.plants(path, &model, &s.delays, control.dt)?;
        }
        let longest_sweep_delay = sweep.iter().flat_map(|s| s.delays.iter()).max().map_or(0, |d| d.whole_steps());
        let records = records::records(path, &file.records, options, control.dt, &control.delays, longest_sweep_delay)?;
        Ok(Self {
            source: path.to_owned(),
            model,
            dt: control.dt,
            algorithms: control.algorithms,
            delays: control.delays,
            compensation: control.compensation,
            predictors: control.predictors,
            pade_order: control.pade_order,
            plants,
            sweep,
            records: records.records,
            skipped_records: records.skipped,
            record_files: records.files,
            excitation,
            hardware,
            warnings,
        })
    }
}
