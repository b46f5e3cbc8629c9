#!/bin/bash
# Installs what the cross stages need (.ci/cross.sh), from Debian's packages:
# the aarch64 and armhf cross compilers and qemu-user. Not part of the default
# test command (tests/run_all.sh). Idempotent; no network when all are there.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/install-missing.sh"
install_missing g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user googletest
