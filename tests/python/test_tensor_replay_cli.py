"""Command-line behaviour of the host tools: the .npy reader/writer
(sharp_npy_tool) and sharp_tensor_replay's handling of bad input.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_tensor_replay_cli.py -v
Needs the executables in $SHARP_BUILD_DIR/examples (skipped without them). Every
bad input must give a non-zero exit status and a message, never a crash
(a negative return code = killed by a signal).
"""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import parity_streams as PS  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.environ.get("SHARP_BUILD_DIR", os.path.join(ROOT, "build"))
REPLAY = os.path.join(BUILD, "examples", "sharp_tensor_replay")
NPY_TOOL = os.path.join(BUILD, "examples", "sharp_npy_tool")


def run(cmd, timeout=120):
    return subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout)


def fixture_blob(tmp, name="rt_seed1", seed=1, flags=()):
    """The fixture blob from $SHARP_TESTDATA, else one converted into `tmp`."""
    d = os.environ.get("SHARP_TESTDATA")
    if d and os.path.exists(os.path.join(d, name + ".bin")):
        return os.path.join(d, name + ".bin")
    ckpt, blob = os.path.join(tmp, name + ".ckpt"), os.path.join(tmp, name + ".bin")
    if d and os.path.exists(os.path.join(d, name + ".ckpt")):
        ckpt = os.path.join(d, name + ".ckpt")
    else:
        subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--seed",
                        str(seed), *flags, ckpt], check=True, capture_output=True)
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob, "--quiet"],
                   check=True, capture_output=True)
    return blob


@unittest.skipUnless(os.path.exists(NPY_TOOL), f"{NPY_TOOL} not built")
class NpyRoundTrip(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sharp_npy_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_every_dtype_version_and_rank(self):
        n = 0
        for dt in ("?", "u1", "i1", "<i4", "<i8", "<f4", "<f8"):
            for shape in ((), (0,), (5,), (2, 3), (2, 0, 4), (1, 2, 3, 4), (3, 1, 1, 1, 2)):
                size = int(np.prod(shape))
                if dt == "?":
                    a = (np.arange(size) % 3 == 1).reshape(shape)
                elif dt in ("<f4", "<f8"):
                    a = (np.arange(size) * 1.25 - 3.0).astype(dt).reshape(shape)
                    if size > 2:
                        a.flat[1] = -0.0
                        a.flat[2] = np.finfo(a.dtype).max
                else:
                    a = (np.arange(size) * 37 - 11).astype(dt).reshape(shape)
                for version in ((1, 0), (2, 0), (3, 0)):
                    src, dst = os.path.join(self.tmp, "a.npy"), os.path.join(self.tmp, "b.npy")
                    with open(src, "wb") as f:
                        np.lib.format.write_array(f, a, version=version)
                    r = run([NPY_TOOL, "copy", src, dst])
                    self.assertEqual(r.returncode, 0, f"{dt} {shape} {version}: {r.stderr}")
                    b = np.load(dst)
                    self.assertEqual((b.dtype, b.shape), (a.dtype, a.shape), f"{dt} {shape} {version}")
                    self.assertEqual(b.tobytes(), a.tobytes(), f"{dt} {shape} {version}")
                    n += 1
        print(f"{n} round trips")

    def test_header_larger_than_v1(self):
        # A shape whose header needs format 2.0 on write is unrealistic; instead check that a
        # v2 file with a long padded header is read.
        a = np.arange(6, dtype=np.float32).reshape(2, 3)
        src = os.path.join(self.tmp, "long.npy")
        header = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"
        header += " " * (70000 - len(header) - 1) + "\n"
        with open(src, "wb") as f:
            f.write(b"\x93NUMPY\x02\x00" + len(header).to_bytes(4, "little") + header.encode() + a.tobytes())
        r = run([NPY_TOOL, "info", src])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("<f4 (2, 3)", r.stdout)

    def check_rejected(self, data, fragment, name="bad.npy"):
        path = os.path.join(self.tmp, name)
        with open(path, "wb") as f:
            f.write(data)
        r = run([NPY_TOOL, "info", path])
        self.assertEqual(r.returncode, 1, f"{fragment}: rc {r.returncode} {r.stdout} {r.stderr}")
        self.assertIn(fragment, r.stderr)

    def good_bytes(self, a):
        path = os.path.join(self.tmp, "good.npy")
        np.save(path, a)
        with open(path, "rb") as f:
            return f.read()

    def test_bad_files_are_rejected_with_a_message(self):
        a = np.arange(12, dtype=np.float32).reshape(3, 4)
        good = self.good_bytes(a)
        self.check_rejected(b"", "not a .npy file")
        self.check_rejected(b"PK\x03\x04 not npy", "not a .npy file")
        self.check_rejected(good[:9], "truncated")
        self.check_rejected(good[:60], "truncated")
        self.check_rejected(good[:-1], "truncated data")
        self.check_rejected(good + b"\0", "after the array data")
        self.check_rejected(b"\x93NUMPY\x04\x00" + good[8:], "unsupported .npy format version 4")
        self.check_rejected(good.replace(b"'<f4'", b"'>f4'"), "big-endian")
        self.check_rejected(good.replace(b"'<f4'", b"'<c8'"), "unsupported dtype")
        self.check_rejected(good.replace(b"'<f4'", b"'<U1'"), "unsupported dtype")
        self.check_rejected(good.replace(b"False", b"True "), "Fortran")
        self.check_rejected(good.replace(b"(3, 4)", b"(3,-4)"), "shape")
        self.check_rejected(good.replace(b"'shape'", b"'shapz'"), "unexpected header key")
        self.check_rejected(good.replace(b"{", b"["), "not a dict")
        big = good.replace(b"(3, 4)", b"(9999999, 9999999, 9999999)"[:len(b"(3, 4)")])
        self.check_rejected(big, "")
        self.check_rejected(good.replace(b"(3, 4)", b"(999999999999, 999999999999)"[:6]), "")
        bools = bytearray(self.good_bytes(np.array([True, False, True])))
        bools[-1] = 2
        self.check_rejected(bytes(bools), "bool array")
        r = run([NPY_TOOL, "info", os.path.join(self.tmp, "missing.npy")])
        self.assertEqual(r.returncode, 1)
        self.assertIn("no such file", r.stderr)
        r = run([NPY_TOOL, "info", self.tmp])
        self.assertEqual(r.returncode, 1)
        self.assertIn("not a regular file", r.stderr)
        r = run([NPY_TOOL, "copy", self.good_path(a), os.path.join(self.tmp, "no", "such", "dir.npy")])
        self.assertEqual(r.returncode, 1)
        self.assertIn("cannot create", r.stderr)
        self.assertEqual(run([NPY_TOOL]).returncode, 2)

    def good_path(self, a):
        path = os.path.join(self.tmp, "good2.npy")
        np.save(path, a)
        return path

    def test_corrupted_headers_never_crash(self):
        good = self.good_bytes(np.arange(24, dtype=np.int64).reshape(2, 3, 4))
        rng = np.random.default_rng(5)
        path = os.path.join(self.tmp, "fuzz.npy")
        outcomes = {0: 0, 1: 0}
        for i in range(150):
            data = bytearray(good)
            if i % 3 == 0:
                data = data[:int(rng.integers(0, len(data)))]
            else:   # mostly in the header (128 bytes), sometimes in the data
                for _ in range(int(rng.integers(1, 4))):
                    data[int(rng.integers(0, 128 if i % 3 == 1 else len(data)))] = int(rng.integers(0, 256))
            with open(path, "wb") as f:
                f.write(bytes(data))
            r = run([NPY_TOOL, "info", path])
            self.assertIn(r.returncode, (0, 1), f"case {i}: rc {r.returncode} {r.stderr}")
            if r.returncode == 1:
                self.assertTrue(r.stderr.strip(), f"case {i}: no message")
            outcomes[r.returncode] += 1
        print(f"fuzzed headers: {outcomes[0]} accepted, {outcomes[1]} rejected")


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class ReplayErrors(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="sharp_replay_cli_")
        cls.blob = fixture_blob(cls.tmp)
        cls.stream = PS.small_stream()[:2]
        cls.good = PS.write_stream(cls.stream, os.path.join(cls.tmp, "good"))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def replay(self, *steps, weights=None, extra=()):
        out = tempfile.mkdtemp(dir=self.tmp, prefix="out_")
        return run([REPLAY, "--weights", weights or self.blob, "--out", out, *extra, *steps])

    def step_copy(self, name, src=None):
        d = os.path.join(self.tmp, name)
        shutil.rmtree(d, ignore_errors=True)
        shutil.copytree(src or self.good[0], d)
        return d

    def assert_fails(self, r, fragment, rc=1):
        self.assertEqual(r.returncode, rc, f"expected exit {rc} ({fragment}): {r.returncode}\n{r.stdout}\n{r.stderr}")
        self.assertIn(fragment, r.stderr)

    def test_usage(self):
        self.assert_fails(run([REPLAY]), "usage", rc=2)
        self.assert_fails(run([REPLAY, "--weights", self.blob, self.good[0]]), "missing --out", rc=2)
        self.assert_fails(run([REPLAY, "--out", self.tmp, self.good[0]]), "missing --weights", rc=2)
        self.assert_fails(run([REPLAY, "--weights", self.blob, "--out", self.tmp]), "no STEP_DIR", rc=2)
        self.assert_fails(run([REPLAY, "--weights", self.blob, "--out", self.tmp, "--bogus", self.good[0]]),
                          "unknown option --bogus", rc=2)
        self.assert_fails(run([REPLAY, "--weights"]), "--weights needs", rc=2)

    def test_bad_weights(self):
        self.assert_fails(self.replay(self.good[0], weights=os.path.join(self.tmp, "nope.bin")), "no such file")
        junk = os.path.join(self.tmp, "junk.bin")
        with open(junk, "wb") as f:
            f.write(b"\0" * 4096)
        self.assert_fails(self.replay(self.good[0], weights=junk), "kBlobBadMagic")
        with open(self.blob, "rb") as f:
            data = f.read()
        cut = os.path.join(self.tmp, "cut.bin")
        with open(cut, "wb") as f:
            f.write(data[:len(data) // 2])
        self.assert_fails(self.replay(self.good[0], weights=cut), "kBlobTruncated")
        flip = bytearray(data)
        flip[len(flip) // 2] ^= 0x40
        bad = os.path.join(self.tmp, "flip.bin")
        with open(bad, "wb") as f:
            f.write(bytes(flip))
        self.assert_fails(self.replay(self.good[0], weights=bad), "kBlobCrcMismatch")

    def test_missing_step_dir_and_file(self):
        self.assert_fails(self.replay(os.path.join(self.tmp, "no_such_step")), "not a directory")
        d = self.step_copy("missing_key")
        os.remove(os.path.join(d, "lane_ids.npy"))
        self.assert_fails(self.replay(d), "lane_ids.npy: no such file")

    def rewrite(self, name, key, value):
        d = self.step_copy(name)
        np.save(os.path.join(d, key + ".npy"), value)
        return d

    def load(self, key, step=0):
        return np.load(os.path.join(self.good[step], key + ".npy"))

    def test_wrong_dtype_rank_shape(self):
        d = self.rewrite("dtype_mask", "x_valid_mask", self.load("x_valid_mask").astype(np.float32))
        self.assert_fails(self.replay(d), "x_valid_mask.npy: dtype <f4 where bool")
        d = self.rewrite("dtype_pos", "lane_positions", self.load("lane_positions").astype(np.int32))
        self.assert_fails(self.replay(d), "lane_positions.npy: dtype <i4")
        d = self.rewrite("rank", "x_centers", self.load("x_centers")[0])
        self.assert_fails(self.replay(d), "x_centers.npy: rank 2")
        d = self.rewrite("shape_last", "x_centers", np.zeros(self.load("x_centers").shape[:2] + (3,), np.float32))
        self.assert_fails(self.replay(d), "x_centers.npy: shape")
        x = self.load("x_angles")
        d = self.rewrite("shape_n", "x_angles", np.zeros((x.shape[0], x.shape[1] + 1, x.shape[2]), np.float32))
        self.assert_fails(self.replay(d), "disagrees")
        d = self.rewrite("history", "x_positions_diff", np.zeros(x.shape[:2] + (11, 2), np.float32))
        self.assert_fails(self.replay(d), "11 history steps, the model has 10")
        d = self.rewrite("history2", "x_velocity_diff", np.zeros(x.shape[:2] + (11,), np.float32))
        self.assert_fails(self.replay(d), "disagrees with the other tensors")
        lp = self.load("lane_positions")
        d = self.rewrite("points", "lane_positions", np.zeros(lp.shape[:2] + (19, 2), np.float32))
        self.assert_fails(self.replay(d), "points per lane")
        d = self.rewrite("theta_b", "theta", np.zeros(5, np.float32))
        self.assert_fails(self.replay(d), "theta.npy: shape (5,) disagrees")
        d = self.rewrite("fortran", "lane_centers", np.asfortranarray(self.load("lane_centers")))
        self.assert_fails(self.replay(d), "Fortran")
        d = self.rewrite("nan", "lane_angles", np.full(self.load("lane_angles").shape, np.nan, np.float32))
        self.assert_fails(self.replay(d), "non-finite")
        attr = self.load("x_attr").copy()
        attr[0, 0, 2] = 4
        d = self.rewrite("type", "x_attr", attr)
        self.assert_fails(self.replay(d), "combined type (column 2) 4")
        ids = self.load("agent_ids").astype(np.float64)
        ids[0, 0] += 0.5
        d = self.rewrite("float_ids", "agent_ids", ids)
        self.assert_fails(self.replay(d), "is not an integer")

    def test_accepts_float_ids_and_u1_or_int64_attr(self):
        """ids as float (padding 0.2345) and x_attr as int64 are valid inputs."""
        d = self.step_copy("float_ids_ok")
        ids = self.load("agent_ids").astype(np.float32)
        ids[~self.load("x_key_valid_mask")] = 0.2345
        np.save(os.path.join(d, "agent_ids.npy"), ids)
        np.save(os.path.join(d, "x_attr.npy"), self.load("x_attr").astype(np.int64))
        np.save(os.path.join(d, "lane_ids.npy"), self.load("lane_ids").astype(np.float64))
        r = self.replay(d)
        self.assertEqual(r.returncode, 0, r.stderr)

    def stacked(self, name, b=None, n=None, m=None):
        """A step with B rows (row 0 repeated) or N agents / M lanes (padding added)."""
        d = self.step_copy(name)
        for key in PS.BATCH_DTYPES:
            a = self.load(key)
            if b is not None:
                a = np.repeat(a[:1], b, axis=0)
            if n is not None and key.startswith("x_") or (n is not None and key == "agent_ids"):
                pad = [(0, 0)] * a.ndim
                pad[1] = (0, n - a.shape[1])
                a = np.pad(a, pad)
            if m is not None and key.startswith("lane_"):
                pad = [(0, 0)] * a.ndim
                pad[1] = (0, m - a.shape[1])
                a = np.pad(a, pad)
            np.save(os.path.join(d, key + ".npy"), a)
        return d

    def test_over_capacity(self):
        self.assert_fails(self.replay(self.stacked("n65", n=65)), "N = 65 agents exceeds the engine capacity of 64")
        self.assert_fails(self.replay(self.stacked("m257", m=257)), "M = 257 lanes exceeds the engine capacity of 256")
        self.assert_fails(self.replay(self.stacked("b9", b=9)), "exceeds the engine's 8 streams")
        zero_lanes = self.step_copy("m0")
        for key in PS.BATCH_DTYPES:
            if key.startswith("lane_"):
                a = self.load(key)
                np.save(os.path.join(zero_lanes, key + ".npy"), a[:, :0])
        self.assert_fails(self.replay(zero_lanes), "M = 0 lanes")

    def test_batch_size_changes_between_steps(self):
        d = self.stacked("b3", b=3)
        self.assert_fails(self.replay(self.good[0], d), "each row is one stream")

    def test_engine_rejections_are_reported(self):
        """Inputs the engine refuses: the row's status is printed and the exit status is 1."""
        cases = []
        valid = self.load("lane_key_valid_mask").copy()
        points = self.load("lane_valid_mask").copy()
        valid[0], points[0] = False, False
        d = self.step_copy("no_lane")
        np.save(os.path.join(d, "lane_key_valid_mask.npy"), valid)
        np.save(os.path.join(d, "lane_valid_mask.npy"), points)
        cases.append(((d,), "kStepNoValidLane"))
        key = self.load("x_key_valid_mask").copy()
        key[1, 0] = False
        cases.append(((self.rewrite("focal", "x_key_valid_mask", key),), "kOk,kStepFocalAgentInvalid"))
        mask = self.load("x_valid_mask").copy()
        mask[0, 1] = False
        cases.append(((self.rewrite("no_step", "x_valid_mask", mask),), "kStepAgentWithoutValidStep"))
        cases.append(((self.good[0], self.good[0]), "kStepTimestampNotIncreasing"))
        for steps, status in cases:
            r = self.replay(*steps)
            self.assert_fails(r, "row-step(s) failed")
            self.assertIn(f"status {status}", r.stdout)

    def test_dump_blocks_writes_the_trace(self):
        out = tempfile.mkdtemp(dir=self.tmp, prefix="blocks_")
        r = run([REPLAY, "--weights", self.blob, "--out", out, "--dump-blocks", *self.good])
        self.assertEqual(r.returncode, 0, r.stderr)
        first = os.path.join(out, "step_0", "blocks", "row_1")
        second = os.path.join(out, "step_1", "blocks", "row_0")
        self.assertFalse(bool(np.load(os.path.join(first, "has_previous.npy"))))
        self.assertFalse(os.path.exists(os.path.join(first, "target_sets.npy")))
        self.assertTrue(bool(np.load(os.path.join(second, "has_previous.npy"))))
        n, m = self.load("x_key_valid_mask").shape[1], self.load("lane_key_valid_mask").shape[1]
        self.assertEqual(np.load(os.path.join(first, "tokens.npy")).shape, (n + m, 128))
        self.assertEqual(np.load(os.path.join(second, "target_sets.npy")).shape[0], 6)

    def test_help(self):
        r = run([REPLAY, "--help"])
        self.assertEqual(r.returncode, 0)
        self.assertIn("usage", r.stderr)

    def test_good_stream_runs(self):
        r = self.replay(*self.good)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.count("status kOk,kOk fnv1a64"), len(self.good), r.stdout)


if __name__ == "__main__":
    unittest.main()
