#!/usr/bin/env python3
"""Writes the deterministic DARE benchmark inputs bench/data/dare_n{20,80,160}.json (committed)
and dare_n400.json (6 MB, so written to target/mpolc-bench/, or $MPOLC_BENCH_OUT, not committed).

Each file holds A (n×n), B (n×m), Q (n×n), R (m×m), row-major nested lists, read by both
`crates/mpolc-bench/benches/dare.rs` (mpolc_core::riccati::dare) and `bench/peers.py`
(scipy.linalg.solve_discrete_are), so the two solve the very same matrices.

The systems are random but stabilizable and detectable, with a few unstable modes:
  A = G / sqrt(n) with G standard normal, rescaled to spectral radius 1.05;
  B standard normal, m = max(1, n // 10) inputs for n ≤ 160 and m = 8 for n = 400 (issue 10)
  (generically controllable);
  Q = X Xᵀ / n + I (positive definite, so (Q, A) is observable);
  R = diag(uniform(0.5, 2)).
Generated with numpy's PCG64 generator, seed 20240605 + n; values are written with
repr() (17 significant digits, round-trip exact), so the JSON is the input, not numpy.

Run: python3 bench/make_dare_inputs.py [SIZE ...]   (numpy only; committed files stay below 2 MB)
"""
import json
import os
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
# n -> (inputs m, output directory): the large input goes where bench/peers.py writes.
SIZES = {
    20: (2, ROOT / "bench" / "data"),
    80: (8, ROOT / "bench" / "data"),
    160: (16, ROOT / "bench" / "data"),
    400: (8, pathlib.Path(os.environ.get("MPOLC_BENCH_OUT", ROOT / "target" / "mpolc-bench"))),
}
COMMITTED_MAX_BYTES = 2_000_000


def system(n: int, m: int):
    rng = np.random.Generator(np.random.PCG64(20240605 + n))
    a = rng.standard_normal((n, n)) / np.sqrt(n)
    a *= 1.05 / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    x = rng.standard_normal((n, n))
    q = x @ x.T / n + np.eye(n)
    q = 0.5 * (q + q.T)
    r = np.diag(rng.uniform(0.5, 2.0, m))
    return a, b, q, r


def main() -> int:
    # Sizes given on the command line (`bench/make_dare_inputs.py 400`, as bench/run.sh does)
    # write only those inputs; none writes all four.
    wanted = [int(arg) for arg in sys.argv[1:]] or list(SIZES)
    for n, (m, out) in ((n, SIZES[n]) for n in wanted):
        out.mkdir(parents=True, exist_ok=True)
        a, b, q, r = system(n, m)
        unstable = int(np.sum(np.abs(np.linalg.eigvals(a)) >= 1.0))
        doc = {
            "description": f"random stabilizable DARE input, n = {n}, m = {b.shape[1]}, "
            f"{unstable} eigenvalues of A with |lambda| >= 1; made by bench/make_dare_inputs.py",
            "seed": 20240605 + n,
            "n": n,
            "m": int(b.shape[1]),
            "A": a.tolist(),
            "B": b.tolist(),
            "Q": q.tolist(),
            "R": r.tolist(),
        }
        path = out / f"dare_n{n}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(doc, separators=(",", ":")) + "\n")
        tmp.replace(path)
        size = path.stat().st_size
        print(f"{path}: n={n} m={b.shape[1]} unstable={unstable} {size / 1e6:.2f} MB")
        if out.name == "data" and size >= COMMITTED_MAX_BYTES:
            print(f"{path}: larger than 2 MB", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
