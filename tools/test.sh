#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs every test (native and,
# in a QEMU guest when this kernel has no vcan, the ones that need a CAN bus).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
BUILD=${DELTA_BUILD_DIR:-build}
JOBS=${DELTA_JOBS:-$(nproc)}
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" -j "$JOBS"
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" "$@"
