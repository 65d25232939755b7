#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs every test (native, the
# CAN-bus tests — in a QEMU guest when this kernel has no vcan —, the fuzz targets for a
# bounded time), then the unit and integration tests under AddressSanitizer +
# UndefinedBehaviorSanitizer (tools/sanitize.sh's asan subset) and the threaded tests under
# ThreadSanitizer, and clang-tidy over the files changed since its last clean check
# (tools/tidy.sh --changed). `bash tools/sanitize.sh full` runs every native test under ASan+UBSan.
# Warnings are errors here (-DDELTA_WERROR=ON, off in a plain configure). Without arguments
# it also builds the Release configuration a user builds (`cmake -DCMAKE_BUILD_TYPE=Release`,
# -O3: other warnings than -O2's), the programs and libraries without the tests, in
# build-release (DELTA_RELEASE_BUILD_DIR), warnings as errors too.
# Extra arguments go to ctest (e.g. -L native, -R Model).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
BUILD=${DELTA_BUILD_DIR:-build}
JOBS=${DELTA_JOBS:-$(nproc)}
echo "== test.sh: build in $BUILD"
# ccache when it is there (a developer's machine); a fresh machine builds without it.
LAUNCHER=()
if command -v ccache >/dev/null; then
  LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDELTA_WERROR=ON -DCMAKE_INSTALL_PREFIX=/usr "${LAUNCHER[@]}" >/dev/null
cmake --build "$BUILD" -j "$JOBS"
if [ $# -eq 0 ]; then
  REL=${DELTA_RELEASE_BUILD_DIR:-build-release}
  echo "== test.sh: Release build in $REL (the user's -DCMAKE_BUILD_TYPE=Release, programs and libraries)"
  t_rel=$(date +%s)
  cmake -S . -B "$REL" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDELTA_WERROR=ON -DDELTA_BUILD_TESTS=OFF \
    -DDELTA_BUILD_BENCHMARKS=OFF "${LAUNCHER[@]}" >/dev/null
  cmake --build "$REL" -j "$JOBS"
  echo "== test.sh: Release build: $(( $(date +%s) - t_rel )) s"
fi
echo "== test.sh: ctest"
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" "$@"
if [ $# -eq 0 ]; then
  echo "== test.sh: AddressSanitizer + UBSan (unit and integration tests), ThreadSanitizer (threaded tests)"
  bash tools/sanitize.sh
  # clang-tidy over the files whose inputs differ from the last clean check (tools/tidy-baseline).
  echo "== test.sh: clang-tidy over what changed since tools/tidy-baseline (tools/tidy.sh --changed)"
  bash tools/tidy.sh --changed
fi
