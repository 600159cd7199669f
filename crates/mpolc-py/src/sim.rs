//! Records, resampling and time-history simulation with the CLI's metrics.

use std::path::PathBuf;

use mpolc_core::analysis::metrics::{ResponseModel, actuator_force_factors};
use mpolc_core::analysis::simulate::check_fits;
use mpolc_core::control::controller::Delay;
use mpolc_core::devices::assembly::{Hardware, LoopController, TruePlant};
use mpolc_core::ground::record::{read_record as core_read_record, resample as core_resample};
use mpolc_core::limits::{self, number};
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::suite::{RunContext, RunResult, loop_radius};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::control::PyController;
use crate::convert::{per_item, to_numpy1, vector, with_slice};
use crate::errors::{Error, Result};
use crate::law::delay_arguments;
use crate::model::PyModel;
use crate::result::PySimulationResult;

/// `json.loads(text)`.
pub(crate) fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// Reads a ground-acceleration record: a PEER NGA `.AT2` file (by extension, values in
/// g) or the plain format (`# dt_s: <seconds>` header, then one value in m/s² a line).
///
/// Args:
///     path: the record file (str or os.PathLike).
///
/// Returns:
///     (acc, dt): the accelerations (m/s², a new 1-D array; AT2 values converted from g
///     with g = 9.80665 m/s²) and the sample interval dt (s).
///
/// Raises:
///     RecordError: unreadable or malformed file (the message names the file and line).
#[pyfunction]
pub(crate) fn read_record<'py>(py: Python<'py>, path: PathBuf) -> Result<(Bound<'py, PyArray1<f64>>, f64)> {
    let record = py.detach(|| core_read_record(&path))?;
    Ok((to_numpy1(py, &record.acceleration), record.dt))
}

/// The checks of `mpolc_core::limits` on a record given as an array: samples (named
/// `name`), its sample interval and the scale factor.
fn check_record(acc: &[f64], name: &str, dt_record: f64, scale: f64) -> Result<()> {
    limits::samples(acc).map_err(|e| e.at(name))?;
    limits::time_step(dt_record).map_err(|e| e.at("dt_record"))?;
    limits::finite(scale).map_err(|e| e.at("scale"))?;
    Ok(())
}

/// Resamples a record to the control step by linear interpolation at t = k·dt while t
/// does not pass the last sample, after multiplying by `scale` (what `mpolc run` does
/// to every record).
///
/// Args:
///     acc: accelerations (m/s²), sample k at t = k·dt_record.
///     dt_record: the record's sample interval (s).
///     dt: the control step (s).
///     scale: factor applied to the accelerations (dimensionless).
///
/// Returns:
///     The ground acceleration at each control step (m/s², a new 1-D array).
///
/// Raises:
///     ShapeError: acc is not 1-D.
///     MpolcError: empty or non-finite acc, non-positive dt_record or dt, non-finite scale,
///         more than MAX_STEPS (10⁸) resampled steps.
#[pyfunction]
#[pyo3(signature = (acc, dt_record, dt, scale = 1.0))]
pub(crate) fn resample<'py>(
    py: Python<'py>,
    acc: &Bound<'py, PyAny>,
    dt_record: f64,
    dt: f64,
    scale: f64,
) -> Result<Bound<'py, PyArray1<f64>>> {
    let acc = vector(acc, "acc")?;
    check_record(&acc, "acc", dt_record, scale)?;
    limits::time_step(dt).map_err(|e| e.at("dt"))?;
    let out = py.detach(|| core_resample(&acc, dt_record, dt, scale)).map_err(|e| e.at("dt"))?;
    Ok(to_numpy1(py, &out))
}

/// K_true / K_design and C_true / C_design as the results label them: 1 for the design
/// model itself, NaN (null in `to_dict`) for any other plant.
fn scales(plant: &Model, design: Option<&Model>) -> (f64, f64) {
    match design {
        Some(d) if d != plant => (f64::NAN, f64::NAN),
        _ => (1.0, 1.0),
    }
}

/// The uncontrolled run and, with a controller, the controlled run of one record on one
/// true plant, by the core's `RunContext::uncontrolled` and `RunContext::controlled` as
/// `mpolc_core::study::suite::run` does them: the plant with the input delayed by the
/// fraction of a step of a delay that is not whole (`Discrete::for_delay`). `actual_delay` is
/// the true loop's delay when it differs from the controller's design delay (forces in
/// flight that the predictor does not know of, and the true delay's fraction of a step). A
/// loop with sensors, force limits or actuator lags (`hardware` not ideal) runs on the plant
/// as built (`TruePlant::with_true_delay`).
#[allow(clippy::too_many_arguments)]
fn runs(
    model: &Model,
    design: Option<&Model>,
    record: &str,
    ground: &[f64],
    dt: f64,
    controller: Option<(&LoopController, &Hardware)>,
    actual_delay: Option<Delay>,
    keep_history: bool,
) -> Result<(RunResult, Option<RunResult>)> {
    let continuous = model.state_space();
    let plant = discretize(&continuous, dt)?;
    if let Some((c, _)) = controller {
        check_fits(&plant, c.controller())?;
    }
    let responses = ResponseModel::new(model, &continuous);
    let (stiffness_scale, damping_scale) = scales(model, design);
    let ctx = RunContext { record, stiffness_scale, damping_scale, dt };
    let (free, baseline) = ctx.uncontrolled(&plant, &responses, ground, keep_history)?;
    let controlled = match controller {
        None => None,
        Some((c, hardware)) => {
            let law = c.law();
            let actual = actual_delay.unwrap_or(law.delay);
            let built = if hardware.is_ideal() {
                None
            } else {
                Some(TruePlant::new(model, hardware, dt)?.with_true_delay(actual)?)
            };
            let own = plant.for_delay(&continuous, actual)?;
            let rho = loop_radius(c, &own, built.as_ref(), actual)?;
            let built = built.as_ref().map(|b| (b, hardware));
            Some(ctx.controlled(&own, built, &responses, ground, c, actual, rho, &baseline)?)
        }
    };
    Ok((free, controlled))
}

/// Simulates the structure under a ground acceleration, uncontrolled or with a
/// controller, and computes the CLI's metrics.
///
/// The record is resampled to the control step (`resample`), the plant
/// z_{k+1} = A z_k + B u_k + E d_k (Eq. 5) is run from z₀ = 0 without control, then, with
/// a controller, again with u_k = `controller.step(z_k, d_k)` on a reset copy of it (the
/// controller itself is not advanced). The metrics accumulate in the loop; the time
/// histories (`t`, `z`, `u`, `force`, `ground_acc`) are kept too unless
/// `keep_history=False` (one run is small; `simulate_many` keeps none).
/// As in `mpolc run`, a controlled run counts as diverged (and stops) once a state
/// exceeds `DIVERGENCE_FACTOR` × the largest |state| of the uncontrolled run, and K_d
/// (Eq. 46) compares the two RMS top-floor displacements. Releases the GIL.
///
/// Args:
///     model: the structure (the plant; the controller may have been designed for
///         another model of the same size).
///     ground_acc: accelerations (m/s², 1-D), or a record file path (str or
///         os.PathLike) read with `read_record`.
///     dt_record: sample interval of `ground_acc` (s); taken from the file for a path.
///     controller: a `Controller`, or None for the uncontrolled structure.
///     dt: control and simulation step (s); default the controller's dt, else
///         dt_record. With a controller it must equal the controller's dt.
///     scale: factor applied to the accelerations (dimensionless).
///     actual_delay_steps: delay of the true loop (control steps) when it differs from
///         the controller's design delay L, e.g. an unmodelled delay (the CLI's
///         `[plant] delay-offset`); default L. Needs a controller.
///     actual_delay: the true loop's delay in seconds instead (give actual_delay_steps or
///         actual_delay, not both), any fraction of a step (the CLI's `[plant] delay`). It
///         runs on the loop as built too (estimator, force limits, lags): the computed
///         forces reach the plant after the true delay, the filter not knowing it.
///     keep_history: keep the time histories (8·(2n + n_c + 2) bytes per step, the
///         default); False: those attributes are None, the metrics the same.
///     noise_seed: seed of the sensors' noise for a controller with an estimator
///         (default the estimator's `seed`).
///     measurement_noise: False runs the estimator's sensors without noise (a check of
///         the filter itself).
///     actuator_time_constant: deprecated (a DeprecationWarning): give the lag to the
///         controller, `Controller(..., actuator_time_constant=...)`. Here it replaces the
///         controller's lags for this run only: first-order lag of each actuator's
///         delivered force (s), or one number for every actuator, which the controller does
///         not know. `u` and `force` are the delivered input and force whenever there is a
///         lag.
///
/// Returns:
///     A `SimulationResult` (its `uncontrolled` holds the uncontrolled run).
///
/// Raises:
///     ShapeError: ground_acc not 1-D, or a controller of another size than the model.
///     MpolcError: empty or non-finite ground_acc, bad dt / dt_record / scale, more than
///         MAX_STEPS (10⁸) control steps, a dt so large that the discrete plant overflows.
///     RecordError: the record file is unreadable or malformed.
#[pyfunction]
#[pyo3(signature = (
    model, ground_acc, dt_record = None, controller = None, dt = None, scale = 1.0, *, actual_delay_steps = None,
    keep_history = true, noise_seed = None, measurement_noise = true, actuator_time_constant = None,
    actual_delay = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    ground_acc: &Bound<'py, PyAny>,
    dt_record: Option<f64>,
    controller: Option<PyRef<'py, PyController>>,
    dt: Option<f64>,
    scale: f64,
    actual_delay_steps: Option<&Bound<'py, PyAny>>,
    keep_history: bool,
    noise_seed: Option<u64>,
    measurement_noise: bool,
    actuator_time_constant: Option<&Bound<'py, PyAny>>,
    actual_delay: Option<f64>,
) -> Result<PySimulationResult> {
    // The record `acc` (sampled at `dt_record`) checked and resampled to the control step
    // (the controller's, else `dt`, else the record's), with that step.
    let resampled = |acc: &[f64], dt_record: f64| -> Result<(Vec<f64>, f64)> {
        check_record(acc, "ground_acc", dt_record, scale)?;
        let dt = match (&controller, dt) {
            (Some(c), Some(dt)) if dt != c.design.discrete.dt => {
                return Err(Error::value(format!(
                    "dt: the controller was designed for dt = {} s, simulate got dt = {} s",
                    number(c.design.discrete.dt),
                    number(dt)
                )));
            }
            (Some(c), _) => c.design.discrete.dt,
            (None, Some(dt)) => dt,
            (None, None) => dt_record,
        };
        limits::time_step(dt).map_err(|e| e.at("dt"))?;
        limits::resampled_steps(acc.len(), dt_record, dt).map_err(|e| e.at("dt"))?;
        Ok((core_resample(acc, dt_record, dt, scale).map_err(|e| e.at("dt"))?, dt))
    };
    let is_path = ground_acc.is_instance_of::<PyString>() || ground_acc.hasattr("__fspath__")?;
    let (name, ground, dt) = if is_path {
        let path: PathBuf = ground_acc.extract()?;
        let record = py.detach(|| core_read_record(&path))?;
        if let Some(given) = dt_record.filter(|&given| given != record.dt) {
            return Err(Error::value(format!(
                "dt_record: the record file has dt = {} s, got dt_record = {} s",
                number(record.dt),
                number(given)
            )));
        }
        let (ground, dt) = resampled(&record.acceleration, record.dt)?;
        (record.name, ground, dt)
    } else {
        // Resampled from numpy's buffer with the GIL held (it may not be read without),
        // in the one pass that makes the loop's copy.
        let (ground, dt) = with_slice(ground_acc, "ground_acc", |acc| {
            let dt_record = dt_record.ok_or_else(|| {
                Error::value("dt_record: required when ground_acc is an array (sample interval, s)".to_owned())
            })?;
            resampled(acc, dt_record)
        })?;
        (String::new(), ground, dt)
    };
    let model = model.model()?;
    let names = ("actual_delay_steps", "actual_delay");
    let actual_delay = match &controller {
        None if actual_delay_steps.is_some() || actual_delay.is_some() => {
            let given = if actual_delay_steps.is_some() { names.0 } else { names.1 };
            return Err(Error::value(format!("{given}: needs a controller")));
        }
        None => None,
        Some(_) => delay_arguments(actual_delay_steps, actual_delay, dt, names)?,
    };
    let nc = model.actuators();
    let time_constant = actuator_time_constant.map(|t| per_item(t, "actuator_time_constant", nc)).transpose()?;
    if time_constant.is_some() && controller.is_some() {
        let category = py.get_type::<pyo3::exceptions::PyDeprecationWarning>();
        PyErr::warn(
            py,
            &category,
            c"simulate(actuator_time_constant=...) is deprecated: give the lag to the controller, \
              Controller(..., actuator_time_constant=...), so that every analysis of it has the lag",
            1,
        )?;
    }
    let loop_parts = match controller.as_deref() {
        None => {
            if time_constant.is_some() || noise_seed.is_some() {
                return Err(Error::value("actuator_time_constant, noise_seed: need a controller".to_owned()));
            }
            None
        }
        Some(c) => {
            let mut hardware = c.hardware(time_constant)?;
            if let Some(s) = hardware.sensors.as_mut() {
                s.seed = noise_seed.unwrap_or(s.seed);
                if !measurement_noise {
                    s.noise_rms.iter_mut().for_each(|v| *v = 0.0);
                }
            }
            Some((c.running.clone(), hardware, c.model.clone()))
        }
    };
    let (free, controlled) = py.detach(|| {
        let (controller, design) = match &loop_parts {
            Some((c, h, m)) => (Some((c, h)), Some(m)),
            None => (None, None),
        };
        runs(model, design, &name, &ground, dt, controller, actual_delay, keep_history)
    })?;
    let factors = actuator_force_factors(model);
    let free = PySimulationResult::new(py, free, dt, &factors, None)?;
    match controlled {
        None => Ok(free),
        Some(run) => Ok(PySimulationResult::new(py, run, dt, &factors, Some(Py::new(py, free)?))?),
    }
}
