"""sharp_replay --multi-agent on the real AV2 scenario: rows, per-step MA metrics, stable hash, SVG worlds,
CLI contract.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_ma_replay.py -v

Weights: the fixture blob $SHARP_TESTDATA/rt_ma_seed4.bin (random multi-agent checkpoint, seed 4, biased;
made here in a temporary directory when the fixture is missing).
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from replay_fixtures import FOCAL, REPLAY, ROOT, SCORED, fixture_checkpoint, import_scenario  # noqa: E402
import ma_metrics_cases  # noqa: E402
import numpy as np  # noqa: E402
import scenario_file  # noqa: E402

COMBINED_TYPE_3 = {"static", "background", "construction", "riderless_bicycle", "unknown"}

SVG_NS = "{http://www.w3.org/2000/svg}"
K = 6
HASH_LINE = re.compile(r"^hash: ([0-9a-f]{16})$")
STEP_LINE = re.compile(r"^step t=(\d+) s \(frames (\d+)-(\d+), (\d+) tracks, (\d+) lanes\): (\S+), (\d+) rows, "
                       r"([0-9.]+) ms$")
ROW_LINE = re.compile(r"^  row (\d+) (focal|scored) +(\d+) +(\S+) +slot (\d+) (new |cont)")
METRICS_LINE = re.compile(r"^  MA metrics: H +(\d+) \| avgMinADE +([0-9.]+) avgMinFDE +([0-9.]+) actorMR ([0-9.]+) "
                          r"\((\d+)/(\d+)\) avgBrierMinFDE +([0-9.]+) \| best world (\d)$")
WORLD_P_LINE = re.compile(r"^  world p:((?: [0-9.]+){6})$")


def ma_fixture_blob(tmp):
    d = os.environ.get("SHARP_TESTDATA")
    if d and os.path.exists(os.path.join(d, "rt_ma_seed4.bin")):
        return os.path.join(d, "rt_ma_seed4.bin")
    ckpt, blob = os.path.join(tmp, "rt_ma_seed4.ckpt"), os.path.join(tmp, "rt_ma_seed4.bin")
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--multi-agent",
                    "--seed", "4", ckpt], check=True, capture_output=True)
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob, "--quiet"],
                   check=True, capture_output=True)
    return blob


def ma_lines(stdout):
    """The lines that must be identical between runs (everything but wall times)."""
    return [l for l in stdout.splitlines()
            if l.startswith(("  row ", "  MA metrics", "  world p", "hash:", "last step", "mean over", "rows"))]


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class MaReplay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="sharp_ma_replay_")
        cls.blob = ma_fixture_blob(cls.tmp)
        cls.scenario = os.path.join(cls.tmp, "av2.scenario")
        import_scenario(cls.scenario)
        cls.svg_dir = os.path.join(cls.tmp, "svg")
        cls.first = cls.run_replay("--svg", cls.svg_dir)
        cls.second = cls.run_replay()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def run_replay(cls, *args, weights=None, multi_agent=True):
        cmd = [REPLAY, cls.scenario, "--weights", weights or cls.blob, *(["--multi-agent"] if multi_agent else []),
               *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=600)

    def ok(self, r):
        self.assertEqual(r.returncode, 0, f"sharp_replay --multi-agent failed:\n{r.stdout}\n{r.stderr}")
        return r.stdout

    # ---------------------------------------------------------------- output
    def test_official_rows_steps_and_metrics(self):
        out = self.ok(self.first)
        print("\n" + "\n".join(l for l in out.splitlines() if l.startswith(("step", "  MA", "last", "mean"))))
        self.assertIn(f"rows (official order: focal, then scored by track-id string): focal {FOCAL} scored {SCORED} "
                      f"(2 rows", out)
        lines = out.splitlines()
        steps = [STEP_LINE.match(l) for l in lines if l.startswith("step ")]
        self.assertEqual(len(steps), 5, out)  # official split points 10..50
        for i, m in enumerate(steps):
            self.assertIsNotNone(m, out)
            self.assertEqual(int(m.group(1)), i + 1)
            self.assertEqual(m.group(6), "kOk")
            self.assertEqual(int(m.group(7)), 2)
        rows = [ROW_LINE.match(l) for l in lines if l.startswith("  row ")]
        self.assertEqual(len(rows), 10)
        for i, m in enumerate(rows):
            self.assertIsNotNone(m, out)
            step, row = divmod(i, 2)
            self.assertEqual(int(m.group(1)), row)
            self.assertEqual(int(m.group(3)), FOCAL if row == 0 else SCORED)
            self.assertEqual(m.group(4), "kOk")
            self.assertEqual(m.group(6), "new " if step == 0 else "cont")  # one stream per agent over the replay
        metrics = [METRICS_LINE.match(l) for l in lines if l.startswith("  MA metrics")]
        self.assertEqual(len(metrics), 5)
        for i, m in enumerate(metrics):
            self.assertIsNotNone(m, out)
            self.assertEqual(int(m.group(1)), 100 - 10 * i)  # target length: 100, 90, .., 60 frames
            ade, fde, mr, missed, n, brier = (float(m.group(2)), float(m.group(3)), float(m.group(4)),
                                              int(m.group(5)), int(m.group(6)), float(m.group(7)))
            self.assertEqual(n, 2)
            self.assertAlmostEqual(mr, missed / n, places=3)
            self.assertGreaterEqual(brier, fde - 1e-3)  # the Brier term is >= 0 in every world
            self.assertLess(brier, fde + 1.0 + 1e-3)    # ... and < 1 in the best world
            self.assertGreater(ade, 0.0)
        for l in lines:
            m = WORLD_P_LINE.match(l)
            if l.startswith("  world p"):
                self.assertIsNotNone(m, l)
                self.assertAlmostEqual(sum(float(v) for v in m.group(1).split()), 1.0, delta=4e-3)
        self.assertTrue(any(l.startswith("last step t=5 s (the official evaluation)") for l in lines), out)

    def test_two_runs_same_metrics_and_hash(self):
        a, b = ma_lines(self.ok(self.first)), ma_lines(self.ok(self.second))
        self.assertEqual(a, b)
        self.assertRegex(a[-1], HASH_LINE)

    def test_svgs_parse_and_draw_the_worlds(self):
        files = sorted(os.listdir(self.svg_dir))
        self.assertEqual(files, [f"step_{t:02d}.svg" for t in range(1, 6)])
        for name in files:
            root = ET.parse(os.path.join(self.svg_dir, name)).getroot()
            self.assertEqual(root.tag, SVG_NS + "svg")
            groups = {g.get("id"): g for g in root.iter(SVG_NS + "g")}
            for gid in ("lanes", "worlds", "ground-truth", "histories", "caption"):
                self.assertIn(gid, groups, name)
            strokes = set()
            for k in range(K):
                g = groups[f"world-{k}"]
                strokes.add(g.get("stroke"))
                lines = g.findall(SVG_NS + "polyline")
                self.assertEqual(len(lines), 2, name)  # one per row
                for pl in lines:
                    pts = pl.get("points").split()
                    self.assertEqual(len(pts), 100)
                    for p in pts:
                        x, y = map(float, p.split(","))
                        self.assertTrue(x == x and y == y)
            self.assertEqual(len(strokes), K, "one colour per world")
            self.assertEqual(len(groups["ground-truth"].findall(SVG_NS + "polyline")), 2)

    def test_last_time_runs_past_the_official_steps(self):
        out = self.ok(self.run_replay("--last-time", "7"))
        hs = [int(m.group(1)) for m in map(METRICS_LINE.match, out.splitlines()) if m]
        self.assertEqual(hs, [100, 90, 80, 70, 60, 50, 40])
        # The first five steps are the same as in the default run.
        first = [l for l in self.first.stdout.splitlines() if l.startswith("  MA metrics")]
        self.assertEqual([l for l in out.splitlines() if l.startswith("  MA metrics")][:5], first)

    # ---------------------------------------------------------------- CLI
    def test_variant_mismatch_and_usage(self):
        sa_blob = fixture_checkpoint(self.tmp)[1]
        r = self.run_replay(weights=sa_blob)
        self.assertEqual(r.returncode, 1)
        self.assertIn("--multi-agent needs a multi-agent blob", r.stderr)
        r = self.run_replay(multi_agent=False)
        self.assertEqual(r.returncode, 1)
        self.assertIn("replay it with --multi-agent", r.stderr)
        r = self.run_replay("--multi-agent-typo")
        self.assertEqual(r.returncode, 2)

    def test_metrics_equal_the_official_formulas_in_each_rows_own_frame(self):
        """Independent of the C++ metrics and of its world-frame target: each row's ground truth and
        world trajectories rotated into that row's own frame (the official frames), missing future steps
        (0, 0) there, then the NumPy implementation of the official formulas."""
        dump = os.path.join(self.tmp, "dump")
        out = self.ok(self.run_replay("--dump", dump))
        self.assertEqual(ma_lines(out), ma_lines(self.first.stdout))  # --dump changes nothing
        printed = [m for m in map(METRICS_LINE.match, out.splitlines()) if m]
        sc = scenario_file.read(self.scenario)
        tracks = {t.int_id: t for t in sc.tracks}
        self.assertEqual(len(printed), 5)
        for t, m in enumerate(printed, start=1):
            d = os.path.join(dump, f"step_{t:02d}")
            worlds = np.load(os.path.join(d, "worlds.npy"))  # K, R, T, 2 world frame
            logits = np.load(os.path.join(d, "world_logits.npy"))
            ids = np.load(os.path.join(d, "row_ids.npy"))
            frames = np.load(os.path.join(d, "frames.npy"))
            self.assertEqual(list(ids), [FOCAL, SCORED])
            end, h = 10 * t, min(100, sc.num_timesteps - 10 * t)
            y_local = np.zeros((K, len(ids), h, 2))
            target = np.zeros((len(ids), h, 2))
            for r, tid in enumerate(ids):
                ox, oy, th = frames[r]
                rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
                y_local[:, r] = (worlds[:, r, :h] - [ox, oy]) @ rot
                tr = tracks[int(tid)]
                if tr.object_type in COMBINED_TYPE_3:
                    continue
                for i in range(h):
                    if end + i in tr.timesteps:
                        j = tr.timesteps.index(end + i)
                        target[r, i] = (np.array([tr.x[j], tr.y[j]]) - [ox, oy]) @ rot
            want = ma_metrics_cases.scene_metrics(y_local, logits, target, np.ones(len(ids), np.uint8), h)
            self.assertEqual(int(m.group(1)), h)
            for key, g in (("avg_min_ade", 2), ("avg_min_fde", 3), ("avg_brier_min_fde", 7)):
                self.assertAlmostEqual(float(m.group(g)), want[key], delta=1.5e-3, msg=f"t={t} {key}")
            self.assertEqual(int(m.group(5)), want["missed"])
            self.assertEqual(int(m.group(8)), want["best_world"])

    def test_golden_match_and_mismatch(self):
        h = HASH_LINE.match(self.ok(self.first).splitlines()[-1]).group(1)
        good = os.path.join(self.tmp, "good.hash")
        with open(good, "w") as f:
            f.write(f"# made by this test\n{h}\n")
        self.assertIn("golden: hash matches", self.ok(self.run_replay("--golden", good)))
        bad = os.path.join(self.tmp, "bad.hash")
        with open(bad, "w") as f:
            f.write("0" * 16 + "\n")
        self.assertEqual(self.run_replay("--golden", bad).returncode, 3)


if __name__ == "__main__":
    unittest.main()
