"""`mpolc.delay_margin`: the intervals of true delay over which a law's loop is stable, as
`mpolc stability --true-delay` gives them, checked against `frequency_response`'s ρ of the
same loop at the true delay (a fractional one through `simulate(actual_delay=…)`'s plant)."""

from __future__ import annotations

import json
from typing import Any, Callable

import numpy as np
import pytest

import mpolc

from conftest import R_PAPER, ROOT

DT = 0.01


def test_the_margin_of_the_ideal_olc_matches_the_cli(model: mpolc.Model) -> None:
    c = mpolc.Controller(model, DT, control_weight=R_PAPER)
    grid = np.arange(0.0, 0.0505, 0.0005)
    intervals, t, rho = mpolc.delay_margin(model, DT, c, grid)
    assert np.array_equal(t, grid) and rho.shape == grid.shape
    # Stable without delay, unstable somewhere in 0–50 ms: one interval from 0.
    assert intervals[0][0] == 0.0 and 0.0 < intervals[0][1] < 0.05
    assert all((r < 1.0) == (x <= intervals[0][1]) for x, r in zip(t, rho))
    # ρ at no delay is the loop's own (frequency_response closes the same loop).
    assert abs(rho[0] - mpolc.frequency_response(model, DT, controller=c)[2]) < 1e-12


def test_the_margins_are_the_cli_margins(cli: Callable[..., Any]) -> None:
    done = cli("stability", "configs/paper.toml", "--max-delay", "1", "--true-delay", "0ms:150ms:1ms", "--format", "json")
    assert done.returncode == 0, done.stderr
    margins = json.loads(done.stdout)["margins"]
    study = mpolc.load_config(ROOT / "configs" / "paper.toml")
    checked = 0
    for m in margins:
        if m["compensation"] != "predictive" or m["design_delay_s"] != 0.1:
            continue
        c = study.controller(m["algorithm"], delay_steps=10, compensation="predictive", predictor=m["predictor"])
        intervals, _, _ = mpolc.delay_margin(study.model, DT, c, np.arange(0.0, 0.1505, 0.001))
        assert np.allclose(intervals, m["stable_true_delay_s"], atol=1e-12), (m, intervals)
        checked += 1
    assert checked == 2


def test_bad_grids_and_loops_are_refused(model: mpolc.Model) -> None:
    c = mpolc.Controller(model, DT, control_weight=R_PAPER)
    for bad in ([0.0, -0.01], [0.02, 0.01], [0.0, float("nan")], np.arange(0.0, 1.0, 1e-4)):
        with pytest.raises(mpolc.MpolcError, match="true_delays_s"):
            mpolc.delay_margin(model, DT, c, bad)
    # A force limit is not linear: the map is of the unsaturated loop, the unlimited law's.
    limited = mpolc.Controller(model, DT, control_weight=R_PAPER, force_limit=[1e4])
    grid = np.arange(0.0, 0.03, 0.001)
    assert mpolc.delay_margin(model, DT, limited, grid)[0] == mpolc.delay_margin(model, DT, c, grid)[0]


def test_the_margins_of_the_loop_as_built_are_the_cli_margins(cli: Callable[..., Any]) -> None:
    """configs/kobe-sensors.toml (accelerometers and Kalman filter, a 15 ms lag the design
    does not know, a force limit): the true-delay map from Python is the CLI's, and at each
    boundary `simulate(actual_delay=…)`'s loop is stable 2 µs inside and unstable outside."""
    done = cli("stability", "configs/kobe-sensors.toml", "--max-delay", "1", "--true-delay", "0ms:150ms:1ms", "--format", "json")
    assert done.returncode == 0, done.stderr
    margins = json.loads(done.stdout)["margins"]
    study = mpolc.load_config(ROOT / "configs" / "kobe-sensors.toml")
    acc = np.zeros(50)
    boundaries = 0
    for m in margins:
        if m["design_delay_s"] not in (0.0, 0.1):
            continue
        steps = round(m["design_delay_s"] / DT)
        c = study.controller(m["algorithm"], delay_steps=steps, compensation=m["compensation"], predictor=m["predictor"] or "trapezoid")
        intervals, _, _ = mpolc.delay_margin(study.model, DT, c, np.arange(0.0, 0.1505, 0.001))
        assert np.allclose(intervals, m["stable_true_delay_s"], atol=1e-12), (m, intervals)
        rho = lambda t: mpolc.simulate(study.model, acc, DT, c, actual_delay=t, keep_history=False).spectral_radius
        for lo, hi in intervals:
            for edge, outward in ((lo, -1.0), (hi, 1.0)):
                if edge in (0.0, 0.15):
                    continue
                assert rho(edge - outward * 2e-6) < 1.0 <= rho(edge + outward * 2e-6), (m, edge)
                boundaries += 1
    assert boundaries >= 4, boundaries


def test_the_lag_margins_are_the_cli_lag_margins(cli: Callable[..., Any]) -> None:
    # The README's sensor study: accelerometers + Kalman filter, the loop as built.
    done = cli("stability", "configs/kobe-sensors.toml", "--max-delay", "1", "--true-lag", "0ms:30ms:0.5ms", "--format", "json")
    assert done.returncode == 0, done.stderr
    margins = json.loads(done.stdout)["lag_margins"]
    study = mpolc.load_config(ROOT / "configs" / "kobe-sensors.toml")
    grid = np.arange(0.0, 0.03005, 0.0005)
    checked = 0
    for m in margins:
        if m["design_delay_s"] not in (0.0, 0.2) or m["compensation"] == "none" and m["design_delay_s"] > 0:
            continue
        steps = round(m["design_delay_s"] / DT)
        c = study.controller(m["algorithm"], delay_steps=steps, compensation=m["compensation"], predictor=m["predictor"] or "trapezoid")
        intervals, lags, rho = mpolc.lag_margin(study.model, DT, c, grid)
        assert np.array_equal(lags, grid) and rho.shape == grid.shape
        assert np.allclose(intervals, m["stable_lag_s"], atol=1e-12), (m, intervals)
        checked += 1
    assert checked == 4


def test_a_lag_map_of_the_full_state_law_and_its_bad_grids(model: mpolc.Model) -> None:
    c = mpolc.Controller(model, DT, control_weight=R_PAPER, algorithm="molc")
    intervals, lags, rho = mpolc.lag_margin(model, DT, c)
    # Default grid 0–50 ms by 0.25 ms; the ideal MOLC stands a few ms of lag on the full state.
    assert len(lags) == 201 and lags[-1] == pytest.approx(0.05)
    assert intervals[0][0] == 0.0 and 0.001 < intervals[0][1] < 0.05
    assert abs(rho[0] - mpolc.frequency_response(model, DT, controller=c)[2]) < 1e-12
    for bad in ([0.0, -0.01], [0.02, 0.01], [0.0, 1e-12], [0.0, float("nan")]):
        with pytest.raises(mpolc.MpolcError, match="lags_s"):
            mpolc.lag_margin(model, DT, c, bad)
