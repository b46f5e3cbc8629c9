#!/bin/bash
# Before/after per-block table of two builds of the engine, measured in
# alternating rounds on the same machine (a slow phase of a shared machine then
# hits both builds alike).
#
#   bash tests/bench/ab_blocks.sh BEFORE_BUILD AFTER_BUILD [OUT_DIR] [ROUNDS=3]
#
# BEFORE_BUILD / AFTER_BUILD: build trees with tests/bench/sharp_bench_blocks
# (e.g. a Release build of the previous revision made from `git archive REV`,
# and this tree's). Weights: $SHARP_BENCH_BLOB (else the tools' own search).
# Benchmarks: $SHARP_AB_FILTER, default every block and step at B = 1 on 1 and
# 2 threads (full, typical and worst scenes). Kernel set: the build's choice,
# or $SHARP_KERNELS for both. Writes OUT_DIR/{before,after}-N.json and prints
# the table of tests/bench/compare_blocks.py (medians over the rounds; the
# after/before column is of CPU time).
set -euo pipefail
BEFORE=${1:?usage: ab_blocks.sh BEFORE_BUILD AFTER_BUILD [OUT_DIR] [ROUNDS]}
AFTER=${2:?usage: ab_blocks.sh BEFORE_BUILD AFTER_BUILD [OUT_DIR] [ROUNDS]}
OUT=${3:-build-ab-blocks}
ROUNDS=${4:-3}
FILTER=${SHARP_AB_FILTER:-'BM_(Block|Step)/.*/threads_(1|2)/B:1/'}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$OUT"
b_files=() a_files=()
for r in $(seq 1 "$ROUNDS"); do
  for side in before after; do
    dir=$BEFORE
    [ "$side" = after ] && dir=$AFTER
    "$dir/tests/bench/sharp_bench_blocks" --benchmark_filter="$FILTER" \
      --benchmark_out="$OUT/$side-$r.json" --benchmark_out_format=json >"$OUT/$side-$r.txt" 2>&1
  done
  b_files+=("$OUT/before-$r.json")
  a_files+=("$OUT/after-$r.json")
  echo "round $r of $ROUNDS done (load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
done
join() { local IFS=,; echo "$*"; }
/usr/bin/python3 "$ROOT/tests/bench/compare_blocks.py" "$(join "${b_files[@]}")" "$(join "${a_files[@]}")" |
  tee "$OUT/compare.md"
