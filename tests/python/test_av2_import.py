"""AV2 scenario importer (codegen/av2-import) against an independent reference.

Run from the repository root:
    /usr/bin/python3 -m unittest discover -s tests/python -p test_av2_import.py -v

Imports tests/data/av2/<id>/ (raw parquet + map JSON) into a sharp-scenario file
(docs/scenario_format.md), reads it back with tests/python/scenario_file.py and
compares it with tests/data/av2/<id>/scenario_world.json. Needs node and npm on
PATH; on a fresh clone the wrapper runs `npm ci` (npm registry access) once.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import scenario_file  # noqa: E402

SCENARIO_ID = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
DATA_DIR = os.path.join(ROOT, "tests", "data", "av2", SCENARIO_ID)
REFERENCE = os.path.join(DATA_DIR, "scenario_world.json")
MAP_NAME = f"log_map_archive_{SCENARIO_ID}.json"
PARQUET_NAME = f"scenario_{SCENARIO_ID}.parquet"
IMPORTER_DIR = os.path.join(ROOT, "codegen", "av2-import")
WRAPPER = os.path.join(IMPORTER_DIR, "av2-import")
TOL = 1e-6


def run_importer(*args, timeout=600):
    return subprocess.run(["bash", WRAPPER, *args], capture_output=True, text=True, timeout=timeout)


def log(msg):
    print(f"[test_av2_import] {msg}", file=sys.stderr, flush=True)


# numpy formulation of av2's interp_arc / compute_midpoint_line (chordal
# parameterisation, 3-d arc length), used to cross-check the importer's
# JavaScript port bit for bit on random boundaries.
def np_resample(t, pts):
    n = len(pts)
    u = np.linspace(0, 1, t)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    seg = seg / np.sum(seg)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    idx = np.digitize(u, bins=cum).astype(int)
    idx[(idx <= 0) | (u <= 0)] = 1
    idx[(idx >= n) | (u >= 1)] = n - 1
    s = (u - cum[idx - 1]) / seg[idx - 1]
    return pts[idx - 1] + (pts[idx] - pts[idx - 1]) * s[:, None]


def np_midline(left, right, t=20):
    return (np_resample(t, left) + np_resample(t, right)) / 2.0


class Av2Import(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if shutil.which("node") is None:
            raise RuntimeError("node (Node.js >= 18) is not on PATH; codegen/av2-import needs it")
        cls.tmp = tempfile.mkdtemp(prefix="sharp_av2_import_")
        cls.out = os.path.join(cls.tmp, f"{SCENARIO_ID}.scenario")
        fresh = not os.path.exists(os.path.join(IMPORTER_DIR, "node_modules", ".package-lock.json"))
        t0 = time.perf_counter()
        p = run_importer(DATA_DIR, cls.out)
        t1 = time.perf_counter()
        if p.returncode != 0:
            raise RuntimeError(f"av2-import failed (rc {p.returncode}):\n{p.stdout}\n{p.stderr}")
        cls.first_s = t1 - t0
        log(f"first run{' (with npm ci)' if fresh else ''}: {cls.first_s:.3f} s wall; {p.stderr.strip()}")
        cls.sc = scenario_file.read(cls.out)
        with open(REFERENCE) as fh:
            cls.ref = json.load(fh)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    # -- the converted scenario against the reference -------------------------

    def test_header(self):
        sc, ref = self.sc, self.ref
        self.assertEqual(sc.scenario_id, ref["scenario_id"])
        self.assertEqual(sc.city, ref["city_name"])
        self.assertEqual(sc.map_id, ref["map_id"])
        self.assertEqual(sc.num_timesteps, ref["num_timesteps"])
        self.assertEqual(sc.num_timesteps, 110)
        self.assertEqual(sc.num_history, ref["num_history_timesteps"])
        self.assertEqual(sc.num_history, 50)
        self.assertEqual(sc.timestep_s, ref["timestep_s"])
        self.assertEqual(sc.start_timestamp_ns, ref["start_timestamp_ns"])
        self.assertEqual(sc.end_timestamp_ns, ref["end_timestamp_ns"])
        self.assertEqual(sc.focal_track_id, "138951")
        self.assertEqual(sc.focal_track_id, ref["focal_track_id"])
        self.assertEqual(sc.scored_track_ids, ["139344"])
        self.assertEqual(sc.scored_track_ids, ref["scored_track_ids"])
        self.assertEqual(sc.av_track_id, ref["av_track_id"])

    def test_tracks(self):
        sc, ref = self.sc, self.ref
        self.assertEqual(len(sc.tracks), 58)
        self.assertEqual([t.track_id for t in sc.tracks], [t["track_id"] for t in ref["tracks"]])
        n_states = 0
        for t, r in zip(sc.tracks, ref["tracks"]):
            with self.subTest(track=t.track_id):
                self.assertEqual(t.object_type, r["object_type"])
                self.assertEqual(t.category, r["object_category"])
                self.assertEqual(scenario_file.CATEGORY_NAMES[t.category], r["category_name"])
                self.assertEqual(len(t.timesteps), r["num_states"])
                self.assertEqual(t.timesteps, r["timesteps"])
                self.assertEqual([ts < sc.num_history for ts in t.timesteps], r["observed"])
                for mine, key in ((t.x, "position_x"), (t.y, "position_y"), (t.heading, "heading"),
                                  (t.vx, "velocity_x"), (t.vy, "velocity_y")):
                    # float64 survives the text format exactly
                    self.assertEqual(mine, r[key], key)
                n_states += len(t.timesteps)
        self.assertEqual(n_states, 2434)
        focal = next(t for t in sc.tracks if t.track_id == "138951")
        self.assertEqual(focal.timesteps, list(range(110)))
        self.assertEqual(focal.category, 3)

    def test_integer_track_ids(self):
        ids = [t.int_id for t in self.sc.tracks]
        self.assertEqual(len(set(ids)), len(ids))
        by = {t.track_id: t.int_id for t in self.sc.tracks}
        self.assertEqual(by["AV"], 0)
        self.assertEqual(by["138951"], 138951)

    def test_lanes(self):
        sc, ref = self.sc, self.ref
        rl = ref["map"]["lane_segments"]
        self.assertEqual(len(sc.lanes), 71)
        self.assertEqual([lane.lane_id for lane in sc.lanes], [r["id"] for r in rl])
        worst, worst_lane, identical = 0.0, None, 0
        for lane, r in zip(sc.lanes, rl):
            self.assertEqual(lane.lane_type, r["lane_type"])
            self.assertEqual(lane.is_intersection, r["is_intersection"])
            self.assertEqual(len(lane.centerline), 20)
            mine = np.array(lane.centerline, dtype=np.float64)
            theirs = np.array(r["centerline"], dtype=np.float64)
            self.assertEqual(theirs.shape, (20, 3))
            dev = float(np.max(np.abs(mine - theirs)))
            identical += bool(np.array_equal(mine, theirs))
            if worst_lane is None or dev > worst:
                worst, worst_lane = dev, lane.lane_id
        log(f"centerlines: max |deviation| {worst:.3g} m (lane {worst_lane}); "
            f"{identical}/{len(sc.lanes)} lanes bit-identical to the reference")
        self.assertLessEqual(worst, TOL)
        self.assertEqual(identical, len(sc.lanes), "centerlines are expected to match bit for bit")

    def test_rerun_is_identical_and_timed(self):
        out2 = os.path.join(self.tmp, "again.scenario")
        t0 = time.perf_counter()
        p = run_importer(DATA_DIR, out2)
        dt = time.perf_counter() - t0
        self.assertEqual(p.returncode, 0, p.stderr)
        log(f"warm run: {dt:.3f} s wall; {p.stderr.strip()}")
        with open(self.out, "rb") as a, open(out2, "rb") as b:
            self.assertEqual(a.read(), b.read())

    # -- the centerline arithmetic against numpy ------------------------------

    def test_centerline_matches_numpy_on_random_boundaries(self):
        rng = np.random.default_rng(20240601)
        cases = []
        for k in range(400):
            def poly():
                n = int(rng.integers(2, 300 if k % 8 == 0 else 30))
                p = rng.uniform(-2000, 2000, 3) + np.cumsum(
                    rng.normal(0, rng.choice([0.05, 1.0, 20.0]), (n, 3)), axis=0)
                if k % 3 == 0:
                    p = np.round(p, 2)  # centimetre grid as in AV2 maps
                if k % 5 == 0 and n > 3:
                    p[n // 2] = p[n // 2 - 1]  # zero-length chord inside (never picked)
                return p
            cases.append((poly(), poly()))
        script = (
            "import { computeMidpointLine } from " + json.dumps("file://" + os.path.join(IMPORTER_DIR, "centerline.mjs")) + ";\n"
            "import fs from 'node:fs';\n"
            "const cases = JSON.parse(fs.readFileSync(0, 'utf8'));\n"
            "process.stdout.write(JSON.stringify(cases.map(([l, r]) => computeMidpointLine(l, r, 20))));\n")
        p = subprocess.run(["node", "--input-type=module", "-e", script], capture_output=True, text=True,
                           input=json.dumps([[l.tolist(), r.tolist()] for l, r in cases]), timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        got = json.loads(p.stdout)
        for i, ((left, right), g) in enumerate(zip(cases, got)):
            ref = np_midline(left, right)
            self.assertTrue(np.array_equal(ref, np.array(g)), f"case {i}: not bit-identical to numpy")

    # -- refusals ---------------------------------------------------------------

    def scenario_dir(self, edit_map=None, map_text=None, parquet_bytes=None):
        d = tempfile.mkdtemp(dir=self.tmp)
        if parquet_bytes is None:
            shutil.copy(os.path.join(DATA_DIR, PARQUET_NAME), d)
        else:
            with open(os.path.join(d, PARQUET_NAME), "wb") as fh:
                fh.write(parquet_bytes)
        if map_text is None:
            with open(os.path.join(DATA_DIR, MAP_NAME)) as fh:
                m = json.load(fh)
            if edit_map:
                edit_map(m)
            map_text = json.dumps(m)
        with open(os.path.join(d, MAP_NAME), "w") as fh:
            fh.write(map_text)
        return d

    def assert_refused(self, args, *needles, rc=1):
        out = os.path.join(self.tmp, "refused.scenario")
        if os.path.exists(out):
            os.unlink(out)
        p = run_importer(*args, out) if args else run_importer()
        self.assertEqual(p.returncode, rc, f"stdout: {p.stdout}\nstderr: {p.stderr}")
        for n in needles:
            self.assertIn(n, p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        self.assertNotIn("    at ", p.stderr)  # no JavaScript stack trace
        self.assertFalse(os.path.exists(out), "no output may be left behind")
        self.assertEqual([f for f in os.listdir(self.tmp) if ".tmp-" in f], [])
        return p.stderr

    def test_refuses_degenerate_boundaries(self):
        def lane(m):
            return m["lane_segments"]["205119120"]

        def dup_first(m):
            b = lane(m)["left_lane_boundary"]
            b.insert(0, dict(b[0]))

        def dup_last(m):
            b = lane(m)["right_lane_boundary"]
            b.append(dict(b[-1]))

        def single(m):
            lane(m)["left_lane_boundary"] = lane(m)["left_lane_boundary"][:1]

        def zero_len(m):
            b = lane(m)["right_lane_boundary"]
            lane(m)["right_lane_boundary"] = [dict(b[0]), dict(b[0]), dict(b[0])]

        for edit, needle in ((dup_first, "starts with a zero-length segment"),
                             (dup_last, "ends with a zero-length segment"),
                             (single, "pivot arc"), (zero_len, "zero (or non-finite) length")):
            with self.subTest(edit.__name__):
                err = self.assert_refused((self.scenario_dir(edit),), "lane 205119120", needle)
                self.assertIn("av2-import: error:", err)

    def test_refuses_malformed_input(self):
        with open(os.path.join(DATA_DIR, PARQUET_NAME), "rb") as fh:
            pq = fh.read()

        def bad_type(m):
            m["lane_segments"]["205119120"]["lane_type"] = "TRAM"

        def bad_point(m):
            m["lane_segments"]["205119120"]["left_lane_boundary"][0]["x"] = "1.0"

        def no_lanes(m):
            del m["lane_segments"]

        self.assert_refused((), rc=2)
        self.assert_refused((os.path.join(self.tmp, "no-such-dir"),), "cannot read scenario directory")
        empty = tempfile.mkdtemp(dir=self.tmp)
        self.assert_refused((empty,), "expected exactly one scenario_<id>.parquet")
        self.assert_refused((self.scenario_dir(parquet_bytes=pq[: len(pq) // 2]),), "not a readable Parquet file")
        self.assert_refused((self.scenario_dir(parquet_bytes=b"not parquet"),), "not a readable Parquet file")
        self.assert_refused((self.scenario_dir(map_text="{not json"),), "not valid JSON")
        self.assert_refused((self.scenario_dir(bad_type),), "unknown lane_type")
        self.assert_refused((self.scenario_dir(bad_point),), "must be finite numbers")
        self.assert_refused((self.scenario_dir(no_lanes),), "lane_segments missing")

    def test_refuses_inconsistent_rows(self):
        # The parquet rows, edited in memory, through the importer's own validation.
        edits = {
            "null": ("r[5].position_x = null", "position_x is null"),
            "nan": ("r[5].heading = NaN", "heading is not finite"),
            "duplicate state": ("r.push({ ...r[0] })", "a second state at timestep 0"),
            "observed flag": ("r[0].observed = false", "observed=false"),
            "object type": ("r[0].object_type = 'car'", "unknown object_type \"car\""),
            "type change": ("r[1].object_type = 'bus'", "differ from the track's earlier rows"),
            "category": ("r[0].object_category = 7n", "object_category 7 is not 0..3"),
            "timestep": ("r[0].timestep = 110n", "timestep 110 outside 0..109"),
            "constant column": ("r[3].city = 'pittsburgh'", "city differs from row 0"),
            "no focal": ("r = r.filter(x => x.track_id !== '138951')", "focal track 138951 has no states"),
            "focal category": ("r.forEach(x => { if (x.track_id === '138951') x.object_category = 1n })",
                               "focal track 138951 has category 1"),
            "id collision": ("r.forEach(x => { if (x.track_id === '138902') x.track_id = '0' })",
                             "map to the same integer id 0"),
            "bad id": ("r.forEach(x => { if (x.track_id === '138902') x.track_id = '0138902' })",
                       "neither \"AV\" nor a decimal integer"),
        }
        url = "file://" + os.path.join(IMPORTER_DIR, "av2_import.mjs")
        script = (
            f"import {{ readRows, buildScenario, ImportError }} from {json.dumps(url)};\n"
            f"const rows = await readRows({json.dumps(os.path.join(DATA_DIR, PARQUET_NAME))});\n"
            "const out = {};\n"
            + "".join(
                f"{{ let r = structuredClone(rows); {code};\n"
                f"  try {{ buildScenario(r, 'f', {json.dumps(SCENARIO_ID)}); out[{json.dumps(name)}] = 'accepted' }}\n"
                f"  catch (e) {{ if (!(e instanceof ImportError)) throw e; out[{json.dumps(name)}] = e.message }} }}\n"
                for name, (code, _) in edits.items())
            + "process.stdout.write(JSON.stringify(out));\n")
        p = subprocess.run(["node", "--input-type=module", "-e", script], capture_output=True, text=True,
                           cwd=IMPORTER_DIR, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        got = json.loads(p.stdout)
        for name, (_, needle) in edits.items():
            with self.subTest(name):
                self.assertIn(needle, got[name])

    # -- the reader ----------------------------------------------------------------

    def test_reader_rejects_malformed_files(self):
        with open(self.out) as fh:
            text = fh.read()
        lines = text.split("\n")
        bad = {
            "truncated": text[: len(text) // 2],
            "no end": "\n".join(lines[:-2]) + "\n",
            "version": text.replace("sharp-scenario 1", "sharp-scenario 2", 1),
            "nan": text.replace(lines[15].split(" ")[1], "nan", 1),
            "tab": text.replace(" ", "\t", 1),
            "trailing": text + "extra\n",
        }
        for name, t in bad.items():
            with self.subTest(name):
                with self.assertRaises(scenario_file.ScenarioFormatError):
                    scenario_file.parse(t, name)


if __name__ == "__main__":
    unittest.main()
