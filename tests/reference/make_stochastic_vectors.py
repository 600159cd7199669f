#!/usr/bin/env python3
"""Reference vectors from SciPy for the stationary (Lyapunov) analysis of mpolc.

Purpose
    Writes tests/reference/stochastic_vectors.json, read by
    crates/mpolc-core/tests/all/lyapunov.rs and crates/mpolc-core/tests/all/stationary.rs:
      * "discrete_lyapunov": X = A X A' + Q by scipy.linalg.solve_discrete_lyapunov on
        random stable A (n = 2 ... 200, and one loop with spectral radius 0.9999);
      * "continuous_covariance": the stationary covariance P of the Table 1 structure
        driven by a Kanai-Tajimi (and a Clough-Penzien) ground filter,
        A P + P A' + W = 0, by scipy.linalg.solve_continuous_lyapunov.

    The random matrices are not stored: both sides draw them from SplitMix64 (the
    generator of mpolc_core::excitation::SplitMix64, re-implemented below), whose
    uniforms (top 53 bits times 2^-53) are exact doubles, so A = scale * (U - 0.5) is
    bit-identical in Python and Rust.  A is filled row by row, then C (n x 3) row by
    row from the same stream, and Q = C C'.  `scale` makes rho(A) the target; it is
    stored with full precision.  Stored per case: diag(X), X @ ones, ||X||_F, and all
    of X for n <= 20.  The script asserts that each solution satisfies its equation
    (relative residual < 1e-11).

Environment (the one that produced the committed JSON)
    Python 3.11.7, numpy 2.4.6, scipy 1.17.1 (/work/venv-ref)

Run, from the repository root:
    python tests/reference/make_stochastic_vectors.py
"""

import json
import math
import os
import platform

import numpy as np
import scipy
import scipy.linalg as sla

OUT = os.path.join("tests", "reference", "stochastic_vectors.json")
MASK = (1 << 64) - 1


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & MASK

    def next_u64(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def uniform(self):
        return (self.next_u64() >> 11) * (1.0 / (1 << 53))


def random_system(n, seed, rho):
    rng = SplitMix64(seed)
    r = np.array([[rng.uniform() - 0.5 for _ in range(n)] for _ in range(n)])
    c = np.array([[rng.uniform() - 0.5 for _ in range(3)] for _ in range(n)])
    scale = rho / max(abs(np.linalg.eigvals(r)))
    return scale, scale * r, c @ c.T


def discrete_cases():
    cases = []
    for n, seed, rho in [(2, 1, 0.5), (5, 2, 0.9), (20, 3, 0.95), (60, 4, 0.95), (200, 5, 0.95), (50, 6, 0.9999)]:
        scale, a, q = random_system(n, seed, rho)
        x = sla.solve_discrete_lyapunov(a, q)
        res = np.linalg.norm(a @ x @ a.T - x + q) / np.linalg.norm(x)
        assert res < 1e-11, (n, res)
        case = {
            "name": f"random_n{n}_rho{rho}",
            "n": n,
            "seed": seed,
            "scale": float(scale),
            "rho": float(max(abs(np.linalg.eigvals(a)))),
            "residual": float(res),
            "x_diag": np.diag(x).tolist(),
            "x_ones": (x @ np.ones(n)).tolist(),
            "x_fro": float(np.linalg.norm(x)),
        }
        if n <= 20:
            case["x"] = x.tolist()
        print(f"{case['name']:24} rho={case['rho']:.6f} residual={res:.2e} ||X||={case['x_fro']:.4e}")
        cases.append(case)
    return cases


def table1():
    k = np.array([[27417.0, -16416.0, 3691.0], [-16416.0, 30222.0, -16248.0], [3691.0, -16248.0, 13336.0]]) * 100
    c = np.array([[3.828, -0.573, 0.617], [-0.573, 4.569, -0.026], [0.617, -0.026, 4.375]]) * 100
    m = np.eye(3) * 981.0
    e1 = -981.0 * np.ones((3, 1))
    minv = np.linalg.inv(m)
    ac = np.block([[np.zeros((3, 3)), np.eye(3)], [-minv @ k, -minv @ c]])
    ec = np.vstack([np.zeros((3, 1)), minv @ e1])
    return ac, ec


def filter_matrices(wg, zg, cp):
    kt_out = [-wg * wg, -2 * zg * wg]
    if cp is None:
        f = np.array([[0, 1], [-wg * wg, -2 * zg * wg]], dtype=float)
        h = np.array([kt_out])
    else:
        wf, zf = cp
        f = np.array(
            [[0, 1, 0, 0], [-wg * wg, -2 * zg * wg, 0, 0], [0, 0, 0, 1], [kt_out[0], kt_out[1], -wf * wf, -2 * zf * wf]],
            dtype=float,
        )
        h = np.array([[kt_out[0], kt_out[1], -wf * wf, -2 * zf * wf]])
    g = np.zeros((f.shape[0], 1))
    g[1, 0] = 1.0
    return f, g, h


def continuous_cases():
    ac, ec = table1()
    cases = []
    for name, wg, zg, s0, cp in [("kanai_tajimi", 15.6, 0.6, 0.01, None), ("clough_penzien", 15.6, 0.6, 0.01, (1.5, 0.6))]:
        f, g, h = filter_matrices(wg, zg, cp)
        nf = f.shape[0]
        a = np.block([[ac, ec @ h], [np.zeros((nf, 6)), f]])
        gg = np.vstack([np.zeros((6, 1)), g])
        w = 2 * math.pi * s0 * (gg @ gg.T)
        p = sla.solve_continuous_lyapunov(a, -w)
        res = np.linalg.norm(a @ p + p @ a.T + w) / (np.linalg.norm(a) * np.linalg.norm(p))
        assert res < 1e-13, (name, res)
        print(f"{name:24} residual={res:.2e} rms top = {math.sqrt(p[2, 2]):.6e} m")
        cases.append(
            {
                "name": name,
                "omega_g": wg,
                "zeta_g": zg,
                "s0": s0,
                "clough_penzien": None if cp is None else {"omega_f": cp[0], "zeta_f": cp[1]},
                "a": a.tolist(),
                "p": p.tolist(),
                "residual": float(res),
            }
        )
    return cases


def main():
    doc = {
        "generator": {
            "script": "tests/reference/make_stochastic_vectors.py",
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "discrete_lyapunov": discrete_cases(),
        "continuous_covariance": continuous_cases(),
    }
    with open(OUT, "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
