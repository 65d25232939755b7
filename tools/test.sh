#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs every test (native, the
# CAN-bus tests — in a QEMU guest when this kernel has no vcan —, the fuzz targets for a
# bounded time), then the threaded tests under ThreadSanitizer.
# Not here yet: ASan + UBSan (`bash tools/sanitize.sh asan`, the subset meant for this
# command, and `full`): no run of it has completed on this machine, so neither its cold
# cost nor its result is known (RELIABILITY.md's Sanitizers table has the state).
# Extra arguments go to ctest (e.g. -L native, -R Model).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
BUILD=${DELTA_BUILD_DIR:-build}
JOBS=${DELTA_JOBS:-$(nproc)}
echo "== test.sh: build in $BUILD"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" -j "$JOBS"
echo "== test.sh: ctest"
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" "$@"
if [ $# -eq 0 ]; then
  echo "== test.sh: ThreadSanitizer over the threaded tests"
  bash tools/sanitize.sh tsan
fi
