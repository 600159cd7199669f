//! Simulation of the loop as built ([`crate::devices`]): sensors with noise, the Kalman
//! filter, force limits, actuator lag and a true delay of its own. Estimated loops of the
//! small buildings ([`FIXED_ESTIMATED_SIZES`], [`runs_on_fixed_sizes`]) run on fixed-size
//! (stack) matrices, every other loop on dynamic ones ([`run_dynamic`]); the arithmetic is
//! the same, so are the results.

use mpolc_kernel::filter::FilterStorage;
use nalgebra::{Const, DefaultAllocator, Dim, Dyn};
use pulp::{Arch, Simd};

use crate::analysis::hardware_loop::{BuiltLoop, LoopStorage, SizedLaw, SizedSensors};
pub use crate::analysis::history::Readings;
use crate::analysis::history::{Outcome, Simulation};
use crate::analysis::metrics::{Accumulator, ResponseModel};
use crate::analysis::simulate::{ActuatorDelay, FixedSimd, Run, RunOptions, SizedPlant, fixed_simd};
use crate::control::controller::ControllerStorage;
use crate::devices::assembly::{Hardware, LoopController, TruePlant};
use crate::devices::estimator::EstimatedController;
use crate::devices::sensors::Noise;

/// Largest number of floors whose estimated loop runs on fixed-size matrices (with one
/// actuator and one sensor per floor, with or without the ground's): each size is one more
/// copy of the loop to compile, so only the sensor sets people use most have one.
pub const MAX_FIXED_FLOORS_ESTIMATED: usize = 5;

/// The result of [`run`]: the run and, with force limits, the share of steps each
/// actuator spent at its limit (%).
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareRun {
    /// As [`crate::analysis::simulate::run`] gives it; metrics from the structure's states and the
    /// force each actuator delivers.
    pub run: Run,
    /// Per actuator, % of the simulated steps whose applied force is at the limit.
    pub saturation_percent: Option<Vec<f64>>,
    /// What the controller read and computed, when the run keeps its history.
    pub readings: Option<Readings>,
}

/// Runs the loop of `controller` on `plant` over `ground` (m/s² per control step) from
/// rest: at every step the sensors' reading (with seeded noise, read before the actuators
/// are updated, so an accelerometer feels the force of the previous step) or the state, the
/// controller's force (clipped to the limits), the forces in flight when
/// `options.actual_delay` is not the design delay, the true delay's fraction of a step held
/// by `plant` ([`TruePlant::with_true_delay`]: the force of the previous step acts until
/// t_k + μΔt, and is what the metrics see at t_k), the lags, and the metrics of `responses`
/// accumulated in the loop (with `options.keep_history`, the histories and [`Readings`]);
/// x_{k+1} = A x_k + B₀ u_k + B₁ u_{k−1} + E d_k (Eq. 5 of the
/// plant with its lags, B₁ = 0 without a fraction). Fixed sizes where the module docs say,
/// else [`run_dynamic`]'s; the loop allocates nothing per step.
pub fn run(
    plant: &TruePlant,
    hardware: &Hardware,
    responses: &ResponseModel,
    ground: &[f64],
    controller: &LoopController,
    options: &RunOptions,
) -> HardwareRun {
    match (controller, fixed_simd()) {
        (LoopController::Estimated(c), Some(simd)) if runs_on_fixed_sizes(plant, controller) => {
            fixed_estimated(plant, hardware, responses, ground, c, options, simd).expect("a fixed size")
        }
        _ => run_dynamic(plant, hardware, responses, ground, controller, options),
    }
}

/// Whether [`run`] runs this loop on fixed-size matrices: an estimated law on a plant
/// without lag states (x = z, 2n states, all of them the law's) whose (floors, actuators,
/// sensors) are among [`FIXED_ESTIMATED_SIZES`], on a CPU with the instruction set the fixed
/// loops are compiled for (on x86-64, AVX2 with FMA; [`crate::analysis::simulate::run`]'s).
pub fn runs_on_fixed_sizes(plant: &TruePlant, controller: &LoopController) -> bool {
    let (states, nc) = plant.discrete.b.shape();
    let LoopController::Estimated(c) = controller else { return false };
    states == 2 * plant.floors
        && c.controller().states() == states
        && FIXED_ESTIMATED_SIZES.contains(&(plant.floors, nc, c.estimator().sensors()))
        && fixed_simd().is_some()
}

/// The fixed-size estimated loops: [`FIXED_ESTIMATED_SIZES`] and the loop of each, from one
/// list.
macro_rules! fixed_estimated {
    ($(($n:literal, $c:literal, $p:literal)),* $(,)?) => {
        /// (floors n, actuators, sensors p) of the estimated loops [`run`] runs on fixed-size
        /// matrices: one actuator, n ≤ [`MAX_FIXED_FLOORS_ESTIMATED`], an accelerometer (or
        /// other sensor) per floor, with or without the ground's.
        pub const FIXED_ESTIMATED_SIZES: &[(usize, usize, usize)] = &[$(($n, $c, $p)),*];

        /// [`run`] of the estimated law `c` on fixed sizes (`None` if its sizes have no loop).
        fn fixed_estimated(
            plant: &TruePlant,
            hardware: &Hardware,
            responses: &ResponseModel,
            ground: &[f64],
            c: &EstimatedController,
            options: &RunOptions,
            simd: FixedSimd,
        ) -> Option<HardwareRun> {
            match (plant.floors, plant.discrete.b.ncols(), c.estimator().sensors()) {
                $(($n, $c, $p) => {
                    let fixed = c.fixed::<{ 2 * $n }, $c, $p>()?;
                    let acc = Accumulator::new(responses, Const::<$n>, Const::<{ 2 * $n }>, Const::<$c>);
                    let law = SizedLaw::Estimated(fixed);
                    let sizes = (Const::<{ 2 * $n }>, Const::<$c>, Const::<$p>);
                    Some(sized(plant, hardware, ground, law, acc, sizes, options, |op| Simd::vectorize(simd, op)))
                })*
                _ => None,
            }
        }
    };
}

fixed_estimated!(
    (1, 1, 1),
    (1, 1, 2),
    (2, 1, 2),
    (2, 1, 3),
    (3, 1, 3),
    (3, 1, 4),
    (4, 1, 4),
    (4, 1, 5),
    (5, 1, 5),
    (5, 1, 6),
);

/// [`run`] on dynamic matrices whatever the sizes (the reference its fixed-size loops are
/// tested against, bit for bit).
pub fn run_dynamic(
    plant: &TruePlant,
    hardware: &Hardware,
    responses: &ResponseModel,
    ground: &[f64],
    controller: &LoopController,
    options: &RunOptions,
) -> HardwareRun {
    let (states, nc) = plant.simulated().b.shape();
    let p = plant.outputs.as_ref().map_or(0, |o| o.c.nrows());
    let acc = Accumulator::dynamic(responses);
    let sizes = (Dyn(states), Dyn(nc), Dyn(p));
    let law = match controller.clone() {
        LoopController::FullState(c) => SizedLaw::FullState(c),
        LoopController::Estimated(c) => SizedLaw::Estimated(c),
    };
    sized(plant, hardware, ground, law, acc, sizes, options, |op| Arch::new().dispatch(op))
}

/// [`run`] in the sizes of `law`, `acc` and `sizes` (states, actuators, sensors), its loop
/// compiled and run by `dispatch` (for an instruction set, or for each with a choice at run
/// time). The law is reset first.
// One argument per part of the loop, each needed: a struct of them would only be built here.
#[allow(clippy::too_many_arguments)]
fn sized<N: Dim, Z: Dim, S: Dim, C: Dim, P: Dim>(
    plant: &TruePlant,
    hardware: &Hardware,
    ground: &[f64],
    mut law: SizedLaw<S, C, P>,
    mut acc: Accumulator<N, Z, C>,
    (s, c, p): (S, C, P),
    options: &RunOptions,
    dispatch: impl FnOnce(BuiltLoop<'_, N, Z, S, C, P>) -> (Outcome, usize, f64),
) -> HardwareRun
where
    DefaultAllocator: LoopStorage<N, Z, S, C, P> + ControllerStorage<S, C> + FilterStorage<S, C, P>,
{
    let structure = 2 * plant.floors;
    let limits = match &mut law {
        SizedLaw::FullState(l) => {
            l.reset();
            l.input_limits().map(<[f64]>::to_vec)
        }
        SizedLaw::Estimated(l) => {
            l.reset();
            l.controller().input_limits().map(<[f64]>::to_vec)
        }
    };
    let sampled = plant.simulated();
    let sized_plant = SizedPlant::new(sampled, s, c);
    let sensors = plant.outputs.as_ref().map(|o| SizedSensors::new(o, s, c, p));
    let mut noise = hardware.sensors.as_ref().map(|s| Noise::new(&s.noise_rms, s.seed));
    let mut in_flight = options.actual_delay.map(|a| ActuatorDelay::new(a, c.value()));
    let mut at_limit = vec![0usize; c.value()];
    let mut history = options.keep_history.then(|| Simulation {
        dt: sampled.dt,
        states: structure,
        actuators: c.value(),
        z: Vec::with_capacity(ground.len() * structure),
        u: Vec::with_capacity(ground.len() * c.value()),
        ground: Vec::new(),
        outcome: Outcome::Stable,
    });
    let sensor_count = sensors.as_ref().map_or(0, |_| p.value());
    let mut readings = options.keep_history.then(|| Readings {
        y: Vec::with_capacity(ground.len() * sensor_count),
        commands: Vec::with_capacity(ground.len() * c.value()),
    });
    let (outcome, steps, peak) = dispatch(BuiltLoop {
        plant: sized_plant,
        sensors,
        noise: noise.as_mut(),
        law,
        actuators: &hardware.actuators,
        structure,
        in_flight: in_flight.as_mut(),
        limits: limits.as_deref(),
        at_limit: &mut at_limit,
        acc: &mut acc,
        history: history.as_mut(),
        readings: readings.as_mut(),
        ground,
        bound: options.bound,
    });
    if let Some(h) = history.as_mut() {
        h.outcome = outcome;
        h.ground = ground[..steps].to_vec();
    }
    let metrics = if outcome == Outcome::Stable { acc.finish() } else { None };
    let saturation_percent = limits.map(|_| at_limit.iter().map(|&n| 100.0 * n as f64 / steps.max(1) as f64).collect());
    HardwareRun { run: Run { outcome, steps, peak_state: peak, metrics, history }, saturation_percent, readings }
}
