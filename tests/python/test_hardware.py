"""The loop as built from Python: mpolc.Estimator against SciPy's solve_discrete_are,
Controller.step on the sensors' reading against the engine's own simulation, force limits,
actuator lags, and the errors of bad sensor and actuator settings."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

import mpolc

from conftest import ACCELEROMETERS, ELCENTRO, NOISE, R_PAPER

DT = 0.01


def test_the_filter_is_scipy_s_correlated_riccati_solution(model, estimator) -> None:
    a, _, e = mpolc.Controller(model, DT, control_weight=R_PAPER).plant
    c, d, f = estimator.output_matrices()
    sigma2 = estimator.ground_noise_rms**2
    rv = np.diag(np.square(NOISE))
    p = solve_discrete_are(a.T, c.T, e @ e.T * sigma2, rv + f @ f.T * sigma2, s=e @ f.T * sigma2)
    assert np.linalg.norm(estimator.covariance - p) / np.linalg.norm(p) < 1e-8
    innovation = c @ p @ c.T + f @ f.T * sigma2 + rv
    gain = p @ c.T @ np.linalg.inv(innovation)
    assert np.linalg.norm(estimator.gain - gain) / np.linalg.norm(gain) < 1e-8
    # The accelerometers' rows: the relative acceleration of Eq. (3) plus the ground's,
    # which with E1 = -M·1 leaves no direct term in d; the ground sensor is d itself.
    ac, bc, ec = mpolc.Controller(model, DT, control_weight=R_PAPER).continuous
    np.testing.assert_array_equal(c[:3], ac[3:])
    np.testing.assert_array_equal(d[:3], bc[3:])
    np.testing.assert_allclose(f[:, 0], [0.0, 0.0, 0.0, 1.0], atol=1e-15)
    assert estimator.outputs == ACCELEROMETERS


def test_a_noiseless_sensor_gets_scipy_s_filter(model) -> None:
    # R singular: the third accelerometer has no noise (no ground sensor, so no cross term).
    outputs, noise = ACCELEROMETERS[:3], [0.05, 0.05, 0.0]
    estimator = mpolc.Estimator(model, DT, outputs, noise, 1.0)
    a, _, e = mpolc.Controller(model, DT, control_weight=R_PAPER).plant
    c, _, _ = estimator.output_matrices()
    p = solve_discrete_are(a.T, c.T, e @ e.T, np.diag(np.square(noise)))
    gain = p @ c.T @ np.linalg.inv(c @ p @ c.T + np.diag(np.square(noise)))
    assert np.linalg.norm(estimator.covariance - p) / np.linalg.norm(p) < 1e-10
    assert np.linalg.norm(estimator.gain - gain) / np.linalg.norm(gain) < 1e-10
    with pytest.raises(mpolc.MpolcError, match=re.escape("noise_rms[3]: is 0 for a sensor that reads the ground")):
        mpolc.Estimator(model, DT, ACCELEROMETERS, [0.05, 0.05, 0.05, 0.0], 1.0)


@pytest.mark.parametrize("delay_steps, compensation", [(0, "none"), (10, "predictive")])
def test_step_on_the_sensors_reading_is_the_engine_s_loop(model, estimator, delay_steps, compensation) -> None:
    """A loop written in Python around Controller.step(y), noiseless, equals simulate(...,
    measurement_noise=False): the sensors are read before the actuators are updated, so
    the accelerometers feel the force of the previous step."""
    acc, dt_record = mpolc.read_record(ELCENTRO)
    ground = mpolc.resample(acc, dt_record, DT)[:1500]
    ctrl = mpolc.Controller(
        model, DT, algorithm="molc", delay_steps=delay_steps, compensation=compensation, control_weight=R_PAPER,
        estimator=estimator,
    )
    engine = mpolc.simulate(model, ground, DT, ctrl, keep_history=True, measurement_noise=False)
    a, b, e = ctrl.plant
    c, d, f = estimator.output_matrices()
    z = np.zeros(6)
    u = np.zeros(1)
    forces = []
    for dk in ground:
        y = c @ z + d @ u + f[:, 0] * dk
        u = ctrl.step(y)
        forces.append(u)
        z = a @ z + b @ u + e[:, 0] * dk
    np.testing.assert_allclose(np.array(forces), engine.u, rtol=0, atol=1e-10 * np.abs(engine.u).max())
    assert engine.stable and ctrl.estimate is not None


def test_a_force_limit_is_kept_and_reported(model) -> None:
    free = mpolc.simulate(model, ELCENTRO, controller=mpolc.Controller(model, DT, control_weight=R_PAPER))
    peak = free.metrics["peak_control_force_n"][0]
    limited = mpolc.Controller(model, DT, control_weight=R_PAPER, force_limit=[0.5 * peak])
    r = mpolc.simulate(model, ELCENTRO, controller=limited)
    assert r.stable
    assert r.metrics["peak_control_force_n"][0] <= 0.5 * peak * (1 + 1e-12)
    assert r.saturation_percent[0] > 0.0
    assert free.saturation_percent is None
    assert limited.force_limit == [0.5 * peak]


def test_an_unmodelled_lag_destabilises_molc(model) -> None:
    """As the CLI finds for Table 1: a 10 ms lag the design does not know makes ideal MOLC
    unstable (spectral radius 1.066) and leaves OLC stable."""
    molc = mpolc.Controller(model, DT, algorithm="molc", control_weight=R_PAPER, actuator_time_constant=[0.01])
    olc = mpolc.Controller(model, DT, control_weight=R_PAPER)
    lagged_molc = mpolc.simulate(model, ELCENTRO, controller=molc)
    lagged_olc = mpolc.simulate(model, ELCENTRO, controller=mpolc.Controller(model, DT, control_weight=R_PAPER, actuator_time_constant=0.01))
    assert not lagged_molc.stable and lagged_molc.spectral_radius == pytest.approx(1.0662, abs=1e-4)
    assert lagged_olc.stable and lagged_olc.kd_percent < mpolc.simulate(model, ELCENTRO, controller=olc).kd_percent


def test_the_loop_with_an_estimator_is_bigger_and_stable(model, estimator) -> None:
    ctrl = mpolc.Controller(
        model, DT, algorithm="molc", delay_steps=20, compensation="predictive", predictor="zoh",
        control_weight=R_PAPER, estimator=estimator,
    )
    phi, gamma, c, d = ctrl.closed_loop(model)
    # The plant and the force it received in the previous step (which the accelerometers
    # read), the estimate, the law's G1 z_hat(k-1) (one value per actuator), 20 pending
    # forces, and the previous force as the controller holds it.
    assert phi.shape == (6 + 1 + 6 + 1 + 20 + 1, 6 + 1 + 6 + 1 + 20 + 1)
    rho = max(abs(np.linalg.eigvals(phi)))
    _, _, rho_frf = mpolc.frequency_response(model, DT, [1.0], ctrl)
    assert rho < 1 and rho_frf == pytest.approx(rho, rel=1e-9)


@pytest.mark.parametrize(
    "outputs, noise, ground, message",
    [
        (["speed:1"], [0.1], 1.0, "outputs[0]: `speed:1` is not an output"),
        (["displacement:4"], [0.1], 1.0, "outputs[0]: `displacement:4`: floor 4 is outside 1…3"),
        (ACCELEROMETERS, [0.1, 0.1], 1.0, "noise_rms: needs one value per output (4), got 2"),
        (ACCELEROMETERS, [0.1, -0.1, 0.1, 0.1], 1.0, "noise_rms[1]: must be a finite number ≥ 0"),
        (ACCELEROMETERS, NOISE, 0.0, "ground_noise_rms: must be a positive finite number"),
    ],
)
def test_bad_sensors_are_refused(model, outputs, noise, ground, message) -> None:
    with pytest.raises(mpolc.MpolcError, match=re.escape(message)):
        mpolc.Estimator(model, DT, outputs, noise, ground)


def test_bad_actuator_settings_are_refused(model, estimator) -> None:
    with pytest.raises(mpolc.MpolcError, match=r"force_limit\[0\]: must be a positive number of newtons"):
        mpolc.Controller(model, DT, control_weight=R_PAPER, force_limit=[0.0])
    with pytest.raises(mpolc.ShapeError, match=r"force_limit: needs one value per actuator \(1\), got 2"):
        mpolc.Controller(model, DT, control_weight=R_PAPER, force_limit=[1.0, 2.0])
    with pytest.raises(mpolc.MpolcError, match=r"actuator_time_constant\[0\]: must be a finite number of seconds"):
        mpolc.Controller(model, DT, control_weight=R_PAPER, actuator_time_constant=[-0.01])
    with pytest.raises(mpolc.MpolcError, match="estimator: designed for dt = 0.01 s, not 0.02 s"):
        mpolc.Controller(model, 0.02, control_weight=R_PAPER, estimator=estimator)
    measured = mpolc.Controller(model, DT, control_weight=R_PAPER, estimator=estimator)
    with pytest.raises(mpolc.MpolcError, match="ground_acc: a controller with an estimator reads"):
        measured.step(np.zeros(4), 0.0)
    with pytest.raises(mpolc.ShapeError, match="z: expected 4 measurements"):
        measured.step(np.zeros(6))
    # The stationary RMS takes the loop as built (test_one_loop.py), but not a force limit.
    assert mpolc.stationary_rms(model, DT, mpolc.KanaiTajimi(15.6, 0.6, rms=1.0), measured)["stable"]


def test_stable_modes_the_sensors_miss_are_accepted_with_a_warning(model) -> None:
    # A ground sensor alone sees none of the structure's modes; all three are damped, so
    # the filter exists (detectability) and runs them open loop: accepted, warned, listed.
    with pytest.warns(UserWarning, match=r"the sensors do not observe the mode at .* it is stable") as caught:
        est = mpolc.Estimator(model, DT, ["ground-acceleration"], [0.1], 1.0)
    assert len(caught) == 3
    assert "2.2367 Hz (damping" in str(caught[0].message)
    modes = est.unobserved_modes
    assert [round(m["frequency_hz"], 4) for m in modes] == [round(f, 4) for f in model.frequencies_hz]
    assert [m["damping_ratio"] for m in modes] == pytest.approx(list(model.damping_ratios), rel=1e-6)
    assert all(m["modulus"] < 1 for m in modes)
    seen = mpolc.Estimator(model, DT, ACCELEROMETERS, NOISE, 1.0)
    assert seen.unobserved_modes == []
