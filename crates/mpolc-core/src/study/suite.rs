//! Runs a [`Study`]: every record × algorithm × delay × compensation × predictor, plus the
//! uncontrolled run of each record, and reports the metrics of Eq. (46)–(47).

use rayon::prelude::*;

use crate::analysis::criteria::{Reference, RunCriteria};
use crate::analysis::hardware_run;
use crate::analysis::history::{Outcome, Simulation};
use crate::analysis::metrics::{Metrics, ResponseModel, kd_percent};
use crate::analysis::simulate::{self, Run, RunOptions, SimulateError};
use crate::control::controller::{Algorithm, Compensation, Delay, Law};
use crate::control::predictor::Predictor;
pub use crate::devices::assembly::flight;
use crate::devices::assembly::{Hardware, LoopController, TruePlant as HardwarePlant};
use crate::ground::record::resample;
use crate::numerics::eigen::spectral_radius;
use crate::numerics::expm::DiscretizeError;
use crate::structure::discretize::{Discrete, discretize};
use crate::structure::model::Model;
use crate::study::config::{PlantVariant, SkippedRecord, Study};
pub use crate::study::design::{Design, SuiteError};

/// A controlled run counts as diverged once a state exceeds this multiple of the largest
/// |state| of the uncontrolled run of the same record.
pub const DIVERGENCE_FACTOR: f64 = 1e6;

/// The bound of a controlled run (m or m/s, [`RunOptions::bound`]): [`DIVERGENCE_FACTOR`] ×
/// `free_peak`, the largest |state| of the uncontrolled run. An uncontrolled run that never
/// moved (a record of zeros) gives no scale to diverge from — 10⁶ × 0 would call any motion
/// of the controlled run, sensor noise say, a divergence at step 1 — so there is no bound
/// then and stability is the spectral radius's alone.
pub fn divergence_bound(free_peak: f64) -> f64 {
    if free_peak > 0.0 { DIVERGENCE_FACTOR * free_peak } else { f64::INFINITY }
}

/// Natural frequencies and damping of the structure.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModelSummary {
    /// Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Damping ratios (fraction, not percent).
    pub damping_ratios: Vec<f64>,
}

/// One run of one record. Metric fields are `None` when the run diverged.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunResult {
    /// Record name.
    pub record: String,
    /// `"none"` (uncontrolled), `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// The delay the controller is designed for: `delay_steps` in outputs (L, null when
    /// fractional) beside `delay_s`.
    #[serde(rename = "delay_steps", serialize_with = "crate::structure::delay::whole_or_null")]
    pub delay: Delay,
    /// The design delay τ (s).
    pub delay_s: f64,
    /// The delay of the true loop (`actual_delay_steps` in outputs); differs from the design
    /// delay only with `[plant] delay-offset`.
    #[serde(rename = "actual_delay_steps", serialize_with = "crate::structure::delay::whole_or_null")]
    pub actual_delay: Delay,
    /// The true delay (s).
    pub actual_delay_s: f64,
    /// True K / design K.
    pub stiffness_scale: f64,
    /// True C / design C.
    pub damping_scale: f64,
    /// `"none"`, `"predictive"` or a compensation of `docs/compensation.md`.
    pub compensation: &'static str,
    /// Predictor used, if any.
    pub predictor: Option<&'static str>,
    /// Whether the loop is stable: spectral radius below 1 and the run stayed bounded.
    pub stable: bool,
    /// First step whose state left the bound ([`DIVERGENCE_FACTOR`] × the uncontrolled
    /// peak); `None` if the run stayed within it (an unstable loop can grow slowly).
    pub unstable_step: Option<usize>,
    /// Spectral radius of the closed loop (plant, delay line and predictor as one LTI
    /// system; the plant's A for the uncontrolled run).
    pub spectral_radius: f64,
    /// K_d of Eq. (46) against the uncontrolled run (%); `None` also when the uncontrolled
    /// top floor does not move.
    pub kd_percent: Option<f64>,
    /// K_u of Eq. (47) per actuator (%).
    pub ku_percent: Option<Vec<f64>>,
    /// The benchmark evaluation criteria ([`crate::analysis::criteria`]): peak and RMS
    /// responses against the uncontrolled run of the same record and true plant (ratios of 1
    /// for that run itself); `None` when unstable or the uncontrolled run has no metrics.
    pub criteria: Option<RunCriteria>,
    /// RMS top-floor displacement (m).
    pub rms_top_displacement_m: Option<f64>,
    /// Peak |top-floor displacement| (m).
    pub peak_top_displacement_m: Option<f64>,
    /// RMS actuator force (N).
    pub rms_control_force_n: Option<Vec<f64>>,
    /// Every floor's peaks and RMS.
    pub metrics: Option<Metrics>,
    /// Per actuator, % of the steps spent at its force limit (runs with a force limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation_percent: Option<Vec<f64>>,
    /// Steps simulated (all of the record when stable).
    #[serde(skip)]
    pub steps: usize,
    /// Time histories, kept on request.
    #[serde(skip)]
    pub simulation: Option<Simulation>,
}

/// Everything a study produced.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// The structure.
    pub model: ModelSummary,
    /// Runs: per record the uncontrolled run first, then the laws in config order.
    pub results: Vec<RunResult>,
    /// Record files skipped as unreadable (`--keep-going`); absent from JSON when none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped_records: Vec<SkippedRecord>,
}

/// The laws a study asks for, in output order: per algorithm and delay, the ideal law for
/// L = 0, else each compensation (and each predictor for predictive compensation).
pub fn laws(study: &Study) -> Vec<Law> {
    laws_with_delays(study, &study.delays)
}

/// [`laws`] for other delays than the study's.
pub fn laws_with_delays(study: &Study, delays: &[Delay]) -> Vec<Law> {
    let algorithms: Vec<Algorithm> = study.algorithms.iter().map(|(a, _)| *a).collect();
    law_grid(&algorithms, delays, &study.compensation, &study.predictors)
}

/// Every law of algorithms × delays × compensations (× predictors for predictive
/// compensation), in that order; L = 0 gives the ideal law once.
pub fn law_grid(
    algorithms: &[Algorithm],
    delays: &[Delay],
    compensation: &[Compensation],
    predictors: &[Predictor],
) -> Vec<Law> {
    let mut out = Vec::new();
    for &algorithm in algorithms {
        for &delay in delays {
            let law = |compensation, predictor| Law { algorithm, delay, compensation, predictor };
            if delay == Delay::ZERO {
                out.push(law(Compensation::None, Predictor::Trapezoid));
                continue;
            }
            // The methods defined for OLC only (docs/compensation.md) are left out for MOLC.
            for &c in compensation.iter().filter(|c| algorithm == Algorithm::Olc || !c.olc_only()) {
                match c {
                    Compensation::Predictive => out.extend(predictors.iter().map(|&p| law(c, p))),
                    _ => out.push(law(c, Predictor::Trapezoid)),
                }
            }
        }
    }
    out
}

/// What the runs of one record on one true plant share, and how a finished simulation
/// becomes a [`RunResult`]: stable means bounded and a closed-loop spectral radius below 1,
/// and only a stable run has metrics (of the true plant, accumulated in the run).
pub struct RunContext<'a> {
    /// Record name.
    pub record: &'a str,
    /// True K / design K.
    pub stiffness_scale: f64,
    /// True C / design C.
    pub damping_scale: f64,
    /// Δt (s), for the delays in seconds.
    pub dt: f64,
}

impl RunContext<'_> {
    /// The result of a run of `law` (`None`: uncontrolled) whose true delay is
    /// `actual_delay`, with loop spectral radius `spectral_radius`, K_d and the criteria
    /// against the uncontrolled run `baseline`.
    pub fn result(
        &self,
        law: Option<Law>,
        actual_delay: Delay,
        spectral_radius: f64,
        run: Run,
        baseline: &Baseline,
    ) -> RunResult {
        let rms_uncontrolled = baseline.rms_top_displacement_m;
        let unstable_step = match run.outcome {
            Outcome::Stable => None,
            Outcome::Unstable { step } => Some(step),
        };
        let stable = unstable_step.is_none() && spectral_radius < 1.0;
        let metrics = run.metrics.filter(|_| stable);
        RunResult {
            record: self.record.to_owned(),
            algorithm: law.map_or("none", |l| l.algorithm.as_str()),
            delay: law.map_or(Delay::ZERO, |l| l.delay),
            delay_s: law.map_or(0.0, |l| l.delay.seconds(self.dt)),
            actual_delay: law.map_or(Delay::ZERO, |_| actual_delay),
            actual_delay_s: law.map_or(0.0, |_| actual_delay.seconds(self.dt)),
            stiffness_scale: self.stiffness_scale,
            damping_scale: self.damping_scale,
            compensation: law.map_or("none", |l| l.compensation.as_str()),
            predictor: law.and_then(|l| l.effective_predictor()).map(Predictor::as_str),
            stable,
            unstable_step,
            spectral_radius,
            kd_percent: metrics
                .as_ref()
                .filter(|_| rms_uncontrolled > 0.0)
                .map(|m| kd_percent(rms_uncontrolled, m.rms_top_displacement_m())),
            ku_percent: metrics.as_ref().map(|m| m.ku_percent.clone()),
            criteria: baseline.reference.as_ref().zip(metrics.as_ref()).map(|(f, m)| f.criteria(m)),
            rms_top_displacement_m: metrics.as_ref().map(Metrics::rms_top_displacement_m),
            peak_top_displacement_m: metrics.as_ref().map(Metrics::peak_top_displacement_m),
            rms_control_force_n: metrics.as_ref().map(|m| m.rms_control_force_n.clone()),
            metrics,
            saturation_percent: None,
            steps: run.steps,
            simulation: run.history,
        }
    }

    /// The uncontrolled run of `ground` on `plant` as a result, and what the controlled runs
    /// of the record on that plant are measured against.
    ///
    /// # Errors
    /// [`SimulateError`] as [`simulate::run`].
    pub fn uncontrolled(
        &self,
        plant: &Discrete,
        responses: &ResponseModel,
        ground: &[f64],
        keep_history: bool,
    ) -> Result<(RunResult, Baseline), SimulateError> {
        let options = RunOptions { bound: f64::INFINITY, actual_delay: None, keep_history };
        let free = simulate::run(plant, responses, ground, None, &options)?;
        let baseline = Baseline {
            rms_top_displacement_m: free.metrics.as_ref().map_or(f64::NAN, Metrics::rms_top_displacement_m),
            reference: free.metrics.as_ref().map(|m| Reference::new(m, responses.weight())),
            bound: divergence_bound(free.peak_state),
            keep_history,
        };
        Ok((self.result(None, Delay::ZERO, spectral_radius(&plant.a), free, &baseline), baseline))
    }

    /// The run of `ground` on `plant` controlled by `controller`, whose loop has spectral
    /// radius `rho` ([`loop_radius`]): on `built` (the plant with its lags and sensors, and
    /// the hardware) when the loop is not the paper's, else by the paper's kernel, the forces
    /// reaching the plant after the true delay `actual` (`plant` holds its fraction of a
    /// step, [`Discrete::for_delay`]; the forces in flight its whole steps, [`flight`]).
    ///
    /// # Errors
    /// [`SimulateError`] as [`simulate::run`].
    ///
    /// # Panics
    /// If `built` is not simulated with the fraction of a step of `actual`
    /// ([`HardwarePlant::holds_fraction_of`]).
    #[allow(clippy::too_many_arguments)]
    pub fn controlled(
        &self,
        plant: &Discrete,
        built: Option<(&HardwarePlant, &Hardware)>,
        responses: &ResponseModel,
        ground: &[f64],
        controller: &LoopController,
        actual: Delay,
        rho: f64,
        baseline: &Baseline,
    ) -> Result<RunResult, SimulateError> {
        let law = controller.law();
        let flight = flight(law, actual);
        let options = RunOptions { bound: baseline.bound, actual_delay: flight, keep_history: baseline.keep_history };
        Ok(match built {
            Some((hp, hardware)) => {
                assert!(hp.holds_fraction_of(actual), "the plant as built holds the true delay's fraction");
                let hw = hardware_run::run(hp, hardware, responses, ground, controller, &options);
                let mut r = self.result(Some(law), actual, rho, hw.run, baseline);
                r.saturation_percent = hw.saturation_percent;
                r
            }
            None => {
                let run = simulate::run(plant, responses, ground, Some(controller.controller()), &options)?;
                self.result(Some(law), actual, rho, run, baseline)
            }
        })
    }
}

/// What the controlled runs of a record on one true plant are measured against: its
/// uncontrolled run ([`RunContext::uncontrolled`]).
pub struct Baseline {
    /// RMS top-floor displacement of the uncontrolled run (m), for K_d.
    rms_top_displacement_m: f64,
    /// Its levels, for the criteria; `None` if it has no metrics.
    reference: Option<Reference>,
    /// The controlled runs diverge past this ([`divergence_bound`]).
    bound: f64,
    /// Whether the runs keep their time histories.
    keep_history: bool,
}

/// ρ of `controller`'s loop on `plant` whose true delay is `actual`: the loop as built on
/// `built` (lags, sensors and filter, [`LoopController::closed_loop`]) when the loop is not
/// the paper's, else the paper's loop, the forces reaching `plant` (which holds the true
/// delay's fraction of a step) after the true delay's whole steps.
///
/// # Errors
/// [`SuiteError::Discretize`] if a fractional plant cannot be sampled.
pub fn loop_radius(
    controller: &LoopController,
    plant: &Discrete,
    built: Option<&HardwarePlant>,
    actual: Delay,
) -> Result<f64, SuiteError> {
    let phi = match built {
        Some(hp) => controller.closed_loop(hp, actual)?.0,
        None => controller.controller().closed_loop_with_delay(plant, flight(controller.law(), actual)).0,
    };
    Ok(spectral_radius(&phi))
}

/// A true plant of the study, discretised.
struct TruePlant {
    variant: PlantVariant,
    responses: ResponseModel,
    discrete: Discrete,
    /// The plant each law meets ([`Discrete::for_delay`]) where it is not `discrete` (a
    /// fractional delay), in law order.
    per_law: Vec<Option<Discrete>>,
    /// With the actuator lags and the sensors, unless the loop is the paper's.
    hardware: Option<HardwarePlant>,
    /// `hardware` with the fraction of a step of each law's true delay where it does not hold
    /// it (a fractional design delay, [`HardwarePlant::for_true_delay`]), in law order.
    hardware_per_law: Vec<Option<HardwarePlant>>,
}

/// `model` as built with `hardware` at step `dt` (s), simulated with the fraction of a step
/// of `variant`'s true delay ([`HardwarePlant::with_true_delay`]): the fraction of the true
/// delay of every law designed for whole steps on `variant` (a law with a fractional design
/// delay may meet another, [`HardwarePlant::for_true_delay`]).
///
/// # Errors
/// [`DiscretizeError`] if the plant cannot be sampled.
pub fn built_plant(
    model: &Model,
    hardware: &Hardware,
    dt: f64,
    variant: &PlantVariant,
) -> Result<HardwarePlant, DiscretizeError> {
    HardwarePlant::new(model, hardware, dt)?.with_true_delay(variant.true_delay.unwrap_or(Delay::ZERO))
}

/// The true delay of `law` on the plant `variant`, `None` if negative.
fn actual_delay(law: &Law, variant: &PlantVariant) -> Option<Delay> {
    variant.true_delay().of(law.delay)
}

/// Runs every law of the study on every record and every true plant. With
/// `keep_histories` the time histories are kept in [`RunResult::simulation`].
///
/// # Errors
/// [`SuiteError`] if the design fails (before any run).
pub fn run(study: &Study, keep_histories: bool) -> Result<Report, SuiteError> {
    run_with_progress(study, keep_histories, &|_| {})
}

/// The units of work of [`run_with_progress`]: a loop radius per (true plant, law) and a
/// simulation per (record, true plant, the uncontrolled structure or a law).
pub fn run_work(study: &Study) -> u64 {
    let laws = laws(study).len() as u64;
    study.plants.len() as u64 * (laws + study.records.len() as u64 * (1 + laws))
}

/// [`run`] (and its errors), calling `progress(units)` from any thread as units of
/// [`run_work`] are done.
pub fn run_with_progress(
    study: &Study,
    keep_histories: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Report, SuiteError> {
    let design = Design::new(study)?;
    let modes = study.model.modes();
    let laws = laws(study);
    // Built in parallel (each predictor is a chain of products), kept in law order.
    let controllers: Vec<Result<LoopController, SuiteError>> =
        laws.par_iter().map(|&l| design.loop_controller(l)).collect();
    let controllers = controllers.into_iter().collect::<Result<Vec<_>, _>>()?;
    let ideal = study.hardware.is_ideal();
    let mut plants = Vec::new();
    for (variant, model) in &study.plants {
        let continuous = model.state_space();
        let discrete = discretize(&continuous, study.dt)?;
        let built = if ideal { None } else { Some(built_plant(model, &study.hardware, study.dt, variant)?) };
        let per_law = laws
            .iter()
            .map(|l| match actual_delay(l, variant).map(|a| discrete.for_delay(&continuous, a)).transpose()? {
                Some(std::borrow::Cow::Owned(fractional)) => Ok(Some(fractional)),
                _ => Ok(None),
            })
            .collect::<Result<_, SuiteError>>()?;
        let hardware_per_law = laws
            .iter()
            .map(|l| match (&built, actual_delay(l, variant)) {
                (Some(hp), Some(a)) => match hp.for_true_delay(a)? {
                    std::borrow::Cow::Owned(fractional) => Ok(Some(fractional)),
                    std::borrow::Cow::Borrowed(_) => Ok(None),
                },
                _ => Ok(None),
            })
            .collect::<Result<_, SuiteError>>()?;
        plants.push(TruePlant {
            variant: *variant,
            responses: ResponseModel::new(model, &continuous),
            discrete,
            per_law,
            hardware: built,
            hardware_per_law,
        });
    }
    // ρ of every (plant, law) loop; `None` where the true delay would be negative. The
    // loops are independent, so they are solved in parallel (collected in law order).
    let radii: Vec<Vec<Option<f64>>> = plants
        .iter()
        .map(|p| {
            laws.par_iter()
                .zip(&controllers)
                .zip(&p.per_law)
                .zip(&p.hardware_per_law)
                .map(|(((law, c), own), own_built)| {
                    let discrete = own.as_ref().unwrap_or(&p.discrete);
                    let Some(actual) = actual_delay(law, &p.variant) else { return Ok(None) };
                    loop_radius(c, discrete, own_built.as_ref().or(p.hardware.as_ref()), actual).map(Some)
                })
                .inspect(|_| progress(1))
                .collect::<Result<_, SuiteError>>()
        })
        .collect::<Result<_, _>>()?;
    let mut results = Vec::new();
    for rec in &study.records {
        let ground =
            resample(&rec.record.acceleration, rec.record.dt, study.dt, rec.scale).map_err(|e| e.at("control.dt"))?;
        for (plant, radii) in plants.iter().zip(&radii) {
            let ctx = RunContext {
                record: &rec.name,
                stiffness_scale: plant.variant.stiffness_scale,
                damping_scale: plant.variant.damping_scale,
                dt: study.dt,
            };
            let (free, baseline) = ctx.uncontrolled(&plant.discrete, &plant.responses, &ground, keep_histories)?;
            results.push(free);
            progress(1);
            // The controlled runs are independent: run them in parallel, keep them in law
            // order (and the first error in that order).
            let runs: Vec<Option<Result<RunResult, SimulateError>>> = laws
                .par_iter()
                .zip(&controllers)
                .zip(radii)
                .zip(&plant.per_law)
                .zip(&plant.hardware_per_law)
                .map(|((((law, controller), rho), own), own_built)| {
                    let discrete = own.as_ref().unwrap_or(&plant.discrete);
                    let (Some(rho), Some(actual)) = (*rho, actual_delay(law, &plant.variant)) else { return None };
                    let built = own_built.as_ref().or(plant.hardware.as_ref()).map(|hp| (hp, &study.hardware));
                    Some(ctx.controlled(discrete, built, &plant.responses, &ground, controller, actual, rho, &baseline))
                })
                .inspect(|_| progress(1))
                .collect();
            for run in runs.into_iter().flatten() {
                results.push(run?);
            }
        }
    }
    Ok(Report {
        model: ModelSummary {
            frequencies_hz: modes.iter().map(|m| m.frequency_hz).collect(),
            damping_ratios: modes.iter().map(|m| m.damping_ratio).collect(),
        },
        results,
        skipped_records: study.skipped_records.clone(),
    })
}
