//! `Controller.export_c`: the law as a C99 controller with its test vectors
//! (`mpolc_core::study::export`, the files `mpolc export` writes).

use std::path::PathBuf;

use mpolc_core::control::controller::Precision;
use mpolc_core::control::law::by_name;
use mpolc_core::limits;
use mpolc_core::study::export::{Replay, Request, export_c as core_export_c};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::control::PyController;
use crate::convert::vector;
use crate::errors::{Error, Result};

/// [`PyController`]'s `export_c` (its docstring is there): the export of `c` over
/// `ground_acc` (m/s² at the controller's dt) written to the new directory `dir`.
pub(crate) fn export_c<'py>(
    py: Python<'py>,
    c: &PyController,
    dir: PathBuf,
    ground_acc: &Bound<'py, PyAny>,
    precision: &str,
    force: bool,
) -> Result<Bound<'py, PyDict>> {
    let precision: Precision = by_name(precision).map_err(|e| Error::value(format!("precision: {e}")))?;
    let ground = vector(ground_acc, "ground_acc")?;
    limits::samples(&ground).map_err(|e| e.at("ground_acc"))?;
    let name = c.describe();
    let records = [Replay { name: "ground_acc", ground: &ground }];
    let request = Request { name: &name, origin: "Python (mpolc.Controller.export_c)", records: &records, precision };
    let export = py.detach(|| {
        let export = core_export_c(&c.design, &c.model, &c.running, &request)?;
        export.write_dir(&dir, force)?;
        Ok::<_, Error>(export)
    })?;
    let d = PyDict::new(py);
    d.set_item("files", export.files.iter().map(|(f, _)| *f).collect::<Vec<_>>())?;
    d.set_item("state_bytes", export.code.state_bytes)?;
    d.set_item("constant_bytes", export.code.constant_bytes)?;
    d.set_item("flops_per_step", export.code.flops_per_step)?;
    d.set_item("steps", export.steps)?;
    d.set_item("bound", export.bound)?;
    d.set_item("held_unstable", export.held_unstable)?;
    Ok(d)
}
