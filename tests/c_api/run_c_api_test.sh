#!/bin/bash
# Runs probe programs on the fixture blobs and compares their hashes.
#   run_c_api_test.sh same REF_BIN BIN   both succeed and print the same sa_hash/ma_hash lines
#   run_c_api_test.sh same-packed REF_BIN BIN   as same; BIN also gets the companion files
#                                        (SA_BLOB MA_BLOB SA_PACK MA_PACK: the C program)
#   run_c_api_test.sh same-single REF_BIN BIN   as same-packed, BIN given the single-file
#                                        panel forms (NAME.single.bin) instead of the blobs
#   run_c_api_test.sh refused BIN        Init refuses with kBuildConfigMismatch (exit 3)
# Blobs: $SHARP_TESTDATA/rt_seed1.bin (single-agent) and rt_ma_seed4.bin (multi-agent),
# companions rt_seed1.pack and rt_ma_seed4.pack (tests/make_test_blobs.sh).
# Exit 77 (ctest: skipped) when a binary needs AVX2+FMA and the CPU lacks them.
set -uo pipefail
mode=$1
shift
sa=${SHARP_TESTDATA:?}/rt_seed1.bin
ma=$SHARP_TESTDATA/rt_ma_seed4.bin
packs=()
for bin in "$@"; do
  if [[ $bin == *avx2* || $bin == *fp_contract* ]] && ! grep -qw avx2 /proc/cpuinfo; then
    echo "skipped: $bin needs AVX2+FMA"
    exit 77
  fi
done
hashes() {  # BIN [PACKS...] -> its hash lines on stdout; fails if the program does
  local out
  out=$("$1" "$sa" "$ma" "${@:2}")
  local rc=$?
  echo "$out" >&2
  ((rc == 0)) || { echo "FAIL: $1 exited $rc" >&2; return 1; }
  grep -E '^(sa|ma)_hash: [0-9a-f]{16}$' <<<"$out"
}
[[ $mode == same-packed || $mode == same-single ]] && packs=("${sa%.bin}.pack" "${ma%.bin}.pack")
case $mode in
  same | same-packed | same-single)
    ref=$(hashes "$1") || exit 1
    if [[ $mode == same-single ]]; then
      sa=${sa%.bin}.single.bin ma=${ma%.bin}.single.bin
    fi
    got=$(hashes "$2" "${packs[@]}") || exit 1
    [[ $(wc -l <<<"$ref") -eq 2 ]] || { echo "FAIL: $1 printed no sa/ma hashes"; exit 1; }
    if [[ $ref != "$got" ]]; then
      echo "FAIL: hashes differ: $1 vs $2"
      diff <(echo "$ref") <(echo "$got")
      exit 1
    fi
    echo "same hashes: $(tr '\n' ' ' <<<"$ref")"
    ;;
  refused)
    out=$("$1" "$sa" "$ma")
    rc=$?
    echo "$out"
    if ((rc != 3)) || ! grep -q '^sa init: kBuildConfigMismatch$' <<<"$out"; then
      echo "FAIL: $1 exited $rc, want 3 with 'sa init: kBuildConfigMismatch'"
      exit 1
    fi
    echo "refused at Init as expected"
    ;;
  *)
    echo "usage: $0 same REF BIN | same-packed REF BIN | same-single REF BIN | refused BIN"
    exit 2
    ;;
esac
