#!/bin/bash
# CI stage cross-aarch64 / cross-armhf: the C++ test suite (sharp_tests)
# cross-built with Debian's toolchain (platform/toolchains/) and run under
# qemu-user. GoogleTest is built from Debian's sources (/usr/src/googletest)
# for the target. The Python tests are not run here (they need the host's
# torch and run in tests/run_all.sh); the fixture blobs are made on the host
# by the same tools (the blob format is byte-order-fixed little-endian).
#
#   bash .ci/cross.sh aarch64|armhf          (docs/cross_builds.md)
#
# Every kernel set the target has is tested. The whole suite runs on the set
# the library picks on aarch64 (neon-fma), and the ops-level tests run a
# second time on the portable set (SHARP_KERNELS=generic). armhf (generic, its
# only set, the same code as aarch64's generic set) runs the ops-level tests
# and the single-agent GoldenBits test only: the whole suite under 32-bit
# emulation would take CI past its time limit; the multi-agent golden of the
# same generic code runs in the aarch64 stage. The GoldenBits tests check every set's end-to-end
# hash in every run, so the portable set's whole-step bits are checked too.
# Own build dir (SHARP_CROSS_BUILD_DIR, default build-cross-<arch>).
# SHARP_CROSS_FILTER: a gtest filter for a partial run by hand (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
arch=${1:?usage: cross.sh aarch64|armhf}
case "$arch" in
  aarch64) triple=aarch64-linux-gnu; sets=(neon generic) ;;
  armhf) triple=arm-linux-gnueabihf; sets=(generic) ;;
esac
# gtest filter per pass: the first set runs everything.
ops_tests="KernelDispatchTest.*:GemmTest.*:Shapes/*:OpsLayersTest.*:OpsMathTest.*"
case "$arch" in
  aarch64) filters=("*" "$ops_tests") ;;
  armhf) filters=("$ops_tests:EngineDeterminismTest.GoldenBits") ;;
  *) echo "cross.sh: unknown arch '$arch' (aarch64 or armhf)" >&2; exit 2 ;;
esac
start=$(date +%s)
bash .ci/install-deps.sh
bash .ci/install-cross-deps.sh
build=${SHARP_CROSS_BUILD_DIR:-build-cross-$arch}
toolchain=$PWD/platform/toolchains/$triple.cmake
jobs=$(nproc)
mkdir -p "$build"

# GoogleTest for the target, installed into the build dir.
gtest=$PWD/$build/gtest
if [ ! -f "$gtest/lib/cmake/GTest/GTestConfig.cmake" ]; then
  cmake -S /usr/src/googletest -B "$build/gtest-build" -DCMAKE_TOOLCHAIN_FILE="$toolchain" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$gtest" -DBUILD_GMOCK=ON -DINSTALL_GTEST=ON >/dev/null
  cmake --build "$build/gtest-build" -j"$jobs" >/dev/null
  cmake --install "$build/gtest-build" >/dev/null
fi

# Eigen is header-only: the host's package config serves the target. Of the
# benchmarks only sharp_count_steps (no Google Benchmark for the target) is
# configured, for tests/bench/count_instructions.sh; the stage does not build it.
cmake -S . -B "$build" -DCMAKE_TOOLCHAIN_FILE="$toolchain" -DCMAKE_BUILD_TYPE=Release \
  -DGTest_DIR="$gtest/lib/cmake/GTest" -DEigen3_DIR=/usr/share/eigen3/cmake \
  -DSHARP_BUILD_TESTS=ON -DSHARP_BUILD_EXAMPLES=OFF -DSHARP_BUILD_BENCHMARKS=ON -DSHARP_BENCH_COUNT_ONLY=ON \
  >/dev/null
cmake --build "$build" --target sharp_tests -j"$jobs"
echo "cross-$arch: built sharp_tests in $(($(date +%s) - start)) s"

SHARP_PYTHON=/usr/bin/python3 bash tests/make_test_blobs.sh "$build/testdata" >/dev/null
built=$(date +%s)

qemu=(qemu-"${arch/armhf/arm}" -L /usr/$triple)
# Left out of the CI run, by name: under qemu-user every NEON FMLA is four
# calls of softfloat's float32_muladd, so an engine step runs 60-340x slower
# than natively, and the whole suite would take about 2.6 core-hours (78 min on
# the 2 cores: past CI's limit). These 27 tests are 93 % of that time; each is
# an engine-level behaviour test (long streams, sweeps, heap counting, slots,
# presets' streams, thread-count determinism at full capacity) that runs
# natively in tests/run_all.sh and under the sanitizers. Every ops-level test,
# both GoldenBits tests (single- and multi-agent end-to-end bits per kernel
# set), ParallelEngineTest.OneAndTwoWorkersGiveTheSameBits (thread-count
# determinism) and all the other tests run here. SHARP_CROSS_ALL=1 runs
# everything (by hand; ~80 min on 2 cores). Figures: native ms on the
# reference machine; emulated seconds measured, or estimated as 250x native.
excluded=(
  'HardeningLongStream.OneHourOfStepsNoLeaksFiniteSameHashTwice  # 11876 ms native, ~2969 s emulated'
  'WorstScene.MultiAgentEngineProfileCall  # 8 worst rows twice; 274 s emulated (aarch64, each kernel set)'
  'WorstScene.WorldEngineProfileCall  # 16 worst targets; 115 s emulated (aarch64, each kernel set)'
  'HardeningSweep.MultiAgentEngineEveryFieldEveryMagnitude  # 9193 ms native, ~2298 s emulated'
  'HardeningSweep.WorldEngineEveryFieldEveryMagnitude  # 2232 ms native, ~558 s emulated'
  'BlobLoader.EverySingleByteFlipIsRejected  # 2149 ms native, ~537 s emulated'
  'WorldEnginePresets.Av1StreamsInBothQuirkModes  # 1444 ms native, ~361 s emulated'
  'MultiAgentHeapTest.NoAllocationAfterInitSerialAndThreaded  # 1408 ms native, ~352 s emulated'
  'MultiAgentDeterminismTest.OneAndTwoWorkersGiveTheSameBits  # 973 ms native, ~243 s emulated'
  'WorldEngineDeterminism.TwoEnginesSameInputsSameBits  # 812 ms native, ~203 s emulated'
  'WorldEnginePresets.NuscenesStreamsInBothQuirkModes  # 628 ms native, ~157 s emulated'
  'ParallelEngineTest.StepManyEqualsStepOnEachStream  # 452 ms native, ~113 s emulated'
  'MultiAgentEngineDeterminism.OneAndTwoThreadsAndTwoEnginesSameBits  # 437 ms native, ~101 s emulated'
  'EngineHeapTest.NoAllocationAfterInitAtFullCapacity  # 270 ms native, ~92 s emulated'
  'PresetBlobTest.EachEngineTakesOnlyItsOwnPresetsBlob  # 289 ms native, ~72 s emulated'
  'WorldEngineHeap.NoAllocationDuringSteps  # 268 ms native, ~67 s emulated'
  'PresetEngineTest.Av1StreamNoHeapDeterministic  # 263 ms native, ~66 s emulated'
  'WorldEngineParallel.SameBitsForEveryWorkerCountAndAsOneTargetAfterAnother  # 217 ms native, ~54 s emulated'
  'PresetEngineTest.NuscenesStreamNoHeapDeterministic  # 194 ms native, ~48 s emulated'
  'WorldEngineTiming.MarksEveryBlockBalancedPerWorkerAndChangesNothing  # 174 ms native, ~44 s emulated'
  'MultiAgentEngineOutput.FixedRowsEqualTheModelWithFixedStreams  # 190 ms native, ~42 s emulated'
  'ParallelEngineTest.NoHeapOnTheStepPathWithThreads  # 135 ms native, ~34 s emulated'
  'HardeningContainment.BadNonTargetIsDroppedAndNamedTargetsPredictedAsIfAbsent  # 202 ms native, ~31 s emulated'
  'EngineDeterminismTest.SameInputsSameBits  # 155 ms native, ~31 s emulated'
  'MultiAgentEngineHeap.NoAllocationDuringSteps  # 153 ms native, ~27 s emulated'
  'MultiAgentEngineRows.NewAgentEvictsTheLeastRecentAbsentOneNeverARow  # 69 ms native, ~23 s emulated'
  'WorldEngineSlots.FullSlotsEvictTheLeastRecentAbsentTrackNeverAPresentOne  # 89 ms native, ~22 s emulated'
)
exclude=""
if [ "${SHARP_CROSS_ALL:-0}" != 1 ]; then
  for t in "${excluded[@]}"; do exclude+="${exclude:+:}${t%% *}"; done
fi
export SHARP_TESTDATA="$PWD/$build/testdata"
status=0
for ((p = 0; p < ${#sets[@]}; p++)); do
  set=${sets[$p]}
  filter="${SHARP_CROSS_FILTER:-${filters[$p]}}${exclude:+-$exclude}"
  t0=$(date +%s)
  # Four gtest shards per core, at most one qemu process per core at a time:
  # gtest deals the tests to shards round-robin, so with one shard per core a
  # few slow tests can leave one core idle for minutes.
  shards=$((4 * jobs))
  rm -f "$build"/cross."$set".*.log "$build"/cross."$set".*.rc
  for ((i = 0; i < shards; i++)); do
    while (($(jobs -rp | wc -l) >= jobs)); do wait -n || true; done
    (
      SHARP_KERNELS=$set GTEST_TOTAL_SHARDS=$shards GTEST_SHARD_INDEX=$i "${qemu[@]}" "$build/tests/sharp_tests" \
        --gtest_filter="$filter" >"$build/cross.$set.$i.log" 2>&1
      echo $? >"$build/cross.$set.$i.rc"
    ) &
  done
  wait
  for ((i = 0; i < shards; i++)); do
    [ "$(cat "$build/cross.$set.$i.rc" 2>/dev/null)" = 0 ] || { status=1; echo "cross-$arch: shard $i of set $set failed"; }
  done
  cat "$build"/cross."$set".*.log >"$build/cross.$set.log"
  grep -E "^\[  FAILED  \]" "$build/cross.$set.log" || true
  awk '/^\[==========\] [0-9]+ tests? from .* ran/ {r += $2} /^\[  PASSED  \]/ {p += $4}
       /^\[  SKIPPED \] [0-9]+ tests?,/ {k += $4} END {printf "cross: %d tests ran, %d passed, %d skipped\n", r, p, k}' \
    "$build/cross.$set.log"
  echo "cross-$arch: kernel set $set (${SHARP_CROSS_FILTER:-${filters[$p]}}; $(tr -cd : <<<"${exclude:+:$exclude}" | wc -c) left out): $(($(date +%s) - t0)) s"
done
end=$(date +%s)
echo "cross-$arch: tests took $((end - built)) s; stage elapsed $((end - start)) s; status $status"
# CPU time of the stage (user, system; this shell, then its children): on a
# shared machine the load-independent figure.
times
exit "$status"
