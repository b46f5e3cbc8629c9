#!/bin/bash
# CI stage: core/ and platform/ (the tools included) compile without a warning
# under SHARP_STRICT_WARNINGS (-Wall -Wextra -Wpedantic -Wconversion
# -Wsign-conversion -Wshadow -Wdouble-promotion -Wcast-align -Wold-style-cast
# -Wnull-dereference, -Werror), with GCC and with clang 14, and the public
# headers do in a consumer translation unit (C++17, and sharp/c/sharp.h as
# C99: the targets of ctest public_headers_strict). Only those targets are
# built, in build-strict-gcc/ and build-strict-clang/ (SHARP_STRICT_BUILD_DIR
# prefix, default build-strict).
# Usage (as root on Debian 12): bash .ci/strict_warnings.sh
# Exit status: 0 when both compilers build every target without a warning.
set -uo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh || exit 1
bash .ci/install-clang.sh || exit 1
prefix=${SHARP_STRICT_BUILD_DIR:-build-strict}
targets=(sharp_core sharp_platform sharp_wcet sharp_public_headers sharp_public_headers_c)
status=0
for cc in gcc clang; do
  if [[ $cc == gcc ]]; then cxx=g++; else cxx=clang++; fi
  build=$prefix-$cc
  log=$build/strict_warnings.log
  CC=$cc CXX=$cxx cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DSHARP_STRICT_WARNINGS=ON \
    -DSHARP_BUILD_TESTS=ON -DSHARP_BUILD_EXAMPLES=OFF -DSHARP_BUILD_BENCHMARKS=OFF -DSHARP_BUILD_TOOLS=ON \
    >/dev/null || { status=1; continue; }
  # A clean build, so every translation unit is compiled (and can warn) again.
  cmake --build "$build" --target clean >/dev/null
  cmake --build "$build" --target "${targets[@]}" -j"$(nproc)" >"$log" 2>&1
  rc=$?
  warnings=$(grep -c 'warning:' "$log")
  errors=$(grep -c 'error:' "$log")
  grep -E 'warning:|error:' "$log" | sort -u | head -40
  echo "strict-warnings: $cc: $warnings warning(s), $errors error(s), build exit $rc"
  ((rc == 0 && warnings == 0)) || status=1
done
echo "strict-warnings: elapsed $(($(date +%s) - start)) s, status $status"
exit "$status"
