"""Controller.export_c (issue 28 §1–2): the exported C, compiled with the machine's `cc`,
replays the engine — double precision to the bit, single precision within the stated
bound in closed loop — with the measured state or a Kalman filter on sensors (with and
without a force limit), and its test vectors are the forces of mpolc.simulate; what cannot
be exported is refused by name, with nothing written."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path
from typing import Any, Dict, Tuple

import numpy as np
import pytest

import mpolc
from conftest import R_PAPER

DT = 0.01
LAWS = [
    dict(algorithm="olc"),
    dict(algorithm="molc", delay_steps=20),
    dict(algorithm="olc", delay_steps=30, compensation="predictive"),
    dict(algorithm="molc", delay_steps=20, compensation="predictive", predictor="zoh"),
    dict(algorithm="molc", delay=0.035, compensation="predictive", predictor="zoh"),
    dict(algorithm="olc", delay_steps=10, compensation="predictive", force_limit=2000.0),
]
FLAGS = ["-std=c99", "-ffp-contract=off", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


@pytest.fixture(scope="module")
def ground(elcentro: Tuple[Any, float]) -> np.ndarray:
    acc, dt = elcentro
    return mpolc.resample(acc, dt, DT)


def compile_and_run(out: Path) -> "subprocess.CompletedProcess[str]":
    cc = os.environ.get("CC", "cc")
    sources = ["mpolc_controller.c", "test_main.c"]
    built = subprocess.run([cc, *FLAGS, *sources, "-o", "replay"], cwd=out, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    # In the export's directory, where the replay finds test_vectors.bin.
    return subprocess.run([str(out / "replay")], cwd=out, capture_output=True, text=True, timeout=120)


def closed_loop(text: str) -> Tuple[float, float]:
    m = re.search(r"closed loop: steps \d+, worst relative error of the force (\S+), of the top displacement (\S+) ", text)
    assert m, text
    return float(m.group(1)), float(m.group(2))


def vectors(out: Path) -> Dict[str, np.ndarray]:
    """The arrays of test_vectors.bin, by the names and lengths test_vectors.h lists
    (little-endian doubles, one array after the other)."""
    header = (out / "test_vectors.h").read_text()
    names = re.search(r"TEST_FILE_ARRAYS\[TEST_FILE_ARRAY_COUNT\] = \{(.*?)\};", header)
    lengths = re.search(r"TEST_FILE_LENGTHS\[TEST_FILE_ARRAY_COUNT\] = \{(.*?)\};", header)
    assert names and lengths, header
    values = np.fromfile(out / "test_vectors.bin", dtype="<f8")
    ends = np.cumsum([int(n) for n in lengths.group(1).split(",")])
    assert ends[-1] == values.size
    return dict(zip([n.strip() for n in names.group(1).split(",")], np.split(values, ends[:-1])))


def controller(model: mpolc.Model, law: Dict[str, Any]) -> mpolc.Controller:
    return mpolc.Controller(model, DT, control_weight=R_PAPER, **law)


@pytest.mark.parametrize("law", LAWS, ids=lambda law: "-".join(map(str, law.values())))
def test_double_export_replays_the_engine_to_the_bit(model, ground, tmp_path, law) -> None:
    c = controller(model, law)
    out = tmp_path / "c"
    info = c.export_c(out, ground)
    assert sorted(info["files"]) == sorted(p.name for p in out.iterdir())
    # The engine's run (a diverging law's vectors end where mpolc run stops it).
    sim = mpolc.simulate(model, ground, DT, controller=c)
    assert info["steps"] == len(np.asarray(sim.u)) <= len(ground) and info["bound"] == 1e-12
    run = compile_and_run(out)
    assert run.returncode == 0, run.stdout
    assert "worst relative error 0.000e+00" in run.stdout, run.stdout
    assert closed_loop(run.stdout) == (0.0, 0.0)
    # The vectors are the engine's: the forces of mpolc.simulate with this controller.
    stored = vectors(out)
    np.testing.assert_array_equal(stored["TEST_U"], np.asarray(sim.u).ravel())
    np.testing.assert_array_equal(stored["TEST_TOP_Z"], np.asarray(sim.z)[:, 2])
    readme = (out / "README.md").read_text()
    assert f"dt = {DT} s" in readme and f"{info['flops_per_step']} floating-point operations" in readme


@pytest.mark.parametrize("law", LAWS[2:5], ids=lambda law: "-".join(map(str, law.values())))
def test_single_export_stays_within_its_bound_in_closed_loop(model, ground, tmp_path, law) -> None:
    out = tmp_path / "c"
    info = controller(model, law).export_c(out, ground, precision="single")
    assert "typedef float mpolc_real;" in (out / "mpolc_controller.h").read_text()
    run = compile_and_run(out)
    assert run.returncode == 0, run.stdout
    force, top = closed_loop(run.stdout)
    assert 0.0 < max(force, top) <= info["bound"] <= 1e-4, run.stdout
    # 4-byte numbers: half the double export's constants.
    double = controller(model, law).export_c(tmp_path / "d", ground)
    assert info["constant_bytes"] * 2 == double["constant_bytes"]


SENSORS = ["absolute-acceleration:1", "absolute-acceleration:3", "ground-acceleration"]
ESTIMATED = [
    dict(algorithm="olc"),
    dict(algorithm="olc", delay_steps=20, compensation="predictive", force_limit=5000.0),
    dict(algorithm="molc", delay_steps=10, compensation="predictive", predictor="zoh", force_limit=5000.0),
]


def estimated(model: mpolc.Model, law: Dict[str, Any]) -> mpolc.Controller:
    est = mpolc.Estimator(model, DT, SENSORS, [0.05, 0.05, 0.02], 1.0, seed=3)
    return mpolc.Controller(model, DT, control_weight=R_PAPER, estimator=est, **law)


@pytest.mark.parametrize("law", ESTIMATED, ids=lambda law: "-".join(map(str, law.values())))
def test_an_estimated_law_exports_its_filter_and_replays_the_loop_as_built(model, ground, tmp_path, law) -> None:
    c = estimated(model, law)
    out = tmp_path / "c"
    info = c.export_c(out, ground)
    header = (out / "mpolc_controller.h").read_text()
    assert "#define MPOLC_SENSORS 3" in header and "const mpolc_real *y, mpolc_real *u_out" in header
    run = compile_and_run(out)
    assert run.returncode == 0, run.stdout
    assert "worst relative error 0.000e+00" in run.stdout and closed_loop(run.stdout) == (0.0, 0.0), run.stdout
    # The vectors are the loop as built of mpolc.simulate: its forces (no lag: as commanded).
    sim = mpolc.simulate(model, ground, DT, controller=c)
    stored = vectors(out)
    np.testing.assert_array_equal(stored["TEST_U"], np.asarray(sim.u).ravel())
    np.testing.assert_array_equal(stored["TEST_TOP_Z"], np.asarray(sim.z)[:, 2])
    assert stored["TEST_IN"].size == 3 * info["steps"] == stored["TEST_V"].size
    # The filter costs memory and work beside the law's.
    plain = controller(model, law).export_c(tmp_path / "plain", ground)
    assert info["flops_per_step"] > plain["flops_per_step"] and info["state_bytes"] > plain["state_bytes"]
    readme = (out / "README.md").read_text()
    assert f"{info['flops_per_step']} floating-point operations" in readme and "absolute-acceleration:3 (m/s^2)" in readme
    single = c.export_c(tmp_path / "s", ground, precision="single")
    run = compile_and_run(tmp_path / "s")
    assert run.returncode == 0 and single["held_unstable"] is None, run.stdout
    assert 0.0 < max(closed_loop(run.stdout)) <= single["bound"] <= 1e-4, run.stdout


def test_a_compensation_run_as_an_lti_law_replays_the_engine_to_the_bit(model, ground, tmp_path) -> None:
    smith = controller(model, dict(algorithm="molc", delay_steps=3, compensation="smith"))
    info = smith.export_c(tmp_path / "smith", ground)
    assert "MPOLC_LTI_STATES" in (tmp_path / "smith" / "mpolc_controller.h").read_text()
    run = compile_and_run(tmp_path / "smith")
    assert run.returncode == 0 and "worst relative error 0.000e+00" in run.stdout, run.stdout
    assert closed_loop(run.stdout) == (0.0, 0.0) and info["flops_per_step"] > 0, run.stdout


def test_what_cannot_be_exported_is_refused_and_nothing_is_written(model, ground, tmp_path) -> None:
    out = tmp_path / "c"
    c = controller(model, dict(algorithm="olc"))
    with pytest.raises(mpolc.MpolcError, match=r"precision: unknown variant `half`"):
        c.export_c(out, ground, precision="half")
    with pytest.raises(mpolc.MpolcError, match=r"ground_acc"):
        c.export_c(out, [])
    assert not out.exists() and list(tmp_path.iterdir()) == []
    c.export_c(out, ground[:50])
    with pytest.raises(mpolc.MpolcError, match=r"already exists; pass force"):
        c.export_c(out, ground[:50])
    c.export_c(out, ground[:60], force=True)
    assert "TEST_STARTS[2] = {\n    0e0, 6e1," in (out / "test_vectors.h").read_text()
    (out / "mine.txt").write_text("keep")
    with pytest.raises(mpolc.MpolcError, match=r"not replaced, even with force: it holds mine.txt"):
        c.export_c(out, ground[:50], force=True)
    assert (out / "mine.txt").read_text() == "keep"
    assert [p.name for p in tmp_path.iterdir()] == ["c"]


def test_the_replay_refuses_vectors_that_are_not_the_export_s(model, ground, tmp_path) -> None:
    out = tmp_path / "c"
    controller(model, LAWS[0]).export_c(out, ground[:100])
    assert compile_and_run(out).returncode == 0
    data = (out / "test_vectors.bin").read_bytes()
    assert len(data) == 8 * 100 * (1 + 1 + 1 + 6)  # d, u, top displacement, the state read
    for name, content, message in [("short.bin", data[:-1], "fewer than"), ("long.bin", data + data[:8], "more than")]:
        (tmp_path / name).write_bytes(content)
        run = subprocess.run([str(out / "replay"), str(tmp_path / name)], capture_output=True, text=True)
        assert run.returncode == 2 and f"holds {message} the 900 values of test_vectors.h" in run.stderr, run
    # Run elsewhere without a path: no file to read.
    run = subprocess.run([str(out / "replay")], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 2 and "test_vectors.bin: cannot be opened" in run.stderr, run
