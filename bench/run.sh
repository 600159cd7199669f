#!/usr/bin/env bash
# All benchmarks of issue 5 in one command, printing everything:
#
#   bench/run.sh            # full criterion runs (≈ 6 min on the 2-core machine)
#   bench/run.sh --quick    # criterion --measurement-time 2 --warm-up-time 1, fewer peer repetitions (≈ 2 min)
#
# 1. machine, load and versions; 2. `cargo build --release` (the CLI timed by the peers);
# 3. criterion: `cargo bench -p mpolc-bench --bench step --bench dare` (crates/mpolc-bench/benches/);
# 4. bench/peers.py in the venv $MPOLC_BENCH_VENV (default /work/venvs/bench, created with
#    numpy scipy control slycot threadpoolctl if missing), with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE
#    unset for that command only, so SciPy runs the BLAS kernel OpenBLAS picks for this CPU
#    (peers.py prints it, via threadpoolctl).
# 5. bench/scaling.py (issue 10): `mpolc run`/`frf`/`stability --max-delay 60` wall time and peak
#    memory on shear buildings of 3, 10, 25, 50, 100 storeys, and one MPOLC L = 30 loop's FRF in
#    mpolc against python-control + Slycot on the exported matrices (when `mpolc` imports in
#    $MPOLC_SCALING_PYTHON, default the peer venv's python). Skip it with --no-scaling.
# Extra criterion arguments: CRITERION_ARGS="--measurement-time 10" bench/run.sh
# The Python wheel is timed when `mpolc` imports in that venv (pip install . there), or with
# another interpreter that has it: MPOLC_WHEEL_PYTHON=/path/to/venv/bin/python bench/run.sh
# Results: target/criterion/ (criterion), target/mpolc-bench/peers.json (every number printed).
# Other processes on the machine inflate the numbers: the load average is printed before and after.
set -euo pipefail
cd "$(dirname "$0")/.."

quick=0
scaling=1
for arg in "$@"; do
  case "$arg" in
    --quick) quick=1 ;;
    --no-scaling) scaling=0 ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    *) echo "bench/run.sh: unknown argument $arg (try --help)" >&2; exit 2 ;;
  esac
done

venv=${MPOLC_BENCH_VENV:-/work/venvs/bench}
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import numpy, scipy, control, slycot, threadpoolctl' 2>/dev/null; then
  echo "== creating the peer venv $venv (numpy scipy control slycot threadpoolctl)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet numpy scipy control slycot threadpoolctl
fi

echo "== machine"
lscpu | head -20
echo "cores: $(nproc)   memory: $(free -h | awk '/^Mem:/ {print $2}')   $(uptime)"
echo
echo "== versions"
rustc --version
cargo --version
for crate in criterion nalgebra; do
  printf '%s %s\n' "$crate" "$(awk -v c="$crate" '$0 == "name = \"" c "\"" {getline; gsub(/version = |"/, ""); print; exit}' Cargo.lock)"
done
"$venv/bin/python" --version
echo "commit $(git rev-parse --short HEAD 2>/dev/null || echo '?'); engine sources changed since: $(git diff --stat -- crates/mpolc-core/src 2>/dev/null | tail -1)"
echo "OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE-<unset>} OPENBLAS_L2_SIZE=${OPENBLAS_L2_SIZE-<unset>} (unset for peers.py only)"

echo
echo "== cargo build --release"
cargo build --release

criterion_args=()
peer_args=()
if [ "$quick" = 1 ]; then
  criterion_args=(--measurement-time 2 --warm-up-time 1)
  peer_args=(--quick)
fi
# shellcheck disable=SC2206
criterion_args+=(${CRITERION_ARGS:-})

echo
echo "== criterion: cargo bench -p mpolc-bench --bench step --bench dare -- ${criterion_args[*]}"
cargo bench -p mpolc-bench --bench step --bench dare -- "${criterion_args[@]}"

echo
echo "== peers: bench/peers.py ${peer_args[*]}"
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
  MPOLC_BENCH_PARENT_OPENBLAS="OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE-<unset>} OPENBLAS_L2_SIZE=${OPENBLAS_L2_SIZE-<unset>}" \
  "$venv/bin/python" bench/peers.py "${peer_args[@]}"

if [ "$scaling" = 1 ]; then
  echo
  echo "== scaling with the number of storeys: bench/scaling.py"
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${MPOLC_SCALING_PYTHON:-$venv/bin/python}" bench/scaling.py
fi
