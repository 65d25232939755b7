#!/usr/bin/env bash
# delta-eds check, as an integrator runs it: a data sheet alone, against the shipped
# configuration (every drive, one drive), against a configuration that names it in
# drives[].eds, a drive it refuses (exit 1) and a file that does not read (exit 2).
#   delta_eds_cli.sh DELTA_EDS SOURCE_DIR
set -u
EDS_TOOL=$1
SRC=$(cd "$2" && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
run() {  # run EXPECTED_RC ARGS...: output in $T/out
  local want=$1; shift
  "$EDS_TOOL" "$@" >"$T/out" 2>&1
  local rc=$?
  [ "$rc" = "$want" ] || { fail "delta-eds $* exited $rc, expected $want"; cat "$T/out"; }
}
has() { grep -qF -- "$1" "$T/out" || { fail "no '$1' in the output of the last run"; cat "$T/out"; }; }
has_re() { grep -qE -- "$1" "$T/out" || { fail "nothing matching '$1' in the output of the last run"; cat "$T/out"; }; }
SIM=$SRC/config/eds/delta-sim-drive.eds
ACME=$SRC/tests/canopen/eds/acme-x402.eds
TINY=$SRC/tests/canopen/eds/tiny-ts8.eds
CFG=$SRC/config/delta.yaml

run 0 check "$ACME"
has "ACME Motion X402, vendor 0x000000AC, product 0x00402001"

run 0 check "$SIM" --config "$CFG"
has "4 drive(s) checked (no drive names this file in drives[].eds: all)"
has "crank1: passes"
has "phi: passes"
grep -E -q "write 0x6007:00 Abort connection option code +INTEGER16 rw +3 \(0x0003\) +ok" "$T/out" ||
  fail "the 0x6007 write is not shown with its EDS type and value"
grep -E -q "write 0x1600:02 Mapped object 2 .* ok \(maps 0x607A:00 Target position\)" "$T/out" ||
  fail "the RPDO1 mapping entry is not shown with the object it maps"

run 0 check "$SIM" --config "$CFG" --drive phi
has "1 drive(s) checked"
has "phi (node 4)"
grep -q "crank1" "$T/out" && fail "--drive phi checked crank1 too"

# csp_offsets (the shipped default) needs mapping objects the tiny drive lacks
run 1 check "$TINY" --config "$CFG" --drive 2
has "refused: $TINY: 0x1601:00: not in the EDS, but the node writes it at boot"
has_re "crank2: [0-9]+ finding\(s\): deltactd refuses to start"

# a configuration that names the file: only that drive, and deltactd's own load agrees
sed -e "s|{name: crank3, node_id: 3,|{name: crank3, node_id: 3, pdo: csp_torque8, eds: $TINY,|" "$CFG" >"$T/robot.yaml"
grep -q "eds: $TINY" "$T/robot.yaml" || fail "the test could not add drives[].eds to the configuration"
run 0 check "$TINY" --config "$T/robot.yaml"
has "1 drive(s) checked (those whose drives[].eds is this file)"
has "crank3: passes"
has "not in the EDS: an optional object"
sed -i -e "s|pdo: csp_torque8, eds: $TINY|eds: $TINY|" "$T/robot.yaml"
run 1 check "$TINY" --config "$T/robot.yaml"
has_re "crank3: [0-9]+ finding\(s\)"

# a file that does not read
printf '[DeviceInfo]\nVendorNumber=0x1\n[6040]\nParameterName=cw\nDataType=0x0006\n' >"$T/bad.eds"
run 2 check "$T/bad.eds"
has "$T/bad.eds:3: [6040] has no AccessType"
run 2 check "$T/none.eds"
has "$T/none.eds:0: cannot read"

[ "$fails" = 0 ] && echo "delta-eds: all checks passed"
exit "$fails"
