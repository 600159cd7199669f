//! What the controller measures: floor displacements, velocities, drifts, absolute
//! accelerations and the ground acceleration, sampled at the control step with Gaussian
//! white noise. The paper's laws (Eq. 11, 31, 42–45) read the full state z_k; with sensors
//! the controller reads y_k = C z_k + D u_{k−1} + F d_k + v_k instead and a Kalman filter
//! ([`crate::devices::estimator`]) recovers z_k. The sensors are read at t_k before the
//! actuators are updated, as a sampled loop does: an accelerometer feels the force applied
//! during the previous step, u_{k−1}.

use std::fmt;
use std::str::FromStr;

use nalgebra::DMatrix;
use thiserror::Error;

use crate::numerics::random::{SplitMix64, Ziggurat};
use crate::structure::model::StateSpace;

/// One measured quantity. Floors are numbered 1…n from the bottom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Output {
    /// Floor displacement relative to the ground (m).
    Displacement(usize),
    /// Floor velocity relative to the ground (m/s).
    Velocity(usize),
    /// Interstorey drift x_i − x_{i−1}, x_0 = 0 the ground (m).
    Drift(usize),
    /// Absolute floor acceleration, relative acceleration + ground acceleration (m/s²).
    AbsoluteAcceleration(usize),
    /// The ground acceleration d_k itself (m/s²).
    GroundAcceleration,
}

/// Why a sensor name was refused.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum SensorError {
    /// Not one of the known outputs.
    #[error(
        "`{name}` is not an output: use displacement:i, velocity:i, drift:i, absolute-acceleration:i \
         (floors 1…n) or ground-acceleration"
    )]
    Unknown {
        /// The name given.
        name: String,
    },
    /// A floor outside 1…n.
    #[error("`{name}`: floor {floor} is outside 1…{floors}")]
    Floor {
        /// The name given.
        name: String,
        /// The floor asked for.
        floor: usize,
        /// Floors of the model.
        floors: usize,
    },
}

impl Output {
    /// Parses `displacement:2`, `ground-acceleration`, … for a structure of `floors` floors.
    ///
    /// # Errors
    /// [`SensorError`] for an unknown name or a floor out of range.
    pub fn parse(name: &str, floors: usize) -> Result<Self, SensorError> {
        let unknown = || SensorError::Unknown { name: name.to_owned() };
        if name == "ground-acceleration" {
            return Ok(Self::GroundAcceleration);
        }
        let (kind, floor) = name.split_once(':').ok_or_else(unknown)?;
        let floor = usize::from_str(floor).map_err(|_| unknown())?;
        let output = match kind {
            "displacement" => Self::Displacement(floor),
            "velocity" => Self::Velocity(floor),
            "drift" => Self::Drift(floor),
            "absolute-acceleration" => Self::AbsoluteAcceleration(floor),
            _ => return Err(unknown()),
        };
        if !(1..=floors).contains(&floor) {
            return Err(SensorError::Floor { name: name.to_owned(), floor, floors });
        }
        Ok(output)
    }
}

impl Output {
    /// The floor it reads (1-based; `None` for the ground acceleration).
    pub fn floor(&self) -> Option<usize> {
        match *self {
            Self::Displacement(i) | Self::Velocity(i) | Self::Drift(i) | Self::AbsoluteAcceleration(i) => Some(i),
            Self::GroundAcceleration => None,
        }
    }

    /// Its SI unit: m (displacement, drift), m/s (velocity) or m/s^2 (accelerations).
    pub fn unit(&self) -> &'static str {
        match self {
            Self::Displacement(_) | Self::Drift(_) => "m",
            Self::Velocity(_) => "m/s",
            Self::AbsoluteAcceleration(_) | Self::GroundAcceleration => "m/s^2",
        }
    }
}

impl fmt::Display for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Displacement(i) => write!(f, "displacement:{i}"),
            Self::Velocity(i) => write!(f, "velocity:{i}"),
            Self::Drift(i) => write!(f, "drift:{i}"),
            Self::AbsoluteAcceleration(i) => write!(f, "absolute-acceleration:{i}"),
            Self::GroundAcceleration => write!(f, "ground-acceleration"),
        }
    }
}

/// y = C x + D u + F d for the outputs, sampled at a control step before the actuators are
/// updated: x the plant's state (structure states z = [X; Ẋ] first, then any actuator
/// states), u the input applied during the previous step, d the ground acceleration at the
/// step.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputMatrices {
    /// C (p × states).
    pub c: DMatrix<f64>,
    /// D (p × n_c): only accelerations feel the force directly.
    pub d: DMatrix<f64>,
    /// F (p × 1): only the ground sensor, and accelerations when E₁ ≠ −M·1, feel d directly.
    pub f: DMatrix<f64>,
}

/// C, D, F of `outputs` on the continuous model `ss` of a structure with `floors` floors
/// (Eq. 3; its first 2n states are z). The absolute acceleration of floor i is row n + i of
/// A_c, B_c, E_c (the relative acceleration) plus the ground acceleration, so with the
/// usual E₁ = −M·1 it does not depend on d directly.
pub fn output_matrices(ss: &StateSpace, floors: usize, outputs: &[Output]) -> OutputMatrices {
    let (states, nc) = ss.b.shape();
    let p = outputs.len();
    let mut m = OutputMatrices { c: DMatrix::zeros(p, states), d: DMatrix::zeros(p, nc), f: DMatrix::zeros(p, 1) };
    for (row, output) in outputs.iter().enumerate() {
        match *output {
            Output::Displacement(i) => m.c[(row, i - 1)] = 1.0,
            Output::Velocity(i) => m.c[(row, floors + i - 1)] = 1.0,
            Output::Drift(i) => {
                m.c[(row, i - 1)] = 1.0;
                if i > 1 {
                    m.c[(row, i - 2)] = -1.0;
                }
            }
            Output::AbsoluteAcceleration(i) => {
                let r = floors + i - 1;
                m.c.row_mut(row).copy_from(&ss.a.row(r));
                m.d.row_mut(row).copy_from(&ss.b.row(r));
                m.f[(row, 0)] = ss.e[(r, 0)] + 1.0;
            }
            Output::GroundAcceleration => m.f[(row, 0)] = 1.0,
        }
    }
    m
}

/// Seeded Gaussian white measurement noise v_k with the given RMS per output: SplitMix64
/// and the ziggurat ([`crate::numerics::random`]).
#[derive(Debug, Clone)]
pub struct Noise {
    rms: Vec<f64>,
    rng: SplitMix64,
    normal: Ziggurat,
}

impl Noise {
    /// Noise of `rms` (one value per output, in its unit) from the stream of `seed`.
    pub fn new(rms: &[f64], seed: u64) -> Self {
        Self { rms: rms.to_vec(), rng: SplitMix64::new(seed), normal: Ziggurat::new() }
    }

    /// Adds one sample of v_k to `y`: y_i ← y_i + v_i, v_i = rms_i · (a standard normal deviate).
    #[inline(always)]
    pub fn add_to(&mut self, y: &mut [f64]) {
        self.draw_into(y, |y, v| *y += v);
    }

    /// Writes the next sample of v_k into `v` (the values [`Noise::add_to`] would have added
    /// from the same stream; each in its output's unit).
    // Always inlined into the loop as built.
    #[inline(always)]
    pub fn sample(&mut self, v: &mut [f64]) {
        self.draw_into(v, |out, v| *out = v);
    }

    /// `apply(out_i, v_i)` with v_i = rms_i times the next standard normal deviate of the
    /// stream (the ziggurat), for each output. The generator's state is a local, which the
    /// compiler keeps in a register across the draws.
    ///
    /// # Panics
    /// If `out` does not have one value per output.
    #[inline(always)]
    fn draw_into(&mut self, out: &mut [f64], apply: impl Fn(&mut f64, f64)) {
        let (mut rng, normal, rms) = (self.rng.clone(), self.normal, self.rms.as_slice());
        assert_eq!(out.len(), rms.len(), "noise: one value per output");
        // An indexed loop: the iterators' `Zip::new` was left out of line in the loop as built.
        // The deviate before rms_i: the rare branch's call would otherwise keep rms_i in
        // memory across it.
        for i in 0..out.len() {
            let z = normal.sample(&mut rng);
            apply(&mut out[i], rms[i] * z);
        }
        self.rng = rng;
    }
}
