#!/usr/bin/env python3
"""Reference test vectors from SciPy for the mpolc Rust engine.

Purpose
    Writes tests/reference/scipy_vectors.json, the reference values that the
    Rust tests compare against for
      * the matrix exponential              (scipy.linalg.expm),
      * ZOH discretisation                  (scipy.signal.cont2discrete, method='zoh'),
      * the discrete algebraic Riccati eq.  (scipy.linalg.solve_discrete_are).
    The output is deterministic: all random cases come from one generator
    numpy.random.default_rng(20261213), drawn in a fixed order, and floats are
    written with Python's shortest round-trip repr (full double precision).

    Besides writing the file, the script checks its own output:
      * every expm / ZOH result is compared against an independent
        scaling-and-squaring Taylor evaluation in 60-digit decimal arithmetic
        (run on the exact binary values of the inputs); the relative errors
        are printed and asserted small;
      * every DARE solution must satisfy
            ||A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q||_F / ||P||_F < 1e-10,
        and the closed loop A - BK must be Schur stable.

Environment (the one that produced the committed JSON)
    python3 -m venv /work/venvs/ref
    /work/venvs/ref/bin/pip install numpy==2.4.6 scipy==1.17.1
    (Python 3.11.7)

Run, from the repository root:
    python tests/reference/make_vectors.py

JSON layout
    {"generator": {...},
     "expm":          [{"name", "a", "expm"}],
     "cont2discrete": [{"name", "ac", "bc", "ec", "dt", "a", "b", "e"}],
     "dare":          [{"name", "a", "b", "q", "r", "p", "k"}]}
    Matrices are row-major nested lists.  For cont2discrete,
    e = A @ Ec * dt (impulse convention E = e^{Ac dt} Ec dt), where A is the
    discrete state matrix.  For dare, k = (R + B'PB)^-1 B'PA.
"""

import json
import math
import os
import platform
from decimal import Decimal, localcontext

import numpy as np
import scipy
import scipy.linalg as sla
import scipy.signal as ssig

SEED = 20261213
OUT = os.path.join("tests", "reference", "scipy_vectors.json")
HP_DIGITS = 60


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------

def mat(x):
    """numpy array -> row-major nested list of Python floats (2-D always)."""
    a = np.atleast_2d(np.asarray(x, dtype=float))
    assert a.ndim == 2
    assert np.all(np.isfinite(a)), "non-finite value in output"
    return [[float(v) for v in row] for row in a]


def rel_fro(x, ref):
    return float(np.linalg.norm(x - ref) / np.linalg.norm(ref))


def max_elem_rel(x, ref):
    """Largest |x - ref| / |ref| over entries with ref != 0 (0 entries: abs)."""
    d = np.abs(x - ref)
    r = np.abs(ref)
    out = np.where(r > 0, d / np.where(r > 0, r, 1.0), d)
    return float(out.max())


# --- independent high-precision matrix exponential (decimal arithmetic) ------

def _dmatmul(a, b):
    n, k, m = len(a), len(b), len(b[0])
    return [[sum((a[i][p] * b[p][j] for p in range(k)), Decimal(0))
             for j in range(m)] for i in range(n)]


def hp_expm(a):
    """expm of the exact binary values of `a`, in HP_DIGITS-digit decimal.

    Returns a float64 numpy array (see _hp_expm_decimal for the algorithm).
    """
    with localcontext() as ctx:
        ctx.prec = HP_DIGITS
        d = [[Decimal(float(v)) for v in row] for row in np.asarray(a, dtype=float)]
        e = _hp_expm_decimal(d)
        return np.array([[float(v) for v in row] for row in e])


def hp_zoh(ac, bc, ec, dt):
    """(A, B, e) of the ZOH discretisation via the HP exponential of
    [[Ac dt, Bc dt], [0, 0]]; e = A Ec dt evaluated in high precision too."""
    n, m = bc.shape
    with localcontext() as ctx:
        ctx.prec = HP_DIGITS
        ddt = Decimal(float(dt))
        # augmented matrix built in decimal from the exact input values
        aug = [[Decimal(0)] * (n + m) for _ in range(n + m)]
        for i in range(n):
            for j in range(n):
                aug[i][j] = Decimal(float(ac[i, j])) * ddt
            for j in range(m):
                aug[i][n + j] = Decimal(float(bc[i, j])) * ddt
        phi = _hp_expm_decimal(aug)
        ad = [row[:n] for row in phi[:n]]
        bd = [row[n:] for row in phi[:n]]
        ecd = [[Decimal(float(v)) for v in row] for row in ec]
        ed = [[v * ddt for v in row] for row in _dmatmul(ad, ecd)]
        f = lambda z: np.array([[float(v) for v in row] for row in z])
        return f(ad), f(bd), f(ed)


def _hp_expm_decimal(d):
    """Matrix exponential of a Decimal matrix (caller sets the precision).

    Scaling and squaring with a Taylor series: scale by 2^-s so the 1-norm
    is <= 1/4, sum the series until terms drop below 10^-(HP_DIGITS+5),
    then square s times.
    """
    n = len(d)
    norm1 = float(max(sum(abs(d[i][j]) for i in range(n)) for j in range(n)))
    s = 0 if norm1 <= 0.25 else int(math.ceil(math.log2(norm1 / 0.25)))
    scale = Decimal(2) ** s
    x = [[v / scale for v in row] for row in d]
    eye = [[Decimal(1) if i == j else Decimal(0) for j in range(n)]
           for i in range(n)]
    e = [row[:] for row in eye]
    t = [row[:] for row in eye]
    tol = Decimal(10) ** (-(HP_DIGITS + 5))
    for k in range(1, 400):
        t = _dmatmul(t, x)
        t = [[v / k for v in row] for row in t]
        e = [[e[i][j] + t[i][j] for j in range(n)] for i in range(n)]
        if max(abs(v) for row in t for v in row) < tol:
            break
    else:
        raise RuntimeError("Taylor series did not converge")
    for _ in range(s):
        e = _dmatmul(e, e)
    return e


# ----------------------------------------------------------------------------
# the model "chung_tendon_3" (SI units)
# ----------------------------------------------------------------------------

def chung_tendon_3():
    m = 981.0 * np.eye(3)
    k = 100.0 * np.array([[27417.0, -16416.0, 3691.0],
                          [-16416.0, 30222.0, -16248.0],
                          [3691.0, -16248.0, 13336.0]])
    c = 100.0 * np.array([[3.828, -0.573, 0.617],
                          [-0.573, 4.569, -0.026],
                          [0.617, -0.026, 4.375]])
    b1 = np.array([[4.0 * 372100.0 * math.cos(math.radians(36.0))], [0.0], [0.0]])
    e1 = np.array([[-981.0], [-981.0], [-981.0]])
    z3, i3 = np.zeros((3, 3)), np.eye(3)
    ac = np.block([[z3, i3],
                   [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    bc = np.vstack([np.zeros((3, 1)), np.linalg.solve(m, b1)])
    ec = np.vstack([np.zeros((3, 1)), np.linalg.solve(m, e1)])
    return dict(M=m, K=k, C=c, ac=ac, bc=bc, ec=ec)


def zoh(ac, bc, ec, dt):
    n, m = bc.shape
    ad, bd, _, _, _ = ssig.cont2discrete(
        (ac, bc, np.eye(n), np.zeros((n, m))), dt, method="zoh")
    e = ad @ ec * dt
    return ad, bd, e


# ----------------------------------------------------------------------------
# DARE helpers
# ----------------------------------------------------------------------------

def dare_gain(a, b, r, p):
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def dare_residual(a, b, q, r, p):
    res = (a.T @ p @ a - p
           - a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a) + q)
    return float(np.linalg.norm(res) / np.linalg.norm(p))


def assert_stabilizable(a, b, tol=1e-8):
    n = a.shape[0]
    for lam in np.linalg.eigvals(a):
        if abs(lam) >= 1.0 - 1e-12:
            h = np.hstack([a - lam * np.eye(n), b])
            smin = np.linalg.svd(h, compute_uv=False)[-1]
            assert smin > tol, f"mode {lam} not controllable (smin={smin})"


def spectral_radius(a):
    return float(np.max(np.abs(np.linalg.eigvals(a))))


# ----------------------------------------------------------------------------
# main
# ----------------------------------------------------------------------------

def main():
    rng = np.random.default_rng(SEED)
    model = chung_tendon_3()
    ac, bc, ec = model["ac"], model["bc"], model["ec"]

    # ------------------------------------------------------------------ expm
    expm_cases = []
    expm_cases.append(("scalar_1x1", np.array([[-2.5]])))
    expm_cases.append(("rotation_2x2", np.array([[0.0, 6.0], [-6.0, 0.0]])))
    expm_cases.append(("nilpotent_3x3", np.array([[0.0, 1.0, 2.0],
                                                  [0.0, 0.0, 3.0],
                                                  [0.0, 0.0, 0.0]])))
    g = rng.standard_normal((6, 6))
    expm_cases.append(("random_6x6_norm0.5", g * (0.5 / np.linalg.norm(g, 1))))
    g = rng.standard_normal((6, 6))
    expm_cases.append(("random_6x6_norm30", g * (30.0 / np.linalg.norm(g, 1))))
    # ill-scaled: diagonal similarity of a moderate matrix, so the entries span
    # about 1e-3 .. 1e3 while the eigenvalues (and e^A) stay moderate
    g = rng.standard_normal((4, 4))
    sexp = np.array([-1.5, -0.5, 0.5, 1.5])
    expm_cases.append(("illscaled_4x4",
                       g * 10.0 ** (sexp[:, None] - sexp[None, :])))
    expm_cases.append(("chung_tendon_3_ac_x0.01", ac * 0.01))
    expm_cases.append(("chung_tendon_3_ac_x1", ac * 1.0))

    expm_out = []
    print("expm (scipy vs 60-digit Taylor; rel. Frobenius / max elementwise rel.)")
    for name, a in expm_cases:
        ea = sla.expm(a)
        ref = hp_expm(a)
        rf, re_ = rel_fro(ea, ref), max_elem_rel(ea, ref)
        print(f"  {name:28s} |a|_1={np.linalg.norm(a, 1):10.4g}  "
              f"rel_fro={rf:.2e}  max_elem_rel={re_:.2e}")
        assert rf < 1e-11, (name, rf)
        expm_out.append({"name": name, "a": mat(a), "expm": mat(ea)})

    # ---------------------------------------------------------- cont2discrete
    c2d_cases = [
        ("chung_tendon_3_dt0.01", ac, bc, ec, 0.01),
        ("chung_tendon_3_dt0.001", ac, bc, ec, 0.001),
        ("chung_tendon_3_dt0.1", ac, bc, ec, 0.1),
        ("double_integrator_dt0.05",
         np.array([[0.0, 1.0], [0.0, 0.0]]),
         np.array([[0.0], [1.0]]),
         np.array([[0.0], [-1.0]]), 0.05),
    ]
    g = rng.standard_normal((6, 6))
    a_stable = g - (np.max(np.linalg.eigvals(g).real) + 0.5) * np.eye(6)
    b_r = rng.standard_normal((6, 2))
    e_r = rng.standard_normal((6, 1))
    assert np.max(np.linalg.eigvals(a_stable).real) < 0
    c2d_cases.append(("random_stable_6x6_m2_dt0.02", a_stable, b_r, e_r, 0.02))

    c2d_out = []
    print("cont2discrete zoh (scipy vs 60-digit; rel. Frobenius of A, B, e)")
    for name, a_c, b_c, e_c, dt in c2d_cases:
        ad, bd, ed = zoh(a_c, b_c, e_c, dt)
        ra, rb, reh = hp_zoh(a_c, b_c, e_c, dt)
        errs = (rel_fro(ad, ra), rel_fro(bd, rb), rel_fro(ed, reh))
        print(f"  {name:28s} " + "  ".join(f"{x:.2e}" for x in errs))
        assert max(errs) < 1e-11, (name, errs)
        c2d_out.append({"name": name, "ac": mat(a_c), "bc": mat(b_c),
                        "ec": mat(e_c), "dt": float(dt),
                        "a": mat(ad), "b": mat(bd), "e": mat(ed)})

    # ------------------------------------------------------------------- dare
    dare_cases = []

    a01, b01, _ = zoh(ac, bc, ec, 0.01)
    q_model = sla.block_diag(model["K"], model["M"])
    r_model = np.array([[4.0 * 372100.0]])
    dare_cases.append(("chung_tendon_3_dt0.01", a01, b01, q_model, r_model))

    # python-control documentation example; its published solution is
    # P = [[1704.70115441, -5616.08146714], [-5616.08146714, 19597.56408742]],
    # K = [-0.01270896, 2.00364254], which is reproduced by a22 = 38
    # (a22 = 3.8 gives a different P).
    qv = np.array([[10.0, -1.0]])
    dare_cases.append(("python_control_doc",
                       np.array([[4.0, 1.7], [0.9, 38.0]]),
                       np.array([[8.0], [21.0]]),
                       qv.T @ qv,
                       np.array([[3.0]])))

    for n, m in [(2, 1), (4, 2), (6, 3), (10, 2), (20, 3)]:
        g = rng.standard_normal((n, n))
        a = g * (1.1 / spectral_radius(g))
        b = rng.standard_normal((n, m))
        l = rng.standard_normal((n, max(1, n // 2)))
        q = l @ l.T + 1e-3 * np.eye(n)
        nr = rng.standard_normal((m, m))
        r = nr @ nr.T + 0.5 * np.eye(m)
        assert_stabilizable(a, b)
        dare_cases.append((f"random_n{n}_m{m}", a, b, q, r))

    # marginal: two undamped discrete oscillators (eigenvalues on the unit
    # circle), one input reaching both, Q only weights one coordinate of each
    th1, th2 = 0.3, 1.1
    rot = lambda t: np.array([[math.cos(t), math.sin(t)],
                              [-math.sin(t), math.cos(t)]])
    a_mg = sla.block_diag(rot(th1), rot(th2))
    b_mg = np.array([[0.0], [1.0], [0.0], [1.0]])
    q_mg = np.diag([1.0, 0.0, 1.0, 0.0])
    r_mg = np.array([[0.5]])
    assert_stabilizable(a_mg, b_mg)
    dare_cases.append(("marginal_rotation_4", a_mg, b_mg, q_mg, r_mg))

    # MOLC (z, u) augmented system at dt = 0.01
    n0, m0 = b01.shape
    a_x = np.block([[a01, b01], [np.zeros((m0, n0)), np.eye(m0)]])
    b_x = np.vstack([np.zeros((n0, m0)), np.eye(m0)])
    q_x = sla.block_diag(q_model, np.zeros((m0, m0)))
    dare_cases.append(("chung_tendon_3_molc_zu", a_x, b_x, q_x, r_model))

    dare_out = []
    print("dare (relative Riccati residual, closed-loop spectral radius)")
    for name, a, b, q, r in dare_cases:
        p = sla.solve_discrete_are(a, b, q, r)
        k = dare_gain(a, b, r, p)
        res = dare_residual(a, b, q, r, p)
        rho_ol = spectral_radius(a)
        rho_cl = spectral_radius(a - b @ k)
        n_unst = int(np.sum(np.abs(np.linalg.eigvals(a)) > 1.0 + 1e-12))
        print(f"  {name:28s} residual={res:.3e}  rho(A)={rho_ol:.6f}  "
              f"unstable={n_unst:2d}  rho(A-BK)={rho_cl:.6f}")
        assert res < 1e-10, (name, res)
        assert rho_cl < 1.0, (name, rho_cl)
        dare_out.append({"name": name, "a": mat(a), "b": mat(b), "q": mat(q),
                         "r": mat(r), "p": mat(p), "k": mat(k)})

    doc = {
        "generator": {
            "script": "tests/reference/make_vectors.py",
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "expm": expm_out,
        "cont2discrete": c2d_out,
        "dare": dare_out,
    }
    with open(OUT, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
        fh.write("\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
