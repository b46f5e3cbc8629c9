#!/bin/bash
# CI stage wcet: the timing-evidence pipeline end to end (docs/wcet.md). Builds sharp_wcet in
# the test build, makes the fixture blobs if they are missing, measures four short runs
# (SHARP_WCET_SAMPLES steps for the 1-target runs, default 300; SHARP_WCET_SAMPLES_MANY for
# the 16-target and 8-row runs, default 100: at 0.4-0.7 s a step they are most of the stage):
#   world_t1_warm   rt_seed1.bin     --engine world --targets 1  --mode warm
#   world_t16_warm  rt_seed1.bin     --engine world --targets 16 --mode warm
#   ma_t8_warm      rt_ma_seed4.bin  --engine ma    --targets 8  --mode warm
#   world_t1_cold   rt_seed1.bin     --engine world --targets 1  --mode cold
# then runs codegen/sharp-wcet-report over the four CSVs and checks that report.md, the step
# plot and the block plots exist and that the report has every section for every run. No
# timing threshold: a shared CI machine's times are evidence of nothing, and a report that
# refuses a pWCET there ("not given: i.i.d. rejected") passes the stage like one that gives it.
#
#   bash .ci/wcet.sh                      (as root on Debian 12, after tests/run_all.sh or alone)
#   SHARP_WCET_SYNTHETIC=1 bash .ci/wcet.sh   (synthetic CSVs instead of the tool: the report half)
#
# Env: SHARP_BUILD_DIR (default build), SHARP_TESTDATA (default $SHARP_BUILD_DIR/testdata),
# SHARP_PYTHON (default /usr/bin/python3), SHARP_WCET_SAMPLES (300), SHARP_WCET_SAMPLES_MANY
# (100), SHARP_WCET_OUT (default
# $SHARP_BUILD_DIR/wcet), SHARP_WCET_RUN_TIMEOUT (seconds per measured run, default 240).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh
build=${SHARP_BUILD_DIR:-build}
data=${SHARP_TESTDATA:-$build/testdata}
py=${SHARP_PYTHON:-/usr/bin/python3}
samples=${SHARP_WCET_SAMPLES:-300}
samples_many=${SHARP_WCET_SAMPLES_MANY:-100}
out=${SHARP_WCET_OUT:-$build/wcet}
runs=(world_t1_warm world_t16_warm ma_t8_warm world_t1_cold)
rm -rf "$out"
mkdir -p "$out/csv"

# The tool's arguments per run (the file names above).
run_args() {
  case $1 in
    world_t1_warm) echo "--weights $data/rt_seed1.bin --engine world --targets 1 --mode warm" ;;
    world_t16_warm) echo "--weights $data/rt_seed1.bin --engine world --targets 16 --mode warm" ;;
    ma_t8_warm) echo "--weights $data/rt_ma_seed4.bin --engine ma --targets 8 --mode warm" ;;
    world_t1_cold) echo "--weights $data/rt_seed1.bin --engine world --targets 1 --mode cold" ;;
  esac
}

measure() {
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
  if ! cmake --build "$build" --target sharp_wcet -j"$(nproc)"; then
    echo "FAIL: wcet: cannot build the target sharp_wcet in $build" >&2
    exit 1
  fi
  local tool
  tool=$(find "$build" -type f -name sharp_wcet -perm -u+x | head -1)
  [[ -n $tool ]] || { echo "FAIL: wcet: sharp_wcet built but not found under $build" >&2; exit 1; }
  if [[ ! -f $data/rt_seed1.bin || ! -f $data/rt_ma_seed4.bin ]]; then
    SHARP_PYTHON=$py bash tests/make_test_blobs.sh "$data" >/dev/null
  fi
  echo "wcet: built $tool and the fixture blobs in $(($(date +%s) - start)) s"
  local r t0 n
  for r in "${runs[@]}"; do
    t0=$(date +%s)
    n=$samples
    [[ $r == world_t16_warm || $r == ma_t8_warm ]] && n=$samples_many
    # shellcheck disable=SC2046  # run_args is a word list by design
    timeout "${SHARP_WCET_RUN_TIMEOUT:-240}" "$tool" $(run_args "$r") --samples "$n" --csv "$out/csv/$r.csv"
    echo "wcet: $r: $(grep -c ',step,' "$out/csv/$r.csv") steps in $(($(date +%s) - t0)) s"
  done
}

# Synthetic stand-ins of the four runs: i.i.d. laws for three, an AR(1) series for the last,
# so the check sees a given pWCET, a block-maxima bound and a refused one (its GPD).
synthesise() {
  local gen=(env PYTHONPATH=codegen "$py" -m sharp_codegen.wcet.synthetic --samples "$samples")
  "${gen[@]}" "$out/csv/world_t1_warm.csv" --law gumbel --seed 1 --targets 1
  "${gen[@]}" "$out/csv/world_t16_warm.csv" --law gumbel --seed 2 --targets 16 --loc-ms 480 --scale-ms 4
  "${gen[@]}" "$out/csv/ma_t8_warm.csv" --law lognormal --seed 3 --engine ma --targets 8 --loc-ms 250 --scale-ms 3
  "${gen[@]}" "$out/csv/world_t1_cold.csv" --law ar1 --seed 4 --targets 1 --mode cold --loc-ms 34
  echo "wcet: SHARP_WCET_SYNTHETIC=1: synthetic CSVs, sharp_wcet neither built nor run"
}

# report.md and the plots exist; every run has its section and every subsection once; each
# run's pWCET lines say "given (<basis>)" or "not given: <why>" for each of the three fits; every linked plot exists.
check_report() {
  local rep=$out/report/report.md fail=0 r s n
  [[ -s $rep && -s $out/report/step_exceedance.svg ]] || { echo "FAIL: wcet: report.md or step_exceedance.svg missing" >&2; return 1; }
  for s in "## Runs compared" "## Method" "## Plots"; do
    grep -qx "$s" "$rep" || { echo "FAIL: wcet: no '$s' in report.md" >&2; fail=1; }
  done
  for r in "${runs[@]}"; do
    grep -q "^## Run \`$r\`: " "$rep" || { echo "FAIL: wcet: no section for run $r" >&2; fail=1; }
  done
  for s in "### Set-up" "### Step times" "### Blocks" "### Independence and identical distribution" \
    "### Tail fit" "### pWCET"; do
    n=$(grep -cx "$s" "$rep" || true)
    ((n == ${#runs[@]})) || { echo "FAIL: wcet: '$s' $n times, expected ${#runs[@]}" >&2; fail=1; }
  done
  n=$(grep -cE '^- (GEV|Gumbel|GPD): (given \([^()]+\)|not given: .+)\.$' "$rep" || true)
  ((n == 3 * ${#runs[@]})) || { echo "FAIL: wcet: $n pWCET verdict lines, expected $((3 * ${#runs[@]}))" >&2; fail=1; }
  n=0
  for s in $(grep -oE '\(block_[A-Za-z0-9_]+_exceedance\.svg\)' "$rep" | tr -d '()'); do
    [[ -s $out/report/$s ]] || { echo "FAIL: wcet: $s linked but missing" >&2; fail=1; }
    n=$((n + 1))
  done
  ((n > 0)) || { echo "FAIL: wcet: no block plot" >&2; fail=1; }
  echo "wcet: report.md: ${#runs[@]} runs, $n block plots; comparison:"
  sed -n '/^## Runs compared/,/^## Method/p' "$rep" | grep '^|'
  return "$fail"
}

if [[ ${SHARP_WCET_SYNTHETIC:-0} == 1 ]]; then synthesise; else measure; fi
csvs=()
for r in "${runs[@]}"; do csvs+=("$out/csv/$r.csv"); done
"$py" codegen/sharp-wcet-report "${csvs[@]}" --out "$out/report"
status=0
check_report || status=1
echo "wcet: report in $out/report; stage elapsed $(($(date +%s) - start)) s; status $status"
exit "$status"
