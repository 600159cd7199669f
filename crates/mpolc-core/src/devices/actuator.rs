//! Actuators as built: a force limit (saturation) and a first-order lag of the delivered
//! force behind the command. The paper's actuators deliver any force at once; these are
//! what stand between its laws and a structure that can be built.

use nalgebra::DMatrix;
use thiserror::Error;

use crate::structure::model::StateSpace;

/// Why actuator settings were refused. The message does not name the setting;
/// [`ActuatorError::key`] does.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ActuatorError {
    /// A list with another length than the number of actuators.
    #[error("needs one value per actuator ({actuators}), got {len}")]
    Length {
        /// Setting name.
        key: &'static str,
        /// Actuators of the model.
        actuators: usize,
        /// Values given.
        len: usize,
    },
    /// A force limit that is not a positive finite number.
    #[error("must be a positive number of newtons, got {value}")]
    ForceLimit {
        /// 0-based actuator.
        index: usize,
        /// The value given (N).
        value: f64,
    },
    /// A time constant that is negative or not finite.
    #[error("must be a finite number of seconds ≥ 0, got {value}")]
    TimeConstant {
        /// 0-based actuator.
        index: usize,
        /// The value given (s).
        value: f64,
    },
}

impl ActuatorError {
    /// The setting as named in an `[actuators]` section: `force-limit[i]`, …
    pub fn key(&self) -> String {
        match self {
            Self::Length { key, .. } => (*key).into(),
            Self::ForceLimit { index, .. } => format!("force-limit[{index}]"),
            Self::TimeConstant { index, .. } => format!("time-constant[{index}]"),
        }
    }
}

/// Force limits and lags of the actuators, one entry per actuator.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuators {
    /// Largest |force| of each actuator (N, the force b_j·u_j of K_u); `None`: unlimited.
    pub force_limit_n: Option<Vec<f64>>,
    /// Time constant τ_j of the first-order lag τ ḟ = u − f of the delivered input f behind
    /// the command u (s); 0: none.
    pub time_constant_s: Vec<f64>,
    /// Whether the gains and the predictor are designed on the plant with the lags (else
    /// the lags are a mismatch the design does not know).
    pub design_for_dynamics: bool,
}

impl Actuators {
    /// Validated settings for `actuators` actuators; `time_constant_s = None` means no lag.
    ///
    /// # Errors
    /// [`ActuatorError`] for a list of the wrong length, a force limit ≤ 0 or a negative
    /// time constant.
    pub fn new(
        actuators: usize,
        force_limit_n: Option<Vec<f64>>,
        time_constant_s: Option<Vec<f64>>,
        design_for_dynamics: bool,
    ) -> Result<Self, ActuatorError> {
        let check_len = |key, len| {
            if len == actuators { Ok(()) } else { Err(ActuatorError::Length { key, actuators, len }) }
        };
        if let Some(limits) = &force_limit_n {
            check_len("force-limit", limits.len())?;
            if let Some((index, &value)) = limits.iter().enumerate().find(|(_, l)| !(l.is_finite() && **l > 0.0)) {
                return Err(ActuatorError::ForceLimit { index, value });
            }
        }
        let time_constant_s = time_constant_s.unwrap_or_else(|| vec![0.0; actuators]);
        check_len("time-constant", time_constant_s.len())?;
        if let Some((index, &value)) = time_constant_s.iter().enumerate().find(|(_, t)| !(t.is_finite() && **t >= 0.0))
        {
            return Err(ActuatorError::TimeConstant { index, value });
        }
        Ok(Self { force_limit_n, time_constant_s, design_for_dynamics })
    }

    /// Actuators that deliver any force at once: the paper's.
    pub fn ideal(actuators: usize) -> Self {
        Self { force_limit_n: None, time_constant_s: vec![0.0; actuators], design_for_dynamics: false }
    }

    /// The actuators with a lag, in order.
    pub fn lagged(&self) -> Vec<usize> {
        (0..self.time_constant_s.len()).filter(|&j| self.time_constant_s[j] > 0.0).collect()
    }

    /// The limits in units of u: force limit / |b_j| with b_j the force factor of
    /// [`crate::analysis::metrics::actuator_force_factors`].
    pub fn input_limits(&self, force_factors: &[f64]) -> Option<Vec<f64>> {
        self.force_limit_n.as_ref().map(|l| l.iter().zip(force_factors).map(|(l, b)| l / b.abs()).collect())
    }

    /// `ss` (Eq. 3) with one more state per lagged actuator: its delivered input f_j, with
    /// τ_j ḟ_j = u_j − f_j, acting where u_j acted. States [z; f of the lagged actuators];
    /// the input is still the command u. Without lags, `ss` itself.
    pub fn with_lag(&self, ss: &StateSpace) -> StateSpace {
        let lagged = self.lagged();
        let (states, nc) = ss.b.shape();
        let total = states + lagged.len();
        let mut a = DMatrix::zeros(total, total);
        let mut b = DMatrix::zeros(total, nc);
        let mut e = DMatrix::zeros(total, 1);
        a.view_mut((0, 0), (states, states)).copy_from(&ss.a);
        e.rows_mut(0, states).copy_from(&ss.e);
        for j in 0..nc {
            match lagged.iter().position(|&l| l == j) {
                None => b.view_mut((0, j), (states, 1)).copy_from(&ss.b.column(j)),
                Some(i) => {
                    let (row, tau) = (states + i, self.time_constant_s[j]);
                    a.view_mut((0, row), (states, 1)).copy_from(&ss.b.column(j));
                    a[(row, row)] = -1.0 / tau;
                    b[(row, j)] = 1.0 / tau;
                }
            }
        }
        StateSpace { a, b, e }
    }

    /// The input each actuator delivers now into `out`: the lag state f_j of a lagged
    /// actuator (`x` is the state of [`Actuators::with_lag`], with `structure_states` = 2n
    /// structure states first), the command `u_j` of any other.
    // Always inlined, with indexed loops: called out of line, with its iterator adapters, it
    // was 55 instructions of a Table 1 step of the loop as built (`hardware_loop`).
    #[inline(always)]
    pub fn delivered(&self, structure_states: usize, x: &[f64], u: &[f64], out: &mut [f64]) {
        let mut lag_state = structure_states;
        for j in 0..out.len() {
            out[j] = if self.time_constant_s[j] > 0.0 {
                lag_state += 1;
                x[lag_state - 1]
            } else {
                u[j]
            };
        }
    }
}
