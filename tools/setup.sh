#!/usr/bin/env bash
# Installs, from Debian's archive, everything the build, the tests and the demo use.
# Idempotent: packages already present are not touched and apt is not even called.
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build git pkg-config ca-certificates file
  libeigen3-dev libyaml-cpp-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libmujoco-dev libqhull-dev libgl-dev libopengl-dev libglx-dev
  libsystemd-dev libcli11-dev systemd
  python3 python3-numpy python3-matplotlib python3-sympy
  qemu-system-x86 busybox-static can-utils iproute2 rt-tests
  clang libclang-rt-14-dev clang-tidy
)

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${#missing[@]} package(s): ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
