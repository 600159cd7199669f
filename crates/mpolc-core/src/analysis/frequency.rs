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

use crate::control::controller::{Delay, Law};
use crate::numerics::schur::{SchurError, SchurSystem, Workspace};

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
/// step `dt` (s), for the output x\[`output`\], and Φ's spectral radius. Units: output per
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
    /// The design delay: `delay_steps` in outputs (L, null when fractional) beside `delay_s`.
    #[serde(rename = "delay_steps", serialize_with = "crate::structure::delay::whole_or_null")]
    pub delay: Delay,
    /// The design delay τ (s).
    pub delay_s: f64,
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

/// The frequency response of one closed loop (Φ, Γ) at `output` (a state index) on `grid`
/// and at `modes_hz` (Hz), labelled by its `law` (`None`: uncontrolled).
///
/// # Errors
/// [`SchurError`] if the loop cannot be put in real Schur form.
pub fn curve(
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
        delay: law.map_or(Delay::ZERO, |l| l.delay),
        delay_s: law.map_or(0.0, |l| l.delay.seconds(dt)),
        compensation: law.map_or("none", |l| l.compensation.as_str()),
        predictor: law.and_then(|l| l.effective_predictor()).map(|p| p.as_str()),
        spectral_radius: system.spectral_radius(),
        peak_hz: grid.get(peak_index).copied().unwrap_or(f64::NAN),
        peak_magnitude,
        magnitude_at_modes: evaluate(&system, dt, modes_hz),
        magnitude,
    })
}
