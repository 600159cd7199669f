"""Random ground motion from Python: KanaiTajimi, stationary_rms against SciPy's Lyapunov
solvers (computed here, independently of the Rust code) and against `mpolc rms`, and
kanai_tajimi_record."""

import json
import math
from pathlib import Path
from typing import Any, Callable, Tuple

import numpy as np
import pytest
import scipy.linalg as sla

import mpolc

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "kanai-tajimi.toml"
R_PAPER = 1488400.0  # R = 4 kc of Table 1


def test_kanai_tajimi_intensity_and_errors() -> None:
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    # sigma^2 = pi s0 omega_g (1 + 4 zeta_g^2) / (2 zeta_g)
    assert kt.s0 == pytest.approx(2 * 0.6 / (math.pi * 15.6 * (1 + 4 * 0.36)), rel=1e-12)
    assert kt.rms == pytest.approx(1.0, rel=1e-12)
    assert mpolc.KanaiTajimi(15.6, 0.6, s0=kt.s0).rms == pytest.approx(1.0, rel=1e-12)
    cp = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0, clough_penzien=(1.5, 0.6))
    assert cp.clough_penzien == (1.5, 0.6) and cp.s0 > kt.s0
    for kwargs, name in [
        (dict(omega_g=0.0, zeta_g=0.6, rms=1.0), "omega_g"),
        (dict(omega_g=15.6, zeta_g=1.5, rms=1.0), "zeta_g"),
        (dict(omega_g=15.6, zeta_g=0.6, rms=1.0, s0=0.1), "s0"),
        (dict(omega_g=15.6, zeta_g=0.6), "rms"),
        (dict(omega_g=15.6, zeta_g=0.6, rms=1.0, clough_penzien=(-1.0, 0.5)), "clough_penzien"),
    ]:
        with pytest.raises(mpolc.MpolcError, match=f"^{name}:"):
            mpolc.KanaiTajimi(**kwargs)


def _structure_and_filter(model: mpolc.Model, kt: mpolc.KanaiTajimi) -> Tuple[Any, Any, Any, Any, Any]:
    """Continuous [z; x_f] system: A, B (control), W (noise intensity), H (ground output)."""
    ac, bc, ec = model.continuous()
    w, z = kt.omega_g, kt.zeta_g
    f = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    h = np.array([[-w * w, -2 * z * w]])
    a = np.block([[ac, ec.reshape(-1, 1) @ h], [np.zeros((2, 6)), f]])
    b = np.vstack([bc, np.zeros((2, bc.shape[1]))])
    g = np.zeros((8, 1))
    g[7, 0] = 1.0
    return a, b, 2 * math.pi * kt.s0 * (g @ g.T), h, (ac, bc, ec)


def test_uncontrolled_equals_scipy_continuous_lyapunov(model: mpolc.Model) -> None:
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    a, _, w, h, (ac, _, ec) = _structure_and_filter(model, kt)
    p = sla.solve_continuous_lyapunov(a, -w)
    got = mpolc.stationary_rms(model, 0.01, kt)
    assert got["stable"] and got["rms_control_force_n"] is None and got["kd_percent"] is None
    np.testing.assert_allclose(got["rms_displacement_m"], np.sqrt(np.diag(p)[:3]), rtol=1e-8)
    drift = [math.sqrt(p[0, 0])] + [math.sqrt(p[i, i] + p[i - 1, i - 1] - 2 * p[i, i - 1]) for i in (1, 2)]
    np.testing.assert_allclose(got["rms_drift_m"], drift, rtol=1e-8)
    ground = np.concatenate([np.zeros(6), h[0]])
    rows = [np.concatenate([ac[3 + i], np.zeros(2)]) + (ec.ravel()[3 + i] + 1.0) * ground for i in range(3)]
    np.testing.assert_allclose(got["rms_absolute_acceleration_m_s2"], [math.sqrt(r @ p @ r) for r in rows], rtol=1e-8)


def test_ideal_olc_equals_scipy_discrete_lyapunov(model: mpolc.Model) -> None:
    # Structure + filter sampled with SciPy's expm (ZOH on u, Van Loan for the noise), the
    # loop closed with u = -K z, X from solve_discrete_lyapunov.
    dt = 0.01
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    a, b, w, _, _ = _structure_and_filter(model, kt)
    n = a.shape[0]
    zoh = sla.expm(np.block([[a, b], [np.zeros((1, n + 1))]]) * dt)
    phi, gamma = zoh[:n, :n], zoh[:n, n:]
    vl = sla.expm(np.block([[-a, w], [np.zeros((n, n)), a.T]]) * dt)
    qd = vl[n:, n:].T @ vl[:n, n:]
    ad, bd = model.discretize(dt)[:2]
    ac, _, _ = model.continuous()
    q = np.block([[model.stiffness, np.zeros((3, 3))], [np.zeros((3, 3)), model.mass]])
    k = mpolc.olc_gain(ad, bd, q, R_PAPER)
    kx = np.hstack([k, np.zeros((1, 2))])
    x = sla.solve_discrete_lyapunov(phi - gamma @ kx, (qd + qd.T) / 2)
    free = sla.solve_discrete_lyapunov(phi, (qd + qd.T) / 2)
    ctrl = mpolc.Controller(model, dt, algorithm="olc", control_weight=R_PAPER)
    got = mpolc.stationary_rms(model, dt, kt, ctrl)
    assert got["stable"] and got["algorithm"] == "olc"
    np.testing.assert_allclose(got["rms_displacement_m"], np.sqrt(np.diag(x)[:3]), rtol=1e-7)
    stroke = math.sqrt((kx @ x @ kx.T)[0, 0])
    assert got["rms_stroke"][0] == pytest.approx(stroke, rel=1e-7)
    b1 = model.control_location[0, 0]
    assert got["rms_control_force_n"][0] == pytest.approx(abs(b1) * stroke, rel=1e-7)
    kd = (1 - math.sqrt(x[2, 2] / free[2, 2])) * 100
    assert got["kd_percent"] == pytest.approx(kd, abs=1e-6)


def test_unstable_loop_has_no_numbers(model: mpolc.Model) -> None:
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    ctrl = mpolc.Controller(model, 0.01, algorithm="olc", delay_steps=10, control_weight=R_PAPER)
    got = mpolc.stationary_rms(model, 0.01, kt, ctrl)
    assert got["stable"] is False and got["spectral_radius"] >= 1.0
    assert got["rms_displacement_m"] is None and got["kd_percent"] is None and got["rms_stroke"] is None
    with pytest.raises(mpolc.MpolcError, match="^dt:"):
        mpolc.stationary_rms(model, 0.02, kt, ctrl)


def test_stationary_rms_equals_cli_rms(cli: Callable[..., Any]) -> None:
    done = cli("rms", CONFIG, "--format", "json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    study = mpolc.load_config(CONFIG)
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    rows = {(r["algorithm"], r["delay_steps"], r["compensation"]): r for r in report["results"]}
    assert mpolc.stationary_rms(study.model, study.dt, kt) == rows[("none", 0, "none")]
    for algorithm, delay, compensation in [("molc", 20, "predictive"), ("olc", 0, "none"), ("molc", 10, "none")]:
        ctrl = study.controller(algorithm, delay, compensation)
        assert mpolc.stationary_rms(study.model, study.dt, kt, ctrl) == rows[(algorithm, delay, compensation)]


def test_kanai_tajimi_record() -> None:
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    a = mpolc.kanai_tajimi_record(kt, 20.0, 0.01, 3, envelope=(2.0, 8.0, 6.0), pga=3.0)
    b = mpolc.kanai_tajimi_record(kt, 20.0, 0.01, 3, envelope=(2.0, 8.0, 6.0), pga=3.0)
    c = mpolc.kanai_tajimi_record(kt, 20.0, 0.01, 4, envelope=(2.0, 8.0, 6.0), pga=3.0)
    assert a.shape == (2000,) and a.dtype == np.float64
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.max(np.abs(a)) == pytest.approx(3.0, rel=1e-12) and a[0] == 0.0
    r = mpolc.kanai_tajimi_record(kt, 20.0, 0.01, 3, target_rms=0.5)
    assert math.sqrt(np.mean(r**2)) == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(mpolc.MpolcError, match="^envelope:"):
        mpolc.kanai_tajimi_record(kt, 10.0, 0.01, 3, envelope=(5.0, 5.0, 5.0))
    with pytest.raises(mpolc.MpolcError, match="^duration:"):
        mpolc.kanai_tajimi_record(kt, -1.0, 0.01, 3)
    with pytest.raises(mpolc.MpolcError, match="^target_rms:"):
        mpolc.kanai_tajimi_record(kt, 10.0, 0.01, 3, target_rms=0.0)
