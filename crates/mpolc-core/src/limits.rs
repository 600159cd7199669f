//! The checks and limits of every value a front end hands to the core — a study file, a
//! command-line flag or a Python argument — kept here once, so that the CLI and Python
//! refuse the same inputs with the same message. A front end only names the value (the
//! config key or the argument) in front of the message: `control.delays[2]: …` in a study
//! file, `delay_steps: …` in Python.

use thiserror::Error;

/// Largest delay accepted, in control steps. The predictor is built from L matrix powers,
/// the delay line holds L forces, and stability is decided from the eigenvalues of a
/// closed-loop matrix of size about 4n + L·n_c, so a delay of 10⁶ steps would take hours
/// before the first step; 1000 steps is 10 s at the paper's Δt = 0.01 s.
pub const MAX_DELAY_STEPS: usize = 1_000;

/// Why an input value was refused. The message does not name the value; see
/// [`Invalid`] for the message with the name in front.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum InputError {
    /// A delay outside 0…[`MAX_DELAY_STEPS`].
    #[error("must be a whole number of steps from 0 to {MAX_DELAY_STEPS}, got {value}")]
    Delay {
        /// The value given (steps).
        value: i64,
    },
    /// A time step (Δt of the control loop or of a record) that is not positive and finite.
    #[error("must be a positive finite number of seconds, got {}", number(*.value))]
    TimeStep {
        /// The value given (s).
        value: f64,
    },
    /// A factor (a record's scale) that is NaN or infinite.
    #[error("must be a finite number, got {value}")]
    NotFinite {
        /// The value given.
        value: f64,
    },
    /// A series of numbers with a NaN or infinite entry.
    #[error("entry {index} is not finite ({value})")]
    NonFiniteEntry {
        /// 0-based position.
        index: usize,
        /// The entry.
        value: f64,
    },
    /// A record with no samples.
    #[error("no acceleration samples")]
    NoSamples,
    /// A record that would be resampled to more than [`crate::limits::MAX_STEPS`] steps.
    #[error(
        "{} s would resample {samples} samples of {} s to {steps} steps; at most {} are simulated",
        number(*.dt), number(*.dt_record), crate::limits::MAX_STEPS
    )]
    TooManySteps {
        /// The control step (s).
        dt: f64,
        /// Samples of the record.
        samples: usize,
        /// Its sample interval (s).
        dt_record: f64,
        /// Steps it would take.
        steps: usize,
    },
    /// A frequency (Hz) that is zero, negative or not a number, where a positive one is needed.
    #[error("must be a positive number of Hz, got {}", number(*.value))]
    NotPositiveFrequency {
        /// The value given (Hz).
        value: f64,
    },
    /// A frequency above the Nyquist frequency 1/(2Δt) of a loop sampled every Δt.
    #[error(
        "{} Hz is above the Nyquist frequency 1/(2·dt) = {} Hz of {dt_key} = {} s; a sampled loop's response \
         above it only mirrors the response below",
        number(*.value), number(*.nyquist), number(*.dt)
    )]
    AboveNyquist {
        /// The frequency given (Hz; its magnitude, for a negative one).
        value: f64,
        /// 1/(2Δt) (Hz).
        nyquist: f64,
        /// The loop's step Δt (s).
        dt: f64,
        /// The name of Δt where the user gave it (`control.dt` in a study file, `dt` in Python).
        dt_key: &'static str,
    },
}

/// An [`InputError`] with the name of the value it is about (a config key path or a Python
/// argument).
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{key}: {error}")]
pub struct Invalid {
    /// The value's name, e.g. `control.dt` or `dt_record`.
    pub key: String,
    /// What is wrong with it.
    pub error: InputError,
}

impl InputError {
    /// This error about the value named `key`.
    pub fn at(self, key: impl Into<String>) -> Invalid {
        Invalid { key: key.into(), error: self }
    }
}

/// A number for a message the way Python prints it: exponent notation when very large or
/// very small (Rust's `{}` would write out all 300 digits of 1e300).
pub fn number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e16).contains(&x.abs()) { format!("{x:e}") } else { format!("{x}") }
}

/// A delay L (steps) as given, checked against 0…[`MAX_DELAY_STEPS`].
///
/// # Errors
/// [`InputError::Delay`] outside that range.
pub fn delay(value: i64) -> Result<usize, InputError> {
    usize::try_from(value).ok().filter(|&l| l <= MAX_DELAY_STEPS).ok_or(InputError::Delay { value })
}

/// A time step Δt (s): positive and finite.
///
/// # Errors
/// [`InputError::TimeStep`] otherwise.
pub fn time_step(value: f64) -> Result<f64, InputError> {
    if value.is_finite() && value > 0.0 { Ok(value) } else { Err(InputError::TimeStep { value }) }
}

/// A finite factor (a record's scale).
///
/// # Errors
/// [`InputError::NotFinite`] otherwise.
pub fn finite(value: f64) -> Result<f64, InputError> {
    if value.is_finite() { Ok(value) } else { Err(InputError::NotFinite { value }) }
}

/// A series of numbers (a state, a frequency grid) with every entry finite.
///
/// # Errors
/// [`InputError::NonFiniteEntry`] naming the first bad entry.
pub fn finite_entries(values: &[f64]) -> Result<(), InputError> {
    // A block at a time with no early exit inside it, which vectorises (a record of 10⁶
    // samples is checked on every call of Python's `simulate`); the first bad entry is then
    // looked for in the block that has one.
    const BLOCK: usize = 64;
    for (b, block) in values.chunks(BLOCK).enumerate() {
        if !block.iter().fold(true, |finite, x| finite & x.is_finite()) {
            let index = b * BLOCK + block.iter().position(|x| !x.is_finite()).expect("a non-finite entry");
            return Err(InputError::NonFiniteEntry { index, value: values[index] });
        }
    }
    Ok(())
}

/// Ground-acceleration samples: at least one, all finite.
///
/// # Errors
/// [`InputError::NoSamples`], or [`InputError::NonFiniteEntry`] naming the first bad entry.
pub fn samples(values: &[f64]) -> Result<(), InputError> {
    if values.is_empty() {
        return Err(InputError::NoSamples);
    }
    finite_entries(values)
}

/// Number of control steps of `samples` record samples at `dt_record` (s) resampled to `dt`
/// (s), [`crate::limits::resampled_len`], checked against [`crate::limits::MAX_STEPS`].
///
/// # Errors
/// [`InputError::TooManySteps`] above the limit (a control step absurdly short for the
/// record), rather than trying to allocate it.
pub fn resampled_steps(samples: usize, dt_record: f64, dt: f64) -> Result<usize, InputError> {
    let steps = crate::limits::resampled_len(samples, dt_record, dt);
    if steps > crate::limits::MAX_STEPS {
        return Err(InputError::TooManySteps { dt, samples, dt_record, steps });
    }
    Ok(steps)
}

/// Most control steps one record may be resampled to (10⁸).
pub const MAX_STEPS: usize = 100_000_000;

/// Number of control steps t = k·dt, k = 0, 1, … with t ≤ the last sample time of a record
/// of `len` samples at `dt_record` (a 1e-9 relative slack keeps the last sample when the
/// grids meet).
pub fn resampled_len(len: usize, dt_record: f64, dt: f64) -> usize {
    if len == 0 {
        return 0;
    }
    let last_time = (len - 1) as f64 * dt_record;
    // `as` saturates for absurd ratios; callers compare the result with their limits.
    (((last_time / dt) * (1.0 + 1e-12) + 1e-9).floor() as usize).saturating_add(1)
}

/// Default top of a frequency grid (Hz): above the modes of the paper's structure
/// (2.2–11.5 Hz).
pub const DEFAULT_MAX_HZ: f64 = 25.0;

/// The Nyquist frequency 1/(2Δt) (Hz) of a loop sampled every `dt` (s), and the bound the
/// rule applies: 4 ulps above it, for the rounding of 0.5/Δt, so that a top typed as the
/// Nyquist frequency (50 Hz at Δt = 0.01 s) is accepted.
fn nyquist_bound(dt: f64) -> (f64, f64) {
    let nyquist = 0.5 / dt;
    (nyquist, nyquist * (1.0 + 4.0 * f64::EPSILON))
}

/// The top (Hz) of a frequency grid from 0 for a loop sampled every `dt` (s, a valid
/// [`time_step`]; `dt_key` names it in messages): `max_hz` if given, else [`DEFAULT_MAX_HZ`],
/// or the Nyquist frequency 1/(2Δt) if that is lower. A sampled loop's response
/// H(e^{iωΔt}) is periodic in f with period 1/Δt and |H| is even in f, so above the Nyquist
/// frequency it only mirrors the response below, and a grid that reaches beyond is refused.
///
/// # Errors
/// [`InputError::NotPositiveFrequency`] for a `max_hz` that is not a positive finite number,
/// [`InputError::AboveNyquist`] for one above 1/(2Δt) (beyond a margin of 4 ulps).
pub fn grid_top(max_hz: Option<f64>, dt: f64, dt_key: &'static str) -> Result<f64, InputError> {
    let (nyquist, bound) = nyquist_bound(dt);
    match max_hz {
        None => Ok(DEFAULT_MAX_HZ.min(nyquist)),
        Some(value) if !(value.is_finite() && value > 0.0) => Err(InputError::NotPositiveFrequency { value }),
        Some(value) if value > bound => Err(InputError::AboveNyquist { value, nyquist, dt, dt_key }),
        Some(value) => Ok(value),
    }
}

/// Checks that every frequency of `grid` (Hz, finite: see [`finite_entries`]) is at most the
/// Nyquist frequency 1/(2Δt) in magnitude, for a loop sampled every `dt` (s, a valid
/// [`time_step`]; `dt_key` names it in messages): the rule of [`grid_top`] for a grid given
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
