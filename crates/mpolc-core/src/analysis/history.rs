//! What a simulation leaves: how it ended ([`Outcome`]) and, when kept, its histories
//! ([`Simulation`]) and, for the loop as built, what its controller read ([`Readings`]). [`crate::analysis::simulate`] writes them; [`crate::analysis::metrics`]
//! reads them.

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

/// What the controller read and computed at each simulated step of
/// [`crate::analysis::hardware_run::run`], kept with the history.
#[derive(Debug, Clone, PartialEq)]
pub struct Readings {
    /// y_k as the filter read it, noise included (steps × p, row-major, each in its output's
    /// unit); empty for a full-state controller.
    pub y: Vec<f64>,
    /// u_k as the controller returned it (steps × n_c, units of B), before any lag (the
    /// history holds the delivered force).
    pub commands: Vec<f64>,
}
