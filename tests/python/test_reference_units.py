"""Unit checks of the reference's building blocks (no goldens needed).

Pins the float32 semantics of the relay index, the floor-modulo angle wrap, the
NeRF layout, the written-out attention against torch.nn.MultiheadAttention, and
the dense target-centric computation against the official compressed layout.
"""
import math
import unittest

import numpy as np
import torch

from sharp_codegen.reference import geometry as G
from sharp_codegen.reference.attention import MultiheadAttention
from sharp_codegen.reference.blocks import SelfAttentionBlock
from sharp_codegen.reference.target_centric import compress_target_sets, target_centric_context


def float32_relay_index(step, step_mem, frame_rate=0.1):
    """int((t - t_mem) / frame_rate) - 1, clamped at 0, every operation in float32."""
    t, tm = np.float32(step * 0.1), np.float32(step_mem * 0.1)
    q = np.float32(np.float32(t - tm) / np.float32(frame_rate))
    return max(int(q) - 1, 0)


class Geometry(unittest.TestCase):
    def test_relay_index_is_float32_truncation(self):
        for s in range(10, 110):
            for d in (1, 5, 10, 11, 20):
                idx = G.relay_index(torch.Tensor([(s + d) * 0.1]), torch.Tensor([s * 0.1]), 0.1)
                self.assertEqual(int(idx), float32_relay_index(s + d, s), (s, d))
        # 1 s steps usually give 9, but float32 (1.3 - 0.3) / 0.1 = 9.99999 truncates to 8
        self.assertEqual(int(G.relay_index(torch.Tensor([3.0]), torch.Tensor([2.0]), 0.1)), 9)
        self.assertEqual(int(G.relay_index(torch.Tensor([13 * 0.1]), torch.Tensor([3 * 0.1]), 0.1)), 8)
        self.assertEqual(int(G.relay_index(torch.Tensor([2.1]), torch.Tensor([1.1]), 0.1)), 8)
        self.assertEqual(int(G.relay_index(torch.Tensor([1.0]), torch.Tensor([1.0]), 0.1)), 0)   # clamped

    def test_wrap_angle_is_floor_modulo(self):
        a = torch.tensor([-5.876, 5.876, -math.pi, math.pi, 0.3, -7.0], dtype=torch.float32)
        w = G.wrap_angle(a)
        self.assertTrue(bool(((w >= -math.pi) & (w < math.pi + 1e-6)).all()))
        self.assertAlmostEqual(float(w[0]), -5.876 + 2 * math.pi, places=5)   # C fmod would give -5.876
        self.assertAlmostEqual(float(w[2]), -math.pi, places=6)

    def test_nerf_layout(self):
        pose = torch.tensor([[0.1, -0.2, 3.0, 4.0]])
        code = G.nerf_encoding(pose, 6)
        self.assertEqual(tuple(code.shape), (1, 48))
        for i, f in enumerate([1, 2, 4, 8, 16, 32]):
            self.assertTrue(torch.allclose(code[0, 8 * i:8 * i + 4], torch.sin(pose[0] * f)))
            self.assertTrue(torch.allclose(code[0, 8 * i + 4:8 * i + 8], torch.cos(pose[0] * f)))
        zero = G.nerf_encoding(torch.zeros(1, 4), 6)
        self.assertEqual(float(zero.sum()), 24.0)     # nerf(0) is not zero: cos terms are 1

    def test_reprojection_anchor_and_rotation(self):
        glo = torch.randn(1, 2, 100, 2, generator=torch.Generator().manual_seed(0))
        theta = torch.tensor([0.7])
        rot = G.rotation_matrix(theta)
        out = G.reproject_previous_predictions(glo, torch.tensor([9]), rot)
        self.assertTrue(torch.allclose(out[:, :, 9], torch.zeros(1, 2, 2), atol=1e-6))
        c, s = math.cos(0.7), math.sin(0.7)
        d = glo[0, 1, 50] - glo[0, 1, 9]
        expected = torch.tensor([d[0] * c + d[1] * s, -d[0] * s + d[1] * c])
        self.assertTrue(torch.allclose(out[0, 1, 50], expected, atol=1e-5))


class Attention(unittest.TestCase):
    def test_matches_torch_multihead_attention(self):
        g = torch.Generator().manual_seed(1)
        mine = MultiheadAttention(32, 4)
        ref = torch.nn.MultiheadAttention(32, 4, batch_first=True)
        with torch.no_grad():
            for p in mine.parameters():
                p.copy_(torch.randn(p.shape, generator=g) * 0.3)
        ref.load_state_dict(mine.state_dict(), strict=True)
        ref.eval()
        q, kv = torch.randn(3, 5, 32, generator=g), torch.randn(3, 7, 32, generator=g)
        kpm = torch.zeros(3, 7, dtype=torch.bool)
        kpm[0, 5:] = True
        kpm[2, 1:3] = True
        bias = torch.randn(3, 5, 7, generator=g)
        with torch.no_grad():
            got = mine(q, kv, kv, key_padding_mask=kpm, attn_bias=bias)
            exp = ref(q, kv, kv, key_padding_mask=kpm, attn_mask=bias.repeat_interleave(4, dim=0))[0]
        self.assertLess(float((got - exp).abs().max()), 1e-5)


class TargetCentric(unittest.TestCase):
    def test_dense_equals_official_compressed_layout(self):
        g = torch.Generator().manual_seed(2)
        torch.manual_seed(2)
        D, B, K, S = 32, 2, 3, 9
        pos_embed = torch.nn.Sequential(torch.nn.Linear(4, D), torch.nn.GELU(), torch.nn.Linear(D, D))
        center_embed = torch.nn.Sequential(torch.nn.Linear(2, D), torch.nn.GELU(), torch.nn.Linear(D, D))
        blocks = [SelfAttentionBlock(D, 4, 64) for _ in range(2)]
        norm = torch.nn.LayerNorm(D)
        tokens = torch.randn(B, S, D, generator=g)
        valid = torch.ones(B, S, dtype=torch.bool)
        valid[1, 6:] = False
        centers = torch.randn(B, S, 2, generator=g) * 25
        angles = torch.randn(B, S, generator=g)
        previous = torch.randn(B, K, 100, 2, generator=g) * 10
        with torch.no_grad():
            ctx = target_centric_context(tokens, valid, centers, angles, previous, pos_embed, blocks, norm,
                                         center_embed, 59, 4, 30.0)
            feats, mask = compress_target_sets(ctx)
            # the official way: gather the members, pad, run the blocks with the padding masked
            endpoint = previous[:, :, 59]
            heading = torch.atan2(previous[:, :, 59, 1] - previous[:, :, 55, 1],
                                  previous[:, :, 59, 0] - previous[:, :, 55, 0])
            rel = centers[:, None] - endpoint[:, :, None]
            ang = angles[:, None] - heading[:, :, None]
            x = tokens[:, None] + pos_embed(torch.cat([rel, ang.cos()[..., None], ang.sin()[..., None]], -1))
            x[:, 0] = 0
            inside = ~(~valid[:, None] | (rel.norm(dim=-1) > 30))
            inside[:, :, 0] = True
            seqs = [x.reshape(B * K, S, D)[i][inside.reshape(B * K, S)[i]] for i in range(B * K)]
            comp = torch.nn.utils.rnn.pad_sequence(seqs, batch_first=True)
            pad = torch.nn.utils.rnn.pad_sequence([torch.zeros(len(s), dtype=torch.bool) for s in seqs],
                                                  batch_first=True, padding_value=True)
            for blk in blocks:
                comp = blk(comp, key_padding_mask=pad)
            comp = norm(comp) + center_embed(endpoint).reshape(B * K, 1, D)
        self.assertTrue(torch.equal(mask, pad))
        self.assertLess(float((feats[~mask] - comp[~pad]).abs().max()), 1e-5)
        self.assertTrue(bool((ctx.outside.sum(-1) > 0).any()), "test data should leave some tokens out")


if __name__ == "__main__":
    unittest.main()
