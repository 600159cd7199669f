//! Parameter sweeps: records × algorithms × delays × compensations × control-weight factors
//! × the device axes of the loop as built (sensor noise, force limits, lag times), run in
//! parallel (rayon). Each control weight R is multiplied by the factor and the gains
//! are recomputed; the uncontrolled run of each record is shared. [`run_grid`] runs such a
//! grid without a study file and [`run_controllers`] a list of ready controllers (Python's
//! `simulate_many`); `mpolc sweep` is [`run_sweep`].

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use thiserror::Error;

use crate::analysis::criteria::{Reference, RunCriteria};
use crate::analysis::hardware_run;
use crate::analysis::history::Outcome;
use crate::analysis::metrics::{Metrics, ResponseModel, kd_percent};
use crate::analysis::simulate::{self, Run, RunOptions};
use crate::control::controller::{Algorithm, Delay, Law};
use crate::control::predictor::Predictor;
use crate::devices::assembly::flight;
use crate::devices::assembly::{Hardware, LoopController, TruePlant as HardwarePlant};
use crate::ground::record::resample;
use crate::limits::{InputError, sweep_runs};
use crate::structure::discretize::{Discrete, discretize};
use crate::structure::model::{Model, StateSpace};
use crate::study::config::{PlantVariant, SkippedRecord, Study, Sweep, SweepDevices, Weights};
use crate::study::suite::{Design, SuiteError, built_plant, divergence_bound, laws_with_delays, loop_radius};

/// Why a sweep stopped.
#[derive(Debug, Error)]
pub enum SweepError {
    /// The study has no `[sweep]` table.
    #[error("sweep: the study has no [sweep] table (control-weight-factor and optionally delays)")]
    NoSweep,
    /// A design or controller failed.
    #[error(transparent)]
    Suite(#[from] SuiteError),
    /// More runs than the cap in force ([`crate::limits::runs_cap`]); nothing was started.
    /// The front end names its flag or argument in front ([`InputError::at`]).
    #[error(transparent)]
    TooManyRuns(InputError),
    /// The caller asked to stop.
    #[error("sweep interrupted after {done} of {total} runs; nothing was written")]
    Interrupted {
        /// Runs finished.
        done: u64,
        /// Runs planned.
        total: u64,
    },
}

/// One run of a sweep.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepRow {
    /// Record name.
    pub record: String,
    /// `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// The design delay: `delay_steps` in outputs (L, null when fractional) beside `delay_s`.
    #[serde(rename = "delay_steps", serialize_with = "crate::structure::delay::whole_or_null")]
    pub delay: Delay,
    /// The design delay τ (s).
    pub delay_s: f64,
    /// The delay of the true loop (`actual_delay_steps` in outputs, L or null when
    /// fractional): the design delay, or as the study's `[plant]` makes it.
    #[serde(rename = "actual_delay_steps", serialize_with = "crate::structure::delay::whole_or_null")]
    pub actual_delay: Delay,
    /// The true delay (s).
    pub actual_delay_s: f64,
    /// True K / design K (`[plant] stiffness-scale`); NaN for a run of a given controller
    /// ([`run_controllers`], whose design model is not known here).
    pub stiffness_scale: f64,
    /// True C / design C (`[plant] damping-scale`); NaN as `stiffness_scale`.
    pub damping_scale: f64,
    /// `"none"` or `"predictive"`.
    pub compensation: &'static str,
    /// Predictor, if any.
    pub predictor: Option<&'static str>,
    /// R = factor × the configured control weight; NaN for a run of a given controller
    /// ([`run_controllers`]).
    pub control_weight_factor: f64,
    /// The point of the device axes (`None`s: the study's own devices).
    #[serde(flatten)]
    pub devices: SweepDevices,
    /// Closed-loop spectral radius.
    pub spectral_radius: f64,
    /// ρ < 1 and the run stayed bounded.
    pub stable: bool,
    /// K_d (%), absent when unstable.
    pub kd_percent: Option<f64>,
    /// K_u (%) per actuator, absent when unstable.
    pub ku_percent: Option<Vec<f64>>,
    /// The evaluation criteria against the record's uncontrolled run (as
    /// [`crate::study::suite::RunResult::criteria`]), absent when unstable.
    pub criteria: Option<RunCriteria>,
    /// Peak |top-floor displacement| (m), absent when unstable.
    pub peak_top_displacement_m: Option<f64>,
}

/// A sweep's rows and its speed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepReport {
    /// One row per run, in a fixed order (record, true plant, device point, factor, law).
    pub rows: Vec<SweepRow>,
    /// Plant steps simulated, uncontrolled runs included.
    pub simulated_steps: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Worker threads used.
    pub threads: usize,
    /// Record files skipped as unreadable (`--keep-going`); absent from JSON when none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped_records: Vec<SkippedRecord>,
}

impl SweepReport {
    /// The report of `rows` after `simulated_steps` plant steps, timed from `start`.
    fn finished(rows: Vec<SweepRow>, simulated_steps: u64, start: Instant) -> Self {
        Self {
            rows,
            simulated_steps,
            seconds: start.elapsed().as_secs_f64(),
            threads: rayon::current_num_threads(),
            skipped_records: Vec::new(),
        }
    }
}

/// Number of controlled runs `run_sweep` will make.
pub fn planned_runs(study: &Study, sweep: &Sweep) -> u64 {
    runs_of(study.records.len(), Grid::of_study(study, sweep).configurations())
}

/// records × configurations, saturating (a count above any cap is refused all the same).
fn runs_of(records: usize, configurations: usize) -> u64 {
    (records as u64).saturating_mul(configurations as u64)
}

/// `runs` planned runs against the cap `max_runs` ([`crate::limits::runs_cap`]).
fn check_runs(runs: u64, max_runs: u64) -> Result<(), SweepError> {
    sweep_runs(runs, max_runs).map(drop).map_err(SweepError::TooManyRuns)
}

/// A grid of laws on one structure: every law × every factor on the control weights, each
/// on every true plant.
#[derive(Debug, Clone)]
pub struct Grid<'a> {
    /// The design model.
    pub model: &'a Model,
    /// The true plants the laws run on, each with its model (the study's `[plant]`;
    /// [`Grid::nominal`] for the design model itself).
    pub plants: &'a [(PlantVariant, Model)],
    /// Δt (s).
    pub dt: f64,
    /// The algorithms with their weights (R before the factor).
    pub algorithms: &'a [(Algorithm, Weights)],
    /// The laws, in output order ([`crate::study::suite::law_grid`]).
    pub laws: Vec<Law>,
    /// Factors multiplying each algorithm's R.
    pub control_weight_factors: &'a [f64],
    /// The loop's devices, each point of the device axes with the hardware it gives
    /// ([`SweepDevices::apply`]); one point for the study's own loop.
    pub devices: Vec<(SweepDevices, Hardware)>,
    /// Order of the Padé approximation of `pade`.
    pub pade_order: usize,
}

impl<'a> Grid<'a> {
    /// The `[sweep]` grid of `study`, on the study's loop as built.
    pub fn of_study(study: &'a Study, sweep: &'a Sweep) -> Self {
        Self {
            model: &study.model,
            plants: &study.plants,
            dt: study.dt,
            algorithms: &study.algorithms,
            laws: laws_with_delays(study, &sweep.delays),
            control_weight_factors: &sweep.control_weight_factors,
            devices: sweep.devices.iter().map(|d| (*d, d.apply(&study.hardware))).collect(),
            pade_order: study.pade_order,
        }
    }

    /// The design model as the only true plant, for [`Grid::plants`].
    pub fn nominal(model: &Model) -> [(PlantVariant, Model); 1] {
        [(PlantVariant::NOMINAL, model.clone())]
    }

    /// Number of configurations: true plants × device points × factors × laws (those whose
    /// true delay would be negative included).
    fn configurations(&self) -> usize {
        self.plants.len() * self.devices.len() * self.control_weight_factors.len() * self.laws.len()
    }
}

/// A ground motion at the control step (m/s² per step), with its name in the rows.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundMotion {
    /// Record name.
    pub name: String,
    /// d_k (m/s²).
    pub acceleration: Vec<f64>,
}

/// The records of `study` resampled to its Δt, in parallel.
///
/// # Errors
/// [`SuiteError::Input`] if a record would have too many steps.
pub fn ground_motions(study: &Study) -> Result<Vec<GroundMotion>, SuiteError> {
    study
        .records
        .par_iter()
        .map(|r| {
            let acceleration =
                resample(&r.record.acceleration, r.record.dt, study.dt, r.scale).map_err(|e| e.at("control.dt"))?;
            Ok(GroundMotion { name: r.name.clone(), acceleration })
        })
        .collect()
}

/// Runs the sweep of `study`, if its [`planned_runs`] are at most `max_runs` (the cap of
/// [`crate::limits::runs_cap`]). `progress` is called with the number of runs finished so
/// far; `cancel` is polled between runs.
///
/// # Errors
/// [`SweepError`] if the study has no sweep, it has more runs than `max_runs` (before any
/// work), a design fails, or `cancel` was set.
pub fn run_sweep(
    study: &Study,
    max_runs: u64,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    let sweep = study.sweep.as_ref().ok_or(SweepError::NoSweep)?;
    check_runs(planned_runs(study, sweep), max_runs)?;
    let grounds = ground_motions(study)?;
    let mut report = run_grid(&Grid::of_study(study, sweep), &grounds, max_runs, progress, cancel)?;
    report.seconds = start.elapsed().as_secs_f64();
    report.skipped_records = study.skipped_records.clone();
    Ok(report)
}

/// What the controlled runs of one record are measured against: its uncontrolled run.
struct Free {
    /// RMS top-floor displacement (m), for K_d.
    rms: f64,
    /// The divergence bound of the controlled runs (m or m/s).
    bound: f64,
    /// Its levels, for the criteria.
    reference: Option<Reference>,
}

/// The uncontrolled run of every record on `plant`, and the steps it took.
fn baselines(
    plant: &Discrete,
    responses: &ResponseModel,
    records: &[GroundMotion],
) -> Result<(Vec<Free>, u64), SuiteError> {
    let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history: false };
    let free: Vec<Free> = records
        .par_iter()
        .map(|g| {
            let run = simulate::run(plant, responses, &g.acceleration, None, &options)?;
            Ok(Free {
                rms: run.metrics.as_ref().map_or(f64::NAN, Metrics::rms_top_displacement_m),
                bound: divergence_bound(run.peak_state),
                reference: run.metrics.as_ref().map(|m| Reference::new(m, responses.weight())),
            })
        })
        .collect::<Result<_, SuiteError>>()?;
    Ok((free, records.iter().map(|g| g.acceleration.len() as u64).sum()))
}

/// Where a run of a sweep stands: its device point and factor on R, and its true plant with
/// the true delay.
struct Point {
    devices: SweepDevices,
    control_weight_factor: f64,
    plant: PlantVariant,
    actual: Delay,
}

/// The row of a finished run: stable means bounded and ρ < 1; only a stable run has numbers.
fn row(record: &str, law: Law, dt: f64, point: Point, rho: f64, run: Run, free: &Free) -> SweepRow {
    let Point { devices, control_weight_factor, plant, actual } = point;
    let stable = run.outcome == Outcome::Stable && rho < 1.0;
    let m: Option<Metrics> = run.metrics.filter(|_| stable);
    let rms_free = free.rms;
    SweepRow {
        record: record.to_owned(),
        algorithm: law.algorithm.as_str(),
        delay: law.delay,
        delay_s: law.delay.seconds(dt),
        actual_delay: actual,
        actual_delay_s: actual.seconds(dt),
        stiffness_scale: plant.stiffness_scale,
        damping_scale: plant.damping_scale,
        compensation: law.compensation.as_str(),
        predictor: law.effective_predictor().map(Predictor::as_str),
        control_weight_factor,
        devices,
        spectral_radius: rho,
        stable,
        kd_percent: m.as_ref().filter(|_| rms_free > 0.0).map(|m| kd_percent(rms_free, m.rms_top_displacement_m())),
        ku_percent: m.as_ref().map(|m| m.ku_percent.clone()),
        criteria: free.reference.as_ref().zip(m.as_ref()).map(|(f, m)| f.criteria(m)),
        peak_top_displacement_m: m.as_ref().map(Metrics::peak_top_displacement_m),
    }
}

/// Runs `job(0..count)` in parallel, each returning its rows (one planned run each, a row
/// or its absence) and the steps it simulated, polling `cancel` between jobs and reporting
/// progress in runs; the rows of each job, in job order.
fn parallel_rows<T: Send>(
    count: usize,
    runs: u64,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
    job: impl Fn(usize) -> Result<(Vec<T>, usize), SweepError> + Sync,
) -> Result<(Vec<Vec<T>>, u64), SweepError> {
    let done = AtomicU64::new(0);
    let steps = AtomicU64::new(0);
    let rows = (0..count)
        .into_par_iter()
        .map(|i| {
            if cancel.load(Ordering::Relaxed) {
                return Err(SweepError::Interrupted { done: done.load(Ordering::Relaxed), total: runs });
            }
            let (rows, simulated) = job(i)?;
            steps.fetch_add(simulated as u64, Ordering::Relaxed);
            let finished = rows.len() as u64;
            progress(done.fetch_add(finished, Ordering::Relaxed) + finished);
            Ok(rows)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((rows, steps.into_inner()))
}

/// A true plant of a grid: its variant, sampled, its responses and uncontrolled runs.
struct GridPlant {
    variant: PlantVariant,
    structure: StateSpace,
    discrete: Discrete,
    responses: ResponseModel,
    free: Vec<Free>,
    /// As built with each device point's hardware (`None` for the paper's loop), with the
    /// fraction of a step of the variant's true delay ([`built_plant`]).
    built: Vec<Option<HardwarePlant>>,
}

impl GridPlant {
    /// The true plant `model` of `variant` at `grid`'s step, its uncontrolled runs of
    /// `records` and the steps they took.
    fn new(
        grid: &Grid<'_>,
        (variant, model): &(PlantVariant, Model),
        records: &[GroundMotion],
    ) -> Result<(Self, u64), SuiteError> {
        let structure = model.state_space();
        let discrete = discretize(&structure, grid.dt)?;
        let responses = ResponseModel::new(model, &structure);
        let (free, steps) = baselines(&discrete, &responses, records)?;
        let built = grid
            .devices
            .iter()
            .map(|(_, h)| (!h.is_ideal()).then(|| built_plant(model, h, grid.dt, variant)).transpose())
            .collect::<Result<_, _>>()?;
        Ok((Self { variant: *variant, structure, discrete, responses, free, built }, steps))
    }
}

/// Runs every law, factor and device point of `grid` on every true plant and record, in
/// parallel, if that is at most `max_runs` runs ([`crate::limits::runs_cap`]); rows in the
/// order record, true plant, device point, factor, law, each as [`crate::study::suite::run`]
/// runs it (its true delay, on the plant as built when the loop is not the paper's:
/// sensors, filter, limits, lags, [`hardware_run::run`]). Laws whose true delay would be
/// negative are left out.
///
/// # Errors
/// [`SweepError`] if there are more runs than `max_runs` (before any work), a design fails
/// or `cancel` was set.
pub fn run_grid(
    grid: &Grid<'_>,
    records: &[GroundMotion],
    max_runs: u64,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<SweepReport, SweepError> {
    check_runs(runs_of(records.len(), grid.configurations()), max_runs)?;
    let start = Instant::now();
    let laws = &grid.laws;
    // Gains per (device point, factor) (each a DARE per algorithm), in parallel.
    let points: Vec<(usize, f64)> =
        (0..grid.devices.len()).flat_map(|p| grid.control_weight_factors.iter().map(move |&f| (p, f))).collect();
    let designs: Vec<Design> = points
        .par_iter()
        .map(|&(p, factor)| {
            let weights: Vec<_> =
                grid.algorithms.iter().map(|(a, w)| (*a, Weights { q: w.q.clone(), r: &w.r * factor })).collect();
            Design::built(grid.model, grid.dt, &weights, &grid.devices[p].1, grid.pade_order)
        })
        .collect::<Result<_, _>>()?;
    let mut plants = Vec::with_capacity(grid.plants.len());
    let mut free_steps = 0;
    for plant in grid.plants {
        let (p, steps) = GridPlant::new(grid, plant, records)?;
        plants.push(p);
        free_steps += steps;
    }
    let (n_designs, n_laws) = (designs.len(), laws.len());
    // One job per (device point, factor, law): its controller, built once, gives ρ on each
    // true plant (the closed loop does not depend on the record) and runs every record there.
    let (jobs, steps) =
        parallel_rows(n_designs * n_laws, runs_of(records.len(), grid.configurations()), progress, cancel, |i| {
            let (d, law) = (i / n_laws, laws[i % n_laws]);
            let (design, (p, factor)) = (&designs[d], points[d]);
            let controller = design.loop_controller(law)?;
            let mut simulated = 0;
            // Per true plant, its rows of every record (`None` where the true delay is negative).
            let mut rows = Vec::with_capacity(plants.len() * records.len());
            for plant in &plants {
                let Some(actual) = plant.variant.true_delay().of(law.delay) else {
                    rows.extend(records.iter().map(|_| None));
                    continue;
                };
                let own = plant.discrete.for_delay(&plant.structure, actual).map_err(SuiteError::from)?;
                // The plant as built with the fraction of this law's true delay.
                let built = plant.built[p]
                    .as_ref()
                    .map(|hp| hp.for_true_delay(actual))
                    .transpose()
                    .map_err(SuiteError::from)?;
                let built = built.as_deref();
                let rho = loop_radius(&controller, &own, built, actual)?;
                for (record, free) in records.iter().zip(&plant.free) {
                    let options =
                        RunOptions { bound: free.bound, actual_delay: flight(law, actual), keep_history: false };
                    let ground = &record.acceleration;
                    let run = match built {
                        Some(hp) => {
                            hardware_run::run(hp, &grid.devices[p].1, &plant.responses, ground, &controller, &options)
                                .run
                        }
                        None => simulate::run(&own, &plant.responses, ground, Some(controller.controller()), &options)
                            .map_err(SuiteError::from)?,
                    };
                    simulated += run.steps;
                    let point = Point {
                        devices: grid.devices[p].0,
                        control_weight_factor: factor,
                        plant: plant.variant,
                        actual,
                    };
                    rows.push(Some(row(&record.name, law, grid.dt, point, rho, run, free)));
                }
            }
            Ok((rows, simulated))
        })?;
    // The rows in the order record, plant, point, factor, law: for each record and plant,
    // every job's row of it.
    let mut jobs = jobs;
    let mut rows = Vec::with_capacity(records.len() * plants.len() * jobs.len());
    for r in 0..records.len() {
        for p in 0..plants.len() {
            rows.extend(jobs.iter_mut().filter_map(|job| job[p * records.len() + r].take()));
        }
    }
    Ok(SweepReport::finished(rows, free_steps + steps, start))
}

/// Runs each of `controllers` on `model` (the plant, discretised with `dt`, s; a controller
/// may have been designed for another model of the same size) under every record, in
/// parallel, after the shared uncontrolled run, if that is at most `max_runs` runs
/// ([`crate::limits::runs_cap`]): each controller with its `hardware` (the loop as built,
/// [`hardware_run::run`], when it is not the paper's; else [`simulate::run`]), as Python's
/// `simulate` runs it; rows in the order record, controller, with `control_weight_factor`,
/// `stiffness_scale` and `damping_scale` NaN, the true delay the design delay.
///
/// # Errors
/// [`SweepError`] if there are more runs than `max_runs` (before any work), the plant
/// cannot be discretised, a controller does not fit it, or `cancel` was set.
pub fn run_controllers(
    model: &Model,
    dt: f64,
    controllers: &[(&LoopController, &Hardware)],
    records: &[GroundMotion],
    max_runs: u64,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<SweepReport, SweepError> {
    check_runs(runs_of(records.len(), controllers.len()), max_runs)?;
    let start = Instant::now();
    let continuous = model.state_space();
    let discrete = discretize(&continuous, dt).map_err(SuiteError::from)?;
    for (c, _) in controllers {
        simulate::check_fits(&discrete, c.controller()).map_err(SuiteError::from)?;
    }
    type Loop<'a> = (std::borrow::Cow<'a, Discrete>, Option<HardwarePlant>, f64);
    let loops: Vec<Loop<'_>> = controllers
        .par_iter()
        .map(|(c, hardware)| {
            let delay = c.law().delay;
            let own = discrete.for_delay(&continuous, delay)?;
            let built = (!hardware.is_ideal())
                .then(|| HardwarePlant::new(model, hardware, dt).and_then(|p| p.with_true_delay(delay)))
                .transpose()?;
            let rho = loop_radius(c, &own, built.as_ref(), delay)?;
            Ok((own, built, rho))
        })
        .collect::<Result<_, SuiteError>>()?;
    let responses = ResponseModel::new(model, &continuous);
    let (free, free_steps) = baselines(&discrete, &responses, records)?;
    let n = controllers.len();
    let runs = records.len() * n;
    let (rows, steps) = parallel_rows(runs, runs as u64, progress, cancel, |i| {
        let (r, c) = (i / n, i % n);
        let ((controller, hardware), (own, built, rho)) = (controllers[c], &loops[c]);
        let options = RunOptions { bound: free[r].bound, actual_delay: None, keep_history: false };
        let ground = &records[r].acceleration;
        let run = match built {
            Some(hp) => hardware_run::run(hp, hardware, &responses, ground, controller, &options).run,
            None => simulate::run(own, &responses, ground, Some(controller.controller()), &options)
                .map_err(SuiteError::from)?,
        };
        let simulated = run.steps;
        let law = controller.law();
        let plant = PlantVariant { stiffness_scale: f64::NAN, damping_scale: f64::NAN, ..PlantVariant::NOMINAL };
        let point =
            Point { devices: SweepDevices::default(), control_weight_factor: f64::NAN, plant, actual: law.delay };
        Ok((vec![row(&records[r].name, law, dt, point, *rho, run, &free[r])], simulated))
    })?;
    Ok(SweepReport::finished(rows.into_iter().flatten().collect(), free_steps + steps, start))
}
