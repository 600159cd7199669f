#!/usr/bin/env bash
# Every benchmark in one command, which then rewrites BENCHMARKS.md from this run's results:
#
#   bash bench/run.sh            # full runs; writes BENCHMARKS.md (the figures to quote)
#   bash bench/run.sh --quick    # criterion --measurement-time 2 --warm-up-time 1, fewer peer
#                                # repetitions; also writes BENCHMARKS.md, marked as a quick run
#   bash bench/run.sh --no-scaling   # without step 6 (its table then says so)
#   bash bench/run.sh --setup        # first, bench/setup.sh: the set-up of a fresh clone
#                                    # (main job, test command, pip install ., timed)
#
# 1. the peer venv $MPOLC_BENCH_VENV (default /work/venvs/bench), created with numpy scipy
#    control slycot threadpoolctl maturin if missing; machine, load and versions printed;
# 2. `cargo build --release` (the CLI that the peers and scaling.py time), and the wheel of
#    these sources (maturin build --release) installed into the venv;
# 3. target/mpolc-bench/dare_n400.json (bench/make_dare_inputs.py 400) if missing;
# 4. criterion: `cargo bench -p mpolc-bench --bench step --bench dare --bench built`
#    (crates/mpolc-bench/benches/); the step bench also times the exported C controllers
#    against the Rust step (export.json), the built bench the loop as built against the ideal;
# 5. bench/peers.py and bench/peers.py --throughput in the venv, with OPENBLAS_CORETYPE and
#    OPENBLAS_L2_SIZE unset for those commands only, so SciPy runs the BLAS kernel OpenBLAS
#    picks for this CPU;
# 6. bench/scaling.py: `mpolc run`/`frf`/`stability` on 3–100-storey buildings, and one
#    loop's FRF against python-control + Slycot;
# 7. bench/report.py (Python stdlib) writes BENCHMARKS.md from steps 4–6 (a temporary file,
#    then a rename): tables, the machine, the load average before and after.
# Extra criterion arguments: CRITERION_ARGS="--measurement-time 10" bash bench/run.sh
# Results: target/criterion/ and target/mpolc-bench/{run,peers,throughput,scaling}.json.
set -euo pipefail
cd "$(dirname "$0")/.."

quick=0
scaling=1
setup=0
for arg in "$@"; do
  case "$arg" in
    --quick) quick=1 ;;
    --no-scaling) scaling=0 ;;
    --setup) setup=1 ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "bench/run.sh: unknown argument $arg (try --help)" >&2; exit 2 ;;
  esac
done

target=${CARGO_TARGET_DIR:-target}
out=${MPOLC_BENCH_OUT:-$target/mpolc-bench}
# Absolute: cargo runs each bench in its package's folder, where a relative path would land
# (the step bench's export.json went to crates/mpolc-bench/target/, out of report.py's sight).
mkdir -p "$out"
out=$(cd "$out" && pwd)
export MPOLC_BENCH_OUT=$out  # where the dare bench, peers.py and scaling.py meet
criterion_args=()
peer_args=()
scaling_args=()
if [ "$quick" = 1 ]; then
  criterion_args=(--measurement-time 2 --warm-up-time 1)
  peer_args=(--quick)
  scaling_args=(--runs 3)
fi
# shellcheck disable=SC2206
criterion_args+=(${CRITERION_ARGS:-})

# The report takes only what this run writes: older results are removed, and criterion's
# files older than the start time are ignored.
mkdir -p "$out"
rm -f "$out/peers.json" "$out/throughput.json" "$out/scaling.json" "$out/setup.json" "$out/export.json"
read -r load1 load5 load15 _ < /proc/loadavg
commit=$(git rev-parse --short HEAD 2>/dev/null || echo '?')
dirty=$([ -n "$(git status --porcelain --untracked-files=no -- crates Cargo.lock 2>/dev/null)" ] && echo true || echo false)
cat > "$out/run.json" <<EOF
{"started": $(date +%s), "quick": $([ "$quick" = 1 ] && echo true || echo false), "scaling": $([ "$scaling" = 1 ] && echo true || echo false),
 "criterion_args": "${criterion_args[*]}", "load_before": [$load1, $load5, $load15],
 "commit": "$commit", "dirty": $dirty}
EOF

# The fresh clone's builds first, while nothing else of this run has warmed the machine.
if [ "$setup" = 1 ]; then
  echo "== set-up of a fresh clone: bench/setup.sh"
  bash bench/setup.sh
fi

venv=${MPOLC_BENCH_VENV:-/work/venvs/bench}
if [ ! -x "$venv/bin/maturin" ] || ! "$venv/bin/python" -c 'import numpy, scipy, control, slycot, threadpoolctl' 2>/dev/null; then
  echo "== creating the peer venv $venv (numpy scipy control slycot threadpoolctl maturin)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet numpy scipy control slycot threadpoolctl maturin
fi

echo "== machine"
lscpu | head -20
echo "cores: $(nproc)   memory: $(free -h | awk '/^Mem:/ {print $2}')   $(uptime)"
echo
echo "== versions"
rustc --version
cargo --version
"$venv/bin/python" --version
echo "commit $commit (uncommitted changes to crates/: $dirty)"
echo "OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE-<unset>} OPENBLAS_L2_SIZE=${OPENBLAS_L2_SIZE-<unset>} (unset for the peers only)"

echo
echo "== cargo build --release, and the wheel into $venv"
cargo build --release
rm -rf "$target/wheels"
"$venv/bin/maturin" build --release --quiet --out "$target/wheels"
"$venv/bin/pip" install --quiet --force-reinstall --no-deps "$target"/wheels/mpolc-*.whl

if [ ! -e "$out/dare_n400.json" ]; then
  echo
  echo "== bench/make_dare_inputs.py 400 (the dare bench's largest input, not committed)"
  "$venv/bin/python" bench/make_dare_inputs.py 400
fi

echo
echo "== criterion: cargo bench -p mpolc-bench --bench step --bench dare --bench built -- ${criterion_args[*]}"
cargo bench -p mpolc-bench --bench step --bench dare --bench built -- "${criterion_args[@]}"

peers_env=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE
  MPOLC_BENCH_PARENT_OPENBLAS="OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE-<unset>} OPENBLAS_L2_SIZE=${OPENBLAS_L2_SIZE-<unset>}")
echo
echo "== peers: bench/peers.py ${peer_args[*]}"
"${peers_env[@]}" "$venv/bin/python" bench/peers.py "${peer_args[@]}"
echo
echo "== throughput of the user paths: bench/peers.py --throughput ${peer_args[*]}"
"${peers_env[@]}" "$venv/bin/python" bench/peers.py --throughput "${peer_args[@]}"

if [ "$scaling" = 1 ]; then
  echo
  echo "== scaling with the number of storeys: bench/scaling.py ${scaling_args[*]}"
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "${MPOLC_SCALING_PYTHON:-$venv/bin/python}" bench/scaling.py "${scaling_args[@]}"
fi

echo
echo "== BENCHMARKS.md: bench/report.py"
python3 bench/report.py
