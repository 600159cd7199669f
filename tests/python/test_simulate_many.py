"""simulate_many (issue 13, part 2): many records × controllers or a grid of laws in
parallel; every row equals the one-by-one `simulate` of the same run exactly."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import mpolc

from conftest import ACCELEROMETERS, ELCENTRO, KOBE, NOISE, R_PAPER

FIELDS = [
    "record",
    "algorithm",
    "delay_steps",
    "delay_s",
    # The true plant (a study's [plant] in sweep_config; the design model and delay here).
    "actual_delay_steps",
    "actual_delay_s",
    "stiffness_scale",
    "damping_scale",
    "compensation",
    "predictor",
    "control_weight_factor",
    # The device axes of a study's [sweep] (issue 29 §1), NaN otherwise.
    "noise_rms_factor",
    "force_limit_n",
    "time_constant_s",
    "spectral_radius",
    "stable",
    "kd_percent",
    "ku_percent",
    # The evaluation criteria (issue 29 §2; checked against simulate in test_criteria.py).
    *(f"{kind}_{name}" for kind in ("peak", "rms") for name in (
        "drift_ratio", "acceleration_ratio", "base_shear_ratio", "force_percent_weight", "stroke_ratio")),
    "peak_top_displacement_m",
]


def _same(a: Any, b: Any) -> bool:
    """Equal, with NaN equal to None/NaN (an unstable run has no numbers)."""
    if b is None:
        return a is None or (isinstance(a, float) and math.isnan(a))
    return a == b


def _check_row(cols: mpolc.Columns, i: int, r: mpolc.SimulationResult) -> None:
    assert (cols["algorithm"][i], cols["delay_steps"][i], cols["compensation"][i]) == (
        r.algorithm,
        r.delay_steps,
        r.compensation,
    )
    assert cols["delay_s"][i] == r.delay_s
    assert (cols["actual_delay_steps"][i], cols["actual_delay_s"][i]) == (r.actual_delay_steps, r.actual_delay_s)
    assert cols["predictor"][i] == r.predictor
    assert cols["spectral_radius"][i] == r.spectral_radius
    assert bool(cols["stable"][i]) == r.stable
    assert _same(cols["kd_percent"][i], r.kd_percent)
    assert _same(cols["peak_top_displacement_m"][i], r.peak_top_displacement_m)
    ku = r.ku_percent
    if ku is None:
        assert np.isnan(cols["ku_percent"][i]).all()
    else:
        assert np.array_equal(cols["ku_percent"][i], ku)


def test_a_list_of_controllers_equals_simulate(model: mpolc.Model) -> None:
    acc, dt = mpolc.read_record(KOBE)
    controllers = [
        mpolc.Controller(model, 0.01, algorithm="molc", delay_steps=30, compensation="predictive", control_weight=R_PAPER),
        mpolc.Controller(model, 0.01, algorithm="olc", delay_steps=30, control_weight=R_PAPER),  # unstable
        mpolc.Controller(model, 0.01, algorithm="olc", delay_steps=10, compensation="predictive", predictor="zoh",
                         control_weight=R_PAPER),
    ]
    records = [ELCENTRO, acc]
    cols = mpolc.simulate_many(model, records, controllers, dt_record=dt)
    assert set(cols) == set(FIELDS) | {"controller"}
    assert len(cols["record"]) == 6 and list(cols["controller"]) == [0, 1, 2, 0, 1, 2]
    assert list(cols["record"][:3]) == ["elcentro_1940_rsn6_180"] * 3 and cols["record"][3] == "record1"
    assert np.isnan(cols["control_weight_factor"]).all()
    # A given controller's design model is not known: no scales.
    assert np.isnan(cols["stiffness_scale"]).all() and np.isnan(cols["damping_scale"]).all()
    i = 0
    for record in records:
        for c in controllers:
            one = mpolc.simulate(model, record, dt if record is acc else None, c)
            _check_row(cols, i, one)
            i += 1
    assert not cols["stable"][1] and cols["stable"][0]


def test_a_grid_equals_controllers_built_one_by_one(model: mpolc.Model) -> None:
    grid = {
        "dt": 0.01,
        "algorithms": ["olc", "molc"],
        "delays": [0, 10, 30],
        "compensations": ["none", "predictive"],
        "predictors": ["trapezoid", "zoh"],
        "control_weight": R_PAPER,
        "control_weight_factors": [0.5, 2.0],
    }
    cols = mpolc.simulate_many(model, {"ec": ELCENTRO}, grid)
    # Per algorithm: L = 0 once, then none + 2 predictors for each L ≥ 1 → 1 + 2·3 = 7 laws.
    assert len(cols["record"]) == 2 * 2 * 7
    assert set(cols["record"]) == {"ec"}
    for i in range(len(cols["record"])):
        factor = cols["control_weight_factor"][i]
        c = mpolc.Controller(
            model,
            0.01,
            algorithm=cols["algorithm"][i],
            delay_steps=int(cols["delay_steps"][i]),
            compensation=cols["compensation"][i],
            predictor=cols["predictor"][i] or "trapezoid",
            control_weight=R_PAPER * factor,
        )
        one = mpolc.simulate(model, ELCENTRO, controller=c)
        _check_row(cols, i, one)
        assert (cols["stiffness_scale"][i], cols["damping_scale"][i]) == (one.stiffness_scale, one.damping_scale) == (1.0, 1.0)


def test_a_grid_of_devices_equals_controllers_built_one_by_one(model: mpolc.Model) -> None:
    """The device axes of a study's [sweep] on a grid (issue 29 §1): each row is the run of
    a Controller built with that point's estimator noise, force limit and lag."""
    grid = {
        "dt": 0.01,
        "algorithms": ["olc", "molc"],
        "delays": [0, 10],
        "compensations": ["predictive"],
        "control_weight": R_PAPER,
        "estimator": mpolc.Estimator(model, 0.01, ACCELEROMETERS, NOISE, 1.0),
        "force_limit": 1e5,
        "noise_rms_factors": [1.0, 3.0],
        "force_limits": [8000.0, 20000.0],
        "time_constants": [0.0, 0.015],
    }
    cols = mpolc.simulate_many(model, {"kobe": KOBE}, grid)
    # 2 noise levels × 2 force limits × 2 lags × 2 algorithms × (L = 0, L = 10 predictive).
    assert len(cols["record"]) == 2 * 2 * 2 * 4
    points = set(zip(cols["noise_rms_factor"], cols["force_limit_n"], cols["time_constant_s"]))
    assert points == {(n, f, t) for n in (1.0, 3.0) for f in (8000.0, 20000.0) for t in (0.0, 0.015)}
    kd: "dict[tuple[str, Any], set[float]]" = {}
    for i in range(len(cols["record"])):
        noise = [v * cols["noise_rms_factor"][i] for v in NOISE]
        c = mpolc.Controller(
            model,
            0.01,
            algorithm=cols["algorithm"][i],
            delay_steps=int(cols["delay_steps"][i]),
            compensation=cols["compensation"][i],
            control_weight=R_PAPER,
            estimator=mpolc.Estimator(model, 0.01, ACCELEROMETERS, noise, 1.0),
            force_limit=cols["force_limit_n"][i],
            actuator_time_constant=cols["time_constant_s"][i],
        )
        _check_row(cols, i, mpolc.simulate(model, KOBE, controller=c))
        kd.setdefault((cols["algorithm"][i], cols["delay_steps"][i]), set()).add(cols["kd_percent"][i])
    # Every device point is a loop of its own: each law's K_d differs at each of the 8.
    assert len(kd) == 4 and all(len(v) == 8 for v in kd.values()), kd
    # Each axis is checked with its key, as `mpolc sweep` checks a study's.
    base = {k: grid[k] for k in ("dt", "delays", "control_weight")}
    for extra, message in (
        ({"noise_rms_factors": [1.0]}, 'grid\\["noise_rms_factors"\\]: needs an "estimator"'),
        ({"force_limits": [1000.0, 0.0]}, 'grid\\["force_limits"\\]\\[1\\]: must be a positive finite number'),
        ({"time_constants": []}, 'grid\\["time_constants"\\]: lists no value'),
        ({"estimator": 3}, 'grid\\["estimator"\\]: expected an Estimator'),
    ):
        g = {k: v for k, v in {**base, **extra}.items() if v is not None}
        with pytest.raises(mpolc.MpolcError, match=message):
            mpolc.simulate_many(model, [ELCENTRO], g)


def test_a_grid_of_devices_at_a_fractional_design_delay_equals_controllers_built_one_by_one(
    model: mpolc.Model,
) -> None:
    """A fractional design delay (35 ms, 3.5 steps) on device points with an estimator, a
    force limit and a lag, which used to be refused: each row is the run of a Controller
    built with that point's devices."""
    grid = {
        "dt": 0.01,
        "algorithms": ["olc"],
        "delays_s": [0.035],
        "compensations": ["predictive"],
        "control_weight": R_PAPER,
        "estimator": mpolc.Estimator(model, 0.01, ACCELEROMETERS, NOISE, 1.0),
        "force_limits": [8000.0],
        "time_constants": [0.0, 0.01],
    }
    cols = mpolc.simulate_many(model, {"kobe": KOBE}, grid)
    assert len(cols["record"]) == 2
    for i in range(2):
        assert cols["delay_steps"][i] is None and cols["delay_s"][i] == 0.035
        c = mpolc.Controller(
            model,
            0.01,
            algorithm="olc",
            delay=0.035,
            compensation="predictive",
            control_weight=R_PAPER,
            estimator=grid["estimator"],
            force_limit=cols["force_limit_n"][i],
            actuator_time_constant=cols["time_constant_s"][i],
        )
        _check_row(cols, i, mpolc.simulate(model, KOBE, controller=c))


def test_to_pandas_and_errors(model: mpolc.Model) -> None:
    pandas = pytest.importorskip("pandas")
    c = mpolc.Controller(model, 0.01, algorithm="molc", control_weight=R_PAPER)
    frame = mpolc.simulate_many(model, [ELCENTRO, KOBE], [c]).to_pandas()
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 2 and "ku_percent_1" in frame
    with pytest.raises(mpolc.MpolcError, match="dt_record: required when records\\[0\\] is an array"):
        mpolc.simulate_many(model, [np.zeros(10)], [c])
    with pytest.raises(mpolc.MpolcError, match="grid\\[\"delays\"\\]\\[0\\]: must be a whole number of steps"):
        mpolc.simulate_many(model, [ELCENTRO], {"dt": 0.01, "delays": [-1], "control_weight": R_PAPER})
    with pytest.raises(mpolc.MpolcError, match="grid: unknown key"):
        mpolc.simulate_many(model, [ELCENTRO], {"dt": 0.01, "delays": [0], "control_weight": R_PAPER, "colour": 1})
    with pytest.raises(mpolc.RecordError, match="No such file"):
        mpolc.simulate_many(model, ["no/such.txt"], [c])
    other = mpolc.Controller(model, 0.02, control_weight=R_PAPER)
    with pytest.raises(mpolc.MpolcError, match="one dt per call"):
        mpolc.simulate_many(model, [ELCENTRO], [c, other])


def test_max_runs_refuses_a_grid_before_any_work(model: mpolc.Model) -> None:
    # 2 algorithms × delays 0…1000 × 2 compensations × 2000 factors: 8 004 000 runs per
    # record, refused by the default cap of 1 000 000 at once (as `mpolc sweep`).
    grid = {
        "dt": 0.01,
        "algorithms": ["olc", "molc"],
        "delays": list(range(0, 1001)),
        "compensations": ["none", "predictive"],
        "predictors": ["trapezoid"],
        "control_weight": R_PAPER,
        "control_weight_factors": [1.0 + i / 2000 for i in range(2000)],
    }
    with pytest.raises(mpolc.MpolcError) as err:
        mpolc.simulate_many(model, [np.ones(50)], grid, dt_record=0.01)
    assert str(err.value) == (
        "max_runs: the sweep would make 8004000 runs, more than the cap of 1000000; raise the cap to run it"
    )
    small = dict(grid, delays=[0], control_weight_factors=[1.0, 2.0])
    # 2 records × 2 factors × 2 algorithms = 8 runs: one over a cap of 7, then run.
    records = [np.ones(50), np.ones(60)]
    with pytest.raises(mpolc.MpolcError, match=r"^max_runs: the sweep would make 8 runs, more than the cap of 7;"):
        mpolc.simulate_many(model, records, small, dt_record=0.01, max_runs=7)
    assert len(mpolc.simulate_many(model, records, small, dt_record=0.01, max_runs=8)["record"]) == 8
    controllers = [mpolc.Controller(model, 0.01, control_weight=R_PAPER)] * 3
    with pytest.raises(mpolc.MpolcError, match=r"^max_runs: the sweep would make 6 runs, more than the cap of 5;"):
        mpolc.simulate_many(model, records, controllers, dt_record=0.01, max_runs=5)
    for bad in (0, -1, 10**7 + 1):
        with pytest.raises(mpolc.MpolcError, match=rf"^max_runs: must be from 1 to 10000000 runs, got {bad}$"):
            mpolc.simulate_many(model, records, controllers, dt_record=0.01, max_runs=bad)
