"""The instruction-count table of docs/performance.md is its data file's.

Run: /usr/bin/python3 -m unittest discover -s tests/python -p test_instruction_table.py

tests/bench/gen_instruction_table.sh writes the callgrind counts into
tests/bench/instruction_counts.json and renders the page's table from it
(tests/bench/instruction_table.py). This test renders the table again from the
committed file and fails when the page differs: no count on the page may differ
from the data. It reruns no callgrind (milliseconds).
"""
import json
import os
import sys
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "bench"))
import instruction_table  # noqa: E402

DATA = os.path.join(ROOT, "tests", "bench", "instruction_counts.json")
DOC = os.path.join(ROOT, "docs", "performance.md")


class InstructionTableTest(unittest.TestCase):
    def setUp(self):
        with open(DATA) as f:
            self.data = json.load(f)
        with open(DOC) as f:
            self.page = f.read()

    def test_page_table_is_the_data_files(self):
        table = instruction_table.table_of(self.page)
        self.assertIsNotNone(table, "no instruction-table markers in docs/performance.md")
        self.assertEqual(table, instruction_table.render_table(self.data),
                         "regenerate: python3 tests/bench/instruction_table.py render "
                         "tests/bench/instruction_counts.json docs/performance.md")

    def test_every_count_on_the_page_is_in_the_data(self):
        counts = {ir for s in self.data["sets"].values() for row in s["steps"] for ir in row["ir"]}
        rows = [line.split("|") for line in instruction_table.table_of(self.page).splitlines()
                if line.startswith("| `")]
        self.assertTrue(rows, "the table has no rows")
        for cells in rows:
            for cell in (cells[4].strip(), cells[5].strip()):  # Ir, run a / run b
                if cell:
                    self.assertIn(int(cell.replace(",", "")), counts, cell)

    def test_equal_capacities_count_alike(self):
        for name, s in self.data["sets"].items():
            for row in s["steps"]:
                ir = row["ir"]
                if len(ir) > 1:
                    self.assertLessEqual(abs(ir[0] - ir[1]) / max(ir), 1e-3, f"{name} {row['step']}: {ir}")


if __name__ == "__main__":
    unittest.main()
