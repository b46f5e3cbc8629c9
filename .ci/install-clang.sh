#!/bin/bash
# Installs clang 14 and its runtime libraries (ASan, UBSan, libFuzzer) from
# Debian 12's packages, for .ci/sanitize.sh and .ci/fuzz.sh. Idempotent.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/install-missing.sh"
install_missing clang libclang-rt-14-dev
