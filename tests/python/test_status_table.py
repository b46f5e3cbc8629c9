"""The status table of docs/robustness.md against core/sharp/status.h and the C API.

Run: /usr/bin/python3 -m unittest discover -s tests/python -p test_status_table.py

docs/robustness.md holds one row per value of `enum class Status`
(core/sharp/status.h) between the markers below: the name in backticks, then
its number. This test fails when a status is missing from the table, a row
names a status that does not exist (or twice), or a number differs; and when
the C API's `enum sharp_status_code` (core/sharp/c/sharp.h) does not list
every status under its C name (SHARP_STATUS_ + the name in upper snake case)
with the same value. And the description table core/src/status_table.h
(StatusName, StatusDescription, the C API's names and descriptions) has one
entry per status, in enum order, of one or two sentences, and the table of
docs/integration.md section 4 is the one codegen/tools/gen_status_docs.py
writes from it.
"""
import os
import re
import sys
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
STATUS_H = os.path.join(ROOT, "core", "sharp", "status.h")
SHARP_C_H = os.path.join(ROOT, "core", "sharp", "c", "sharp.h")
ROBUSTNESS_MD = os.path.join(ROOT, "docs", "robustness.md")
sys.path.insert(0, os.path.join(ROOT, "codegen", "tools"))
import gen_status_docs  # noqa: E402

TABLE_BEGIN = "<!-- status-table: checked by tests/python/test_status_table.py -->"
TABLE_END = "<!-- /status-table -->"


def _read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def _strip_comments(text):
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def _enumerators(text, enum_re, name_re, what):
    """[(name, value)] of the enum matched by enum_re, in declaration order; None if absent."""
    m = re.search(enum_re + r"[^{]*\{(.*?)\};", _strip_comments(text), re.S)
    if m is None:
        return None
    out = []
    for item in m.group(1).split(","):
        item = item.strip()
        if not item:
            continue
        e = re.fullmatch(r"(%s)\s*=\s*(-?\d+)" % name_re, item)
        if e is None:
            raise AssertionError("%s enumerator without an explicit value: %r" % (what, item))
        out.append((e.group(1), int(e.group(2))))
    return out


def cpp_statuses(text):
    """[(name, value)] of `enum class Status`, in declaration order."""
    out = _enumerators(text, r"enum\s+class\s+Status\b", r"k\w+", "C++")
    if out is None:
        raise AssertionError("no `enum class Status` in core/sharp/status.h")
    return out


def c_statuses(text):
    """{name: value} of `enum sharp_status_code`, or None when the header has none."""
    items = _enumerators(text, r"enum\s+sharp_status_code", r"SHARP_STATUS_\w+", "C")
    if items is None:
        return None
    out = {}
    for name, value in items:
        if name in out:
            raise AssertionError("C enumerator twice: %s" % name)
        out[name] = value
    return out


def table_rows(text):
    """[(name, value, line)] of the status table between the markers."""
    if text.count(TABLE_BEGIN) != 1 or text.count(TABLE_END) != 1:
        raise AssertionError("docs/robustness.md needs exactly one pair of status-table markers")
    begin = text.index(TABLE_BEGIN) + len(TABLE_BEGIN)
    end = text.index(TABLE_END)
    if end < begin:
        raise AssertionError("the status-table end marker comes before its begin marker")
    rows = []
    for line in text[begin:end].splitlines():
        line = line.strip()
        if not line.startswith("|"):
            if line:
                raise AssertionError("not a table row inside the status table: %r" % line)
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip("|"))]
        if all(re.fullmatch(r":?-+:?", c) for c in cells if c):  # the separator row
            continue
        if cells[0] == "status":  # the heading row
            continue
        name = re.fullmatch(r"`(k\w+)`", cells[0])
        if name is None or len(cells) < 2 or not re.fullmatch(r"-?\d+", cells[1]):
            raise AssertionError("a status row must start with | `kName` | value |: %r" % line)
        rows.append((name.group(1), int(cells[1]), line))
    return rows


def c_name(cpp_name):
    """kBlobCrcMismatch -> SHARP_STATUS_BLOB_CRC_MISMATCH."""
    words = re.findall(r"[A-Z][a-z0-9]*", cpp_name[1:])
    return "SHARP_STATUS_" + "_".join(w.upper() for w in words)


class StatusTableTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.statuses = cpp_statuses(_read(STATUS_H))
        cls.rows = table_rows(_read(ROBUSTNESS_MD))

    def test_enum_parsed(self):
        names = [n for n, _ in self.statuses]
        self.assertIn("kOk", names)
        self.assertEqual(len(names), len(set(names)), "a name twice in enum class Status")
        values = [v for _, v in self.statuses]
        self.assertEqual(len(values), len(set(values)), "a value twice in enum class Status")

    def test_every_status_has_a_row(self):
        in_table = {n for n, _, _ in self.rows}
        missing = [n for n, _ in self.statuses if n not in in_table]
        self.assertEqual(missing, [], "statuses of status.h missing from the table in docs/robustness.md")

    def test_every_row_is_a_status(self):
        known = {n for n, _ in self.statuses}
        unknown = [line for n, _, line in self.rows if n not in known]
        self.assertEqual(unknown, [], "rows of docs/robustness.md's status table that name no status of status.h")

    def test_one_row_per_status(self):
        seen, twice = set(), []
        for n, _, _ in self.rows:
            if n in seen:
                twice.append(n)
            seen.add(n)
        self.assertEqual(twice, [], "statuses with more than one row in the status table")

    def test_values_match(self):
        value = dict(self.statuses)
        wrong = ["%s: table %d, status.h %d" % (n, v, value[n]) for n, v, _ in self.rows
                 if n in value and value[n] != v]
        self.assertEqual(wrong, [], "status values in docs/robustness.md differ from status.h")

    def test_rows_in_enum_order(self):
        order = {n: i for i, (n, _) in enumerate(self.statuses)}
        listed = [order[n] for n, _, _ in self.rows if n in order]
        self.assertEqual(listed, sorted(listed), "status table rows not in the order of status.h")

    def test_c_api_lists_every_status(self):
        c = c_statuses(_read(SHARP_C_H))
        if c is None:
            self.skipTest("core/sharp/c/sharp.h has no enum sharp_status_code")
        expected = {c_name(n): v for n, v in self.statuses}
        missing = sorted(n for n in expected if n not in c)
        self.assertEqual(missing, [], "statuses of status.h without a C name in sharp.h's sharp_status_code")
        wrong = sorted("%s: C %d, C++ %d" % (n, c[n], v) for n, v in expected.items() if c[n] != v)
        self.assertEqual(wrong, [], "C status values differ from status.h")
        extra = sorted(n for n in c if n not in expected)
        self.assertEqual(extra, [], "C statuses that are no value of sharp::Status")

    def test_description_table_lists_every_status_in_order(self):
        described = [(n, c) for n, c, _ in gen_status_docs.entries()]
        expected = [(n, c_name(n)) for n, _ in self.statuses]
        self.assertEqual(described, expected, "core/src/status_table.h is not status.h's enum, in order")

    def test_descriptions_are_one_or_two_sentences(self):
        for name, _, d in gen_status_docs.entries():
            sentences = 1 + len(re.findall(r"\. [A-Z]", d))
            self.assertTrue(d.endswith("."), name)
            self.assertLessEqual(sentences, 2, "%s: %s" % (name, d))
            self.assertGreaterEqual(len(d), 30, name)

    def test_integration_md_table_is_generated(self):
        with open(gen_status_docs.INTEGRATION_MD, encoding="utf-8") as f:
            doc = f.read()
        self.assertEqual(gen_status_docs.rewritten(doc), doc,
                         "docs/integration.md section 4 is stale: run codegen/tools/gen_status_docs.py")

    def test_c_name_spelling(self):
        self.assertEqual(c_name("kOk"), "SHARP_STATUS_OK")
        self.assertEqual(c_name("kBlobCrcMismatch"), "SHARP_STATUS_BLOB_CRC_MISMATCH")
        self.assertEqual(c_name("kStepNonFiniteOutput"), "SHARP_STATUS_STEP_NON_FINITE_OUTPUT")


if __name__ == "__main__":
    unittest.main()
