//! Stability against the delay the loop really has (issue 26 §2): the spectral radius of a
//! law's loop when the plant's delay τ_true differs from the design delay the law was built
//! for, and the intervals of τ_true over which that loop is stable.
//!
//! The law is the loop's controller as built ([`LoopController`]: on the measured state,
//! or on its Kalman filter's estimate), fixed by the design delay; the plant with
//! τ_true = (L + μ)Δt is exact (the structure with its actuator lags): the computed forces
//! reach it L steps later, through the fractional input of [`crate::structure::delay`]. The
//! loop is then one LTI system ([`LoopController::closed_loop`]) whose spectral radius
//! decides stability exactly (the unsaturated loop with a force limit). Stability is
//! not monotone in τ_true (a predictor designed for 30 ms can be unstable at 10 ms and
//! stable again at 25 ms), so the stable set is a union of intervals: found on a grid, each
//! boundary then located by bisection on the exact loop to a tolerance in seconds.
//!
//! [`TrueLagLoop`] does the same over the time constant of an actuator lag the law does not
//! know (τ ḟ = u − f on every actuator), the law at its design delay, on the loop as built
//! (with its sensors and filter).

use rayon::prelude::*;
use thiserror::Error;

use crate::control::controller::Delay;
use crate::devices::actuator::Actuators;
use crate::devices::assembly::{Hardware, LoopController, TruePlant};
use crate::limits::{DelayError, InputError};
use crate::numerics::eigen::spectral_radius;
use crate::numerics::expm::DiscretizeError;
use crate::structure::model::Model;

/// Why a margin could not be computed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MarginError {
    /// A true delay out of range.
    #[error("true delay: {0}")]
    Delay(#[from] DelayError),
    /// The plant with a fraction of a step could not be sampled.
    #[error(transparent)]
    Discretize(#[from] DiscretizeError),
    /// An actuator lag out of range.
    #[error("true actuator lag: {0}")]
    Lag(InputError),
}

/// ρ over a grid of true delays (or lags) and the stable intervals ([`TrueDelayLoop::scan`],
/// [`TrueLagLoop::scan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TrueDelayScan {
    /// ρ at each grid point.
    pub rho: Vec<f64>,
    /// The intervals [lo, hi] (s) over which the loop is stable, in increasing order.
    pub stable: Vec<[f64; 2]>,
}

/// A law's loop as built on one structure as a function of the true delay.
pub struct TrueDelayLoop<'a> {
    controller: &'a LoopController,
    plant: &'a TruePlant,
}

impl<'a> TrueDelayLoop<'a> {
    /// `controller` (its law, and its filter when it reads sensors) on `plant` (the
    /// structure with its lags and sensors, [`TruePlant::new`]; [`TruePlant::ideal`] for the
    /// paper's loop).
    pub fn new(controller: &'a LoopController, plant: &'a TruePlant) -> Self {
        Self { controller, plant }
    }

    /// ρ of the loop whose computed forces reach the plant `true_delay` after the sensors
    /// they are computed from were read ([`LoopController::closed_loop`]).
    ///
    /// # Errors
    /// [`MarginError::Discretize`] if the fractional plant cannot be sampled.
    pub fn spectral_radius(&self, true_delay: Delay) -> Result<f64, MarginError> {
        Ok(spectral_radius(&self.controller.closed_loop(self.plant, true_delay)?.0))
    }

    /// ρ at a true delay of `seconds` (s).
    ///
    /// # Errors
    /// [`MarginError::Delay`] for a delay that is negative or too long, else as
    /// [`TrueDelayLoop::spectral_radius`].
    pub fn spectral_radius_at(&self, seconds: f64) -> Result<f64, MarginError> {
        self.spectral_radius(Delay::from_seconds(seconds, self.plant.discrete.dt)?)
    }

    /// ρ on `grid_s` and the intervals [lo, hi] (s) of true delay within its span over which
    /// the loop is stable (ρ < 1), in increasing order: stability is evaluated on `grid_s`
    /// (increasing, s) and each change between neighbours located by bisection to within
    /// `tolerance_s` (s) — the bound returned is the stable side's. An interval narrower than
    /// the grid's spacing between two unstable points is not seen: choose the grid finer than
    /// the features sought. An end of the grid that is stable bounds its interval.
    ///
    /// Cost: one eigenvalue problem per grid point and about log₂(spacing / tolerance) per
    /// boundary.
    ///
    /// # Errors
    /// As [`TrueDelayLoop::spectral_radius_at`].
    ///
    /// # Panics
    /// If `grid_s` is not increasing or `tolerance_s` is not positive.
    pub fn scan(&self, grid_s: &[f64], tolerance_s: f64) -> Result<TrueDelayScan, MarginError> {
        stable_intervals(grid_s, tolerance_s, |t| self.spectral_radius_at(t))
    }
}

/// ρ on `grid` (increasing) of a loop with one parameter, and the intervals of it over which
/// the loop is stable (ρ < 1), each change between neighbours bisected to `tolerance`
/// ([`TrueDelayLoop::scan`], [`TrueLagLoop::scan`]).
///
/// # Panics
/// If `grid` is not increasing or `tolerance` is not positive.
fn stable_intervals(
    grid: &[f64],
    tolerance: f64,
    rho_at: impl Fn(f64) -> Result<f64, MarginError> + Sync,
) -> Result<TrueDelayScan, MarginError> {
    assert!(tolerance > 0.0, "a positive tolerance");
    assert!(grid.windows(2).all(|w| w[0] < w[1]), "an increasing grid");
    let stable = |t: f64| -> Result<bool, MarginError> { Ok(rho_at(t)? < 1.0) };
    // Each grid point is its own eigenvalue problem: solved in parallel, the first error in
    // grid order kept (as a sequential scan would report it).
    let rho: Vec<Result<f64, MarginError>> = grid.par_iter().map(|&t| rho_at(t)).collect();
    let rho = rho.into_iter().collect::<Result<Vec<_>, _>>()?;
    let flags: Vec<bool> = rho.iter().map(|&r| r < 1.0).collect();
    // The boundary between a and b (stable(a) != stable(b)), on the stable side.
    let boundary = |mut a: f64, mut b: f64| -> Result<f64, MarginError> {
        let a_stable = stable(a)?;
        // At most 200 halvings: a span of 10³ reaches 10⁻⁵⁷ long before.
        for _ in 0..200 {
            if (b - a).abs() <= tolerance {
                break;
            }
            let mid = 0.5 * (a + b);
            if stable(mid)? == a_stable {
                a = mid;
            } else {
                b = mid;
            }
        }
        Ok(if a_stable { a } else { b })
    };
    let mut intervals = Vec::new();
    let mut open: Option<f64> = flags.first().copied().unwrap_or(false).then(|| grid[0]);
    for (i, w) in flags.windows(2).enumerate() {
        match (w[0], w[1]) {
            (false, true) => open = Some(boundary(grid[i], grid[i + 1])?),
            (true, false) => {
                let lo = open.take().expect("an interval is open while stable");
                intervals.push([lo, boundary(grid[i], grid[i + 1])?]);
            }
            _ => {}
        }
    }
    if let Some(lo) = open {
        intervals.push([lo, *grid.last().expect("a stable grid point")]);
    }
    Ok(TrueDelayScan { rho, stable: intervals })
}

/// A law's loop as built on one structure as a function of an actuator lag the law does not
/// know: every actuator delivers f with τ ḟ = u − f ([`crate::devices::actuator`]), in place
/// of the lags `hardware` gives; the law reads the state exactly or through `hardware`'s
/// sensors and filter, and its forces reach the plant after its design delay. With a force
/// limit it is the unsaturated loop (as [`LoopController::closed_loop`]).
pub struct TrueLagLoop<'a> {
    controller: &'a LoopController,
    model: &'a Model,
    hardware: &'a Hardware,
    dt: f64,
}

impl<'a> TrueLagLoop<'a> {
    /// `controller` (designed without the lag, at its design delay) on `model` with
    /// `hardware`'s sensors, at step `dt` (s).
    pub fn new(controller: &'a LoopController, model: &'a Model, hardware: &'a Hardware, dt: f64) -> Self {
        Self { controller, model, hardware, dt }
    }

    /// ρ of the loop when every actuator lags by the time constant `tau` (s; 0: no lag).
    ///
    /// # Errors
    /// [`MarginError::Lag`] for a time constant out of range, [`MarginError::Discretize`]
    /// if the plant cannot be sampled.
    pub fn spectral_radius_at(&self, tau: f64) -> Result<f64, MarginError> {
        crate::limits::lag_time_constant(tau, self.dt).map_err(MarginError::Lag)?;
        let actuators =
            Actuators { time_constant_s: vec![tau; self.model.actuators()], ..self.hardware.actuators.clone() };
        let hardware = Hardware { sensors: self.hardware.sensors.clone(), actuators };
        let plant = TruePlant::new(self.model, &hardware, self.dt)?;
        Ok(spectral_radius(&self.controller.closed_loop(&plant, self.controller.law().delay)?.0))
    }

    /// ρ on `grid_s` (time constants, s, increasing) and the intervals of lag over which
    /// the loop is stable, boundaries bisected to `tolerance_s` (s).
    ///
    /// # Errors
    /// As [`TrueLagLoop::spectral_radius_at`].
    pub fn scan(&self, grid_s: &[f64], tolerance_s: f64) -> Result<TrueDelayScan, MarginError> {
        stable_intervals(grid_s, tolerance_s, |t| self.spectral_radius_at(t))
    }
}
