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

/// Runs Eq. (5) from z₀ = 0 over the ground accelerations `ground` (m/s², one per control
/// step), asking `controller` (if any) for u_k at every step k given z_k and d_k.
///
/// The run stops as unstable at the first step whose state is non-finite or has an entry
/// larger in magnitude than `bound` (m or m/s).
pub fn simulate(plant: &Discrete, ground: &[f64], mut controller: Option<&mut Controller>, bound: f64) -> Simulation {
    let (states, actuators) = plant.b.shape();
    let mut z = DVector::<f64>::zeros(states);
    let mut next = DVector::<f64>::zeros(states);
    let mut zs = Vec::with_capacity(ground.len() * states);
    let mut us = Vec::with_capacity(ground.len() * actuators);
    let zero_force = vec![0.0; actuators];
    let e = plant.e.column(0);
    let mut outcome = Outcome::Stable;
    for (k, &d) in ground.iter().enumerate() {
        let u = match controller.as_deref_mut() {
            Some(c) => c.step(z.as_slice(), d),
            None => &zero_force,
        };
        zs.extend_from_slice(z.as_slice());
        us.extend_from_slice(u);
        next.gemv(1.0, &plant.a, &z, 0.0);
        next.gemv(1.0, &plant.b, &DVectorView::from_slice(u, actuators), 1.0);
        next.axpy(d, &e, 1.0);
        std::mem::swap(&mut z, &mut next);
        if z.iter().any(|x| !(x.abs() <= bound)) {
            outcome = Outcome::Unstable { step: k + 1 };
            break;
        }
    }
    let simulated = zs.len() / states;
    Simulation { dt: plant.dt, states, actuators, z: zs, u: us, ground: ground[..simulated].to_vec(), outcome }
}
