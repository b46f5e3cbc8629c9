#!/bin/bash
# Instruction-count invariance of a step: two scenes with equal token counts
# (and, for the streaming step, equal target-set sizes) but different values
# must execute the same number of instructions, within 0.1 %.
#
#   bash tests/bench/check_instruction_invariance.sh BUILD_DIR [BLOB]
#
# BUILD_DIR: a build tree with tests/bench/sharp_time_steps, NOT an AVX-512
# one (valgrind 3.19 cannot execute AVX-512; use the portable default build).
# BLOB: weights (default: $SHARP_BENCH_BLOB, $SHARP_TESTDATA/rt_seed1.bin, or
# the tool's own search). Pairs measured (valgrind --tool=callgrind, only the
# one measured step collected, via callgrind client requests):
#   first step     full scene (64 agents / 256 lanes), seeds 1 and 2
#   streaming step worst scene (64 / 256 within 28 m, endpoints forced onto the
#                  focal agent: every target set = all 320 tokens), seeds 1 and 2
# Prints the totals and the relative differences. Exit 0 pass, 1 fail,
# 77 skipped (no valgrind, or an AVX-512 build). About 40 s of CPU (the
# two pairs run in parallel).
set -u
BUILD=${1:?usage: check_instruction_invariance.sh BUILD_DIR [BLOB]}
BLOB=${2:-${SHARP_BENCH_BLOB:-}}
if [ -z "$BLOB" ] && [ -n "${SHARP_TESTDATA:-}" ] && [ -f "$SHARP_TESTDATA/rt_seed1.bin" ]; then
  BLOB=$SHARP_TESTDATA/rt_seed1.bin
fi
TOOL=$BUILD/tests/bench/sharp_time_steps
TOL=${SHARP_INVARIANCE_TOLERANCE:-0.001}
[ -x "$TOOL" ] || { echo "FAIL: $TOOL not built"; exit 1; }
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

# run NAME ARGS...: one callgrind run; writes $TMP/NAME.json (counts) and $TMP/NAME.ir (total)
run() {
  local name=$1
  shift
  valgrind --tool=callgrind --instr-atstart=no --collect-atstart=no \
    --callgrind-out-file="$TMP/$name.out" "$TOOL" once "${WEIGHTS[@]}" "$@" >"$TMP/$name.json" 2>"$TMP/$name.log"
  local rc=$?
  if [ $rc -ne 0 ]; then
    echo "FAIL: $name: exit $rc"
    tail -5 "$TMP/$name.log"
    return 1
  fi
  sed -n 's/^totals: *//p' "$TMP/$name.out" >"$TMP/$name.ir"
}

start=$(date +%s)
( run first_a --scene full --seed 1 && run first_b --scene full --seed 2 ) &
p1=$!
( run stream_a --scene worst --streaming --seed 1 && run stream_b --scene worst --streaming --seed 2 ) &
p2=$!
wait $p1 || exit 1
wait $p2 || exit 1

status=0
compare() {
  local label=$1 a=$2 b=$3
  local ca cb ia ib
  ca=$(sed 's/"seed": [0-9]*, //; s/"y_hat_0": [-0-9.e]*, //' "$TMP/$a.json")
  cb=$(sed 's/"seed": [0-9]*, //; s/"y_hat_0": [-0-9.e]*, //' "$TMP/$b.json")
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
  echo "$verdict $label: seed 1 $ia Ir, seed 2 $ib Ir (relative difference ${verdict#* }, limit $TOL)"
  echo "     counts: $(cat "$TMP/$a.json")"
  case "$verdict" in ok*) ;; *) status=1 ;; esac
}
compare "first step, full capacity" first_a first_b
compare "streaming step, worst case (full target sets)" stream_a stream_b
echo "($(($(date +%s) - start)) s)"
[ $status -eq 0 ] && echo "PASS: instruction counts are invariant to the values" || echo "FAIL"
exit $status
