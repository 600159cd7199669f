//! The frequency grids of sampled loops: nothing above the Nyquist frequency 1/(2Δt).

use super::InputError;

/// Default top of a frequency grid, as a multiple of the structure's highest natural
/// frequency: the resonances and the roll-off beyond them, without a figure whose right
/// half is empty (the paper's structure, 2.2–11.5 Hz: 23 Hz).
pub const MODE_SPAN: f64 = 2.0;

/// Default top of a frequency grid (Hz) for a structure without modes to go by.
pub const DEFAULT_MAX_HZ: f64 = 25.0;

/// The Nyquist frequency 1/(2Δt) (Hz) of a loop sampled every `dt` (s), and the bound the
/// rule applies: 4 ulps above it, for the rounding of 0.5/Δt, so that a top typed as the
/// Nyquist frequency (50 Hz at Δt = 0.01 s) is accepted.
fn nyquist_bound(dt: f64) -> (f64, f64) {
    let nyquist = 0.5 / dt;
    (nyquist, nyquist * (1.0 + 4.0 * f64::EPSILON))
}

/// The top (Hz) of a frequency grid from 0 for a loop sampled every `dt` (s, a valid
/// [`time_step`](crate::limits::time_step); `dt_key` names it in messages): `max_hz` if given, else [`MODE_SPAN`] ×
/// `highest_mode_hz` (the structure's highest natural frequency; [`DEFAULT_MAX_HZ`] if it
/// is not a positive finite number), or the Nyquist frequency 1/(2Δt) if that is lower. A sampled loop's response
/// H(e^{iωΔt}) is periodic in f with period 1/Δt and |H| is even in f, so above the Nyquist
/// frequency it only mirrors the response below, and a grid that reaches beyond is refused.
///
/// # Errors
/// [`InputError::NotPositiveFrequency`] for a `max_hz` that is not a positive finite number,
/// [`InputError::AboveNyquist`] for one above 1/(2Δt) (beyond a margin of 4 ulps).
pub fn grid_top(max_hz: Option<f64>, highest_mode_hz: f64, dt: f64, dt_key: &'static str) -> Result<f64, InputError> {
    let (nyquist, bound) = nyquist_bound(dt);
    let default =
        if highest_mode_hz.is_finite() && highest_mode_hz > 0.0 { MODE_SPAN * highest_mode_hz } else { DEFAULT_MAX_HZ };
    match max_hz {
        None => Ok(default.min(nyquist)),
        Some(value) if !(value.is_finite() && value > 0.0) => Err(InputError::NotPositiveFrequency { value }),
        Some(value) if value > bound => Err(InputError::AboveNyquist { value, nyquist, dt, dt_key }),
        Some(value) => Ok(value),
    }
}

/// Checks that every frequency of `grid` (Hz, finite: see [`finite_entries`](crate::limits::finite_entries)) is at most the
/// Nyquist frequency 1/(2Δt) in magnitude, for a loop sampled every `dt` (s, a valid
/// [`time_step`](crate::limits::time_step); `dt_key` names it in messages): the rule of [`grid_top`] for a grid given
/// entry by entry. Negative frequencies are checked by their magnitude (|H| is even in f).
///
/// # Errors
/// [`InputError::AboveNyquist`] with the grid's largest magnitude when that is beyond
/// 1/(2Δt) (and a margin of 4 ulps).
pub fn below_nyquist(grid: &[f64], dt: f64, dt_key: &'static str) -> Result<(), InputError> {
    let (nyquist, bound) = nyquist_bound(dt);
    let value = grid.iter().fold(0.0_f64, |top, f| top.max(f.abs()));
    if value > bound { Err(InputError::AboveNyquist { value, nyquist, dt, dt_key }) } else { Ok(()) }
}
