#!/usr/bin/env bash
# Prints the directory holding a Debian kernel for the vcan guest: vmlinuz plus the
# modules the guest loads (modules.list gives their load order). The kernel package is
# the one linux-image-amd64 depends on, resolved now (Debian drops old kernel .debs);
# it is downloaded with `apt-get download` once and its extract cached under
#   ${DELTA_VCAN_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/delta-ct/vcan-kernel}/<package>/
# If the archive cannot be reached, the newest cached extract is used.
set -euo pipefail

CACHE=${DELTA_VCAN_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/delta-ct/vcan-kernel}
# Load order matters: can, can-raw, can-dev, vcan; sch_tbf lets a test limit a queue.
MODULES=(
  kernel/net/can/can.ko
  kernel/net/can/can-raw.ko
  kernel/drivers/net/can/dev/can-dev.ko
  kernel/drivers/net/can/vcan.ko
  kernel/net/sched/sch_tbf.ko
)

log() { echo "vcan-kernel: $*" >&2; }

newest_cached() {
  ls -1d "$CACHE"/linux-image-*/ 2>/dev/null | sort -V | tail -n 1 | sed 's:/$::'
}

pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ {print $2; exit}' || true)
if [ -z "$pkg" ]; then
  dir=$(newest_cached)
  if [ -n "$dir" ] && [ -f "$dir/.complete" ]; then
    log "cannot resolve linux-image-amd64 (apt-cache); using cached $(basename "$dir")"
    echo "$dir"; exit 0
  fi
  log "cannot resolve the package linux-image-amd64 depends on (apt-cache depends linux-image-amd64); run apt-get update"
  exit 1
fi

dir="$CACHE/$pkg"
if [ -f "$dir/.complete" ]; then echo "$dir"; exit 0; fi

mkdir -p "$CACHE"
work=$(mktemp -d "$CACHE/.fetch.XXXXXX")
trap 'rm -rf "$work"' EXIT
log "fetching $pkg (once; cached in $dir)"
if ! (cd "$work" && apt-get download "$pkg" >"$work/apt.log" 2>&1); then
  cat "$work/apt.log" >&2
  dir=$(newest_cached)
  if [ -n "$dir" ] && [ -f "$dir/.complete" ]; then
    log "download of $pkg failed; using cached $(basename "$dir")"
    echo "$dir"; exit 0
  fi
  log "download of $pkg failed and nothing is cached"
  exit 1
fi
deb=$(ls "$work"/*.deb)
mkdir -p "$work/x"
patterns=('./boot/vmlinuz-*')
for m in "${MODULES[@]}"; do patterns+=("./lib/modules/*/$m"); done
dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$work/x" --wildcards "${patterns[@]}"
mkdir -p "$work/out"
cp "$work"/x/boot/vmlinuz-* "$work/out/vmlinuz"
: >"$work/out/modules.list"
for m in "${MODULES[@]}"; do
  src=$(ls "$work"/x/lib/modules/*/"$m" 2>/dev/null | head -n 1)
  if [ -z "$src" ]; then log "module $m missing in $pkg"; exit 1; fi
  cp "$src" "$work/out/"
  basename "$m" >>"$work/out/modules.list"
done
basename "$(ls "$work"/x/boot/vmlinuz-*)" | sed 's/^vmlinuz-//' >"$work/out/release"
touch "$work/out/.complete"
rm -rf "$dir"
mv "$work/out" "$dir"
echo "$dir"
