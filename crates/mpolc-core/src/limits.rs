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
    /// A record that would be resampled to more than [`crate::record::MAX_STEPS`] steps.
    #[error(
        "{} s would resample {samples} samples of {} s to {steps} steps; at most {} are simulated",
        number(*.dt), number(*.dt_record), crate::record::MAX_STEPS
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
/// (s), [`crate::record::resampled_len`], checked against [`crate::record::MAX_STEPS`].
///
/// # Errors
/// [`InputError::TooManySteps`] above the limit (a control step absurdly short for the
/// record), rather than trying to allocate it.
pub fn resampled_steps(samples: usize, dt_record: f64, dt: f64) -> Result<usize, InputError> {
    let steps = crate::record::resampled_len(samples, dt_record, dt);
    if steps > crate::record::MAX_STEPS {
        return Err(InputError::TooManySteps { dt, samples, dt_record, steps });
    }
    Ok(steps)
}

// ---------------------------------------------------------------------------------------
// Bounded work (issue 31 §3): sizes and amounts of work checked before anything is
// allocated or started, each with a cap measured on the reference 2-core machine.

/// Most storeys of a shear building ([`crate::building::ShearBuilding`]). The dense n×n
/// matrices, the 2n-state Riccati designs and the eigenvalue problems of the loops grow as
/// n² in memory and n³ in time: `mpolc run` of `configs/tall50.toml` with 200 equal storeys
/// took 8 CPU-seconds (14 laws, El Centro), 100 storeys 1.8; 100 000 storeys would need
/// 80 GB for one matrix.
pub const MAX_STOREYS: usize = 200;

/// Most control-weight factors of a `[sweep]` (`count`): each factor is a Riccati design per
/// algorithm, all held at once, so the list is refused before it is made.
pub const MAX_SWEEP_FACTORS: usize = 1_000;

/// Default cap on the runs of a sweep (`mpolc sweep`, Python `simulate_many`): a run of the
/// bundled records (about 2600 steps) at L ≤ 40 took 0.5 CPU-ms in `configs/sweep.toml`
/// (6318 runs, 3.2 CPU-s), so a million runs is about 10 CPU-minutes, several minutes on 2
/// cores; longer records and longer delays cost more per run. Raised with `--max-runs N` /
/// `max_runs=N` up to [`MAX_RUNS_CEILING`].
pub const DEFAULT_MAX_RUNS: u64 = 1_000_000;

/// Largest cap a caller may set: every run's row is held until the sweep ends (about 200
/// bytes each, 2 GB at this count).
pub const MAX_RUNS_CEILING: u64 = 10_000_000;

/// Largest delay of a stability scan (`mpolc stability --max-delay`, Python
/// `critical_delay(max_delay=…)`). Each delay L is an eigenvalue problem of order about
/// 2n + L·n_c, so a scan over L = 0…max costs about max⁴: the six laws of Table 1
/// (`configs/paper.toml` with both predictors, `--format json`) took 18 CPU-s up to 250
/// and 38 up to 300, and the four laws up to 400 took 40 (up to 1000: 791 s).
pub const MAX_SCAN_DELAY: usize = 300;

/// Why an amount of work was refused before it started. The message does not name the
/// value; see [`WorkError::at`] for the message with the name in front.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum WorkError {
    /// A shear building with more than [`MAX_STOREYS`] storeys.
    #[error("{storeys} storeys is more than the {MAX_STOREYS} supported")]
    Storeys {
        /// The number of storeys asked for.
        storeys: usize,
    },
    /// A `[sweep]` with more than [`MAX_SWEEP_FACTORS`] control-weight factors.
    #[error("{count} factors is more than the {MAX_SWEEP_FACTORS} supported")]
    Factors {
        /// The count asked for.
        count: usize,
    },
    /// A sweep with more runs than its cap.
    #[error("the sweep would make {runs} runs, more than the cap of {cap}; raise the cap to run it")]
    Runs {
        /// Runs planned.
        runs: u64,
        /// The cap in force.
        cap: u64,
    },
    /// A cap on the runs above [`MAX_RUNS_CEILING`], or zero.
    #[error("must be from 1 to {MAX_RUNS_CEILING} runs, got {cap}")]
    RunsCap {
        /// The cap asked for.
        cap: i64,
    },
    /// A stability scan beyond [`MAX_SCAN_DELAY`].
    #[error(
        "must be from 0 to {MAX_SCAN_DELAY} steps for a stability scan (its cost grows as the fourth power of the \
         delay), got {value}"
    )]
    ScanDelay {
        /// The largest delay asked for (steps).
        value: i64,
    },
}

/// A [`WorkError`] with the name of the value it is about (a config key, a flag or a Python
/// argument).
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{key}: {error}")]
pub struct Refused {
    /// The value's name, e.g. `sweep.control-weight-factor.count` or `--max-runs`.
    pub key: String,
    /// Why.
    pub error: WorkError,
}

impl WorkError {
    /// This refusal about the value named `key`.
    pub fn at(self, key: impl Into<String>) -> Refused {
        Refused { key: key.into(), error: self }
    }
}

/// A number of storeys n, checked against 1…[`MAX_STOREYS`] (0 is the building module's
/// own error).
///
/// # Errors
/// [`WorkError::Storeys`] above the cap.
pub fn storeys(storeys: usize) -> Result<usize, WorkError> {
    if storeys > MAX_STOREYS { Err(WorkError::Storeys { storeys }) } else { Ok(storeys) }
}

/// The `count` of a sweep's control-weight factors, checked against [`MAX_SWEEP_FACTORS`].
///
/// # Errors
/// [`WorkError::Factors`] above the cap.
pub fn sweep_factors(count: usize) -> Result<usize, WorkError> {
    if count > MAX_SWEEP_FACTORS { Err(WorkError::Factors { count }) } else { Ok(count) }
}

/// The cap on a sweep's runs: `requested` (`--max-runs` / `max_runs`) or
/// [`DEFAULT_MAX_RUNS`].
///
/// # Errors
/// [`WorkError::RunsCap`] for 0 or above [`MAX_RUNS_CEILING`].
pub fn runs_cap(requested: Option<i64>) -> Result<u64, WorkError> {
    match requested {
        None => Ok(DEFAULT_MAX_RUNS),
        Some(cap) => {
            u64::try_from(cap).ok().filter(|c| (1..=MAX_RUNS_CEILING).contains(c)).ok_or(WorkError::RunsCap { cap })
        }
    }
}

/// `runs` planned runs of a sweep against `cap` (from [`runs_cap`]), before any of them starts.
///
/// # Errors
/// [`WorkError::Runs`] above the cap.
pub fn sweep_runs(runs: u64, cap: u64) -> Result<u64, WorkError> {
    if runs > cap { Err(WorkError::Runs { runs, cap }) } else { Ok(runs) }
}

/// The largest delay L (steps) of a stability scan, checked against 0…[`MAX_SCAN_DELAY`].
///
/// # Errors
/// [`WorkError::ScanDelay`] outside that range.
pub fn scan_delay(value: i64) -> Result<usize, WorkError> {
    usize::try_from(value).ok().filter(|&l| l <= MAX_SCAN_DELAY).ok_or(WorkError::ScanDelay { value })
}
