//! Simulation of the loop as built ([`crate::devices`]): sensors with noise, the Kalman
//! filter, force limits, actuator lag and a true delay of its own, on dynamic sizes.

use nalgebra::DVector;

use crate::analysis::history::{Outcome, Simulation};
use crate::analysis::metrics::{Accumulator, ResponseModel};
use crate::analysis::simulate::{ActuatorDelay, Run, RunOptions};
use crate::devices::assembly::{Hardware, LoopController, TruePlant};
use crate::devices::sensors::Noise;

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

/// What the controller read and computed at each simulated step of a [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct Readings {
    /// y_k as the filter read it, noise included (steps × p, row-major, each in its output's
    /// unit); empty for a full-state controller.
    pub y: Vec<f64>,
    /// u_k as the controller returned it (steps × n_c, units of B), before any lag (the
    /// history holds the delivered force).
    pub commands: Vec<f64>,
}

/// Runs the loop of `controller` on `plant` over `ground` (m/s² per control step) from
/// rest: at every step the sensors' reading (with seeded noise, read before the actuators
/// are updated, so an accelerometer feels the force of the previous step) or the state, the
/// controller's force (clipped to the limits), the forces in flight when
/// `options.actual_delay` is not the design delay, the lags, and the metrics of `responses`
/// accumulated in the loop; with `options.keep_history`, the histories and [`Readings`].
/// Dynamic sizes; the loop allocates nothing per step.
pub fn run(
    plant: &TruePlant,
    hardware: &Hardware,
    responses: &ResponseModel,
    ground: &[f64],
    controller: &LoopController,
    options: &RunOptions,
) -> HardwareRun {
    let (states, nc) = plant.discrete.b.shape();
    let structure = 2 * plant.floors;
    let mut controller = controller.clone();
    controller.reset();
    let mut noise = hardware.sensors.as_ref().map(|s| Noise::new(&s.noise_rms, s.seed));
    let p = plant.outputs.as_ref().map_or(0, |o| o.c.nrows());
    let limits = controller.controller().input_limits().map(<[f64]>::to_vec);
    let mut in_flight = options.actual_delay.map(|a| ActuatorDelay::new(a, nc));
    let (mut x, mut next) = (DVector::zeros(states), DVector::zeros(states));
    let (mut u, mut delivered) = (DVector::zeros(nc), DVector::zeros(nc));
    let mut z = DVector::zeros(structure);
    let mut y = DVector::zeros(p);
    let mut at_limit = vec![0usize; nc];
    let mut acc = Accumulator::dynamic(responses);
    let mut history = options.keep_history.then(|| Simulation {
        dt: plant.discrete.dt,
        states: structure,
        actuators: nc,
        z: Vec::with_capacity(ground.len() * structure),
        u: Vec::with_capacity(ground.len() * nc),
        ground: Vec::new(),
        outcome: Outcome::Stable,
    });
    let mut readings = options
        .keep_history
        .then(|| Readings { y: Vec::with_capacity(ground.len() * p), commands: Vec::with_capacity(ground.len() * nc) });
    let limit = options.bound.min(f64::MAX);
    let (mut peak, mut current) = (0.0f64, 0.0f64);
    let mut outcome = Outcome::Stable;
    let mut steps = ground.len();
    for (k, &d) in ground.iter().enumerate() {
        let own = match &mut controller {
            LoopController::FullState(c) => c.step(&x.as_slice()[..c.states()], d),
            LoopController::Estimated(c) => {
                let o = plant.outputs.as_ref().expect("a plant with sensors");
                // y = C x + D u_{k−1} + F d + v, u (still) the input of the previous step.
                y.gemv(1.0, &o.c, &x, 0.0);
                y.gemv(1.0, &o.d, &u, 1.0);
                y.axpy(d, &o.f.column(0), 1.0);
                if let Some(n) = noise.as_mut() {
                    n.add_to(y.as_mut_slice());
                }
                c.step(y.as_slice())
            }
        };
        if let Some(r) = readings.as_mut() {
            r.y.extend_from_slice(y.as_slice());
            r.commands.extend_from_slice(own);
        }
        match in_flight.as_mut() {
            None => u.copy_from_slice(own),
            Some(line) => line.pass(controller.controller().computed(), u.as_mut_slice()),
        }
        if let Some(l) = &limits {
            for j in 0..nc {
                at_limit[j] += usize::from(u[j].abs() >= l[j] * (1.0 - 1e-12));
            }
        }
        hardware.actuators.delivered(structure, x.as_slice(), u.as_slice(), delivered.as_mut_slice());
        z.copy_from(&x.rows(0, structure));
        peak = peak.max(current);
        acc.add(&z, Some(&delivered), d);
        if let Some(h) = history.as_mut() {
            h.z.extend_from_slice(z.as_slice());
            h.u.extend_from_slice(delivered.as_slice());
        }
        next.gemv(1.0, &plant.discrete.a, &x, 0.0);
        next.gemv(1.0, &plant.discrete.b, &u, 1.0);
        next.axpy(d, &plant.discrete.e.column(0), 1.0);
        std::mem::swap(&mut x, &mut next);
        let mut inside = true;
        current = 0.0;
        for &v in x.iter() {
            inside &= v.abs() <= limit;
            current = current.max(v.abs());
        }
        if !inside {
            outcome = Outcome::Unstable { step: k + 1 };
            steps = k + 1;
            break;
        }
    }
    if let Some(h) = history.as_mut() {
        h.outcome = outcome;
        h.ground = ground[..steps].to_vec();
    }
    acc.flush();
    let metrics = if outcome == Outcome::Stable { acc.finish() } else { None };
    let saturation_percent = limits.map(|_| at_limit.iter().map(|&n| 100.0 * n as f64 / steps.max(1) as f64).collect());
    HardwareRun { run: Run { outcome, steps, peak_state: peak, metrics, history }, saturation_percent, readings }
}
