#!/usr/bin/env python3
"""Reference Kalman filters with noiseless sensors, from SciPy.

Purpose
    Writes tests/reference/exact_sensor_vectors.json: the steady-state a priori error
    covariance P and the current-estimator gain M = P C^T (C P C^T + R)^-1 of the
    Kalman filter of Table 1's structure (make_kalman_vectors.py's plant A, E), the
    ground acceleration as white noise of RMS 1 m/s^2 and no ground sensor, for sensor
    sets in which some sensors have no noise at all (R singular, issue 27), for the
    Rust test `the_filter_of_noiseless_sensors_matches_scipy`
    (crates/mpolc-core/tests/all/hardware.rs):

    - "accelerometers": the three floors' absolute accelerations, the third noiseless;
    - "displacement": the three accelerometers with noise and the first floor's
      displacement noiseless. Its filter knows the whole state but the last ground
      acceleration: P = E E^T sigma^2 exactly (printed below as a check);
    - "velocity": the three accelerometers with noise and the first floor's velocity
      noiseless.

    P = scipy.linalg.solve_discrete_are(A^T, C^T, E s^2 E^T, R_v) with R_v singular;
    the DARE's residual is checked before writing.

Environment: the one of make_vectors.py (numpy 2.4.6, scipy 1.17.1).
Run, from the repository root:
    python tests/reference/make_exact_sensor_vectors.py
"""

import json
import pathlib
import sys

import numpy as np
import scipy
from scipy.linalg import solve_discrete_are

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from make_kalman_vectors import Ac, A, E, dt, n  # noqa: E402  (the plant, not its filter)

ACCELERATIONS = [f"absolute-acceleration:{i}" for i in (1, 2, 3)]
CASES = {
    "accelerometers": (ACCELERATIONS, [0.05, 0.05, 0.0]),
    "displacement": (ACCELERATIONS + ["displacement:1"], [0.05, 0.05, 0.05, 0.0]),
    "velocity": (ACCELERATIONS + ["velocity:1"], [0.05, 0.05, 0.05, 0.0]),
}


def output_rows(outputs):
    """C of the sensors (make_kalman_vectors.py's convention: F = 0 for floor sensors)."""
    rows = []
    for name in outputs:
        kind, floor = name.split(":")
        i = int(floor) - 1
        if kind == "absolute-acceleration":
            rows.append(Ac[n + i, :])
        else:
            row = np.zeros(2 * n)
            row[i if kind == "displacement" else n + i] = 1.0
            rows.append(row)
    return np.array(rows)


def main():
    sigma = 1.0
    cases = []
    for name, (outputs, noise) in CASES.items():
        C = output_rows(outputs)
        R = np.diag(np.array(noise) ** 2)
        Q = E @ E.T * sigma**2
        case = {"name": name, "outputs": outputs, "noise_rms": noise}
        P = solve_discrete_are(A.T, C.T, Q, R)
        Sigma = C @ P @ C.T + R
        G = A @ P @ C.T
        res = A @ P @ A.T - P - G @ np.linalg.solve(Sigma, G.T) + Q
        rel = np.linalg.norm(res) / np.linalg.norm(P)
        gain = P @ C.T @ np.linalg.inv(Sigma)
        rho = max(abs(np.linalg.eigvals(A @ (np.eye(2 * n) - gain @ C))))
        print(f"{name}: relative DARE residual {rel:.2e}, |P - E E^T| / |P| = "
              f"{np.linalg.norm(P - Q) / np.linalg.norm(P):.2e}, rho(A (I - M C)) = {rho:.9f}")
        assert rel < 1e-10
        case["covariance"] = P.tolist()
        case["gain"] = gain.tolist()
        case["error_spectral_radius"] = rho
        cases.append(case)
    out = {
        "source": f"scipy {scipy.__version__}, numpy {np.__version__}: solve_discrete_are(A.T, C.T, E s^2 E.T, Rv)",
        "dt": dt,
        "ground_noise_rms": sigma,
        "cases": cases,
    }
    path = pathlib.Path(__file__).with_name("exact_sensor_vectors.json")
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
