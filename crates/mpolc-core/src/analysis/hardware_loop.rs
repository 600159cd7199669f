//! The loop of [`crate::analysis::hardware_run::run`] in any sizes, compiled per instruction
//! set as [`crate::analysis::simulate`]'s loop is: on fixed-size (stack) matrices for the
//! small buildings with sensors and a Kalman filter, on dynamic ones for everything else;
//! the arithmetic is the same, so are the results.

use mpolc_kernel::filter::FilterStorage;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector, U1};
use pulp::{Simd, WithSimd};

use crate::analysis::history::{Outcome, Readings, Simulation};
use crate::analysis::metrics::{Accumulator, AccumulatorStorage};
use crate::analysis::simulate::{ActuatorDelay, DIVERGED, SizedPlant};
use crate::control::controller::{Controller, ControllerStorage};
use crate::devices::actuator::Actuators;
use crate::devices::estimator::EstimatedController;
use crate::devices::sensors::{Noise, OutputMatrices};
use mpolc_kernel::linalg::{axpy, copy, gemv};

/// The storage of a loop with `N` floors, `Z` = 2N structure states, `S` plant and controller
/// states, `C` actuators and `P` sensors.
pub(crate) trait LoopStorage<N: Dim, Z: Dim, S: Dim, C: Dim, P: Dim>:
    ControllerStorage<S, C> + FilterStorage<S, C, P> + AccumulatorStorage<N, Z, C>
{
}

impl<N: Dim, Z: Dim, S: Dim, C: Dim, P: Dim> LoopStorage<N, Z, S, C, P> for DefaultAllocator where
    DefaultAllocator: ControllerStorage<S, C> + FilterStorage<S, C, P> + AccumulatorStorage<N, Z, C>
{
}

/// C, D, F of the sensors (y = C x + D u_{k−1} + F d) in the loop's sizes.
pub(crate) struct SizedSensors<S: Dim, C: Dim, P: Dim>
where
    DefaultAllocator: FilterStorage<S, C, P>,
{
    c: OMatrix<f64, P, S>,
    d: OMatrix<f64, P, C>,
    f: OVector<f64, P>,
}

impl<S: Dim, C: Dim, P: Dim> SizedSensors<S, C, P>
where
    DefaultAllocator: FilterStorage<S, C, P>,
{
    /// `o` in `s` states, `c` actuators and `p` sensors.
    pub(crate) fn new(o: &OutputMatrices, s: S, c: C, p: P) -> Self {
        Self {
            c: OMatrix::from_column_slice_generic(p, s, o.c.as_slice()),
            d: OMatrix::from_column_slice_generic(p, c, o.d.as_slice()),
            f: OVector::from_column_slice_generic(p, U1, o.f.as_slice()),
        }
    }
}

/// The law of a loop in its sizes (a copy of its own, for one run): on the plant's first
/// states, or on its sensors.
// One per run, unboxed on purpose: in the loop's frame (see `BuiltLoop::plant`).
#[allow(clippy::large_enum_variant)]
pub(crate) enum SizedLaw<S: Dim, C: Dim, P: Dim>
where
    DefaultAllocator: ControllerStorage<S, C> + FilterStorage<S, C, P>,
{
    /// Reads the first `states()` states of the plant and d_k.
    FullState(Controller<S, C>),
    /// Reads the sensors (then [`BuiltLoop::sensors`] is set).
    Estimated(EstimatedController<S, C, P>),
}

/// One run of the loop as built: the plant, its sensors and their noise, the law, the
/// actuators and what the loop records (see [`BuiltLoop::with_simd`]).
pub(crate) struct BuiltLoop<'a, N: Dim, Z: Dim, S: Dim, C: Dim, P: Dim>
where
    DefaultAllocator: LoopStorage<N, Z, S, C, P>,
{
    /// The plant's, the sensors' and the law's matrices by value, as in `simulate::Loop`
    /// (a Table 1 OLC step 681 instead of 728 instructions).
    pub(crate) plant: SizedPlant<S, C>,
    pub(crate) sensors: Option<SizedSensors<S, C, P>>,
    pub(crate) noise: Option<&'a mut Noise>,
    pub(crate) law: SizedLaw<S, C, P>,
    pub(crate) actuators: &'a Actuators,
    /// 2n: the structure's states, the first of the plant's.
    pub(crate) structure: usize,
    /// Forces in flight when the true delay is not the design delay.
    pub(crate) in_flight: Option<&'a mut ActuatorDelay>,
    /// |u_j| limits (units of u), for the steps at the limit counted in `at_limit`.
    pub(crate) limits: Option<&'a [f64]>,
    pub(crate) at_limit: &'a mut [usize],
    pub(crate) acc: &'a mut Accumulator<N, Z, C>,
    pub(crate) history: Option<&'a mut Simulation>,
    pub(crate) readings: Option<&'a mut Readings>,
    pub(crate) ground: &'a [f64],
    /// A state entry beyond this (m or m/s; at most [`DIVERGED`]), or not finite, ends the run
    /// as unstable.
    pub(crate) bound: f64,
}

impl<N: Dim, Z: Dim, S: Dim, C: Dim, P: Dim> WithSimd for BuiltLoop<'_, N, Z, S, C, P>
where
    DefaultAllocator: LoopStorage<N, Z, S, C, P>,
{
    type Output = (Outcome, usize, f64);

    /// At every step k: the sensors' y_k = C x_k + D u_{k−1} + F d_k + v_k (read before the
    /// actuators are updated) or the state, the law's force (clipped to its limits), the
    /// forces in flight, the steps at the limit, the delivered forces (lags), the metrics and
    /// history of (z_k, delivered force, d_k) and the readings (y_k, u_k), then x_{k+1} = A x_k + B₀ u_k + B₁ u_{k−1} +
    /// E d_k (B₁ only with a fraction of a step) and the bound check. Returns the outcome, the steps simulated and the largest |x_k| entry
    /// before the last step.
    // Inlined into pulp's per-instruction-set function with the law's and the filter's
    // steps and the metrics, as `simulate::Loop` is.
    #[inline(always)]
    fn with_simd<V: Simd>(self, _: V) -> Self::Output {
        let Self {
            plant,
            sensors,
            mut noise,
            mut law,
            actuators,
            structure,
            mut in_flight,
            limits,
            at_limit,
            acc,
            mut history,
            mut readings,
            ground,
            bound,
        } = self;
        let (plant, sensors) = (&plant, sensors.as_ref());
        let (s, c) = plant.b.shape_generic();
        let p = sensors.map_or_else(|| P::from_usize(0), |o| o.c.shape_generic().0);
        let mut states = [OVector::<f64, S>::zeros_generic(s, U1), OVector::<f64, S>::zeros_generic(s, U1)];
        // x_k and the buffer x_{k+1} is written to, swapped (as references) after each step.
        let [mut x, mut next] = states.each_mut();
        let (mut u, mut delivered) = (OVector::<f64, C>::zeros_generic(c, U1), OVector::<f64, C>::zeros_generic(c, U1));
        // The force applied in the previous step, with a fraction of a step.
        let mut u_previous = OVector::<f64, C>::zeros_generic(c, U1);
        let mut y = OVector::<f64, P>::zeros_generic(p, U1);
        // The sensors' noise v_k, drawn a step ahead (see the step).
        let mut v = OVector::<f64, P>::zeros_generic(p, U1);
        if let Some(n) = noise.as_deref_mut() {
            n.sample(v.as_mut_slice());
        }
        let limit = bound.min(DIVERGED);
        let (mut peak, mut current) = (0.0f64, 0.0f64);
        let mut outcome = (Outcome::Stable, ground.len());
        for (k, &d) in ground.iter().enumerate() {
            let own = match &mut law {
                SizedLaw::FullState(c) => c.step_dispatched(&x.as_slice()[..c.states()], d),
                SizedLaw::Estimated(c) => {
                    let o = sensors.expect("a plant with sensors");
                    // y = C x + D u_{k−1} + F d + v, u (still) the input of the previous step.
                    gemv(&mut y, 1.0, &o.c, x, 0.0);
                    gemv(&mut y, 1.0, &o.d, &u, 1.0);
                    axpy(&mut y, d, &o.f);
                    if let Some(n) = noise.as_deref_mut() {
                        // v_k, then v_{k+1} of the same stream at once, a whole step before
                        // it is read. The sampler stores its deviates one at a time (its rare
                        // branch is a call), and a vector load of them right after those
                        // stores waited until they had reached the cache (no store-to-load
                        // forwarding from several stores); a step later they have. The
                        // values are those of drawing v_k here: Table 1's OLC step 62 → 53 ns.
                        axpy(&mut y, 1.0, &v);
                        n.sample(v.as_mut_slice());
                    }
                    c.step_dispatched(y.as_slice())
                }
            };
            if let Some(r) = readings.as_deref_mut() {
                r.y.extend_from_slice(y.as_slice());
                r.commands.extend_from_slice(own);
            }
            match in_flight.as_deref_mut() {
                None => copy(u.as_mut_slice(), own),
                Some(line) => {
                    let computed = match &law {
                        SizedLaw::FullState(c) => c.computed(),
                        SizedLaw::Estimated(c) => c.controller().computed(),
                    };
                    line.pass(computed, u.as_mut_slice());
                }
            }
            if let Some(l) = limits {
                let u = u.as_slice();
                for j in 0..u.len() {
                    at_limit[j] += usize::from(u[j].abs() >= l[j] * (1.0 - 1e-12));
                }
            }
            let acting = if plant.b_previous.is_some() { &u_previous } else { &u };
            actuators.delivered(structure, x.as_slice(), acting.as_slice(), delivered.as_mut_slice());
            let z = &x.as_slice()[..structure];
            peak = peak.max(current);
            acc.add(z, Some(&delivered), d);
            if let Some(h) = history.as_deref_mut() {
                h.z.extend_from_slice(z);
                h.u.extend_from_slice(delivered.as_slice());
            }
            gemv(next, 1.0, &plant.a, x, 0.0);
            gemv(next, 1.0, &plant.b, &u, 1.0);
            if let Some(b1) = &plant.b_previous {
                gemv(next, 1.0, b1, &u_previous, 1.0);
                copy(u_previous.as_mut_slice(), u.as_slice());
            }
            axpy(next, d, &plant.e);
            // The references, not the vectors: a copy read x_{k+1} four entries at a time
            // just after `gemv` had stored them one by one, a load that waits for the stores
            // (no store-to-load forwarding).
            core::mem::swap(&mut x, &mut next);
            let mut inside = true;
            current = 0.0;
            for &v in x.as_slice() {
                inside &= v.abs() <= limit;
                current = current.max(v.abs());
            }
            if !inside {
                outcome = (Outcome::Unstable { step: k + 1 }, k + 1);
                break;
            }
        }
        acc.flush();
        (outcome.0, outcome.1, peak)
    }
}
