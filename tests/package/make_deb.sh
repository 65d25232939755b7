#!/usr/bin/env bash
# make_deb.sh BUILD_DIR SOURCE_DIR: builds the Debian packages of BUILD_DIR with CPack
# (cmake/DeltaPackage.cmake) into BUILD_DIR/package and checks what is in them: the
# programs of each package, the unit, sysusers and tmpfiles files, the configuration as
# dpkg conffiles, the maintainer scripts, the dependencies (every shared library a program
# of the package needs belongs to a package it depends on). For the vcan guest, which
# installs them with dpkg (tests/vcan_systemd/package_install.sh), it also writes
# BUILD_DIR/package/dpkg-status: this machine's dpkg records of the packages they depend
# on (the guest's libraries are this machine's), so that dpkg checks the declared
# dependencies there against what is really installed.
set -uo pipefail
BUILD=$1 SOURCE=$2
OUT=$BUILD/package
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
rm -f "$OUT"/*.deb "$OUT/dpkg-status"
if ! cpack --config "$BUILD/CPackConfig.cmake" -B "$OUT" >"$OUT/cpack.log" 2>&1; then
  cat "$OUT/cpack.log"; echo "FAIL: cpack"; exit 1
fi
rm -rf "$OUT/_CPack_Packages"  # the staging trees (not for the guest's initramfs)
version=$(sed -n 's/^set(CPACK_PACKAGE_VERSION "\(.*\)")$/\1/p' "$BUILD/CPackConfig.cmake")
arch=$(dpkg --print-architecture)
main=$OUT/delta-ct_${version}_${arch}.deb sim=$OUT/delta-ct-sim_${version}_${arch}.deb
for d in "$main" "$sim"; do [ -f "$d" ] || { echo "FAIL: no $d ($(ls "$OUT"))"; exit 1; }; done
echo "packages: $(cd "$OUT" && ls -s *.deb | tr '\n' ' ')"

# contents: FILE... expected in DEB (paths as dpkg-deb -c prints them, without "./")
contains() {
  local deb=$1; shift
  local list; list=$(dpkg-deb -c "$deb" | awk '{ print $6 }' | sed 's|^\./||')
  for f in "$@"; do grep -qx "$f" <<<"$list" || fail "$(basename "$deb") lacks $f"; done
}
lacks() {
  local deb=$1; shift
  local list; list=$(dpkg-deb -c "$deb" | awk '{ print $6 }' | sed 's|^\./||')
  for f in "$@"; do grep -qx "$f" <<<"$list" && fail "$(basename "$deb") has $f (it belongs to the other package)"; done
}
prog=(deltactd deltactl delta-busload delta-capture delta-eds delta-ident delta-model delta-replay delta-rtbench delta-sync)
simprog=(delta-simdrive delta-validate delta-closedloop)
contains "$main" "${prog[@]/#/usr/bin/}" usr/lib/systemd/system/deltactd@.service usr/lib/sysusers.d/deltact.conf \
  usr/lib/tmpfiles.d/delta-ct.conf etc/delta-ct/robot.yaml etc/delta-ct/eds/delta-sim-drive.eds \
  usr/share/delta-ct/pose_frames.dbc
lacks "$main" "${simprog[@]/#/usr/bin/}"
contains "$sim" "${simprog[@]/#/usr/bin/}" usr/share/delta-ct/closedloop.yaml
lacks "$sim" usr/bin/deltactd
# the shipped files as in the source tree
x=$(mktemp -d)
trap 'rm -rf "$x"' EXIT
dpkg-deb -x "$main" "$x/main" && dpkg-deb -e "$main" "$x/main-control" && dpkg-deb -x "$sim" "$x/sim" ||
  { echo "FAIL: dpkg-deb cannot unpack the packages"; exit 1; }
cmp -s "$x/main/usr/lib/systemd/system/deltactd@.service" "$SOURCE/systemd/deltactd@.service" || fail "the packaged unit differs from systemd/deltactd@.service"
cmp -s "$x/main/usr/lib/sysusers.d/deltact.conf" "$SOURCE/systemd/deltact.sysusers" || fail "the packaged sysusers file differs"
cmp -s "$x/main/usr/lib/tmpfiles.d/delta-ct.conf" "$SOURCE/systemd/deltact.tmpfiles" || fail "the packaged tmpfiles file differs"
# the unit's ExecStart names the packaged program and configuration folder
exe=$(sed -n 's/^ExecStart=\([^ ]*\) .*/\1/p' "$x/main/usr/lib/systemd/system/deltactd@.service")
[ "$exe" = /usr/bin/deltactd ] || fail "the unit runs '$exe', not /usr/bin/deltactd"
[ -x "$x/main$exe" ] || fail "the unit's program $exe is not in the package"
# robot.yaml: config/delta.yaml with the status socket in the instance's runtime folder
grep -q '^  socket: /run/delta-ct/robot/status.sock ' "$x/main/etc/delta-ct/robot.yaml" || fail "robot.yaml: no status socket /run/delta-ct/robot/status.sock"
[ "$(grep -vc '^#' "$x/main/etc/delta-ct/robot.yaml")" = "$(grep -vc '^#' "$SOURCE/config/delta.yaml")" ] || fail "robot.yaml is not config/delta.yaml line for line"
# conffiles: everything under /etc, nothing else
(cd "$x/main" && find etc -type f | sed 's|^|/|' | sort) >"$x/etc-files"
sort "$x/main-control/conffiles" >"$x/conffiles"
cmp -s "$x/etc-files" "$x/conffiles" || fail "conffiles ($(tr '\n' ' ' <"$x/conffiles")) are not the files under /etc ($(tr '\n' ' ' <"$x/etc-files"))"
for s in postinst prerm postrm; do
  [ -x "$x/main-control/$s" ] || fail "no executable $s in delta-ct's control archive"
  sh -n "$x/main-control/$s" || fail "$s: sh -n"
done
grep -q "systemd-sysusers deltact.conf" "$x/main-control/postinst" || fail "postinst does not create the user"
# dependencies: every library a program needs directly (its ELF NEEDED entries) is in a
# package the package depends on, by name or by what it provides (libspdlog1.10 provides
# libspdlog1.10-fmt9, the name its shlibs give)
deps() { dpkg-deb -f "$1" Depends | tr ',' '\n' | sed 's/([^)]*)//; s/|.*//; s/ //g' | grep .; }
# provider NAME: the installed package that is NAME or provides it
dpkg-query -W -f='${db:Status-Abbrev} ${Package} ${Provides}\n' 2>/dev/null | awk '$1 == "ii" { $1 = ""; print }' >"$x/provides"
provider() {
  awk -v n="$1" '{ gsub(/\([^)]*\)/, ""); gsub(/,/, " "); for (i = 1; i <= NF; i++) if ($i == n) { print $1; exit } }' "$x/provides"
}
check_libs() {
  local deb=$1 root=$2 f lib path pkg p
  local prov=
  for p in $(deps "$deb"); do prov="$prov $(provider "$p")"; done
  for f in "$root"/usr/bin/*; do
    for lib in $(objdump -p "$f" | awk '$1 == "NEEDED" { print $2 }'); do
      path=$(ldd "$f" | awk -v l="$lib" '$1 == l { print $3 }')
      [ -n "$path" ] || { fail "$(basename "$f") needs $lib, which is not found"; continue; }
      pkg=$(dpkg -S "$(readlink -f "$path")" 2>/dev/null | head -n1 | cut -d: -f1)
      [ -n "$pkg" ] || pkg=$(dpkg -S "$path" 2>/dev/null | head -n1 | cut -d: -f1)
      [ -n "$pkg" ] || { fail "$(basename "$f") needs $path, which no package owns"; continue; }
      case " $prov " in *" $pkg "*) ;; *) fail "$(basename "$f") needs $lib of $pkg; $(basename "$deb") does not depend on it" ;; esac
    done
  done
}
check_libs "$main" "$x/main"
check_libs "$sim" "$x/sim"
grep -qx systemd <<<"$(deps "$main")" || fail "delta-ct does not depend on systemd (its maintainer scripts use systemd-sysusers)"
grep -qx delta-ct <<<"$(deps "$sim")" || fail "delta-ct-sim does not depend on delta-ct"
echo "delta-ct depends on: $(deps "$main" | tr '\n' ' ')"
echo "delta-ct-sim depends on: $(deps "$sim" | tr '\n' ' ')"
# the guest's dpkg records: this machine's, for every package depended on and, since dpkg
# checks the records' own dependencies too, for what those depend on in turn (of a choice
# "a | b", the first one installed here)
queue=$( (deps "$main"; deps "$sim") | sort -u | grep -vx delta-ct)
seen=' '
while [ -n "$queue" ]; do
  next=''
  for p in $queue; do
    q=$(provider "$p")
    [ -n "$q" ] || { fail "dependency $p is not installed on this machine"; continue; }
    case "$seen" in *" $q "*) continue ;; esac
    seen="$seen$q "
    dpkg-query -s "$q" >>"$OUT/dpkg-status" && echo >>"$OUT/dpkg-status"
    for alt in $(dpkg-query -W -f='${Pre-Depends},${Depends}\n' "$q" | tr ',' '\n' | sed 's/([^)]*)//g; s/:any//g; s/ //g' | grep .); do
      pick=''
      for a in $(tr '|' ' ' <<<"$alt"); do
        if [ -n "$(provider "$a")" ]; then pick=$a; break; fi
      done
      [ -n "$pick" ] || { fail "$q depends on $alt, none of it installed here"; continue; }
      next="$next $pick"
    done
  done
  queue=$next
done
echo "guest records: $(grep -c '^Package:' "$OUT/dpkg-status") packages"
[ $fails -eq 0 ] && echo "package: delta-ct and delta-ct-sim $version built and checked"
exit $((fails > 0))
