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

use crate::controller::{Algorithm, Compensation};
use crate::excitation::{CloughPenzien, KanaiTajimi};
use crate::linalg::{block2, from_rows};
use crate::model::Model;
use crate::predictor::Predictor;
use crate::record::{MAX_STEPS, Record, read_record};
use crate::riccati::{DareError, check_weights};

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

/// `[model]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ModelConfig {
    /// Units of mass, stiffness and damping (default `"SI"`).
    #[serde(default)]
    pub units: Units,
    /// M (kg).
    pub mass: Rows,
    /// K (N/m, or N/cm with `units = "N-cm"`).
    pub stiffness: Rows,
    /// C (N·s/m, or N·s/cm).
    pub damping: Rows,
    /// B₁ (n×n_c).
    pub control_location: Rows,
    /// E₁ (n×1).
    pub load_location: Rows,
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
    /// True delay = design delay + offset, in steps (default `[0]`); combinations with a
    /// negative true delay are not run.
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
    pub control_weight_factor: FactorRange,
    /// Delays; default `control.delays`.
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

/// `[[record]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RecordConfig {
    /// Record file, relative to the study file (then to `$MPOLC_RECORDS_DIR`).
    pub path: PathBuf,
    /// Factor applied to the accelerations (default 1).
    #[serde(default = "default_scale")]
    pub scale: f64,
    /// Name in outputs (default the file stem).
    pub name: Option<String>,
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

/// `[excitation.kanai-tajimi]`: the Kanai–Tajimi ground filter ([`crate::excitation`]).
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
    /// The `[excitation]` ground-motion model, if given.
    pub excitation: Option<KanaiTajimi>,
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
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: path.to_owned(), error: source })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates study text; `path` is used in messages and to resolve records.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file, the key path and the problem.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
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
        Self::from_file(file, path)
    }

    fn from_file(file: ConfigFile, path: &Path) -> Result<Self, ConfigError> {
        let invalid =
            |key: &str, message: String| ConfigError::Invalid { path: path.to_owned(), key: key.to_owned(), message };
        let matrix =
            |key: &str, rows: &Rows| from_rows(rows).ok_or_else(|| invalid(key, "rows have different lengths".into()));
        let m = &file.model;
        let factor = match m.units {
            Units::Si => 1.0,
            Units::NewtonCentimetre => 100.0,
        };
        let model = Model::new(
            matrix("model.mass", &m.mass)?,
            matrix("model.damping", &m.damping)? * factor,
            matrix("model.stiffness", &m.stiffness)? * factor,
            matrix("model.control-location", &m.control_location)?,
            matrix("model.load-location", &m.load_location)?,
        )
        .map_err(|e| {
            let full = e.to_string();
            let message = full.split_once(": ").map_or(full.as_str(), |(_, msg)| msg).to_owned();
            invalid(&format!("model.{}", e.matrix()), message)
        })?;

        let c = &file.control;
        if !(c.dt.is_finite() && c.dt > 0.0) {
            return Err(invalid("control.dt", format!("must be a positive number of seconds, got {}", c.dt)));
        }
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
        let mut delays = Vec::new();
        for (i, &l) in c.delays.iter().enumerate() {
            let key = format!("control.delays[{i}]");
            let l = usize::try_from(l)
                .map_err(|_| invalid(&key, format!("delay must be a whole number of steps ≥ 0, got {l}")))?;
            if delays.contains(&l) {
                return Err(invalid(&key, format!("delay {l} is listed twice")));
            }
            delays.push(l);
        }
        if delays.is_empty() {
            return Err(invalid("control.delays", "lists no delay".into()));
        }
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
                    Some(r) => (r.from..=r.to).step_by(r.step).collect(),
                };
                Some(Sweep { control_weight_factors, delays })
            }
        };

        let excitation = file.excitation.as_ref().map(|e| excitation(path, e)).transpose()?;

        let base = path.parent().unwrap_or(Path::new("."));
        let records_dir = std::env::var_os(RECORDS_DIR_VAR).map(PathBuf::from);
        let mut records: Vec<StudyRecord> = Vec::new();
        for (i, rc) in file.records.iter().enumerate() {
            let key = format!("record[{i}]");
            let candidates: Vec<PathBuf> =
                std::iter::once(base.join(&rc.path)).chain(records_dir.iter().map(|d| d.join(&rc.path))).collect();
            let found = candidates.iter().find(|p| p.exists()).ok_or_else(|| {
                let tried = candidates.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
                let hint = if records_dir.is_none() {
                    format!("; set {RECORDS_DIR_VAR} to a folder holding it")
                } else {
                    String::new()
                };
                invalid(&format!("{key}.path"), format!("record not found (looked for {tried}){hint}"))
            })?;
            let record = read_record(found).map_err(|e| invalid(&format!("{key}.path"), e.to_string()))?;
            if !rc.scale.is_finite() {
                return Err(invalid(&format!("{key}.scale"), format!("must be a finite number, got {}", rc.scale)));
            }
            let name = rc.name.clone().unwrap_or_else(|| record.name.clone());
            if records.iter().any(|r| r.name == name) {
                return Err(invalid(
                    &format!("{key}.name"),
                    format!("two records are named `{name}`; give one a `name`"),
                ));
            }
            let steps = crate::record::resampled_len(record.acceleration.len(), record.dt, c.dt);
            if steps > MAX_STEPS {
                return Err(invalid(
                    "control.dt",
                    format!("{} s gives {steps} steps over record `{name}`; at most {MAX_STEPS} are simulated", c.dt),
                ));
            }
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
            records.push(StudyRecord { name, path: found.clone(), scale: rc.scale, record });
        }
        if records.is_empty() {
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
            excitation,
        })
    }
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
