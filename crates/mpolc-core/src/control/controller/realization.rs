//! A [`Controller`] as a discrete LTI system ([`Realization`]) and its loop around a plant
//! ([`ClosedLoop`]), sampled from the very arithmetic of the step: one step from each unit
//! state and input. A child of `controller`, as it reads and sets the state of the
//! controller's kernel step.

use mpolc_kernel::law::OwnedGains;
use nalgebra::{DMatrix, DVector, DefaultAllocator, Dim};

use super::{ClosedLoop, Controller, ControllerStorage};
use crate::numerics::linalg;
use crate::structure::discretize::Discrete;

/// The coordinates a controller's state is described in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Coordinates {
    /// The law's own state: [G₁ẑ_{k−1} (MOLC; ẑ_{k−1} itself if G₁ has dependent rows, see
    /// [`History`]); the force applied in the previous step (a fractional design delay with
    /// L ≥ 1); pending forces, oldest first; u_{k−1} (L = 0 only, for MOLC or a fractional
    /// design delay: for L ≥ 1 it is the newest pending force)].
    Law,
    /// Everything the implementation stores: [ẑ_{k−1}; the force applied in the previous
    /// step (a fractional design delay with L ≥ 1); pending forces, oldest first; running sum
    /// r (with a predictor); last computed force].
    Implementation,
}

/// How the law's coordinates hold ẑ_{k−1}. MOLC reads it only through G₁ẑ_{k−1}: in u_k
/// (Eq. 31, 43) and in the trapezoid predictor's P_h ẑ_{k−1}, P_h = −M⁻¹B_c G₁ Δt/2
/// (Eq. 45). So those n_c values are the law's state, not the 2n of ẑ_{k−1}: the other
/// 2n − n_c directions are never read, and storing them would only add modes at zero.
struct History {
    /// G₁ (n_c × 2n).
    g1: DMatrix<f64>,
    /// A right inverse of G₁ (2n × n_c, G₁·inverse = I): a ẑ_{k−1} with the stored G₁ẑ_{k−1}.
    inverse: DMatrix<f64>,
}

impl History {
    /// G₁ and its right inverse G₁ᵀ(G₁G₁ᵀ)⁻¹; `None` if G₁'s rows are (numerically)
    /// dependent, and the law's coordinates keep all of ẑ_{k−1}.
    fn new(g1: DMatrix<f64>) -> Option<Self> {
        let inverse = linalg::solve(&linalg::mul_nt(&g1, &g1), &g1)?.transpose();
        let identity = DMatrix::identity(g1.nrows(), g1.nrows());
        ((&g1 * &inverse - identity).amax() <= 1e-10).then_some(Self { g1, inverse })
    }
}

/// A controller as a discrete LTI system with state x_c. At step k it takes the plant's
/// state z_k (2n, m and m/s, for a law of the paper; the state of the plant as built, lags
/// included, for [`crate::devices::estimator::EstimatedController::realization`] and
/// [`crate::devices::assembly::LoopController::realization_with_noise`]) and the ground acceleration d_k (m/s²),
/// and returns the control input applied during step k:
///
/// u_k = c x_c + d_z z_k + d_d d_k,   x_c ← a x_c + b_z z_k + b_d d_k.
#[derive(Debug, Clone, PartialEq)]
pub struct Realization {
    /// State update (dim × dim).
    pub a: DMatrix<f64>,
    /// Effect of z_k on the next state (dim × 2n).
    pub b_z: DMatrix<f64>,
    /// Effect of d_k on the next state (dim × 1, per m/s²).
    pub b_d: DMatrix<f64>,
    /// Applied input from the state (n_c × dim).
    pub c: DMatrix<f64>,
    /// Applied input from z_k (n_c × 2n).
    pub d_z: DMatrix<f64>,
    /// Applied input from d_k (n_c × 1).
    pub d_d: DMatrix<f64>,
    /// Rows of the next state holding the force computed at step k (u_{k+L}); `None` for
    /// L = 0, where the computed force is the applied one.
    pub computed: Option<std::ops::Range<usize>>,
}

impl Realization {
    /// The force computed at step k as [on z_k, on x_c, on d_k].
    fn computed_force(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        match &self.computed {
            None => (self.d_z.clone(), self.c.clone(), self.d_d.clone()),
            Some(rows) => {
                let (start, len) = (rows.start, rows.len());
                (
                    self.b_z.rows(start, len).into_owned(),
                    self.a.rows(start, len).into_owned(),
                    self.b_d.rows(start, len).into_owned(),
                )
            }
        }
    }

    /// This controller around `plant` (Eq. 5) as x_{k+1} = Φ x_k + Γ d_k with
    /// x = [z_k; x_c; forces in flight; force applied in the previous step]. With
    /// `actual_delay = None` the plant receives the controller's output u_k; with `Some(a)`
    /// it receives instead the force computed `a` steps earlier (a true delay the controller
    /// does not know), and the a·n_c forces in flight, oldest first, are states too. A plant
    /// with a fractional input delay (`plant.b_previous`, [`crate::structure::delay`]) also
    /// holds the force applied in the previous step, the last n_c states.
    pub fn close(&self, plant: &Discrete, actual_delay: Option<usize>) -> ClosedLoop {
        let closed = self.close_with_force(plant, actual_delay);
        (closed.phi, closed.gamma)
    }

    /// [`Realization::close`] with the force the plant receives at step k, u_k = G x_k + G_d d_k.
    /// The exogenous input d may have several columns (the columns of `plant.e`, of
    /// `b_d` and of `d_d`): the ground acceleration, or the noise inputs of
    /// [`crate::analysis::stationary`].
    pub fn close_with_force(&self, plant: &Discrete, actual_delay: Option<usize>) -> ClosedWithForce {
        let (states, nc) = plant.b.shape();
        let dim = self.a.nrows();
        let flight = actual_delay.map_or(0, |a| a * nc);
        let held = plant.b_previous.as_ref().map_or(0, |_| nc);
        let total = states + dim + flight + held;
        // The applied force as G x + g d.
        let inputs = plant.e.ncols();
        let mut g = DMatrix::zeros(nc, total);
        let mut g_d = DMatrix::zeros(nc, inputs);
        let (comp_z, comp_c, comp_d) = self.computed_force();
        match actual_delay {
            None => {
                g.columns_mut(0, states).copy_from(&self.d_z);
                g.columns_mut(states, dim).copy_from(&self.c);
                g_d.copy_from(&self.d_d);
            }
            Some(0) => {
                g.columns_mut(0, states).copy_from(&comp_z);
                g.columns_mut(states, dim).copy_from(&comp_c);
                g_d.copy_from(&comp_d);
            }
            Some(_) => g.view_mut((0, states + dim), (nc, nc)).fill_with_identity(),
        }
        let mut phi = DMatrix::zeros(total, total);
        let mut gamma = DMatrix::zeros(total, inputs);
        phi.rows_mut(0, states).copy_from(&(&plant.b * &g));
        let mut plant_block = phi.view_mut((0, 0), (states, states));
        plant_block += &plant.a;
        gamma.rows_mut(0, states).copy_from(&(&plant.e + &plant.b * &g_d));
        phi.view_mut((states, 0), (dim, states)).copy_from(&self.b_z);
        phi.view_mut((states, states), (dim, dim)).copy_from(&self.a);
        gamma.rows_mut(states, dim).copy_from(&self.b_d);
        if flight > 0 {
            let first = states + dim;
            // Each force moves one place towards the plant; the newest is the one computed now.
            for i in 0..flight - nc {
                phi[(first + i, first + i + nc)] = 1.0;
            }
            let newest = states + dim + flight - nc;
            phi.view_mut((newest, 0), (nc, states)).copy_from(&comp_z);
            phi.view_mut((newest, states), (nc, dim)).copy_from(&comp_c);
            gamma.rows_mut(newest, nc).copy_from(&comp_d);
        }
        if let Some(b_previous) = &plant.b_previous {
            // z_{k+1} gets B₁ times the force applied in the previous step, which becomes
            // the force applied now.
            let last = total - nc;
            phi.view_mut((0, last), (states, nc)).copy_from(b_previous);
            phi.rows_mut(last, nc).copy_from(&g);
            gamma.rows_mut(last, nc).copy_from(&g_d);
        }
        ClosedWithForce { phi, gamma, force: g, force_d: g_d }
    }
}

/// [`Realization::close_with_force`]: the loop and the force the plant receives.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedWithForce {
    /// Φ (total × total).
    pub phi: DMatrix<f64>,
    /// Γ (total × inputs).
    pub gamma: DMatrix<f64>,
    /// G (n_c × total): the force received from the loop's state.
    pub force: DMatrix<f64>,
    /// G_d (n_c × inputs): the force received from the exogenous input.
    pub force_d: DMatrix<f64>,
}

impl<S: Dim, C: Dim> Controller<S, C>
where
    DefaultAllocator: ControllerStorage<S, C>,
{
    /// Length of the running sum in the implementation's state (0 without a predictor).
    fn running_len(&self) -> usize {
        if self.kernel.prediction().running.is_some() { self.states() } else { 0 }
    }

    /// Whether the law reads ẑ_{k−1} and u_{k−1}: MOLC's G₁ and u_{k−1} terms (Eq. 31, 33,
    /// 43, 45). An OLC controller overwrites both at every step without reading them.
    fn reads_history(&self) -> bool {
        matches!(self.kernel.feedback(), OwnedGains::Molc { .. })
    }

    /// The law's [`History`] (MOLC), `None` for OLC or when G₁'s rows are dependent.
    fn history(&self) -> Option<History> {
        match self.kernel.feedback() {
            OwnedGains::Molc { g1, .. } => {
                History::new(DMatrix::from_column_slice(g1.nrows(), g1.ncols(), g1.as_slice()))
            }
            OwnedGains::Olc { .. } => None,
        }
    }

    /// Whether the force applied in the previous step is a state of its own: the
    /// prediction reads it (a fractional design delay) and, with L ≥ 1, it is neither a
    /// pending force nor the last computed one (for L = 0 it is the last computed one).
    fn holds_applied(&self) -> bool {
        self.kernel.prediction().w_applied.is_some() && self.law.delay.whole_steps() > 0
    }

    /// Whether the law's coordinates end with u_{k−1}: at L = 0, where MOLC's u_{k−1} or the
    /// force applied in the previous step is no pending force.
    fn law_keeps_last(&self) -> bool {
        self.law.delay.whole_steps() == 0 && (self.reads_history() || self.kernel.prediction().w_applied.is_some())
    }

    /// Dimension of the controller's state in `coordinates` (`history`: [`Self::history`]).
    fn dimension(&self, coordinates: Coordinates, history: Option<&History>) -> usize {
        if let Some(run) = self.kernel.lti() {
            return run.state().len();
        }
        let (states, nc, pending) = (self.states(), self.actuators(), self.kernel.state.pending.len());
        let applied = if self.holds_applied() { nc } else { 0 };
        match coordinates {
            Coordinates::Law => {
                let held = match (self.reads_history(), history) {
                    (false, _) => 0,
                    (true, Some(_)) => nc,
                    (true, None) => states,
                };
                held + applied + pending + if self.law_keeps_last() { nc } else { 0 }
            }
            Coordinates::Implementation => states + applied + pending + self.running_len() + nc,
        }
    }

    /// Writes the controller's state in `coordinates` (layouts in [`Coordinates`]).
    fn store(&self, coordinates: Coordinates, history: Option<&History>, out: &mut [f64]) {
        if let Some(run) = self.kernel.lti() {
            out.copy_from_slice(run.state());
            return;
        }
        let (nc, delay, state) = (self.actuators(), self.law.delay.whole_steps(), &self.kernel.state);
        let law_history = coordinates == Coordinates::Law && self.reads_history();
        let mut at = 0;
        let mut put = |values: &[f64]| {
            out[at..at + values.len()].copy_from_slice(values);
            at += values.len();
        };
        match history.filter(|_| law_history) {
            Some(h) => put((&h.g1 * DVector::from_column_slice(state.zhat_prev.as_slice())).as_slice()),
            None if coordinates == Coordinates::Implementation || law_history => put(state.zhat_prev.as_slice()),
            None => {}
        }
        if self.holds_applied() {
            put(state.u_out.as_slice());
        }
        for i in 0..delay {
            // Column-major with n_c rows: column `slot` is one contiguous run.
            let slot = (state.head + i) % delay;
            put(&state.pending.as_slice()[slot * nc..(slot + 1) * nc]);
        }
        if coordinates == Coordinates::Implementation {
            put(&state.running.as_slice()[..self.running_len()]);
            put(state.u_last.as_slice());
        } else if self.law_keeps_last() {
            put(state.u_last.as_slice());
        }
    }

    /// The inverse of [`Controller::store`]. In law coordinates the running sum is rebuilt
    /// from the pending forces as the direct sum `window · pending` (see [`Controller::window`])
    /// and u_{k−1} is the newest pending force; what the law does not read is zero.
    fn load(&mut self, coordinates: Coordinates, history: Option<&History>, x: &[f64], window: Option<&DMatrix<f64>>) {
        if let Some(run) = self.kernel.lti_mut() {
            run.state_mut().copy_from_slice(x);
            return;
        }
        let (states, nc) = (self.states(), self.actuators());
        let (law_history, holds_applied) =
            (coordinates == Coordinates::Law && self.reads_history(), self.holds_applied());
        let (running, keeps_last) = (self.running_len(), self.law_keeps_last());
        let state = &mut self.kernel.state;
        let pending = state.pending.len();
        let mut at = 0;
        let mut take = |len: usize| {
            at += len;
            &x[at - len..at]
        };
        state.zhat_prev.fill(0.0);
        state.u_last.fill(0.0);
        state.u_out.fill(0.0);
        state.running.fill(0.0);
        state.head = 0;
        match history.filter(|_| law_history) {
            Some(h) => {
                let held = DVector::from_column_slice(take(nc));
                state.zhat_prev.copy_from_slice((&h.inverse * held).as_slice());
            }
            None if coordinates == Coordinates::Implementation || law_history => {
                state.zhat_prev.copy_from_slice(take(states));
            }
            None => {}
        }
        if holds_applied {
            state.u_out.copy_from_slice(take(nc));
        }
        let forces = take(pending);
        state.pending.as_mut_slice().copy_from_slice(forces);
        match coordinates {
            Coordinates::Implementation => {
                state.running.as_mut_slice()[..running].copy_from_slice(take(running));
                state.u_last.copy_from_slice(take(nc));
            }
            Coordinates::Law => {
                if let Some(w) = window {
                    state.running.copy_from_slice((w * DVector::from_column_slice(forces)).as_slice());
                }
                if pending > 0 {
                    state.u_last.copy_from_slice(&forces[pending - nc..]);
                } else if keeps_last {
                    state.u_last.copy_from_slice(take(nc));
                }
            }
        }
        if pending == 0 {
            // At L = 0 the force applied in the previous step is the last one computed.
            state.u_out.copy_from(&state.u_last);
        }
    }

    /// [A^{L−1}X, …, AX, X] (2n × L·n_c): the running sum r as the direct sum over the
    /// pending forces, oldest first (the sums of Eq. 44–45 and of the ZOH predictor).
    fn window(&self) -> Option<DMatrix<f64>> {
        let run = self.kernel.prediction().running.as_ref()?;
        let (states, nc, delay) = (self.states(), self.actuators(), self.law.delay.whole_steps());
        let mut w = DMatrix::zeros(states, delay * nc);
        for (i, power) in run.powers.iter().rev().enumerate() {
            w.columns_mut(i * nc, nc).copy_from_slice(power.as_slice());
        }
        Some(w)
    }

    /// The controller in `coordinates` as an LTI system, by applying one step to each unit
    /// state and input: the very arithmetic of [`Controller::step`].
    fn realize(&self, coordinates: Coordinates) -> Realization {
        let (states, nc, delay) = (self.states(), self.actuators(), self.law.delay.whole_steps());
        let (window, history) = match coordinates {
            Coordinates::Law => (self.window(), self.history()),
            Coordinates::Implementation => (None, None),
        };
        let dim = self.dimension(coordinates, history.as_ref());
        let mut c = self.clone();
        c.kernel.set_limits(None);
        let (mut x, mut z, mut next) = (vec![0.0; dim], vec![0.0; states], vec![0.0; dim]);
        let mut r = Realization {
            a: DMatrix::zeros(dim, dim),
            b_z: DMatrix::zeros(dim, states),
            b_d: DMatrix::zeros(dim, 1),
            c: DMatrix::zeros(nc, dim),
            d_z: DMatrix::zeros(nc, states),
            d_d: DMatrix::zeros(nc, 1),
            // Both layouts end with the newest force: the last pending one, or u_last.
            computed: (delay > 0).then(|| dim - nc..dim),
        };
        for j in 0..dim + states + 1 {
            x.fill(0.0);
            z.fill(0.0);
            let mut d = 0.0;
            match j {
                j if j < dim => x[j] = 1.0,
                j if j < dim + states => z[j - dim] = 1.0,
                _ => d = 1.0,
            }
            c.load(coordinates, history.as_ref(), &x, window.as_ref());
            let u = c.advance(&z, d);
            let (state_col, out_col) = match j {
                j if j < dim => (r.a.column_mut(j), r.c.column_mut(j)),
                j if j < dim + states => (r.b_z.column_mut(j - dim), r.d_z.column_mut(j - dim)),
                _ => (r.b_d.column_mut(0), r.d_d.column_mut(0)),
            };
            let mut out_col = out_col;
            out_col.copy_from_slice(u);
            c.store(coordinates, history.as_ref(), &mut next);
            let mut state_col = state_col;
            state_col.copy_from_slice(&next);
        }
        r
    }

    /// The control law as an LTI system in its own coordinates: [G₁ẑ_{k−1} (MOLC laws, see
    /// `History`); the L pending forces, oldest first; u_{k−1} (MOLC at L = 0)]. The predictor's sums
    /// are the direct sums of Eq. (44)–(45) / the ZOH formula over the pending forces, so
    /// this carries none of the implementation's internal modes (see
    /// [`Controller::implementation_realization`]). For a compensation of
    /// [`crate::control::compensators`] the coordinates are its state x = [ξ; held; pending]
    /// in both realizations.
    pub fn realization(&self) -> Realization {
        self.realize(Coordinates::Law)
    }

    /// The controller as implemented, in the coordinates [ẑ_{k−1}; pending forces oldest
    /// first; running sum r; last computed force]. The running sum adds the modes of the
    /// design A (its deviation from the direct sum evolves as r ← A r), which cancel exactly
    /// and are invisible from outside; the refresh in [`Controller::step`] keeps its rounding
    /// from accumulating. For diagnostics: its spectral radius is that of the
    /// implementation, not of the law.
    pub fn implementation_realization(&self) -> Realization {
        self.realize(Coordinates::Implementation)
    }

    /// The law's loop around `plant` (Eq. 5) as one LTI system x_{k+1} = Φ x_k + Γ d_k with
    /// x = [z_k; the law's state of [`Controller::realization`]]. Its spectral radius decides
    /// the law's stability exactly.
    pub fn closed_loop(&self, plant: &Discrete) -> ClosedLoop {
        self.realization().close(plant, None)
    }

    /// As [`Controller::closed_loop`], but the forces reach `plant` `actual_delay` steps
    /// after they are computed instead of the design delay L (a delay the predictor does not
    /// know); the extra states are the forces in flight, oldest first. `None` is the design
    /// delay.
    pub fn closed_loop_with_delay(&self, plant: &Discrete, actual_delay: Option<usize>) -> ClosedLoop {
        self.realization().close(plant, actual_delay)
    }
}
