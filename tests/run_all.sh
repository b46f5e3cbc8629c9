#!/bin/bash
# The whole test suite: installs dependencies, builds, runs every C++ and
# Python test through ctest. Usage (as root on Debian 12): bash tests/run_all.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/install-deps.sh
build=${SHARP_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 900
