"""codegen/sharp-synth-scenarios (sharp_codegen/synth_scenarios.py): synthetic scenarios on the
real AV2 map of tests/data/av2/ are valid sharp-scenario files (the strict reference reader),
deterministic per (seed, index), varied (tracks that appear late, leave early, stop, park;
several object types; lengths and map crops), and their vehicles follow the map's lanes.
"""
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import replay_fixtures as fx  # noqa: E402
import scenario_file  # noqa: E402

SYNTH = os.path.join(fx.ROOT, "codegen", "sharp-synth-scenarios")
N_VARIED = 60


def synth(*args):
    return subprocess.run([sys.executable, SYNTH, *args], capture_output=True, text=True, timeout=300)


def files_of(d):
    return sorted(os.path.join(d, f) for f in os.listdir(d))


def read(p):
    with open(p, "rb") as f:
        return f.read()


class SynthScenarios(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="sharp_synth_")
        cls.map = os.path.join(cls.tmp, "av2.scenario")
        fx.import_scenario(cls.map)
        cls.base = scenario_file.read(cls.map)
        cls.varied = os.path.join(cls.tmp, "varied")
        r = synth("--map", cls.map, "--count", str(N_VARIED), "--seed", "5", cls.varied)
        if r.returncode != 0:
            raise AssertionError(r.stderr)
        cls.scenarios = [scenario_file.read(p) for p in files_of(cls.varied)]  # raises on any format defect

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_deterministic_per_seed_and_index(self):
        a, b, c, d = (os.path.join(self.tmp, x) for x in "abcd")
        for out, extra in ((a, ["--count", "8"]), (b, ["--count", "4"]), (c, ["--count", "4", "--first", "4"]),
                           (d, ["--count", "4", "--seed", "4"])):
            seed = [] if "--seed" in extra else ["--seed", "3"]
            r = synth("--map", self.map, *seed, *extra, "--quiet", out)
            self.assertEqual(r.returncode, 0, r.stderr)
        fa = files_of(a)
        self.assertEqual([read(p) for p in fa[:4]], [read(p) for p in files_of(b)])
        self.assertEqual([read(p) for p in fa[4:]], [read(p) for p in files_of(c)])
        self.assertEqual([os.path.basename(p) for p in fa], [f"synth-3-{k:05d}.scenario" for k in range(8)])
        r = synth("--map", self.map, "--seed", "3", "--count", "8", "--quiet", a)  # rewrite: same bytes
        self.assertEqual(r.returncode, 0)
        self.assertEqual([read(p) for p in fa], [read(p) for p in files_of(a)])
        self.assertNotEqual(read(files_of(d)[0]).split(b"\n")[10:], read(fa[0]).split(b"\n")[10:])

    def test_valid_scenarios_on_the_real_map(self):
        base_lanes = {l.lane_id: l for l in self.base.lanes}
        for sc in self.scenarios:
            self.assertEqual((sc.city, sc.map_id), (self.base.city, self.base.map_id))
            self.assertLess(sc.num_history, sc.num_timesteps)
            by_id = {t.track_id: t for t in sc.tracks}
            focal = by_id[sc.focal_track_id]
            self.assertEqual(focal.category, 3)
            self.assertEqual(focal.timesteps, list(range(sc.num_timesteps)), "the focal track is always there")
            for s in sc.scored_track_ids:
                self.assertEqual(by_id[s].category, 2)
            self.assertEqual([t.category for t in sc.tracks].count(3), 1)
            ids = [t.track_id for t in sc.tracks]
            nums = [int(i) for i in ids if i != "AV"]
            self.assertEqual(nums, sorted(nums))
            if sc.av_track_id is not None:
                self.assertEqual(ids[-1], "AV")
            self.assertGreater(len(sc.lanes), 0)
            for l in sc.lanes:  # the real map's lanes, unchanged
                self.assertEqual(l.centerline, base_lanes[l.lane_id].centerline)

    def test_varied(self):
        late = early = stops = parked = 0
        types, lengths, lane_counts, scored = set(), set(), set(), set()
        for sc in self.scenarios:
            lengths.add(sc.num_timesteps)
            lane_counts.add(len(sc.lanes))
            scored.add(len(sc.scored_track_ids))
            for t in sc.tracks:
                types.add(t.object_type)
                late += t.timesteps[0] > 0
                early += t.timesteps[-1] < sc.num_timesteps - 1
                v = [math.hypot(a, b) for a, b in zip(t.vx, t.vy)]
                if max(v) > 1.0 and v[-1] < 0.05 and v[0] > 0.5:
                    stops += 1
                parked += max(v) == 0.0
        self.assertGreater(late, 20)
        self.assertGreater(early, 20)
        self.assertGreater(stops, 5)
        self.assertGreater(parked, 5)
        self.assertTrue({"vehicle", "pedestrian", "bus", "cyclist", "static"} <= types, types)
        self.assertGreater(len(lengths), 20)
        self.assertGreater(len(lane_counts), 10)
        self.assertEqual(scored, {0, 1, 2})

    def test_vehicles_follow_lanes(self):
        segs = []
        for l in self.base.lanes:
            p = np.array(l.centerline)[:, :2]
            segs.append(np.stack([p[:-1], p[1:]], axis=1))
        segs = np.concatenate(segs)  # [S, 2, 2]
        a, b = segs[:, 0], segs[:, 1]
        ab = b - a
        den = np.maximum((ab * ab).sum(1), 1e-12)
        checked = 0
        for sc in self.scenarios:
            for t in sc.tracks:
                if t.object_type not in ("vehicle", "bus", "motorcyclist", "cyclist"):
                    continue
                pts = np.stack([t.x, t.y], axis=1)
                ap = pts[:, None, :] - a[None]
                u = np.clip((ap * ab[None]).sum(2) / den[None], 0.0, 1.0)
                d = np.linalg.norm(ap - u[..., None] * ab[None], axis=2).min(1)
                self.assertLess(d.max(), 0.6, f"{sc.scenario_id} track {t.track_id} leaves the lanes")
                for h, vx, vy in zip(t.heading, t.vx, t.vy):  # heading = direction of travel
                    if math.hypot(vx, vy) > 0.5:
                        self.assertAlmostEqual(math.atan2(vy, vx), h, places=9)
                checked += 1
        self.assertGreater(checked, 200)

    def test_refusals(self):
        out = os.path.join(self.tmp, "refused")
        self.assertEqual(synth("--map", self.map, "--count", "1", "--timesteps", "5:9", out).returncode, 2)
        self.assertEqual(synth("--map", self.map, "--count", "1", "--scored", "0:8", out).returncode, 2)
        bad = os.path.join(self.tmp, "bad.scenario")
        with open(bad, "w") as f:
            f.write("not a scenario\n")
        r = synth("--map", bad, "--count", "1", out)
        self.assertEqual(r.returncode, 1)
        self.assertIn("not a sharp-scenario version 1 file", r.stderr)


if __name__ == "__main__":
    unittest.main()
