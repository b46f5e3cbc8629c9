"""AV1, nuScenes and custom size sets: official goldens, reference and engine parity.

Run: SHARP_BUILD_DIR=build PYTHONPATH=codegen \
     /usr/bin/python3 -m unittest discover -s tests/python -p test_preset_parity.py -v

1. Official goldens (tests/data/official_golden_presets, written by
   codegen/tools/make_official_preset_goldens.py from the official code on the
   AV1 and nuScenes presets and on an AV2 network with encoder_depth 2 and
   K = 4): our reference, loaded from the regenerated random checkpoint with
   its configuration detected from the checkpoint (load_reference_checkpoint),
   reproduces every output and memory tensor (1e-4; softmax(pi) 1e-5).
2. The same golden inputs through sharp_tensor_replay on the converted blob
   (sharp-convert detects the preset): within 1e-3 m / 1e-4 of the official
   outputs.
3. Engine vs reference over 8-step streams at the presets' default
   capacities (B = 3 with full-capacity rows): AV1 (Av1Default sizes), nuScenes
   (NuscenesDefault) and the custom D = 64, 4 heads, K = 4, depths 2/2/1/1 set
   over AV2 data (which the official code cannot build: its decoder fixes
   D = 128 and 8 heads). Trajectories within 1e-3 m, softmax(pi) within 1e-4
   at every step; a second replay gives the same output hashes.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import official_goldens as OG  # noqa: E402
import parity_streams as PS  # noqa: E402
import parity_streams_presets as PP  # noqa: E402
from sharp_codegen import blob as B  # noqa: E402
from sharp_codegen import random_checkpoint as rc  # noqa: E402
from sharp_codegen.reference import CUSTOM_SMALL, MEMORY_KEYS, PRESETS, load_reference_checkpoint  # noqa: E402
from sharp_codegen.reference.config import from_blob_config  # noqa: E402
from test_engine_parity import REPLAY, ROOT, STEP_LINE, deviations, load_replay_step, replay  # noqa: E402

GOLDEN = os.path.join(ROOT, "tests", "data", "official_golden_presets")
TOL_Y, TOL_PROB = 1e-3, 1e-4

# Streams of part 3: (name, reference config, seed, stream kind, capacity agents, lanes)
STREAMS = (
    ("av1", PRESETS["av1"], 21, "av1", 64, 256),
    ("nus", PRESETS["nus"], 22, "nus", 64, 128),
    ("custom_d64", CUSTOM_SMALL, 23, "av2", 64, 256),
)


def golden_dirs():
    return OG.golden_dirs(GOLDEN)


def load_inputs(path):
    with np.load(path) as z:
        batch = {k: torch.from_numpy(z[k].copy()) for k in z.files}
    batch.setdefault("x_velocity_diff", torch.zeros(batch["x_valid_mask"].shape))
    return batch


def write_checkpoint(tmp, name, seed, config):
    """(ckpt, blob, blob config): random checkpoint of `config`, converted by sharp-convert."""
    ckpt, blob = os.path.join(tmp, name + ".ckpt"), os.path.join(tmp, name + ".bin")
    torch.save(rc.random_checkpoint(seed, True, config), ckpt)
    r = subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, blob],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"sharp-convert {name}: {r.stderr}")
    with open(blob, "rb") as f:
        config_read, _, _ = B.read_blob(f.read())
    return ckpt, blob, config_read


def run_reference_rows(model, batches):
    """Per step: y_hat [B,K,T,2], pi [B,K], y_hat_others [B,N-1,T,2]; each row its own stream."""
    rows = batches[0]["theta"].shape[0]
    steps = [{"y_hat": [], "pi": [], "y_hat_others": []} for _ in batches]
    with torch.no_grad():
        for b in range(rows):
            memory = None
            for i, batch in enumerate(batches):
                out = model({k: v[b:b + 1] for k, v in batch.items()}, memory)
                memory = out["memory"]
                steps[i]["y_hat"].append(out["y_hat"][0, ..., :2].numpy())
                steps[i]["pi"].append(out["pi"][0].numpy())
                steps[i]["y_hat_others"].append(out["y_hat_others"][0].numpy())
    return [{k: np.stack(v) for k, v in s.items()} for s in steps]


class PresetOfficialGoldens(unittest.TestCase):
    """Part 1: our reference against the official code (no build needed)."""

    def test_goldens_exist(self):
        names = [os.path.basename(d) for d in golden_dirs()]
        self.assertTrue(any(n.startswith("av1_") for n in names), names)
        self.assertTrue(any(n.startswith("nus_") for n in names), names)
        self.assertTrue(any("custom" in n for n in names), names)

    def test_reference_matches_official(self):
        tmp = tempfile.mkdtemp(prefix="sharp_preset_golden_")
        try:
            for folder in golden_dirs():
                with self.subTest(golden=os.path.basename(folder)):
                    self.check_golden(folder, tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def check_golden(self, folder, tmp):
        with open(os.path.join(folder, "meta.json")) as f:
            meta = json.load(f)
        config = from_blob_config(meta["config"])
        ckpt = rc.random_checkpoint(meta["seed"], meta["biased_interaction"], config)
        self.assertEqual(rc.state_dict_sha256(ckpt["state_dict"]), meta["weights_sha256"],
                         "random checkpoint generator drifted: regenerate (make_official_preset_goldens.py)")
        path = os.path.join(tmp, meta["name"] + ".ckpt")
        torch.save(ckpt, path)
        model = load_reference_checkpoint(path)     # configuration detected from the checkpoint
        self.assertEqual(model.config.preset, meta["preset"])
        self.assertEqual(model.config.blob_config(), meta["config"])
        worst = {}
        for i, out, ref in OG.golden_steps(model, folder, meta["num_steps"], load_inputs):
            memory = out["memory"]
            self.assertEqual(tuple(memory), MEMORY_KEYS)
            mine = OG.reference_outputs(out, memory)
            self.assertEqual(sorted(mine), sorted(ref))
            OG.check_step(self, i, mine, ref, worst, check_dtype=False)
            if i > 0:
                self.assertEqual(int(out["inter"]["relay_index"][0]), meta["relay_indices"][i - 1])
        print(f"\n  {meta['name']}: max |reference - official| over {meta['num_steps']} steps: "
              + ", ".join(f"{k} {v:.2e}" for k, v in worst.items() if not k.startswith("memory_")))


@unittest.skipUnless(os.path.exists(REPLAY), f"{REPLAY} not built")
class PresetEngineParity(unittest.TestCase):
    """Parts 2 and 3: the C++ engine per preset."""

    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(1)
        cls.tmp = tempfile.mkdtemp(prefix="sharp_preset_parity_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_ok(self, blob, dirs, out):
        r, secs = replay(blob, dirs, out)
        self.assertEqual(r.returncode, 0, f"replay failed:\n{r.stdout}\n{r.stderr}")
        lines = STEP_LINE.findall(r.stdout)
        self.assertEqual(len(lines), len(dirs), r.stdout)
        for i, status, _ in lines:
            self.assertTrue(all(s == "kOk" for s in status.split(",")), f"step {i}: {status}")
        return [h for _, _, h in lines], secs

    def test_engine_matches_official_goldens(self):
        for folder in golden_dirs():
            name = os.path.basename(folder)
            with self.subTest(golden=name):
                with open(os.path.join(folder, "meta.json")) as f:
                    meta = json.load(f)
                _, blob, blob_cfg = write_checkpoint(self.tmp, "g_" + name, meta["seed"],
                                                     from_blob_config(meta["config"]))
                self.assertEqual(blob_cfg, meta["config"], "sharp-convert detected another configuration")
                dirs = []
                for i in range(meta["num_steps"]):
                    d = os.path.join(self.tmp, f"g_{name}_in_{i}")
                    os.makedirs(d, exist_ok=True)
                    with np.load(os.path.join(folder, f"step_{i}_inputs.npz")) as z:
                        for k in z.files:
                            np.save(os.path.join(d, k + ".npy"), z[k])
                    dirs.append(d)
                out = os.path.join(self.tmp, f"g_{name}_out")
                self.run_ok(blob, dirs, out)
                for i in range(meta["num_steps"]):
                    with np.load(os.path.join(folder, f"step_{i}_outputs.npz")) as z:
                        ref = {"y_hat": z["y_hat"][..., :2], "pi": z["pi"], "y_hat_others": z["y_hat_others"]}
                    batch = load_inputs(os.path.join(folder, f"step_{i}_inputs.npz"))
                    dy, do, dp, _ = deviations(ref, load_replay_step(out, i), batch)
                    print(f"    {name} step {i}: engine vs official |dy_hat| {dy:.2e} m, |dy_hat_others| {do:.2e} m, "
                          f"|dsoftmax(pi)| {dp:.2e}")
                    self.assertLessEqual(dy, TOL_Y, f"{name} step {i}")
                    self.assertLessEqual(do, TOL_Y, f"{name} step {i}")
                    self.assertLessEqual(dp, TOL_PROB, f"{name} step {i}")

    def test_engine_matches_reference_over_streams(self):
        for name, config, seed, kind, agents, lanes in STREAMS:
            with self.subTest(preset=name):
                ckpt, blob, blob_cfg = write_checkpoint(self.tmp, name, seed, config)
                self.assertEqual(blob_cfg["preset"], config.preset)
                model = load_reference_checkpoint(ckpt)
                self.assertEqual(model.config, config.with_(biased_interaction=True))
                if kind == "av2":
                    batches = PS.full_stream()
                    dirs = PS.write_stream(batches, os.path.join(self.tmp, "in_" + name))
                else:
                    batches = PP.preset_stream(kind, agents, lanes)
                    dirs = PP.write_stream(batches, os.path.join(self.tmp, "in_" + name), kind)
                self.assertEqual(max(b["x_key_valid_mask"].shape[1] for b in batches), agents, "full agent rows")
                self.assertEqual(max(b["lane_key_valid_mask"].shape[1] for b in batches), lanes, "full lane rows")
                ref = run_reference_rows(model, batches)
                out = os.path.join(self.tmp, "out_" + name)
                hashes, secs = self.run_ok(blob, dirs, out)
                worst = [0.0, 0.0, 0.0]
                for i, batch in enumerate(batches):
                    cpp = load_replay_step(out, i)
                    for k in ("y_hat", "pi", "y_hat_others"):
                        self.assertEqual(cpp[k].shape, ref[i][k].shape, f"{name} step {i} {k}")
                    dy, do, dp, _ = deviations(ref[i], cpp, batch)
                    worst = [max(worst[0], dy), max(worst[1], do), max(worst[2], dp)]
                    self.assertLessEqual(dy, TOL_Y, f"{name} step {i}: |dy_hat| {dy:.2e}")
                    self.assertLessEqual(do, TOL_Y, f"{name} step {i}: |dy_hat_others| {do:.2e}")
                    self.assertLessEqual(dp, TOL_PROB, f"{name} step {i}: |dsoftmax(pi)| {dp:.2e}")
                print(f"\n  {name} ({len(batches)} steps, B={batches[0]['theta'].shape[0]}, replay {secs:.1f} s): "
                      f"worst |dy_hat| {worst[0]:.2e} m, |dy_hat_others| {worst[1]:.2e} m, "
                      f"|dsoftmax(pi)| {worst[2]:.2e}")
                again, _ = self.run_ok(blob, dirs, out + "_again")
                self.assertEqual(hashes, again, f"{name}: a second replay gave other outputs")


if __name__ == "__main__":
    unittest.main()
