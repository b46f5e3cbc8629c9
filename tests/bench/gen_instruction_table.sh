#!/bin/bash
# Writes the instruction-count bounds of docs/performance.md: callgrind counts
# of exactly one step (between callgrind client requests) per x86-64 kernel set
# that valgrind runs, into tests/bench/instruction_counts.json, then the page's
# table from that file (tests/bench/instruction_table.py; ctest
# py_test_instruction_table fails when page and file disagree). Steps (two runs
# each, equal capacities, other values; instruction_table.py STEPS):
#   model  sharp_time_steps once: first (full 64 / 256, seeds 1, 2), streaming
#          (full, seed 1), streaming worst (every set 320, seeds 1, 2)
#   world  sharp_world_once, WorldEngine<Av2WorldDefault> on the worst scene
#          (engine/worst_scene.h) with SetProfileFullTargetSets: 1 and 16
#          targets, first (seeds 1, 2) and streaming (seed 1 at 10 m, seed 2
#          spread over 50 m)
#   MA     the same with MultiAgentWorldEngine<Av2MaDefault>, 8 rows
# Counts depend on the compiler, its flags and the kernel set, not on the
# weights, the values or the load of the machine.
#
#   bash tests/bench/gen_instruction_table.sh [BUILD_DIR]   (default: build)
#
# BUILD_DIR: a default build (-DSHARP_KERNELS=auto, not -DSHARP_NATIVE=ON:
# valgrind 3.19 cannot execute AVX-512, so the avx512 set is not counted)
# with tests/bench/sharp_time_steps and sharp_world_once:
#   cmake --build build --target sharp_time_steps sharp_world_once
# Environment: SHARP_BENCH_BLOB (weights; else BUILD_DIR/testdata/rt_seed1.bin),
# SHARP_TESTDATA (rt_ma_seed4.bin; default BUILD_DIR/testdata), SHARP_COUNT_SETS
# (default "sse2"; "avx2" is ~100x slower: valgrind emulates every FMA),
# SHARP_COUNT_STEPS (a regular expression over the step keys, default all;
# e.g. '^model' for the model steps only), SHARP_COUNT_JOBS (parallel runs,
# default: the number of CPUs). Runtime: sse2, every step, 512 s (8.5 min) on
# 2 shared cores (325 G instructions under callgrind); avx2 3 to 9 M
# instructions per CPU second (the worst model step: 9 min). It prints its time.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${1:-build}
DOC=docs/performance.md
DATA=tests/bench/instruction_counts.json
TOOL=$BUILD/tests/bench/sharp_time_steps
WORLD=$BUILD/tests/bench/sharp_world_once
SETS=${SHARP_COUNT_SETS:-sse2}
STEPS_RE=${SHARP_COUNT_STEPS:-.}
JOBS=${SHARP_COUNT_JOBS:-$(nproc)}
PY=${SHARP_PYTHON:-python3}
export SHARP_TESTDATA=${SHARP_TESTDATA:-$BUILD/testdata}

for t in "$TOOL" "$WORLD"; do
  [ -x "$t" ] || { echo "gen_instruction_table: $t not built" >&2; exit 1; }
done
command -v valgrind >/dev/null || { echo "gen_instruction_table: valgrind not installed" >&2; exit 1; }
BLOB=${SHARP_BENCH_BLOB:-}
[ -z "$BLOB" ] && [ -f "$BUILD/testdata/rt_seed1.bin" ] && BLOB=$BUILD/testdata/rt_seed1.bin
WEIGHTS=()
[ -n "$BLOB" ] && WEIGHTS=(--weights "$BLOB")

# A native build compiles the whole library for the host: an AVX-512 host's
# build does not run under valgrind, and its counts are not the default build's.
probe=$(SHARP_KERNELS=sse2 "$TOOL" once "${WEIGHTS[@]}" --scene full --seed 1) ||
  { echo "gen_instruction_table: $TOOL once failed" >&2; exit 1; }
case "$probe" in
  *march=native*) echo "gen_instruction_table: $BUILD is a -march=native build; use the default build" >&2; exit 1 ;;
esac

TMP=$(mktemp -d "${TMPDIR:-/tmp}/sharp_insn_table.XXXXXX")
trap 'rm -rf "$TMP"' EXIT

# run NAME SET COMMAND...: one callgrind run of one step; $TMP/NAME.json (the
# tool's counts of that step) and $TMP/NAME.ir (callgrind's total).
run() {
  local name=$1 set=$2
  shift 2
  if ! SHARP_KERNELS=$set valgrind --tool=callgrind --instr-atstart=no --collect-atstart=no \
      --callgrind-out-file="$TMP/$name.out" "$@" >"$TMP/$name.json" 2>"$TMP/$name.log"; then
    echo "gen_instruction_table: $name failed:" >&2
    tail -5 "$TMP/$name.log" >&2
    return 1
  fi
  sed -n 's/^totals: *//p' "$TMP/$name.out" >"$TMP/$name.ir"
  [ -s "$TMP/$name.ir" ] || { echo "gen_instruction_table: $name: no callgrind totals" >&2; return 1; }
}

# The runs, largest first (the two cores stay busy to the end): STEP_KEY RUN_NAME ARGS...
ONCE="$TOOL once ${WEIGHTS[*]}"
W="$WORLD ${WEIGHTS[*]} --engine world"
M="$WORLD --engine ma"
SPECS=(
  "world16_stream world16_stream_1 $W --targets 16 --streaming --seed 1"
  "world16_stream world16_stream_2 $W --targets 16 --streaming --seed 2 --radius 50"
  "world16_first world16_first_1 $W --targets 16 --seed 1"
  "world16_first world16_first_2 $W --targets 16 --seed 2"
  "ma8_stream ma8_stream_1 $M --targets 8 --streaming --seed 1"
  "ma8_stream ma8_stream_2 $M --targets 8 --streaming --seed 2 --radius 50"
  "ma8_first ma8_first_1 $M --targets 8 --seed 1"
  "ma8_first ma8_first_2 $M --targets 8 --seed 2"
  "world1_stream world1_stream_1 $W --targets 1 --streaming --seed 1"
  "world1_stream world1_stream_2 $W --targets 1 --streaming --seed 2 --radius 50"
  "world1_first world1_first_1 $W --targets 1 --seed 1"
  "world1_first world1_first_2 $W --targets 1 --seed 2"
  "model_worst model_worst_1 $ONCE --scene worst --streaming --seed 1"
  "model_worst model_worst_2 $ONCE --scene worst --streaming --seed 2"
  "model_stream model_stream_1 $ONCE --scene full --streaming --seed 1"
  "model_first model_first_1 $ONCE --scene full --seed 1"
  "model_first model_first_2 $ONCE --scene full --seed 2"
)

start=$(date +%s)
for set in $SETS; do
  for spec in "${SPECS[@]}"; do
    read -r -a args <<<"$spec"
    [[ ${args[0]} =~ $STEPS_RE ]] || continue
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
    { run "${set}_${args[1]}" "$set" "${args[@]:2}" || touch "$TMP/failed"; } &
  done
done
wait
[ ! -e "$TMP/failed" ] || exit 1
elapsed=$(( $(date +%s) - start ))
echo "gen_instruction_table: $elapsed s of callgrind runs ($SETS)" >&2

compiler=$(sed -n 's/^set(CMAKE_CXX_COMPILER_ID "\(.*\)")$/\1/p' "$BUILD"/CMakeFiles/*/CMakeCXXCompiler.cmake | head -1)
version=$(sed -n 's/^set(CMAKE_CXX_COMPILER_VERSION "\(.*\)")$/\1/p' "$BUILD"/CMakeFiles/*/CMakeCXXCompiler.cmake | head -1)
btype=$(sed -n 's/^CMAKE_BUILD_TYPE:[A-Z]*=//p' "$BUILD/CMakeCache.txt")
kernels=$(sed -n 's/^SHARP_KERNELS:[A-Z]*=//p' "$BUILD/CMakeCache.txt")
origin="$compiler $version, $btype, \`-DSHARP_KERNELS=${kernels:-auto}\`, $(valgrind --version), tree $(git rev-parse --short HEAD)"
"$PY" tests/bench/instruction_table.py collect "$TMP" "$SETS" "$origin" "$DATA"
"$PY" tests/bench/instruction_table.py render "$DATA" "$DOC"
echo "gen_instruction_table: wrote $DATA and the table of $DOC"
