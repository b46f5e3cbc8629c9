#!/bin/bash
# Every measurement of docs/performance.md in one command.
#
#   bash tests/bench/run_benchmarks.sh [--quick] [--out DIR] [--skip-build] [--skip-compare]
#
# Builds two trees next to the sources (Release):
#   build-bench-native    -DSHARP_NATIVE=ON     (-march=native; kernels chosen at run time: AVX-512 here)
#   build-bench-portable  -DSHARP_KERNELS=sse2  (any x86-64: the SSE2 kernel set only; callgrind runs it)
# (The default build, -DSHARP_KERNELS=auto, has all kernel sets and runs like
# the native one: docs/performance.md, "Kernel sets".)
# then, with one random-weight blob (seed 1; timing does not depend on the values):
#   1. checks: FLOP model == counted GEMM FLOPs; stack high-water of a step
#      (both builds); instruction-count invariance under callgrind (portable);
#   2. Google Benchmarks: sharp_bench_step and sharp_bench_blocks (native: all
#      blocks and steps for B = 1, 8, 16, 32, 64; portable: the steps at B = 1, 16)
#      -> JSON + markdown tables;
#   3. latency distribution: 10,000 streaming steps at full capacity (native;
#      $SHARP_LATENCY_STEPS), 2,000 of the worst case, 1,000 portable, each
#      pinned to CPU $SHARP_PIN_CPU (default: the last one);
#   4. tests/bench/compare_pytorch.py (PyTorch reference vs C++, B = 1 and 16).
# Results go to DIR (default build-bench-results/<date>), a summary to
# DIR/summary.md. --quick: B = 1 only, 200 latency steps, 3 comparison runs
# (a smoke test of the pipeline, not numbers to report). Takes ~30-40 min in
# full on the 2-core reference machine; it is not part of ctest.
# SHARP_BENCH_REVISION names the sources in machine.txt when they are not a
# git checkout (e.g. a `git archive` snapshot).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$ROOT"
bash .ci/install-deps.sh   # the build and test packages (idempotent)
if ! command -v valgrind >/dev/null 2>&1; then   # the instruction-count check (it skips without)
  (export DEBIAN_FRONTEND=noninteractive; apt-get update -qq && apt-get install -y -qq --no-install-recommends valgrind) >/dev/null 2>&1 || true
fi
PY=/usr/bin/python3
QUICK=0
SKIP_BUILD=0
SKIP_COMPARE=0
OUT=""
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) QUICK=1 ;;
    --out) OUT=$2; shift ;;
    --skip-build) SKIP_BUILD=1 ;;
    --skip-compare) SKIP_COMPARE=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | grep '^#'; exit 0 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
OUT=${OUT:-$ROOT/build-bench-results/$(date +%Y%m%d-%H%M%S)}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
NATIVE=$ROOT/build-bench-native
PORTABLE=$ROOT/build-bench-portable
JOBS=${SHARP_BENCH_JOBS:-$(nproc)}
LAT_STEPS=${SHARP_LATENCY_STEPS:-10000}
PIN_CPU=${SHARP_PIN_CPU:-$(( $(nproc) - 1 ))}   # latency runs on this CPU (sched_setaffinity)
REPS=${SHARP_COMPARE_REPS:-10}
if [ $QUICK -eq 1 ]; then LAT_STEPS=200; REPS=3; fi

say() { echo "== $*" | tee -a "$OUT/log.txt"; }
load() { cut -d' ' -f1-3 /proc/loadavg; }

{
  echo "date: $(date -Is)"
  if [ -n "${SHARP_BENCH_REVISION:-}" ]; then
    echo "git: $SHARP_BENCH_REVISION"   # e.g. for a git-archive snapshot
  elif git -C "$ROOT" rev-parse --short HEAD >/dev/null 2>&1; then
    echo "git: $(git -C "$ROOT" rev-parse --short HEAD)$(git -C "$ROOT" diff --quiet HEAD -- core platform || echo ' (+ uncommitted engine changes)')"
  else
    echo "git: n/a"
  fi
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cpus," \
       "avx512f: $(grep -qw avx512f /proc/cpuinfo && echo yes || echo no)"
  echo "compiler: $(c++ --version | head -1)"
  echo "load at start: $(load)"
} >"$OUT/machine.txt"
cat "$OUT/machine.txt"

TARGETS="sharp_bench_step sharp_bench_blocks sharp_time_steps sharp_flop_model_check"
if [ $SKIP_BUILD -eq 0 ]; then
  say "build native ($NATIVE)"
  cmake -S . -B "$NATIVE" -DCMAKE_BUILD_TYPE=Release -DSHARP_NATIVE=ON -DSHARP_BUILD_TESTS=OFF >"$OUT/build-native.log"
  cmake --build "$NATIVE" -j"$JOBS" --target $TARGETS >>"$OUT/build-native.log" 2>&1
  say "build portable ($PORTABLE)"
  cmake -S . -B "$PORTABLE" -DCMAKE_BUILD_TYPE=Release -DSHARP_NATIVE=OFF -DSHARP_KERNELS=sse2 -DSHARP_BUILD_TESTS=OFF >"$OUT/build-portable.log"
  cmake --build "$PORTABLE" -j"$JOBS" --target $TARGETS >>"$OUT/build-portable.log" 2>&1
fi

BLOB=$OUT/rt_seed1.bin
if [ ! -f "$BLOB" ]; then
  "$PY" codegen/sharp-random-checkpoint --seed 1 "$OUT/rt_seed1.ckpt" >/dev/null
  "$PY" codegen/sharp-convert --quiet "$OUT/rt_seed1.ckpt" "$BLOB"
fi
export SHARP_BENCH_BLOB=$BLOB

say "checks (load $(load))"
"$NATIVE/tests/bench/sharp_flop_model_check" | tee "$OUT/flop_model_check.txt"
for b in native portable; do
  dir=$NATIVE; [ $b = portable ] && dir=$PORTABLE
  for scene in full worst; do
    "$dir/tests/bench/sharp_time_steps" stack --scene $scene | tee "$OUT/stack-$b-$scene.json"
  done
done
bash tests/bench/check_instruction_invariance.sh "$PORTABLE" "$BLOB" | tee "$OUT/instruction_invariance.txt" || true

say "Google Benchmark, native (load $(load))"
FILTER_ALL='.*'
[ $QUICK -eq 1 ] && FILTER_ALL='/B:1/'
"$NATIVE/tests/bench/sharp_bench_step" --benchmark_out="$OUT/bench_step-native.json" --benchmark_out_format=json \
  >"$OUT/bench_step-native.txt" 2>&1
"$NATIVE/tests/bench/sharp_bench_blocks" --benchmark_filter="$FILTER_ALL" \
  --benchmark_out="$OUT/bench_blocks-native.json" --benchmark_out_format=json >"$OUT/bench_blocks-native.txt" 2>&1
say "Google Benchmark, portable (load $(load))"
FILTER_PORTABLE='BM_Step/.*/B:(1|16)/'
[ $QUICK -eq 1 ] && FILTER_PORTABLE='BM_Step/.*/B:1/'
"$PORTABLE/tests/bench/sharp_bench_blocks" --benchmark_filter="$FILTER_PORTABLE" \
  --benchmark_out="$OUT/bench_blocks-portable.json" --benchmark_out_format=json >"$OUT/bench_blocks-portable.txt" 2>&1
"$PY" tests/bench/summarize_bench.py "$OUT/bench_blocks-native.json" "$OUT/bench_blocks-portable.json" \
  >"$OUT/bench_tables.md"

say "latency distribution (load $(load))"
"$NATIVE/tests/bench/sharp_time_steps" latency --pin "$PIN_CPU" --scene full --steps "$LAT_STEPS" --raw "$OUT/latency-native-full.txt" \
  --json "$OUT/latency-native-full.json"
"$NATIVE/tests/bench/sharp_time_steps" latency --pin "$PIN_CPU" --scene worst --steps $((LAT_STEPS / 5)) \
  --json "$OUT/latency-native-worst.json"
"$PORTABLE/tests/bench/sharp_time_steps" latency --pin "$PIN_CPU" --scene full --steps $((LAT_STEPS / 10)) \
  --json "$OUT/latency-portable-full.json"

if [ $SKIP_COMPARE -eq 0 ]; then
  say "PyTorch vs C++ (load $(load))"
  BATCHES=1,16
  [ $QUICK -eq 1 ] && BATCHES=1
  "$PY" tests/bench/compare_pytorch.py --build "$NATIVE" --reps "$REPS" --batches $BATCHES \
    --json "$OUT/compare.json" 2>"$OUT/compare.log" | tee "$OUT/compare.txt"
fi

{
  echo "# SHARP engine measurements"
  echo
  echo '```'
  cat "$OUT/machine.txt"
  echo "load at end: $(load)"
  echo '```'
  echo
  echo "## Checks"
  echo '```'
  tail -1 "$OUT/flop_model_check.txt"
  cat "$OUT"/stack-*.json
  cat "$OUT/instruction_invariance.txt"
  echo '```'
  echo
  echo "## Latency"
  echo '```'
  cat "$OUT"/latency-*.json
  echo '```'
  echo
  echo "## Google Benchmark"
  cat "$OUT/bench_tables.md"
  if [ -f "$OUT/compare.txt" ]; then
    echo "## PyTorch vs C++"
    echo '```'
    cat "$OUT/compare.txt"
    echo '```'
  fi
} >"$OUT/summary.md"
say "done: $OUT/summary.md"
