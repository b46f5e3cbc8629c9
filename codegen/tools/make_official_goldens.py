#!/usr/bin/python3
"""Golden outputs of the OFFICIAL SHARP implementation on synthetic streams.

Not run in CI: it needs the bare mirror of github.com/a-pru/sharp. Usage:

    /usr/bin/python3 codegen/tools/make_official_goldens.py \
        [--mirror CLONE_OF_a-pru/sharp] [--out tests/data/official_golden]

What it does, for each golden (seed 1 with biased interaction and seed 2 without,
on steps 20, 30, 40; seed 3 biased on steps 11, 21, 32):
  1. exports the official `src/` and `conf/` (git archive HEAD) to a temporary
     directory, outside this repository, and imports `src.model.sharp` from there
     with `timm.models.layers.DropPath` stubbed (an identity; DropPath is one in
     eval mode anyway). Nothing of the official code is copied into the repo;
  2. builds `Sharp(embed_dim=128, future_steps=100, encoder_depth=4, num_heads=8,
     mlp_ratio=4.0, qkv_bias=False, drop_path=0.2, use_stream_encoder=True,
     use_stream_decoder=True, use_target_context=True, dual=True,
     biased_interaction=<flag>, dm='av2', k=6)` and loads our random checkpoint
     (sharp_codegen.random_checkpoint) with strict=True;
  3. runs it in eval mode under no_grad over the 3-step synthetic stream of
     sharp_codegen.synthetic_stream (B = 2), passing
     `memory_dict` from step to step;
  4. writes tests/data/official_golden/<name>/step_<i>_inputs.npz (every batch key
     in its official dtype), step_<i>_outputs.npz (y_hat, pi, softmax_pi,
     y_hat_others and memory_<key> for every memory_dict tensor) and meta.json.
"""
import argparse
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import types

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))

from sharp_codegen import random_checkpoint as rc  # noqa: E402
from sharp_codegen import synthetic_stream as ss  # noqa: E402

# name, seed, biased_interaction, steps. The third stream is off the 1 s grid on
# purpose: float32 (2.1 - 1.1) / 0.1 = 9.9999 truncates to relay index 8, and a
# 1.1 s step gives index 10.
GOLDENS = (
    ("seed1_biased", 1, True, (20, 30, 40)),
    ("seed2_unbiased", 2, False, (20, 30, 40)),
    ("seed3_biased_offgrid", 3, True, (11, 21, 32)),
)
# A local clone of the official repository (github.com/a-pru/sharp).
DEFAULT_MIRROR = os.environ.get("SHARP_OFFICIAL_REPO", "a-pru-sharp")


def export_official(mirror: str, dest: str) -> str:
    """git archive HEAD src conf -> dest; returns the commit id."""
    commit = subprocess.run(["git", "-C", mirror, "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    data = subprocess.run(["git", "-C", mirror, "archive", "HEAD", "src", "conf"], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest)
    return commit


def import_official(export_dir: str):
    """Import src.model.sharp from the export with a DropPath stub for timm."""
    class DropPath(torch.nn.Module):
        def __init__(self, drop_prob=0.0):
            super().__init__()

        def forward(self, x):
            return x

    timm, models, layers = (types.ModuleType(n) for n in ("timm", "timm.models", "timm.models.layers"))
    layers.DropPath = DropPath
    timm.models, models.layers = models, layers
    sys.modules.update({"timm": timm, "timm.models": models, "timm.models.layers": layers})
    sys.path.insert(0, export_dir)
    from src.model import sharp  # noqa: E402
    return sharp


def official_model(sharp, biased: bool):
    return sharp.Sharp(embed_dim=128, future_steps=100, encoder_depth=4, num_heads=8, mlp_ratio=4.0,
                       qkv_bias=False, drop_path=0.2, use_stream_encoder=True, use_stream_decoder=True,
                       use_target_context=True, dual=True, biased_interaction=biased, dm="av2", k=6)


def run_official(model, stream):
    outs, memory = [], None
    model.eval()
    with torch.no_grad():
        for batch in stream:
            data = dict(batch)
            data["memory_dict"] = memory
            out = model(data)
            memory = out["memory_dict"]
            outs.append(out)
    return outs


def outputs_to_numpy(out) -> dict:
    res = {
        "y_hat": out["y_hat"].numpy(),
        "pi": out["pi"].numpy(),
        "softmax_pi": torch.softmax(out["pi"], dim=-1).numpy(),
        "y_hat_others": out["y_hat_others"].numpy(),
    }
    for k, v in out["memory_dict"].items():
        res["memory_" + k] = v.numpy()
    return res


def write_steps(folder: str, stream, outs, inputs_to_numpy) -> None:
    """<folder>/step_<i>_inputs.npz (inputs_to_numpy(batch)) and step_<i>_outputs.npz per step."""
    os.makedirs(folder, exist_ok=True)
    for i, (batch, out) in enumerate(zip(stream, outs)):
        np.savez_compressed(os.path.join(folder, f"step_{i}_inputs.npz"), **inputs_to_numpy(batch))
        np.savez_compressed(os.path.join(folder, f"step_{i}_outputs.npz"), **outputs_to_numpy(out))


def stream_summary(stream, frame: float) -> dict:
    """meta.json's description of the input stream (relay index: frames between steps, minus one)."""
    return {
        "timestamps": [float(b["timestamp"][0]) for b in stream],
        "relay_indices": [int(((b["timestamp"][0] - a["timestamp"][0]) / frame).long()) - 1
                          for a, b in zip(stream[:-1], stream[1:])],
        "agents_per_row": [b["x_key_valid_mask"].sum(1).tolist() for b in stream],
        "lanes_per_row": [b["lane_key_valid_mask"].sum(1).tolist() for b in stream],
        "batch_size": int(stream[0]["origin"].shape[0]),
    }


def output_summary(outs) -> dict:
    """meta.json's range of the official outputs over the steps."""
    return {
        "max_y_hat_abs": float(max(np.abs(o["y_hat"].numpy()).max() for o in outs)),
        "softmax_pi_range": [float(min(torch.softmax(o["pi"], -1).min() for o in outs)),
                             float(max(torch.softmax(o["pi"], -1).max() for o in outs))],
    }


def write_meta(folder: str, meta: dict) -> None:
    with open(os.path.join(folder, "meta.json"), "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")


def main() -> int:
    ap = argparse.ArgumentParser(description="Write golden outputs of the official SHARP code.")
    ap.add_argument("--mirror", default=DEFAULT_MIRROR)
    ap.add_argument("--out", default=os.path.join(REPO, "tests", "data", "official_golden"))
    args = ap.parse_args()

    torch.set_num_threads(1)
    tmp = tempfile.mkdtemp(prefix="sharp_official_")
    try:
        commit = export_official(args.mirror, tmp)
        sharp = import_official(tmp)
        for name, seed, biased, steps in GOLDENS:
            stream = ss.build_stream(steps)
            ckpt_path = os.path.join(tmp, f"{name}.ckpt")
            digest = rc.write_random_checkpoint(ckpt_path, seed, biased)
            sd = {k[len("model."):]: v for k, v in torch.load(ckpt_path, map_location="cpu")["state_dict"].items()}
            model = official_model(sharp, biased)
            model.load_state_dict(sd, strict=True)
            outs = run_official(model, stream)

            folder = os.path.join(args.out, name)
            write_steps(folder, stream, outs, ss.batch_to_numpy)
            meta = {
                "name": name,
                "seed": seed,
                "biased_interaction": biased,
                "num_steps": len(stream),
                "steps": list(steps),
                **stream_summary(stream, 0.1),
                "weights_sha256": digest,
                "weights_sha256_definition": "sha256 of every checkpoint tensor's little-endian C-order bytes, "
                                             "concatenated in state-dict order (random_checkpoint.state_dict_sha256)",
                "random_checkpoint_generator_version": rc.GENERATOR_VERSION,
                "torch_version": torch.__version__,
                "numpy_version": np.__version__,
                "official_repository": "github.com/a-pru/sharp",
                "official_commit": commit,
                "produced_by": "/usr/bin/python3 codegen/tools/make_official_goldens.py",
                "how": "official src.model.sharp.Sharp (AV2 config, dual=True) built from a temporary git-archive "
                       "export with timm DropPath stubbed, random checkpoint loaded strictly, eval + no_grad, "
                       "memory_dict passed between the steps of sharp_codegen.synthetic_stream.build_stream(steps)",
                **output_summary(outs),
            }
            write_meta(folder, meta)
            print(f"{name}: {folder} (weights sha256 {digest[:16]}..., max |y_hat| {meta['max_y_hat_abs']:.2f} m, "
                  f"softmax(pi) in {meta['softmax_pi_range']})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
