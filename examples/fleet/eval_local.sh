#!/bin/bash
# Local sharded sharp_eval run on all cores: N shard processes side by side (GNU parallel, or
# xargs -P where parallel is missing), then the merge (docs/fleet_replay.md).
#
#   examples/fleet/eval_local.sh --out OUT_DIR [--shards N] [-j JOBS] [--eval PATH] [--tool parallel|xargs]
#                       -- --weights BLOB [--weights MA_BLOB] SCENARIO...
#
# N defaults to the number of cores, JOBS to N. Shard i writes OUT_DIR/records/shard_<i>/;
# the merge writes OUT_DIR/merged/ (manifest.txt, manifest.steps.txt, metrics.md, metrics.json,
# timing.md, timing.json). Exit status: that of the first failing shard, else of the merge.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
out= shards= jobs= tool= eval_bin=${SHARP_EVAL:-}
while [[ $# -gt 0 ]]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --shards) shards=$2; shift 2 ;;
    -j) jobs=$2; shift 2 ;;
    --eval) eval_bin=$2; shift 2 ;;
    --tool) tool=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "eval_local.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [[ -z $out || $# -eq 0 ]]; then
  echo "usage: eval_local.sh --out OUT_DIR [--shards N] [-j JOBS] [--eval PATH] [--tool parallel|xargs] -- RUN_ARGS..." >&2
  exit 2
fi
shards=${shards:-$(nproc)}
jobs=${jobs:-$shards}
[[ -n $eval_bin ]] || eval_bin=$here/${SHARP_BUILD_DIR:-build}/examples/sharp_eval
if [[ -z $tool ]]; then
  if command -v parallel >/dev/null 2>&1; then tool=parallel; else tool=xargs; fi
fi
mkdir -p "$out/records"
shard_dirs=()
for ((i = 0; i < shards; i++)); do shard_dirs+=("$out/records/shard_$i"); done
case $tool in
  parallel)
    parallel --will-cite -q --halt now,fail=1 -j "$jobs" \
      "$eval_bin" run --out "$out/records/shard_{}" --shard "{}/$shards" "$@" ::: $(seq 0 $((shards - 1))) ;;
  xargs)
    seq 0 $((shards - 1)) | xargs -P "$jobs" -I{} "$eval_bin" run --out "$out/records/shard_{}" --shard "{}/$shards" "$@" ;;
  *) echo "eval_local.sh: --tool parallel or xargs" >&2; exit 2 ;;
esac
"$eval_bin" merge --out "$out/merged" "${shard_dirs[@]}"
