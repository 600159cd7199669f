//! Python bindings of `mpolc-core`: the extension module `mpolc._mpolc`, re-exported by
//! the Python package `mpolc` (`python/mpolc/__init__.py`, stubs in `_mpolc.pyi`).
//!
//! A thin layer: it converts numpy arrays to and from nalgebra matrices, checks shapes and
//! finiteness before calling the core (so no core assertion can panic into Python), maps
//! every core error to one exception class (the module `errors`) and releases the GIL
//! around the long computations. All numerics are `mpolc-core`'s.

mod batch;
mod control;
mod convert;
mod errors;
mod estimator;
mod export;
mod frequency;
mod gains;
mod law;
mod model;
mod result;
mod sim;
mod stochastic;
mod study;

use pyo3::prelude::*;

/// mpolc: modified predictive optimal linear control (MPOLC) of structures with a delayed
/// control loop. SI units throughout: kg, N/m, N·s/m, s, m, m/s², N.
#[pymodule]
fn _mpolc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("STANDARD_GRAVITY", mpolc_core::STANDARD_GRAVITY)?;
    m.add("DIVERGENCE_FACTOR", mpolc_core::study::suite::DIVERGENCE_FACTOR)?;
    m.add("MAX_DELAY_STEPS", mpolc_core::limits::MAX_DELAY_STEPS)?;
    m.add("MAX_STEPS", mpolc_core::limits::MAX_STEPS)?;
    m.add("MAX_SCAN_DELAY", mpolc_core::limits::MAX_SCAN_DELAY)?;
    m.add("MAX_STOREYS", mpolc_core::limits::MAX_STOREYS)?;
    m.add("DEFAULT_MAX_RUNS", mpolc_core::limits::DEFAULT_MAX_RUNS)?;

    m.add("MpolcError", py.get_type::<errors::py::MpolcError>())?;
    m.add("ShapeError", py.get_type::<errors::py::ShapeError>())?;
    m.add("ModelError", py.get_type::<errors::py::ModelError>())?;
    m.add("ConfigError", py.get_type::<errors::py::ConfigError>())?;
    m.add("RecordError", py.get_type::<errors::py::RecordError>())?;
    m.add("NotStabilizableError", py.get_type::<errors::py::NotStabilizableError>())?;
    m.add("NotDetectableError", py.get_type::<errors::py::NotDetectableError>())?;
    m.add("ConvergenceError", py.get_type::<errors::py::ConvergenceError>())?;

    m.add_class::<model::PyModel>()?;
    m.add_class::<control::PyController>()?;
    m.add_class::<estimator::PyEstimator>()?;
    m.add_class::<result::PySimulationResult>()?;
    m.add_class::<study::PyStudy>()?;
    m.add_class::<study::PyStudyRecord>()?;
    m.add_class::<stochastic::PyKanaiTajimi>()?;

    m.add_function(wrap_pyfunction!(model::chung_tendon_3, m)?)?;
    m.add_function(wrap_pyfunction!(gains::dare, m)?)?;
    m.add_function(wrap_pyfunction!(gains::olc_gain, m)?)?;
    m.add_function(wrap_pyfunction!(gains::molc_gains, m)?)?;
    m.add_function(wrap_pyfunction!(frequency::frequency_response, m)?)?;
    m.add_function(wrap_pyfunction!(frequency::critical_delay, m)?)?;
    m.add_function(wrap_pyfunction!(frequency::delay_margin, m)?)?;
    m.add_function(wrap_pyfunction!(frequency::lag_margin, m)?)?;
    m.add_function(wrap_pyfunction!(sim::read_record, m)?)?;
    m.add_function(wrap_pyfunction!(sim::resample, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(batch::sweep_config, m)?)?;
    m.add_function(wrap_pyfunction!(batch::count_records, m)?)?;
    m.add_function(wrap_pyfunction!(study::load_config, m)?)?;
    m.add_function(wrap_pyfunction!(study::run_config, m)?)?;
    m.add_function(wrap_pyfunction!(stochastic::stationary_rms, m)?)?;
    m.add_function(wrap_pyfunction!(stochastic::kanai_tajimi_record, m)?)?;
    Ok(())
}
