#!/bin/bash
# The demo: writes a random-weight checkpoint in the official format, converts
# it into a weight blob, loads the blob in C++ and prints its summary.
# Usage (as root on Debian 12): bash examples/run_demo.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/install-deps.sh
build=${SHARP_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)" --target sharp_blob_info
mkdir -p weights_bin
ckpt=weights_bin/random_seed7.ckpt
blob=weights_bin/random_seed7.bin
echo "== 1. random official-format checkpoint (seed 7; NOT trained weights)"
/usr/bin/python3 codegen/sharp-random-checkpoint --seed 7 "$ckpt"
echo "== 2. convert to a weight blob"
/usr/bin/python3 codegen/sharp-convert "$ckpt" "$blob"
echo "== 3. load and validate the blob in C++"
"$build"/examples/sharp_blob_info "$blob"
