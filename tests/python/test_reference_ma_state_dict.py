"""State-dict layout of the multi-agent reference and of the random MA checkpoints.

Checks, against tests/data/STATE_DICT_AV2_MA.txt (the 431 keys, shapes and
dtypes of the official StreamLightningModule(ma=True), copied verbatim from
shared/), that `MultiAgentReference.state_dict()` and the random MA checkpoints
match key for key, in order (429 without biased interaction); that they load
strictly and a wrong layout is refused; that the single-agent tensors equal the
single-agent checkpoint of the same seed; that no tensor is left at a constant;
and that perturbing any consistency-module tensor or new_mode_embed changes
the outputs.

Run: PYTHONPATH=codegen /usr/bin/python3 -m unittest tests/python/test_reference_ma_state_dict.py -v
"""
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

from sharp_codegen import random_checkpoint as rc
from sharp_codegen.reference.multi_agent import MultiAgentReference, load_ma_checkpoint

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DATA = os.path.join(REPO, "tests", "data")
ID_BIAS_KEYS = tuple(f"model.scene_interact.inter_blocks.{i}.id_bias_logit" for i in (0, 1))


def official_ma_layout(biased=True):
    rows = []
    with open(os.path.join(DATA, "STATE_DICT_AV2_MA.txt")) as f:
        for line in f:
            if not line.strip() or line.startswith("#"):
                continue
            key, shape, dtype, _kind = line.rstrip("\n").split("\t")
            rows.append((key, tuple(int(d) for d in shape.strip("[]").split(",") if d.strip()), dtype))
    return rows if biased else [r for r in rows if r[0] not in ID_BIAS_KEYS]


def layout_of(state_dict):
    return [(k, tuple(v.shape), str(v.dtype).replace("torch.", "")) for k, v in state_dict.items()]


def consistency_inputs(seed=0, B=2, N=4):
    """Crafted module inputs: scene 1 has a padded row; row 2 of scene 0 stands (SA endpoint 0.4 m)."""
    g = torch.Generator().manual_seed(seed)
    K, T, D = 6, 100, 128
    x_modes = 3.0 * torch.randn(B, N, K, D, generator=g)
    origins = torch.tensor([4821.0, -1936.0]) + 30.0 * torch.randn(B, N, 2, generator=g)
    thetas = 3.0 * torch.randn(B, N, generator=g)
    steps = torch.arange(1, T + 1, dtype=torch.float32)
    y = torch.zeros(B, N, K, T, 4)
    y[..., 0] = 0.5 * steps + torch.randn(B, N, K, T, generator=g)
    y[..., 1] = torch.randn(B, N, K, T, generator=g)
    y[0, 2, 3, -1, :2] = torch.tensor([0.3, -0.27])
    valid = torch.ones(B, N, dtype=torch.bool)
    valid[1, -1] = False
    x_modes[1, -1] = 0
    origins[1, -1] = 0
    thetas[1, -1] = 0
    y[1, -1] = 0
    return x_modes, origins, thetas, y, valid


class MaLayout(unittest.TestCase):
    def test_official_file_counts(self):
        rows = official_ma_layout()
        self.assertEqual(len(rows), 431)
        self.assertEqual(sum(int(np.prod(s)) for _, s, _ in rows), 6002342)
        self.assertEqual(len(official_ma_layout(False)), 429)

    def test_reference_matches_official_layout(self):
        from sharp_codegen.reference.config import AV2_MA
        for biased in (True, False):
            with self.subTest(biased_interaction=biased):
                sd = MultiAgentReference(AV2_MA.with_(biased_interaction=biased)).state_dict()
                self.assertEqual(layout_of(sd), official_ma_layout(biased))
        cm = MultiAgentReference().consitency_module
        self.assertEqual(sum(p.numel() for p in cm.parameters()), 1365193)


class RandomMaCheckpoint(unittest.TestCase):
    def test_cli_format_and_strict_load(self):
        with tempfile.TemporaryDirectory() as tmp:
            for biased in (True, False):
                with self.subTest(biased_interaction=biased):
                    path = os.path.join(tmp, f"ma_{int(biased)}.ckpt")
                    cmd = [sys.executable, os.path.join(REPO, "codegen", "sharp-random-checkpoint"),
                           "--multi-agent", "--seed", "4", path] + ([] if biased else ["--no-biased-interaction"])
                    res = subprocess.run(cmd, capture_output=True, text=True)
                    self.assertEqual(res.returncode, 0, res.stderr)
                    ckpt = torch.load(path, map_location="cpu")
                    self.assertEqual(layout_of(ckpt["state_dict"]), official_ma_layout(biased))
                    self.assertTrue(ckpt["hyper_parameters"]["model"]["ma"])
                    digest = rc.state_dict_sha256(ckpt["state_dict"])
                    self.assertIn(digest, res.stdout)
                    ma = load_ma_checkpoint(path)
                    self.assertEqual(ma.config.biased_interaction, biased)
                    for k, v in ma.state_dict().items():
                        self.assertTrue(torch.equal(v, ckpt["state_dict"][k]), k)

    def test_strict_load_rejects_wrong_layout(self):
        sd = rc.random_ma_state_dict(4)
        for drop in ("model.decoder.new_mode_embed.weight", "consitency_module.pi.4.bias"):
            with self.subTest(missing=drop):
                broken = {k: v for k, v in sd.items() if k != drop}
                with self.assertRaises(RuntimeError):
                    load_ma_checkpoint({"state_dict": broken})
        with self.assertRaises(RuntimeError):    # a single-agent checkpoint is not an MA checkpoint
            load_ma_checkpoint(rc.random_checkpoint(4))

    def test_single_agent_part_equals_sa_checkpoint(self):
        for biased in (True, False):
            sa = rc.random_state_dict(4, biased)
            ma = rc.random_ma_state_dict(4, biased)
            for k, v in sa.items():
                self.assertTrue(torch.equal(v, ma["model." + k]), k)
        a, b, c = rc.random_ma_state_dict(4), rc.random_ma_state_dict(4), rc.random_ma_state_dict(6)
        self.assertEqual(rc.state_dict_sha256(a), rc.state_dict_sha256(b))
        self.assertNotEqual(rc.state_dict_sha256(a), rc.state_dict_sha256(c))
        u = rc.random_ma_state_dict(4, biased_interaction=False)
        for k, v in u.items():
            self.assertTrue(torch.equal(v, a[k]), k)

    def test_no_tensor_left_constant(self):
        sd = rc.random_ma_state_dict(4)
        for k, v in sd.items():
            if k.startswith("consitency_module.") or "new_mode" in k:
                if v.numel() > 1:
                    self.assertGreater(float(v.std()), 0.0, k)
                else:
                    self.assertNotEqual(float(v), 0.0, k)
        self.assertGreater(float((sd["consitency_module.norm.weight"] - 1).abs().max()), 0.05)
        self.assertGreater(float(sd["consitency_module.blocks2.2.norm1.bias"].abs().max()), 0.05)
        self.assertGreater(float(sd["consitency_module.blocks1.0.attn.in_proj_bias"].abs().max()), 0.05)


class EveryMaTensorMatters(unittest.TestCase):
    """Perturbing any consistency-module tensor changes the module's outputs on crafted inputs
    (which include an SA-standing row, so all three actor_type_embed rows are used)."""

    def test_consistency_tensors(self):
        ma = load_ma_checkpoint(rc.random_ma_checkpoint(4))
        cm = ma.consitency_module
        inputs = consistency_inputs()
        with torch.no_grad():
            base = cm(*inputs, intermediates=True)
        self.assertTrue(bool(base["inter"]["standing_sa"][0, 2]))
        gen = torch.Generator().manual_seed(1)
        for name, t in cm.named_parameters():
            rows = range(t.shape[0]) if name == "actor_type_embed" else [None]
            for row in rows:
                with self.subTest(key=name, row=row):
                    saved = t.detach().clone()
                    target = t if row is None else t[row]
                    with torch.no_grad():
                        target.add_(0.2 * max(float(saved.std()) if saved.numel() > 1 else 1.0, 0.05)
                                    * torch.randn(target.shape, generator=gen))
                        out = cm(*inputs)
                        t.copy_(saved)
                    change = max(float((out[k] - base[k]).abs().max()) for k in ("y_hat", "pi", "x_mode"))
                    self.assertGreater(change, 1e-3, f"perturbing {name} does not change the outputs")

    def test_new_mode_embed_only_moves_other_rows(self):
        from sharp_codegen.synthetic_stream import build_stream
        from sharp_codegen.reference.multi_agent import ma_step
        ma = load_ma_checkpoint(rc.random_ma_checkpoint(4))
        batch = build_stream()[0]                     # 2 rows: one scene of 2 agents here
        with torch.no_grad():
            base = ma_step(ma, batch)
            # not a constant shift: the decoder LayerNorms the queries first
            ma.model.decoder.new_mode_embed.weight.add_(0.3 * torch.randn(6, 128, generator=torch.Generator().manual_seed(2)))
            moved = ma_step(ma, batch)
        self.assertTrue(torch.equal(base["y_hat"][0], moved["y_hat"][0]))
        self.assertGreater(float((base["y_hat"][1] - moved["y_hat"][1]).abs().max()), 1e-2)
        self.assertGreater(float((base["world"]["pi"] - moved["world"]["pi"]).abs().max()), 1e-5)


if __name__ == "__main__":
    unittest.main()
