#!/bin/sh
# package_install.sh: the project's Debian packages installed with dpkg in the vcan guest,
# and the service deltactd@robot run from what they installed against the simulated
# drives; then removed and purged. The packages are built and checked natively first by the
# CTest test package.deb (tests/package/make_deb.sh, cmake/DeltaPackage.cmake), which also
# writes BUILD/package/dpkg-status: the build machine's dpkg records of the packages they
# depend on and of what those depend on in turn, whose libraries the guest has (the guest's
# libraries are the build machine's), so that dpkg checks the declared dependencies here
# against what is really there.
#   1. dpkg -i delta-ct delta-ct-sim: both "install ok installed"; the postinst made the
#      user deltact (sysusers.d) and the folders (tmpfiles.d); /etc/delta-ct/robot.yaml a
#      conffile;
#   2. the integrator's edit of /etc/delta-ct/robot.yaml for this bench: the vcan bus,
#      the 2 s heartbeat time-outs and 1 s SDO time-out of the other guest scenarios (an
#      emulated guest stalls for hundreds of ms);
#   3. deltactd@robot started by a systemd manager from the packaged unit, program and
#      configuration: READY=1 once the drives are enabled, deltactl answers on the packaged
#      configuration's socket /run/delta-ct/robot/status.sock (the manager's runtime folder
#      is /run, as a system manager's), the trajectory under way, then systemctl stop: a
#      controlled stop, exit 0, Result=success; the packaged delta-capture checks the bus;
#   4. dpkg -r: the programs gone, the edited conffile kept; dpkg -P: the configuration and
#      the instances' state folders gone.
# The unit as tests/vcan_systemd/systemd_restart.sh runs it (a user manager, the drop-in
# 50-vcan-test.conf.in for the lock-step SYNC option and the log file only), with the
# packaged /usr/bin/deltactd. Waits are bounded in SYNC cycles or on the manager, as there.
set -u
. "$DELTA_SOURCE_DIR/tests/vcan_faults/lib.sh"
NAME=package_install
INST=robot
UNIT=deltactd@$INST.service
HERE=$FS/tests/vcan_systemd
PKG=$FB/package
SYNC_PID='' SIMD_PID='' MADE_DPKG='' DUMPING=''
. "$HERE/manager.sh"
export PATH=/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin  # dpkg before busybox's applet (tools/vcan/run-suite.sh)

if [ "${DELTA_VCAN_MODE:-}" != guest ]; then
  echo "package_install: runs only in the vcan guest (it installs packages, changes /etc, /run and the cgroup mounts); not run (mode ${DELTA_VCAN_MODE:-?})"
  exit 0
fi
# Debian's dpkg by its full path: busybox ash runs its own dpkg applet for a bare "dpkg"
# whatever PATH says (tools/vcan/run-suite.sh puts Debian's in /usr/local/bin).
DPKG=/usr/local/bin/dpkg DPKGQ=/usr/local/bin/dpkg-query
for t in "$DPKG" "$DPKGQ" /usr/local/bin/dpkg-deb; do
  [ -x "$t" ] || { echo "FAIL: no $t in the guest (tools/vcan/run-suite.sh puts it there for this test)"; exit 1; }
done
[ -x "$MGR_SYSTEMD" ] && command -v systemctl >/dev/null || { echo "FAIL: no systemd in the guest"; exit 1; }
set -- "$PKG"/delta-ct_*.deb
MAIN=$1
set -- "$PKG"/delta-ct-sim_*.deb
SIM=$1
[ -f "$MAIN" ] && [ -f "$SIM" ] && [ -f "$PKG/dpkg-status" ] ||
  { echo "FAIL: no packages in $PKG (the CTest test package.deb builds them: ctest -R package.deb)"; exit 1; }
mkdir -p "$NAME" && cd "$NAME" || exit 1

cleanup() {
  mgr_stop
  [ -n "$SYNC_PID" ] && { kill -TERM "$SYNC_PID" 2>/dev/null; wait "$SYNC_PID"; }
  [ -n "$SIMD_PID" ] && { kill -TERM "$SIMD_PID" 2>/dev/null; wait "$SIMD_PID"; }
  SYNC_PID='' SIMD_PID=''
  [ -n "$DUMPING" ] && vcan_stop_candump
  DUMPING=''
  if [ -n "$MADE_DPKG" ]; then
    "$DPKG" --purge delta-ct-sim delta-ct >/dev/null 2>&1
    rm -rf /var/lib/dpkg /etc/delta-ct /var/lib/delta-ct /var/log/delta-ct
  fi
  mgr_cleanup
}
give_up() {
  fail "$1"
  [ -n "$MGR_UNIT" ] && show_unit
  cleanup
  echo "--- dpkg.log"; tail -n 30 dpkg.log 2>/dev/null
  echo "--- manager.log"; tail -n 30 manager.log 2>/dev/null
  echo "--- node.log"; tail -n 30 node.log 2>/dev/null
  echo "--- simdrive.log"; tail -n 10 simdrive.log 2>/dev/null
  exit 1
}
status_of() { "$DPKGQ" -W -f='${Status}' "$1" 2>/dev/null; }

# ---- 1. install ---------------------------------------------------------------------
# The manager's runtime folder /run: the unit's RuntimeDirectory= is then
# /run/delta-ct/robot, where the packaged configuration puts the status socket.
mgr_prepare /run
[ -e /var/lib/dpkg ] && give_up "the guest has a dpkg database already"
MADE_DPKG=1
mkdir -p /var/lib/dpkg/info /var/lib/dpkg/updates /var/lib/dpkg/triggers
cp "$PKG/dpkg-status" /var/lib/dpkg/status
: >/var/lib/dpkg/available
say "dpkg $("$DPKG" --version | head -n1 | sed 's/.*version \([^ ]*\).*/\1/'); records of $(grep -c '^Package:' /var/lib/dpkg/status) packages depended on: $(sed -n 's/^Package: //p' /var/lib/dpkg/status | tr '\n' ' ')"
"$DPKG" -i "$MAIN" "$SIM" >dpkg.log 2>&1 || give_up "dpkg -i $(basename "$MAIN") $(basename "$SIM") failed: $(grep -i "error\|depend" dpkg.log | head -n 3)"
for p in delta-ct delta-ct-sim; do
  [ "$(status_of $p)" = "install ok installed" ] || fail "$p: '$(status_of $p)', not 'install ok installed'"
done
say "installed: delta-ct $("$DPKGQ" -W -f='${Version}' delta-ct), delta-ct-sim $("$DPKGQ" -W -f='${Version}' delta-ct-sim)"
id deltact >/dev/null 2>&1 || fail "the postinst did not create the user deltact"
if command -v systemd-tmpfiles >/dev/null; then
  for d in /var/lib/delta-ct /var/log/delta-ct /run/delta-ct; do [ -d "$d" ] || fail "the postinst did not create $d (tmpfiles.d)"; done
fi
"$DPKGQ" -W -f='${Conffiles}\n' delta-ct | grep -q "^ /etc/delta-ct/robot.yaml " || fail "/etc/delta-ct/robot.yaml is not a conffile of delta-ct"
for f in /usr/bin/deltactd /usr/bin/deltactl /usr/bin/delta-sync /usr/bin/delta-capture /usr/bin/delta-simdrive; do
  [ -x "$f" ] || fail "$f is not installed"
done
UNITFILE=/usr/lib/systemd/system/deltactd@.service
[ -f "$UNITFILE" ] || give_up "no $UNITFILE"
say "user $(id deltact 2>&1); unit $UNITFILE; conffiles: $("$DPKGQ" -W -f='${Conffiles}' delta-ct | awk '{ print $1 }' | tr '\n' ' ')"

# ---- 2. the integrator's edit of the instance's configuration -----------------------
CFG=/etc/delta-ct/$INST.yaml
sed -i -e "s|^  interface: can0 |  interface: $NIF |" -e "s|^  sdo_timeout_ms: 100 |  sdo_timeout_ms: 1000 |" \
  -e "s|^    consumer_heartbeat_ms: 300 |    consumer_heartbeat_ms: 2000 |" -e "s|^    heartbeat_timeout_ms: 0 |    heartbeat_timeout_ms: 2000 |" \
  -e "s|^\(  - {name: [a-z0-9]*, node_id: [0-9]*,\)|\1 consumer_heartbeat_ms: 2000, heartbeat_timeout_ms: 2000,|" "$CFG"
[ "$(grep -c "consumer_heartbeat_ms: 2000.*heartbeat_timeout_ms: 2000\|^    consumer_heartbeat_ms: 2000 \|^    heartbeat_timeout_ms: 2000 " "$CFG")" -eq 5 ] &&
  grep -q "^  sdo_timeout_ms: 1000 " "$CFG" || give_up "$CFG: the time-outs not found where config/delta.yaml has them"
grep -q "^  interface: $NIF " "$CFG" || give_up "$CFG has no 'interface: can0' line to set"
SOCK=$(sed -n 's/^  socket: \([^ ]*\) .*/\1/p' "$CFG")
[ "$SOCK" = /run/delta-ct/$INST/status.sock ] || fail "the packaged configuration's socket is '$SOCK'"
PERIOD=$(sed -n 's/^  period_us: \([0-9]*\).*/\1/p' "$CFG")

# ---- 3. deltactd@robot from the packaged unit ----------------------------------------
mkdir -p "$XDG_RUNTIME_DIR/systemd/user/deltactd@.service.d"
cp "$UNITFILE" "$XDG_RUNTIME_DIR/systemd/user/"
: >node.log
sed -e "s|@NODE@|/usr/bin/deltactd|" -e "s|@IFACE@|$NIF|" -e "s|@LOG@|$PWD/node.log|" "$HERE/50-vcan-test.conf.in" \
  >"$XDG_RUNTIME_DIR/systemd/user/deltactd@.service.d/50-vcan-test.conf"
mgr_start "$UNIT" || give_up "the systemd user manager did not come up with $UNIT"
say "$UNIT: $(prop FragmentPath) + $(prop DropInPaths); ExecStart $(prop ExecStart | sed -n 's/.*argv\[\]=\([^;]*\);.*/\1/p')"
vcan_start_candump "$NIF" bus.log || give_up "candump does not start"
DUMPING=1
before=$(vcan_receivers "$NIF")
/usr/bin/delta-simdrive --iface "$NIF" --node-config "$CFG" --lockstep --rate 2000 >simdrive.log 2>&1 &
SIMD_PID=$!
vcan_wait_receivers "$NIF" $((before + 1)) || give_up "delta-simdrive does not listen"
/usr/bin/delta-sync --iface "$NIF" --period-us "$PERIOD" --stall-ms 2000 --min-cycle-us "$PERIOD" \
  --wait 0x181,0x182,0x183,0x184,0x281,0x282,0x283,0x284,0x201,0x202,0x203,0x204,0x301,0x302,0x303,0x304 \
  >sync.log 2>&1 &
SYNC_PID=$!
sctl --runtime add-wants default.target "$UNIT" >/dev/null 2>&1 && sctl daemon-reload || give_up "systemctl add-wants failed"
T_START=$(cut -d' ' -f1 /proc/uptime)
sctl start --no-block "$UNIT" || give_up "systemctl start $UNIT failed"
wait_active 0 60 || give_up "$UNIT not active 60 s after the start"
say "active (READY=1) $(fault_since "$T_START") s after systemctl start, main PID $(prop MainPID)"
grep -q "all drives in operation enabled: ready" node.log || fail "READY=1 before the node's 'ready'"
st=$(/usr/bin/deltactl --socket "$SOCK" status 2>&1 | head -n1)
case "$st" in "state: running"*) ;; *) fail "deltactl status on $SOCK says '$st', expected running" ;; esac
say "deltactl status: $st"
vcan_wait_syncs bus.log 60 || give_up "the trajectory does not advance after READY=1 (no 60 SYNC cycles)"
sctl stop "$UNIT" || fail "systemctl stop $UNIT failed"
wait_gone 30 || give_up "still $(prop ActiveState) 30 s after systemctl stop"
END_ST="$(prop ActiveState) $(prop Result) code=$(prop ExecMainCode) status=$(prop ExecMainStatus)"
say "stopped: $END_ST"
[ "$(prop Result)" = success ] && [ "$(prop ExecMainStatus)" = 0 ] || fail "the stop ended $END_ST, not success with exit 0"
grep -q "controlled stop complete" node.log || fail "no controlled stop in the node's log"
mgr_stop
kill -TERM "$SYNC_PID" 2>/dev/null; wait "$SYNC_PID"
kill -TERM "$SIMD_PID" 2>/dev/null; wait "$SIMD_PID"
SYNC_PID='' SIMD_PID=''
vcan_stop_candump
DUMPING=''
/usr/bin/delta-capture bus.log --config "$CFG" --expect-mode all:csp --expect-nmt start --expect-state all:operation_enabled \
  --min-enabled-cycles 40 --expect-no-emcy --allow-emcy 0x8130 >capture.txt 2>&1 ||
  { fail "delta-capture: exit $?"; grep -v "^CAPTURE" capture.txt | tail -n 20; }
say "capture: $(awk -F'\t' '$1 == "CAPTURE" && $2 == "frames" { f = $3 } $1 == "CAPTURE" && $2 == "enabled_cycles" { e = $3 } END { print f " frames, " e " SYNC cycles with every drive enabled" }' capture.txt)"

# ---- 4. remove, purge -----------------------------------------------------------------
"$DPKG" -r delta-ct-sim delta-ct >>dpkg.log 2>&1 || fail "dpkg -r failed: $(tail -n 3 dpkg.log)"
[ "$(status_of delta-ct)" = "deinstall ok config-files" ] || fail "after dpkg -r delta-ct is '$(status_of delta-ct)'"
[ -e /usr/bin/deltactd ] && fail "dpkg -r left /usr/bin/deltactd"
[ -e "$UNITFILE" ] && fail "dpkg -r left $UNITFILE"
grep -q "^  interface: $NIF " "$CFG" 2>/dev/null || fail "dpkg -r did not keep the edited $CFG"
"$DPKG" -P delta-ct-sim delta-ct >>dpkg.log 2>&1 || fail "dpkg -P failed: $(tail -n 3 dpkg.log)"
[ -z "$(status_of delta-ct)" ] || [ "$(status_of delta-ct)" = "unknown ok not-installed" ] || fail "after dpkg -P delta-ct is '$(status_of delta-ct)'"
[ -e "$CFG" ] && fail "dpkg -P left $CFG"
[ -e /var/lib/delta-ct ] && fail "dpkg -P left /var/lib/delta-ct"
say "removed (the edited robot.yaml kept), purged (configuration and state folders gone)"
cleanup
if [ "$FAULT_RC" -eq 0 ]; then say "passed"; fi
exit "$FAULT_RC"
