"""The multi-agent PyTorch reference reproduces the OFFICIAL multi-agent SHARP code.

Goldens in tests/data/official_golden_ma/<name>/ were produced by

    PYTHONPATH=codegen /usr/bin/python3 codegen/tools/make_official_ma_goldens.py

which runs the official StreamLightningModule(ma=True).validation_step (from a
temporary export of github.com/a-pru/sharp, never copied here) with our random
MA checkpoint (seed in meta.json) over one scene of 4 rows and 8 steps (one
2 s gap), and the official consistency module on two crafted scenes batched
together and alone. The stored inputs are read here; the checkpoint is
regenerated from the seed and must have the sha256 in meta.json.

Checked per step: rows' single-agent y_hat / pi / x_mode, the worlds (y_hat,
pi, x_mode), the overwritten memory glo_y_hat, every consistency block
(pos_embed, tokens, blocks1 and blocks2 outputs) and the standing decisions.
Crafted scenes: ours with B = 2 equals the official B = 2, ours per scene equals
the official scene alone, and the two differ (the blocks1 quirk: the official
first consistency blocks mix every scene of a batch; the engine runs one scene).

Tolerances (max |diff|): TOL below. Run with -v to see the measured deviations.
"""
import glob
import json
import os
import sys
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import parity_streams_ma as pm  # noqa: E402
from sharp_codegen import random_checkpoint as rc  # noqa: E402
from sharp_codegen.reference.multi_agent import load_ma_checkpoint, ma_step  # noqa: E402

GOLDEN = os.path.join(os.path.dirname(HERE), "data", "official_golden_ma")
TOL = {
    "row_y_hat": 1e-4, "row_pi": 1e-4, "row_x_mode": 1e-4,
    "world_y_hat": 1e-4, "world_pi": 1e-5, "world_softmax_pi": 1e-6, "world_x_mode": 1e-5,
    "memory_glo_y_hat": 1e-4,
    "cm_pos_embed": 1e-5, "cm_tokens": 1e-4, "cm_blocks1_0": 1e-4, "cm_blocks1_1": 1e-4, "cm_blocks1_2": 1e-4,
    "cm_blocks2_0": 1e-4, "cm_blocks2_1": 1e-4, "cm_blocks2_2": 1e-4,
}
CRAFTED_TOL = {"y_hat": 1e-4, "pi": 1e-5, "x_mode": 1e-5}
MIN_STANDING_MARGIN = 5e-3   # metres: a decision this close to 1 m could flip within tolerance
MIN_QUIRK = 1e-2             # batching two scenes must visibly change the official outputs

REPORT = {}


def golden_dirs():
    # Stream goldens (seed folders); metrics/ holds the metric goldens of test_ma_metrics_official.cpp.
    return sorted(d for d in glob.glob(os.path.join(GOLDEN, "*"))
                  if os.path.isfile(os.path.join(d, "meta.json")) and os.path.isfile(os.path.join(d, "step_0.npz")))


def dev(a, b):
    return float(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)).max())


def ours_per_step(out):
    w, inter = out["world"], out["world"]["inter"]
    R = out["y_hat"].shape[0]
    mine = {
        "row_y_hat": out["y_hat"], "row_pi": out["pi"],
        "row_x_mode": torch.cat([r["memory"]["x_mode"] for r in out["rows"]]),
        "world_y_hat": w["y_hat"], "world_pi": w["pi"], "world_softmax_pi": torch.softmax(w["pi"], -1),
        "world_x_mode": w["x_mode"],
        "memory_glo_y_hat": torch.cat([m["glo_y_hat"] for m in out["memories"]]),
        "cm_pos_embed": inter["pos_embed"][0], "cm_tokens": inter["tokens"][0].reshape(R * 6, -1),
    }
    for j in range(3):
        mine[f"cm_blocks1_{j}"] = inter["blocks1"][j][0].reshape(R * 6, -1)
        mine[f"cm_blocks2_{j}"] = inter["blocks2"][j][0]
    return {k: v.numpy() for k, v in mine.items()}, inter


class OfficialMaGoldens(unittest.TestCase):
    def test_goldens_exist(self):
        names = [os.path.basename(d) for d in golden_dirs()]
        self.assertIn("seed4_biased", names)
        self.assertIn("seed11_unbiased", names)

    def test_reference_matches_official_stream(self):
        for folder in golden_dirs():
            with self.subTest(golden=os.path.basename(folder)):
                self.check_stream(folder)

    def test_reference_matches_official_consistency_blocks(self):
        for folder in golden_dirs():
            with self.subTest(golden=os.path.basename(folder)):
                self.check_crafted(folder)

    def load(self, folder):
        with open(os.path.join(folder, "meta.json")) as f:
            meta = json.load(f)
        sd = rc.random_ma_state_dict(meta["seed"], meta["biased_interaction"])
        self.assertEqual(rc.state_dict_sha256(sd), meta["weights_sha256"],
                         "the random checkpoint generator drifted: regenerate the MA goldens after checking why")
        return meta, load_ma_checkpoint({"state_dict": sd})

    def check_stream(self, folder):
        meta, ma = self.load(folder)
        self.assertGreaterEqual(meta["num_steps"], 6)
        self.assertGreater(meta["standing_margin_m"], MIN_STANDING_MARGIN)
        flat = [v for row in meta["standing_rows"] for v in row[1:]]
        self.assertTrue(any(flat) and not all(flat), "the stream must have standing and moving rows")
        worst, memories = {}, None
        for i in range(meta["num_steps"]):
            with np.load(os.path.join(folder, f"step_{i}.npz")) as z:
                ref = {k: z[k] for k in z.files}
            batch = pm.scene_from_numpy({k[3:]: v for k, v in ref.items() if k.startswith("in_")})
            self.assertTrue(bool((batch["bs_indices"] == 0).all()))
            with torch.no_grad():
                out = ma_step(ma, batch, memories, intermediates=True)
            memories = out["memories"]
            mine, inter = ours_per_step(out)
            ref["world_softmax_pi"] = torch.softmax(torch.from_numpy(ref["world_pi"]), -1).numpy()
            for key, tol in TOL.items():
                self.assertEqual(mine[key].shape, ref[key].shape, f"step {i} {key}")
                d = dev(mine[key], ref[key])
                worst[key] = max(worst.get(key, 0.0), d)
                self.assertLessEqual(d, tol, f"step {i} {key}: max |diff| {d:.3g}")
            standing = inter["standing_own"][0].tolist()
            self.assertEqual(standing, meta["standing_rows"][i], f"step {i} standing decisions")
            self.assertFalse(bool(inter["standing_sa"].any()))   # SA endpoints drive on: the crafted case covers it
        REPORT[meta["name"]] = worst
        print(f"\n  {meta['name']}: max |reference - official| over {meta['num_steps']} steps: "
              + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))

    def check_crafted(self, folder):
        meta, ma = self.load(folder)
        cm = ma.consitency_module
        with np.load(os.path.join(folder, "crafted.npz")) as z:
            ref = {k: torch.from_numpy(z[k]) for k in z.files}
        args = [ref["in_" + k] for k in ("x_modes", "origins", "thetas", "y_hats", "x_key_valid_mask")]
        with torch.no_grad():
            both = cm(*args, intermediates=True)
            alone = [cm(*[a[b:b + 1, :(4 if b == 0 else 3)] for a in args]) for b in range(2)]
        self.assertTrue(bool(both["inter"]["standing_sa"][0, 2]), "the crafted SA-standing row")
        worst = {}
        for key, tol in CRAFTED_TOL.items():
            d = dev(both[key], ref["batched_" + key])
            worst["batched_" + key] = d
            self.assertLessEqual(d, tol, f"B = 2 {key}: {d:.3g}")
            for b in range(2):
                d = dev(alone[b][key], ref[f"alone{b}_{key}"])
                worst[f"alone_{key}"] = max(worst.get(f"alone_{key}", 0.0), d)
                self.assertLessEqual(d, tol, f"scene {b} alone {key}: {d:.3g}")
        for b in range(2):   # the quirk, in the official outputs and in ours
            n = 4 if b == 0 else 3
            self.assertGreater(dev(ref["batched_y_hat"][b:b + 1, :, :n], ref[f"alone{b}_y_hat"]), MIN_QUIRK)
            self.assertGreater(dev(both["y_hat"][b:b + 1, :, :n], alone[b]["y_hat"]), MIN_QUIRK)
        print(f"\n  {meta['name']} crafted scenes: " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items())
              + f"; official blocks1 quirk {meta['blocks1_batch_quirk']}")


if __name__ == "__main__":
    unittest.main()
