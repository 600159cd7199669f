//! An [`EstimatedController`] as a discrete LTI system on the true plant's states
//! ([`Realization`]), and how the sensors' noise enters it ([`NoisyRealization`]): from the
//! filter's and the law's matrices. A child of `estimator`, as it reads the filter's design.

use nalgebra::DMatrix;

use super::EstimatedController;
use crate::control::controller::Realization;
use crate::devices::sensors::OutputMatrices;

/// [`EstimatedController::realization_with_noise`]: the controller as an LTI system and how
/// the sensors' noise v_k (p values, each in its output's unit) enters it.
#[derive(Debug, Clone, PartialEq)]
pub struct NoisyRealization {
    /// The controller on the true plant's states and d_k.
    pub realization: Realization,
    /// Effect of v_k on the controller's next state (dim × p).
    pub noise_b: DMatrix<f64>,
    /// Effect of v_k on the applied input (n_c × p).
    pub noise_d: DMatrix<f64>,
}

impl EstimatedController {
    /// Whether the controller holds u_{k−1} as a state of its realization: its sensors feel
    /// the force (accelerometers), or its filter's prediction reads it (B₁, a fractional
    /// design delay).
    fn holds_applied(&self) -> bool {
        self.estimator.matrices.d.amax() > 0.0 || self.estimator.plant.b_previous.is_some()
    }

    /// This controller as an LTI system on a true plant whose sensors read
    /// y = C_t x + F_t d (`true_outputs`, on the true plant's state x, which holds the force
    /// applied in the previous step where the sensors feel it: see
    /// [`crate::devices::assembly::TruePlant::loop_plant`]; `true_outputs.d` must be zero):
    /// state [x̂_{k|k−1}; the law's state of its
    /// [`Controller::realization`](crate::control::controller::Controller::realization);
    /// u_{k−1} if the sensors feel the force or the prediction reads it (B₁)], inputs x and
    /// d. Close it with [`Realization::close`].
    pub fn realization(&self, true_outputs: &OutputMatrices) -> Realization {
        self.realization_with_noise(true_outputs).realization
    }

    /// [`EstimatedController::realization`] and the sensors' noise as a second input: the
    /// filter reads ỹ = C_t x + F_t d − D u_{k−1} + v.
    ///
    /// # Panics
    /// If `true_outputs.d` is not zero.
    pub fn realization_with_noise(&self, true_outputs: &OutputMatrices) -> NoisyRealization {
        assert!(true_outputs.d.amax() == 0.0, "the true plant's sensors read its held input as a state");
        let est = &self.estimator;
        let law = self.controller.realization();
        let (s, nc, p) = (est.states(), est.plant.b.ncols(), est.sensors());
        let dim = law.a.nrows();
        let (a, b, e, c, m) = (&est.plant.a, &est.plant.b, &est.plant.e, &est.matrices.c, &est.gain);
        let w = &est.ground_gain;
        // x̂ = X_p x̂⁻ + M ỹ; d̂ = H_p x̂⁻ + H_y ỹ.
        let x_p = DMatrix::identity(s, s) - m * c;
        let (h_p, h_y) = match est.ground_channel {
            Some(g) => (DMatrix::zeros(1, s), DMatrix::from_fn(1, p, |_, j| if j == g { 1.0 } else { 0.0 })),
            None => (-(w * c), w.clone()),
        };
        // The controller from ỹ: u = C_K x_K + D_K ỹ, x_K ← A_K x_K + B_K ỹ.
        let mut c_k = DMatrix::zeros(nc, s + dim);
        c_k.columns_mut(0, s).copy_from(&(&law.d_z * &x_p + &law.d_d * &h_p));
        c_k.columns_mut(s, dim).copy_from(&law.c);
        let d_k = &law.d_z * m + &law.d_d * &h_y;
        let mut a_k = DMatrix::zeros(s + dim, s + dim);
        a_k.view_mut((0, 0), (s, s)).copy_from(&(a * &x_p - e * (w * c)));
        a_k.view_mut((s, 0), (dim, s)).copy_from(&(&law.b_z * &x_p + &law.b_d * &h_p));
        a_k.view_mut((s, s), (dim, dim)).copy_from(&law.a);
        let mut plant_rows = a_k.rows_mut(0, s);
        plant_rows += b * &c_k;
        let mut b_k = DMatrix::zeros(s + dim, p);
        b_k.rows_mut(0, s).copy_from(&(a * m + e * w + b * &d_k));
        b_k.rows_mut(s, dim).copy_from(&(&law.b_z * m + &law.b_d * &h_y));
        let computed = law.computed.map(|r| r.start + s..r.end + s);
        let (c_t, f_t) = (&true_outputs.c, &true_outputs.f);
        if !self.holds_applied() {
            let realization = Realization {
                b_z: &b_k * c_t,
                b_d: &b_k * f_t,
                d_z: &d_k * c_t,
                d_d: &d_k * f_t,
                a: a_k,
                c: c_k,
                computed,
            };
            return NoisyRealization { realization, noise_b: b_k, noise_d: d_k };
        }
        // With x_u = u_{k−1}: ỹ = C_t x + F_t d − D x_u + v, x̂⁻ ← … + B₁ x_u, and x_u ← u_k.
        let n = s + dim;
        let dd = &est.matrices.d;
        let mut a_full = DMatrix::zeros(n + nc, n + nc);
        a_full.view_mut((0, 0), (n, n)).copy_from(&a_k);
        a_full.view_mut((0, n), (n, nc)).copy_from(&(-(&b_k * dd)));
        if let Some(b1) = &est.plant.b_previous {
            let mut previous = a_full.view_mut((0, n), (s, nc));
            previous += b1;
        }
        a_full.view_mut((n, 0), (nc, n)).copy_from(&c_k);
        a_full.view_mut((n, n), (nc, nc)).copy_from(&(-(&d_k * dd)));
        let mut c_full = DMatrix::zeros(nc, n + nc);
        c_full.columns_mut(0, n).copy_from(&c_k);
        c_full.columns_mut(n, nc).copy_from(&(-(&d_k * dd)));
        let mut noise_b = DMatrix::zeros(n + nc, p);
        noise_b.rows_mut(0, n).copy_from(&b_k);
        noise_b.rows_mut(n, nc).copy_from(&d_k);
        let realization = Realization {
            a: a_full,
            b_z: &noise_b * c_t,
            b_d: &noise_b * f_t,
            c: c_full,
            d_z: &d_k * c_t,
            d_d: &d_k * f_t,
            computed,
        };
        NoisyRealization { realization, noise_b, noise_d: d_k }
    }
}
