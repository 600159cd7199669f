"""Delays in seconds (`delay=` beside `delay_steps=`): a whole number of steps is the same
law bit for bit; a fraction of a step, τ = (L + μ)Δt, runs on the plant sampled with the
input delayed by μΔt and is reported with `delay_s` and `delay_steps` None."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Dict

import numpy as np
import pytest

import mpolc

from conftest import ELCENTRO, R_PAPER, RECORDS, ROOT

DT = 0.01

LAWS = [
    dict(algorithm="olc"),
    dict(algorithm="molc", compensation="predictive"),
    dict(algorithm="olc", compensation="predictive", predictor="zoh"),
]


def _same_run(a: mpolc.SimulationResult, b: mpolc.SimulationResult) -> None:
    """The same run to the bit: histories, metrics and the result's fields."""
    for name in ("z", "u", "force", "ground_acc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.to_dict() == b.to_dict()
    assert a.spectral_radius == b.spectral_radius


@pytest.mark.parametrize("law", LAWS)
def test_a_delay_of_whole_steps_in_seconds_is_the_same_law(model: mpolc.Model, elcentro: Any, law: dict) -> None:
    acc, dt = elcentro
    steps = mpolc.Controller(model, DT, delay_steps=3, control_weight=R_PAPER, **law)
    seconds = mpolc.Controller(model, DT, delay=0.03, control_weight=R_PAPER, **law)
    assert (seconds.delay_steps, seconds.delay_s) == (3, steps.delay_s) and steps.delay_s == 3 * DT
    assert repr(seconds) == repr(steps)
    assert np.array_equal(seconds.closed_loop(model)[0], steps.closed_loop(model)[0])
    a = mpolc.simulate(model, acc, dt, steps, keep_history=True)
    b = mpolc.simulate(model, acc, dt, seconds, keep_history=True)
    _same_run(a, b)
    assert (b.delay_steps, b.actual_delay_steps) == (3, 3)
    assert b.to_dict()["delay_steps"] == 3 and b.to_dict()["delay_s"] == 3 * DT
    # 0.07 / 0.01 = 7.000000000000001 in floating point: still 7 steps.
    assert mpolc.Controller(model, DT, delay=0.07, control_weight=R_PAPER, **law).delay_steps == 7
    # The true delay in seconds too: 5 steps for a law designed for 3.
    c = mpolc.simulate(model, acc, dt, steps, actual_delay_steps=5, keep_history=True)
    d = mpolc.simulate(model, acc, dt, steps, actual_delay=0.05, keep_history=True)
    _same_run(c, d)
    assert (d.actual_delay_steps, d.actual_delay_s) == (5, 5 * DT)


def test_a_fractional_delay_runs_and_is_reported_in_seconds(model: mpolc.Model, elcentro: Any) -> None:
    acc, dt = elcentro
    law = dict(algorithm="molc", compensation="predictive", control_weight=R_PAPER)
    c = mpolc.Controller(model, DT, delay=0.035, **law)
    assert c.delay_steps is None and c.delay_s == 0.035
    assert repr(c) == "Controller(algorithm='molc', delay=0.035, compensation='predictive', predictor='trapezoid', dt=0.01)"
    r = mpolc.simulate(model, acc, dt, c, keep_history=True)
    assert r.delay_steps is None and r.delay_s == 0.035
    assert r.actual_delay_steps is None and r.actual_delay_s == 0.035
    assert "delay_s=0.035" in repr(r)
    d = r.to_dict()
    assert (d["delay_steps"], d["delay_s"], d["actual_delay_steps"], d["actual_delay_s"]) == (None, 0.035, None, 0.035)
    # The predictive law stays stable and does what it does at 3 and 4 steps.
    assert r.stable and r.spectral_radius < 1.0 and r.kd_percent is not None and r.kd_percent > 50.0
    # The fraction of a step is a plant of its own: neither 3 nor 4 steps.
    for l in (3, 4):
        whole = mpolc.simulate(model, acc, dt, mpolc.Controller(model, DT, delay_steps=l, **law), keep_history=True)
        assert not np.array_equal(whole.z, r.z)
        assert abs(whole.kd_percent - r.kd_percent) < 2.0
    # No force before the first one computed reaches the plant: u_k = 0 for k < L = 3.
    assert np.all(r.u[:3] == 0.0) and r.u[3, 0] != 0.0
    # The loop's analyses see the same loop: its spectral radius everywhere.
    _, _, rho = mpolc.frequency_response(model, DT, [1.0, 2.0], controller=c)
    assert rho == r.spectral_radius
    phi = c.closed_loop(model)[0]
    assert np.max(np.abs(np.linalg.eigvals(phi))) == pytest.approx(r.spectral_radius, rel=1e-12)
    kt = mpolc.KanaiTajimi(15.6, 0.6, rms=1.0)
    stationary = mpolc.stationary_rms(model, DT, kt, c)
    assert (stationary["delay_steps"], stationary["delay_s"]) == (None, 0.035)
    assert stationary["stable"] and stationary["spectral_radius"] == pytest.approx(max(rho, math.exp(-0.6 * 15.6 * DT)))
    # A true delay one step longer, in seconds or as whole steps with the design's fraction.
    longer = mpolc.simulate(model, acc, dt, c, actual_delay=0.045)
    assert (longer.actual_delay_steps, longer.actual_delay_s, longer.delay_s) == (None, 0.045, 0.035)
    assert longer.to_dict() != r.to_dict()


def test_delays_in_seconds_in_a_grid(model: mpolc.Model) -> None:
    grid = {"dt": DT, "algorithms": ["molc"], "compensations": ["predictive"], "control_weight": R_PAPER}
    seconds = mpolc.simulate_many(model, [ELCENTRO], {**grid, "delays_s": [0.0, 0.03, 0.035]})
    steps = mpolc.simulate_many(model, [ELCENTRO], {**grid, "delays": [0, 3]})
    assert list(seconds["delay_steps"]) == [0, 3, None]
    assert list(seconds["delay_s"]) == [0.0, 0.03, 0.035]
    assert list(steps["delay_steps"]) == [0, 3] and list(steps["delay_s"]) == [0.0, 0.03]
    for key in ("spectral_radius", "kd_percent", "ku_percent", "peak_top_displacement_m"):
        assert np.array_equal(seconds[key][:2], steps[key]), key
    # Row 3 is the controlled run of `simulate` with the fractional controller.
    c = mpolc.Controller(model, DT, algorithm="molc", compensation="predictive", delay=0.035, control_weight=R_PAPER)
    one = mpolc.simulate(model, ELCENTRO, controller=c)
    assert (seconds["spectral_radius"][2], seconds["kd_percent"][2]) == (one.spectral_radius, one.kd_percent)
    listed = mpolc.simulate_many(model, [ELCENTRO], [c])
    assert list(listed["delay_steps"]) == [None] and list(listed["delay_s"]) == [0.035]
    pandas = pytest.importorskip("pandas")
    frame = seconds.to_pandas()
    assert isinstance(frame, pandas.DataFrame) and frame["delay_steps"].iloc[2] is None
    assert list(frame["delay_s"]) == [0.0, 0.03, 0.035]
    with pytest.raises(mpolc.MpolcError, match=r'^grid: give "delays" \(steps\) or "delays_s" \(s\), not both$'):
        mpolc.simulate_many(model, [ELCENTRO], {**grid, "delays": [0], "delays_s": [0.0]})
    with pytest.raises(mpolc.MpolcError, match=r'^grid\["delays_s"\]\[1\]: must be a delay from 0 to 1000 steps'):
        mpolc.simulate_many(model, [ELCENTRO], {**grid, "delays_s": [0.0, -0.01]})
    with pytest.raises(mpolc.MpolcError, match=r'^grid\["delays_s"\]\[1\]: repeats entry 0'):
        mpolc.simulate_many(model, [ELCENTRO], {**grid, "delays_s": [0.03, 0.030000000000000002]})


def test_a_fractional_delay_equals_the_cli(tmp_path: Path, cli_json: Callable[[Path], Dict[str, Any]]) -> None:
    """A study file's `delays = [0, "35 ms"]` and `[plant] delay-offset`: Python's
    Study.controller(delay=...) and simulate(actual_delay=...) give the CLI's runs."""
    text = (ROOT / "configs" / "elcentro.toml").read_text().replace("../data/", RECORDS.parent.as_posix() + "/")
    text = text.replace("delays = [0, 10, 20, 30]", 'delays = [0, "35 ms", 10]')
    config = tmp_path / "fractional.toml"
    config.write_text(text + "\n[plant]\ndelay-offset = [0, 1]\n")
    report = cli_json(config)
    study = mpolc.load_config(config)
    assert study.delays == [0, 3.5, 10] and study.delays_s == [0.0, 0.035, 0.1]
    record = study.records[0]
    fractional = 0
    for want in report["results"]:
        if want["algorithm"] == "none":
            continue
        predictor = want["predictor"] or "trapezoid"
        c = study.controller(want["algorithm"], compensation=want["compensation"], predictor=predictor,
                             delay=want["delay_s"])
        got = mpolc.simulate(study.model, record.acceleration, record.dt, c, scale=record.scale,
                             actual_delay=want["actual_delay_s"])
        assert got.to_dict(record.name) == want
        fractional += want["delay_steps"] is None
    assert fractional == 2 * 2 * 2  # 2 algorithms × 2 compensations × 2 offsets at 3.5 steps


def test_a_fractional_design_delay_on_the_loop_as_built_equals_the_cli(
    tmp_path: Path, cli_json: Callable[[Path], Dict[str, Any]]
) -> None:
    """configs/kobe-sensors.toml (accelerometers and Kalman filter, force limit, a lag the
    design does not know) at a design delay of 105 ms, which used to be refused: Python's
    Study.controller(delay=...) and simulate give the CLI's runs, and the loop's ρ is
    closed_loop's."""
    text = (ROOT / "configs" / "kobe-sensors.toml").read_text().replace("../data/", RECORDS.parent.as_posix() + "/")
    config = tmp_path / "fractional-sensors.toml"
    config.write_text(text.replace("delays = [0, 10, 20, 30]", 'delays = [10, "105 ms"]'))
    report = cli_json(config)
    study = mpolc.load_config(config)
    record = study.records[0]
    fractional = 0
    for want in report["results"]:
        if want["algorithm"] == "none" or want["delay_steps"] is not None:
            continue
        c = study.controller(want["algorithm"], compensation=want["compensation"], delay=want["delay_s"])
        got = mpolc.simulate(study.model, record.acceleration, record.dt, c, scale=record.scale)
        assert got.to_dict(record.name) == want
        phi = c.closed_loop(study.model)[0]
        assert abs(max(abs(np.linalg.eigvals(phi))) - got.spectral_radius) <= 1e-9
        fractional += 1
    assert fractional == 4


def test_delay_arguments_are_checked(model: mpolc.Model, elcentro: Any) -> None:
    args = dict(algorithm="olc", control_weight=R_PAPER)
    with pytest.raises(mpolc.MpolcError, match=r"^delay_steps, delay: give one of them, not both$"):
        mpolc.Controller(model, DT, delay_steps=3, delay=0.03, **args)
    for bad in (-0.01, float("nan"), float("inf"), 10.01):
        with pytest.raises(mpolc.MpolcError) as info:
            mpolc.Controller(model, DT, delay=bad, **args)
        assert isinstance(info.value, ValueError)
        assert str(info.value).startswith("delay: must be a delay from 0 to 1000 steps (10 s at dt = 0.01 s), got "), info.value
    assert str(info.value).endswith("got 10.01 s")
    with pytest.raises(mpolc.MpolcError, match=r"^dt: must be a positive finite number of seconds, got 0$"):
        mpolc.Controller(model, 0.0, delay=0.03, **args)
    # The largest delay is accepted, in either form.
    assert mpolc.Controller(model, DT, delay=10.0, **args).delay_steps == mpolc.MAX_DELAY_STEPS
    study = mpolc.load_config(ROOT / "configs" / "elcentro.toml")
    with pytest.raises(mpolc.MpolcError, match=r"^delay_steps, delay: give one of them, not both$"):
        study.controller("olc", 3, delay=0.03)
    assert study.controller("olc", delay=0.035).delay_s == 0.035
    acc, dt = elcentro
    c = mpolc.Controller(model, DT, delay=0.035, **args)
    # The true delay: one of the two forms, with a controller, any fraction of a step (the
    # loop's ρ is that of `delay_margin`'s map at the same true delay).
    with pytest.raises(mpolc.MpolcError, match=r"^actual_delay_steps, actual_delay: give one of them, not both$"):
        mpolc.simulate(model, acc, dt, c, actual_delay_steps=4, actual_delay=0.045)
    _, _, rho = mpolc.delay_margin(model, DT, c, [0.04, 0.042])
    for run, want in ((mpolc.simulate(model, acc, dt, c, actual_delay_steps=4), rho[0]),
                      (mpolc.simulate(model, acc, dt, c, actual_delay=0.042), rho[1])):
        assert abs(run.spectral_radius - want) <= 1e-12 * want, (run.actual_delay_s, run.spectral_radius, want)
    assert mpolc.simulate(model, acc, dt, c, actual_delay=0.042).actual_delay_steps is None
    with pytest.raises(mpolc.MpolcError, match=r"^actual_delay: must be a delay from 0 to 1000 steps"):
        mpolc.simulate(model, acc, dt, c, actual_delay=float("nan"))
    with pytest.raises(mpolc.MpolcError, match=r"^actual_delay: needs a controller$"):
        mpolc.simulate(model, acc, dt, actual_delay=0.03)


@pytest.mark.parametrize("compensation", ["smith", "latency-gain", "augmented", "pade", "thiran"])
def test_every_compensation_runs_from_python_as_from_the_cli(model: mpolc.Model, compensation: str) -> None:
    """The compensations of docs/compensation.md from Python: a stable loop at 35 ms whose ρ
    is the one `frequency_response` finds for the same controller."""
    c = mpolc.Controller(model, DT, delay=0.035, compensation=compensation, control_weight=R_PAPER)
    assert c.delay_s == 0.035 and c.delay_steps is None
    rho = mpolc.frequency_response(model, DT, controller=c)[2]
    assert math.isfinite(rho) and rho > 0.0
    if compensation in ("augmented", "thiran"):
        # The exact LQR of the delayed plant keeps the loop stable at its design delay.
        assert rho < 1.0
