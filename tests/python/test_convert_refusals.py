"""sharp-convert refuses what it cannot convert exactly.

Every refusal must be: exit status 1, exactly one line on stderr that names
the cause (the key, for a bad tensor), and no output file left behind (no
partial OUT, no temporary, an existing OUT untouched). Covered: missing and
extra keys, wrong shapes, wrong dtypes, non-tensor values, non-finite values
(weights, BatchNorm statistics, and a fold that overflows float32 from finite
inputs), single- and multi-agent checkpoints, files that are not
checkpoints, and outputs that cannot be written (also with --emit-cpp, and a
failure between the two renames).

The CLI runs in this process (its main(), loaded from codegen/sharp-convert)
so that a case costs a checkpoint save and a conversion, not a torch import;
one case also runs it as a real subprocess.

Run: PYTHONPATH=codegen /usr/bin/python3 -m unittest discover -s tests/python -p test_convert_refusals.py
Uses $SHARP_TESTDATA/rt_seed1.ckpt and rt_ma_seed4.ckpt when present, else
makes them with sharp_codegen.random_checkpoint.
"""
import contextlib
import functools
import importlib.machinery
import importlib.util
import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest
from unittest import mock

import numpy as np
import torch

from sharp_codegen import convert as C
from sharp_codegen import random_checkpoint as R

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.path.join(ROOT, "codegen", "sharp-convert")


def _load_cli():
    loader = importlib.machinery.SourceFileLoader("sharp_convert_cli", CLI)
    spec = importlib.util.spec_from_loader(loader.name, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


cli = _load_cli()
_TMP = tempfile.mkdtemp(prefix="sharp_convert_refusals_")


def tearDownModule():
    shutil.rmtree(_TMP, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def fixture(name, seed, multi_agent):
    """Path of a valid checkpoint (the fixture's, or one written here)."""
    d = os.environ.get("SHARP_TESTDATA")
    if d and os.path.exists(os.path.join(d, name + ".ckpt")):
        return os.path.join(d, name + ".ckpt")
    path = os.path.join(_TMP, name + ".ckpt")
    R.write_random_checkpoint(path, seed, multi_agent=multi_agent)
    return path


def sa_path():
    return fixture("rt_seed1", 1, False)


def ma_path():
    return fixture("rt_ma_seed4", 4, True)


@functools.lru_cache(maxsize=None)
def _loaded(path):
    return torch.load(path, map_location="cpu")


def modified(path, edit):
    """A copy of the checkpoint at `path` with `edit(state_dict)` applied, written to a new file."""
    ckpt = dict(_loaded(path))
    ckpt["state_dict"] = type(ckpt["state_dict"])(
        (k, v.clone() if isinstance(v, torch.Tensor) else v) for k, v in ckpt["state_dict"].items())
    edit(ckpt["state_dict"])
    fd, out = tempfile.mkstemp(suffix=".ckpt", dir=_TMP)
    os.close(fd)
    torch.save(ckpt, out)
    return out


def run_cli(*args):
    """(exit status, stdout, stderr) of sharp-convert's main() with these arguments."""
    out, err = io.StringIO(), io.StringIO()
    with mock.patch.object(sys, "argv", ["sharp-convert", *args]), \
            contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main()
    return rc, out.getvalue(), err.getvalue()


class Refusal(unittest.TestCase):
    def assertRefused(self, ckpt, pattern, emit_cpp=False, out_name="out.bin"):
        """Converts into an empty directory; checks status 1, one stderr line
        matching `pattern`, an empty directory afterwards. Returns the line."""
        d = tempfile.mkdtemp(dir=_TMP)
        out = os.path.join(d, out_name)
        args = [ckpt, out] + (["--emit-cpp", os.path.join(d, "out.cpp")] if emit_cpp else [])
        rc, stdout, stderr = run_cli(*args)
        self.assertEqual(rc, 1, stderr)
        self.assertEqual(stdout, "")
        lines = stderr.splitlines()
        self.assertEqual(len(lines), 1, stderr)
        self.assertTrue(lines[0].startswith("sharp-convert: error: "), lines[0])
        self.assertRegex(lines[0], pattern)
        self.assertEqual(os.listdir(d), [], "output or temporary left behind")
        return lines[0]

    def assertConverts(self, ckpt):
        d = tempfile.mkdtemp(dir=_TMP)
        rc, _, stderr = run_cli(ckpt, os.path.join(d, "out.bin"), "--quiet")
        self.assertEqual(rc, 0, stderr)
        self.assertEqual(os.listdir(d), ["out.bin"])


def _set(key, value):
    def edit(sd):
        sd[key] = value
    return edit


def _delete(key):
    def edit(sd):
        del sd[key]
    return edit


def _poke(key, index, value):
    def edit(sd):
        sd[key][index] = value
    return edit


class SingleAgentKeysShapesDtypes(Refusal):
    def test_missing_key(self):
        for key in ("model.blocks.2.mlp.fc1.bias", "model.lane_embed.second_conv.1.running_var",
                    "model.lane_embed.first_conv.1.num_batches_tracked"):
            with self.subTest(key=key):
                name = key[len("model."):]
                line = self.assertRefused(modified(sa_path(), _delete(key)),
                                          r"single-agent model: missing \['" + re.escape(name) + r"'\]")
                self.assertIn("unexpected []", line)

    def test_extra_key(self):
        for key in ("model.blocks.9.norm1.weight", "model.lane_embed.first_conv.1.momentum"):
            with self.subTest(key=key):
                self.assertRefused(modified(sa_path(), _set(key, torch.ones(128))),
                                   r"missing \[\], unexpected \['" + re.escape(key[len("model."):]) + r"'\]")

    def test_wrong_shape(self):
        for key, shape in (("model.norm.weight", (127,)), ("model.decoder.loc.2.weight", (200, 255)),
                           ("model.lane_embed.first_conv.1.running_mean", (128, 1)),
                           ("model.scene_interact.inter_blocks.1.id_bias_logit", (1,))):
            with self.subTest(key=key):
                self.assertRefused(modified(sa_path(), _set(key, torch.zeros(shape))),
                                   re.escape(key[len("model."):]) + r": shape \(.*\) != expected")

    def test_wrong_dtype(self):
        for dtype in (torch.float64, torch.float16, torch.int32):
            with self.subTest(dtype=dtype):
                self.assertRefused(
                    modified(sa_path(), _set("model.norm.weight", torch.ones(128, dtype=dtype))),
                    r"norm\.weight: dtype (float64|float16|int32), expected float32")
        # A dtype numpy cannot hold at all.
        self.assertRefused(
            modified(sa_path(), _set("model.h_proj.bias", torch.ones(128, dtype=torch.bfloat16))),
            r"h_proj\.bias: dtype torch\.bfloat16 .*expected torch\.float32")
        self.assertRefused(
            modified(sa_path(), _set("model.lane_embed.first_conv.1.running_var",
                                     torch.ones(128, dtype=torch.float64))),
            r"lane_embed\.first_conv\.1\.running_var: dtype float64")

    def test_value_that_is_not_a_tensor(self):
        self.assertRefused(modified(sa_path(), _set("model.norm.weight", [1.0] * 128)),
                           r"norm\.weight: a list, not a tensor")


class NonFiniteWeights(Refusal):
    def test_non_finite_weights_and_batchnorm_statistics(self):
        cases = [
            ("model.h_proj.weight", (3, 2), float("nan"), r"\(3, 2\)"),
            ("model.decoder.loc.2.bias", 199, float("inf"), r"inf at index \(199,\)"),
            ("model.blocks.0.attn.in_proj_weight", (383, 127), float("-inf"), r"-inf at index \(383, 127\)"),
            ("model.scene_interact.inter_blocks.0.id_bias_logit", (), float("nan"), r"nan at index \(\)"),
            ("model.lane_embed.first_conv.1.weight", 7, float("-inf"), r"\(7,\)"),
            ("model.lane_embed.first_conv.1.bias", 0, float("nan"), r"\(0,\)"),
            ("model.lane_embed.first_conv.1.running_mean", 127, float("nan"), r"\(127,\)"),
            ("model.lane_embed.second_conv.1.running_var", 3, float("inf"), r"\(3,\)"),
            ("model.lane_embed.first_conv.0.weight", (5, 1, 0), float("nan"), r"\(5, 1, 0\)"),
        ]
        for key, index, value, where in cases:
            with self.subTest(key=key):
                self.assertRefused(modified(sa_path(), _poke(key, index, value)),
                                   re.escape(key[len("model."):]) + r": 1 non-finite value\(s\), the first .*"
                                   + where)

    def test_counts_every_non_finite_value(self):
        def edit(sd):
            sd["model.norm.bias"][10:20] = float("nan")
        self.assertRefused(modified(sa_path(), edit), r"norm\.bias: 10 non-finite value\(s\), the first nan "
                           r"at index \(10,\)")

    def test_fold_that_is_not_finite(self):
        # Finite inputs whose folded convolution is not: running_var + eps <= 0 ...
        self.assertRefused(
            modified(sa_path(), _poke("model.lane_embed.first_conv.1.running_var", 5, -1.0)),
            r"lane_embed\.first_conv\.0\.weight folded with lane_embed\.first_conv\.1: 3 non-finite value\(s\), "
            r"the first nan at index \(5, 0, 0\)")
        # ... or a scale beyond float32 (3e38 / sqrt(1e-5) ~ 1e41).
        def overflow(sd):
            sd["model.lane_embed.second_conv.1.weight"][9] = 3e38
            sd["model.lane_embed.second_conv.1.running_var"][9] = 0.0
        self.assertRefused(modified(sa_path(), overflow),
                           r"lane_embed\.second_conv\.0\.weight folded with lane_embed\.second_conv\.1: "
                           r"\d+ non-finite value\(s\), the first -?inf at index \(9, ")

    def test_extreme_but_finite_weights_convert(self):
        # The check is for non-finite values only: float32 max is a weight like any other.
        self.assertConverts(modified(sa_path(), _poke("model.norm.weight", 0, float(np.finfo(np.float32).max))))


class MultiAgentRefusals(Refusal):
    def test_missing_extra_shape_dtype(self):
        ma = ma_path()
        self.assertRefused(modified(ma, _delete("consitency_module.blocks2.1.attn.in_proj_bias")),
                           r"multi-agent model: missing \['consitency_module\.blocks2\.1\.attn\.in_proj_bias'\]")
        self.assertRefused(modified(ma, _delete("model.decoder.new_mode_embed.weight")),
                           r"multi-agent model: missing \['decoder\.new_mode_embed\.weight'\]")
        self.assertRefused(modified(ma, _set("consitency_module.blocks1.3.norm1.weight", torch.ones(128))),
                           r"multi-agent model: missing \[\], unexpected \['consitency_module\.blocks1\.3\.norm1")
        self.assertRefused(modified(ma, _set("consitency_module.actor_type_embed", torch.ones(4, 128))),
                           r"consitency_module\.actor_type_embed: shape \(4, 128\) != expected \(3, 128\)")
        self.assertRefused(modified(ma, _set("consitency_module.loc.0.bias",
                                             torch.ones(256, dtype=torch.float16))),
                           r"consitency_module\.loc\.0\.bias: dtype float16, expected float32")

    def test_non_finite(self):
        ma = ma_path()
        self.assertRefused(modified(ma, _poke("consitency_module.pi.4.weight", (0, 17), float("nan"))),
                           r"consitency_module\.pi\.4\.weight: 1 non-finite value\(s\), the first nan at "
                           r"index \(0, 17\)")
        self.assertRefused(modified(ma, _poke("model.decoder.new_mode_embed.weight", (5, 0), float("inf"))),
                           r"decoder\.new_mode_embed\.weight: 1 non-finite .* \(5, 0\)")
        self.assertRefused(modified(ma, _poke("consitency_module.blocks1.2.norm2.bias", 1, float("-inf"))),
                           r"consitency_module\.blocks1\.2\.norm2\.bias: 1 non-finite")
        self.assertRefused(modified(ma, _poke("model.lane_embed.first_conv.1.running_var", 0, float("nan"))),
                           r"lane_embed\.first_conv\.1\.running_var: 1 non-finite")


class NotACheckpoint(Refusal):
    def _file(self, name, data):
        path = os.path.join(tempfile.mkdtemp(dir=_TMP), name)
        with open(path, "wb") as f:
            f.write(data)
        return path

    def test_files_that_are_not_checkpoints(self):
        rng = np.random.default_rng(0)
        with open(sa_path(), "rb") as f:
            head = f.read(100000)
        for name, data in (("empty.ckpt", b""), ("random.ckpt", rng.bytes(4096)),
                           ("text.ckpt", b"model.h_proj.weight: 1 2 3\n"), ("truncated.ckpt", head)):
            with self.subTest(name=name):
                self.assertRefused(self._file(name, data), re.escape(name) + r": not a PyTorch checkpoint")
        # A weight blob given as the checkpoint (a plausible mix-up).
        d = tempfile.mkdtemp(dir=_TMP)
        blob = os.path.join(d, "w.bin")
        self.assertEqual(run_cli(sa_path(), blob, "--quiet")[0], 0)
        self.assertRefused(blob, r"w\.bin: not a PyTorch checkpoint")

    def test_torch_files_that_are_not_lightning_checkpoints(self):
        state = _loaded(sa_path())["state_dict"]
        for name, obj in (("list.ckpt", [1, 2, 3]), ("tensor.ckpt", torch.zeros(3)),
                          ("bare_state_dict.ckpt", dict(state)),
                          ("state_dict_not_a_dict.ckpt", {"state_dict": [1, 2]})):
            with self.subTest(name=name):
                path = os.path.join(tempfile.mkdtemp(dir=_TMP), name)
                torch.save(obj, path)
                self.assertRefused(path, re.escape(name) + r": not a Lightning checkpoint")
        path = os.path.join(tempfile.mkdtemp(dir=_TMP), "no_model.ckpt")
        torch.save({"state_dict": {"ema.h_proj.weight": torch.zeros(128, 5)}}, path)
        self.assertRefused(path, r"checkpoint lacks 'h_proj\.weight'")
        self.assertRefused(modified(sa_path(), _set("model.h_proj.weight", torch.zeros(640))),
                           r"cannot infer the configuration")

    def test_checkpoint_path_that_cannot_be_read(self):
        self.assertRefused(os.path.join(_TMP, "does_not_exist.ckpt"),
                           r"does_not_exist\.ckpt: No such file or directory")
        self.assertRefused(tempfile.mkdtemp(dir=_TMP), r": Is a directory")

    def test_as_a_real_process(self):
        # Exit status and stderr of the script itself (sys.exit(main())).
        d = tempfile.mkdtemp(dir=_TMP)
        path = self._file("random.ckpt", b"\x80\x02not a pickle")
        r = subprocess.run([sys.executable, CLI, path, os.path.join(d, "out.bin"), "--emit-cpp",
                            os.path.join(d, "out.cpp")], capture_output=True, text=True)
        self.assertEqual(r.returncode, 1)
        self.assertEqual(r.stdout, "")
        self.assertEqual(len(r.stderr.splitlines()), 1, r.stderr)
        self.assertRegex(r.stderr, r"^sharp-convert: error: .*random\.ckpt: not a PyTorch checkpoint")
        self.assertEqual(os.listdir(d), [])


class Outputs(Refusal):
    def test_output_path_that_cannot_be_written(self):
        d = tempfile.mkdtemp(dir=_TMP)
        self.assertRefused(sa_path(), r"no_such_dir/out\.bin: No such file or directory",
                           out_name=os.path.join("no_such_dir", "out.bin"))
        parent_file = os.path.join(d, "file")
        with open(parent_file, "wb") as f:
            f.write(b"x")
        rc, _, err = run_cli(sa_path(), os.path.join(parent_file, "out.bin"))
        self.assertEqual(rc, 1)
        self.assertRegex(err, r"^sharp-convert: error: .*Not a directory\n$")
        self.assertEqual(sorted(os.listdir(d)), ["file"])
        # OUT is an existing directory: refused, the directory left as it was.
        out_dir = os.path.join(d, "dir.bin")
        os.mkdir(out_dir)
        rc, _, err = run_cli(sa_path(), out_dir)
        self.assertRegex(err, r"^sharp-convert: error: .*dir\.bin: is a directory\n$")
        self.assertEqual((rc, os.listdir(out_dir), sorted(os.listdir(d))), (1, [], ["dir.bin", "file"]))
        if os.geteuid() != 0:  # root writes into read-only directories
            ro = tempfile.mkdtemp(dir=_TMP)
            os.chmod(ro, 0o500)
            try:
                self.assertRefused(sa_path(), r"Permission denied", out_name=os.path.join(ro, "out.bin"))
            finally:
                os.chmod(ro, 0o700)

    def test_emit_cpp_that_cannot_be_written_leaves_no_blob(self):
        d = tempfile.mkdtemp(dir=_TMP)
        rc, _, err = run_cli(sa_path(), os.path.join(d, "out.bin"), "--emit-cpp",
                             os.path.join(d, "missing", "out.cpp"))
        self.assertEqual(rc, 1)
        self.assertRegex(err, r"^sharp-convert: error: .*No such file or directory\n$")
        self.assertEqual(os.listdir(d), [])

    def test_failure_between_the_renames_removes_the_first_output(self):
        d = tempfile.mkdtemp(dir=_TMP)
        real_replace = os.replace
        calls = []

        def flaky_replace(src, dst):
            calls.append(dst)
            if len(calls) == 2:
                raise OSError(28, "No space left on device", dst)
            real_replace(src, dst)

        with mock.patch.object(cli.os, "replace", flaky_replace):
            rc, _, err = run_cli(sa_path(), os.path.join(d, "out.bin"), "--emit-cpp", os.path.join(d, "out.cpp"))
        self.assertEqual(len(calls), 2)
        self.assertEqual(rc, 1)
        self.assertRegex(err, r"out\.cpp: No space left on device")
        self.assertEqual(os.listdir(d), [])

    def test_existing_output_is_untouched_by_a_refusal(self):
        d = tempfile.mkdtemp(dir=_TMP)
        out = os.path.join(d, "out.bin")
        with open(out, "wb") as f:
            f.write(b"previous blob")
        rc, _, _ = run_cli(modified(sa_path(), _delete("model.norm.bias")), out)
        self.assertEqual(rc, 1)
        with open(out, "rb") as f:
            self.assertEqual(f.read(), b"previous blob")
        self.assertEqual(os.listdir(d), ["out.bin"])

    def test_bad_arguments_write_nothing(self):
        d = tempfile.mkdtemp(dir=_TMP)
        rc, _, err = run_cli(sa_path(), os.path.join(d, "a.bin"), "--emit-cpp", os.path.join(d, "a.bin"))
        self.assertEqual(rc, 1)
        self.assertIn("same file", err)
        rc, _, err = run_cli(sa_path(), os.path.join(d, "a.bin"), "--emit-cpp", os.path.join(d, "a.cpp"),
                             "--symbol", "9lives")
        self.assertEqual(rc, 1)
        self.assertIn("not a C++ identifier", err)
        self.assertEqual(os.listdir(d), [])

    def test_success_leaves_exactly_the_outputs(self):
        d = tempfile.mkdtemp(dir=_TMP)
        out, cpp = os.path.join(d, "out.bin"), os.path.join(d, "out.cpp")
        with open(out, "wb") as f:
            f.write(b"previous blob")  # replaced as a whole
        rc, stdout, err = run_cli(sa_path(), out, "--emit-cpp", cpp, "--symbol", "w")
        self.assertEqual(rc, 0, err)
        self.assertEqual(err, "")
        self.assertIn("single-agent (multi_agent=0)", stdout)
        self.assertEqual(sorted(os.listdir(d)), ["out.bin", "out.cpp"])
        with open(out, "rb") as f:
            data = f.read()
        self.assertEqual(data, C.convert_file(sa_path())[0])
        mask = os.umask(0)
        os.umask(mask)
        self.assertEqual(os.stat(out).st_mode & 0o777, 0o666 & ~mask)
        with open(cpp) as f:
            self.assertIn(f"w_size = {len(data)};", f.read())


if __name__ == "__main__":
    unittest.main()
