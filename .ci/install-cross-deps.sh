#!/bin/bash
# Installs what the cross stages need (.ci/cross.sh), from Debian's packages:
# the aarch64 and armhf cross compilers and qemu-user. Not part of the default
# test command (tests/run_all.sh). Idempotent; no network when all are there.
set -euo pipefail
pkgs=(g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user googletest)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
