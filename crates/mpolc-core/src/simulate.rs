//! Time-history simulation of the discrete plant, Eq. (5): z_{k+1} = A z_k + B u_k + E d_k.

use nalgebra::{DVector, DVectorView};

use crate::controller::Controller;
use crate::discretize::Discrete;

/// How a simulation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "outcome")]
pub enum Outcome {
    /// Every step stayed finite and within the bound.
    Stable,
    /// The state left the bound (or became non-finite) at this step; histories stop
    /// before it.
    Unstable {
        /// The first step whose state is out of bounds.
        step: usize,
    },
}

/// Histories of one run, sampled at the control step.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// Δt (s).
    pub dt: f64,
    /// 2n.
    pub states: usize,
    /// n_c.
    pub actuators: usize,
    /// z_k for k = 0..steps, row-major (steps × 2n): displacements (m) then velocities (m/s),
    /// relative to the ground.
    pub z: Vec<f64>,
    /// u_k (steps × n_c), the input applied during step k.
    pub u: Vec<f64>,
    /// Ground acceleration d_k (m/s²) for the simulated steps.
    pub ground: Vec<f64>,
    /// Stable, or where it diverged.
    pub outcome: Outcome,
}

impl Simulation {
    /// Number of steps simulated (all of the record when stable).
    pub fn steps(&self) -> usize {
        self.ground.len()
    }

    /// State at step k.
    pub fn state(&self, k: usize) -> &[f64] {
        &self.z[k * self.states..(k + 1) * self.states]
    }

    /// Input at step k.
    pub fn input(&self, k: usize) -> &[f64] {
        &self.u[k * self.actuators..(k + 1) * self.actuators]
    }
}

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
    fn pass(&mut self, computed: &[f64], applied: &mut [f64]) {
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

/// Runs Eq. (5) from z₀ = 0 over the ground accelerations `ground` (m/s², one per control
/// step), asking `controller` (if any) for u_k at every step k given z_k and d_k.
///
/// The run stops as unstable at the first step whose state is non-finite or has an entry
/// larger in magnitude than `bound` (m or m/s).
pub fn simulate(plant: &Discrete, ground: &[f64], controller: Option<&mut Controller>, bound: f64) -> Simulation {
    simulate_with_delay(plant, ground, controller, None, bound)
}

/// As [`simulate`], but with an [`ActuatorDelay`]: the forces the controller computes reach
/// the plant after the actuator's delay instead of the controller's design delay.
pub fn simulate_with_delay(
    plant: &Discrete,
    ground: &[f64],
    mut controller: Option<&mut Controller>,
    mut actuator: Option<ActuatorDelay>,
    bound: f64,
) -> Simulation {
    let (states, actuators) = plant.b.shape();
    let mut delayed = vec![0.0; actuators];
    let mut z = DVector::<f64>::zeros(states);
    let mut next = DVector::<f64>::zeros(states);
    let mut zs = Vec::with_capacity(ground.len() * states);
    let mut us = Vec::with_capacity(ground.len() * actuators);
    let zero_force = vec![0.0; actuators];
    let e = plant.e.column(0);
    let mut outcome = Outcome::Stable;
    for (k, &d) in ground.iter().enumerate() {
        let u = match (controller.as_deref_mut(), actuator.as_mut()) {
            (Some(c), None) => c.step(z.as_slice(), d),
            (Some(c), Some(line)) => {
                c.step(z.as_slice(), d);
                line.pass(c.computed(), &mut delayed);
                &delayed
            }
            (None, _) => &zero_force,
        };
        zs.extend_from_slice(z.as_slice());
        us.extend_from_slice(u);
        next.gemv(1.0, &plant.a, &z, 0.0);
        next.gemv(1.0, &plant.b, &DVectorView::from_slice(u, actuators), 1.0);
        next.axpy(d, &e, 1.0);
        std::mem::swap(&mut z, &mut next);
        if z.iter().any(|x| !x.is_finite() || x.abs() > bound) {
            outcome = Outcome::Unstable { step: k + 1 };
            break;
        }
    }
    let simulated = zs.len() / states;
    Simulation { dt: plant.dt, states, actuators, z: zs, u: us, ground: ground[..simulated].to_vec(), outcome }
}
