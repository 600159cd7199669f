#!/usr/bin/env python3
"""How much of each law's K_d survives in a loop that could be built (README study).

For the bundled Kobe and El Centro records and each law at L = 0, 10, 20, 30 this runs
the `mpolc` CLI on generated study files, cumulatively:
  (i)   full state, measured exactly (the paper's loop);
  (ii)  three floor accelerometers and a ground accelerometer, noise RMS 1 % of the
        record's PGA, a Kalman filter (ground modelled as white noise of RMS 1 m/s²);
  (iii) (ii) with the actuator force limited to 50 % of the law's own full-state peak;
  (iv)  (iii) with a 15 ms first-order actuator lag the design does not know;
  (v)   (iv) with the lag designed for (gains, predictor and filter on the lagged plant).
and prints Markdown tables of K_d (%) with the share of steps at the force limit.

Usage, from the repository root, after `cargo build --release`:
    python3 scripts/sensor_study.py            # or MPOLC_CLI=path/to/mpolc
Only the Python standard library is needed.
"""

import json
import os
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
CLI = os.environ.get("MPOLC_CLI", str(ROOT / "target" / "release" / "mpolc"))
RECORDS = [
    ("Kobe 1995 Nishi-Akashi 000", "kobe_1995_nishi_akashi_000.txt"),
    ("El Centro 1940 RSN6 180", "elcentro_1940_rsn6_180.txt"),
]
SENSORS = ["absolute-acceleration:1", "absolute-acceleration:2", "absolute-acceleration:3", "ground-acceleration"]
LAWS = [
    ("OLC", "olc", 0, "none"),
    ("OLC (delayed)", "olc", 10, "none"),
    ("POLC (trapezoid)", "olc", 10, "predictive"),
    ("POLC (trapezoid)", "olc", 20, "predictive"),
    ("POLC (trapezoid)", "olc", 30, "predictive"),
    ("MOLC", "molc", 0, "none"),
    ("MOLC (delayed)", "molc", 10, "none"),
    ("MPOLC (trapezoid)", "molc", 10, "predictive"),
    ("MPOLC (trapezoid)", "molc", 20, "predictive"),
    ("MPOLC (trapezoid)", "molc", 30, "predictive"),
]

MODEL = """
[model]
units = "SI"
mass = [[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]
stiffness = [[2741700.0, -1641600.0, 369100.0], [-1641600.0, 3022200.0, -1624800.0], [369100.0, -1624800.0, 1333600.0]]
damping = [[382.8, -57.3, 61.7], [-57.3, 456.9, -2.6], [61.7, -2.6, 437.5]]
control-location = [[1204140.8944]]
load-location = [[-981.0], [-981.0], [-981.0]]
"""


def pga(path):
    """Largest |acceleration| of a bundled record (m/s²)."""
    values = [abs(float(x)) for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")
              for x in line.split()]
    return max(values)


def study(record, algorithm, delay, compensation, noise=None, limit=None, lag=None, design_for_lag=False):
    """A study file for one law on one record, with the loop's sensors and actuators."""
    text = MODEL.replace("[[1204140.8944]]", "[[1204140.8944], [0.0], [0.0]]")
    text += f"""
[control]
dt = 0.01
state-weight = "energy"
control-weight = [[1488400.0]]
algorithms = ["{algorithm}"]
delays = [{delay}]
compensation = ["{compensation}"]
predictor = "trapezoid"

[[record]]
path = "{record}"
"""
    if noise is not None:
        text += f"""
[sensors]
outputs = {json.dumps(SENSORS)}
noise-rms = {json.dumps([noise] * len(SENSORS))}
seed = 1

[estimator]
ground-noise-rms = 1.0
"""
    if limit is not None or lag is not None:
        text += "\n[actuators]\n"
        if limit is not None:
            text += f"force-limit = [{limit!r}]\n"
        if lag is not None:
            text += f"time-constant = [{lag!r}]\ndesign-for-dynamics = {'true' if design_for_lag else 'false'}\n"
    return text


def run(text):
    """The controlled run of a one-law study."""
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(text)
    try:
        out = subprocess.run([CLI, "run", f.name, "--format", "json"], check=True, capture_output=True, text=True)
    finally:
        os.unlink(f.name)
    runs = [r for r in json.loads(out.stdout)["results"] if r["algorithm"] != "none"]
    assert len(runs) == 1, runs
    return runs[0]


def cell(r):
    if not r["stable"]:
        return "unstable"
    sat = r.get("saturation_percent")
    return f"{r['kd_percent']:.1f}" + (f" ({sat[0]:.1f} %)" if sat else "")


def main():
    for title, name in RECORDS:
        path = ROOT / "data" / "earthquakes" / name
        noise = 0.01 * pga(path)
        print(f"\n**{title}** (PGA {pga(path):.2f} m/s², sensor noise RMS {noise:.4f} m/s²)\n")
        print("| law | L | (i) full state | (ii) accelerometers + filter | (iii) + force limit | (iv) + 15 ms lag | (v) lag designed for |")
        print("|---|---|---|---|---|---|---|")
        for label, algorithm, delay, compensation in LAWS:
            args = (str(path), algorithm, delay, compensation)
            full = run(study(*args))
            cells = [cell(full)]
            measured = run(study(*args, noise=noise))
            cells.append(cell(measured))
            if full["stable"]:
                limit = 0.5 * full["metrics"]["peak_control_force_n"][0]
                cells.append(cell(run(study(*args, noise=noise, limit=limit))))
                cells.append(cell(run(study(*args, noise=noise, limit=limit, lag=0.015))))
                cells.append(cell(run(study(*args, noise=noise, limit=limit, lag=0.015, design_for_lag=True))))
            else:
                cells += ["—"] * 3
            print(f"| {label} | {delay} | " + " | ".join(cells) + " |")
    print("\nK_d (%) of the RMS top-floor displacement; in brackets the share of steps at the force limit;")
    print("the limit is half of the law's own full-state peak force on that record.")


if __name__ == "__main__":
    sys.exit(main())
