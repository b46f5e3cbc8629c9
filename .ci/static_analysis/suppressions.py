#!/usr/bin/env python3
"""Counts the static-analysis suppressions of the tree, per check.

Inline: NOLINT / NOLINTNEXTLINE / NOLINTBEGIN(check, ...) and
`cppcheck-suppress id` comments under core/, platform/ and examples/minimal/.
Global: the checks .clang-tidy disables and the ids of
.ci/static_analysis/cppcheck.suppress (a `:file` pattern limits one to a file).
Prints the table of docs/safety/static_analysis.md; --check DOC exits 1 when
the table between its markers differs, --write DOC rewrites it there.
"""
import collections
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
DIRS = ("core", "platform", "examples/minimal")
BEGIN, END = "<!-- suppressions: .ci/static_analysis/suppressions.py -->", "<!-- /suppressions -->"
NOLINT = re.compile(r"NOLINT(?:NEXTLINE|BEGIN)?(\(([^)]*)\))?")
CPPCHECK = re.compile(r"cppcheck-suppress\s+\[?([\w.,-]+)")


def inline():
    tidy, cpp = collections.Counter(), collections.Counter()
    for d in DIRS:
        for path in sorted((ROOT / d).rglob("*")):
            if path.suffix not in (".h", ".c", ".cpp", ".inc") or not path.is_file():
                continue
            for line in path.read_text(errors="replace").splitlines():
                for m in NOLINT.finditer(line):
                    checks = m.group(2) if m.group(1) else "(every check: not allowed)"
                    for c in checks.split(","):
                        tidy[c.strip()] += 1
                for m in CPPCHECK.finditer(line):
                    for c in m.group(1).split(","):
                        cpp[c] += 1
    return tidy, cpp


def global_exclusions():
    text = (ROOT / ".clang-tidy").read_text()
    checks = re.search(r"^Checks:\s*>-\n((?:\s+.*\n)+?)\S", text, re.M).group(1)
    tidy = [c.strip(" ,") for c in checks.split("\n") if c.strip(" ,").startswith("-")]
    tidy = [c[1:] for c in tidy if c != "-*"]
    cpp = [l.strip() for l in (ROOT / ".ci/static_analysis/cppcheck.suppress").read_text().splitlines()
           if l.strip() and not l.startswith("#")]
    return tidy, cpp


def table():
    tidy, cpp = inline()
    gtidy, gcpp = global_exclusions()
    rows = ["| tool | check | where | suppressions |", "|---|---|---|---|"]
    rows += [f"| clang-tidy | `{c}` | inline | {n} |" for c, n in sorted(tidy.items())]
    rows += [f"| cppcheck | `{c}` | inline | {n} |" for c, n in sorted(cpp.items())]
    rows += [f"| clang-tidy | `{c}` | `.clang-tidy` (disabled) | all |" for c in gtidy]
    for c in gcpp:
        cid, _, where = c.partition(":")
        scope = f"`{where.lstrip('*')}`" if where else "everywhere"
        rows.append(f"| cppcheck | `{cid}` | `cppcheck.suppress`, {scope} | all |")
    rows.append(f"| | | inline in total | clang-tidy {sum(tidy.values())}, cppcheck {sum(cpp.values())} |")
    return "\n".join(rows)


def main(argv):
    t = table()
    if len(argv) == 3 and argv[1] in ("--check", "--write"):
        doc = ROOT / argv[2]
        text = doc.read_text()
        head, sep, rest = text.partition(BEGIN + "\n")
        old, sep2, tail = rest.partition(END)
        if not sep or not sep2:
            print(f"suppressions: {argv[2]} has no {BEGIN} ... {END} block")
            return 1
        if argv[1] == "--write":
            doc.write_text(head + BEGIN + "\n" + t + "\n" + END + tail)
            return 0
        if old != t + "\n":
            print(f"suppressions: the table of {argv[2]} is stale; run "
                  f"python3 .ci/static_analysis/suppressions.py --write {argv[2]}")
            return 1
        print("suppressions: the table is current")
        return 0
    print(t)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
