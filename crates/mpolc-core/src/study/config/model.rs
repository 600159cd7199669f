//! `[model]`: the structure of Eq. (1), as five matrices or as `[model.shear-building]`
//! with `[[model.actuator]]` entries.

use std::path::Path;

use serde::Deserialize;

use crate::structure::building::{Actuator, Damping, ShearBuilding};
use crate::structure::model::Model;
use crate::study::config::error::ConfigError;
use crate::study::config::rows::{Rows, matrix};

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

impl Units {
    /// The factor from these units of stiffness and damping to SI (N/m and N·s/m).
    fn to_si(self) -> f64 {
        match self {
            Units::Si => 1.0,
            Units::NewtonCentimetre => 100.0,
        }
    }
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
        let matrices = [
            ("mass", &self.mass),
            ("stiffness", &self.stiffness),
            ("damping", &self.damping),
            ("control-location", &self.control_location),
            ("load-location", &self.load_location),
        ];
        let given = matrices.iter().find(|(_, m)| m.is_some()).map(|(name, _)| *name);
        match (&self.shear_building, given) {
            (Some(_), Some(name)) => Err(ConfigError::invalid(
                path,
                "model.shear-building",
                format!("given together with model.{name}: use either [model.shear-building] or the matrices"),
            )),
            (Some(sb), None) => self.shear_building(path, sb),
            (None, _) => self.matrices(path),
        }
    }

    /// The model of `[model.shear-building]` and `[[model.actuator]]`.
    fn shear_building(&self, path: &Path, sb: &ShearBuildingConfig) -> Result<Model, ConfigError> {
        let factor = self.units.to_si();
        let damping = match (&sb.damping, &sb.storey_damping) {
            (Some(r), None) => Damping::Rayleigh { ratio: r.ratio, modes: r.modes },
            (None, Some(c)) => Damping::Storey(c.iter().map(|c| c * factor).collect()),
            (Some(_), Some(_)) => {
                return Err(ConfigError::invalid(
                    path,
                    "model.shear-building.storey-damping",
                    "given together with damping: give one of them".into(),
                ));
            }
            (None, None) => {
                return Err(ConfigError::invalid(
                    path,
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
        building.model().map_err(|e| ConfigError::invalid(path, &format!("model.{}", e.key().toml()), e.to_string()))
    }

    /// The model of the five matrices of `[model]`.
    fn matrices(&self, path: &Path) -> Result<Model, ConfigError> {
        if !self.actuators.is_empty() {
            return Err(ConfigError::invalid(
                path,
                "model.actuator",
                "only with [model.shear-building]; the matrix form gives control-location".into(),
            ));
        }
        let factor = self.units.to_si();
        let matrix = |name: &str, rows: &Option<Rows>| {
            let key = format!("model.{name}");
            let rows = rows.as_ref().ok_or_else(|| {
                ConfigError::invalid(
                    path,
                    &key,
                    "missing: give the five matrices of [model], or [model.shear-building]".into(),
                )
            })?;
            matrix(path, &key, rows)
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
            ConfigError::invalid(path, &format!("model.{}", e.matrix()), message)
        })
    }
}
