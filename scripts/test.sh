#!/usr/bin/env bash
# Every test of the project, on a fresh machine: the Rust workspace (cargo test), then the
# Python wheel built from this checkout and installed into a private virtual environment,
# then its pytest suite. Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# The paper's JMA Kobe and Sylmar 360 records cannot be bundled; the tests that need them
# run when MPOLC_RECORDS_DIR names a folder holding them (CI has a copy beside the clone).
if [ -z "${MPOLC_RECORDS_DIR:-}" ] && [ -d ../shared/data/earthquakes ]; then
  MPOLC_RECORDS_DIR="$(cd ../shared/data/earthquakes && pwd)"
  export MPOLC_RECORDS_DIR
fi
echo "MPOLC_RECORDS_DIR=${MPOLC_RECORDS_DIR:-<not set: tests needing the unbundled records will say they were skipped>}"

cargo test --release --all-targets
# The fuzz targets' checks replayed over their seed inputs (the fuzzing itself: fuzz/README.md).
cargo test --release --manifest-path fuzz/Cargo.toml

# The Python wheel, tested as installed (not an editable install).
venv=.venv-test
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet ".[test]"
"$venv/bin/python" -m pytest
