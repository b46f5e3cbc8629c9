"""codegen/sharp-pack: the packed weight panels companion (docs/packed_weights.md)
and, with --single-file, the single-file panel form of the blob (docs/blob_format.md).

Run: PYTHONPATH=codegen /usr/bin/python3 -m unittest discover -s tests/python -p test_pack.py
The C++ side (loader, refusals, panels equal to PackWeights, same bits) is
tests/cpp/test_packed_weights.cpp and test_blob_panel_form.cpp; this checks
the writers against a naive reading of the layout and the tool's refusals.
"""
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

from sharp_codegen import blob as B
from sharp_codegen import layout as L
from sharp_codegen import pack as P
from sharp_codegen import panels

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TOOL = os.path.join(ROOT, "codegen", "sharp-pack")


def fixture_blob():
    d = os.environ.get("SHARP_TESTDATA")
    path = os.path.join(d, "rt_seed1.bin") if d else ""
    return path if path and os.path.exists(path) else None


class PackMatrixTest(unittest.TestCase):
    def test_panel_layout_element_by_element(self):
        # Element (p, j) of W^T at panel j // 64, row p, column j % 64; zero past n.
        rng = np.random.default_rng(3)
        for n, k in [(1, 5), (63, 7), (64, 3), (65, 2), (200, 9)]:
            w = rng.standard_normal((n, k)).astype(np.float32)
            got = P.pack_matrix(w)
            self.assertEqual(got.size, P.packed_floats(n, k))
            for j in range(-(-n // 64) * 64):
                for p in range(k):
                    want = w[j, p] if j < n else 0.0
                    self.assertEqual(got[(j // 64) * 64 * k + p * 64 + j % 64], want, (n, k, j, p))
            np.testing.assert_array_equal(panels.unpack_matrix(got, n, k), w)

    def test_gemm_weights_are_the_linear_and_attention_weights(self):
        names = L.gemm_names()
        self.assertIn("h_embed.0.attn.in_proj_weight", names)
        self.assertIn("lane_embed.second_conv.0.weight", names)
        self.assertIn("consitency_module.pi.4.weight", names)
        for embedding in ("actor_type_embed", "lane_type_embed", "decoder.mode_embed.weight",
                          "decoder.new_mode_embed.weight", "consitency_module.actor_type_embed"):
            self.assertNotIn(embedding, names)
        self.assertTrue(all(n.endswith("weight") for n in names))


@unittest.skipUnless(fixture_blob(), "needs $SHARP_TESTDATA/rt_seed1.bin (make_test_blobs)")
class PackFileTest(unittest.TestCase):
    def setUp(self):
        with open(fixture_blob(), "rb") as f:
            self.blob = f.read()

    def test_round_trip_names_the_blob(self):
        data = P.write_pack(self.blob)
        fields, mats = P.read_pack(data)
        _, tensors, header = B.read_blob(self.blob)
        self.assertEqual(fields["blob_crc32"], header["crc32"])
        self.assertEqual(fields["blob_file_size"], header["file_size"])
        self.assertEqual(fields["blob_layout_hash"], header["layout_hash"])
        self.assertEqual(fields["panel"], 64)
        self.assertEqual(fields["data_offset"] % 64, 0)
        two_d = {n for n, t in tensors.items() if t.ndim >= 2}
        self.assertEqual(set(mats), two_d)
        w = tensors["decoder.loc.2.weight"]
        np.testing.assert_array_equal(mats["decoder.loc.2.weight"], P.pack_matrix(w.reshape(w.shape[0], -1)))
        self.assertEqual(P.write_pack(self.blob), data)  # deterministic

    def test_tool_writes_and_refuses(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "w.pack")
            r = subprocess.run([sys.executable, TOOL, fixture_blob(), out, "--emit-cpp", os.path.join(d, "w.cpp")],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out, "rb") as f:
                self.assertEqual(f.read(), P.write_pack(self.blob))
            with open(os.path.join(d, "w.cpp")) as f:
                self.assertIn("alignas(64) extern const uint8_t sharp_packed_weights[]", f.read())
            bad = os.path.join(d, "bad.bin")
            with open(bad, "wb") as f:
                f.write(self.blob[:-1] + bytes([self.blob[-1] ^ 1]))
            out2 = os.path.join(d, "bad.pack")
            r = subprocess.run([sys.executable, TOOL, bad, out2], capture_output=True, text=True)
            self.assertEqual(r.returncode, 1)
            self.assertIn("CRC", r.stderr)
            self.assertFalse(os.path.exists(out2))
            self.assertEqual(sorted(os.listdir(d)), ["bad.bin", "w.cpp", "w.pack"])


@unittest.skipUnless(fixture_blob(), "needs $SHARP_TESTDATA/rt_seed1.bin (make_test_blobs)")
class SingleFileTest(unittest.TestCase):
    def setUp(self):
        with open(fixture_blob(), "rb") as f:
            self.blob = f.read()

    def test_holds_the_blob_with_its_gemm_weights_as_panels(self):
        data = P.write_single_file(self.blob)
        self.assertEqual(data[:8], L.PANEL_MAGIC)
        self.assertEqual(data[120:128], bytes([64, 0, 0, 0, 0, 0, 0, 0]))
        config, tensors, header = B.read_blob(data)  # read back unpacked
        config0, tensors0, _ = B.read_blob(self.blob)
        self.assertEqual(config, config0)
        self.assertEqual(list(tensors), list(tensors0))
        for name, t in tensors0.items():
            np.testing.assert_array_equal(tensors[name].view(np.uint32), t.view(np.uint32), name)
        self.assertEqual(header["panel"], 64)
        self.assertEqual(header["layout_hash"], L.fnv1a64(L.layout_signature(config, panel=64)))
        self.assertNotEqual(header["layout_hash"], L.fnv1a64(L.layout_signature(config)))
        self.assertIn(b"h_proj.weight:p64:128x5\n", L.layout_signature(config, panel=64))
        self.assertEqual(P.write_single_file(self.blob), data)  # deterministic

    def test_tool_writes_it_and_refuses_it_as_input(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "w.bin")
            r = subprocess.run([sys.executable, TOOL, "--single-file", fixture_blob(), out,
                                "--emit-cpp", os.path.join(d, "w.cpp")], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out, "rb") as f:
                self.assertEqual(f.read(), P.write_single_file(self.blob))
            with open(os.path.join(d, "w.cpp")) as f:
                src = f.read()
            self.assertIn("alignas(64) extern const uint8_t sharp_weights[]", src)
            self.assertIn("sharp::LoadWeightBlob(sharp_weights", src)
            for args in (["--single-file", out, os.path.join(d, "again.bin")], [out, os.path.join(d, "w.pack")]):
                r = subprocess.run([sys.executable, TOOL] + args, capture_output=True, text=True)
                self.assertEqual(r.returncode, 1)
                self.assertIn("single-file panel form", r.stderr)
            self.assertEqual(sorted(os.listdir(d)), ["w.bin", "w.cpp"])


if __name__ == "__main__":
    unittest.main()
