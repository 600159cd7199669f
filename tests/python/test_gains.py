"""dare / olc_gain / molc_gains against SciPy's solve_discrete_are, and their errors."""

from __future__ import annotations

import json
from typing import Any, Callable

import numpy as np
import pytest

import mpolc
from conftest import R_PAPER, paper_config

scipy_linalg = pytest.importorskip("scipy.linalg", reason="scipy is a test-only dependency (pip install '.[test]')")


def paper_plant(model: mpolc.Model, dt: float = 0.01) -> "tuple[Any, Any, Any, Any]":
    a, b, _ = model.discretize(dt)
    q = np.block([[model.stiffness, np.zeros((3, 3))], [np.zeros((3, 3)), model.mass]])
    return a, b, q, np.array([[R_PAPER]])


def random_systems() -> "list[tuple[Any, Any, Any, Any]]":
    rng = np.random.default_rng(20261213)
    systems = []
    for n, m in [(2, 1), (4, 2), (6, 1), (5, 3)]:
        a = rng.normal(size=(n, n)) * 0.7  # some modes outside the unit circle
        b = rng.normal(size=(n, m))
        w = rng.normal(size=(n, n))
        q = w @ w.T + 0.1 * np.eye(n)
        v = rng.normal(size=(m, m))
        r = v @ v.T + np.eye(m)
        systems.append((a, b, q, r))
    return systems


def relative(x: Any, y: Any) -> float:
    return float(np.linalg.norm(x - y) / np.linalg.norm(y))


def test_dare_matches_scipy_on_the_paper_plant(model: mpolc.Model) -> None:
    a, b, q, r = paper_plant(model)
    p, residual = mpolc.dare(a, b, q, r)
    p_ref = scipy_linalg.solve_discrete_are(a, b, q, r)
    assert relative(p, p_ref) < 1e-8
    assert 0.0 <= residual < 1e-8
    np.testing.assert_allclose(p, p.T, rtol=0, atol=1e-9 * np.abs(p).max())
    p_scalar, _ = mpolc.dare(a, b, q, R_PAPER)  # a scalar R for one actuator
    np.testing.assert_array_equal(p_scalar, p)


@pytest.mark.parametrize("system", random_systems(), ids=lambda s: f"n{s[0].shape[0]}m{s[1].shape[1]}")
def test_dare_and_olc_gain_match_scipy_on_random_systems(system: "tuple[Any, Any, Any, Any]") -> None:
    a, b, q, r = system
    p, residual = mpolc.dare(a, b, q, r)
    p_ref = scipy_linalg.solve_discrete_are(a, b, q, r)
    assert relative(p, p_ref) < 1e-8
    assert residual < 1e-8
    k = mpolc.olc_gain(a, b, q, r)
    k_ref = np.linalg.solve(r + b.T @ p_ref @ b, b.T @ p_ref @ a)
    assert relative(k, k_ref) < 1e-8
    assert np.abs(np.linalg.eigvals(a - b @ k)).max() < 1.0


def test_olc_gain_matches_scipy(model: mpolc.Model) -> None:
    a, b, q, r = paper_plant(model)
    p_ref = scipy_linalg.solve_discrete_are(a, b, q, r)
    k_ref = np.linalg.solve(r + b.T @ p_ref @ b, b.T @ p_ref @ a)
    kss = mpolc.olc_gain(a, b, q, r)
    assert kss.shape == (1, 6)
    assert relative(kss, k_ref) < 1e-8


def test_molc_gains_match_scipy(model: mpolc.Model) -> None:
    """K1, K2 from SciPy's DARE of the (z, u) system driven by Δu (the core's derivation)."""
    a, b, q, r = paper_plant(model)
    n, m = b.shape
    a_xi = np.block([[a, b], [np.zeros((m, n)), np.eye(m)]])
    b_xi = np.vstack([np.zeros((n, m)), np.eye(m)])
    q_xi = np.zeros((n + m, n + m))
    q_xi[:n, :n] = q
    p = scipy_linalg.solve_discrete_are(a_xi, b_xi, q_xi, r)
    gram = r + b_xi.T @ p @ b_xi
    k_xi = np.linalg.solve(gram, b_xi.T @ p @ a_xi)
    a_cl_t = (a_xi - b_xi @ k_xi).T
    s = np.linalg.solve(np.eye(n + m) - a_cl_t, a_cl_t @ p[:, :n])
    k2_ref = np.linalg.solve(gram, b_xi.T @ (p[:, :n] + s))
    k1_ref = k_xi[:, :n]

    k1, k2, g1, g2 = mpolc.molc_gains(a, b, q, r)
    assert all(g.shape == (1, 6) for g in (k1, k2, g1, g2))
    assert relative(k1, k1_ref) < 1e-7
    assert relative(k2, k2_ref) < 1e-7
    np.testing.assert_array_equal(g2, k2)
    np.testing.assert_allclose(g1, k1 - k2 @ a, rtol=1e-12, atol=1e-12 * np.abs(g1).max())
    # The u-part of K_xi is K2·B (only y = B u + w matters).
    np.testing.assert_allclose(k_xi[:, n:], k2 @ b, rtol=1e-6)


def test_gains_equal_the_cli_gains_command(model: mpolc.Model, cli: Callable[..., Any]) -> None:
    config = paper_config()
    done = cli("gains", config)
    assert done.returncode == 0, done.stderr
    ref = json.loads(done.stdout)
    study = mpolc.load_config(config)
    a, b, e = study.model.discretize(study.dt)
    assert np.array_equal(a, ref["A"]) and np.array_equal(b, ref["B"]) and np.array_equal(e, ref["E"])
    q, r = study.weights("olc")
    assert np.array_equal(mpolc.olc_gain(a, b, q, r), ref["Kss"])
    p, residual = mpolc.dare(a, b, q, r)
    assert np.array_equal(p, ref["P"]) and residual == ref["dare_residual"]
    q, r = study.weights("molc")
    for mine, key in zip(mpolc.molc_gains(a, b, q, r), ("K1", "K2", "G1", "G2")):
        assert np.array_equal(mine, ref[key]), key
    gains = study.controller("molc", 20, "predictive").gains
    assert np.array_equal(gains["K1"], ref["K1"]) and gains["molc_dare_residual"] == ref["molc_dare_residual"]


UNSTABLE_A = np.diag([1.5, 0.5])


@pytest.mark.parametrize(
    ("args", "error", "message"),
    [
        ((UNSTABLE_A, [[0.0], [1.0]], np.eye(2), 1.0), mpolc.NotStabilizableError, "(A, B) is not stabilizable"),
        ((UNSTABLE_A, np.eye(2), np.diag([0.0, 1.0]), np.eye(2)), mpolc.NotDetectableError, "(Q, A) is not detectable"),
        ((UNSTABLE_A, np.ones((3, 1)), np.eye(2), 1.0), mpolc.ShapeError, "B: expected 2×1, found 3×1"),
        ((UNSTABLE_A, np.ones((2, 1)), np.eye(3), 1.0), mpolc.ShapeError, "Q: expected 2×2, found 3×3"),
        ((np.ones((2, 3)), np.ones((2, 1)), np.eye(2), 1.0), mpolc.ShapeError, "A: expected 2×2, found 2×3"),
        ((UNSTABLE_A, np.ones((2, 1)), np.eye(2), np.eye(2)), mpolc.ShapeError, "R: expected 1×1, found 2×2"),
        ((UNSTABLE_A, np.ones((2, 1)), np.eye(2), [1.0]), mpolc.ShapeError, "R: expected a scalar or a 2-D array"),
        ((np.diag([np.nan, 0.5]), np.ones((2, 1)), np.eye(2), 1.0), mpolc.MpolcError, "A: not finite"),
        ((UNSTABLE_A, np.ones((2, 1)), -np.eye(2), 1.0), mpolc.MpolcError, "Q: not symmetric positive semidefinite"),
        ((UNSTABLE_A, np.ones((2, 1)), np.eye(2), -1.0), mpolc.MpolcError, "R: not symmetric positive definite"),
        ((UNSTABLE_A, np.ones((2, 1)), np.eye(2), float("inf")), mpolc.MpolcError, "R: not finite"),
        ((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 0)), 1.0), mpolc.ShapeError, "A: needs at least one state"),
        ((UNSTABLE_A, np.zeros((2, 0)), np.eye(2), np.zeros((0, 0))), mpolc.ShapeError, "B: needs at least one input"),
        ((UNSTABLE_A * (1 + 1j), np.ones((2, 1)), np.eye(2), 1.0), mpolc.MpolcError, "A: expected real numbers, got an array of dtype complex128"),
        ((np.array([[None]]), [[1.0]], [[1.0]], 1.0), mpolc.MpolcError, "A: expected real numbers, got an array of dtype object"),
        (([[0.5, 0.1], [0.2]], np.ones((2, 1)), np.eye(2), 1.0), mpolc.MpolcError, "A: cannot be read as an array of float64"),
    ],
)
@pytest.mark.parametrize("function", [mpolc.dare, mpolc.olc_gain, mpolc.molc_gains], ids=lambda f: f.__name__)
def test_design_errors(function: Callable[..., Any], args: tuple, error: type, message: str) -> None:
    with pytest.raises(error) as info:
        function(*args)
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


def test_gain_errors_carry_the_core_context() -> None:
    with pytest.raises(mpolc.NotStabilizableError, match=r"^OLC gain \(Eq\. 10-12\): \(A, B\) is not stabilizable"):
        mpolc.olc_gain(UNSTABLE_A, [[0.0], [1.0]], np.eye(2), 1.0)
    with pytest.raises(mpolc.NotStabilizableError, match=r"^MOLC gains \(Eq\. 18-28\).*: \(A, B\) is not stabilizable"):
        mpolc.molc_gains(UNSTABLE_A, [[0.0], [1.0]], np.eye(2), 1.0)
