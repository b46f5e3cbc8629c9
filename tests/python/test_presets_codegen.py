"""Presets on the Python side: layout, converter detection, reference configs.

Cheap (shapes only, no weights drawn): the blob layout of each preset and of
shallower custom networks, sharp-convert's preset detection from a
checkpoint's shapes (with --preset / --num-heads / hyper_parameters), and the
reference configs against layout.PRESETS.
"""
import unittest

import numpy as np

from sharp_codegen import convert as C
from sharp_codegen import layout as L
from sharp_codegen.reference import config as R


def fake_state(config):
    """A checkpoint state of `config` (zeros of the right shapes, BatchNorms included)."""
    return {k: np.zeros(shape, np.float32) for k, shape in C.expected_state_keys(config).items()}


class PresetLayout(unittest.TestCase):
    def test_reference_presets_equal_layout_presets(self):
        for name in ("av2", "av1", "nus"):
            self.assertEqual(R.PRESETS[name].blob_config(), L.PRESETS[name], name)
        self.assertEqual(R.AV2_MA.blob_config(), L.AV2_MA)
        for name in ("av2", "av1", "nus"):
            self.assertEqual(R.from_blob_config(L.PRESETS[name]), R.PRESETS[name])

    def test_official_presets_hold_every_block(self):
        for name in ("av2", "av1", "nus"):
            names = [n for n, _ in L.resolved_table(L.PRESETS[name])]
            self.assertEqual(len(names), 329, name)    # with the two id_bias_logit (327 without)
            self.assertIn("h_embed.3.mlp.fc2.bias", names)

    def test_shallow_custom_holds_its_first_blocks(self):
        c = R.CUSTOM_SMALL.blob_config()
        names = [n for n, _ in L.resolved_table(c)]
        self.assertIn("h_embed.1.norm1.weight", names)
        self.assertNotIn("h_embed.2.norm1.weight", names)
        self.assertNotIn("blocks.2.norm1.weight", names)
        self.assertNotIn("decoder.lane_blks.2.norm1.weight", names)
        self.assertNotIn("target_blocks.1.norm1.weight", names)
        self.assertNotIn("traj_interact.inter_blocks.1.norm1.weight", names)
        self.assertIn("scene_interact.inter_blocks.0.id_bias_logit", names)
        self.assertNotIn("scene_interact.inter_blocks.1.id_bias_logit", names)
        shapes = dict(L.resolved_table(c))
        self.assertEqual(shapes["h_embed.0.attn.in_proj_weight"], (192, 64))
        self.assertEqual(shapes["decoder.mode_embed.weight"], (4, 64))

    def test_depths_outside_the_layout_are_refused(self):
        for key, value in (("encoder_depth", 5), ("decoder_depth", 0), ("interaction_depth", 3)):
            with self.assertRaisesRegex(ValueError, key):
                L.resolved_table(dict(L.AV2, **{key: value}))


class PresetDetection(unittest.TestCase):
    def test_official_presets_are_detected_from_shapes(self):
        for name in ("av2", "av1", "nus"):
            config = C.infer_config(fake_state(L.PRESETS[name]))
            self.assertEqual(config, L.PRESETS[name], name)

    def test_custom_sizes_are_detected_as_custom(self):
        want = R.CUSTOM_SMALL.blob_config()
        got = C.infer_config(fake_state(want), num_heads=4)
        self.assertEqual(got, want)
        # The heads come from the checkpoint's hyper_parameters when present.
        got = C.infer_config(fake_state(want), hyper_parameters={"model": {"num_heads": 4, "dm": "av2"}})
        self.assertEqual(got, want)
        # Without them: the preset's 8 heads (shapes cannot tell).
        self.assertEqual(C.infer_config(fake_state(want))["num_heads"], 8)
        # An official preset with one size changed is custom over that preset's data.
        nus_k3 = dict(L.NUS, num_modes=3)
        got = C.infer_config(fake_state(nus_k3))
        self.assertEqual(got, dict(nus_k3, preset="custom"))

    def test_preset_override_and_refusals(self):
        av1 = fake_state(L.AV1)
        with self.assertRaisesRegex(C.ConvertError, "h_proj input 4 does not match preset av2"):
            C.infer_config(av1, preset="av2")
        with self.assertRaisesRegex(C.ConvertError, "num_heads 3 does not divide embed_dim 128"):
            C.infer_config(av1, num_heads=3)
        odd = fake_state(L.AV1)
        odd["actor_type_embed"] = np.zeros((5, 128), np.float32)
        with self.assertRaisesRegex(C.ConvertError, "no preset for h_proj input 4 / 5 actor types"):
            C.infer_config(odd)
        # hyper_parameters' dm decides where the shapes are ambiguous; --preset wins over it.
        self.assertEqual(C.infer_config(odd, hyper_parameters={"model": {"dm": "av1"}})["preset"], "custom")
        short = fake_state(dict(L.AV1, future_steps=20))
        with self.assertRaisesRegex(C.ConvertError, "leaves no endpoint 29"):
            C.infer_config(short)


if __name__ == "__main__":
    unittest.main()
