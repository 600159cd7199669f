#!/usr/bin/env bash
# Exports MPOLC (ZOH predictor, L = 20 steps = 0.2 s) of configs/kobe.toml as C99, in
# double and in single precision, compiles each replay with the machine's C compiler and
# runs it: the worst errors against the engine over the Kobe record.
# Usage: bash examples/export_and_replay.sh [OUT_DIR]   (default: a temporary directory)
# MPOLC (default: target/release/mpolc, else `cargo run --release`) and CC (default cc)
# choose the CLI and the compiler.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ -n "${MPOLC:-}" ]; then
  mpolc=("$MPOLC")
elif [ -x "$root/target/release/mpolc" ]; then
  mpolc=("$root/target/release/mpolc")
else
  mpolc=(cargo run --release -q -p mpolc-cli --manifest-path "$root/Cargo.toml" --)
fi
cc="${CC:-cc}"
if ! command -v "$cc" > /dev/null; then
  echo "export_and_replay.sh: no C compiler '$cc' (install gcc or clang, or set CC)" >&2
  exit 2
fi
out="${1:-$(mktemp -d)}"
for precision in double single; do
  dir="$out/mpolc-zoh-20-$precision"
  "${mpolc[@]}" export "$root/configs/kobe.toml" --algorithm molc --delay 20 --compensation predictive \
    --predictor zoh --precision "$precision" --out "$dir" --force
  # The program beside the export rather than in it, which `--force` then replaces on a
  # second run (it refuses a directory holding files mpolc did not write).
  replay="$out/replay-$precision"
  "$cc" -std=c99 -ffp-contract=off -O2 -Wall -Wextra -Werror -pedantic \
    "$dir/mpolc_controller.c" "$dir/test_main.c" -o "$replay"
  echo "$precision precision ($dir):"
  "$replay" "$dir/test_vectors.bin"
done
