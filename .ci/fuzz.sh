#!/bin/bash
# CI stage: the libFuzzer targets of tests/fuzz/ (docs/hardening.md), built with
# clang under ASan + UBSan (float-cast-overflow included, no recovery) in their
# own build dir, each run for a bounded time from its seed corpus. Fails on any
# crash, leak, sanitizer report, timeout or rule violation (the targets abort);
# every target runs even when an earlier one failed. Prints the executions per
# target. Usage (as root on Debian 12): bash .ci/fuzz.sh
# Environment: SHARP_FUZZ_BUILD_DIR (default build-fuzz), SHARP_FUZZ_SECONDS
# (per target, default 60), SHARP_FUZZ_TARGETS (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh
bash .ci/install-clang.sh
build=${SHARP_FUZZ_BUILD_DIR:-build-fuzz}
seconds=${SHARP_FUZZ_SECONDS:-60}
targets=${SHARP_FUZZ_TARGETS:-"blob_loader blob_edits scenario_file world_step ma_step c_handle"}

CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHARP_FUZZ=ON \
  -DSHARP_BUILD_TESTS=OFF -DSHARP_BUILD_EXAMPLES=OFF -DSHARP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" --target sharp_fuzz_targets -j"$(nproc)"
SHARP_PYTHON=/usr/bin/python3 bash tests/make_test_blobs.sh "$build/testdata" >/dev/null
built=$(date +%s)
echo "fuzz: built the targets and fixture blobs in $((built - start)) s"

work="$build/fuzz-work"
rm -rf "$work"
mkdir -p "$work"
# The whole AV2 test scenario as an extra seed of the scenario reader, when the
# importer can run (Node.js and its npm packages); the committed cut is enough otherwise.
if command -v node >/dev/null 2>&1 && \
   codegen/av2-import/av2-import tests/data/av2/0a1e6f0a-1817-4a98-b02e-db8c9327d151 "$work/av2.scenario" \
     >/dev/null 2>&1; then
  echo "fuzz: scenario seed: the AV2 test scenario ($(wc -c <"$work/av2.scenario") bytes)"
else
  echo "fuzz: codegen/av2-import unavailable: scenario seeds from tests/data/fuzz_corpus only"
fi

export SHARP_FUZZ_BLOB="$PWD/$build/testdata/rt_seed1.bin"
export SHARP_FUZZ_MA_BLOB="$PWD/$build/testdata/rt_ma_seed4.bin"
export ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

failed=()
summary=()
for t in $targets; do
  corpus="$work/$t"
  artifacts="$work/artifacts-$t/"
  mkdir -p "$corpus" "$artifacts"
  cp tests/data/fuzz_corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  [[ $t == scenario_file && -f $work/av2.scenario ]] && cp "$work/av2.scenario" "$corpus"/
  case $t in
    blob_loader) max_len=4096 ;;
    blob_edits) max_len=512 ;;
    scenario_file) max_len=400000 ;;
    c_handle) max_len=96 ;;  # mode, offset, type, a seed or fill byte, 64 tag bytes
    *) max_len=160 ;;  # scene streams (fuzz_scene.h): up to 4 steps of up to 8 edits
  esac
  log="$work/$t.log"
  t0=$(date +%s)
  rc=0
  timeout $((seconds + 180)) "$build/tests/fuzz/fuzz_$t" "$corpus" -max_total_time="$seconds" \
    -rss_limit_mb=2560 -timeout=60 -max_len="$max_len" -print_final_stats=1 \
    -artifact_prefix="$artifacts" >"$log" 2>&1 || rc=$?
  t1=$(date +%s)
  execs=$(grep -m1 "stat::number_of_executed_units" "$log" | awk '{print $2}' || true)
  counts=$(grep -m1 "^fuzz_$t: " "$log" | sed "s/^fuzz_$t: //" || true)
  if grep -qE "ERROR: (Address|Leak|UndefinedBehavior)Sanitizer|runtime error:|SHARP FUZZ RULE VIOLATION|ERROR: libFuzzer" "$log"; then
    ((rc != 0)) || rc=1
  fi
  line="fuzz_$t: ${execs:-?} executions in $((t1 - t0)) s${counts:+ ($counts)}"
  if ((rc != 0)); then
    line+=" FAILED (exit $rc)"
    failed+=("$t")
    echo "---- fuzz_$t: failure report ($log) ----"
    grep -E "SHARP FUZZ RULE VIOLATION|^step [0-9]+ row|ERROR: |runtime error:|SUMMARY:|Test unit written" "$log" | head -20 || true
    tail -5 "$log"
  fi
  summary+=("$line")
  echo "$line"
done
end=$(date +%s)
echo "fuzz: summary (${seconds} s per target)"
printf '  %s\n' "${summary[@]}"
echo "fuzz: stage elapsed $((end - start)) s"
if ((${#failed[@]})); then
  echo "fuzz: FAILED: ${failed[*]} (inputs in $work/artifacts-<target>/; replay one with" \
       "$build/tests/fuzz/fuzz_<target> FILE, SHARP_FUZZ_TRACE=1 prints each step)" >&2
  exit 1
fi
