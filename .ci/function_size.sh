#!/bin/bash
# CI stage: no function in core/ longer than 80 lines (clang-tidy's
# readability-function-size, LineThreshold 80). Checked on every translation
# unit under core/src/, tests/cpp/ and examples/ of the compile database, so
# that header templates only the tests or tools include are parsed too; only
# findings in core/ count, the generated blob layout excepted.
# Usage: bash .ci/function_size.sh [BUILD_DIR]   (default build-function-size;
# configured here with CMAKE_EXPORT_COMPILE_COMMANDS=ON, nothing is built).
# Exit status: 0 when no finding remains, 1 otherwise (or when a TU does not parse).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh
# shellcheck source=.ci/install-missing.sh
source .ci/install-missing.sh
install_missing clang-tidy
root=$PWD
build=${1:-build-function-size}
cmake -S . -B "$build" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null

logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
# One clang-tidy per file; it runs every compile command the database has
# for that file (a source built into two libraries is checked with both flag sets).
python3 - "$build/compile_commands.json" "$root" >"$logs/files" <<'EOF'
import json, os, sys
root = sys.argv[2]
dirs = tuple(os.path.join(root, d) + os.sep for d in ("core/src", "tests/cpp", "examples"))
files = {os.path.normpath(os.path.join(e["directory"], e["file"])) for e in json.load(open(sys.argv[1]))}
print("\n".join(sorted(f for f in files if f.startswith(dirs))))
EOF
echo "function-size: $(wc -l <"$logs/files") files"
tidy_one() {
  local log
  log="$logs/$(echo "$1" | md5sum | cut -c1-16).log"
  clang-tidy -p "$build" --quiet -checks='-*,readability-function-size' \
    -config='{CheckOptions: [{key: readability-function-size.LineThreshold, value: 80}]}' \
    -header-filter="$root/core/.*" "$1" >"$log" 2>&1 && return 0
  echo "clang-tidy failed on $1:"
  grep -E "error:" "$log" | head -20
  return 1
}
export -f tidy_one
export build logs root
tidy_rc=0
# shellcheck disable=SC2016  # expanded by the inner bash
xargs -P"$(nproc)" -n1 bash -c 'tidy_one "$1"' _ <"$logs/files" || tidy_rc=1

# A finding is a warning line and, after it, its note with the line count.
# Main-file findings in tests/ and examples/ are not this rule's business.
cat "$logs"/*.log | awk -v core="$root/core/" '
  /warning: function .* exceeds recommended size\/complexity thresholds/ {
    loc = $1; sub(/:[0-9]+:$/, "", loc)
    keep = index(loc, core) == 1 && loc !~ /layout\.generated\.h:/
    name = $0; sub(/^[^\x27]*\x27/, "", name); sub(/\x27.*/, "", name)
    next
  }
  keep && / note: [0-9]+ lines including/ {
    n = $0; sub(/.* note: /, "", n); sub(/ lines.*/, "", n)
    print substr(loc, length(core) - 4) " " name " (" n " lines)"
    keep = 0
  }' | sort -t: -k1,1 -k2,2n -u >"$logs/findings"

count=$(wc -l <"$logs/findings")
cat "$logs/findings"
echo "function-size: $count function(s) over 80 lines in core/, $(($(date +%s) - start)) s"
((count == 0 && tidy_rc == 0))
