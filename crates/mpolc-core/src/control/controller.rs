//! The six control laws of the paper behind one real-time [`Controller`]:
//! ideal OLC (Eq. 11) and MOLC (Eq. 31), delayed OLC and MOLC (Eq. 32–35), and the
//! predictive POLC (Eq. 42 + 44) and MPOLC (Eq. 43 + 45); and the compensations of
//! [`crate::control::compensators`], each run as one LTI law (child module `lti`).
//!
//! Delay convention (Eq. 32): the force computed at step k from z_k is applied at step
//! k + L. Forces u_m for m < L are zero, as are ẑ_m for m < L, z_{−1} and u_{−1}.
//!
//! The laws themselves are described in [`crate::control::law`] (re-exported here); the
//! controller as an LTI system and its closed loop are in the child module `realization`.

use nalgebra::allocator::Allocator;
use nalgebra::{Const, DMatrix, DefaultAllocator, Dim, Dyn, MatrixView, OMatrix, OVector, U1};
use thiserror::Error;

use crate::control::compensators::{self, CompensatorError, Synthesis};
pub use crate::control::law::{Algorithm, Compensation, Delay, Gains, Law};
use crate::control::predictor::{self, Feedback, PredictionMatrices, PredictorError};
use crate::numerics::linalg::{axpy, gemv};
use crate::structure::discretize::Discrete;
use crate::structure::model::StateSpace;

mod c_code;
mod lti;
mod realization;
pub use c_code::{CFilter, CSource, ExportError, Precision, c_array};
pub use realization::{ClosedWithForce, Realization};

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
    /// A compensation of [`crate::control::compensators`] could not be built.
    #[error(transparent)]
    Compensator(#[from] CompensatorError),
}

/// Why [`Controller::try_step`] refused a step.
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
pub enum StepError {
    /// The prediction or the force computed from this state and ground acceleration is not
    /// finite: the inputs are so large that the law overflows f64 (|z| ≈ 1e308).
    #[error(
        "the force computed from this state and ground acceleration overflows (not finite); the step was not taken"
    )]
    Overflow,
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

/// `m` in the controller's storage, `None` if it is exactly the identity. I·x is x, and
/// nalgebra's product by I gives x bit for bit (it adds only zeros), so the step copies or
/// adds instead: one 2n×2n product less per step for the uncompensated laws and the ZOH
/// predictor.
fn unless_identity<S: Dim>(m: &DMatrix<f64>, s: S) -> Option<OMatrix<f64, S, S>>
where
    DefaultAllocator: Allocator<S, S>,
{
    (!m.is_identity(0.0)).then(|| cast(m, s, s))
}

/// [A⁰X, A¹X, …, A^{L−1}X] for `delay` = L, in the controller's sizes.
fn powers<S: Dim, C: Dim>(a: &DMatrix<f64>, x: &DMatrix<f64>, delay: usize, s: S, c: C) -> Vec<OMatrix<f64, S, C>>
where
    DefaultAllocator: Allocator<S, C>,
{
    let mut term = x.clone();
    (0..delay)
        .map(|_| {
            let block = cast(&term, s, c);
            term = a * &term;
            block
        })
        .collect()
}

/// Column `slot` of the delay line as a contiguous view (what [`gemv`] reads).
fn slot<C: Dim>(pending: &OMatrix<f64, C, Dyn>, slot: usize) -> MatrixView<'_, f64, C, U1>
where
    DefaultAllocator: Allocator<C, Dyn>,
{
    let c = pending.shape_generic().0;
    let nc = c.value();
    MatrixView::from_slice_generic(&pending.as_slice()[slot * nc..(slot + 1) * nc], c, U1)
}

#[derive(Clone)]
struct Running<S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    a: OMatrix<f64, S, S>,
    /// A^i X for i = 0…L−1, the weights of the terms of the sum: the first, X, is the newest
    /// force's, the last, A^{L−1} X, the oldest force's.
    powers: Vec<OMatrix<f64, S, C>>,
    /// P_r, `None` for the identity (the ZOH predictor): ẑ gets r added.
    readout: Option<OMatrix<f64, S, S>>,
}

/// [`PredictionMatrices`] in the controller's storage.
#[derive(Clone)]
struct Prediction<S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    /// P_z, `None` for the identity (no compensation): ẑ starts as a copy of z.
    pz: Option<OMatrix<f64, S, S>>,
    pd: OVector<f64, S>,
    running: Option<Running<S, C>>,
    w_oldest: Option<OMatrix<f64, S, C>>,
    /// W_n. It multiplies MOLC's increment base u_{k−1} − G₁ẑ_{k−1} rather than u_{k−1}:
    /// the only predictor with a W_n (MOLC trapezoid) has P_h = −W_n G₁, so
    /// W_n u_{k−1} + P_h ẑ_{k−1} is W_n times the base the law computes anyway, and the
    /// 2n×2n product P_h ẑ_{k−1} is not needed ([`Prediction::new`] checks the identity).
    w_newest: Option<OMatrix<f64, S, C>>,
    /// W_a: weight of the force applied in the previous step (fractional design delays).
    w_applied: Option<OMatrix<f64, S, C>>,
}

impl<S: Dim, C: Dim> Prediction<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    /// # Panics
    /// If P_h is not −W_n G₁ (to 1e-12 of its norm), with `g1` MOLC's G₁: the step relies
    /// on it.
    fn new(p: &PredictionMatrices, g1: Option<&DMatrix<f64>>, delay: usize, s: S, c: C) -> Self {
        if let Some(ph) = &p.ph {
            let (Some(w), Some(g1)) = (&p.w_newest, g1) else { panic!("P_h without W_n and G₁") };
            let mismatch = (ph + w * g1).norm();
            assert!(mismatch <= 1e-12 * ph.norm(), "P_h is not −W_n G₁ (off by {mismatch:e})");
        }
        Self {
            pz: unless_identity(&p.pz, s),
            pd: OVector::from_iterator_generic(s, U1, p.pd.iter().copied()),
            running: p.running.as_ref().map(|r| Running {
                a: cast(&r.a, s, s),
                powers: powers(&r.a, &r.input, delay, s, c),
                readout: unless_identity(&r.readout, s),
            }),
            w_oldest: p.w_oldest.as_ref().map(|w| cast(w, s, c)),
            w_newest: p.w_newest.as_ref().map(|w| cast(w, s, c)),
            w_applied: p.w_applied.as_ref().map(|w| cast(w, s, c)),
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
    /// The same sum over the forces computed since the last refresh, each added once with
    /// its final weight (see [`Controller::commit`]); `fresh_count` forces so far.
    fresh: OVector<f64, S>,
    fresh_count: usize,
    /// The force computed last (u_{k−1} in Eq. 31/43).
    u_last: OVector<f64, C>,
    /// MOLC's increment base u_{k−1} − G₁ẑ_{k−1} of the current computation.
    base: OVector<f64, C>,
    u_new: OVector<f64, C>,
    u_out: OVector<f64, C>,
    /// |u_j| ≤ limit_j (units of u), applied to each force as it is computed; `None`:
    /// unlimited.
    limits: Option<OVector<f64, C>>,
    /// A compensation of [`crate::control::compensators`]: then the law is this LTI system
    /// and the fields above only carry the sizes and the last forces.
    lti: Option<lti::LtiRun>,
}

impl Controller {
    /// Builds the controller for `law` on the plant `discrete` (Eq. 5) with continuous
    /// matrices `continuous` (B_c, E_c are used by the trapezoid predictor) and `gains`.
    ///
    /// # Errors
    /// [`ControllerError`] if the gains do not match the algorithm or the trapezoid
    /// predictor's implicit equation is singular; for the compensations that design their
    /// own LQR (`augmented`, `pade`, `thiran`) use [`Controller::designed`].
    pub fn new(
        continuous: &StateSpace,
        discrete: &Discrete,
        gains: Gains<'_>,
        law: Law,
    ) -> Result<Self, ControllerError> {
        Self::designed(continuous, discrete, gains, law, None)
    }

    /// [`Controller::new`] with the weights and the Padé order that the compensations
    /// `augmented`, `pade` and `thiran` design their LQR with (`docs/compensation.md`).
    ///
    /// # Errors
    /// As [`Controller::new`], and [`ControllerError::Compensator`] when a compensation
    /// cannot be built (an OLC-only one asked of MOLC, no weights, a failed Riccati equation).
    pub fn designed(
        continuous: &StateSpace,
        discrete: &Discrete,
        gains: Gains<'_>,
        law: Law,
        synthesis: Option<&Synthesis<'_>>,
    ) -> Result<Self, ControllerError> {
        assert!(
            discrete.b_previous.is_none(),
            "a controller is designed on the plant of Eq. (5), without an input fraction"
        );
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
        if law.compensation.is_lti() && law.delay > Delay::ZERO {
            let built = compensators::build(continuous, discrete, fb, law, synthesis)?;
            let mut c = Self::build(law, &predictor::uncompensated(states), fb, Dyn(states), Dyn(nc));
            c.lti = Some(lti::LtiRun::new(built));
            return Ok(c);
        }
        let prediction = match law.effective_predictor() {
            Some(p) => predictor::predictive(continuous, discrete, fb, p, law.delay)?,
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
        let identity = || DMatrix::identity(S, S);
        let prediction = PredictionMatrices {
            pz: self.prediction.pz.clone().unwrap_or_else(identity),
            pd: self.prediction.pd.clone(),
            running: self.prediction.running.as_ref().map(|r| predictor::RunningSum {
                a: r.a.clone(),
                input: r.powers[0].clone(),
                readout: r.readout.clone().unwrap_or_else(identity),
            }),
            w_oldest: self.prediction.w_oldest.clone(),
            w_newest: self.prediction.w_newest.clone(),
            w_applied: self.prediction.w_applied.clone(),
            // The step reads W_n only; P_h = −W_n G₁ was checked when this controller was
            // built, and rebuilding P_h here would only check −W_n G₁ against itself.
            ph: None,
        };
        let fb = match &self.feedback {
            OwnedGains::Olc { kss } => Feedback::Olc { kss },
            OwnedGains::Molc { g1, g2 } => Feedback::Molc { g1, g2 },
        };
        let mut fixed = Controller::build(self.law, &prediction, fb, Const::<S>, Const::<C>);
        fixed.lti = self.lti.clone();
        Some(match self.input_limits() {
            Some(l) => fixed.with_input_limits(l),
            None => fixed,
        })
    }
}

impl<S: Dim, C: Dim> Controller<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    fn build(law: Law, prediction: &PredictionMatrices, fb: Feedback<'_>, s: S, c: C) -> Self {
        let g1 = match fb {
            Feedback::Olc { .. } => None,
            Feedback::Molc { g1, .. } => Some(g1),
        };
        let feedback = match fb {
            Feedback::Olc { kss } => OwnedGains::Olc { kss: cast(kss, c, s) },
            Feedback::Molc { g1, g2 } => OwnedGains::Molc { g1: cast(g1, c, s), g2: cast(g2, c, s) },
        };
        let zeros_s = || OVector::<f64, S>::zeros_generic(s, U1);
        let zeros_c = || OVector::<f64, C>::zeros_generic(c, U1);
        Self {
            law,
            prediction: Prediction::new(prediction, g1, law.delay.whole_steps(), s, c),
            feedback,
            zhat_prev: zeros_s(),
            zhat: zeros_s(),
            pending: OMatrix::zeros_generic(c, Dyn(law.delay.whole_steps())),
            head: 0,
            running: zeros_s(),
            running_scratch: zeros_s(),
            fresh: zeros_s(),
            fresh_count: 0,
            u_last: zeros_c(),
            base: zeros_c(),
            u_new: zeros_c(),
            u_out: zeros_c(),
            limits: None,
            lti: None,
        }
    }

    /// The same controller with each computed force clipped to |u_j| ≤ `limits[j]` (units of
    /// u; the force limit of an actuator divided by its force factor). A memoryless clip
    /// commutes with the delay line, so the pending forces, MOLC's u_{k−1} and the
    /// predictor's sums all hold the forces that will really act. The realizations
    /// ([`Controller::realization`]) describe the unclipped, linear law.
    ///
    /// # Panics
    /// If `limits` does not have one positive value per actuator.
    pub fn with_input_limits(mut self, limits: &[f64]) -> Self {
        assert_eq!(limits.len(), self.u_out.len(), "one limit per actuator");
        assert!(limits.iter().all(|&l| l > 0.0), "limits must be positive");
        self.limits = Some(OVector::from_iterator_generic(self.u_out.shape_generic().0, U1, limits.iter().copied()));
        self
    }

    /// The input limits of [`Controller::with_input_limits`], if any.
    pub fn input_limits(&self) -> Option<&[f64]> {
        self.limits.as_ref().map(|l| l.as_slice())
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
        self.fresh.fill(0.0);
        self.fresh_count = 0;
        self.u_last.fill(0.0);
        self.u_out.fill(0.0);
        if let Some(run) = &mut self.lti {
            run.reset();
        }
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
    // Always inlined, with `compute` and `commit`, so that the simulation loop compiled per
    // instruction set (`simulate::Loop`) covers the controller too.
    #[inline(always)]
    pub fn step(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        self.compute(z, ground_acc);
        self.commit(true)
    }

    /// [`Controller::step`] that refuses a step whose prediction ẑ or computed force is not
    /// finite, instead of letting ±∞ or NaN into the delay line, the running sum and the
    /// previous prediction, from where they would come out of every later step. A refused
    /// step leaves the controller as it was (the force is computed first and committed only
    /// when finite), so it can go on with other inputs; no allocation, and the check is one
    /// pass over 2n + n_c numbers.
    ///
    /// # Errors
    /// [`StepError::Overflow`] when ẑ or the force is not finite.
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    #[inline(always)]
    pub fn try_step(&mut self, z: &[f64], ground_acc: f64) -> Result<&[f64], StepError> {
        self.compute(z, ground_acc);
        let finite = |v: &[f64]| v.iter().fold(true, |ok, x| ok & x.is_finite());
        if !(finite(self.u_new.as_slice()) && finite(self.zhat.as_slice())) {
            return Err(StepError::Overflow);
        }
        Ok(self.commit(true))
    }

    /// [`Controller::step`] without the refresh: a linear time-invariant map of the state
    /// (without input limits), which [`Controller::realize`] samples.
    fn advance(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        self.compute(z, ground_acc);
        self.commit(false)
    }

    /// The force the law computes from z_k and d_k now (u_{k+L}, clipped), into `u_new`, with
    /// ẑ into `zhat`; the controller's state is not changed.
    #[inline(always)]
    pub(crate) fn compute(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        assert_eq!(z.len(), self.zhat.len(), "state length");
        if let Some(run) = &mut self.lti {
            self.u_new.as_mut_slice().copy_from_slice(run.compute(z));
            self.clip();
            return self.u_new.as_slice();
        }
        let p = &self.prediction;
        let z = MatrixView::<f64, S, U1>::from_slice_generic(z, self.zhat.shape_generic().0, U1);
        if let OwnedGains::Molc { g1, .. } = &self.feedback {
            self.base.copy_from(&self.u_last);
            gemv(&mut self.base, -1.0, g1, &self.zhat_prev, 1.0);
        }
        match &p.pz {
            Some(pz) => gemv(&mut self.zhat, 1.0, pz, &z, 0.0),
            None => self.zhat.copy_from(&z),
        }
        axpy(&mut self.zhat, ground_acc, &p.pd);
        if let Some(run) = &p.running {
            match &run.readout {
                Some(readout) => gemv(&mut self.zhat, 1.0, readout, &self.running, 1.0),
                None => self.zhat += &self.running,
            }
        }
        if let Some(w) = &p.w_oldest {
            gemv(&mut self.zhat, 1.0, w, &slot(&self.pending, self.head), 1.0);
        }
        if let Some(w) = &p.w_newest {
            // W_n u_{k−1} + P_h ẑ_{k−1} (u_{k−1}, the newest pending force, is the last one
            // computed).
            gemv(&mut self.zhat, 1.0, w, &self.base, 1.0);
        }
        if let Some(w) = &p.w_applied {
            // u_out still holds the force applied in the previous step.
            gemv(&mut self.zhat, 1.0, w, &self.u_out, 1.0);
        }
        match &self.feedback {
            OwnedGains::Olc { kss } => gemv(&mut self.u_new, -1.0, kss, &self.zhat, 0.0),
            OwnedGains::Molc { g2, .. } => {
                // Eq. (31)/(43): u_k = u_{k−1} − G₁ẑ_{k−1} − G₂ẑ_k.
                self.u_new.copy_from(&self.base);
                gemv(&mut self.u_new, -1.0, g2, &self.zhat, 1.0);
            }
        }
        self.clip();
        self.u_new.as_slice()
    }

    /// The input limits applied to the force just computed.
    #[inline(always)]
    fn clip(&mut self) {
        if let Some(limits) = &self.limits {
            for (u, &l) in self.u_new.iter_mut().zip(limits.iter()) {
                *u = u.clamp(-l, l);
            }
        }
    }

    /// Moves the controller on by one step with the force of [`Controller::compute`] and
    /// returns u_k, the force applied now; with `refresh` (every real step) it also keeps the
    /// running sum true to the direct sum.
    ///
    /// The refresh: the running sum's recurrence subtracts at every step the term it added L
    /// steps earlier; for modes of A on the unit circle (no damping, a rigid-body mode) the
    /// rounding of those subtractions never decays, and r would drift away from the sum it
    /// stands for. So a second sum f over the forces computed since the last refresh is built
    /// by additions only: the c-th of them (c = 0…L−1) enters with the weight A^{L−1−c} X it
    /// has in r once the window is complete. When f holds L forces it is the whole window and
    /// replaces r: no rounding outlives L steps. That costs one 2n × n_c product a step.
    #[inline(always)]
    fn commit(&mut self, refresh: bool) -> &[f64] {
        if let Some(run) = &mut self.lti {
            run.commit(self.u_new.as_slice(), self.u_out.as_mut_slice());
            self.u_last.copy_from(&self.u_new);
            return self.u_out.as_slice();
        }
        let p = &self.prediction;
        let delay = self.law.delay.whole_steps();
        if let Some(run) = &p.running {
            // r ← A (r − A^{L−1} X u_oldest) + X u_new.
            self.running_scratch.copy_from(&self.running);
            gemv(&mut self.running_scratch, -1.0, &run.powers[delay - 1], &slot(&self.pending, self.head), 1.0);
            gemv(&mut self.running, 1.0, &run.a, &self.running_scratch, 0.0);
            gemv(&mut self.running, 1.0, &run.powers[0], &self.u_new, 1.0);
            if refresh {
                gemv(&mut self.fresh, 1.0, &run.powers[delay - 1 - self.fresh_count], &self.u_new, 1.0);
                self.fresh_count += 1;
            }
            if refresh && self.fresh_count == delay {
                std::mem::swap(&mut self.running, &mut self.fresh);
                self.fresh.fill(0.0);
                self.fresh_count = 0;
            }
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
