//! The real-time `mpolc.Controller` (its Riccati solutions and gains alone: `gains`).

use mpolc_core::control::controller::{Algorithm, ClosedLoop, Law, StepError};
use mpolc_core::control::predictor::Predictor;
use mpolc_core::devices::assembly::{Hardware, LoopController, TruePlant};
use mpolc_core::devices::estimator::Estimator;
use mpolc_core::limits;
use mpolc_core::structure::discretize::discretize;
use mpolc_core::structure::model::Model;
use mpolc_core::study::config::{TrueDelay, Weights, energy_weight};
use mpolc_core::study::scans::true_loop;
use mpolc_core::study::suite::Design;
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{matrix, matrix_or_scalar, per_item, to_numpy1, to_numpy2, vector};
use crate::errors::{Error, Result};
use crate::estimator::{PyEstimator, actuators};
use crate::law::law_with_delay;
use crate::model::{PyModel, Triple};

pub(crate) type Four<'py> =
    (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Real-time controller of one control law: ideal OLC (Eq. 11) or MOLC (Eq. 31),
/// delayed (Eq. 32–35) or predictive POLC / MPOLC (Eq. 41–45). It runs the same Rust
/// code as `mpolc run`: `step` is `mpolc_core::control::controller::Controller::step`.
///
/// Args:
///     model: the structure (`Model`).
///     dt: control (sampling) step Δt (s); the plant is discretized with it.
///     algorithm: "olc" or "molc".
///     delay_steps: delay L in control steps (τ = L·Δt): the force computed from z_k is
///         applied at step k + L; 0 (the default) for the ideal law.
///     delay: the delay τ in seconds instead (give delay_steps or delay, not both): τ/Δt
///         rounded to 10⁻⁹ of a step, any real number of steps from 0 to MAX_DELAY_STEPS.
///         A τ that is not a whole number of steps, (L + μ)Δt, is a force computed from
///         z_k acting from t_k + τ: the plant is sampled with the input delayed by μΔt
///         and the predictor predicts to t_k + τ. It runs on every loop: with an
///         estimator the Kalman filter predicts with the force applied in the previous
///         step as well (x̂_{k+1|k} = A x̂_{k|k} + B₀ u_k + B₁ u_{k−1} + E ŵ_k), a force
///         limit clips each force the predictor then reads, a lag is part of the sampled
///         plant.
///     compensation: "none" (apply the delayed law as is) or "predictive" (predict the
///         state τ ahead); ignored for a zero delay.
///     predictor: "trapezoid" (the paper's Eq. 41–45) or "zoh" (exact for the ZOH
///         plant); used only with predictive compensation and a delay above 0.
///     state_weight: Q, 2n×2n; None or "energy" for Q = diag(K, M) (Table 1).
///     control_weight: R, n_c×n_c, or a scalar for one actuator (for MOLC, the weight on
///         the force increment Δu).
///     estimator: an `Estimator` of the same model and dt: the law then reads its
///         estimate x̂_{k|k} instead of the state, and `step` takes the sensors' reading.
///     force_limit: largest |force| of each actuator (N, the force b_j·u_j of K_u), or
///         one number for every actuator; each computed force is clipped to it, so the delay line and the predictor hold the
///         forces that really act. None: unlimited.
///     actuator_time_constant: first-order lag τ ḟ = u − f of each actuator's delivered
///         force behind the command (s), or one number for every actuator, which the law
///         does not know; None or 0: none. Part of the loop every analysis of this
///         controller builds (`simulate`, `simulate_many`, `closed_loop`,
///         `frequency_response`, `stationary_rms`).
///
/// Raises:
///     MpolcError: an unknown name, a bad dt or delay (or both delay_steps and delay),
///         Q not PSD, R not PD, a force limit not positive, a time constant negative, an
///         estimator of another model or dt.
///     ShapeError: Q or R of the wrong shape, force_limit of the wrong length.
///     NotStabilizableError, NotDetectableError, ConvergenceError: no stabilizing gain.
#[pyclass(module = "mpolc", name = "Controller")]
pub(crate) struct PyController {
    /// The core's design: plant, gains, and the loop's sensors, force limits and filter.
    pub(crate) design: Design,
    /// The law as the loop runs it: with the force limits, fed by the filter if any.
    pub(crate) running: LoopController,
    pub(crate) model: Model,
    weights: Weights,
}

impl PyController {
    /// The controller must have been designed with step `dt` for a model of `model`'s size.
    pub(crate) fn check_fits(&self, model: &Model, dt: f64) -> Result<()> {
        if self.design.discrete.dt != dt {
            return Err(Error::value(format!(
                "dt: the controller was designed for dt = {} s, got {dt} s",
                self.design.discrete.dt
            )));
        }
        if self.model.dofs() != model.dofs() || self.model.actuators() != model.actuators() {
            return Err(Error::shape("controller: designed for a model of another size".into()));
        }
        Ok(())
    }

    /// The sensors and actuators of this controller's loop, with actuator lags
    /// `time_constant` (s per actuator, not designed for) in place of its own if given
    /// (`simulate`'s deprecated `actuator_time_constant`).
    pub(crate) fn hardware(&self, time_constant: Option<Vec<f64>>) -> Result<Hardware> {
        let hw = &self.design.hardware;
        match time_constant {
            None => Ok(hw.clone()),
            Some(t) => Ok(Hardware {
                sensors: hw.sensors.clone(),
                actuators: actuators(self.model.actuators(), hw.actuators.force_limit_n.clone(), Some(t))?,
            }),
        }
    }

    /// The loop of this controller on `model` sampled with `dt` (Φ, Γ): the loop as built
    /// (`mpolc_core::study::scans::true_loop`, as `mpolc frf` builds it: its sensors,
    /// filter and actuator lags, force limits left out, the input delayed by the fraction of
    /// a step of a delay that is not whole). Releases the GIL.
    pub(crate) fn loop_on(&self, py: Python<'_>, model: &Model, dt: f64) -> Result<ClosedLoop> {
        let d = &self.design;
        let law = self.running.law();
        py.detach(|| {
            let plant = TruePlant::new_or_reuse(model, &d.hardware, dt, &self.model, &d.discrete)?;
            Ok(true_loop(d, law, &plant, TrueDelay::Offset(0))?
                .expect("no delay offset: the true delay is the design delay"))
        })
    }

    /// A controller of `law` designed by the core (`mpolc_core::study::suite::Design`, as a
    /// study does) for `model` sampled with `dt`, with weights Q, R and run by `hardware`
    /// (its law fed by `estimator` when there are sensors). Releases the GIL.
    pub(crate) fn design(
        py: Python<'_>,
        model: Model,
        dt: f64,
        law: Law,
        weights: Weights,
        hardware: Option<(Hardware, Option<Estimator>)>,
    ) -> Result<Self> {
        let (hardware, estimator) = hardware.unwrap_or_else(|| (Hardware::ideal(model.actuators()), None));
        let design = design(py, &model, dt, law.algorithm, &weights)?;
        let design = design.with_hardware(&model, hardware, estimator);
        Self::of_design(design, law, model, weights)
    }

    /// The controller of `law` of `design` (its hardware and filter) for `model`, whose
    /// weights for the law's algorithm are `weights`.
    pub(crate) fn of_design(design: Design, law: Law, model: Model, weights: Weights) -> Result<Self> {
        let running = design.loop_controller(law)?;
        Ok(Self { design, running, model, weights })
    }
}

/// The loop's hardware from `Controller`'s arguments: the estimator's sensors (checked to be
/// of `model` and `dt`), the force limits and lags (each one number or one per actuator),
/// and the filter.
pub(crate) fn loop_hardware(
    model: &Model,
    dt: f64,
    estimator: Option<&PyEstimator>,
    force_limit: Option<&Bound<'_, PyAny>>,
    actuator_time_constant: Option<&Bound<'_, PyAny>>,
) -> Result<(Hardware, Option<Estimator>)> {
    let nc = model.actuators();
    let force_limit = force_limit.map(|f| per_item(f, "force_limit", nc)).transpose()?;
    let lags = actuator_time_constant.map(|t| per_item(t, "actuator_time_constant", nc)).transpose()?;
    let actuators = actuators(nc, force_limit, lags)?;
    if let Some(e) = estimator {
        if e.model != *model {
            return Err(Error::value("estimator: designed for another model".into()));
        }
        if e.inner.plant.dt != dt {
            return Err(Error::value(format!("estimator: designed for dt = {} s, not {dt} s", e.inner.plant.dt)));
        }
    }
    let sensors = estimator.map(|e| e.sensors.clone());
    Ok((Hardware { sensors, actuators }, estimator.map(|e| e.inner.clone())))
}

/// The core's design of `algorithm` for `model` sampled with `dt` (the plant's ZOH
/// discretisation and the gains from A, B, Q, R). Releases the GIL.
pub(crate) fn design(
    py: Python<'_>,
    model: &Model,
    dt: f64,
    algorithm: Algorithm,
    weights: &Weights,
) -> Result<Design> {
    let states = 2 * model.dofs();
    let nc = model.actuators();
    for (name, w, size) in [("state_weight", &weights.q, states), ("control_weight", &weights.r, nc)] {
        if w.shape() != (size, size) {
            return Err(Error::shape(format!("{name}: expected {size}×{size}, found {}×{}", w.nrows(), w.ncols())));
        }
    }
    py.detach(|| {
        let continuous = model.state_space();
        let discrete = discretize(&continuous, dt)?;
        Ok(Design::with_weights(continuous, discrete, &[(algorithm, weights.clone())])?)
    })
}

pub(crate) fn state_weight(model: &Model, w: Option<&Bound<'_, PyAny>>) -> Result<DMatrix<f64>> {
    match w {
        None => Ok(energy_weight(model)),
        Some(w) if w.is_instance_of::<PyString>() => match w.extract::<String>()?.as_str() {
            "energy" => Ok(energy_weight(model)),
            other => Err(Error::value(format!("state_weight: expected \"energy\" or a 2n×2n array, got {other:?}"))),
        },
        Some(w) => matrix(w, "state_weight"),
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (
        model, dt, *, algorithm = "olc", delay_steps = None, compensation = "none", predictor = "trapezoid",
        state_weight = None, control_weight, estimator = None, force_limit = None, delay = None,
        actuator_time_constant = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: PyRef<'_, PyModel>,
        dt: f64,
        algorithm: &str,
        delay_steps: Option<&Bound<'_, PyAny>>,
        compensation: &str,
        predictor: &str,
        state_weight: Option<&Bound<'_, PyAny>>,
        control_weight: &Bound<'_, PyAny>,
        estimator: Option<PyRef<'_, PyEstimator>>,
        force_limit: Option<&Bound<'_, PyAny>>,
        delay: Option<f64>,
        actuator_time_constant: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self> {
        let law = law_with_delay(algorithm, delay_steps, delay, dt, compensation, predictor)?;
        let q = self::state_weight(model.model()?, state_weight)?;
        let r = matrix_or_scalar(control_weight, "control_weight")?;
        let structure = model.model()?;
        let hardware = loop_hardware(structure, dt, estimator.as_deref(), force_limit, actuator_time_constant)?;
        Self::design(py, structure.clone(), dt, law, Weights { q, r }, Some(hardware))
    }

    /// One control step at step m. Without an estimator it takes the measured state z_m
    /// and the ground acceleration d_m; with one, the sensors' reading y_m (the ground
    /// acceleration, if measured, is one of them). It computes u_{m+L} (stored in the
    /// delay line) and returns u_m, the control input to apply during step m.
    ///
    /// Args:
    ///     z: without an estimator, the state z_m, 2n values: floor displacements relative
    ///         to the ground (m), then floor velocities (m/s); with an estimator, the
    ///         measurement y_m = C z_m + D u_{m−1} + F d_m + v_m, one value per sensor, read
    ///         before u_m is applied (the accelerometers feel the previous step's force).
    ///     ground_acc: the measured ground acceleration d_m (m/s²); only without an
    ///         estimator.
    ///
    /// Returns:
    ///     u_m, a new array of n_c control inputs (units of B₁'s columns; for the tendon,
    ///     m of actuator displacement; `force = u · max|B₁[:, j]|` in N), clipped to the
    ///     force limits.
    ///
    /// Raises:
    ///     ShapeError: z does not hold 2n values (p with an estimator).
    ///     MpolcError: a non-finite value; ground_acc missing, or given with an estimator; a
    ///         state so large that the force overflows (the step is not taken; with an
    ///         estimator, call reset() before the next step).
    #[pyo3(signature = (z, ground_acc = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
        ground_acc: Option<f64>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let z = vector(z, "z")?;
        limits::finite_entries(&z).map_err(|e| e.at("z"))?;
        let c = match &mut self.running {
            LoopController::FullState(c) => c,
            LoopController::Estimated(e) => {
                if ground_acc.is_some() {
                    return Err(Error::value(
                        "ground_acc: a controller with an estimator reads the ground acceleration from its sensors"
                            .into(),
                    ));
                }
                let p = e.estimator().sensors();
                if z.len() != p {
                    return Err(Error::shape(format!(
                        "z: expected {p} measurements (one per sensor), got {}",
                        z.len()
                    )));
                }
                let u = e.step(&z).to_vec();
                // The filter and the law have run on these measurements already: their state
                // holds the overflow, so the caller is told to start again.
                let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
                if !(finite(&u) && finite(e.estimate())) {
                    return Err(Error::value(format!(
                        "z: {}; the estimate holds it now: call reset() before the next step",
                        StepError::Overflow
                    )));
                }
                return Ok(to_numpy1(py, &u));
            }
        };
        let ground_acc =
            ground_acc.ok_or_else(|| Error::value("ground_acc: required without an estimator (m/s²)".into()))?;
        let states = c.states();
        if z.len() != states {
            return Err(Error::shape(format!(
                "z: expected {states} states (2n: displacements in m, then velocities in m/s), got {}",
                z.len()
            )));
        }
        limits::finite(ground_acc).map_err(|e| e.at("ground_acc"))?;
        let u = c.try_step(&z, ground_acc).map_err(|e| Error::value(format!("z, ground_acc: {e}")))?;
        Ok(to_numpy1(py, u))
    }

    /// The state estimate x̂_{m|m} of the last step (2n values), None without an estimator.
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.running {
            LoopController::Estimated(e) => Some(to_numpy1(py, e.estimate())),
            LoopController::FullState(_) => None,
        }
    }

    /// Force limits (N per actuator), or None.
    #[getter]
    fn force_limit(&self) -> Option<Vec<f64>> {
        self.design.hardware.actuators.force_limit_n.clone()
    }

    /// Lag time constant of each actuator (s; 0: none).
    #[getter]
    fn actuator_time_constant(&self) -> Vec<f64> {
        self.design.hardware.actuators.time_constant_s.clone()
    }

    /// Back to the state before the first step: empties the delay line and forgets the
    /// previous prediction and force (and the estimate, x̂ = 0).
    fn reset(&mut self) {
        match &mut self.running {
            LoopController::FullState(c) => c.reset(),
            LoopController::Estimated(e) => e.reset(),
        }
    }

    /// "olc" or "molc".
    #[getter]
    fn algorithm(&self) -> &'static str {
        self.running.law().algorithm.as_str()
    }

    /// Delay L (control steps), None when the delay is not a whole number of steps.
    #[getter]
    fn delay_steps(&self) -> Option<usize> {
        self.running.law().delay.as_whole()
    }

    /// Delay τ (s).
    #[getter]
    fn delay_s(&self) -> f64 {
        self.running.law().delay.seconds(self.design.discrete.dt)
    }

    /// "none" or "predictive".
    #[getter]
    fn compensation(&self) -> &'static str {
        self.running.law().compensation.as_str()
    }

    /// The predictor in effect ("trapezoid" or "zoh"), None when the law predicts
    /// nothing (no compensation, or no delay).
    #[getter]
    fn predictor(&self) -> Option<&'static str> {
        self.running.law().effective_predictor().map(Predictor::as_str)
    }

    /// Control step Δt (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.design.discrete.dt
    }

    /// Number of states 2n that `step` expects.
    #[getter]
    fn states(&self) -> usize {
        self.running.controller().states()
    }

    /// Number of control inputs n_c that `step` returns.
    #[getter]
    fn actuators(&self) -> usize {
        self.running.controller().actuators()
    }

    /// The model the controller was designed for.
    #[getter]
    fn model(&self) -> PyModel {
        PyModel::from(self.model.clone())
    }

    /// Q, 2n×2n (a new array).
    #[getter]
    fn state_weight<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.weights.q)
    }

    /// R, n_c×n_c (a new array).
    #[getter]
    fn control_weight<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.weights.r)
    }

    /// The closed loop of this controller around `model` (discretised with the
    /// controller's dt) as one discrete system x_{k+1} = Φ x_k + Γ d_k, y_k = C x_k + D d_k
    /// with d the ground acceleration (m/s²) and y the top-floor displacement (m): the
    /// matrices `mpolc frf` and `mpolc stability` evaluate, so other tools can be checked
    /// on the very same system (e.g. `control.ss(Phi, Gamma, C, D, dt)`). The state starts
    /// with z = [displacements; velocities]; with an estimator the filter's state x̂_{k|k−1}
    /// follows, then the law's (force limits are left out: the unsaturated loop). Releases
    /// the GIL.
    ///
    /// Args:
    ///     model: the true structure; the controller's own model for the nominal loop.
    ///
    /// Returns:
    ///     (Phi N×N, Gamma N×1 (per m/s²), C 1×N, D 1×1 = 0), new arrays.
    ///
    /// Raises:
    ///     ShapeError: a model of another size than the controller's.
    ///     MpolcError: the model cannot be discretised with dt.
    fn closed_loop<'py>(&self, py: Python<'py>, model: PyRef<'py, PyModel>) -> Result<Four<'py>> {
        if self.model.dofs() != model.model()?.dofs() || self.model.actuators() != model.model()?.actuators() {
            return Err(Error::shape("model: not the size of the controller's model".into()));
        }
        let (phi, gamma) = self.loop_on(py, model.model()?, self.design.discrete.dt)?;
        let top = model.model()?.dofs() - 1;
        let c = DMatrix::from_fn(1, phi.nrows(), |_, j| if j == top { 1.0 } else { 0.0 });
        Ok((to_numpy2(py, &phi), to_numpy2(py, &gamma), to_numpy2(py, &c), to_numpy2(py, &DMatrix::zeros(1, 1))))
    }

    /// The discrete plant (A, B, E) the controller was designed on (Eq. 5–6).
    #[getter]
    fn plant<'py>(&self, py: Python<'py>) -> Triple<'py> {
        (
            to_numpy2(py, &self.design.discrete.a),
            to_numpy2(py, &self.design.discrete.b),
            to_numpy2(py, &self.design.discrete.e),
        )
    }

    /// The continuous plant (Ac, Bc, Ec) of Eq. (3).
    #[getter]
    fn continuous<'py>(&self, py: Python<'py>) -> Triple<'py> {
        (
            to_numpy2(py, &self.design.continuous.a),
            to_numpy2(py, &self.design.continuous.b),
            to_numpy2(py, &self.design.continuous.e),
        )
    }

    /// The gains: {"Kss", "P", "dare_residual"} for OLC, {"K1", "K2", "G1", "G2",
    /// "P_molc_zu", "molc_dare_residual"} for MOLC (the keys of `mpolc gains`).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        // The design holds the gains of the law's algorithm only.
        if let Some(g) = &self.design.olc {
            d.set_item("Kss", to_numpy2(py, &g.kss))?;
            d.set_item("P", to_numpy2(py, &g.dare.p))?;
            d.set_item("dare_residual", g.dare.residual)?;
        }
        if let Some(g) = &self.design.molc {
            d.set_item("K1", to_numpy2(py, &g.k1))?;
            d.set_item("K2", to_numpy2(py, &g.k2))?;
            d.set_item("G1", to_numpy2(py, &g.g1))?;
            d.set_item("G2", to_numpy2(py, &g.g2))?;
            d.set_item("P_molc_zu", to_numpy2(py, &g.dare.p))?;
            d.set_item("molc_dare_residual", g.dare.residual)?;
        }
        Ok(d)
    }

    /// Writes this law as a self-contained C99 controller to the new directory `dir`, the
    /// files of `mpolc export` (README.md): `mpolc_controller.h`/`.c` (the step as
    /// `mpolc_step(state, z, ground_acc, u)`, or with an estimator `mpolc_step(state, y, u)`
    /// on the sensors' readings y_k with the Kalman filter's step in front of the law;
    /// static storage, no libm), `test_vectors.h` and `test_vectors.bin` with this
    /// controller's closed loop over `ground_acc` (the engine's: Eq. 5, or with an estimator
    /// the loop as built, its sensors' seeded noise, lags and force limit), `test_main.c`
    /// that replays it and `README.md` (API, units, dt, delay, bytes, FLOPs, filter
    /// included). Compile with `cc -std=c99 -ffp-contract=off mpolc_controller.c
    /// test_main.c -o replay` and run `./replay` in `dir`. The files go to a
    /// temporary directory beside `dir`, renamed to `dir` when complete. Releases the GIL.
    ///
    /// Args:
    ///     dir: the directory to write (str or os.PathLike).
    ///     ground_acc: the record of the test vectors, m/s², one sample per control step dt.
    ///     precision: "double" (the engine's forces to the bit, open and closed loop) or
    ///         "single" (`float`; closed-loop replay within `mpolc`'s stated bound,
    ///         returned as "bound", unless "held_unstable" is set).
    ///     force: replace `dir` if it exists and holds only the files of an export.
    ///
    /// Returns:
    ///     {"files", "state_bytes", "constant_bytes", "flops_per_step", "steps", "bound",
    ///     "held_unstable"}: the last None, or in single precision the spectral radius (≥ 1)
    ///     of an unstable loop the force limit holds, whose float rounding may leave the bound.
    ///
    /// Raises:
    ///     MpolcError: a compensation that has no C form yet (named), an unknown precision,
    ///         an empty or non-finite ground_acc, `dir` exists (without force, or holding
    ///         other files), or it cannot be written.
    ///     ShapeError: ground_acc not 1-D.
    #[pyo3(signature = (dir, ground_acc, *, precision = "double", force = false))]
    fn export_c<'py>(
        &self,
        py: Python<'py>,
        dir: std::path::PathBuf,
        ground_acc: &Bound<'py, PyAny>,
        precision: &str,
        force: bool,
    ) -> Result<Bound<'py, PyDict>> {
        crate::export::export_c(py, self, dir, ground_acc, precision, force)
    }

    fn __repr__(&self) -> String {
        self.describe()
    }
}

impl PyController {
    /// `Controller(algorithm='…', …)`, as the constructor takes it.
    pub(crate) fn describe(&self) -> String {
        let law = self.running.law();
        let predictor = law.effective_predictor().map_or_else(|| "None".to_owned(), |p| format!("'{}'", p.as_str()));
        let dt = self.design.discrete.dt;
        // As the constructor takes it: steps when whole, else seconds.
        let delay = match law.delay.as_whole() {
            Some(l) => format!("delay_steps={l}"),
            None => format!("delay={}", limits::number(law.delay.seconds(dt))),
        };
        format!(
            "Controller(algorithm='{}', {delay}, compensation='{}', predictor={}, dt={dt})",
            law.algorithm.as_str(),
            law.compensation.as_str(),
            predictor,
        )
    }
}
