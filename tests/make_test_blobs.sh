#!/bin/bash
# Test fixture: random official-format checkpoints, their blobs, and the
# tensor values the blobs must hold (computed independently of the converter).
# Usage: tests/make_test_blobs.sh OUT_DIR   (run from the repository root)
# Each blob NAME.bin gets its companion NAME.pack (codegen/sharp-pack) and, but
# the unbiased one, its single-file panel form NAME.single.bin
# (codegen/sharp-pack --single-file).
# rt_seed1 (AV2), rt_seed2_unbiased (AV2 without the same-instance bias) and
# rt_ma_seed4 (AV2 multi-agent). The C++ source of a blob (--emit-cpp, ~5x the
# blob) is written for the single-agent ones only: one variant exercises it.
set -euo pipefail
out=${1:?usage: make_test_blobs.sh OUT_DIR}
py=${SHARP_PYTHON:-/usr/bin/python3}
mkdir -p "$out"
for spec in "1 rt_seed1 cpp" "2 rt_seed2_unbiased cpp --no-biased-interaction" "4 rt_ma_seed4 - --multi-agent"; do
  set -- $spec
  seed=$1 name=$2 cpp=$3; shift 3
  if [[ ! -f "$out/$name.ckpt" ]]; then
    "$py" codegen/sharp-random-checkpoint --seed "$seed" "$@" "$out/$name.ckpt"
  fi
  emit=()
  [[ $cpp == cpp ]] && emit=(--emit-cpp "$out/$name.cpp")
  "$py" codegen/sharp-convert "$out/$name.ckpt" "$out/$name.bin" "${emit[@]}"
  "$py" codegen/sharp-pack "$out/$name.bin" "$out/$name.pack"  # its packed weight panels
  [[ $name == rt_seed2_unbiased ]] || "$py" codegen/sharp-pack --single-file "$out/$name.bin" "$out/$name.single.bin"
  PYTHONPATH=codegen "$py" tests/python/expected_tensors.py "$out/$name.ckpt" "$out/$name.expected"
done
# One blob per other preset (tests/cpp/test_presets.cpp): AV1, nuScenes and the
# custom D = 64 / 4 heads / K = 4 / depths 2-2-1-1 set over AV2 data.
for spec in "21 rt_av1_seed21 --preset av1" "22 rt_nus_seed22 --preset nus" \
            "23 rt_custom_seed23 --preset av2 --embed-dim 64 --num-heads 4 --num-modes 4 --encoder-depth 2 --decoder-depth 2 --target-blocks 1 --interaction-blocks 1"; do
  set -- $spec
  seed=$1 name=$2; shift 2
  if [[ ! -f "$out/$name.ckpt" ]]; then
    "$py" codegen/sharp-random-checkpoint --seed "$seed" "$@" "$out/$name.ckpt"
  fi
  "$py" codegen/sharp-convert "$out/$name.ckpt" "$out/$name.bin"
  "$py" codegen/sharp-pack --single-file "$out/$name.bin" "$out/$name.single.bin"
done
echo "test blobs ready in $out"
