//! `simulate_many`: many records × many controllers (or a grid of laws) in parallel, the
//! rows of `mpolc sweep` as columns.

use mpolc_core::analysis::criteria::RunCriteria;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use mpolc_core::control::controller::{Algorithm, Compensation};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{Hardware, LoopController};
use mpolc_core::ground::record::{read_record, resample};
use mpolc_core::limits;
use mpolc_core::structure::delay::{self, DelaySpec};
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::{
    Axis, AxisError, DEFAULT_PADE_ORDER, DeviceAxes, LoadOptions, Study, SweepDevices, Weights,
};
use mpolc_core::study::suite::law_grid;
use mpolc_core::study::sweep::{Grid, GroundMotion, SweepError, SweepReport, run_controllers, run_grid, run_sweep};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use rayon::prelude::*;

use crate::control::{PyController, loop_hardware, state_weight};
use crate::convert::{matrix_or_scalar, rows_to_numpy2, to_numpy1, vector};
use crate::errors::{Error, Result};
use crate::estimator::PyEstimator;
use crate::law::parse_name;
use crate::model::PyModel;

/// A sweep's error for Python, naming `max_runs` when the runs were over its cap.
fn sweep_error(e: SweepError) -> Error {
    match e {
        SweepError::TooManyRuns(refused) => refused.at("max_runs").into(),
        e => e.into(),
    }
}

/// A record as given: a file, or samples with their interval.
enum Source {
    File(PathBuf),
    Samples { name: String, acc: Vec<f64>, dt_record: f64 },
}

/// The records argument: a list of paths or 1-D arrays (arrays named `record<i>`), or a
/// dict from names to paths or arrays.
fn sources(records: &Bound<'_, PyAny>, dt_record: Option<f64>) -> Result<Vec<(Option<String>, Source)>> {
    let items: Vec<(Option<String>, Bound<'_, PyAny>)> = match records.cast::<PyDict>() {
        Ok(d) => d.iter().map(|(k, v)| Ok((Some(k.extract::<String>()?), v))).collect::<PyResult<_>>()?,
        Err(_) => records.try_iter()?.map(|v| Ok((None, v?))).collect::<PyResult<_>>()?,
    };
    if items.is_empty() {
        return Err(Error::value("records: no record given".to_owned()));
    }
    items
        .into_iter()
        .enumerate()
        .map(|(i, (name, item))| {
            if item.is_instance_of::<PyString>() || item.hasattr("__fspath__")? {
                return Ok((name, Source::File(item.extract()?)));
            }
            let key = format!("records[{i}]");
            let acc = vector(&item, &key)?;
            limits::samples(&acc).map_err(|e| e.at(key.as_str()))?;
            let dt_record = dt_record.ok_or_else(|| {
                Error::value(format!("dt_record: required when {key} is an array (sample interval, s)"))
            })?;
            limits::time_step(dt_record).map_err(|e| e.at("dt_record"))?;
            Ok((name, Source::Samples { name: format!("record{i}"), acc, dt_record }))
        })
        .collect()
}

/// Reads (in parallel) and resamples every record to `dt`.
fn ground_motions(sources: Vec<(Option<String>, Source)>, dt: f64, scale: f64) -> Result<Vec<GroundMotion>> {
    sources
        .into_par_iter()
        .map(|(name, source)| {
            let (stem, acc, dt_record) = match source {
                Source::File(path) => {
                    let r = read_record(&path)?;
                    (r.name, r.acceleration, r.dt)
                }
                Source::Samples { name, acc, dt_record } => (name, acc, dt_record),
            };
            let acceleration = resample(&acc, dt_record, dt, scale).map_err(|e| e.at("dt"))?;
            Ok(GroundMotion { name: name.unwrap_or(stem), acceleration })
        })
        .collect::<Result<Vec<_>>>()
        .and_then(|motions| {
            let names: Vec<&str> = motions.iter().map(|m| m.name.as_str()).collect();
            limits::record_names(&names).map_err(|e| e.at("records"))?;
            Ok(motions)
        })
}

/// A list of names parsed as the config spells them.
fn names<T: for<'de> serde::Deserialize<'de>>(grid: &Bound<'_, PyDict>, key: &str, default: &[&str]) -> Result<Vec<T>> {
    let given: Vec<String> = match grid.get_item(key)? {
        Some(v) => v.extract()?,
        None => default.iter().map(|s| (*s).to_owned()).collect(),
    };
    given.iter().enumerate().map(|(i, n)| parse_name(&format!("grid[{key:?}][{i}]"), n)).collect()
}

/// The grid's algorithms with their weights, its laws, and the device points of its loop
/// with the hardware each gives.
struct GridSpec {
    dt: f64,
    algorithms: Vec<(Algorithm, Weights)>,
    laws: Vec<mpolc_core::control::controller::Law>,
    factors: Vec<f64>,
    devices: Vec<(SweepDevices, Hardware)>,
}

const GRID_KEYS: [&str; 15] = [
    "dt",
    "algorithms",
    "delays",
    "delays_s",
    "compensations",
    "predictors",
    "state_weight",
    "control_weight",
    "control_weight_factors",
    "estimator",
    "force_limit",
    "actuator_time_constant",
    "noise_rms_factors",
    "force_limits",
    "time_constants",
];

/// The loop's devices of `grid`: its base hardware (`estimator`, `force_limit`,
/// `actuator_time_constant`, as `Controller` takes them) and the points of its device axes
/// (`noise_rms_factors`, `force_limits`, `time_constants`, as a study's `[sweep]`
/// `noise-rms-factor`, `force-limit`, `time-constant`: the core's [`DeviceAxes`]).
fn grid_devices(model: &Model, grid: &Bound<'_, PyDict>, dt: f64) -> Result<Vec<(SweepDevices, Hardware)>> {
    let estimator = match grid.get_item("estimator")? {
        Some(e) => Some(
            e.cast_into::<PyEstimator>()
                .map_err(|_| Error::value("grid[\"estimator\"]: expected an Estimator".to_owned()))?,
        ),
        None => None,
    };
    let estimator = estimator.as_ref().map(|e| e.borrow());
    let (force_limit, lag) = (grid.get_item("force_limit")?, grid.get_item("actuator_time_constant")?);
    let (hardware, _) = loop_hardware(model, dt, estimator.as_deref(), force_limit.as_ref(), lag.as_ref())?;
    let list = |key: &str| -> Result<Option<Vec<f64>>> { Ok(grid.get_item(key)?.map(|v| v.extract()).transpose()?) };
    let axes = DeviceAxes {
        noise_rms_factor: list("noise_rms_factors")?,
        force_limit: list("force_limits")?,
        time_constant: list("time_constants")?,
    };
    let key = |axis: Axis| match axis {
        Axis::NoiseRmsFactor => "grid[\"noise_rms_factors\"]",
        Axis::ForceLimit => "grid[\"force_limits\"]",
        Axis::TimeConstant => "grid[\"time_constants\"]",
    };
    let points = axes.points(&hardware, dt).map_err(|e| {
        Error::value(match &e {
            AxisError::Value { axis, index, .. } => format!("{}[{index}]: {e}", key(*axis)),
            AxisError::Empty { axis } => format!("{}: {e}", key(*axis)),
            AxisError::NoSensors => {
                format!("{}: needs an \"estimator\" whose sensors' noise it scales", key(Axis::NoiseRmsFactor))
            }
            AxisError::Noise { .. } => format!("{}: {e}", key(Axis::NoiseRmsFactor)),
        })
    })?;
    Ok(points.into_iter().map(|d| (d, d.apply(&hardware))).collect())
}

fn grid_spec(model: &PyModel, grid: &Bound<'_, PyDict>) -> Result<GridSpec> {
    for key in grid.keys() {
        let key: String = key.extract()?;
        if !GRID_KEYS.contains(&key.as_str()) {
            return Err(Error::value(format!("grid: unknown key {key:?}; expected one of {GRID_KEYS:?}")));
        }
    }
    let required = |key: &str| grid.get_item(key)?.ok_or_else(|| Error::value(format!("grid: {key:?} is required")));
    let dt = limits::time_step(required("dt")?.extract()?).map_err(|e| e.at("grid[\"dt\"]"))?;
    let algorithms: Vec<Algorithm> = names(grid, "algorithms", &["olc", "molc"])?;
    let compensation: Vec<Compensation> = names(grid, "compensations", &["none", "predictive"])?;
    let predictors: Vec<Predictor> = names(grid, "predictors", &["trapezoid"])?;
    // The design delays in steps or in seconds, read by the core as a study file's
    // `control.delays` are.
    let (specs, key): (Vec<DelaySpec>, &str) = match (grid.get_item("delays")?, grid.get_item("delays_s")?) {
        (Some(_), Some(_)) => {
            return Err(Error::value("grid: give \"delays\" (steps) or \"delays_s\" (s), not both".to_owned()));
        }
        (Some(l), None) => (l.extract::<Vec<i64>>()?.into_iter().map(DelaySpec::Steps).collect(), "delays"),
        (None, Some(s)) => (s.extract::<Vec<f64>>()?.into_iter().map(DelaySpec::Seconds).collect(), "delays_s"),
        (None, None) => {
            return Err(Error::value("grid: \"delays\" (steps) or \"delays_s\" (s) is required".to_owned()));
        }
    };
    let delays = delay::delays(&specs, dt).map_err(|e| e.at(&format!("grid[{key:?}]")))?;
    let q = state_weight(model.model()?, grid.get_item("state_weight")?.as_ref())?;
    let r = matrix_or_scalar(&required("control_weight")?, "grid[\"control_weight\"]")?;
    let factors: Vec<f64> = match grid.get_item("control_weight_factors")? {
        Some(f) => f.extract()?,
        None => vec![1.0],
    };
    let factors = limits::factors(&factors).map_err(|e| e.at("grid[\"control_weight_factors\"]"))?;
    let devices = grid_devices(model.model()?, grid, dt)?;
    let laws = law_grid(&algorithms, &delays, &compensation, &predictors);
    let algorithms = algorithms.into_iter().map(|a| (a, Weights { q: q.clone(), r: r.clone() })).collect();
    Ok(GridSpec { dt, algorithms, laws, factors, devices })
}

/// The rows as columns: a dict of new numpy arrays (strings as lists, turned into numpy
/// arrays by the Python wrapper).
fn columns<'py>(py: Python<'py>, report: &SweepReport, actuators: usize) -> Result<Bound<'py, PyDict>> {
    let rows = &report.rows;
    let d = PyDict::new(py);
    let strings = |f: &dyn Fn(&mpolc_core::study::sweep::SweepRow) -> Option<String>| -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, rows.iter().map(f))
    };
    let floats = |f: &dyn Fn(&mpolc_core::study::sweep::SweepRow) -> Option<f64>| -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect::<Vec<_>>())
    };
    d.set_item("record", strings(&|r| Some(r.record.clone()))?)?;
    d.set_item("algorithm", strings(&|r| Some(r.algorithm.to_owned()))?)?;
    // L, or None for a delay that is not a whole number of steps (as in `mpolc sweep`'s
    // JSON), beside τ.
    d.set_item("delay_steps", PyList::new(py, rows.iter().map(|r| r.delay.as_whole()))?)?;
    d.set_item("delay_s", floats(&|r| Some(r.delay_s)))?;
    // The true plant of the run: the design model and delay but for a study's `[plant]`.
    d.set_item("actual_delay_steps", PyList::new(py, rows.iter().map(|r| r.actual_delay.as_whole()))?)?;
    d.set_item("actual_delay_s", floats(&|r| Some(r.actual_delay_s)))?;
    d.set_item("stiffness_scale", floats(&|r| Some(r.stiffness_scale)))?;
    d.set_item("damping_scale", floats(&|r| Some(r.damping_scale)))?;
    d.set_item("compensation", strings(&|r| Some(r.compensation.to_owned()))?)?;
    d.set_item("predictor", strings(&|r| r.predictor.map(str::to_owned))?)?;
    d.set_item("control_weight_factor", floats(&|r| Some(r.control_weight_factor)))?;
    // The device axes of `[sweep]` (NaN: the study's own devices).
    d.set_item("noise_rms_factor", floats(&|r| r.devices.noise_rms_factor))?;
    d.set_item("force_limit_n", floats(&|r| r.devices.force_limit_n))?;
    d.set_item("time_constant_s", floats(&|r| r.devices.time_constant_s))?;
    d.set_item("spectral_radius", floats(&|r| Some(r.spectral_radius)))?;
    d.set_item("stable", PyArray1::from_iter(py, rows.iter().map(|r| r.stable)))?;
    d.set_item("kd_percent", floats(&|r| r.kd_percent))?;
    let ku: Vec<f64> = rows
        .iter()
        .flat_map(|r| (0..actuators).map(move |j| r.ku_percent.as_ref().map_or(f64::NAN, |k| k[j])))
        .collect();
    let ku: Bound<'py, PyArray2<f64>> = rows_to_numpy2(py, &ku, rows.len(), actuators);
    d.set_item("ku_percent", ku)?;
    // The criteria as `mpolc sweep`'s CSV columns (NaN when unstable).
    for (i, name) in RunCriteria::COLUMNS.iter().enumerate() {
        d.set_item(name, floats(&|r| r.criteria.map(|c| c.values()[i])))?;
    }
    d.set_item("peak_top_displacement_m", floats(&|r| r.peak_top_displacement_m))?;
    Ok(d)
}

/// Runs many records under many controllers in parallel (all cores, GIL released) and
/// returns the rows of `mpolc sweep` as columns. Every run is exactly the controlled run
/// of `simulate(model, record, controller=...)` (same metrics, same spectral radius; the
/// loop as built: estimator, force limits, lags), after the uncontrolled run of each
/// record, which is shared.
///
/// Args:
///     model: the structure simulated (the plant).
///     records: a list of record files (str or os.PathLike) or 1-D arrays of m/s², or a
///         dict from names to them; names default to the file stems and `record<i>`.
///     controllers: a list of `Controller` (one dt), or a grid as a dict:
///         {"dt": s, "delays": [L, ...], "control_weight": R, "algorithms": ["olc",
///         "molc"], "compensations": ["none", "predictive"], "predictors":
///         ["trapezoid"], "state_weight": "energy" or Q, "control_weight_factors": [1.0]}
///         (algorithms × delays × compensations × predictors × factors on R, as the
///         `[sweep]` of a study); instead of "delays" (steps), "delays_s": [τ, ...] gives
///         the delays in seconds (each as `Controller`'s `delay`). The loop's devices as
///         `Controller` takes them: "estimator" (an `Estimator` of this model and dt; the
///         filter is redesigned for each noise level), "force_limit" (N) and
///         "actuator_time_constant" (s), each one number or one per actuator; and the
///         device axes of a study's `[sweep]`, each a list run on every law and factor:
///         "noise_rms_factors" (factors on every sensor's noise RMS; needs "estimator"),
///         "force_limits" (N, of every actuator) and "time_constants" (s, the lag of every
///         actuator, which the law does not know; 0: none), noise outermost.
///     dt_record: sample interval (s) of the records given as arrays.
///     scale: factor applied to every record (dimensionless).
///     max_runs: refuse more than this many runs (records × controllers or grid
///         configurations) before any work; default 1000000, at most 10000000.
///
/// Returns:
///     A dict of columns, one entry per run (record-major, then device point, then
///     factor, then law; or record, then controller): record, algorithm, delay_steps
///     (None for a delay that is not a whole number of steps), delay_s (s),
///     actual_delay_steps and actual_delay_s (the true delay: the design delay here; a
///     study's `[plant]` in `sweep_config`), stiffness_scale, damping_scale (1 for a grid,
///     NaN for a controller list),
///     compensation, predictor (None without prediction), control_weight_factor (NaN for
///     a controller list), noise_rms_factor, force_limit_n (N), time_constant_s (s) (the
///     points of the device axes, NaN otherwise),
///     spectral_radius, stable, kd_percent (NaN when unstable), ku_percent (runs × n_c),
///     the evaluation criteria against the record's uncontrolled run (NaN when unstable;
///     `SimulationResult.criteria` flattened): peak_drift_ratio, peak_acceleration_ratio,
///     peak_base_shear_ratio, peak_force_percent_weight (%), peak_stroke_ratio and the
///     same five rms_..., peak_top_displacement_m, and controller (index into the list,
///     list form only).
///
/// Raises:
///     MpolcError and subclasses, RecordError: as `simulate`, `Controller`; MpolcError
///     naming max_runs when there are more runs than it allows, or the grid key of a
///     device axis that is empty or holds a value its `Controller` argument refuses.
#[pyfunction]
#[pyo3(signature = (model, records, controllers, *, dt_record = None, scale = 1.0, max_runs = None))]
pub(crate) fn simulate_many<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    records: &Bound<'py, PyAny>,
    controllers: &Bound<'py, PyAny>,
    dt_record: Option<f64>,
    scale: f64,
    max_runs: Option<i64>,
) -> Result<Bound<'py, PyDict>> {
    limits::finite(scale).map_err(|e| e.at("scale"))?;
    let max_runs = limits::runs_cap(max_runs).map_err(|e| e.at("max_runs"))?;
    let sources = sources(records, dt_record)?;
    let never = AtomicBool::new(false);
    let progress = |_: u64| {};
    let inner = model.model()?;
    let actuators = inner.actuators();
    if let Ok(grid) = controllers.cast::<PyDict>() {
        let spec = grid_spec(&model, grid)?;
        let report = py.detach(|| -> Result<SweepReport> {
            let grounds = ground_motions(sources, spec.dt, scale)?;
            let nominal = Grid::nominal(inner);
            let grid = Grid {
                model: inner,
                plants: &nominal,
                dt: spec.dt,
                algorithms: &spec.algorithms,
                laws: spec.laws.clone(),
                control_weight_factors: &spec.factors,
                devices: spec.devices.clone(),
                pade_order: DEFAULT_PADE_ORDER,
            };
            run_grid(&grid, &grounds, max_runs, &progress, &never).map_err(sweep_error)
        })?;
        return columns(py, &report, actuators);
    }
    let list: Vec<PyRef<'py, PyController>> = controllers
        .try_iter()?
        .enumerate()
        .map(|(i, c)| {
            c?.extract::<PyRef<'py, PyController>>()
                .map_err(|_| Error::value(format!("controllers[{i}]: expected a Controller or a grid dict")))
        })
        .collect::<Result<_>>()?;
    let dt = match list.first() {
        None => return Err(Error::value("controllers: no controller given".to_owned())),
        Some(c) => c.design.discrete.dt,
    };
    if let Some((i, c)) = list.iter().enumerate().find(|(_, c)| c.design.discrete.dt != dt) {
        return Err(Error::value(format!(
            "controllers[{i}]: designed for dt = {} s, controllers[0] for dt = {} s; one dt per call",
            limits::number(c.design.discrete.dt),
            limits::number(dt)
        )));
    }
    let refs: Vec<(&LoopController, &Hardware)> = list.iter().map(|c| (&c.running, &c.design.hardware)).collect();
    let report = py.detach(|| -> Result<SweepReport> {
        let grounds = ground_motions(sources, dt, scale)?;
        run_controllers(inner, dt, &refs, &grounds, max_runs, &progress, &never).map_err(sweep_error)
    })?;
    let d = columns(py, &report, actuators)?;
    let n = refs.len();
    d.set_item("controller", PyArray1::from_iter(py, (0..report.rows.len()).map(|i| (i % n) as i64)))?;
    Ok(d)
}

/// Loads `path` with only record files `records` (all when None).
fn load_part(
    py: Python<'_>,
    path: &std::path::Path,
    records: Option<std::ops::Range<usize>>,
    keep_going: bool,
) -> Result<Study> {
    let options = LoadOptions { keep_going, records };
    Ok(py.detach(|| Study::load_with(path, &options))?)
}

/// Number of record files a study file names (each `[[record]]` path, and every file of
/// each glob), without reading any of them: the parts `sweep_config` can be split into.
///
/// Raises:
///     ConfigError: the file is unreadable or invalid.
#[pyfunction]
pub(crate) fn count_records(py: Python<'_>, path: PathBuf) -> Result<usize> {
    Ok(load_part(py, &path, Some(0..0), false)?.record_files)
}

/// Runs the `[sweep]` of a study file like `mpolc sweep PATH` (in parallel, GIL released)
/// and returns its rows as columns (the fields of `simulate_many`); with `start`/`stop`,
/// only record files start…stop−1 (see `count_records`) are read and run, so a study can be
/// split by record across machines (`mpolc.distributed.sweep`) and the parts concatenated.
///
/// Raises:
///     ConfigError: the file is unreadable or invalid. MpolcError: the study has no
///     [sweep] table, it has more runs than `max_runs` (default 1000000, as `mpolc sweep
///     --max-runs`), or a design failed.
#[pyfunction]
#[pyo3(signature = (path, start = None, stop = None, *, keep_going = false, max_runs = None))]
pub(crate) fn sweep_config<'py>(
    py: Python<'py>,
    path: PathBuf,
    start: Option<usize>,
    stop: Option<usize>,
    keep_going: bool,
    max_runs: Option<i64>,
) -> Result<Bound<'py, PyDict>> {
    let max_runs = limits::runs_cap(max_runs).map_err(|e| e.at("max_runs"))?;
    let range = match (start, stop) {
        (None, None) => None,
        (s, e) => Some(s.unwrap_or(0)..e.unwrap_or(usize::MAX)),
    };
    let study = load_part(py, &path, range, keep_going)?;
    let context = study.source.display().to_string();
    let never = AtomicBool::new(false);
    let report = py.detach(|| run_sweep(&study, max_runs, &|_| {}, &never)).map_err(|e| match e {
        SweepError::TooManyRuns(refused) => Error::with_context(&context, refused.at("max_runs")),
        e => Error::with_context(&context, e),
    })?;
    columns(py, &report, study.model.actuators())
}
