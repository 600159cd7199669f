//! Every law of a study side by side (issue 26 §4): per law, what it does to the building
//! (K_d, K_u and the peak drift and acceleration against the uncontrolled building, over
//! the study's records; the stationary K_d under its random ground motion) and how much
//! delay it survives (the critical design delay of its family; the interval of true delay
//! around a design delay in which its loop stays stable). Each number comes from the
//! analysis that computes it elsewhere: [`crate::study::suite::run`],
//! [`crate::study::criteria`], [`crate::study::rms`], [`crate::study::scans`].

use crate::control::controller::{Delay, Law};
use crate::devices::assembly::TruePlant;
use crate::study::config::{Study, TrueDelay};
use crate::study::criteria::of_runs;
use crate::study::rms::{RmsError, analyse};
use crate::study::scans::{delay_margins, scan_delays};
use crate::study::suite::{self, Design, RunResult, SuiteError};

/// One law's row.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LawRow {
    /// `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// The compensation's name.
    pub compensation: &'static str,
    /// Predictor, if the law predicts.
    pub predictor: Option<&'static str>,
    /// The design delay (`delay_steps` in outputs, null when fractional).
    #[serde(rename = "delay_steps", serialize_with = "crate::structure::delay::whole_or_null")]
    pub delay: Delay,
    /// The design delay (s).
    pub delay_s: f64,
    /// Mean K_d (%) over the records; `None` if a run is unstable.
    pub kd_percent: Option<f64>,
    /// Mean K_u of the first actuator (%) over the records; `None` if a run is unstable.
    pub ku_percent: Option<f64>,
    /// Largest peak interstorey drift over the records / the uncontrolled building's.
    pub peak_drift_ratio: Option<f64>,
    /// Largest peak absolute acceleration over the records / the uncontrolled building's.
    pub peak_acceleration_ratio: Option<f64>,
    /// Stationary K_d (%) under the study's `[excitation]`, if it has one and the loop is
    /// stable.
    pub stationary_kd_percent: Option<f64>,
    /// ρ of the law's loop.
    pub spectral_radius: f64,
}

/// One law family's tolerance of delay.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FamilyRow {
    /// `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// The compensation's name.
    pub compensation: &'static str,
    /// Predictor, if the family predicts.
    pub predictor: Option<&'static str>,
    /// The smallest design delay (s) whose loop is unstable, `None` if stable up to
    /// `max_delay_checked_s`.
    pub critical_delay_s: Option<f64>,
    /// The longest design delay checked (s).
    pub max_delay_checked_s: f64,
    /// The design delay of [`FamilyRow::stable_true_delay_s`] (s).
    pub margin_design_delay_s: f64,
    /// The interval of true delay (s) around the design delay, or `None` if the loop is
    /// unstable at its design delay.
    pub stable_true_delay_s: Option<[f64; 2]>,
}

/// The comparison.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Every law of the study, in the study's order.
    pub laws: Vec<LawRow>,
    /// Every family (algorithm × compensation × predictor) with a delay.
    pub families: Vec<FamilyRow>,
}

/// What to compare over.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareOptions {
    /// The longest design delay of the critical-delay scan (steps).
    pub max_delay: usize,
    /// The design delay of the true-delay margin (s).
    pub margin_design_delay_s: f64,
    /// The true delays the margin is sought over (s, increasing).
    pub true_delay_grid_s: Vec<f64>,
}

/// Why a comparison failed.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A run, design or scan failed.
    #[error(transparent)]
    Suite(#[from] SuiteError),
    /// The stationary analysis failed.
    #[error(transparent)]
    Rms(#[from] RmsError),
    /// The margin's design delay is not a delay of the study's step.
    #[error("the margin's design delay: {0}")]
    Delay(#[from] crate::limits::DelayError),
}

/// The law of `r`, to find a run's row.
fn same_law(r: &RunResult, law: &Law) -> bool {
    (r.algorithm, r.delay, r.compensation, r.predictor)
        == (law.algorithm.as_str(), law.delay, law.compensation.as_str(), law.effective_predictor().map(|p| p.as_str()))
}

/// Every law of `study` (on its design model and nominal plant) side by side.
///
/// # Errors
/// [`CompareError`] if a run, a design, a scan or the stationary analysis fails.
pub fn compare(study: &Study, options: &CompareOptions) -> Result<Comparison, CompareError> {
    let laws = suite::laws(study);
    let report = suite::run(study, false)?;
    let nominal: Vec<RunResult> = report
        .results
        .into_iter()
        .filter(|r| {
            r.stiffness_scale == 1.0 && r.damping_scale == 1.0 && (r.algorithm == "none" || r.actual_delay == r.delay)
        })
        .collect();
    let criteria = of_runs(&nominal);
    let stationary = study.excitation.as_ref().map(|e| analyse(study, e)).transpose()?;
    let mean = |values: Vec<Option<f64>>| -> Option<f64> {
        let n = values.len() as f64;
        values.into_iter().sum::<Option<f64>>().map(|s| s / n).filter(|_| n > 0.0)
    };
    let rows = laws
        .iter()
        .enumerate()
        .map(|(i, law)| {
            let runs: Vec<&RunResult> = nominal.iter().filter(|r| same_law(r, law)).collect();
            let c = criteria.iter().find(|c| {
                (c.algorithm, c.delay, c.compensation, c.predictor)
                    == (
                        law.algorithm.as_str(),
                        law.delay,
                        law.compensation.as_str(),
                        law.effective_predictor().map(|p| p.as_str()),
                    )
            });
            let peak = c.and_then(|c| c.peak);
            LawRow {
                algorithm: law.algorithm.as_str(),
                compensation: law.compensation.as_str(),
                predictor: law.effective_predictor().map(|p| p.as_str()),
                delay: law.delay,
                delay_s: law.delay.seconds(study.dt),
                kd_percent: mean(runs.iter().map(|r| r.kd_percent.filter(|_| r.stable)).collect()),
                ku_percent: mean(
                    runs.iter().map(|r| r.ku_percent.as_ref().map(|k| k[0]).filter(|_| r.stable)).collect(),
                ),
                peak_drift_ratio: peak.map(|p| p.drift),
                peak_acceleration_ratio: peak.map(|p| p.acceleration),
                // The stationary report starts with the uncontrolled structure.
                stationary_kd_percent: stationary.as_ref().and_then(|s| s.results[i + 1].kd_percent),
                spectral_radius: runs.first().map_or(f64::NAN, |r| r.spectral_radius),
            }
        })
        .collect();
    Ok(Comparison { laws: rows, families: families(study, &laws, options)? })
}

/// The delay tolerance of each family of `laws` with a delay.
fn families(study: &Study, laws: &[Law], options: &CompareOptions) -> Result<Vec<FamilyRow>, CompareError> {
    let design = Design::new(study)?;
    let plant = TruePlant::new_or_reuse(&study.model, &design.hardware, study.dt, &study.model, &design.discrete)
        .map_err(SuiteError::from)?;
    let margin_delay = Delay::from_seconds(options.margin_design_delay_s, study.dt)?;
    let mut seen: Vec<Law> = Vec::new();
    let mut rows = Vec::new();
    for law in laws.iter().filter(|l| l.delay > Delay::ZERO) {
        let template = Law { delay: Delay::ZERO, ..*law };
        if seen.contains(&template) {
            continue;
        }
        seen.push(template);
        let scan = scan_delays(&design, template, options.max_delay, &plant, TrueDelay::Offset(0), false)?;
        let at = Law { delay: margin_delay, ..*law };
        let margin = delay_margins(&design, &[at], &plant, &options.true_delay_grid_s)?;
        let t = options.margin_design_delay_s;
        let around = margin[0].stable_s.iter().find(|[lo, hi]| *lo <= t && t <= *hi).copied();
        rows.push(FamilyRow {
            algorithm: law.algorithm.as_str(),
            compensation: law.compensation.as_str(),
            predictor: law.effective_predictor().map(|p| p.as_str()),
            critical_delay_s: scan.critical_delay.map(|l| l as f64 * study.dt),
            max_delay_checked_s: options.max_delay as f64 * study.dt,
            margin_design_delay_s: t,
            stable_true_delay_s: around,
        });
    }
    Ok(rows)
}
