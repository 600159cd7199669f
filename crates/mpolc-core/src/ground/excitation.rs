//! Random ground motion: the Kanai–Tajimi filter (optionally followed by the Clough–Penzien
//! high-pass filter) driven by white noise, and synthetic records sampled exactly from it.
//!
//! Kanai (1957), Tajimi (1960): the ground is a linear oscillator on bedrock shaken by white
//! noise w(t) of two-sided PSD s₀ (E[w(t) w(t+τ)] = 2π s₀ δ(τ), m²/s³):
//! ẍ_f + 2ζ_g ω_g ẋ_f + ω_g² x_f = w(t), and the ground acceleration is
//! a_g = −(2ζ_g ω_g ẋ_f + ω_g² x_f), of PSD s₀ (ω_g⁴ + 4ζ_g²ω_g²ω²) / ((ω_g² − ω²)² + 4ζ_g²ω_g²ω²).
//! Clough & Penzien (1975) pass a_g through ẍ_p + 2ζ_f ω_f ẋ_p + ω_f² x_p = a_g and take
//! ẍ_p = a_g − 2ζ_f ω_f ẋ_p − ω_f² x_p, which removes the unbounded low-frequency ground
//! displacement of the Kanai–Tajimi model. Either way a_g = H x of a filter state x with
//! ẋ = F x + G w, with no direct feed of w, so a_g is a smooth process sampled exactly.

use std::io::Write;

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::limits::MAX_STEPS;
use crate::numerics::linalg::{ConvergenceError, try_symmetric_eigen};
use crate::numerics::lyapunov::{self, LyapunovError};
pub use crate::numerics::random::SplitMix64;

/// Why a ground-motion model or a synthetic record was refused. `key` is the parameter as
/// named in configs (`omega-g`, `zeta-g`, `rms`, `s0`, `clough-penzien.omega-f`, …).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ExcitationError {
    /// A frequency, intensity or time that must be positive is not.
    #[error("{key}: must be a positive finite number, got {}", crate::limits::number(*.value))]
    NotPositive {
        /// Parameter name.
        key: &'static str,
        /// Value given.
        value: f64,
    },
    /// A time that must be zero or positive is not.
    #[error("{key}: must be a finite number ≥ 0, got {}", crate::limits::number(*.value))]
    Negative {
        /// Parameter name.
        key: &'static str,
        /// Value given.
        value: f64,
    },
    /// A damping ratio outside (0, 1].
    #[error("{key}: damping ratio must be in (0, 1], got {}", crate::limits::number(*.value))]
    Damping {
        /// Parameter name.
        key: &'static str,
        /// Value given.
        value: f64,
    },
    /// A value that is acceptable on its own but makes a number of the model or of the
    /// record overflow or vanish in f64 (e.g. `omega-g = 1e300`, whose ω_g² is infinite, or
    /// `rms = 1e-300`, whose s₀ is 0).
    #[error("{key}: {value:e} cannot be represented: {what}")]
    Unrepresentable {
        /// Parameter name.
        key: &'static str,
        /// Value given.
        value: f64,
        /// What overflowed or vanished.
        what: &'static str,
    },
    /// Both `rms` and `s0` were given.
    #[error("s0: give either rms or s0, not both")]
    BothIntensities,
    /// Neither `rms` nor `s0` was given.
    #[error("rms: missing; give rms (RMS ground acceleration, m/s²) or s0 (PSD of the white noise, m²/s³)")]
    NoIntensity,
    /// The envelope's rise, plateau and decay do not fit in the record.
    #[error("envelope: rise + plateau + decay = {total} s does not fit in the duration of {duration} s")]
    EnvelopeTooLong {
        /// rise + plateau + decay (s).
        total: f64,
        /// Record duration (s).
        duration: f64,
    },
    /// The record would have fewer than 2 or more than [`MAX_STEPS`] samples.
    #[error(
        "duration: {} s at dt = {} s gives {} samples; between 2 and {} are allowed",
        crate::limits::number(*.duration), crate::limits::number(*.dt), crate::limits::number(*.samples), MAX_STEPS
    )]
    Samples {
        /// Duration (s).
        duration: f64,
        /// Sample interval (s).
        dt: f64,
        /// Samples it would give.
        samples: f64,
    },
    /// The filter's covariance could not be computed (only for absurd parameters).
    #[error(transparent)]
    Lyapunov(#[from] LyapunovError),
    /// The factor of the sampled noise covariance could not be computed (its eigenvalues
    /// did not converge; only for absurd parameters).
    #[error("kanai-tajimi: noise covariance factor: {0}")]
    Factor(ConvergenceError),
}

impl ExcitationError {
    /// The parameter the error is about, as its message starts (`omega-g`, `s0`, `envelope`, …;
    /// `kanai-tajimi` for a failed covariance).
    pub fn key(&self) -> &'static str {
        match self {
            Self::NotPositive { key, .. }
            | Self::Negative { key, .. }
            | Self::Damping { key, .. }
            | Self::Unrepresentable { key, .. } => key,
            Self::BothIntensities => "s0",
            Self::NoIntensity => "rms",
            Self::EnvelopeTooLong { .. } => "envelope",
            Self::Samples { .. } => "duration",
            Self::Lyapunov(_) | Self::Factor(_) => "kanai-tajimi",
        }
    }

    /// The message without its leading key.
    pub fn message(&self) -> String {
        let full = self.to_string();
        full.strip_prefix(self.key()).and_then(|m| m.strip_prefix(": ")).map_or(full.clone(), str::to_owned)
    }
}

fn positive(key: &'static str, value: f64) -> Result<f64, ExcitationError> {
    if value.is_finite() && value > 0.0 { Ok(value) } else { Err(ExcitationError::NotPositive { key, value }) }
}

/// The range of s₀ (m²/s³) accepted. Every covariance of the stationary analysis is s₀ times
/// a covariance of unit intensity; keeping s₀ within 10^±100 keeps those products (and their
/// square roots, the RMS responses) normal f64 numbers for any structure whose unit-intensity
/// covariances are within 10^±100 too, and real ground motions have s₀ of order 10⁻⁴…1.
pub const S0_RANGE: std::ops::RangeInclusive<f64> = 1e-100..=1e100;

/// Largest frequency (ω_g, ω_f, rad/s) accepted: the filter holds ω² and the sampled filter
/// e^{FΔt}, which overflow long before ω = 1e150; 10⁶ rad/s is 160 kHz, far above any
/// ground motion.
pub const MAX_OMEGA: f64 = 1e6;

fn frequency(key: &'static str, value: f64) -> Result<f64, ExcitationError> {
    let value = positive(key, value)?;
    if value > MAX_OMEGA {
        return Err(ExcitationError::Unrepresentable {
            key,
            value,
            what: "frequencies above 1e6 rad/s are not modelled",
        });
    }
    Ok(value)
}

fn damping(key: &'static str, value: f64) -> Result<f64, ExcitationError> {
    if value.is_finite() && value > 0.0 && value <= 1.0 {
        Ok(value)
    } else {
        Err(ExcitationError::Damping { key, value })
    }
}

/// The Clough–Penzien second (high-pass) filter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CloughPenzien {
    /// ω_f (rad/s).
    pub omega_f: f64,
    /// ζ_f (dimensionless).
    pub zeta_f: f64,
}

/// A filter ẋ = F x + G w, a_g = H x, driven by white noise of intensity W = 2π s₀.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// F (n_f×n_f, 1/s): n_f = 2 (Kanai–Tajimi) or 4 (with Clough–Penzien).
    pub f: DMatrix<f64>,
    /// G (n_f×1): where w enters.
    pub g: DMatrix<f64>,
    /// H (1×n_f): a_g = H x (m/s²).
    pub h: DMatrix<f64>,
    /// W = 2π s₀ (m²/s³), the intensity of w: E[w(t) w(s)] = W δ(t − s).
    pub intensity: f64,
}

impl Filter {
    /// G W Gᵀ, the intensity of the noise on the state.
    pub fn state_noise(&self) -> DMatrix<f64> {
        &self.g * self.g.transpose() * self.intensity
    }
}

/// A Kanai–Tajimi ground-motion model with its intensity resolved to s₀.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct KanaiTajimi {
    /// ω_g (rad/s).
    pub omega_g: f64,
    /// ζ_g.
    pub zeta_g: f64,
    /// s₀: two-sided PSD of the bedrock white noise (m²/s³).
    pub s0: f64,
    /// The optional second filter.
    pub clough_penzien: Option<CloughPenzien>,
}

impl KanaiTajimi {
    /// The model of ground frequency `omega_g` (rad/s) and damping `zeta_g`, with either the
    /// stationary RMS ground acceleration `rms` (m/s²; s₀ is set from the filter's exact
    /// stationary variance) or the white noise's two-sided PSD `s0` (m²/s³).
    ///
    /// # Errors
    /// [`ExcitationError`] for ω ≤ 0, ζ outside (0, 1], a non-positive intensity, or both or
    /// neither of `rms` and `s0`.
    pub fn new(
        omega_g: f64,
        zeta_g: f64,
        rms: Option<f64>,
        s0: Option<f64>,
        clough_penzien: Option<CloughPenzien>,
    ) -> Result<Self, ExcitationError> {
        let omega_g = frequency("omega-g", omega_g)?;
        let zeta_g = damping("zeta-g", zeta_g)?;
        if let Some(cp) = clough_penzien {
            frequency("clough-penzien.omega-f", cp.omega_f)?;
            damping("clough-penzien.zeta-f", cp.zeta_f)?;
        }
        let unit = Self { omega_g, zeta_g, s0: 1.0, clough_penzien };
        let s0 = match (rms, s0) {
            (Some(_), Some(_)) => return Err(ExcitationError::BothIntensities),
            (None, None) => return Err(ExcitationError::NoIntensity),
            (None, Some(s0)) => positive("s0", s0)?,
            // The variance is proportional to s₀; (rms/σ₁)² rather than rms²/σ₁², whose
            // rms² alone overflows for rms > 1e154.
            (Some(rms), None) => (positive("rms", rms)? / unit.stationary_variance()?.sqrt()).powi(2),
        };
        if !S0_RANGE.contains(&s0) {
            let (key, value) = match rms {
                Some(r) => ("rms", r),
                None => ("s0", s0),
            };
            return Err(ExcitationError::Unrepresentable {
                key,
                value,
                what: "the white noise's PSD s0 must be within 1e-100 to 1e100 m^2/s^3",
            });
        }
        Ok(Self { s0, ..unit })
    }

    /// The state-space filter: x = [x_f, ẋ_f] (and [x_p, ẋ_p] with Clough–Penzien).
    pub fn filter(&self) -> Filter {
        let (w, z) = (self.omega_g, self.zeta_g);
        let kt_out = [-w * w, -2.0 * z * w];
        let (f, h) = match self.clough_penzien {
            None => (DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * z * w]), kt_out.to_vec()),
            Some(CloughPenzien { omega_f: wf, zeta_f: zf }) => {
                #[rustfmt::skip]
                let f = DMatrix::from_row_slice(4, 4, &[
                    0.0, 1.0, 0.0, 0.0,
                    -w * w, -2.0 * z * w, 0.0, 0.0,
                    0.0, 0.0, 0.0, 1.0,
                    kt_out[0], kt_out[1], -wf * wf, -2.0 * zf * wf,
                ]);
                (f, vec![kt_out[0], kt_out[1], -wf * wf, -2.0 * zf * wf])
            }
        };
        let nf = f.nrows();
        let mut g = DMatrix::zeros(nf, 1);
        g[(1, 0)] = 1.0;
        Filter { f, g, h: DMatrix::from_row_slice(1, nf, &h), intensity: std::f64::consts::TAU * self.s0 }
    }

    /// Stationary covariance of the filter state (continuous Lyapunov equation).
    ///
    /// # Errors
    /// [`ExcitationError::Lyapunov`] only for parameters too extreme for the exponential.
    pub fn state_covariance(&self) -> Result<DMatrix<f64>, ExcitationError> {
        let filter = self.filter();
        Ok(lyapunov::continuous(&filter.f, &filter.state_noise())?.covariance)
    }

    fn stationary_variance(&self) -> Result<f64, ExcitationError> {
        let h = self.filter().h;
        Ok((&h * self.state_covariance()? * h.transpose())[(0, 0)])
    }

    /// Stationary RMS of the ground acceleration (m/s²). For Kanai–Tajimi alone it equals
    /// √(π s₀ ω_g (1 + 4ζ_g²) / (2ζ_g)).
    ///
    /// # Errors
    /// As [`KanaiTajimi::state_covariance`].
    pub fn stationary_rms(&self) -> Result<f64, ExcitationError> {
        Ok(self.stationary_variance()?.sqrt())
    }

    /// A one-line description for record headers and tables.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "Kanai-Tajimi omega_g = {} rad/s, zeta_g = {}, s0 = {:e} m^2/s^3",
            self.omega_g, self.zeta_g, self.s0
        );
        if let Some(cp) = self.clough_penzien {
            s.push_str(&format!(", Clough-Penzien omega_f = {} rad/s, zeta_f = {}", cp.omega_f, cp.zeta_f));
        }
        s
    }
}

/// Amplitude envelope of Jennings, Housner & Tsai (1968) ("Simulated earthquake motions",
/// EERL Caltech), the shape Saragoni & Hart (1974) smooth: (t/t_r)² while rising, 1 on the
/// plateau, then e^{−3(t − t_r − t_p)/t_d}, which is 5 % after the decay time t_d.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Envelope {
    /// Rise time t_r (s).
    pub rise: f64,
    /// Plateau length t_p (s).
    pub plateau: f64,
    /// Decay time t_d (s): the envelope falls to e⁻³ ≈ 5 % over it.
    pub decay: f64,
}

impl Envelope {
    /// The envelope at time `t` (s), between 0 and 1.
    pub fn at(&self, t: f64) -> f64 {
        if t < self.rise {
            (t / self.rise).powi(2)
        } else if t <= self.rise + self.plateau {
            1.0
        } else {
            (-3.0 * (t - self.rise - self.plateau) / self.decay).exp()
        }
    }
}

/// How a synthetic record's amplitude is set.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Amplitude {
    /// As the model's intensity (s₀ or stationary RMS) gives it, times the envelope.
    Model,
    /// Scaled so that the largest |sample| is this (m/s²); key `pga`.
    Pga(f64),
    /// Scaled so that the RMS over the record is this (m/s²); key `target-rms`.
    Rms(f64),
}

/// What to synthesise besides the model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SynthSpec {
    /// Record length (s); the record has round(duration/dt) samples at t = k·dt.
    pub duration: f64,
    /// Sample interval (s).
    pub dt: f64,
    /// Seed of [`SplitMix64`].
    pub seed: u64,
    /// Optional envelope.
    pub envelope: Option<Envelope>,
    /// Amplitude scaling.
    pub amplitude: Amplitude,
}

impl SynthSpec {
    /// Checks the times and targets; returns the number of samples.
    ///
    /// # Errors
    /// [`ExcitationError`] naming the parameter (`duration`, `dt`, `envelope.rise`, `pga`, …).
    pub fn samples(&self) -> Result<usize, ExcitationError> {
        let duration = positive("duration", self.duration)?;
        let dt = positive("dt", self.dt)?;
        let samples = (duration / dt).round();
        if !(2.0..=MAX_STEPS as f64).contains(&samples) {
            return Err(ExcitationError::Samples { duration, dt, samples });
        }
        if let Some(e) = self.envelope {
            for (key, v) in [("envelope.rise", e.rise), ("envelope.plateau", e.plateau)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(ExcitationError::Negative { key, value: v });
                }
            }
            positive("envelope.decay", e.decay)?;
            let total = e.rise + e.plateau + e.decay;
            if total > duration * (1.0 + 1e-12) {
                return Err(ExcitationError::EnvelopeTooLong { total, duration });
            }
        }
        match self.amplitude {
            Amplitude::Model => {}
            Amplitude::Pga(p) => {
                positive("pga", p)?;
            }
            Amplitude::Rms(r) => {
                positive("target-rms", r)?;
            }
        }
        Ok(samples as usize)
    }
}

/// A matrix S with S Sᵀ = `cov` for a positive semidefinite `cov` (symmetric square root;
/// rounding-level negative eigenvalues are taken as zero, where a Cholesky factor would fail).
///
/// # Errors
/// [`ExcitationError::Factor`] if its eigenvalues do not converge.
fn covariance_factor(cov: &DMatrix<f64>) -> Result<DMatrix<f64>, ExcitationError> {
    let (values, vectors) = try_symmetric_eigen(cov).map_err(ExcitationError::Factor)?;
    Ok(vectors * DMatrix::from_diagonal(&values.map(|l| l.max(0.0).sqrt())))
}

/// A synthetic ground-acceleration record (m/s², sample k at t = k·dt): the filter output
/// sampled exactly (the filter state starts in its stationary distribution and each step
/// adds noise of the exact sampled covariance, [`lyapunov::sampled_noise`]), times the
/// envelope, then scaled as `spec.amplitude` asks.
///
/// # Errors
/// [`ExcitationError`] for a bad spec ([`SynthSpec::samples`]).
pub fn synthesize(model: &KanaiTajimi, spec: &SynthSpec) -> Result<Vec<f64>, ExcitationError> {
    let samples = spec.samples()?;
    let filter = model.filter();
    let (phi, qd) = lyapunov::sampled_noise(&filter.f, &filter.state_noise(), spec.dt)?;
    let step_factor = covariance_factor(&qd)?;
    let nf = phi.nrows();
    let mut rng = SplitMix64::new(spec.seed);
    let mut normals = |out: &mut DVector<f64>| {
        for pair in out.as_mut_slice().chunks_mut(2) {
            let (a, b) = rng.normal_pair();
            pair[0] = a;
            if let Some(second) = pair.get_mut(1) {
                *second = b;
            }
        }
    };
    let mut xi = DVector::zeros(nf);
    normals(&mut xi);
    let mut x = covariance_factor(&model.state_covariance()?)? * &xi;
    let h = filter.h.row(0).transpose();
    let mut acc = Vec::with_capacity(samples);
    for k in 0..samples {
        let t = k as f64 * spec.dt;
        acc.push(h.dot(&x) * spec.envelope.map_or(1.0, |e| e.at(t)));
        normals(&mut xi);
        x = &phi * x + &step_factor * &xi;
    }
    let (scale, key, value) = match spec.amplitude {
        Amplitude::Model => (1.0, "s0", model.s0),
        Amplitude::Pga(p) => (p / peak(&acc), "pga", p),
        Amplitude::Rms(r) => (r / rms(&acc), "target-rms", r),
    };
    acc.iter_mut().for_each(|a| *a *= scale);
    // A target near f64::MAX gives ±∞ samples, and the record's RMS and PGA must be numbers
    // too (its header states them).
    if !(scale.is_finite() && peak(&acc).is_finite() && rms(&acc).is_finite()) {
        return Err(ExcitationError::Unrepresentable {
            key,
            value,
            what: "the record's samples, PGA or RMS would be beyond the largest f64",
        });
    }
    Ok(acc)
}

/// Largest |a| of `acc` (0 for none).
fn peak(acc: &[f64]) -> f64 {
    acc.iter().fold(0.0f64, |m, a| m.max(a.abs()))
}

/// √(mean a²) of `acc` (0 for none), as peak·√(mean (a/peak)²) so that it is finite
/// whenever the peak is (a² alone overflows for |a| > 1e154).
fn rms(acc: &[f64]) -> f64 {
    let p = peak(acc);
    if p == 0.0 || !p.is_finite() {
        return p;
    }
    p * (acc.iter().map(|a| (a / p).powi(2)).sum::<f64>() / acc.len() as f64).sqrt()
}

/// Writes `acc` in the plain record format of `data/earthquakes/README.md` (read back by
/// [`crate::ground::record::read_record`]), with a header naming the model, the seed, the envelope
/// and the amplitude.
///
/// # Errors
/// Any I/O error of `out`.
pub fn write_record(out: &mut impl Write, model: &KanaiTajimi, spec: &SynthSpec, acc: &[f64]) -> std::io::Result<()> {
    let (pga, rms) = (peak(acc), rms(acc));
    writeln!(out, "# record: synthetic")?;
    writeln!(out, "# model: {}", model.describe())?;
    writeln!(out, "# generator: mpolc {} synth, SplitMix64 + Box-Muller, exact sampling", env!("CARGO_PKG_VERSION"))?;
    writeln!(out, "# seed: {}", spec.seed)?;
    match spec.envelope {
        Some(e) => {
            writeln!(out, "# envelope: Jennings rise = {} s, plateau = {} s, decay = {} s", e.rise, e.plateau, e.decay)?
        }
        None => writeln!(out, "# envelope: none (stationary)")?,
    }
    match spec.amplitude {
        Amplitude::Model => writeln!(out, "# amplitude: model intensity")?,
        Amplitude::Pga(p) => writeln!(out, "# amplitude: scaled to PGA {p} m/s^2")?,
        Amplitude::Rms(r) => writeln!(out, "# amplitude: scaled to RMS {r} m/s^2")?,
    }
    writeln!(out, "# dt_s: {}", spec.dt)?;
    writeln!(out, "# npts: {}", acc.len())?;
    writeln!(out, "# duration_s: {}", acc.len() as f64 * spec.dt)?;
    writeln!(out, "# units: m/s^2")?;
    writeln!(out, "# pga_m_s2: {pga:.9}")?;
    writeln!(out, "# rms_m_s2: {rms:.9}")?;
    for a in acc {
        writeln!(out, "{a:.9e}")?;
    }
    Ok(())
}
