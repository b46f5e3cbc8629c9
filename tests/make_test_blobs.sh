#!/bin/bash
# Test fixture: random official-format checkpoints, their blobs, and the
# tensor values the blobs must hold (computed independently of the converter).
# Usage: tests/make_test_blobs.sh OUT_DIR   (run from the repository root)
set -euo pipefail
out=${1:?usage: make_test_blobs.sh OUT_DIR}
py=${SHARP_PYTHON:-/usr/bin/python3}
mkdir -p "$out"
for spec in "1 rt_seed1" "2 rt_seed2_unbiased --no-biased-interaction"; do
  set -- $spec
  seed=$1 name=$2; shift 2
  if [[ ! -f "$out/$name.ckpt" ]]; then
    "$py" codegen/sharp-random-checkpoint --seed "$seed" "$@" "$out/$name.ckpt"
  fi
  "$py" codegen/sharp-convert "$out/$name.ckpt" "$out/$name.bin" --emit-cpp "$out/$name.cpp"
  PYTHONPATH=codegen "$py" tests/python/expected_tensors.py "$out/$name.ckpt" "$out/$name.expected"
done
echo "test blobs ready in $out"
