//! `[sweep]`: the grid of `mpolc sweep`, control-weight factors × delays × the devices of
//! the loop as built (sensor-noise factors, force limits, actuator lag times).

use std::fmt;
use std::path::Path;

use serde::Deserialize;
use serde::de::{self, Deserializer, Visitor};

use crate::devices::assembly::Hardware;
use crate::limits;
use crate::structure::delay::Delay;
use crate::study::config::device_axes::{Axis, AxisError, DeviceAxes, SweepDevices};
use crate::study::config::error::ConfigError;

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
    /// Factors multiplying every sensor's `noise-rms` (the filter redesigned for each);
    /// needs `[sensors]`. Default: the study's noise.
    pub noise_rms_factor: Option<Vec<f64>>,
    /// Force limits (N) of every actuator, in place of `[actuators] force-limit`.
    pub force_limit: Option<Vec<f64>>,
    /// Lag time constants (s) of every actuator, in place of `[actuators] time-constant`
    /// (0: none).
    pub time_constant: Option<Vec<f64>>,
}

/// A validated `[sweep]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Factors on R.
    pub control_weight_factors: Vec<f64>,
    /// Design delays.
    pub delays: Vec<Delay>,
    /// The device axes: noise factors × force limits × lag times, outermost first (one
    /// default point without them).
    pub devices: Vec<SweepDevices>,
}

impl SweepConfig {
    /// The validated grid; `delays` (steps) are `control.delays`, the default of `delays`;
    /// `hardware` the study's devices, `dt` its step (s).
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] at `sweep.…`: an empty or non-positive factor range, a
    /// delay range that is empty or whose last delay is longer than [`limits::MAX_DELAY_STEPS`],
    /// a device axis that is empty or has a value its `[actuators]`/`[sensors]` key refuses.
    pub(crate) fn sweep(
        &self,
        path: &Path,
        delays: &[Delay],
        hardware: &Hardware,
        dt: f64,
    ) -> Result<Sweep, ConfigError> {
        let invalid = |key: &str, message: String| ConfigError::invalid(path, key, message);
        let sw = self;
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
            None => delays.to_vec(),
            Some(r) if r.step == 0 || r.from > r.to => {
                return Err(invalid("sweep.delays", format!("needs from ≤ to and step ≥ 1, got {r:?}")));
            }
            Some(r) => {
                limits::delay(i64::try_from(r.to).unwrap_or(i64::MAX))
                    .map_err(|e| invalid("sweep.delays.to", e.to_string()))?;
                (r.from..=r.to).step_by(r.step).map(Delay::steps).collect()
            }
        };
        let devices = self.devices(path, hardware, dt)?;
        Ok(Sweep { control_weight_factors, delays, devices })
    }

    /// The device axes ([`DeviceAxes::points`]), errors at their `sweep.…` keys.
    fn devices(&self, path: &Path, hardware: &Hardware, dt: f64) -> Result<Vec<SweepDevices>, ConfigError> {
        let axes = DeviceAxes {
            noise_rms_factor: self.noise_rms_factor.clone(),
            force_limit: self.force_limit.clone(),
            time_constant: self.time_constant.clone(),
        };
        let key = |axis: Axis| match axis {
            Axis::NoiseRmsFactor => "sweep.noise-rms-factor",
            Axis::ForceLimit => "sweep.force-limit",
            Axis::TimeConstant => "sweep.time-constant",
        };
        axes.points(hardware, dt).map_err(|e| {
            let (at, message) = match &e {
                AxisError::Empty { axis } => (key(*axis).to_owned(), e.to_string()),
                AxisError::Value { axis, index, .. } => (format!("{}[{index}]", key(*axis)), e.to_string()),
                AxisError::NoSensors => {
                    (key(Axis::NoiseRmsFactor).to_owned(), "needs [sensors] whose noise it scales".into())
                }
                AxisError::Noise { .. } => (key(Axis::NoiseRmsFactor).to_owned(), e.to_string()),
            };
            ConfigError::invalid(path, &at, message)
        })
    }
}
