//! Time-history simulation of the discrete plant, Eq. (5): z_{k+1} = A z_k + B u_k + E d_k
//! (+ B₁ u_{k−1} for a plant with a fractional input delay, [`crate::structure::delay`]).
//!
//! [`run`] is the one loop behind `mpolc run`, `mpolc sweep` and Python's `simulate`: the
//! controller's step, the plant update and the metrics ([`Accumulator`]) in one pass, the
//! history only when asked for, and no allocation per step. The structures people study
//! most — n ≤ [`MAX_FIXED_DOFS`] floors with one actuator, n ≤ [`MAX_FIXED_DOFS_MULTI`]
//! with up to [`MAX_FIXED_ACTUATORS`] — run it monomorphised on fixed-size (stack)
//! matrices, any other size on dynamic ones; the arithmetic is the same, so so are the
//! results.

use nalgebra::{Const, DefaultAllocator, Dim, Dyn, OMatrix, OVector, U1};
#[cfg(not(target_arch = "x86_64"))]
use pulp::Scalar;
#[cfg(target_arch = "x86_64")]
use pulp::x86::V3;
use pulp::{Arch, Simd, WithSimd};
use thiserror::Error;

use crate::analysis::history::{Outcome, Simulation};
use crate::analysis::metrics::{Accumulator, AccumulatorStorage, Metrics, ResponseModel, larger};
use crate::control::controller::{Controller, ControllerStorage};
use crate::structure::discretize::Discrete;
use mpolc_kernel::linalg::{axpy, copy, gemv};

/// Forces in flight between the controller and the structure when the true delay differs
/// from the delay the controller was designed for: the force computed at step m is applied
/// at step m + `steps` (zero before).
#[derive(Debug, Clone)]
pub struct ActuatorDelay {
    ring: Vec<f64>,
    head: usize,
    actuators: usize,
}

impl ActuatorDelay {
    /// A delay of `steps` for `actuators` forces, all zero at first.
    pub fn new(steps: usize, actuators: usize) -> Self {
        Self { ring: vec![0.0; steps * actuators], head: 0, actuators }
    }

    /// Takes the force just computed and returns the force to apply now (the one computed
    /// `steps` steps ago), into `applied`.
    #[inline]
    pub(crate) fn pass(&mut self, computed: &[f64], applied: &mut [f64]) {
        if self.ring.is_empty() {
            applied.copy_from_slice(computed);
            return;
        }
        let slot = &mut self.ring[self.head..self.head + self.actuators];
        applied.copy_from_slice(slot);
        slot.copy_from_slice(computed);
        self.head = (self.head + self.actuators) % self.ring.len();
    }
}

/// Largest number of floors run on fixed-size matrices (with one actuator).
pub const MAX_FIXED_DOFS: usize = 10;
/// Largest number of floors run on fixed-size matrices with two or three actuators. Each
/// size is one more copy of the loop to compile: the 30 sizes of n ≤ 10 with 1–3
/// actuators made 40 of mpolc-core's 46 s on the critical path of a fresh build (one size:
/// 22 s), and these 20 take 31 s (issue 30 §4).
pub const MAX_FIXED_DOFS_MULTI: usize = 5;
/// Largest number of actuators run on fixed-size matrices.
pub const MAX_FIXED_ACTUATORS: usize = 3;

/// Why a run was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimulateError {
    /// The controller was designed for another number of states or actuators.
    #[error(
        "controller: designed for {controller_states} states and {controller_actuators} actuators, \
         the model has {states} and {actuators}"
    )]
    Sizes {
        /// 2n of the controller.
        controller_states: usize,
        /// n_c of the controller.
        controller_actuators: usize,
        /// 2n of the plant.
        states: usize,
        /// n_c of the plant.
        actuators: usize,
    },
}

/// A state entry beyond this (m or m/s) ends a run as unstable whatever
/// [`RunOptions::bound`] says, so that a run without a bound (∞) that grows still reports
/// its divergence rather than a stable run whose metrics' squares have overflowed to ∞ (a
/// state of 10²⁴⁴ was a stable run). 10¹⁵⁰: above any response the input limits let a run
/// reach (a ground term of at most 10¹⁴⁰, `limits::MAX_GROUND_GAIN`, and a resonance 10⁵
/// times that), and the squares of states below it summed over the most steps a record may
/// have (10⁸, `limits::MAX_STEPS`) stay below 10³⁰⁸, finite.
pub const DIVERGED: f64 = 1e150;

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// The run stops as unstable at the first step whose state is non-finite or has an
    /// entry larger in magnitude than this (m or m/s), or than [`DIVERGED`] whatever this is.
    pub bound: f64,
    /// The delay (steps) after which the computed forces reach the plant, when it differs
    /// from the controller's design delay ([`ActuatorDelay`]); `None`: the design delay.
    pub actual_delay: Option<usize>,
    /// Keep the time histories ([`Run::history`]).
    pub keep_history: bool,
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Stable, or where it diverged.
    pub outcome: Outcome,
    /// Steps simulated (all of the record when stable).
    pub steps: usize,
    /// Largest |z_k| entry over the simulated steps and, for a stable run, the state after
    /// the last step (m or m/s).
    pub peak_state: f64,
    /// Metrics of a stable, non-empty run.
    pub metrics: Option<Metrics>,
    /// The histories, when asked for.
    pub history: Option<Simulation>,
}

/// Whether `controller` was designed for the states and actuators of `plant`.
///
/// # Errors
/// [`SimulateError::Sizes`] if not.
pub fn check_fits(plant: &Discrete, controller: &Controller) -> Result<(), SimulateError> {
    let (states, actuators) = plant.b.shape();
    if (controller.states(), controller.actuators()) != (states, actuators) {
        return Err(SimulateError::Sizes {
            controller_states: controller.states(),
            controller_actuators: controller.actuators(),
            states,
            actuators,
        });
    }
    Ok(())
}

/// Runs Eq. (5) from z₀ = 0 over the ground accelerations `ground` (m/s², one per control
/// step) with u_k from a fresh copy of `controller` (reset; `None`: uncontrolled) and the
/// metrics of `responses` (the structure simulated) accumulated in the loop.
///
/// # Errors
/// [`SimulateError::Sizes`] if the controller does not fit the plant.
pub fn run(
    plant: &Discrete,
    responses: &ResponseModel,
    ground: &[f64],
    controller: Option<&Controller>,
    options: &RunOptions,
) -> Result<Run, SimulateError> {
    let (states, actuators) = plant.b.shape();
    assert_eq!((2 * responses.dofs(), responses.actuators()), (states, actuators), "plant and response model");
    if let Some(c) = controller {
        check_fits(plant, c)?;
    }
    if let Some(simd) = fixed_simd() {
        macro_rules! fixed {
            ($(($n:literal, $c:literal)),* $(,)?) => {
                match (states / 2, actuators) {
                    $(($n, $c) => {
                        let mut fixed = controller.map(|c| c.fixed::<{ 2 * $n }, $c>().expect("sizes checked"));
                        let mut acc = Accumulator::new(responses, Const::<$n>, Const::<{ 2 * $n }>, Const::<$c>);
                        return Ok(sized(plant, ground, fixed.as_mut(), &mut acc, options, |op| Simd::vectorize(simd, op)));
                    })*
                    _ => {}
                }
            };
        }
        fixed!(
            (1, 1),
            (2, 1),
            (3, 1),
            (4, 1),
            (5, 1),
            (6, 1),
            (7, 1),
            (8, 1),
            (9, 1),
            (10, 1),
            (1, 2),
            (2, 2),
            (3, 2),
            (4, 2),
            (5, 2),
            (1, 3),
            (2, 3),
            (3, 3),
            (4, 3),
            (5, 3),
        );
    }
    let mut dynamic = controller.cloned();
    if let Some(c) = dynamic.as_mut() {
        c.reset();
    }
    let mut acc = Accumulator::dynamic(responses);
    Ok(sized(plant, ground, dynamic.as_mut(), &mut acc, options, |op| Arch::new().dispatch(op)))
}

/// The instruction set the fixed-size loops of [`run`] are compiled for: on x86-64, AVX2
/// with FMA (x86-64-v3, every x86-64 CPU since 2013–2015), and a CPU without it runs them
/// on dynamic matrices (same arithmetic, same results); elsewhere the baseline. Compiled
/// for both AVX2 and the baseline, the 30 sizes took about half of the library's compile
/// time in the test command's build (73 of 141 CPU-seconds; issue 13).
#[cfg(target_arch = "x86_64")]
pub(crate) fn fixed_simd() -> Option<FixedSimd> {
    V3::try_new()
}

#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn fixed_simd() -> Option<FixedSimd> {
    Some(Scalar::new())
}

/// The instruction set of [`fixed_simd`].
#[cfg(target_arch = "x86_64")]
pub(crate) type FixedSimd = V3;
#[cfg(not(target_arch = "x86_64"))]
pub(crate) type FixedSimd = Scalar;

/// [`run`] in the sizes of `acc` and `controller`, its loop compiled and run by `dispatch`
/// (for an instruction set, or for each with a choice at run time).
fn sized<N: Dim, S: Dim, C: Dim>(
    plant: &Discrete,
    ground: &[f64],
    controller: Option<&mut Controller<S, C>>,
    acc: &mut Accumulator<N, S, C>,
    options: &RunOptions,
    dispatch: impl FnOnce(Loop<'_, N, S, C>) -> (Outcome, usize, f64),
) -> Run
where
    DefaultAllocator: ControllerStorage<S, C> + AccumulatorStorage<N, S, C>,
{
    let (s, c) = (S::from_usize(plant.b.nrows()), C::from_usize(plant.b.ncols()));
    let sized_plant = SizedPlant::new(plant, s, c);
    let mut actuator = options.actual_delay.map(|a| ActuatorDelay::new(a, c.value()));
    let mut history = options.keep_history.then(|| Simulation::with_capacity(plant, ground.len()));
    let (outcome, steps, peak_state) = dispatch(Loop {
        plant: sized_plant,
        ground,
        controller,
        actuator: actuator.as_mut(),
        bound: options.bound,
        acc: Some(acc),
        history: history.as_mut(),
    });
    if let Some(h) = history.as_mut() {
        h.outcome = outcome;
        h.ground = ground[..steps].to_vec();
    }
    let metrics = if outcome == Outcome::Stable { acc.finish() } else { None };
    Run { outcome, steps, peak_state, metrics, history }
}

/// A, B, E of the plant in the loop's sizes (also the loop as built's,
/// [`crate::analysis::hardware_loop`]).
pub(crate) struct SizedPlant<S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    pub(crate) a: OMatrix<f64, S, S>,
    pub(crate) b: OMatrix<f64, S, C>,
    pub(crate) e: OVector<f64, S>,
    /// B₁ of a plant with a fractional input delay.
    pub(crate) b_previous: Option<OMatrix<f64, S, C>>,
}

impl<S: Dim, C: Dim> SizedPlant<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    /// `plant` in `s` states and `c` actuators.
    pub(crate) fn new(plant: &Discrete, s: S, c: C) -> Self {
        Self {
            a: OMatrix::from_iterator_generic(s, s, plant.a.iter().copied()),
            b: OMatrix::from_iterator_generic(s, c, plant.b.iter().copied()),
            e: OVector::from_iterator_generic(s, U1, plant.e.iter().copied()),
            b_previous: plant.b_previous.as_ref().map(|b| OMatrix::from_iterator_generic(s, c, b.iter().copied())),
        }
    }
}

/// The loop of [`run`] and [`simulate`], compiled for an instruction set (pulp, through
/// faer): on dynamic matrices for each, chosen at run time, as the FRF's Schur-form solve
/// and the dynamic products are; on fixed-size ones for AVX2 ([`fixed_simd`]), whose
/// registers then hold a 6-state vector in two instead of SSE2's three. Rust never fuses
/// a·b + c into an FMA, so the arithmetic, and the results, are the same on every
/// instruction set. `mpolc sweep configs/sweep.toml` runs a quarter fewer instructions
/// (callgrind; BENCHMARKS.md, in its git history) with byte-identical output.
struct Loop<'a, N: Dim, S: Dim, C: Dim>
where
    DefaultAllocator: ControllerStorage<S, C> + AccumulatorStorage<N, S, C>,
{
    /// By value, in the loop's own frame: read at fixed offsets from the stack pointer, the
    /// matrices need no register for their address, and the loop's pointers stay in
    /// registers instead of being reloaded from the stack (a Table 1 OLC step 307 instead of
    /// 353 instructions, 33 instead of 40 ns).
    plant: SizedPlant<S, C>,
    ground: &'a [f64],
    controller: Option<&'a mut Controller<S, C>>,
    actuator: Option<&'a mut ActuatorDelay>,
    bound: f64,
    acc: Option<&'a mut Accumulator<N, S, C>>,
    history: Option<&'a mut Simulation>,
}

impl<N: Dim, S: Dim, C: Dim> WithSimd for Loop<'_, N, S, C>
where
    DefaultAllocator: ControllerStorage<S, C> + AccumulatorStorage<N, S, C>,
{
    type Output = (Outcome, usize, f64);

    /// At every step k the controller's u_k (through the actuator delay, if any), the
    /// metrics and history of (z_k, u_k, d_k), then z_{k+1} of Eq. (5) and the bound check.
    /// Returns the outcome, the steps simulated and the largest |z_k| entry.
    // Inlined into pulp's per-instruction-set function, with the controller's step and the
    // metrics (also always inlined), so that all of it is compiled once per instruction set.
    #[inline(always)]
    fn with_simd<V: Simd>(self, _: V) -> Self::Output {
        let Self { plant, ground, mut controller, mut actuator, bound, mut acc, mut history } = self;
        let plant = &plant;
        let (s, c) = plant.b.shape_generic();
        let mut states = [OVector::<f64, S>::zeros_generic(s, U1), OVector::<f64, S>::zeros_generic(s, U1)];
        // z_k and the buffer z_{k+1} is written to, swapped (as references) after each step.
        let [mut z, mut next] = states.each_mut();
        let mut u = OVector::<f64, C>::zeros_generic(c, U1);
        // The force applied in the previous step, for a plant with a fractional input delay.
        let mut u_previous = OVector::<f64, C>::zeros_generic(c, U1);
        // A state entry is out of bounds unless |x| ≤ limit (false for NaN and ±∞ too).
        let limit = bound.min(DIVERGED);
        // The largest |z| of each state entry over the steps checked so far: entrywise, so
        // that a step adds no chain of comparisons across its entries.
        let mut largest = OVector::<f64, S>::zeros_generic(s, U1);
        // Uncontrolled, u_k = 0 throughout, and its products (B u here, B_c u in the
        // metrics) are skipped: adding their zeros could change only the sign of a zero.
        let controlled = controller.is_some();
        let mut outcome = (Outcome::Stable, ground.len());
        for (k, &d) in ground.iter().enumerate() {
            match (controller.as_deref_mut(), actuator.as_deref_mut()) {
                (Some(ctrl), None) => copy(u.as_mut_slice(), ctrl.step_dispatched(z.as_slice(), d)),
                (Some(ctrl), Some(line)) => {
                    ctrl.step_dispatched(z.as_slice(), d);
                    line.pass(ctrl.computed(), u.as_mut_slice());
                }
                (None, _) => {}
            }
            track_largest(largest.as_mut_slice(), z.as_slice());
            if let Some(acc) = acc.as_deref_mut() {
                // The force acting at t_k: with a fractional input delay, the previous one
                // until t_k + μΔt.
                let acting = if plant.b_previous.is_some() { &u_previous } else { &u };
                acc.add(z.as_slice(), controlled.then_some(acting), d);
            }
            if let Some(h) = history.as_deref_mut() {
                h.z.extend_from_slice(z.as_slice());
                h.u.extend_from_slice(u.as_slice());
            }
            gemv(next, 1.0, &plant.a, z, 0.0);
            if controlled {
                gemv(next, 1.0, &plant.b, &u, 1.0);
                if let Some(b_previous) = &plant.b_previous {
                    gemv(next, 1.0, b_previous, &u_previous, 1.0);
                    copy(u_previous.as_mut_slice(), u.as_slice());
                }
            }
            axpy(next, d, &plant.e);
            // The references, not the vectors (`hardware_loop` says why).
            core::mem::swap(&mut z, &mut next);
            if !z.as_slice().iter().fold(true, |inside, x| inside & (x.abs() <= limit)) {
                outcome = (Outcome::Unstable { step: k + 1 }, k + 1);
                break;
            }
        }
        if let Some(acc) = acc {
            acc.flush();
        }
        // The state the last ground sample leads to counts too: a record of one sample, or
        // one that is zero until its last sample, moves the structure only there, and a
        // peak of 0 would make any controlled motion look like a divergence.
        if outcome.0 == Outcome::Stable {
            track_largest(largest.as_mut_slice(), z.as_slice());
        }
        (outcome.0, outcome.1, largest.iter().fold(0.0, |peak, &x| larger(peak, x)))
    }
}

/// largest_i ← max(largest_i, |z_i|), entry by entry ([`larger`]), in an indexed loop.
#[inline(always)]
fn track_largest(largest: &mut [f64], z: &[f64]) {
    for i in 0..z.len() {
        largest[i] = larger(largest[i], z[i].abs());
    }
}

impl Simulation {
    /// Empty histories for up to `steps` steps of `plant`, allocated once.
    fn with_capacity(plant: &Discrete, steps: usize) -> Self {
        let (states, actuators) = plant.b.shape();
        Self {
            dt: plant.dt,
            states,
            actuators,
            z: Vec::with_capacity(steps * states),
            u: Vec::with_capacity(steps * actuators),
            ground: Vec::new(),
            outcome: Outcome::Stable,
        }
    }
}

/// Runs Eq. (5) from z₀ = 0 over `ground` (m/s² per control step) with u_k from
/// `controller` as it stands (not reset: it continues from its current state, and is left
/// where the run ends), keeping the histories; no metrics. The run stops as unstable at
/// the first step whose state is non-finite or has an entry larger in magnitude than
/// `bound` (m or m/s). Runs on dynamic matrices; [`run`] is the fast path.
pub fn simulate(plant: &Discrete, ground: &[f64], controller: Option<&mut Controller>, bound: f64) -> Simulation {
    simulate_with_delay(plant, ground, controller, None, bound)
}

/// As [`simulate`], but with an [`ActuatorDelay`]: the forces the controller computes reach
/// the plant after the actuator's delay instead of the controller's design delay.
pub fn simulate_with_delay(
    plant: &Discrete,
    ground: &[f64],
    controller: Option<&mut Controller>,
    mut actuator: Option<ActuatorDelay>,
    bound: f64,
) -> Simulation {
    let (states, actuators) = plant.b.shape();
    let sized_plant = SizedPlant::new(plant, Dyn(states), Dyn(actuators));
    let mut history = Simulation::with_capacity(plant, ground.len());
    let no_metrics: Option<&mut Accumulator<Dyn, Dyn, Dyn>> = None;
    let (outcome, steps, _) = Arch::new().dispatch(Loop {
        plant: sized_plant,
        ground,
        controller,
        actuator: actuator.as_mut(),
        bound,
        acc: no_metrics,
        history: Some(&mut history),
    });
    history.outcome = outcome;
    history.ground = ground[..steps].to_vec();
    history
}
