#!/usr/bin/env bash
# Set-up on a fresh clone (issue 30 §4): clones this checkout's HEAD beside it (so that
# ../shared, if any, is beside the clone as in CI), then times, back to back and in this
# order, the README's main job (`cargo run --release -- run configs/paper.toml`), the test
# command (`bash scripts/test.sh`) and `pip install .` into a new virtual environment.
# Cargo's, uv's and pip's download caches are the machine's (not emptied); the clone's
# target/ starts empty. Writes $MPOLC_BENCH_OUT/setup.json (default target/mpolc-bench/),
# which bench/report.py puts in BENCHMARKS.md; removes the clone at the end.
#   bash bench/setup.sh          # alone, or through bench/run.sh --setup
set -euo pipefail
cd "$(dirname "$0")/.."
here=$(pwd)
out=${MPOLC_BENCH_OUT:-${CARGO_TARGET_DIR:-target}/mpolc-bench}
mkdir -p "$out"
out=$(cd "$out" && pwd)
clone=$(mktemp -d "$(dirname "$here")/.mpolc-setup-XXXXXX")
venv=$(mktemp -d)
trap 'rm -rf "$clone" "$venv"' EXIT
git clone --quiet "$here" "$clone"
cd "$clone"
unset CARGO_TARGET_DIR
timed() {  # label, command...: the command's wall time (s) on stdout; its output in a log
  local start end
  start=$(date +%s.%N)
  "${@:2}" > "$clone/$1.log" 2>&1 || { echo "bench/setup.sh: $1 failed:" >&2; tail -20 "$clone/$1.log" >&2; exit 1; }
  end=$(date +%s.%N)
  echo "$end - $start" | bc
}
read -r load_before _ < /proc/loadavg
main_job=$(timed main-job cargo run --release -- run configs/paper.toml)
tests=$(timed tests bash scripts/test.sh)
python3 -m venv "$venv"
pip_install=$(timed pip-install "$venv/bin/pip" install .)
"$venv/bin/python" -c 'import mpolc; mpolc.chung_tendon_3()'
read -r load_after _ < /proc/loadavg
cat > "$out/setup.json" <<JSON
{"commit": "$(git rev-parse --short HEAD)", "main_job_s": $main_job, "tests_s": $tests, "pip_install_s": $pip_install,
 "load_before": $load_before, "load_after": $load_after}
JSON
echo "bench/setup.sh: main job $main_job s, test command $tests s, pip install . $pip_install s"
