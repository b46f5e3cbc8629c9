#!/usr/bin/python3
"""Traceability check of docs/safety/requirements.md against the sources.

Checks, reading sources only (no build needed):
  (i)   every requirement names at least one test (its "Verified by" line);
  (ii)  every test it names exists: gtest TEST/TEST_F/TEST_P(Suite, Name) in
        tests/cpp/**, ctest add_test(NAME ...) in any CMakeLists.txt (simple
        foreach loops expanded), Python file/class/method, fuzz target in
        tests/fuzz/CMakeLists.txt, CI stage file;
  (iii) every sharp::Status value of core/sharp/status.h is named by a
        requirement's "Statuses" line, and every name there is a status;
  (iv)  requirement ids are well formed and unique, and every id the other
        files of docs/safety/ cite (the safety manual) exists.

Usage: check_traceability.py [--root DIR] [--requirements FILE] [--list]
Exit 0 when every check passes, 1 with one line per finding otherwise,
2 for a usage error. The format of the requirements file is its section
"Format".
"""
import argparse
import ast
import os
import re
import sys

KINDS = ("gtest", "ctest", "py", "fuzz", "ci")
ID_RE = re.compile(r"^SR-[A-Z]+-\d{3}$")
HEADER_RE = re.compile(r"^### (\S+)\s*(.*)$")
SKIP_DIRS = {".git", "node_modules", "__pycache__"}


class Requirement:
    def __init__(self, rid, title, line):
        self.rid, self.title, self.line = rid, title, line
        self.statuses = []
        self.tests = []  # (kind, name)
        self.errors = []


def parse_requirements(text):
    """Requirements of the file, in order. Fields are '- Statuses:' and
    '- Verified by:' bullets; a field continues on indented lines."""
    reqs = []
    cur = None
    field = None
    buf = {}

    def flush():
        if cur is None:
            return
        for key, value in buf.items():
            items = [x.strip() for x in value.split(";" if key == "verified" else ",")]
            items = [x for x in items if x]
            if key == "statuses":
                cur.statuses = [x.strip("`") for x in items]
            else:
                for item in items:
                    parts = item.split(None, 1)
                    if len(parts) != 2 or parts[0] not in KINDS:
                        cur.errors.append("malformed test reference '%s' (want '<kind> `name`', kind one of %s)"
                                          % (item, ", ".join(KINDS)))
                        continue
                    cur.tests.append((parts[0], parts[1].strip().strip("`")))

    for n, line in enumerate(text.splitlines(), 1):
        m = HEADER_RE.match(line)
        if m or line.startswith("## ") or line.startswith("# "):
            flush()
            cur, field, buf = None, None, {}
            if m:
                cur = Requirement(m.group(1), m.group(2), n)
                reqs.append(cur)
            continue
        if cur is None:
            continue
        stripped = line.strip()
        if stripped.startswith("- Statuses:"):
            field = "statuses"
            buf[field] = buf.get(field, "") + " " + stripped[len("- Statuses:"):]
        elif stripped.startswith("- Verified by:"):
            field = "verified"
            buf[field] = buf.get(field, "") + " " + stripped[len("- Verified by:"):]
        elif field and line.startswith("  ") and stripped:
            sep = ";" if field == "verified" else ","
            if buf[field].rstrip().endswith(sep):
                sep = ""
            buf[field] += sep + " " + stripped
        elif stripped.startswith("- ") or not stripped:
            field = None
    flush()
    return reqs


def status_values(root):
    text = open(os.path.join(root, "core/sharp/status.h")).read()
    m = re.search(r"enum class Status[^{]*\{(.*?)\};", text, re.S)
    if not m:
        raise SystemExit("check_traceability: no 'enum class Status' in core/sharp/status.h")
    body = re.sub(r"//[^\n]*", "", m.group(1))
    return re.findall(r"\b(k\w+)\s*=", body)


def source_files(root, top, suffixes):
    for d, dirs, files in os.walk(os.path.join(root, top)):
        dirs[:] = [x for x in dirs if x not in SKIP_DIRS]
        for f in files:
            if f.endswith(suffixes):
                yield os.path.join(d, f)


def gtest_names(root):
    pat = re.compile(r"^\s*(?:TEST|TEST_F|TEST_P)\s*\(\s*(\w+)\s*,\s*(\w+)\s*\)", re.M)
    names = set()
    for path in source_files(root, "tests/cpp", (".cpp", ".cc")):
        for suite, name in pat.findall(open(path, errors="replace").read()):
            names.add(suite + "." + name)
    return names


def cmake_files(root):
    skip_top = set()
    for entry in os.listdir(root):
        # Build trees (they hold copies of CMake files of fetched projects).
        if os.path.exists(os.path.join(root, entry, "CMakeCache.txt")):
            skip_top.add(entry)
    for d, dirs, files in os.walk(root):
        if d == root:
            dirs[:] = [x for x in dirs if x not in skip_top]
        dirs[:] = [x for x in dirs if x not in SKIP_DIRS]
        for f in files:
            if f == "CMakeLists.txt":
                yield os.path.join(d, f)


def _strip_cmake_comments(text):
    return "\n".join(re.sub(r"(^|\s)#.*$", "", line) for line in text.splitlines())


def ctest_names(root):
    """(exact names, regex patterns): add_test(NAME ...) with the items of
    enclosing foreach(var a b c) loops substituted; a variable that cannot
    be expanded matches any word."""
    exact, patterns = set(), []
    token = re.compile(r"\bforeach\s*\(([^)]*)\)|\bendforeach\s*\(|\badd_test\s*\(\s*NAME\s+(\S+)", re.I)
    for path in cmake_files(root):
        text = _strip_cmake_comments(open(path, errors="replace").read())
        loops = []
        for m in token.finditer(text):
            if m.group(1) is not None:
                words = m.group(1).split()
                if not words:
                    loops.append((None, []))
                    continue
                var, items = words[0], words[1:]
                if items[:1] == ["IN"]:
                    items = items[2:] if items[1:2] == ["ITEMS"] else None
                items = None if items is None else [i.strip('"') for i in items]
                if items is not None and any(";" in i or "|" in i or "$" in i for i in items):
                    items = None
                loops.append((var, items))
            elif m.group(0).lower().startswith("endforeach"):
                if loops:
                    loops.pop()
            else:
                names = [m.group(2)]
                for var, items in reversed(loops):
                    ref = "${%s}" % var
                    if var and items is not None:
                        names = [n.replace(ref, i) if ref in n else n for n in names for i in (items if ref in n else [None])]
                for n in names:
                    if "${" in n:
                        patterns.append(re.compile("^" + re.sub(r"\\\$\\\{\w+\\\}", r"\\w+", re.escape(n)) + "$"))
                    else:
                        exact.add(n)
    return exact, patterns


def fuzz_targets(root):
    path = os.path.join(root, "tests/fuzz/CMakeLists.txt")
    if not os.path.exists(path):
        return set()
    text = _strip_cmake_comments(open(path).read())
    return set(re.findall(r"^\s*sharp_fuzz_target\s*\(\s*(\w+)", text, re.M))


def python_test_exists(root, ref, cache):
    """None when tests/python/test_x.py[::Class[::method]] exists, else why not."""
    parts = ref.split("::")
    path = parts[0]
    if not re.match(r"^tests/python/test_\w+\.py$", path):
        return "not a tests/python/test_*.py file"
    full = os.path.join(root, path)
    if not os.path.isfile(full):
        return "no such file"
    if len(parts) == 1:
        return None
    if len(parts) > 3:
        return "want FILE::Class::method"
    if full not in cache:
        tree = ast.parse(open(full).read(), full)
        classes = {}
        for node in tree.body:
            if isinstance(node, ast.ClassDef):
                methods = {b.name for b in node.body if isinstance(b, (ast.FunctionDef, ast.AsyncFunctionDef))}
                bases = [b.id for b in node.bases if isinstance(b, ast.Name)]
                classes[node.name] = (methods, bases)
        cache[full] = classes
    classes = cache[full]
    if parts[1] not in classes:
        return "no class %s" % parts[1]
    if len(parts) == 2:
        return None
    seen, todo = set(), [parts[1]]
    while todo:
        c = todo.pop()
        if c in seen or c not in classes:
            continue
        seen.add(c)
        if parts[2] in classes[c][0]:
            return None
        todo.extend(classes[c][1])
    return "no method %s in %s" % (parts[2], parts[1])


def check(root, req_path):
    findings = []
    text = open(req_path).read()
    rel = os.path.relpath(req_path, root)
    if rel.startswith(".."):  # a file outside the tree (a test's altered copy): name it as given
        rel = req_path
    reqs = parse_requirements(text)
    if not reqs:
        return ["%s: no requirement found (want '### SR-GROUP-NNN title' blocks)" % rel], reqs, 0

    gtests = gtest_names(root)
    suites = {n.split(".")[0] for n in gtests}
    ctests, ctest_patterns = ctest_names(root)
    fuzz = fuzz_targets(root)
    statuses = status_values(root)
    py_cache = {}

    seen = {}
    for r in reqs:
        where = "%s:%d: %s" % (rel, r.line, r.rid)
        if not ID_RE.match(r.rid):
            findings.append("%s: malformed id (want SR-GROUP-NNN, e.g. SR-MEM-001)" % where)
        if r.rid in seen:
            findings.append("%s: duplicate id (first at line %d)" % (where, seen[r.rid]))
        else:
            seen[r.rid] = r.line
        for e in r.errors:
            findings.append("%s: %s" % (where, e))
        if not r.tests:
            findings.append("%s: names no test (add a '- Verified by:' line)" % where)
        for kind, name in r.tests:
            why = None
            if kind == "gtest":
                if name.endswith(".*"):
                    why = None if name[:-2] in suites else "no gtest suite %s in tests/cpp" % name[:-2]
                elif not re.match(r"^\w+\.\w+$", name):
                    why = "want Suite.Name"
                elif name not in gtests:
                    why = "no TEST/TEST_F/TEST_P(%s) in tests/cpp" % name.replace(".", ", ")
            elif kind == "ctest":
                if name.startswith("py_test_"):  # one ctest per tests/python/test_*.py (tests/CMakeLists.txt)
                    if not os.path.isfile(os.path.join(root, "tests/python", name[3:] + ".py")):
                        why = "no tests/python/%s.py for ctest %s" % (name[3:], name)
                elif name not in ctests and not any(p.match(name) for p in ctest_patterns):
                    why = "no add_test(NAME %s) in any CMakeLists.txt" % name
            elif kind == "fuzz":
                if name not in fuzz:
                    why = "no sharp_fuzz_target(%s) in tests/fuzz/CMakeLists.txt" % name
            elif kind == "ci":
                if not name.startswith(".ci/") or not os.path.isfile(os.path.join(root, name)):
                    why = "no CI stage file %s" % name
            elif kind == "py":
                why = python_test_exists(root, name, py_cache)
            if why:
                findings.append("%s: %s %s: %s" % (where, kind, name, why))
        for s in r.statuses:
            if s not in statuses:
                findings.append("%s: Statuses names %s, which is no value of sharp::Status" % (where, s))

    # Requirement ids cited elsewhere in docs/safety/ (the safety manual) exist.
    safety_dir = os.path.join(root, "docs", "safety")
    if os.path.isdir(safety_dir):
        for f in sorted(os.listdir(safety_dir)):
            path = os.path.join(safety_dir, f)
            if f.endswith(".md") and os.path.abspath(path) != os.path.abspath(req_path):
                for n, line in enumerate(open(path), 1):
                    for rid in re.findall(r"\bSR-[A-Z]+-\d{3}\b", line):
                        if rid not in seen:
                            findings.append("docs/safety/%s:%d: cites %s, which is no requirement" % (f, n, rid))

    covered = {s for r in reqs for s in r.statuses}
    for s in statuses:
        if s not in covered:
            findings.append("%s: sharp::Status::%s (core/sharp/status.h) is named by no requirement's Statuses line"
                            % (rel, s))
    distinct = len({t for r in reqs for t in r.tests})
    return findings, reqs, distinct


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description="Check docs/safety/requirements.md against the tests and statuses.")
    ap.add_argument("--root", default=os.path.normpath(os.path.join(here, "..", "..")),
                    help="repository root (default: two levels above this script)")
    ap.add_argument("--requirements", help="requirements file (default: ROOT/docs/safety/requirements.md)")
    ap.add_argument("--list", action="store_true", help="print each requirement with its tests")
    args = ap.parse_args(argv)
    root = os.path.abspath(args.root)
    req_path = args.requirements or os.path.join(root, "docs/safety/requirements.md")
    if not os.path.isfile(req_path):
        print("check_traceability: no requirements file %s" % req_path, file=sys.stderr)
        return 2
    findings, reqs, distinct = check(root, req_path)
    if args.list:
        for r in reqs:
            print("%s %s: %s" % (r.rid, r.title, "; ".join("%s %s" % t for t in r.tests)))
    for f in findings:
        print("FAIL " + f)
    groups = {}
    for r in reqs:
        g = r.rid.split("-")[1] if r.rid.count("-") == 2 else "?"
        groups[g] = groups.get(g, 0) + 1
    summary = ", ".join("%s %d" % kv for kv in groups.items())
    print("%s: %d requirements (%s), %d distinct tests referenced, %d finding(s)"
          % ("FAILED" if findings else "OK", len(reqs), summary, distinct, len(findings)))
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
