#!/bin/bash
# Instruction-count invariance of a step: two scenes with equal capacities
# (token counts, target-set sizes, rows) but different values must execute
# the same number of instructions, within 0.1 %.
#
#   bash tests/bench/check_instruction_invariance.sh BUILD_DIR [BLOB]
#
# BUILD_DIR: a build tree with tests/bench/sharp_time_steps and
# sharp_world_once, NOT an AVX-512 one (valgrind 3.19 cannot execute AVX-512;
# use the portable default build). BLOB: single-agent weights (default:
# $SHARP_BENCH_BLOB, $SHARP_TESTDATA/rt_seed1.bin, or the tool's own search);
# the MA engine takes $SHARP_TESTDATA/rt_ma_seed4.bin. Pairs measured
# (valgrind --tool=callgrind, only the one measured step collected, via
# callgrind client requests):
#   model, first step      full scene (64 agents / 256 lanes), seeds 1 and 2
#   model, streaming step  worst scene (64 / 256 within 28 m, endpoints forced
#                          onto the focal agent: every target set = all 320
#                          tokens), seeds 1 and 2
#   world, first step      WorldEngine<Av2WorldDefault>, 1 target, worst scene
#                          (engine/worst_scene.h), seeds 1 and 2
#   world, streaming step  N targets (SHARP_INVARIANCE_TARGETS, default 2),
#                          SetProfileFullTargetSets: seed 1 at 10 m, seed 2
#                          spread over 50 m (other geometry, same capacity)
#   MA, first / streaming  MultiAgentWorldEngine<Av2MaDefault>, R rows
#                          (SHARP_INVARIANCE_ROWS, default 2), as the world pairs
# Prints the totals and the relative differences. Exit 0 pass, 1 fail,
# 77 skipped (no valgrind, or an AVX-512 build). About 3 min of CPU (the
# pairs run two at a time). gen_instruction_table.sh runs the same pairs at
# 16 targets and 8 rows.
set -u
BUILD=${1:?usage: check_instruction_invariance.sh BUILD_DIR [BLOB]}
BLOB=${2:-${SHARP_BENCH_BLOB:-}}
if [ -z "$BLOB" ] && [ -n "${SHARP_TESTDATA:-}" ] && [ -f "$SHARP_TESTDATA/rt_seed1.bin" ]; then
  BLOB=$SHARP_TESTDATA/rt_seed1.bin
fi
TOOL=$BUILD/tests/bench/sharp_time_steps
WORLD=$BUILD/tests/bench/sharp_world_once
TOL=${SHARP_INVARIANCE_TOLERANCE:-0.001}
N=${SHARP_INVARIANCE_TARGETS:-2}
R=${SHARP_INVARIANCE_ROWS:-2}
[ -x "$TOOL" ] || { echo "FAIL: $TOOL not built"; exit 1; }
[ -x "$WORLD" ] || { echo "FAIL: $WORLD not built"; exit 1; }
command -v valgrind >/dev/null || { echo "SKIP: valgrind not installed"; exit 77; }
WEIGHTS=()
[ -n "$BLOB" ] && WEIGHTS=(--weights "$BLOB")

# The default build picks the widest kernel set at run time; valgrind 3.19 runs the SSE2 one.
export SHARP_KERNELS=${SHARP_KERNELS:-sse2}
probe=$("$TOOL" once "${WEIGHTS[@]}" --scene full --seed 1) || { echo "FAIL: $TOOL once failed"; exit 1; }
case "$probe" in
  *avx512*) echo "SKIP: $BUILD is an AVX-512 build (valgrind 3.19 cannot run it); use the portable build"; exit 77 ;;
esac

TMP=$(mktemp -d "${TMPDIR:-/tmp}/sharp_invariance.XXXXXX")
trap 'rm -rf "$TMP"' EXIT

# run NAME COMMAND...: one callgrind run; writes $TMP/NAME.json (counts) and $TMP/NAME.ir (total)
run() {
  local name=$1
  shift
  valgrind --tool=callgrind --instr-atstart=no --collect-atstart=no \
    --callgrind-out-file="$TMP/$name.out" "$@" >"$TMP/$name.json" 2>"$TMP/$name.log"
  local rc=$?
  if [ $rc -ne 0 ]; then
    echo "FAIL: $name: exit $rc"
    tail -5 "$TMP/$name.log"
    return 1
  fi
  sed -n 's/^totals: *//p' "$TMP/$name.out" >"$TMP/$name.ir"
}

ONCE=("$TOOL" once "${WEIGHTS[@]}")
WONCE=("$WORLD" "${WEIGHTS[@]}" --engine world)
MONCE=("$WORLD" --engine ma)
start=$(date +%s)
( run first_a "${ONCE[@]}" --scene full --seed 1 && run first_b "${ONCE[@]}" --scene full --seed 2 &&
  run wfirst_a "${WONCE[@]}" --targets 1 --seed 1 && run wfirst_b "${WONCE[@]}" --targets 1 --seed 2 &&
  run mfirst_a "${MONCE[@]}" --targets "$R" --seed 1 && run mfirst_b "${MONCE[@]}" --targets "$R" --seed 2 ) &
p1=$!
( run stream_a "${ONCE[@]}" --scene worst --streaming --seed 1 &&
  run stream_b "${ONCE[@]}" --scene worst --streaming --seed 2 &&
  run wstream_a "${WONCE[@]}" --targets "$N" --streaming --seed 1 &&
  run wstream_b "${WONCE[@]}" --targets "$N" --streaming --seed 2 --radius 50 &&
  run mstream_a "${MONCE[@]}" --targets "$R" --streaming --seed 1 &&
  run mstream_b "${MONCE[@]}" --targets "$R" --streaming --seed 2 --radius 50 ) &
p2=$!
wait $p1 || exit 1
wait $p2 || exit 1

status=0
compare() {
  local label=$1 a=$2 b=$3
  local ca cb ia ib
  # What may differ between the two runs: the seed, the spread and the output value.
  local strip='s/"seed": [0-9]*, //; s/"y_hat_0": [-0-9.e]*, //; s/"radius_m": [0-9.]*, //'
  ca=$(sed "$strip" "$TMP/$a.json")
  cb=$(sed "$strip" "$TMP/$b.json")
  ia=$(cat "$TMP/$a.ir")
  ib=$(cat "$TMP/$b.ir")
  if [ -z "$ia" ] || [ -z "$ib" ]; then
    echo "FAIL: $label: no callgrind totals"
    status=1
    return
  fi
  if [ "$ca" != "$cb" ]; then
    echo "FAIL: $label: the two scenes do not have equal counts:"
    echo "  $(cat "$TMP/$a.json")"
    echo "  $(cat "$TMP/$b.json")"
    status=1
    return
  fi
  local verdict
  verdict=$(awk -v a="$ia" -v b="$ib" -v tol="$TOL" 'BEGIN {
      d = a - b; if (d < 0) d = -d; m = a > b ? a : b; r = d / m;
      printf "%s %.3e", (r <= tol ? "ok" : "FAIL"), r }')
  echo "$verdict $label: a $ia Ir, b $ib Ir (relative difference ${verdict#* }, limit $TOL)"
  echo "     counts: $(cat "$TMP/$a.json")"
  case "$verdict" in ok*) ;; *) status=1 ;; esac
}
compare "first step, full capacity" first_a first_b
compare "streaming step, worst case (full target sets)" stream_a stream_b
compare "world step, first, 1 target" wfirst_a wfirst_b
compare "world step, streaming, $N targets (full sets; 10 m vs 50 m)" wstream_a wstream_b
compare "MA step, first, $R rows" mfirst_a mfirst_b
compare "MA step, streaming, $R rows (full sets; 10 m vs 50 m)" mstream_a mstream_b
echo "($(($(date +%s) - start)) s)"
[ $status -eq 0 ] && echo "PASS: instruction counts are invariant to the values" || echo "FAIL"
exit $status
