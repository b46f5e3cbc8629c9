#!/bin/bash
# ctest c_sizes_header_mismatch: a sharp.h whose compile-time engine sizes are
# not the library's cannot build the library. Compiles the C API's source
# (syntax only) against the header as it is (must build) and against copies
# with SHARP_WORLD_ENGINE_SIZE, SHARP_MA_ENGINE_SIZE or SHARP_WORLD_ENGINE_ALIGN
# changed (each must fail, on that macro's static_assert).
# Usage: check_size_header.sh CXX SOURCE_DIR
set -uo pipefail
cxx=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
compile() {  # INCLUDE_FIRST -> compiler output; status of the compiler
  "$cxx" -std=c++17 -fsyntax-only ${1:+-I"$1"} -I"$src/core" -I"$src/core/src" "$src/core/src/c/sharp_c_api.cpp" 2>&1
}
if ! out=$(compile ""); then
  echo "FAIL: the C API does not build against its own header:"
  echo "$out" | head -20
  exit 1
fi
echo "ok: builds against core/sharp/c/sharp.h"
failed=0
for macro in SHARP_WORLD_ENGINE_SIZE SHARP_MA_ENGINE_SIZE SHARP_WORLD_ENGINE_ALIGN; do
  mkdir -p "$tmp/$macro/sharp/c"
  # Every data model's value of the macro, 64 bytes more.
  awk -v m="$macro" '$1 == "#define" && $2 == m { sub(/u$/, "", $3); $3 = ($3 + 64) "u" } { print }' \
    "$src/core/sharp/c/sharp.h" >"$tmp/$macro/sharp/c/sharp.h"
  if cmp -s "$src/core/sharp/c/sharp.h" "$tmp/$macro/sharp/c/sharp.h"; then
    echo "FAIL: no #define $macro in sharp.h to edit"
    failed=1
    continue
  fi
  if out=$(compile "$tmp/$macro"); then
    echo "FAIL: the library built with a wrong $macro"
    failed=1
  elif grep -q "sharp.h: $macro is not this library's" <<<"$out"; then
    echo "ok: a wrong $macro fails the build on its static_assert"
  else
    echo "FAIL: a wrong $macro failed the build, but not on its static_assert:"
    echo "$out" | grep -m5 error
    failed=1
  fi
done
exit $failed
