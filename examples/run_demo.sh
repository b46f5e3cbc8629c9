#!/bin/bash
# The demo: the real pipeline end to end, with RANDOM weights.
#
#   1. a random-weight checkpoint in the official format (seed 7; NOT trained),
#   2. converted into a weight blob,
#   3. validated by the C++ loader (sharp_blob_info),
#   4. the real Argoverse 2 scenario in tests/data/av2/ imported into a
#      sharp-scenario file (codegen/av2-import),
#   5. replayed through the world-frame step API (sharp_replay): prediction
#      times 1..10 s for the focal and the scored track, with metrics, timing,
#      one SVG per step in weights_bin/demo_svg/ and the output hash,
#   6. the same scenario through the multi-agent model (a random MA checkpoint,
#      seed 7): the focal and the scored track as the rows of one scene, K = 6
#      joint worlds with their probabilities, the official MA metrics per step,
#      SVGs of the worlds in weights_bin/demo_svg_ma/ and the output hash.
#
# The weights are random, so the predicted trajectories and the metrics are
# meaningless; everything else (import, preprocessing, model, streams, world
# frame) is the real pipeline. For real predictions convert the official
# checkpoint instead (docs/converting_checkpoints.md) and pass its blob to
# sharp_replay --weights.
#
# Usage (as root on Debian 12): bash examples/run_demo.sh
# After the build it takes well under a minute (the conversion ~10 s, the
# replay a few seconds).
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/install-deps.sh
build=${SHARP_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)" --target sharp_blob_info sharp_replay
mkdir -p weights_bin
ckpt=weights_bin/random_seed7.ckpt
blob=weights_bin/random_seed7.bin
scenario_dir=tests/data/av2/0a1e6f0a-1817-4a98-b02e-db8c9327d151
scenario=weights_bin/demo_av2.scenario
svg=weights_bin/demo_svg
ma_ckpt=weights_bin/random_ma_seed7.ckpt
ma_blob=weights_bin/random_ma_seed7.bin
ma_svg=weights_bin/demo_svg_ma
echo "== 1. random official-format checkpoint (seed 7; NOT trained weights)"
/usr/bin/python3 codegen/sharp-random-checkpoint --seed 7 "$ckpt"
echo "== 2. convert to a weight blob"
/usr/bin/python3 codegen/sharp-convert "$ckpt" "$blob"
echo "== 3. load and validate the blob in C++"
"$build"/examples/sharp_blob_info "$blob"
echo "== 4. import the real AV2 scenario $(basename "$scenario_dir")"
codegen/av2-import/av2-import "$scenario_dir" "$scenario"
echo "== 5. replay it through the world-frame step API"
echo "   THE WEIGHTS ARE RANDOM (not trained): the predictions are meaningless,"
echo "   but the pipeline (import, preprocessing, model, streams, world frame) is the real one."
rm -rf "$svg"
"$build"/examples/sharp_replay "$scenario" --weights "$blob" --svg "$svg"
echo "== 6. the multi-agent model: joint worlds for the focal and the scored track (random MA weights)"
/usr/bin/python3 codegen/sharp-random-checkpoint --multi-agent --seed 7 "$ma_ckpt"
/usr/bin/python3 codegen/sharp-convert "$ma_ckpt" "$ma_blob"
rm -rf "$ma_svg"
"$build"/examples/sharp_replay "$scenario" --weights "$ma_blob" --multi-agent --svg "$ma_svg"
echo "== done: one SVG per prediction time in $svg/ (open step_01.svg ... step_10.svg in a browser),"
echo "   the multi-agent worlds in $ma_svg/"
