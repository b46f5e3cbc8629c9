#!/bin/bash
# Submits a sharded sharp_eval run to Slurm: an array job of N shards, then the merge as a job
# that starts when every shard succeeded (docs/fleet_replay.md).
#
#   examples/fleet/slurm/submit.sh --shards N --out OUT_DIR [--eval PATH] [--golden MANIFEST]
#                         [--sbatch "OPTIONS"] [--wait] -- --weights BLOB [--weights MA_BLOB] SCENARIO...
#
# Everything after `--` goes to `sharp_eval run` (SCENARIO: files, directories, @LIST; paths must
# be visible from the compute nodes). Logs: OUT_DIR/logs/. Prints "array <id>" and "merge <id>".
# --sbatch adds options to both submissions (e.g. "--partition=cpu --time=02:00:00").
# --wait returns when the merge job has ended, with its exit status (sbatch --wait).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
shards= out= eval_bin=${SHARP_EVAL:-} golden= extra= wait=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --shards) shards=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --eval) eval_bin=$2; shift 2 ;;
    --golden) golden=$2; shift 2 ;;
    --sbatch) extra=$2; shift 2 ;;
    --wait) wait=1; shift ;;
    --) shift; break ;;
    *) echo "submit.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [[ -z $shards || -z $out || $# -eq 0 ]] || ! [[ $shards =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: submit.sh --shards N --out OUT_DIR [--eval PATH] [--golden MANIFEST] [--sbatch OPTS] [--wait] -- RUN_ARGS..." >&2
  exit 2
fi
if [[ -z $eval_bin ]]; then eval_bin=$(command -v sharp_eval || true); fi
if [[ -z $eval_bin || ! -x $eval_bin ]]; then
  echo "submit.sh: no sharp_eval binary (--eval PATH or SHARP_EVAL)" >&2
  exit 2
fi
abs() { [[ $1 == /* ]] && echo "$1" || echo "$PWD/$1"; }
eval_bin=$(abs "$eval_bin")
out=$(abs "$out")
mkdir -p "$out/logs" "$out/records"
env_list="ALL,SHARP_EVAL=$eval_bin"
[[ -n $golden ]] && env_list="$env_list,SHARP_EVAL_GOLDEN=$(abs "$golden")"
# shellcheck disable=SC2086  # $extra is a list of options
array=$(sbatch --parsable $extra --array=0-$((shards - 1)) --export="$env_list" \
  --output="$out/logs/shard_%a.out" "$here/eval_shard.sbatch" "$out" "$shards" "$@")
array=${array%%;*}
echo "array $array"
wait_opt=()
[[ $wait == 1 ]] && wait_opt=(--wait)
rc=0
# shellcheck disable=SC2086
merge=$(sbatch --parsable "${wait_opt[@]}" $extra --dependency=afterok:"$array" --kill-on-invalid-dep=yes \
  --export="$env_list" --output="$out/logs/merge.out" "$here/eval_merge.sbatch" "$out") || rc=$?
echo "merge ${merge%%;*}"
exit "$rc"
