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
# Left out, by name, because the emulation makes them impossibly slow (each
# runs natively in tests/run_all.sh):
#   (none at present)
exclude=""
export SHARP_TESTDATA="$PWD/$build/testdata"
status=0
for ((p = 0; p < ${#sets[@]}; p++)); do
  set=${sets[$p]}
  filter="${SHARP_CROSS_FILTER:-${filters[$p]}}${exclude:+-$exclude}"
  t0=$(date +%s)
  # One gtest shard per core, each in its own qemu process and log.
  pids=()
  for ((i = 0; i < jobs; i++)); do
    SHARP_KERNELS=$set GTEST_TOTAL_SHARDS=$jobs GTEST_SHARD_INDEX=$i "${qemu[@]}" "$build/tests/sharp_tests" \
      --gtest_filter="$filter" >"$build/cross.$set.$i.log" 2>&1 &
    pids+=($!)
  done
  for ((i = 0; i < jobs; i++)); do
    wait "${pids[$i]}" || status=1
  done
  cat "$build"/cross."$set".*.log >"$build/cross.$set.log"
  grep -E "^\[  (FAILED|PASSED|SKIPPED) |^\[==========\]" "$build/cross.$set.log" || true
  echo "cross-$arch: kernel set $set ($filter): $(($(date +%s) - t0)) s"
done
end=$(date +%s)
echo "cross-$arch: tests took $((end - built)) s; stage elapsed $((end - start)) s; status $status"
# CPU time of the stage (user, system; this shell, then its children): on a
# shared machine the load-independent figure.
times
exit "$status"
