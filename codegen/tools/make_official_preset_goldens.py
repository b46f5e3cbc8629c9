#!/usr/bin/python3
"""Golden outputs of the OFFICIAL SHARP code for the AV1 and nuScenes presets
and for a non-official size set the official constructor accepts.

Not run in CI: it needs the bare mirror of github.com/a-pru/sharp. Usage:

    /usr/bin/python3 codegen/tools/make_official_preset_goldens.py \\
        [--mirror CLONE_OF_a-pru/sharp] [--out tests/data/official_golden_presets]

As make_official_goldens.py (whose export / import / run helpers it uses: the
official `src/` goes to a temporary directory, never into this repository,
timm's DropPath stubbed), for each golden:
  1. builds the official `Sharp(...)` of conf/model/Sharp_<dm>.yaml (dual=True,
     biased_interaction=True), or for `av2_custom_depth2_k4` the same AV2 model
     with encoder_depth=2 and k=4 (the sizes its constructor takes; D, the
     decoder's heads and depths and the target / interaction depths are fixed
     in the official code, so D = 64 or 4 heads cannot be built there);
  2. loads our random checkpoint of that configuration
     (sharp_codegen.random_checkpoint, the reference config of the preset)
     with strict=True;
  3. runs it in eval mode under no_grad over 4 steps (0, 1, 5, 6: one long
     gap) of the preset stream of
     tests/python/parity_streams_presets.py (B = 2: the small and the tiny
     world, at most 16 agents / 48 lanes per row), passing memory_dict;
  4. writes <out>/<name>/step_<i>_inputs.npz, step_<i>_outputs.npz and
     meta.json as make_official_goldens.py does (plus `preset` and `config`).
"""
import argparse
import os
import shutil
import sys
import tempfile

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(REPO, "tests", "python"))

import make_official_goldens as mog  # noqa: E402
import parity_streams as PS  # noqa: E402
import parity_streams_presets as PP  # noqa: E402
from sharp_codegen import random_checkpoint as rc  # noqa: E402
from sharp_codegen.reference import config as C  # noqa: E402

MAX_AGENTS, MAX_LANES = 16, 48
STEPS = (0, 1, 5, 6)   # of the 8 stream steps: consecutive ones and one long gap

# name, seed, our reference config, official constructor arguments that differ from AV2's, stream preset
GOLDENS = (
    ("av1_seed5", 5, C.AV1, dict(future_steps=45, dm="av1", k=6), "av1"),
    ("nus_seed6", 6, C.NUS, dict(future_steps=16, dm="nus", k=5), "nus"),
    ("av2_custom_depth2_k4_seed7", 7, C.custom(C.AV2, encoder_depth=2, num_modes=4),
     dict(future_steps=100, dm="av2", k=4, encoder_depth=2), "av2"),
)


def official_model(sharp, args: dict):
    kw = dict(embed_dim=128, future_steps=100, encoder_depth=4, num_heads=8, mlp_ratio=4.0, qkv_bias=False,
              drop_path=0.2, use_stream_encoder=True, use_stream_decoder=True, use_target_context=True, dual=True,
              biased_interaction=True, dm="av2", k=6)
    kw.update(args)
    return sharp.Sharp(**kw), kw


def stream_for(preset: str):
    worlds = [PS.small_world(), PS.tiny_world()]
    if preset == "av2":
        frames = [w.step_frames() for w in worlds]
        return [PS.collate([PS.process_row(w, f[i], MAX_AGENTS, MAX_LANES) for w, f in zip(worlds, frames)])
                for i in STEPS]
    return PP.preset_stream(preset, MAX_AGENTS, MAX_LANES, worlds=worlds, steps=STEPS)


def inputs_to_numpy(batch, preset: str) -> dict:
    out = {}
    for key in PS.BATCH_DTYPES:
        if key == "x_velocity_diff" and preset != "av2":
            continue
        out[key] = batch[key].numpy()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description="Write official SHARP goldens for the AV1 / nuScenes / custom presets.")
    ap.add_argument("--mirror", default=mog.DEFAULT_MIRROR)
    ap.add_argument("--out", default=os.path.join(REPO, "tests", "data", "official_golden_presets"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    tmp = tempfile.mkdtemp(prefix="sharp_official_presets_")
    try:
        commit = mog.export_official(args.mirror, tmp)
        sharp = mog.import_official(tmp)
        for name, seed, config, ctor, preset in GOLDENS:
            stream = stream_for(preset)
            sd = rc.random_state_dict(seed, True, config)
            digest = rc.state_dict_sha256(sd)
            model, kw = official_model(sharp, ctor)
            model.load_state_dict(sd, strict=True)
            outs = mog.run_official(model, stream)
            folder = os.path.join(args.out, name)
            mog.write_steps(folder, stream, outs, lambda batch: inputs_to_numpy(batch, preset))
            meta = {
                "name": name, "seed": seed, "biased_interaction": True, "preset": config.preset,
                "stream_preset": preset, "config": config.blob_config(), "official_constructor": kw,
                "num_steps": len(stream),
                **mog.stream_summary(stream, config.frame_rate),
                "weights_sha256": digest,
                "random_checkpoint_generator_version": rc.GENERATOR_VERSION,
                "torch_version": torch.__version__, "numpy_version": np.__version__,
                "official_repository": "github.com/a-pru/sharp", "official_commit": commit,
                "produced_by": "/usr/bin/python3 codegen/tools/make_official_preset_goldens.py",
                **mog.output_summary(outs),
            }
            mog.write_meta(folder, meta)
            print(f"{name}: {folder} (weights sha256 {digest[:16]}..., relay {meta['relay_indices']}, "
                  f"max |y_hat| {meta['max_y_hat_abs']:.2f} m, softmax(pi) in {meta['softmax_pi_range']})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
