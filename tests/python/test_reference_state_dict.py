"""State-dict layout of the PyTorch reference and of the random checkpoints.

Checks, against tests/data/STATE_DICT_AV2.txt (the 339 keys, shapes and dtypes of
the official AV2 single-agent model, copied verbatim from shared/), that the
reference's state dict and the random checkpoints match key for key, in order;
that random checkpoints load strictly in both biased_interaction settings; that
no tensor of a random checkpoint is left constant; and that perturbing tensors
of every kind changes the outputs of a 3-step stream.

Run: PYTHONPATH=codegen /usr/bin/python3 -m unittest discover -s tests/python -p 'test_reference*.py' -v
"""
import os
import shutil
import tempfile
import unittest

import numpy as np
import torch

from sharp_codegen import random_checkpoint as rc
from sharp_codegen import synthetic_stream as ss
from sharp_codegen.reference import AV2, SharpReference, load_reference_checkpoint

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")
ID_BIAS_KEYS = ("scene_interact.inter_blocks.0.id_bias_logit", "scene_interact.inter_blocks.1.id_bias_logit")


def official_layout():
    """[(key, shape tuple, dtype name)] from STATE_DICT_AV2.txt."""
    rows = []
    with open(os.path.join(DATA, "STATE_DICT_AV2.txt")) as f:
        for line in f:
            if not line.strip() or line.startswith("#"):
                continue
            key, shape, dtype, _kind = line.rstrip("\n").split("\t")
            dims = tuple(int(d) for d in shape.strip("[]").split(",") if d.strip())
            rows.append((key, dims, dtype))
    return rows


def layout_of(state_dict, prefix=""):
    return [(k[len(prefix):], tuple(v.shape), str(v.dtype).replace("torch.", "")) for k, v in state_dict.items()]


def expected_layout(biased):
    rows = official_layout()
    return rows if biased else [r for r in rows if r[0] not in ID_BIAS_KEYS]


def stream_outputs(model, stream):
    with torch.no_grad():
        outs = model.run_stream(stream)
    return [{"y_hat": o["y_hat"], "pi": o["pi"], "y_hat_others": o["y_hat_others"],
             "x_encoder": o["memory"]["x_encoder"], "x_mode": o["memory"]["x_mode"]} for o in outs]


def max_change(a, b):
    return max(float((x[k] - y[k]).abs().max()) for x, y in zip(a, b) for k in x)


class StateDictLayout(unittest.TestCase):
    def test_official_file_counts(self):
        rows = official_layout()
        self.assertEqual(len(rows), 339)
        self.assertEqual(sum(int(np.prod(s)) for _, s, _ in rows), 4636381)

    def test_reference_matches_official_layout(self):
        for biased in (True, False):
            with self.subTest(biased_interaction=biased):
                sd = SharpReference(AV2.with_(biased_interaction=biased)).state_dict()
                self.assertEqual(layout_of(sd), expected_layout(biased))
        sd = SharpReference(AV2).state_dict()
        self.assertEqual(len(sd), 339)
        self.assertEqual(sum(v.numel() for v in sd.values()), 4636381)


class RandomCheckpoint(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_checkpoint_format_and_strict_load(self):
        for biased in (True, False):
            with self.subTest(biased_interaction=biased):
                path = os.path.join(self.tmp, f"r_{int(biased)}.ckpt")
                digest = rc.write_random_checkpoint(path, seed=5, biased_interaction=biased)
                ckpt = torch.load(path, map_location="cpu")
                for key in ("state_dict", "epoch", "global_step", "pytorch-lightning_version", "hyper_parameters"):
                    self.assertIn(key, ckpt)
                self.assertTrue(all(k.startswith("model.") for k in ckpt["state_dict"]))
                self.assertEqual(layout_of(ckpt["state_dict"], "model."), expected_layout(biased))
                self.assertEqual(rc.state_dict_sha256(ckpt["state_dict"]), digest)
                model = load_reference_checkpoint(path)      # strict=True inside
                self.assertEqual(model.config.biased_interaction, biased)
                self.assertEqual(layout_of(model.state_dict()), expected_layout(biased))
                for k, v in model.state_dict().items():
                    self.assertTrue(torch.equal(v, ckpt["state_dict"]["model." + k]), k)

    def test_strict_load_rejects_wrong_layout(self):
        sd = rc.random_state_dict(5, biased_interaction=False)
        with self.assertRaises(RuntimeError):
            SharpReference(AV2.with_(biased_interaction=True)).load_state_dict(sd, strict=True)

    def test_deterministic(self):
        a, b, c = rc.random_state_dict(7), rc.random_state_dict(7), rc.random_state_dict(8)
        self.assertEqual(rc.state_dict_sha256(a), rc.state_dict_sha256(b))
        self.assertNotEqual(rc.state_dict_sha256(a), rc.state_dict_sha256(c))
        u = rc.random_state_dict(7, biased_interaction=False)
        for k, v in u.items():      # the unbiased variant = the biased one minus the id_bias_logit keys
            self.assertTrue(torch.equal(v, a[k]), k)

    def test_no_tensor_left_constant(self):
        for k, v in rc.random_state_dict(1).items():
            if v.numel() > 1:
                self.assertGreater(float(v.float().std()), 0.0, f"{k} is constant")
            elif k.endswith("num_batches_tracked"):
                self.assertEqual(v.dtype, torch.int64)
                self.assertNotEqual(int(v), 0, k)
            else:
                self.assertNotEqual(float(v), 0.0, f"{k} equals its official init value")
        # tensors the official init sets to a constant must move away from it
        sd = rc.random_state_dict(1)
        self.assertGreater(float(sd["scene_interact.mln.gamma.weight"].abs().max()), 0.01)
        self.assertGreater(float(sd["traj_interact.mln.beta.weight"].abs().max()), 0.01)
        self.assertGreater(float((sd["lane_embed.first_conv.1.running_var"] - 1).abs().max()), 0.1)
        self.assertGreater(float((sd["norm.weight"] - 1).abs().max()), 0.05)


class EveryTensorMatters(unittest.TestCase):
    """Perturbing a tensor must change the outputs of the 3-step stream (so a port that ignores it fails)."""

    REQUIRED = (
        "actor_type_embed", "lane_type_embed", "decoder.mode_embed.weight",
        "scene_interact.mln.gamma.weight", "scene_interact.mln.gamma.bias",
        "scene_interact.mln.beta.weight", "scene_interact.mln.beta.bias", "scene_interact.mln.reduce.0.weight",
        "traj_interact.mln.gamma.weight", "traj_interact.mln.beta.weight", "traj_interact.mln.reduce.0.bias",
        *ID_BIAS_KEYS,
        "lane_embed.first_conv.1.running_mean", "lane_embed.first_conv.1.running_var",
        "lane_embed.second_conv.1.running_mean", "lane_embed.second_conv.1.running_var",
        "lane_embed.first_conv.1.weight", "lane_embed.second_conv.1.bias",
        "h_embed.0.norm1.weight", "blocks.3.norm2.bias", "norm.weight", "target_norm.bias",
        "decoder.lane_blks.0.normk.weight", "decoder.lane_blks.1.normkv.bias", "decoder.target_blks.2.normk.weight",
        "decoder.target_blks.0.norm1.bias", "target_blocks.1.attn.in_proj_bias", "target_pos_embed.0.weight",
        "target_center_embed.2.bias", "traj_embed.0.weight", "stream_loc.4.bias", "dense_predictor.2.weight",
        "decoder.pi.2.bias", "decoder.loc.2.bias", "h_proj.weight", "pos_embed.2.bias",
    )

    @classmethod
    def setUpClass(cls):
        cls.sd = rc.random_state_dict(1)
        cls.model = SharpReference(AV2)
        cls.model.load_state_dict(cls.sd)
        cls.stream = ss.build_stream()
        cls.base = stream_outputs(cls.model, cls.stream)

    def selected_keys(self):
        keys = [k for k in self.sd if not k.endswith("num_batches_tracked")]
        return list(dict.fromkeys(list(self.REQUIRED) + keys[::10]))

    def test_perturbations_change_outputs(self):
        gen = torch.Generator().manual_seed(0)
        params = dict(self.model.named_parameters())
        params.update(dict(self.model.named_buffers()))
        keys = self.selected_keys()
        self.assertGreaterEqual(len(keys), 60)
        for key in keys:
            with self.subTest(key=key):
                t = params[key]
                saved = t.detach().clone()
                scale = max(float(saved.float().std()) if t.numel() > 1 else 1.0, 0.05)
                with torch.no_grad():
                    t.add_(0.2 * scale * torch.randn(t.shape, generator=gen))
                try:
                    change = max_change(stream_outputs(self.model, self.stream), self.base)
                finally:
                    with torch.no_grad():
                        t.copy_(saved)
                self.assertGreater(change, 1e-3, f"perturbing {key} does not change the outputs")


if __name__ == "__main__":
    unittest.main()
