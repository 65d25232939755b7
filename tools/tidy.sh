#!/usr/bin/env bash
# clang-tidy over src/ and the C++ of tools/ with the committed .clang-tidy (every
# warning is an error). The scope is the product's code: src/ and tools/ (the tests under
# tests/ are not checked). A full pass takes 17 to 22 s of a core per file (the
# configured check set runs the static analyzer): 574 to 731 s for 66 files on 2 cores,
# 1296 s for 65 while other builds ran.
#
#   bash tools/tidy.sh                   full pass: every .cpp under src/ and tools/;
#                                        rewrites tools/tidy-baseline (commit it)
#   bash tools/tidy.sh --changed         the gate in the test command: only the files whose
#                                        inputs differ from tools/tidy-baseline's
#   bash tools/tidy.sh [--record] FILE...   only these
#   --record (with --changed or FILE...) also enters the files found clean in the baseline
#
# The baseline (tools/tidy_keys.py): per source file, a SHA-256 over clang-tidy's version,
# .clang-tidy, the file's compile command, its contents and those of every project header
# it includes (from clang -MM), taken at its last clean check, with that header list. A
# file is checked again when that key differs now: it changed, a header it includes
# changed, its flags changed, or clang-tidy or its configuration did (then all files are).
# Content keys, not a commit: they hold in a clone without history and for a tree with
# uncommitted edits, and a file edited while it is checked is not recorded. A file not in
# the baseline (new, or not clean at its last check) is always checked; without a
# baseline, --changed is a full pass (and says so).
#
# Uses a configure-only clang build tree, build-fuzz/tidy, for compile_commands.json
# (nothing is compiled). Writes build-fuzz/tidy/tidy.tsv (full pass), tidy-files.tsv
# (named files) or tidy-changed.tsv (--changed), for RELIABILITY.md, and tidy.log.
# Exit status 1 on any warning.
# Environment: DELTA_JOBS (default 2).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
B=$ROOT/build-fuzz/tidy
JOBS=${DELTA_JOBS:-2}
BASELINE=$ROOT/tools/tidy-baseline
PY=/usr/bin/python3
KEYS=(env DELTA_JOBS="$JOBS" "$PY" "$ROOT/tools/tidy_keys.py")
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy not found (tools/setup.sh installs it)" >&2; exit 1; }

mode=files
record=0
args=()
for a in "$@"; do
  case $a in
    --changed) mode=changed ;;
    --record) record=1 ;;
    *) args+=("$a") ;;
  esac
done
[ ${#args[@]} -gt 0 ] || [ "$mode" = changed ] || mode=full
if [ "$mode" = changed ] && [ ${#args[@]} -gt 0 ]; then
  echo "tidy: --changed takes no file names" >&2; exit 2
fi

t0=$(date +%s)
mkdir -p "$B"
# The compile commands are part of the baseline's keys: the flags of the project's own
# builds (tools/test.sh: warnings as errors), given explicitly, so that a fresh tree (a clean
# clone, where DELTA_WERROR defaults to off) has the keys the baseline was recorded with.
CC=clang CXX=clang++ cmake -S "$ROOT" -B "$B" -G Ninja -DDELTA_BUILD_TESTS=OFF \
  -DDELTA_BUILD_BENCHMARKS=OFF -DDELTA_WERROR=ON -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >"$B/configure.log" 2>&1 \
  || { cat "$B/configure.log" >&2; exit 1; }
cd "$ROOT"

mapfile -t all < <(find src tools -name '*.cpp' | sort)
case $mode in
  full) files=("${all[@]}") ;;
  files) files=("${args[@]}") ;;
  changed)
    if [ ! -s "$BASELINE" ]; then
      echo "tidy --changed: no baseline (tools/tidy-baseline): a full pass over ${#all[@]} files"
    fi
    stale=$("${KEYS[@]}" stale "$B" "$BASELINE" "${all[@]}")
    files=()
    if [ -n "$stale" ]; then
      mapfile -t files < <(cut -f1 <<<"$stale")
      echo "tidy --changed: ${#files[@]} of ${#all[@]} files differ from tools/tidy-baseline:"
      sed 's/\t/: /; s/^/  /' <<<"$stale"
    else
      echo "tidy --changed: all ${#all[@]} files as in tools/tidy-baseline, nothing to check"
    fi
    ;;
esac

log=$B/tidy.log
: >"$log"
keys=$B/keys.tsv
clean=$B/clean.txt
: >"$keys"
: >"$clean"
# The keys before the check (a file edited meanwhile gets another key afterwards and is
# not recorded).
if [ ${#files[@]} -gt 0 ] && { [ "$mode" = full ] || [ "$record" = 1 ]; }; then
  "${KEYS[@]}" deps "$B" "${files[@]}" >"$keys"
fi

fail=0
if [ ${#files[@]} -gt 0 ]; then
  # One clang-tidy per file, JOBS at a time; the output of each kept in order.
  printf '%s\n' "${files[@]}" | xargs -P "$JOBS" -I{} sh -c \
    'clang-tidy -p "$0" --quiet "$1" >"$0/$(echo "$1" | tr / _).out" 2>&1; echo $? >"$0/$(echo "$1" | tr / _).rc"' "$B" {}
  for f in "${files[@]}"; do
    k=$(echo "$f" | tr / _)
    cat "$B/$k.out" >>"$log"
    if [ "$(cat "$B/$k.rc")" != 0 ] || grep -q -E ': (warning|error): ' "$B/$k.out"; then
      fail=$((fail + 1))
    else
      echo "$f" >>"$clean"
    fi
    rm -f "$B/$k.out" "$B/$k.rc"
  done
fi
t1=$(date +%s)
warnings=$(grep -c -E ': (warning|error): ' "$log" || true)
status=ok
[ "$fail" -eq 0 ] || status=FAILED
case $mode in
  full) scope="src/ and tools/ (${#files[@]} files)"; tsv=$B/tidy.tsv ;;
  files) scope="${#files[@]} files named: ${files[*]}"; tsv=$B/tidy-files.tsv ;;
  changed) scope="${#files[@]} of ${#all[@]} files differing from tools/tidy-baseline"; tsv=$B/tidy-changed.tsv ;;
esac
printf 'clang-tidy (.clang-tidy)\t%s\t%s\t%s\t%s\n' "$scope" "$warnings" \
  "$((t1 - t0))" "$status" >"$tsv"

if [ "$mode" = full ] || [ "$record" = 1 ]; then
  head=("# clang-tidy baseline of delta-ct, written by tools/tidy.sh (do not edit by hand)."
    "# Per source file: the key of the inputs of its last clean check and the project"
    "# headers it includes (tools/tidy_keys.py). \`bash tools/tidy.sh --changed\` (in the"
    "# test command) checks the files whose key differs now, and those not listed here.")
  if [ "$mode" = full ]; then
    rm -f "$BASELINE"
    head+=("# full pass: $(date -u +%Y-%m-%d), ${#files[@]} files, $warnings warnings, $fail files not clean, $((t1 - t0)) s, tree at commit $(git rev-parse --short HEAD)")
  else
    prev=$(grep -m1 '^# full pass: ' "$BASELINE" 2>/dev/null || true)
    [ -z "$prev" ] || head+=("$prev")
    head+=("# last recorded: $(date -u +%Y-%m-%d), ${#files[@]} files checked, $fail not clean, tree at commit $(git rev-parse --short HEAD)")
  fi
  "${KEYS[@]}" record "$B" "$BASELINE" "$keys" "$clean" "${head[@]}"
  echo "tidy: tools/tidy-baseline: $(grep -c '^file' "$BASELINE") of ${#all[@]} files clean"
fi

echo "tidy ($mode): ${#files[@]} files checked, $warnings warnings, $fail files failing ($((t1 - t0)) s)"
if [ "$warnings" -gt 0 ]; then
  echo "tidy: warnings by check:"
  grep -E ': (warning|error): ' "$log" | sort -u | grep -o -E '\[[A-Za-z0-9.,_-]+\]$' \
    | sed 's/,-warnings-as-errors//' | sort | uniq -c | sort -rn | sed 's/^/  /'
fi
if [ "$status" != ok ]; then
  grep -E ': (warning|error): ' "$log" | sort -u | head -80 >&2
  exit 1
fi
