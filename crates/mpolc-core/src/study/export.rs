//! A law written as a self-contained C99 controller with the proof that it is the engine's
//! (issue 28 §1–2), for `mpolc export` and Python's `Controller.export_c`: the step
//! ([`Controller::c_source`], or [`Controller::c_source_estimated`] for a law fed by the
//! Kalman filter of its sensors), the engine's closed loop over one or more records as test
//! vectors, a replay program and a README — the file set of [`FILES`], built by
//! [`export_c`] and written by [`CExport::write_into`] (into a directory the caller made)
//! or [`CExport::write_dir`] (a new directory, through a temporary one renamed into place).
//!
//! The replay (`test_main.c`) checks two things. In double precision, the open loop: what
//! the engine's controller read (the states z_k, or the sensors' y_k with their noise) in,
//! its forces out, equal to ≤ [`DOUBLE_TOLERANCE`] relative (to the bit with
//! `-ffp-contract=off`). In both precisions, the closed loop: the exported step drives the
//! plant over each record — Eq. (5) (Φ, Γ, E in double); with sensors, the loop as built
//! (`mpolc run`'s: the plant with any actuator lag, its sensors read before the actuator
//! update, y = C x + D u_{k−1} + F d + v with the engine's noise v) — and its forces and
//! top-floor displacement stay within [`DOUBLE_TOLERANCE`] or [`SINGLE_PRECISION_BOUND`] of
//! the engine's double run. Open-loop replay in `float` is not a test: the controller's own
//! dynamics amplify rounding without the plant to damp it (MPOLC, ZOH, 35 ms: 2e39).

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::analysis::hardware_run;
use crate::analysis::history::{Outcome, Simulation};
use crate::analysis::metrics::ResponseModel;
use crate::analysis::simulate::{self, RunOptions};
use crate::control::controller::{CSource, Controller, Precision, c_array};
use crate::devices::assembly::{LoopController, TruePlant};
use crate::devices::sensors::{Noise, OutputMatrices};
use crate::structure::discretize::{Discrete, discretize};
use crate::structure::model::Model;
use crate::study::suite::{Design, SuiteError, divergence_bound, loop_radius};

mod text;

/// The closed-loop replay's largest error in single precision, relative to the largest
/// |force| and |top displacement| of the engine's run of each record. Measured, not
/// derived: the largest over the 18 laws of `configs/elcentro.toml` in the core's tests
/// (every law of Table 1 at L = 0, 10, 20, 30 and both predictors) and every bundled
/// record of `data/earthquakes` (37) was 2.3e-5, over 23 laws fed by a Kalman filter
/// (`configs/kobe-sensors.toml` and variants) and the 37 records 1.7e-5
/// (tests/all/export_c.rs); this leaves a margin. It does not hold for an unstable loop
/// that the force limit holds ([`CExport::held_unstable`]: up to 0.29 measured).
pub const SINGLE_PRECISION_BOUND: f64 = 1e-4;

/// The replay's largest relative error in double precision (the forces are equal to the bit
/// with `-ffp-contract=off`; this allows a compiler that contracts a·b + c).
pub const DOUBLE_TOLERANCE: f64 = 1e-12;

/// The files of an export, in the order written.
pub const FILES: [&str; 6] =
    ["mpolc_controller.h", "mpolc_controller.c", "test_vectors.h", "test_vectors.bin", "test_main.c", "README.md"];

/// Attempts at a free temporary directory name, at most.
const MAX_TEMP_NAMES: usize = 1000;

/// Why an export was refused or could not be written.
#[derive(Debug, Error)]
pub enum CExportError {
    /// No record to replay, or an empty one.
    #[error("the test vectors need a record of at least one ground acceleration")]
    NoRecord,
    /// The engine's run of the law failed.
    #[error(transparent)]
    Engine(#[from] SuiteError),
    /// The directory exists and replacing it was not asked for.
    #[error("{}: already exists; pass force to replace it", path.display())]
    Exists {
        /// The directory.
        path: PathBuf,
    },
    /// The path exists and is not an export's directory.
    #[error("{}: is not replaced, even with force: {why}", path.display())]
    NotReplaced {
        /// The path.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// A file system operation failed.
    #[error("{}: cannot {what}: {message}", path.display())]
    Write {
        /// The directory written.
        path: PathBuf,
        /// What failed.
        what: String,
        /// The system's message.
        message: String,
    },
}

/// A ground acceleration record to replay: its name and its samples at the law's dt (m/s²).
#[derive(Debug, Clone, Copy)]
pub struct Replay<'a> {
    /// Shown in the README and the vectors' comment.
    pub name: &'a str,
    /// d_k, one per control step (m/s²).
    pub ground: &'a [f64],
}

/// What to export besides the law.
#[derive(Debug, Clone, Copy)]
pub struct Request<'a> {
    /// The law's name (e.g. `MPOLC (zoh) L=3.5`).
    pub name: &'a str,
    /// Where the design came from (a study file, Python).
    pub origin: &'a str,
    /// The records of the test vectors (one at least).
    pub records: &'a [Replay<'a>],
    /// `mpolc_real`.
    pub precision: Precision,
}

/// The files of an export ([`FILES`], with their text) and what the step costs.
#[derive(Debug, Clone)]
pub struct CExport {
    /// (file name, contents: UTF-8 text but for `test_vectors.bin`), in the order of [`FILES`].
    pub files: Vec<(&'static str, Vec<u8>)>,
    /// Bytes of the state and the constants, FLOPs per step.
    pub code: CSource,
    /// Steps of the test vectors (over all records).
    pub steps: usize,
    /// The closed-loop replay's bound (relative; [`SINGLE_PRECISION_BOUND`] or
    /// [`DOUBLE_TOLERANCE`]).
    pub bound: f64,
    /// In single precision, the spectral radius (≥ 1) of a law's loop that is unstable and
    /// held by the force limit (its engine run of a record does not diverge): a limit cycle,
    /// which amplifies float rounding, so that the bound may not hold (the README says so;
    /// measured up to 0.29 of the largest force in tests/all/export_c.rs).
    pub held_unstable: Option<f64>,
}

/// The export of the law `controller` of `design` (for the structure `model`): the step as
/// C ([`Controller::c_source`]; [`Controller::c_source_estimated`] with the filter of a law
/// fed by sensors), the engine's closed loop over each of the request's records as test
/// vectors — Eq. (5) as [`simulate::run`] runs it for a full-state law, the loop as built
/// ([`hardware_run::run`] on [`TruePlant`]: lags, sensors, noise) for an estimated one —
/// until a diverging law's state passes [`divergence_bound`], as `mpolc run` stops,
/// `test_main.c` and `README.md`.
///
/// # Errors
/// [`CExportError::NoRecord`], or the engine's run's error.
pub fn export_c(
    design: &Design,
    model: &Model,
    controller: &LoopController,
    request: &Request<'_>,
) -> Result<CExport, CExportError> {
    if request.records.is_empty() || request.records.iter().any(|r| r.ground.is_empty()) {
        return Err(CExportError::NoRecord);
    }
    let law = controller.law();
    let dt = design.discrete.dt;
    let sensors = match controller {
        LoopController::FullState(_) => None,
        LoopController::Estimated(e) => {
            Some(e.estimator().outputs.iter().map(|o| format!("{o} ({})", o.unit())).collect::<Vec<_>>())
        }
    };
    let listed = sensors.as_ref().map(|s| format!("\nsensors (y, in this order): {}", s.join(", ")));
    let about = format!(
        "{name}, designed by mpolc {version} from {origin}\n\
         model: {dofs} floors, {actuators} actuator(s); sampling period dt = {dt} s; design delay {delay_s} s ({delay} steps)\n\
         precision: {real} (mpolc_real)\n\
         units: SI (z in m and m/s, ground acceleration in m/s^2, u in the units of the model's B){listed}",
        name = request.name,
        version = env!("CARGO_PKG_VERSION"),
        origin = request.origin,
        dofs = model.dofs(),
        actuators = model.actuators(),
        delay_s = law.delay.seconds(dt),
        delay = law.delay,
        real = request.precision.c_type(),
        listed = listed.unwrap_or_default(),
    );
    let top = model.dofs() - 1;
    let (code, plant, runs, held) = match controller {
        LoopController::FullState(c) => {
            let code = c.c_source(&about, request.precision);
            let plant = design.discrete.for_delay(&design.continuous, law.delay).map_err(SuiteError::from)?;
            let responses = ResponseModel::new(model, &design.continuous);
            let runs = request.records.iter().map(|r| engine_run(&plant, &responses, c, r.ground, top));
            let runs = runs.collect::<Result<Vec<_>, _>>()?;
            let held = held_unstable(controller, &plant, None, request.precision, &runs)?;
            (code, Replayed { plant: plant.into_owned(), sensors: None }, runs, held)
        }
        LoopController::Estimated(e) => {
            let code = e.c_source(&about, request.precision);
            // Simulated with the design delay's fraction of a step, as `mpolc run` runs it.
            let built = TruePlant::new(model, &design.hardware, dt)
                .and_then(|p| p.with_true_delay(law.delay))
                .map_err(SuiteError::from)?;
            let runs = built_runs(design, model, controller, request, top, &built)?;
            let held = held_unstable(controller, &built.discrete, Some(&built), request.precision, &runs)?;
            (code, Replayed { plant: built.simulated().clone(), sensors: built.outputs }, runs, held)
        }
    };
    let bound = match request.precision {
        Precision::Double => DOUBLE_TOLERANCE,
        Precision::Single => SINGLE_PRECISION_BOUND,
    };
    let (vectors, vector_file) = vectors(&plant, top, request, &runs);
    let main = text::replay_main(request.precision, bound);
    let steps = runs.iter().map(|r| r.ground.len()).sum();
    let readme = text::readme(request, &about, &code, &runs, bound, sensors.as_deref(), held);
    let (header, source) = (code.header.clone().into_bytes(), code.source.clone().into_bytes());
    let contents = [header, source, vectors.into_bytes(), vector_file, main.into_bytes(), readme.into_bytes()];
    let files = FILES.into_iter().zip(contents).collect();
    Ok(CExport { files, code, steps, bound, held_unstable: held })
}

/// The plant the replay closes the loop around, and its sensors (`None`: the law reads z).
struct Replayed {
    plant: Discrete,
    sensors: Option<OutputMatrices>,
}

/// The engine's run of one record, as the test vectors hold it.
struct EngineRun {
    /// d_k (m/s²).
    ground: Vec<f64>,
    /// u_k as the controller computed it (steps × n_c).
    u: Vec<f64>,
    /// The top floor's displacement (m).
    top: Vec<f64>,
    /// What the controller read: z_k (steps × states) or y_k (steps × p).
    read: Vec<f64>,
    /// The sensors' noise v_k (steps × p); empty for a full-state law.
    noise: Vec<f64>,
    /// Whether the run stayed within the divergence bound.
    outcome: Outcome,
}

/// The engine's closed loop of `c` on `plant` over `ground`, with its history.
fn engine_run(
    plant: &Discrete,
    responses: &ResponseModel,
    c: &Controller,
    ground: &[f64],
    top: usize,
) -> Result<EngineRun, SuiteError> {
    let free = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
    let peak = simulate::run(plant, responses, ground, None, &free)?.peak_state;
    let options = RunOptions { bound: divergence_bound(peak), actual_delay: None, keep_history: true };
    let run = simulate::run(plant, responses, ground, Some(c), &options)?;
    let h: Simulation = run.history.expect("a history was asked for");
    let top_z = h.z.iter().skip(top).step_by(h.states).copied().collect();
    Ok(EngineRun { top: top_z, read: h.z, u: h.u, ground: h.ground, noise: Vec::new(), outcome: h.outcome })
}

/// In single precision, for a law with a force limit whose engine run of a record did not
/// diverge (`runs`): the spectral radius of its loop (on `plant`, or `built` as built) when
/// it is ≥ 1, an unstable loop the limit holds ([`CExport::held_unstable`]).
///
/// # Errors
/// [`SuiteError`] if the loop cannot be assembled.
fn held_unstable(
    controller: &LoopController,
    plant: &Discrete,
    built: Option<&TruePlant>,
    precision: Precision,
    runs: &[EngineRun],
) -> Result<Option<f64>, SuiteError> {
    let held = runs.iter().any(|r| r.outcome == Outcome::Stable);
    if precision == Precision::Double || controller.controller().input_limits().is_none() || !held {
        return Ok(None);
    }
    let rho = loop_radius(controller, plant, built, controller.law().delay)?;
    Ok((rho >= 1.0).then_some(rho))
}

/// The engine's loop as built (`mpolc run`'s: [`hardware_run::run`] on the study's
/// [`TruePlant`] `plant`) of the estimated `controller` over each record.
fn built_runs(
    design: &Design,
    model: &Model,
    controller: &LoopController,
    request: &Request<'_>,
    top: usize,
    plant: &TruePlant,
) -> Result<Vec<EngineRun>, SuiteError> {
    let hardware = &design.hardware;
    let sensors = hardware.sensors.as_ref().expect("an estimated law has sensors");
    // The uncontrolled structure, whose peak sets the divergence bound (as `mpolc run`'s).
    let ss = model.state_space();
    let structure = discretize(&ss, design.discrete.dt)?;
    let responses = ResponseModel::new(model, &ss);
    let p = sensors.outputs.len();
    let mut runs = Vec::with_capacity(request.records.len());
    for r in request.records {
        let free = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
        let peak = simulate::run(&structure, &responses, r.ground, None, &free)?.peak_state;
        let options = RunOptions { bound: divergence_bound(peak), actual_delay: None, keep_history: true };
        let run = hardware_run::run(plant, hardware, &responses, r.ground, controller, &options);
        let h = run.run.history.expect("a history was asked for");
        let readings = run.readings.expect("readings with the history");
        // The stream the run drew its noise from, again: p values a step.
        let mut noise = vec![0.0; h.ground.len() * p];
        let mut stream = Noise::new(&sensors.noise_rms, sensors.seed);
        for v in noise.chunks_mut(p) {
            stream.sample(v);
        }
        let top_z = h.z.iter().skip(top).step_by(h.states).copied().collect();
        let (read, u, outcome) = (readings.y, readings.commands, h.outcome);
        runs.push(EngineRun { top: top_z, read, u, ground: h.ground, noise, outcome });
    }
    Ok(runs)
}

/// `test_vectors.h` and `test_vectors.bin`. The header: the plant (double) and its sensors,
/// where each record starts, and the arrays of the engine's run that `test_main.c` reads
/// from the binary file — its ground accelerations, forces and top-floor displacements (`top`:
/// its index in the state) of each step, with the sensors' noise, and what the controller
/// read in double precision (the open-loop replay) — with their order and lengths
/// (`TEST_FILE_ARRAYS`, `TEST_FILE_LENGTHS`). The file: those values one after the other,
/// each a double in 8 bytes, least significant first. Binary rather than C constants: the
/// compiler's reading of ~10⁵ constants was most of each replay's build.
fn vectors(replayed: &Replayed, top: usize, request: &Request<'_>, runs: &[EngineRun]) -> (String, Vec<u8>) {
    let plant = &replayed.plant;
    let names: String = request
        .records
        .iter()
        .zip(runs)
        .map(|(r, s)| format!(" *   {} ({} steps)\n", r.name, s.ground.len()))
        .collect();
    let states = plant.a.nrows();
    let mut out = format!(
        "/* test_vectors.h: the engine's closed loop over the records below, for test_main.c.\n{names} \
         * The vectors of every step are in test_vectors.bin, which test_main.c reads into the\n \
         * arrays of TEST_FILE_ARRAYS: their values one after the other, in that order, each an\n \
         * IEEE 754 double in 8 bytes, least significant byte first.\n */\n\
         #define TEST_RECORDS {records}\n#define TEST_TOP {top}\n#define TEST_STATES {states}\n",
        records = runs.len()
    );
    match &replayed.sensors {
        Some(o) => out.push_str(&format!("#define TEST_SENSORS {p}\n#define TEST_MEASURED {p}\n", p = o.c.nrows())),
        None => out.push_str("#define TEST_MEASURED MPOLC_STATES\n"),
    }
    let mut starts = vec![0.0];
    for r in runs {
        starts.push(starts[starts.len() - 1] + r.ground.len() as f64);
    }
    if plant.b_previous.is_some() {
        out.push_str("#define TEST_B_PREVIOUS 1\n");
    }
    if request.precision == Precision::Double {
        out.push_str("#define TEST_OPEN_LOOP 1\n");
    }
    out.push('\n');
    // Step counts as doubles: exact below 2⁵³.
    c_array(&mut out, "double", "TEST_STARTS", &starts);
    c_array(&mut out, "double", "PLANT_A", plant.a.as_slice());
    c_array(&mut out, "double", "PLANT_B", plant.b.as_slice());
    if let Some(b) = &plant.b_previous {
        c_array(&mut out, "double", "PLANT_B_PREVIOUS", b.as_slice());
    }
    c_array(&mut out, "double", "PLANT_E", plant.e.as_slice());
    let all = |f: &dyn Fn(&EngineRun) -> &[f64]| runs.iter().flat_map(|r| f(r).iter().copied()).collect::<Vec<f64>>();
    let mut stored: Vec<(&str, Vec<f64>)> = Vec::new();
    if let Some(o) = &replayed.sensors {
        c_array(&mut out, "double", "PLANT_C", o.c.as_slice());
        c_array(&mut out, "double", "PLANT_D", o.d.as_slice());
        c_array(&mut out, "double", "PLANT_F", o.f.as_slice());
        stored.push(("TEST_V", all(&|r| &r.noise)));
    }
    stored.push(("TEST_D", all(&|r| &r.ground)));
    stored.push(("TEST_U", all(&|r| &r.u)));
    stored.push(("TEST_TOP_Z", all(&|r| &r.top)));
    if request.precision == Precision::Double {
        stored.push(("TEST_IN", all(&|r| &r.read)));
    }
    let mut file = Vec::with_capacity(8 * stored.iter().map(|(_, v)| v.len()).sum::<usize>());
    for (name, values) in &stored {
        out.push_str(&format!("static double {name}[{}];\n", values.len()));
        file.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    }
    let names: Vec<&str> = stored.iter().map(|(name, _)| *name).collect();
    let lengths: Vec<String> = stored.iter().map(|(_, values)| values.len().to_string()).collect();
    out.push_str(&format!(
        "\n/* test_vectors.bin: these arrays, in this order; TEST_FILE_VALUES doubles in all. */\n\
         #define TEST_FILE_ARRAY_COUNT {count}\n#define TEST_FILE_VALUES {values}L\n\
         static double *const TEST_FILE_ARRAYS[TEST_FILE_ARRAY_COUNT] = {{{names}}};\n\
         static const long TEST_FILE_LENGTHS[TEST_FILE_ARRAY_COUNT] = {{{lengths}}};\n",
        count = stored.len(),
        values = file.len() / 8,
        names = names.join(", "),
        lengths = lengths.join(", "),
    ));
    (out, file)
}

impl CExport {
    /// Writes the files into `dir`, an existing directory.
    ///
    /// # Errors
    /// [`CExportError::Write`] naming the file.
    pub fn write_into(&self, dir: &Path) -> Result<(), CExportError> {
        for (file, contents) in &self.files {
            std::fs::write(dir.join(file), contents).map_err(|e| write_error(dir, &format!("write {file}"), &e))?;
        }
        Ok(())
    }

    /// Writes the files into a new directory `path`: into a temporary directory beside it,
    /// renamed to `path` when complete, so that `path` holds the whole export or what it
    /// held before. An existing `path` is replaced only with `force`, and only if it is a
    /// directory that holds nothing but the files of an export ([`FILES`]).
    ///
    /// # Errors
    /// [`CExportError::Exists`], [`CExportError::NotReplaced`] or [`CExportError::Write`].
    pub fn write_dir(&self, path: &Path, force: bool) -> Result<(), CExportError> {
        let refuse = |why: &str| CExportError::NotReplaced { path: path.to_owned(), why: why.into() };
        let Some(name) = path.file_name() else { return Err(refuse("it does not end in a directory name")) };
        let replacing = match std::fs::symlink_metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
            Err(e) => return Err(write_error(path, "look at it", &e)),
            Ok(_) if !force => return Err(CExportError::Exists { path: path.to_owned() }),
            Ok(meta) if meta.file_type().is_symlink() => return Err(refuse("it is a symbolic link")),
            Ok(meta) if !meta.is_dir() => return Err(refuse("it is not a directory")),
            Ok(_) => {
                let entries = std::fs::read_dir(path).map_err(|e| write_error(path, "list it", &e))?;
                for entry in entries {
                    let entry = entry.map_err(|e| write_error(path, "list it", &e))?;
                    let file = entry.file_name();
                    if !FILES.iter().any(|f| file == *f) {
                        return Err(refuse(&format!("it holds {}, not a file of an export", file.to_string_lossy())));
                    }
                }
                true
            }
        };
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let temp = temp_dir(&folder, &name.to_string_lossy())
            .map_err(|e| write_error(&folder, "make a temporary directory", &e))?;
        let result = self.place(path, &temp, replacing);
        // The temporary directory holds nothing the caller needs any more (or the old export).
        let _ = std::fs::remove_dir_all(&temp);
        result
    }

    /// [`CExport::write_dir`]'s writing and renaming, in the temporary directory `temp`.
    fn place(&self, path: &Path, temp: &Path, replacing: bool) -> Result<(), CExportError> {
        let content = temp.join("export");
        std::fs::create_dir(&content).map_err(|e| write_error(temp, "make a directory", &e))?;
        self.write_into(&content)?;
        let aside = temp.join("replaced");
        if replacing {
            std::fs::rename(path, &aside).map_err(|e| write_error(path, "move the export it replaces aside", &e))?;
        }
        if let Err(e) = std::fs::rename(&content, path) {
            if replacing {
                let _ = std::fs::rename(&aside, path);
            }
            return Err(write_error(path, "move the export into place", &e));
        }
        Ok(())
    }
}

/// A new directory in `folder`, `.NAME.mpolc-export-PID-N` for the first free N.
fn temp_dir(folder: &Path, name: &str) -> std::io::Result<PathBuf> {
    let mut last = std::io::Error::other("no name tried");
    for n in 0..MAX_TEMP_NAMES {
        let temp = folder.join(format!(".{name}.mpolc-export-{}-{n}", std::process::id()));
        match std::fs::create_dir(&temp) {
            Ok(()) => return Ok(temp),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = e,
            Err(e) => return Err(e),
        }
    }
    Err(last)
}

fn write_error(path: &Path, what: &str, e: &std::io::Error) -> CExportError {
    CExportError::Write { path: path.to_owned(), what: what.into(), message: e.to_string() }
}
