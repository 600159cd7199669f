//! The Kalman filter in front of a law in the exported step ([`Controller::c_source_estimated`]):
//! the current-estimator form of `devices::estimator` (its module docs give the equations),
//! written in the order of `EstimatedController::step`, so that in double precision the
//! forces are the engine's to the bit as for the law alone.

use nalgebra::DMatrix;

use super::{Controller, Writer};

/// A steady-state Kalman filter in current-estimator form in front of the law
/// ([`Controller::c_source_estimated`]): the matrices of `devices::estimator::Estimator`
/// (whose module docs give the equations), p sensors, on the law's states.
#[derive(Debug, Clone, Copy)]
pub struct CFilter<'a> {
    /// A of the plant the filter was designed on (Eq. 5; states × states).
    pub a: &'a DMatrix<f64>,
    /// B (states × actuators; B₀ for a design delay with a fraction of a step).
    pub b: &'a DMatrix<f64>,
    /// B₁ (states × actuators), the weight of u_{k−1} in the prediction, for a design delay
    /// with a fraction of a step (`devices::estimator`'s module docs).
    pub b_previous: Option<&'a DMatrix<f64>>,
    /// E (states × 1).
    pub e: &'a DMatrix<f64>,
    /// C of the sensors, y_k = C x_k + D u_{k−1} + F d_k + v_k (p × states).
    pub c: &'a DMatrix<f64>,
    /// D (p × actuators).
    pub d: &'a DMatrix<f64>,
    /// M, x̂_{k|k} = x̂_{k|k−1} + M e_k (states × p).
    pub gain: &'a DMatrix<f64>,
    /// W, ŵ_k = W e_k (1 × p).
    pub ground_gain: &'a DMatrix<f64>,
    /// The ground-acceleration sensor whose reading (less D u_{k−1}) the law takes as d_k;
    /// `None`: ŵ_k.
    pub ground_channel: Option<usize>,
}

impl CFilter<'_> {
    /// Panics unless the filter fits a law on `states` states with `actuators` inputs.
    pub(super) fn check(&self, states: usize, actuators: usize) {
        let p = self.c.nrows();
        let fits = |m: &DMatrix<f64>, shape: (usize, usize)| m.shape() == shape;
        assert!(
            fits(self.a, (states, states))
                && fits(self.b, (states, actuators))
                && self.b_previous.is_none_or(|b1| fits(b1, (states, actuators)))
                && fits(self.e, (states, 1))
                && fits(self.c, (p, states))
                && fits(self.d, (p, actuators))
                && fits(self.gain, (states, p))
                && fits(self.ground_gain, (1, p))
                && self.ground_channel.is_none_or(|g| g < p),
            "the filter's sizes do not fit the law ({states} states, {actuators} actuators)"
        );
    }
}

impl Writer {
    /// The filter's matrices as `static const` arrays (column-major).
    pub(super) fn filter_constants(&mut self, f: &CFilter<'_>) {
        for (name, m) in [
            ("FILTER_A", f.a),
            ("FILTER_B", f.b),
            ("FILTER_E", f.e),
            ("FILTER_C", f.c),
            ("FILTER_D", f.d),
            ("FILTER_M", f.gain),
            ("FILTER_W", f.ground_gain),
        ] {
            self.constant(name, m.as_slice());
        }
        if let Some(b1) = f.b_previous {
            self.constant("FILTER_B_PREVIOUS", b1.as_slice());
        }
    }

    /// The body of the estimated `mpolc_step`: ỹ_k = y_k − D u_{k−1}, e_k = ỹ_k − C x̂_{k|k−1},
    /// x̂_{k|k} = x̂_{k|k−1} + M e_k, ŵ_k = W e_k; the law on x̂_{k|k} and d_k (the ground
    /// sensor's ỹ, or ŵ_k); x̂_{k+1|k} = A x̂_{k|k} + B₀ u_k + B₁ u_{k−1} + E ŵ_k (B₁ with
    /// a fractional design delay: A x̂_{k|k} + B₁ u_{k−1} is then formed before the law's
    /// step, while `state->u_out` still holds u_{k−1}, in mpolc-kernel's order).
    pub(super) fn filter_step(&mut self, c: &Controller, f: &CFilter<'_>) {
        let (states, inputs, sensors) = ("MPOLC_STATES", "MPOLC_INPUTS", "MPOLC_SENSORS");
        // state->u_out still holds u_{k−1}, the force applied in the previous step.
        self.line("for (i = 0; i < MPOLC_SENSORS; ++i) state->corrected[i] = y[i];");
        self.gemv("state->corrected", [sensors, inputs], "-1.0", "FILTER_D", "state->u_out", "1.0");
        self.line("for (i = 0; i < MPOLC_SENSORS; ++i) state->innovation[i] = state->corrected[i];");
        self.gemv("state->innovation", [sensors, states], "-1.0", "FILTER_C", "state->prior", "1.0");
        self.line("for (i = 0; i < MPOLC_STATES; ++i) state->estimate[i] = state->prior[i];");
        self.gemv("state->estimate", [states, sensors], "1.0", "FILTER_M", "state->innovation", "1.0");
        // Rust's f64 sum, which starts from −0.0.
        self.flops += 2 * self.p;
        self.line("w_hat = -0.0;");
        self.line("for (i = 0; i < MPOLC_SENSORS; ++i) w_hat = w_hat + FILTER_W[i] * state->innovation[i];");
        self.z_in = "state->estimate";
        self.d_in = f.ground_channel.map_or_else(|| "w_hat".into(), |g| format!("state->corrected[{g}]"));
        if f.b_previous.is_some() {
            self.gemv("state->prior", [states, states], "1.0", "FILTER_A", "state->estimate", "0.0");
            self.gemv("state->prior", [states, inputs], "1.0", "FILTER_B_PREVIOUS", "state->u_out", "1.0");
        }
        self.step(c);
        if f.b_previous.is_none() {
            self.gemv("state->prior", [states, states], "1.0", "FILTER_A", "state->estimate", "0.0");
        }
        self.gemv("state->prior", [states, inputs], "1.0", "FILTER_B", "state->u_out", "1.0");
        self.flops += 2 * self.s;
        self.line("for (i = 0; i < MPOLC_STATES; ++i) state->prior[i] = w_hat * FILTER_E[i] + state->prior[i];");
    }
}
