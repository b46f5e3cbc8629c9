"""sharp_replay --large-capacity: a dense scene that the default capacity truncates.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_replay_capacity.py -v

A synthetic scenario on the real AV2 map (codegen/sharp-synth-scenarios, seed 1:
124 unscored tracks, 7 scored, 30 frames) has more than 64 agents per target
after the official filters for most targets. The default replay (64 agents,
256 lanes per target) marks those rows "truncated"; --large-capacity (128 / 256
unless built otherwise, examples/common/replay_common.h) marks none and so
predicts from more agents (another hash). On the real AV2 test scenario (at
most 22 agents per target) both give the golden hash (test_replay.py's). About
10 s.
"""
import os
import re
import shutil
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from replay_fixtures import GOLDEN_HASH, REPLAY, ROOT, replay_workspace  # noqa: E402

HASH = re.compile(r"^hash: ([0-9a-f]{16})$", re.M)
ROW = re.compile(r"^  (focal|scored) +\d+ +kOk .*$", re.M)


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class ReplayCapacity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp, _, cls.blob, cls.map = replay_workspace("sharp_replay_capacity_")
        out = os.path.join(cls.tmp, "dense")
        subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-synth-scenarios"), "--map", cls.map,
                        "--count", "1", "--seed", "1", "--timesteps", "30:30", "--tracks", "124:124", "--scored",
                        "7:7", "--crop", "150:150", "--quiet", out], check=True, capture_output=True,
                       env=dict(os.environ, PYTHONPATH=os.path.join(ROOT, "codegen")))
        cls.dense = os.path.join(out, os.listdir(out)[0])

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def replay(self, scenario, *args):
        env = dict(os.environ, SHARP_KERNELS="sse2")
        r = subprocess.run([REPLAY, scenario, "--weights", self.blob, *args], capture_output=True, text=True,
                           timeout=300, env=env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        truncated = sum(1 for l in r.stdout.splitlines() if ROW.match(l) and " truncated" in l)
        return HASH.search(r.stdout).group(1), len(ROW.findall(r.stdout)), truncated, r.stdout

    def test_large_capacity_keeps_every_agent_of_a_dense_scene(self):
        h64, rows64, trunc64, out64 = self.replay(self.dense, "--last-time", "1")
        h128, rows128, trunc128, out128 = self.replay(self.dense, "--last-time", "1", "--large-capacity")
        print(f"\n  dense synthetic scene, t = 1 s: default {trunc64}/{rows64} rows truncated, "
              f"--large-capacity {trunc128}/{rows128}")
        self.assertEqual(rows64, 8, out64)
        self.assertEqual(rows128, 8, out128)
        self.assertGreater(trunc64, 0, out64)
        self.assertEqual(trunc128, 0, out128)
        self.assertIn("capacity: 128 agents, 256 lanes per target", out128)
        self.assertNotEqual(h64, h128)

    def test_capacity_does_not_change_an_untruncated_replay(self):
        golden = [l for l in open(GOLDEN_HASH)
                  if l.strip() and not l.startswith("#")][0].strip()
        h, _, trunc, out = self.replay(self.map, "--large-capacity")
        self.assertEqual(trunc, 0, out)
        self.assertEqual(h, golden)

    def test_multi_agent_refuses_large_capacity(self):
        r = subprocess.run([REPLAY, self.map, "--weights", self.blob, "--multi-agent", "--large-capacity"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)


if __name__ == "__main__":
    unittest.main()
