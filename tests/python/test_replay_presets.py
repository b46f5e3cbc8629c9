"""sharp_replay with AV1 and nuScenes blobs on scenario files of version 2.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_replay_presets.py -v

Scenarios: tests/data/{av1,nuscenes}_preprocess_golden/world0.scenario (synthetic
worlds whose official preprocessing is the goldens there; docs/scenario_format.md
version 2). Blobs: the preset fixtures $SHARP_TESTDATA/rt_av1_seed21.bin,
rt_nus_seed22.bin (random weights, tests/make_test_blobs.sh). Checked: every
window of the official split points is stepped and every target predicted,
streams continue, the hash is reproducible and equals the golden
(tests/data/replay_golden/presets.hash, SSE2 kernels), the causal and official
quirk modes differ, and a blob of another preset or dataset is refused. ~5 s.
"""
import os
import re
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenario_file  # noqa: E402
from replay_fixtures import REPLAY, ROOT  # noqa: E402

DATA = os.path.join(ROOT, "tests", "data")
TESTDATA = os.environ.get("SHARP_TESTDATA", os.path.join(ROOT, "build", "testdata"))
GOLDEN = os.path.join(DATA, "replay_golden", "presets.hash")
HASH = re.compile(r"^hash: ([0-9a-f]{16})$", re.M)
STEP = re.compile(r"^step k=(\d+) \(time ([0-9.]+) s, \d+ tracks, \d+ lanes\): (\S+), (\d+) targets$", re.M)
ROW = re.compile(r"^  (\d+) +(\S+) +slot (\d+) (new |cont)", re.M)

CASES = {  # preset: (scenario, blob, windows k, time per k)
    "av1": ("av1_preprocess_golden/world0.scenario", "rt_av1_seed21.bin", [5, 10, 15, 20], lambda k: k * 0.1),
    "nus": ("nuscenes_preprocess_golden/world0.scenario", "rt_nus_seed22.bin", [2, 3, 4, 5],
            lambda k: (k - 1) * 0.5),
}


def golden_hashes():
    out = {}
    with open(GOLDEN) as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                name, value = line.split()
                out[name] = value
    return out


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class ReplayPresets(unittest.TestCase):
    def replay(self, preset, *args, scenario=None, blob=None):
        sc, b, _, _ = CASES[preset]
        blob = os.path.join(TESTDATA, blob or b)
        if not os.path.exists(blob):
            self.skipTest(f"{blob} missing (make_test_blobs fixture)")
        env = dict(os.environ, SHARP_KERNELS="sse2")
        return subprocess.run([REPLAY, os.path.join(DATA, scenario or sc), "--weights", blob, *args],
                              capture_output=True, text=True, timeout=300, env=env)

    def check_preset(self, preset):
        _, _, windows, time_of = CASES[preset]
        r = self.replay(preset)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        steps = STEP.findall(r.stdout)
        self.assertEqual([int(s[0]) for s in steps], windows, r.stdout)
        # The focal track (0) is the target wherever it is observed at k - 1.
        sc = scenario_file.read(os.path.join(DATA, CASES[preset][0]))
        focal_steps = set(sc.tracks[0].timesteps)
        want = [1 if k - 1 in focal_steps else 0 for k in windows]
        for (k, t, status, targets), n in zip(steps, want):
            self.assertAlmostEqual(float(t), time_of(int(k)), places=6)
            self.assertEqual((status, int(targets)), ("kOk", n), r.stdout)
        rows = ROW.findall(r.stdout)
        self.assertGreaterEqual(sum(want), 2)
        self.assertEqual([(x[0], x[1]) for x in rows], [("0", "kOk")] * sum(want), r.stdout)
        self.assertEqual([x[3] for x in rows], ["new "] + ["cont"] * (sum(want) - 1))
        h = HASH.search(r.stdout).group(1)
        again = HASH.search(self.replay(preset).stdout).group(1)
        self.assertEqual(h, again, "not reproducible")
        causal = self.replay(preset, "--quirks", "causal")
        self.assertEqual(causal.returncode, 0, causal.stdout + causal.stderr)
        self.assertNotEqual(HASH.search(causal.stdout).group(1), h, "the quirk modes should differ")
        print(f"\n  {preset}: {len(windows)} windows, hash {h}")
        self.assertEqual(h, golden_hashes()[preset], "hash differs from tests/data/replay_golden/presets.hash")

    def test_av1(self):
        self.check_preset("av1")

    def test_nuscenes(self):
        self.check_preset("nus")

    def test_wrong_dataset_is_refused(self):
        r = self.replay("av1", scenario=CASES["nus"][0])
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertIn("cannot replay", r.stderr)
        r = self.replay("av1", "--large-capacity")
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)


if __name__ == "__main__":
    unittest.main()
