"""Issue 31 §2 and §4 from Python: what aborted the interpreter is refused with an exception
(run in a subprocess, so that an abort fails the test instead of killing pytest), a step that
overflows raises and leaves the controller usable, and the lists of a grid follow the same
rules as a study file (`mpolc_core::limits`)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import mpolc

from conftest import ELCENTRO, R_PAPER, ROOT


def _in_subprocess(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("offset", ["100000", "1000000000", "9223372036854775807", "-1"])
def test_huge_or_negative_delay_offsets_raise_instead_of_aborting(tmp_path: Path, offset: str) -> None:
    text = (ROOT / "configs" / "elcentro.toml").read_text().replace("../data/", str(ROOT / "data") + "/")
    study = tmp_path / "study.toml"
    study.write_text(text + f"\n[plant]\ndelay-offset = [{offset}]\n")
    done = _in_subprocess(
        f"""
        import mpolc
        try:
            mpolc.load_config({str(study)!r})
        except mpolc.ConfigError as e:
            print("REFUSED", e)
        """
    )
    assert done.returncode == 0, done.stderr
    assert "REFUSED" in done.stdout and "plant.delay-offset[0]: design delay 0 + offset" in done.stdout, done.stdout


def test_a_record_path_that_is_a_device_or_fifo_raises_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.txt"
    os.mkfifo(fifo)
    for path in ("/dev/zero", str(fifo)):
        done = _in_subprocess(
            f"""
            import mpolc
            try:
                mpolc.read_record({path!r})
            except mpolc.RecordError as e:
                print("REFUSED", e)
            """
        )
        assert done.returncode == 0, done.stderr
        assert f"REFUSED {path}: is not a regular file" in done.stdout, done.stdout


def test_a_step_that_overflows_raises_and_the_controller_goes_on() -> None:
    model = mpolc.chung_tendon_3()
    c = mpolc.Controller(model, 0.01, algorithm="molc", delay_steps=10, compensation="predictive",
                         control_weight=R_PAPER)
    twin = mpolc.Controller(model, 0.01, algorithm="molc", delay_steps=10, compensation="predictive",
                            control_weight=R_PAPER)
    z = np.array([1e-3, 0, 0, 0, 0, 0])
    for _ in range(3):
        c.step(z, 0.1)
        twin.step(z, 0.1)
    with pytest.raises(mpolc.MpolcError, match=r"z, ground_acc: the force computed .* overflows"):
        c.step(np.full(6, 1e308), 0.0)
    # The refused step changed nothing: it goes on as its twin, with finite forces.
    for k in range(20):
        u, v = c.step(z, np.sin(k)), twin.step(z, np.sin(k))
        assert np.isfinite(u).all()
        np.testing.assert_array_equal(u, v)
    c.reset()
    assert np.isfinite(c.step(z, 0.0)).all()


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ({"delays": []}, r'grid\["delays"\]: lists no value'),
        ({"delays": [0, 0]}, r'grid\["delays"\]\[1\]: repeats entry 0'),
        ({"delays": [0], "control_weight_factors": []}, r'grid\["control_weight_factors"\]: lists no value'),
        ({"delays": [0], "control_weight_factors": [0.0]}, r'grid\["control_weight_factors"\]\[0\]: must be a positive'),
    ],
)
def test_grid_lists_follow_the_study_file_rules(grid: dict, message: str) -> None:
    model = mpolc.chung_tendon_3()
    with pytest.raises(mpolc.MpolcError, match=message):
        mpolc.simulate_many(model, [ELCENTRO], {"dt": 0.01, "control_weight": R_PAPER, **grid})


def test_two_records_of_one_name_are_refused() -> None:
    model = mpolc.chung_tendon_3()
    c = mpolc.Controller(model, 0.01, control_weight=R_PAPER)
    with pytest.raises(mpolc.MpolcError, match=r"records\[1\]: repeats entry 0"):
        mpolc.simulate_many(model, [ELCENTRO, ELCENTRO], [c])
