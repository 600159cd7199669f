//! The loops of a study's design: the frequency response of each law on the true plant
//! (the paper's Fig. 9) and the spectral radius of each law family over the design delay
//! L = 0…max (the critical delay), each loop analysed by [`crate::analysis::frequency`], and
//! each law's stability over the true delay ([`delay_margins`]).

use rayon::prelude::*;

use crate::analysis::frequency::{Curve, curve};
use crate::analysis::margins::{MarginError, TrueDelayLoop, TrueDelayScan, TrueLagLoop};
use crate::control::controller::{ClosedLoop, Compensation, Delay, Law, Realization};
use crate::devices::assembly::{LoopController, TruePlant, flight};
use crate::numerics::eigen::spectral_radius;
use crate::structure::model::Model;
use crate::study::config::TrueDelay;
use crate::study::suite::{Design, SuiteError};

/// The true delay of `law` on a plant of `true_delay` and the forces in flight of its loop
/// ([`flight`]); `None` if the true delay would be negative.
fn true_delay_of(law: Law, true_delay: TrueDelay) -> Option<(Delay, Option<usize>)> {
    let actual = true_delay.of(law.delay)?;
    Some((actual, flight(law, actual)))
}

/// The true loop: the law's closed loop of the design's controller for `law` on `plant`,
/// whose delay is `true_delay` (from the design delay); `None` if that delay is negative. With sensors or
/// actuator dynamics ([`Design::hardware`]) it is the loop as built
/// ([`LoopController::closed_loop`]), filter, lag and flight states included (the
/// unsaturated loop with a force limit).
///
/// # Errors
/// [`SuiteError`] if the controller cannot be built.
pub fn true_loop(
    design: &Design,
    law: Law,
    plant: &TruePlant,
    true_delay: TrueDelay,
) -> Result<Option<ClosedLoop>, SuiteError> {
    let Some((actual, flight)) = true_delay_of(law, true_delay) else { return Ok(None) };
    if design.hardware.is_ideal() {
        let discrete = plant.discrete.for_delay(&plant.continuous, actual)?;
        return Ok(Some(design.controller(law)?.closed_loop_with_delay(&discrete, flight)));
    }
    Ok(Some(design.loop_controller(law)?.closed_loop(plant, actual)?))
}

/// Top-floor displacement responses of the uncontrolled `plant` and of each law on it (true
/// delay from `true_delay`), on `grid` (Hz). `modes_hz` are the natural frequencies at which |H|
/// is also reported. Laws whose true delay would be negative are left out.
///
/// # Errors
/// [`SuiteError`] if a controller cannot be built or a loop cannot be put in Schur form.
pub fn responses(
    design: &Design,
    laws: &[Law],
    plant: &TruePlant,
    true_delay: TrueDelay,
    grid: &[f64],
    modes_hz: &[f64],
) -> Result<Vec<Curve>, SuiteError> {
    responses_with_progress(design, laws, plant, true_delay, grid, modes_hz, &|| {})
}

/// [`responses`], calling `progress` after each of its `laws.len() + 1` curves (the
/// uncontrolled one first, then one per law, whether or not the law is left out).
///
/// # Errors
/// As [`responses`].
pub fn responses_with_progress(
    design: &Design,
    laws: &[Law],
    plant: &TruePlant,
    true_delay: TrueDelay,
    grid: &[f64],
    modes_hz: &[f64],
    progress: &dyn Fn(),
) -> Result<Vec<Curve>, SuiteError> {
    let (top, d) = (plant.floors - 1, &plant.discrete);
    let mut curves = vec![curve(None, (d.a.clone(), d.e.clone()), top, d.dt, grid, modes_hz)?];
    progress();
    for &law in laws {
        if let Some(lp) = true_loop(design, law, plant, true_delay)? {
            curves.push(curve(Some(law), lp, top, d.dt, grid, modes_hz)?);
        }
        progress();
    }
    Ok(curves)
}

/// Stability of one law family over L = 0…max.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DelayScan {
    /// `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// `"none"` or `"predictive"`.
    pub compensation: &'static str,
    /// Predictor, if predictive.
    pub predictor: Option<&'static str>,
    /// ρ of the law's loop for design delays L = 0, 1, …, `max_delay_checked` (`None` where
    /// the true delay would be negative).
    pub spectral_radius: Vec<Option<f64>>,
    /// ρ of the loop as implemented, running sum included, where it has modes the law does
    /// not (predictive laws with L ≥ 1; `None` elsewhere). It is at least ρ(A) of the design
    /// plant; those modes cancel and are invisible from outside.
    pub realized_spectral_radius: Vec<Option<f64>>,
    /// Smallest L whose law's loop is unstable (ρ ≥ 1), `None` if stable up to the maximum.
    pub critical_delay: Option<usize>,
    /// The largest L checked.
    pub max_delay_checked: usize,
}

/// ρ for design delays L = 0…`max_delay` of the family of `template` (its algorithm,
/// compensation and predictor; L = 0 is the ideal law) on `plant` with true delay
/// `true_delay` (of each L), and the critical delay. With `realized`, also the radii of the loops as
/// implemented ([`DelayScan::realized_spectral_radius`]; else all `None`): those larger
/// loops cost about twice as much as the law's own, so leave them out when only the law's
/// stability is wanted.
///
/// # Errors
/// [`SuiteError`] if a controller cannot be built.
pub fn scan_delays(
    design: &Design,
    template: Law,
    max_delay: usize,
    plant: &TruePlant,
    true_delay: TrueDelay,
    realized: bool,
) -> Result<DelayScan, SuiteError> {
    scan_delays_with_progress(design, template, max_delay, plant, true_delay, realized, &|_| {})
}

/// [`scan_delays`], calling `progress` with the work of each delay as it is done: (L + 1)³,
/// in proportion to the cost of its eigenvalue problem (order about L·n_c for large L), so
/// that [`scan_work`] is the total and a progress bar's estimate of the time left holds.
///
/// # Errors
/// [`SuiteError`] if a controller cannot be built.
pub fn scan_delays_with_progress(
    design: &Design,
    template: Law,
    max_delay: usize,
    plant: &TruePlant,
    true_delay: TrueDelay,
    realized: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<DelayScan, SuiteError> {
    // Each delay is its own controller and eigenvalue problems: solved in parallel, the
    // results (and the first error) kept in delay order.
    let per_delay: Vec<Result<Radii, SuiteError>> = (0..=max_delay)
        .into_par_iter()
        .map(|delay_steps| {
            let radii =
                radii_at(design, Law { delay: Delay::steps(delay_steps), ..template }, plant, true_delay, realized);
            progress(delay_work(delay_steps));
            radii
        })
        .collect();
    let (radii, realized): (Vec<_>, Vec<_>) = per_delay.into_iter().collect::<Result<Vec<_>, _>>()?.into_iter().unzip();
    Ok(DelayScan {
        algorithm: template.algorithm.as_str(),
        compensation: template.compensation.as_str(),
        predictor: (template.compensation == Compensation::Predictive).then(|| template.predictor.as_str()),
        critical_delay: radii.iter().position(|rho| rho.is_some_and(|r| r >= 1.0)),
        spectral_radius: radii,
        realized_spectral_radius: realized,
        max_delay_checked: max_delay,
    })
}

/// The work of one delay of a scan, in the units of [`scan_work`].
fn delay_work(delay_steps: usize) -> u64 {
    (delay_steps as u64).saturating_add(1).saturating_pow(3)
}

/// The work of a scan over L = 0…`max_delay` in the units of
/// [`scan_delays_with_progress`]'s `progress`: Σ (L + 1)³.
pub fn scan_work(max_delay: usize) -> u64 {
    (0..=max_delay).map(delay_work).fold(0, u64::saturating_add)
}

/// ρ of a law's loop and of the loop as implemented ([`radii_at`]).
type Radii = (Option<f64>, Option<f64>);

/// ρ of `law`'s true loop (`None` where its true delay would be negative) and, with
/// `realized`, of that loop as implemented where the running sum adds modes.
fn radii_at(
    design: &Design,
    law: Law,
    plant: &TruePlant,
    true_delay: TrueDelay,
    realized: bool,
) -> Result<Radii, SuiteError> {
    let Some((actual, flight)) = true_delay_of(law, true_delay) else { return Ok((None, None)) };
    if !design.hardware.is_ideal() {
        // The built loop reports the law's radius only.
        let Some((phi, _)) = true_loop(design, law, plant, true_delay)? else { unreachable!("delay checked") };
        return Ok((Some(spectral_radius(&phi)), None));
    }
    // The paper's loop ([`true_loop`]), with one controller for both realizations.
    let c = design.controller(law)?;
    let discrete = plant.discrete.for_delay(&plant.continuous, actual)?;
    let radius = |r: Realization| spectral_radius(&r.close(&discrete, flight).0);
    let implemented = (realized && law.effective_predictor().is_some()).then(|| radius(c.implementation_realization()));
    Ok((Some(radius(c.realization())), implemented))
}

/// Stability of one law over a parameter of the true loop its design does not know: the
/// delay ([`delay_margins`]) or an actuator lag ([`lag_margins`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Margin {
    /// `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// The compensation's name.
    pub compensation: &'static str,
    /// Predictor, if the law predicts.
    pub predictor: Option<&'static str>,
    /// The delay the law is designed for (s).
    pub design_delay_s: f64,
    /// The grid of the parameter: true delays or lag time constants (s).
    pub grid_s: Vec<f64>,
    /// ρ of the law's loop at each of them.
    pub rho: Vec<f64>,
    /// The intervals [lo, hi] (s) of the parameter over the grid's span in which the loop
    /// is stable, boundaries located to [`MARGIN_TOLERANCE_S`].
    pub stable_s: Vec<[f64; 2]>,
}

impl Margin {
    /// `law`'s margin at step `dt` (s) from its scan over `grid_s`.
    fn new(law: Law, dt: f64, grid_s: &[f64], scan: TrueDelayScan) -> Self {
        Self {
            algorithm: law.algorithm.as_str(),
            compensation: law.compensation.as_str(),
            predictor: law.effective_predictor().map(|p| p.as_str()),
            design_delay_s: law.delay.seconds(dt),
            grid_s: grid_s.to_vec(),
            rho: scan.rho,
            stable_s: scan.stable,
        }
    }
}

impl MarginError {
    /// As the study reports it, an input out of range named by `key`.
    fn into_suite(self, key: &str) -> SuiteError {
        match self {
            Self::Delay(e) => SuiteError::from(crate::limits::InputError::from(e).at(key)),
            Self::Lag(e) => SuiteError::from(e.at(key)),
            Self::Discretize(e) => SuiteError::from(e),
        }
    }
}

/// How closely [`delay_margins`] locates a boundary of stability in the true delay: 1 µs.
pub const MARGIN_TOLERANCE_S: f64 = 1e-6;

/// ρ of each of `laws` of `design` (its loop as built: sensors and filter, the
/// unsaturated loop with a force limit) on `plant` (the structure with its lags and
/// sensors, [`TruePlant::new`]; the design model or a true one of the same size) over the
/// true delays `grid_s` (s, increasing; [`crate::structure::delay::delay_grid`]) and the
/// stable intervals, laws in parallel.
///
/// # Errors
/// [`SuiteError::Input`] if a delay is out of range,
/// [`SuiteError`] if a controller cannot be built or a plant sampled.
pub fn delay_margins(
    design: &Design,
    laws: &[Law],
    plant: &TruePlant,
    grid_s: &[f64],
) -> Result<Vec<Margin>, SuiteError> {
    let dt = design.discrete.dt;
    laws.par_iter()
        .map(|&law| {
            let c = design.loop_controller(law)?;
            let scan = TrueDelayLoop::new(&c, plant)
                .scan(grid_s, MARGIN_TOLERANCE_S)
                .map_err(|e| e.into_suite("true delay"))?;
            Ok(Margin::new(law, dt, grid_s, scan))
        })
        .collect()
}

/// ρ of each of `laws` of `design` on `model` (the structure; its actuators lagging by each
/// time constant of `grid_s`, s, increasing, which the laws do not know, in place of the
/// study's lags) and the stable intervals of the lag, laws in parallel ([`lag_margin`]).
///
/// # Errors
/// As [`lag_margin`].
pub fn lag_margins(design: &Design, laws: &[Law], model: &Model, grid_s: &[f64]) -> Result<Vec<Margin>, SuiteError> {
    laws.par_iter().map(|&law| lag_margin(&design.loop_controller(law)?, design, model, grid_s)).collect()
}

/// ρ of `controller`'s loop as built by `design` (its sensors and filter, unsaturated) on
/// `model` with every actuator lagging by each time constant of `grid_s` (s, increasing),
/// which the law does not know, and the stable intervals of the lag ([`TrueLagLoop`]).
///
/// # Errors
/// [`SuiteError::LagDesignedFor`] when the design knows the lags; [`SuiteError::Input`] for
/// a time constant out of range; [`SuiteError::Discretize`] if a plant cannot be sampled.
pub fn lag_margin(
    controller: &LoopController,
    design: &Design,
    model: &Model,
    grid_s: &[f64],
) -> Result<Margin, SuiteError> {
    if design.hardware.actuators.design_for_dynamics {
        return Err(SuiteError::LagDesignedFor);
    }
    let (law, dt) = (controller.law(), design.discrete.dt);
    let lp = TrueLagLoop::new(controller, model, &design.hardware, dt);
    let scan = lp.scan(grid_s, MARGIN_TOLERANCE_S).map_err(|e| e.into_suite("true lag"))?;
    Ok(Margin::new(law, dt, grid_s, scan))
}
