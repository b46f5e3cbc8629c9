#!/bin/bash
# CI stage coverage: structural coverage of core/ and platform/ (docs/safety/coverage.md).
# Builds the tree with GCC `-Og -fno-inline --coverage -fprofile-update=atomic` in its own
# build dir, runs the ctest suite there less the tests listed below, then gcovr 5.2 with
# --exclude-unreachable-branches --exclude-throw-branches --decisions twice (with and
# without the exclusion markers) and .ci/coverage/report.py, which fails the stage under
# the thresholds (core/: lines 99.5 %, branches 90 %), on a function of core/ that no test
# calls, or on an exclusion marker without a reviewed reason
# (docs/safety/coverage_exclusions.md). Artifacts: BUILD_DIR/coverage/index.html (per
# line and branch), BUILD_DIR/coverage.md (this run's page).
#
#   bash .ci/coverage.sh                 (as root on Debian 12)
#   SHARP_COVERAGE_ALL=1 bash .ci/coverage.sh    (the whole suite, nothing left out: ~35 min)
#
# Why -fno-inline: gcov counts a branch once per copy of its code, so an inlined helper
# (Scratch::Take is inlined into hundreds of call sites) would count its branches once per
# call site; without inlining each function (each template instantiation) counts once.
# -fprofile-update=atomic: the worker pool's threads would otherwise race on the counters
# (negative counts that gcovr cannot parse).
#
# Env: SHARP_COVERAGE_BUILD_DIR (default build-coverage), SHARP_COVERAGE_WRITE=1 (also
# rewrite docs/safety/coverage.md from this run).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh
source .ci/install-missing.sh
install_missing gcovr
build=${SHARP_COVERAGE_BUILD_DIR:-build-coverage}
flags="-Og -fno-inline --coverage -fprofile-update=atomic"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS=--coverage -DSHARP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j"$(nproc)"
find "$build" -name '*.gcda' -delete
echo "coverage: built in $(($(date +%s) - start)) s"

# Left out (each runs in tests/run_all.sh): they take minutes here, the stage's thresholds
# hold without them, and leaving tests out can only lower the figures (SHARP_COVERAGE_ALL=1
# runs them too); the consumer_* tests build their own projects without coverage (a
# consumer linking the instrumented library would need gcov's runtime too);
# abi_app_fp_contract checks that -ffp-contract=fast contracts a multiply-add, which -Og
# does not do (so that app is not refused).
skip='^(HardeningLongStream\.|HardeningSweep\.|py_test_sharp_eval$|py_test_engine_parity$|py_test_ma_engine_parity$|py_test_replay_capacity$|py_test_preset_parity$|MultiAgentDeterminismTest\.GoldenBits$|MultiAgentHeapTest\.|consumer_|abi_app_fp_contract$)'
[[ ${SHARP_COVERAGE_ALL:-0} == 1 ]] && skip='^(consumer_|abi_app_fp_contract$)'
t0=$(date +%s)
status=0
ctest --test-dir "$build" -j"$(nproc)" --timeout 1500 -E "$skip" --output-on-failure >"$build/coverage-ctest.log" 2>&1 || status=1
grep -E "tests passed|tests failed|\(Failed\)|\(Timeout\)" "$build/coverage-ctest.log" || true
echo "coverage: ctest in $(($(date +%s) - t0)) s"
((status == 0)) || { echo "FAIL: coverage: a test failed in the coverage build ($build/coverage-ctest.log)" >&2; exit 1; }

gcovr_run() {
  gcovr -r . "$build" --exclude-directories "$build/CMakeFiles" --filter core/ --filter platform/ \
    --exclude-unreachable-branches --exclude-throw-branches --decisions "$@"
}
mkdir -p "$build/coverage"
gcovr_run --json "$build/coverage.json" --html-details "$build/coverage/index.html" \
  --html-title "sharp-embedded structural coverage" >/dev/null
gcovr_run --no-markers --json "$build/coverage-raw.json" >/dev/null
args=(--marked "$build/coverage.json" --raw "$build/coverage-raw.json" --write "$build/coverage.md")
[[ ${SHARP_COVERAGE_WRITE:-0} == 1 ]] && args[5]=docs/safety/coverage.md
rc=0
/usr/bin/python3 .ci/coverage/report.py "${args[@]}" || rc=1
if ! cmp -s "${args[5]}" docs/safety/coverage.md; then
  echo "coverage: note: this run's figures differ from docs/safety/coverage.md (diff below; not a failure)"
  diff docs/safety/coverage.md "${args[5]}" | head -40 || true
fi
echo "coverage: report in $build/coverage/index.html; $(($(date +%s) - start)) s in all"
exit $rc
