#!/usr/bin/env bash
# run-suite.sh --manifest FILE --out DIR --build DIR --source DIR [--mode auto|native|guest]
#
# Runs the whole vcan test suite once and leaves, for each test NAME,
#   DIR/tests/NAME.rc   "<exit status> <seconds>"
#   DIR/tests/NAME.log  its output
# plus DIR/summary.txt and, for a guest run, DIR/console.log (the guest's kernel console).
# tools/vcan/report.sh turns one result into a CTest test.
#
# Mode auto: if this kernel can create a vcan interface, the tests run natively on two
# fresh interfaces (names in $VCAN0, $VCAN1 (FD)); otherwise they run in a QEMU guest booted
# from Debian's kernel (tools/vcan/kernel.sh, cached) with a busybox initramfs that holds the
# build and source trees at their absolute paths (debug info stripped), the shared libraries
# they need, can-utils and iproute2's tc. One boot runs all tests.
#
# While the tests run it prints which one is under way, the progress lines the tests
# write (vcan_progress in tools/vcan/lib.sh) with the seconds since that test began, and
# each result: from the guest's result port as it comes.
#
# Environment: DELTA_VCAN_MODE (default for --mode), DELTA_VCAN_MEM (MiB, at least 1024 and
# twice the initramfs), DELTA_VCAN_SMP (2), DELTA_VCAN_BOOT_TIMEOUT
# (s added to the sum of the test time-outs, 120), DELTA_VCAN_TIMEOUT_SCALE (1: every
# test's time-out multiplied by it, for a slow machine), DELTA_VCAN_HOG (0: that many
# busy loops in the guest for the whole suite, a slower guest to show that no verdict
# depends on its speed).
set -uo pipefail

HERE=$(cd "$(dirname "$0")" && pwd)
MODE=${DELTA_VCAN_MODE:-auto} MANIFEST= OUT= BUILD= SOURCE=
while [ $# -gt 0 ]; do
  case "$1" in
    --manifest) MANIFEST=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    --source) SOURCE=$2; shift 2 ;;
    --mode) MODE=$2; shift 2 ;;
    *) echo "run-suite: unknown argument $1" >&2; exit 2 ;;
  esac
done
for v in MANIFEST OUT BUILD SOURCE; do
  if [ -z "${!v}" ]; then echo "run-suite: --${v,,} is required" >&2; exit 2; fi
done
BUILD=$(cd "$BUILD" && pwd) SOURCE=$(cd "$SOURCE" && pwd)
MANIFEST=$(cd "$(dirname "$MANIFEST")" && pwd)/$(basename "$MANIFEST")
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
rm -rf "$OUT/tests" "$OUT/summary.txt" "$OUT/console.log" "$OUT/serial.txt"
mkdir -p "$OUT/tests"

log() { echo "vcan: $*" >&2; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }

# Sum of the test time-outs, and the test names, from the manifest.
TOTAL_TIMEOUT=0
NAMES=()
vcan_test() { NAMES+=("$1"); TOTAL_TIMEOUT=$((TOTAL_TIMEOUT + $2)); }
# shellcheck disable=SC1090
. "$MANIFEST"
unset -f vcan_test
if [ ${#NAMES[@]} -eq 0 ]; then log "no vcan tests registered"; echo "tests 0" >"$OUT/summary.txt"; exit 0; fi

SCALE=${DELTA_VCAN_TIMEOUT_SCALE:-1}
HOG=${DELTA_VCAN_HOG:-0}
[[ $SCALE =~ ^[1-9][0-9]*$ ]] || { log "DELTA_VCAN_TIMEOUT_SCALE must be a whole number >= 1, not '$SCALE'"; exit 2; }
[[ $HOG =~ ^[0-9]+$ ]] || { log "DELTA_VCAN_HOG must be a whole number, not '$HOG'"; exit 2; }
TOTAL_TIMEOUT=$((TOTAL_TIMEOUT * SCALE))
ENV_LINES="export DELTA_BUILD_DIR='$BUILD' DELTA_SOURCE_DIR='$SOURCE' DELTA_VCAN_TOOLS='$HERE' DELTA_VCAN_TIMEOUT_SCALE='$SCALE' DELTA_VCAN_HOG='$HOG'"

# follow FILE & / stop_follow PID: the progress as it comes (tools/vcan/follow.sh)
# shellcheck source=follow.sh
. "$HERE/follow.sh"

can_native() {
  local probe="dvt$$"
  probe=${probe:0:15}
  if ip link add dev "$probe" type vcan 2>/dev/null; then
    ip link del dev "$probe" 2>/dev/null
    return 0
  fi
  return 1
}

run_native() {
  local a="dv${$}a" b="dv${$}b"
  a=${a:0:15} b=${b:0:15}
  ip link add dev "$a" type vcan && ip link set "$a" mtu 16 && ip link set "$a" up || { log "cannot create $a"; return 1; }
  ip link add dev "$b" type vcan && ip link set "$b" mtu 72 && ip link set "$b" up || {
    ip link del "$a"; log "cannot create $b"; return 1; }
  local t0; t0=$(now)
  local prog=$OUT/progress.txt
  : >"$prog"
  follow "$prog" &
  local fpid=$!
  (
    export VCAN0=$a VCAN1=$b DELTA_VCAN_MODE=native DELTA_VCAN_PROGRESS=$prog
    eval "$ENV_LINES"
    vcan_test() {
      echo "@@DELTA-START $1" >>"$prog"
      "$HERE/run-one.sh" "$OUT/tests" "$@"
      echo "@@DELTA-END $1 $(cat "$OUT/tests/$1.rc")" >>"$prog"
    }
    # shellcheck disable=SC1090
    . "$MANIFEST"
  )
  sleep 0.5
  stop_follow "$fpid"
  ip link del "$a"; ip link del "$b"
  echo "suite_seconds $(elapsed "$t0")" >>"$OUT/summary.txt"
}

# Copy an ELF file (stripped of debug info) and the libraries it needs into the root $R.
add_elf() {
  local f=$1 dest="$R$1"
  [ -e "$dest" ] && return 0
  mkdir -p "$(dirname "$dest")"
  objcopy --strip-debug "$f" "$dest" 2>/dev/null || cp -L "$f" "$dest"
  chmod --reference="$f" "$dest"
  local lib
  while read -r lib; do
    [ -n "$lib" ] && [ ! -e "$R$lib" ] && { mkdir -p "$R$(dirname "$lib")"; cp -L "$lib" "$R$lib"; }
  done < <(ldd "$f" 2>/dev/null | awk '/=> \// {print $3} /^\t\/[^ ]+ \(/ {print $1}')
}

is_elf() { [ "$(head -c 4 "$1" 2>/dev/null | od -An -c | tr -d ' \n')" = "177ELF" ]; }

build_initramfs() {
  local kdir=$1
  umask 022
  R="$OUT/rootfs"
  rm -rf "$R"
  mkdir -p "$R/bin" "$R/delta/modules" "$R/usr/bin" "$R/usr/sbin"
  cp /bin/busybox "$R/bin/busybox"
  cp "$HERE/guest-init.sh" "$R/init"
  cp "$HERE/run-one.sh" "$R/delta/run-one.sh"
  chmod +x "$R/init" "$R/delta/run-one.sh"
  cp "$kdir"/*.ko "$kdir/modules.list" "$R/delta/modules/"
  cp "$MANIFEST" "$R/delta/manifest.sh"
  echo "$ENV_LINES" >"$R/delta/env.sh"
  local t
  for t in candump cansend cangen canbusload cansequence canplayer; do
    [ -x "/usr/bin/$t" ] && add_elf "/usr/bin/$t"
  done
  [ -x /usr/sbin/tc ] && add_elf /usr/sbin/tc
  # systemd, only for a manifest with tests from tests/vcan_systemd/ (they run deltactd as a
  # service of a systemd user manager): the manager, systemctl, systemd-sysusers, their libraries and the
  # user units a manager needs to come up (default.target and what it pulls in).
  if grep -q "/tests/vcan_systemd/" "$MANIFEST" && [ -x /lib/systemd/systemd ]; then
    add_elf /lib/systemd/systemd
    add_elf /usr/bin/systemctl
    [ -x /usr/bin/systemd-sysusers ] && add_elf /usr/bin/systemd-sysusers
    mkdir -p "$R/usr/lib/systemd/user"
    for t in default.target basic.target sockets.target timers.target paths.target shutdown.target \
             exit.target systemd-exit.service app.slice background.slice session.slice; do
      [ -f "/usr/lib/systemd/user/$t" ] && cp "/usr/lib/systemd/user/$t" "$R/usr/lib/systemd/user/"
    done
    echo "initramfs_systemd 1" >>"$OUT/summary.txt"
  fi
  # dpkg, only for a manifest with the package test (tests/vcan_systemd/package_install.sh
  # installs the project's Debian packages with it): dpkg and the programs it runs (GNU tar
  # among them: dpkg-deb uses options busybox's tar lacks), and
  # systemd-tmpfiles for the package's postinst. In /usr/local/bin, first in the guest's
  # PATH (dpkg runs dpkg-deb and dpkg-split by name): busybox's applets dpkg and dpkg-deb
  # take the usual paths (and ash prefers its applets to any PATH: the test calls dpkg by
  # its full path).
  if grep -q "/tests/vcan_systemd/package_install.sh" "$MANIFEST"; then
    mkdir -p "$R/usr/local/bin"
    for t in /usr/bin/dpkg /usr/bin/dpkg-deb /usr/bin/dpkg-query /usr/bin/dpkg-split /usr/bin/dpkg-trigger \
             /bin/tar /sbin/ldconfig /sbin/start-stop-daemon /usr/bin/systemd-tmpfiles; do
      [ -x "$t" ] || continue
      add_elf "$t"
      cp -p "$R$t" "$R/usr/local/bin/"
    done
    echo "initramfs_dpkg 1" >>"$OUT/summary.txt"
  fi
  # The source tree (without VCS data and build trees) and the build tree without
  # objects, archives and CMake's bookkeeping, at the same absolute paths.
  local f
  while IFS= read -r -d '' f; do
    mkdir -p "$R$(dirname "$f")"
    cp -p "$f" "$R$f"
  done < <(find "$SOURCE" \( -path "$SOURCE/.git" -o -path "$SOURCE/build*" -o -path "$OUT" \) -prune -o -type f -print0)
  while IFS= read -r -d '' f; do
    if is_elf "$f"; then add_elf "$f"; else mkdir -p "$R$(dirname "$f")"; cp -p "$f" "$R$f"; fi
  done < <(find "$BUILD" \( -name CMakeFiles -o -name Testing -o -name '.ninja*' -o -path "$OUT" -o -name '_deps' \
             -o -name _CPack_Packages \) -prune \
             -o -type f ! -name '*.o' ! -name '*.a' ! -name '*.d' -print0)
  # The directories' modes as on the host, the trees' own and every one above them: a test
  # sees the permissions it would see natively (a checkout under a mode-0700 directory, as
  # mktemp -d makes, is one in the guest too; only a test running as another user notices).
  # The root's directories were made 0755 (umask 022 above): only the others are changed,
  # one chmod per mode.
  local d
  {
    find "$SOURCE" \( -path "$SOURCE/.git" -o -path "$SOURCE/build*" -o -path "$OUT" \) -prune -o -type d ! -perm 0755 -printf '%m %p\n'
    find "$BUILD" \( -name CMakeFiles -o -name Testing -o -path "$OUT" -o -name '_deps' \) -prune -o -type d ! -perm 0755 -printf '%m %p\n'
    for d in "$SOURCE" "$BUILD"; do
      while d=$(dirname "$d") && [ "$d" != / ]; do stat -c '%a %n' "$d"; done
    done
  } | awk -v r="$R" '{ m = $1; sub(/^[0-7]+ /, ""); if (m != "755") print m " " r $0 }' | sort -u |
    while read -r m d; do [ -d "$d" ] && chmod "$m" "$d"; done
  (cd "$R" && find . | busybox cpio -o -H newc 2>/dev/null) >"$OUT/initramfs.cpio"
  rm -rf "$R"
}

# Split the guest's result stream into one .log/.rc per test.
parse_serial() {
  local line name cur= running=
  : >"$OUT/guest-notes.txt"
  while IFS= read -r line; do
    line=${line%$'\r'}
    case "$line" in
      "@@DELTA-START "*) running=${line#@@DELTA-START } ;;
      "@@DELTA-BEGIN "*) cur=${line#@@DELTA-BEGIN }; running=; : >"$OUT/tests/$cur.b64" ;;
      "@@DELTA-END "*)
        set -- ${line#@@DELTA-END }
        name=$1; shift
        base64 -d <"$OUT/tests/$name.b64" >"$OUT/tests/$name.log" 2>/dev/null
        rm -f "$OUT/tests/$name.b64"
        echo "$*" >"$OUT/tests/$name.rc"
        cur= ;;
      "@@DELTA-BOOTED "*) echo "guest_uptime_at_boot ${line#@@DELTA-BOOTED }" >>"$OUT/summary.txt" ;;
      "@@DELTA-DONE "*) echo "guest_uptime_at_done ${line#@@DELTA-DONE }" >>"$OUT/summary.txt" ;;
      "@@DELTA-PROGRESS "*) ;;
      "@@DELTA-"*) echo "$line" >>"$OUT/guest-notes.txt" ;;
      *) [ -n "$cur" ] && echo "$line" >>"$OUT/tests/$cur.b64" ;;
    esac
  done <"$OUT/serial.txt"
  if [ -n "$running" ]; then
    # The guest ended while this test ran: it fails, with what the kernel said.
    {
      echo "the guest ended while vcan test '$running' was running (kernel panic, oops or time-out)."
      grep -A12 -E "Kernel panic|Oops|BUG:" "$OUT/console.log" | head -n 30
      echo "--- last lines of $OUT/console.log"; tail -n 15 "$OUT/console.log"
    } >"$OUT/tests/$running.log"
    echo "125 ?" >"$OUT/tests/$running.rc"
  fi
}

run_guest() {
  local kdir
  kdir=$("$HERE/kernel.sh") || { log "no guest kernel"; return 1; }
  local t0; t0=$(now)
  build_initramfs "$kdir" || { log "building the initramfs failed"; return 1; }
  echo "initramfs_seconds $(elapsed "$t0")" >>"$OUT/summary.txt"
  echo "initramfs_bytes $(stat -c %s "$OUT/initramfs.cpio")" >>"$OUT/summary.txt"
  local limit=$((TOTAL_TIMEOUT + ${DELTA_VCAN_BOOT_TIMEOUT:-120}))
  # The initramfs is unpacked into guest RAM: leave room for it and the tests.
  local mem=${DELTA_VCAN_MEM:-1024} need=$(($(stat -c %s "$OUT/initramfs.cpio") / 1048576 * 2 + 512))
  [ "$mem" -ge "$need" ] || mem=$need
  log "booting $(cat "$kdir/release") in QEMU (TCG), ${#NAMES[@]} tests, time limit ${limit} s"
  local t1; t1=$(now)
  : >"$OUT/serial.txt"
  # Host-side boot time: until the guest reports that the buses are up.
  (
    while ! grep -q '^@@DELTA-BOOTED' "$OUT/serial.txt" 2>/dev/null; do
      sleep 0.1
      [ -f "$OUT/.qemu-exited" ] && exit 0
    done
    echo "boot_seconds $(elapsed "$t1")" >>"$OUT/summary.txt"
  ) &
  local watcher=$!
  follow "$OUT/serial.txt" &
  local fpid=$!
  rm -f "$OUT/.qemu-exited"
  timeout -k 5 "$limit" qemu-system-x86_64 -accel tcg -cpu max -m "$mem" -smp "${DELTA_VCAN_SMP:-2}" \
    -kernel "$kdir/vmlinuz" -initrd "$OUT/initramfs.cpio" \
    -append "console=ttyS0 panic=-1 oops=panic loglevel=4 no_timer_check rdinit=/init ${DELTA_VCAN_KERNEL_ARGS:-}" \
    -display none -nodefaults -serial stdio -serial "file:$OUT/serial.txt" -no-reboot \
    </dev/null >"$OUT/console.log" 2>&1
  local qrc=$?
  : >"$OUT/.qemu-exited"
  sleep 0.5
  stop_follow "$fpid"
  wait "$watcher" 2>/dev/null
  rm -f "$OUT/.qemu-exited"
  echo "qemu_seconds $(elapsed "$t1")" >>"$OUT/summary.txt"
  echo "qemu_status $qrc" >>"$OUT/summary.txt"
  rm -f "$OUT/initramfs.cpio"
  parse_serial
  if [ $qrc -eq 124 ] || [ $qrc -eq 137 ]; then
    log "the guest did not finish within ${limit} s and was killed"
    echo "guest_killed timeout ${limit}" >>"$OUT/summary.txt"
  fi
  if grep -q "Kernel panic" "$OUT/console.log"; then
    log "the guest kernel panicked:"; grep -A3 "Kernel panic" "$OUT/console.log" | head -5 >&2
    echo "guest_panic 1" >>"$OUT/summary.txt"
  fi
  grep -q '^guest_uptime_at_done' "$OUT/summary.txt" || log "the guest ended before finishing the suite (see $OUT/console.log)"
  # The suite itself fails only when no test could start; a test the guest did not reach
  # fails on its own, with the reason.
  grep -q '^guest_uptime_at_boot' "$OUT/summary.txt" || { log "the guest did not boot (see $OUT/console.log)"; return 1; }
  return 0
}

case "$MODE" in
  auto) if can_native; then MODE=native; else MODE=guest; fi ;;
  native|guest) ;;
  *) log "unknown mode $MODE"; exit 2 ;;
esac
T0=$(now)
if [ "$MODE" = native ]; then run_native; st=$?; else run_guest; st=$?; fi
echo "mode $MODE" >>"$OUT/summary.txt"
echo "total_seconds $(elapsed "$T0")" >>"$OUT/summary.txt"
pass=0 fail=0 missing=0
for n in "${NAMES[@]}"; do
  if [ -f "$OUT/tests/$n.rc" ]; then
    if [ "$(cut -d' ' -f1 "$OUT/tests/$n.rc")" = 0 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); fi
  else missing=$((missing + 1)); fi
done
echo "tests ${#NAMES[@]} passed $pass failed $fail missing $missing" >>"$OUT/summary.txt"
cat "$OUT/summary.txt" >&2
exit $st
