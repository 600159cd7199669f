//! The six control laws of the paper behind one real-time [`Controller`]:
//! ideal OLC (Eq. 11) and MOLC (Eq. 31), delayed OLC and MOLC (Eq. 32–35), and the
//! predictive POLC (Eq. 42 + 44) and MPOLC (Eq. 43 + 45).
//!
//! Delay convention (Eq. 32): the force computed at step k from z_k is applied at step
//! k + L. Forces u_m for m < L are zero, as are ẑ_m for m < L, z_{−1} and u_{−1}.

use nalgebra::allocator::Allocator;
use nalgebra::{Const, DMatrix, DVector, DefaultAllocator, Dim, Dyn, MatrixView, OMatrix, OVector, U1};
use thiserror::Error;

use crate::discretize::Discrete;
use crate::gains::{MolcGains, OlcGains};
use crate::model::StateSpace;
use crate::predictor::{self, Feedback, PredictionMatrices, Predictor, PredictorError};

/// The control algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// Optimal linear control, u_k = −K_ss z_k.
    Olc,
    /// Modified optimal linear control, u_k = u_{k−1} − G₂ z_k − G₁ z_{k−1}.
    Molc,
}

impl Algorithm {
    /// Name used in configs and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Olc => "olc",
            Self::Molc => "molc",
        }
    }
}

/// How the delay is handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Compensation {
    /// Apply the delayed law as is (Eq. 32–35).
    None,
    /// Predict the state L steps ahead (Eq. 36–45).
    Predictive,
}

impl Compensation {
    /// Name used in configs and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Predictive => "predictive",
        }
    }
}

/// A control law: what the controller does at every step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Law {
    /// OLC or MOLC.
    pub algorithm: Algorithm,
    /// Delay L in control steps (τ = LΔt).
    pub delay_steps: usize,
    /// Compensation; with L = 0 there is nothing to compensate and the law is ideal.
    pub compensation: Compensation,
    /// Predictor, used only with predictive compensation and L ≥ 1.
    pub predictor: Predictor,
}

impl Law {
    /// The predictor in effect, `None` when the law makes no prediction.
    pub fn effective_predictor(&self) -> Option<Predictor> {
        (self.compensation == Compensation::Predictive && self.delay_steps > 0).then_some(self.predictor)
    }
}

/// Gains a controller is built from.
#[derive(Debug, Clone, Copy)]
pub enum Gains<'a> {
    /// K_ss of Eq. (12).
    Olc(&'a OlcGains),
    /// G₁, G₂ of Eq. (31).
    Molc(&'a MolcGains),
}

/// Why a controller could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControllerError {
    /// The law asks for one algorithm and the gains are of the other.
    #[error("law is {law} but the gains given are {gains} gains")]
    AlgorithmMismatch {
        /// Algorithm of the law.
        law: &'static str,
        /// Algorithm of the gains.
        gains: &'static str,
    },
    /// The prediction matrices could not be built.
    #[error(transparent)]
    Predictor(#[from] PredictorError),
}

/// A closed loop x_{k+1} = Φ x_k + Γ d_k as (Φ, Γ).
pub type ClosedLoop = (DMatrix<f64>, DMatrix<f64>);

/// The allocations a controller with state dimension `S` and `C` actuators needs: with
/// `S = C = Dyn` (any model, sized at construction) or `Const<N>` (fixed size, no indirection).
pub trait ControllerStorage<S: Dim, C: Dim>:
    Allocator<S, S> + Allocator<S> + Allocator<C, S> + Allocator<S, C> + Allocator<C> + Allocator<C, Dyn>
{
}

impl<S: Dim, C: Dim> ControllerStorage<S, C> for DefaultAllocator where
    DefaultAllocator:
        Allocator<S, S> + Allocator<S> + Allocator<C, S> + Allocator<S, C> + Allocator<C> + Allocator<C, Dyn>
{
}

/// A dynamic matrix in the controller's storage.
fn cast<R: Dim, K: Dim>(m: &DMatrix<f64>, rows: R, cols: K) -> OMatrix<f64, R, K>
where
    DefaultAllocator: Allocator<R, K>,
{
    OMatrix::from_iterator_generic(rows, cols, m.iter().copied())
}

#[derive(Clone)]
struct Running<S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    a: OMatrix<f64, S, S>,
    input: OMatrix<f64, S, C>,
    oldest: OMatrix<f64, S, C>,
    readout: OMatrix<f64, S, S>,
}

/// [`PredictionMatrices`] in the controller's storage.
#[derive(Clone)]
struct Prediction<S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    pz: OMatrix<f64, S, S>,
    pd: OVector<f64, S>,
    running: Option<Running<S, C>>,
    w_oldest: Option<OMatrix<f64, S, C>>,
    w_newest: Option<OMatrix<f64, S, C>>,
    ph: Option<OMatrix<f64, S, S>>,
}

impl<S: Dim, C: Dim> Prediction<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    fn new(p: &PredictionMatrices, s: S, c: C) -> Self {
        Self {
            pz: cast(&p.pz, s, s),
            pd: OVector::from_iterator_generic(s, U1, p.pd.iter().copied()),
            running: p.running.as_ref().map(|r| Running {
                a: cast(&r.a, s, s),
                input: cast(&r.input, s, c),
                oldest: cast(&r.oldest, s, c),
                readout: cast(&r.readout, s, s),
            }),
            w_oldest: p.w_oldest.as_ref().map(|w| cast(w, s, c)),
            w_newest: p.w_newest.as_ref().map(|w| cast(w, s, c)),
            ph: p.ph.as_ref().map(|m| cast(m, s, s)),
        }
    }
}

#[derive(Clone)]
enum OwnedGains<S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    Olc { kss: OMatrix<f64, C, S> },
    Molc { g1: OMatrix<f64, C, S>, g2: OMatrix<f64, C, S> },
}

/// A real-time controller for one [`Law`]. [`Controller::step`] takes the measured state
/// and ground acceleration at the current step and returns the force to apply now. All
/// storage is sized in [`Controller::new`]; `step` performs no heap allocation.
///
/// `Controller` (dynamic sizes) serves any model; [`Controller::fixed`] gives the same
/// controller with sizes fixed at compile time (e.g. `Controller<Const<6>, Const<1>>` for
/// the paper's structure), whose step runs on stack matrices with the same code.
#[derive(Clone)]
pub struct Controller<S: Dim = Dyn, C: Dim = Dyn>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    law: Law,
    prediction: Prediction<S, C>,
    feedback: OwnedGains<S, C>,
    /// ẑ of the previous computation (ẑ_{k−1}); zero before the first step.
    zhat_prev: OVector<f64, S>,
    zhat: OVector<f64, S>,
    /// Forces waiting in the delay line, columns in a ring starting at `head` (oldest).
    pending: OMatrix<f64, C, Dyn>,
    head: usize,
    /// The running sum r over the pending forces (used only with a predictor).
    running: OVector<f64, S>,
    running_scratch: OVector<f64, S>,
    /// The force computed last (u_{k−1} in Eq. 31/43).
    u_last: OVector<f64, C>,
    u_new: OVector<f64, C>,
    u_out: OVector<f64, C>,
}

impl Controller {
    /// Builds the controller for `law` on the plant `discrete` (Eq. 5) with continuous
    /// matrices `continuous` (B_c, E_c are used by the trapezoid predictor) and `gains`.
    ///
    /// # Errors
    /// [`ControllerError`] if the gains do not match the algorithm or the trapezoid
    /// predictor's implicit equation is singular.
    pub fn new(
        continuous: &StateSpace,
        discrete: &Discrete,
        gains: Gains<'_>,
        law: Law,
    ) -> Result<Self, ControllerError> {
        let (states, nc) = discrete.b.shape();
        let fb = match (law.algorithm, gains) {
            (Algorithm::Olc, Gains::Olc(g)) => Feedback::Olc { kss: &g.kss },
            (Algorithm::Molc, Gains::Molc(g)) => Feedback::Molc { g1: &g.g1, g2: &g.g2 },
            (law_alg, Gains::Olc(_)) => {
                return Err(ControllerError::AlgorithmMismatch { law: law_alg.as_str(), gains: "olc" });
            }
            (law_alg, Gains::Molc(_)) => {
                return Err(ControllerError::AlgorithmMismatch { law: law_alg.as_str(), gains: "molc" });
            }
        };
        let prediction = match law.effective_predictor() {
            Some(p) => predictor::predictive(continuous, discrete, fb, p, law.delay_steps)?,
            None => predictor::uncompensated(states),
        };
        Ok(Self::build(law, &prediction, fb, Dyn(states), Dyn(nc)))
    }

    /// The same controller with sizes fixed at compile time: `S` states and `C` actuators.
    /// `None` if the sizes differ from this controller's.
    pub fn fixed<const S: usize, const C: usize>(&self) -> Option<Controller<Const<S>, Const<C>>> {
        if self.states() != S || self.actuators() != C {
            return None;
        }
        let prediction = PredictionMatrices {
            pz: self.prediction.pz.clone(),
            pd: self.prediction.pd.clone(),
            running: self.prediction.running.as_ref().map(|r| predictor::RunningSum {
                a: r.a.clone(),
                input: r.input.clone(),
                oldest: r.oldest.clone(),
                readout: r.readout.clone(),
            }),
            w_oldest: self.prediction.w_oldest.clone(),
            w_newest: self.prediction.w_newest.clone(),
            ph: self.prediction.ph.clone(),
        };
        let fb = match &self.feedback {
            OwnedGains::Olc { kss } => Feedback::Olc { kss },
            OwnedGains::Molc { g1, g2 } => Feedback::Molc { g1, g2 },
        };
        Some(Controller::build(self.law, &prediction, fb, Const::<S>, Const::<C>))
    }
}

impl<S: Dim, C: Dim> Controller<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    fn build(law: Law, prediction: &PredictionMatrices, fb: Feedback<'_>, s: S, c: C) -> Self {
        let feedback = match fb {
            Feedback::Olc { kss } => OwnedGains::Olc { kss: cast(kss, c, s) },
            Feedback::Molc { g1, g2 } => OwnedGains::Molc { g1: cast(g1, c, s), g2: cast(g2, c, s) },
        };
        let zeros_s = || OVector::<f64, S>::zeros_generic(s, U1);
        let zeros_c = || OVector::<f64, C>::zeros_generic(c, U1);
        Self {
            law,
            prediction: Prediction::new(prediction, s, c),
            feedback,
            zhat_prev: zeros_s(),
            zhat: zeros_s(),
            pending: OMatrix::zeros_generic(c, Dyn(law.delay_steps)),
            head: 0,
            running: zeros_s(),
            running_scratch: zeros_s(),
            u_last: zeros_c(),
            u_new: zeros_c(),
            u_out: zeros_c(),
        }
    }

    /// The law this controller runs.
    pub fn law(&self) -> Law {
        self.law
    }

    /// Number of states 2n the controller expects.
    pub fn states(&self) -> usize {
        self.zhat.len()
    }

    /// Number of control forces n_c it returns.
    pub fn actuators(&self) -> usize {
        self.u_out.len()
    }

    /// Back to the state before the first step.
    pub fn reset(&mut self) {
        self.zhat_prev.fill(0.0);
        self.pending.fill(0.0);
        self.head = 0;
        self.running.fill(0.0);
        self.u_last.fill(0.0);
        self.u_out.fill(0.0);
    }

    /// Length of the running sum in the internal state (0 without a predictor).
    fn running_len(&self) -> usize {
        if self.prediction.running.is_some() { self.running.len() } else { 0 }
    }

    /// Length of the controller's internal state (see [`Controller::closed_loop`]).
    pub fn internal_states(&self) -> usize {
        self.zhat_prev.len() + self.pending.len() + self.running_len() + self.u_last.len()
    }

    /// Internal state as [ẑ_{k−1}; pending forces oldest first; r; last computed force].
    fn store_state(&self, out: &mut [f64]) {
        let (states, nc, delay) = (self.zhat_prev.len(), self.u_last.len(), self.law.delay_steps);
        out[..states].copy_from_slice(self.zhat_prev.as_slice());
        for i in 0..delay {
            let slot = (self.head + i) % delay;
            // Column-major with n_c rows: column `slot` is one contiguous run.
            out[states + i * nc..states + (i + 1) * nc]
                .copy_from_slice(&self.pending.as_slice()[slot * nc..(slot + 1) * nc]);
        }
        let rest = &mut out[states + delay * nc..];
        let running = self.running_len();
        rest[..running].copy_from_slice(&self.running.as_slice()[..running]);
        rest[running..].copy_from_slice(self.u_last.as_slice());
    }

    /// The inverse of [`Controller::store_state`].
    fn load_state(&mut self, x: &[f64]) {
        let (states, pending, running) = (self.zhat_prev.len(), self.pending.len(), self.running_len());
        self.zhat_prev.copy_from_slice(&x[..states]);
        self.head = 0;
        self.pending.as_mut_slice().copy_from_slice(&x[states..states + pending]);
        self.running.as_mut_slice()[..running].copy_from_slice(&x[states + pending..states + pending + running]);
        self.u_last.copy_from_slice(&x[states + pending + running..]);
    }

    /// The loop of this controller around `plant` (Eq. 5) as one linear time-invariant
    /// system x_{k+1} = Φ x_k + Γ d_k, with x = [z_k; controller state] where the controller
    /// state is [ẑ_{k−1}; the L pending forces, oldest first; r; the last computed force].
    /// Its spectral radius decides stability exactly. Built by applying one step to each
    /// unit vector, so it is the very arithmetic of [`Controller::step`].
    pub fn closed_loop(&self, plant: &Discrete) -> ClosedLoop {
        self.closed_loop_with_delay(plant, None)
    }

    /// As [`Controller::closed_loop`], but the forces reach `plant` `actual_delay` steps
    /// after they are computed instead of the design delay L (a delay the predictor does not
    /// know); the extra states are the forces in flight, oldest first. `None` is the design
    /// delay.
    pub fn closed_loop_with_delay(&self, plant: &Discrete, actual_delay: Option<usize>) -> ClosedLoop {
        let (states, nc) = (self.zhat.len(), self.u_out.len());
        let internal = self.internal_states();
        let in_flight = actual_delay.map_or(0, |a| a * nc);
        let dim = states + internal + in_flight;
        let mut phi = DMatrix::zeros(dim, dim);
        let mut gamma = DMatrix::zeros(dim, 1);
        let mut x = vec![0.0; dim];
        let mut column = vec![0.0; dim];
        for j in 0..=dim {
            x.fill(0.0);
            let d = if j == dim { 1.0 } else { 0.0 };
            if j < dim {
                x[j] = 1.0;
            }
            let mut c = self.clone();
            c.load_state(&x[states..states + internal]);
            let design_force = DVector::from_column_slice(c.step(&x[..states], d));
            let flight = &x[states + internal..];
            let applied = match actual_delay {
                None => design_force,
                Some(0) => DVector::from_column_slice(c.u_last.as_slice()),
                Some(_) => DVector::from_column_slice(&flight[..nc]),
            };
            let z = DVector::from_column_slice(&x[..states]);
            let z_next = &plant.a * z + &plant.b * applied + &plant.e * d;
            column[..states].copy_from_slice(z_next.as_slice());
            c.store_state(&mut column[states..states + internal]);
            if in_flight > 0 {
                column[states + internal..dim - nc].copy_from_slice(&flight[nc..]);
                column[dim - nc..].copy_from_slice(c.u_last.as_slice());
            }
            let mut target = if j < dim { phi.column_mut(j) } else { gamma.column_mut(0) };
            target.copy_from_slice(&column);
        }
        (phi, gamma)
    }

    /// The force computed by the last [`Controller::step`] (u_{m+L}, to be applied L steps
    /// later by design).
    pub fn computed(&self) -> &[f64] {
        self.u_last.as_slice()
    }

    /// One control step at step m: takes the measured state z_m (2n, m and m/s) and the
    /// measured ground acceleration d_m (m/s²), computes u_{m+L} and returns u_m, the
    /// control input to apply during step m (n_c values).
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    pub fn step(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        assert_eq!(z.len(), self.zhat.len(), "state length");
        let p = &self.prediction;
        let z = MatrixView::<f64, S, U1>::from_slice_generic(z, self.zhat.shape_generic().0, U1);
        self.zhat.gemv(1.0, &p.pz, &z, 0.0);
        self.zhat.axpy(ground_acc, &p.pd, 1.0);
        let delay = self.law.delay_steps;
        if let Some(run) = &p.running {
            self.zhat.gemv(1.0, &run.readout, &self.running, 1.0);
        }
        if let Some(w) = &p.w_oldest {
            self.zhat.gemv(1.0, w, &self.pending.column(self.head), 1.0);
        }
        if let Some(w) = &p.w_newest {
            // The newest pending force u_{k−1} is the last one computed.
            self.zhat.gemv(1.0, w, &self.u_last, 1.0);
        }
        if let Some(ph) = &p.ph {
            self.zhat.gemv(1.0, ph, &self.zhat_prev, 1.0);
        }
        match &self.feedback {
            OwnedGains::Olc { kss } => self.u_new.gemv(-1.0, kss, &self.zhat, 0.0),
            OwnedGains::Molc { g1, g2 } => {
                self.u_new.copy_from(&self.u_last);
                self.u_new.gemv(-1.0, g1, &self.zhat_prev, 1.0);
                self.u_new.gemv(-1.0, g2, &self.zhat, 1.0);
            }
        }
        if let Some(run) = &p.running {
            // r ← A (r − A^{L−1} X u_oldest) + X u_new.
            self.running_scratch.copy_from(&self.running);
            self.running_scratch.gemv(-1.0, &run.oldest, &self.pending.column(self.head), 1.0);
            self.running.gemv(1.0, &run.a, &self.running_scratch, 0.0);
            self.running.gemv(1.0, &run.input, &self.u_new, 1.0);
        }
        if delay == 0 {
            self.u_out.copy_from(&self.u_new);
        } else {
            self.u_out.copy_from(&self.pending.column(self.head));
            self.pending.column_mut(self.head).copy_from(&self.u_new);
            self.head = (self.head + 1) % delay;
        }
        self.u_last.copy_from(&self.u_new);
        std::mem::swap(&mut self.zhat_prev, &mut self.zhat);
        self.u_out.as_slice()
    }
}
