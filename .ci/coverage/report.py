#!/usr/bin/env python3
"""Structural-coverage report and gate of the coverage stage (.ci/coverage.sh).

Reads two gcovr 5.2 JSON reports of the same run, one honouring the
exclusion markers and one with --no-markers, and the reviewed exclusions
file docs/safety/coverage_exclusions.md. Writes the summary page
docs/safety/coverage.md (per directory: lines, branches, decisions,
functions; the exclusions per category) and fails (exit 1, a FAIL line per
finding) when
  - core/ is under the thresholds (lines, branches; THRESHOLDS below),
  - a function of core/ was called by no test in any instantiation,
  - a GCOVR_EXCL marker has no id, or its id is not in the exclusions file,
    or an id there is used by no marker.
Coverage is counted as gcovr counts it: a line is covered when executed at
least once, a branch when taken at least once; lines gcov marks as non-code
and branches removed by --exclude-unreachable-branches and
--exclude-throw-branches are not counted.

  report.py --marked M.json --raw R.json [--write DOC | --check DOC]
"""
import argparse
import collections
import json
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXCLUSIONS = ROOT / "docs/safety/coverage_exclusions.md"
SCOPES = ("core/", "platform/")
THRESHOLDS = {"core/": {"lines": 99.5, "branches": 90.0}}
FUNCTION_SCOPE = "core/"  # every function there called by some test
# A marker and its id: `// GCOVR_EXCL_BR_LINE scratch-trap`.
MARKER = re.compile(r"GCOVR_EXCL_(BR_)?(LINE|START|STOP)\b[ :]*([a-z0-9-]*)")
ROW = re.compile(r"^\| `([a-z0-9-]+)` \| ([a-z-]+) \|")


def load(path):
    files = json.loads(pathlib.Path(path).read_text())["files"]
    return {f["file"]: f for f in files if f["file"].startswith(SCOPES)}


def exclusion_ids():
    ids = {}
    for line in EXCLUSIONS.read_text().splitlines():
        m = ROW.match(line)
        if m:
            ids[m.group(1)] = m.group(2)
    return ids


def markers(errors):
    """({file: {line: id}} of every line a marker excludes, lines or branches;
    {file: lines a GCOVR_EXCL_LINE marker excludes}: functions there are not counted)."""
    out, whole = {}, {}
    for scope in SCOPES:
        for path in sorted((ROOT / scope).rglob("*")):
            if path.suffix not in (".h", ".c", ".cpp", ".inc") or not path.is_file():
                continue
            rel = path.relative_to(ROOT).as_posix()
            open_ids, lines = {}, {}
            for n, text in enumerate(path.read_text(errors="replace").splitlines(), 1):
                for br, kind, ident in MARKER.findall(text):
                    if kind == "STOP":
                        if open_ids.pop(br, None) is None:
                            errors.append(f"{rel}:{n}: GCOVR_EXCL_{br}STOP without START")
                        continue
                    if not ident:
                        errors.append(f"{rel}:{n}: GCOVR_EXCL_{br}{kind} without an id of {EXCLUSIONS.name}")
                        ident = "(none)"
                    if kind == "LINE":
                        lines[n] = ident
                        if not br:
                            whole.setdefault(rel, set()).add(n)
                    else:
                        open_ids[br] = ident
                for ident in open_ids.values():
                    lines.setdefault(n, ident)
            for br in open_ids:
                errors.append(f"{rel}: GCOVR_EXCL_{br}START without STOP")
            if lines:
                out[rel] = lines
    return out, whole


def counts(f):
    """Totals of one gcovr file entry."""
    c = collections.Counter()
    for ln in f["lines"]:
        if ln["gcovr/noncode"] or ln["gcovr/excluded"]:
            continue
        c["lines"] += 1
        c["lines_hit"] += ln["count"] > 0
        c["branches"] += len(ln["branches"])
        c["branches_hit"] += sum(b["count"] > 0 for b in ln["branches"])
        dec = ln.get("gcovr/decision")
        if dec is None:
            continue
        if dec["type"] == "uncheckable":
            c["decisions_uncheckable"] += 1
        elif dec["type"] == "conditional":
            c["decisions"] += 2
            c["decisions_hit"] += (dec["count_true"] > 0) + (dec["count_false"] > 0)
        elif dec["type"] == "switch":
            c["decisions"] += 1
            c["decisions_hit"] += dec["count"] > 0
    return c


def functions(f, excluded_lines):
    """(number of functions, those called, names of the uncalled) of one file: a
    function is a source line with a function (its instantiations merged: called
    when any one is); one on a line a GCOVR_EXCL_LINE marker excludes is not counted."""
    called = collections.defaultdict(bool)
    names = {}
    for fn in f["functions"]:
        if fn["lineno"] in excluded_lines:
            continue
        called[fn["lineno"]] |= fn["execution_count"] > 0
        names.setdefault(fn["lineno"], fn["name"])
    return len(called), sum(called.values()), [names[n] for n, hit in sorted(called.items()) if not hit]


def excluded(marked, raw, where):
    """Per exclusion id: lines and branches that the markers removed."""
    out = collections.defaultdict(collections.Counter)
    for name, f in raw.items():
        m_lines = {ln["line_number"]: ln for ln in marked.get(name, {"lines": []})["lines"]}
        for ln in f["lines"]:
            if ln["gcovr/noncode"]:
                continue
            mine = m_lines.get(ln["line_number"])
            ident = where.get(name, {}).get(ln["line_number"], "(no marker)")
            # gcovr 5.2 turns a line it excludes into a non-code line.
            if mine is None or mine["gcovr/excluded"] or mine["gcovr/noncode"]:
                out[ident]["lines"] += 1
                out[ident]["branches"] += len(ln["branches"])
            else:
                out[ident]["branches"] += len(ln["branches"]) - len(mine["branches"])
    return {k: v for k, v in out.items() if v["lines"] or v["branches"]}


def pct(hit, total):
    return 100.0 * hit / total if total else 100.0


def cell(hit, total):
    return f"{pct(hit, total):.1f} % ({hit:,} / {total:,})"


def directory(name):
    return name.rsplit("/", 1)[0] + "/"


def table(marked, line_markers):
    per_dir = collections.defaultdict(collections.Counter)
    uncalled = []
    for name, f in sorted(marked.items()):
        c = counts(f)
        total, hit, missing = functions(f, line_markers.get(name, set()))
        c["functions"], c["functions_hit"] = total, hit
        if name.startswith(FUNCTION_SCOPE):
            uncalled += [f"{name}: {m}" for m in missing]
        for key in (directory(name), name.split("/", 1)[0] + "/"):
            per_dir[key].update(c)
    return per_dir, uncalled


def render(per_dir, excl, ids, uncalled):
    out = [
        "# Structural coverage",
        "",
        "Generated by `.ci/coverage/report.py` from the coverage stage's gcovr run",
        "(`SHARP_COVERAGE_WRITE=1 bash .ci/coverage.sh`; do not edit by hand). The",
        "review of every exclusion: `coverage_exclusions.md`.",
        "",
        "How: GCC 12 `-Og -fno-inline --coverage -fprofile-update=atomic` (no inlining, so a",
        "branch counts once per function, per template instantiation, rather than once per",
        "call site it was inlined into; atomic counters for the worker pool's threads), the",
        "ctest suite less the slowest tests (`.ci/coverage.sh` lists them; they can only add",
        "coverage), gcovr 5.2 `--exclude-unreachable-branches --exclude-throw-branches",
        "--decisions`. A line counts when it ran once, a branch when it was taken once;",
        "gcov's non-code lines are not counted. The HTML report, line by line, is the",
        "stage's artifact (`build-coverage/coverage/index.html`).",
        "",
        "Thresholds, enforced by the stage: "
        + "; ".join(f"`{s}` lines >= {t['lines']} %, branches >= {t['branches']} %" for s, t in THRESHOLDS.items())
        + "; every function of `core/` called by some test in at least one instantiation.",
        "",
        "| directory | lines | branches | decisions | functions |",
        "|---|---:|---:|---:|---:|",
    ]
    tops = [d for d in sorted(per_dir) if d.count("/") == 1]
    for top in tops:
        for d in [top] + [d for d in sorted(per_dir) if d.startswith(top) and d != top]:
            c = per_dir[d]
            label = f"**`{d}`**" if d == top else f"`{d}`"
            out.append(
                f"| {label} | {cell(c['lines_hit'], c['lines'])} | {cell(c['branches_hit'], c['branches'])} "
                f"| {cell(c['decisions_hit'], c['decisions'])} | {cell(c['functions_hit'], c['functions'])} |"
            )
    out += [
        "",
        "Decisions: each `if`, loop condition and `?:` counts its true and false",
        "outcome, each `case` once (gcovr `--decisions`); "
        + ", ".join(f"`{t}` {per_dir[t]['decisions_uncheckable']:,}" for t in tops)
        + " lines hold a decision gcovr cannot attribute from the branch data (left out of the figure).",
        "",
        "## Exclusions",
        "",
        "| category | id | lines | branches |",
        "|---|---|---:|---:|",
    ]
    for ident in sorted(excl, key=lambda i: (ids.get(i, "(unknown)"), i)):
        out.append(f"| {ids.get(ident, '(unknown)')} | `{ident}` | {excl[ident]['lines']:,} | {excl[ident]['branches']:,} |")
    out += [
        f"| **all** | | {sum(c['lines'] for c in excl.values()):,} | {sum(c['branches'] for c in excl.values()):,} |",
        "",
        "Functions of `core/` called by no test: " + ("none." if not uncalled else ""),
    ]
    out += [f"- `{u}`" for u in uncalled]
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--marked", required=True)
    ap.add_argument("--raw", required=True)
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write")
    g.add_argument("--check")
    a = ap.parse_args()
    errors = []
    marked, raw = load(a.marked), load(a.raw)
    ids = exclusion_ids()
    where, whole_lines = markers(errors)
    used = {i for lines in where.values() for i in lines.values()}
    errors += [f"{EXCLUSIONS.name}: marker id `{i}` is not in the table" for i in sorted(used - set(ids) - {"(none)"})]
    errors += [f"{EXCLUSIONS.name}: id `{i}` is used by no marker" for i in sorted(set(ids) - used)]
    per_dir, uncalled = table(marked, whole_lines)
    excl = excluded(marked, raw, where)
    if "(no marker)" in excl:
        errors.append(f"lines or branches excluded without a marker: {dict(excl['(no marker)'])}")
    for scope, t in THRESHOLDS.items():
        c = per_dir[scope]
        for kind in ("lines", "branches"):
            got = pct(c[kind + "_hit"], c[kind])
            verdict = "pass" if got >= t[kind] else "FAIL"
            print(f"coverage: {scope} {kind} {cell(c[kind + '_hit'], c[kind])} (threshold {t[kind]} %): {verdict}")
            if got < t[kind]:
                errors.append(f"{scope} {kind} {got:.2f} % < {t[kind]} %")
    errors += [f"function called by no test: {u}" for u in uncalled]
    page = render(per_dir, excl, ids, uncalled)
    if a.write:
        pathlib.Path(a.write).write_text(page)
    elif a.check and pathlib.Path(a.check).read_text() != page:
        errors.append(f"{a.check} differs from this run's figures (rerun with --write)")
    sys.stdout.write(page if not (a.write or a.check) else "")
    for e in errors:
        print("FAIL: coverage:", e, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
