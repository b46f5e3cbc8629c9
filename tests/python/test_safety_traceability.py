"""tests/safety/check_traceability.py passes on the repository and fails,
naming the requirement and the test, when a requirement's test is renamed
(in the source or in the document), when a status has no requirement, when
an id is used twice or when a requirement names no test."""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
CHECKER = os.path.join(ROOT, "tests", "safety", "check_traceability.py")
REQUIREMENTS = os.path.join(ROOT, "docs", "safety", "requirements.md")


def run(*args):
    p = subprocess.run([sys.executable, CHECKER] + list(args), capture_output=True, text=True, timeout=60)
    return p.returncode, p.stdout + p.stderr


def copy_sources(dst):
    """What the checker reads: the status enum, the gtest sources, every
    CMakeLists.txt, the Python tests, the CI stages and the requirements."""
    os.makedirs(os.path.join(dst, "core", "sharp"))
    shutil.copy(os.path.join(ROOT, "core", "sharp", "status.h"), os.path.join(dst, "core", "sharp"))
    shutil.copytree(os.path.join(ROOT, "tests", "cpp"), os.path.join(dst, "tests", "cpp"))
    shutil.copytree(os.path.join(ROOT, ".ci"), os.path.join(dst, ".ci"))
    os.makedirs(os.path.join(dst, "tests", "python"))
    for f in os.listdir(os.path.join(ROOT, "tests", "python")):
        if f.startswith("test_") and f.endswith(".py"):
            shutil.copy(os.path.join(ROOT, "tests", "python", f), os.path.join(dst, "tests", "python"))
    for d, dirs, files in os.walk(ROOT):
        dirs[:] = [x for x in dirs if x not in (".git", "node_modules", "__pycache__")
                   and not os.path.exists(os.path.join(d, x, "CMakeCache.txt"))]
        if "CMakeLists.txt" in files:
            rel = os.path.relpath(d, ROOT)
            os.makedirs(os.path.join(dst, rel), exist_ok=True)
            shutil.copy(os.path.join(d, "CMakeLists.txt"), os.path.join(dst, rel))
    os.makedirs(os.path.join(dst, "docs", "safety"))
    shutil.copy(REQUIREMENTS, os.path.join(dst, "docs", "safety"))


class TraceabilityCheck(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sharp_trace_")
        with open(REQUIREMENTS) as f:
            self.doc = f.read()

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def altered_doc(self, old, new, count=1):
        self.assertIn(old, self.doc)
        path = os.path.join(self.tmp, "requirements.md")
        with open(path, "w") as f:
            f.write(self.doc.replace(old, new, count))
        return path

    def test_repository_passes_quickly(self):
        t0 = time.monotonic()
        rc, out = run()
        elapsed = time.monotonic() - t0
        self.assertEqual(rc, 0, out)
        self.assertRegex(out, r"OK: \d+ requirements .*, \d+ distinct tests referenced, 0 finding")
        self.assertLess(elapsed, 2.0, "the check should take well under 2 s")

    def test_test_renamed_in_the_source_fails(self):
        copy_sources(self.tmp)
        src = os.path.join(self.tmp, "tests", "cpp", "test_blob_loader.cpp")
        with open(src) as f:
            text = f.read()
        self.assertIn("TEST(BlobLoaderStatus, CrcMismatch)", text)
        with open(src, "w") as f:
            f.write(text.replace("TEST(BlobLoaderStatus, CrcMismatch)", "TEST(BlobLoaderStatus, CrcMismatchRenamed)"))
        rc, out = run("--root", self.tmp)
        self.assertEqual(rc, 1, out)
        self.assertRegex(out, r"FAIL docs/safety/requirements.md:\d+: SR-STATUS-005: gtest BlobLoaderStatus.CrcMismatch: "
                              r"no TEST/TEST_F/TEST_P\(BlobLoaderStatus, CrcMismatch\) in tests/cpp")
        self.assertIn("FAILED:", out)

    def test_test_renamed_in_the_document_fails(self):
        cases = [
            ("gtest `BlobLoaderStatus.CrcMismatch`", "gtest `BlobLoaderStatus.CrcMismatchX`",
             "gtest BlobLoaderStatus.CrcMismatchX: no TEST/TEST_F/TEST_P(BlobLoaderStatus, CrcMismatchX)"),
            ("ctest `c_sizes_header_mismatch`", "ctest `c_sizes_header_mismatchX`",
             "ctest c_sizes_header_mismatchX: no add_test(NAME c_sizes_header_mismatchX)"),
            ("fuzz `fuzz_c_handle`", "fuzz `fuzz_c_handlex`", "fuzz fuzz_c_handlex: no sharp_fuzz_target(fuzz_c_handlex)"),
            ("ci `.ci/sanitize.sh`", "ci `.ci/sanitise.sh`", "ci .ci/sanitise.sh: no CI stage file"),
            ("test_status_table.py::StatusTableTest::test_c_name_spelling",
             "test_status_table.py::StatusTableTest::test_c_name_spellingX",
             "no method test_c_name_spellingX in StatusTableTest"),
            ("tests/python/test_status_table.py::StatusTableTest`", "tests/python/test_status_table.py::StatusTable`",
             "no class StatusTable"),
        ]
        for old, new, message in cases:
            with self.subTest(new=new):
                rc, out = run("--requirements", self.altered_doc(old, new))
                self.assertEqual(rc, 1, out)
                self.assertIn(message, out)

    def test_inherited_python_method_is_found(self):
        self.assertIn("RandomCheckpointParityTest::test_outputs_match_the_reference", self.doc)
        rc, out = run()
        self.assertEqual(rc, 0, out)
        self.assertNotIn("RandomCheckpointParityTest", out)

    def test_status_without_requirement_fails(self):
        m = re.search(r"- Statuses: `kKernelSetUnsupported`\n", self.doc)
        self.assertIsNotNone(m)
        rc, out = run("--requirements", self.altered_doc(m.group(0), ""))
        self.assertEqual(rc, 1, out)
        self.assertIn("sharp::Status::kKernelSetUnsupported (core/sharp/status.h) is named by no requirement", out)

    def test_unknown_status_fails(self):
        rc, out = run("--requirements", self.altered_doc("- Statuses: `kKernelSetUnsupported`",
                                                         "- Statuses: `kKernelSetUnsupported`, `kNoSuchStatus`"))
        self.assertEqual(rc, 1, out)
        self.assertIn("Statuses names kNoSuchStatus, which is no value of sharp::Status", out)

    def test_duplicate_and_malformed_ids_fail(self):
        rc, out = run("--requirements", self.altered_doc("### SR-MEM-002 ", "### SR-MEM-001 "))
        self.assertEqual(rc, 1, out)
        self.assertRegex(out, r"SR-MEM-001: duplicate id \(first at line \d+\)")
        rc, out = run("--requirements", self.altered_doc("### SR-MEM-002 ", "### SR-mem-2 "))
        self.assertEqual(rc, 1, out)
        self.assertIn("SR-mem-2: malformed id", out)

    def test_manual_citing_a_missing_requirement_fails(self):
        copy_sources(self.tmp)
        with open(os.path.join(self.tmp, "docs", "safety", "safety_manual.md"), "w") as f:
            f.write("# Manual\n\nSee SR-MEM-001 and SR-MEM-999.\n")
        rc, out = run("--root", self.tmp)
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/safety/safety_manual.md:3: cites SR-MEM-999, which is no requirement", out)
        self.assertNotIn("SR-MEM-001, which", out)

    def test_requirement_without_test_fails(self):
        old = "- Verified by: ctest `bench_instruction_invariance`\n"
        rc, out = run("--requirements", self.altered_doc(old, ""))
        self.assertEqual(rc, 1, out)
        self.assertIn("SR-WORK-001: names no test", out)
        rc, out = run("--requirements", self.altered_doc(old, "- Verified by: bench_instruction_invariance\n"))
        self.assertEqual(rc, 1, out)
        self.assertIn("SR-WORK-001: malformed test reference 'bench_instruction_invariance'", out)


if __name__ == "__main__":
    unittest.main()
