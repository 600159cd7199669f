//! The step of the paper's six laws (mpolc-core's `control::controller` designs them and
//! gives the equations): ideal OLC (Eq. 11) and MOLC (Eq. 31), delayed OLC and MOLC
//! (Eq. 32–35), the predictive POLC (Eq. 42 + 44) and MPOLC (Eq. 43 + 45), and the
//! compensations of mpolc-core's `control::compensators`, each an LTI law ([`lti`]).
//!
//! Delay convention (Eq. 32): the force computed at step k from z_k is applied at step
//! k + L. At step k the law predicts, from the measured state z_k (m, m/s) and ground
//! acceleration d_k (m/s²),
//!
//! ẑ_k = P_z z_k + P_d d_k + P_r r_k + W_o u_{k−L} + W_n (u_{k−1} − G₁ẑ_{k−1}) + W_a ū_{k−1},
//!
//! with r_k the running sum over the L pending forces (Eq. 44–45 and the ZOH predictor), u_{k−L}
//! the oldest of them, ū_{k−1} the force applied in the previous step (fractional design
//! delays); each term is there only when the predictor has it. Then it computes
//! u_{k+L} = −K_ss ẑ_k (OLC) or u_{k+L} = u_{k−1} − G₁ẑ_{k−1} − G₂ẑ_k (MOLC), clipped to
//! |u_j| ≤ limit_j, and moves the sum on: r ← A (r − A^{L−1} X u_{k−L}) + X u_{k+L}.
//! Forces u_m for m < L are zero, as are ẑ_m for m < L, z_{−1} and u_{−1}.
//!
//! [`LawStep::new`] takes the matrices in the step's storage, sized once; a step allocates
//! nothing and uses only +, −, ×, comparisons and copies.

use alloc::vec::Vec;
use core::fmt;

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, Dyn, MatrixView, OMatrix, OVector, U1};

use crate::linalg::{axpy, axpy_onto, copy, gemv, gemv_onto};

pub mod lti;

pub use lti::{Layout, LtiLaw, LtiStep};

/// Why [`LawStep::try_step`] refused a step. Its `Display` and `Error` are written out, not
/// derived with thiserror as mpolc-core's errors are: the kernel then has no procedural
/// macro to compile (syn and its kin took 3 of the 19 CPU-seconds of its no_std check).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepError {
    /// The prediction or the force computed from this state and ground acceleration is not
    /// finite: the inputs are so large that the law overflows f64 (|z| ≈ 1e308).
    Overflow,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Overflow => f.write_str(
                "the force computed from this state and ground acceleration overflows (not finite); the step was not taken",
            ),
        }
    }
}

impl core::error::Error for StepError {}

/// The allocations a law with state dimension `S` and `C` actuators needs: with
/// `S = C = Dyn` (any model, sized at construction) or `Const<N>` (fixed size, no indirection).
pub trait LawStorage<S: Dim, C: Dim>:
    Allocator<S, S> + Allocator<S> + Allocator<C, S> + Allocator<S, C> + Allocator<C> + Allocator<C, Dyn>
{
}

impl<S: Dim, C: Dim> LawStorage<S, C> for DefaultAllocator where
    DefaultAllocator:
        Allocator<S, S> + Allocator<S> + Allocator<C, S> + Allocator<S, C> + Allocator<C> + Allocator<C, Dyn>
{
}

/// The predictor's running sum r (Eq. 44–45, the ZOH predictor's sum): r ← A (r − A^{L−1} X
/// u_{k−L}) + X u_{k+L}, read as P_r r.
#[derive(Debug, Clone)]
pub struct Running<S: Dim, C: Dim>
where
    DefaultAllocator: LawStorage<S, C>,
{
    /// A of the sum's recurrence (S × S).
    pub a: OMatrix<f64, S, S>,
    /// A^i X for i = 0…L−1, the weights of the terms of the sum: the first, X, is the newest
    /// force's, the last, A^{L−1} X, the oldest force's (S × C each, per unit of u).
    pub powers: Vec<OMatrix<f64, S, C>>,
    /// P_r, `None` for the identity (the ZOH predictor): ẑ gets r added.
    pub readout: Option<OMatrix<f64, S, S>>,
}

/// The prediction of ẑ_k (module docs) in the step's storage.
#[derive(Debug, Clone)]
pub struct Prediction<S: Dim, C: Dim>
where
    DefaultAllocator: LawStorage<S, C>,
{
    /// P_z, `None` for the identity (no compensation): ẑ starts as a copy of z.
    pub pz: Option<OMatrix<f64, S, S>>,
    /// P_d (per m/s² of ground acceleration).
    pub pd: OVector<f64, S>,
    /// The running sum, `None` without a predictor.
    pub running: Option<Running<S, C>>,
    /// W_o: weight of the oldest pending force.
    pub w_oldest: Option<OMatrix<f64, S, C>>,
    /// W_n. It multiplies MOLC's increment base u_{k−1} − G₁ẑ_{k−1} rather than u_{k−1}:
    /// the only predictor with a W_n (MOLC trapezoid) has P_h = −W_n G₁, so
    /// W_n u_{k−1} + P_h ẑ_{k−1} is W_n times the base the law computes anyway (the
    /// designer checks the identity).
    pub w_newest: Option<OMatrix<f64, S, C>>,
    /// W_a: weight of the force applied in the previous step (fractional design delays).
    pub w_applied: Option<OMatrix<f64, S, C>>,
}

/// The feedback gains in the step's storage (C × S, units of u per unit of state).
#[derive(Debug, Clone)]
pub enum OwnedGains<S: Dim, C: Dim>
where
    DefaultAllocator: LawStorage<S, C>,
{
    /// OLC: u = −K_ss ẑ (Eq. 11).
    Olc {
        /// K_ss.
        kss: OMatrix<f64, C, S>,
    },
    /// MOLC: u_k = u_{k−1} − G₁ẑ_{k−1} − G₂ẑ_k (Eq. 31).
    Molc {
        /// G₁.
        g1: OMatrix<f64, C, S>,
        /// G₂.
        g2: OMatrix<f64, C, S>,
    },
}

/// What a law carries from one step to the next (m, m/s for states; units of u for forces).
#[derive(Debug, Clone)]
pub struct LawState<S: Dim, C: Dim>
where
    DefaultAllocator: LawStorage<S, C>,
{
    /// ẑ of the previous computation (ẑ_{k−1}); zero before the first step.
    pub zhat_prev: OVector<f64, S>,
    /// Forces waiting in the delay line, columns in a ring starting at `head` (oldest).
    pub pending: OMatrix<f64, C, Dyn>,
    /// Column of the oldest pending force.
    pub head: usize,
    /// The running sum r over the pending forces (used only with a running sum).
    pub running: OVector<f64, S>,
    /// The same sum over the forces computed since the last refresh, each added once with
    /// its final weight (see [`LawStep::commit`]).
    pub fresh: OVector<f64, S>,
    /// Forces in `fresh` so far.
    pub fresh_count: usize,
    /// The force computed last (u_{k−1} in Eq. 31/43).
    pub u_last: OVector<f64, C>,
    /// The force applied in the last step.
    pub u_out: OVector<f64, C>,
}

/// Column `slot` of the delay line as a contiguous view (what [`gemv`] reads).
// Always inlined: left out of line in the loop as built (14 instructions of a Table 1
// MPOLC step, callgrind), though not in the paper's loop.
#[inline(always)]
fn slot<C: Dim>(pending: &OMatrix<f64, C, Dyn>, slot: usize) -> MatrixView<'_, f64, C, U1>
where
    DefaultAllocator: Allocator<C, Dyn>,
{
    let c = pending.shape_generic().0;
    let nc = c.value();
    MatrixView::from_slice_generic(&pending.as_slice()[slot * nc..(slot + 1) * nc], c, U1)
}

/// One law's matrices and state in sizes `S` (2n states) and `C` (n_c actuators): the
/// real-time step of mpolc-core's `Controller` (module docs).
#[derive(Debug, Clone)]
pub struct LawStep<S: Dim = Dyn, C: Dim = Dyn>
where
    DefaultAllocator: LawStorage<S, C>,
{
    prediction: Prediction<S, C>,
    feedback: OwnedGains<S, C>,
    /// |u_j| ≤ limit_j (units of u), applied to each force as it is computed; `None`:
    /// unlimited.
    limits: Option<OVector<f64, C>>,
    /// A compensated law: then the step is this LTI system and the fields above only carry
    /// the sizes and the last forces.
    lti: Option<LtiStep>,
    /// The state carried between steps (public for realizations, which sample the step
    /// from chosen states).
    pub state: LawState<S, C>,
    zhat: OVector<f64, S>,
    running_scratch: OVector<f64, S>,
    /// MOLC's increment base u_{k−1} − G₁ẑ_{k−1} of the current computation.
    base: OVector<f64, C>,
    u_new: OVector<f64, C>,
}

impl<S: Dim, C: Dim> LawStep<S, C>
where
    DefaultAllocator: LawStorage<S, C>,
{
    /// The law of `prediction` and `feedback` with a delay of `delay` = L whole steps, at
    /// rest; `lti`, a compensated law that then takes the step's place (the other matrices
    /// only size it).
    ///
    /// # Panics
    /// If a running sum does not have L powers or the gains do not have the prediction's
    /// states.
    pub fn new(prediction: Prediction<S, C>, feedback: OwnedGains<S, C>, delay: usize, lti: Option<LtiStep>) -> Self {
        let s = prediction.pd.shape_generic().0;
        let (OwnedGains::Olc { kss: gain } | OwnedGains::Molc { g1: gain, .. }) = &feedback;
        let (c, states) = gain.shape_generic();
        assert_eq!(states.value(), s.value(), "gains and prediction sizes");
        if let Some(run) = &prediction.running {
            assert_eq!(run.powers.len(), delay, "one power of A per pending force");
        }
        let zeros_s = || OVector::<f64, S>::zeros_generic(s, U1);
        let zeros_c = || OVector::<f64, C>::zeros_generic(c, U1);
        let state = LawState {
            zhat_prev: zeros_s(),
            pending: OMatrix::zeros_generic(c, Dyn(delay)),
            head: 0,
            running: zeros_s(),
            fresh: zeros_s(),
            fresh_count: 0,
            u_last: zeros_c(),
            u_out: zeros_c(),
        };
        Self {
            prediction,
            feedback,
            limits: None,
            lti,
            state,
            zhat: zeros_s(),
            running_scratch: zeros_s(),
            base: zeros_c(),
            u_new: zeros_c(),
        }
    }

    /// The prediction's matrices.
    pub fn prediction(&self) -> &Prediction<S, C> {
        &self.prediction
    }

    /// The feedback gains.
    pub fn feedback(&self) -> &OwnedGains<S, C> {
        &self.feedback
    }

    /// The compensated law, if the step is one.
    pub fn lti(&self) -> Option<&LtiStep> {
        self.lti.as_ref()
    }

    /// The compensated law, if the step is one, to set its state.
    pub fn lti_mut(&mut self) -> Option<&mut LtiStep> {
        self.lti.as_mut()
    }

    /// Clips each computed force to |u_j| ≤ `limits[j]` (units of u) from now on; `None`:
    /// unlimited.
    ///
    /// # Panics
    /// If `limits` does not have one positive value per actuator.
    pub fn set_limits(&mut self, limits: Option<&[f64]>) {
        let c = self.u_new.shape_generic().0;
        self.limits = limits.map(|l| {
            assert_eq!(l.len(), c.value(), "one limit per actuator");
            assert!(l.iter().all(|&l| l > 0.0), "limits must be positive");
            OVector::from_iterator_generic(c, U1, l.iter().copied())
        });
    }

    /// The input limits of [`LawStep::set_limits`] (units of u), if any.
    pub fn limits(&self) -> Option<&[f64]> {
        self.limits.as_ref().map(|l| l.as_slice())
    }

    /// Number of states 2n the law expects.
    pub fn states(&self) -> usize {
        self.zhat.len()
    }

    /// Number of control forces n_c it returns.
    pub fn actuators(&self) -> usize {
        self.u_new.len()
    }

    /// L, the whole steps of the delay line.
    pub fn delay(&self) -> usize {
        self.state.pending.ncols()
    }

    /// Back to the state before the first step.
    pub fn reset(&mut self) {
        let state = &mut self.state;
        state.zhat_prev.fill(0.0);
        state.pending.fill(0.0);
        state.head = 0;
        state.running.fill(0.0);
        state.fresh.fill(0.0);
        state.fresh_count = 0;
        state.u_last.fill(0.0);
        state.u_out.fill(0.0);
        if let Some(run) = &mut self.lti {
            run.reset();
        }
    }

    /// The force computed by the last step (u_{m+L}, units of u, to be applied L steps
    /// later by design).
    pub fn computed(&self) -> &[f64] {
        self.state.u_last.as_slice()
    }

    /// One control step at step m: takes the measured state z_m (2n, m and m/s) and the
    /// measured ground acceleration d_m (m/s²), computes u_{m+L} (Eq. 11, 31–35, 42–45) and
    /// returns u_m, the control input to apply during step m (n_c values, units of u).
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    // Always inlined, with `compute` and `commit`, so that the simulation loop compiled per
    // instruction set (mpolc-core's `simulate::Loop`) covers the law too.
    #[inline(always)]
    pub fn step(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        self.compute(z, ground_acc);
        self.commit(true)
    }

    /// [`LawStep::step`] that refuses a step whose prediction ẑ or computed force is not
    /// finite, instead of letting ±∞ or NaN into the delay line, the running sum and the
    /// previous prediction. A refused step leaves the law as it was (the force is computed
    /// first and committed only when finite); the check is one pass over 2n + n_c numbers.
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

    /// The force the law computes from z_k (2n, m and m/s) and d_k (m/s²) now (u_{k+L},
    /// units of u, clipped; module docs), with ẑ_k; the law's state is not changed until
    /// [`LawStep::commit`].
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    #[inline(always)]
    pub fn compute(&mut self, z: &[f64], ground_acc: f64) -> &[f64] {
        assert_eq!(z.len(), self.zhat.len(), "state length");
        if let Some(run) = &mut self.lti {
            copy(self.u_new.as_mut_slice(), run.compute(z));
            self.clip();
            return self.u_new.as_slice();
        }
        let (p, state) = (&self.prediction, &self.state);
        let z = MatrixView::<f64, S, U1>::from_slice_generic(z, self.zhat.shape_generic().0, U1);
        if let OwnedGains::Molc { g1, .. } = &self.feedback {
            gemv_onto(&mut self.base, -1.0, g1, &state.zhat_prev, state.u_last.as_slice());
        }
        match &p.pz {
            Some(pz) => {
                gemv(&mut self.zhat, 1.0, pz, &z, 0.0);
                axpy(&mut self.zhat, ground_acc, &p.pd);
            }
            None => axpy_onto(&mut self.zhat, ground_acc, &p.pd, z.as_slice()),
        }
        if let Some(run) = &p.running {
            match &run.readout {
                Some(readout) => gemv(&mut self.zhat, 1.0, readout, &state.running, 1.0),
                None => self.zhat += &state.running,
            }
        }
        if let Some(w) = &p.w_oldest {
            gemv(&mut self.zhat, 1.0, w, &slot(&state.pending, state.head), 1.0);
        }
        if let Some(w) = &p.w_newest {
            // W_n u_{k−1} + P_h ẑ_{k−1} (u_{k−1}, the newest pending force, is the last one
            // computed).
            gemv(&mut self.zhat, 1.0, w, &self.base, 1.0);
        }
        if let Some(w) = &p.w_applied {
            // u_out still holds the force applied in the previous step.
            gemv(&mut self.zhat, 1.0, w, &state.u_out, 1.0);
        }
        match &self.feedback {
            OwnedGains::Olc { kss } => gemv(&mut self.u_new, -1.0, kss, &self.zhat, 0.0),
            OwnedGains::Molc { g2, .. } => {
                // Eq. (31)/(43): u_k = u_{k−1} − G₁ẑ_{k−1} − G₂ẑ_k.
                gemv_onto(&mut self.u_new, -1.0, g2, &self.zhat, self.base.as_slice());
            }
        }
        self.clip();
        self.u_new.as_slice()
    }

    /// The input limits applied to the force just computed (`f64::clamp`, in core).
    #[inline(always)]
    fn clip(&mut self) {
        if let Some(limits) = &self.limits {
            let (u, l) = (self.u_new.as_mut_slice(), limits.as_slice());
            for j in 0..u.len() {
                u[j] = u[j].clamp(-l[j], l[j]);
            }
        }
    }

    /// Moves the law on by one step with the force of [`LawStep::compute`] and returns u_k,
    /// the force applied now (units of u); with `refresh` (every real step) it also keeps
    /// the running sum true to the direct sum (without, the step is a linear time-invariant
    /// map of the state, which a realization samples).
    ///
    /// The refresh: the running sum's recurrence subtracts at every step the term it added L
    /// steps earlier; for modes of A on the unit circle (no damping, a rigid-body mode) the
    /// rounding of those subtractions never decays, and r would drift away from the sum it
    /// stands for. So a second sum f over the forces computed since the last refresh is built
    /// by additions only: the c-th of them (c = 0…L−1) enters with the weight A^{L−1−c} X it
    /// has in r once the window is complete. When f holds L forces it is the whole window and
    /// replaces r: no rounding outlives L steps. That costs one 2n × n_c product a step.
    #[inline(always)]
    pub fn commit(&mut self, refresh: bool) -> &[f64] {
        let state = &mut self.state;
        if let Some(run) = &mut self.lti {
            run.commit(self.u_new.as_slice(), state.u_out.as_mut_slice());
            copy(state.u_last.as_mut_slice(), self.u_new.as_slice());
            return state.u_out.as_slice();
        }
        let delay = state.pending.ncols();
        if let Some(run) = &self.prediction.running {
            // r ← A (r − A^{L−1} X u_oldest) + X u_new.
            let oldest = slot(&state.pending, state.head);
            gemv_onto(&mut self.running_scratch, -1.0, &run.powers[delay - 1], &oldest, state.running.as_slice());
            gemv(&mut state.running, 1.0, &run.a, &self.running_scratch, 0.0);
            gemv(&mut state.running, 1.0, &run.powers[0], &self.u_new, 1.0);
            if refresh {
                gemv(&mut state.fresh, 1.0, &run.powers[delay - 1 - state.fresh_count], &self.u_new, 1.0);
                state.fresh_count += 1;
            }
            if refresh && state.fresh_count == delay {
                copy(state.running.as_mut_slice(), state.fresh.as_slice());
                state.fresh.fill(0.0);
                state.fresh_count = 0;
            }
        }
        // Copies in inlined loops (`linalg::copy`), not `copy_from` and `mem::swap`, which
        // LLVM left out of line in the simulation loops. ẑ is rewritten whole by the next
        // `compute`, so copying it equals swapping it.
        let u_new = self.u_new.as_slice();
        if delay == 0 {
            copy(state.u_out.as_mut_slice(), u_new);
        } else {
            let (nc, at) = (u_new.len(), state.head * u_new.len());
            let oldest = &mut state.pending.as_mut_slice()[at..at + nc];
            copy(state.u_out.as_mut_slice(), oldest);
            copy(oldest, u_new);
            state.head = (state.head + 1) % delay;
        }
        copy(state.u_last.as_mut_slice(), u_new);
        copy(state.zhat_prev.as_mut_slice(), self.zhat.as_slice());
        state.u_out.as_slice()
    }
}
