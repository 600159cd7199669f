#!/usr/bin/env python3
"""Writes BENCHMARKS.md from what one run of `bash bench/run.sh` produced (Python stdlib only).

Reads, under $CARGO_TARGET_DIR (default target/):
  * mpolc-bench/run.json: written by bench/run.sh when it starts (start time, load average,
    --quick, --no-scaling);
  * criterion/**/new/{benchmark,estimates}.json: criterion's mean of each bench, only those
    written since the run started;
  * mpolc-bench/peers.json (bench/peers.py), mpolc-bench/throughput.json (bench/peers.py
    --throughput), mpolc-bench/scaling.json (bench/scaling.py), mpolc-bench/export.json
    (the exported C controller's budget, written by the step bench) and mpolc-bench/built.json
    (the FLOPs per step of the loops of the built bench).
Adds the machine (lscpu, /proc/meminfo, /etc/os-release, rustc, Cargo.lock) and the load
average now, and replaces BENCHMARKS.md atomically (a temporary file, then a rename).
Every figure in the file comes from these files; a missing one leaves its table out, saying so.

Run: bash bench/run.sh (which calls this at its end), or alone after such a run:
    python3 bench/report.py [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import datetime
import glob
import json
import os
import pathlib
import platform
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
OUT = pathlib.Path(os.environ.get("MPOLC_BENCH_OUT", TARGET / "mpolc-bench"))


# --------------------------------------------------------------------------- inputs


def load_json(path: pathlib.Path, since: float) -> dict | None:
    """The JSON document at path, or None when it is missing or older than the run."""
    if not path.exists() or path.stat().st_mtime < since:
        return None
    return json.loads(path.read_text())


def criterion_means(since: float) -> dict[str, float]:
    """criterion full id → mean (s), for the benches written since the run started."""
    out = {}
    for meta_path in glob.glob(str(TARGET / "criterion/**/new/benchmark.json"), recursive=True):
        folder = pathlib.Path(meta_path).parent
        estimates = folder / "estimates.json"
        if not estimates.exists() or estimates.stat().st_mtime < since:
            continue
        full_id = json.loads(pathlib.Path(meta_path).read_text())["full_id"]
        out[full_id] = json.loads(estimates.read_text())["mean"]["point_estimate"] * 1e-9
    return out


def command(*cmd: str) -> str:
    try:
        return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return ""


def lock_version(crate: str) -> str:
    """The version of `crate` in Cargo.lock (the first entry of that name)."""
    text = (ROOT / "Cargo.lock").read_text()
    match = re.search(rf'name = "{re.escape(crate)}"\nversion = "([^"]+)"', text)
    return match.group(1) if match else "?"


def machine() -> dict:
    lscpu = dict(
        (key.strip(), value.strip())
        for key, _, value in (line.partition(":") for line in command("lscpu").splitlines())
    )
    mem_kib = next((int(line.split()[1]) for line in open("/proc/meminfo") if line.startswith("MemTotal:")), 0)
    os_name = platform.platform()
    if pathlib.Path("/etc/os-release").exists():
        release = dict(
            line.split("=", 1) for line in pathlib.Path("/etc/os-release").read_text().splitlines() if "=" in line
        )
        os_name = f"{release.get('PRETTY_NAME', '?').strip(chr(34))}, Linux {platform.release()}"
    return {
        "cpu": lscpu.get("Model name", platform.processor() or "?"),
        "hypervisor": lscpu.get("Hypervisor vendor"),
        "cores": os.cpu_count(),
        "threads_per_core": lscpu.get("Thread(s) per core"),
        "memory_gib": mem_kib / 2**20,
        "os": os_name,
        "rustc": command("rustc", "--version") or "?",
    }


# --------------------------------------------------------------------------- formatting


def t(seconds: float | None) -> str:
    """A time with 3 significant digits in the unit that suits it."""
    if seconds is None:
        return "—"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if abs(seconds) >= scale or unit == "ns":
            return f"{seconds / scale:.3g} {unit}"
    return "—"


def ratio(peer: float | None, ours: float | None) -> str:
    if not peer or not ours:
        return "—"
    r = peer / ours
    return f"{r:.0f}×" if r >= 100 else f"{r:.3g}×"


def sci(x: float | None) -> str:
    return "—" if x is None else f"{x:.1e}"


def rate(x: float | None) -> str:
    """Steps per second as 1.23·10⁶."""
    if x is None:
        return "—"
    exponent = len(str(int(x))) - 1
    sup = str(exponent).translate(str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹"))
    return f"{x / 10**exponent:.2f}·10{sup} steps/s"


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def law_name(law_id: str) -> str:
    """`molc_predictive_trapezoid_L30` → `MPOLC trapezoid, L = 30` (the paper's names)."""
    alg, _, rest = law_id.partition("_")
    kind, _, delay = rest.rpartition("_L")
    if kind.startswith("predictive_"):
        name = {"olc": "POLC", "molc": "MPOLC"}[alg] + " " + kind.removeprefix("predictive_").replace("zoh", "ZOH")
    else:
        name = f"{alg.upper()} {kind}"
    return f"{name}, L = {delay}"


def law_order(law_id: str):
    alg, _, rest = law_id.partition("_")
    kinds = ["ideal", "delayed", "predictive_trapezoid", "predictive_zoh"]
    kind = rest.rpartition("_L")[0]
    return (alg != "olc", kinds.index(kind) if kind in kinds else len(kinds), law_id)


def group(crit: dict[str, float], prefix: str) -> dict[str, float]:
    """{id after `prefix/`: mean} for one criterion group."""
    return {fid[len(prefix) + 1 :]: v for fid, v in crit.items() if fid.startswith(prefix + "/")}


def by_number(entries: dict[str, float]) -> list[tuple[int, float]]:
    return sorted((int(k), v) for k, v in entries.items() if k.isdigit())


# --------------------------------------------------------------------------- sections


def header(run: dict, peers: dict | None, info: dict, load_after: tuple, finished: float) -> list[str]:
    started = datetime.datetime.fromtimestamp(run["started"], datetime.timezone.utc)
    ended = datetime.datetime.fromtimestamp(finished, datetime.timezone.utc)
    minutes = (finished - run["started"]) / 60
    commit = run.get("commit") or command("git", "rev-parse", "--short", "HEAD") or "?"
    dirty = run["dirty"] if "dirty" in run else command("git", "status", "--porcelain", "--untracked-files=no", "--", "crates", "Cargo.lock")
    lines = [
        "# Benchmarks",
        "",
        "Today's figures only, from one run of the command below; `bench/report.py` writes this file",
        "from that run's output. Do not edit it: rerun the command. Earlier figures are in git",
        "(`git log -p BENCHMARKS.md`).",
        "",
        "```sh",
        "bash bench/run.sh            # everything: build, criterion, the Python peers, tall buildings, then this file",
        "bash bench/run.sh --quick    # shorter runs, for checking the scripts; the file then says so",
        "```",
        "",
    ]
    if run.get("quick"):
        lines += [
            "> **Quick run** (`bash bench/run.sh --quick`: criterion "
            f"`{run.get('criterion_args') or '--quick'}`, fewer repetitions of the peers): these figures",
            "> check that the command works; they are not the ones to quote.",
            "",
        ]
    lines += [
        f"Run of {started:%Y-%m-%d %H:%M}–{ended:%H:%M} UTC ({minutes:.0f} min), commit {commit}"
        + (" with uncommitted changes to the sources." if dirty else "."),
        "",
        "## Machine",
        "",
    ]
    versions = (peers or {}).get("versions", {})
    blas = "; ".join(
        f"{b.get('internal_api')} {b.get('version')}, kernel {b.get('architecture')}, {b.get('num_threads')} threads"
        for b in (peers or {}).get("blas", [])
    )
    cpu = info["cpu"] + (f" ({info['hypervisor']} guest)" if info["hypervisor"] else "")
    python = ", ".join(
        f"{name} {versions[key]}"
        for name, key in (("numpy", "numpy"), ("SciPy", "scipy"), ("python-control", "control"), ("Slycot", "slycot"))
        if versions.get(key)
    )
    load = run.get("load_before") or []
    rows = [
        ["CPU", cpu],
        ["cores", f"{info['cores']} ({info['threads_per_core']} thread(s) per core)"],
        ["memory", f"{info['memory_gib']:.1f} GiB"],
        ["OS", info["os"]],
        ["Rust", f"{info['rustc']}; criterion {lock_version('criterion')}, nalgebra {lock_version('nalgebra')}, "
                 f"faer {lock_version('faer')}"],
        ["Python (peers)", f"{versions.get('python', '?')}; {python or 'no peer run'}"],
        ["BLAS of the peers", blas or "—"],
        ["load average (1, 5, 15 min)", "before " + " ".join(f"{x:.2f}" for x in load)
         + ", after " + " ".join(f"{x:.2f}" for x in load_after)],
    ]
    lines += table(["", "this run"], rows)
    lines += [
        "How to read the tables:",
        "",
        "* ratio = peer time / mpolc time, both from this run (above 1: mpolc is faster).",
        "* mpolc's Rust figures are criterion means (`target/criterion/**/new/estimates.json`); the peers' and"
        " the commands' are medians of wall times"
        + (f" over {peers['repetitions']} repetitions or more." if peers and "repetitions" in peers else "."),
        "* A load average above the number of cores means other processes shared the machine: all figures"
        " grow, ratios measured side by side less so.",
        "* The peers run with `OPENBLAS_CORETYPE` and `OPENBLAS_L2_SIZE` unset, so OpenBLAS picks its kernel"
        " for this CPU (the BLAS line above).",
    ]
    if peers:
        checks = []
        numpy_loop = peers.get("numpy_mpolc", {})
        if numpy_loop.get("rms_top_m_cli"):
            cli = numpy_loop["rms_top_m_cli"]
            worst = max(abs(numpy_loop["rms_top_m_naive"] - cli), abs(numpy_loop["rms_top_m_vectorised"] - cli)) / cli
            checks.append(f"the numpy loops' RMS top-floor displacement matches `mpolc run` to {sci(worst)}")
        pc = peers.get("python_control", {})
        if pc.get("rms_top_m_cli"):
            checks.append(f"python-control's to {sci(abs(pc['rms_top_m'] - pc['rms_top_m_cli']) / pc['rms_top_m_cli'])}")
        gains = peers.get("scipy_vs_cli_gains_max_rel_diff")
        if gains:
            checks.append(f"SciPy's gains and matrices match `mpolc gains` to {sci(max(gains.values()))}")
        if checks:
            lines.append("* Same computation, checked in this run before timing (relative): " + "; ".join(checks) + ".")
    lines += [
        "* Every figure: `target/mpolc-bench/{peers,throughput,scaling}.json` and `target/criterion/`.",
        "",
    ]
    return lines


def step_section(crit: dict, peers: dict | None) -> list[str]:
    dynamic, fixed = group(crit, "step_table1"), group(crit, "step_table1_fixed")
    lines = [
        "## 1. Step cost per law",
        "",
        "One closed-loop step on the Table 1 structure (6 states, 1 actuator, El Centro 1940 at 0.01 s):"
        " `Controller::step` then the plant update (criterion `step_table1*`).",
        "",
    ]
    if not dynamic and not fixed:
        return lines + ["Not measured in this run.", ""]
    rows = [
        [law_name(law), t(fixed.get(law)), t(dynamic.get(law))]
        for law in sorted(set(dynamic) | set(fixed), key=law_order)
    ]
    plant = crit.get("reference_table1/plant_update_only")
    if plant is not None:
        rows.append(["plant update alone (u = 0), for reference", "—", t(plant)])
    lines += table(["law", "fixed size `Controller<Const<6>, Const<1>>`", "dynamic `Controller`"], rows)

    lines += [
        "The same loop in Python, as a researcher would write it, on the same record: numpy/SciPy MPOLC"
        " (Eq. 45 term by term, and its L terms stacked in one product) and python-control's"
        " `forced_response` on the ideal OLC loop; per step.",
        "",
    ]
    if not peers:
        return lines + ["The peers did not run.", ""]
    numpy_loop, pc = peers.get("numpy_mpolc", {}), peers.get("python_control", {})
    mpolc_id, olc_id = "molc_predictive_trapezoid_L30", "olc_ideal_L0"
    rows = []
    for what, peer_s, law in (
        ("numpy/SciPy MPOLC, Eq. 45 term by term", numpy_loop.get("naive_per_step_s"), mpolc_id),
        ("numpy/SciPy MPOLC, stacked", numpy_loop.get("vectorised_per_step_s"), mpolc_id),
        ("python-control `forced_response`, ideal OLC", pc.get("per_step_s"), olc_id),
    ):
        rows.append([what, t(peer_s), law_name(law), t(fixed.get(law)), ratio(peer_s, fixed.get(law)),
                     t(dynamic.get(law)), ratio(peer_s, dynamic.get(law))])
    lines += table(["peer", "peer", "mpolc law", "mpolc fixed", "ratio", "mpolc dynamic", "ratio"], rows)
    return lines


def delay_section(crit: dict) -> list[str]:
    dynamic = dict(by_number(group(crit, "step_mpolc_trapezoid_vs_L")))
    fixed = dict(by_number(group(crit, "step_fixed_mpolc_trapezoid_vs_L")))
    lines = [
        "## 2. Flat in the delay",
        "",
        "The MPOLC trapezoid step on Table 1 against the delay L (criterion `step*_mpolc_trapezoid_vs_L`):"
        " the predictor's sum over the L pending forces is a running state. No peer: the Python loops"
        " above are timed at L = 30 only.",
        "",
    ]
    if not dynamic and not fixed:
        return lines + ["Not measured in this run.", ""]
    delays = sorted(set(dynamic) | set(fixed))
    first = delays[0]

    def rel(values, delay):
        return "—" if delay not in values or first not in values else f"{values[delay] / values[first]:.2f}"

    rows = [[str(d), t(fixed.get(d)), rel(fixed, d), t(dynamic.get(d)), rel(dynamic, d)] for d in delays]
    return lines + table(["L", "fixed size", f"/ L = {first}", "dynamic", f"/ L = {first}"], rows)


def setup_section(crit: dict, peers: dict | None) -> list[str]:
    lines = [
        "## 3. Setup: discretisation and gains",
        "",
        "The offline design: state space, ZOH discretisation, OLC and MOLC gains (two DAREs), against"
        " SciPy doing the same for Table 1 (`expm`, two `solve_discrete_are`, K₂).",
        "",
    ]
    ours = crit.get("setup_table1/state_space_discretize_olc_molc")
    peer = (peers or {}).get("numpy_mpolc", {}).get("setup_s")
    big = crit.get("setup_shear100/discretize_olc_molc")
    if ours is None and peer is None and big is None:
        return lines + ["Not measured in this run.", ""]
    rows = [["Table 1 (6 states, 1 actuator)", t(ours), t(peer), ratio(peer, ours)]]
    if big is not None:
        rows.append(["100-storey shear building of the `dare` bench (200 states, 2 actuators)", t(big), "—", "—"])
    return lines + table(["structure", "mpolc", "SciPy", "ratio"], rows)


def dare_section(crit: dict, peers: dict | None) -> list[str]:
    lines = [
        "## 4. DARE against SciPy",
        "",
        "`riccati::dare` (criterion `dare/<n>`) against `scipy.linalg.solve_discrete_are` on the same random"
        " stabilizable inputs (`bench/make_dare_inputs.py`); residual ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖_F"
        " / ‖P‖_F computed by one formula (numpy) for both solutions.",
        "",
    ]
    dare = (peers or {}).get("dare", {})
    ours = dict(by_number(group(crit, "dare")))
    sizes = sorted(set(ours) | {int(n) for n in dare})
    if not sizes:
        return lines + ["Not measured in this run.", ""]
    rows = []
    for n in sizes:
        e = dare.get(str(n)) or dare.get(n) or {}
        rows.append([
            f"{n} ({e.get('m', '?')})", t(ours.get(n)), t(e.get("scipy_s")), ratio(e.get("scipy_s"), ours.get(n)),
            t(e.get("scipy_1thread_s")), ratio(e.get("scipy_1thread_s"), ours.get(n)),
            sci(e.get("rust_residual_numpy")), sci(e.get("scipy_residual")), sci(e.get("p_rel_diff")),
        ])
    return lines + table(
        ["n (m)", "mpolc", "SciPy", "ratio", "SciPy, 1 BLAS thread", "ratio", "residual mpolc", "residual SciPy",
         "‖P − P_SciPy‖/‖P‖"],
        rows,
    )


def jobs_section(peers: dict | None, throughput: dict | None) -> list[str]:
    lines = [
        "## 5. Whole jobs",
        "",
        "Release CLI, wall time of the process. No peer runs these jobs.",
        "",
    ]
    rows = []
    cli = (peers or {}).get("cli_paper_json")
    if cli:
        rows.append([f"`mpolc run configs/paper.toml --format json` (median of {cli['runs']})", t(cli["median_s"])])
    if throughput:
        for threads in (1, 2):
            best = throughput.get(f"sweep_steps_per_s_{threads}_threads_best")
            # the sweep's own stderr line: "<runs> runs, <steps> plant steps in … s on … threads: …"
            size = throughput.get(f"sweep_stderr_{threads}_threads", "").split(" in ")[0]
            if best is not None:
                rows.append([f"`mpolc sweep configs/sweep.toml` ({size}), `RAYON_NUM_THREADS={threads}` (best run)",
                             rate(best)])
    if not rows:
        return lines + ["Not measured in this run.", ""]
    return lines + table(["job", "mpolc"], rows)


def throughput_section(crit: dict, peers: dict | None, throughput: dict | None) -> list[str]:
    lines = [
        "## 6. Throughput of the user paths",
        "",
        "Per step, Table 1, MPOLC trapezoid L = 30: the Rust loop behind them all (`simulate::run`, criterion"
        " `simulate_run_table1_1e6`, a 10⁶-step record), and from Python the wheel built from these sources"
        " (`mpolc.simulate`, `mpolc.simulate_many`, `Controller.step` in a Python loop) and `mpolc run`;"
        " ratio against the stacked numpy/SciPy MPOLC loop of section 1.",
        "",
    ]
    peer = (peers or {}).get("numpy_mpolc", {}).get("vectorised_per_step_s")
    rows = []
    for name in sorted({fid.split("/")[0] for fid in crit if fid.startswith("simulate_run_")}):
        # one criterion iteration is a whole run over the record whose length ends the group's
        # name (`simulate_run_table1_1e6`)
        steps = float(name.rsplit("_", 1)[1])
        runs = group(crit, name)
        for case, label in (("mpolc_trapezoid_L30", "`simulate::run`, controlled"),
                            ("uncontrolled", "`simulate::run`, uncontrolled")):
            if case in runs:
                per = runs[case] / steps
                rows.append([label, t(per), ratio(peer, per) if case != "uncontrolled" else "—"])
    if throughput:
        ns = lambda key: None if throughput.get(key) is None else throughput[key] * 1e-9  # noqa: E731
        for key, label, mpolc_law in (
            ("simulate_controlled_ns_per_step", "`mpolc.simulate`, controlled run", True),
            ("simulate_uncontrolled_ns_per_step", "`mpolc.simulate`, uncontrolled run", False),
            ("simulate_keep_history_ns_per_controlled_step", "`mpolc.simulate`, both runs, `keep_history=True`", True),
            ("simulate_many_ns_per_step_wall",
             f"`mpolc.simulate_many`, 3 records × 8 controllers, {throughput.get('simulate_many_threads', '?')} threads (wall)",
             False),
            ("run_ns_per_controlled_step_including_read", "`mpolc run`, one law, 10⁶-step record, with reading it", True),
            ("record_read_ns_per_sample", "reading that record (`mpolc.read_record`), per sample", False),
        ):
            if ns(key) is not None:
                rows.append([label, t(ns(key)), ratio(peer, ns(key)) if mpolc_law else "—"])
    wheel = (peers or {}).get("wheel")
    if wheel:
        for key, label in (
            ("controller_step_only_per_step_s", "`Controller.step` in a Python loop, fixed z (El Centro)"),
            ("controller_step_numpy_plant_per_step_s", "`Controller.step` + numpy plant update in a Python loop"),
            ("simulate_per_step_s", "`mpolc.simulate` on El Centro (both runs and metrics), per record step"),
        ):
            rows.append([label, t(wheel.get(key)), ratio(peer, wheel.get(key))])
    if not rows:
        return lines + ["Not measured in this run.", ""]
    lines += table(["path", "mpolc per step", "ratio (numpy loop " + t(peer) + " per step)"], rows)
    if not throughput:
        lines += ["The Python paths were not timed: the `mpolc` wheel did not import in the peer venv.", ""]
    return lines


def scaling_section(crit: dict, scaling: dict | None, run: dict) -> list[str]:
    lines = [
        "## 7. Scaling with the number of storeys",
        "",
        "The step and the setup on generated n-storey shear buildings (1 actuator, MPOLC trapezoid L = 10,"
        " dynamic; criterion `step_shear_mpolc_trapezoid_L10`, `setup_shear`). No peer.",
        "",
    ]
    step = dict(by_number(group(crit, "step_shear_mpolc_trapezoid_L10")))
    setup = dict(by_number(group(crit, "setup_shear")))
    if step or setup:
        rows = [
            [str(n), str(2 * n), t(step.get(n)), t(step[n] / (2 * n) ** 2) if n in step else "—", t(setup.get(n))]
            for n in sorted(set(step) | set(setup))
        ]
        lines += table(["storeys", "states", "step", "step / (2n)²", "setup"], rows)
    else:
        lines += ["Not measured in this run.", ""]

    lines += [
        "Tall buildings (`bench/scaling.py`: the buildings of `configs/tall50.toml` with n storeys, every law of"
        " that file, El Centro): the release CLI's wall time and peak memory (GNU time, one run), and one MPOLC L = 30"
        " loop's frequency response, 2001 points, `mpolc.frequency_response` against python-control + Slycot"
        " on `Controller.closed_loop(model)`'s matrices (same |H| checked first; median ratio of rounds run"
        " in alternation).",
        "",
    ]
    if not scaling:
        reason = "`--no-scaling`" if not run.get("scaling", True) else "no `target/mpolc-bench/scaling.json` from this run"
        return lines + [f"Not measured in this run ({reason}).", ""]
    rows = []
    stability_flag = "stability"
    for row in scaling["rows"]:
        cells = [f"{row['storeys']} ({2 * row['storeys']})"]
        for name in ("run", "frf", "stability", "true-delay"):
            m = row.get(name)
            cells.append("—" if not m else f"{t(m['wall_s'])}, {m['peak_rss_mib']:.0f} MiB")
        p = row.get("python_frf")
        if p:
            cells += [str(p["states"]), t(p["mpolc_frequency_response_s"]), t(p["mpolc_frequency_response_1_point_s"]),
                      t(p["peer_frequency_response_s"]), f"{p['ratio_peer_over_mpolc']:.3g}×"]
        else:
            cells += ["—"] * 5
        rows.append(cells)
    max_delay = scaling.get("max_delay")
    if max_delay is not None:
        stability_flag = f"stability --max-delay {max_delay}"
    lines += table(
        ["storeys (states)", "`mpolc run`", "`mpolc frf`", f"`mpolc {stability_flag}`",
         "`mpolc stability --true-delay 0ms:199ms:1ms` (200 true delays × every law)", "loop states",
         "`mpolc.frequency_response`", "of it: 1 point", "python-control + Slycot", "ratio"],
        rows,
    )
    peer = next((r["python_frf"]["peer"] for r in scaling["rows"] if r.get("python_frf")), None)
    if peer:
        lines += [f"Peer: {peer}. All commands with `--format json`.", ""]
    return lines


def fresh_clone_section(setup: dict | None) -> list[str]:
    lines = [
        "## 9. Set-up of a fresh clone",
        "",
        "The README's two commands and `pip install .`, back to back on a new clone (empty `target/`; the"
        " machine's cargo, uv and pip download caches), each timed by `bench/setup.sh`"
        " (`bash bench/run.sh --setup`). The three share one cargo profile, so each builds only what the"
        " one before it did not.",
        "",
    ]
    if not setup:
        return lines + ["Not measured in this run (`bash bench/run.sh --setup`).", ""]
    total = setup["main_job_s"] + setup["tests_s"] + setup["pip_install_s"]
    rows = [
        ["main job: `cargo run --release -- run configs/paper.toml`", f"{setup['main_job_s']:.0f} s"],
        ["then the test command: `bash scripts/test.sh`", f"{setup['tests_s']:.0f} s"],
        ["then `pip install .` (new venv)", f"{setup['pip_install_s']:.0f} s"],
        ["all three", f"{total:.0f} s"],
    ]
    lines += table(["step", "wall time"], rows)
    lines += [f"Commit {setup['commit']}; load average (1 min) {setup['load_before']} before, {setup['load_after']} after.", ""]
    return lines


def kernels_section(crit: dict) -> list[str]:
    lines = [
        "## 8. Dense kernels by library",
        "",
        "The measurement behind the size thresholds in `linalg` (criterion `crossover`, `spectral_radius`):"
        " the same operation on n×n seeded random matrices by nalgebra, faer and mpolc's own Schur"
        " eigenvalues. No Python peer.",
        "",
    ]
    cross = group(crit, "crossover")
    if not cross:
        return lines + ["Not measured in this run.", ""]
    columns = sorted({k.split("/")[0] for k in cross})
    sizes = sorted({int(k.split("/")[1]) for k in cross})
    rows = [[str(n)] + [t(cross.get(f"{c}/{n}")) for c in columns] for n in sizes]
    lines += table(["n"] + [f"`{c}`" for c in columns], rows)
    radius = by_number(group(crit, "spectral_radius"))
    if radius:
        lines += table(["n", "`linalg::spectral_radius`"], [[str(n), t(v)] for n, v in radius])
    return lines


# Cortex-M4F estimate: cycles per counted FLOP (an assumption, not a measurement: the
# single-precision FPU adds and multiplies in 1 cycle each, and each product term of the
# step's gemv also loads a matrix entry, multiplies by alpha and loads and stores y).
M4F_CYCLES_PER_FLOP = 3.0
M4F_HZ = 100e6


def export_section(export: dict | None) -> list[str]:
    lines = [
        "## 10. The exported C controller: budget",
        "",
        "`mpolc export` / `Controller.export_c` of POLC and MPOLC (trapezoid) and of the compensations run as LTI"
        " laws (OLC with each, MOLC with the Smith predictor; with the measured state) on the n-storey shear"
        " buildings of §7 (1 actuator): FLOPs per step and bytes of constants and state (`Controller::c_source`, double and"
        " single precision), and the host's ns per step of the exported double step compiled with `cc`"
        " beside `Controller::step` (Rust) on dynamic matrices and, for the 3-storey rows, on fixed-size ones"
        " (`Controller::fixed`: the allocation-free kernel a real-time target runs; the larger buildings have"
        " no fixed-size instantiation in the bench), timed in the same process over the same 4096 closed-loop"
        " states (best of 5; step bench, `bench_export`). The C step and the fixed-size one are compiled for the"
        " baseline x86-64 instruction set; the dynamic step dispatches once a step to the machine's (AVX2 here)."
        " The rows that read accelerometers (one per floor and one on the ground) export the same laws with their"
        " Kalman filter in front (`EstimatedController::c_source`, `mpolc_step(state, y, u_out)`), timed beside"
        " `EstimatedController::step` (and `EstimatedController::fixed`) over 4096 readings of the loop as"
        " built (`hardware_run::run`, seeded sensor noise), or over those before a state passed 10³ where that"
        " loop diverges (the row says so).",
        "",
    ]
    if not export:
        return lines + ["Not measured in this run (no `target/mpolc-bench/export.json`).", ""]
    rows = []
    for r in export["rows"]:
        m4f_us = r["flops_per_step"] * M4F_CYCLES_PER_FLOP / M4F_HZ * 1e6
        sensors = r.get("sensors")
        rows.append([
            r["law"], str(r["storeys"]), str(r["delay_steps"]),
            "full state" if sensors is None else f"{sensors} accelerometers, Kalman filter"
            + (f" (the loop diverged: timed over its first {r['diverged_after']} steps)" if "diverged_after" in r else ""),
            f"{r['flops_per_step']:,}",
            f"{r['constant_bytes_double']:,} / {r['constant_bytes_single']:,}",
            f"{r['state_bytes_double']:,} / {r['state_bytes_single']:,}",
            f"{r['c_ns_per_step']:.0f} ns", f"{r['rust_ns_per_step']:.0f} ns",
            "—" if r.get("rust_fixed_ns_per_step") is None else f"{r['rust_fixed_ns_per_step']:.0f} ns",
            f"{m4f_us:.0f} µs ({m4f_us / 10:.1f} %)",
        ])
    lines += table(
        ["law", "storeys", "L", "reads", "FLOPs/step", "constants (B) double / single", "state (B) double / single",
         f"C step ({export['flags']})", "Rust step, dynamic", "Rust step, fixed sizes", "Cortex-M4F @ 100 MHz, single (estimate; % of 1 ms)"],
        rows,
    )
    lines += [
        f"C compiler: {export['compiler']}. The Cortex-M4F column is an **estimate from the FLOPs**, not a"
        f" measurement: {M4F_CYCLES_PER_FLOP:g} cycles per counted FLOP at 100 MHz, single precision (its FPU has no"
        " double; a double export there runs in software emulation, tens of cycles per operation). Constants"
        " live in flash, the state in RAM.",
        "",
    ]
    return lines


def built_section(crit: dict, flops: dict | None) -> list[str]:
    lines = [
        "## 11. The loop as built against the paper's loop",
        "",
        "ns per step on Table 1 (criterion `loop_as_built_table1`, `cargo bench -p mpolc-bench --bench built`;"
        " one iteration is a 10⁵-step run over El Centro repeated): the ideal loop (`simulate::run`, full state,"
        " ideal actuators) against the loop as built (`hardware_run::run`: an accelerometer on each floor and one"
        " on the ground with seeded noise, the Kalman filter, a 5 kN force limit) on fixed-size matrices and on"
        " dynamic ones; `sensor_noise` is the sensors' noise alone (4 normal deviates a step, the ziggurat)."
        " FLOPs per step as the C export counts them (a multiplication and an addition per matrix entry;"
        " `BuiltCase::flops`): the law, or the law behind its Kalman filter, and the plant; as built also the"
        " sensors. The metrics, the same in both loops, and the noise's normal deviates are not counted."
        " The last column takes the time of the noise alone (`sensor_noise`, timed apart) off the loop as built:"
        " what is left is the controller's part (sensor model, filter, law, limit) with the plant, against the"
        " ideal loop, which has no sensors to simulate.",
        "",
    ]
    built = group(crit, "loop_as_built_table1")
    if not built:
        return lines + ["Not measured in this run.", ""]
    steps = 1e5
    per = lambda key: None if built.get(key) is None else built[key] / steps  # noqa: E731
    counted = {r["law"]: r for r in flops["rows"]} if flops else {}
    noise = per("sensor_noise")
    rows = []
    for law in ("olc_L0", "molc_L0", "mpolc_trapezoid_L10", "mpolc_trapezoid_L30"):
        ideal, fixed, dynamic = per(f"{law}/ideal"), per(f"{law}/built"), per(f"{law}/built_dynamic")
        share = "—" if ideal is None or fixed is None else f"{fixed / ideal:.2f}"
        less_noise = "—" if ideal is None or fixed is None or noise is None else f"{(fixed - noise) / ideal:.2f}"
        f = counted.get(law)
        work = ["—", "—"] if f is None else [
            f"{f['ideal_flops_per_step']} / {f['built_flops_per_step']}",
            f"{f['built_flops_per_step'] / f['ideal_flops_per_step']:.2f}",
        ]
        rows.append([law, t(ideal), t(fixed), t(dynamic), share, *work, less_noise])
    lines += table(["law", "ideal `simulate::run`", "as built, fixed sizes", "as built, dynamic",
                    "as built ÷ ideal", "FLOPs/step ideal / as built", "FLOPs as built ÷ ideal",
                    "(as built − noise alone) ÷ ideal"], rows)
    if noise is not None:
        lines += [f"The sensors' noise alone: {t(noise)} per step.", ""]
    return lines


# --------------------------------------------------------------------------- main


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "BENCHMARKS.md")
    args = ap.parse_args()
    run_path = OUT / "run.json"
    if not run_path.exists():
        print(f"bench/report.py: {run_path} missing: run `bash bench/run.sh`", file=sys.stderr)
        return 2
    run = json.loads(run_path.read_text())
    since = run["started"]
    load_after = os.getloadavg()
    finished = datetime.datetime.now(datetime.timezone.utc).timestamp()
    crit = criterion_means(since)
    peers = load_json(OUT / "peers.json", since)
    throughput = load_json(OUT / "throughput.json", since)
    scaling = load_json(OUT / "scaling.json", since)
    setup = load_json(OUT / "setup.json", since)
    export = load_json(OUT / "export.json", since)
    built_flops = load_json(OUT / "built.json", since)

    lines = header(run, peers, machine(), load_after, finished)
    lines += step_section(crit, peers)
    lines += delay_section(crit)
    lines += setup_section(crit, peers)
    lines += dare_section(crit, peers)
    lines += jobs_section(peers, throughput)
    lines += throughput_section(crit, peers, throughput)
    lines += scaling_section(crit, scaling, run)
    lines += kernels_section(crit)
    lines += fresh_clone_section(setup)
    lines += export_section(export)
    lines += built_section(crit, built_flops)

    text = "\n".join(lines).rstrip("\n") + "\n"
    tmp = args.out.with_name(args.out.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(args.out)
    print(f"bench/report.py: wrote {args.out} ({len(crit)} criterion benches"
          f"{', peers' if peers else ''}{', throughput' if throughput else ''}{', scaling' if scaling else ''})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
