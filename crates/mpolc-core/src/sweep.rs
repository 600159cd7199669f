//! Parameter sweeps: records × algorithms × delays × compensations × control-weight factors,
//! run in parallel (rayon). Each control weight R is multiplied by the factor and the gains
//! are recomputed; the uncontrolled run of each record is shared.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use thiserror::Error;

use crate::config::{Study, Sweep, Weights};
use crate::controller::Law;
use crate::discretize::discretize;
use crate::linalg::spectral_radius;
use crate::metrics::{Metrics, kd_percent, metrics};
use crate::predictor::Predictor;
use crate::record::resample;
use crate::simulate::{Outcome, simulate};
use crate::suite::{DIVERGENCE_FACTOR, Design, SuiteError, laws_with_delays};

/// Why a sweep stopped.
#[derive(Debug, Error)]
pub enum SweepError {
    /// The study has no `[sweep]` table.
    #[error("sweep: the study has no [sweep] table (control-weight-factor and optionally delays)")]
    NoSweep,
    /// A design or controller failed.
    #[error(transparent)]
    Suite(#[from] SuiteError),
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
    /// L (steps).
    pub delay_steps: usize,
    /// `"none"` or `"predictive"`.
    pub compensation: &'static str,
    /// Predictor, if any.
    pub predictor: Option<&'static str>,
    /// R = factor × the configured control weight.
    pub control_weight_factor: f64,
    /// Closed-loop spectral radius.
    pub spectral_radius: f64,
    /// ρ < 1 and the run stayed bounded.
    pub stable: bool,
    /// K_d (%), absent when unstable.
    pub kd_percent: Option<f64>,
    /// K_u (%) per actuator, absent when unstable.
    pub ku_percent: Option<Vec<f64>>,
    /// Peak |top-floor displacement| (m), absent when unstable.
    pub peak_top_displacement_m: Option<f64>,
}

/// A sweep's rows and its speed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepReport {
    /// One row per run, in a fixed order (record, factor, law).
    pub rows: Vec<SweepRow>,
    /// Plant steps simulated, uncontrolled runs included.
    pub simulated_steps: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Worker threads used.
    pub threads: usize,
}

/// Number of controlled runs `run_sweep` will make.
pub fn planned_runs(study: &Study, sweep: &Sweep) -> u64 {
    let laws = laws_with_delays(study, &sweep.delays);
    (study.records.len() * sweep.control_weight_factors.len() * laws.len()) as u64
}

/// Runs the sweep of `study`. `progress` is called with the number of runs finished so far;
/// `cancel` is polled between runs.
///
/// # Errors
/// [`SweepError`] if the study has no sweep, a design fails, or `cancel` was set.
pub fn run_sweep(
    study: &Study,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    let sweep = study.sweep.as_ref().ok_or(SweepError::NoSweep)?;
    let laws = laws_with_delays(study, &sweep.delays);
    let continuous = study.model.state_space();
    let discrete = discretize(&continuous, study.dt).map_err(SuiteError::from)?;
    // Gains per factor (each a DARE per algorithm), in parallel.
    let designs: Vec<Design> = sweep
        .control_weight_factors
        .par_iter()
        .map(|&factor| {
            let weights: Vec<_> =
                study.algorithms.iter().map(|(a, w)| (*a, Weights { q: w.q.clone(), r: &w.r * factor })).collect();
            Design::with_weights(continuous.clone(), discrete.clone(), &weights)
        })
        .collect::<Result<_, _>>()?;
    // ρ per (factor, law): the loop does not depend on the record.
    let radii: Vec<Vec<f64>> = designs
        .par_iter()
        .map(|d| laws.iter().map(|&l| Ok(spectral_radius(&d.controller(l)?.closed_loop(&d.discrete).0))).collect())
        .collect::<Result<_, SuiteError>>()?;
    let grounds: Vec<Vec<f64>> = study
        .records
        .iter()
        .map(|r| resample(&r.record.acceleration, r.record.dt, study.dt, r.scale))
        .collect::<Result<_, _>>()
        .map_err(SuiteError::from)?;
    let free: Vec<(f64, f64)> = grounds
        .iter()
        .map(|g| {
            let sim = simulate(&discrete, g, None, f64::INFINITY);
            let rms = metrics(&study.model, &continuous, &sim).map_or(f64::NAN, |m| m.rms_top_displacement_m());
            (rms, DIVERGENCE_FACTOR * sim.z.iter().fold(0.0f64, |m, x| m.max(x.abs())))
        })
        .collect();
    let (n_factors, n_laws) = (designs.len(), laws.len());
    let jobs: Vec<(usize, usize, usize)> = (0..grounds.len())
        .flat_map(|r| (0..n_factors).flat_map(move |f| (0..n_laws).map(move |l| (r, f, l))))
        .collect();
    let done = AtomicU64::new(0);
    let steps = AtomicU64::new(grounds.iter().map(|g| g.len() as u64).sum());
    let rows = jobs
        .par_iter()
        .map(|&(r, f, l)| {
            if cancel.load(Ordering::Relaxed) {
                return Err(SweepError::Interrupted { done: done.load(Ordering::Relaxed), total: jobs.len() as u64 });
            }
            let law: Law = laws[l];
            let design = &designs[f];
            let mut controller = design.controller(law)?;
            let sim = simulate(&design.discrete, &grounds[r], Some(&mut controller), free[r].1);
            steps.fetch_add(sim.steps() as u64, Ordering::Relaxed);
            let rho = radii[f][l];
            let stable = sim.outcome == Outcome::Stable && rho < 1.0;
            let m: Option<Metrics> = if stable { metrics(&study.model, &design.continuous, &sim) } else { None };
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            Ok(SweepRow {
                record: study.records[r].name.clone(),
                algorithm: law.algorithm.as_str(),
                delay_steps: law.delay_steps,
                compensation: law.compensation.as_str(),
                predictor: law.effective_predictor().map(Predictor::as_str),
                control_weight_factor: sweep.control_weight_factors[f],
                spectral_radius: rho,
                stable,
                kd_percent: m
                    .as_ref()
                    .filter(|_| free[r].0 > 0.0)
                    .map(|m| kd_percent(free[r].0, m.rms_top_displacement_m())),
                ku_percent: m.as_ref().map(|m| m.ku_percent.clone()),
                peak_top_displacement_m: m.as_ref().map(Metrics::peak_top_displacement_m),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SweepReport {
        rows,
        simulated_steps: steps.into_inner(),
        seconds: start.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
    })
}
