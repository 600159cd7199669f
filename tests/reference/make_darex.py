#!/usr/bin/env python3
"""The real DAREX cases of SciPy's own DARE test, as reference vectors for mpolc.

Purpose
    SciPy tests `scipy.linalg.solve_discrete_are` on the discrete-time Riccati
    benchmark collection of Benner, Laub & Mehrmann ("A Collection of Benchmark
    Examples for the Numerical Solution of Algebraic Riccati Equations II:
    Discrete-Time Case", SPC 95_23, TU Chemnitz-Zwickau, 1995), plus four cases
    of its own: `scipy/linalg/tests/test_solvers.py`, class
    `TestSolveDiscreteAre`, attributes `cases` (19 tuples (a, b, q, r,
    knownfailure)) and `max_tol` (the absolute tolerance per case).  This script
    imports that class from the installed SciPy (no copy of the data lives
    here), keeps the 16 cases whose a, b, q, r are all real, and writes
    tests/reference/darex_vectors.json for crates/mpolc-core/tests/all/darex.rs.

    For every case it stores SciPy's solution X and both residual measures:
      * `scipy_max_abs_residual`: max |res_ij| of
            res = AᵀXA − X + Q − AᵀXB (R + BᵀXB)⁻¹ BᵀXA,
        the quantity SciPy's test compares with `max_tol` (assert_allclose with
        atol = max_tol, rtol irrelevant against zero);
      * `scipy_relative_residual`: ‖res‖_F / ‖X‖_F (the measure of
        mpolc_core::riccati::residual).
    Cases SciPy cannot solve (R singular, Q indefinite: outside mpolc's domain)
    are still solved here, since SciPy's Schur method does not need R > 0.

Run, from the repository root (SciPy with its tests installed, and pytest,
which test_solvers.py imports):
    /work/venv-ref/bin/python tests/reference/make_darex.py

JSON layout
    {"generator": {"script", "python", "numpy", "scipy", "source"},
     "cases": [{"index", "label", "n", "m", "a", "b", "q", "r", "x",
                "max_tol", "scipy_max_abs_residual", "scipy_relative_residual"}]}
    `index` is the position in SciPy's `cases` (and `max_tol`); `label` is the
    "TEST CASE j : ..." comment of the SciPy source; matrices are row-major
    nested lists written with Python's shortest round-trip repr.
"""

import inspect
import json
import os
import platform
import re
import sys

import numpy as np
import scipy
import scipy.linalg as sla
from scipy.linalg.tests.test_solvers import TestSolveDiscreteAre

OUT = os.path.join("tests", "reference", "darex_vectors.json")


def residual(a, b, q, r, x):
    """SciPy's test residual, term by term as in test_solve_discrete_are."""
    bh = b.conj().T
    xa, xb = x @ a, x @ b
    res = a.conj().T @ xa - x + q
    res -= a.conj().T @ xb @ (sla.solve(r + bh @ xb, bh) @ xa)
    return res


def labels():
    """index -> text of the "# TEST CASE j : ..." comments in SciPy's source."""
    source = inspect.getsource(TestSolveDiscreteAre)
    return {int(j): text.strip() for j, text in re.findall(r"#\s*TEST CASE\s+(\d+)\s*:\s*(.*)", source)}


def rows(m):
    return [[float(v) for v in row] for row in np.asarray(m, dtype=float)]


def main() -> int:
    names = labels()
    cases = []
    for index, (a, b, q, r, knownfailure) in enumerate(TestSolveDiscreteAre.cases):
        if not all(np.isrealobj(m) for m in (a, b, q, r)):
            continue
        a, b, q, r = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (a, b, q, r))
        x = sla.solve_discrete_are(a, b, q, r)
        res = residual(a, b, q, r, x)
        tol = float(TestSolveDiscreteAre.max_tol[index])
        max_abs = float(np.max(np.abs(res)))
        rel = float(np.linalg.norm(res) / np.linalg.norm(x))
        status = "ok" if max_abs <= tol else "FAILS SciPy's own tolerance here"
        print(f"case {index:2d} n={a.shape[0]:3d} m={b.shape[1]} max|res|={max_abs:.3e} tol={tol:.1e} "
              f"rel={rel:.3e} {status}  ({names.get(index, '?')}; knownfailure={knownfailure})")
        cases.append({
            "index": index,
            "label": names.get(index, ""),
            "n": a.shape[0],
            "m": b.shape[1],
            "a": rows(a), "b": rows(b), "q": rows(q), "r": rows(r), "x": rows(x),
            "max_tol": tol,
            "scipy_max_abs_residual": max_abs,
            "scipy_relative_residual": rel,
        })
    doc = {
        "generator": {
            "script": "tests/reference/make_darex.py",
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "source": "scipy/linalg/tests/test_solvers.py::TestSolveDiscreteAre.cases, max_tol",
        },
        "cases": cases,
    }
    tmp = OUT + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
        f.write("\n")
    os.replace(tmp, OUT)
    print(f"{OUT}: {len(cases)} real cases, SciPy {scipy.__version__}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
