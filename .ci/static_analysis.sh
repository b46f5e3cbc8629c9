#!/bin/bash
# CI stage: static analysis of core/ and platform/ (docs/safety/static_analysis.md).
# clang-tidy with the checked-in .clang-tidy over every core/src/ and platform/
# source of the compile database (their headers through HeaderFilterRegex),
# cppcheck (warning, style, performance, portability) over the same sources,
# and cppcheck's MISRA C:2012 addon over the C API header and the C example.
# Suppressions: inline with a reason, or .clang-tidy and
# .ci/static_analysis/cppcheck.suppress; their count per check is the table
# of the doc, which this stage checks is current (suppressions.py).
# Usage: bash .ci/static_analysis.sh [BUILD_DIR]   (default build-static-analysis;
# configured here with CMAKE_EXPORT_COMPILE_COMMANDS=ON, nothing is built).
# Exit status: 0 when no finding remains, 1 otherwise (or when a TU does not parse).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash .ci/install-deps.sh
# shellcheck source=.ci/install-missing.sh
source .ci/install-missing.sh
install_missing clang-tidy cppcheck
root=$PWD
build=${1:-build-static-analysis}
cmake -S . -B "$build" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null

logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
# One compile command per source of core/src/ and platform/: the library's own
# (a source the tests also build with other flags is analysed once).
mkdir -p "$build/static-analysis"
python3 - "$build/compile_commands.json" "$root" "$build/static-analysis/compile_commands.json" \
  >"$logs/files" <<'EOF'
import json, os, sys
root = sys.argv[2]
dirs = tuple(os.path.join(root, d) + os.sep for d in ("core/src", "platform"))
seen, keep = set(), []
for e in json.load(open(sys.argv[1])):
    f = os.path.normpath(os.path.join(e["directory"], e["file"]))
    if f.startswith(dirs) and f not in seen:
        seen.add(f)
        keep.append(e)
json.dump(keep, open(sys.argv[3], "w"), indent=1)
print("\n".join(sorted(seen)))
EOF
echo "static-analysis: $(wc -l <"$logs/files") files"
echo "static-analysis: $(clang-tidy --version | grep -o 'version [0-9.]*'), $(cppcheck --version)"

tidy_one() {
  local log
  log="$logs/tidy-$(echo "$1" | md5sum | cut -c1-16).log"
  clang-tidy -p "$build/static-analysis" --quiet "$1" >"$log" 2>&1 && return 0
  grep -q "error:" "$log" || return 0  # warnings only: counted below
  echo "clang-tidy failed on $1:"
  grep -E "error:" "$log" | head -20
  return 1
}
export -f tidy_one
export build logs
tidy_rc=0
t0=$(date +%s)
# shellcheck disable=SC2016  # expanded by the inner bash
xargs -P"$(nproc)" -n1 bash -c 'tidy_one "$1"' _ <"$logs/files" || tidy_rc=1
echo "static-analysis: clang-tidy $(($(date +%s) - t0)) s"
# A header's finding is reported once per TU that includes it: unique lines.
cat "$logs"/tidy-*.log | grep -E "^$root/(core|platform)/.*: (warning|error): " |
  sed "s|^$root/||" | sort -u >"$logs/tidy-findings" || true

t0=$(date +%s)
template='{file}:{line}:{column}: {severity}: {message} [{id}]'
# cppcheck reads no system headers: UINTPTR_MAX is <stdint.h>'s LP64 value,
# so that sharp.h's data-model #if selects the engine sizes.
common=(--inline-suppr --suppressions-list=.ci/static_analysis/cppcheck.suppress
  -DUINTPTR_MAX=0xFFFFFFFFFFFFFFFFu --quiet --template="$template")
cppcheck --project="$build/static-analysis/compile_commands.json" -j"$(nproc)" \
  --enable=warning,style,performance,portability "${common[@]}" 2>"$logs/cppcheck.log"
# MISRA C:2012 rule numbers only: no rule texts are available (--rule-texts).
cppcheck --addon=misra --language=c --std=c99 --platform=unix64 -I core "${common[@]}" \
  core/sharp/c/sharp.h examples/minimal/minimal.c 2>"$logs/misra.log"
echo "static-analysis: cppcheck $(($(date +%s) - t0)) s"
cat "$logs/cppcheck.log" "$logs/misra.log" | grep -E ': [a-z]+: ' | sed "s|^$root/||" | sort -u \
  >"$logs/cppcheck-findings" || true

cat "$logs/tidy-findings" "$logs/cppcheck-findings"
count_by_id() { sed -E 's/.*\[([^]]+)\]$/\1/' "$1" | sort | uniq -c | sort -rn; }
echo "static-analysis: findings per check (clang-tidy, then cppcheck):"
count_by_id "$logs/tidy-findings"
count_by_id "$logs/cppcheck-findings"

# The doc's suppression table is the count of today's suppressions.
doc_rc=0
python3 .ci/static_analysis/suppressions.py --check docs/safety/static_analysis.md || doc_rc=1

tidy=$(wc -l <"$logs/tidy-findings")
cpp=$(wc -l <"$logs/cppcheck-findings")
echo "static-analysis: $tidy clang-tidy and $cpp cppcheck finding(s), $(($(date +%s) - start)) s"
((tidy == 0 && cpp == 0 && tidy_rc == 0 && doc_rc == 0))
