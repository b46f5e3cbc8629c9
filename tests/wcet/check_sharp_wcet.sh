#!/bin/bash
# ctest sharp_wcet: runs sharp_wcet for a few samples on the fixture blobs and
# checks the CSV's form (docs/wcet.md), not its timings: the world engine
# (AV2, warm and cold, with and without the companion file; AV1 and nuScenes
# warm) and the multi-agent engine (warm and cold). Each run must exit 0 and
# write every header key, the column line, one `step` row per sample with
# status kOk, and `block` rows whose names are timed blocks, among them one
# kWorldStep per step. Then the usage errors exit 2.
#   check_sharp_wcet.sh SHARP_WCET TESTDATA OUT_DIR
set -uo pipefail
wcet=$1 data=$2 out=$3
mkdir -p "$out"
fail=0
keys=(tool date machine kernel_set build_fingerprint engine preset capacity targets samples warmup mode corunner
      corunner_detail cpu rt mlock weights pack panels scene full_target_sets clock cycles llc_bytes evict_bytes
      threads marks_per_step block_rows marks_dropped marks_unpaired failed_rows)
columns='sample,kind,block,row,stream,worker,wall_ns,cpu_ns,cycles,status'

check_csv() {  # NAME CSV SAMPLES ENGINE MODE
  local name=$1 csv=$2 samples=$3 engine=$4 mode=$5 k
  for k in "${keys[@]}"; do
    grep -q "^# $k: ." "$csv" || { echo "FAIL $name: header key '$k' missing"; return 1; }
  done
  grep -qx '# tool: sharp_wcet 1' "$csv" || { echo "FAIL $name: not 'tool: sharp_wcet 1'"; return 1; }
  grep -qx "# engine: $engine" "$csv" && grep -qx "# mode: $mode" "$csv" && grep -qx "# samples: $samples" "$csv" ||
    { echo "FAIL $name: engine/mode/samples header values"; return 1; }
  grep -qE '^# build_fingerprint: 0x[0-9a-f]{8}$' "$csv" || { echo "FAIL $name: build_fingerprint not hex"; return 1; }
  [[ $(grep -v '^#' "$csv" | head -1) == "$columns" ]] || { echo "FAIL $name: column line"; return 1; }
  awk -F, -v samples="$samples" -v name="$name" '
    /^#/ || NR == 0 { next }
    $1 == "sample" { next }
    NF != 10 { print "FAIL " name ": row of " NF " fields: " $0; bad = 1; next }
    $2 == "step" {
      steps++
      if ($3 != "step" || $4 != -1 || $5 != -1 || $6 != 0 || $7 !~ /^[0-9]+$/ || $7 == 0 || $8 !~ /^[0-9]+$/ ||
          ($9 != "" && $9 !~ /^[0-9]+$/) || $10 != "kOk") { print "FAIL " name ": step row: " $0; bad = 1 }
      next
    }
    $2 == "block" {
      blocks++
      if ($3 !~ /^k[A-Z][A-Za-z]+$/ || $7 !~ /^[0-9]+$/ || $8 != "" || $9 != "" || $10 != "") {
        print "FAIL " name ": block row: " $0; bad = 1
      }
      if ($3 == "kWorldStep") world_steps++
      next
    }
    { print "FAIL " name ": unknown row kind: " $0; bad = 1 }
    END {
      if (steps != samples) { print "FAIL " name ": " steps " step rows, want " samples; bad = 1 }
      if (world_steps != samples) { print "FAIL " name ": " world_steps " kWorldStep blocks, want " samples; bad = 1 }
      if (blocks < 3 * samples) { print "FAIL " name ": only " blocks " block rows"; bad = 1 }
      if (!bad) print name ": " steps " steps kOk, " blocks " block rows"
      exit bad
    }' "$csv"
}

run() {  # NAME SAMPLES ENGINE MODE ARGS...
  local name=$1 samples=$2 engine=$3 mode=$4
  shift 4
  local csv=$out/$name.csv
  rm -f "$csv"
  if ! "$wcet" --engine "$engine" --mode "$mode" --samples "$samples" --warmup 1 --csv "$csv" "$@" >"$out/$name.log" 2>&1; then
    echo "FAIL $name: exit $? ($(tail -1 "$out/$name.log"))"
    fail=1
    return
  fi
  check_csv "$name" "$csv" "$samples" "$engine" "$mode" || fail=1
}

run world_warm 3 world warm --weights "$data/rt_seed1.bin" --targets 2
run world_cold 2 world cold --weights "$data/rt_seed1.bin" --pack "$data/rt_seed1.pack" --targets 2
run world_av1 1 world warm --weights "$data/rt_av1_seed21.bin" --preset av1 --targets 1
run world_nus 1 world warm --weights "$data/rt_nus_seed22.bin" --preset nus --targets 1
run ma_warm 3 ma warm --weights "$data/rt_ma_seed4.bin" --targets 2
run ma_cold 2 ma cold --weights "$data/rt_ma_seed4.bin" --pack "$data/rt_ma_seed4.pack" --targets 2
run world_single 2 world warm --weights "$data/rt_seed1.single.bin" --targets 1
run ma_single 2 ma warm --weights "$data/rt_ma_seed4.single.bin" --targets 2
run world_full_sets 2 world warm --weights "$data/rt_seed1.single.bin" --targets 2 --profile-full-target-sets
grep -q '^# full_target_sets: yes' "$out/world_full_sets.csv" && grep -q '^# full_target_sets: no' "$out/world_warm.csv" ||
  { echo "FAIL: full_target_sets header (yes with --profile-full-target-sets, no without)"; fail=1; }
grep -qx '# panels: companion' "$out/world_cold.csv" && grep -qx '# panels: buffer' "$out/world_warm.csv" &&
  grep -qx '# panels: single file' "$out/world_single.csv" && grep -qx '# panels: single file' "$out/ma_single.csv" ||
  { echo "FAIL: panels header (companion with --pack, buffer without, the single file's own)"; fail=1; }
grep -q 'block,kConsistencyModule,' "$out/ma_warm.csv" || { echo "FAIL: ma run without kConsistencyModule rows"; fail=1; }

usage() {  # WHY ARGS...: must exit 2
  local why=$1
  shift
  "$wcet" "$@" >/dev/null 2>&1
  local rc=$?
  ((rc == 2)) || { echo "FAIL usage ($why): exit $rc, want 2"; fail=1; }
}
base=(--weights "$data/rt_seed1.bin" --samples 1 --mode warm --csv "$out/usage.csv")
usage "no arguments"
usage "17 world targets" "${base[@]}" --engine world --targets 17
usage "9 ma rows" "${base[@]}" --engine ma --targets 9
usage "ma with av1" "${base[@]}" --engine ma --preset av1 --targets 1
usage "bad mode" --weights x --samples 1 --mode hot --csv "$out/usage.csv" --engine world --targets 1
usage "unknown option" "${base[@]}" --engine world --targets 1 --frobnicate 1
"$wcet" --weights "$data/rt_ma_seed4.bin" --engine world --targets 1 --samples 1 --mode warm --csv "$out/x.csv" \
  >/dev/null 2>&1
(($? == 1)) || { echo "FAIL: a multi-agent blob for the world engine must exit 1"; fail=1; }
((fail == 0)) && echo "sharp_wcet: all checks passed"
exit $fail
