"""run_config / load_config give what `mpolc run --format json` prints; errors carry the CLI's message."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any, Callable, Dict

import pytest

import mpolc
from conftest import ROOT, paper_config

MODEL = """
[model]
mass = {mass}
stiffness = [[2741700.0, -1641600.0, 369100.0], [-1641600.0, 3022200.0, -1624800.0], [369100.0, -1624800.0, 1333600.0]]
damping = {damping}
control-location = {control}
load-location = [[-981.0], [-981.0], [-981.0]]
"""
GOOD = dict(
    mass="[[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]",
    damping="[[382.8, -57.3, 61.7], [-57.3, 456.9, -2.6], [61.7, -2.6, 437.5]]",
    control="[[1204140.8944], [0.0], [0.0]]",
)
CONTROL = """
[control]
dt = 0.01
control-weight = [[1488400.0]]
algorithms = ["olc"]
delays = [0]

[[record]]
path = "{record}"
"""


def write_config(tmp_path: Path, **overrides: str) -> Path:
    record = ROOT / "data" / "earthquakes" / "elcentro_1940_rsn6_180.txt"
    text = MODEL.format(**{**GOOD, **overrides}) + CONTROL.format(record=record.as_posix())
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


def test_run_config_equals_the_cli_json(cli_json: Callable[[Path], Dict[str, Any]]) -> None:
    config = paper_config()
    report = cli_json(config)
    results = mpolc.run_config(config)
    assert isinstance(results, list) and len(results) == len(report["results"]) > 1
    assert results == report["results"]
    assert mpolc.load_config(str(config)).run() == report


def test_run_config_accepts_str_and_pathlike(tmp_path: Path) -> None:
    config = ROOT / "configs" / "elcentro.toml"
    assert mpolc.run_config(str(config)) == mpolc.run_config(config)


def test_load_config(tmp_path: Path) -> None:
    study = mpolc.load_config(ROOT / "configs" / "elcentro.toml")
    assert study.dt == 0.01 and study.algorithms == ["olc", "molc"] and study.delays == [0, 10, 20, 30]
    assert study.compensation == ["none", "predictive"] and study.predictors == ["trapezoid"]
    (record,) = study.records
    assert record.name == "elcentro_1940_rsn6_180" and record.scale == 1.0 and record.dt == 0.01
    acc, _ = mpolc.read_record(record.path)
    assert (record.acceleration == acc).all()
    q, r = study.weights("molc")
    assert q.shape == (6, 6) and r.tolist() == [[1488400.0]]
    with pytest.raises(mpolc.MpolcError, match="algorithm: unknown variant `pid`"):
        study.weights("pid")
    only_olc = mpolc.load_config(write_config(tmp_path))
    with pytest.raises(mpolc.MpolcError, match="`molc` is not in the study"):
        only_olc.controller("molc")


def cli_error(cli: Callable[..., "subprocess.CompletedProcess[str]"], config: Path) -> str:
    done = cli("run", config, "--format", "json")
    assert done.returncode != 0
    line = done.stderr.strip()
    assert line.startswith("mpolc: error: "), line
    return line[len("mpolc: error: ") :]


@pytest.mark.parametrize(
    ("overrides", "error"),
    [
        (dict(mass="[[-981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]"), mpolc.ConfigError),
        (dict(mass="[[981.0, 0.0], [0.0, 981.0]]"), mpolc.ConfigError),
        (dict(mass='"heavy"'), mpolc.ConfigError),
        # Undamped with no actuator: modes on the unit circle that B cannot reach.
        (dict(damping="[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]", control="[[0.0], [0.0], [0.0]]"), mpolc.NotStabilizableError),
    ],
)
def test_errors_carry_the_cli_message(
    tmp_path: Path, cli: Callable[..., Any], overrides: Dict[str, str], error: type
) -> None:
    config = write_config(tmp_path, **overrides)
    expected = cli_error(cli, config)
    with pytest.raises(error) as info:
        mpolc.run_config(config)
    assert str(info.value) == expected
    assert isinstance(info.value, mpolc.MpolcError) and isinstance(info.value, ValueError)


def test_missing_config_carries_the_cli_message(tmp_path: Path, cli: Callable[..., Any]) -> None:
    missing = tmp_path / "missing.toml"
    expected = cli_error(cli, missing)
    for call in (mpolc.run_config, mpolc.load_config, mpolc.Model.from_config):
        with pytest.raises(mpolc.ConfigError) as info:
            call(missing)
        assert str(info.value) == expected


def test_exception_hierarchy() -> None:
    subclasses = [
        mpolc.ShapeError,
        mpolc.ModelError,
        mpolc.ConfigError,
        mpolc.RecordError,
        mpolc.NotStabilizableError,
        mpolc.NotDetectableError,
        mpolc.ConvergenceError,
    ]
    assert issubclass(mpolc.MpolcError, ValueError)
    for cls in subclasses:
        assert cls.__bases__ == (mpolc.MpolcError,), cls
        assert cls.__module__ == "mpolc"
        assert cls is getattr(mpolc._mpolc, cls.__name__)  # defined once, re-exported
