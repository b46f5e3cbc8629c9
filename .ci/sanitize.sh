#!/bin/bash
# CI stage: every C++ test (sharp_tests) built with clang under AddressSanitizer
# and UndefinedBehaviorSanitizer, float-cast-overflow included (g++'s UBSan does
# not check it), no recovery: any report fails the test that hit it.
# Own build dir (SHARP_SANITIZE_BUILD_DIR, default build-sanitize), own fixture
# blobs. Usage (as root on Debian 12): bash .ci/sanitize.sh   (docs/hardening.md)
# SHARP_SANITIZE_FILTER: a gtest filter for a partial run by hand (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh
bash .ci/install-clang.sh
build=${SHARP_SANITIZE_BUILD_DIR:-build-sanitize}
jobs=$(nproc)

san="-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer"
CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="$san -Wno-psabi" -DCMAKE_EXE_LINKER_FLAGS="$san" \
  -DSHARP_BUILD_TESTS=ON -DSHARP_BUILD_EXAMPLES=OFF -DSHARP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" --target sharp_tests -j"$jobs"
echo "sanitize: built sharp_tests in $(($(date +%s) - start)) s"

SHARP_PYTHON=/usr/bin/python3 bash tests/make_test_blobs.sh "$build/testdata" >/dev/null
built=$(date +%s)

# Left out, by name, because they take minutes under the sanitizers and add
# no path the others do not take (each runs unsanitized in tests/run_all.sh):
#   (none at present)
exclude=""
export SHARP_TESTDATA="$PWD/$build/testdata"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
filter="${SHARP_SANITIZE_FILTER:-*}${exclude:+-$exclude}"
# One gtest shard per core (GTEST_TOTAL_SHARDS), each in its own process and log.
shards=$jobs
pids=()
for ((i = 0; i < shards; i++)); do
  GTEST_TOTAL_SHARDS=$shards GTEST_SHARD_INDEX=$i "$build/tests/sharp_tests" --gtest_filter="$filter" \
    --gtest_brief=1 >"$build/sanitize.$i.log" 2>&1 &
  pids+=($!)
done
status=0
for ((i = 0; i < shards; i++)); do
  wait "${pids[$i]}" || status=1
done
cat "$build"/sanitize.*.log >"$build/sanitize.log"
grep -E "^\[  (FAILED|PASSED|SKIPPED) |ERROR: (Address|Leak)Sanitizer|runtime error|^\[==========\]" "$build/sanitize.log" || true
end=$(date +%s)
if grep -qE "ERROR: (Address|Leak)Sanitizer|runtime error:" "$build/sanitize.log"; then
  echo "sanitize: sanitizer report(s) in $build/sanitize.log" >&2
  status=1
fi
echo "sanitize: tests took $((end - built)) s; stage elapsed $((end - start)) s; status $status"
exit "$status"
