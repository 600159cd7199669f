"""mpolc.distributed.sweep (issue 13, part 4) on a 2-process Dask LocalCluster: the same
table as the local sweep, row for row and bit for bit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mpolc

from conftest import ELCENTRO, KOBE, R_PAPER, ROOT

distributed = pytest.importorskip("distributed", reason="the dask extra (pip install '.[dask]')")
dask = pytest.importorskip("dask")


def _study(tmp_path: Path) -> Path:
    """configs/sweep.toml with a smaller grid, records by absolute path."""
    text = (ROOT / "configs" / "sweep.toml").read_text()
    text = text.replace("count = 13", "count = 3").replace("to = 40, step = 1", "to = 20, step = 5")
    text = text.replace('"../data/', '"' + str(ROOT / "data") + "/")
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return path


def _equal(a: mpolc.Columns, b: mpolc.Columns) -> None:
    assert set(a) == set(b)
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), key
        else:
            assert list(x.ravel()) == list(y.ravel()), key


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory):
    # Dask's scratch space in pytest's temporary folder, not a dask-scratch-space left in /tmp.
    with dask.config.set({"temporary-directory": str(tmp_path_factory.mktemp("dask"))}):
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        with distributed.Client(cluster) as c:
            yield c
        cluster.close()


def test_study_file_on_a_local_cluster_equals_the_local_sweep(tmp_path: Path, client) -> None:
    path = _study(tmp_path)
    assert mpolc._mpolc.count_records(path) == 3
    local = mpolc.Columns(mpolc._mpolc.sweep_config(path))
    local = mpolc.Columns({k: np.asarray(v, dtype=object) if isinstance(v, list) else v for k, v in local.items()})
    assert len(local["record"]) == 3 * 3 * (2 * (1 + 4 * 2))
    _equal(mpolc.distributed.sweep(path, client), local)
    _equal(mpolc.distributed.sweep(path, client, records_per_task=2), local)


def test_grid_on_a_local_cluster_equals_simulate_many(client) -> None:
    model = mpolc.chung_tendon_3()
    grid = {"dt": 0.01, "delays": [0, 10, 30], "control_weight": R_PAPER, "control_weight_factors": [0.1, 1.0]}
    local = mpolc.simulate_many(model, [ELCENTRO, KOBE], grid)
    far = mpolc.distributed.sweep({**grid, "model": model, "records": [str(ELCENTRO), str(KOBE)]}, client)
    _equal(far, local)


def test_without_a_client_a_script_without_a_main_guard_runs_on_local_threads(tmp_path: Path) -> None:
    # A user's script as it is first written: no `if __name__ == "__main__":`. A cluster of
    # processes would import it again in each new interpreter and fail ("Nanny failed to
    # start"); the default cluster is of threads in this process.
    path = _study(tmp_path)
    script = tmp_path / "user_script.py"
    script.write_text(
        "import sys\n"
        "import mpolc, mpolc.distributed\n"
        f"rows = mpolc.distributed.sweep({str(path)!r})\n"
        "print(len(rows['record']))\n"
    )
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(3 * 3 * (2 * (1 + 4 * 2)))]
    assert "Nanny" not in out.stderr


def test_without_a_client_the_table_is_the_local_one() -> None:
    model = mpolc.chung_tendon_3()
    grid = {"dt": 0.01, "delays": [0, 20], "control_weight": R_PAPER}
    local = mpolc.simulate_many(model, [ELCENTRO, KOBE], grid)
    _equal(mpolc.distributed.sweep({**grid, "model": model, "records": [str(ELCENTRO), str(KOBE)]}), local)


def test_the_docstring_and_the_readme_give_the_same_install_command() -> None:
    import re

    readme = (ROOT / "README.md").read_text()
    doc = mpolc.distributed.__doc__ or ""
    said = set(re.findall(r"pip install '([^']*\[dask\])'", readme))
    assert said == {".[dask]"}, said
    assert set(re.findall(r"pip install '([^']*\[dask\])'", doc)) == said, doc
