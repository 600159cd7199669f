//! Performance criteria: K_d of Eq. (46), K_u of Eq. (47), and the peak and RMS responses
//! a structural engineer checks.

use nalgebra::{DVector, DVectorView};

use crate::STANDARD_GRAVITY;
use crate::model::{Model, StateSpace};
use crate::simulate::Simulation;

/// Responses of one stable run. Vectors over floors run from the first floor to the top.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// RMS of each floor's displacement relative to the ground (m).
    pub rms_displacement_m: Vec<f64>,
    /// Peak |displacement| of each floor (m).
    pub peak_displacement_m: Vec<f64>,
    /// RMS interstorey drift x_i − x_{i−1}, with x_0 = 0 the ground (m).
    pub rms_drift_m: Vec<f64>,
    /// Peak |interstorey drift| (m).
    pub peak_drift_m: Vec<f64>,
    /// RMS absolute acceleration of each floor, relative acceleration + ground (m/s²).
    pub rms_absolute_acceleration_m_s2: Vec<f64>,
    /// Peak |absolute acceleration| (m/s²).
    pub peak_absolute_acceleration_m_s2: Vec<f64>,
    /// RMS force of each actuator (N), see [`actuator_force_factors`].
    pub rms_control_force_n: Vec<f64>,
    /// Peak |force| of each actuator (N).
    pub peak_control_force_n: Vec<f64>,
    /// K_u of Eq. (47) for each actuator: RMS force / (tr(M)·g) × 100 (%).
    pub ku_percent: Vec<f64>,
}

impl Metrics {
    /// RMS displacement of the top floor (the last degree of freedom), m.
    pub fn rms_top_displacement_m(&self) -> f64 {
        *self.rms_displacement_m.last().expect("a model has at least one floor")
    }

    /// Peak |displacement| of the top floor, m.
    pub fn peak_top_displacement_m(&self) -> f64 {
        *self.peak_displacement_m.last().expect("a model has at least one floor")
    }
}

/// K_d of Eq. (46): (RMS uncontrolled − RMS controlled) / RMS uncontrolled × 100 (%).
pub fn kd_percent(rms_uncontrolled: f64, rms_controlled: f64) -> f64 {
    (rms_uncontrolled - rms_controlled) / rms_uncontrolled * 100.0
}

/// The factor b_j turning control input u_j into the force of actuator j: the entry of
/// largest magnitude in column j of B₁ (for the paper's tendon, 4k_c cos α, so the force is
/// the tendon force on the first floor). For one actuator acting on several floors this is
/// the largest nodal force it produces.
pub fn actuator_force_factors(model: &Model) -> Vec<f64> {
    model
        .control_location()
        .column_iter()
        .map(|c| c.iter().copied().fold(0.0, |best: f64, x| if x.abs() > best.abs() { x } else { best }))
        .collect()
}

struct Accumulator {
    sum_sq: Vec<f64>,
    peak: Vec<f64>,
}

impl Accumulator {
    fn new(len: usize) -> Self {
        Self { sum_sq: vec![0.0; len], peak: vec![0.0; len] }
    }

    fn add(&mut self, values: impl Iterator<Item = f64>) {
        for ((s, p), v) in self.sum_sq.iter_mut().zip(&mut self.peak).zip(values) {
            *s += v * v;
            *p = p.max(v.abs());
        }
    }

    fn finish(self, count: usize) -> (Vec<f64>, Vec<f64>) {
        (self.sum_sq.iter().map(|s| (s / count as f64).sqrt()).collect(), self.peak)
    }
}

/// Metrics of a stable run of `model` whose continuous matrices are `continuous`.
/// Returns `None` for an empty or unstable run (its numbers would mean nothing).
pub fn metrics(model: &Model, continuous: &StateSpace, sim: &Simulation) -> Option<Metrics> {
    if sim.steps() == 0 || sim.outcome != crate::simulate::Outcome::Stable {
        return None;
    }
    let n = model.dofs();
    let factors = actuator_force_factors(model);
    let (mut disp, mut drift, mut acc, mut force) =
        (Accumulator::new(n), Accumulator::new(n), Accumulator::new(n), Accumulator::new(factors.len()));
    let mut zdot = DVector::<f64>::zeros(2 * n);
    let e = continuous.e.column(0);
    for k in 0..sim.steps() {
        let z = sim.state(k);
        let u = sim.input(k);
        let d = sim.ground[k];
        disp.add(z[..n].iter().copied());
        drift.add((0..n).map(|i| z[i] - if i == 0 { 0.0 } else { z[i - 1] }));
        zdot.gemv(1.0, &continuous.a, &DVectorView::from_slice(z, 2 * n), 0.0);
        zdot.gemv(1.0, &continuous.b, &DVectorView::from_slice(u, u.len()), 1.0);
        zdot.axpy(d, &e, 1.0);
        acc.add(zdot.as_slice()[n..].iter().map(|a| a + d));
        force.add(u.iter().zip(&factors).map(|(u, b)| u * b));
    }
    let steps = sim.steps();
    let (rms_displacement_m, peak_displacement_m) = disp.finish(steps);
    let (rms_drift_m, peak_drift_m) = drift.finish(steps);
    let (rms_absolute_acceleration_m_s2, peak_absolute_acceleration_m_s2) = acc.finish(steps);
    let (rms_control_force_n, peak_control_force_n) = force.finish(steps);
    let weight = model.mass().trace() * STANDARD_GRAVITY;
    let ku_percent = rms_control_force_n.iter().map(|f| f / weight * 100.0).collect();
    Some(Metrics {
        rms_displacement_m,
        peak_displacement_m,
        rms_drift_m,
        peak_drift_m,
        rms_absolute_acceleration_m_s2,
        peak_absolute_acceleration_m_s2,
        rms_control_force_n,
        peak_control_force_n,
        ku_percent,
    })
}
