#!/usr/bin/env bash
# clang-tidy over src/ and the C++ of tools/ with the committed .clang-tidy (every
# warning is an error). Not in the test command: a full pass takes about 45 s per file
# on these 2 cores (the configured check set runs the static analyzer), so an hour for
# everything; run it before a release or after touching many files.
# Uses a configure-only clang build tree, build-fuzz/tidy, for compile_commands.json
# (nothing is compiled). Writes build-fuzz/tidy/tidy.tsv (tidy-files.tsv for named files)
# for RELIABILITY.md.
#
#   bash tools/tidy.sh              every source file under src/ and tools/
#   bash tools/tidy.sh FILE...      only these
# Environment: DELTA_JOBS (default 2).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
B=$ROOT/build-fuzz/tidy
JOBS=${DELTA_JOBS:-2}
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy not found (tools/setup.sh installs it)" >&2; exit 1; }
mkdir -p "$B"
CC=clang CXX=clang++ cmake -S "$ROOT" -B "$B" -G Ninja -DDELTA_BUILD_TESTS=OFF \
  -DDELTA_BUILD_BENCHMARKS=OFF -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >"$B/configure.log" 2>&1 \
  || { cat "$B/configure.log" >&2; exit 1; }

if [ $# -gt 0 ]; then
  files=("$@")
else
  mapfile -t files < <(cd "$ROOT" && find src tools -name '*.cpp' | sort)
fi
t0=$(date +%s)
log=$B/tidy.log
: >"$log"
# One clang-tidy per file, JOBS at a time; the output of each kept in order.
printf '%s\n' "${files[@]}" | (cd "$ROOT" && xargs -P "$JOBS" -I{} sh -c \
  'clang-tidy -p "$0" --quiet "$1" >"$0/$(echo "$1" | tr / _).out" 2>&1; echo $? >"$0/$(echo "$1" | tr / _).rc"' "$B" {})
fail=0
for f in "${files[@]}"; do
  k=$(echo "$f" | tr / _)
  cat "$B/$k.out" >>"$log"
  if [ "$(cat "$B/$k.rc")" != 0 ]; then fail=$((fail + 1)); fi
  rm -f "$B/$k.out" "$B/$k.rc"
done
t1=$(date +%s)
warnings=$(grep -c -E ': (warning|error): ' "$log" || true)
status=ok
[ "$fail" -eq 0 ] || status=FAILED
scope="src/ and tools/ (${#files[@]} files)"
[ $# -eq 0 ] || scope="${#files[@]} files named: $*"
# A full pass writes tidy.tsv; a pass over named files tidy-files.tsv (beside it).
tsv=$B/tidy.tsv
[ $# -eq 0 ] || tsv=$B/tidy-files.tsv
printf 'clang-tidy (.clang-tidy)\t%s\t%s\t%s\t%s\n' "$scope" "$warnings" \
  "$((t1 - t0))" "$status" >"$tsv"
echo "tidy: ${#files[@]} files, $warnings warnings, $fail files failing ($((t1 - t0)) s)"
if [ "$status" != ok ]; then
  grep -E ': (warning|error): ' "$log" | sort -u | head -80 >&2
  exit 1
fi
