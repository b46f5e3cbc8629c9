#!/bin/bash
# ctest readme_snippets: every fenced ```cpp and ```c block of README.md's
# "## Using the library" section compiles as written, each as its own
# translation unit (C++17 / C99, -Wall -Wextra -Werror), against core/.
# Usage: check_snippets.sh SOURCE_DIR CC CXX OUT_DIR
set -euo pipefail
src=$1 cc=$2 cxx=$3 out=$4
rm -rf "$out" && mkdir -p "$out"
awk -v out="$out" '
  /^## / { in_section = ($0 == "## Using the library") ; next }
  in_section && /^```(cpp|c)$/ { lang = substr($0, 4); n++; file = sprintf("%s/snippet_%d.%s", out, n, lang); next }
  in_section && /^```$/ && file != "" { close(file); file = ""; next }
  file != "" { print > file }
' "$src/README.md"
cpp=$(find "$out" -name '*.cpp' | wc -l) c=$(find "$out" -name '*.c' | wc -l)
echo "README \"Using the library\": $cpp C++ and $c C snippets"
((cpp >= 2 && c >= 1)) || { echo "FAIL: expected at least 2 C++ and 1 C snippet"; exit 1; }
status=0
for f in "$out"/snippet_*; do
  case $f in
    *.cpp) cmd=("$cxx" -std=c++17 -Wall -Wextra -Werror -c "$f" -I "$src/core" -o "$f.o") ;;
    *.c) cmd=("$cc" -std=c99 -pedantic -Wall -Wextra -Werror -c "$f" -I "$src/core" -o "$f.o") ;;
  esac
  if "${cmd[@]}"; then echo "compiles: $(basename "$f")"; else echo "FAIL: $(basename "$f") does not compile:"; cat -n "$f"; status=1; fi
done
exit $status
