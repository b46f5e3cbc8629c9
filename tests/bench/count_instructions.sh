#!/bin/bash
# Instruction counts per step of the single-agent engine at full capacity
# (64 agents / 256 lanes, sharp_count_steps), per kernel set, on the targets
# this machine can run: AArch64 / armhf under qemu-user with the counting
# plugin (qemu_insn_count.c), x86-64 natively under callgrind and, with the
# same plugin as ARM, under qemu-x86_64 (SHARP_COUNT_QEMU_X86=1). Instruction counts, NOT times: an
# A53 and an A78AE execute the same count at very different speeds, and an
# x86 instruction is not an ARM one (docs/performance.md, ARM section).
#
#   bash tests/bench/count_instructions.sh HOST_BUILD [AARCH64_BUILD] [ARMHF_BUILD]
#
# Builds: HOST_BUILD an x86-64 build with tests/bench/sharp_count_steps
# (benchmarks on); the cross builds from .ci/cross.sh or
#   cmake -DCMAKE_TOOLCHAIN_FILE=platform/toolchains/<triple>.cmake -DSHARP_BENCH_COUNT_ONLY=ON ...
# (target sharp_count_steps). Missing builds are skipped. Blob:
# $SHARP_BENCH_BLOB or HOST_BUILD/testdata/rt_seed1.bin.
# Per-step counts are differences of whole-process counts C(FIRST, N):
#   first = C(1, 0) - C(0, 0); streaming = C(1, 1) - C(1, 0) (the first
#   streaming step, scene 2 one second after scene 1; later steps see other
#   scenes, whose target sets and so counts differ slightly).
set -euo pipefail
cd "$(dirname "$0")/../.."
HOST=${1:?usage: count_instructions.sh HOST_BUILD [AARCH64_BUILD] [ARMHF_BUILD]}
A64=${2:-}
A32=${3:-}
BLOB=${SHARP_BENCH_BLOB:-$HOST/testdata/rt_seed1.bin}
[ -f "$BLOB" ] || { echo "count_instructions: no blob $BLOB" >&2; exit 1; }
TMP=$(mktemp -d "${TMPDIR:-/tmp}/sharp_count.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
PLUGIN=$TMP/libqemu_insn_count.so
gcc -shared -fPIC -O2 -Wall -Wextra -o "$PLUGIN" tests/bench/qemu_insn_count.c

# count KIND TOOL FIRST N: whole-process instruction count of one run
# (KIND: callgrind, or "qemu <emulator and its options>").
count() {
  local kind=$1 tool=$2 first=$3 n=$4 log=$TMP/run.log
  case "$kind" in
    callgrind)
      valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.out" "$tool" "$BLOB" "$first" "$n" >/dev/null 2>"$log"
      sed -n 's/^totals: *//p' "$TMP/cg.out" ;;
    qemu\ *)
      local q
      read -r -a q <<<"${kind#qemu }"
      "${q[@]}" -plugin "$PLUGIN" -d plugin "$tool" "$BLOB" "$first" "$n" >/dev/null 2>"$log"
      sed -n 's/^qemu_insn_count: //p' "$log" ;;
  esac
}

# measure LABEL KIND TOOL SET
measure() {
  local label=$1 kind=$2 tool=$3 set=$4
  [ -x "$tool" ] || { echo "skip $label: $tool not built"; return 0; }
  export SHARP_KERNELS=$set
  local c00 c10 c11
  c00=$(count "$kind" "$tool" 0 0)
  c10=$(count "$kind" "$tool" 1 0)
  c11=$(count "$kind" "$tool" 1 1)
  unset SHARP_KERNELS
  if [ -z "$c00" ] || [ -z "$c10" ] || [ -z "$c11" ]; then
    echo "FAIL $label: no count"; tail -3 "$TMP/run.log"; return 1
  fi
  awk -v l="$label" -v a="$c00" -v b="$c10" -v c="$c11" 'BEGIN {
    printf "%-34s first step %8.1f M instructions, streaming step %8.1f M (init+load %.1f M)\n",
           l, (b - a) / 1e6, (c - b) / 1e6, a / 1e6 }'
}

start=$(date +%s)
echo "per-step instruction counts, full scene 64 agents / 256 lanes, one thread (not times)"
H=$HOST/tests/bench/sharp_count_steps
if command -v valgrind >/dev/null; then
  measure "x86-64 sse2 (callgrind)" callgrind "$H" sse2
  measure "x86-64 avx2-fma (callgrind)" callgrind "$H" avx2
fi
# The same plugin on x86-64 (a cross-check of the two counters; slow): SHARP_COUNT_QEMU_X86=1.
if [ "${SHARP_COUNT_QEMU_X86:-0}" = 1 ]; then
  measure "x86-64 sse2 (qemu plugin)" "qemu qemu-x86_64 -cpu max" "$H" sse2
  measure "x86-64 avx2-fma (qemu plugin)" "qemu qemu-x86_64 -cpu max" "$H" avx2
fi
if [ -n "$A64" ]; then
  T=$A64/tests/bench/sharp_count_steps
  measure "aarch64 generic (qemu plugin)" "qemu qemu-aarch64 -L /usr/aarch64-linux-gnu" "$T" generic
  measure "aarch64 neon-fma (qemu plugin)" "qemu qemu-aarch64 -L /usr/aarch64-linux-gnu" "$T" neon
fi
if [ -n "$A32" ]; then
  T=$A32/tests/bench/sharp_count_steps
  measure "armhf generic (qemu plugin)" "qemu qemu-arm -L /usr/arm-linux-gnueabihf" "$T" generic
fi
echo "($(($(date +%s) - start)) s)"
