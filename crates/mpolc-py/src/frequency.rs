//! Frequency responses and delay scans of closed loops: `mpolc.frequency_response` (as
//! `mpolc frf`) and `mpolc.critical_delay` (as `mpolc stability`).

use mpolc_core::analysis::frequency::{linear_grid, response};
use mpolc_core::control::controller::Delay;
use mpolc_core::devices::assembly::TruePlant;
use mpolc_core::limits;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::study::config::{TrueDelay, Weights};
use mpolc_core::study::scans::{delay_margins, lag_margin as lag_margin_of, scan_delays};
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::control::{PyController, design, loop_hardware, state_weight};
use crate::convert::{matrix_or_scalar, to_numpy1, vector};
use crate::errors::Result;
use crate::estimator::PyEstimator;
use crate::law::law;
use crate::model::PyModel;

/// What `frequency_response` returns: frequencies (Hz), |H| (s²) and the loop's ρ.
type Response<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, f64);

/// Frequency response of the top-floor displacement to ground acceleration, |H(e^{iωΔt})|
/// (s² = m per m/s²), of `model` discretised with step `dt`: uncontrolled, or in closed loop
/// with `controller` (plant, delay line and predictor as one linear system, as in
/// `mpolc frf`). The controller may have been designed for another model of the same size
/// (model mismatch). Releases the GIL.
///
/// Args:
///     model: the true structure.
///     dt: control step (s); with a controller it must be the controller's.
///     frequencies_hz: the frequencies (Hz, 1-D), none above the Nyquist frequency 1/(2·dt)
///         in magnitude (above it a sampled loop's response only mirrors the response
///         below); default 2001 points from 0 to twice the model's highest natural frequency, or to
///         1/(2·dt) if that is lower (as `mpolc frf`).
///     controller: a `Controller`, or None.
///
/// Returns:
///     (frequencies_hz, magnitude, spectral_radius): new arrays and the loop's ρ (above 1
///     the loop is unstable and |H| is not a steady state).
///
/// Raises:
///     MpolcError: bad dt, non-finite frequencies or one above the Nyquist frequency, a
///         controller of another dt.
///     ShapeError: a controller of another size than the model.
#[pyfunction]
#[pyo3(signature = (model, dt, frequencies_hz = None, controller = None))]
pub(crate) fn frequency_response<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    dt: f64,
    frequencies_hz: Option<&Bound<'py, PyAny>>,
    controller: Option<PyRef<'py, PyController>>,
) -> Result<Response<'py>> {
    let dt = limits::time_step(dt).map_err(|e| e.at("dt"))?;
    let grid = match frequencies_hz {
        Some(f) => vector(f, "frequencies_hz")?,
        None => {
            let top_mode = model.model()?.modes().iter().map(|m| m.frequency_hz).fold(f64::NAN, f64::max);
            let top = limits::grid_top(None, top_mode, dt, "dt").map_err(|e| e.at("frequencies_hz"))?;
            linear_grid(0.0, top, 2001)
        }
    };
    limits::finite_entries(&grid).map_err(|e| e.at("frequencies_hz"))?;
    limits::below_nyquist(&grid, dt, "dt").map_err(|e| e.at("frequencies_hz"))?;
    if let Some(c) = &controller {
        c.check_fits(model.model()?, dt)?;
    }
    let (phi, gamma) = match &controller {
        Some(c) => c.loop_on(py, model.model()?, dt)?,
        None => {
            let plant = discretize(&model.model()?.state_space(), dt)?;
            (plant.a, plant.e)
        }
    };
    let top = model.model()?.dofs() - 1;
    let response = py.detach(|| response(&phi, &gamma, top, dt, &grid))?;
    Ok((to_numpy1(py, &grid), to_numpy1(py, &response.magnitude), response.spectral_radius))
}

/// Closed-loop spectral radius for delays L = 0…`max_delay` of one law family on its design
/// model, and the critical delay: the smallest L whose loop is unstable (ρ ≥ 1), as
/// `mpolc stability`. L = 0 is the ideal law. With an estimator or actuator lags, the loop
/// as built (as `Controller(..., estimator=, force_limit=, actuator_time_constant=)` builds
/// it; force limits left out: the unsaturated loop). Releases the GIL.
///
/// Args:
///     model: the structure. dt: control step (s). algorithm, compensation, predictor,
///     state_weight, control_weight, estimator, force_limit, actuator_time_constant: as for
///     `Controller`. max_delay: largest L checked, 0…300 (each L is an eigenvalue problem
///     of order about L, so the scan costs about max_delay⁴).
///
/// Returns:
///     (critical_delay or None if stable up to max_delay, spectral radii for L = 0…max_delay).
///
/// Raises:
///     MpolcError and subclasses: as for `Controller`.
#[pyfunction]
#[pyo3(signature = (
    model, dt, *, algorithm = "olc", compensation = "none", predictor = "trapezoid", state_weight = None,
    control_weight, max_delay = 60, estimator = None, force_limit = None, actuator_time_constant = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn critical_delay<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    dt: f64,
    algorithm: &str,
    compensation: &str,
    predictor: &str,
    state_weight: Option<&Bound<'py, PyAny>>,
    control_weight: &Bound<'py, PyAny>,
    max_delay: i64,
    estimator: Option<PyRef<'py, PyEstimator>>,
    force_limit: Option<&Bound<'py, PyAny>>,
    actuator_time_constant: Option<&Bound<'py, PyAny>>,
) -> Result<(Option<usize>, Bound<'py, PyArray1<f64>>)> {
    let template = law(algorithm, Delay::ZERO, compensation, predictor)?;
    let max_delay = limits::scan_delay(max_delay).map_err(|e| e.at("max_delay"))?;
    let q = self::state_weight(model.model()?, state_weight)?;
    let r = matrix_or_scalar(control_weight, "control_weight")?;
    // The loop as `Controller` builds it from the same arguments.
    let structure = model.model()?;
    let (hardware, filter) = loop_hardware(structure, dt, estimator.as_deref(), force_limit, actuator_time_constant)?;
    let design =
        design(py, structure, dt, template.algorithm, &Weights { q, r })?.with_hardware(structure, hardware, filter);
    let scan = py.detach(|| {
        let plant = TruePlant::new_or_reuse(structure, &design.hardware, dt, structure, &design.discrete)?;
        Ok::<_, crate::errors::Error>(scan_delays(&design, template, max_delay, &plant, TrueDelay::Offset(0), false)?)
    })?;
    // No true delay is negative without an offset: every L has its radius.
    let radii: Vec<f64> = scan.spectral_radius.into_iter().flatten().collect();
    Ok((scan.critical_delay, to_numpy1(py, &radii)))
}

/// What `delay_margin` (`lag_margin`) returns: the stable intervals (s), the true delays
/// (lags, s) and ρ.
type Margin<'py> = (Vec<(f64, f64)>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The intervals of true delay over which `controller`'s loop on `model` is stable, as
/// `mpolc stability --true-delay`: the law is fixed by its design delay, the plant has the
/// true delay exactly (fractions of a step included); ρ is evaluated on `true_delays_s`
/// and each boundary located by bisection to 1 µs. Stability is not monotone in the true
/// delay, hence several intervals. The loop as built: with the controller's estimator (the
/// sensors read at t_k, the filter fixed by its design), its actuator lags as part of the
/// plant that is delayed, and force limits left out (the unsaturated loop). Releases the GIL.
///
/// Args:
///     model: the true structure (the design model, or another of the same size).
///     dt: control step (s), the controller's.
///     controller: a `Controller`.
///     true_delays_s: increasing true delays (s, 1-D, at most 2000); default from 0 to
///         max(3 × the design delay, 0.1 s) in steps of 0.5 ms (coarser if that is more
///         than 2000 points).
///
/// Returns:
///     (intervals, true_delays_s, rho): the stable intervals [(lo, hi), …] (s), and the
///     grid with ρ at each of its points (new arrays).
///
/// Raises:
///     MpolcError: a controller of another dt, true delays that are negative, too long,
///         not increasing or too many.
///     ShapeError: a controller of another size than the model.
#[pyfunction]
#[pyo3(signature = (model, dt, controller, true_delays_s = None))]
pub(crate) fn delay_margin<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    dt: f64,
    controller: PyRef<'py, PyController>,
    true_delays_s: Option<&Bound<'py, PyAny>>,
) -> Result<Margin<'py>> {
    let dt = limits::time_step(dt).map_err(|e| e.at("dt"))?;
    controller.check_fits(model.model()?, dt)?;
    let law = controller.running.law();
    let grid = match true_delays_s {
        Some(t) => grid(t, "true_delays_s", |t| {
            Delay::from_seconds(t, dt).map(drop).map_err(|e| limits::InputError::from(e).at("true_delays_s"))
        })?,
        None => {
            let span = (3.0 * law.delay.seconds(dt)).max(0.1);
            let step = (span / (limits::MAX_DELAY_GRID_POINTS - 1) as f64).max(5e-4);
            (0..).map(|i| i as f64 * step).take_while(|&t| t <= span * (1.0 + 1e-12)).collect()
        }
    };
    let (design, design_model, structure) = (&controller.design, &controller.model, model.model()?);
    let mut margins = py.detach(|| -> Result<_> {
        let plant = TruePlant::new_or_reuse(structure, &design.hardware, dt, design_model, &design.discrete)?;
        Ok(delay_margins(design, &[law], &plant, &grid)?)
    })?;
    let m = margins.pop().expect("one law, one margin");
    Ok(margin(py, &m))
}

/// A core margin as Python gets it: (intervals, grid, ρ).
fn margin<'py>(py: Python<'py>, m: &mpolc_core::study::scans::Margin) -> Margin<'py> {
    let intervals = m.stable_s.iter().map(|&[lo, hi]| (lo, hi)).collect();
    (intervals, to_numpy1(py, &m.grid_s), to_numpy1(py, &m.rho))
}

/// `values` as an increasing grid of at most [`limits::MAX_DELAY_GRID_POINTS`], each point
/// passing `check`, errors naming `key`.
fn grid(
    values: &Bound<'_, PyAny>,
    key: &str,
    check: impl Fn(f64) -> std::result::Result<(), limits::Invalid>,
) -> Result<Vec<f64>> {
    let grid = vector(values, key)?;
    for &t in &grid {
        check(t)?;
    }
    if grid.len() > limits::MAX_DELAY_GRID_POINTS || grid.windows(2).any(|w| w[0] >= w[1]) {
        return Err(crate::errors::Error::value(format!(
            "{key}: must be increasing, at most {} points",
            limits::MAX_DELAY_GRID_POINTS
        )));
    }
    Ok(grid)
}

/// The intervals of the time constant of a first-order actuator lag τ ḟ = u − f (on every
/// actuator, unknown to the law) over which `controller`'s loop on `model` is stable, as
/// `mpolc stability --true-lag`: the loop as built — with the controller's sensors and
/// filter, unsaturated — at its design delay; ρ is evaluated on `lags_s` and each boundary
/// located by bisection to 1 µs. Releases the GIL.
///
/// Args:
///     model: the true structure (the design model, or another of the same size).
///     dt: control step (s), the controller's.
///     controller: a `Controller`.
///     lags_s: increasing time constants (s, 1-D, 0 = no lag, at most 2000); default 0 to
///         50 ms in steps of 0.25 ms.
///
/// Returns:
///     (intervals, lags_s, rho): the stable intervals [(lo, hi), …] (s), and the grid with
///     ρ at each of its points (new arrays).
///
/// Raises:
///     MpolcError: a controller of another dt; time constants that are negative, below
///         10⁻⁶ of the step, not increasing or too many.
///     ShapeError: a controller of another size than the model.
#[pyfunction]
#[pyo3(signature = (model, dt, controller, lags_s = None))]
pub(crate) fn lag_margin<'py>(
    py: Python<'py>,
    model: PyRef<'py, PyModel>,
    dt: f64,
    controller: PyRef<'py, PyController>,
    lags_s: Option<&Bound<'py, PyAny>>,
) -> Result<Margin<'py>> {
    let dt = limits::time_step(dt).map_err(|e| e.at("dt"))?;
    controller.check_fits(model.model()?, dt)?;
    let grid = match lags_s {
        Some(t) => grid(t, "lags_s", |t| limits::lag_time_constant(t, dt).map(drop).map_err(|e| e.at("lags_s")))?,
        None => (0..=200).map(|i| i as f64 * 2.5e-4).collect(),
    };
    let (running, design, model) = (&controller.running, &controller.design, model.model()?);
    let m = py.detach(|| lag_margin_of(running, design, model, &grid))?;
    Ok(margin(py, &m))
}
