#!/bin/bash
# Installs clang 14 and its runtime libraries (ASan, UBSan, libFuzzer) from
# Debian 12's packages, for .ci/sanitize.sh and .ci/fuzz.sh. Idempotent.
set -euo pipefail
pkgs=(clang libclang-rt-14-dev)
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
