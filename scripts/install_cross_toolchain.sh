#!/usr/bin/env bash
# Cross compilers and user-mode emulation for the ARM builds of the generated solvers
# (`dmpc-codegen generate --target aarch64-linux-gnu|arm-linux-gnueabihf`, tests/test_cross_arm.py).
# Debian/Ubuntu packages only; a no-op when they are installed. Needs root (or sudo) for apt-get.
set -euo pipefail
# The libc6-dev-*-cross packages (the targets' C library, also what qemu -L /usr/<triplet> runs
# against) are only recommended by the compilers, so they are named here.
# The host build (CMake, a C compiler, Python headers for the solver extensions, venv for
# `make`'s .venv) is named too, so a bare machine gets everything the tests compile with.
packages=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross gcc-arm-linux-gnueabihf libc6-dev-armhf-cross
          qemu-user cmake gcc make python3-dev python3-venv)
missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" \
    || missing+=("$package")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "install_cross_toolchain: apt-get not found; install ${missing[*]} by hand" >&2
  exit 1
fi
sudo=()
if [ "$(id -u)" -ne 0 ]; then
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -q
"${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
