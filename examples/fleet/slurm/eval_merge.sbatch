#!/bin/bash
# The merge after the sharp_eval array job (submitted with --dependency=afterok:<array job>):
#   OUT_DIR/records/*.json -> OUT_DIR/merged/{manifest.txt, manifest.steps.txt, metrics.md, metrics.json,
#   timing.md, timing.json}; with SHARP_EVAL_GOLDEN=MANIFEST also `sharp_eval check` against it
#   (the job fails when any scenario's bits changed; OUT_DIR/merged/check.txt lists them).
#SBATCH --job-name=sharp-eval-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail
out=${1:?OUT_DIR}
eval_bin=${SHARP_EVAL:-sharp_eval}
"$eval_bin" merge --out "$out/merged" "$out/records"
if [[ -n ${SHARP_EVAL_GOLDEN:-} ]]; then
  "$eval_bin" check "$SHARP_EVAL_GOLDEN" "$out/records" | tee "$out/merged/check.txt"
  exit "${PIPESTATUS[0]}"
fi
