"""sharp_replay on the real AV2 scenario: determinism, golden hash, SVGs, CLI contract.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_replay.py -v

The scenario file comes from codegen/av2-import (tests/data/av2/<id>/), the
weights from the fixture blob $SHARP_TESTDATA/rt_seed1.bin (random, seed 1,
biased; made here when the fixture is missing). The golden hash
tests/data/replay_golden/rt_seed1.hash holds sharp_replay's `hash:` line for
that blob (how it was made: see the file's comments).
"""
import os
import re
import shutil
import subprocess
import sys
import unittest
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from replay_fixtures import FOCAL, GOLDEN_HASH, REPLAY, SCORED, replay_workspace  # noqa: E402

SVG_NS = "{http://www.w3.org/2000/svg}"
NUM_LANES = 71
STEPS = 10                 # prediction times 1 .. 10 s (110 frames)
K = 6
HASH_LINE = re.compile(r"^hash: ([0-9a-f]{16})$")
STEP_LINE = re.compile(r"^step t=(\d+) s \(frames (\d+)-(\d+), (\d+) tracks, (\d+) lanes\): (\S+), (\d+) targets, "
                       r"([0-9.]+) ms$")


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class Replay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp, _, cls.blob, cls.scenario = replay_workspace("sharp_replay_")
        cls.svg_dir = os.path.join(cls.tmp, "svg")
        cls.first = cls.run_replay("--svg", cls.svg_dir)
        cls.second = cls.run_replay()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def run_replay(cls, *args, scenario=None, weights=None, env=None):
        cmd = [REPLAY, scenario or cls.scenario, "--weights", weights or cls.blob, *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)

    def hash_of(self, r):
        self.assertEqual(r.returncode, 0, f"sharp_replay failed:\n{r.stdout}\n{r.stderr}")
        last = r.stdout.rstrip("\n").split("\n")[-1]
        m = HASH_LINE.match(last)
        self.assertIsNotNone(m, f"last line is not 'hash: <hex>': {last!r}")
        return m.group(1)

    # ---------------------------------------------------------------- output
    def test_every_step_and_target_is_predicted_with_metrics(self):
        out = self.first.stdout
        print("\n" + "\n".join(l for l in out.splitlines() if l.startswith(("step", "timing", "mean"))))
        steps = [STEP_LINE.match(l) for l in out.splitlines() if l.startswith("step ")]
        self.assertEqual(len(steps), STEPS, out)
        for i, m in enumerate(steps):
            self.assertIsNotNone(m, out)
            t, first, last, _, lanes, status, targets, _ = m.groups()
            self.assertEqual((int(t), int(first), int(last)), (i + 1, 10 * i, 10 * i + 9))
            self.assertEqual((int(lanes), status, int(targets)), (NUM_LANES, "kOk", 2))
        rows = [l.split() for l in out.splitlines() if l.startswith(("  focal", "  scored"))]
        self.assertEqual(len(rows), 2 * STEPS, out)
        for i, row in enumerate(rows):
            self.assertEqual(row[:3], ["focal" if i % 2 == 0 else "scored", str(FOCAL if i % 2 == 0 else SCORED),
                                       "kOk"])
            self.assertEqual(row[5], "new" if i < 2 else "cont", row)
            horizon = int(row[row.index("H") + 1])
            self.assertEqual(horizon, 100 - 10 * (i // 2), row)   # 110 frames: horizon 100, 90, ..., 10
            for key in ("minADE1", "minFDE1", "minADE6", "minFDE6", "brier-minFDE6"):
                self.assertGreaterEqual(float(row[row.index(key) + 1]), 0.0, row)
            self.assertLessEqual(float(row[row.index("minADE6") + 1]), float(row[row.index("minADE1") + 1]))
            self.assertLessEqual(float(row[row.index("minFDE6") + 1]), float(row[row.index("minFDE1") + 1]))
            self.assertGreaterEqual(float(row[row.index("brier-minFDE6") + 1]), float(row[row.index("minFDE6") + 1]))
        self.assertIn("RANDOM", out)
        self.assertRegex(out, r"timing: 10 steps, 2 targets each, WorldEngine::Step mean [0-9.]+ ms")

    # ---------------------------------------------------------------- hash
    def test_two_runs_give_the_same_hash(self):
        h1, h2 = self.hash_of(self.first), self.hash_of(self.second)
        print(f"\n  hash run 1 (with --svg) {h1}, run 2 {h2}")
        self.assertEqual(h1, h2)

    def test_golden_hash(self):
        # The golden is the SSE2 kernel set's (multiply then add), which every
        # x86-64 runs: forced with SHARP_KERNELS, whatever set the build picks.
        r = self.run_replay("--golden", GOLDEN_HASH, env={**os.environ, "SHARP_KERNELS": "sse2"})
        self.assertEqual(r.returncode, 0, f"hash differs from {GOLDEN_HASH}:\n{r.stdout[-2000:]}\n{r.stderr}")
        self.assertIn("golden: hash matches", r.stdout)

    def test_unknown_kernel_set_is_refused(self):
        r = self.run_replay("--last-time", "1", env={**os.environ, "SHARP_KERNELS": "avx9000"})
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertIn("SHARP_KERNELS=avx9000", r.stderr)

    def test_golden_mismatch_fails(self):
        wrong = os.path.join(self.tmp, "wrong.hash")
        with open(wrong, "w") as f:
            f.write("# not the hash\n0123456789abcdef\n")
        r = self.run_replay("--golden", wrong, "--last-time", "1")
        self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
        self.assertIn("MISMATCH", r.stdout)

    # ---------------------------------------------------------------- SVG
    def test_svgs_are_valid_and_complete(self):
        files = sorted(os.listdir(self.svg_dir))
        self.assertEqual(files, [f"step_{t:02d}.svg" for t in range(1, STEPS + 1)])
        for name in files:
            path = os.path.join(self.svg_dir, name)
            with open(path, "rb") as f:
                data = f.read()
            self.assertTrue(data.startswith(b"<?xml version=\"1.0\""), name)
            self.assertNotIn(b"href", data, f"{name}: external reference (must be self-contained)")
            root = ET.fromstring(data)
            self.assertEqual(root.tag, SVG_NS + "svg", name)
            self.assertEqual(root.get("version"), "1.1", name)
            self.assertIsNotNone(root.get("viewBox"), name)
            groups = {g.get("id"): g for g in root.iter(SVG_NS + "g") if g.get("id")}
            for gid in ("lanes", "histories", "predictions", "ground-truth", "others", "caption"):
                self.assertIn(gid, groups, f"{name}: no <g id='{gid}'>")
            self.assertEqual(len(groups["lanes"].findall(SVG_NS + "polyline")), NUM_LANES, name)
            self.assertGreater(len(groups["histories"].findall(SVG_NS + "polyline")), 10, name)
            self.assertEqual(len(groups["ground-truth"].findall(SVG_NS + "polyline")), 2, name)
            self.assertGreater(len(groups["others"].findall(SVG_NS + "polyline")), 5, name)
            for target in (FOCAL, SCORED):
                pred = groups.get(f"prediction-{target}")
                self.assertIsNotNone(pred, f"{name}: no predictions of {target}")
                lines = pred.findall(SVG_NS + "polyline")
                self.assertEqual(len(lines), K, name)
                opacities = [float(l.get("stroke-opacity")) for l in lines]
                self.assertTrue(all(0.0 < o <= 1.0 for o in opacities), opacities)
                self.assertAlmostEqual(max(opacities), 1.0, places=3)   # shaded relative to the most likely mode
                for l in lines:
                    pts = l.get("points").split()
                    self.assertEqual(len(pts), 100, name)
            text = " ".join(t.text or "" for t in root.iter(SVG_NS + "text"))
            self.assertIn("random", text)
            self.assertIsNotNone(root.find(SVG_NS + "title"), name)

    # ---------------------------------------------------------------- CLI
    def test_usage_and_input_errors(self):
        self.assertEqual(subprocess.run([REPLAY], capture_output=True).returncode, 2)
        self.assertEqual(self.run_replay("--bogus").returncode, 2)
        r = self.run_replay(scenario=os.path.join(self.tmp, "missing.scenario"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("cannot open", r.stderr)
        broken = os.path.join(self.tmp, "broken.scenario")
        with open(self.scenario) as f:
            text = f.read()
        with open(broken, "w") as f:
            f.write(text[: len(text) // 2])                     # truncated
        r = self.run_replay(scenario=broken)
        self.assertEqual(r.returncode, 1)
        self.assertIn("broken.scenario:", r.stderr)
        r = self.run_replay(weights=self.scenario)              # not a blob
        self.assertEqual(r.returncode, 1)
        self.assertIn("rejected", r.stderr)


if __name__ == "__main__":
    unittest.main()
