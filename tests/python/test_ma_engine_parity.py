"""Parity of the C++ multi-agent engine with the PyTorch MA reference.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_ma_engine_parity.py -v

The MA parity stream of tests/python/parity_streams_ma.py (8 steps of one
scene with 4-5 rows: a standing row agent, a row agent entering late, one
leaving, context agents entering and leaving, a 2 s gap) runs through the
reference (`ma_step`, memories per track id) and through
`$SHARP_BUILD_DIR/examples/sharp_tensor_replay --multi-agent` on the converted
random MA checkpoint (seed 4, the rt_ma_seed4 fixture). Each row's stream is
the one rows.json gives it; streams of new rows and of rows that left are
reset (row_streams.npy / reset_streams.npy in the step directories). Every
step must satisfy
    world trajectories  max |d world_y_hat| <= 1e-3 m,
    world probabilities max |d softmax(world_pi)| <= 1e-4,
    row outputs         max |d y_hat| <= 1e-3 m, max |d softmax(pi)| <= 1e-4.
The consistency module's per-block trace (--dump-blocks) is compared with the
reference intermediates at every step, so a failure names the block; the
standing decisions must agree exactly. Replaying twice gives identical hashes.

A random checkpoint predicts far-away endpoints, so no row counts as standing.
The second case (`StandingRowsParityTest`) scales the last layers of the SA
decoder / relay heads and of the consistency module's loc head (weights and
bias, so step 0's endpoints scale exactly) such that at the first step some
rows are standing and some are not, by both tests (SA endpoints: type token 2;
the module's own endpoints: left out of the score pool); the stream's
standing_margin_m (distance of every tested norm from 1 m) must exceed 1e-3 m.

`OfficialGoldenParityTest` runs the engine on the inputs of the official MA
goldens (tests/data/official_golden_ma: the official validation_step on one
4-row scene over 8 steps, seeds 4 biased / 11 unbiased) and compares with the
official outputs and consistency-module hooks, with the same tolerances.
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import parity_streams_ma as PSM  # noqa: E402
from sharp_codegen.reference.multi_agent import load_ma_checkpoint  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.environ.get("SHARP_BUILD_DIR", os.path.join(ROOT, "build"))
REPLAY = os.path.join(BUILD, "examples", "sharp_tensor_replay")

TOL_Y = 1e-3        # metres
TOL_PROB = 1e-4     # softmax
TOL_BLOCK = 1e-4    # relative to max(1, max |reference|) of the block

STEP_LINE = re.compile(r"^step (\d+): .* status (\S+) fnv1a64 ([0-9a-f]{16})", re.M)


def _softmax(x, axis=-1):
    x = np.asarray(x, np.float64)
    e = np.exp(x - x.max(axis=axis, keepdims=True))
    return e / e.sum(axis=axis, keepdims=True)


def _ma_checkpoint(tmp):
    """(ckpt, blob) of the random MA checkpoint of seed 4: the fixture's, else made in tmp."""
    d = os.environ.get("SHARP_TESTDATA")
    if d and all(os.path.exists(os.path.join(d, "rt_ma_seed4" + e)) for e in (".ckpt", ".bin")):
        return os.path.join(d, "rt_ma_seed4.ckpt"), os.path.join(d, "rt_ma_seed4.bin")
    ckpt, blob = os.path.join(tmp, "rt_ma_seed4.ckpt"), os.path.join(tmp, "rt_ma_seed4.bin")
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--multi-agent",
                    "--seed", "4", ckpt], check=True, capture_output=True)
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob, "--quiet"],
                   check=True, capture_output=True)
    return ckpt, blob


def _max_rel(a, ref):
    a, ref = np.asarray(a, np.float64), np.asarray(ref, np.float64)
    if ref.size == 0:
        return 0.0
    return float(np.abs(a - ref).max() / max(1.0, float(np.abs(ref).max())))


def _scaled(sd, keys, scale):
    sd = dict(sd)
    for k in keys:
        for suffix in (".weight", ".bias"):
            sd[k + suffix] = sd[k + suffix] * scale
    return sd


def _split_scale(norms):
    """A scale that puts about half of `norms` (> 0) below 1 and the rest above, with the widest ratio gap."""
    v = np.sort(np.asarray(norms, np.float64))
    if v.size < 2:
        return 1.0 / (2.0 * v[0])
    gaps = v[1:] / v[:-1]
    i = int(np.argmax(gaps))
    return 2.0 / (v[i] + v[i + 1])


SA_LAST = ("model.decoder.loc.2", "model.stream_loc.4")
CONSISTENCY_LAST = ("consitency_module.loc.4",)


class _ParityBase:
    """Writes the MA stream with the reference outputs of `checkpoint()` and replays it."""

    @classmethod
    def checkpoint(cls, tmp):
        raise NotImplementedError

    @classmethod
    def setUpClass(cls):
        if not os.path.exists(REPLAY):
            raise unittest.SkipTest(f"{REPLAY} not built")
        torch.set_num_threads(1)
        cls.tmp = tempfile.mkdtemp(prefix="sharp_ma_parity_")
        ckpt, cls.blob = cls.checkpoint(cls.tmp)
        cls.ma = load_ma_checkpoint(ckpt)
        cls.stream = PSM.build_ma_stream()
        cls.root = os.path.join(cls.tmp, "stream")
        cls.meta = PSM.write_parity_stream(cls.root, cls.ma, cls.stream)
        cls.inter = PSM.run_reference(cls.ma, cls.stream, intermediates=True)
        cls.step_dirs = []
        for step in cls.meta["steps"]:
            d = os.path.join(cls.root, step["dir"])
            rows = step["rows"]
            np.save(os.path.join(d, "row_streams.npy"), np.array([r["stream"] for r in rows], np.int64))
            reset = sorted(set(step["dropped"]) | {r["stream"] for r in rows if r["new"]})
            np.save(os.path.join(d, "reset_streams.npy"), np.array(reset, np.int64))
            cls.step_dirs.append(d)
        cls.out = os.path.join(cls.tmp, "out")
        cls.run1 = cls._replay(cls.out, dump=True)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def _replay(cls, out, dump=False):
        cmd = [REPLAY, "--multi-agent", "--weights", cls.blob, "--out", out] + (["--dump-blocks"] if dump else [])
        r = subprocess.run(cmd + cls.step_dirs, capture_output=True, text=True)
        if r.returncode != 0:
            raise AssertionError(f"sharp_tensor_replay failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
        return r.stdout

    def _load(self, i, name):
        return np.load(os.path.join(self.out, f"step_{i}", name + ".npy"))

    def _ref(self, i, name):
        return np.load(os.path.join(self.root, self.meta["steps"][i]["ref"], name + ".npy"))

    def test_stream_covers_the_cases(self):
        self.assertGreater(self.meta["standing_margin_m"], 1e-3, "a standing decision is within 1 mm of 1 m")
        steps = self.meta["steps"]
        self.assertGreaterEqual(len(steps), 6)
        counts = [len(s["rows"]) for s in steps]
        self.assertGreaterEqual(min(counts), 3)
        self.assertLessEqual(max(counts), 8)
        self.assertTrue(any(r["new"] for s in steps[1:] for r in s["rows"]), "no late row")
        self.assertTrue(any(s["dropped"] for s in steps), "no row leaving")
        gaps = np.diff([s["timestamp"] for s in steps])
        self.assertTrue(np.any(np.isclose(gaps, 2.0)), f"no 2 s gap: {gaps}")
        # Context agents entering and leaving: the reference agent's neighbour ids change.
        ids = [set(np.load(os.path.join(d, "agent_ids.npy"))[0].tolist()) - {0} for d in self.step_dirs]
        self.assertTrue(any(ids[i] - ids[i - 1] for i in range(1, len(ids))), "no context agent entering")
        self.assertTrue(any(ids[i - 1] - ids[i] for i in range(1, len(ids))), "no context agent leaving")

    def test_outputs_match_the_reference(self):
        worst = {"world_y": 0.0, "world_p": 0.0, "row_y": 0.0, "row_p": 0.0, "world_x_mode": 0.0}
        for i, step in enumerate(self.meta["steps"]):
            R = len(step["rows"])
            with self.subTest(step=i):
                y, ry = self._load(i, "y_hat"), self._ref(i, "y_hat")
                self.assertEqual(y.shape, ry.shape)
                self.assertEqual(y.shape[0], R)
                d_row_y = float(np.abs(y[..., :2] - ry[..., :2]).max())
                d_row_p = float(np.abs(_softmax(self._load(i, "pi")) - _softmax(self._ref(i, "pi"))).max())
                wy, rwy = self._load(i, "world_y_hat"), self._ref(i, "world_y_hat")
                self.assertEqual(wy.shape, rwy.shape)
                d_world_y = float(np.abs(wy - rwy).max())
                d_world_p = float(np.abs(_softmax(self._load(i, "world_pi")) - _softmax(self._ref(i, "world_pi"))).max())
                d_xm = _max_rel(self._load(i, "world_x_mode"), self._ref(i, "world_x_mode"))
                for k, v in (("world_y", d_world_y), ("world_p", d_world_p), ("row_y", d_row_y), ("row_p", d_row_p),
                             ("world_x_mode", d_xm)):
                    worst[k] = max(worst[k], v)
                self.assertLessEqual(d_world_y, TOL_Y)
                self.assertLessEqual(d_world_p, TOL_PROB)
                self.assertLessEqual(d_row_y, TOL_Y)
                self.assertLessEqual(d_row_p, TOL_PROB)
                self.assertLessEqual(d_xm, TOL_BLOCK)
        print(f"\nMA parity over {len(self.meta['steps'])} steps: max |d world_y_hat| {worst['world_y']:.3g} m, "
              f"max |d world prob| {worst['world_p']:.3g}, max |d row y_hat| {worst['row_y']:.3g} m, "
              f"max |d row prob| {worst['row_p']:.3g}, world_x_mode rel {worst['world_x_mode']:.3g}")

    def test_consistency_blocks_match_the_reference(self):
        worst = {}
        for i, out in enumerate(self.inter):
            inter = out["world"]["inter"]
            blocks = os.path.join(self.out, f"step_{i}", "blocks", "consistency")
            load = lambda n: np.load(os.path.join(blocks, n + ".npy"))  # noqa: E731
            R = out["y_hat"].shape[0]
            pairs = [("pos_embed", inter["pos_embed"][0]), ("tokens", inter["tokens"][0])]
            pairs += [(f"blocks1_{b}", t[0]) for b, t in enumerate(inter["blocks1"])]
            pairs += [(f"blocks2_{b}", t[0]) for b, t in enumerate(inter["blocks2"])]
            pairs += [("x_mode", inter["x_mode"][0]), ("pooled", inter["pooled"][0]),
                      ("y_hat", out["world"]["y_hat"]), ("pi", out["world"]["pi"])]
            with self.subTest(step=i):
                types = inter["standing_sa"][0].long().numpy() + 1
                types[0] = 0
                np.testing.assert_array_equal(load("type_index"), types)
                np.testing.assert_array_equal(load("standing"), inter["standing_own"][0].numpy())
                self.assertEqual(int(load("pooled_count")), int((~inter["standing_own"][0]).sum()))
                for name, ref in pairs:
                    got = load(name)
                    ref = ref.numpy()
                    self.assertEqual(got.shape, ref.shape, name)
                    d = _max_rel(got, ref)
                    worst[name] = max(worst.get(name, 0.0), d)
                    self.assertLessEqual(d, TOL_BLOCK, f"step {i} block {name}: rel {d:.3g} (R={R})")
        print("\nconsistency blocks, max relative deviation: " +
              ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))

    def test_replay_is_deterministic(self):
        second = self._replay(os.path.join(self.tmp, "out2"))
        h1 = [(m.group(1), m.group(3)) for m in STEP_LINE.finditer(self.run1)]
        h2 = [(m.group(1), m.group(3)) for m in STEP_LINE.finditer(second)]
        self.assertEqual(len(h1), len(self.step_dirs))
        self.assertEqual(h1, h2)


class RandomCheckpointParityTest(_ParityBase, unittest.TestCase):
    @classmethod
    def checkpoint(cls, tmp):
        return _ma_checkpoint(tmp)


class StandingRowsParityTest(_ParityBase, unittest.TestCase):
    @classmethod
    def checkpoint(cls, tmp):
        ckpt, _ = _ma_checkpoint(tmp)
        sd = torch.load(ckpt, map_location="cpu")["state_dict"]
        stream = PSM.build_ma_stream()
        first = stream[0][1]

        def step0(state):
            with torch.no_grad():
                from sharp_codegen.reference.multi_agent import ma_step
                return ma_step(load_ma_checkpoint({"state_dict": state}), first)
        # Rows 1..: nearest SA endpoint (4 channels) and nearest world endpoint, at step 0.
        out = step0(sd)
        sa = torch.linalg.vector_norm(out["y_hat"][1:, :, -1], dim=-1).min(dim=1).values.numpy()
        sd = _scaled(sd, SA_LAST, float(_split_scale(sa)))
        out = step0(sd)
        world = torch.linalg.vector_norm(out["world"]["y_hat"][:, 1:, -1], dim=-1).min(dim=0).values.numpy()
        sd = _scaled(sd, CONSISTENCY_LAST, float(_split_scale(world)))
        path, blob = os.path.join(tmp, "standing.ckpt"), os.path.join(tmp, "standing.bin")
        torch.save({"state_dict": sd}, path)
        subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), path, blob, "--quiet"],
                       check=True, capture_output=True)
        return path, blob

    def test_both_standing_tests_split_the_rows(self):
        types = self._load(0, "blocks/consistency/type_index")
        own = self._load(0, "blocks/consistency/standing")
        self.assertTrue((types[1:] == 2).any() and (types[1:] == 1).any(), f"SA standing split: {types}")
        self.assertTrue(own[1:].any() and not own[1:].all(), f"own standing split: {own}")


GOLDEN_MA = os.path.join(ROOT, "tests", "data", "official_golden_ma")


class OfficialGoldenParityTest(unittest.TestCase):
    """The engine against the official MA code's own outputs (tests/data/official_golden_ma:
    validation_step on one 4-row scene over 8 steps, random MA checkpoints of seeds 4 and 11)."""

    @classmethod
    def setUpClass(cls):
        if not os.path.exists(REPLAY):
            raise unittest.SkipTest(f"{REPLAY} not built")
        cls.tmp = tempfile.mkdtemp(prefix="sharp_ma_official_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def _blob(self, seed, biased):
        if seed == 4 and biased:
            return _ma_checkpoint(self.tmp)[1]
        ckpt, blob = os.path.join(self.tmp, f"ma{seed}.ckpt"), os.path.join(self.tmp, f"ma{seed}.bin")
        flags = [] if biased else ["--no-biased-interaction"]
        subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--multi-agent",
                        "--seed", str(seed), *flags, ckpt], check=True, capture_output=True)
        subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob, "--quiet"],
                       check=True, capture_output=True)
        return blob

    def _check(self, name):
        gdir = os.path.join(GOLDEN_MA, name)
        with open(os.path.join(gdir, "meta.json")) as f:
            meta = json.load(f)
        blob = self._blob(meta["seed"], meta["biased_interaction"])
        steps, dirs = [], []
        for i in range(meta["num_steps"]):
            z = dict(np.load(os.path.join(gdir, f"step_{i}.npz")))
            d = os.path.join(self.tmp, name, f"in_{i}")
            os.makedirs(d, exist_ok=True)
            for k, v in z.items():
                if k.startswith("in_"):
                    np.save(os.path.join(d, k[3:] + ".npy"), v)
            steps.append(z)
            dirs.append(d)
        out = os.path.join(self.tmp, name, "out")
        r = subprocess.run([REPLAY, "--multi-agent", "--weights", blob, "--out", out, "--dump-blocks"] + dirs,
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        worst = {}
        for i, z in enumerate(steps):
            got = lambda n: np.load(os.path.join(out, f"step_{i}", n + ".npy"))  # noqa: E731
            blk = lambda n: np.load(os.path.join(out, f"step_{i}", "blocks", "consistency", n + ".npy"))  # noqa: E731
            R = z["row_y_hat"].shape[0]
            d = {
                "world_y_hat_m": float(np.abs(got("world_y_hat") - z["world_y_hat"]).max()),
                "world_prob": float(np.abs(_softmax(got("world_pi")) - _softmax(z["world_pi"])).max()),
                "row_y_hat_m": float(np.abs(got("y_hat")[..., :2] - z["row_y_hat"][..., :2]).max()),
                "row_prob": float(np.abs(_softmax(got("pi")) - _softmax(z["row_pi"])).max()),
                "world_x_mode": _max_rel(got("world_x_mode"), z["world_x_mode"]),
                "pos_embed": _max_rel(blk("pos_embed"), z["cm_pos_embed"]),
                "tokens": _max_rel(blk("tokens").reshape(R * 6, -1), z["cm_tokens"]),
            }
            for b in range(3):
                d[f"blocks1_{b}"] = _max_rel(blk(f"blocks1_{b}").reshape(R * 6, -1), z[f"cm_blocks1_{b}"])
                d[f"blocks2_{b}"] = _max_rel(blk(f"blocks2_{b}"), z[f"cm_blocks2_{b}"])
            with self.subTest(golden=name, step=i):
                # meta standing_rows: by the module's own (world) endpoints, the score pool's test.
                np.testing.assert_array_equal(blk("standing"), np.array(meta["standing_rows"][i]))
                self.assertLessEqual(d["world_y_hat_m"], TOL_Y)
                self.assertLessEqual(d["world_prob"], TOL_PROB)
                self.assertLessEqual(d["row_y_hat_m"], TOL_Y)
                self.assertLessEqual(d["row_prob"], TOL_PROB)
                for k, v in d.items():
                    if not k.endswith(("_m", "_prob")):
                        self.assertLessEqual(v, TOL_BLOCK, f"{name} step {i} {k}")
            for k, v in d.items():
                worst[k] = max(worst.get(k, 0.0), v)
        print(f"\nengine vs official MA ({name}, {len(steps)} steps): " +
              ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))

    def test_seed4_biased(self):
        self._check("seed4_biased")

    def test_seed11_unbiased(self):
        self._check("seed11_unbiased")


if __name__ == "__main__":
    unittest.main()
