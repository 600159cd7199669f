//! The Kalman estimator `mpolc.Estimator` and the loop's hardware settings.

use mpolc_core::devices::actuator::Actuators;
use mpolc_core::devices::assembly::SensorSet;
use mpolc_core::devices::estimator::{Estimator, EstimatorError};
use mpolc_core::devices::sensors::Output;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{per_item, to_numpy2};
use crate::errors::{Error, Result};
use crate::model::{PyModel, Triple};

/// A core setting name (`noise-rms[2]`) as the Python argument is spelled (`noise_rms[2]`).
pub(crate) fn argument(key: &str) -> String {
    key.replace('-', "_")
}

/// Validated actuator settings from Python arguments: `force_limit` (N, of `Controller`) and
/// `actuator_time_constant` (s, of `simulate`), one value per actuator.
pub(crate) fn actuators(
    nc: usize,
    force_limit: Option<Vec<f64>>,
    time_constant: Option<Vec<f64>>,
) -> Result<Actuators> {
    Actuators::new(nc, force_limit, time_constant, false).map_err(|e| {
        let key = e.key();
        let name = match key.strip_prefix("time-constant") {
            Some(index) => format!("actuator_time_constant{index}"),
            None => argument(&key),
        };
        Error::with_context(&name, e)
    })
}

/// A steady-state Kalman filter in current-estimator form for `model` sampled with `dt`,
/// measured by `outputs` with Gaussian white noise: the estimate x̂_{k|k} that a
/// `Controller(..., estimator=...)` feeds its law instead of the measured state. The ground
/// acceleration, modelled as white noise of RMS `ground_noise_rms`, drives both the
/// structure and the sensors; the filter accounts for that correlation (cross term
/// S = E σ² Fᵀ) and is designed with the crate's own Riccati solver. Releases the GIL.
///
/// Args:
///     model: the structure (`Model`).
///     dt: control step Δt (s).
///     outputs: the sensors, e.g. ["absolute-acceleration:1", ..., "ground-acceleration"];
///         also "displacement:i", "velocity:i", "drift:i" (floors 1..n).
///     noise_rms: RMS of each sensor's noise, in its output's SI unit (m, m/s, m/s²); ≥ 0
///         (0: a noiseless sensor, except the ground sensor); one number for every sensor.
///     ground_noise_rms: σ, the RMS of the ground acceleration as white noise (m/s²).
///     seed: seed of the measurement noise `simulate` draws (reproducible runs).
///
/// Raises:
///     MpolcError: an unknown output, a floor out of range, noise negative (or 0 for the ground sensor), a mode the
///         sensors do not observe (named in the message), a bad dt.
///     ShapeError: noise_rms of another length than outputs, or no output.
#[pyclass(module = "mpolc", name = "Estimator")]
pub(crate) struct PyEstimator {
    pub(crate) inner: Estimator,
    pub(crate) model: Model,
    pub(crate) sensors: SensorSet,
}

#[pymethods]
impl PyEstimator {
    #[new]
    #[pyo3(signature = (model, dt, outputs, noise_rms, ground_noise_rms, *, seed = 1))]
    fn new(
        py: Python<'_>,
        model: PyRef<'_, PyModel>,
        dt: f64,
        outputs: Vec<String>,
        noise_rms: &Bound<'_, PyAny>,
        ground_noise_rms: f64,
        seed: u64,
    ) -> Result<Self> {
        let model = model.model()?.clone();
        let outputs = outputs
            .iter()
            .enumerate()
            .map(|(i, name)| {
                Output::parse(name, model.dofs()).map_err(|e| Error::with_context(&format!("outputs[{i}]"), e))
            })
            .collect::<Result<Vec<_>>>()?;
        let noise_rms = per_item(noise_rms, "noise_rms", outputs.len())?;
        let sensors = SensorSet { outputs, noise_rms, seed, ground_noise_rms };
        let inner = py.detach(|| -> Result<Estimator> {
            let continuous = model.state_space();
            let discrete = discretize(&continuous, dt)?;
            sensors
                .estimator(&continuous, &discrete, model.dofs())
                .map_err(|e: EstimatorError| Error::with_context(&argument(&e.key()), e))
        })?;
        // A stable mode the sensors miss is accepted (a Kalman filter needs detectability);
        // the user hears of it once, as the CLI says it on stderr.
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        for w in inner.warnings() {
            let message = std::ffi::CString::new(w).map_err(|e| Error::value(e.to_string()))?;
            PyErr::warn(py, &category, &message, 1)?;
        }
        Ok(Self { inner, model, sensors })
    }

    /// The stable modes the sensors do not see, by frequency: dicts with `frequency_hz`,
    /// `damping_ratio` (fraction) and `modulus` (|λ| of the sampled mode, < 1).
    #[getter]
    fn unobserved_modes(&self) -> Vec<std::collections::BTreeMap<&'static str, f64>> {
        self.inner
            .unobserved_modes
            .iter()
            .map(|m| {
                [("frequency_hz", m.frequency_hz), ("damping_ratio", m.damping_ratio), ("modulus", m.modulus)]
                    .into_iter()
                    .collect()
            })
            .collect()
    }

    /// M = P Cᵀ Σ⁻¹ (2n × p): x̂_{k|k} = x̂_{k|k−1} + M (y_k − D u_k − C x̂_{k|k−1}).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.gain)
    }

    /// P (2n × 2n): the steady-state a priori error covariance (m², m²/s, m²/s²).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.covariance)
    }

    /// P − M Σ Mᵀ: the covariance of the error of x̂_{k|k}.
    #[getter]
    fn filtered_covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.filtered_covariance())
    }

    /// Σ = C P Cᵀ + F σ² Fᵀ + diag(noise_rms²) (p × p), the innovation covariance.
    #[getter]
    fn innovation_covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.innovation_covariance)
    }

    /// (C, D, F) of y = C z + D u + F d (p × 2n, p × n_c, p × 1) on the discrete step.
    fn output_matrices<'py>(&self, py: Python<'py>) -> Triple<'py> {
        let m = &self.inner.matrices;
        (to_numpy2(py, &m.c), to_numpy2(py, &m.d), to_numpy2(py, &m.f))
    }

    /// The sensors, as named.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.inner.outputs.iter().map(ToString::to_string).collect()
    }

    /// RMS of each sensor's noise.
    #[getter]
    fn noise_rms(&self) -> Vec<f64> {
        self.inner.noise_rms.clone()
    }

    /// σ of the ground acceleration (m/s²).
    #[getter]
    fn ground_noise_rms(&self) -> f64 {
        self.inner.ground_noise_rms
    }

    /// Control step Δt (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.plant.dt
    }

    fn __repr__(&self) -> String {
        format!("Estimator(outputs={:?}, dt={})", self.outputs(), self.inner.plant.dt)
    }
}
