#!/usr/bin/env bash
# The report's validation figures (Figs. 8-13) in one command:
#   builds delta-validate (in build/, or $DELTA_BUILD_DIR), runs it on config/delta.yaml
#   into out/figures (or $1), prints the E table and writes the PNGs next to the CSVs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
BUILD=${DELTA_BUILD_DIR:-build}
OUT=${1:-out/figures}
CONFIG=${DELTA_CONFIG:-config/delta.yaml}
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
mkdir -p "$OUT"
cmake --build "$BUILD" --target delta-validate -j "${DELTA_JOBS:-$(nproc)}"
"$BUILD/src/app/delta-validate/delta-validate" --config "$CONFIG" --out "$OUT" | tee "$OUT/table.md"
/usr/bin/python3 tools/plots/figures.py "$OUT"
