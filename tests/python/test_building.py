"""Model.shear_building (the storey form of a model) and Controller.closed_loop (the loop's
matrices, exported for other tools)."""

from __future__ import annotations

import numpy as np
import pytest

import mpolc
from conftest import ROOT

GAIN = 4.0e7 * np.cos(np.radians(36.0))  # 4 kc cos 36°, kc = 1e7 N/m (configs/tall50.toml)


def test_shear_building_assembles_the_storeys() -> None:
    m = mpolc.Model.shear_building(
        [1000.0, 1100.0, 900.0], np.array([3e6, 2e6, 1e6]), storey_damping=[300.0, 200.0, 100.0], actuators=[(1, 5.0), (3, 7.0)]
    )
    np.testing.assert_array_equal(m.mass, np.diag([1000.0, 1100.0, 900.0]))
    np.testing.assert_array_equal(m.stiffness, [[5e6, -2e6, 0], [-2e6, 3e6, -1e6], [0, -1e6, 1e6]])
    np.testing.assert_array_equal(m.damping, [[500.0, -200.0, 0], [-200.0, 300.0, -100.0], [0, -100.0, 100.0]])
    np.testing.assert_array_equal(m.control_location, [[5.0, 0.0], [0.0, -7.0], [0.0, 7.0]])
    np.testing.assert_array_equal(m.load_location, [[-1000.0], [-1100.0], [-900.0]])


def test_rayleigh_damping_gives_the_ratio_in_both_modes() -> None:
    m = mpolc.Model.shear_building(1.0e5, 2.0e8, damping_ratio=0.03, modes=(2, 4), actuators=[(1, GAIN)], storeys=6)
    assert m.dofs == 6
    np.testing.assert_allclose(m.damping_ratios[[1, 3]], 0.03, rtol=1e-9)
    # Uniform shear building: ω_r = 2√(k/m) sin((2r − 1)π / (2(2n + 1))).
    r = np.arange(1, 7)
    omega = 2.0 * np.sqrt(2.0e8 / 1.0e5) * np.sin((2 * r - 1) * np.pi / (2 * (2 * 6 + 1)))
    np.testing.assert_allclose(m.frequencies_hz, omega / (2 * np.pi), rtol=1e-9)


def test_shear_building_equals_the_tall50_config() -> None:
    study = mpolc.load_config(ROOT / "configs" / "tall50.toml")
    k = np.diag(study.model.stiffness, -1) * -1.0
    storey = np.concatenate([[study.model.stiffness[0, 0] - k[0]], k])
    m = mpolc.Model.shear_building(1.0e5, storey, damping_ratio=0.02, actuators=[(1, GAIN), (2, GAIN)])
    for name in ("mass", "stiffness", "damping", "control_location", "load_location"):
        np.testing.assert_allclose(getattr(m, name), getattr(study.model, name), rtol=1e-12, atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, error, text",
    [
        ({"mass": [1e5] * 3, "storey_stiffness": [2e8] * 4}, mpolc.ShapeError, "storey_stiffness: has 4 values, but mass gives 3"),
        ({"mass": [1e5], "storey_stiffness": [2e8]}, mpolc.ModelError, "storeys: needed"),
        ({"mass": [1e5, -1.0], "storey_stiffness": 2e8}, mpolc.ModelError, "mass: value 1 is -1"),
        ({"mass": 1e5, "storey_stiffness": [2e8, 0.0]}, mpolc.ModelError, "storey_stiffness: value 1 is 0"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "damping_ratio": 1.0}, mpolc.ModelError, "damping_ratio: 1 is outside [0, 1)"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "modes": (1, 4)}, mpolc.ModelError, "modes: mode 4 is outside 1…3"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "modes": (2, 2)}, mpolc.ModelError, "modes: the two modes are both 2"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "actuators": [(1, 1.0), (4, 1.0)]}, mpolc.ModelError, "actuators[1]: storey 4 is outside 1…3"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "actuators": [(-1, 1.0)]}, mpolc.ModelError, "actuators[0]: -1 is negative"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "actuators": []}, mpolc.ModelError, "actuators: the building needs at least one"),
        ({"mass": 1e5, "storey_stiffness": 2e8, "storeys": 3, "storey_damping": [1.0]}, mpolc.MpolcError, "not both"),
    ],
)
def test_bad_storeys_raise_the_library_errors(kwargs: dict, error: type, text: str) -> None:
    args = {"damping_ratio": 0.02, "actuators": [(1, GAIN)], **kwargs}
    with pytest.raises(error) as info:
        mpolc.Model.shear_building(**args)
    assert text in str(info.value)
    assert isinstance(info.value, ValueError)


def test_closed_loop_matrices_reproduce_the_frequency_response() -> None:
    model = mpolc.Model.shear_building(
        1.0e5, np.linspace(2e8, 1e8, 10), damping_ratio=0.02, actuators=[(1, GAIN), (2, GAIN)]
    )
    c = mpolc.Controller(
        model, 0.01, algorithm="molc", delay_steps=10, compensation="predictive", predictor="zoh",
        control_weight=4.0e7 * np.eye(2),
    )
    phi, gamma, cc, dd = c.closed_loop(model)
    n = phi.shape[0]
    assert gamma.shape == (n, 1) and cc.shape == (1, n) and dd.shape == (1, 1)
    assert cc[0, 9] == 1.0 and cc.sum() == 1.0 and dd[0, 0] == 0.0
    f = np.linspace(0.0, 25.0, 101)
    _, h, rho = mpolc.frequency_response(model, 0.01, f, controller=c)
    # Dense solves of the exported matrices, here in numpy.
    direct = [abs((cc @ np.linalg.solve(np.exp(2j * np.pi * fk * 0.01) * np.eye(n) - phi, gamma))[0, 0]) for fk in f]
    np.testing.assert_allclose(h, direct, rtol=1e-9)
    np.testing.assert_allclose(rho, max(abs(np.linalg.eigvals(phi))), rtol=1e-9)
    with pytest.raises(mpolc.ShapeError):
        c.closed_loop(mpolc.chung_tendon_3())


def test_too_many_storeys_raise_instead_of_aborting() -> None:
    # In a child process: before the cap, 100 000 storeys aborted the interpreter (an 80 GB
    # matrix). The child must raise ModelError naming the argument and exit normally.
    import subprocess
    import sys

    code = (
        "import mpolc\n"
        "try:\n"
        "    mpolc.Model.shear_building(1.0e5, [2.0e8] * 100000, damping_ratio=0.02, actuators=[(1, 1.0e6)])\n"
        "except mpolc.ModelError as e:\n"
        "    print(e)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"storey_stiffness: 100000 storeys is more than the {mpolc.MAX_STOREYS} supported"
    with pytest.raises(mpolc.ModelError, match=r"^storeys: 201 storeys is more than the 200 supported$"):
        mpolc.Model.shear_building(1.0e5, 2.0e8, damping_ratio=0.02, actuators=[(1, GAIN)], storeys=201)
    assert mpolc.Model.shear_building(1.0e5, 2.0e8, damping_ratio=0.02, actuators=[(1, GAIN)], storeys=200).dofs == 200
