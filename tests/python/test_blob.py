"""Blob writer/reader, converter and generated C++ layout (foundation issue).

Run: PYTHONPATH=codegen /usr/bin/python3 -m unittest discover -s tests/python -p test_blob.py
Uses the fixture checkpoints in $SHARP_TESTDATA when present, otherwise makes
its own with codegen/sharp-random-checkpoint.
"""
import os
import re
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib

import numpy as np
import torch

from sharp_codegen import blob as B
from sharp_codegen import convert as C
from sharp_codegen import emit_cpp_layout
from sharp_codegen import layout as L

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.dirname(__file__))
import expected_tensors  # noqa: E402


import functools


@functools.lru_cache(maxsize=None)
def converted(path):
    return C.convert_file(path)


@functools.lru_cache(maxsize=None)
def fixture_checkpoint(name, seed, *flags):
    d = os.environ.get("SHARP_TESTDATA")
    if d and os.path.exists(os.path.join(d, name + ".ckpt")):
        return os.path.join(d, name + ".ckpt")
    d = tempfile.mkdtemp(prefix="sharp_blob_test_")
    path = os.path.join(d, name + ".ckpt")
    subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-random-checkpoint"),
                    "--seed", str(seed), *flags, path], check=True)
    return path


def checkpoint_key(name):
    """Blob tensor name -> its key in the official checkpoint."""
    return name if name.startswith(L.CONSISTENCY_PREFIX) else "model." + name


class RoundTrip(unittest.TestCase):
    def check(self, ckpt, biased, multi_agent=False):
        data, config = converted(ckpt)
        self.assertEqual(config["biased_interaction"], int(biased))
        self.assertEqual(config["multi_agent"], int(multi_agent))
        cfg, tensors, header = B.read_blob(data)
        self.assertEqual(cfg, {k: v for k, v in config.items()})
        self.assertEqual(header["file_size"], len(data))
        self.assertEqual(struct.unpack_from("<I", data, len(data) - 4)[0], zlib.crc32(data[:-4]) & 0xFFFFFFFF)
        _, expected = expected_tensors.expected_tensors(ckpt)
        self.assertEqual(list(tensors), [n for n, _ in L.resolved_table(config)])
        for name, value in expected.items():
            self.assertEqual(tensors[name].shape, value.shape, name)
            self.assertTrue(np.array_equal(tensors[name], value), name)
        # Unfolded tensors are the checkpoint's bit for bit.
        sd = torch.load(ckpt, map_location="cpu")["state_dict"]
        folded = {conv + s for conv in L.FOLDED_BATCHNORMS.values() for s in (".weight", ".bias")}
        for name in tensors:
            if name not in folded:
                self.assertTrue(np.array_equal(tensors[name], sd[checkpoint_key(name)].numpy()), name)
        # Every checkpoint entry is either in the blob or a folded BatchNorm's.
        bn = {"model." + b for b in L.FOLDED_BATCHNORMS}
        self.assertEqual({k for k in sd if not any(k.startswith(p + ".") for p in bn)},
                         {checkpoint_key(n) for n in tensors})
        return data

    def test_biased(self):
        data = self.check(fixture_checkpoint("rt_seed1", 1), True)
        print(f"AV2 blob size: {len(data)} bytes")

    def test_unbiased(self):
        self.check(fixture_checkpoint("rt_seed2_unbiased", 2, "--no-biased-interaction"), False)

    def test_multi_agent(self):
        ckpt = fixture_checkpoint("rt_ma_seed4", 4, "--multi-agent")
        self.assertEqual(len(torch.load(ckpt, map_location="cpu")["state_dict"]), 431)
        data = self.check(ckpt, True, multi_agent=True)
        _, tensors, _ = B.read_blob(data)
        self.assertEqual(len(tensors), 421)
        ma = [n for n in tensors if n.startswith(L.CONSISTENCY_PREFIX)]
        self.assertEqual(len(ma), 91)
        self.assertIn("decoder.new_mode_embed.weight", tensors)
        # The consistency module comes last, in official state-dict order.
        self.assertEqual(list(tensors)[-91:], ma)
        self.assertEqual(sum(tensors[n].size for n in ma), 1365193)
        print(f"AV2 MA blob size: {len(data)} bytes")

    def test_multi_agent_unbiased(self):
        state = C.load_checkpoint_state(fixture_checkpoint("rt_ma_seed4", 4, "--multi-agent"))
        for i in (0, 1):
            del state[f"scene_interact.inter_blocks.{i}.id_bias_logit"]
        config, tensors = C.convert_state(state)
        self.assertEqual((config["multi_agent"], config["biased_interaction"]), (1, 0))
        self.assertEqual(len(tensors), 419)
        _, back, _ = B.read_blob(B.write_blob(tensors, config))
        self.assertEqual(list(back), [n for n, _ in L.resolved_table(config)])
        self.assertTrue(np.array_equal(back["consitency_module.loc.4.weight"],
                                       state["consitency_module.loc.4.weight"]))

    def test_single_and_multi_agent_blobs_differ_in_variant_and_layout(self):
        sa, _ = converted(fixture_checkpoint("rt_seed1", 1))
        ma, _ = converted(fixture_checkpoint("rt_ma_seed4", 4, "--multi-agent"))
        (sa_cfg, _, sa_hdr), (ma_cfg, _, ma_hdr) = B.read_blob(sa), B.read_blob(ma)
        self.assertEqual(dict(sa_cfg, multi_agent=1), ma_cfg)
        self.assertNotEqual(sa_hdr["layout_hash"], ma_hdr["layout_hash"])
        # The SA blob's layout is the one of before the MA tensors existed (goldens depend on it).
        self.assertEqual(sa_hdr["layout_hash"], 0xC9AE9E1B44A9DDD7)
        self.assertEqual(L.fnv1a64(L.layout_signature(dict(L.AV2, biased_interaction=0))), 0xBAD8FF78E0E1FD88)

    def test_every_byte_flip_in_header_detected(self):
        data, _ = converted(fixture_checkpoint("rt_seed1", 1))
        # The C++ loader test flips every byte of a small blob; here 600
        # positions (header, tables, data, trailer) keep the test quick.
        positions = list(range(0, 128, 7)) + list(range(128, 43000, 1499)) + list(
            range(43000, len(data), len(data) // 13)) + list(range(len(data) - 4, len(data)))
        for i in positions:
            bad = bytearray(data)
            bad[i] ^= 0x01
            with self.assertRaises(B.BlobError, msg=f"byte {i}"):
                B.read_blob(bytes(bad))

    def test_trailing_bytes_rejected(self):
        # As the C++ loader (kBlobTrailingBytes): the blob is exactly file_size bytes.
        data, _ = converted(fixture_checkpoint("rt_seed1", 1))
        for extra in (b"\0", b"\0" * 63, b"\xa5" * 64, data):
            with self.assertRaisesRegex(B.BlobError, f"{len(extra)} trailing byte"):
                B.read_blob(data + extra)
        with self.assertRaisesRegex(B.BlobError, "truncated"):
            B.read_blob(data[:-1])

    def test_emit_cpp_array_holds_the_blob(self):
        data, _ = converted(fixture_checkpoint("rt_seed1", 1))
        src = B.emit_cpp_array(data, "w", "x.bin")
        self.assertIn("alignas(64) extern const uint8_t w[]", src)
        body = src[src.index("{") + 1:src.index("};")]
        parsed = bytes.fromhex(re.sub(r"0x|,|\s", "", body))
        self.assertEqual(parsed, data)
        self.assertIn(f"w_size = {len(data)};", src)


class StrictConversion(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.state = C.load_checkpoint_state(fixture_checkpoint("rt_seed1", 1))

    def test_missing_key_rejected(self):
        s = dict(self.state)
        del s["blocks.2.mlp.fc1.bias"]
        with self.assertRaisesRegex(C.ConvertError, "missing.*blocks.2.mlp.fc1.bias"):
            C.convert_state(s)

    def test_unexpected_key_rejected(self):
        s = dict(self.state)
        s["blocks.9.norm1.weight"] = np.ones(128, np.float32)
        with self.assertRaisesRegex(C.ConvertError, "unexpected.*blocks.9"):
            C.convert_state(s)

    def test_wrong_shape_rejected(self):
        s = dict(self.state)
        s["norm.weight"] = np.ones(127, np.float32)
        with self.assertRaisesRegex(C.ConvertError, "norm.weight"):
            C.convert_state(s)

    def test_wrong_dtype_rejected(self):
        s = dict(self.state)
        s["norm.weight"] = s["norm.weight"].astype(np.float64)
        with self.assertRaisesRegex(C.ConvertError, "dtype"):
            C.convert_state(s)

    def test_consistency_keys_keep_their_prefix_other_prefixes_are_ignored(self):
        d = tempfile.mkdtemp()
        p = os.path.join(d, "ma.ckpt")
        torch.save({"state_dict": {"model.h_proj.weight": torch.zeros(128, 5),
                                   "consitency_module.x": torch.zeros(1), "ema.y": torch.zeros(1)}}, p)
        self.assertEqual(sorted(C.load_checkpoint_state(p)), ["consitency_module.x", "h_proj.weight"])

    def test_sa_checkpoint_with_one_ma_key_is_multi_agent_and_incomplete(self):
        for key, value in (("consitency_module.norm.weight", np.ones(128, np.float32)),
                           ("decoder.new_mode_embed.weight", np.ones((6, 128), np.float32))):
            s = dict(self.state)
            s[key] = value
            with self.assertRaisesRegex(C.ConvertError, "multi-agent model: missing.*consitency_module"):
                C.convert_state(s)

    def test_unknown_pickled_classes_are_tolerated(self):
        # Official Lightning checkpoints pickle callback/config objects whose
        # classes are not installed here; only state_dict matters.
        d = tempfile.mkdtemp()
        mod = os.path.join(d, "lightning_stub_mod.py")
        with open(mod, "w") as f:
            f.write("class Thing:\n    def __init__(self):\n        self.x = 1\n")
        sys.path.insert(0, d)
        import lightning_stub_mod
        p = os.path.join(d, "c.ckpt")
        torch.save({"state_dict": {"model.a": torch.ones(2)}, "callbacks": {"cb": lightning_stub_mod.Thing()}}, p)
        sys.path.remove(d)
        del sys.modules["lightning_stub_mod"]
        os.remove(mod)
        self.assertEqual(list(C.load_checkpoint_state(p)), ["a"])


class StrictMultiAgentConversion(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.state = C.load_checkpoint_state(fixture_checkpoint("rt_ma_seed4", 4, "--multi-agent"))

    def test_complete_state_converts(self):
        config, tensors = C.convert_state(dict(self.state))
        self.assertEqual(config, L.AV2_MA)

    def test_missing_consistency_key_rejected(self):
        for key in ("consitency_module.blocks2.1.attn.in_proj_bias", "consitency_module.pi.4.bias",
                    "decoder.new_mode_embed.weight"):
            s = dict(self.state)
            del s[key]
            with self.assertRaisesRegex(C.ConvertError, "multi-agent model: missing.*" + re.escape(key)):
                C.convert_state(s)

    def test_extra_consistency_key_rejected(self):
        # The last: `model.consistency_module.*` (the correct spelling, under Sharp) is no key of ours.
        for key in ("consitency_module.blocks1.3.norm1.weight", "consitency_module.norm.running_mean",
                    "consistency_module.norm.weight"):
            s = dict(self.state)
            s[key] = np.ones(128, np.float32)
            with self.assertRaisesRegex(C.ConvertError, "multi-agent model: missing \\[\\], unexpected.*"
                                        + re.escape(key)):
                C.convert_state(s)

    def test_consistency_wrong_shape_rejected(self):
        s = dict(self.state)
        s["consitency_module.actor_type_embed"] = np.ones((4, 128), np.float32)
        with self.assertRaisesRegex(C.ConvertError, "consitency_module.actor_type_embed: shape"):
            C.convert_state(s)

    def test_consistency_wrong_dtype_rejected(self):
        s = dict(self.state)
        s["consitency_module.loc.0.bias"] = s["consitency_module.loc.0.bias"].astype(np.float16)
        with self.assertRaisesRegex(C.ConvertError, "consitency_module.loc.0.bias: dtype"):
            C.convert_state(s)

    def test_cli_summary_names_the_variant(self):
        ckpt = fixture_checkpoint("rt_ma_seed4", 4, "--multi-agent")
        out = os.path.join(tempfile.mkdtemp(), "ma.bin")
        r = subprocess.run([sys.executable, os.path.join(ROOT, "codegen", "sharp-convert"), ckpt, out],
                           check=True, capture_output=True, text=True)
        self.assertIn("multi-agent (multi_agent=1)", r.stdout)
        with open(out, "rb") as f:
            self.assertEqual(f.read(), converted(ckpt)[0])


class BlobInfoTool(unittest.TestCase):
    """examples/sharp_blob_info names the variant and matches the right compiled config."""

    def test_variant_and_matching_config(self):
        tool = os.path.join(os.environ.get("SHARP_BUILD_DIR", os.path.join(ROOT, "build")), "examples",
                            "sharp_blob_info")
        if not os.path.exists(tool):
            self.skipTest(f"{tool} is not built")
        d = tempfile.mkdtemp()
        for name, seed, flags, variant, ok in (
                ("rt_seed1", 1, (), "single-agent", "AV2 single-agent, biased interaction"),
                ("rt_ma_seed4", 4, ("--multi-agent",), "multi-agent", "AV2 multi-agent, biased interaction")):
            path = os.path.join(d, name + ".bin")
            with open(path, "wb") as f:
                f.write(converted(fixture_checkpoint(name, seed, *flags))[0])
            r = subprocess.run([tool, path], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertIn(f"variant: {variant}\n", r.stdout)
            self.assertIn(f'against compiled config "{ok}": kOk', r.stdout)
            other = "AV2 single-agent" if variant == "multi-agent" else "AV2 multi-agent"
            self.assertIn(f'against compiled config "{other}, biased interaction": kBlobVariantMismatch',
                          r.stdout)


class BatchNormFolding(unittest.TestCase):
    def test_folded_conv_equals_conv_then_batchnorm(self):
        torch.manual_seed(0)
        conv = torch.nn.Conv1d(3, 16, 1)
        bn = torch.nn.BatchNorm1d(16)
        bn.running_mean.normal_()
        bn.running_var.uniform_(0.5, 2.0)
        bn.weight.data.normal_()
        bn.bias.data.normal_()
        bn.eval()
        x = torch.randn(7, 3, 20)
        ref = bn(conv(x)).detach().numpy()
        w, b = C.fold_batchnorm(conv.weight.detach().numpy(), conv.bias.detach().numpy(),
                                bn.weight.detach().numpy(), bn.bias.detach().numpy(),
                                bn.running_mean.numpy(), bn.running_var.numpy())
        got = torch.nn.functional.conv1d(x, torch.from_numpy(w), torch.from_numpy(b)).numpy()
        self.assertLess(np.abs(got - ref).max(), 1e-5)


class Layout(unittest.TestCase):
    def test_generated_cpp_header_is_up_to_date(self):
        with open(os.path.join(ROOT, "core", "sharp", "blob", "layout.generated.h")) as f:
            self.assertEqual(f.read(), emit_cpp_layout.render(),
                             "regenerate: PYTHONPATH=codegen python3 -m sharp_codegen.emit_cpp_layout "
                             "core/sharp/blob/layout.generated.h")

    def test_layout_covers_the_official_state_dict(self):
        keys = {}
        with open(os.path.join(ROOT, "tests", "data", "STATE_DICT_AV2.txt")) as f:
            for line in f:
                if line.startswith("#") or not line.strip():
                    continue
                k, shape, _dtype, _kind = line.rstrip("\n").split("\t")
                keys[k] = tuple(int(x) for x in re.findall(r"\d+", shape))
        self.assertEqual(len(keys), 339)
        self.assertEqual(C.expected_state_keys(L.AV2), keys)

    def test_layout_covers_the_official_multi_agent_state_dict(self):
        keys = {}
        with open(os.path.join(ROOT, "tests", "data", "STATE_DICT_AV2_MA.txt")) as f:
            for line in f:
                if line.startswith("#") or not line.strip():
                    continue
                k, shape, _dtype, _kind = line.rstrip("\n").split("\t")
                keys[checkpoint_key(k[len("model."):]) if k.startswith("model.") else k] = \
                    tuple(int(x) for x in re.findall(r"\d+", shape))
        self.assertEqual(len(keys), 431)
        self.assertEqual(C.expected_state_keys(L.AV2_MA), {k[len("model."):] if k.startswith("model.") else k: v
                                                          for k, v in keys.items()})
        # In official order: new_mode_embed right after mode_embed, the consistency module last.
        names = [n for n, _ in L.resolved_table(L.AV2_MA)]
        self.assertEqual(names[names.index("decoder.mode_embed.weight") + 1], "decoder.new_mode_embed.weight")
        self.assertEqual(names[-91:], [k for k in keys if k.startswith(L.CONSISTENCY_PREFIX)])
        unbiased = C.expected_state_keys(dict(L.AV2_MA, biased_interaction=0))
        self.assertEqual(len(unbiased), 429)


if __name__ == "__main__":
    unittest.main()
