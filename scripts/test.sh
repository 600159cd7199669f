#!/usr/bin/env bash
# Every test of the project, on a fresh machine: one cargo build of the Rust workspace's
# tests and of the Python extension, then the Rust tests (cargo test, which also replays
# the fuzz seeds) and, while they run, the wheel that maturin makes of that build,
# installed into a private virtual environment, and its pytest suite. Fails if either
# suite fails; the Rust tests' output follows pytest's.
# Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# The paper's JMA Kobe and Sylmar 360 records cannot be bundled; the tests that need them
# run when MPOLC_RECORDS_DIR names a folder holding them (CI has a copy beside the clone).
if [ -z "${MPOLC_RECORDS_DIR:-}" ] && [ -d ../shared/data/earthquakes ]; then
  MPOLC_RECORDS_DIR="$(cd ../shared/data/earthquakes && pwd)"
  export MPOLC_RECORDS_DIR
fi
# Those tests are `#[ignore]`d (with the reason); they run here, with `--include-ignored`,
# when the records are present, and the summary of `cargo test` counts them as ignored when not.
records_args=()
if [ -n "${MPOLC_RECORDS_DIR:-}" ]; then
  records_args=(-- --include-ignored)
  echo "MPOLC_RECORDS_DIR=$MPOLC_RECORDS_DIR: the tests needing the unbundled records run"
else
  echo "MPOLC_RECORDS_DIR is not set: the Rust tests needing the unbundled records will not run"
  records_note="scripts/test.sh: MPOLC_RECORDS_DIR is not set: the Rust tests needing the unbundled records were NOT run (counted as ignored above)"
fi

# The virtual environment with maturin and the project's test requirements is set up in
# the background while cargo compiles, which is most of the run; its log is shown if it
# fails. uv (from PyPI, into a folder of its own) does it: pip's venv, its self-upgrade and
# its installs (bytecode compiled for every file of SciPy and pandas) took 71 CPU-seconds
# of a 2-core run that is CPU-bound throughout, uv about 7 (issue 13).
venv=.venv-test
tools=.venv-tools
uv="$tools/bin/uv"
setup_log=$(mktemp)
(
  python3 -m pip install --quiet --no-compile --upgrade --root-user-action=ignore --target "$tools" uv
  "$uv" venv --quiet --allow-existing --python python3 "$venv"
  # The project's dependencies and test extra, read from pyproject.toml: the wheel's
  # install below then only adds mpolc itself.
  "$uv" pip install --quiet --python "$venv/bin/python" "maturin>=1.9.4,<2" -r pyproject.toml --extra test
) > "$setup_log" 2>&1 &
setup=$!
# The bytecode of the test dependencies, compiled by importing them at the lowest priority,
# so mostly on a core the build leaves idle: uv installs without it, unlike pip, and with
# PYTHONDONTWRITEBYTECODE set (as on this CI machine) every process of the Python tests
# compiled its imports again (pytest took 26 s instead of 10). A head start only: a
# module it has not reached is compiled when pytest imports it.
(
  while kill -0 "$setup" 2> /dev/null; do sleep 0.5; done
  nice -n 19 env -u PYTHONDONTWRITEBYTECODE "$venv/bin/python" -c 'import numpy, scipy.linalg, pandas, control, distributed, pytest'
) > /dev/null 2>&1 &
warm=$!

# The cross compiler and emulator of the exported C's test on 32-bit ARM (issue 28 §2),
# from Debian's packages, while cargo compiles; the test is `#[ignore]`d in a plain
# `cargo test` and runs here.
arm_log=$(mktemp)
bash scripts/arm-tools.sh > "$arm_log" 2>&1 &
arm_tools=$!

# One profile for everything: the tests, the CLI that pytest runs and the wheel. It is
# `release` (Cargo.toml: opt-level 3 without link-time optimisation), the profile of the
# README's `cargo run --release` and of `pip install .`, so that each reuses the others'
# build (issue 30). --benches also builds the criterion benches (crates/mpolc-bench,
# unoptimised in this profile) and runs each once at its smallest sizes, so that they
# cannot rot.
profile=release
targets=(--profile "$profile" --workspace --tests --benches)
target_dir="$(mkdir -p "${CARGO_TARGET_DIR:-target}" && cd "${CARGO_TARGET_DIR:-target}" && pwd)"

# The extension is compiled by this same build, beside the tests (--lib adds mpolc-py's,
# the one library nothing depends on): its pyo3 chain, 40 CPU-seconds mostly one crate
# after another, then shares the cores with the rest instead of running alone at the end
# (issue 13). For maturin's build below to find it compiled, its cargo must see the same
# environment. maturin sets PYO3_BUILD_EXTENSION_MODULE, and it passes a PYO3_CONFIG_FILE
# that is already set through instead of writing its own. That file is pyo3's interpreter
# configuration for the abi3 wheel (CPython >= 3.9, Cargo.toml's `abi3-py39`). It is
# rewritten only when it changes: pyo3's build script reruns when its mtime does.
# --workspace resolves the features of the whole workspace; with crates/mpolc-py/Cargo.toml's
# pins, maturin's build of mpolc-py alone resolves the same ones and finds every crate built.
pyo3_config="$target_dir/pyo3-config-abi3-py39.txt"
printf '%s\n' implementation=CPython version=3.9 abi3=true shared=true > "$pyo3_config.new"
if cmp -s "$pyo3_config.new" "$pyo3_config"; then rm "$pyo3_config.new"; else mv "$pyo3_config.new" "$pyo3_config"; fi
export PYO3_CONFIG_FILE="$pyo3_config" PYO3_BUILD_EXTENSION_MODULE=1
cargo build "${targets[@]}" --lib
# The README's main job builds mpolc-cli alone: it must find every crate compiled by the
# build above, or the two resolve other features and the main job compiles mpolc-core
# again (crates/mpolc-workspace-hack/Cargo.toml says how to find the difference).
stale=$(cargo build --profile "$profile" -p mpolc-cli --message-format=json 2> /dev/null \
  | grep '"reason":"compiler-artifact"' | grep -c '"fresh":false' || true)
if [ "$stale" -ne 0 ]; then
  echo "scripts/test.sh: the main job's build of mpolc-cli compiled $stale crates again after the test build:" \
    "their features differ (see crates/mpolc-workspace-hack/Cargo.toml)" >&2
  exit 1
fi
# pytest compares against this very CLI binary (built above), rather than letting
# `cargo run -p mpolc-cli` rebuild it with another feature set.
MPOLC_CLI="$target_dir/$profile/mpolc"
export MPOLC_CLI

# The Rust tests run while the wheel is made and tested: the same arguments find everything
# built. Their output is shown when they end.
rust_log=$(mktemp)
# The ARM test needs its tools before the tests start (it is among the ignored ones that
# `--include-ignored` runs); their install took 14 s against minutes of compiling.
if ! wait "$arm_tools"; then
  cat "$arm_log" >&2
  echo "scripts/test.sh: installing the ARM cross compiler and QEMU failed (log above)" >&2
  exit 1
fi
rm -f "$arm_log"
cargo test "${targets[@]}" "${records_args[@]}" > "$rust_log" 2>&1 &
rust_tests=$!
# maturin's cargo takes the package-cache lock while it checks its build; let this cargo
# take it first, for the moment it needs it, so that the tests do not wait for it.
while kill -0 "$rust_tests" 2> /dev/null && ! grep -q '^ *Running' "$rust_log"; do sleep 0.1; done
# The real-time kernel (crates/mpolc-kernel) without std, so that it cannot rot: built alone,
# its dependencies resolve without their std features, which the workspace's build turns on.
# Checked (`cargo check`: type-checked without machine code, which is what std's absence
# can break) for a Cortex-M4F (thumbv7em-none-eabihf, no operating system, so no std to
# fall back on) when that target is installed (`rustup target add thumbv7em-none-eabihf`),
# else for this machine. Its own target folder, so that it does not wait for the tests'
# lock; it starts once they have, and runs beside them.
no_std_log=$(mktemp)
no_std_target=()
if rustup target list --installed 2> /dev/null | grep -qx thumbv7em-none-eabihf; then
  no_std_target=(check --target thumbv7em-none-eabihf)
else
  no_std_target=(check)
  echo "scripts/test.sh: the target thumbv7em-none-eabihf is not installed: mpolc-kernel is checked without std for this machine instead"
fi
CARGO_TARGET_DIR="$target_dir/no-std" cargo "${no_std_target[@]}" --profile "$profile" -p mpolc-kernel > "$no_std_log" 2>&1 &
no_std=$!
trap 'kill "$rust_tests" "$no_std" 2> /dev/null || true' EXIT
rust_status=0
show_rust_tests() {
  wait "$rust_tests" || rust_status=$?
  cat "$rust_log"
  rm -f "$rust_log"
  if [ -n "${records_note:-}" ]; then echo "$records_note"; fi
}

# The Python wheel, tested as installed (not an editable install).
if ! wait "$setup"; then
  cat "$setup_log" >&2
  echo "scripts/test.sh: setting up the virtual environment $venv failed (log above)" >&2
  exit 1
fi
rm -f "$setup_log"
wheels="$venv/wheels"
rm -rf "$wheels"
"$venv/bin/maturin" build --profile "$profile" --quiet --out "$wheels"
wheel=$(ls "$wheels"/mpolc-*.whl)
# The same version number as an earlier build: make sure this build is the one installed.
"$uv" pip install --quiet --python "$venv/bin/python" --reinstall-package mpolc "${wheel}[test]"
wait "$warm" || true
python_status=0
env -u PYTHONDONTWRITEBYTECODE "$venv/bin/python" -m pytest || python_status=$?
show_rust_tests
# Without the records the ignored tests did not run: the ARM one runs on its own.
if [ "${#records_args[@]}" -eq 0 ]; then
  cargo test --profile "$profile" --workspace --tests -- --ignored export_c::on_32_bit_arm || rust_status=$?
fi
no_std_status=0
wait "$no_std" || no_std_status=$?
if [ "$no_std_status" -ne 0 ]; then cat "$no_std_log" >&2; fi
rm -f "$no_std_log"
if [ "$rust_status" -ne 0 ] || [ "$python_status" -ne 0 ] || [ "$no_std_status" -ne 0 ]; then
  echo "scripts/test.sh: failed (cargo test: exit $rust_status, pytest: exit $python_status, no_std kernel (cargo ${no_std_target[*]}): exit $no_std_status)" >&2
  exit 1
fi
