"""sharp_eval (examples/sharp_eval.cpp, docs/fleet_replay.md): run / merge / check over 200
synthetic scenarios (codegen/sharp-synth-scenarios on the real AV2 map), sharded locally.

- the manifest, its step file and the metric tables are the same bytes for 1, 2 and 3 shards
  (shards run side by side with xargs -P / GNU parallel) and across two runs, whatever the
  order of the record directories given to merge;
- `check` passes on an identical run and, for a scenario changed at frame 15 (the window of
  t = 2 s), names it, its first differing step (t=2, not t=1) and target; it lists missing
  and new records too;
- the records' engine hashes are sharp_replay's `hash:` lines (SA and --multi-agent) and their
  SA metrics sharp_replay's printed values;
- timing stays out of the identity (no times in manifest/metrics, timing.md has them);
- `codegen/av2-import --all` imports a directory of AV2 scenario directories in one call.
Needs the ctest fixture blobs (rt_seed1.bin, rt_ma_seed4.bin in $SHARP_TESTDATA) and a build
with sharp_eval and sharp_replay ($SHARP_BUILD_DIR).
"""
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import replay_fixtures as fx  # noqa: E402

EVAL = os.path.join(fx.BUILD, "examples", "sharp_eval")
SYNTH = os.path.join(fx.ROOT, "codegen", "sharp-synth-scenarios")
LOCAL = os.path.join(fx.ROOT, "examples", "fleet", "eval_local.sh")
COUNT = 200
# Cheap scenarios: 2.1-2.5 s (prediction times 1 and 2 s), 1-3 other tracks, 0-1 scored, maps cropped to
# 10-25 m around the focal track (the step cost grows with the lanes).
SYNTH_ARGS = ["--count", str(COUNT), "--seed", "13", "--timesteps", "21:25", "--tracks", "1:3", "--scored",
              "0:1", "--crop", "10:25"]
IDENTITY = ("manifest.txt", "manifest.steps.txt", "metrics.md", "metrics.json")


def log(msg):
    print(f"[test_sharp_eval] {msg}", file=sys.stderr, flush=True)


def read(path):
    with open(path, "rb") as f:
        return f.read()


class SharpEval(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        t0 = time.perf_counter()
        data = os.environ.get("SHARP_TESTDATA", "")
        cls.sa = os.path.join(data, "rt_seed1.bin")
        cls.ma = os.path.join(data, "rt_ma_seed4.bin")
        for p in (cls.sa, cls.ma, EVAL, fx.REPLAY):
            if not os.path.exists(p):
                raise RuntimeError(f"{p} missing: build sharp_eval/sharp_replay and run the make_test_blobs fixture")
        cls.tmp = tempfile.mkdtemp(prefix="sharp_eval_")
        cls.map = os.path.join(cls.tmp, "av2.scenario")
        fx.import_scenario(cls.map)
        cls.scen = os.path.join(cls.tmp, "scenarios")
        subprocess.run([sys.executable, SYNTH, "--map", cls.map, *SYNTH_ARGS, "--quiet", cls.scen], check=True)
        cls.files = sorted(glob.glob(os.path.join(cls.scen, "*.scenario")))
        t1 = time.perf_counter()
        cls.script_merges = []
        # Run 1: one process; run 2: again; then 2 and 3 shards side by side.
        cls.runs = {"1": cls.run_shards(1, "r1"), "1b": cls.run_shards(1, "r1b"),
                    "2": cls.run_shards(2, "r2", tool="xargs"), "3": cls.run_shards(3, "r3", tool="parallel")}
        t2 = time.perf_counter()
        cls.merged = {k: cls.merge(k, dirs) for k, dirs in cls.runs.items()}
        cls.merged["3-reversed"] = cls.merge("3-reversed", list(reversed(cls.runs["3"])))
        t3 = time.perf_counter()
        log(f"{COUNT} scenarios generated in {t1 - t0:.1f} s; 4 evaluations (1, 1, 2, 3 shards; SA + MA) in "
            f"{t2 - t1:.1f} s; 5 merges in {t3 - t2:.1f} s")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def eval_cmd(cls, out, shard, inputs):
        return [EVAL, "run", "--weights", cls.sa, "--weights", cls.ma, "--out", out, "--shard", shard, "--quiet",
                *inputs]

    @classmethod
    def run_shards(cls, n, name, tool="xargs"):
        """n shards: one process into name/, or examples/fleet/eval_local.sh (GNU parallel / xargs -P, at most 2 at a
        time: the CI machine has 2 cores) into name/records/shard_<i>/."""
        if n == 1:
            d = os.path.join(cls.tmp, name)
            subprocess.run(cls.eval_cmd(d, "0/1", [cls.scen]), check=True, capture_output=True, timeout=900)
            return [d]
        if tool == "parallel" and shutil.which("parallel") is None:
            log("GNU parallel not installed: xargs -P instead")
            tool = "xargs"
        out = os.path.join(cls.tmp, name)
        r = subprocess.run([LOCAL, "--out", out, "--shards", str(n), "-j", "2", "--eval", EVAL, "--tool", tool, "--",
                            "--weights", cls.sa, "--weights", cls.ma, "--quiet", cls.scen],
                           capture_output=True, text=True, timeout=900)
        if r.returncode != 0:
            raise AssertionError(f"eval_local.sh ({tool}) failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
        for f in IDENTITY:  # the script's own merge
            assert os.path.exists(os.path.join(out, "merged", f)), f
        cls.script_merges.append(os.path.join(out, "merged"))
        return [os.path.join(out, "records", f"shard_{i}") for i in range(n)]

    @classmethod
    def merge(cls, name, dirs):
        out = os.path.join(cls.tmp, "m_" + name)
        r = subprocess.run([EVAL, "merge", "--out", out, *dirs], capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            raise AssertionError(f"merge failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
        return out

    def check(self, manifest, *dirs):
        return subprocess.run([EVAL, "check", manifest, *dirs], capture_output=True, text=True, timeout=300)

    def manifest_lines(self, merged):
        with open(os.path.join(merged, "manifest.txt")) as f:
            return [l.split() for l in f.read().splitlines() if not l.startswith("#")]

    # ---------------------------------------------------------------- identity
    def test_manifest_identical_for_1_2_3_shards_and_two_runs(self):
        ref = self.merged["1"]
        lines = self.manifest_lines(ref)
        self.assertEqual(len(lines), COUNT)
        self.assertEqual([l[0] for l in lines], sorted(l[0] for l in lines))
        for l in lines:
            self.assertRegex(l[1], r"^[0-9a-f]{16}$")
            self.assertRegex(l[2], r"^[0-9a-f]{16}$")
        self.assertEqual(len({l[1] for l in lines}), COUNT, "every scenario has its own SA hash")
        merges = list(self.merged.items()) + [(f"eval_local.sh {i}", m) for i, m in enumerate(self.script_merges)]
        self.assertEqual(len(merges), 7)
        for k, m in merges:
            for f in IDENTITY:
                self.assertEqual(read(os.path.join(ref, f)), read(os.path.join(m, f)), f"{f}: run {k} differs")

    def test_shards_partition_the_list(self):
        for n in ("2", "3"):
            sets = [set(os.listdir(d)) for d in self.runs[n]]
            self.assertEqual(sum(map(len, sets)), COUNT)
            self.assertEqual(set().union(*sets), set(os.listdir(self.runs["1"][0])))
            sizes = sorted(map(len, sets))
            self.assertLessEqual(sizes[-1] - sizes[0], 1, "k mod N split: balanced")
        # Shard i of N holds the sorted list's entries i, i+N, ... (the documented stable split).
        names = [os.path.basename(f)[:-len(".scenario")] + ".json" for f in self.files]
        self.assertEqual(sorted(os.listdir(self.runs["3"][1])), names[1::3])

    def test_check_passes_on_an_identical_run(self):
        r = self.check(os.path.join(self.merged["1"], "manifest.txt"), *self.runs["3"])
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("0 changed, 0 missing, 0 new: identical bits", r.stdout)

    def test_check_names_the_changed_scenario_step_and_target(self):
        victim = self.files[37]
        sid = os.path.basename(victim)[:-len(".scenario")]
        # Move the focal track's state at frame 15 (window of t = 2 s) by 0.5 m.
        lines = read(victim).decode().split("\n")
        focal = next(l.split()[1] for l in lines if l.startswith("focal_track "))
        i = next(k for k, l in enumerate(lines) if l.startswith(f"track {focal} "))
        j = next(k for k in range(i + 1, len(lines)) if lines[k].startswith("15 "))
        f = lines[j].split(" ")
        f[1] = repr(float(f[1]) + 0.5)
        lines[j] = " ".join(f)
        changed_dir = os.path.join(self.tmp, "changed_scen")
        os.makedirs(changed_dir, exist_ok=True)
        with open(os.path.join(changed_dir, os.path.basename(victim)), "w") as fh:
            fh.write("\n".join(lines))
        # The run under test: every record of run 1 but the victim's, plus the victim re-evaluated.
        rec = os.path.join(self.tmp, "changed_rec")
        shutil.copytree(self.runs["1"][0], rec)
        os.remove(os.path.join(rec, sid + ".json"))
        subprocess.run(self.eval_cmd(rec, "0/1", [changed_dir]), check=True, capture_output=True, timeout=300)
        manifest = os.path.join(self.merged["1"], "manifest.txt")
        r = self.check(manifest, rec)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        changed = [l for l in r.stdout.splitlines() if l.startswith("CHANGED ")]
        self.assertEqual(len(changed), 1, r.stdout)
        self.assertTrue(changed[0].startswith(f"CHANGED {sid}:"), changed[0])
        self.assertIn(f"first difference: sa step t=2 s: target {focal} (focal, kOk): outputs differ", changed[0])
        self.assertIn("1 changed, 0 missing, 0 new: DIFFERENT", r.stdout)
        # Missing and new records.
        os.remove(os.path.join(rec, sid + ".json"))
        extra = os.path.join(self.tmp, "extra_rec")
        subprocess.run(self.eval_cmd(extra, "0/1", [self.map]), check=True, capture_output=True, timeout=300)
        r = self.check(manifest, rec, extra)
        self.assertEqual(r.returncode, 1)
        self.assertIn(f"MISSING {sid}:", r.stdout)
        self.assertIn("NEW 0a1e6f0a-1817-4a98-b02e-db8c9327d151:", r.stdout)
        self.assertIn("0 changed, 1 missing, 1 new: DIFFERENT", r.stdout)

    def test_check_without_step_file_still_names_the_scenario(self):
        d = os.path.join(self.tmp, "bare_manifest")
        os.makedirs(d, exist_ok=True)
        shutil.copy(os.path.join(self.merged["1"], "manifest.txt"), d)
        r = self.check(os.path.join(d, "manifest.txt"), *self.runs["2"])
        self.assertEqual(r.returncode, 0, r.stdout)
        self.assertIn("no step detail", r.stdout)

    # ---------------------------------------------------------------- same bits as sharp_replay
    def test_hashes_and_metrics_equal_sharp_replay(self):
        rec_dir = self.runs["1"][0]
        for path in (self.files[0], self.files[101], self.files[199]):
            sid = os.path.basename(path)[:-len(".scenario")]
            with open(os.path.join(rec_dir, sid + ".json")) as f:
                rec = json.load(f)
            sa = subprocess.run([fx.REPLAY, path, "--weights", self.sa], capture_output=True, text=True, timeout=300)
            ma = subprocess.run([fx.REPLAY, path, "--weights", self.ma, "--multi-agent"], capture_output=True,
                                text=True, timeout=300)
            self.assertEqual(sa.stdout.splitlines()[-1], "hash: " + rec["sa"]["hash"], sid)
            self.assertEqual(ma.stdout.splitlines()[-1], "hash: " + rec["ma"]["hash"], sid)
            # Per-target metric lines: "  focal  <id> kOk ... | H  20 | minADE1   6.077 minFDE1 ...".
            printed = re.findall(r"^  (?:focal|scored) +(\d+) .*\| H +(\d+) \| minADE1 +([\d.]+) minFDE1 +([\d.]+) "
                                 r"minADE6 +([\d.]+) minFDE6 +([\d.]+) MR1 (\d) MR6 (\d) brier-minFDE6 +([\d.]+)$",
                                 sa.stdout, re.M)
            ours = [t for s in rec["sa"]["steps"] for t in s["targets"] if "horizon" in t]
            self.assertEqual(len(printed), len(ours), sid)
            for p, t in zip(printed, ours):
                self.assertEqual(int(p[0]), t["id"])
                self.assertEqual(int(p[1]), t["horizon"])
                for v, k in zip(p[2:6], ("minADE1", "minFDE1", "minADE6", "minFDE6")):
                    self.assertEqual(v, f"{t[k]:.3f}", (sid, k))
                self.assertEqual((int(p[6]), int(p[7])), (t["MR1"], t["MR6"]))
                self.assertEqual(p[8], f"{t['brierMinFDE6']:.3f}")

    def test_records_vary_and_metrics_tables_cover_both_engines(self):
        with open(os.path.join(self.merged["1"], "metrics.json")) as f:
            m = json.load(f)
        self.assertEqual(m["scenarios"], COUNT)
        self.assertEqual(m["errors"], 0)
        self.assertEqual([r["t"] for r in m["sa"]["per_time"]], [1, 2])
        self.assertEqual(m["sa"]["steps"], 2 * COUNT)
        # Synthetic tracks appear late / leave: some targets are not in (or not observed in) a window.
        self.assertGreater(sum(v for k, v in m["sa"]["target_statuses"].items() if k != "kOk"), 0)
        self.assertGreater(m["sa"]["all"]["predictions"], COUNT)
        self.assertEqual([r["t"] for r in m["ma"]["per_time"]], [1, 2])
        # One official scene per scenario with an accepted MA step (a scored track far from every lane of a
        # small crop makes the engine refuse the whole MA step: kSceneNoLanes).
        with_ma = 0
        for f in glob.glob(os.path.join(self.runs["1"][0], "*.json")):
            with open(f) as fh:
                with_ma += any("metrics" in st for st in json.load(fh)["ma"]["steps"])
        self.assertEqual(m["ma"]["official_last_step"]["scenes"], with_ma)
        self.assertGreater(with_ma, COUNT * 9 // 10)
        self.assertEqual(sum(m["ma"]["step_statuses"].values()), 2 * COUNT)
        # Two actorMR aggregates, named apart; pooled = missed / agents.
        last = m["ma"]["official_last_step"]
        self.assertAlmostEqual(last["actorMR_pooled"], last["missed"] / last["agents"], places=12)
        self.assertIn("actorMR_scene_mean", last)
        md = read(os.path.join(self.merged["1"], "metrics.md")).decode()
        self.assertIn("| t (s) | predictions | minADE1 | minFDE1 | MR1 | minADE6 | minFDE6 | MR6 | brier-minFDE6 |", md)
        self.assertIn("actorMR pooled | actorMR scene mean", md)

    def test_timing_is_kept_out_of_the_identity(self):
        ref = self.merged["1"]
        for f in IDENTITY:
            self.assertNotRegex(read(os.path.join(ref, f)).decode(), r"_ms|\bms\b|elapsed", f)
        t = read(os.path.join(ref, "timing.md")).decode()
        self.assertIn("WorldEngine::Step", t)
        with open(os.path.join(ref, "timing.json")) as f:
            tj = json.load(f)
        self.assertEqual(tj["scenario_ms"]["n"], COUNT)
        self.assertEqual(tj["sa_step_ms"]["n"], 2 * COUNT)
        self.assertGreater(tj["sa_step_ms"]["total"], 0.0)
        with open(os.path.join(self.runs["1"][0], os.path.basename(self.files[5])[:-9] + ".json")) as f:
            rec = json.load(f)
        self.assertEqual(rec["timing"]["sa_step_ms"]["steps"], 2)
        self.assertEqual(len(rec["timing"]["ma_steps_ms"]), 2)
        # The two single-process runs took different times yet merged to the same bytes (checked above).
        self.assertNotEqual(read(os.path.join(self.merged["1"], "timing.json")),
                            read(os.path.join(self.merged["1b"], "timing.json")))

    # ---------------------------------------------------------------- CLI
    def test_progress_line_and_list_file(self):
        lst = os.path.join(self.tmp, "list.txt")
        with open(lst, "w") as f:
            f.write("\n".join(self.files[:3]) + "\n")
        out = os.path.join(self.tmp, "progress_rec")
        r = subprocess.run([EVAL, "run", "--weights", self.sa, "--out", out, "--progress", "@" + lst],
                           capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        prog = [l for l in r.stderr.splitlines() if "scenarios," in l]
        self.assertEqual(len(prog), 3, r.stderr)
        self.assertRegex(prog[-1], r"shard 0/1: 3/3 scenarios, [\d.]+/s, \d+ s elapsed, 0 s left")
        self.assertIn("run: shard 0/1: 3 of 3 scenarios", r.stdout)
        self.assertEqual(len(os.listdir(out)), 3)
        with open(os.path.join(out, os.listdir(out)[0])) as f:
            self.assertIsNone(json.load(f)["ma"], "no MA blob, no MA part")

    def test_usage_errors(self):
        cases = [[], ["frobnicate"], ["run", "--out", "x", self.files[0]],
                 ["run", "--weights", self.sa, "--out", "x", "--shard", "3/3", self.files[0]],
                 ["run", "--weights", self.sa, "--out", "x", "--shard", "1", self.files[0]],
                 ["run", "--weights", self.sa, "--weights", self.sa, "--out", os.path.join(self.tmp, "u"),
                  self.files[0]],
                 ["merge", self.runs["1"][0]], ["check", "only_manifest"]]
        for c in cases:
            r = subprocess.run([EVAL, *c], capture_output=True, text=True, timeout=60)
            self.assertEqual(r.returncode, 2, (c, r.stdout, r.stderr))
            self.assertTrue(r.stderr.startswith("sharp_eval"), (c, r.stderr))
        r = self.check(os.path.join(self.tmp, "no_such_manifest.txt"), self.runs["1"][0])
        self.assertEqual(r.returncode, 2)

    def test_unreadable_scenario_gives_an_error_record(self):
        d = os.path.join(self.tmp, "bad_scen")
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "broken.scenario"), "w") as f:
            f.write("sharp-scenario 1\nscenario_id broken\n")
        out = os.path.join(self.tmp, "bad_rec")
        r = subprocess.run(self.eval_cmd(out, "0/1", [d, self.files[0]]), capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 1)
        self.assertIn("broken.scenario", r.stderr)
        m = os.path.join(self.tmp, "bad_merge")
        r = subprocess.run([EVAL, "merge", "--out", m, out], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 1, "merge reports the errors")
        self.assertIn("broken error error", read(os.path.join(m, "manifest.txt")).decode())

    # ---------------------------------------------------------------- av2-import --all
    def test_av2_import_directory_in_one_call(self):
        split = os.path.join(self.tmp, "split")
        os.makedirs(os.path.join(split, "b_no_map"))
        os.makedirs(os.path.join(split, "c_not_a_scenario"))
        shutil.copytree(fx.SCENARIO_DIR, os.path.join(split, "a"))
        for f in os.listdir(fx.SCENARIO_DIR):
            if f.endswith(".parquet"):
                shutil.copy(os.path.join(fx.SCENARIO_DIR, f), os.path.join(split, "b_no_map"))
        out = os.path.join(self.tmp, "imported")
        r = subprocess.run([fx.IMPORTER, "--all", split, out], capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("b_no_map: expected exactly one log_map_archive_<id>.json", r.stderr)
        self.assertIn("wrote 1 scenarios", r.stderr)
        self.assertIn("refused 1 (2 scenario directories", r.stderr)
        self.assertEqual(os.listdir(out), ["0a1e6f0a-1817-4a98-b02e-db8c9327d151.scenario"])
        self.assertEqual(read(os.path.join(out, os.listdir(out)[0])), read(self.map), "same bytes as one import")
        shutil.rmtree(os.path.join(split, "b_no_map"))
        r = subprocess.run([fx.IMPORTER, "--all", split, out], capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        r = subprocess.run([fx.IMPORTER, "--all", split], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2)


if __name__ == "__main__":
    unittest.main()
