#!/bin/bash
# Before/after timing of one sharp_bench_step benchmark in alternating pairs:
# one short run of each build per pair, the order swapped every pair, so a
# slow phase of a shared host hits both sides alike. Prints the median of
# each side and the median of the per-pair after/before ratios.
#
#   bash tests/bench/ab_pairs.sh BEFORE_BUILD AFTER_BUILD PAIRS FILTER
#
# BEFORE_BUILD / AFTER_BUILD: build trees with tests/bench/sharp_bench_step.
# FILTER: a --benchmark_filter matching one benchmark (its first repetition
# is taken), e.g. 'BM_StreamingStep/agents:64/lanes:256/spread_m:80/threads:1/'.
# Weights: $SHARP_BENCH_BLOB (else the tool's own search).
set -euo pipefail
BEFORE=${1:?usage: ab_pairs.sh BEFORE_BUILD AFTER_BUILD PAIRS FILTER}
AFTER=${2:?usage: ab_pairs.sh BEFORE_BUILD AFTER_BUILD PAIRS FILTER}
PAIRS=${3:?usage: ab_pairs.sh BEFORE_BUILD AFTER_BUILD PAIRS FILTER}
FILTER=${4:?usage: ab_pairs.sh BEFORE_BUILD AFTER_BUILD PAIRS FILTER}
one() {
  "$1/tests/bench/sharp_bench_step" --benchmark_filter="$FILTER" --benchmark_min_time=1 2>/dev/null |
    awk '/^BM_/ { print $2; exit }'
}
rows=""
for i in $(seq 1 "$PAIRS"); do
  if [ $((i % 2)) = 1 ]; then b=$(one "$BEFORE"); a=$(one "$AFTER"); else a=$(one "$AFTER"); b=$(one "$BEFORE"); fi
  rows="$rows$b $a
"
done
printf '%s' "$rows" | /usr/bin/python3 -c '
import statistics, sys
pairs = [tuple(map(float, l.split())) for l in sys.stdin if l.strip()]
b = [p[0] for p in pairs]; a = [p[1] for p in pairs]
r = [p[1] / p[0] for p in pairs]
print("before median %.2f (min %.2f), after median %.2f (min %.2f), median after/before %.3f, %d pairs"
      % (statistics.median(b), min(b), statistics.median(a), min(a), statistics.median(r), len(r)))
'
