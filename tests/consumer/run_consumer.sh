#!/bin/bash
# ctest consumer_*: the consumer project (tests/consumer/) against this build.
#   run_consumer.sh package|c_only|library_preset|fetchcontent|subdirectory BUILD_DIR SOURCE_DIR CC CXX
# package: installs BUILD_DIR into BUILD_DIR/consumer/prefix, builds the
# consumer with find_package(sharp) and runs it; c_only: the same with a
# project of LANGUAGES C only (c_only/) that links nothing but sharp::sharp;
# library_preset: builds the library alone with CMakePresets.json's `library`
# preset (its own binary dir), installs it (bin/sharp_wcet included), and builds and runs the C++, C and
# C-only consumers against that install, as docs/quickstart.md says; fetchcontent: builds the
# library from SOURCE_DIR inside the consumer and runs it; subdirectory:
# configures only (the cache guard). The programs must print the hashes of
# the in-tree C++ twin (BUILD_DIR/tests/c_api/sharp_cpp_twin).
set -euo pipefail
mode=$1 build=$(realpath "$2") src=$(realpath "$3") cc=$4 cxx=$5
here=$(dirname "$(realpath "$0")")
work=$build/consumer/$mode
rm -rf "$work"
mkdir -p "$work"
args=(-S "$here" -B "$work/build" -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" -DSHARP_CONSUMER_MODE=$mode)
targets=(consumer_cpp consumer_c)
case $mode in
  library_preset)
    (cd "$src" && cmake --preset library -B "$work/library" -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx") \
      >"$work/library.log"
    cmake --build "$work/library" -j2 >>"$work/library.log"
    cmake --install "$work/library" --prefix "$work/prefix" >"$work/install.log"
    test ! -e "$work/library/tests" # the preset builds no tests
    test -x "$work/prefix/bin/sharp_wcet" # but the on-target tool, installed
    for project in "$here" "$here/c_only"; do
      name=$(basename "$project")
      cmake -S "$project" -B "$work/$name" -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
        -DSHARP_CONSUMER_MODE=package -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
      cmake --build "$work/$name" -j2 >/dev/null
    done
    sa=${SHARP_TESTDATA:?}/rt_seed1.bin ma=$SHARP_TESTDATA/rt_ma_seed4.bin
    ref=$("$build/tests/c_api/sharp_cpp_twin" "$sa" "$ma" | grep -E '^(sa|ma)_hash:')
    for prog in consumer/consumer_cpp consumer/consumer_c c_only/consumer_c_only; do
      got=$("$work/$prog" "$sa" "$ma" | grep -E '^(sa|ma)_hash:')
      [[ $got == "$ref" ]] || { echo "FAIL: $prog differs from the in-tree twin"; diff <(echo "$ref") <(echo "$got"); exit 1; }
      echo "$prog against the library preset's install: $(tr '\n' ' ' <<<"$got")(same as in-tree)"
    done
    exit 0
    ;;
  c_only)
    here=$here/c_only
    targets=(consumer_c_only)
    args=(-S "$here" -B "$work/build" -DCMAKE_C_COMPILER="$cc")
    ;&
  package)
    cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
    # The public headers and the C API are installed; the kernels' internals are not.
    test -f "$work/prefix/include/sharp/c/sharp.h"
    test -f "$work/prefix/include/sharp/engine/world_engine.h"
    test -f "$work/prefix/lib/cmake/sharp/sharpConfigVersion.cmake"
    ! find "$work/prefix" -name 'kernel_table.h' -o -name '*.inc' | grep -q .
    args+=(-DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$work/prefix")
    ;;
  fetchcontent) args+=(-DCMAKE_BUILD_TYPE=Release -DSHARP_SOURCE="$src") ;;
  subdirectory) args+=(-DSHARP_SOURCE="$src") ;;  # no build type: sharp must not set the parent's
  *) echo "unknown mode $mode"; exit 2 ;;
esac
cmake "${args[@]}"
if [[ $mode == subdirectory ]]; then
  exit 0
fi
cmake --build "$work/build" -j2 --target "${targets[@]}"
sa=${SHARP_TESTDATA:?}/rt_seed1.bin ma=$SHARP_TESTDATA/rt_ma_seed4.bin
ref=$("$build/tests/c_api/sharp_cpp_twin" "$sa" "$ma" | grep -E '^(sa|ma)_hash:')
for prog in "${targets[@]}"; do
  got=$("$work/build/$prog" "$sa" "$ma" | grep -E '^(sa|ma)_hash:')
  if [[ $got != "$ref" ]]; then
    echo "FAIL: $prog hashes differ from the in-tree twin:"; diff <(echo "$ref") <(echo "$got"); exit 1
  fi
  echo "$prog: $(tr '\n' ' ' <<<"$got")(same as in-tree)"
done
