"""Every example runs as a user would run it, and prints what the README says it prints."""

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_kobe_example_runs_and_plots(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples/kobe_mpolc.py")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    # The README's "Python" section quotes these two lines.
    assert "natural frequencies (Hz): [ 2.2367  6.8044 11.4874]" in out.stdout
    assert "MPOLC, L = 20: K_d = 79.32 %, K_u = 11.17 %, stable = True" in out.stdout
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "matplotlib not installed: no plot" in out.stdout
    else:
        assert (tmp_path / "kobe_mpolc.png").stat().st_size > 0
