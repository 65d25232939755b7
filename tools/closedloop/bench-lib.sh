# Sourced by the bench scripts of tools/closedloop (bash).
# bench_locate SCRIPT: makes OUT and BUILD (the caller's arguments, relative to the
# directory it was started in; BUILD empty: the tree's build/) absolute, changes to the
# top of the tree, sets CL to the delta-closedloop binary (exit 1 if it is not built) and
# creates OUT.
bench_locate() {
  local start
  start=$(pwd)
  case "$OUT" in /*) ;; *) OUT=$start/$OUT ;; esac
  cd "$(dirname "$1")/../.."
  if [ -n "$BUILD" ]; then
    case "$BUILD" in /*) ;; *) BUILD=$start/$BUILD ;; esac
  else
    BUILD=$(pwd)/build
  fi
  CL=$BUILD/tools/closedloop/delta-closedloop
  [ -x "$CL" ] || { echo "$(basename "$1"): $CL not built (cmake --build $BUILD --target delta-closedloop)" >&2; exit 1; }
  mkdir -p "$OUT"
}
