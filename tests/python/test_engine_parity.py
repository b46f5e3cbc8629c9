"""Parity of the C++ engine with the PyTorch reference over multi-step streams.

Run: SHARP_BUILD_DIR=build SHARP_TESTDATA=build/testdata PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_engine_parity.py -v

For random checkpoints (the fixture's seed 1 biased and seed 2 unbiased, plus
seed 3 biased made here) the streams of tests/python/parity_streams.py (8 steps,
B = 3 with a full-capacity row, and B = 2 small rows) run through the reference
(eval, no_grad; each row as its own B = 1 stream with the batch's padding) and
through $SHARP_BUILD_DIR/examples/sharp_tensor_replay on the converted blob.
Every step must satisfy
    max |dy_hat| <= 1e-3 m, max |dy_hat_others| <= 1e-3 m (valid agents only),
    max |d softmax(pi)| <= 1e-4.
Per-block goldens compare the engine's --dump-blocks trace with the reference
intermediates at one step without memory and one with, so a failure names the
block. Replaying twice must give identical output hashes.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import parity_streams as PS  # noqa: E402
from sharp_codegen.reference import load_reference_checkpoint  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.environ.get("SHARP_BUILD_DIR", os.path.join(ROOT, "build"))
REPLAY = os.path.join(BUILD, "examples", "sharp_tensor_replay")

TOL_Y = 1e-3        # metres
TOL_PROB = 1e-4     # softmax(pi)
TOL_BLOCK = 1e-4    # relative to max(1, max |reference|) of the block

BLOCK_STEPS = (0, 1)   # per-block goldens: the first step (no memory) and the second (memory)

# (name, seed, biased)
CHECKPOINTS = (("rt_seed1", 1, True), ("rt_seed2_unbiased", 2, False), ("rt_seed3", 3, True))

STEP_LINE = re.compile(r"^step (\d+): .* status (\S+) fnv1a64 ([0-9a-f]{16})", re.M)


def _make_checkpoint(tmp, name, seed, biased):
    """(ckpt, blob): the fixture's when $SHARP_TESTDATA has them, else made in `tmp`."""
    d = os.environ.get("SHARP_TESTDATA")
    if d and all(os.path.exists(os.path.join(d, name + ext)) for ext in (".ckpt", ".bin")):
        return os.path.join(d, name + ".ckpt"), os.path.join(d, name + ".bin")
    ckpt, blob = os.path.join(tmp, name + ".ckpt"), os.path.join(tmp, name + ".bin")
    flags = [] if biased else ["--no-biased-interaction"]
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"), "--seed", str(seed),
                    *flags, ckpt], check=True, capture_output=True)
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob, "--quiet"],
                   check=True, capture_output=True)
    return ckpt, blob


def _row(batch, b):
    return {k: v[b:b + 1] for k, v in batch.items()}


def run_reference(model, batches, inter_steps=()):
    """Reference outputs per step: y_hat [B,K,T,2], pi [B,K], y_hat_others [B,N-1,T,2] (numpy),
    and for steps in inter_steps the per-row intermediates (list over rows)."""
    B = batches[0]["theta"].shape[0]
    steps = [{"y_hat": [], "pi": [], "y_hat_others": [], "inter": [], "x_encoder": []} for _ in batches]
    with torch.no_grad():
        for b in range(B):
            memory = None
            for i, batch in enumerate(batches):
                out = model(_row(batch, b), memory, intermediates=i in inter_steps)
                memory = out["memory"]
                steps[i]["y_hat"].append(out["y_hat"][0, ..., :2].numpy())
                steps[i]["pi"].append(out["pi"][0].numpy())
                steps[i]["y_hat_others"].append(out["y_hat_others"][0].numpy())
                steps[i]["inter"].append(out.get("inter"))
                # The stored scene encoding (after `norm`) that the next step streams from.
                steps[i]["x_encoder"].append(memory["x_encoder"][0].numpy())
    for s in steps:
        for k in ("y_hat", "pi", "y_hat_others"):
            s[k] = np.stack(s[k])
    return steps


def softmax(x):
    e = np.exp(x - x.max(-1, keepdims=True))
    return e / e.sum(-1, keepdims=True)


def replay(blob, step_dirs, out, dump_blocks=False, timeout=600):
    cmd = [REPLAY, "--weights", blob, "--out", out] + (["--dump-blocks"] if dump_blocks else []) + list(step_dirs)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout)
    return r, time.perf_counter() - t0


def load_replay_step(out, i):
    d = os.path.join(out, f"step_{i}")
    return {k: np.load(os.path.join(d, k + ".npy")) for k in ("y_hat", "pi", "y_hat_others")}


def deviations(ref, cpp, batch):
    """max |d y_hat|, max |d y_hat_others| over valid agents, max |d softmax(pi)|, and where."""
    dy = np.abs(ref["y_hat"] - cpp["y_hat"])
    valid = batch["x_key_valid_mask"].numpy()[:, 1:]
    do = np.abs(ref["y_hat_others"] - cpp["y_hat_others"])[valid] if valid.any() else np.zeros(1)
    dp = np.abs(softmax(ref["pi"].astype(np.float64)) - softmax(cpp["pi"].astype(np.float64)))
    worst_row = int(np.unravel_index(np.argmax(dy), dy.shape)[0])
    return float(dy.max()), float(do.max()), float(dp.max()), worst_row


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class EngineParity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(1)
        cls.tmp = tempfile.mkdtemp(prefix="sharp_parity_")
        cls.ckpts = {name: _make_checkpoint(cls.tmp, name, seed, biased) for name, seed, biased in CHECKPOINTS}
        cls.streams = {"full": PS.full_stream(), "small": PS.small_stream()}
        cls.dirs = {k: PS.write_stream(v, os.path.join(cls.tmp, "in_" + k)) for k, v in cls.streams.items()}
        print("\nfull stream (B=3):\n" + PS.describe(cls.streams["full"]))
        print("small stream (B=2):\n" + PS.describe(cls.streams["small"]))
        cls.models = {name: load_reference_checkpoint(ckpt) for name, (ckpt, _) in cls.ckpts.items()}
        cls.ref_cache = {}
        cls.replay_cache = {}

    @classmethod
    def tearDownClass(cls):
        if os.environ.get("SHARP_KEEP_PARITY_DIR"):
            print(f"kept {cls.tmp}")
        else:
            shutil.rmtree(cls.tmp, ignore_errors=True)

    def reference(self, name, stream):
        """Cached; intermediates are kept for steps 0 and 1 (the per-block goldens)."""
        key = (name, stream)
        if key not in self.ref_cache:
            t0 = time.perf_counter()
            self.ref_cache[key] = run_reference(self.models[name], self.streams[stream], BLOCK_STEPS)
            print(f"  reference {name}/{stream}: {time.perf_counter() - t0:.1f} s")
        return self.ref_cache[key]

    def run_replay(self, name, stream, tag="", dump_blocks=False):
        key = (name, stream, tag, dump_blocks)
        if key not in self.replay_cache:
            out = os.path.join(self.tmp, f"out_{name}_{stream}{tag}{'_blocks' if dump_blocks else ''}")
            r, secs = replay(self.ckpts[name][1], self.dirs[stream], out, dump_blocks)
            self.assertEqual(r.returncode, 0, f"replay {name}/{stream} failed:\n{r.stdout}\n{r.stderr}")
            lines = STEP_LINE.findall(r.stdout)
            self.assertEqual(len(lines), len(self.dirs[stream]), r.stdout)
            for i, status, _ in lines:
                self.assertTrue(all(s == "kOk" for s in status.split(",")), f"step {i}: {status}")
            print(f"  replay {name}/{stream}{tag}: {secs:.1f} s")
            self.replay_cache[key] = (out, [h for _, _, h in lines], r.stdout)
        return self.replay_cache[key]

    def check_stream(self, name, stream):
        ref = self.reference(name, stream)
        out, _, _ = self.run_replay(name, stream)
        worst = [0.0, 0.0, 0.0]
        failures = []
        for i, batch in enumerate(self.streams[stream]):
            cpp = load_replay_step(out, i)
            for k in ("y_hat", "pi", "y_hat_others"):
                self.assertEqual(cpp[k].shape, ref[i][k].shape, f"{name}/{stream} step {i} {k}")
            dy, do, dp, row = deviations(ref[i], cpp, batch)
            worst = [max(worst[0], dy), max(worst[1], do), max(worst[2], dp)]
            line = (f"    {name}/{stream} step {i}: |dy_hat| {dy:.2e} m (row {row}), |dy_hat_others| {do:.2e} m, "
                    f"|dsoftmax(pi)| {dp:.2e}")
            print(line)
            if dy > TOL_Y or do > TOL_Y or dp > TOL_PROB or not np.isfinite([dy, do, dp]).all():
                failures.append(line.strip())
        print(f"  {name}/{stream} worst: |dy_hat| {worst[0]:.2e} m, |dy_hat_others| {worst[1]:.2e} m, "
              f"|dsoftmax(pi)| {worst[2]:.2e}")
        self.assertFalse(failures, "tolerances exceeded (y 1e-3 m, softmax(pi) 1e-4):\n" + "\n".join(failures))

    def test_streams_cover_the_cases(self):
        """The streams keep exercising what they claim (guards edits of parity_streams.py)."""
        full = self.streams["full"]
        self.assertEqual(max(b["x_key_valid_mask"].shape[1] for b in full), PS.MAX_AGENTS)
        self.assertEqual(max(b["lane_key_valid_mask"].shape[1] for b in full), PS.MAX_LANES)
        self.assertEqual(len(full), 8)
        for b in full:
            self.assertTrue(b["x_key_valid_mask"].sum(1).min() < b["x_key_valid_mask"].shape[1], "agent padding")
            self.assertTrue(b["lane_key_valid_mask"].sum(1).min() < b["lane_key_valid_mask"].shape[1], "lane padding")
        t = torch.stack([b["timestamp"] for b in full])                     # [steps, B]
        idx = ((t[1:] - t[:-1]) / 0.1).long() - 1                           # relay index, as the reference
        self.assertTrue({8, 9, 19} <= set(idx.flatten().tolist()), idx)
        for row in range(t.shape[1]):
            ids = [set(b["agent_ids"][row][b["x_key_valid_mask"][row]].tolist()) for b in full]
            self.assertTrue(any(a - b for a, b in zip(ids, ids[1:])), f"row {row}: no agent disappears")
            self.assertTrue(any(b - a for a, b in zip(ids, ids[1:])), f"row {row}: no agent appears")
        partial = any(bool((b["x_key_valid_mask"] & ~b["x_valid_mask"].all(-1)).any()) for b in full)
        self.assertTrue(partial, "no partially observed agent")
        # Row 1 (the small world): an agent id equal to a lane id, two ids equal only in float32.
        agent_ids = [int(v) for b in full for v in b["agent_ids"][1][b["x_key_valid_mask"][1]].tolist()]
        lane_ids = {float(v) for b in full for v in b["lane_ids"][1][b["lane_key_valid_mask"][1]].tolist()}
        self.assertTrue({float(v) for v in agent_ids} & lane_ids, "no agent id equal to a lane id")
        self.assertLess(len({np.float32(v) for v in agent_ids}), len(set(agent_ids)),
                        "no pair of agent ids equal only in float32")
        thetas = torch.stack([b["theta"] for b in full])
        self.assertTrue(bool((torch.abs(thetas[1:] - thetas[:-1]) > 3.14159).any()), "no heading wrap")

    # ---------------------------------------------------------------- outputs
    def test_full_capacity_stream(self):
        for name, _, _ in CHECKPOINTS:
            with self.subTest(checkpoint=name):
                self.check_stream(name, "full")

    def test_small_stream(self):
        for name, _, _ in CHECKPOINTS:
            with self.subTest(checkpoint=name):
                self.check_stream(name, "small")

    def test_padding_rows_of_others_are_zero(self):
        out, _, _ = self.run_replay("rt_seed1", "full")
        for i, batch in enumerate(self.streams["full"]):
            others = load_replay_step(out, i)["y_hat_others"]
            pad = ~batch["x_key_valid_mask"].numpy()[:, 1:]
            self.assertTrue(np.all(others[pad] == 0.0), f"step {i}: padding rows of y_hat_others not zero")

    def test_replay_twice_gives_identical_hashes(self):
        _, first, _ = self.run_replay("rt_seed1", "full")
        _, second, _ = self.run_replay("rt_seed1", "full", tag="_again")
        self.assertEqual(first, second)
        a, b = self.run_replay("rt_seed1", "full")[0], self.run_replay("rt_seed1", "full", tag="_again")[0]
        for i in range(len(first)):
            for k in ("y_hat", "pi", "y_hat_others"):
                with open(os.path.join(a, f"step_{i}", k + ".npy"), "rb") as f1, \
                        open(os.path.join(b, f"step_{i}", k + ".npy"), "rb") as f2:
                    self.assertEqual(f1.read(), f2.read(), f"step {i} {k}")

    def test_stored_scene_encoding_every_step(self):
        """The scene encoding the engine stores for the next step equals the reference's memory
        x_encoder (valid tokens), relative 1e-4, at every step of both streams, seeds 1 and 2."""
        failures, worst = [], 0.0
        for name in ("rt_seed1", "rt_seed2_unbiased"):
            for stream in ("full", "small"):
                ref = self.reference(name, stream)
                out = os.path.join(self.tmp, f"state_{name}_{stream}")
                r, _ = replay(self.ckpts[name][1], self.dirs[stream], out, dump_blocks=True)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                for i, batch in enumerate(self.streams[stream]):
                    valid = torch.cat([batch["x_key_valid_mask"], batch["lane_key_valid_mask"]], 1).numpy()
                    for row in range(valid.shape[0]):
                        mine = np.load(os.path.join(out, f"step_{i}", "blocks", f"row_{row}", "scene_encoded.npy"))
                        theirs = ref[i]["x_encoder"][row]
                        v = valid[row]
                        a, b = mine[v].astype(np.float64), theirs[v].astype(np.float64)
                        rel = float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))
                        worst = max(worst, rel)
                        if not rel <= TOL_BLOCK:
                            failures.append(f"{name}/{stream} step {i} row {row}: rel {rel:.2e}")
                shutil.rmtree(out, ignore_errors=True)
        print(f"  stored scene encoding, worst relative deviation over all steps: {worst:.2e}")
        self.assertFalse(failures, "stored scene encoding off by more than 1e-4 relative:\n" + "\n".join(failures))

    # ---------------------------------------------------------------- per-block goldens
    def test_per_block_goldens(self):
        """Steps 0 (no memory) and 1 (memory) of the full stream, every row, seeds 1 (biased) and 2 (unbiased)."""
        failures = []
        for name in ("rt_seed1", "rt_seed2_unbiased"):
            ref = self.reference(name, "full")
            out = os.path.join(self.tmp, f"blocks_{name}")
            r, secs = replay(self.ckpts[name][1], self.dirs["full"][:2], out, dump_blocks=True)
            self.assertEqual(r.returncode, 0, f"replay --dump-blocks {name} failed:\n{r.stdout}\n{r.stderr}")
            for step in BLOCK_STEPS:
                worst = {}
                for row in range(len(ref[step]["inter"])):
                    d = os.path.join(out, f"step_{step}", "blocks", f"row_{row}")
                    for block, dev, scale, problem in compare_blocks(ref[step]["inter"][row], d, step > 0):
                        rel = dev / scale
                        if block not in worst or rel > worst[block][0]:
                            worst[block] = (rel, dev, row)
                        if problem or not rel <= TOL_BLOCK:
                            failures.append(f"{name} step {step} row {row} block {block}: max |d| {dev:.3e} "
                                            f"(scale {scale:.3g}, rel {rel:.2e}) {problem or ''}".rstrip())
                print(f"  per-block max deviation, {name} step {step} ({'with' if step else 'without'} memory):")
                for block, (rel, dev, row) in worst.items():
                    print(f"    {block:16s} max |d| {dev:.3e}  rel {rel:.2e}  (row {row})")
        self.assertFalse(failures, "per-block deviations over 1e-4 (relative to max(1, max |ref|)):\n"
                         + "\n".join(failures))


def _np(x):
    return x.detach().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def compare_blocks(inter, dump_dir, has_memory):
    """Yields (block, max |engine - reference| over valid rows, scale = max(1, max |ref|), problem or None)."""
    def load(name):
        return np.load(os.path.join(dump_dir, name + ".npy"))

    valid = load("token_valid")
    n = load("agent_encoder").shape[0]
    agents, lanes = valid[:n], valid[n:]
    pairs = [  # engine file, reference key, row selection
        ("agent_encoder", "agent_encoder", agents), ("lane_encoder", "lane_encoder", lanes),
        ("tokens", "tokens", valid), ("pos_embed", "pos_embed", valid),
    ]
    if has_memory:
        pairs += [("memory_pose", "memory_pose", None), ("previous_y_hat", "previous_y_hat", None)]
    pairs += [("streamed", "tokens_streamed", valid), ("scene_encoded", "scene_encoded", valid),
              ("decoder_modes", "mode_features", None), ("y_hat_decoder", "y_hat_decoder", None),
              ("pi_decoder", "pi_decoder", None), ("modes_relayed", "mode_features_relayed", None)]
    has_prev = bool(load("has_previous"))
    if has_prev != has_memory:
        yield "has_previous", 0.0, 1.0, f"engine says {has_prev}, reference {has_memory}"
        return
    for mine, theirs, rows in pairs:
        a = load(mine).astype(np.float64)
        b = _np(inter[theirs])[0].astype(np.float64)
        if theirs == "y_hat_decoder":
            b = b[..., :2]
        if a.shape != b.shape:
            yield mine, 0.0, 1.0, f"shape {a.shape} vs reference {b.shape}"
            continue
        if rows is not None:
            a, b = a[rows], b[rows]
        dev = float(np.abs(a - b).max()) if a.size else 0.0
        yield mine, dev, max(1.0, float(np.abs(b).max()) if b.size else 0.0), None
    if not has_memory:
        return
    ref_idx = int(_np(inter["relay_index"])[0])
    eng_idx = int(load("relay_index"))
    yield "relay_index", float(abs(ref_idx - eng_idx)), 1.0, (
        None if ref_idx == eng_idx else f"engine {eng_idx}, reference {ref_idx}")
    outside = _np(inter["target_mask"])[0]                  # [K, S] True = not in the set
    feats = _np(inter["target_features"])[0].astype(np.float64)
    counts, members, sets = load("target_count"), load("target_members"), load("target_sets").astype(np.float64)
    dev, scale, problem = 0.0, 1.0, None
    for k in range(outside.shape[0]):
        ref_members = np.nonzero(~outside[k])[0]
        mine = members[k, :counts[k]]
        if len(ref_members) != len(mine) or np.any(ref_members != mine):
            extra = sorted(set(mine.tolist()) - set(ref_members.tolist()))
            missing = sorted(set(ref_members.tolist()) - set(mine.tolist()))
            problem = (problem or "") + f" mode {k}: set differs (engine extra {extra[:8]}, missing {missing[:8]})"
            continue
        ref_rows = feats[k, ref_members]
        if len(ref_members):
            dev = max(dev, float(np.abs(sets[k, :counts[k]] - ref_rows).max()))
            scale = max(scale, float(np.abs(ref_rows).max()))
    yield "target_sets", dev, scale, problem
