//! Frequency response and exact stability of the delayed, predicted control loop
//! (the paper's Fig. 9 and its remark that prediction "lengthens the acceptable delay range").
//!
//! Every law, with its delay line and predictor, is one linear time-invariant system
//! x_{k+1} = Φ x_k + Γ d_k, the law's own loop ([`crate::control::controller::Controller::closed_loop`]:
//! the predictor's sums as direct sums, without the implementation's running sum). Its
//! spectral radius decides the law's stability exactly, and H(e^{iωΔt}) = c (e^{iωΔt} I − Φ)⁻¹ Γ with c picking the top-floor
//! displacement is the frequency response from ground acceleration to that displacement.

use nalgebra::DMatrix;
use num_complex::Complex64;
use rayon::prelude::*;

use crate::control::controller::{ClosedLoop, Compensation, Law, Realization};
use crate::devices::assembly::TruePlant;
use crate::numerics::eigen::spectral_radius;
use crate::numerics::schur::{SchurError, SchurSystem, Workspace};
use crate::study::suite::{Design, SuiteError};

/// The frequency response of one loop and its stability, from one reduction.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// |H(e^{iωΔt})| at each requested frequency (output per unit of d; `f64::INFINITY`
    /// at an eigenvalue of Φ on the unit circle).
    pub magnitude: Vec<f64>,
    /// Φ's spectral radius: the response is a steady state only below 1.
    pub spectral_radius: f64,
}

/// |H(e^{iωΔt})| at each frequency in `frequencies_hz` (Hz) of the system (Φ, Γ) of
/// step `dt` (s), for the output x[`output`], and Φ's spectral radius. Units: output per
/// unit of d (for the top-floor displacement per m/s² of ground acceleration,
/// m/(m/s²) = s²).
///
/// A frequency at an eigenvalue of Φ (resonance of an undamped loop) gives `f64::INFINITY`.
/// Φ is reduced to real Schur form once, which also gives its eigenvalues, then each
/// frequency costs O(N²) with no allocation ([`SchurSystem`]); the input is Γ's first
/// column.
///
/// # Errors
/// [`SchurError`] if Φ or Γ has a non-finite entry or the QR iteration does not converge.
///
/// # Panics
/// If `output` is not a state of the loop.
pub fn response(
    phi: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    output: usize,
    dt: f64,
    frequencies_hz: &[f64],
) -> Result<Response, SchurError> {
    let system = reduce(phi, gamma, output)?;
    Ok(Response { magnitude: evaluate(&system, dt, frequencies_hz), spectral_radius: system.spectral_radius() })
}

/// (Φ, Γ's first column, the unit row picking x[`output`]) in real Schur form, O(N³) once.
fn reduce(phi: &DMatrix<f64>, gamma: &DMatrix<f64>, output: usize) -> Result<SchurSystem, SchurError> {
    let dim = phi.nrows();
    assert!(output < dim, "output {output} is not a state of the {dim}-state loop");
    let c: Vec<f64> = (0..dim).map(|i| if i == output { 1.0 } else { 0.0 }).collect();
    SchurSystem::new(phi, gamma.column(0).as_slice(), &c)
}

/// |H| of a system already reduced, O(N²) per frequency.
fn evaluate(system: &SchurSystem, dt: f64, frequencies_hz: &[f64]) -> Vec<f64> {
    let mut work = Workspace::new(system.dim());
    frequencies_hz
        .iter()
        .map(|f| {
            let z = Complex64::from_polar(1.0, std::f64::consts::TAU * f * dt);
            system.transfer(z, &mut work).map_or(f64::INFINITY, |h| h.norm())
        })
        .collect()
}

/// `points` frequencies evenly spaced from `min_hz` to `max_hz` inclusive.
pub fn linear_grid(min_hz: f64, max_hz: f64, points: usize) -> Vec<f64> {
    match points {
        0 => Vec::new(),
        1 => vec![min_hz],
        _ => (0..points).map(|i| min_hz + (max_hz - min_hz) * i as f64 / (points - 1) as f64).collect(),
    }
}

/// Frequency response of one configuration.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Curve {
    /// `"none"` (uncontrolled), `"olc"` or `"molc"`.
    pub algorithm: &'static str,
    /// L (steps).
    pub delay_steps: usize,
    /// `"none"` or `"predictive"`.
    pub compensation: &'static str,
    /// Predictor, if any.
    pub predictor: Option<&'static str>,
    /// Spectral radius of the loop; above 1 the response below is not a steady state.
    pub spectral_radius: f64,
    /// |H| at each grid frequency (s² = m per m/s²).
    pub magnitude: Vec<f64>,
    /// Frequency of the largest |H| (Hz).
    pub peak_hz: f64,
    /// Largest |H| on the grid (s²).
    pub peak_magnitude: f64,
    /// |H| at each natural frequency of the uncontrolled structure (s²).
    pub magnitude_at_modes: Vec<f64>,
}

fn curve(
    law: Option<Law>,
    (phi, gamma): (DMatrix<f64>, DMatrix<f64>),
    output: usize,
    dt: f64,
    grid: &[f64],
    modes_hz: &[f64],
) -> Result<Curve, SchurError> {
    // One reduction serves the grid, the natural frequencies and the spectral radius.
    let system = reduce(&phi, &gamma, output)?;
    let magnitude = evaluate(&system, dt, grid);
    let (peak_index, peak_magnitude) = magnitude
        .iter()
        .copied()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |best, (i, m)| if m > best.1 { (i, m) } else { best });
    Ok(Curve {
        algorithm: law.map_or("none", |l| l.algorithm.as_str()),
        delay_steps: law.map_or(0, |l| l.delay_steps),
        compensation: law.map_or("none", |l| l.compensation.as_str()),
        predictor: law.and_then(|l| l.effective_predictor()).map(|p| p.as_str()),
        spectral_radius: system.spectral_radius(),
        peak_hz: grid.get(peak_index).copied().unwrap_or(f64::NAN),
        peak_magnitude,
        magnitude_at_modes: evaluate(&system, dt, modes_hz),
        magnitude,
    })
}

/// The delay of the true loop for a `law` whose plant delays forces by L + `offset` steps:
/// `None` if that is negative, `Some(None)` for the design delay, `Some(Some(a))` otherwise
/// (as [`crate::control::controller::Controller::closed_loop_with_delay`] takes it).
fn true_delay(law: Law, offset: i64) -> Option<Option<usize>> {
    let actual = usize::try_from(law.delay_steps as i64 + offset).ok()?;
    Some((offset != 0).then_some(actual))
}

/// The true loop: the law's closed loop of the design's controller for `law` on `plant`,
/// whose delay is L + `offset` steps; `None` if that delay is negative. With sensors or
/// actuator dynamics ([`Design::hardware`]) it is the loop as built, filter and lag states
/// included (the unsaturated loop with a force limit; only the design delay).
///
/// # Errors
/// [`SuiteError`] if the controller cannot be built.
pub fn true_loop(design: &Design, law: Law, plant: &TruePlant, offset: i64) -> Result<Option<ClosedLoop>, SuiteError> {
    let Some(actual) = true_delay(law, offset) else { return Ok(None) };
    if design.hardware.is_ideal() {
        return Ok(Some(design.controller(law)?.closed_loop_with_delay(&plant.discrete, actual)));
    }
    assert_eq!(offset, 0, "a delay offset is not supported with sensors or actuator dynamics");
    Ok(Some(design.loop_controller(law)?.closed_loop(plant)))
}

/// Top-floor displacement responses of the uncontrolled `plant` and of each law on it (true
/// delay L + `offset`), on `grid` (Hz). `modes_hz` are the natural frequencies at which |H|
/// is also reported. Laws whose true delay would be negative are left out.
///
/// # Errors
/// [`SuiteError`] if a controller cannot be built or a loop cannot be put in Schur form.
pub fn responses(
    design: &Design,
    laws: &[Law],
    plant: &TruePlant,
    offset: i64,
    grid: &[f64],
    modes_hz: &[f64],
) -> Result<Vec<Curve>, SuiteError> {
    responses_with_progress(design, laws, plant, offset, grid, modes_hz, &|| {})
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
    offset: i64,
    grid: &[f64],
    modes_hz: &[f64],
    progress: &dyn Fn(),
) -> Result<Vec<Curve>, SuiteError> {
    let (top, d) = (plant.floors - 1, &plant.discrete);
    let mut curves = vec![curve(None, (d.a.clone(), d.e.clone()), top, d.dt, grid, modes_hz)?];
    progress();
    for &law in laws {
        if let Some(lp) = true_loop(design, law, plant, offset)? {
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
    /// the true delay L + offset would be negative).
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
/// L + `offset`, and the critical delay. With `realized`, also the radii of the loops as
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
    offset: i64,
    realized: bool,
) -> Result<DelayScan, SuiteError> {
    scan_delays_with_progress(design, template, max_delay, plant, offset, realized, &|_| {})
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
    offset: i64,
    realized: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<DelayScan, SuiteError> {
    // Each delay is its own controller and eigenvalue problems: solved in parallel, the
    // results (and the first error) kept in delay order.
    let per_delay: Vec<Result<Radii, SuiteError>> = (0..=max_delay)
        .into_par_iter()
        .map(|delay_steps| {
            let radii = radii_at(design, Law { delay_steps, ..template }, plant, offset, realized);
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
fn radii_at(design: &Design, law: Law, plant: &TruePlant, offset: i64, realized: bool) -> Result<Radii, SuiteError> {
    let Some(actual) = true_delay(law, offset) else { return Ok((None, None)) };
    if !design.hardware.is_ideal() {
        // The built loop reports the law's radius only.
        let Some((phi, _)) = true_loop(design, law, plant, offset)? else { unreachable!("delay checked") };
        return Ok((Some(spectral_radius(&phi)), None));
    }
    // The paper's loop ([`true_loop`]), with one controller for both realizations.
    let c = design.controller(law)?;
    let radius = |r: Realization| spectral_radius(&r.close(&plant.discrete, actual).0);
    let implemented = (realized && law.effective_predictor().is_some()).then(|| radius(c.implementation_realization()));
    Ok((Some(radius(c.realization())), implemented))
}
