//! The device axes of a sweep (sensor-noise factors × force limits × actuator lag times),
//! validated as their `[sensors]`/`[actuators]` keys are: one definition for a study's
//! `[sweep]` and for Python's `simulate_many` grid, each front end naming its own keys.

use thiserror::Error;

use crate::devices::assembly::Hardware;
use crate::limits;

/// One point of a sweep's device axes: `None` where the study's own devices are kept.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SweepDevices {
    /// Factor on every sensor's noise RMS.
    pub noise_rms_factor: Option<f64>,
    /// Force limit of every actuator (N).
    pub force_limit_n: Option<f64>,
    /// Lag time constant of every actuator (s).
    pub time_constant_s: Option<f64>,
}

impl SweepDevices {
    /// `hardware` with this point's devices: every sensor's noise RMS × the factor, every
    /// actuator's force limit (N) and lag time constant (s) replaced.
    pub fn apply(&self, hardware: &Hardware) -> Hardware {
        let mut h = hardware.clone();
        if let (Some(f), Some(s)) = (self.noise_rms_factor, h.sensors.as_mut()) {
            s.noise_rms.iter_mut().for_each(|v| *v *= f);
        }
        let nc = h.actuators.time_constant_s.len();
        if let Some(l) = self.force_limit_n {
            h.actuators.force_limit_n = Some(vec![l; nc]);
        }
        if let Some(t) = self.time_constant_s {
            h.actuators.time_constant_s = vec![t; nc];
        }
        h
    }
}

/// An axis of [`DeviceAxes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Factors on every sensor's noise RMS.
    NoiseRmsFactor,
    /// Force limits (N).
    ForceLimit,
    /// Lag time constants (s).
    TimeConstant,
}

/// Why device axes were refused; the front end names the axis's key.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AxisError {
    /// An axis with no value.
    #[error("lists no value")]
    Empty {
        /// The axis.
        axis: Axis,
    },
    /// A value its `[sensors]`/`[actuators]` key refuses.
    #[error("{problem}")]
    Value {
        /// The axis.
        axis: Axis,
        /// 0-based entry.
        index: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// Noise factors without sensors.
    #[error("needs sensors whose noise it scales")]
    NoSensors,
    /// A factor that takes a sensor's noise out of range.
    #[error("sensor {sensor}: {problem}")]
    Noise {
        /// 0-based sensor.
        sensor: usize,
        /// What is wrong with its noise.
        problem: String,
    },
}

/// The device axes as given: each list, or `None` for the study's own devices.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeviceAxes {
    /// Factors on every sensor's noise RMS (the filter redesigned for each).
    pub noise_rms_factor: Option<Vec<f64>>,
    /// Force limits of every actuator (N).
    pub force_limit: Option<Vec<f64>>,
    /// Lag time constants of every actuator (s; 0: none).
    pub time_constant: Option<Vec<f64>>,
}

impl DeviceAxes {
    /// Every point noise factor × force limit × lag time (outermost first; one point of the
    /// study's own devices without axes) on `hardware`, at step `dt` (s).
    ///
    /// # Errors
    /// [`AxisError`]: an empty axis, a factor or force limit that is not a positive finite
    /// number, a lag time constant out of range, noise factors without sensors or that take
    /// a noise out of range.
    pub fn points(&self, hardware: &Hardware, dt: f64) -> Result<Vec<SweepDevices>, AxisError> {
        let axis = |values: &Option<Vec<f64>>, axis: Axis, check: &dyn Fn(f64) -> Result<(), String>| {
            let Some(values) = values else { return Ok(vec![None]) };
            if values.is_empty() {
                return Err(AxisError::Empty { axis });
            }
            for (index, &v) in values.iter().enumerate() {
                check(v).map_err(|problem| AxisError::Value { axis, index, problem })?;
            }
            Ok(values.iter().copied().map(Some).collect())
        };
        let positive = |v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(format!("must be a positive finite number, got {v}")) }
        };
        if self.noise_rms_factor.is_some() && hardware.sensors.is_none() {
            return Err(AxisError::NoSensors);
        }
        let noise = axis(&self.noise_rms_factor, Axis::NoiseRmsFactor, &positive)?;
        let limits = axis(&self.force_limit, Axis::ForceLimit, &positive)?;
        let lags = axis(&self.time_constant, Axis::TimeConstant, &|t| {
            limits::lag_time_constant(t, dt).map(drop).map_err(|e| e.to_string())
        })?;
        let mut devices = Vec::with_capacity(noise.len() * limits.len() * lags.len());
        for &noise_rms_factor in &noise {
            for &force_limit_n in &limits {
                for &time_constant_s in &lags {
                    devices.push(SweepDevices { noise_rms_factor, force_limit_n, time_constant_s });
                }
            }
        }
        // Each noise level's filter must exist (a factor can push a noise out of range).
        for d in devices.iter().filter(|d| d.noise_rms_factor.is_some()) {
            if let Some(s) = &d.apply(hardware).sensors {
                // A noiseless sensor stays noiseless at every factor.
                for (sensor, &v) in s.noise_rms.iter().enumerate().filter(|(_, v)| **v > 0.0) {
                    limits::noise_rms(v).map_err(|e| AxisError::Noise { sensor, problem: e.to_string() })?;
                }
            }
        }
        Ok(devices)
    }
}
