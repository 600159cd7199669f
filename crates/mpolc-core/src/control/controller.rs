//! The six control laws of the paper behind one real-time [`Controller`]:
//! ideal OLC (Eq. 11) and MOLC (Eq. 31), delayed OLC and MOLC (Eq. 32–35), and the
//! predictive POLC (Eq. 42 + 44) and MPOLC (Eq. 43 + 45); and the compensations of
//! [`crate::control::compensators`], each run as one LTI law.
//!
//! Delay convention (Eq. 32): the force computed at step k from z_k is applied at step
//! k + L. Forces u_m for m < L are zero, as are ẑ_m for m < L, z_{−1} and u_{−1}.
//!
//! This is the design side: the controller puts the gains and the predictor's matrices in
//! the sized storage of the no_std kernel's [`LawStep`] (`mpolc_kernel::law`, which holds
//! the step itself: prediction, law, delay line, running sum, clipping) and delegates every
//! step to it. The laws themselves are described in [`crate::control::law`] (re-exported
//! here); the controller as an LTI system and its closed loop are in the child module
//! `realization`, the exported C in `c_code`.

use mpolc_kernel::law::{LawStep, LtiStep, OwnedGains, Prediction, Running};
use mpolc_kernel::linalg::dispatched_unless_fixed;
use nalgebra::allocator::Allocator;
use nalgebra::{Const, DMatrix, DefaultAllocator, Dim, Dyn, OMatrix, OVector, U1};
use thiserror::Error;

use crate::control::compensators::{self, CompensatorError, Synthesis};
pub use crate::control::law::{Algorithm, Compensation, Delay, Gains, Law};
use crate::control::predictor::{self, Feedback, PredictionMatrices, PredictorError};
use crate::structure::discretize::Discrete;
use crate::structure::model::StateSpace;

mod c_code;
mod realization;
pub(crate) use c_code::GROUND_NOT_READ;
pub use c_code::{CFilter, CSource, Precision, c_array};
/// The allocations a controller with state dimension `S` and `C` actuators needs: with
/// `S = C = Dyn` (any model, sized at construction) or `Const<N>` (fixed size, no
/// indirection); the kernel's `LawStorage`.
pub use mpolc_kernel::law::LawStorage as ControllerStorage;
/// Why [`Controller::try_step`] refused a step (the kernel's).
pub use mpolc_kernel::law::StepError;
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

/// A closed loop x_{k+1} = Φ x_k + Γ d_k as (Φ, Γ).
pub type ClosedLoop = (DMatrix<f64>, DMatrix<f64>);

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

/// [`PredictionMatrices`] in the kernel's storage, for a delay of `delay` whole steps.
///
/// # Panics
/// If P_h is not −W_n G₁ (to 1e-12 of its norm), with `g1` MOLC's G₁: the kernel's step
/// relies on it (it multiplies W_n by the base u_{k−1} − G₁ẑ_{k−1} instead).
fn prediction<S: Dim, C: Dim>(
    p: &PredictionMatrices,
    g1: Option<&DMatrix<f64>>,
    delay: usize,
    s: S,
    c: C,
) -> Prediction<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    if let Some(ph) = &p.ph {
        let (Some(w), Some(g1)) = (&p.w_newest, g1) else { panic!("P_h without W_n and G₁") };
        let mismatch = (ph + w * g1).norm();
        assert!(mismatch <= 1e-12 * ph.norm(), "P_h is not −W_n G₁ (off by {mismatch:e})");
    }
    Prediction {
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
    /// The law's matrices and state, and its step.
    kernel: LawStep<S, C>,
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
            let lti = Some(LtiStep::new(built));
            return Ok(Self::build(law, &predictor::uncompensated(states), fb, lti, Dyn(states), Dyn(nc)));
        }
        let prediction = match law.effective_predictor() {
            Some(p) => predictor::predictive(continuous, discrete, fb, p, law.delay)?,
            None => predictor::uncompensated(states),
        };
        Ok(Self::build(law, &prediction, fb, None, Dyn(states), Dyn(nc)))
    }

    /// The same controller with sizes fixed at compile time: `S` states and `C` actuators.
    /// `None` if the sizes differ from this controller's.
    pub fn fixed<const S: usize, const C: usize>(&self) -> Option<Controller<Const<S>, Const<C>>> {
        if self.states() != S || self.actuators() != C {
            return None;
        }
        let identity = || DMatrix::identity(S, S);
        let p = self.kernel.prediction();
        let prediction = PredictionMatrices {
            pz: p.pz.clone().unwrap_or_else(identity),
            pd: p.pd.clone(),
            running: p.running.as_ref().map(|r| predictor::RunningSum {
                a: r.a.clone(),
                input: r.powers[0].clone(),
                readout: r.readout.clone().unwrap_or_else(identity),
            }),
            w_oldest: p.w_oldest.clone(),
            w_newest: p.w_newest.clone(),
            w_applied: p.w_applied.clone(),
            // The step reads W_n only; P_h = −W_n G₁ was checked when this controller was
            // built, and rebuilding P_h here would only check −W_n G₁ against itself.
            ph: None,
        };
        let fb = match self.kernel.feedback() {
            OwnedGains::Olc { kss } => Feedback::Olc { kss },
            OwnedGains::Molc { g1, g2 } => Feedback::Molc { g1, g2 },
        };
        let lti = self.kernel.lti().cloned();
        let fixed = Controller::build(self.law, &prediction, fb, lti, Const::<S>, Const::<C>);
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
    /// The controller of `law` from the design's matrices, in sizes `s`, `c`; `lti`, a
    /// compensated law that takes the step's place.
    fn build(law: Law, prediction: &PredictionMatrices, fb: Feedback<'_>, lti: Option<LtiStep>, s: S, c: C) -> Self {
        let (feedback, g1) = match fb {
            Feedback::Olc { kss } => (OwnedGains::Olc { kss: cast(kss, c, s) }, None),
            Feedback::Molc { g1, g2 } => (OwnedGains::Molc { g1: cast(g1, c, s), g2: cast(g2, c, s) }, Some(g1)),
        };
        let delay = law.delay.whole_steps();
        let prediction = self::prediction(prediction, g1, delay, s, c);
        Self { law, kernel: LawStep::new(prediction, feedback, delay, lti) }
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
        self.kernel.set_limits(Some(limits));
        self
    }

    /// The input limits of [`Controller::with_input_limits`], if any.
    pub fn input_limits(&self) -> Option<&[f64]> {
        self.kernel.limits()
    }

    /// The law this controller runs.
    pub fn law(&self) -> Law {
        self.law
    }

    /// Number of states 2n the controller expects.
    pub fn states(&self) -> usize {
        self.kernel.states()
    }

    /// Number of control forces n_c it returns.
    pub fn actuators(&self) -> usize {
        self.kernel.actuators()
    }

    /// Back to the state before the first step.
    pub fn reset(&mut self) {
        self.kernel.reset();
    }

    /// The force computed by the last [`Controller::step`] (u_{m+L}, to be applied L steps
    /// later by design).
    pub fn computed(&self) -> &[f64] {
        self.kernel.computed()
    }

    /// One control step at step m: takes the measured state z_m (2n, m and m/s) and the
    /// measured ground acceleration d_m (m/s²), computes u_{m+L} (Eq. 11, 31–35, 42–45) and
    /// returns u_m, the control input to apply during step m (n_c values): the kernel's
    /// [`LawStep::step`]. On dynamic sizes the whole step is one dispatch to the machine's
    /// instruction set (pulp), not one per product.
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    // Always inlined: a fixed-size step into its caller, without a dispatch.
    #[inline(always)]
    pub fn step(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        self.on_kernel(
            #[inline(always)]
            |k| k.step(z, ground_acc),
        )
    }

    /// [`Controller::step`] without its dispatch, for the callers that run in one already:
    /// the loops compiled per instruction set (`simulate::Loop`, `hardware_loop::BuiltLoop`)
    /// and [`EstimatedController::step`](crate::devices::estimator::EstimatedController::step).
    #[inline(always)]
    pub(crate) fn step_dispatched(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        self.kernel.step(z, ground_acc)
    }

    /// [`Controller::step`] that refuses a step whose prediction ẑ or computed force is not
    /// finite, instead of letting ±∞ or NaN into the delay line, the running sum and the
    /// previous prediction, from where they would come out of every later step. A refused
    /// step leaves the controller as it was (the force is computed first and committed only
    /// when finite), so it can go on with other inputs; no allocation, and the check is one
    /// pass over 2n + n_c numbers ([`LawStep::try_step`]).
    ///
    /// # Errors
    /// [`StepError::Overflow`] when ẑ or the force is not finite.
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    #[inline(always)]
    pub fn try_step(&mut self, z: &[f64], ground_acc: f64) -> Result<&[f64], StepError> {
        self.on_kernel(
            #[inline(always)]
            |k| k.try_step(z, ground_acc),
        )
    }

    /// [`Controller::step`] without the refresh: a linear time-invariant map of the state
    /// (without input limits), which [`Controller::realize`] samples.
    fn advance(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        self.on_kernel(
            #[inline(always)]
            |k| {
                k.compute(z, ground_acc);
                k.commit(false)
            },
        )
    }

    /// `f` on the kernel's step, in one dispatch when a size is dynamic
    /// ([`dispatched_unless_fixed`]).
    #[inline(always)]
    fn on_kernel<'a, R>(&'a mut self, f: impl FnOnce(&'a mut LawStep<S, C>) -> R) -> R {
        let kernel = &mut self.kernel;
        dispatched_unless_fixed::<S, C, U1, _>(
            #[inline(always)]
            move || f(kernel),
        )
    }
}
