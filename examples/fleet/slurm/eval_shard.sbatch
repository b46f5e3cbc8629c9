#!/bin/bash
# One task of the sharp_eval array job: shard $SLURM_ARRAY_TASK_ID of N.
# Submitted by examples/fleet/slurm/submit.sh (docs/fleet_replay.md); by hand:
#   sbatch --array=0-$((N-1)) examples/fleet/slurm/eval_shard.sbatch OUT_DIR N --weights BLOB [--weights MA_BLOB] SCENARIO...
# SHARP_EVAL: the sharp_eval binary (default: sharp_eval on PATH). Writes OUT_DIR/records/<id>.json.
#SBATCH --job-name=sharp-eval
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?eval_shard.sbatch runs as an array job (sbatch --array=0-N-1)}"
out=${1:?OUT_DIR}
shards=${2:?N}
shift 2
# One engine thread per task: the bits do not depend on it, and Slurm gave us one CPU.
exec "${SHARP_EVAL:-sharp_eval}" run --out "$out/records" --shard "$SLURM_ARRAY_TASK_ID/$shards" "$@"
